//! The two drive modes (issue 15, step 3): the controller's own FOC sending
//! dq voltages (the default), and torque set-points to drives that close
//! their own current loops at their own rate (a CiA 402 drive in cyclic
//! synchronous torque mode). On the paper arm, the stock UR10 (its drives
//! file) and the Panda (auto-sized drives, fingers locked), with a right and
//! a wrong model, and with settings that must be refused.

use std::path::{Path, PathBuf};

use zfd::{
    run, DriveMode, Hardware, PlantOptions, PlantTruth, RunOutput, ScenarioKind, SimConfig,
    SimOptions, VirtualHardware,
};
use zfd_core::{DrivesFile, Robot};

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

fn panda() -> Robot {
    let lock = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
    let r = Robot::from_urdf_file_locked(data("panda.urdf"), &lock).unwrap();
    r.with_auto_drives().unwrap().0
}

fn sim(robot: &Robot, scenario: ScenarioKind, drive_mode: DriveMode, mass_scale: f64) -> RunOutput {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    cfg.drive_mode = drive_mode;
    cfg.mismatch.mass_scale = mass_scale;
    cfg.trace_decimate = 10;
    run(&cfg, None, None).unwrap_or_else(|e| panic!("{} {}: {e}", robot.name(), scenario.name()))
}

/// In torque mode the drag feels as in voltage mode: the same scenario
/// reaches its target with no saturation, and the operator's effort is
/// within 10 % (the two current loops differ: the drive's runs at 20 kHz
/// on exact currents, the controller's at 10 kHz on noisy ones); `hold`
/// holds within 1e-3 rad. On three arms.
#[test]
fn torque_mode_drags_like_voltage_mode_on_three_arms() {
    for (label, robot) in [
        ("paper arm", Robot::paper_arm()),
        ("UR10", ur10()),
        ("Panda", panda()),
    ] {
        let v = sim(&robot, ScenarioKind::DragJ2, DriveMode::Voltage, 1.0).summary;
        let t = sim(&robot, ScenarioKind::DragJ2, DriveMode::Torque, 1.0).summary;
        println!(
            "{label}: drag-j2 effort rms voltage {:.4} N*m, torque {:.4} N*m; target error max {:.2e} / {:.2e}",
            v.effort_rms.unwrap(), t.effort_rms.unwrap(), v.target_error_max.unwrap(), t.target_error_max.unwrap()
        );
        assert_eq!(t.drive_mode, "torque");
        assert_eq!(v.drive_mode, "voltage");
        assert!(t.reached_target && !t.runaway, "{label}: {t:?}");
        assert_eq!(t.saturations, 0, "{label}: {t:?}");
        let rel = (t.effort_rms.unwrap() - v.effort_rms.unwrap()).abs() / v.effort_rms.unwrap();
        assert!(
            rel < 0.10,
            "{label}: effort {} vs {}",
            t.effort_rms.unwrap(),
            v.effort_rms.unwrap()
        );
        let hold = sim(&robot, ScenarioKind::Hold, DriveMode::Torque, 1.0).summary;
        println!(
            "{label}: hold in torque mode, max error {:.2e} rad",
            hold.max_hold_error.unwrap()
        );
        assert!(hold.max_hold_error.unwrap() < 1e-3, "{label}: {hold:?}");
    }
}

/// A wrong model (the true arm 20 % heavier) does the same in both modes:
/// the drive mode moves where the current loop runs, not what the
/// compensator asks for, so the arm ends within 0.05 rad of where it ends
/// in voltage mode.
#[test]
fn a_wrong_model_behaves_alike_in_both_modes() {
    for (label, robot) in [("paper arm", Robot::paper_arm()), ("UR10", ur10())] {
        let v = sim(&robot, ScenarioKind::Hold, DriveMode::Voltage, 1.2).summary;
        let t = sim(&robot, ScenarioKind::Hold, DriveMode::Torque, 1.2).summary;
        let d = v
            .final_q
            .iter()
            .zip(&t.final_q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("{label} (mass x1.2): hold final q differs by {d:.2e} rad between the modes");
        assert!(d < 0.05, "{label}: {v:?}\n{t:?}");
    }
}

/// The record of a torque-mode run carries the drives' own loop: its
/// current reference and voltage (not zeros), and the measured q current
/// follows the reference (mean error under 2 % of the rated current once
/// the drag is under way).
#[test]
fn the_record_carries_the_drives_current_loop() {
    let robot = ur10();
    let out = sim(&robot, ScenarioKind::DragJ2, DriveMode::Torque, 1.0);
    let rated = zfd::motor_params_for(&robot, 1).unwrap().rated_current;
    let late: Vec<_> = out.trace.iter().filter(|r| r.t > 0.5).collect();
    assert!(
        late.iter().any(|r| r.u_q[1] != 0.0),
        "drive voltages recorded"
    );
    let mean_err: f64 = late
        .iter()
        .map(|r| (r.i_q[1] - r.i_q_ref[1]).abs())
        .sum::<f64>()
        / late.len() as f64;
    println!("UR10 joint 2: mean |iq - iq_ref| {mean_err:.3e} A (rated {rated} A)");
    assert!(mean_err < 0.02 * rated, "{mean_err} A");
}

/// The drive's loop alone, on a locked arm: a torque set-point step is
/// delivered within 1 % after 2 ms (a current loop of about 20 kHz / 20 =
/// 1 kHz bandwidth settles in well under that).
#[test]
fn a_torque_set_point_is_delivered() {
    let robot = Robot::paper_arm();
    let q0 = [0.0; 6];
    let mut hw = VirtualHardware::new(&robot, &q0, PlantOptions::default()).unwrap();
    assert!(hw.supports(DriveMode::Torque) && hw.supports(DriveMode::Voltage));
    let mut cmd = zfd::DriveCommand {
        mode: DriveMode::Torque,
        brake: false,
        ..Default::default()
    };
    let gear = robot.drive()[1].gear_ratio;
    cmd.tau_motor[1] = 0.5;
    // the arm moves under it; the torque delivered is the motor's, from
    // its currents, whatever the motion
    for _ in 0..20 {
        hw.write(&cmd);
    }
    let delivered = hw.joint_torque(1) / gear;
    println!("set-point 0.5 N*m, delivered after 2 ms {delivered:.5} N*m");
    assert!((delivered - 0.5).abs() < 0.005, "{delivered}");
    assert!(hw.drive_loop(1).is_some());
}

/// Refused: an unknown mode, a rate that is not a whole multiple of the
/// control rate, and rates out of range; one message naming the setting.
#[test]
fn bad_drive_settings_are_refused() {
    let robot = Robot::paper_arm();
    let cfg = |mode: &str, hz: f64| {
        let o = SimOptions {
            drive_mode: mode.into(),
            drive_loop_hz: hz,
            ..SimOptions::default()
        };
        o.to_config(robot.clone())
    };
    let e = cfg("current", 20e3).unwrap_err();
    assert!(
        matches!(&e, zfd::OptionsError::UnknownName(u) if u.what == "drive mode" && u.name == "current"),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "unknown drive mode \"current\" (one of: voltage, torque)"
    );
    for hz in [15e3, 0.0, -2e4, f64::NAN, f64::INFINITY, 5e3, 2e6] {
        let mut c = cfg("torque", hz).unwrap();
        c.duration = 0.01;
        let e = run(&c, None, None).unwrap_err().to_string();
        assert!(e.contains("drive current-loop rate"), "{hz}: {e}");
        assert!(e.contains("whole multiple"), "{hz}: {e}");
    }
}
