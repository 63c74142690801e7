//! Data-driven check of every algorithm against the reference files
//! `tests/data/dynamics-*.json` (Pinocchio 4.1; see tests/data/README.md).
//!
//! For each file: load the URDF its `meta.urdf_file` names (from tests/data),
//! lock `meta.locked_joints` if present, use `meta.gravity`, set the drive
//! train from `meta.drive_parameters` if present, then compare every field
//! the file has that this test knows. Tolerance: |ours - ref| <= 1e-9 x
//! max(1, |ref|) per entry (the reference is written with 17 significant
//! digits and its own self-checks are at 1e-15; 1e-9 leaves room for the
//! different but exact operation order), forward dynamics to 1e-8 relative
//! to max |qdd| of the state (the light wrist makes H ill-conditioned, so
//! qdd amplifies rounding by the condition number ~1e5).

use std::path::{Path, PathBuf};

use serde_json::Value;
use zfd_core::{
    coriolis_matrix, fk, forward_dynamics, forward_dynamics_armature, gravity_torque, jacobian,
    mass_matrix, nonlinear_effects, rnea, Compensator, DriveTrain, Gains, Mode, Robot, SignModel,
    Workspace,
};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

fn vecs(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("array of states")
        .iter()
        .map(|s| {
            s.as_array()
                .expect("state")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

struct Check {
    field: String,
    max_err: f64,
    count: usize,
}

fn cmp(
    field: &str,
    ours: &[f64],
    reference: &[f64],
    tol: f64,
    worst: &mut Vec<Check>,
    state: usize,
) {
    assert_eq!(ours.len(), reference.len(), "{field}: length");
    let mut max_err = 0.0f64;
    for (o, r) in ours.iter().zip(reference) {
        let e = (o - r).abs() / r.abs().max(1.0);
        max_err = max_err.max(e);
    }
    assert!(
        max_err <= tol,
        "{field}, state {state}: max scaled error {max_err:e} > {tol:e}\n ours {ours:?}\n ref  {reference:?}"
    );
    match worst.iter_mut().find(|c| c.field == field) {
        Some(c) => {
            c.max_err = c.max_err.max(max_err);
            c.count += 1;
        }
        None => worst.push(Check {
            field: field.into(),
            max_err,
            count: 1,
        }),
    }
}

fn rel_cmp(
    field: &str,
    ours: &[f64],
    reference: &[f64],
    tol: f64,
    worst: &mut Vec<Check>,
    state: usize,
) {
    let scale = reference.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let err = ours
        .iter()
        .zip(reference)
        .fold(0.0f64, |m, (o, r)| m.max((o - r).abs()))
        / scale;
    assert!(
        err <= tol,
        "{field}, state {state}: relative error {err:e} > {tol:e}"
    );
    match worst.iter_mut().find(|c| c.field == field) {
        Some(c) => {
            c.max_err = c.max_err.max(err);
            c.count += 1;
        }
        None => worst.push(Check {
            field: field.into(),
            max_err: err,
            count: 1,
        }),
    }
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

const INPUTS: [&str; 5] = ["label", "q", "v", "a", "tau_aba"];

/// Runs every known field of one reference file against `robot`.
fn check_file(robot: &Robot, data: &Value) -> Vec<Check> {
    let n = robot.dof();
    let get = |k: &str| data.get(k).map(vecs);
    let q = get("q").expect("q");
    let v = get("v").expect("v");
    let a = get("a").expect("a");
    let tau_aba = get("tau_aba");
    let mut ws = Workspace::new(robot);
    let mut comp = Compensator::new(robot, Mode::Full)
        .with_sign_model(SignModel::Sign)
        .unwrap()
        .with_gains(Gains::for_mode(Mode::Full))
        .unwrap();
    let mut worst = Vec::new();
    let tol = 1e-9;
    let known: &[&str] = &[
        "tau",
        "M",
        "C",
        "nle",
        "g",
        "qdd_aba",
        "pose_last",
        "tau_friction",
        "tau_motor",
        "tau_joint_drive",
        "tau_armature",
        "M_armature",
        "qdd_aba_armature",
        "qdd_drive",
        "jac_sigma_min",
    ];
    for key in data.as_object().unwrap().keys() {
        assert!(
            INPUTS.contains(&key.as_str()) || known.contains(&key.as_str()),
            "reference field {key:?} is not known to this test: teach it"
        );
    }
    for s in 0..q.len() {
        let (qs, vs, as_) = (&q[s], &v[s], &a[s]);
        assert_eq!(qs.len(), n);
        for key in known {
            let Some(field) = data.get(*key) else {
                continue;
            };
            let field = &field[s];
            match *key {
                "tau" => {
                    let t = rnea(robot, &mut ws, qs, vs, as_).unwrap();
                    cmp(key, t.as_slice(), &floats(field), tol, &mut worst, s);
                }
                "M" => {
                    let m = mass_matrix(robot, &mut ws, qs).unwrap();
                    cmp(key, &row_major(m), &floats(field), tol, &mut worst, s);
                }
                "C" => {
                    let c = coriolis_matrix(robot, &mut ws, qs, vs).unwrap();
                    cmp(key, &row_major(c), &floats(field), tol, &mut worst, s);
                }
                "nle" => {
                    let t = nonlinear_effects(robot, &mut ws, qs, vs).unwrap();
                    cmp(key, t.as_slice(), &floats(field), tol, &mut worst, s);
                }
                "g" => {
                    let t = gravity_torque(robot, &mut ws, qs).unwrap();
                    cmp(key, t.as_slice(), &floats(field), tol, &mut worst, s);
                }
                "qdd_aba" => {
                    let tau = &tau_aba.as_ref().expect("tau_aba")[s];
                    let t = forward_dynamics(robot, &mut ws, qs, vs, tau).unwrap();
                    rel_cmp(key, t.as_slice(), &floats(field), 1e-8, &mut worst, s);
                }
                "qdd_aba_armature" => {
                    let tau = &tau_aba.as_ref().expect("tau_aba")[s];
                    let t = forward_dynamics_armature(robot, &mut ws, qs, vs, tau).unwrap();
                    rel_cmp(key, t.as_slice(), &floats(field), 1e-8, &mut worst, s);
                }
                "qdd_drive" => {
                    let tau = &tau_aba.as_ref().expect("tau_aba")[s];
                    let fr: Vec<f64> = (0..n)
                        .map(|i| tau[i] - robot.friction()[i].torque(vs[i], &SignModel::Sign))
                        .collect();
                    let t = forward_dynamics_armature(robot, &mut ws, qs, vs, &fr).unwrap();
                    rel_cmp(key, t.as_slice(), &floats(field), 1e-8, &mut worst, s);
                }
                "pose_last" => {
                    let poses = fk(robot, &mut ws, qs).unwrap();
                    let h = poses[n - 1].to_homogeneous();
                    let mut rm = Vec::new();
                    for i in 0..4 {
                        for j in 0..4 {
                            rm.push(h[(i, j)]);
                        }
                    }
                    cmp(key, &rm, &floats(field), tol, &mut worst, s);
                }
                "tau_friction" => {
                    let t: Vec<f64> = (0..n)
                        .map(|i| robot.friction()[i].torque(vs[i], &SignModel::Sign))
                        .collect();
                    cmp(key, &t, &floats(field), tol, &mut worst, s);
                }
                "tau_motor" => {
                    let t = comp.compute(qs, vs, as_).unwrap();
                    cmp(
                        key,
                        t.tau_motor.as_slice(),
                        &floats(field),
                        tol,
                        &mut worst,
                        s,
                    );
                }
                "tau_joint_drive" => {
                    let t = comp.compute(qs, vs, as_).unwrap();
                    cmp(
                        key,
                        t.tau_joint.as_slice(),
                        &floats(field),
                        tol,
                        &mut worst,
                        s,
                    );
                }
                "tau_armature" => {
                    let arm = robot.armature();
                    let t = rnea(robot, &mut ws, qs, vs, as_).unwrap();
                    let t: Vec<f64> = (0..n).map(|i| t[i] + arm[i] * as_[i]).collect();
                    cmp(key, &t, &floats(field), tol, &mut worst, s);
                }
                "M_armature" => {
                    let arm = robot.armature();
                    let mut m = mass_matrix(robot, &mut ws, qs).unwrap().clone();
                    for i in 0..n {
                        m[(i, i)] += arm[i];
                    }
                    cmp(key, &row_major(&m), &floats(field), tol, &mut worst, s);
                }
                "jac_sigma_min" => {
                    let j = jacobian(robot, &mut ws, qs, n - 1).unwrap().clone();
                    let sv = j.svd(false, false).singular_values;
                    let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
                    // singular values are well conditioned: error <= ||dJ||
                    cmp(key, &[smin], &[field.as_f64().unwrap()], tol, &mut worst, s);
                }
                _ => unreachable!(),
            }
        }
    }
    worst
}

/// Loads the model a reference file describes, as its meta block says.
fn model_for(meta: &Value) -> Robot {
    let urdf = meta["urdf_file"].as_str().expect("meta.urdf_file");
    let mut robot =
        Robot::from_urdf_file(data_dir().join(urdf)).unwrap_or_else(|e| panic!("{urdf}: {e}"));
    if let Some(locked) = meta.get("locked_joints") {
        let pairs: Vec<(String, f64)> = match locked {
            Value::Object(m) => m
                .iter()
                .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
                .collect(),
            Value::Array(a) => a
                .iter()
                .map(|e| {
                    (
                        e["name"].as_str().unwrap().to_string(),
                        e["value"].as_f64().unwrap(),
                    )
                })
                .collect(),
            other => panic!("meta.locked_joints: unexpected {other}"),
        };
        let refs: Vec<(&str, f64)> = pairs.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        robot = robot.with_locked_joints(&refs).unwrap();
    }
    let g = floats(&meta["gravity"]);
    robot = robot.with_gravity([g[0], g[1], g[2]]).unwrap();
    if let Some(names) = meta.get("joint_names") {
        let names: Vec<&str> = names
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect();
        assert_eq!(robot.joint_names(), names.as_slice(), "joint order");
    }
    if let Some(dp) = meta.get("drive_parameters") {
        let r = floats(&dp["gear_ratio_r"]);
        let jm = floats(&dp["rotor_inertia_Jm"]);
        let drive: Vec<DriveTrain> = r
            .iter()
            .zip(&jm)
            .map(|(&gear_ratio, &rotor_inertia)| DriveTrain {
                gear_ratio,
                rotor_inertia,
                motor: None,
            })
            .collect();
        robot = robot.with_drive(&drive).unwrap();
        let fv = floats(&dp["viscous_Fv"]);
        let fc = floats(&dp["coulomb_Fc"]);
        for (i, f) in robot.friction().iter().enumerate() {
            assert_eq!(
                (f.viscous, f.coulomb_positive),
                (fv[i], fc[i]),
                "URDF <dynamics> vs meta"
            );
        }
    }
    robot
}

fn reference_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(data_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("dynamics-") && n.ends_with(".json")
        })
        .collect();
    files.sort();
    files
}

#[test]
fn every_reference_file_matches() {
    let files = reference_files();
    assert!(
        files.len() >= 2,
        "expected the paper-arm and ur5 reference files"
    );
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let doc: Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let robot = model_for(&doc["meta"]);
        let worst = check_file(&robot, &doc["data"]);
        println!("{}:", path.display());
        for c in &worst {
            println!(
                "  {:<18} {:>4} states, max error {:.2e}",
                c.field, c.count, c.max_err
            );
        }
        assert!(
            worst.iter().any(|c| c.field == "tau"),
            "no field was checked"
        );
    }
}

/// The built-in MDH paper arm is the same robot as the URDF Pinocchio used:
/// it must pass the same reference file.
#[test]
fn builtin_paper_arm_matches_reference() {
    let text = std::fs::read_to_string(data_dir().join("dynamics-paper-arm.json")).unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    let robot = Robot::paper_arm();
    let worst = check_file(&robot, &doc["data"]);
    for c in &worst {
        println!(
            "  {:<18} {:>4} states, max error {:.2e}",
            c.field, c.count, c.max_err
        );
    }
}
