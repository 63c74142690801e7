//! MCAP logging: file structure read with the `mcap` crate, round trip with
//! `read_log`, decimation, the drop-without-finish path, errors, determinism.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use zfd::{
    read_log, LogCompression, LogError, LogFormat, LogOptions, McapLogger, RunInfo, TickRecord,
    WhenFull, MAX_JOINTS,
};
use zfd_core::{fk, Robot, Workspace};

/// A fresh directory for one test.
fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("mcap_log-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn info() -> RunInfo {
    RunInfo {
        scenario: "synthetic".into(),
        mode: "full".into(),
        seed: 42,
        duration_s: 0.1,
        options_json: "{\"decimate\":1}".into(),
    }
}

/// Sinusoidal motion of all joints, every logged field set to something
/// distinct (a few awkward floats included).
fn synth(robot: &Robot, ticks: u64) -> Vec<TickRecord> {
    let n = robot.dof();
    (0..ticks)
        .map(|k| {
            let t = k as f64 * 1e-4;
            let mut r = TickRecord {
                tick: k,
                t,
                n,
                safety: (k % 5) as u32,
                ..Default::default()
            };
            for j in 0..n {
                let w = 2.0 * std::f64::consts::PI * (0.5 + 0.3 * j as f64);
                let ph = 0.7 * j as f64;
                let a = 0.4 + 0.1 * j as f64;
                r.q[j] = a * (w * t + ph).sin();
                r.qd[j] = a * w * (w * t + ph).cos();
                r.q_est[j] = r.q[j] + 1e-5 * (k as f64).sin();
                r.qd_est[j] = r.qd[j] * 1.001;
                r.qdd_est[j] = -a * w * w * (w * t + ph).sin();
                r.tau_operator[j] = 3.0 * (0.3 * t + j as f64).cos();
                r.tau_joint[j] = 10.0 * (w * t).sin() + j as f64;
                r.tau_motor_cmd[j] = r.tau_joint[j] / 100.0;
                r.terms.gravity[j] = 20.0 * r.q[j].cos();
                r.terms.coulomb[j] = 1.5 * r.qd[j].signum();
                r.terms.viscous[j] = 0.3 * r.qd[j];
                r.terms.inertial[j] = 0.01 * r.qdd_est[j];
                r.terms.coriolis[j] = 1e-3 * r.qd[j] * r.qd[j];
                r.terms.rotor[j] = 1e-7 * r.qdd_est[j];
                r.i_d[j] = 1e-3 * (k as f64 * 0.01).sin();
                r.i_q[j] = 2.0 * r.tau_motor_cmd[j];
                r.i_d_ref[j] = 0.0;
                r.i_q_ref[j] = 2.0 * r.tau_motor_cmd[j] + 1e-300;
                r.u_d[j] = -0.0;
                r.u_q[j] = 24.0 * (w * t).cos() * 1e10;
            }
            r.force_operator = [t, -t, 1.0 / 3.0];
            r
        })
        .collect()
}

fn write(path: &Path, robot: &Robot, recs: &[TickRecord], opts: LogOptions) -> zfd::LogStats {
    let mut log = McapLogger::create(path, robot, &info(), opts).unwrap();
    for r in recs {
        log.log(r).unwrap();
    }
    log.finish(Some("{\"max_tracking_error\":0.01}")).unwrap()
}

const PER_TICK: [&str; 5] = [
    "/joint_states",
    "/joint_estimate",
    "/compensator",
    "/motors",
    "/operator",
];

/// Message counts per topic, from the summary's statistics.
fn counts(data: &[u8]) -> BTreeMap<String, u64> {
    let summary = mcap::Summary::read(data).unwrap().expect("summary");
    let stats = summary.stats.as_ref().expect("statistics");
    summary
        .channels
        .values()
        .map(|c| {
            (
                c.topic.clone(),
                stats
                    .channel_message_counts
                    .get(&c.id)
                    .copied()
                    .unwrap_or(0),
            )
        })
        .collect()
}

/// 2026-01-01T00:00:00Z in ns since the Unix epoch: a fixed log start.
const START: u64 = 1_767_225_600_000_000_000;

/// Every channel at every tick, from a fixed start, none dropped.
fn every_tick() -> LogOptions {
    LogOptions {
        diag_decimate: 1,
        tf_decimate: 1,
        start_ns: Some(START),
        when_full: WhenFull::Wait,
        ..LogOptions::default()
    }
}

