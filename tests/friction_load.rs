//! Friction as real joints have it, in the plant (issue 17, item 3): the
//! load-dependent Coulomb friction `Fc + mu |G_j(q)|` identified and
//! compensated, the thermal drift of a warm-up, a Stribeck breakaway of 3
//! in the plant, and the options' and model files' checks.
//!
//! The true load coefficient is 0.1 on every joint (`--load-friction 0.1`:
//! the plant has it, the controller's model has not, unless identified).
//! Runs: `friction-sweep-load` (62 s: the sweep at two poses with other
//! gravity loads) with ideal sensors, every 10th tick kept.

mod common;

use std::process::Command;

use zfd::{
    identify, run, FrictionEffects, FrictionModel, IdentifyOptions, ParameterSet, PlantOptions,
    ScenarioKind, SimConfig, SimOptions, StateSource, Summary, TickRecord, VirtualHardware,
};
use zfd_core::{JointFriction, ModelFile, Robot};

/// The true load coefficient of the runs.
const MU: f64 = 0.1;

fn sim(robot: &Robot, scenario: ScenarioKind, edit: impl FnOnce(&mut SimConfig)) -> SimConfig {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    edit(&mut cfg);
    cfg
}

fn summary(cfg: &SimConfig) -> Summary {
    run(cfg, None, None).unwrap().summary
}

/// The load sweep on `robot` with the true load coefficient [`MU`], ideal
/// sensors, every 10th tick.
fn load_sweep(robot: &Robot) -> Vec<TickRecord> {
    let cfg = sim(robot, ScenarioKind::FrictionSweepLoad, |c| {
        c.noise = None;
        c.trace_decimate = 10;
        c.friction_effects.load = Some(MU);
    });
    let out = run(&cfg, None, None).unwrap();
    assert!(out.summary.reached_target, "{:?}", out.summary);
    out.trace
}

/// Identifies `robot`'s friction with the load term from its load sweep;
/// checks the load coefficient of every joint it fitted (and that at least
/// `must` are among them) within 10 %, and returns the identified model.
///
/// 10 %: the goal of the issue; without noise the fit is within 0.1 % on
/// the paper arm (what remains is the Stribeck excess the model leaves out
/// and the finite differences, as for the other friction parameters).
fn identified(label: &str, robot: &Robot, must: &[usize]) -> Robot {
    let recs = load_sweep(robot);
    let opts = IdentifyOptions {
        state: StateSource::True,
        parameters: ParameterSet::Friction,
        friction_model: FrictionModel::Load,
        ..IdentifyOptions::default()
    };
    let ident = identify(&recs, robot, &opts).unwrap();
    print!("{label}: {}", ident.report());
    let names = robot.joint_names();
    for (j, f) in ident.friction.iter().enumerate() {
        let skipped = ident
            .notes
            .iter()
            .any(|n| n.starts_with(&format!("load coefficient of {} not fitted", names[j])));
        if skipped {
            assert!(!must.contains(&j), "{label} {}: not fitted", names[j]);
            assert_eq!(f.load, 0.0);
            continue;
        }
        let e = (f.load - MU).abs() / MU;
        println!(
            "{label} {}: mu {:.5} ({:.3} %)",
            names[j],
            f.load,
            100.0 * e
        );
        assert!(e < 0.1, "{label} {}: mu {} against {MU}", names[j], f.load);
    }
    ident.identified_robot(robot).unwrap()
}

/// The compensator on `model` dragging the true arm `robot` (with the load
/// coefficient [`MU`]) in `drag-j2`: its summary.
fn drag_with(robot: &Robot, model: &Robot) -> Summary {
    summary(&sim(model, ScenarioKind::DragJ2, |c| {
        c.plant_friction = Some(robot.friction().to_vec());
        c.friction_effects.load = Some(MU);
    }))
}

