//! The dynamic regressor: rigid-body inverse dynamics written linear in the
//! inertial parameters,
//!
//! ```text
//! tau = H(q) qdd + C(q, qd) qd + G(q) = Y(q, qd, qdd) pi
//! ```
//!
//! with `Y` of size `n x 10n` and `pi` the standard ten parameters of each
//! body `i` (body `i` moves with joint `i`), in this order:
//!
//! ```text
//! pi_i = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]
//! ```
//!
//! * `m` the body's mass \[kg\] (links merged by fixed joints included);
//! * `m c` the first moment \[kg*m\], `c` the centre of mass;
//! * `I..` the rotational inertia **about the joint frame's origin** (not the
//!   centre of mass: `I_o = I_c + m (|c|^2 1 - c c^T)`) \[kg*m^2\], tensor
//!   entries with `+Ixy` off the diagonal (URDF style);
//!
//! all expressed in the user's joint frame, the frame of
//! [`fk`](crate::fk) and [`Robot::body_inertials`]: MDH frame `i`, or the
//! URDF joint's child-link frame. (Internally zfd-core turns each body so
//! that its joint axis is z; the regressor undoes that rotation, so `pi` does
//! not depend on it.)
//!
//! `Y` is computed by the Newton-Euler recursion: a forward pass gives each
//! body's angular velocity `w`, acceleration `wd` and the acceleration `a` of
//! its frame origin (gravity included as an upward acceleration of the
//! base); the body's wrench about its origin is linear in its parameters,
//!
//! ```text
//! f = m a + wd x (m c) + w x (w x (m c))
//! n = I_o wd + w x (I_o w) + (m c) x a
//! ```
//!
//! and a backward pass carries each body's 6 x 10 block through its
//! ancestors' joints, projecting on each joint axis.
//!
//! Rotor inertia, friction and gears are not rigid-body parameters and are
//! not in `Y`; an identification adds their columns (`zfd::identify`).

use crate::prelude::*;
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

use crate::error::{ModelError, Result};
use crate::model::{JointType, Robot};
use crate::workspace::{check_input, check_ws, Workspace};

/// Number of standard inertial parameters per body.
pub const PARAMS_PER_BODY: usize = 10;

/// Names of the ten parameters of a body, in the order of `pi`.
pub const PARAMETER_NAMES: [&str; PARAMS_PER_BODY] = [
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz",
];

/// Units of the ten parameters of a body (revolute or prismatic alike).
pub const PARAMETER_UNITS: [&str; PARAMS_PER_BODY] = [
    "kg", "kg*m", "kg*m", "kg*m", "kg*m^2", "kg*m^2", "kg*m^2", "kg*m^2", "kg*m^2", "kg*m^2",
];

type Block = SMatrix<f64, 6, PARAMS_PER_BODY>;

/// Buffers of [`regressor`], sized once for a robot; after
/// [`RegressorWorkspace::new`] no call allocates.
#[derive(Clone, Debug)]
pub struct RegressorWorkspace {
    ws: Workspace,
    w: Vec<Vector3<f64>>,
    wd: Vec<Vector3<f64>>,
    a: Vec<Vector3<f64>>,
    block: Vec<Block>,
    y: DMatrix<f64>,
}

impl RegressorWorkspace {
    /// Buffers for `robot` (`Y` is `dof x 10 dof`).
    pub fn new(robot: &Robot) -> Self {
        let n = robot.dof();
        Self {
            ws: Workspace::new(robot),
            w: vec![Vector3::zeros(); n],
            wd: vec![Vector3::zeros(); n],
            a: vec![Vector3::zeros(); n],
            block: vec![Block::zeros(); n],
            y: DMatrix::zeros(n, PARAMS_PER_BODY * n),
        }
    }

    /// Number of joints this workspace is sized for.
    pub fn dof(&self) -> usize {
        self.w.len()
    }
}

#[inline(always)]
fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `I v` as a 3 x 6 matrix times `[Ixx, Ixy, Ixz, Iyy, Iyz, Izz]`.
#[inline(always)]
fn inertia_map(v: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    SMatrix::<f64, 3, 6>::new(
        v.x, v.y, v.z, 0.0, 0.0, 0.0, //
        0.0, v.x, 0.0, v.y, v.z, 0.0, //
        0.0, 0.0, v.x, 0.0, v.y, v.z,
    )
}

