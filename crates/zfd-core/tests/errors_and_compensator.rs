//! Bad input gives a typed error, never a panic; and the compensator's
//! breakdown is the dynamics split it claims to be.

use nalgebra::DVector;
use zfd_core::{
    coriolis_matrix, gravity_torque, mass_matrix, rnea, Compensator, Gains, Inertial, MdhExtras,
    MdhJoint, Mode, ModelError, Robot, SignModel, Workspace,
};

fn link(name: &str, body: &str) -> String {
    format!(r#"<link name="{name}">{body}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn inertial(mass: &str, ixx: &str, iyy: &str, izz: &str) -> String {
    format!(
        r#"<inertial><origin xyz="0 0 0"/><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>"#
    )
}

fn urdf(parts: &[String]) -> String {
    format!("<robot name=\"t\">{}</robot>", parts.join(""))
}

fn good_body() -> String {
    inertial("1", "0.01", "0.01", "0.01")
}

#[test]
fn urdf_errors_are_typed() {
    let base = link("base", "");
    // a joint whose parent link does not exist
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &good_body()),
        joint("j", "revolute", "nowhere", "a"),
    ]))
    .unwrap_err();
    assert!(
        matches!(e, ModelError::MissingLink { role: "parent", .. }),
        "{e}"
    );
    // a cycle: a -> b -> a (no root)
    let e = Robot::from_urdf_str(&urdf(&[
        link("a", &good_body()),
        link("b", &good_body()),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a"),
    ]))
    .unwrap_err();
    assert!(matches!(e, ModelError::NotATree(_)), "{e}");
    // negative mass
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &inertial("-1", "0.01", "0.01", "0.01")),
        joint("j", "revolute", "base", "a"),
    ]))
    .unwrap_err();
    assert!(matches!(e, ModelError::NegativeMass { .. }), "{e}");
    // inertia not positive definite
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &inertial("1", "0.01", "-0.01", "0.01")),
        joint("j", "revolute", "base", "a"),
    ]))
    .unwrap_err();
    assert!(
        matches!(e, ModelError::InertiaNotPositiveDefinite { .. }),
        "{e}"
    );
    // triangle inequality: 0.01 + 0.01 < 0.05
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &inertial("1", "0.01", "0.01", "0.05")),
        joint("j", "revolute", "base", "a"),
    ]))
    .unwrap_err();
    assert!(
        matches!(e, ModelError::InertiaTriangleInequality { .. }),
        "{e}"
    );
    // NaN mass
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &inertial("NaN", "0.01", "0.01", "0.01")),
        joint("j", "revolute", "base", "a"),
    ]))
    .unwrap_err();
    assert!(matches!(e, ModelError::NonFiniteParameter { .. }), "{e}");
    // floating and planar joints are refused
    for kind in ["floating", "planar"] {
        let e = Robot::from_urdf_str(&urdf(&[
            base.clone(),
            link("a", &good_body()),
            joint("j", kind, "base", "a"),
        ]))
        .unwrap_err();
        assert!(
            matches!(e, ModelError::UnsupportedJoint { .. }),
            "{kind}: {e}"
        );
    }
    // only fixed joints: nothing moves
    let e = Robot::from_urdf_str(&urdf(&[
        base.clone(),
        link("a", &good_body()),
        joint("j", "fixed", "base", "a"),
    ]))
    .unwrap_err();
    assert!(
        matches!(e, ModelError::UnsupportedDof { found: 0, .. }),
        "{e}"
    );
    // not XML at all
    assert!(matches!(
        Robot::from_urdf_str("<robot"),
        Err(ModelError::UrdfXml { .. })
    ));
    // a missing file
    assert!(matches!(
        Robot::from_urdf_file("/nonexistent/arm.urdf"),
        Err(ModelError::Io { .. })
    ));
}