/// On the paper arm and on the UR10: the load coefficient is identified
/// within 10 % on every joint whose gravity load the sweep varies (the
/// shoulder and elbow at least; a vertical base joint has none), and the
/// identified (load-aware) compensator needs less effort than the
/// load-blind model to drag the shoulder at `drag-j2`'s pose, where it
/// carries its largest gravity load (18.7 N*m on the paper arm: `mu |G|` =
/// 1.9 N*m on a 3 N*m Coulomb level).
#[test]
fn load_coefficient_is_identified_and_the_load_aware_compensator_helps() {
    for (label, robot) in [("paper arm", Robot::paper_arm()), ("UR10", common::ur10())] {
        let aware = identified(label, &robot, &[1, 2]);
        let blind = drag_with(&robot, &robot);
        let with = drag_with(&robot, &aware);
        let (eb, ea) = (blind.effort_rms.unwrap(), with.effort_rms.unwrap());
        println!(
            "{label} drag-j2, true mu {MU}: effort rms load-blind {eb:.4}, load-aware {ea:.4} N*m"
        );
        assert!(with.reached_target && blind.reached_target);
        assert!(ea < 0.8 * eb, "{label}: {ea} vs {eb}");
    }
}

/// The warm-up: `drag-cycle` with the thermal model 10 times faster for
/// 60 s, about the default 10 min warm-up (`docs/calibration.md` has the
/// full run: thermal factor 0.795 of the dragged joint, effort RMS 0.64
/// -> 0.94 N*m). The dragged joint's friction falls by 15-25 % (the
/// default parameters' -20 % +- the compressed run's difference), the
/// joints that do not move stay cold, and the effort drifts up: the
/// compensator, fitted cold, now overcompensates and the hand holds it
/// back (cold, the same run's effort does not drift: within 1 %).
#[test]
fn warm_up_drifts_the_feel() {
    let robot = Robot::paper_arm();
    let warm = summary(&sim(&robot, ScenarioKind::DragCycle, |c| {
        c.duration = 60.0;
        c.friction_effects.thermal = zfd::ThermalSetting::On(zfd::Thermal::default().sped_up(10.0));
    }));
    let cold = summary(&sim(&robot, ScenarioKind::DragCycle, |c| c.duration = 60.0));
    let k = warm.friction_factor.clone().unwrap();
    let (f0, f1) = (
        warm.effort_rms_first.unwrap(),
        warm.effort_rms_last.unwrap(),
    );
    let (c0, c1) = (
        cold.effort_rms_first.unwrap(),
        cold.effort_rms_last.unwrap(),
    );
    println!("thermal factors {k:.4?}; effort rms first/last 20 s: warm {f0:.4} -> {f1:.4}, cold {c0:.4} -> {c1:.4} N*m");
    assert!(warm.reached_target && cold.reached_target);
    assert!((0.75..0.85).contains(&k[1]), "{}", k[1]);
    for (j, &x) in k.iter().enumerate() {
        if j != 1 {
            assert!(x > 0.999, "joint {j}: {x}");
        }
    }
    assert!(f1 > 1.2 * f0, "{f0} -> {f1}");
    assert!((c1 - c0).abs() < 0.01 * c0, "{c0} -> {c1}");
    assert!(cold.friction_factor.is_none());
}

/// A breakaway of 3 times the Coulomb level (the largest the plant takes)
/// is stable: the plant takes the substeps it needs (more than at 1.2 on
/// the UR10, whose stiff wrists already need several), `hold` stays put
/// within 0.1 mrad and `drag-j2` reaches its target, on both arms; with
/// a load term too.
#[test]
fn stribeck_ratio_three_is_stable() {
    for (label, robot) in [("paper arm", Robot::paper_arm()), ("UR10", common::ur10())] {
        let q0 = ScenarioKind::Hold.initial_q(&robot);
        let substeps = |ratio: f64, load: Option<f64>| {
            let opts = PlantOptions {
                stribeck_ratio: ratio,
                effects: FrictionEffects {
                    load,
                    ..FrictionEffects::default()
                },
                ..PlantOptions::default()
            };
            VirtualHardware::new(&robot, &q0, opts).unwrap().substeps()
        };
        let (s12, s3, s3l) = (
            substeps(1.2, None),
            substeps(3.0, None),
            substeps(3.0, Some(MU)),
        );
        println!("{label}: substeps {s12} at ratio 1.2, {s3} at 3, {s3l} at 3 with mu {MU}");
        assert!(s3 >= s12 && s3l >= s3);
        for load in [None, Some(MU)] {
            let hold = summary(&sim(&robot, ScenarioKind::Hold, |c| {
                c.stribeck_ratio = 3.0;
                c.friction_effects.load = load;
            }));
            let drag = summary(&sim(&robot, ScenarioKind::DragJ2, |c| {
                c.stribeck_ratio = 3.0;
                c.friction_effects.load = load;
            }));
            let err = hold.max_hold_error.unwrap();
            println!(
                "{label} ratio 3, load {load:?}: hold error {err:.2e} rad, drag effort rms {:.3}",
                drag.effort_rms.unwrap()
            );
            assert!(hold.final_q.iter().all(|q| q.is_finite()));
            assert!(err < 1e-4, "{err}");
            assert!(drag.reached_target, "{label}: {drag:?}");
        }
    }
}

