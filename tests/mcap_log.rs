//! MCAP logging: file structure read with the `mcap` crate, round trip with
//! `read_log`, decimation, the drop-without-finish path, errors, determinism.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use zfd::{read_log, LogError, LogOptions, McapLogger, RunInfo, TickRecord, MAX_JOINTS};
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

#[test]
fn structure_read_with_the_mcap_crate() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("structure");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 1000);
    let log = McapLogger::create(&path, &robot, &info(), LogOptions::default()).unwrap();
    let frames: Vec<String> = log.tf_frames().iter().map(|s| s.to_string()).collect();
    drop(log);
    assert!(!frames.is_empty());
    let stats = write(&path, &robot, &recs, LogOptions::default());
    assert_eq!(stats.ticks_logged, 1000);
    let l = frames.len() as u64;
    assert_eq!(stats.messages, 1 + 1000 * (5 + l));
    assert!(!dir.join("run.mcap.partial").exists());
    let data = std::fs::read(&path).unwrap();
    assert_eq!(stats.bytes, data.len() as u64);

    let summary = mcap::Summary::read(&data).unwrap().expect("summary");
    let mut schemas = BTreeMap::new();
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "json", "{}", c.topic);
        let s = c.schema.as_ref().expect("schema");
        assert_eq!(s.encoding, "jsonschema", "{}", c.topic);
        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["type"], "object", "{}", c.topic);
        assert!(schema["properties"]["timestamp"].is_object() || c.topic == "/robot_description");
        schemas.insert(c.topic.clone(), s.name.clone());
    }
    let expect: BTreeMap<String, String> = [
        ("/joint_states", "zfd.JointStates"),
        ("/joint_estimate", "zfd.JointEstimate"),
        ("/compensator", "zfd.Compensator"),
        ("/motors", "zfd.Motors"),
        ("/operator", "zfd.Operator"),
        ("/tf", "foxglove.FrameTransform"),
        ("/robot_description", "zfd.RobotDescription"),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(schemas, expect);

    let c = counts(&data);
    for t in PER_TICK {
        assert_eq!(c[t], 1000, "{t}");
    }
    assert_eq!(c["/tf"], 1000 * l);
    assert_eq!(c["/robot_description"], 1);
    // Chunks are zstd-compressed.
    assert!(!summary.chunk_indexes.is_empty());
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, "zstd");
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
    assert_eq!(run["mode"], "full");
    assert_eq!(run["seed"], "42");
    assert_eq!(run["duration_s"], "0.1");
    assert_eq!(run["options_json"], "{\"decimate\":1}");
    assert_eq!(meta["zfd.summary"]["json"], "{\"max_tracking_error\":0.01}");

    // Every message is JSON; times, sequence numbers and content check out.
    let mut ws = Workspace::new(&robot);
    let mut seen = BTreeMap::<String, u64>::new();
    let mut child_frames = BTreeSet::new();
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value =
            serde_json::from_slice(&m.data).unwrap_or_else(|e| panic!("{}: {e}", m.channel.topic));
        let topic = m.channel.topic.as_str();
        *seen.entry(topic.into()).or_default() += 1;
        assert_eq!(m.log_time, m.publish_time);
        if topic == "/robot_description" {
            assert_eq!(m.log_time, 0);
            assert_eq!(v["data"].as_str().unwrap(), robot.to_urdf());
            continue;
        }
        let seq = m.sequence as usize;
        let rec = &recs[seq];
        let ns = (rec.t * 1e9).round() as u64;
        assert_eq!(m.log_time, ns);
        assert_eq!(v["timestamp"]["sec"].as_u64().unwrap(), ns / 1_000_000_000);
        assert_eq!(v["timestamp"]["nsec"].as_u64().unwrap(), ns % 1_000_000_000);
        match topic {
            "/joint_states" => {
                let names: Vec<&str> = v["name"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|s| s.as_str().unwrap())
                    .collect();
                assert_eq!(names, robot.joint_names());
                assert_eq!(v["position"].as_array().unwrap().len(), 6);
                assert_eq!(v["velocity"].as_array().unwrap().len(), 6);
                assert_eq!(v["effort"].as_array().unwrap().len(), 6);
            }
            "/tf" => {
                let child = v["child_frame_id"].as_str().unwrap();
                child_frames.insert(child.to_string());
                assert_eq!(
                    v["parent_frame_id"].as_str().unwrap(),
                    robot.frames()[robot.dof()].name
                );
                let q: Vec<f64> = ["x", "y", "z", "w"]
                    .iter()
                    .map(|k| v["rotation"][k].as_f64().unwrap())
                    .collect();
                let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-6); // f32 text
                                                    // Compare with FK (rotation through nalgebra's quaternion).
                let poses = fk(&robot, &mut ws, &rec.q[..6]).unwrap();
                let fi = robot.frame_index(child).unwrap();
                let p = &poses[fi];
                let tr = [
                    v["translation"]["x"].as_f64().unwrap(),
                    v["translation"]["y"].as_f64().unwrap(),
                    v["translation"]["z"].as_f64().unwrap(),
                ];
                for i in 0..3 {
                    assert!((tr[i] - p.translation[i]).abs() < 1e-6);
                }
                let uq = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[3], q[0], q[1], q[2],
                ));
                let r = uq.to_rotation_matrix();
                assert!((r.matrix() - p.rotation).amax() < 1e-6);
            }
            _ => assert!(PER_TICK.contains(&topic), "unexpected topic {topic}"),
        }
    }
    assert_eq!(seen["/tf"], 1000 * l);
    assert_eq!(child_frames.len(), frames.len());
}