/// The `/tf` pairs a robot's URDF declares: (parent link, child link) of
/// every `<joint>`.
fn urdf_joints(urdf: &str) -> BTreeSet<(String, String)> {
    let doc = roxmltree::Document::parse(urdf).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("joint") && n.parent().is_some_and(|p| p.has_tag_name("robot")))
        .map(|j| {
            let link = |tag: &str| {
                j.children()
                    .find(|c| c.has_tag_name(tag))
                    .and_then(|c| c.attribute("link"))
                    .unwrap()
                    .to_string()
            };
            (link("parent"), link("child"))
        })
        .collect()
}

#[test]
fn structure_read_with_the_mcap_crate() {
    use prost::Message as _;
    use zfd::proto::{foxglove, zfd as pb};
    let robot = Robot::paper_arm();
    let dir = tmp_dir("structure");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 1000);
    let stats = write(&path, &robot, &recs, every_tick());
    assert_eq!(stats.ticks_logged, 1000);
    assert_eq!(stats.messages, 1 + 1000 * 6);
    assert!(!dir.join("run.mcap.partial").exists());
    let data = std::fs::read(&path).unwrap();
    assert_eq!(stats.bytes, data.len() as u64);

    let summary = mcap::Summary::read(&data).unwrap().expect("summary");
    let mut schemas = BTreeMap::new();
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "protobuf", "{}", c.topic);
        let s = c.schema.as_ref().expect("schema");
        assert_eq!(s.encoding, "protobuf", "{}", c.topic);
        // MCAP's protobuf profile: a FileDescriptorSet holding the message
        let fds = prost_types::FileDescriptorSet::decode(&s.data[..]).unwrap();
        let (pkg, msg) = s.name.split_once('.').unwrap();
        assert!(
            fds.file
                .iter()
                .any(|f| f.package() == pkg && f.message_type.iter().any(|m| m.name() == msg)),
            "{}",
            s.name
        );
        schemas.insert(c.topic.clone(), s.name.clone());
    }
    let expect: BTreeMap<String, String> = [
        ("/joint_states", "foxglove.JointStates"),
        ("/joint_estimate", "zfd.JointEstimate"),
        ("/compensator", "zfd.Compensator"),
        ("/motors", "zfd.Motors"),
        ("/operator", "zfd.Operator"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/robot_description", "foxglove.RobotDescription"),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(schemas, expect);

    let c = counts(&data);
    for t in PER_TICK {
        assert_eq!(c[t], 1000, "{t}");
    }
    assert_eq!(c["/tf"], 1000);
    assert_eq!(c["/robot_description"], 1);
    assert!(!summary.chunk_indexes.is_empty());
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, "lz4");
    }

    // Attachment and metadata.
    assert_eq!(summary.attachment_indexes.len(), 1);
    let att = mcap::read::attachment(&data, &summary.attachment_indexes[0]).unwrap();
    assert_eq!(att.name, "robot.urdf");
    assert_eq!(att.media_type, "application/xml");
    assert_eq!(&att.data[..], robot.to_urdf().as_bytes());
    let meta: BTreeMap<String, BTreeMap<String, String>> = summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(&data, i).unwrap();
            (m.name, m.metadata)
        })
        .collect();
    let run = &meta["zfd.run"];
    assert_eq!(run["status"], "complete");
    assert_eq!(run["scenario"], "synthetic");
    assert_eq!(run["seed"], "42");
    assert_eq!(run["duration_s"], "0.1");
    assert_eq!(run["format"], "protobuf");
    assert_eq!(run["compression"], "lz4");
    assert_eq!(run["log_start_ns"], START.to_string());
    assert_eq!(meta["zfd.summary"]["json"], "{\"max_tracking_error\":0.01}");

    // Times, sequence numbers (one counter per channel) and content.
    let mut ws = Workspace::new(&robot);
    let mut seq = BTreeMap::<String, u32>::new();
    let urdf_pairs = urdf_joints(&robot.to_urdf());
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        let k = seq.entry(topic.into()).or_default();
        assert_eq!(m.sequence, *k, "{topic}");
        *k += 1;
        assert_eq!(m.log_time, m.publish_time);
        if topic == "/robot_description" {
            assert_eq!(m.log_time, START);
            let d = foxglove::RobotDescription::decode(&m.data[..]).unwrap();
            assert_eq!(d.format, "urdf");
            assert_eq!(d.data, robot.to_urdf().as_bytes());
            continue;
        }
        let rec = &recs[m.sequence as usize];
        let ns = START + (rec.t * 1e9).round() as u64;
        assert_eq!(m.log_time, ns, "{topic}");
        let ts = |t: Option<prost_types::Timestamp>| {
            let t = t.unwrap();
            t.seconds as u64 * 1_000_000_000 + t.nanos as u64
        };
        match topic {
            "/joint_states" => {
                let js = foxglove::JointStates::decode(&m.data[..]).unwrap();
                assert_eq!(ts(js.timestamp), ns);
                let names: Vec<&str> = js.joints.iter().map(|j| j.name.as_str()).collect();
                assert_eq!(names, robot.joint_names());
                for (j, s) in js.joints.iter().enumerate() {
                    assert_eq!(s.position, Some(rec.q[j]));
                    assert_eq!(s.velocity, Some(rec.qd[j]));
                    assert_eq!(s.effort, Some(rec.tau_joint[j]));
                    assert_eq!(s.acceleration, None, "not measured: absent");
                }
            }
            "/compensator" => {
                let c = pb::Compensator::decode(&m.data[..]).unwrap();
                assert_eq!((c.tick, c.t, ts(c.timestamp)), (rec.tick, rec.t, ns));
                assert_eq!(c.gravity, rec.terms.gravity[..6]);
            }
            "/tf" => {
                let tf = foxglove::FrameTransforms::decode(&m.data[..]).unwrap();
                let pairs: BTreeSet<(String, String)> = tf
                    .transforms
                    .iter()
                    .map(|t| (t.parent_frame_id.clone(), t.child_frame_id.clone()))
                    .collect();
                assert_eq!(
                    pairs, urdf_pairs,
                    "every (parent, child) a joint of the URDF"
                );
                let poses = fk(&robot, &mut ws, &rec.q[..6]).unwrap();
                for t in &tf.transforms {
                    assert_eq!(ts(t.timestamp), ns);
                    let p = &poses[robot.frame_index(&t.parent_frame_id).unwrap()];
                    let c = &poses[robot.frame_index(&t.child_frame_id).unwrap()];
                    let (x, q) = (t.translation.unwrap(), t.rotation.unwrap());
                    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        q.w, q.x, q.y, q.z,
                    ));
                    // the child's pose composed onto the parent's is FK's
                    let pos = p.rotation * nalgebra::Vector3::new(x.x, x.y, x.z) + p.translation;
                    assert!((pos - c.translation).amax() < 1e-12);
                    let rot = p.rotation * r.to_rotation_matrix().matrix();
                    assert!((rot - c.rotation).amax() < 1e-12);
                }
            }
            _ => assert!(PER_TICK.contains(&topic), "unexpected topic {topic}"),
        }
    }
}