/// The body wrench about its origin, `[f; n] = A(w, wd, a) pi_i`, all in one
/// frame.
#[inline(always)]
fn wrench_block(w: &Vector3<f64>, wd: &Vector3<f64>, a: &Vector3<f64>) -> Block {
    let mut b = Block::zeros();
    let hw = hat(w);
    b.fixed_view_mut::<3, 1>(0, 0).copy_from(a);
    b.fixed_view_mut::<3, 3>(0, 1)
        .copy_from(&(hat(wd) + hw * hw));
    b.fixed_view_mut::<3, 3>(3, 1).copy_from(&(-hat(a)));
    b.fixed_view_mut::<3, 6>(3, 4)
        .copy_from(&(inertia_map(wd) + hw * inertia_map(w)));
    b
}

/// The dynamic regressor `Y(q, qd, qdd)` \[n x 10n\]: `Y pi = rnea(q, qd, qdd)`
/// for the standard parameters `pi` of [`Robot::inertial_parameters`] (see
/// the module documentation for their order and frames). Rigid bodies only,
/// gravity included; row `j` is joint `j`'s torque \[N*m\] (force \[N\] for a
/// prismatic joint), columns `10 i .. 10 i + 10` body `i`'s parameters.
///
/// * `q` joint positions \[rad or m\], `qd` velocities \[rad/s or m/s\],
///   `qdd` accelerations \[rad/s^2 or m/s^2\], each of length `robot.dof()`.
///
/// Errors: [`ModelError::DofMismatch`] for a wrong length or a workspace made
/// for another robot, [`ModelError::NonFinite`] for NaN or infinite input.
/// Allocates nothing.
pub fn regressor<'w>(
    robot: &Robot,
    rws: &'w mut RegressorWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, &rws.ws)?;
    let n = robot.dof();
    if rws.w.len() != n {
        return Err(ModelError::DofMismatch {
            what: "regressor workspace",
            expected: n,
            found: rws.w.len(),
        });
    }
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    check_input("qdd", n, qdd)?;
    crate::dynamics::joint_transforms(robot, &mut rws.ws, q);
    let g0 = -robot.gravity;
    // forward pass: velocities and accelerations in the internal body frames
    for i in 0..n {
        let b = &robot.bodies[i];
        let r = rws.ws.rot[i];
        let p = rws.ws.pos[i];
        let (wp, wdp, ap) = match b.parent {
            None => (Vector3::zeros(), Vector3::zeros(), g0),
            Some(k) => (rws.w[k], rws.wd[k], rws.a[k]),
        };
        let acc_parent = ap + wdp.cross(&p) + wp.cross(&wp.cross(&p));
        let a_i = r.tr_mul(&acc_parent);
        let we = r.tr_mul(&wp);
        let wde = r.tr_mul(&wdp);
        let v = qd[i];
        let (w, wd, a) = match b.kind {
            JointType::Revolute => (
                Vector3::new(we.x, we.y, we.z + v),
                Vector3::new(wde.x + we.y * v, wde.y - we.x * v, wde.z + qdd[i]),
                a_i,
            ),
            JointType::Prismatic => {
                let cor = 2.0 * Vector3::new(we.y * v, -we.x * v, 0.0);
                (we, wde, a_i + cor + Vector3::new(0.0, 0.0, qdd[i]))
            }
        };
        rws.w[i] = w;
        rws.wd[i] = wd;
        rws.a[i] = a;
        // the block in the user's joint frame (x_internal = U x_user), then
        // its wrench rows turned back to the internal frame
        let u = b.user_rot;
        let bu = wrench_block(&u.tr_mul(&w), &u.tr_mul(&wd), &u.tr_mul(&a));
        let mut bi = Block::zeros();
        bi.fixed_view_mut::<3, 10>(0, 0)
            .copy_from(&(u * bu.fixed_view::<3, 10>(0, 0)));
        bi.fixed_view_mut::<3, 10>(3, 0)
            .copy_from(&(u * bu.fixed_view::<3, 10>(3, 0)));
        rws.block[i] = bi;
    }
    // backward pass: carry each body's block down to the base, projecting
    // on every joint it passes
    rws.y.fill(0.0);
    for i in 0..n {
        let mut blk = rws.block[i];
        let mut j = i;
        loop {
            let row = match robot.bodies[j].kind {
                JointType::Revolute => 5,
                JointType::Prismatic => 2,
            };
            for c in 0..PARAMS_PER_BODY {
                rws.y[(j, PARAMS_PER_BODY * i + c)] = blk[(row, c)];
            }
            let Some(k) = robot.bodies[j].parent else {
                break;
            };
            let r = rws.ws.rot[j];
            let ph = hat(&rws.ws.pos[j]);
            let f = r * blk.fixed_view::<3, 10>(0, 0);
            let m = r * blk.fixed_view::<3, 10>(3, 0) + ph * f;
            blk.fixed_view_mut::<3, 10>(0, 0).copy_from(&f);
            blk.fixed_view_mut::<3, 10>(3, 0).copy_from(&m);
            j = k;
        }
    }
    Ok(&rws.y)
}

