//! The state estimator: joint angle, velocity and acceleration from the
//! quantised encoder angle, with or without the model's acceleration for
//! the measured motor torques.
//!
//! # Kinematic ([`EstimatorKind::Kinematic`])
//!
//! A third-order tracking observer per joint (all three poles at `-wo`,
//! `wo = 2 pi 40 Hz`), in predictor form:
//!
//! ```text
//! e = q_meas - q_hat
//! q_hat  += dt (qd_hat + 3 wo e)
//! qd_hat += dt (w + 3 wo^2 e)
//! w      += dt wo^3 e
//! qdd_hat = w
//! ```
//!
//! The acceleration is found from the angle alone and lags it:
//! `qdd_hat = wo^3 / (s + wo)^3 qdd`, about `3 / wo` = 12 ms.
//!
//! # Model ([`EstimatorKind::Model`])
//!
//! The acceleration the torques of the last tick give the model,
//!
//! ```text
//! M(q) a0 = tau - (G + C qd + F),    M(q) ar = r,    M = H + diag(Jm r^2)
//! ```
//!
//! with `tau` what the motors deliver now (from this tick's measured
//! currents, which the last command set; less the rotors' viscous loss),
//! `r` the momentum observer's external torque and `G + C qd + F` the
//! compensator's nonlinear terms (`M`, `r` and the nonlinear terms of the
//! last tick: one Cholesky factor per tick on the observer's CRBA, and two
//! triangular solves). The observer (`wo = 2 pi 60 Hz`) then carries the
//! last tick's estimate to this one with the measured acceleration and
//! corrects it with the angle (filter form: the acceleration that moved the
//! arm since the last tick is known before the angle is read):
//!
//! ```text
//! beta   = min(1, |qd_hat| / v_s)                      (v_s = 0.002 rad/s)
//! acc    = beta a0 + w
//! q_pred = q_hat + dt qd_hat + dt^2 / 2 acc
//! e      = q_meas - q_pred
//! q_hat  = q_pred + dt 3 wo e
//! qd_hat += dt (acc + 3 wo^2 e)
//! w      += dt wo^3 e
//! qdd_hat = beta (a0 + ar) + (1 - beta) w
//! ```
//!
//! `w` is then only what the model does not explain (the hand's torque, a
//! mass or friction error), and the acceleration's estimate lags the true
//! one by one tick for what the torques do and by the residual's `1 / K`
//! (4 ms, first order) for the external torque. Under `v_s` a joint may be
//! held by static friction, which the model does not know: there the
//! model's acceleration is faded out into the kinematic `w`.
//!
//! Conventions: joint side, rad (m for a prismatic joint), SI; one step per
//! control period `dt`; the first step starts `q_hat` at the measured angle
//! with `qd_hat = w = 0`; before the first model (or if `M` is not
//! positive definite) the model estimator runs as the kinematic one.
//!
//! Why it matters: the compensator's inertia term `ki M qdd_hat` feeds the
//! estimate back, and the arm's apparent inertia is `M (1 - ki L(s))`, `L`
//! the estimate's transfer from the true acceleration. With the kinematic
//! `L` it is about `M (1 - ki) + 3 ki M s / wo`: the second part is an
//! impedance `3 ki M s^2 / wo`, a negative damping `-3 ki M w^2 / wo` at
//! `s = j w` that the friction and the hand have to absorb. The model's `L`
//! is 1, one tick late, for the torques the loop applies, and lags only
//! the external torque, by the residual's 4 ms (docs/architecture.md, "The
//! inertia term").

use zfd_core::Mode;

use crate::math::sqrt;
use crate::record::{JointArray, MAX_JOINTS};

/// Which acceleration the estimator works from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EstimatorKind {
    /// From the encoder angle alone (a tracking differentiator).
    Kinematic,
    /// The model's acceleration for the measured torques, corrected from
    /// the encoder angle (the loop's default).
    #[default]
    Model,
}

impl EstimatorKind {
    /// The name as the CLI spells it: `kinematic`, `model`.
    pub fn name(&self) -> &'static str {
        match self {
            EstimatorKind::Kinematic => "kinematic",
            EstimatorKind::Model => "model",
        }
    }
}

impl core::str::FromStr for EstimatorKind {
    type Err = crate::prelude::String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        use crate::prelude::{format, ToString};
        match s {
            "kinematic" => Ok(EstimatorKind::Kinematic),
            "model" => Ok(EstimatorKind::Model),
            _ => Err(format!("unknown estimator {s:?} (kinematic, model)").to_string()),
        }
    }
}

/// The estimator's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    /// Observer bandwidth `wo` \[rad/s\].
    pub bandwidth: f64,
    /// Which acceleration it works from.
    pub kind: EstimatorKind,
    /// [`EstimatorKind::Model`]: the speed \[rad/s or m/s\] under which the
    /// model's acceleration is faded out (weight `|qd_hat| / model_speed`):
    /// a joint that slow may be held by its static friction, which the
    /// model does not know (0: never faded).
    pub model_speed: f64,
}

