//! What the loop checks before a run (and each tick): that the model can be
//! simulated at all. A kinematics-only model (no mass), a mass matrix that
//! is singular at the start pose, or a state that turns non-finite would
//! otherwise give NaN figures; each is refused with the link or joint that
//! causes it.

use zfd_core::{mass_matrix, Robot, Workspace};

use crate::sim::SimError;
use zfd_control::HardwareError;

/// Relative size below which a pivot of the Cholesky factorisation of
/// `H + diag(Jm r^2)` counts as zero: 1e-12 of the largest diagonal entry.
/// The factorisation's own rounding is ~1e-16 relative; a pivot this small
/// would amplify it past 1e-4 in the accelerations, so the joint has, for
/// the simulation, no inertia of its own.
pub const PIVOT_TOLERANCE: f64 = 1e-12;

/// Refuses a start pose `q` at which the plant's inertia `H(q) + diag(Jm
/// r^2)` is not positive definite: the first joint (in model order) whose
/// Cholesky pivot is below [`PIVOT_TOLERANCE`] relative to the largest
/// diagonal entry, or not finite.
pub fn check_inertia_at(robot: &Robot, q: &[f64]) -> Result<(), SimError> {
    let n = robot.dof();
    let mut ws = Workspace::new(robot);
    let mut a = mass_matrix(robot, &mut ws, q)
        .map_err(HardwareError::from)?
        .clone();
    for (j, arm) in robot.armature().iter().enumerate() {
        a[(j, j)] += arm;
    }
    let scale = (0..n).map(|j| a[(j, j)].abs()).fold(0.0, f64::max);
    // in-place Cholesky, lower triangle: a[k][k] becomes the pivot's root
    for k in 0..n {
        let mut d = a[(k, k)];
        for i in 0..k {
            d -= a[(k, i)] * a[(k, i)];
        }
        if !(d.is_finite() && d > PIVOT_TOLERANCE * scale) {
            return Err(SimError::NotPositiveDefinite {
                joint: robot.joint_names()[k].clone(),
                pivot: d,
                scale,
            });
        }
        let r = d.sqrt();
        a[(k, k)] = r;
        for i in k + 1..n {
            let mut s = a[(i, k)];
            for c in 0..k {
                s -= a[(i, c)] * a[(k, c)];
            }
            a[(i, k)] = s / r;
        }
    }
    Ok(())
}

/// Index of the first joint whose position or velocity is not finite.
#[inline]
pub fn first_non_finite(q: &[f64], qd: &[f64]) -> Option<usize> {
    // one sum of x * 0 (0 for finite values, NaN otherwise) on the fast path
    let mut probe = 0.0;
    for (a, b) in q.iter().zip(qd) {
        probe += a * 0.0 + b * 0.0;
    }
    if probe == 0.0 {
        return None;
    }
    (0..q.len()).find(|&j| !(q[j].is_finite() && qd[j].is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_state_is_found() {
        assert_eq!(first_non_finite(&[0.0, 1.0], &[2.0, 3.0]), None);
        assert_eq!(first_non_finite(&[0.0, f64::NAN], &[2.0, 3.0]), Some(1));
        assert_eq!(
            first_non_finite(&[0.0, 1.0], &[f64::INFINITY, 3.0]),
            Some(0)
        );
        assert_eq!(first_non_finite(&[], &[]), None);
    }

    #[test]
    fn paper_arm_is_simulable() {
        let r = Robot::paper_arm();
        zfd_control::check_has_mass(&r).unwrap();
        check_inertia_at(&r, &[0.0; 6]).unwrap();
    }
}
