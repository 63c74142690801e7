//! How a scenario fits the arm it runs on: its start pose, the joint it
//! drags and how far, the Cartesian line, and how stiff the hand is, all
//! taken from the arm itself (joint limits, reach, inertia). The rule is
//! written so that the built-in paper arm gets exactly the numbers the
//! scenarios were designed with (docs/scenarios.md has the whole rule).
//!
//! Units: angles in rad for revolute joints, m for prismatic ones; inertia
//! in kg*m^2 (revolute) or kg (prismatic); the Cartesian line in m, base frame.

use nalgebra::{Matrix3, Vector3};
use zfd_core::{fk, jacobian, mass_matrix, JointLimits, JointType, ModelError, Robot, Workspace};

/// The paper arm's start poses, per scenario family \[rad\]: the poses the
/// scenarios were designed on (joints 1-6).
pub(crate) const HOLD_POSE: [f64; 6] = [0.3, 0.6, -0.9, 0.3, 1.2, 0.4];
/// Start pose of `cartesian-drag`.
pub(crate) const CARTESIAN_POSE: [f64; 6] = [0.2, 0.6, -1.2, 0.4, 1.3, 0.0];
/// Start pose of the tracking scenarios (`friction-sweep`, `teach-replay`, `excitation`).
pub(crate) const TRACKING_POSE: [f64; 6] = [0.0, 0.5, -0.8, 0.3, 1.0, 0.0];
/// `friction-sweep-load`'s second pose: the shoulder raised, the elbow
/// opened, the wrist turned, so that the gravity loads differ from
/// [`TRACKING_POSE`]'s (on the paper arm joint 2 carries 6.7 against
/// 17.0 N*m, joint 3 2.1 against 5.8 N*m, joint 4 1.2 against 0.1 N*m).
pub(crate) const LOAD_POSE: [f64; 6] = [0.0, 1.2, -0.2, 0.3, 0.2, 0.0];
/// Start pose of `drag-j2` and `drag-release`.
pub(crate) const DRAG_POSE: [f64; 6] = [0.0; 6];

/// How far `drag-j2` moves a revolute joint: the paper's 30 deg \[rad\].
pub const DRAG_ANGLE: f64 = 30.0 * (core::f64::consts::PI / 180.0);
/// How far `drag-j2` moves a prismatic joint \[m\].
pub const DRAG_TRAVEL: f64 = 0.1;
/// The paper arm's hand at a joint: stiffness \[N*m/rad\] and damping \[N*m*s/rad\].
pub const JOINT_HAND: (f64, f64) = (300.0, 20.0);
/// The paper arm's hand at the flange: stiffness \[N/m\] and damping \[N*s/m\].
pub const CARTESIAN_HAND: (f64, f64) = (3000.0, 100.0);
/// The paper arm's Cartesian line length \[m\].
pub const CARTESIAN_LENGTH: f64 = 0.2;

/// Distance kept from a joint's limits by every start pose and target:
/// `min(0.2, range / 4)` (rad or m). 0.2 is four times the safety wall's
/// 0.05 margin, so a pose never starts against a wall; a quarter of a
/// short range keeps the middle half of it.
pub fn pose_margin(l: &JointLimits) -> f64 {
    (0.25 * (l.upper - l.lower)).min(0.2)
}

/// `x` moved into `[lower + margin, upper - margin]` (unchanged if inside,
/// bit for bit).
pub(crate) fn clamp_in(l: &JointLimits, x: f64) -> f64 {
    let m = pose_margin(l);
    let (lo, hi) = (l.lower + m, l.upper - m);
    if x < lo {
        lo
    } else if x > hi {
        hi.max(lo)
    } else {
        x
    }
}

/// Start value of a joint without a nominal value (a seventh joint and
/// beyond, or a prismatic joint): 0 when 0 is inside the range (with the
/// margin), else the middle of the range (or the nearer end when the range
/// is open on one side).
pub fn neutral(l: &JointLimits) -> f64 {
    let z = clamp_in(l, 0.0);
    if z == 0.0 || !(l.lower.is_finite() && l.upper.is_finite()) {
        z
    } else {
        0.5 * (l.lower + l.upper)
    }
}

