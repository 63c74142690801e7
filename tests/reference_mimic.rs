//! The Pinocchio reference data of the mimic models (`tests/data/dynamics-*.json`
//! whose meta has `mimic_joints`, made with `buildModelFromUrdf(..., mimic=True)`)
//! checked against zfd's dynamics of the same URDF with its `<mimic>` tags
//! removed, projected onto the independent joints.
//!
//! With the mimic map q_full = G q + o (G: identity on the independent
//! joints, the multiplier in the master's column of each mimicking joint's
//! row; o: the offsets), v_full = G v, a_full = G a, and because G is
//! constant: tau = G^T tau_full, M = G^T M_full G, C = G^T C_full G (the
//! Christoffel form carries over), g = G^T g_full, nle = G^T nle_full, and
//! qdd = M^-1 (tau_aba - nle). A file with `locked_joints` locks each
//! listed master and, in the model without mimic, its mimicking joint at
//! multiplier * value + offset.
//!
//! This checks the mimic reference data with zfd as it is (mimic joints not
//! implemented), independently of how the loader will implement them; the
//! same files are checked directly by `tests/reference_dynamics.rs` once zfd
//! loads mimic models. Tolerances as there: 1e-9 x max(1, |ref|) per entry,
//! forward dynamics 1e-8 relative to max |qdd| of the state.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use zfd_core::{
    coriolis_matrix, fk, gravity_torque, mass_matrix, nonlinear_effects, rnea, Robot, Workspace,
};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The URDF text without its `<mimic .../>` elements (self-closing, as in
/// every URDF here).
fn strip_mimic(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("<mimic") {
        out.push_str(&rest[..start]);
        let end = rest[start..].find("/>").expect("self-closing <mimic/>");
        rest = &rest[start + end + 2..];
    }
    out.push_str(rest);
    out
}

struct MimicTag {
    name: String,
    master: String,
    multiplier: f64,
    offset: f64,
}

fn mimic_tags(meta: &Value) -> Vec<MimicTag> {
    meta["mimic_joints"]
        .as_array()
        .expect("meta.mimic_joints")
        .iter()
        .map(|t| MimicTag {
            name: t["name"].as_str().unwrap().into(),
            master: t["master"].as_str().unwrap().into(),
            multiplier: t["multiplier"].as_f64().unwrap(),
            offset: t["offset"].as_f64().unwrap(),
        })
        .collect()
}

/// Max over entries of |ours - ref| / max(1, |ref|).
fn scaled_err(ours: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(ours.len(), reference.len());
    ours.iter()
        .zip(reference)
        .fold(0.0, |m, (o, r)| m.max((o - r).abs() / r.abs().max(1.0)))
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

fn reference_files_with_mimic() -> Vec<(PathBuf, Value)> {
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
        .into_iter()
        .map(|p| {
            let doc: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            (p, doc)
        })
        .filter(|(_, doc)| doc["meta"].get("mimic_joints").is_some())
        .collect()
}

/// Checks one unlocked mimic file through the projection; returns the worst
/// error per field.
fn check_projected(full: &Robot, meta: &Value, data: &Value) -> Vec<(&'static str, f64)> {
    let tags = mimic_tags(meta);
    let names = floats_names(&meta["joint_names"]);
    let full_names = full.joint_names();
    let (nf, n) = (full.dof(), names.len());
    let mut g = DMatrix::<f64>::zeros(nf, n);
    let mut off = DVector::<f64>::zeros(nf);
    for (i, fname) in full_names.iter().enumerate() {
        if let Some(k) = names.iter().position(|x| x == fname) {
            g[(i, k)] = 1.0;
        }
    }
    for t in &tags {
        let i = full_names.iter().position(|x| *x == t.name).unwrap();
        let k = names.iter().position(|x| *x == t.master).unwrap();
        g[(i, k)] = t.multiplier;
        off[i] = t.offset;
    }
    assert_eq!(
        (0..nf)
            .filter(|&i| g.row(i).iter().all(|&x| x == 0.0))
            .count(),
        0,
        "every joint of the model without mimic is independent or mimics one"
    );
    let pose_joint = meta["pose_joint"].as_str().unwrap_or(&names[n - 1]);
    let pose_idx = full_names.iter().position(|x| x == pose_joint).unwrap();
    let mut ws = Workspace::new(full);
    let mut worst = vec![
        ("tau", 0.0),
        ("M", 0.0),
        ("C", 0.0),
        ("g", 0.0),
        ("nle", 0.0),
        ("qdd_aba", 0.0),
        ("pose_last", 0.0),
    ];
    let count = data["q"].as_array().unwrap().len();
    for s in 0..count {
        let get = |k: &str| DVector::from_vec(floats(&data[k][s]));
        let (q, v, a) = (get("q"), get("v"), get("a"));
        let qf = &g * &q + &off;
        let (vf, af) = (&g * &v, &g * &a);
        let gt = g.transpose();
        let tau = &gt * rnea(full, &mut ws, qf.as_slice(), vf.as_slice(), af.as_slice()).unwrap();
        let m = &gt * mass_matrix(full, &mut ws, qf.as_slice()).unwrap() * &g;
        let c = &gt * coriolis_matrix(full, &mut ws, qf.as_slice(), vf.as_slice()).unwrap() * &g;
        let grav = &gt * gravity_torque(full, &mut ws, qf.as_slice()).unwrap();
        let nle = &gt * nonlinear_effects(full, &mut ws, qf.as_slice(), vf.as_slice()).unwrap();
        let qdd = m
            .clone()
            .cholesky()
            .expect("M positive definite")
            .solve(&(get("tau_aba") - &nle));
        let pose = fk(full, &mut ws, qf.as_slice()).unwrap()[pose_idx].to_homogeneous();
        let pose: Vec<f64> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| pose[(i, j)])
            .collect();
        let qdd_ref = floats(&data["qdd_aba"][s]);
        let qdd_scale = qdd_ref.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let qdd_err = qdd
            .iter()
            .zip(&qdd_ref)
            .fold(0.0f64, |m, (o, r)| m.max((o - r).abs()))
            / qdd_scale;
        let errs = [
            scaled_err(tau.as_slice(), &floats(&data["tau"][s])),
            scaled_err(&row_major(&m), &floats(&data["M"][s])),
            scaled_err(&row_major(&c), &floats(&data["C"][s])),
            scaled_err(grav.as_slice(), &floats(&data["g"][s])),
            scaled_err(nle.as_slice(), &floats(&data["nle"][s])),
            qdd_err,
            scaled_err(&pose, &floats(&data["pose_last"][s])),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            w.1 = f64::max(w.1, e);
        }
    }
    worst
}

fn floats_names(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

/// The model without mimic that a locked mimic file describes: each listed
/// master locked at its value, its mimicking joints where they follow.
fn locked_without_mimic(full: &Robot, meta: &Value) -> Robot {
    let tags = mimic_tags(meta);
    let mut lock: Vec<(String, f64)> = Vec::new();
    for (name, value) in meta["locked_joints"].as_object().expect("locked_joints") {
        let value = value.as_f64().unwrap();
        lock.push((name.clone(), value));
        for t in tags.iter().filter(|t| &t.master == name) {
            lock.push((t.name.clone(), t.multiplier * value + t.offset));
        }
    }
    let refs: Vec<(&str, f64)> = lock.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    full.with_locked_joints(&refs).unwrap()
}

#[test]
fn mimic_reference_data_matches_the_projected_model_without_mimic() {
    let files = reference_files_with_mimic();
    assert!(
        files.len() >= 3,
        "expected the Panda and mimic-gripper files (unlocked and locked)"
    );
    for (path, doc) in files {
        let (meta, data) = (&doc["meta"], &doc["data"]);
        let text =
            std::fs::read_to_string(data_dir().join(meta["urdf_file"].as_str().unwrap())).unwrap();
        let mut full = Robot::from_urdf_str(&strip_mimic(&text)).unwrap();
        let grav = floats(&meta["gravity"]);
        full = full.with_gravity([grav[0], grav[1], grav[2]]).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let worst = if meta.get("locked_joints").is_some() {
            // locked: the mimic is gone, compare directly (identity map)
            let robot = locked_without_mimic(&full, meta);
            assert_eq!(
                robot.joint_names(),
                floats_names(&meta["joint_names"]).as_slice()
            );
            let mut plain = meta.clone();
            plain["mimic_joints"] = Value::Array(vec![]);
            check_projected(&robot, &plain, data)
        } else {
            check_projected(&full, meta, data)
        };
        println!("{name}:");
        for (field, err) in &worst {
            println!("  {field:<10} max error {err:.2e}");
            let tol = if *field == "qdd_aba" { 1e-8 } else { 1e-9 };
            assert!(*err <= tol, "{name}: {field} error {err:e} > {tol:e}");
        }
    }
}

#[test]
fn strip_mimic_removes_only_the_mimic_elements() {
    let t = "<joint name=\"b\"><axis xyz=\"0 1 0\"/>\n  <mimic joint=\"a\" multiplier=\"-1\"/>\n</joint>";
    assert_eq!(
        strip_mimic(t),
        "<joint name=\"b\"><axis xyz=\"0 1 0\"/>\n  \n</joint>"
    );
}
