//! Honest results (issue 16, item 6): a run a safety reaction stopped, or
//! whose drives saturated on more than 1 % of the ticks, has not reached
//! its target; a figure a scenario does not measure is `null`, not 0; the
//! tracking scenarios report their tracking error; `--strict` exits 3.

use std::path::{Path, PathBuf};
use std::process::Command;

use zfd::{run, ScenarioKind, SimConfig, Summary};
use zfd_core::{DrivesFile, Mode, Robot};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn sim(robot: Robot, scenario: ScenarioKind, edit: impl FnOnce(&mut SimConfig)) -> Summary {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot;
    edit(&mut cfg);
    run(&cfg, None, None).unwrap().summary
}

fn panda() -> Robot {
    let lock = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
    Robot::from_urdf_file_locked(data("panda.urdf"), &lock)
        .unwrap()
        .with_auto_drives()
        .unwrap()
        .0
}

fn ur10() -> Robot {
    let r = Robot::from_urdf_file(data("ur10_robot.urdf")).unwrap();
    r.with_drives_file(&DrivesFile::from_file(data("ur10.drives.json")).unwrap())
        .unwrap()
}

#[test]
fn a_run_the_runaway_detector_stopped_has_not_reached_its_target() {
    // the README's over-compensated paper arm
    let s = sim(Robot::paper_arm(), ScenarioKind::DragRelease, |c| {
        c.mode = Mode::GravityFriction;
        c.gains = zfd::loop_gains(Mode::GravityFriction);
        c.gains.coulomb = 1.5;
        c.gains.viscous = 1.5;
    });
    assert!(s.runaway && !s.reached_target, "{s:?}");
    assert_eq!(s.stopped_by.as_deref(), Some("runaway on joint 2 (joint2)"));
    // the UR10 with its drives file and a 20 % heavier true arm: said
    // "reached yes" with the detector fired before
    let s = sim(ur10(), ScenarioKind::DragJ2, |c| {
        c.mismatch.mass_scale = 1.2
    });
    // (now the fall detector stops it first, 0.15 s in, the undragged
    // joints 0.035 rad from where they were: tests/fall_detection.rs)
    assert!(
        s.fall_detected && !s.reached_target && s.stopped_by.is_some(),
        "{s:?}"
    );
    // the right models still reach theirs
    for robot in [Robot::paper_arm(), ur10()] {
        let s = sim(robot, ScenarioKind::DragJ2, |_| {});
        assert!(s.reached_target && s.stopped_by.is_none(), "{s:?}");
    }
}

#[test]
fn what_a_scenario_does_not_measure_is_null() {
    let hold = sim(Robot::paper_arm(), ScenarioKind::Hold, |_| {});
    assert!(hold.reached_target);
    assert!(hold.max_hold_error.is_some_and(|e| e < 1e-3));
    for (name, v) in [
        ("effort_rms", hold.effort_rms),
        ("effort_peak", hold.effort_peak),
        ("operator_energy_j", hold.operator_energy_j),
        ("target_error_max", hold.target_error_max),
        ("drift_speed", hold.drift_speed),
        ("replay_error_max", hold.replay_error_max),
        ("tracking_error_max", hold.tracking_error_max),
    ] {
        assert_eq!(v, None, "hold's {name}");
    }
    let json = serde_json::to_value(&hold).unwrap();
    assert!(json["effort_rms"].is_null() && json["drift_speed"].is_null());
    let drag = sim(Robot::paper_arm(), ScenarioKind::DragJ2, |_| {});
    assert!(drag.effort_rms.is_some() && drag.max_hold_error.is_some());
    assert_eq!(drag.drift_speed, None, "drift is drag-release's");
    let rel = sim(Robot::paper_arm(), ScenarioKind::DragRelease, |_| {});
    assert!(rel.drift_speed.is_some() && rel.drift_displacement.is_some());
}

#[test]
fn the_tracking_scenarios_report_their_tracking_error() {
    for (label, robot) in [("paper arm", Robot::paper_arm()), ("UR10", ur10())] {
        let s = sim(robot, ScenarioKind::FrictionSweep, |c| c.duration = 3.0);
        let (rms, max) = (s.tracking_error_rms.unwrap(), s.tracking_error_max.unwrap());
        println!("{label} friction-sweep (3 s): tracking error rms {rms:.2e}, max {max:.2e} rad");
        assert!(rms > 0.0 && rms <= max && max < 0.05, "{label}: {s:?}");
        assert_eq!(s.effort_rms, None, "{label}: no hand in the sweep");
    }
}

fn zfd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

#[test]
fn strict_exits_3_on_an_unreached_target_and_0_otherwise() {
    let over = [
        "simulate",
        "--scenario",
        "drag-release",
        "--mode",
        "gravity-friction",
        "--coulomb-gain",
        "1.5",
        "--viscous-gain",
        "1.5",
    ];
    let o = zfd(&over);
    assert_eq!(o.status.code(), Some(0), "a completed run exits 0");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("reached target        NO (stopped: runaway on joint 2 (joint2))"),
        "{text}"
    );
    let o = zfd(&[&over[..], &["--strict"]].concat());
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim(),
        "zfd: --strict: stopped: runaway on joint 2 (joint2)"
    );
    let o = zfd(&[
        "simulate",
        "--scenario",
        "hold",
        "--duration",
        "0.5",
        "--strict",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("operator effort       n/a (no hand touches the arm)"),
        "{text}"
    );
}

