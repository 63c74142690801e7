//! Collision detection during a drag (issue 16, item 4): the `collision`
//! scenario drags the flange into a stiff wall (in the plant; the
//! controller knows nothing of it), and the momentum observer's residual
//! must show the contact within 20 ms; the operator's hand must never trip
//! it (nor the fall detector) in any other scenario, with default noise,
//! over 10 seeds. On the paper arm, the UR10 and the Panda.

use zfd::{run, Guiding, ScenarioKind, SimConfig, Summary};
use zfd_core::Robot;

mod common;
use common::{panda, ur10};

fn sim(robot: &Robot, scenario: ScenarioKind, seed: u64, guiding: Guiding) -> Summary {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    cfg.seed = seed;
    cfg.guiding = guiding;
    run(&cfg, None, None).unwrap().summary
}

#[test]
fn the_wall_is_detected_within_20_ms() {
    for (label, robot) in [
        ("paper arm", Robot::paper_arm()),
        ("UR10", ur10()),
        ("Panda", panda()),
    ] {
        for guiding in [Guiding::Always, Guiding::Button] {
            for seed in 0..3 {
                let s = sim(&robot, ScenarioKind::Collision, seed, guiding);
                let ms = s.collision_detection_ms;
                println!(
                    "{label} ({}) seed {seed}: detected {:?} ms after contact, observer error rms {:.3} N*m",
                    guiding.name(),
                    ms,
                    s.observer_error_rms.unwrap()
                );
                assert!(s.collision_detected, "{label}: {s:?}");
                assert!(
                    ms.is_some_and(|ms| (0.0..=20.0).contains(&ms)),
                    "{label}: {s:?}"
                );
                assert!(s.reached_target && s.stopped_by.is_none(), "{label}: {s:?}");
            }
        }
    }
}

/// The hand never trips the collision (or the fall) detector: every other
/// scenario on the paper arm over 10 seeds (but the long `drag-cycle` and
/// `friction-sweep-load`, whose hand and moves are `drag-j2`'s and
/// `friction-sweep`'s: 60 s of the first here, seed 0), the UR10's and the
/// Panda's drags over 3.
#[test]
fn the_hand_never_trips_it() {
    let long = [ScenarioKind::DragCycle, ScenarioKind::FrictionSweepLoad];
    let others: Vec<ScenarioKind> = ScenarioKind::ALL
        .into_iter()
        .filter(|k| *k != ScenarioKind::Collision && !long.contains(k))
        .collect();
    let drags = [
        ScenarioKind::DragJ2,
        ScenarioKind::DragRelease,
        ScenarioKind::CartesianDrag,
        ScenarioKind::TeachReplay,
    ];
    let mut runs = 0;
    for (label, robot, scenarios, seeds) in [
        ("paper arm", Robot::paper_arm(), &others[..], 10),
        ("UR10", ur10(), &drags[..], 3),
        ("Panda", panda(), &drags[..], 3),
    ] {
        for &scenario in scenarios {
            for seed in 0..seeds {
                let s = sim(&robot, scenario, seed, Guiding::Always);
                // no detector fired, and no reaction stopped the run
                assert!(
                    !s.collision_detected && !s.fall_detected && s.stopped_at_s.is_none(),
                    "{label} {} seed {seed}: {s:?}",
                    scenario.name()
                );
                runs += 1;
            }
        }
    }
    // the warm-up's cycles, warm (the friction falls, the compensator
    // overcompensates): the hand still trips nothing
    let mut cfg = SimConfig::new(ScenarioKind::DragCycle);
    cfg.duration = 60.0;
    cfg.friction_effects.thermal = zfd::ThermalSetting::On(zfd::Thermal::default().sped_up(10.0));
    let s = run(&cfg, None, None).unwrap().summary;
    assert!(
        !s.collision_detected && !s.fall_detected && s.stopped_at_s.is_none(),
        "drag-cycle: {s:?}"
    );
    println!("{} runs, no detection", runs + 1);
}

/// The observer beside the filtered estimate, on the paper arm's drags.
#[test]
fn the_observer_is_reported_against_the_true_torque() {
    for scenario in [
        ScenarioKind::DragJ2,
        ScenarioKind::CartesianDrag,
        ScenarioKind::TeachReplay,
    ] {
        let s = sim(&Robot::paper_arm(), scenario, 0, Guiding::Always);
        let (o, e) = (s.observer_error_rms.unwrap(), s.estimate_error_rms.unwrap());
        println!(
            "{}: observer {o:.3} N*m, filtered estimate {e:.3} N*m rms",
            scenario.name()
        );
        assert!(o.is_finite() && o < e, "{}: {s:?}", scenario.name());
    }
    // a scenario that only tracks has no such tick: null
    let s = sim(
        &Robot::paper_arm(),
        ScenarioKind::Excitation,
        0,
        Guiding::Always,
    );
    assert!(s.observer_error_rms.is_none(), "{s:?}");
}
