//! Rigid-body algorithms on a [`Robot`]: kinematics, RNEA, mass matrix,
//! gravity, Coriolis matrix and forward dynamics.
//!
//! All take `(&Robot, &mut Workspace, ...)`, check their inputs (length and
//! finiteness, a few ns) and return a reference into the workspace. None
//! allocates. Vectors are in model joint order; torques in N*m (N for a
//! prismatic joint), joint side, rigid bodies only (no friction, no rotor
//! inertia) unless the name says otherwise.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{ModelError, Result};
use crate::model::{Body, JointType, Robot, Rot0};
use crate::workspace::{check_input, check_ws, Pose, Workspace};

/// The six independent entries of a symmetric 3x3 matrix, in the order
/// `(xx, xy, xz, yy, yz, zz)` of the unrolled kernels.
#[inline(always)]
fn sym6(m: &Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)],
    ]
}

/// `R I R^T` for a symmetric `I`, written out (nalgebra's generic 3x3
/// products are not fully unrolled).
#[inline(always)]
pub(crate) fn sandwich_sym(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    // A = R I (9 entries), then A R^T, symmetric: 6 entries
    let (r00, r01, r02) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
    let (r10, r11, r12) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let (r20, r21, r22) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let [i00, i01, i02, i11, i12, i22] = sym6(i);
    let a00 = r00 * i00 + r01 * i01 + r02 * i02;
    let a01 = r00 * i01 + r01 * i11 + r02 * i12;
    let a02 = r00 * i02 + r01 * i12 + r02 * i22;
    let a10 = r10 * i00 + r11 * i01 + r12 * i02;
    let a11 = r10 * i01 + r11 * i11 + r12 * i12;
    let a12 = r10 * i02 + r11 * i12 + r12 * i22;
    let a20 = r20 * i00 + r21 * i01 + r22 * i02;
    let a21 = r20 * i01 + r21 * i11 + r22 * i12;
    let a22 = r20 * i02 + r21 * i12 + r22 * i22;
    let b00 = a00 * r00 + a01 * r01 + a02 * r02;
    let b01 = a00 * r10 + a01 * r11 + a02 * r12;
    let b02 = a00 * r20 + a01 * r21 + a02 * r22;
    let b11 = a10 * r10 + a11 * r11 + a12 * r12;
    let b12 = a10 * r20 + a11 * r21 + a12 * r22;
    let b22 = a20 * r20 + a21 * r21 + a22 * r22;
    Matrix3::new(b00, b01, b02, b01, b11, b12, b02, b12, b22)
}

#[inline(always)]
fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `R v` with `R = R0 Rz(q)` the joint's rotation (parent <- child), from
/// `cs = (cos q, sin q)`, exploiting the structure of `R0`.
#[inline(always)]
pub(crate) fn rot_mul(b: &Body, cs: (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
    let (c, s) = cs;
    let (x, y, z) = (c * v.x - s * v.y, s * v.x + c * v.y, v.z);
    match b.rot0_kind {
        Rot0::Identity => Vector3::new(x, y, z),
        Rot0::XPos => Vector3::new(x, -z, y),
        Rot0::XNeg => Vector3::new(x, z, -y),
        Rot0::General => b.rot0 * Vector3::new(x, y, z),
    }
}

/// The joint rotation `R = R0 Rz(q)` as a matrix.
#[inline(always)]
fn rot_mat(b: &Body, cs: (f64, f64)) -> Matrix3<f64> {
    let (c, s) = cs;
    b.rot0 * Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// `R^T v` (child <- parent), see [`rot_mul`].
#[inline(always)]
pub(crate) fn rot_tr_mul(b: &Body, cs: (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
    let w = match b.rot0_kind {
        Rot0::Identity => *v,
        Rot0::XPos => Vector3::new(v.x, v.z, -v.y),
        Rot0::XNeg => Vector3::new(v.x, -v.z, v.y),
        Rot0::General => b.rot0.tr_mul(v),
    };
    let (c, s) = cs;
    Vector3::new(c * w.x + s * w.y, c * w.y - s * w.x, w.z)
}

/// `R M R^T` for a symmetric `M`, see [`rot_mul`].
#[inline(always)]
pub(crate) fn rot_sandwich(b: &Body, cs: (f64, f64), m: &Matrix3<f64>) -> Matrix3<f64> {
    let (c, s) = cs;
    let [m00, m01, m02, m11, m12, m22] = sym6(m);
    // Rz M Rz^T
    let (cc, ss, cs2) = (c * c, s * s, c * s);
    let a00 = cc * m00 - 2.0 * cs2 * m01 + ss * m11;
    let a11 = ss * m00 + 2.0 * cs2 * m01 + cc * m11;
    let a01 = cs2 * (m00 - m11) + (cc - ss) * m01;
    let a02 = c * m02 - s * m12;
    let a12 = s * m02 + c * m12;
    let a22 = m22;
    match b.rot0_kind {
        Rot0::Identity => Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
        // P A P^T with P a signed permutation: entry (i, j) = sg_i sg_j A[p_i, p_j]
        // XPos: p = (0, 2, 1), sg = (1, -1, 1)
        Rot0::XPos => Matrix3::new(a00, -a02, a01, -a02, a22, -a12, a01, -a12, a11),
        // XNeg: p = (0, 2, 1), sg = (1, 1, -1)
        Rot0::XNeg => Matrix3::new(a00, a02, -a01, a02, a22, -a12, -a01, -a12, a11),
        Rot0::General => sandwich_sym(
            &b.rot0,
            &Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
        ),
    }
}

/// Joint transforms parent <- child at `q` (rot, pos, and `cs` for the
/// structured products), exploiting the internal z axis: R = R0 Rz(q).
#[inline(always)]
pub(crate) fn joint_transforms(robot: &Robot, ws: &mut Workspace, q: &[f64]) {
    crate::trig::cos_sin_all(&q[..robot.bodies.len()], &mut ws.cs);
    for (i, b) in robot.bodies.iter().enumerate() {
        match b.kind {
            JointType::Revolute => {
                let (c, s) = ws.cs[i];
                let c0 = b.rot0.column(0);
                let c1 = b.rot0.column(1);
                let r = &mut ws.rot[i];
                r.set_column(0, &(c0 * c + c1 * s));
                r.set_column(1, &(c1 * c - c0 * s));
                r.set_column(2, &b.rot0.column(2));
                ws.pos[i] = b.pos0;
            }
            JointType::Prismatic => {
                ws.cs[i] = (1.0, 0.0);
                ws.rot[i] = b.rot0;
                ws.pos[i] = b.pos0 + b.rot0.column(2) * q[i];
            }
        }
    }
}

/// [`joint_transforms`] without the full rotation matrices: `cs` and `pos`
/// only, all that the body-frame recursions (RNEA, CRBA, gravity, the
/// compensator) need.
#[inline(always)]
pub(crate) fn joint_transforms_local(robot: &Robot, ws: &mut Workspace, q: &[f64]) {
    crate::trig::cos_sin_all(&q[..robot.bodies.len()], &mut ws.cs);
    for (i, b) in robot.bodies.iter().enumerate() {
        match b.kind {
            JointType::Revolute => {
                ws.pos[i] = b.pos0;
            }
            JointType::Prismatic => {
                ws.cs[i] = (1.0, 0.0);
                ws.pos[i] = b.pos0 + b.rot0.column(2) * q[i];
            }
        }
    }
}

/// Inverse dynamics by the recursive Newton-Euler algorithm:
/// `tau = H(q) qdd + C(q, qd) qd + G(q)` \[N*m\], joint side, rigid bodies only
/// (Pinocchio's `rnea`).
///
/// * `q` joint positions \[rad\], `qd` velocities \[rad/s\], `qdd` accelerations
///   \[rad/s^2\], each of length `robot.dof()`.
pub fn rnea<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<&'w DVector<f64>> {
    check_ws(robot, ws)?;
    let n = robot.dof();
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    check_input("qdd", n, qdd)?;
    joint_transforms_local(robot, ws, q);
    rnea_passes(robot, ws, qd, qdd, true);
    Ok(&ws.tau)
}

/// Nonlinear effects `C(q, qd) qd + G(q)` \[N*m\] (RNEA with qdd = 0).
pub fn nonlinear_effects<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
) -> Result<&'w DVector<f64>> {
    check_ws(robot, ws)?;
    let n = robot.dof();
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    joint_transforms_local(robot, ws, q);
    rnea_zero_qdd(robot, ws, qd);
    Ok(&ws.tau)
}

