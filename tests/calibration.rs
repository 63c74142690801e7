//! Calibration and identification (issue 7): the paper's gain sweep, and
//! least-squares identification of friction and inertial parameters from
//! simulated runs, checked against the plant's true parameters.
//!
//! The plant's true friction is the model's viscous and Coulomb friction
//! (no mismatch here) plus a Stribeck excess `0.2 Fc exp(-(v / 0.02)^2)` and
//! a `tanh(v / 1e-3)` sign. The identification keeps only samples faster
//! than 0.04 rad/s, where the Stribeck excess is below 0.4 % of Fc and the
//! tanh is 1 to 1e-17, so "true friction" below means the plant's viscous
//! and Coulomb coefficients.
//!
//! Runs are recorded every 10th tick (1 ms): the identification's central
//! differences then span 2 ms, whose truncation error on the smooth
//! trajectories is ~1e-4 of the acceleration.

use std::sync::OnceLock;

use zfd::{
    compare_drag, excitation_condition, identify, record_run, sweep, CalibError, FourierTrajectory,
    IdentifyOptions, ParameterSet, ScenarioKind, SensorNoise, StateSource, SweepOptions,
    TickRecord,
};
use zfd_core::{Mode, Robot};

struct Runs {
    sweep_ideal: Vec<TickRecord>,
    excite_ideal: Vec<TickRecord>,
    sweep_noisy: Vec<TickRecord>,
    excite_noisy: Vec<TickRecord>,
}

/// The four runs the tests share (about 6 s of CPU to simulate).
fn runs() -> &'static Runs {
    static RUNS: OnceLock<Runs> = OnceLock::new();
    RUNS.get_or_init(|| {
        let r = Robot::paper_arm();
        let noise = Some(SensorNoise::default());
        Runs {
            sweep_ideal: record_run(&r, ScenarioKind::FrictionSweep, None, 1, 10).unwrap(),
            excite_ideal: record_run(&r, ScenarioKind::Excitation, None, 2, 10).unwrap(),
            sweep_noisy: record_run(&r, ScenarioKind::FrictionSweep, noise, 3, 10).unwrap(),
            excite_noisy: record_run(&r, ScenarioKind::Excitation, noise, 4, 10).unwrap(),
        }
    })
}

fn opts(state: StateSource, parameters: ParameterSet) -> IdentifyOptions {
    IdentifyOptions {
        state,
        parameters,
        ..IdentifyOptions::default()
    }
}

/// Largest relative error of the identified viscous and Coulomb
/// coefficients (both directions) against the plant's, over all joints.
fn friction_error(ident: &zfd::Identification, robot: &Robot) -> f64 {
    let mut worst = 0.0f64;
    for (j, (got, want)) in ident.friction.iter().zip(robot.friction()).enumerate() {
        for (g, w, what) in [
            (got.viscous, want.viscous, "viscous"),
            (got.coulomb_positive, want.coulomb_positive, "coulomb+"),
            (got.coulomb_negative, want.coulomb_negative, "coulomb-"),
        ] {
            let e = (g - w).abs() / w;
            println!(
                "  joint {} {what:<9} {g:.5} (true {w:.5}): {:.3} %",
                j + 1,
                100.0 * e
            );
            worst = worst.max(e);
        }
    }
    worst
}

/// Noise-free friction sweep, true state, friction only (the rigid-body
/// torque is the model's, which is the plant's here): the identified
/// viscous and Coulomb coefficients are within 1 % of the plant's, and the
/// identified model predicts the joint torques of a different run (the
/// excitation, every joint moving at once) to 1 % RMS. What remains is the
/// Stribeck excess the model leaves out and the finite differences.
#[test]
fn noise_free_sweep_recovers_friction_and_predicts_torques() {
    let robot = Robot::paper_arm();
    let r = runs();
    let ident = identify(
        &r.sweep_ideal,
        &robot,
        &opts(StateSource::True, ParameterSet::Auto),
    )
    .unwrap();
    print!("{}", ident.report());
    assert_eq!(
        ident.fitted,
        ParameterSet::Friction,
        "a sweep does not excite the inertials"
    );
    let e = friction_error(&ident, &robot);
    assert!(e < 0.01, "friction error {e}");
    let v = ident.validate(&r.excite_ideal, &robot).unwrap();
    println!(
        "validation on the excitation: {:.3} % RMS",
        100.0 * v.relative
    );
    assert!(v.relative < 0.01, "{}", v.relative);
}

