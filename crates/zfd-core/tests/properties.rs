//! Invariants of rigid-body dynamics, checked on random states of the paper
//! arm, the UR5, a synthetic tree with prismatic joints and skewed axes and
//! a 7-axis MDH arm (which the reference data does not cover).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use proptest::prelude::*;
use zfd_core::{
    coriolis_matrix, fk, forward_dynamics, forward_dynamics_armature, gravity_torque, jacobian,
    kinetic_energy, mass_matrix, potential_energy, rnea, Compensator, DriveTrain, Mode, Robot,
    Workspace,
};

fn ur5() -> Robot {
    Robot::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/ur5_robot.urdf"
    ))
    .unwrap()
}

/// A 5-joint tree: a base revolute joint carrying two branches, one with a
/// prismatic joint and an oblique axis, a fixed joint with an inertial in
/// the middle, arbitrary origins (rpy) everywhere.
const TREE_URDF: &str = r#"<?xml version="1.0"?>
<robot name="tree">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.01 0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0005" izz="0.015"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0.02" rpy="0 0.4 0"/><mass value="1.2"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.011"/></inertial></link>
  <link name="l2b"><inertial><origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0 0.05" rpy="0.3 0 0.1"/><mass value="0.7"/>
    <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0.03 -0.02 0.01" rpy="0 0 0"/><mass value="0.9"/>
    <inertia ixx="0.003" ixy="0" ixz="0.0002" iyy="0.002" iyz="0" izz="0.0025"/></inertial></link>
  <link name="l5"><inertial><origin xyz="0 0.01 0.04" rpy="0 0 0"/><mass value="0.4"/>
    <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0005"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2" rpy="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="3"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0.1 0.3" rpy="1.2 -0.3 0.2"/><axis xyz="0.3 -0.5 0.8"/></joint>
  <joint name="fix" type="fixed"><parent link="l2"/><child link="l2b"/>
    <origin xyz="0.2 0 0" rpy="0 0.5 0"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2b"/><child link="l3"/>
    <origin xyz="0.05 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="0.2" effort="100" velocity="1"/></joint>
  <joint name="j4" type="revolute"><parent link="l1"/><child link="l4"/>
    <origin xyz="-0.1 0 0.25" rpy="0 -1.5707963267948966 0"/><axis xyz="0 0 -1"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
  <joint name="j5" type="prismatic"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.1" rpy="0.2 0 0"/><axis xyz="1 1 0"/><limit lower="-0.1" upper="0.1" effort="50" velocity="1"/></joint>
</robot>"#;

fn tree() -> Robot {
    Robot::from_urdf_str(TREE_URDF).unwrap()
}

/// A 7-axis MDH arm (the unrolled serial-chain kernels' other size), with
/// twists of +-90 degrees, one oblique twist and offsets everywhere.
fn arm7() -> Robot {
    use zfd_core::{Inertial, MdhExtras, MdhJoint};
    let h = std::f64::consts::FRAC_PI_2;
    let table: Vec<MdhJoint> = [
        (0.0, 0.0, 0.34, 0.0),
        (-h, 0.0, 0.0, 0.1),
        (h, 0.02, 0.4, 0.0),
        (h, -0.02, 0.0, -0.2),
        (-h, 0.0, 0.4, 0.0),
        (0.4, 0.05, 0.03, 0.3),
        (h, 0.0, 0.126, 0.0),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(alpha, a, d, theta_offset))| MdhJoint {
        name: format!("j{}", i + 1),
        alpha,
        a,
        d,
        theta_offset,
        joint_type: None,
    })
    .collect();
    let links: Vec<Inertial> = (0..7)
        .map(|i| {
            let k = i as f64;
            Inertial::new(
                3.0 - 0.3 * k,
                [0.01 * k, -0.02 + 0.005 * k, 0.05 - 0.01 * k],
                [0.03, 0.025, 0.02 - 0.001 * k, 0.001 * k, -0.002, 0.0005],
            )
        })
        .collect();
    Robot::from_mdh(
        "arm7",
        &table,
        &links,
        [0.0, 0.0, -9.81],
        MdhExtras::default(),
    )
    .unwrap()
}