fn rnea_zero_qdd(robot: &Robot, ws: &mut Workspace, qd: &[f64]) {
    // qdd = 0 through the same passes; a zero slice without allocation
    const Z: [f64; crate::model::MAX_DOF] = [0.0; crate::model::MAX_DOF];
    rnea_passes(robot, ws, qd, &Z[..robot.dof()], true);
}

/// Forward and backward RNEA passes on precomputed joint transforms;
/// writes `ws.tau`.
#[inline(always)]
pub(crate) fn rnea_passes(
    robot: &Robot,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: &[f64],
    with_gravity: bool,
) {
    let n = robot.dof();
    let g0 = if with_gravity {
        -robot.gravity
    } else {
        Vector3::zeros()
    };
    for i in 0..n {
        let b = &robot.bodies[i];
        let cs = ws.cs[i];
        let p = ws.pos[i];
        let (wp, wdp, ap) = match b.parent {
            None => (Vector3::zeros(), Vector3::zeros(), g0),
            Some(k) => (ws.w[k], ws.wd[k], ws.a[k]),
        };
        // the parent's acceleration last: it is on the chain from base to tip
        let acc_parent = (wdp.cross(&p) + wp.cross(&wp.cross(&p))) + ap;
        let a_i = rot_tr_mul(b, cs, &acc_parent);
        let we = rot_tr_mul(b, cs, &wp);
        let wde = rot_tr_mul(b, cs, &wdp);
        let (w, wd, a) = match b.kind {
            JointType::Revolute => {
                let v = qd[i];
                let w = Vector3::new(we.x, we.y, we.z + v);
                let wd = Vector3::new(wde.x + we.y * v, wde.y - we.x * v, wde.z + qdd[i]);
                (w, wd, a_i)
            }
            JointType::Prismatic => {
                let v = qd[i];
                let cor = 2.0 * Vector3::new(we.y * v, -we.x * v, 0.0);
                (we, wde, a_i + cor + Vector3::new(0.0, 0.0, qdd[i]))
            }
        };
        ws.w[i] = w;
        ws.wd[i] = wd;
        ws.a[i] = a;
        let (f, m) = own_wrench(b, &w, &wd, &a);
        ws.f[i] = f;
        ws.m[i] = m;
    }
    let tau = &mut ws.tau.as_mut_slice()[..n];
    for i in (0..n).rev() {
        let b = &robot.bodies[i];
        let f = ws.f[i];
        let m = ws.m[i];
        tau[i] = match b.kind {
            JointType::Revolute => m.z,
            JointType::Prismatic => f.z,
        };
        if let Some(k) = b.parent {
            let cs = ws.cs[i];
            let rf = rot_mul(b, cs, &f);
            // the child's moment last: it is on the chain from tip to base
            ws.m[k] = (ws.m[k] + ws.pos[i].cross(&rf)) + rot_mul(b, cs, &m);
            ws.f[k] += rf;
        }
    }
}

/// Generalised gravity `G(q)` \[N*m\]: the torque that holds the arm still
/// (Pinocchio's `computeGeneralizedGravity`, = `rnea(q, 0, 0)`). Computed from
/// composite masses and first moments, without the velocity terms.
pub fn gravity_torque<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
) -> Result<&'w DVector<f64>> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    joint_transforms_local(robot, ws, q);
    gravity_passes(robot, ws);
    Ok(&ws.gravity)
}

/// Composite-body gravity on precomputed transforms; writes `ws.gravity`.
#[inline(always)]
pub(crate) fn gravity_passes(robot: &Robot, ws: &mut Workspace) {
    let n = robot.dof();
    // gravity in each body frame (stored in ws.a)
    for i in 0..n {
        let b = &robot.bodies[i];
        let gp = match b.parent {
            None => robot.gravity,
            Some(k) => ws.a[k],
        };
        ws.a[i] = rot_tr_mul(b, ws.cs[i], &gp);
        ws.mc[i] = b.mass;
        ws.hc[i] = b.h;
    }
    let gravity = &mut ws.gravity.as_mut_slice()[..n];
    for i in (0..n).rev() {
        let b = &robot.bodies[i];
        let h = ws.hc[i];
        let g = ws.a[i];
        gravity[i] = match b.kind {
            JointType::Revolute => -(h.x * g.y - h.y * g.x),
            JointType::Prismatic => -ws.mc[i] * g.z,
        };
        if let Some(k) = b.parent {
            let m = ws.mc[i];
            ws.mc[k] += m;
            let hp = rot_mul(b, ws.cs[i], &h) + ws.pos[i] * m;
            ws.hc[k] += hp;
        }
    }
}