/// A stock URDF arm (the UR10 of example-robot-data, with its fixed
/// joints): `/tf`'s pairs are its URDF's joints, at the `/tf` rate.
#[test]
fn tf_follows_the_urdf_of_another_arm() {
    use prost::Message as _;
    let robot = Robot::from_urdf_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ur10_robot.urdf"),
    )
    .unwrap();
    let dir = tmp_dir("ur10");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 300);
    write(&path, &robot, &recs, LogOptions::default());
    let data = std::fs::read(&path).unwrap();
    let c = counts(&data);
    assert_eq!(c["/joint_states"], 300);
    assert_eq!(
        c["/joint_estimate"], 30,
        "zfd's channels at 1 kHz by default"
    );
    assert_eq!(c["/tf"], 3, "/tf at 100 Hz by default");
    let want = urdf_joints(&robot.to_urdf());
    assert!(want.len() > robot.dof(), "the UR10 has fixed joints too");
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/tf" {
            let tf = zfd::proto::foxglove::FrameTransforms::decode(&m.data[..]).unwrap();
            let got: BTreeSet<(String, String)> = tf
                .transforms
                .iter()
                .map(|t| (t.parent_frame_id.clone(), t.child_frame_id.clone()))
                .collect();
            assert_eq!(got, want);
        }
        // the wall clock when no start is given: after 2020
        assert!(m.log_time > 1_577_836_800_000_000_000);
    }
    let back = read_log(&path).unwrap();
    assert_eq!(back.records.len(), 300);
    assert_eq!(back.records[10].q, recs[10].q);
    assert_eq!(back.records[10].q_est, recs[10].q_est);
    assert!(
        back.records[11].q_est[0].is_nan(),
        "not logged at tick 11: NaN"
    );
    assert_eq!(back.records[11].q, recs[11].q);
    assert_eq!(back.records[11].tick, 11);
}

