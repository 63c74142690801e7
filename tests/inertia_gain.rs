//! The inertia term (issue 17, item 2): `full` mode with the model's
//! acceleration estimate ([`EstimatorKind::Model`]) against the kinematic
//! one, on the paper arm and the UR10; the effort against gravity-only; the
//! stability margin in the inertia gain `ki`; and the detectors with a
//! wrong model. docs/architecture.md, "The inertia term", has the figures.
//!
//! Stable, in numbers: nothing stops the run (no runaway, fall, collision,
//! wall or drive saturation), the joint reaches its target, the free joints
//! stay within 0.01 rad of their start (the kinematic estimator at `ki = 1`
//! lets them wander by 0.2 rad) and the arm drifts by at most 0.01 rad in
//! the second after the release. The effort is the RMS of the hand's torque
//! from the first tick the dragged joint moves (|qd| > 0.01 rad/s), which
//! leaves out the start-up breakaway (static friction at rest, about
//! 3.1 N*m in every mode).

mod common;

use zfd::{run, Estimator, EstimatorKind, ScenarioKind, SimConfig, Summary};
use zfd_core::{Mode, Robot};

fn sim(
    robot: &Robot,
    scenario: ScenarioKind,
    mode: Mode,
    f: impl FnOnce(&mut SimConfig),
) -> Summary {
    let mut cfg = SimConfig::new(scenario).with_mode(mode);
    cfg.robot = robot.clone();
    f(&mut cfg);
    run(&cfg, None, None).unwrap().summary
}

fn full(robot: &Robot, scenario: ScenarioKind, kind: EstimatorKind, ki: f64) -> Summary {
    sim(robot, scenario, Mode::Full, |c| {
        c.estimator = Some(Estimator::of_kind(kind));
        c.gains.inertia = ki;
    })
}

/// Whether the run was stable by the criterion above (with the reason).
fn stable(s: &Summary) -> Result<(), String> {
    let free = s.max_hold_error.unwrap_or(0.0);
    let drift = s.drift_displacement.unwrap_or(0.0);
    if !s.reached_target || s.stopped_by.is_some() {
        return Err(format!("not reached, stopped by {:?}", s.stopped_by));
    }
    if free > 0.01 || drift > 0.01 {
        return Err(format!("free joints {free:.3} rad, drift {drift:.3} rad"));
    }
    Ok(())
}

fn moving(s: &Summary) -> f64 {
    s.effort_rms_moving.unwrap()
}

/// The default `full` (model estimator, `ki` = 0.6) and `ki` = 0.8 are
/// stable on drag-j2 and drag-release, on the paper arm and the UR10, and
/// the model's estimate lowers the effort against the kinematic one at the
/// same gain (after breakaway by 12 to 18 % on the paper arm, 3 to 6 % on
/// the UR10: required at least 5 % and 1 %; seeds 0 to 3 differ by under
/// 1 % on the paper arm).
#[test]
fn full_mode_is_stable_on_two_arms_and_lighter_than_with_the_kinematic_estimate() {
    for (label, robot, gain) in [
        ("paper", Robot::paper_arm(), 0.05),
        ("ur10", common::ur10(), 0.01),
    ] {
        for scenario in [ScenarioKind::DragJ2, ScenarioKind::DragRelease] {
            let default = sim(&robot, scenario, Mode::Full, |_| {});
            let kin = full(&robot, scenario, EstimatorKind::Kinematic, 0.6);
            let light = full(&robot, scenario, EstimatorKind::Model, 0.8);
            for (what, s) in [("default", &default), ("ki 0.8", &light)] {
                println!(
                    "{label} {} {what}: effort {:.3} (after breakaway {:.3}), kinematic {:.3} ({:.3})",
                    scenario.name(),
                    s.effort_rms.unwrap(),
                    moving(s),
                    kin.effort_rms.unwrap(),
                    moving(&kin)
                );
                stable(s).unwrap_or_else(|e| panic!("{label} {} {what}: {e}", scenario.name()));
            }
            assert!(
                moving(&default) < (1.0 - gain) * moving(&kin),
                "{label} {}: {} against {}",
                scenario.name(),
                moving(&default),
                moving(&kin)
            );
        }
    }
}