impl Robot {
    /// The standard inertial parameters `pi` of the model \[kg, kg*m,
    /// kg*m^2\], `10 dof` values in the order of [`regressor`]: per body
    /// `[m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]`, first moment and
    /// inertia about the joint frame's origin, in the user's joint frame.
    /// `regressor(q, qd, qdd) * pi == rnea(q, qd, qdd)`.
    pub fn inertial_parameters(&self) -> Vec<f64> {
        let mut pi = Vec::with_capacity(PARAMS_PER_BODY * self.dof());
        for b in &self.bodies {
            let u = b.user_rot;
            let h = u.tr_mul(&b.h);
            let io = u.transpose() * b.inertia_o * u;
            pi.extend_from_slice(&[
                b.mass,
                h.x,
                h.y,
                h.z,
                io[(0, 0)],
                io[(0, 1)],
                io[(0, 2)],
                io[(1, 1)],
                io[(1, 2)],
                io[(2, 2)],
            ]);
        }
        pi
    }

    /// Names of the standard parameters, `"<name>_<joint>"` (e.g.
    /// `"mcx_joint2"`), in the order of [`Robot::inertial_parameters`].
    pub fn inertial_parameter_names(&self) -> Vec<String> {
        self.joint_names
            .iter()
            .flat_map(|j| PARAMETER_NAMES.iter().map(move |p| format!("{p}_{j}")))
            .collect()
    }
}

/// The base (identifiable) parameters of a robot's regressor: the columns of
/// `Y` that are linearly independent over all states, and how the others
/// fold into them.
///
/// Some standard parameters never affect the torques (a base body's mass),
/// and some only in fixed combinations (a link's `Izz` with the next link's
/// mass times a length squared). With the columns split into independent
/// ones `Y1` and dependent ones `Y2 = Y1 K`,
///
/// ```text
/// Y pi = Y1 (pi1 + K pi2) = Y1 pi_base
/// ```
///
/// Found numerically: `Y` is stacked over random states and factorised by QR
/// with column pivoting (Gautier's method); a column is independent when its
/// pivot exceeds `1e-8` of the largest (the exact structure gives zero pivots
/// up to rounding, ~1e-14).
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameters {
    /// Indices into `pi` of the independent columns, ascending.
    pub independent: Vec<usize>,
    /// Indices into `pi` of the dependent columns, ascending.
    pub dependent: Vec<usize>,
    /// `K` (`independent.len() x dependent.len()`): `pi_base = pi1 + K pi2`.
    pub combination: DMatrix<f64>,
}

impl BaseParameters {
    /// Finds the base parameters of `robot` from `samples` random states
    /// (positions uniform in +-pi, or +-0.5 m for prismatic joints;
    /// velocities and accelerations uniform in +-2) drawn from `seed`;
    /// `samples >= 20` is plenty for six joints.
    pub fn compute(robot: &Robot, samples: usize, seed: u64) -> Result<Self> {
        let n = robot.dof();
        let p = PARAMS_PER_BODY * n;
        let samples = samples.max(p.div_ceil(n) + 5);
        let mut rws = RegressorWorkspace::new(robot);
        let mut w = DMatrix::zeros(samples * n, p);
        let mut s = seed ^ 0x9e37_79b9_7f4a_7c15;
        let mut uni = |lo: f64, hi: f64| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let u = (s.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        };
        let types = robot.joint_types();
        let mut q = vec![0.0; n];
        let mut qd = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        for k in 0..samples {
            for j in 0..n {
                let range = match types[j] {
                    JointType::Revolute => core::f64::consts::PI,
                    JointType::Prismatic => 0.5,
                };
                q[j] = uni(-range, range);
                qd[j] = uni(-2.0, 2.0);
                qdd[j] = uni(-2.0, 2.0);
            }
            let y = regressor(robot, &mut rws, &q, &qd, &qdd)?;
            w.view_mut((k * n, 0), (n, p)).copy_from(y);
        }
        Ok(Self::from_stacked(&w, 1e-8))
    }