/// The paper arm with other twists, for the serial-chain kernels' cases
/// that the arms above do not have at the second joint: every twist
/// negated (RotX(-90 deg) there), and the second axis parallel to the
/// first, 0.1 m away (no fixed rotation there).
fn paper_arm_twists() -> Vec<Robot> {
    use zfd_core::MdhExtras;
    let arm = Robot::paper_arm();
    let links = arm.body_inertials();
    let mut mirrored = arm.mdh().unwrap().to_vec();
    for j in &mut mirrored {
        j.alpha = -j.alpha;
    }
    let mut parallel = arm.mdh().unwrap().to_vec();
    parallel[1].alpha = 0.0;
    parallel[1].a = 0.1;
    [("mirrored", mirrored), ("parallel", parallel)]
        .into_iter()
        .map(|(name, table)| {
            Robot::from_mdh(name, &table, &links, arm.gravity(), MdhExtras::default()).unwrap()
        })
        .collect()
}

fn robots() -> Vec<Robot> {
    vec![Robot::paper_arm(), ur5(), tree(), arm7()]
}

fn state(n: usize, seed: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q: Vec<f64> = (0..n)
        .map(|i| seed[i % seed.len()] * (1.0 + 0.1 * i as f64))
        .collect();
    let qd: Vec<f64> = (0..n).map(|i| seed[(i + 3) % seed.len()] * 0.7).collect();
    let qdd: Vec<f64> = (0..n).map(|i| seed[(i + 5) % seed.len()] * 1.3).collect();
    (q, qd, qdd)
}