/// The start pose for `nominal` (the paper arm's pose of a scenario) on
/// `robot`: joint `j < 6` that is revolute starts at `nominal[j]` moved into
/// its range with [`pose_margin`]; every other joint at [`neutral`].
pub fn fitted_pose(robot: &Robot, nominal: &[f64; 6]) -> Vec<f64> {
    let kinds = robot.joint_types();
    robot
        .limits()
        .iter()
        .enumerate()
        .map(|(j, l)| match (nominal.get(j), kinds[j]) {
            (Some(&x), JointType::Revolute) => clamp_in(l, x),
            _ => neutral(l),
        })
        .collect()
}

/// Signed move of the dragged joint `j` from `q0j`: [`DRAG_ANGLE`] (or
/// [`DRAG_TRAVEL`] for a prismatic joint) upward if the range has room for
/// it with the margin, else downward, else as far as the roomier side allows.
pub fn drag_move(robot: &Robot, j: usize, q0j: f64) -> f64 {
    let l = robot.limits()[j];
    let want = match robot.joint_types()[j] {
        JointType::Revolute => DRAG_ANGLE,
        JointType::Prismatic => DRAG_TRAVEL,
    };
    let m = pose_margin(&l);
    let up = (l.upper - m) - q0j;
    let down = q0j - (l.lower + m);
    if up >= want {
        want
    } else if down >= want {
        -want
    } else if up >= down {
        up.max(0.0)
    } else {
        -down.max(0.0)
    }
}

/// `x` rounded to two significant digits (0 stays 0): the hand's numbers
/// are a person's, and the rounding makes the paper arm's ratio of exactly
/// 1 robust to the last bit of the dynamics.
pub fn round2(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32 - 1;
    if e >= 0 {
        let p = 10f64.powi(e);
        (x / p).round() * p
    } else {
        let p = 10f64.powi(-e);
        (x * p).round() / p
    }
}

/// Apparent inertia of joint `j` at `q`: the diagonal `H_jj(q) + Jm r^2`
/// (the arm's own inertia about the joint with the other joints held, plus
/// the reflected rotor) \[kg*m^2, or kg for a prismatic joint\].
pub fn apparent_inertia(robot: &Robot, q: &[f64], j: usize) -> Result<f64, ModelError> {
    let mut ws = Workspace::new(robot);
    let h = mass_matrix(robot, &mut ws, q)?;
    Ok(h[(j, j)] + robot.drive()[j].reflected_inertia())
}

/// Apparent mass of the flange (the last joint's frame) along the unit
/// vector `u` at `q`: `1 / (u^T J (H + diag(Jm r^2))^-1 J^T u)`, `J` the
/// translational Jacobian \[kg\]. Infinite when the flange cannot move
/// along `u`.
pub fn apparent_mass(robot: &Robot, q: &[f64], u: &Vector3<f64>) -> Result<f64, ModelError> {
    let n = robot.dof();
    let mut ws = Workspace::new(robot);
    let mut h = mass_matrix(robot, &mut ws, q)?.clone();
    for (j, a) in robot.armature().iter().enumerate() {
        h[(j, j)] += a;
    }
    let jac = jacobian(robot, &mut ws, q, n - 1)?.rows(0, 3).into_owned();
    let chol = h.cholesky().ok_or(ModelError::SingularMassMatrix)?;
    let jt_u = jac.transpose() * u;
    let y = chol.solve(&jt_u);
    let inv = jt_u.dot(&y);
    Ok(if inv > 0.0 { 1.0 / inv } else { f64::INFINITY })
}

/// Reach of the arm at `q`: the length of the chain of joint origins from
/// the first joint to the flange (the last joint's frame), summed segment
/// by segment \[m\]. The flange can never be farther than this from the
/// first joint's origin.
pub fn reach(robot: &Robot, q: &[f64]) -> Result<f64, ModelError> {
    let mut ws = Workspace::new(robot);
    let poses = fk(robot, &mut ws, q)?;
    let parents = robot.parents();
    let mut len = 0.0;
    let mut j = robot.dof() - 1;
    while let Some(p) = parents[j] {
        len += (poses[j].translation - poses[p].translation).norm();
        j = p;
    }
    Ok(len)
}