/// Joint-space inertia (mass) matrix `H(q)` \[kg*m^2\], symmetric positive
/// definite, rigid bodies only (Pinocchio's `crba`), by the composite-rigid-
/// body algorithm.
pub fn mass_matrix<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    joint_transforms_local(robot, ws, q);
    crba_passes(robot, ws);
    Ok(&ws.mass)
}

/// [`crba_passes`] for a serial chain of `N` revolute joints (body `i`'s
/// parent is `i - 1`; the 6- and 7-axis arms): [`crba_chain`] into `ws.mass`.
fn crba_revolute_chain<const N: usize>(robot: &Robot, ws: &mut Workspace) {
    let bodies: &[Body; N] = robot.bodies[..N].try_into().expect("N bodies");
    let cs: [(f64, f64); N] = ws.cs[..N].try_into().expect("N joints");
    // H written in place: column-major, so h[j][i] = H[i][j]
    let (h, _) = ws.mass.as_mut_slice().as_chunks_mut::<N>();
    let h: &mut [[f64; N]; N] = (&mut h[..N]).try_into().expect("n x n");
    let pos: [Vector3<f64>; N] = ws.pos[..N].try_into().expect("N joints");
    crba_chain(bodies, &cs, &pos, h, &mut ());
}

/// Work that rides on the levels of [`crba_chain`]. At level `i` (from
/// `N - 1`, the tip, down to 1) the chain moves quantities from body `i`'s
/// frame to its parent's: a force `f` to `f' = R f` and a moment about the
/// origin `m` to `m' = p x f' + R m`, with `R = R0 Rz(q_i)` (`R0` applied by
/// `r0`, `Rz` from `(c, s) = (cos q_i, sin q_i)`) and `p` the joint's offset
/// in the parent's frame. An implementor moves its own wrenches with the
/// same transform. `()` does nothing (the plain mass matrix).
trait ChainLevel {
    /// Whether `H`'s upper triangle is written too (else only the lower
    /// one, `h[j][i]` with `i >= j`).
    const UPPER: bool;
    fn level<R: Fn(f64, f64, f64) -> (f64, f64, f64)>(
        &mut self,
        i: usize,
        c: f64,
        s: f64,
        p: Vector3<f64>,
        r0: &R,
    );
}

impl ChainLevel for () {
    const UPPER: bool = true;
    #[inline(always)]
    fn level<R: Fn(f64, f64, f64) -> (f64, f64, f64)>(
        &mut self,
        _: usize,
        _: f64,
        _: f64,
        _: Vector3<f64>,
        _: &R,
    ) {
    }
}