/// A drag whose free joints slid has not reached its target, whatever the
/// dragged joint did, and the summary says which joint moved how far.
/// Start-up compensation with a wrong model can do that, and nothing stops
/// it (docs/scenarios.md, Start-up compensation): the paper arm 20 % heavier
/// with the dither at its level at once (no probe), the Panda 10 % lighter
/// (seed 1, its wrist), the UR10 10 % heavier (drag-release: the shoulder
/// ends off target after the elbow slid). With the right model the same
/// drags are reached, their free joints within 1e-3 rad.
#[test]
fn a_drag_whose_free_joints_slid_has_not_reached_its_target() {
    let no_probe = zfd::StartupConfig {
        probe_time: 0.0,
        ..zfd::StartupConfig::on()
    };
    let cases = [
        (
            "paper arm",
            Robot::paper_arm(),
            ScenarioKind::DragJ2,
            1.2,
            0,
            no_probe,
            "joint 3 (joint3), which the hand does not drive",
        ),
        (
            "Panda",
            panda(),
            ScenarioKind::DragJ2,
            0.9,
            1,
            zfd::StartupConfig::on(),
            "joint 6 (panda_joint6), which the hand does not drive",
        ),
        (
            "UR10",
            ur10(),
            ScenarioKind::DragRelease,
            1.1,
            0,
            zfd::StartupConfig::on(),
            "joint 2 (shoulder_lift_joint) ended",
        ),
    ];
    for (label, robot, scenario, mass, seed, startup, why) in cases {
        let slid = sim(robot.clone(), scenario, |c| {
            c.startup = startup;
            c.seed = seed;
            c.mismatch.mass_scale = mass;
        });
        let said = slid.missed_because.clone().unwrap_or_default();
        assert!(
            !slid.reached_target && slid.stopped_by.is_none(),
            "{label}: {slid:?}"
        );
        assert!(said.contains(why), "{label}: {said}");
        assert!(slid.max_hold_error.unwrap() > 0.1, "{label}: {slid:?}");
        let right = sim(robot, scenario, |c| {
            c.startup = startup;
            c.seed = seed;
        });
        assert!(right.reached_target, "{label}: {right:?}");
        assert_eq!(right.missed_because, None);
        assert!(right.max_hold_error.unwrap() < 1e-3, "{label}: {right:?}");
    }
    // and the CLI says so in its result line and under --strict
    let out = zfd(&[
        "simulate",
        "--robot",
        "tests/data/panda.urdf",
        "--lock",
        "panda_finger_joint1=0,panda_finger_joint2=0",
        "--drives",
        "auto",
        "--startup-comp",
        "--mass-scale",
        "0.9",
        "--seed",
        "1",
        "--strict",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}{err}");
    assert!(
        text.contains("reached target        NO (joint 6 (panda_joint6), which the hand does not drive, moved"),
        "{text}"
    );
    assert!(err.contains("the target was not reached: joint 6"), "{err}");
}

/// Every run that did not reach its goal says why: a safety reaction
/// (`stopped_by`) or what was missed (`missed_because`), in every scenario,
/// with the right model and with wrong ones (a 4.5 % mass error, under the
/// fall detector's 5 % floor, that lets the held arm drift 1.1e-3 rad; the
/// paper's inertia gain without the operator's inertia). And a run that
/// reached it has no `missed_because`.
#[test]
fn every_missed_goal_says_why() {
    use zfd::ScenarioKind as K;
    let mut missed = 0;
    for scenario in [
        K::Hold,
        K::DragJ2,
        K::DragRelease,
        K::CartesianDrag,
        K::TeachReplay,
        K::Collision,
        K::Excitation,
    ] {
        for (what, mass, ki) in [
            ("right", 1.0, None),
            ("mass x1.045", 1.045, None),
            ("ki 1", 1.0, Some(1.0)),
        ] {
            let s = sim(Robot::paper_arm(), scenario, |c| {
                c.mismatch.mass_scale = mass;
                if let Some(k) = ki {
                    c.gains.inertia = k;
                }
            });
            let label = format!("{} {what}", scenario.name());
            if s.reached_target {
                assert!(s.missed_because.is_none(), "{label}: {s:?}");
            } else {
                missed += 1;
                assert!(
                    s.stopped_by.is_some() != s.missed_because.is_some(),
                    "{label}: stopped_by {:?}, missed_because {:?}",
                    s.stopped_by,
                    s.missed_because
                );
            }
        }
    }
    // the hold with the 4.5 % error is one of them, and says how far it moved
    let hold = sim(Robot::paper_arm(), K::Hold, |c| {
        c.mismatch.mass_scale = 1.045
    });
    let why = hold.missed_because.unwrap_or_default();
    assert!(why.contains("more than 1e-3 rad"), "{why}");
    assert!(missed >= 3, "{missed}");
}
