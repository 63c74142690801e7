//! Data-driven check of every algorithm against the reference files
//! `tests/data/dynamics-*.json` (Pinocchio 4.1, made by
//! `tools/gen_pinocchio_reference.py`; see tests/data/README.md).
//!
//! For each file: load the URDF its `meta.urdf_file` names (from tests/data),
//! lock `meta.locked_joints` if present, use `meta.gravity`, check the joint
//! order against `meta.joint_names`, set the drive train from
//! `meta.drive_parameters` if present, then compare every field the file has
//! that this test knows (RNEA, mass matrix, Coriolis matrix, nonlinear
//! effects, gravity, forward dynamics, the pose and the Jacobian of the last
//! joint, or of `meta.pose_joint` where the file names one, and the drive
//! fields).
//!
//! Tolerance: |ours - ref| <= 1e-9 x max(1, |ref|) per entry. The reference
//! is written with 17 significant digits and its own self-checks (meta) are
//! at 1e-15; zfd's order of operations is different but as exact, and the
//! observed errors are ~1e-14 (printed per file). 1e-9 leaves five orders of
//! magnitude for rounding growing with chain length, while any modelling
//! error (a wrong axis, origin, inertia or sign) shows at 1e-6 or more. The
//! max(1, |ref|) scale makes it relative for large entries and absolute for
//! entries near zero (a relative test on a rounding-level zero is noise).
//! Forward dynamics: 1e-8 relative to max |qdd| of the state, as light
//! distal links (wrists, fingers) make M ill-conditioned (condition numbers
//! ~1e5) and qdd amplifies rounding by the condition number.
//!
//! A file whose model zfd cannot yet load as the file describes it is listed
//! in [`NOT_YET_LOADABLE`] with the reason: the test prints it as a skip and
//! fails as soon as it loads, so that it is taken off the list and checked.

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

/// Reference files whose model zfd cannot load yet as the file describes it:
/// (file name, reason). Reported as skips; once one loads with the file's
/// joints the test fails until it is removed from here (and then passes its
/// data). Keep the reason naming what is missing.
const NOT_YET_LOADABLE: &[(&str, &str)] = &[
    (
        "dynamics-hyq.json",
        "the feet (1e-6 kg) have principal moments [~0, ~0, 3e-6] kg*m^2: refused as not \
         positive definite (lf_foot: -2.5e-22, rounding), and they break the triangle \
         inequality by 100 % (not physical; Pinocchio loads them): loads only if zfd \
         accepts such a negligible-mass link",
    ),
    (
        "dynamics-panda.json",
        "mimic joints are not simulated: with panda_finger_joint1 free, zfd refuses the \
         model naming the mimic (tests/reference_mimic.rs checks this file's data by \
         projection; the locked variant, dynamics-panda-locked-fingers.json, loads)",
    ),
    (
        "dynamics-mimic-gripper.json",
        "mimic joints are not simulated: with finger_left_joint free, zfd refuses the \
         model naming the mimic (tests/reference_mimic.rs checks this file's data by \
         projection; the locked variant loads, its follower locked with it)",
    ),
];

