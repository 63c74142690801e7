//! `zfd model export` and drive data in the CLI: exports that round-trip
//! (simulating the exported file gives the same summary), `--drives FILE`
//! and `--drives auto`, placeholder drives refused with one line.
//!
//! The round trips go through both exports: the JSON model file, and the
//! URDF (transmissions, `drake:rotor_inertia`, `<dynamics>` friction, and
//! zfd's own `<zfd:motor>` for the motors no URDF convention carries).

use std::path::PathBuf;
use std::process::{Command, Output};

fn zfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .expect("runs")
}

fn data(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zfd-model-export-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The one-line error of a refused command (exit 2).
fn refused(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("zfd: error: "), "{err}");
    err
}

/// The `--json` summary without its wall-clock fields.
fn summary(robot_args: &[&str], scenario: &str, duration: &str) -> serde_json::Value {
    let mut args = vec![
        "simulate",
        "--scenario",
        scenario,
        "--duration",
        duration,
        "--json",
    ];
    args.extend_from_slice(robot_args);
    let mut v: serde_json::Value = serde_json::from_str(&ok(&zfd(&args))).unwrap();
    let m = v.as_object_mut().unwrap();
    for k in ["wall_time_s", "realtime_factor", "realtime"] {
        m.remove(k);
    }
    v
}

fn export_json(robot_args: &[&str], name: &str) -> String {
    export_as("json", robot_args, name)
}

fn export_as(format: &str, robot_args: &[&str], name: &str) -> String {
    let out = tmp(name);
    let o = out.to_str().unwrap().to_string();
    let mut args = vec!["model", "export", "--format", format, "--out", &o];
    args.extend_from_slice(robot_args);
    let text = ok(&zfd(&args));
    assert!(
        text.contains(&o) && text.contains(format) && text.contains("moving joints"),
        "{text}"
    );
    o
}

/// Simulating a URDF export gives the original's summary: the paper arm
/// (its MDH model, motors A and B), the UR10 with its drives file, and the
/// auto-sized UR5 with a locked wrist.
#[test]
fn urdf_exports_simulate_identically() {
    let ur10 = data("ur10_robot.urdf");
    let drives = data("ur10.drives.json");
    let ur5 = data("ur5_robot.urdf");
    let cases: [(&str, Vec<&str>); 3] = [
        ("paper.urdf", vec![]),
        ("ur10.urdf", vec!["--robot", &ur10, "--drives", &drives]),
        (
            "ur5-auto-locked.urdf",
            vec![
                "--robot",
                &ur5,
                "--drives",
                "auto",
                "--lock",
                "wrist_3_joint=0.5",
            ],
        ),
    ];
    for (name, orig) in &cases {
        let file = export_as("urdf", orig, name);
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.contains("<zfd:motor ") && text.contains("<transmission"),
            "{name}"
        );
        for scenario in ["drag-j2", "hold"] {
            assert_eq!(
                summary(orig, scenario, "0.5"),
                summary(&["--robot", &file], scenario, "0.5"),
                "{name} {scenario}"
            );
        }
    }
}

#[test]
fn paper_arm_json_export_simulates_identically() {
    let file = export_json(&[], "paper.json");
    // the exported paper arm is its model file, byte for byte (plus a newline)
    let written = std::fs::read_to_string(&file).unwrap();
    let again = zfd_core::Robot::from_json_str(&written).unwrap();
    assert_eq!(
        again.to_model_file(),
        zfd_core::Robot::paper_arm().to_model_file()
    );
    for scenario in ["drag-j2", "hold"] {
        assert_eq!(
            summary(&[], scenario, "0.6"),
            summary(&["--robot", &file], scenario, "0.6"),
            "{scenario}"
        );
    }
}

#[test]
fn urdf_robot_with_drives_exports_and_simulates_identically() {
    let ur10 = data("ur10_robot.urdf");
    let drives = data("ur10.drives.json");
    let orig = ["--robot", ur10.as_str(), "--drives", drives.as_str()];
    let file = export_json(&orig, "ur10.json");
    for scenario in ["drag-j2", "hold"] {
        assert_eq!(
            summary(&orig, scenario, "0.5"),
            summary(&["--robot", &file], scenario, "0.5"),
            "{scenario}"
        );
    }
    // auto-sized UR5 with a locked wrist: the same through the export
    let ur5 = data("ur5_robot.urdf");
    let orig = [
        "--robot",
        ur5.as_str(),
        "--drives",
        "auto",
        "--lock",
        "wrist_3_joint=0.5",
    ];
    let file = export_json(&orig, "ur5-auto-locked.json");
    assert_eq!(
        summary(&orig, "drag-j2", "0.5"),
        summary(&["--robot", &file], "drag-j2", "0.5")
    );
}