/// Noise-free excitation, true state, every base parameter and the
/// friction: the friction is within 1 % and the torques of the sweep are
/// predicted to 1 % RMS. The base parameters match the model's (the
/// plant's) to within a few standard errors plus 1e-3 of their scale.
#[test]
fn noise_free_excitation_identifies_base_parameters() {
    let robot = Robot::paper_arm();
    let r = runs();
    let ident = identify(
        &r.excite_ideal,
        &robot,
        &opts(StateSource::True, ParameterSet::Auto),
    )
    .unwrap();
    println!(
        "condition number {:.1}, residual {:.2e} N*m",
        ident.condition_number, ident.residual_rms
    );
    assert_eq!(ident.fitted, ParameterSet::Full);
    assert!(ident.condition_number < 100.0);
    let e = friction_error(&ident, &robot);
    assert!(e < 0.01, "friction error {e}");
    let scale = ident
        .parameters
        .iter()
        .filter(|p| p.unit.starts_with("kg"))
        .map(|p| p.model_value.abs())
        .fold(0.0, f64::max);
    for p in ident.parameters.iter().filter(|p| p.unit.starts_with("kg")) {
        assert!(
            (p.value - p.model_value).abs() < 1e-3 * scale + 5.0 * p.std_error,
            "{}: {} vs {} (se {})",
            p.name,
            p.value,
            p.model_value,
            p.std_error
        );
    }
    let v = ident.validate(&r.sweep_ideal, &robot).unwrap();
    println!("validation on the sweep: {:.3} % RMS", 100.0 * v.relative);
    assert!(v.relative < 0.01, "{}", v.relative);
}

/// With the default sensor noise (20 mA per current sample, 2 encoder
/// counts) and the controller's estimated state, each run's identified
/// model predicts the other run's joint torques to 5 % RMS. The estimate
/// carries the observer's noise (about 3e-3 rad/s and 0.6 rad/s^2 RMS),
/// which enters both the regressor and the rotor term `Jm r^2 qdd`.
#[test]
fn noisy_runs_predict_torques_to_five_percent() {
    let robot = Robot::paper_arm();
    let r = runs();
    for (name, train, test) in [
        ("sweep -> excitation", &r.sweep_noisy, &r.excite_noisy),
        ("excitation -> sweep", &r.excite_noisy, &r.sweep_noisy),
    ] {
        let ident = identify(
            train,
            &robot,
            &opts(StateSource::Estimated, ParameterSet::Auto),
        )
        .unwrap();
        let e = friction_error(&ident, &robot);
        let v = ident.validate(test, &robot).unwrap();
        println!(
            "{name}: friction error {:.2} %, validation {:.2} % RMS",
            100.0 * e,
            100.0 * v.relative
        );
        assert!(v.relative < 0.05, "{name}: {}", v.relative);
    }
}

/// A drag with the identified model (friction identified from the noisy
/// sweep, links kept) costs the operator at most 10 % more effort than with
/// the true model, on the same plant and the same noise.
#[test]
fn drag_with_identified_model_is_as_easy() {
    let robot = Robot::paper_arm();
    let r = runs();
    let ident = identify(
        &r.sweep_noisy,
        &robot,
        &opts(StateSource::Estimated, ParameterSet::Auto),
    )
    .unwrap();
    let model = ident.identified_robot(&robot).unwrap();
    let (t, m) = compare_drag(&robot, &model, Mode::Full, Some(SensorNoise::default()), 0).unwrap();
    let ratio = m.effort_rms.unwrap() / t.effort_rms.unwrap();
    println!(
        "drag-j2 effort: true model {:.4} N*m, identified {:.4} N*m, ratio {ratio:.4}",
        t.effort_rms.unwrap(),
        m.effort_rms.unwrap()
    );
    assert!(m.reached_target && !m.runaway);
    assert!(ratio <= 1.10, "{ratio}");
}

/// The identified model round-trips as a model file: asymmetric Coulomb in
/// `coulomb_negative`, and the file builds the robot with that friction.
#[test]
fn identified_model_file_round_trips() {
    let robot = Robot::paper_arm();
    let ident = identify(
        &runs().sweep_ideal,
        &robot,
        &opts(StateSource::True, ParameterSet::Friction),
    )
    .unwrap();
    let mf = ident.model_file(&robot).unwrap();
    let fr = mf.friction.as_ref().unwrap();
    assert!(fr.coulomb_negative.is_some());
    let back = Robot::from_json_str(&mf.to_json_string()).unwrap();
    // JSON keeps ~17 significant digits; serde_json's parser may round the
    // last one
    for (a, b) in back.friction().iter().zip(&ident.friction) {
        for (x, y) in [
            (a.viscous, b.viscous),
            (a.coulomb_positive, b.coulomb_positive),
            (a.coulomb_negative, b.coulomb_negative),
        ] {
            assert!((x - y).abs() <= 1e-14 * y.abs(), "{x} {y}");
        }
    }
}