/// The composite-rigid-body algorithm for a serial chain of `N` revolute
/// joints at the joint angles `cs = (cos q, sin q)` and offsets `pos` (the
/// bodies' `pos0`: a revolute joint does not move its origin): writes `H`
/// into `h` (column-major, `h[j][i] = H[i][j]`; both triangles are written
/// as they are found, H is symmetric, or the lower one, `i >= j`, only if
/// `L::UPPER` is false) and runs `extra` at every level. The
/// composite inertia (symmetric, 6 numbers) stays in registers instead of
/// the workspace, the sums are ordered so that the chain of dependent
/// operations from the tip to the base is short, and the last step of each
/// column and the base body's composite compute only what `H` needs.
#[inline(always)]
fn crba_chain<const N: usize, L: ChainLevel>(
    bodies: &[Body; N],
    cs: &[(f64, f64); N],
    pos: &[Vector3<f64>; N],
    h: &mut [[f64; N]; N],
    extra: &mut L,
) {
    // composite of the current body: first moment and inertia about the
    // origin (xx, xy, xz, yy, yz, zz), in its own frame
    let b = &bodies[N - 1];
    let mut hc = b.h;
    let mut ic = sym6(&b.inertia_o);
    // the columns F_c = Ic_c S_c (force f, moment m) of every body c >= i,
    // expressed in body i's frame; moved one body towards the base per level,
    // all with the same transform (structure of arrays, independent work)
    let mut col = [[0.0; N]; 6];
    for i in (0..N).rev() {
        col[0][i] = -hc.y;
        col[1][i] = hc.x;
        col[2][i] = 0.0;
        col[3][i] = ic[2];
        col[4][i] = ic[4];
        col[5][i] = ic[5];
        h[i][i] = ic[5];
        if i > 0 {
            let (c, s) = cs[i];
            let b = &bodies[i];
            let p = pos[i];
            match b.rot0_kind {
                Rot0::Identity => {
                    let r0 = |x: f64, y: f64, z: f64| (x, y, z);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::XPos => {
                    let r0 = |x: f64, y: f64, z: f64| (x, -z, y);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::XNeg => {
                    let r0 = |x: f64, y: f64, z: f64| (x, z, -y);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::General => {
                    let r = b.rot0;
                    let r0 = |x: f64, y: f64, z: f64| {
                        let v = r * Vector3::new(x, y, z);
                        (v.x, v.y, v.z)
                    };
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
            }
        }
        if i == 1 {
            // into the base body: only its composite zz is used (H[0][0])
            let bi = &bodies[1];
            let (c, s) = cs[1];
            let p = pos[1];
            let hp = rot_mul(bi, cs[1], &hc);
            let [m00, m01, _, m11, _, m22] = ic;
            let zz = match bi.rot0_kind {
                Rot0::Identity => m22,
                Rot0::XPos | Rot0::XNeg => s * s * m00 + 2.0 * (c * s) * m01 + c * c * m11,
                Rot0::General => {
                    let [m00, m01, m02, m11, m12, m22] = ic;
                    let i3 = Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22);
                    let r = rot_mat(bi, cs[1]);
                    (r.row(2) * i3 * r.row(2).transpose())[0]
                }
            };
            let d = 2.0 * p.dot(&hp);
            ic[5] = zz + (bi.crba_inertia0[5] + (d - 2.0 * p.z * hp.z));
        } else if i > 1 {
            let bi = &bodies[i];
            let (c, s) = cs[i];
            let p = pos[i];
            let hp = rot_mul(bi, cs[i], &hc);
            // R Ic R^T with R = R0 Rz(q)
            let [m00, m01, m02, m11, m12, m22] = ic;
            let (cc, ss, cs2) = (c * c, s * s, c * s);
            let a00 = cc * m00 - 2.0 * cs2 * m01 + ss * m11;
            let a11 = ss * m00 + 2.0 * cs2 * m01 + cc * m11;
            let a01 = cs2 * (m00 - m11) + (cc - ss) * m01;
            let a02 = c * m02 - s * m12;
            let a12 = s * m02 + c * m12;
            let a22 = m22;
            let r = match bi.rot0_kind {
                Rot0::Identity => [a00, a01, a02, a11, a12, a22],
                Rot0::XPos => [a00, -a02, a01, a22, -a12, a11],
                Rot0::XNeg => [a00, a02, -a01, a22, -a12, a11],
                Rot0::General => sym6(&sandwich_sym(
                    &bi.rot0,
                    &Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
                )),
            };
            // parallel-axis shift to the parent's origin,
            // M (|p|^2 1 - p p^T) + 2 (p . h) 1 - p h^T - h p^T: the
            // configuration-independent part (with the parent's own
            // inertia) is precomputed in `crba_inertia0`, and summed before
            // the rotated composite, which is on the critical path
            let d = 2.0 * p.dot(&hp);
            let (px, py, pz) = (p.x, p.y, p.z);
            let (hx, hy, hz) = (hp.x, hp.y, hp.z);
            let k0 = &bi.crba_inertia0;
            ic = [
                r[0] + (k0[0] + (d - 2.0 * px * hx)),
                r[1] + (k0[1] - (px * hy + hx * py)),
                r[2] + (k0[2] - (px * hz + hx * pz)),
                r[3] + (k0[3] + (d - 2.0 * py * hy)),
                r[4] + (k0[4] - (py * hz + hy * pz)),
                r[5] + (k0[5] + (d - 2.0 * pz * hz)),
            ];
            hc = hp + bi.crba_moment0;
        }
    }
}

/// One level of [`crba_revolute_chain`]: the columns of bodies `i..N`, in
/// body `i`'s frame, to its parent's (`R = R0 Rz(q)` with `R0` applied by
/// `r0`, then the moment about the parent's origin), and `H[c][i - 1]`
/// (and `H[i - 1][c]` if `upper`).
#[inline(always)]
fn move_columns<const N: usize>(
    col: &mut [[f64; N]; 6],
    h: &mut [[f64; N]; N],
    i: usize,
    c: f64,
    s: f64,
    p: Vector3<f64>,
    r0: impl Fn(f64, f64, f64) -> (f64, f64, f64),
    upper: bool,
) {
    let [fx, fy, fz, mx, my, mz] = col;
    if i == 1 {
        // into the base body: only the z moment is needed
        for k in 1..N {
            let (gx, gy, _) = r0(c * fx[k] - s * fy[k], s * fx[k] + c * fy[k], fz[k]);
            let (_, _, nz) = r0(c * mx[k] - s * my[k], s * mx[k] + c * my[k], mz[k]);
            let hk0 = (p.x * gy - p.y * gx) + nz;
            if upper {
                h[k][0] = hk0;
            }
            h[0][k] = hk0;
        }
        return;
    }
    for k in i..N {
        let (gx, gy, gz) = r0(c * fx[k] - s * fy[k], s * fx[k] + c * fy[k], fz[k]);
        let (nx, ny, nz) = r0(c * mx[k] - s * my[k], s * mx[k] + c * my[k], mz[k]);
        // m' = p x f' + R m
        let (ax, ay, az) = (
            p.y * gz - p.z * gy,
            p.z * gx - p.x * gz,
            p.x * gy - p.y * gx,
        );
        fx[k] = gx;
        fy[k] = gy;
        fz[k] = gz;
        mx[k] = ax + nx;
        my[k] = ay + ny;
        mz[k] = az + nz;
        if upper {
            h[k][i - 1] = az + nz;
        }
        h[i - 1][k] = az + nz;
    }
}

/// CRBA on precomputed transforms; writes `ws.mass`.
pub(crate) fn crba_passes(robot: &Robot, ws: &mut Workspace) {
    if robot.revolute_chain() {
        match robot.dof() {
            6 => return crba_revolute_chain::<6>(robot, ws),
            7 => return crba_revolute_chain::<7>(robot, ws),
            _ => {}
        }
    }
    let n = robot.dof();
    for i in 0..n {
        let b = &robot.bodies[i];
        ws.mc[i] = b.mass;
        ws.hc[i] = b.h;
        ws.ic[i] = b.inertia_o;
    }
    for i in (0..n).rev() {
        let bi = &robot.bodies[i];
        let hc = ws.hc[i];
        let (mut f, mut m) = match bi.kind {
            JointType::Revolute => (
                Vector3::new(-hc.y, hc.x, 0.0),
                ws.ic[i].column(2).into_owned(),
            ),
            JointType::Prismatic => (
                Vector3::new(0.0, 0.0, ws.mc[i]),
                Vector3::new(hc.y, -hc.x, 0.0),
            ),
        };
        let mass = ws.mass.as_mut_slice();
        mass[i * n + i] = match bi.kind {
            JointType::Revolute => m.z,
            JointType::Prismatic => f.z,
        };
        let mut j = i;
        while let Some(k) = robot.bodies[j].parent {
            let bj = &robot.bodies[j];
            let cs = ws.cs[j];
            let rf = rot_mul(bj, cs, &f);
            m = rot_mul(bj, cs, &m) + ws.pos[j].cross(&rf);
            f = rf;
            let hki = match robot.bodies[k].kind {
                JointType::Revolute => m.z,
                JointType::Prismatic => f.z,
            };
            mass[i * n + k] = hki;
            mass[k * n + i] = hki;
            j = k;
        }
        if let Some(k) = bi.parent {
            let cs = ws.cs[i];
            let p = ws.pos[i];
            let mi = ws.mc[i];
            let hp = rot_mul(bi, cs, &hc);
            let ip = rot_sandwich(bi, cs, &ws.ic[i]);
            // parallel-axis shift to the parent's origin:
            // m (|p|^2 1 - p p^T) + 2 (p . h) 1 - p h^T - h p^T
            let d = mi * p.norm_squared() + 2.0 * p.dot(&hp);
            let (px, py, pz) = (p.x, p.y, p.z);
            let (hx, hy, hz) = (hp.x, hp.y, hp.z);
            let s00 = d - mi * px * px - 2.0 * px * hx;
            let s11 = d - mi * py * py - 2.0 * py * hy;
            let s22 = d - mi * pz * pz - 2.0 * pz * hz;
            let s01 = -mi * px * py - px * hy - hx * py;
            let s02 = -mi * px * pz - px * hz - hx * pz;
            let s12 = -mi * py * pz - py * hz - hy * pz;
            let shift = Matrix3::new(s00, s01, s02, s01, s11, s12, s02, s12, s22);
            ws.mc[k] += mi;
            ws.hc[k] += hp + p * mi;
            ws.ic[k] += ip + shift;
        }
    }
}

/// Factorisation `A = L D L^T` (L unit lower triangular, D diagonal) of
/// the leading n x n block of a column-major n x n buffer, in place: D on the
/// diagonal, L below it, `1/D` into `inv_d`; false if `A` is not positive
/// definite (a pivot `D_j` not > 0, the same test as Cholesky's). No square
/// roots, and one division per column, so the dependency chain from one
/// column to the next is short. Works on flat slices so that the loops
/// carry no matrix-index checks.
pub(crate) fn ldlt_in_place(a: &mut [f64], inv_d: &mut [f64], n: usize) -> bool {
    debug_assert!(a.len() >= n * n && inv_d.len() >= n);
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let col_j = &mut rest[..n];
        // col_j[i] -= sum_k L[i,k] D[k] L[j,k] for i >= j
        for k in 0..j {
            let col_k = &done[k * n..k * n + n];
            let t = col_k[j] * col_k[k];
            if t != 0.0 {
                for i in j..n {
                    col_j[i] -= col_k[i] * t;
                }
            }
        }
        let d = col_j[j];
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        for v in &mut col_j[j + 1..n] {
            *v *= inv;
        }
    }
    true
}

/// Solves `L D L^T x = b` in place given the factor from [`ldlt_in_place`]:
/// multiplications only.
pub(crate) fn ldlt_solve(l: &[f64], inv_d: &[f64], x: &mut [f64], n: usize) {
    // forward: L y = b (unit diagonal, column-oriented)
    for j in 0..n {
        let col = &l[j * n..j * n + n];
        let y = x[j];
        for i in j + 1..n {
            x[i] -= col[i] * y;
        }
    }
    for (x, inv) in x[..n].iter_mut().zip(&inv_d[..n]) {
        *x *= inv;
    }
    // backward: L^T x = z (row i of L^T is column i of L)
    for i in (0..n).rev() {
        let col = &l[i * n..i * n + n];
        let mut s = x[i];
        for k in i + 1..n {
            s -= col[k] * x[k];
        }
        x[i] = s;
    }
}

/// Forward dynamics `qdd = H(q)^-1 (tau - C(q, qd) qd - G(q))` \[rad/s^2\],
/// rigid bodies only (Pinocchio's `aba`), by CRBA + RNEA + Cholesky.
pub fn forward_dynamics<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<&'w DVector<f64>> {
    forward_dynamics_impl(robot, ws, q, qd, tau, None)
}

/// Forward dynamics of the arm with its drive trains' rotor inertia
/// reflected to the joints: `qdd = (H + diag(Jm r^2))^-1 (tau - C qd - G)`
/// (Pinocchio's `aba` with `model.armature`), joint-side `tau`, no friction.
pub fn forward_dynamics_armature<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<&'w DVector<f64>> {
    forward_dynamics_impl(robot, ws, q, qd, tau, Some(()))
}