#[test]
fn placeholder_drives_are_refused_in_one_line() {
    let ur5 = data("ur5_robot.urdf");
    for scenario in ["hold", "drag-j2"] {
        let err = refused(&zfd(&["simulate", "--robot", &ur5, "--scenario", scenario]));
        assert!(
            err.contains("shoulder_pan_joint") && err.contains("--drives"),
            "{err}"
        );
    }
    // the export of a robot without motors stays refused (the stock UR5's
    // transmissions say r = 1 and name no motor)
    let file = export_json(&["--robot", &ur5], "ur5-placeholder.json");
    let err = refused(&zfd(&["simulate", "--robot", &file]));
    assert!(
        err.contains("no motor") && err.contains("r = 1") && err.contains("--drives"),
        "{err}"
    );
}

#[test]
fn drives_auto_prints_its_table_and_the_arm_holds() {
    let ur5 = data("ur5_robot.urdf");
    let out = zfd(&[
        "simulate",
        "--robot",
        &ur5,
        "--drives",
        "auto",
        "--scenario",
        "hold",
        "--json",
    ]);
    let stdout = ok(&out);
    let table = String::from_utf8_lossy(&out.stderr);
    assert!(table.contains("drives auto: 6 joint(s) sized"), "{table}");
    for j in ["shoulder_pan_joint", "wrist_3_joint", "T_rated"] {
        assert!(table.contains(j), "{table}");
    }
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout stays JSON");
    assert_eq!(v["saturations"], 0);
    assert!(v["max_hold_error"].as_f64().unwrap() < 1e-3, "{v}");
}

#[test]
fn drives_file_errors_are_one_line() {
    let ur5 = data("ur5_robot.urdf");
    let f = tmp("bad.drives.json");
    let fs = f.to_str().unwrap();
    for (text, needle) in [
        (r#"{"joints": {"elbow": {"gear_ratio": 101}}}"#, "\"elbow\""),
        (r#"{"joints": {"elbow_joint": {"gear": 101}}}"#, "`gear`"),
        (
            r#"{"joints": {"elbow_joint": {"gear_ratio": -1}}}"#,
            "gear ratio",
        ),
    ] {
        std::fs::write(&f, text).unwrap();
        let err = refused(&zfd(&["model", "show", "--robot", &ur5, "--drives", fs]));
        assert!(err.contains(needle) && err.contains("--drives"), "{err}");
    }
    let err = refused(&zfd(&["model", "show", "--drives", "/nonexistent/x.json"]));
    assert!(err.contains("/nonexistent/x.json"), "{err}");
    let err = refused(&zfd(&["model", "export"]));
    assert!(err.contains("--format"), "{err}");
}

#[test]
fn model_show_aligns_long_names_and_shows_sources() {
    let ur10 = data("ur10_robot.urdf");
    let drives = data("ur10.drives.json");
    let text = ok(&zfd(&[
        "model", "show", "--robot", &ur10, "--drives", &drives,
    ]));
    let lines: Vec<&str> = text.lines().skip(1).take(7).collect();
    let header = lines[0];
    assert!(
        header.contains("motor") && header.contains("drive from"),
        "{header}"
    );
    // every row's type column ends where the header's does
    let end = header.find("type").unwrap() + 4;
    for row in &lines[1..] {
        assert_eq!(&row[end - 8..end], "revolute", "{text}");
        assert!(row.ends_with("drives-file"), "{row}");
    }
    let m = header.find("motor").unwrap();
    assert_eq!(&lines[1][m..m + 4], "M330", "{text}");
    // the paper arm: its own drives
    let text = ok(&zfd(&["model", "show"]));
    assert!(text.lines().nth(2).unwrap().ends_with("model"), "{text}");
}

#[test]
fn export_urdf_alias_and_urdf_format() {
    let out = tmp("arm.urdf");
    let o = out.to_str().unwrap();
    let text = ok(&zfd(&["model", "export-urdf", "--out", o]));
    assert!(text.contains(o) && text.contains("urdf"), "{text}");
    let a = std::fs::read_to_string(&out).unwrap();
    let out2 = tmp("arm2.urdf");
    ok(&zfd(&["model", "export", "--out", out2.to_str().unwrap()]));
    assert_eq!(a, std::fs::read_to_string(&out2).unwrap());
    assert_eq!(zfd_core::Robot::from_urdf_str(&a).unwrap().dof(), 6);
    // without --out: the text on stdout, nothing else
    let stdout = ok(&zfd(&["model", "export", "--format", "json"]));
    zfd_core::Robot::from_json_str(&stdout).unwrap();
}
