//! The guiding button (issue 16, item 2): `--guiding button` compensates
//! only while the hand holds the flange's button; released, the arm holds
//! the pose where it was let go and brakes after 2 s, whatever the model's
//! error. On the paper arm, the stock Panda and the UR10.

use zfd::{run, Guiding, RunOutput, SafetyFlags, ScenarioKind, SimConfig, SimOptions};
use zfd_core::Robot;

mod common;
use common::{panda, ur10};

fn sim(robot: &Robot, scenario: ScenarioKind, guiding: Guiding, mass_scale: f64) -> RunOutput {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    cfg.guiding = guiding;
    cfg.mismatch.mass_scale = mass_scale;
    cfg.trace_decimate = 100;
    run(&cfg, None, None).unwrap()
}

/// The check: a 20 % mass error, and after release the arm stays
/// within 1e-3 rad with the button (it falls without).
#[test]
fn a_released_button_holds_the_pose_whatever_the_mass_error() {
    for (label, robot) in [("paper arm", Robot::paper_arm()), ("Panda", panda())] {
        let held = sim(&robot, ScenarioKind::DragRelease, Guiding::Button, 1.2).summary;
        let always = sim(&robot, ScenarioKind::DragRelease, Guiding::Always, 1.2).summary;
        let (d_held, d_always) = (
            held.drift_displacement.unwrap(),
            always.drift_displacement.unwrap(),
        );
        println!("{label}, mass x1.2: drift after release {d_held:.2e} rad with the button, {d_always:.2e} rad always on ({:?})", always.stopped_by);
        assert!(d_held < 1e-3, "{label}: {held:?}");
        // always on, the fall detector stops it (tests/fall_detection.rs)
        assert!(
            always.fall_detected && !always.reached_target,
            "{label}: {always:?}"
        );
        assert!(held.reached_target, "{label}: {held:?}");
    }
    // the stock arm with no hand at all: held from the start
    for (label, robot) in [
        ("paper arm", Robot::paper_arm()),
        ("Panda", panda()),
        ("UR10", ur10()),
    ] {
        let s = sim(&robot, ScenarioKind::Hold, Guiding::Button, 1.2).summary;
        let e = s.max_hold_error.unwrap();
        println!("{label}, mass x1.2: hold error {e:.2e} rad with the button");
        assert!(e < 1e-3 && s.reached_target, "{label}: {s:?}");
    }
}

/// With the right model the button changes nothing a user feels: drag-j2
/// reaches its target with the effort of always-on within 2 %.
#[test]
fn with_the_right_model_the_drag_feels_the_same() {
    for (label, robot) in [
        ("paper arm", Robot::paper_arm()),
        ("Panda", panda()),
        ("UR10", ur10()),
    ] {
        let b = sim(&robot, ScenarioKind::DragJ2, Guiding::Button, 1.0).summary;
        let a = sim(&robot, ScenarioKind::DragJ2, Guiding::Always, 1.0).summary;
        let (eb, ea) = (b.effort_rms.unwrap(), a.effort_rms.unwrap());
        println!("{label}: drag-j2 effort rms {eb:.4} N*m with the button, {ea:.4} always on");
        assert!(b.reached_target && b.guiding == "button", "{label}: {b:?}");
        assert!((eb - ea).abs() < 0.02 * ea, "{label}");
    }
}

/// The brakes come 2 s after the button is let go, not before.
#[test]
fn the_brakes_engage_two_seconds_after_release() {
    let out = sim(
        &Robot::paper_arm(),
        ScenarioKind::Hold,
        Guiding::Button,
        1.0,
    );
    let braked = SafetyFlags::BRAKED.bits();
    for r in &out.trace {
        assert_eq!(r.safety & braked != 0, r.t >= 2.0 - 1e-9, "t = {}", r.t);
    }
    assert!(out.summary.reached_target);
}

#[test]
fn an_unknown_guiding_is_refused() {
    let o = SimOptions {
        guiding: "sometimes".into(),
        ..SimOptions::default()
    };
    let e = o.to_config(Robot::paper_arm()).unwrap_err().to_string();
    assert_eq!(e, "unknown guiding \"sometimes\" (one of: always, button)");
}
