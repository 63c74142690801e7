//! The `zfd` command line: the README's main job, JSON output, bad input,
//! byte-identical logs for a seed, the real-time mode.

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
    ] {
        let out = zfd(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("zfd: error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
    assert!(!std::path::Path::new("/nonexistent/dir/x.mcap").exists());
}

#[test]
fn same_seed_same_log_bytes() {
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
    assert_eq!(ba, bb, "same seed, different bytes");
    assert_ne!(ba, bc, "different seed with noise, same bytes");
}

#[test]
fn scenarios_and_model_commands() {
    let out = zfd(&["scenarios"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 7);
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
        assert_eq!(ch.message_encoding, "json", "{}", ch.topic);
        per_topic.insert(ch.topic.clone(), (schema, n));
    }
    let per_tick = (0.5 * 10_000.0 / 4.0) as u64; // 1250
    for topic in [
        "/joint_states",
        "/joint_estimate",
        "/compensator",
        "/motors",
        "/operator",
    ] {
        assert_eq!(per_topic[topic].1, per_tick, "{topic}");
    }
    assert_eq!(
        per_topic["/tf"],
        ("foxglove.FrameTransform".to_string(), per_tick * 6)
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