fn scaled_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The compensator's breakdown (one split RNEA pass, unrolled for the
    /// serial chains) is H qdd, C qd and G of the separate algorithms:
    /// different summation orders, so 1e-12 relative.
    #[test]
    fn compensator_terms_are_the_dynamics(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let mut ws = Workspace::new(&robot);
            let (q, qd, qdd) = state(robot.dof(), &seed);
            let mut comp = Compensator::new(&robot, Mode::Full);
            let t = comp.compute(&q, &qd, &qdd).unwrap().clone();
            let h = mass_matrix(&robot, &mut ws, &q).unwrap().clone();
            let c = coriolis_matrix(&robot, &mut ws, &q, &qd).unwrap().clone();
            let g = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
            let hq = &h * DVector::from_column_slice(&qdd);
            let cq = &c * DVector::from_column_slice(&qd);
            let tol = |v: &DVector<f64>| 1e-12 * v.amax().max(1.0);
            prop_assert!((&t.inertial - &hq).amax() < tol(&hq), "{} H qdd", robot.name());
            prop_assert!((&t.coriolis - &cq).amax() < tol(&cq), "{} C qd", robot.name());
            prop_assert!((&t.gravity - &g).amax() < tol(&g), "{} G", robot.name());
        }
    }

    /// H is symmetric and positive definite (kinetic energy is a positive
    /// quadratic form of qd).
    #[test]
    fn mass_matrix_spd(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let mut ws = Workspace::new(&robot);
            let (q, _, _) = state(robot.dof(), &seed);
            let h = mass_matrix(&robot, &mut ws, &q).unwrap().clone();
            prop_assert!((&h - h.transpose()).amax() == 0.0);
            let ev = h.clone().symmetric_eigenvalues();
            prop_assert!(ev.min() > 0.0, "{}: min eigenvalue {}", robot.name(), ev.min());
        }
    }

    /// dH/dt - 2C is skew-symmetric (the passivity property the compensator
    /// relies on). dH/dt = sum_k dH/dq_k qd_k by central differences with
    /// step 1e-6: truncation O(1e-12), rounding ~1e-16/1e-6 = 1e-10; 1e-7
    /// (scaled by max(1, |H|)) leaves margin for both.
    #[test]
    fn hdot_minus_2c_skew(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let n = robot.dof();
            let mut ws = Workspace::new(&robot);
            let (q, qd, _) = state(n, &seed);
            let eps = 1e-6;
            let qp: Vec<f64> = (0..n).map(|i| q[i] + eps * qd[i]).collect();
            let qm: Vec<f64> = (0..n).map(|i| q[i] - eps * qd[i]).collect();
            let hp = mass_matrix(&robot, &mut ws, &qp).unwrap().clone();
            let hm = mass_matrix(&robot, &mut ws, &qm).unwrap().clone();
            let hdot = (hp - hm) / (2.0 * eps);
            let c = coriolis_matrix(&robot, &mut ws, &q, &qd).unwrap().clone();
            let s = &hdot - 2.0 * &c;
            let skew = (&s + s.transpose()).amax() / hdot.amax().max(1.0);
            prop_assert!(skew < 1e-7, "{}: |N + N^T| = {skew:e}", robot.name());
            // and the stronger Christoffel property dH/dt = C + C^T
            let sym = (&hdot - (&c + c.transpose())).amax() / hdot.amax().max(1.0);
            prop_assert!(sym < 1e-7, "{}: dH/dt - C - C^T = {sym:e}", robot.name());
        }
    }

    /// tau = H qdd + C qd + G and G = rnea(q, 0, 0): the split of eq (3).
    /// Both sides are exact sums of the same products: 1e-12 relative.
    #[test]
    fn rnea_decomposes(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let n = robot.dof();
            let mut ws = Workspace::new(&robot);
            let (q, qd, qdd) = state(n, &seed);
            let tau = rnea(&robot, &mut ws, &q, &qd, &qdd).unwrap().clone();
            let z = vec![0.0; n];
            let g0 = rnea(&robot, &mut ws, &q, &z, &z).unwrap().clone();
            let g = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
            prop_assert!((&g - &g0).amax() <= 1e-12 * g.amax().max(1.0));
            let h = mass_matrix(&robot, &mut ws, &q).unwrap().clone();
            let c = coriolis_matrix(&robot, &mut ws, &q, &qd).unwrap().clone();
            let rhs = &h * DVector::from_column_slice(&qdd) + &c * DVector::from_column_slice(&qd) + &g;
            prop_assert!((&tau - &rhs).amax() <= 1e-12 * tau.amax().max(1.0), "{}", robot.name());
        }
    }

    /// Forward dynamics inverts inverse dynamics: rnea(q, qd, fd(q, qd, tau)) = tau.
    /// The error is rounding amplified by cond(H) (~1e5 for the light wrist),
    /// so 1e-9 relative to max |tau|.
    #[test]
    fn forward_inverts_inverse(seed in prop::collection::vec(-3.0f64..3.0, 7), t in prop::collection::vec(-20.0f64..20.0, 6)) {
        for robot in robots() {
            let n = robot.dof();
            let mut ws = Workspace::new(&robot);
            let (q, qd, _) = state(n, &seed);
            let tau: Vec<f64> = (0..n).map(|i| t[i % t.len()]).collect();
            let qdd = forward_dynamics(&robot, &mut ws, &q, &qd, &tau).unwrap().clone();
            let back = rnea(&robot, &mut ws, &q, &qd, qdd.as_slice()).unwrap();
            let err = back.iter().zip(&tau).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            prop_assert!(err <= 1e-9 * tau.iter().fold(1.0f64, |m, x| m.max(x.abs())), "{}: {err:e}", robot.name());
        }
    }

    /// Forward dynamics, with and without the rotor inertia, is
    /// `(H + diag(Jm r^2))^-1 (tau - rnea(q, qd, 0))` from the separate
    /// algorithms (`mass_matrix`, `rnea`, nalgebra's Cholesky); for the 6-
    /// and 7-axis serial arms it runs one fused pass, the tree the separate
    /// ones. Checked on every robot above, two paper-arm variants with the
    /// second joint's other fixed rotations, and under gravity off the base
    /// axis. The bias torques differ by summation order only, and both
    /// solves are backward stable, so `qdd` solves the separate algorithms'
    /// equations to a residual of a few eps relative to `|H| |qdd| + |b|`,
    /// and differs from their solution by that amplified by at most
    /// cond(H) (up to ~1e4 here; seen: below 1e-14 relative); 1e-12 for both.
    #[test]
    fn forward_dynamics_is_h_inverse_of_bias(seed in prop::collection::vec(-3.0f64..3.0, 7), t in prop::collection::vec(-20.0f64..20.0, 7)) {
        for robot in robots().into_iter().chain(paper_arm_twists()) {
            let n = robot.dof();
            // rotor inertia on every joint (the UR5's and the 7-axis arm's
            // models have none): 1e-5..2e-5 kg*m^2 through 50..100:1
            let drive: Vec<DriveTrain> = (0..n)
                .map(|i| DriveTrain {
                    gear_ratio: 50.0 + 10.0 * i as f64,
                    rotor_inertia: 1e-5 * (1.0 + 0.2 * i as f64),
                    motor: None,
                })
                .collect();
            let robot = robot.with_drive(&drive).unwrap();
            // and gravity off the base axis (the base body's own moment
            // about its axis is zero otherwise)
            let tilted = robot.with_gravity([1.5, -2.0, -9.5]).unwrap();
            let (q, qd, _) = state(n, &seed);
            let tau = DVector::from_column_slice(&t[..n]);
            for (robot, armature) in [(&robot, false), (&robot, true), (&tilted, true)] {
                let mut ws = Workspace::new(robot);
                let qdd = if armature {
                    forward_dynamics_armature(robot, &mut ws, &q, &qd, tau.as_slice())
                } else {
                    forward_dynamics(robot, &mut ws, &q, &qd, tau.as_slice())
                }
                .unwrap()
                .clone();
                let mut h = mass_matrix(robot, &mut ws, &q).unwrap().clone();
                if armature {
                    for (i, a) in robot.armature().iter().enumerate() {
                        h[(i, i)] += a;
                    }
                }
                let b = &tau - rnea(robot, &mut ws, &q, &qd, &vec![0.0; n]).unwrap();
                let expected = h.clone().cholesky().unwrap().solve(&b);
                let scale = (h.abs() * qdd.abs()).amax() + b.amax();
                let residual = (&h * &qdd - &b).amax();
                prop_assert!(residual <= 1e-12 * scale, "{} (armature {armature}): residual {residual:e}", robot.name());
                let err = (&qdd - &expected).amax();
                prop_assert!(err <= 1e-12 * expected.amax().max(1.0), "{} (armature {armature}): {err:e}", robot.name());
            }
        }
    }

    /// H from an independent route: sum over bodies of J_c^T m J_c + J_w^T I J_w,
    /// with J_c the Jacobian of each body's centre of mass (from `jacobian`
    /// shifted to the COM) — checks CRBA on skewed axes and prismatic joints.
    #[test]
    fn mass_matrix_from_jacobians(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let n = robot.dof();
            let mut ws = Workspace::new(&robot);
            let (q, _, _) = state(n, &seed);
            let poses = fk(&robot, &mut ws, &q).unwrap().to_vec();
            let inertials = robot.body_inertials();
            let mut h = DMatrix::zeros(n, n);
            for (b, inr) in inertials.iter().enumerate() {
                let j = jacobian(&robot, &mut ws, &q, b).unwrap().clone();
                let r = poses[b].rotation;
                let c = r * inr.com; // COM offset from the frame origin, base axes
                let mut jc = DMatrix::zeros(3, n);
                let mut jw = DMatrix::zeros(3, n);
                for k in 0..n {
                    let v = Vector3::new(j[(0, k)], j[(1, k)], j[(2, k)]);
                    let w = Vector3::new(j[(3, k)], j[(4, k)], j[(5, k)]);
                    let vc = v + w.cross(&c);
                    for a in 0..3 { jc[(a, k)] = vc[a]; jw[(a, k)] = w[a]; }
                }
                let iw: Matrix3<f64> = r * inr.inertia * r.transpose();
                let iw = DMatrix::from_column_slice(3, 3, iw.as_slice());
                h += jc.transpose() * &jc * inr.mass + jw.transpose() * iw * &jw;
            }
            let crba = mass_matrix(&robot, &mut ws, &q).unwrap().clone();
            prop_assert!(scaled_err(&crba, &h) < 1e-12, "{}: {:e}", robot.name(), scaled_err(&crba, &h));
        }
    }

    /// G is the gradient of the potential energy (central differences, step
    /// 1e-6: error ~1e-10 relative) and the Jacobian's linear rows are the
    /// derivative of the frame origin.
    #[test]
    fn gravity_is_potential_gradient(seed in prop::collection::vec(-3.0f64..3.0, 7)) {
        for robot in robots() {
            let n = robot.dof();
            let mut ws = Workspace::new(&robot);
            let (q, _, _) = state(n, &seed);
            let g = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
            let j = jacobian(&robot, &mut ws, &q, n - 1).unwrap().clone();
            let eps = 1e-6;
            for k in 0..n {
                let mut qp = q.clone(); qp[k] += eps;
                let mut qm = q.clone(); qm[k] -= eps;
                let dp = (potential_energy(&robot, &mut ws, &qp).unwrap() - potential_energy(&robot, &mut ws, &qm).unwrap()) / (2.0 * eps);
                prop_assert!((dp - g[k]).abs() < 1e-7 * g.amax().max(1.0), "{} joint {k}: {dp} vs {}", robot.name(), g[k]);
                let pp = fk(&robot, &mut ws, &qp).unwrap()[n - 1].translation;
                let pm = fk(&robot, &mut ws, &qm).unwrap()[n - 1].translation;
                let dx = (pp - pm) / (2.0 * eps);
                for a in 0..3 {
                    prop_assert!((dx[a] - j[(a, k)]).abs() < 1e-7, "{}: J[{a},{k}]", robot.name());
                }
            }
        }
    }
}