/// A drives file's `joints.NAME.friction.load` sets the joint's load
/// coefficient (and keeps the rest of its friction); a bad one is refused.
#[test]
fn drives_file_gives_a_load_coefficient() {
    let base = common::ur10();
    let text = r#"{"joints": {"shoulder_lift_joint": {"friction": {"load": 0.08}}}}"#;
    let d = zfd_core::DrivesFile::from_json_str(text).unwrap();
    let r = base.with_drives_file(&d).unwrap();
    let j = r
        .joint_names()
        .iter()
        .position(|n| n == "shoulder_lift_joint")
        .unwrap();
    assert_eq!(r.friction()[j].load, 0.08);
    assert_eq!(
        r.friction()[j].coulomb_positive,
        base.friction()[j].coulomb_positive
    );
    let bad = text.replace("0.08", "1.5");
    let d = zfd_core::DrivesFile::from_json_str(&bad).unwrap();
    assert!(base.with_drives_file(&d).is_err());
}

/// A model file's `friction.load` reads back bit for bit (MDH and tree
/// form), and the compensator's Coulomb level at a state has the load term.
#[test]
fn load_coefficient_round_trips_and_is_compensated() {
    for robot in [Robot::paper_arm(), common::ur10()] {
        let fr: Vec<JointFriction> = robot
            .friction()
            .iter()
            .enumerate()
            .map(|(j, f)| JointFriction {
                load: 0.01 + 0.0123 * j as f64,
                ..*f
            })
            .collect();
        let r = robot.with_friction(&fr).unwrap();
        let text = r.to_model_file().to_json_string();
        assert!(text.contains("\"load\""));
        let back = ModelFile::from_json_str(&text).unwrap().to_robot().unwrap();
        assert_eq!(back.friction(), r.friction());
        let q = ScenarioKind::DragJ2.initial_q(&r);
        let mut comp = zfd_core::Compensator::new(&r, zfd_core::Mode::Full);
        let g = comp
            .compute(&q, &vec![0.5; r.dof()], &vec![0.0; r.dof()])
            .unwrap()
            .nominal_gravity
            .clone();
        for (j, f) in fr.iter().enumerate() {
            let (fc, fs) = comp.coulomb_levels(j, 1.0);
            assert_eq!(fc, f.coulomb_positive + f.load * g[j].abs());
            assert!(fs >= fc);
        }
    }
}