#[test]
fn model_file_errors_are_typed() {
    let good = zfd_core::PAPER_ARM_JSON;
    // unknown field
    let bad = good.replacen("\"gravity\": [", "\"gravitee\": 1, \"gravity\": [", 1);
    assert_ne!(bad, good);
    let e = Robot::from_json_str(&bad).unwrap_err();
    assert!(
        matches!(e, ModelError::Json(ref m) if m.contains("gravitee")),
        "{e}"
    );
    // wrong length of a per-joint table
    let bad = good.replacen(
        "\"viscous\": [3.0, 3.5, 2.0, 0.6, 0.6, 0.4]",
        "\"viscous\": [3.0, 3.5]",
        1,
    );
    assert_ne!(bad, good);
    let e = Robot::from_json_str(&bad).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::DofMismatch {
                expected: 6,
                found: 2,
                ..
            }
        ),
        "{e}"
    );
    // negative friction
    let bad = good.replacen("\"viscous\": [3.0,", "\"viscous\": [-3.0,", 1);
    assert!(matches!(
        Robot::from_json_str(&bad),
        Err(ModelError::InvalidParameter { .. })
    ));
    // zero gear ratio
    let bad = good.replacen("\"gear_ratio\":    [101.0,", "\"gear_ratio\": [0.0,", 1);
    assert_ne!(bad, good);
    assert!(matches!(
        Robot::from_json_str(&bad),
        Err(ModelError::InvalidParameter { .. })
    ));
    // a motor type that is not listed
    let bad = good.replacen("\"motor\": [\"A\",", "\"motor\": [\"Z\",", 1);
    assert!(matches!(
        Robot::from_json_str(&bad),
        Err(ModelError::Json(_))
    ));
    // not JSON
    assert!(matches!(
        Robot::from_json_str("{"),
        Err(ModelError::Json(_))
    ));
    // MDH with mismatched links
    let t = [MdhJoint {
        name: "j".into(),
        alpha: 0.0,
        a: 0.0,
        d: 0.0,
        theta_offset: 0.0,
        joint_type: None,
    }];
    let e = Robot::from_mdh("x", &t, &[], [0.0, 0.0, -9.81], MdhExtras::default()).unwrap_err();
    assert!(matches!(e, ModelError::DofMismatch { .. }));
    let e = Robot::from_mdh(
        "x",
        &t,
        &[Inertial::zero()],
        [f64::NAN, 0.0, 0.0],
        MdhExtras::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::NonFiniteParameter { .. }));
    // locking a joint that does not exist
    let e = Robot::paper_arm()
        .with_locked_joints(&[("joint9", 0.0)])
        .unwrap_err();
    assert!(matches!(e, ModelError::UnknownLock { .. }), "{e}");
    assert!(e.to_string().contains("joint1, joint2"), "{e}");
}