/// Energy balance: along a free motion (tau = 0, no friction) integrated
/// with small RK4 steps, kinetic + potential energy is conserved. RK4 with
/// dt = 1e-4 s over 0.5 s: local error ~dt^5, drift well below 1e-8 J.
#[test]
fn free_motion_conserves_energy() {
    for robot in robots() {
        let n = robot.dof();
        let mut ws = Workspace::new(&robot);
        let mut q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
        let mut qd: Vec<f64> = (0..n).map(|i| 0.2 - 0.1 * i as f64).collect();
        let tau = vec![0.0; n];
        let energy = |ws: &mut Workspace, q: &[f64], qd: &[f64]| {
            kinetic_energy(&robot, ws, q, qd).unwrap() + potential_energy(&robot, ws, q).unwrap()
        };
        let e0 = energy(&mut ws, &q, &qd);
        let dt = 1e-4;
        for _ in 0..5000 {
            let f = |ws: &mut Workspace, q: &[f64], qd: &[f64]| {
                forward_dynamics(&robot, ws, q, qd, &tau)
                    .unwrap()
                    .as_slice()
                    .to_vec()
            };
            let k1v = qd.clone();
            let k1a = f(&mut ws, &q, &qd);
            let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * k1v[i]).collect();
            let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * k1a[i]).collect();
            let k2a = f(&mut ws, &q2, &v2);
            let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * v2[i]).collect();
            let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * k2a[i]).collect();
            let k3a = f(&mut ws, &q3, &v3);
            let q4: Vec<f64> = (0..n).map(|i| q[i] + dt * v3[i]).collect();
            let v4: Vec<f64> = (0..n).map(|i| qd[i] + dt * k3a[i]).collect();
            let k4a = f(&mut ws, &q4, &v4);
            for i in 0..n {
                q[i] += dt / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                qd[i] += dt / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
            }
        }
        let e1 = energy(&mut ws, &q, &qd);
        assert!(
            (e1 - e0).abs() < 1e-8 * e0.abs().max(1.0),
            "{}: energy {e0} -> {e1}",
            robot.name()
        );
    }
}

