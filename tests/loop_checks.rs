//! The control loop's acceptance checks (issue: the 10 kHz virtual-hardware
//! loop): holding, the paper's drag, the friction-gain regimes, the plant's
//! energy, determinism and safe stops. Tolerances are the issue's.

use zfd::{
    run, Controller, ControllerConfig, DriveCommand, Hardware, PlantOptions, SafetyFlags,
    ScenarioKind, SensorNoise, Sensors, SimConfig, Summary, VirtualHardware, MAX_JOINTS,
};
use zfd_core::{Mode, Robot};

fn summary(scenario: ScenarioKind, mode: Mode, f: impl FnOnce(&mut SimConfig)) -> Summary {
    let mut cfg = SimConfig::new(scenario).with_mode(mode);
    f(&mut cfg);
    run(&cfg, None, None).unwrap().summary
}

/// Released at a pose with no hand, the arm stays within 1e-3 rad for 5 s
/// (full and gravity modes): gravity compensation is what holds it, and the
/// true static friction (Stribeck) helps.
#[test]
fn hold_keeps_the_pose() {
    for mode in [Mode::Full, Mode::Gravity, Mode::GravityFriction] {
        let s = summary(ScenarioKind::Hold, mode, |_| {});
        println!(
            "hold {:<17} max error {:.2e} rad",
            mode.name(),
            s.max_hold_error.unwrap()
        );
        assert!(
            s.max_hold_error.unwrap() < 1e-3,
            "{}: {}",
            mode.name(),
            s.max_hold_error.unwrap()
        );
        assert!(s.reached_target && !s.runaway);
        assert_eq!(s.duration_s, 5.0);
    }
}

/// The paper's experiment: joint 2 reaches 30 +- 1 deg in every mode and
/// the operator's RMS effort orders full < gravity-friction < gravity.
#[test]
fn drag_j2_reaches_and_orders_effort() {
    let mut effort = Vec::new();
    for mode in Mode::ALL {
        let s = summary(ScenarioKind::DragJ2, mode, |_| {});
        let q2 = s.final_q[1].to_degrees();
        println!(
            "drag-j2 {:<17} q2 {:.3} deg, effort rms {:.3} N*m, peak {:.3}",
            mode.name(),
            q2,
            s.effort_rms.unwrap(),
            s.effort_peak.unwrap()
        );
        assert!((q2 - 30.0).abs() <= 1.0, "{}: q2 = {q2}", mode.name());
        assert!(s.reached_target);
        assert!(!s.runaway);
        effort.push(s.effort_rms.unwrap());
    }
    let (g, gf, full) = (effort[0], effort[1], effort[2]);
    println!(
        "margins: gravity / gravity-friction = {:.2}, gravity-friction / full = {:.2}",
        g / gf,
        gf / full
    );
    assert!(
        full < gf && gf < g,
        "effort gravity {g}, gravity-friction {gf}, full {full}"
    );
}

/// The paper's regimes: friction compensation at 1.5x the true friction
/// makes the released arm run away (the detector fires); at 0.5x the
/// operator works well above the nominal gain's effort.
#[test]
fn friction_gain_regimes() {
    for mode in [Mode::GravityFriction, Mode::Full] {
        let nominal = summary(ScenarioKind::DragRelease, mode, |_| {});
        assert!(!nominal.runaway, "{}: nominal gains ran away", mode.name());
        let high = summary(ScenarioKind::DragRelease, mode, |c| {
            c.gains.coulomb = 1.5;
            c.gains.viscous = 1.5;
        });
        let low = summary(ScenarioKind::DragRelease, mode, |c| {
            c.gains.coulomb = 0.5;
            c.gains.viscous = 0.5;
        });
        println!(
            "drag-release {:<17} effort nominal {:.3}, 0.5x {:.3} ({:.2}x), 1.5x runaway {}",
            mode.name(),
            nominal.effort_rms.unwrap(),
            low.effort_rms.unwrap(),
            low.effort_rms.unwrap() / nominal.effort_rms.unwrap(),
            high.runaway
        );
        assert!(
            high.runaway,
            "{}: 1.5x friction gains did not trigger the runaway detector",
            mode.name()
        );
        assert!(!low.runaway);
        assert!(
            low.effort_rms.unwrap() > 1.5 * nominal.effort_rms.unwrap(),
            "{}: {} vs {}",
            mode.name(),
            low.effort_rms.unwrap(),
            nominal.effort_rms.unwrap()
        );
        assert!(
            nominal.drift_speed.unwrap() < 0.05 && nominal.drift_displacement.unwrap() < 1e-3,
            "{nominal:?}"
        );
    }
}

