//! Forward dynamics `qdd = H^-1 (tau - C qd - G)`, with or without the
//! rotor inertia: CRBA + RNEA + `L D L^T` in general, one fused pass for
//! serial revolute chains of 6 and 7 joints.

use nalgebra::{DVector, Vector3};

use super::crba::{crba_chain, crba_passes, ChainLevel};
use super::ldlt::{ldlt_in_place, ldlt_solve, ldlt_solve_fixed};
use super::rnea::{own_wrench, rnea_zero_qdd};
use super::spatial::{joint_transforms_local, rot_tr_mul, rot_tr_z};
use crate::error::Result;
use crate::model::{Body, Robot};
use crate::workspace::{check_input, check_ws, Workspace};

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
/// `C qd + G` come out of the same levels; `H` is written into `ws.ldlt`
/// and factorised there ([`ldlt_solve_fixed`]), without a copy. Writes
/// `ws.qdd` and `ws.ldlt` only (not `ws.mass`, `ws.tau` nor the joint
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
    zfd_math::cos_sin_all(q, &mut cs);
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
    let (h, _) = ws.ldlt.as_mut_slice().as_chunks_mut::<N>();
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
    ws.ldlt.copy_from(&ws.mass);
    if armature {
        for (i, d) in robot.drive.iter().enumerate() {
            ws.ldlt[(i, i)] += d.reflected_inertia();
        }
    }
    for ((qdd, tau_in), nle) in ws.qdd.iter_mut().zip(tau).zip(ws.tau.iter()) {
        *qdd = tau_in - nle;
    }
    ldlt_in_place::<true>(ws.ldlt.as_mut_slice(), &mut ws.inv_d, n)?;
    ldlt_solve(ws.ldlt.as_slice(), &ws.inv_d, ws.qdd.as_mut_slice(), n);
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
