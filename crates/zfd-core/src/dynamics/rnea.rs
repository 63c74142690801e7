//! The recursive Newton-Euler algorithm: inverse dynamics and the
//! nonlinear effects (its `qdd = 0` case).

use nalgebra::{DVector, Vector3};

use super::spatial::{joint_transforms_local, rot_mul, rot_tr_mul};
use crate::error::Result;
use crate::model::{Body, JointType, Robot};
use crate::workspace::{check_input, check_ws, Workspace};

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

pub(super) fn rnea_zero_qdd(robot: &Robot, ws: &mut Workspace, qd: &[f64]) {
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

/// A body's own bias wrench in its frame, about its origin: the force
/// `f = m a + wd x h + w x (w x h)` and the moment
/// `n = I_o wd + w x (I_o w) + h x a` for the body's angular velocity `w`,
/// angular acceleration `wd` and origin acceleration `a` (gravity included):
/// the wrench of the RNEA's forward pass ([`rnea_passes`], `fd_revolute_chain`).
#[inline(always)]
pub(super) fn own_wrench(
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