#[test]
fn read_log_round_trips_exactly() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("roundtrip");
    let recs = synth(&robot, 1000);
    for (name, format, compression) in [
        ("lz4.mcap", LogFormat::Protobuf, LogCompression::Lz4),
        ("zstd.mcap", LogFormat::Protobuf, LogCompression::Zstd),
        ("plain.mcap", LogFormat::Protobuf, LogCompression::None),
        ("json.mcap", LogFormat::Json, LogCompression::Lz4),
    ] {
        let path = dir.join(name);
        let opts = LogOptions {
            format,
            compression,
            ..every_tick()
        };
        write(&path, &robot, &recs, opts);
        let run = read_log(&path).unwrap();
        assert_eq!(run.joint_names, robot.joint_names());
        assert_eq!(run.records.len(), recs.len());
        for (a, b) in run.records.iter().zip(&recs) {
            assert_eq!(a, b, "{name}: tick {}", b.tick);
            // -0.0 keeps its sign.
            assert!(a.u_d[0].is_sign_negative());
        }
        assert_eq!(run.run["status"], "complete");
        assert_eq!(
            run.summary_json.as_deref(),
            Some("{\"max_tracking_error\":0.01}")
        );
        assert_eq!(run.urdf.as_deref(), Some(robot.to_urdf().as_str()));
        let data = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&data).unwrap().unwrap();
        let want = match compression {
            LogCompression::None => "",
            c => <&str>::from(c),
        };
        assert!(summary.chunk_indexes.iter().all(|c| c.compression == want));
    }
}

/// NaN and infinities: protobuf doubles carry them as they are; JSON
/// writes `null`, read back as NaN.
#[test]
fn non_finite_values() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("nonfinite");
    let mut recs = synth(&robot, 3);
    recs[1].qd[2] = f64::NAN;
    recs[1].u_q[0] = f64::INFINITY;
    recs[2].q[0] = f64::NAN; // FK fails: the poses are NaN
    recs[2].force_operator[1] = f64::NEG_INFINITY;
    let pb = dir.join("pb.mcap");
    write(&pb, &robot, &recs, every_tick());
    let back = read_log(&pb).unwrap();
    assert!(back.records[1].qd[2].is_nan());
    assert_eq!(back.records[1].u_q[0], f64::INFINITY);
    assert!(back.records[2].q[0].is_nan());
    assert_eq!(back.records[2].force_operator[1], f64::NEG_INFINITY);
    assert_eq!(back.records[0], recs[0]);

    let js = dir.join("json.mcap");
    let opts = LogOptions {
        format: LogFormat::Json,
        ..every_tick()
    };
    write(&js, &robot, &recs, opts);
    let data = std::fs::read(&js).unwrap();
    let mut nulls = 0;
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let text = std::str::from_utf8(&m.data).unwrap();
        serde_json::from_str::<serde_json::Value>(text).unwrap();
        nulls += text.matches("null").count();
    }
    let tf_pairs = urdf_joints(&robot.to_urdf()).len();
    assert_eq!(nulls, 4 + 7 * tf_pairs);
    let back = read_log(&js).unwrap();
    assert!(back.records[1].qd[2].is_nan());
    assert!(back.records[1].u_q[0].is_nan());
    assert!(back.records[2].force_operator[1].is_nan());
    assert_eq!(back.records[0], recs[0]);
}

