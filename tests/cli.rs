//! The `zfd` command line: the README's main job, JSON output, bad input,
//! the same log for a seed, the real-time mode, `--out`'s checks.

use std::process::Command;

fn zfd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .expect("runs")
}

#[test]
fn simulate_json_has_the_documented_keys() {
    let out = zfd(&[
        "simulate",
        "--scenario",
        "drag-j2",
        "--duration",
        "3",
        "--json",
        "--seed",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    for key in [
        "scenario",
        "mode",
        "duration_s",
        "reached_target",
        "stopped_by",
        "missed_because",
        "effort_rms",
        "effort_peak",
        "final_q",
        "max_hold_error",
        "drift_speed",
        "drift_displacement",
        "runaway",
        "safety_events",
        "saturations",
        "deadline_misses",
        "ticks",
        "wall_time_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["scenario"], "drag-j2");
    assert_eq!(v["mode"], "full");
    assert_eq!(v["ticks"], 30000);
    assert_eq!(v["final_q"].as_array().unwrap().len(), 6);
}

#[test]
fn the_main_job_runs_with_no_options() {
    let out = zfd(&["simulate"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("drag-j2 in full mode") && text.contains("reached target        yes"),
        "{text}"
    );
}

#[test]
fn bad_input_gives_one_line_and_exit_2() {
    let dir = std::env::temp_dir().join(format!("zfd-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"name\": \"x\", \"oops\": 1}").unwrap();
    let bad = bad.to_string_lossy().to_string();
    for args in [
        vec!["simulate", "--scenario", "nope"],
        vec!["simulate", "--duration", "-1"],
        vec!["simulate", "--duration", "abc"],
        vec!["simulate", "--coulomb-gain", "x"],
        vec!["simulate", "--mode", "sideways"],
        vec!["simulate", "--robot", "/nonexistent/arm.urdf"],
        vec!["simulate", "--robot", bad.as_str()],
        vec!["simulate", "--decimate", "0"],
        vec![
            "simulate",
            "--duration",
            "0.1",
            "--out",
            "/nonexistent/dir/x.mcap",
        ],
        vec!["model", "show", "--robot", "arm.txt"],
        vec!["frobnicate"],
        vec!["simulate", "--startup-amplitude", "0.5"],
        vec!["simulate", "--startup-comp", "--startup-amplitude", "4"],
        vec!["simulate", "--hand-inertia", "-0.3"],
        vec!["simulate", "--hand-inertia", "nan"],
        vec!["simulate", "--scenario", "hold", "--hand-inertia", "0.3"],
        vec![
            "simulate",
            "--scenario",
            "cartesian-drag",
            "--hand-inertia",
            "0.3",
        ],
    ] {
        let out = zfd(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("zfd: error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
    assert!(!std::path::Path::new("/nonexistent/dir/x.mcap").exists());
    // a missing argument is named on that one line (clap puts it on the next)
    let out = zfd(&["simulate", "--startup-amplitude", "0.5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not provided: --startup-comp (see zfd --help)"),
        "{err}"
    );
}

/// The records of a log that a seed decides, as text: every record but the
/// summary section's indexes and offsets (they move with the metadata's
/// length), with the `zfd.summary` metadata's wall-clock figures (the wall
/// time, the real-time factor, the jitter statistics) taken out.
fn seeded_records(bytes: &[u8]) -> Vec<String> {
    let mut out = Vec::new();
    for r in mcap::read::LinearReader::new(bytes).unwrap() {
        match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "zfd.summary" => {
                let mut v: serde_json::Value = serde_json::from_str(&m.metadata["json"]).unwrap();
                let o = v.as_object_mut().unwrap();
                for k in ["wall_time_s", "realtime_factor", "realtime"] {
                    o.remove(k);
                }
                out.push(format!("summary {v}"));
            }
            mcap::records::Record::MetadataIndex(_)
            | mcap::records::Record::SummaryOffset(_)
            | mcap::records::Record::ChunkIndex(_)
            | mcap::records::Record::MessageIndex(_)
            | mcap::records::Record::AttachmentIndex(_)
            | mcap::records::Record::DataEnd(_)
            | mcap::records::Record::Footer(_) => {}
            r => out.push(format!("{r:?}")),
        }
    }
    out
}

/// The same seed gives the same log: the same messages, schemas, channels,
/// attachment and statistics, and the same metadata but for the wall-clock
/// figures (which the log records as measured); another seed another log.
#[test]
fn same_seed_same_log() {
    let dir = std::env::temp_dir().join(format!("zfd-seed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    let c = dir.join("c.mcap");
    for (p, seed) in [(&a, "5"), (&b, "5"), (&c, "6")] {
        let out = zfd(&[
            "simulate",
            "--scenario",
            "drag-j2",
            "--duration",
            "0.3",
            "--seed",
            seed,
            "--decimate",
            "5",
            "--log-start",
            "2026-01-01T00:00:00Z",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (ba, bb, bc) = (
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        std::fs::read(&c).unwrap(),
    );
    assert!(ba.len() > 1000);
    let (ra, rb, rc) = (
        seeded_records(&ba),
        seeded_records(&bb),
        seeded_records(&bc),
    );
    assert!(ra.len() > 10, "{} records", ra.len());
    assert!(ra.iter().any(|r| r.starts_with("summary ")));
    assert_eq!(ra, rb, "same seed, different records");
    assert_ne!(ra, rc, "different seed with noise, same records");
}

/// The log's `zfd.summary` metadata is the summary the CLI printed: the
/// wall time and the real-time factor as measured (not 0), and in
/// `--realtime` runs the jitter statistics.
#[test]
fn log_summary_has_the_measured_wall_clock_figures() {
    let dir = std::env::temp_dir().join(format!("zfd-wall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for realtime in [false, true] {
        let path = dir.join(format!("run-{realtime}.mcap"));
        let mut args = vec![
            "simulate",
            "--scenario",
            "hold",
            "--duration",
            "0.2",
            "--json",
            "--out",
            path.to_str().unwrap(),
        ];
        if realtime {
            args.push("--realtime");
        }
        let out = zfd(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("summary section");
        let index = summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "zfd.summary")
            .expect("zfd.summary metadata");
        let meta = mcap::read::metadata(&bytes, index).unwrap();
        let logged: serde_json::Value = serde_json::from_str(&meta.metadata["json"]).unwrap();
        for key in ["wall_time_s", "realtime_factor"] {
            let v = logged[key].as_f64().unwrap();
            assert!(v > 0.0 && v.is_finite(), "{key} = {v}");
        }
        if realtime {
            assert!(
                logged["realtime"]["period_jitter_us"].is_array(),
                "{logged}"
            );
            // paced to the wall clock: about 1x real time
            let f = logged["realtime_factor"].as_f64().unwrap();
            assert!(f < 1.5, "realtime_factor {f}");
        }
        assert_eq!(logged, printed, "the log's summary is the printed one");
    }
}

#[test]
fn scenarios_and_model_commands() {
    let out = zfd(&["scenarios"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), zfd::ScenarioKind::ALL.len());
    let out = zfd(&["model", "show"]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("joint6"));
    let out = zfd(&["model", "export-urdf"]);
    assert!(out.status.success());
    let robot = zfd_core::Robot::from_urdf_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert_eq!(robot.dof(), 6);
    let out = zfd(&["simulate", "--help"]);
    assert!(
        out.status.success() && String::from_utf8_lossy(&out.stdout).contains("--coulomb-gain")
    );
}

/// `--realtime` for 1 s completes and reports its jitter statistics (their
/// values depend on the machine: nothing is asserted about them).
#[test]
fn realtime_mode_reports_jitter() {
    let out = zfd(&[
        "simulate",
        "--scenario",
        "hold",
        "--duration",
        "1",
        "--realtime",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rt = &v["realtime"];
    assert_eq!(rt["compute_us"].as_array().unwrap().len(), 4);
    assert_eq!(rt["period_jitter_us"].as_array().unwrap().len(), 4);
    assert!(rt["sched_fifo"].is_boolean() && rt["memory_locked"].is_boolean());
    assert!(v["wall_time_s"].as_f64().unwrap() >= 0.9);
    // a refusal says why and how to grant it
    for (got, why) in [
        ("sched_fifo", "sched_fifo_refused"),
        ("memory_locked", "memory_lock_refused"),
    ] {
        if rt[got] == false {
            let text = rt[why].as_str().unwrap_or_default();
            assert!(
                text.contains("ulimit") && text.contains("setcap"),
                "{why}: {text}"
            );
        } else {
            assert!(rt.get(why).is_none());
        }
    }
}

/// The printed jitter histogram: a few rows with distinct labels (half
/// decades), and a line saying why for each real-time request refused.
#[test]
fn realtime_histogram_rows_are_distinct() {
    let out = zfd(&[
        "simulate",
        "--scenario",
        "hold",
        "--duration",
        "0.3",
        "--realtime",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.contains("period jitter histogram"))
        .skip(1)
        .take_while(|l| l.starts_with("    ") && l.contains(" us "))
        .collect();
    assert!(!rows.is_empty() && rows.len() <= 14, "{text}");
    let labels: Vec<&str> = rows
        .iter()
        .map(|r| r.split(" us ").next().unwrap().trim())
        .collect();
    let mut distinct = labels.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), labels.len(), "{text}");
    if text.contains("SCHED_FIFO no") {
        assert!(text.contains("SCHED_FIFO refused: "), "{text}");
    }
    if text.contains("memory locked no") {
        assert!(text.contains("memory locking refused: "), "{text}");
    }
}

/// A log written by the CLI reads back with the `mcap` crate: the expected
/// channels and schemas, and duration x rate / decimation messages on every
/// per-tick channel (x the link frames on /tf).
#[test]
fn cli_log_has_the_expected_channels_and_counts() {
    let dir = std::env::temp_dir().join(format!("zfd-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let out = zfd(&[
        "simulate",
        "--scenario",
        "drag-j2",
        "--duration",
        "0.5",
        "--decimate",
        "4",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let stats = summary.stats.as_ref().expect("statistics");
    let mut per_topic = std::collections::BTreeMap::new();
    for (id, ch) in &summary.channels {
        let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
        let schema = ch
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        assert_eq!(ch.message_encoding, "protobuf", "{}", ch.topic);
        per_topic.insert(ch.topic.clone(), (schema, n));
    }
    let per_tick = (0.5 * 10_000.0 / 4.0) as u64; // 1250
    assert_eq!(
        per_topic["/joint_states"],
        ("foxglove.JointStates".to_string(), per_tick)
    );
    // the defaults at a logged rate of 2.5 kHz: zfd's channels every 3rd
    // logged tick (833 Hz, the highest up to 1 kHz that divides 2.5 kHz),
    // /tf every 25th (100 Hz)
    for topic in ["/joint_estimate", "/compensator", "/motors", "/operator"] {
        assert_eq!(per_topic[topic].1, per_tick.div_ceil(3), "{topic}");
    }
    assert_eq!(
        per_topic["/tf"],
        ("foxglove.FrameTransforms".to_string(), per_tick / 25)
    );
    assert_eq!(per_topic["/robot_description"].1, 1);
    assert!(
        !summary.attachment_indexes.is_empty(),
        "the URDF is attached"
    );
    // and our own reader gives the records back
    let run = zfd::read_log(&path).unwrap();
    assert_eq!(run.records.len() as u64, per_tick);
    assert_eq!(run.joint_names.len(), 6);
    assert!(run
        .summary_json
        .unwrap()
        .contains("\"scenario\":\"drag-j2\""));
}

/// `--out` must name an MCAP file (`.mcap`, any case) in a directory that
/// exists; both are refused before the run, in one line under the user's
/// path, and nothing is written.
#[test]
fn out_must_be_an_mcap_name_in_an_existing_directory() {
    let dir = std::env::temp_dir().join(format!("zfd-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let txt = dir.join("run.txt");
    let missing = dir.join("no-such-dir").join("x.mcap");
    let cases = [
        (txt.clone(), "must end in .mcap (e.g. run.mcap)"),
        (dir.join("run"), "must end in .mcap (e.g. run.mcap)"),
        (missing.clone(), "does not exist"),
    ];
    for (path, why) in &cases {
        let p = path.to_str().unwrap();
        let out = zfd(&["simulate", "--duration", "0.1", "--out", p]);
        assert_eq!(out.status.code(), Some(2), "{p}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with(&format!("zfd: error: --out {p}: ")) && err.contains(why),
            "{err}"
        );
        assert!(!err.contains(".partial"), "{err}");
        assert!(out.stdout.is_empty());
    }
    assert!(!txt.exists() && !dir.join("run.txt.partial").exists());
    assert!(!missing.parent().unwrap().exists());
    // an upper-case extension is an MCAP name too
    let upper = dir.join("RUN.MCAP");
    let out = zfd(&[
        "simulate",
        "--duration",
        "0.05",
        "--out",
        upper.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(upper.exists());
}

/// `zfd feel` (issue 17, item 4): the table of a run's feel, its JSON, on
/// the paper arm and the UR10, with start-up compensation on; a scenario
/// without a hand says so; bad options are refused as `simulate` refuses
/// them.
#[test]
fn feel_prints_the_efforts_and_the_apparent_inertia_and_damping() {
    let out = zfd(&["feel", "--startup-comp"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "start-up compensation on",
        "start-up effort",
        "effort            rms",
        "apparent inertia",
        "2 (joint2)",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }
    let out = zfd(&[
        "feel",
        "--robot",
        "tests/data/ur10_robot.urdf",
        "--drives",
        "tests/data/ur10.drives.json",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let m = v["apparent_inertia"].as_array().unwrap();
    // the UR10's shoulder lift is dragged: fitted, positive; the others null
    assert!(m[1].as_f64().unwrap() > 0.0, "{v}");
    assert!(m[0].is_null() && m[2].is_null(), "{v}");
    assert!(v["startup_effort"].as_f64().unwrap() > 0.0);
    assert_eq!(v["startup_comp"], false);
    assert_eq!(v["interrupted"], false);
    let out = zfd(&["feel", "--scenario", "hold"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("no hand touches the arm"));
    let out = zfd(&["feel", "--mode", "bogus"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
}
