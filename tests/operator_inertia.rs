//! The operator's own inertia (`--hand-inertia`, `SimConfig::hand_inertia`)
//! and the inertia term at the paper's gain, `ki = 1` (issue 17, item 2).
//!
//! A real hand is not massless: the operator's forearm and hand ride on the
//! joint they hold. The simulator's default hand is a massless
//! spring-damper, and against it `ki = 1` cannot be stable (the apparent
//! inertia is zero, and the loop's lag has nothing to act against;
//! docs/architecture.md, "The inertia term"). With the operator's inertia in
//! the loop the kinematic estimator's loop is stable at `ki = 1`, and
//! `--estimator auto` takes it above 0.9 (the model's estimator feeds the
//! loop's own torque back and oscillates from about 0.93 whatever holds the
//! arm). The inertias used are a forearm and hand of 1.2-2 kg at the
//! handle: 0.3 kg*m^2 about the paper arm's joint 2 (0.45-0.5 m), 0.5 about
//! the Panda's (0.55-0.6 m), 2 about the UR10's (1-1.2 m).
//!
//! Stable, in numbers: nothing stops the run, the dragged joint reaches its
//! target, the joints the hand does not drive stay within 0.01 rad, the
//! release drifts by at most 1e-3 rad, and the dragged joint's apparent
//! inertia (the fit of the handle's torque against the motion) is at most a
//! third of what it is at the default `ki = 0.6`.

mod common;

use zfd::{check_config, run, ScenarioKind, SimConfig, SimError, SimOptions, Summary};
use zfd_control::{EstimatorKind, StartupConfig};
use zfd_core::{Mode, Robot};

fn sim(robot: &Robot, scenario: ScenarioKind, f: impl FnOnce(&mut SimConfig)) -> Summary {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    f(&mut cfg);
    run(&cfg, None, None).unwrap().summary
}

