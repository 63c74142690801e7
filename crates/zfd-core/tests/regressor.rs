//! The dynamic regressor against the Newton-Euler algorithm.
//!
//! Rigid-body inverse dynamics is linear in the ten standard parameters of
//! each body, so `Y(q, qd, qdd) pi == rnea(q, qd, qdd)` must hold exactly,
//! up to rounding. The torques here are O(1-100) N*m and both sides are a
//! few hundred floating-point operations (~1e-16 relative each), so a
//! tolerance of 1e-9 x max(1, |tau|) leaves orders of margin for rounding
//! while any wrong term (a sign, a missing cross product, a wrong frame)
//! shows as an error of at least 1e-4.

use nalgebra::{DMatrix, DVector};
use zfd_core::{
    regressor, rnea, BaseParameters, ModelError, RegressorWorkspace, Robot, Workspace,
    PARAMS_PER_BODY,
};

const TOL: f64 = 1e-9;

fn ur5() -> Robot {
    Robot::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/ur5_robot.urdf"
    ))
    .unwrap()
}

/// A small arm with a prismatic joint, an oblique axis and a fixed joint
/// carrying mass (so the internal z-axis rotation and merging are exercised).
const ODD_URDF: &str = r#"<?xml version="1.0"?>
<robot name="odd">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.01 0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0005" izz="0.015"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0.02" rpy="0 0.4 0"/><mass value="1.2"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.011"/></inertial></link>
  <link name="l2f"><inertial><origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="0.3 0.9 -0.2"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <joint name="jf" type="fixed"><parent link="l2"/><child link="l2f"/><origin xyz="0.2 0 0" rpy="0 0 0.5"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2f"/><child link="l3"/>
    <origin xyz="0.1 0 0" rpy="0 0.5 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>"#;

struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

fn robots() -> Vec<Robot> {
    vec![
        Robot::paper_arm(),
        ur5(),
        Robot::from_urdf_str(ODD_URDF).unwrap(),
    ]
}

/// `Y pi == rnea` on 200 random states of each robot (positions over the
/// whole circle, speeds and accelerations up to 3 rad/s and 10 rad/s^2:
/// every velocity product and the gravity term are exercised).
#[test]
fn regressor_times_parameters_is_rnea() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for robot in robots() {
        let n = robot.dof();
        let pi = DVector::from_vec(robot.inertial_parameters());
        assert_eq!(pi.len(), PARAMS_PER_BODY * n);
        let mut rws = RegressorWorkspace::new(&robot);
        let mut ws = Workspace::new(&robot);
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-3.2, 3.2)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-10.0, 10.0)).collect();
            let y = regressor(&robot, &mut rws, &q, &qd, &qdd).unwrap();
            assert_eq!(y.shape(), (n, PARAMS_PER_BODY * n));
            let tau_y = y * &pi;
            let tau = rnea(&robot, &mut ws, &q, &qd, &qdd).unwrap();
            for j in 0..n {
                let e = (tau_y[j] - tau[j]).abs() / tau[j].abs().max(1.0);
                worst = worst.max(e);
            }
        }
        println!(
            "{}: max |Y pi - rnea| / max(1, |tau|) = {worst:.2e}",
            robot.name()
        );
        assert!(worst < TOL, "{}: {worst:e}", robot.name());
    }
}

/// The parameters are those of the user's frames: the mass entries are the
/// body masses and the first moments are `m c` of `body_inertials()`.
#[test]
fn parameters_are_in_the_user_frames() {
    for robot in robots() {
        let pi = robot.inertial_parameters();
        for (i, b) in robot.body_inertials().iter().enumerate() {
            let p = &pi[PARAMS_PER_BODY * i..PARAMS_PER_BODY * (i + 1)];
            assert!((p[0] - b.mass).abs() < 1e-15);
            let h = b.first_moment();
            for a in 0..3 {
                assert!((p[1 + a] - h[a]).abs() < 1e-14, "{}", robot.name());
            }
            let io = b.inertia_about_origin();
            let want = [
                io[(0, 0)],
                io[(0, 1)],
                io[(0, 2)],
                io[(1, 1)],
                io[(1, 2)],
                io[(2, 2)],
            ];
            for a in 0..6 {
                assert!((p[4 + a] - want[a]).abs() < 1e-14, "{}", robot.name());
            }
        }
        assert_eq!(robot.inertial_parameter_names().len(), pi.len());
    }
}

/// The base parameters reproduce the torques: `Y1 pi_base == Y pi`, and
/// the dependent columns are the stated combinations of the independent
/// ones (`Y2 == Y1 K`) on fresh states. A 6R arm whose first axis is
/// vertical (parallel to gravity) has 36 base parameters, as both the paper
/// arm and the UR5 must.
#[test]
fn base_parameters_fold_the_regressor() {
    let mut rng = Rng(77);
    for robot in robots() {
        let n = robot.dof();
        let base = BaseParameters::compute(&robot, 40, 1).unwrap();
        assert!(!base.is_empty());
        assert_eq!(base.independent.len() + base.dependent.len(), 10 * n);
        let pi = robot.inertial_parameters();
        let pb = DVector::from_vec(base.reduce(&pi));
        let mut rws = RegressorWorkspace::new(&robot);
        for _ in 0..50 {
            let q: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect();
            let y = regressor(&robot, &mut rws, &q, &qd, &qdd).unwrap().clone();
            let y1 = y.select_columns(&base.independent);
            let y2 = y.select_columns(&base.dependent);
            let tau = &y * DVector::from_vec(pi.clone());
            let tau_b = &y1 * &pb;
            assert!((tau - tau_b).amax() < 1e-9, "{}", robot.name());
            let resid: DMatrix<f64> = &y1 * &base.combination - y2;
            assert!(resid.amax() < 1e-9, "{}: {:e}", robot.name(), resid.amax());
        }
        println!(
            "{}: {} base parameters of {}",
            robot.name(),
            base.len(),
            10 * n
        );
        if n == 6 {
            assert_eq!(base.len(), 36, "{}", robot.name());
        }
    }
}

/// Bad input is an error, not a panic.
#[test]
fn bad_input_is_an_error() {
    let robot = Robot::paper_arm();
    let mut rws = RegressorWorkspace::new(&robot);
    let z = [0.0; 6];
    assert!(matches!(
        regressor(&robot, &mut rws, &z[..5], &z, &z),
        Err(ModelError::DofMismatch { .. })
    ));
    let mut bad = z;
    bad[2] = f64::NAN;
    assert!(matches!(
        regressor(&robot, &mut rws, &z, &bad, &z),
        Err(ModelError::NonFinite { .. })
    ));
    let other = ur5().with_locked_joints(&[("wrist_3_joint", 0.0)]).unwrap();
    let mut rws5 = RegressorWorkspace::new(&other);
    assert!(regressor(&robot, &mut rws5, &z, &z, &z).is_err());
}