#[test]
fn decimation_counts() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("decimate");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 1000);
    let opts = LogOptions {
        decimate: 7,
        diag_decimate: 14,
        tf_decimate: 70,
        ..Default::default()
    };
    let mut log = McapLogger::create(&path, &robot, &info(), opts).unwrap();
    for r in &recs {
        log.log(r).unwrap();
    }
    let (js, diag, tf) = (
        1000u64.div_ceil(7),
        1000u64.div_ceil(14),
        1000u64.div_ceil(70),
    );
    assert_eq!((js, diag, tf), (143, 72, 15));
    assert_eq!(log.ticks_logged(), js);
    assert_eq!(log.messages_written(), 1 + js + 4 * diag + tf);
    log.finish(None).unwrap();
    let data = std::fs::read(&path).unwrap();
    let c = counts(&data);
    assert_eq!(c["/joint_states"], js);
    for t in &PER_TICK[1..] {
        assert_eq!(c[*t], diag, "{t}");
    }
    assert_eq!(c["/tf"], tf);
    let back = read_log(&path).unwrap();
    assert_eq!(back.records.len(), js as usize);
    for (a, b) in back.records.iter().zip(recs.iter().step_by(7)) {
        assert_eq!(a.tick, b.tick);
        assert_eq!(a.q, b.q);
        if b.tick % 14 == 0 {
            assert_eq!(a, b);
        } else {
            assert!(a.i_q[0].is_nan() && a.tau_operator[5].is_nan());
        }
    }
    assert_eq!(back.summary_json, None);
    assert_eq!(back.run["decimate"], "7");
    // The other channels' decimations must be multiples of `decimate`.
    let bad = LogOptions {
        decimate: 7,
        diag_decimate: 14,
        tf_decimate: 100,
        ..Default::default()
    };
    let e = McapLogger::create(&dir.join("bad.mcap"), &robot, &info(), bad).unwrap_err();
    assert!(
        matches!(e, LogError::BadDecimation { every: 100, .. }),
        "{e:?}"
    );
    // /tf and zfd's channels can be left out.
    let none = LogOptions {
        diag_decimate: 0,
        tf_decimate: 0,
        ..Default::default()
    };
    let p2 = dir.join("js-only.mcap");
    write(&p2, &robot, &recs[..50], none);
    let c = counts(&std::fs::read(&p2).unwrap());
    assert_eq!(
        c.keys().collect::<Vec<_>>(),
        ["/joint_states", "/robot_description"]
    );
    let back = read_log(&p2).unwrap();
    assert_eq!(back.records[49].tick, 49);
    assert!((back.records[49].t - recs[49].t).abs() < 1e-9);
}

#[test]
fn drop_without_finish_leaves_a_readable_file() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("drop");
    let path = dir.join("run.mcap");
    let partial = dir.join("run.mcap.partial");
    let recs = synth(&robot, 250);
    let result = std::panic::catch_unwind(|| {
        let mut log = McapLogger::create(&path, &robot, &info(), every_tick()).unwrap();
        for r in &recs[..123] {
            log.log(r).unwrap();
        }
        assert!(partial.exists());
        assert!(!path.exists(), "nothing at the final path before the end");
        panic!("simulated failure half-way");
    });
    assert!(result.is_err());
    assert!(path.exists());
    assert!(!partial.exists());
    let back = read_log(&path).unwrap();
    assert_eq!(back.records, recs[..123]);
    assert_eq!(back.run["status"], "incomplete");
    assert_eq!(back.run["ticks_logged"], "123");
    let data = std::fs::read(&path).unwrap();
    let c = counts(&data);
    assert_eq!(c["/joint_states"], 123);

    // A plain drop (an error path, no panic) does the same.
    let path2 = dir.join("run2.mcap");
    {
        let mut log = McapLogger::create(&path2, &robot, &info(), LogOptions::default()).unwrap();
        log.log(&recs[0]).unwrap();
    }
    assert_eq!(read_log(&path2).unwrap().records.len(), 1);
    assert!(!dir.join("run2.mcap.partial").exists());
}

