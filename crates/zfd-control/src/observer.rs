//! The generalized momentum observer (De Luca and Mattone, 2005): the
//! external joint torque from the motors' torque and the model, without
//! the acceleration.
//!
//! With the generalized momentum `p = M(q) qd`, `M = H + diag(Jm r^2)` (the
//! rigid arm and the rotors), the arm's dynamics
//! `M qdd + C qd + G + F(qd) = tau + tau_ext` give
//! `dp/dt = tau + C^T qd - G - F + tau_ext` (as `dM/dt = C + C^T`). The
//! residual
//!
//! ```text
//! r(t) = K (p(t) - p(0) - integral(tau + C^T qd - G - F + r) dt)
//! ```
//!
//! obeys `dr/dt = K (tau_ext - r)`: a first-order filter of the external
//! torque, joint by joint, with bandwidth `K` \[1/s\].
//!
//! `C^T qd` is taken as `dM/dt qd - C qd`, with `C qd + G + F` the
//! compensator's `nominal_nonlinear` (one RNEA pass it makes anyway) and
//! `dM/dt` the backward difference of `M` over one period: per tick this
//! costs one CRBA (about 170 ns on the paper arm) where `C(q, qd)^T qd` by
//! the Christoffel form costs 660 ns more (`examples/kernel_count`, kernels
//! `mass` and `coriolis`); the difference's error is `O(dt)` of `d2M/dt2`,
//! far under the current noise at 10 kHz.
//!
//! `tau` is what the motors deliver through the gears from the measured
//! currents, less the rotor's viscous loss `r^2 b qd`; `qd` is the
//! estimator's. Whatever the model gets wrong (a mass error, an unmodelled
//! load, friction) shows in `r` as external torque, which is what the fall
//! detector looks for.

use crate::record::{JointArray, MAX_JOINTS};

/// The residual's bandwidth `K` \[1/s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverConfig {
    /// `K` \[1/s\] (default 250: a 4 ms time constant, so a collision's
    /// torque shows within a few ms, while the current noise, 0.2 N*m per
    /// sample on the paper arm, is filtered to about 0.02 N*m).
    pub gain: f64,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        Self { gain: 250.0 }
    }
}

/// The observer's state.
#[derive(Clone, Debug)]
pub(crate) struct MomentumObserver {
    gain: f64,
    started: bool,
    p0: JointArray,
    integral: JointArray,
    m_prev: [JointArray; MAX_JOINTS],
    r: JointArray,
}

impl MomentumObserver {
    pub(crate) fn new(cfg: &ObserverConfig) -> Self {
        Self {
            gain: cfg.gain,
            started: false,
            p0: [0.0; MAX_JOINTS],
            integral: [0.0; MAX_JOINTS],
            m_prev: [[0.0; MAX_JOINTS]; MAX_JOINTS],
            r: [0.0; MAX_JOINTS],
        }
    }

    /// The residual \[N*m or N\] (zero before the first step).
    pub(crate) fn residual(&self) -> &JointArray {
        &self.r
    }

    /// One period `dt`: `m(i, j)` the joint-space inertia `M` at the
    /// estimated `q`, `qd` the estimated velocity, `tau` the motors' torque
    /// at the joints, `nonlinear` the model's `C qd + G + F(qd)`.
    #[inline]
    pub(crate) fn step(
        &mut self,
        m: impl Fn(usize, usize) -> f64,
        qd: &JointArray,
        tau: &JointArray,
        nonlinear: &JointArray,
        n: usize,
        dt: f64,
    ) {
        let mut p = [0.0; MAX_JOINTS];
        let mut mdot_qd = [0.0; MAX_JOINTS];
        for i in 0..n {
            let (mut pi, mut di) = (0.0, 0.0);
            for j in 0..n {
                let mij = m(i, j);
                pi += mij * qd[j];
                // the first step has no previous M: dM/dt = 0
                let prev = if self.started { self.m_prev[i][j] } else { mij };
                di += (mij - prev) * qd[j];
                self.m_prev[i][j] = mij;
            }
            p[i] = pi;
            mdot_qd[i] = di / dt;
        }
        if !self.started {
            self.p0 = p;
            self.started = true;
        }
        for i in 0..n {
            self.integral[i] += dt * (tau[i] - nonlinear[i] + mdot_qd[i] + self.r[i]);
            self.r[i] = self.gain * (p[i] - self.p0[i] - self.integral[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1-DOF pendulum `M qdd + G sin q = tau + tau_ext`: the residual
    /// converges to a constant external torque with the filter's time
    /// constant `1 / K`.
    #[test]
    fn residual_is_a_first_order_filter_of_the_external_torque() {
        let (m, g, ext, dt) = (0.5, 3.0, 0.7, 1e-4);
        let mut obs = MomentumObserver::new(&ObserverConfig { gain: 100.0 });
        let (mut q, mut qd) = (0.3f64, 0.0f64);
        let mut at_tau = 0.0;
        for k in 0..20_000 {
            let tau = 0.9 * g * q.sin(); // the "motors" under-compensate gravity
            let mut qdv = [0.0; MAX_JOINTS];
            qdv[0] = qd;
            let mut tv = [0.0; MAX_JOINTS];
            tv[0] = tau;
            let mut nl = [0.0; MAX_JOINTS];
            nl[0] = g * q.sin();
            obs.step(|_, _| m, &qdv, &tv, &nl, 1, dt);
            if k == 99 {
                at_tau = obs.residual()[0];
            }
            let qdd = (tau + ext - g * q.sin()) / m;
            qd += dt * qdd;
            q += dt * qd;
        }
        // r -> ext; after one time constant 1 - 1/e of it
        assert!(
            (obs.residual()[0] - ext).abs() < 1e-3,
            "{}",
            obs.residual()[0]
        );
        let frac = at_tau / ext;
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 0.02, "{frac}");
    }
}