fn forward_dynamics_impl<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    armature: Option<()>,
) -> Result<&'w DVector<f64>> {
    check_ws(robot, ws)?;
    let n = robot.dof();
    if robot.revolute_chain() {
        match n {
            6 => {
                let (q, qd, tau) = checked_inputs::<6>(q, qd, tau)?;
                fd_revolute_chain(robot, ws, q, qd, tau, armature.is_some())?;
                return Ok(&ws.qdd);
            }
            7 => {
                let (q, qd, tau) = checked_inputs::<7>(q, qd, tau)?;
                fd_revolute_chain(robot, ws, q, qd, tau, armature.is_some())?;
                return Ok(&ws.qdd);
            }
            _ => {}
        }
    }
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    check_input("tau", n, tau)?;
    joint_transforms_local(robot, ws, q);
    rnea_zero_qdd(robot, ws, qd);
    crba_passes(robot, ws);
    solve_with_mass(robot, ws, tau, armature.is_some())?;
    Ok(&ws.qdd)
}

/// `(q, qd, tau)` of forward dynamics for `N` joints.
type FdInputs<'a, const N: usize> = (&'a [f64; N], &'a [f64; N], &'a [f64; N]);

/// The input checks of forward dynamics for `N` joints, with the same
/// errors in the same order as [`check_input`] on `q`, `qd` and `tau`, and
/// the inputs as arrays. On the fast path (all three of length `N` and
/// finite) one unrolled sum of `x * 0` over all of them (0 for finite
/// values, NaN otherwise).
#[inline(always)]
fn checked_inputs<'a, const N: usize>(
    q: &'a [f64],
    qd: &'a [f64],
    tau: &'a [f64],
) -> Result<FdInputs<'a, N>> {
    if let (Ok(q), Ok(qd), Ok(tau)) = (q.try_into(), qd.try_into(), tau.try_into()) {
        let (q, qd, tau): FdInputs<'a, N> = (q, qd, tau);
        let mut probe = 0.0;
        for i in 0..N {
            probe += (q[i] * 0.0 + qd[i] * 0.0) + tau[i] * 0.0;
        }
        if probe == 0.0 {
            return Ok((q, qd, tau));
        }
    }
    // a wrong length or a non-zero probe (a NaN: some value is not finite):
    // one of the three checks fails
    check_input("q", N, q)?;
    check_input("qd", N, qd)?;
    check_input("tau", N, tau)?;
    unreachable!("the inputs failed the probe but passed the checks")
}

/// `R^T (0, 0, v)` (child <- parent) for `R = R0 Rz(q)`, see [`rot_tr_mul`]:
/// the base body's angular velocity seen from its child.
#[inline(always)]
fn rot_tr_z(b: &Body, cs: (f64, f64), v: f64) -> Vector3<f64> {
    let (c, s) = cs;
    match b.rot0_kind {
        Rot0::Identity => Vector3::new(0.0, 0.0, v),
        // R0^T (0, 0, v) = (0, v, 0), then Rz^T
        Rot0::XPos => Vector3::new(s * v, c * v, 0.0),
        // R0^T (0, 0, v) = (0, -v, 0), then Rz^T
        Rot0::XNeg => Vector3::new(-(s * v), -(c * v), 0.0),
        Rot0::General => rot_tr_mul(b, cs, &Vector3::new(0.0, 0.0, v)),
    }
}

/// A body's own bias wrench in its frame, about its origin: the force
/// `f = m a + wd x h + w x (w x h)` and the moment
/// `n = I_o wd + w x (I_o w) + h x a` for the body's angular velocity `w`,
/// angular acceleration `wd` and origin acceleration `a` (gravity included):
/// the wrench of the RNEA's forward pass ([`rnea_passes`], [`fd_revolute_chain`]).
#[inline(always)]
fn own_wrench(
    b: &Body,
    w: &Vector3<f64>,
    wd: &Vector3<f64>,
    a: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let h = b.h;
    let io = &b.inertia_o;
    let f = a * b.mass + wd.cross(&h) + w.cross(&w.cross(&h));
    let n = io * wd + w.cross(&(io * w)) + h.cross(a);
    (f, n)
}