#[test]
fn errors_not_panics() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("errors");
    // Missing directory: reported under the caller's path (not `.partial`).
    let bad = dir.join("no/such/dir/run.mcap");
    match McapLogger::create(&bad, &robot, &info(), LogOptions::default()) {
        Err(LogError::Io { path, .. }) => assert_eq!(path, bad),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    // Decimation 0.
    assert!(matches!(
        McapLogger::create(
            &dir.join("d0.mcap"),
            &robot,
            &info(),
            LogOptions {
                decimate: 0,
                ..Default::default()
            }
        ),
        Err(LogError::ZeroDecimate)
    ));
    // Wrong joint count.
    let mut log = McapLogger::create(
        &dir.join("dof.mcap"),
        &robot,
        &info(),
        LogOptions::default(),
    )
    .unwrap();
    let rec = TickRecord {
        n: MAX_JOINTS,
        ..Default::default()
    };
    assert!(matches!(log.log(&rec), Err(LogError::DofMismatch { .. })));
    log.finish(None).unwrap();
    // Not an MCAP file.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file at all, just some text\n").unwrap();
    let e = read_log(&junk).unwrap_err();
    assert!(matches!(e, LogError::Mcap { .. }), "{e:?}");
    assert!(e.to_string().contains("junk.mcap"));
    // Empty and missing files.
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert!(read_log(&empty).is_err());
    assert!(matches!(
        read_log(&dir.join("missing.mcap")),
        Err(LogError::Io { .. })
    ));
    // MCAP, but not a zfd log.
    let other = dir.join("other.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&other).unwrap(),
        ))
        .unwrap();
        w.finish().unwrap();
    }
    assert!(matches!(
        read_log(&other),
        Err(LogError::MissingChannel { .. })
    ));
}

#[test]
fn identical_runs_give_identical_bytes() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("determinism");
    let recs = synth(&robot, 20000);
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    write(&a, &robot, &recs, every_tick());
    write(&b, &robot, &recs, every_tick());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// With `ZFD_MCAP_SAMPLE_OUT=<file>`, also writes a sample log shaped like
/// `zfd simulate --duration 0.2 --decimate 10` (2000 ticks, decimation 10)
/// for checking with other readers (tests/python/test_mcap_reader.py).
#[test]
fn sample_file_for_other_readers() {
    let Some(out) = std::env::var_os("ZFD_MCAP_SAMPLE_OUT") else {
        return;
    };
    let robot = Robot::paper_arm();
    let recs = synth(&robot, 2000);
    let opts = LogOptions {
        decimate: 10,
        diag_decimate: 10,
        tf_decimate: 10,
        ..Default::default()
    };
    let stats = write(Path::new(&out), &robot, &recs, opts);
    assert_eq!(stats.ticks_logged, 200);
}

