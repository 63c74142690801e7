//! Kinematics: forward kinematics (the base-frame pose of every frame) and
//! the geometric Jacobian of a frame.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::spatial::joint_transforms;
use crate::error::{ModelError, Result};
use crate::model::{JointType, Robot};
use crate::workspace::{check_input, check_ws, Pose, Workspace};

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