/// The bias wrenches of the RNEA backward pass (`qdd = 0`) as one more
/// column of [`crba_chain`]: the wrench of bodies `i..N`, accumulated from
/// the tip, is moved to body `i - 1` with the same transform as the
/// composite columns, then body `i - 1`'s own wrench is added and its joint
/// torque is the moment's z. The base body's force and moment are not
/// needed, only its torque.
struct ChainBias<const N: usize> {
    /// Each body's own bias wrench (force, moment about its origin) in its
    /// frame, from the forward pass; for the base body only the moment's z
    /// is used.
    f: [Vector3<f64>; N],
    m: [Vector3<f64>; N],
    /// The wrench of bodies `i..N` in body `i`'s frame (the current level).
    fb: Vector3<f64>,
    mb: Vector3<f64>,
    /// `C(q, qd) qd + G(q)`, filled from the tip to the base.
    nle: [f64; N],
}

impl<const N: usize> ChainLevel for ChainBias<N> {
    // the L D L^T solve reads the lower triangle only
    const UPPER: bool = false;
    #[inline(always)]
    fn level<R: Fn(f64, f64, f64) -> (f64, f64, f64)>(
        &mut self,
        i: usize,
        c: f64,
        s: f64,
        p: Vector3<f64>,
        r0: &R,
    ) {
        let (f, m) = (self.fb, self.mb);
        let (gx, gy, gz) = r0(c * f.x - s * f.y, s * f.x + c * f.y, f.z);
        let (nx, ny, nz) = r0(c * m.x - s * m.y, s * m.x + c * m.y, m.z);
        if i == 1 {
            // into the base body: only the torque about its axis
            self.nle[0] = (self.m[0].z + (p.x * gy - p.y * gx)) + nz;
            return;
        }
        // f' = R f + f_own, m' = p x f' + R m + m_own (own wrench of body i - 1)
        let (fo, mo) = (self.f[i - 1], self.m[i - 1]);
        self.fb = Vector3::new(gx + fo.x, gy + fo.y, gz + fo.z);
        self.mb = Vector3::new(
            ((p.y * gz - p.z * gy) + nx) + mo.x,
            ((p.z * gx - p.x * gz) + ny) + mo.y,
            ((p.x * gy - p.y * gx) + nz) + mo.z,
        );
        self.nle[i - 1] = self.mb.z;
    }
}

/// [`forward_dynamics_impl`] for a serial chain of `N` revolute joints
/// (the 6- and 7-axis arms), in one pass from the base to the tip and one
/// back: the forward pass of the RNEA with `qdd = 0` (the parent's motion
/// carried in registers, the base body's zero parent motion left out) gives
/// each body's own bias wrench; the backward pass is [`crba_chain`] with
/// the bias wrench as one more column ([`ChainBias`]), so that `H` and
/// `C qd + G` come out of the same levels; `H` is written into `ws.chol`
/// and factorised there ([`ldlt_solve_fixed`]), without a copy. Writes
/// `ws.qdd` and `ws.chol` only (not `ws.mass`, `ws.tau` nor the joint
/// transforms). Inputs checked by the caller.
fn fd_revolute_chain<const N: usize>(
    robot: &Robot,
    ws: &mut Workspace,
    q: &[f64; N],
    qd: &[f64; N],
    tau: &[f64; N],
    armature: bool,
) -> Result<()> {
    let bodies: &[Body; N] = robot.bodies[..N].try_into().expect("N bodies");
    let z3 = Vector3::zeros();
    let mut cs = [(1.0, 0.0); N];
    let mut pos = [z3; N];
    crate::trig::cos_sin_all(q, &mut cs);
    for i in 0..N {
        pos[i] = bodies[i].pos0;
    }
    let mut bias = ChainBias {
        f: [z3; N],
        m: [z3; N],
        fb: z3,
        mb: z3,
        nle: [0.0; N],
    };
    // the base body: its parent, the fixed base, neither turns nor
    // accelerates (gravity enters as an upward acceleration of the base);
    // its angular acceleration is zero, and of its moment only the z part,
    // (h x a).z, is needed
    let b = &bodies[0];
    let a0 = rot_tr_mul(b, cs[0], &(-robot.gravity));
    bias.m[0].z = b.h.x * a0.y - b.h.y * a0.x;
    // body 1, whose parent turns about its own z at qd[0] and has no
    // angular acceleration
    let b = &bodies[1];
    let (p, v0, v) = (pos[1], qd[0], qd[1]);
    let acc = Vector3::new(a0.x - (v0 * v0) * p.x, a0.y - (v0 * v0) * p.y, a0.z);
    let mut a = rot_tr_mul(b, cs[1], &acc);
    let we = rot_tr_z(b, cs[1], v0);
    let mut w = Vector3::new(we.x, we.y, we.z + v);
    let mut wd = Vector3::new(we.y * v, -(we.x * v), 0.0);
    (bias.f[1], bias.m[1]) = own_wrench(b, &w, &wd, &a);
    for i in 2..N {
        let b = &bodies[i];
        let (c, p, v) = (cs[i], pos[i], qd[i]);
        // the parent's acceleration last: it is on the chain from base to tip
        let acc = (wd.cross(&p) + w.cross(&w.cross(&p))) + a;
        let we = rot_tr_mul(b, c, &w);
        let wde = rot_tr_mul(b, c, &wd);
        a = rot_tr_mul(b, c, &acc);
        w = Vector3::new(we.x, we.y, we.z + v);
        wd = Vector3::new(wde.x + we.y * v, wde.y - we.x * v, wde.z);
        (bias.f[i], bias.m[i]) = own_wrench(b, &w, &wd, &a);
    }
    bias.fb = bias.f[N - 1];
    bias.mb = bias.m[N - 1];
    bias.nle[N - 1] = bias.mb.z;
    // H's lower triangle into the factor's buffer (column-major, h[j][i] =
    // H[i][j]), where it is factorised in place
    let (h, _) = ws.chol.as_mut_slice().as_chunks_mut::<N>();
    let h: &mut [[f64; N]; N] = (&mut h[..N]).try_into().expect("n x n");
    crba_chain(bodies, &cs, &pos, h, &mut bias);
    if armature {
        for (i, d) in robot.drive[..N].iter().enumerate() {
            h[i][i] += d.reflected_inertia();
        }
    }
    let mut x = [0.0; N];
    for i in 0..N {
        x[i] = tau[i] - bias.nle[i];
    }
    ldlt_solve_fixed(h, &mut x)?;
    ws.qdd.as_mut_slice()[..N].copy_from_slice(&x);
    Ok(())
}