    /// The base parameters of a stacked regressor `w` (rows: samples x
    /// joints, columns: parameters): a column is independent when its
    /// pivot of the column-pivoted QR exceeds `rel_tol` times the largest.
    pub fn from_stacked(w: &DMatrix<f64>, rel_tol: f64) -> Self {
        let p = w.ncols();
        let qr = w.clone().col_piv_qr();
        let r = qr.r();
        let perm = qr.p();
        // the permutation as indices: column k of W P is column order[k] of W
        let mut order: Vec<usize> = (0..p).collect();
        {
            let mut m = DMatrix::<f64>::zeros(1, p);
            for (k, v) in order.iter().enumerate() {
                m[(0, k)] = *v as f64;
            }
            perm.permute_columns(&mut m);
            for (k, v) in order.iter_mut().enumerate() {
                *v = m[(0, k)] as usize;
            }
        }
        let diag_max = (0..r.nrows().min(p))
            .map(|k| r[(k, k)].abs())
            .fold(0.0, f64::max);
        let rank = (0..r.nrows().min(p))
            .take_while(|&k| r[(k, k)].abs() > rel_tol * diag_max)
            .count();
        let r11 = r.view((0, 0), (rank, rank)).into_owned();
        let r12 = r.view((0, rank), (rank, p - rank)).into_owned();
        let k_perm = r11
            .solve_upper_triangular(&r12)
            .unwrap_or_else(|| DMatrix::zeros(rank, p - rank));
        // sort both sets ascending, permuting K's rows and columns with them
        let mut ind: Vec<(usize, usize)> = order[..rank].iter().copied().zip(0..rank).collect();
        let mut dep: Vec<(usize, usize)> = order[rank..].iter().copied().zip(0..p - rank).collect();
        ind.sort_unstable();
        dep.sort_unstable();
        let mut k = DMatrix::zeros(rank, p - rank);
        for (a, &(_, ra)) in ind.iter().enumerate() {
            for (b, &(_, cb)) in dep.iter().enumerate() {
                let v = k_perm[(ra, cb)];
                k[(a, b)] = if v.abs() < 1e-10 { 0.0 } else { v };
            }
        }
        Self {
            independent: ind.into_iter().map(|(c, _)| c).collect(),
            dependent: dep.into_iter().map(|(c, _)| c).collect(),
            combination: k,
        }
    }

    /// Number of base parameters.
    pub fn len(&self) -> usize {
        self.independent.len()
    }

    /// Whether there is no base parameter (never, for a valid robot).
    pub fn is_empty(&self) -> bool {
        self.independent.is_empty()
    }

    /// The base parameters of a standard parameter vector:
    /// `pi_base = pi1 + K pi2` (`pi` of length `10 dof`).
    pub fn reduce(&self, pi: &[f64]) -> Vec<f64> {
        self.independent
            .iter()
            .enumerate()
            .map(|(a, &c)| {
                pi[c]
                    + self
                        .dependent
                        .iter()
                        .enumerate()
                        .map(|(b, &d)| self.combination[(a, b)] * pi[d])
                        .sum::<f64>()
            })
            .collect()
    }

    /// Each base parameter as text, e.g. `"Izz_joint1 + 0.0697*m_joint2"`,
    /// from the standard parameters' `names`.
    pub fn describe(&self, names: &[String]) -> Vec<String> {
        self.independent
            .iter()
            .enumerate()
            .map(|(a, &c)| {
                let mut s = names[c].clone();
                for (b, &d) in self.dependent.iter().enumerate() {
                    let k = self.combination[(a, b)];
                    if k != 0.0 {
                        let sign = if k < 0.0 { '-' } else { '+' };
                        s.push_str(&format!(" {sign} {:.6}*{}", k.abs(), names[d]));
                    }
                }
                s
            })
            .collect()
    }
}