/// Base-frame directions tried for the Cartesian line, in order: the
/// paper's +y first.
pub const DIRECTIONS: [[f64; 3]; 6] = [
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

/// The Cartesian line of `cartesian-drag` from `q0`: [`CARTESIAN_LENGTH`]
/// scaled by the arm's [`reach`] over the paper arm's (two significant
/// digits), along the first base axis of [`DIRECTIONS`] the flange can
/// follow ([`follows_line`]). `None` when it can follow none.
pub fn cartesian_line(
    robot: &Robot,
    q0: &[f64],
    paper_reach: f64,
) -> Result<Option<Vector3<f64>>, ModelError> {
    let len = round2(CARTESIAN_LENGTH * reach(robot, q0)? / paper_reach);
    for d in DIRECTIONS {
        let dx = Vector3::from(d) * len;
        if follows_line(robot, q0, &dx)? {
            return Ok(Some(dx));
        }
    }
    Ok(None)
}

/// Whether the flange can follow the straight line `dx` from its place at
/// `q0`: a resolved-rate walk (50 steps, damped least squares with a
/// damping of 1 cm, up to 5 corrections a step) stays within 1 mm of the
/// line and inside every joint's range with [`pose_margin`] / 4.
pub fn follows_line(robot: &Robot, q0: &[f64], dx: &Vector3<f64>) -> Result<bool, ModelError> {
    const STEPS: usize = 50;
    const LAMBDA2: f64 = 1e-4;
    let n = robot.dof();
    let flange = n - 1;
    let mut ws = Workspace::new(robot);
    let mut q = q0.to_vec();
    let x0 = fk(robot, &mut ws, &q)?[flange].translation;
    for k in 1..=STEPS {
        let xt = x0 + dx * (k as f64 / STEPS as f64);
        let mut err = f64::INFINITY;
        for _ in 0..5 {
            let e = xt - fk(robot, &mut ws, &q)?[flange].translation;
            err = e.norm();
            if err < 1e-6 {
                break;
            }
            let jv = jacobian(robot, &mut ws, &q, flange)?
                .rows(0, 3)
                .into_owned();
            let a = &jv * jv.transpose() + Matrix3::identity() * LAMBDA2;
            let Some(ai) = a.try_inverse() else {
                return Ok(false);
            };
            let dq = jv.transpose() * (ai * e);
            for (qj, d) in q.iter_mut().zip(dq.iter()) {
                *qj += d;
            }
        }
        let inside = robot.limits().iter().zip(&q).all(|(l, &x)| {
            let m = 0.25 * pose_margin(l);
            x >= l.lower + m && x <= l.upper - m
        });
        if err > 1e-3 || !inside {
            return Ok(false);
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round2_keeps_the_paper_numbers() {
        for x in [300.0, 20.0, 3000.0, 100.0, 0.2] {
            assert_eq!(round2(x), x);
            assert_eq!(round2(x * (1.0 + 1e-9)), x);
            assert_eq!(round2(x * (1.0 - 1e-9)), x);
        }
        assert_eq!(round2(1234.0), 1200.0);
        assert_eq!(round2(0.01234), 0.012);
        assert_eq!(round2(-56.7), -57.0);
        assert_eq!(round2(0.0), 0.0);
        assert_eq!(DRAG_ANGLE, 30f64.to_radians());
    }

    #[test]
    fn clamp_is_exact_inside_and_margined_outside() {
        let l = JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 1.0,
            effort: 1.0,
        };
        assert_eq!(clamp_in(&l, 0.3), 0.3);
        assert_eq!(clamp_in(&l, 2.0), 0.8);
        assert_eq!(clamp_in(&l, -2.0), -0.8);
        let short = JointLimits {
            lower: 0.1,
            upper: 0.3,
            ..l
        };
        assert!((neutral(&short) - 0.2).abs() < 1e-15);
        assert_eq!(neutral(&JointLimits::default()), 0.0);
    }
}