fn arms() -> [(&'static str, Robot, f64); 3] {
    [
        ("paper", Robot::paper_arm(), 0.3),
        ("panda", common::panda(), 0.5),
        ("ur10", common::ur10(), 2.0),
    ]
}

fn inertia_of_joint_2(s: &Summary) -> f64 {
    s.apparent_inertia.as_ref().unwrap()[1].unwrap()
}

#[test]
fn ki_one_is_stable_while_an_operator_with_inertia_holds_the_arm() {
    for (label, robot, mh) in arms() {
        for scenario in [ScenarioKind::DragJ2, ScenarioKind::DragRelease] {
            let default = sim(&robot, scenario, |c| c.hand_inertia = mh);
            let one = sim(&robot, scenario, |c| {
                c.hand_inertia = mh;
                c.gains.inertia = 1.0;
            });
            let (m6, m1) = (inertia_of_joint_2(&default), inertia_of_joint_2(&one));
            println!(
                "{label} {} hand {mh} kg*m^2: ki 1 effort {:.3} N*m, free joints {:.1e} rad, \
                 drift {:?}, apparent inertia {m1:.3} (ki 0.6: {m6:.3}) kg*m^2",
                scenario.name(),
                one.effort_rms.unwrap(),
                one.max_hold_error.unwrap(),
                one.drift_displacement,
            );
            assert!(
                one.reached_target && one.stopped_by.is_none() && one.saturations == 0,
                "{label} {}: {one:?}",
                scenario.name()
            );
            assert!(one.max_hold_error.unwrap() < 0.01, "{label}: {one:?}");
            assert!(
                one.drift_displacement.unwrap_or(0.0) < 1e-3,
                "{label}: {one:?}"
            );
            assert!(m1 < m6 / 3.0, "{label}: {m1} against {m6}");
        }
    }
}

/// The auto estimator is the model's up to `ki` = 0.9 and the kinematic one
/// above; the massless hand at `ki = 1` is still not stable (the free
/// joints wander 0.19 rad on the paper arm) and the model's estimator at
/// `ki = 1` oscillates until a detector stops it, with the operator's
/// inertia as without.
#[test]
fn the_limits_that_remain() {
    let paper = Robot::paper_arm();
    let mut cfg = SimConfig::new(ScenarioKind::DragJ2);
    assert_eq!(cfg.auto_estimator().kind, EstimatorKind::Model);
    cfg.gains.inertia = 0.9;
    assert_eq!(cfg.auto_estimator().kind, EstimatorKind::Model);
    cfg.gains.inertia = 0.95;
    assert_eq!(cfg.auto_estimator().kind, EstimatorKind::Kinematic);
    let massless = sim(&paper, ScenarioKind::DragJ2, |c| c.gains.inertia = 1.0);
    assert!(
        !massless.reached_target && massless.max_hold_error.unwrap() > 0.1,
        "{massless:?}"
    );
    let model = sim(&paper, ScenarioKind::DragJ2, |c| {
        c.gains.inertia = 1.0;
        c.hand_inertia = 0.3;
        c.estimator = Some(zfd_control::Estimator::model());
    });
    assert!(
        model.stopped_by.is_some() && !model.reached_target,
        "{model:?}"
    );
}

/// The goal, drag-j2 at the paper's model (`ki = 1`) with start-up
/// compensation: effort RMS at most 10 % of gravity-only's with the same
/// hand. Measured 5.5 % on the paper arm (5.4-5.5 % over seeds 0-4) and 8.9 %
/// on the UR10; without start-up compensation 14.8 % and 17.3 % (the
/// start-up breakaway is most of what is left).
#[test]
fn the_effort_at_the_papers_gain_against_gravity_only() {
    for (label, robot, mh, most) in [
        ("paper", Robot::paper_arm(), 0.3, 0.07),
        ("ur10", common::ur10(), 2.0, 0.10),
    ] {
        let g = sim(&robot, ScenarioKind::DragJ2, |c| {
            *c = SimConfig {
                robot: c.robot.clone(),
                hand_inertia: mh,
                ..SimConfig::new(ScenarioKind::DragJ2).with_mode(Mode::Gravity)
            }
        });
        let one = sim(&robot, ScenarioKind::DragJ2, |c| {
            c.hand_inertia = mh;
            c.gains.inertia = 1.0;
            c.startup = StartupConfig::on();
        });
        let r = one.effort_rms.unwrap() / g.effort_rms.unwrap();
        println!(
            "{label}: full at ki 1 with start-up compensation {:.3} N*m, gravity-only {:.3}: {:.1} %",
            one.effort_rms.unwrap(),
            g.effort_rms.unwrap(),
            100.0 * r
        );
        assert!(one.reached_target, "{label}: {one:?}");
        assert!(r <= most, "{label}: {r}");
    }
}

/// The efforts are the torque at the handle: what moves the operator's own
/// arm is not charged to the robot. Without inertia compensation the
/// dragged joint's apparent inertia is the arm's, with or without the
/// operator's inertia (paper arm, gravity mode: 1.057 and 1.063 kg*m^2),
/// while the drive torque behind it carries 0.3 kg*m^2 more.
#[test]
fn the_efforts_are_at_the_handle() {
    let paper = Robot::paper_arm();
    let gravity = |mh: f64| {
        let mut cfg = SimConfig::new(ScenarioKind::DragJ2).with_mode(Mode::Gravity);
        cfg.robot = paper.clone();
        cfg.hand_inertia = mh;
        run(&cfg, None, None).unwrap().summary
    };
    let (a, b) = (gravity(0.0), gravity(0.3));
    let (ia, ib) = (inertia_of_joint_2(&a), inertia_of_joint_2(&b));
    assert!((ib / ia - 1.0).abs() < 0.03, "{ia} {ib}");
    // and a massless hand is the simulator as it was: the default
    let zero = sim(&paper, ScenarioKind::DragRelease, |c| c.hand_inertia = 0.0);
    let default = sim(&paper, ScenarioKind::DragRelease, |_| {});
    let json = |s: &Summary| {
        let mut v = serde_json::to_value(s).unwrap();
        for clock in ["wall_time_s", "realtime_factor"] {
            v.as_object_mut().unwrap().remove(clock);
        }
        v
    };
    assert_eq!(json(&zero), json(&default));
}

#[test]
fn a_hand_inertia_that_cannot_be_is_refused() {
    for bad in [-0.1, f64::NAN, f64::INFINITY, 1e3] {
        let o = SimOptions {
            hand_inertia: bad,
            ..SimOptions::default()
        };
        let e = o.to_config(Robot::paper_arm()).unwrap_err().to_string();
        assert!(e.contains("hand_inertia"), "{bad}: {e}");
    }
    for scenario in [
        ScenarioKind::Hold,
        ScenarioKind::CartesianDrag,
        ScenarioKind::Collision,
        ScenarioKind::Excitation,
    ] {
        let mut cfg = SimConfig::new(scenario);
        cfg.hand_inertia = 0.3;
        let e = check_config(&cfg).unwrap_err();
        assert!(
            matches!(e, SimError::InvalidSetting { .. }),
            "{}: {e}",
            scenario.name()
        );
        assert!(e.to_string().contains("hand on joints"), "{e}");
    }
}