/// The paper arm built from its MDH table and from its URDF (made from the
/// same table by an independent script) are the same robot to 1e-12.
#[test]
fn mdh_and_urdf_paper_arm_agree() {
    let mdh = Robot::paper_arm();
    let urdf = Robot::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/paper-arm.urdf"
    ))
    .unwrap();
    assert_eq!(mdh.joint_names(), urdf.joint_names());
    let (mut wa, mut wb) = (Workspace::new(&mdh), Workspace::new(&urdf));
    for k in 0..50 {
        let s: Vec<f64> = (0..7)
            .map(|i| ((k * 7 + i) as f64 * 0.618).sin() * 3.0)
            .collect();
        let (q, qd, qdd) = state(6, &s);
        let ta = rnea(&mdh, &mut wa, &q, &qd, &qdd).unwrap().clone();
        let tb = rnea(&urdf, &mut wb, &q, &qd, &qdd).unwrap();
        assert!((&ta - tb).amax() < 1e-12 * ta.amax().max(1.0));
        let ha = mass_matrix(&mdh, &mut wa, &q).unwrap().clone();
        let hb = mass_matrix(&urdf, &mut wb, &q).unwrap();
        assert!((&ha - hb).amax() < 1e-12);
        let pa = fk(&mdh, &mut wa, &q).unwrap()[5];
        let pb = fk(&urdf, &mut wb, &q).unwrap()[5];
        assert!((pa.to_homogeneous() - pb.to_homogeneous()).amax() < 1e-12);
    }
    for (a, b) in mdh.friction().iter().zip(urdf.friction()) {
        assert_eq!(a.viscous, b.viscous);
        assert_eq!(a.coulomb_positive, b.coulomb_positive);
    }
}

