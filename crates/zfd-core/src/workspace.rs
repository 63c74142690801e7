//! Scratch space for the algorithms, sized once per robot.

use crate::prelude::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{ModelError, Result};
use crate::model::Robot;

/// A rigid transform: a point `x` of the frame is `rotation * x + translation`
/// in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation matrix (columns: the frame's axes in base coordinates).
    pub rotation: Matrix3<f64>,
    /// Origin of the frame in base coordinates \[m\].
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }
}

impl Pose {
    /// The 4x4 homogeneous matrix.
    pub fn to_homogeneous(&self) -> nalgebra::Matrix4<f64> {
        let mut m = nalgebra::Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }
}

/// Reusable buffers for every algorithm of this crate (Pinocchio's `Data`,
/// kept small). Create it once with [`Workspace::new`]; after that no
/// algorithm allocates. A workspace belongs to the robot it was made for
/// (same number of joints); results are references into it, valid until the
/// next call.
#[derive(Clone, Debug)]
pub struct Workspace {
    pub(crate) n: usize,
    // joint transforms at the current q: parent <- child
    pub(crate) rot: Vec<Matrix3<f64>>,
    pub(crate) pos: Vec<Vector3<f64>>,
    /// (cos q, sin q) per joint ((1, 0) for prismatic)
    pub(crate) cs: Vec<(f64, f64)>,
    // per-body recursion quantities (body frames)
    pub(crate) w: Vec<Vector3<f64>>,
    pub(crate) wd: Vec<Vector3<f64>>,
    pub(crate) a: Vec<Vector3<f64>>,
    pub(crate) f: Vec<Vector3<f64>>,
    pub(crate) m: Vec<Vector3<f64>>,
    // the compensator's split RNEA (`w`, `wd`, `a` above carry its
    // velocity channel): the inertial channel's (`H qdd`) angular and
    // linear accelerations and the wrenches of both channels
    pub(crate) wd_inertial: Vec<Vector3<f64>>,
    pub(crate) a_inertial: Vec<Vector3<f64>>,
    pub(crate) f_inertial: Vec<Vector3<f64>>,
    pub(crate) m_inertial: Vec<Vector3<f64>>,
    pub(crate) f_velocity: Vec<Vector3<f64>>,
    pub(crate) m_velocity: Vec<Vector3<f64>>,
    // composites over subtrees (CRBA, gravity, Coriolis): mass, first
    // moment, inertia about the origin, Coriolis `B` and momentum
    pub(crate) mc: Vec<f64>,
    pub(crate) hc: Vec<Vector3<f64>>,
    pub(crate) ic: Vec<Matrix3<f64>>,
    pub(crate) bc: Vec<Matrix3<f64>>,
    pub(crate) pc: Vec<Vector3<f64>>,
    // world frame quantities
    pub(crate) wrot: Vec<Matrix3<f64>>,
    pub(crate) wpos: Vec<Vector3<f64>>,
    pub(crate) s_w: Vec<Vector3<f64>>,
    pub(crate) s_v: Vec<Vector3<f64>>,
    pub(crate) sd_w: Vec<Vector3<f64>>,
    pub(crate) sd_v: Vec<Vector3<f64>>,
    pub(crate) poses: Vec<Pose>,
    // outputs
    pub(crate) tau: DVector<f64>,
    /// The compensator's inertial torque `H qdd`.
    pub(crate) tau_inertial: DVector<f64>,
    /// The compensator's velocity torque `C qd`.
    pub(crate) tau_velocity: DVector<f64>,
    pub(crate) gravity: DVector<f64>,
    pub(crate) qdd: DVector<f64>,
    pub(crate) mass: DMatrix<f64>,
    /// Forward dynamics' `L D L^T` factor of `H` (L below the diagonal, D on it)
    pub(crate) ldlt: DMatrix<f64>,
    /// 1 / D of the L D L^T factor in `ldlt`
    pub(crate) inv_d: Vec<f64>,
    pub(crate) coriolis: DMatrix<f64>,
    pub(crate) jacobian: DMatrix<f64>,
}

impl Workspace {
    /// Buffers for `robot`.
    pub fn new(robot: &Robot) -> Self {
        let n = robot.dof();
        let v3 = vec![Vector3::zeros(); n];
        let m3 = vec![Matrix3::zeros(); n];
        Self {
            n,
            rot: m3.clone(),
            pos: v3.clone(),
            cs: vec![(1.0, 0.0); n],
            w: v3.clone(),
            wd: v3.clone(),
            a: v3.clone(),
            f: v3.clone(),
            m: v3.clone(),
            wd_inertial: v3.clone(),
            a_inertial: v3.clone(),
            f_inertial: v3.clone(),
            m_inertial: v3.clone(),
            f_velocity: v3.clone(),
            m_velocity: v3.clone(),
            mc: vec![0.0; n],
            hc: v3.clone(),
            ic: m3.clone(),
            bc: m3.clone(),
            pc: v3.clone(),
            wrot: m3.clone(),
            wpos: v3.clone(),
            s_w: v3.clone(),
            s_v: v3.clone(),
            sd_w: v3.clone(),
            sd_v: v3,
            poses: vec![Pose::default(); robot.frames().len()],
            tau: DVector::zeros(n),
            tau_inertial: DVector::zeros(n),
            tau_velocity: DVector::zeros(n),
            gravity: DVector::zeros(n),
            qdd: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            ldlt: DMatrix::zeros(n, n),
            inv_d: vec![0.0; n],
            coriolis: DMatrix::zeros(n, n),
            jacobian: DMatrix::zeros(6, n),
        }
    }

    /// Number of joints this workspace is sized for.
    pub fn dof(&self) -> usize {
        self.n
    }
}

/// Checks one input vector: length and finiteness.
#[inline]
pub(crate) fn check_input(what: &'static str, n: usize, v: &[f64]) -> Result<()> {
    if v.len() != n {
        return Err(ModelError::DofMismatch {
            what,
            expected: n,
            found: v.len(),
        });
    }
    // x * 0 is 0 for a finite x and NaN otherwise: one branch-free sum on
    // the fast path, the search for the index only when something is wrong
    let probe: f64 = v.iter().map(|x| x * 0.0).sum();
    if probe == 0.0 {
        return Ok(());
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ModelError::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

#[inline]
pub(crate) fn check_ws(robot: &Robot, ws: &Workspace) -> Result<()> {
    if ws.n != robot.dof() || ws.poses.len() != robot.frames().len() {
        return Err(ModelError::DofMismatch {
            what: "workspace",
            expected: robot.dof(),
            found: ws.n,
        });
    }
    Ok(())
}