/// With friction and inputs off (motors disconnected, no hand), the plant's
/// mechanical energy (arm + rotors, kinetic + potential) drifts less than
/// 1e-6 relative over 10 s of RK4 at 100 us.
#[test]
fn plant_conserves_energy_without_friction() {
    let robot = Robot::paper_arm();
    let opts = PlantOptions {
        friction: false,
        motors_connected: false,
        ..PlantOptions::default()
    };
    let q0 = [0.2, 0.9, -0.4, 0.5, 1.0, 0.3];
    let mut hw = VirtualHardware::new(&robot, &q0, opts).unwrap();
    let e0 = hw.mechanical_energy();
    let cmd = DriveCommand::default();
    let mut max_drift = 0.0f64;
    for _ in 0..100_000 {
        hw.write(&cmd);
        max_drift = max_drift.max((hw.mechanical_energy() - e0).abs());
    }
    // the arm swings: it really moved
    assert!(hw.qd().iter().any(|v| v.abs() > 0.1), "{:?}", hw.qd());
    let rel = max_drift / e0.abs();
    println!("energy {e0:.6} J, max drift over 10 s {max_drift:.3e} J ({rel:.2e} relative)");
    assert!(rel < 1e-6, "relative drift {rel:e}");
}

/// The same seed gives the same run; another seed, with noise, another.
#[test]
fn runs_are_deterministic_per_seed() {
    let go = |seed| {
        let mut cfg = SimConfig::new(ScenarioKind::DragJ2);
        cfg.seed = seed;
        cfg.duration = 1.0;
        cfg.noise = Some(SensorNoise::default());
        cfg.trace_decimate = 1;
        run(&cfg, None, None).unwrap()
    };
    let (a, b, c) = (go(7), go(7), go(8));
    assert_eq!(a.trace, b.trace);
    let strip = |mut s: Summary| {
        s.wall_time_s = 0.0;
        s.realtime_factor = 0.0;
        s
    };
    assert_eq!(strip(a.summary.clone()), strip(b.summary));
    assert_ne!(a.trace, c.trace);
}

/// A NaN or out-of-range sensor value makes the controller engage the
/// brakes and command zero volts: never a NaN command.
#[test]
fn bad_sensor_values_stop_safely() {
    let robot = Robot::paper_arm();
    let mut ctrl =
        Controller::new(&robot, 131_072, ControllerConfig::for_mode(Mode::Full)).unwrap();
    let mut s = Sensors::default();
    let ok = ctrl.step(&s, None);
    assert!(!ok.brake);
    s.i_abc[2].a = f64::NAN;
    let stop = ctrl.step(&s, None);
    assert!(stop.brake);
    assert!(stop.u_dq.iter().all(|u| u.d == 0.0 && u.q == 0.0));
    assert!(ctrl.telemetry().flags.contains(SafetyFlags::SENSOR_FAULT));
    // and it stays stopped even when the sensors recover
    s.i_abc[2].a = 0.0;
    assert!(ctrl.step(&s, None).brake);
    let mut ctrl =
        Controller::new(&robot, 131_072, ControllerConfig::for_mode(Mode::Full)).unwrap();
    let mut s = Sensors::default();
    s.encoder_counts[0] = i64::MAX;
    assert!(ctrl.step(&s, None).brake);
    for u in ctrl.step(&s, None).u_dq.iter().take(MAX_JOINTS) {
        assert!(u.d.is_finite() && u.q.is_finite());
    }
}

/// The other scenarios run and do what they are for.
#[test]
fn other_scenarios() {
    let c = summary(ScenarioKind::CartesianDrag, Mode::Full, |_| {});
    println!(
        "cartesian-drag full: effort rms {:.2} N, reached {}",
        c.effort_rms.unwrap(),
        c.reached_target
    );
    assert!(c.reached_target && c.effort_unit == "N");
    let t = summary(ScenarioKind::TeachReplay, Mode::Full, |_| {});
    println!(
        "teach-replay full: replay error max {:.2e} rad",
        t.replay_error_max.unwrap()
    );
    assert!(t.reached_target && t.replay_error_max.unwrap() < 0.01);
    let f = summary(ScenarioKind::FrictionSweep, Mode::Full, |c| {
        c.duration = 5.0
    });
    assert!(!f.runaway);
}

/// Bad settings are errors, not panics.
#[test]
fn bad_settings_are_errors() {
    let mut cfg = SimConfig::new(ScenarioKind::Hold);
    cfg.duration = -1.0;
    assert!(run(&cfg, None, None).is_err());
    let mut cfg = SimConfig::new(ScenarioKind::Hold);
    cfg.mismatch.mass_scale = 0.0;
    assert!(run(&cfg, None, None).is_err());
    let mut cfg = SimConfig::new(ScenarioKind::Hold);
    cfg.substeps = 0;
    assert!(run(&cfg, None, None).is_err());
    let robot = Robot::paper_arm();
    assert!(VirtualHardware::new(&robot, &[0.0; 5], PlantOptions::default()).is_err());
}
