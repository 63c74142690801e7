//! The feel of a drag: the apparent inertia and damping the operator's hand
//! meets at each joint it drives, fitted from the hand's torque against the
//! true motion.
//!
//! Per joint, over the ticks the hand drags (and no reference moves the
//! arm), the least-squares fit of
//!
//! ```text
//! tau_hand = m qdd + b qd + c
//! ```
//!
//! with `qd` the true joint speed and `qdd` its backward difference over
//! one tick. `m` is the inertia the hand accelerates (the arm's, less what
//! the inertia term compensates), `b` the damping it pushes against
//! (viscous friction left over, the observer's lag), `c` a constant
//! (friction or gravity the model misses, one-signed over a one-way drag).
//! Coupling from the other joints' motion goes into the fit's residual.
//! A joint that moved too little for the fit (RMS speed under 0.01 rad/s,
//! or a singular normal matrix) gets `None`.

use nalgebra::{Matrix3, Vector3};

use super::SimConfig;
use crate::scenario::{Hand, Scenario};
use zfd_control::{JointArray, MAX_JOINTS};

/// The least RMS speed of a joint for its fit \[rad/s or m/s\].
const MIN_RMS_SPEED: f64 = 0.01;

/// Which joints the hand drives in `scen`: its joints, or every joint
/// for a hand at the flange.
pub(super) fn feel_joints(cfg: &SimConfig, scen: &Scenario) -> Vec<usize> {
    match &scen.hand {
        Hand::Joint { joints, .. } => joints.clone(),
        Hand::Cartesian { .. } => (0..cfg.robot.dof()).collect(),
        Hand::None => Vec::new(),
    }
}

/// The running normal equations of each joint's fit.
#[derive(Clone, Debug)]
pub(super) struct FeelFit {
    n: usize,
    dt: f64,
    fitted: [bool; MAX_JOINTS],
    ata: [Matrix3<f64>; MAX_JOINTS],
    atb: [Vector3<f64>; MAX_JOINTS],
    qd_sq: [f64; MAX_JOINTS],
    count: u64,
    prev_qd: Option<JointArray>,
}

impl FeelFit {
    /// An empty fit of `joints` of an `n`-joint arm, one tick per `dt`.
    pub(super) fn new(n: usize, joints: &[usize], dt: f64) -> Self {
        let mut fitted = [false; MAX_JOINTS];
        for &j in joints.iter().filter(|&&j| j < n) {
            fitted[j] = true;
        }
        Self {
            n,
            dt,
            fitted,
            ata: [Matrix3::zeros(); MAX_JOINTS],
            atb: [Vector3::zeros(); MAX_JOINTS],
            qd_sq: [0.0; MAX_JOINTS],
            count: 0,
            prev_qd: None,
        }
    }

    /// One tick: the true speeds `qd` and the hand's joint torque `tau`;
    /// counted if `dragging` (and the tick before is known).
    #[inline]
    pub(super) fn observe(&mut self, qd: &JointArray, tau: &JointArray, dragging: bool) {
        let prev = self.prev_qd.replace(*qd);
        let Some(prev) = prev.filter(|_| dragging) else {
            return;
        };
        self.count += 1;
        for j in (0..self.n).filter(|&j| self.fitted[j]) {
            let row = Vector3::new((qd[j] - prev[j]) / self.dt, qd[j], 1.0);
            self.ata[j] += row * row.transpose();
            self.atb[j] += row * tau[j];
            self.qd_sq[j] += qd[j] * qd[j];
        }
    }

    /// Joint `j`'s fit `(m, b, c)`, if it moved enough.
    fn fit(&self, j: usize) -> Option<Vector3<f64>> {
        if !self.fitted[j] || self.count == 0 {
            return None;
        }
        if (self.qd_sq[j] / self.count as f64).sqrt() < MIN_RMS_SPEED {
            return None;
        }
        let x = self.ata[j].cholesky()?.solve(&self.atb[j]);
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// The apparent inertia of each joint (`None` where not fitted).
    pub(super) fn inertia(&self) -> Vec<Option<f64>> {
        (0..self.n).map(|j| self.fit(j).map(|x| x[0])).collect()
    }

    /// The apparent damping of each joint (`None` where not fitted).
    pub(super) fn damping(&self) -> Vec<Option<f64>> {
        (0..self.n).map(|j| self.fit(j).map(|x| x[1])).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_mass_damper() {
        // tau = 0.8 qdd + 2.5 qd + 0.3 along a smooth motion
        let dt = 1e-4;
        let mut fit = FeelFit::new(2, &[1], dt);
        let mut qd = [0.0; MAX_JOINTS];
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let v = 0.3 * (1.0 - (3.0 * t).cos());
            let prev = qd[1];
            qd[1] = v;
            let a = (v - prev) / dt;
            let mut tau = [0.0; MAX_JOINTS];
            tau[1] = 0.8 * a + 2.5 * v + 0.3;
            fit.observe(&qd, &tau, true);
        }
        let m = fit.inertia()[1].unwrap();
        let b = fit.damping()[1].unwrap();
        assert!((m - 0.8).abs() < 1e-9 && (b - 2.5).abs() < 1e-9, "{m} {b}");
        assert_eq!(fit.inertia()[0], None);
    }

    #[test]
    fn a_joint_at_rest_is_not_fitted() {
        let mut fit = FeelFit::new(1, &[0], 1e-4);
        for _ in 0..100 {
            fit.observe(&[0.0; MAX_JOINTS], &[1.0; MAX_JOINTS], true);
        }
        assert_eq!(fit.inertia(), vec![None]);
    }
}
