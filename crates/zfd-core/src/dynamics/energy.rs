//! Kinetic and potential energy of the rigid bodies.

use super::crba::mass_matrix;
use super::kinematics::world_poses;
use super::spatial::joint_transforms;
use crate::error::Result;
use crate::model::Robot;
use crate::workspace::{check_input, check_ws, Workspace};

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