/// Runs every known field of one reference file against `robot`; `pose` is
/// the joint whose pose and Jacobian the file's `pose_last` and
/// `jac_sigma_min` are of.
fn check_file(robot: &Robot, data: &Value, pose: usize) -> Vec<Check> {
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
                    let h = poses[pose].to_homogeneous();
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
                    let j = jacobian(robot, &mut ws, qs, pose).unwrap().clone();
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

/// The locked joints of a meta block: an object `{name: value}` or a list of
/// `{name, value}`.
fn locked_joints(locked: &Value) -> Vec<(String, f64)> {
    match locked {
        Value::Object(m) => m
            .iter()
            .map(|(k, v)| (k.clone(), v.as_f64().expect("locked value")))
            .collect(),
        Value::Array(a) => a
            .iter()
            .map(|e| {
                (
                    e["name"].as_str().expect("locked name").to_string(),
                    e["value"].as_f64().expect("locked value"),
                )
            })
            .collect(),
        other => panic!("meta.locked_joints: unexpected {other}"),
    }
}

/// Loads the model a reference file describes, as its meta block says, and
/// the index of the joint its poses are of. `Err` says why zfd cannot load
/// it as the file describes it (load or lock refused, other joints); a
/// malformed meta block panics.
fn model_for(meta: &Value) -> Result<(Robot, usize), String> {
    let urdf = meta["urdf_file"].as_str().expect("meta.urdf_file");
    // the locks on the raw tree, as `--lock` does (a locked mimic master
    // takes its follower with it)
    let pairs = meta
        .get("locked_joints")
        .map(locked_joints)
        .unwrap_or_default();
    let refs: Vec<(&str, f64)> = pairs.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let mut robot = Robot::from_urdf_file_locked(data_dir().join(urdf), &refs)
        .map_err(|e| format!("load with locks {pairs:?}: {e}"))?;
    let g = floats(&meta["gravity"]);
    robot = robot.with_gravity([g[0], g[1], g[2]]).unwrap();
    if let Some(names) = meta.get("joint_names") {
        let names: Vec<&str> = names
            .as_array()
            .expect("meta.joint_names")
            .iter()
            .map(|x| x.as_str().expect("joint name"))
            .collect();
        if robot.joint_names() != names.as_slice() {
            return Err(format!(
                "zfd's joints {:?}, the file's {names:?}",
                robot.joint_names()
            ));
        }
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
    let pose = match meta.get("pose_joint") {
        Some(name) => {
            let name = name.as_str().expect("meta.pose_joint");
            robot
                .joint_names()
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| format!("meta.pose_joint {name:?} is not one of zfd's joints"))?
        }
        None => robot.dof() - 1,
    };
    Ok((robot, pose))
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

fn file_name(path: &Path) -> String {
    path.file_name().unwrap().to_string_lossy().into_owned()
}

fn read_doc(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_reference_file_matches() {
    let files = reference_files();
    assert!(
        files.len() >= 2,
        "expected the paper-arm and ur5 reference files"
    );
    let names: Vec<String> = files.iter().map(|p| file_name(p)).collect();
    for (listed, _) in NOT_YET_LOADABLE {
        assert!(
            names.iter().any(|n| n == listed),
            "NOT_YET_LOADABLE names {listed}, which is not in tests/data: remove it"
        );
    }
    let (mut checked, mut skipped) = (Vec::new(), Vec::new());
    for (path, name) in files.iter().zip(&names) {
        let doc = read_doc(path);
        let listed = NOT_YET_LOADABLE.iter().find(|(f, _)| f == name);
        let (robot, pose) = match (model_for(&doc["meta"]), listed) {
            (Ok(loaded), None) => loaded,
            (Err(e), None) => panic!("{name}: zfd cannot load its model: {e}"),
            (Err(e), Some((_, why))) => {
                println!("{name}: SKIPPED, not loadable yet: {why}\n  (zfd says: {e})");
                skipped.push(name.as_str());
                continue;
            }
            (Ok(_), Some(_)) => panic!(
                "{name} now loads as the file describes it: remove it from NOT_YET_LOADABLE \
                 in tests/reference_dynamics.rs so that its data is checked"
            ),
        };
        let worst = check_file(&robot, &doc["data"], pose);
        println!("{name}: {} joints", robot.dof());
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
        checked.push(name.as_str());
    }
    println!(
        "checked {} reference files: {}\nskipped {} (NOT_YET_LOADABLE): {}",
        checked.len(),
        checked.join(", "),
        skipped.len(),
        skipped.join(", ")
    );
}

/// Every URDF in tests/data is the model of at least one reference file, so
/// no test robot goes without its Pinocchio check.
#[test]
fn every_urdf_has_reference_data() {
    let used: Vec<String> = reference_files()
        .iter()
        .map(|p| {
            read_doc(p)["meta"]["urdf_file"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    for entry in std::fs::read_dir(data_dir()).unwrap() {
        let name = file_name(&entry.unwrap().path());
        if name.ends_with(".urdf") {
            assert!(
                used.contains(&name),
                "tests/data/{name} has no dynamics-*.json: add it to \
                 tools/gen_pinocchio_reference.py and run it"
            );
        }
    }
}

/// The built-in MDH paper arm is the same robot as the URDF Pinocchio used:
/// it must pass the same reference file.
#[test]
fn builtin_paper_arm_matches_reference() {
    let doc = read_doc(&data_dir().join("dynamics-paper-arm.json"));
    let robot = Robot::paper_arm();
    let worst = check_file(&robot, &doc["data"], robot.dof() - 1);
    for c in &worst {
        println!(
            "  {:<18} {:>4} states, max error {:.2e}",
            c.field, c.count, c.max_err
        );
    }
}
