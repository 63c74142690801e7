//! Generalised gravity `G(q)` from composite masses and first moments.

use nalgebra::DVector;

use super::spatial::{joint_transforms_local, rot_mul, rot_tr_mul};
use crate::error::Result;
use crate::model::{JointType, Robot};
use crate::workspace::{check_input, check_ws, Workspace};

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