/// Given `ws.mass` and `ws.tau` (= nle), writes `ws.qdd = (H \[+ Jm r^2\])^-1 (tau_in - nle)`.
pub(crate) fn solve_with_mass(
    robot: &Robot,
    ws: &mut Workspace,
    tau: &[f64],
    armature: bool,
) -> Result<()> {
    let n = robot.dof();
    match n {
        6 => return solve_with_mass_fixed::<6>(robot, ws, tau, armature),
        7 => return solve_with_mass_fixed::<7>(robot, ws, tau, armature),
        _ => {}
    }
    ws.chol.copy_from(&ws.mass);
    if armature {
        for (i, d) in robot.drive.iter().enumerate() {
            ws.chol[(i, i)] += d.reflected_inertia();
        }
    }
    for ((qdd, tau_in), nle) in ws.qdd.iter_mut().zip(tau).zip(ws.tau.iter()) {
        *qdd = tau_in - nle;
    }
    if !ldlt_in_place(ws.chol.as_mut_slice(), &mut ws.inv_d, n) {
        return Err(ModelError::SingularMassMatrix);
    }
    ldlt_solve(ws.chol.as_slice(), &ws.inv_d, ws.qdd.as_mut_slice(), n);
    Ok(())
}

/// [`solve_with_mass`] for `N` joints: the matrix and the right-hand side
/// in fixed-size arrays, solved by [`ldlt_solve_fixed`].
fn solve_with_mass_fixed<const N: usize>(
    robot: &Robot,
    ws: &mut Workspace,
    tau: &[f64],
    armature: bool,
) -> Result<()> {
    let m = &ws.mass.as_slice()[..N * N];
    // a[j] is column j (the buffer is column-major)
    let mut a: [[f64; N]; N] = core::array::from_fn(|j| core::array::from_fn(|i| m[j * N + i]));
    if armature {
        for (i, d) in robot.drive[..N].iter().enumerate() {
            a[i][i] += d.reflected_inertia();
        }
    }
    let (tau, nle) = (&tau[..N], &ws.tau.as_slice()[..N]);
    let mut x: [f64; N] = core::array::from_fn(|i| tau[i] - nle[i]);
    ldlt_solve_fixed(&mut a, &mut x)?;
    ws.qdd.as_mut_slice()[..N].copy_from_slice(&x);
    Ok(())
}

/// Solves `A x = b` in place for a symmetric positive definite `N x N`
/// matrix `a` (column-major, `a[j][i] = A[i][j]`; only the lower triangle,
/// `i >= j`, is read) and `x = b`: the same L D L^T factorisation as
/// [`ldlt_in_place`] and [`ldlt_solve`] (`a` is overwritten by the factor),
/// on fixed-size arrays so that the loops unroll and carry no index checks.
#[inline(always)]
fn ldlt_solve_fixed<const N: usize>(a: &mut [[f64; N]; N], x: &mut [f64; N]) -> Result<()> {
    let mut inv_d = [0.0; N];
    for j in 0..N {
        for k in 0..j {
            let t = a[k][j] * a[k][k];
            for i in j..N {
                a[j][i] -= a[k][i] * t;
            }
        }
        let d = a[j][j];
        if d.is_nan() || d <= 0.0 {
            return Err(ModelError::SingularMassMatrix);
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        for i in j + 1..N {
            a[j][i] *= inv;
        }
    }
    for j in 0..N {
        let y = x[j];
        for i in j + 1..N {
            x[i] -= a[j][i] * y;
        }
    }
    for j in 0..N {
        x[j] *= inv_d[j];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= a[i][k] * x[k];
        }
        x[i] = s;
    }
    Ok(())
}

/// Coriolis matrix `C(q, qd)` \[N*m*s/rad\] in the Christoffel form
/// `C_ij = sum_k 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) qd_k`, so that
/// `C qd` is the Coriolis/centrifugal torque and `dH/dt - 2 C` is
/// skew-symmetric (Pinocchio's `computeCoriolisMatrix`).
///
/// Computed in O(n^2) from the body-level factorisation
/// `v x* I v = B(v) v`, `B = 1/2 (v x* I - I v x + (I v) xbar)`, summed over
/// subtrees in the base frame.
pub fn coriolis_matrix<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, ws)?;
    let n = robot.dof();
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    joint_transforms(robot, ws, q);
    // Forward: world poses, motion subspaces S = (s_w; s_v) at the base
    // origin, spatial velocities, S-dot; per-body world inertia and B.
    for i in 0..n {
        let b = &robot.bodies[i];
        let (pr, pp, pw, pv) = match b.parent {
            None => (
                Matrix3::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
            ),
            Some(k) => (ws.wrot[k], ws.wpos[k], ws.w[k], ws.a[k]),
        };
        let r = pr * ws.rot[i];
        let p = pp + pr * ws.pos[i];
        ws.wrot[i] = r;
        ws.wpos[i] = p;
        let z = r.column(2).into_owned();
        let (sw, sv) = match b.kind {
            JointType::Revolute => (z, p.cross(&z)),
            JointType::Prismatic => (Vector3::zeros(), z),
        };
        let w = pw + sw * qd[i];
        let v = pv + sv * qd[i];
        ws.w[i] = w;
        ws.a[i] = v; // linear part of the spatial velocity at the base origin
        ws.s_w[i] = sw;
        ws.s_v[i] = sv;
        ws.sd_w[i] = w.cross(&sw);
        ws.sd_v[i] = w.cross(&sv) + v.cross(&sw);
        // world-frame inertia about the base origin
        let c = p + r * b.com;
        let m = b.mass;
        let h = c * m;
        let ibar = sandwich_sym(&r, &b.inertia_c)
            + (Matrix3::from_diagonal_element(c.norm_squared()) - c * c.transpose()) * m;
        let nmom = ibar * w + h.cross(&v);
        let fmom = v * m + w.cross(&h);
        // B11 = 1/2 (w^ I - I w^ - v^ h^ - h^ v^ - n^), with
        // w^ I - I w^ = X + X^T for X = w^ I (I symmetric) and
        // v^ h^ + h^ v^ = h v^T + v h^T - 2 (v . h) 1
        let x = Matrix3::from_columns(&[
            w.cross(&ibar.column(0).into_owned()),
            w.cross(&ibar.column(1).into_owned()),
            w.cross(&ibar.column(2).into_owned()),
        ]);
        let vhs =
            h * v.transpose() + v * h.transpose() - Matrix3::from_diagonal_element(2.0 * v.dot(&h));
        let b11 = (x + x.transpose() - vhs - hat(&nmom)) * 0.5;
        ws.mc[i] = m;
        ws.hc[i] = h;
        ws.ic[i] = ibar;
        ws.bc[i] = b11;
        ws.pc[i] = fmom;
    }
    // Backward: composites over subtrees.
    for i in (0..n).rev() {
        if let Some(k) = robot.bodies[i].parent {
            let (m, h, ib, bb, fm) = (ws.mc[i], ws.hc[i], ws.ic[i], ws.bc[i], ws.pc[i]);
            ws.mc[k] += m;
            ws.hc[k] += h;
            ws.ic[k] += ib;
            ws.bc[k] += bb;
            ws.pc[k] += fm;
        }
    }
    // Entries: for each j and each ancestor-or-self i of j,
    //   C_ij = S_i . (Ic_j Sd_j + Bc_j S_j),
    //   C_ji = Sd_i . (Ic_j S_j) + S_i . (Bc_j^T S_j)   (i != j).
    ws.coriolis.fill(0.0);
    for j in 0..n {
        let (m, h, ib, bb, fm) = (ws.mc[j], ws.hc[j], ws.ic[j], ws.bc[j], ws.pc[j]);
        let (sw, sv, sdw, sdv) = (ws.s_w[j], ws.s_v[j], ws.sd_w[j], ws.sd_v[j]);
        // F1 = Ic Sd + Bc S
        let f1w = ib * sdw + h.cross(&sdv) + bb * sw;
        let f1v = sdv * m - h.cross(&sdw) - fm.cross(&sw);
        // F2 = Ic S
        let f2w = ib * sw + h.cross(&sv);
        let f2v = sv * m - h.cross(&sw);
        // F3 = Bc^T S (linear part zero)
        let f3w = bb.tr_mul(&sw) + fm.cross(&sv);
        ws.coriolis[(j, j)] = sw.dot(&f1w) + sv.dot(&f1v);
        let mut i = j;
        while let Some(k) = robot.bodies[i].parent {
            i = k;
            let (siw, siv) = (ws.s_w[i], ws.s_v[i]);
            ws.coriolis[(i, j)] = siw.dot(&f1w) + siv.dot(&f1v);
            ws.coriolis[(j, i)] = ws.sd_w[i].dot(&f2w) + ws.sd_v[i].dot(&f2v) + siw.dot(&f3w);
        }
    }
    Ok(&ws.coriolis)
}