#[test]
fn algorithm_inputs_are_checked() {
    let robot = Robot::paper_arm();
    let mut ws = Workspace::new(&robot);
    let z = [0.0; 6];
    let e = rnea(&robot, &mut ws, &[0.0; 5], &z, &z).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::DofMismatch {
                what: "q",
                expected: 6,
                found: 5
            }
        ),
        "{e}"
    );
    let e = rnea(
        &robot,
        &mut ws,
        &z,
        &[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0],
        &z,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::NonFinite {
                what: "qd",
                index: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = gravity_torque(&robot, &mut ws, &[f64::INFINITY; 6]).unwrap_err();
    assert!(matches!(e, ModelError::NonFinite { .. }));
    // a workspace made for another robot
    let small = robot.with_locked_joints(&[("joint6", 0.0)]).unwrap();
    let mut ws5 = Workspace::new(&small);
    assert!(matches!(
        mass_matrix(&robot, &mut ws5, &z),
        Err(ModelError::DofMismatch { .. })
    ));
    let mut comp = Compensator::new(&robot, Mode::Full);
    assert!(comp.compute(&z, &z, &[0.0; 7]).is_err());
    assert!(Compensator::new(&robot, Mode::Full)
        .with_gains(Gains {
            gravity: f64::NAN,
            ..Gains::for_mode(Mode::Full)
        })
        .is_err());
    assert!(zfd_core::jacobian(&robot, &mut ws, &z, 99).is_err());
    assert!("sideways".parse::<Mode>().is_err());
}

/// The compensator's terms are the split of the dynamics: inertial = H qdd,
/// Coriolis = C qd, gravity = G, friction as the model says, rotor =
/// Jm r^2 qdd; motor torque = sum / r. Checked on a tree with prismatic
/// joints (not covered by the reference data) at 1e-12 relative.
#[test]
fn compensator_terms_split_the_dynamics() {
    let text = include_str!("properties.rs");
    let a = text.find("<?xml").unwrap();
    let b = text.find("</robot>").unwrap() + 8;
    // the paper arm and the UR5 take the unrolled serial-chain path (twists
    // of 0 / +-90 degrees, and general rotations), the tree the general one
    let ur5 = Robot::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/ur5_robot.urdf"
    ))
    .unwrap();
    for robot in [
        Robot::paper_arm(),
        ur5,
        Robot::from_urdf_str(&text[a..b]).unwrap(),
    ] {
        let n = robot.dof();
        let mut ws = Workspace::new(&robot);
        let q: Vec<f64> = (0..n).map(|i| 0.4 * i as f64 - 0.3).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.6 - 0.25 * i as f64).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 1.5 - 0.5 * i as f64).collect();
        let sign = SignModel::Tanh {
            velocity_scale: 0.05,
        };
        let gains = Gains {
            gravity: 0.9,
            viscous: 0.8,
            coulomb: 0.7,
            inertia: 0.6,
        };
        let mut comp = Compensator::new(&robot, Mode::Full)
            .with_gains(gains)
            .unwrap()
            .with_sign_model(sign)
            .unwrap();
        let t = comp.compute(&q, &qd, &qdd).unwrap().clone();
        let h = mass_matrix(&robot, &mut ws, &q).unwrap().clone();
        let c = coriolis_matrix(&robot, &mut ws, &q, &qd).unwrap().clone();
        let g = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
        let hq = &h * DVector::from_column_slice(&qdd) * gains.inertia;
        let cq = &c * DVector::from_column_slice(&qd) * gains.inertia;
        let tol = |v: &DVector<f64>| 1e-12 * v.amax().max(1.0);
        assert!((&t.inertial - &hq).amax() < tol(&hq), "{}", robot.name());
        assert!((&t.coriolis - &cq).amax() < tol(&cq), "{}", robot.name());
        assert!((&t.gravity - &g * gains.gravity).amax() < tol(&g));
        let full = rnea(&robot, &mut ws, &q, &qd, &qdd).unwrap().clone();
        for i in 0..n {
            let f = &robot.friction()[i];
            let d = &robot.drive()[i];
            assert!((t.viscous[i] - gains.viscous * f.viscous * qd[i]).abs() < 1e-12);
            assert!((t.coulomb[i] - gains.coulomb * f.coulomb_torque(qd[i], &sign)).abs() < 1e-12);
            assert!((t.rotor[i] - gains.inertia * d.reflected_inertia() * qdd[i]).abs() < 1e-12);
            assert!(
                (t.tau_motor[i] * d.gear_ratio - t.tau_joint[i]).abs()
                    < 1e-12 * t.tau_joint[i].abs().max(1.0)
            );
            // with all gains 1 the rigid part is RNEA
            let rigid =
                t.gravity[i] / gains.gravity + (t.inertial[i] + t.coriolis[i]) / gains.inertia;
            assert!((rigid - full[i]).abs() < 1e-12 * full.amax().max(1.0));
        }
    }
}

/// Presets: gravity mode commands only gravity; gravity-friction adds
/// friction but no inertia; names round-trip.
#[test]
fn modes_select_terms() {
    let robot = Robot::paper_arm();
    let q = [0.1, 0.7, -0.4, 0.2, 0.3, 0.0];
    let qd = [0.2, -0.5, 0.3, 0.1, 0.0, -0.2];
    let qdd = [1.0, -2.0, 0.5, 0.0, 1.0, 0.3];
    for m in Mode::ALL {
        assert_eq!(m.name().parse::<Mode>().unwrap(), m);
        let mut c = Compensator::new(&robot, m);
        let t = c.compute(&q, &qd, &qdd).unwrap();
        let inertia_zero =
            t.inertial.amax() == 0.0 && t.coriolis.amax() == 0.0 && t.rotor.amax() == 0.0;
        let friction_zero = t.viscous.amax() == 0.0 && t.coulomb.amax() == 0.0;
        match m {
            Mode::Gravity => assert!(inertia_zero && friction_zero),
            Mode::GravityFriction => assert!(inertia_zero && !friction_zero),
            Mode::Full => assert!(!inertia_zero && !friction_zero),
        }
        assert!(t.gravity.amax() > 1.0);
    }
}