/// The built-in excitation is well conditioned (the generator reported 28
/// for it), and a friction sweep is not, for the inertial parameters.
#[test]
fn excitation_is_well_conditioned() {
    let robot = Robot::paper_arm();
    let q0 = ScenarioKind::Excitation.initial_q(&robot);
    let c = excitation_condition(&robot, &FourierTrajectory::paper_arm(), &q0, 200).unwrap();
    println!("built-in excitation: condition number {c:.1}");
    assert!(c < 50.0, "{c}");
}

/// No motion, or a joint that never moves: a typed error naming what the
/// run does not excite, never a panic or a meaningless fit.
#[test]
fn degenerate_runs_are_refused() {
    let robot = Robot::paper_arm();
    let hold = record_run(&robot, ScenarioKind::Hold, None, 0, 10).unwrap();
    let e = identify(&hold, &robot, &IdentifyOptions::default()).unwrap_err();
    println!("hold: {e}");
    assert!(matches!(e, CalibError::RankDeficient { .. }), "{e}");
    // the sweep's first joint only: the others never move
    let part: Vec<TickRecord> = runs()
        .sweep_ideal
        .iter()
        .filter(|r| r.t < 5.0)
        .copied()
        .collect();
    let e = identify(
        &part,
        &robot,
        &opts(StateSource::True, ParameterSet::Friction),
    )
    .unwrap_err();
    println!("joint 1 only: {e}");
    match e {
        CalibError::RankDeficient { unexcited, .. } => {
            assert_eq!(unexcited.len(), 5);
            assert!(unexcited[0].contains("joint2"));
        }
        other => panic!("{other}"),
    }
    assert!(identify(&[], &robot, &IdentifyOptions::default()).is_err());
    let bad = IdentifyOptions {
        min_speed: -1.0,
        ..IdentifyOptions::default()
    };
    assert!(matches!(
        identify(&hold, &robot, &bad),
        Err(CalibError::OutOfRange {
            what: "min speed [rad/s]",
            ..
        })
    ));
}

/// A file that is not MCAP, and an MCAP file without zfd's channels, are
/// typed errors; the CLI prints one line and exits with 2.
#[test]
fn bad_logs_are_refused() {
    let dir = std::env::temp_dir().join(format!("zfd-cal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let robot = Robot::paper_arm();
    let text = dir.join("not.mcap");
    std::fs::write(&text, "this is not an MCAP file").unwrap();
    let e = zfd::identify_log(&text, &robot, &IdentifyOptions::default(), None).unwrap_err();
    assert!(matches!(e, CalibError::Log(_)), "{e}");
    // a valid MCAP file with an unrelated channel
    let other = dir.join("other.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&other).unwrap());
        let mut w = mcap::Writer::new(f).unwrap();
        let ch = w
            .add_channel(0, "/something", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    let e = zfd::identify_log(&other, &robot, &IdentifyOptions::default(), None).unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("/joint_states"), "{e}");
    for path in [&text, &other, &dir.join("missing.mcap")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_zfd"))
            .args(["calibrate", "identify", "--from"])
            .arg(path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("zfd: error:"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 2 x 2 sweep: every pair is scored, the best is the least effort among
/// the acceptable pairs, and the CSV has a header and one line per pair.
/// Over-compensating Coulomb friction twice makes the joint run away.
#[test]
fn small_sweep_scores_pairs() {
    let robot = Robot::paper_arm();
    let mut o = SweepOptions::new(Mode::GravityFriction);
    o.coulomb_gains = vec![1.0, 2.0];
    o.viscous_gains = vec![0.5, 1.0];
    let res = sweep(&robot, &o, None).unwrap();
    print!("{}", res.summary_text());
    assert_eq!(res.points.len(), 4);
    let csv = res.to_csv();
    assert_eq!(csv.lines().count(), 5);
    let best = res.best().expect("gain 1 must be acceptable");
    for p in res.points.iter().filter(|p| p.acceptable) {
        assert!(best.effort_rms <= p.effort_rms);
    }
    assert!(res
        .points
        .iter()
        .any(|p| p.coulomb_gain == 1.0 && p.acceptable));
    assert!(matches!(
        sweep(
            &robot,
            &SweepOptions {
                joint: 9,
                ..o.clone()
            },
            None
        ),
        Err(CalibError::NoSuchJoint { joint: 10, dof: 6 })
    ));
}