/// Locking joints equals running the full model with those joints held at
/// their values and zero speed: the reduced model's RNEA is the full RNEA's
/// rows of the free joints.
#[test]
fn locked_joints_reduce_the_model() {
    let full = Robot::paper_arm();
    let lock = [("joint4", 0.3), ("joint5", -0.7), ("joint6", 1.1)];
    let red = full.with_locked_joints(&lock).unwrap();
    assert_eq!(red.dof(), 3);
    let (mut wf, mut wr) = (Workspace::new(&full), Workspace::new(&red));
    let q = [0.2, -0.4, 0.9];
    let qd = [0.5, -0.3, 0.8];
    let qdd = [1.0, 2.0, -1.5];
    let qf = [q[0], q[1], q[2], 0.3, -0.7, 1.1];
    let tf = rnea(
        &full,
        &mut wf,
        &qf,
        &[qd[0], qd[1], qd[2], 0.0, 0.0, 0.0],
        &[qdd[0], qdd[1], qdd[2], 0.0, 0.0, 0.0],
    )
    .unwrap()
    .clone();
    let tr = rnea(&red, &mut wr, &q, &qd, &qdd).unwrap();
    for i in 0..3 {
        assert!((tf[i] - tr[i]).abs() < 1e-12 * tf.amax().max(1.0));
    }
    assert!((red.total_mass() - full.total_mass()).abs() < 1e-12);
}