#[test]
fn read_log_round_trips_exactly() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("roundtrip");
    let path = dir.join("run.mcap");
    let recs = synth(&robot, 1000);
    write(&path, &robot, &recs, LogOptions::default());
    let run = read_log(&path).unwrap();
    assert_eq!(run.joint_names, robot.joint_names());
    assert_eq!(run.records.len(), recs.len());
    for (a, b) in run.records.iter().zip(&recs) {
        assert_eq!(a, b, "tick {}", b.tick);
        // -0.0 keeps its sign.
        assert!(a.u_d[0].is_sign_negative());
    }
    assert_eq!(run.run["status"], "complete");
    assert_eq!(
        run.summary_json.as_deref(),
        Some("{\"max_tracking_error\":0.01}")
    );
    assert_eq!(run.urdf.as_deref(), Some(robot.to_urdf().as_str()));

    // Uncompressed files read the same.
    let path2 = dir.join("plain.mcap");
    write(
        &path2,
        &robot,
        &recs[..100],
        LogOptions {
            decimate: 1,
            compression: false,
        },
    );
    let plain = read_log(&path2).unwrap();
    assert_eq!(plain.records, recs[..100]);
    let data = std::fs::read(&path2).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression.is_empty()));
}

#[test]
fn non_finite_values_are_null() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("nonfinite");
    let path = dir.join("run.mcap");
    let mut recs = synth(&robot, 3);
    recs[1].qd[2] = f64::NAN;
    recs[1].u_q[0] = f64::INFINITY;
    recs[2].q[0] = f64::NAN; // FK fails: the poses are null
    recs[2].force_operator[1] = f64::NEG_INFINITY;
    write(&path, &robot, &recs, LogOptions::default());
    let data = std::fs::read(&path).unwrap();
    let mut nulls = 0;
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let text = std::str::from_utf8(&m.data).unwrap();
        serde_json::from_str::<serde_json::Value>(text).unwrap();
        nulls += text.matches("null").count();
    }
    let l = McapLogger::create(&dir.join("x.mcap"), &robot, &info(), LogOptions::default())
        .unwrap()
        .tf_frames()
        .len();
    assert_eq!(nulls, 4 + 7 * l);
    let back = read_log(&path).unwrap();
    assert!(back.records[1].qd[2].is_nan());
    assert!(back.records[1].u_q[0].is_nan());
    assert!(back.records[2].q[0].is_nan());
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
        ..Default::default()
    };
    let mut log = McapLogger::create(&path, &robot, &info(), opts).unwrap();
    let l = log.tf_frames().len() as u64;
    for r in &recs {
        log.log(r).unwrap();
    }
    let expected = 1000u64.div_ceil(7);
    assert_eq!(expected, 143);
    assert_eq!(log.ticks_logged(), expected);
    assert_eq!(log.messages_written(), 1 + expected * (5 + l));
    log.finish(None).unwrap();
    let data = std::fs::read(&path).unwrap();
    let c = counts(&data);
    for t in PER_TICK {
        assert_eq!(c[t], expected, "{t}");
    }
    assert_eq!(c["/tf"], expected * l);
    let back = read_log(&path).unwrap();
    let kept: Vec<TickRecord> = recs.iter().copied().step_by(7).collect();
    assert_eq!(back.records, kept);
    assert_eq!(back.summary_json, None);
    assert_eq!(back.run["decimate"], "7");
}

#[test]
fn drop_without_finish_leaves_a_readable_file() {
    let robot = Robot::paper_arm();
    let dir = tmp_dir("drop");
    let path = dir.join("run.mcap");
    let partial = dir.join("run.mcap.partial");
    let recs = synth(&robot, 250);
    let result = std::panic::catch_unwind(|| {
        let mut log = McapLogger::create(&path, &robot, &info(), LogOptions::default()).unwrap();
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
    write(&a, &robot, &recs, LogOptions::default());
    write(&b, &robot, &recs, LogOptions::default());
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
    let log = McapLogger::create(&path, &robot, &info(), LogOptions::default()).unwrap();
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
/// (A failure later, on the writer thread, is returned the same way by the
/// next `log` or by `finish`; the MCAP writer seeks, so a pipe cannot stand
/// in for a disk that fills up half-way.)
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
