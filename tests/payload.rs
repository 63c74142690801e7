//! Payload and tool (issue 16, item 1): `zfd calibrate payload` identifies
//! the mass within 3 % and the centre of mass within 5 mm over 5 seeds with
//! the default sensor noise, on the paper arm and the UR10; the identified
//! tool makes `drag-release` with the payload reach its target and hold
//! within 1e-3 rad; bad payloads and tool files are refused with one line
//! and exit 2; no payload (or 0 kg) leaves every output as it was;
//! `--inertia` identifies the inertia's diagonal within 20 % (or 0.002
//! kg*m^2) on the paper arm, seeds 0 and 1.

use std::path::{Path, PathBuf};
use std::process::Command;

use zfd::{identify_payload, run, PayloadOptions, ScenarioKind, SimConfig, SimOptions, Summary};
use zfd_core::{gravity_torque, DrivesFile, Payload, Robot, Workspace};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn ur10() -> Robot {
    let r = Robot::from_urdf_file(data("ur10_robot.urdf")).unwrap();
    r.with_drives_file(&DrivesFile::from_file(data("ur10.drives.json")).unwrap())
        .unwrap()
}

fn zfd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .unwrap()
}

/// The goal: mass within 3 %, COM within 5 mm, on 5 seeds. Prints the
/// figures (`cargo test --release --test payload -- --nocapture`).
fn check_accuracy(label: &str, robot: &Robot, payload: Payload) {
    for seed in 0..5 {
        let opts = PayloadOptions {
            payload,
            seed,
            ..PayloadOptions::default()
        };
        let id = identify_payload(robot, &opts).unwrap();
        let dm = (id.mass - payload.mass) / payload.mass;
        let dc: f64 = (0..3)
            .map(|i| (id.com[i] - payload.com[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        eprintln!(
            "{label} {}@{:?} seed {seed}: mass {:.5} kg ({:+.3} %, std {:.5}), com {:?} (error {:.3} mm, std {:?} mm)",
            payload.mass,
            payload.com,
            id.mass,
            100.0 * dm,
            id.mass_std,
            id.com.map(|x| (x * 1e5).round() / 1e5),
            dc * 1e3,
            id.com_std.map(|x| (x * 1e6).round() / 1e3),
        );
        assert!(dm.abs() < 0.03, "{label} seed {seed}: mass {}", id.mass);
        assert!(dc < 5e-3, "{label} seed {seed}: com {:?}", id.com);
        assert!(id.inertia.is_none() && id.inertia_std.is_none());
        assert!(id.mass_std > 0.0 && id.mass_std.is_finite());
        assert!(id.com_std.iter().all(|s| *s > 0.0 && s.is_finite()));
    }
}

fn centred() -> Payload {
    Payload::point(2.0, [0.0, 0.0, 0.05]).unwrap()
}

fn offset() -> Payload {
    Payload::point(1.5, [0.03, -0.02, 0.08]).unwrap()
}

#[test]
fn paper_arm_centred_payload_within_3_percent_and_5_mm() {
    check_accuracy("paper-arm", &Robot::paper_arm(), centred());
}

#[test]
fn paper_arm_offset_payload_within_3_percent_and_5_mm() {
    check_accuracy("paper-arm", &Robot::paper_arm(), offset());
}

#[test]
fn ur10_centred_payload_within_3_percent_and_5_mm() {
    check_accuracy("ur10", &ur10(), centred());
}

#[test]
fn ur10_offset_payload_within_3_percent_and_5_mm() {
    check_accuracy("ur10", &ur10(), offset());
}

fn drag_release(payload: Payload, tool: Payload) -> Summary {
    let mut cfg = SimConfig::new(ScenarioKind::DragRelease);
    cfg.mismatch.payload = payload;
    cfg.tool = tool;
    run(&cfg, None, None).unwrap().summary
}

/// The CLI's round trip: `calibrate payload --out`, then `simulate --tool`.
#[test]
fn drag_release_with_the_identified_tool_reaches_and_holds() {
    let dir = tempfile::tempdir().unwrap();
    let tool = dir.path().join("identified.json");
    let tool = tool.to_str().unwrap();
    let out = zfd(&[
        "calibrate",
        "payload",
        "--payload",
        "2.0@0,0,0.05",
        "--out",
        tool,
    ]);
    assert!(out.status.success(), "{out:?}");
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "simulate",
            "--scenario",
            "drag-release",
            "--payload",
            "2.0@0,0,0.05",
            "--json",
        ];
        args.extend_from_slice(extra);
        let out = zfd(&args);
        assert!(out.status.success(), "{out:?}");
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let with = run(&["--tool", tool]);
    eprintln!(
        "drag-release --payload 2.0@0,0,0.05 --tool identified.json: reached {}, drift speed {}, displacement {}",
        with["reached_target"], with["drift_speed"], with["drift_displacement"]
    );
    assert_eq!(with["reached_target"], true, "{with}");
    assert!(
        with["drift_displacement"].as_f64().unwrap() < 1e-3,
        "{with}"
    );
    // without the tool: only recorded (fall detection is another item)
    let without = run(&[]);
    eprintln!(
        "drag-release --payload 2.0@0,0,0.05 without --tool: reached {}, drift speed {}, displacement {}, safety events {}",
        without["reached_target"],
        without["drift_speed"],
        without["drift_displacement"],
        without["safety_events"]
    );
}

#[test]
fn a_tool_equal_to_the_payload_is_no_mismatch() {
    // the controller's model with the tool is the true arm: the drift is
    // what it is without any payload
    let p = centred();
    let s = drag_release(p, p);
    assert!(s.reached_target, "{s:?}");
    assert!(s.drift_displacement.unwrap() < 1e-4, "{s:?}");
}

fn same_but_wall_clock(a: &Summary, b: &Summary) {
    let mut a = a.clone();
    let mut b = b.clone();
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    a.realtime_factor = 0.0;
    b.realtime_factor = 0.0;
    assert_eq!(a, b);
}

#[test]
fn no_payload_or_zero_kg_changes_nothing() {
    let base = drag_release(Payload::default(), Payload::default());
    let zero = Payload::point(0.0, [0.1, 0.2, 0.3]).unwrap();
    same_but_wall_clock(&base, &drag_release(zero, zero));
    // the model itself, bit for bit
    let r = Robot::paper_arm();
    let z = r.with_payload(&zero).unwrap();
    let q = [0.3, 0.6, -0.9, 0.3, 1.2, 0.4];
    let g = |r: &Robot| {
        gravity_torque(r, &mut Workspace::new(r), &q)
            .unwrap()
            .clone()
    };
    assert_eq!(g(&r), g(&z));
    assert_eq!(r.body_inertials(), z.body_inertials());
    // and the options written into a log
    let opts = SimOptions::default();
    let cfg = opts.to_config(Robot::paper_arm()).unwrap();
    let with_zero = SimOptions {
        payload: Some(zero),
        tool: Some(zero),
        ..SimOptions::default()
    };
    assert_eq!(
        opts.options_json(&cfg, "paper-arm"),
        with_zero.options_json(&cfg, "paper-arm")
    );
}

#[test]
fn with_payload_combines_by_the_parallel_axis_theorem() {
    let r = Robot::paper_arm();
    let p = Payload::new(1.0, [0.0, 0.0, 0.1], [0.01, 0.0, 0.0, 0.02, 0.0, 0.03]).unwrap();
    let loaded = r.with_payload(&p).unwrap();
    let (a, b) = (r.body_inertials()[5], loaded.body_inertials()[5]);
    assert!((b.mass - a.mass - 1.0).abs() < 1e-12);
    let h = a.first_moment() + nalgebra::Vector3::new(0.0, 0.0, 0.1);
    assert!((b.first_moment() - h).norm() < 1e-12);
    // about the flange origin the inertias add, the payload's shifted by m d^2
    let i = a.inertia_about_origin()
        + nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(0.02, 0.03, 0.03));
    assert!((b.inertia_about_origin() - i).amax() < 1e-12);
    assert!((r.total_mass() + 1.0 - loaded.total_mass()).abs() < 1e-12);
}

fn refused(args: &[&str], needle: &str) {
    let out = zfd(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("zfd: error: "), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err} lacks {needle}");
    assert!(out.stdout.is_empty(), "{args:?}");
}

#[test]
fn hostile_payloads_and_tool_files_are_refused_with_one_line() {
    for (p, needle) in [
        ("2.0", "separated by @"),
        ("2@1,2", "needs 3 numbers"),
        ("-1@0,0,0", "negative"),
        ("nan@0,0,0", "not finite"),
        ("1@0,0,inf", "not finite"),
        ("1e9@0,0,0", "more than"),
        ("1@0,0,0@-1,0,0,1,0,1", "positive semi-definite"),
        ("1@0,0,0@1,0,0,1,0,5", "triangle"),
    ] {
        refused(&["simulate", "--payload", p], needle);
        refused(&["calibrate", "payload", "--payload", p], needle);
    }
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let missing = dir.path().join("missing.json");
    let cases = [
        (missing.to_str().unwrap().to_string(), "--tool"),
        (file("bad.json", "{not json"), "tool file"),
        (
            file("nomass.json", r#"{"com": [0, 0, 0]}"#),
            "missing field `mass`",
        ),
        (file("nocom.json", r#"{"mass": 1}"#), "missing field `com`"),
        (
            file("neg.json", r#"{"mass": -2, "com": [0, 0, 0]}"#),
            "negative",
        ),
        (
            file(
                "extra.json",
                r#"{"mass": 1, "com": [0, 0, 0], "inertai": null}"#,
            ),
            "unknown field",
        ),
    ];
    for (path, needle) in &cases {
        refused(&["simulate", "--tool", path], needle);
        refused(&["calibrate", "payload", "--tool", path], needle);
    }
    refused(&["calibrate", "payload", "--poses", "2"], "poses");
}

#[test]
fn the_json_has_the_documented_keys() {
    let out = zfd(&[
        "calibrate",
        "payload",
        "--payload",
        "1.0@0,0,0.1",
        "--poses",
        "4",
        "--ideal-sensors",
        "--json",
    ]);
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["mass", "com", "mass_std", "com_std"] {
        assert!(!v[k].is_null(), "{k}: {v}");
    }
    assert_eq!(v["com"].as_array().unwrap().len(), 3);
    assert_eq!(v["com_std"].as_array().unwrap().len(), 3);
    // not identified: null, not 0
    assert!(v["inertia"].is_null() && v["inertia_std"].is_null(), "{v}");
    assert_eq!(v["identification"]["poses"].as_array().unwrap().len(), 4);
}

/// `--log` records the wizard's run; `--from` identifies from it, within
/// the goals and close to the live run's result.
#[test]
fn from_the_wizards_log_within_3_percent_and_5_mm() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("w.mcap");
    let log = log.to_str().unwrap();
    let json = |args: &[&str]| -> serde_json::Value {
        let out = zfd(args);
        assert!(out.status.success(), "{args:?}: {out:?}");
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let live = json(&[
        "calibrate",
        "payload",
        "--payload",
        "2.0@0,0,0.05",
        "--log",
        log,
        "--json",
    ]);
    let from = json(&["calibrate", "payload", "--from", log, "--json"]);
    let com = |v: &serde_json::Value| -> [f64; 3] {
        core::array::from_fn(|i| v["com"][i].as_f64().unwrap())
    };
    let dist = |a: [f64; 3], b: [f64; 3]| -> f64 {
        (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
    };
    let (m_live, m_from) = (
        live["mass"].as_f64().unwrap(),
        from["mass"].as_f64().unwrap(),
    );
    eprintln!(
        "live: mass {m_live:.5} kg, com {:?}; from the log: mass {m_from:.5} kg, com {:?}",
        com(&live),
        com(&from)
    );
    assert!((m_from - 2.0).abs() < 0.03 * 2.0, "mass {m_from}");
    assert!(dist(com(&from), [0.0, 0.0, 0.05]) < 5e-3, "{from}");
    assert!(
        (m_from - m_live).abs() < 0.002 * 2.0,
        "{m_from} vs {m_live}"
    );
    assert!(dist(com(&from), com(&live)) < 0.5e-3, "{from} vs {live}");
    assert_eq!(from["identification"]["method"], "wizard-log");
    assert_eq!(live["identification"]["method"], "wizard");
    assert_eq!(
        from["identification"]["poses"],
        live["identification"]["poses"]
    );
    assert_eq!(
        from["identification"]["joints"],
        live["identification"]["joints"]
    );
    assert!(from["mass_std"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_log_that_is_not_a_wizards_or_no_file_is_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("hold.mcap");
    let sim = sim.to_str().unwrap();
    let out = zfd(&[
        "simulate",
        "--scenario",
        "hold",
        "--duration",
        "0.1",
        "--out",
        sim,
    ]);
    assert!(out.status.success(), "{out:?}");
    refused(
        &["calibrate", "payload", "--from", sim],
        "not a payload wizard log",
    );
    let missing = dir.path().join("missing.mcap");
    refused(
        &["calibrate", "payload", "--from", missing.to_str().unwrap()],
        "missing.mcap",
    );
    refused(
        &["calibrate", "payload", "--log", "w.txt"],
        "must end in .mcap",
    );
}

/// `--inertia`: a payload with real inertia on the paper arm, default
/// noise: the identified diagonal within 20 % or 0.002 kg*m^2 (the larger),
/// the mass and COM still within 3 % and 5 mm. Prints the figures.
#[test]
fn paper_arm_inertia_diagonal_within_20_percent() {
    let payload: Payload = "2.0@0,0,0.05@0.01,0,0,0.01,0,0.005".parse().unwrap();
    assert_eq!(payload.inertia, [0.01, 0.0, 0.0, 0.01, 0.0, 0.005]);
    let robot = Robot::paper_arm();
    for seed in 0..2 {
        let opts = PayloadOptions {
            payload,
            seed,
            inertia: true,
            ..PayloadOptions::default()
        };
        let id = identify_payload(&robot, &opts).unwrap();
        let inertia = id.inertia.unwrap();
        let std = id.inertia_std.unwrap();
        let exc = id.identification.excitation.as_ref().unwrap();
        eprintln!(
            "paper-arm inertia seed {seed}: mass {:.4} kg, com {:?}, inertia {:?} (truth {:?}), std {:?}, residual rms {:?} N*m, dynamic mass {:.4} kg, m c {:?}",
            id.mass,
            id.com.map(|x| (x * 1e5).round() / 1e5),
            inertia.map(|x| (x * 1e5).round() / 1e5),
            payload.inertia,
            std.map(|x| (x * 1e6).round() / 1e6),
            exc.residual_rms,
            exc.mass,
            exc.first_moment,
        );
        let dm = (id.mass - payload.mass) / payload.mass;
        let dc: f64 = (0..3)
            .map(|i| (id.com[i] - payload.com[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(dm.abs() < 0.03, "seed {seed}: mass {}", id.mass);
        assert!(dc < 5e-3, "seed {seed}: com {:?}", id.com);
        for i in [0, 3, 5] {
            let truth = payload.inertia[i];
            let tol = (0.2 * truth).max(0.002);
            assert!(
                (inertia[i] - truth).abs() <= tol,
                "seed {seed}: inertia[{i}] {} vs {truth}",
                inertia[i]
            );
        }
        assert!(std.iter().all(|s| *s > 0.0 && s.is_finite()));
    }
}

/// The CLI: `--inertia --out` writes the six numbers and their standard
/// errors, `--tool` reads them back; without `--inertia` both are `null`.
#[test]
fn cli_inertia_round_trip_and_null_without_it() {
    let dir = tempfile::tempdir().unwrap();
    let tool = dir.path().join("inertia.json");
    let tool = tool.to_str().unwrap();
    let payload = "2.0@0,0,0.05@0.01,0,0,0.01,0,0.005";
    let out = zfd(&[
        "calibrate",
        "payload",
        "--payload",
        payload,
        "--inertia",
        "--out",
        tool,
    ]);
    assert!(out.status.success(), "{out:?}");
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tool).unwrap()).unwrap();
    for key in ["inertia", "inertia_std"] {
        let v = js[key].as_array().unwrap();
        assert_eq!(v.len(), 6, "{key}");
        assert!(v.iter().all(|x| x.as_f64().unwrap().is_finite()), "{key}");
    }
    let read = zfd::load_tool(Path::new(tool)).unwrap();
    assert!((read.inertia[0] - 0.01).abs() < 0.002, "{:?}", read.inertia);
    let sim = zfd(&[
        "simulate",
        "--scenario",
        "drag-release",
        "--payload",
        payload,
        "--tool",
        tool,
        "--json",
    ]);
    assert!(sim.status.success(), "{sim:?}");
    let out = zfd(&[
        "calibrate",
        "payload",
        "--payload",
        "2.0@0,0,0.05",
        "--json",
    ]);
    assert!(out.status.success(), "{out:?}");
    let js: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(js["inertia"].is_null() && js["inertia_std"].is_null());
    assert!(js["identification"]["excitation"].is_null());
    let out = zfd(&["calibrate", "payload", "--from", "x.mcap", "--inertia"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
}

/// A wizard stopped part-way (Ctrl-C) leaves a log that holds the poses
/// measured before the stop. `--from` fits those alone and says so
/// (`complete` false, `poses_measured`, the time logged); stopped before a
/// pose was measured, it refuses in one line. (A pose with one of its two
/// passes, or none, used to enter the fit as zeros: a biased pose, and
/// standard errors too small.)
#[test]
fn a_wizard_log_cut_short_is_fitted_from_its_measured_poses_and_says_so() {
    let dir = std::env::temp_dir().join(format!("zfd-payload-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let robot = Robot::paper_arm();
    // the wizard with its log, stopped once the log has grown past
    // `after_bytes` (or at once, 0), whatever the machine's speed
    let stopped = |name: &str, after_bytes: u64| -> String {
        let path = dir.join(name);
        let stop = zfd::StopFlag::new();
        let opts = PayloadOptions {
            payload: Payload::point(2.0, [0.0, 0.0, 0.05]).unwrap(),
            log: Some(path.clone()),
            stop: Some(stop.clone()),
            ..PayloadOptions::default()
        };
        // the log grows as FILE.partial, renamed when finished
        let watch = dir.join(format!("{name}.partial"));
        let watcher = std::thread::spawn(move || loop {
            if after_bytes == 0 || std::fs::metadata(&watch).is_ok_and(|m| m.len() > after_bytes) {
                stop.request();
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        });
        let r = identify_payload(&robot, &opts);
        watcher.join().unwrap();
        assert!(
            matches!(r, Err(zfd::CalibError::Interrupted { .. })),
            "{r:?}"
        );
        path.to_str().unwrap().to_string()
    };
    // after its first 4 MB chunk, about 17 s into the 67 s wizard: 2 or 3
    // of the 8 poses measured
    let part = stopped("part.mcap", 4_000_000);
    let out = zfd(&["calibrate", "payload", "--from", &part, "--json"]);
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let id = &v["identification"];
    assert_eq!(id["complete"], false, "{v}");
    let measured = id["poses_measured"].as_u64().unwrap();
    assert!((2..8).contains(&measured), "{v}");
    assert!(id["duration_s"].as_f64().unwrap() < 40.0, "{v}");
    let mass = v["mass"].as_f64().unwrap();
    assert!((mass - 2.0).abs() < 0.03 * 2.0, "{v}");
    let text = zfd(&["calibrate", "payload", "--from", &part]);
    let head = String::from_utf8_lossy(&text.stdout);
    assert!(
        head.contains("cut short") && head.contains(" of its 8 poses"),
        "{head}"
    );
    // at once: nothing measured
    let early = stopped("early.mcap", 0);
    let out = zfd(&["calibrate", "payload", "--from", &early]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("cut short") && err.contains("run the wizard again"),
        "{err}"
    );
    // a complete log says it is
    let full = zfd(&[
        "calibrate",
        "payload",
        "--log",
        dir.join("full.mcap").to_str().unwrap(),
        "--json",
    ]);
    assert!(full.status.success());
    let v: serde_json::Value = serde_json::from_slice(&full.stdout).unwrap();
    assert_eq!(v["identification"]["complete"], true);
    assert_eq!(v["identification"]["poses_measured"], 8);
    std::fs::remove_dir_all(&dir).ok();
}