/// Forward kinematics: the base-frame pose of every frame of the robot
/// (index `i < dof`: joint `i`'s frame, Pinocchio's `oMi`; then the link
/// frames of [`Robot::frames`]).
pub fn fk<'w>(robot: &Robot, ws: &'w mut Workspace, q: &[f64]) -> Result<&'w [Pose]> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    joint_transforms(robot, ws, q);
    world_poses(robot, ws);
    frame_poses(robot, ws);
    Ok(&ws.poses)
}

pub(crate) fn world_poses(robot: &Robot, ws: &mut Workspace) {
    for i in 0..robot.dof() {
        let (pr, pp) = match robot.bodies[i].parent {
            None => (Matrix3::identity(), Vector3::zeros()),
            Some(k) => (ws.wrot[k], ws.wpos[k]),
        };
        ws.wrot[i] = pr * ws.rot[i];
        ws.wpos[i] = pp + pr * ws.pos[i];
    }
}

fn frame_poses(robot: &Robot, ws: &mut Workspace) {
    for (fi, fr) in robot.frames.iter().enumerate() {
        ws.poses[fi] = match fr.body {
            None => Pose {
                rotation: fr.rot,
                translation: fr.pos,
            },
            Some(b) => Pose {
                rotation: ws.wrot[b] * fr.rot,
                translation: ws.wpos[b] + ws.wrot[b] * fr.pos,
            },
        };
    }
}

/// Geometric Jacobian of frame `frame` (an index into [`Robot::frames`];
/// joint `i`'s frame is index `i`) at `q`: a 6 x dof matrix mapping `qd` to
/// the frame's velocity, rows 0-2 the linear velocity of the frame's origin
/// \[m/s\], rows 3-5 the angular velocity \[rad/s\], both in base-frame
/// coordinates (Pinocchio's `LOCAL_WORLD_ALIGNED`). Columns of joints that
/// do not move the frame are zero.
pub fn jacobian<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    frame: usize,
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    let nf = robot.frames.len();
    let fr = robot.frames.get(frame).ok_or(ModelError::UnknownFrame {
        index: frame,
        count: nf,
    })?;
    joint_transforms(robot, ws, q);
    world_poses(robot, ws);
    ws.jacobian.fill(0.0);
    let Some(body) = fr.body else {
        return Ok(&ws.jacobian);
    };
    let target = ws.wpos[body] + ws.wrot[body] * fr.pos;
    let mut j = Some(body);
    while let Some(i) = j {
        let z = ws.wrot[i].column(2).into_owned();
        let (lin, ang) = match robot.bodies[i].kind {
            JointType::Revolute => (z.cross(&(target - ws.wpos[i])), z),
            JointType::Prismatic => (z, Vector3::zeros()),
        };
        for r in 0..3 {
            ws.jacobian[(r, i)] = lin[r];
            ws.jacobian[(r + 3, i)] = ang[r];
        }
        j = robot.bodies[i].parent;
    }
    Ok(&ws.jacobian)
}

/// Kinetic energy `1/2 qd^T H(q) qd` \[J\], rigid bodies only.
pub fn kinetic_energy(robot: &Robot, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<f64> {
    check_input("qd", robot.dof(), qd)?;
    let h = mass_matrix(robot, ws, q)?;
    let n = qd.len();
    let mut e = 0.0;
    for j in 0..n {
        for i in 0..n {
            e += qd[i] * h[(i, j)] * qd[j];
        }
    }
    Ok(0.5 * e)
}

/// Potential energy of gravity `-sum_i m_i g . c_i` \[J\] (zero at the base origin).
pub fn potential_energy(robot: &Robot, ws: &mut Workspace, q: &[f64]) -> Result<f64> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    joint_transforms(robot, ws, q);
    world_poses(robot, ws);
    let mut e = 0.0;
    for (i, b) in robot.bodies.iter().enumerate() {
        let c = ws.wpos[i] + ws.wrot[i] * b.com;
        e -= b.mass * robot.gravity.dot(&c);
    }
    Ok(e)
}