impl Default for Estimator {
    /// The kinematic estimator, [`Estimator::kinematic`].
    fn default() -> Self {
        Self::kinematic()
    }
}

impl Estimator {
    /// The kinematic estimator: `wo = 2 pi 40 Hz`.
    pub fn kinematic() -> Self {
        Self {
            bandwidth: core::f64::consts::TAU * 40.0,
            kind: EstimatorKind::Kinematic,
            model_speed: 0.0,
        }
    }

    /// The model's estimator: `wo = 2 pi 60 Hz`, the model's acceleration
    /// faded out under 0.002 rad/s.
    ///
    /// A faster correction shortens the velocity's lag for what the model
    /// does not explain (the momentum observer, and so the external torque,
    /// inherit it): the loop's margin in `ki` grows with it (the paper
    /// arm's drag-j2 is stable to `ki` = 0.92 with 60 Hz, to 0.95 with
    /// 200 Hz), but the velocity's noise grows too, and from 100 Hz the
    /// fall detector no longer sees a 20 % heavier arm at the release (at
    /// `ki` = 0.9; at 200 Hz already at 0.6; docs/architecture.md).
    pub fn model() -> Self {
        Self {
            bandwidth: core::f64::consts::TAU * 60.0,
            kind: EstimatorKind::Model,
            model_speed: 0.002,
        }
    }

    /// The estimator of a kind, with its defaults.
    pub fn of_kind(kind: EstimatorKind) -> Self {
        match kind {
            EstimatorKind::Kinematic => Self::kinematic(),
            EstimatorKind::Model => Self::model(),
        }
    }

    /// The loop's estimator for a mode: the model's in [`Mode::Full`]
    /// (whose inertia term needs an acceleration that does not lag), the
    /// kinematic one in the others (which do not use the acceleration).
    pub fn for_mode(mode: Mode) -> Self {
        match mode {
            Mode::Full => Self::model(),
            _ => Self::kinematic(),
        }
    }

    /// The loop's estimator for a mode whose largest inertia gain is
    /// `ki`: [`Estimator::for_mode`]'s, but the kinematic one above
    /// [`MODEL_ESTIMATOR_MAX_GAIN`]. The model's estimate holds the loop's
    /// own torque, one tick late: at `ki` near 1 the inertia command feeds
    /// back on itself, and its loop oscillates from about 0.93 whatever
    /// holds the arm. The kinematic loop's margin past that is the
    /// inertia of the operator's arm (docs/architecture.md, "The
    /// operator's inertia").
    pub fn for_gain(mode: Mode, ki: f64) -> Self {
        if ki > MODEL_ESTIMATOR_MAX_GAIN {
            Self::kinematic()
        } else {
            Self::for_mode(mode)
        }
    }
}

/// The largest inertia gain [`Estimator::for_gain`] runs the model's
/// estimator at: 0.9, inside its measured limit (stable at 0.92,
/// oscillating at 0.94 on the paper arm and the UR10; 0.924 linearised,
/// `tools/inertia_margin.py`).
pub const MODEL_ESTIMATOR_MAX_GAIN: f64 = 0.9;

/// The estimator's state.
#[derive(Clone, Debug)]
pub(crate) struct StateEstimator {
    cfg: Estimator,
    started: bool,
    /// The estimate: angle, velocity, acceleration.
    pub(crate) q: JointArray,
    pub(crate) qd: JointArray,
    pub(crate) qdd: JointArray,
    /// The acceleration the model does not explain, from the angle.
    w: JointArray,
    /// The Cholesky factor of `M` at the last estimate (`None` before the
    /// first, or when `M` was not positive definite) ...
    factor: Option<Factor>,
    /// ... the model's `G + C qd + F` there ...
    nonlinear: JointArray,
    /// ... and the external torque's acceleration, `M^-1 r`.
    ar: JointArray,
}

impl StateEstimator {
    pub(crate) fn new(cfg: Estimator) -> Self {
        Self {
            cfg,
            started: false,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            qdd: [0.0; MAX_JOINTS],
            w: [0.0; MAX_JOINTS],
            factor: None,
            nonlinear: [0.0; MAX_JOINTS],
            ar: [0.0; MAX_JOINTS],
        }
    }

    /// Whether it takes the model's acceleration ([`StateEstimator::set_model`]).
    pub(crate) fn uses_model(&self) -> bool {
        self.cfg.kind == EstimatorKind::Model
    }