/// The embedded model file is the one in tests/data, and round-trips
/// through the JSON schema.
#[test]
fn embedded_model_matches_test_data_and_round_trips() {
    let on_disk = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/paper-arm.json"
    ))
    .unwrap();
    assert_eq!(on_disk, zfd_core::PAPER_ARM_JSON);
    let robot = Robot::paper_arm();
    let file = robot.to_model_file();
    let again = Robot::from_json_str(&file.to_json_string()).unwrap();
    let mut wa = Workspace::new(&robot);
    let mut wb = Workspace::new(&again);
    let q = [0.3, -0.2, 0.5, 1.0, -1.0, 0.4];
    let a = rnea(&robot, &mut wa, &q, &q, &q).unwrap().clone();
    let b = rnea(&again, &mut wb, &q, &q, &q).unwrap();
    assert!((&a - b).amax() < 1e-13);
    // and through URDF
    let u = Robot::from_urdf_str(&robot.to_urdf()).unwrap();
    let mut wu = Workspace::new(&u);
    let c = rnea(&u, &mut wu, &q, &q, &q).unwrap();
    assert!((&a - c).amax() < 1e-12);
    assert_eq!(u.friction(), robot.friction());
}

/// Forward dynamics checks its inputs in order (q, qd, tau; each its
/// length, then its values) and reports the first bad one, on the unrolled
/// serial-chain path (the paper arm) as on the general one (a 3-joint arm).
#[test]
fn forward_dynamics_inputs_are_checked_in_order() {
    use zfd_core::{forward_dynamics, forward_dynamics_armature};
    let arm = Robot::paper_arm();
    let small = arm
        .with_locked_joints(&[("joint4", 0.0), ("joint5", 0.0), ("joint6", 0.0)])
        .unwrap();
    for robot in [arm, small] {
        let n = robot.dof();
        let mut ws = Workspace::new(&robot);
        let ok = vec![0.1; n];
        let short = vec![0.1; n - 1];
        let bad = |i: usize, x: f64| {
            let mut v = ok.clone();
            v[i] = x;
            v
        };
        let (nan, inf) = (bad(1, f64::NAN), bad(n - 1, f64::NEG_INFINITY));
        // (q, qd, tau) and the error expected: (what, Some(index)) for a
        // non-finite value, (what, None) for a wrong length
        type Case<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a str, Option<usize>);
        let cases: [Case<'_>; 9] = [
            (&short, &ok, &ok, "q", None),
            (&nan, &short, &ok, "q", Some(1)),
            (&inf, &nan, &nan, "q", Some(n - 1)),
            (&ok, &short, &nan, "qd", None),
            (&ok, &nan, &short, "qd", Some(1)),
            (&ok, &inf, &inf, "qd", Some(n - 1)),
            (&ok, &ok, &short, "tau", None),
            (&ok, &ok, &nan, "tau", Some(1)),
            (&ok, &ok, &inf, "tau", Some(n - 1)),
        ];
        for (q, qd, tau, what, index) in cases {
            for e in [
                forward_dynamics(&robot, &mut ws, q, qd, tau).unwrap_err(),
                forward_dynamics_armature(&robot, &mut ws, q, qd, tau).unwrap_err(),
            ] {
                let right = match (&e, index) {
                    (ModelError::DofMismatch { what: w, .. }, None) => *w == what,
                    (
                        ModelError::NonFinite {
                            what: w, index: i, ..
                        },
                        Some(k),
                    ) => *w == what && *i == k,
                    _ => false,
                };
                assert!(
                    right,
                    "{}: expected {what} {index:?}, got {e}",
                    robot.name()
                );
            }
        }
        assert!(forward_dynamics(&robot, &mut ws, &ok, &ok, &ok).is_ok());
    }
}