/// The logger's writer thread is an implementation detail: the logger can
/// still be created on one thread and fed and finished on another, and a
/// queue that fills up (more ticks than it holds, written without pause)
/// loses nothing.
#[test]
fn logger_moves_between_threads_and_loses_nothing() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("threads");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 5000);
    let log = McapLogger::create(&path, &robot, &info(), every_tick()).unwrap();
    let recs2 = recs.clone();
    let stats = std::thread::spawn(move || {
        let mut log = log;
        for r in &recs2 {
            log.log(r).unwrap();
        }
        log.finish(None).unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(stats.ticks_logged, 5000);
    assert_eq!(read_log(&path).unwrap().records, recs);
}

/// A disk that refuses the first writes (`/dev/full` behind the `.partial`
/// name) gives a typed error naming the file, no panic, and no log file.
/// (A failure later, on the writer thread: the next test.)
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_a_typed_error() {
    let dir = tmp_dir("full");
    let path = dir.join("full.mcap");
    std::os::unix::fs::symlink("/dev/full", dir.join("full.mcap.partial")).unwrap();
    let robot = Robot::paper_arm();
    let e = McapLogger::create(&path, &robot, &info(), LogOptions::default()).unwrap_err();
    assert!(
        matches!(e, LogError::Io { .. } | LogError::Mcap { .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("full.mcap"), "{e}");
    assert!(!path.exists());
}

/// A file whose writes start failing half-way, on the writer thread (a
/// pipe behind the `.partial` name, its reader gone after 1 MB: the writer
/// only writes forwards, so a pipe can stand in for a disk that fills up):
/// `log` returns the typed error naming the `.partial` file, then every
/// call fails; no panic, and no file at the final name.
#[cfg(target_os = "linux")]
#[test]
fn a_write_failing_half_way_is_a_typed_error() {
    use std::io::Read as _;
    let dir = tmp_dir("pipe");
    let path = dir.join("pipe.mcap");
    let partial = dir.join("pipe.mcap.partial");
    let made = std::process::Command::new("mkfifo").arg(&partial).status();
    assert!(made.unwrap().success());
    let reader = std::thread::spawn({
        let partial = partial.clone();
        move || {
            let mut f = std::fs::File::open(partial).unwrap();
            let mut buf = vec![0; 1 << 20];
            let mut got = 0;
            while got < buf.len() {
                match f.read(&mut buf[got..]).unwrap() {
                    0 => break,
                    n => got += n,
                }
            }
            got
        }
    });
    let robot = Robot::paper_arm();
    let mut log = McapLogger::create(&path, &robot, &info(), every_tick()).unwrap();
    let recs = synth(&robot, 100);
    // every tick: a chunk (about 2 MB of lz4) every 1800 ticks or so
    let e = (0..20_000u64)
        .find_map(|k| {
            let mut r = recs[(k % 100) as usize];
            r.tick = k;
            log.log(&r).err()
        })
        .expect("the writes fail once the reader is gone");
    assert_eq!(reader.join().unwrap(), 1 << 20);
    match &e {
        LogError::Mcap { path: p, source } => {
            assert_eq!(p, &partial);
            let io = std::error::Error::source(source)
                .and_then(|s| s.downcast_ref::<std::io::Error>())
                .expect("an I/O error");
            assert_eq!(io.kind(), std::io::ErrorKind::BrokenPipe, "{io}");
        }
        other => panic!("expected LogError::Mcap, got {other:?}"),
    }
    assert!(e.to_string().contains("pipe.mcap.partial"), "{e}");
    assert!(matches!(log.log(&recs[0]), Err(LogError::Finished)));
    assert!(log.finish(None).is_err());
    assert!(!path.exists());
}

/// Every compression through the logger, 10 000 ticks in several 8 MiB chunks: the `mcap`
/// crate's strictest reading (every CRC), its summary (counts, the chunk
/// indexes against the chunks in the file, the layout: the schemas' chunk,
/// the description's, then the ticks'), every message in order, and
/// `read_log` back to the records.
#[test]
fn every_compression_reads_back_with_the_mcap_crate() {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let robot = Robot::paper_arm();
    let dir = tmp_dir("compressions");
    let recs = synth(&robot, 10_000);
    for (compression, name) in [
        (LogCompression::Lz4, "lz4"),
        (LogCompression::Zstd, "zstd"),
        (LogCompression::None, ""),
    ] {
        let path = dir.join(format!("{compression:?}.mcap"));
        let opts = LogOptions {
            compression,
            ..every_tick()
        };
        let stats = write(&path, &robot, &recs, opts);
        let data = std::fs::read(&path).unwrap();
        assert_eq!(stats.bytes, data.len() as u64, "{name}");

        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_prevalidate_chunk_crcs(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true),
        );
        let mut rest = &data[..];
        let mut messages = 0;
        while let Some(event) = reader.next_event() {
            match event.unwrap() {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                LinearReadEvent::Record { opcode, .. } => {
                    messages += u64::from(opcode == mcap::records::op::MESSAGE);
                }
            }
        }

        assert_eq!(messages, stats.messages, "{name}");
        let chunks = mcap::read::LinearReader::new(&data)
            .unwrap()
            .filter(|r| matches!(r, Ok(mcap::records::Record::Chunk { .. })))
            .count();
        let summary = mcap::Summary::read(&data).unwrap().expect("summary");
        let s = summary.stats.as_ref().unwrap();
        assert_eq!(s.message_count, stats.messages, "{name}");
        assert_eq!((s.schema_count, s.channel_count), (7, 7), "{name}");
        assert_eq!((s.attachment_count, s.metadata_count), (1, 3), "{name}");
        // the schemas' chunk, the description's, 10 000 ticks in 8 MiB chunks
        assert!(s.chunk_count >= 4, "{name}: {} chunks", s.chunk_count);
        assert_eq!(s.chunk_count as usize, chunks, "{name}");
        let mut starts: Vec<u64> = summary
            .chunk_indexes
            .iter()
            .map(|c| c.chunk_start_offset)
            .collect();
        starts.sort();
        assert_eq!(starts.len(), chunks, "{name}");
        for c in &summary.chunk_indexes {
            assert_eq!(c.compression, name);
            assert!(c.uncompressed_size <= (8 << 20) + 4096, "{name}");
        }
        let by_start = |k: usize| {
            let start = starts[k];
            let c = summary
                .chunk_indexes
                .iter()
                .find(|c| c.chunk_start_offset == start);
            c.unwrap().clone()
        };
        assert!(by_start(0).message_index_offsets.is_empty(), "{name}");
        assert_eq!(by_start(1).message_index_offsets.len(), 1, "{name}");
        assert_eq!(by_start(2).message_index_offsets.len(), 6, "{name}");
        let streamed = mcap::MessageStream::new(&data).unwrap();
        assert_eq!(streamed.map(Result::unwrap).count() as u64, stats.messages);
        assert_eq!(read_log(&path).unwrap().records, recs, "{name}");
    }
}

/// A log that cannot be created (here: its directory is missing) is reported
/// under the path the caller gave, not under the `.partial` name written first.
#[test]
fn create_error_names_the_callers_path() {
    let robot = Robot::paper_arm();
    let path = tmp_dir("missing").join("no-such-dir").join("x.mcap");
    let err = McapLogger::create(&path, &robot, &info(), LogOptions::default()).unwrap_err();
    match &err {
        LogError::Io { path: p, source } => {
            assert_eq!(p, &path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected LogError::Io, got {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.starts_with(&path.display().to_string()) && !text.contains(".partial"),
        "{text}"
    );
}

/// A log of zfd before the protobuf logs (JSON, `zfd.JointStates`, one
/// `foxglove.FrameTransform` per link; tests/data/README.md) is still read.
#[test]
fn legacy_json_logs_are_still_read() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/legacy-json-log.mcap");
    let run = read_log(&path).unwrap();
    assert_eq!(run.joint_names, Robot::paper_arm().joint_names());
    let ticks: Vec<u64> = run.records.iter().map(|r| r.tick).collect();
    assert_eq!(ticks, [0, 5, 10, 15, 20, 25, 30, 35, 40, 45]);
    assert!(run.complete.iter().all(|&c| c));
    for r in &run.records {
        assert_eq!(r.n, 6);
        assert!((r.t - r.tick as f64 * 1e-4).abs() < 1e-15);
        assert!(r.q[..6].iter().chain(&r.i_q[..6]).all(|x| x.is_finite()));
    }
    assert_eq!(run.run["status"], "complete");
    assert!(run.summary_json.unwrap().contains("drag-j2"));
}

/// By default a full queue drops ticks and counts them (the control loop
/// never waits): fed far faster than the writer writes, the logger drops,
/// says how many, and the file holds exactly the others.
#[test]
fn a_full_queue_drops_and_counts() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("drops");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 2000);
    let opts = LogOptions {
        diag_decimate: 1,
        tf_decimate: 1,
        format: LogFormat::Json,
        ..LogOptions::default()
    };
    assert_eq!(opts.when_full, WhenFull::Drop);
    let mut log = McapLogger::create(&path, &robot, &info(), opts).unwrap();
    let total = 50_000u64;
    for k in 0..total {
        let mut r = recs[(k % 2000) as usize];
        r.tick = k;
        r.t = k as f64 * 1e-4;
        log.log(&r).unwrap();
    }
    let dropped = log.dropped();
    assert!(dropped > 0, "a JSON writer keeps up with a bare loop?");
    assert_eq!(log.ticks_logged() + dropped, total);
    let stats = log.finish(None).unwrap();
    assert_eq!(stats.dropped, dropped);
    let back = read_log(&path).unwrap();
    assert_eq!(back.records.len() as u64, total - dropped);
    assert_eq!(back.run["dropped_ticks"], dropped.to_string());
    let ticks: Vec<u64> = back.records.iter().map(|r| r.tick).collect();
    assert!(
        ticks.windows(2).all(|w| w[0] < w[1]),
        "in order, gaps where dropped"
    );
    for r in &back.records {
        assert_eq!(r.q, recs[(r.tick % 2000) as usize].q, "tick {}", r.tick);
    }
    // the same with protobuf and zfd's channels decimated: /joint_states'
    // ticks (which no message numbers) come from the log time and period
    let p2 = dir.join("pb.mcap");
    let mut log = McapLogger::create(&p2, &robot, &info(), LogOptions::default()).unwrap();
    for k in 0..total {
        let mut r = recs[(k % 2000) as usize];
        r.tick = k;
        r.t = k as f64 * 1e-4;
        log.log(&r).unwrap();
    }
    let dropped = log.dropped();
    log.finish(None).unwrap();
    let back = read_log(&p2).unwrap();
    assert_eq!(back.records.len() as u64, total - dropped);
    for r in &back.records {
        assert_eq!(r.q, recs[(r.tick % 2000) as usize].q, "tick {}", r.tick);
    }
}