/// drag-j2 on the paper arm against gravity-only: after breakaway the
/// default `full` needs 8.4 % of its effort, `ki` = 0.8 6.7 % (the issue's
/// goal: 10 %); the whole run's RMS (breakaway included) 14 % and 12.8 %
/// (required under 15 % and 13.5 %: the seeds differ by under 0.5 %).
#[test]
fn effort_against_gravity_only() {
    let robot = Robot::paper_arm();
    let g = sim(&robot, ScenarioKind::DragJ2, Mode::Gravity, |_| {});
    let default = sim(&robot, ScenarioKind::DragJ2, Mode::Full, |_| {});
    let light = full(&robot, ScenarioKind::DragJ2, EstimatorKind::Model, 0.8);
    for (what, s, whole, after) in [
        ("default", &default, 0.15, 0.10),
        ("ki 0.8", &light, 0.135, 0.075),
    ] {
        let rw = s.effort_rms.unwrap() / g.effort_rms.unwrap();
        let ra = moving(s) / moving(&g);
        println!(
            "{what}: whole {:.1} %, after breakaway {:.1} %",
            100.0 * rw,
            100.0 * ra
        );
        assert!(rw < whole && ra < after, "{what}: {rw} {ra}");
    }
}

/// The margin: with the model's estimate `ki` = 0.9 is still stable and
/// its effort lower than at 0.6; with the kinematic one the effort grows
/// from 0.6 on, and at `ki` = 1 drag-j2's free joints wander (0.19 rad).
/// `ki` = 1 is stable with neither against the simulator's massless hand
/// (the apparent inertia is zero: the hand's damping excites the loop's
/// lag, docs/architecture.md): with the model's estimate the drag
/// oscillates until a detector stops it. (With the operator's own inertia
/// the kinematic loop is stable at 1: tests/operator_inertia.rs.)
#[test]
fn margin_in_the_inertia_gain() {
    let robot = Robot::paper_arm();
    let s = ScenarioKind::DragJ2;
    let m6 = full(&robot, s, EstimatorKind::Model, 0.6);
    let m9 = full(&robot, s, EstimatorKind::Model, 0.9);
    stable(&m9).unwrap();
    assert!(moving(&m9) < moving(&m6), "{} {}", moving(&m9), moving(&m6));
    let k6 = full(&robot, s, EstimatorKind::Kinematic, 0.6);
    let k9 = full(&robot, s, EstimatorKind::Kinematic, 0.9);
    assert!(
        moving(&k9) > 1.3 * moving(&k6),
        "{} {}",
        moving(&k9),
        moving(&k6)
    );
    let k1 = full(&robot, s, EstimatorKind::Kinematic, 1.0);
    assert!(k1.max_hold_error.unwrap() > 0.1, "{k1:?}");
    let m1 = full(&robot, s, EstimatorKind::Model, 1.0);
    assert!(m1.stopped_by.is_some() && !m1.reached_target, "{m1:?}");
    println!(
        "after breakaway: model 0.6 {:.3}, 0.9 {:.3}; kinematic 0.6 {:.3}, 0.9 {:.3}; \
         kinematic 1: free joints {:.3} rad; model 1: {:?}",
        moving(&m6),
        moving(&m9),
        moving(&k6),
        moving(&k9),
        k1.max_hold_error.unwrap(),
        m1.stopped_by
    );
}

/// A wrong model, default `full`: a 20 % heavier arm falls at the release
/// and a 20 % lighter one rises, and the fall detector stops both as it
/// did with the kinematic estimate; 30 % more friction than the model is
/// still a stable drag; the UR10 20 % heavier is caught too.
#[test]
fn a_wrong_model_is_still_caught() {
    let paper = Robot::paper_arm();
    let fell = |robot: &Robot, scenario, mass: f64| {
        let s = sim(robot, scenario, Mode::Full, |c| {
            c.mismatch.mass_scale = mass
        });
        println!("mass x{mass} {}: {:?}", scenario.name(), s.stopped_by);
        assert!(s.fall_detected, "mass x{mass}: {s:?}");
        assert!(s.drift_displacement.unwrap_or(0.0) < 0.05, "{s:?}");
    };
    fell(&paper, ScenarioKind::DragRelease, 1.2);
    fell(&paper, ScenarioKind::DragJ2, 0.8);
    fell(&common::ur10(), ScenarioKind::DragJ2, 1.2);
    for scenario in [ScenarioKind::DragJ2, ScenarioKind::DragRelease] {
        let s = sim(&paper, scenario, Mode::Full, |c| {
            c.mismatch.friction_scale = 1.3
        });
        stable(&s).unwrap_or_else(|e| panic!("friction x1.3 {}: {e}", scenario.name()));
    }
}