    /// One period `dt` on the measured angles `q_meas` and the torque the
    /// motors deliver at the joints now, `tau` (the model's estimator only;
    /// the kinematic one ignores it).
    #[inline]
    pub(crate) fn step(&mut self, q_meas: &JointArray, tau: &JointArray, n: usize, dt: f64) {
        if !self.started {
            self.q = *q_meas;
            self.started = true;
        }
        let mut a0 = [0.0; MAX_JOINTS];
        let model = match (&self.factor, self.uses_model()) {
            (Some(l), true) => {
                for j in 0..n {
                    a0[j] = tau[j] - self.nonlinear[j];
                }
                solve(l, &mut a0, n);
                true
            }
            _ => false,
        };
        let wo = self.cfg.bandwidth;
        let (l1, l2, l3) = (3.0 * wo, 3.0 * wo * wo, wo * wo * wo);
        for j in 0..n {
            if !model {
                let e = q_meas[j] - self.q[j];
                self.q[j] += dt * (self.qd[j] + l1 * e);
                self.qd[j] += dt * (self.w[j] + l2 * e);
                self.w[j] += dt * l3 * e;
                self.qdd[j] = self.w[j];
                continue;
            }
            // the last tick's acceleration is measured (a0): propagate the
            // estimate of the last tick to this one with it, then correct
            let vs = self.cfg.model_speed;
            let beta = if vs > 0.0 {
                (self.qd[j].abs() / vs).min(1.0)
            } else {
                1.0
            };
            let acc = beta * a0[j] + self.w[j];
            let q_pred = self.q[j] + dt * self.qd[j] + 0.5 * dt * dt * acc;
            let e = q_meas[j] - q_pred;
            self.q[j] = q_pred + dt * l1 * e;
            self.qd[j] += dt * (acc + l2 * e);
            self.w[j] += dt * l3 * e;
            self.qdd[j] = beta * (a0[j] + self.ar[j]) + (1.0 - beta) * self.w[j];
        }
    }

    /// The model at the estimate, for the next step: `m(i, j)` the inertia
    /// `M`, `external` the observer's residual, `nonlinear` `G + C qd + F`.
    #[inline]
    pub(crate) fn set_model(
        &mut self,
        m: impl Fn(usize, usize) -> f64,
        external: &JointArray,
        nonlinear: &JointArray,
        n: usize,
    ) {
        let l = self.factor.get_or_insert([[0.0; MAX_JOINTS]; MAX_JOINTS]);
        if !cholesky(m, l, n) {
            self.factor = None;
            return;
        }
        self.nonlinear = *nonlinear;
        self.ar = *external;
        solve(l, &mut self.ar, n);
    }
}

type Factor = [[f64; MAX_JOINTS]; MAX_JOINTS];

/// `M = L L^T` into `l` (the lower triangle of `m` read); `false` if `M`
/// is not positive definite.
fn cholesky(m: impl Fn(usize, usize) -> f64, l: &mut Factor, n: usize) -> bool {
    for i in 0..n {
        for j in 0..=i {
            let mut s = m(i, j);
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 0.0 || s.is_nan() {
                    return false;
                }
                l[i][i] = sqrt(s);
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    true
}

/// `x = (L L^T)^-1 b` in place.
fn solve(l: &Factor, b: &mut JointArray, n: usize) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Solves `M x = b` in place by Cholesky; `false` (and `b` unspecified)
/// if `M` is not positive definite.
#[cfg(test)]
fn cholesky_solve(m: impl Fn(usize, usize) -> f64, b: &mut JointArray, n: usize) -> bool {
    let mut l = [[0.0; MAX_JOINTS]; MAX_JOINTS];
    if !cholesky(m, &mut l, n) {
        return false;
    }
    solve(&l, b, n);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_small_system() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let x = [0.3, -1.2, 0.7];
        let mut b = [0.0; MAX_JOINTS];
        for i in 0..3 {
            b[i] = (0..3).map(|j| m[i][j] * x[j]).sum();
        }
        assert!(cholesky_solve(|i, j| m[i][j], &mut b, 3));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-12, "{b:?}");
        }
        assert!(!cholesky_solve(|i, j| -m[i][j], &mut b, 3));
    }

    /// A unit mass under a known force: the model estimator's acceleration
    /// is the force's (one tick late), the kinematic one lags by `3 / wo`.
    /// (Without the fade at low speed: the sine's velocity crosses zero.)
    #[test]
    fn the_model_estimate_does_not_lag_a_known_force() {
        let dt = 1e-4;
        let mut kin = StateEstimator::new(Estimator::kinematic());
        let mut model = StateEstimator::new(Estimator {
            model_speed: 0.0,
            ..Estimator::model()
        });
        let (mut q, mut qd) = ([0.0; MAX_JOINTS], 0.0);
        let (mut e_kin, mut e_model) = (0.0f64, 0.0f64);
        for k in 0..5000 {
            let t = k as f64 * dt;
            let f = (core::f64::consts::TAU * 2.0 * t).sin();
            let mut tau = [0.0; MAX_JOINTS];
            tau[0] = f;
            let z = [0.0; MAX_JOINTS];
            kin.step(&q, &tau, 1, dt);
            model.step(&q, &tau, 1, dt);
            if k > 2000 {
                e_kin = e_kin.max((kin.qdd[0] - f).abs());
                e_model = e_model.max((model.qdd[0] - f).abs());
            }
            model.set_model(|_, _| 1.0, &z, &z, 1);
            qd += dt * f;
            q[0] += dt * qd;
        }
        assert!(e_model < 0.01, "{e_model}");
        assert!(e_kin > 0.1, "{e_kin}");
    }
}