/// Hostile input: bad values of the new options are refused by name (a
/// typed error), on the command line with one line and exit code 2; a
/// model file's bad or misspelt load coefficient too.
#[test]
fn bad_friction_settings_are_refused() {
    let robot = Robot::paper_arm();
    let bad = [
        ("stribeck_ratio", f64::NAN),
        ("stribeck_ratio", 0.5),
        ("stribeck_ratio", 3.5),
        ("load_friction", -0.1),
        ("load_friction", 1.5),
        ("load_friction", f64::INFINITY),
        ("thermal_speedup", 0.0),
        ("thermal_speedup", f64::NAN),
        ("thermal_speedup", 1e9),
    ];
    for (what, v) in bad {
        let mut o = SimOptions::default();
        match what {
            "stribeck_ratio" => o.stribeck_ratio = v,
            "load_friction" => o.load_friction = Some(v),
            _ => o.thermal_speedup = Some(v),
        }
        match o.to_config(robot.clone()) {
            Err(zfd::OptionsError::OutOfRange { what: w, .. }) => assert_eq!(w, what),
            other => panic!("{what} = {v}: {other:?}"),
        }
    }
    for args in [
        ["--stribeck-ratio", "4"],
        ["--stribeck-ratio", "NaN"],
        ["--load-friction", "-1"],
        ["--load-friction", "2"],
        ["--thermal-speedup", "-3"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_zfd"))
            .args(["simulate", "--duration", "0.01"])
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
    let text = robot.to_model_file().to_json_string();
    let with =
        |field: &str| text.replacen("\"coulomb\":", &format!("{field}\n    \"coulomb\":"), 1);
    for field in [
        "\"load\": [2, 0, 0, 0, 0, 0],",
        "\"load\": [-0.1, 0, 0, 0, 0, 0],",
        "\"load\": [0.1, 0.1],",
        "\"lod\": [0.1, 0, 0, 0, 0, 0],",
    ] {
        let t = with(field);
        assert_ne!(t, text);
        let r = ModelFile::from_json_str(&t).and_then(|m| m.to_robot());
        assert!(r.is_err(), "{field}");
    }
    // the same model file on the command line: one line, exit code 2
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad-load.json");
    std::fs::write(&path, with("\"load\": [2, 0, 0, 0, 0, 0],")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(["simulate", "--duration", "0.01", "--robot"])
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("load"), "{err}");
    let ok = with("\"load\": [0, 0.1, 0.1, 0, 0, 0],");
    let r = ModelFile::from_json_str(&ok).unwrap().to_robot().unwrap();
    assert_eq!(r.friction()[1].load, 0.1);
}

/// The thermal model in the model file (`friction.thermal`): read back bit
/// for bit, bad values and unknown keys refused; a run of such a model warms
/// without `--thermal`, `--no-thermal` keeps it cold, and `--thermal-speedup`
/// speeds up the model's own parameters.
#[test]
fn thermal_model_in_the_model_file() {
    let th = zfd::Thermal {
        alpha: 0.02,
        ..zfd::Thermal::default()
    };
    let r = Robot::paper_arm().with_friction_thermal(Some(th)).unwrap();
    let text = r.to_model_file().to_json_string();
    let back = ModelFile::from_json_str(&text).unwrap().to_robot().unwrap();
    assert_eq!(back.friction_thermal(), Some(th));
    assert!(back
        .with_friction_thermal(Some(zfd::Thermal {
            max_drop: 1.0,
            ..th
        }))
        .is_err());
    for bad in ["\"alpha\": -0.02", "\"alpha\": 0.02, \"beta\": 1"] {
        let t = text.replacen("\"alpha\": 0.02", bad, 1);
        assert_ne!(t, text);
        assert!(
            ModelFile::from_json_str(&t)
                .and_then(|m| m.to_robot())
                .is_err(),
            "{bad}"
        );
    }
    let factor = |thermal: Option<bool>, speedup: Option<f64>| {
        let o = SimOptions {
            scenario: "drag-cycle".into(),
            duration: Some(20.0),
            thermal,
            thermal_speedup: speedup,
            ..SimOptions::default()
        };
        let cfg = o.to_config(back.clone()).unwrap();
        summary(&cfg).friction_factor.map(|k| k[1])
    };
    let (model, off, fast) = (
        factor(None, None),
        factor(Some(false), None),
        factor(None, Some(30.0)),
    );
    println!("joint 2's factor after 20 s: model's {model:?}, --no-thermal {off:?}, 30 times faster {fast:?}");
    assert!(model.unwrap() < 1.0 && off.is_none());
    // 600 s of the model's doubled alpha: about twice the default's drop
    assert!((0.55..0.7).contains(&fast.unwrap()), "{fast:?}");
    let o = SimOptions {
        thermal: Some(false),
        thermal_speedup: Some(10.0),
        ..SimOptions::default()
    };
    assert!(o.to_config(back).is_err());
}
