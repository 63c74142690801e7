//! The guiding (enabling) button of a cobot's flange: with
//! [`Guiding::Button`] the controller compensates only while the operator
//! holds the button; when the operator lets go it holds the pose where the
//! button was released, whatever the model's error, and after
//! [`GuideHoldConfig::brake_after`] engages the brakes.
//!
//! The hold is a PID on the measured joint angle about the pose at
//! release, on top of the compensation, tuned per joint from the model's
//! inertia `M_jj` (the mass matrix's diagonal with the rotor's `Jm r^2`)
//! for a triple pole at `w = 2 pi f`:
//!
//! ```text
//! tau_hold = Kp e + Ki integral(e) - Kd qd,  e = q_release - q
//! Kp = 3 M w^2,  Ki = M w^3,  Kd = 3 M w
//! ```
//!
//! `f` is bounded by the estimator: the velocity estimate lags by about
//! `3 / wo` (12 ms at the default 40 Hz observer), so `f` stays well below
//! `wo / (2 pi 3)`.

use crate::record::{JointArray, MAX_JOINTS};

/// When the controller compensates.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[strum(
    serialize_all = "kebab-case",
    parse_err_ty = zfd_core::UnknownName,
    parse_err_fn = unknown_guiding
)]
pub enum Guiding {
    /// Always (the paper's behaviour): the arm is weightless whether or
    /// not a hand is on it.
    #[default]
    Always,
    /// While the guiding button is held ([`Sensors::guide_button`](crate::Sensors));
    /// released, the arm holds its pose, then brakes.
    Button,
}

impl Guiding {
    /// The name the CLI and Python use.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

fn unknown_guiding(s: &str) -> zfd_core::UnknownName {
    zfd_core::UnknownName::new("guiding", s, <Guiding as strum::VariantNames>::VARIANTS)
}

/// Settings of the hold after the button is released.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideHoldConfig {
    /// Bandwidth `f` of the hold \[Hz\].
    pub bandwidth_hz: f64,
    /// Time after release after which the brakes engage \[s\].
    pub brake_after: f64,
}

impl Default for GuideHoldConfig {
    /// 4 Hz (a tenth of the observer's 40 Hz), brakes after 2 s.
    fn default() -> Self {
        Self {
            bandwidth_hz: 6.0,
            brake_after: 2.0,
        }
    }
}

/// The largest error of a hold \[rad or m\]: pushed farther, it gives way.
pub(crate) const MAX_HOLD_ERROR: f64 = 0.02;

/// The state of a hold.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GuideHold {
    q: JointArray,
    integral: JointArray,
    kp: JointArray,
    ki: JointArray,
    kd: JointArray,
    /// Bound of the integral term \[N*m or N\]: half the joint's effort
    /// limit, so that a hand pushing against the hold does not wind it up.
    i_max: JointArray,
    timer: f64,
}

impl GuideHold {
    /// A hold of the pose `q` for joints of inertia `m` \[kg*m^2 or kg\]
    /// and effort limits `effort` \[N*m or N\].
    pub(crate) fn new(
        q: &JointArray,
        m: &JointArray,
        effort: &JointArray,
        n: usize,
        cfg: &GuideHoldConfig,
    ) -> Self {
        let w = core::f64::consts::TAU * cfg.bandwidth_hz;
        let mut h = Self {
            q: *q,
            integral: [0.0; MAX_JOINTS],
            kp: [0.0; MAX_JOINTS],
            ki: [0.0; MAX_JOINTS],
            kd: [0.0; MAX_JOINTS],
            i_max: [0.0; MAX_JOINTS],
            timer: 0.0,
        };
        for j in 0..n {
            h.kp[j] = 3.0 * m[j] * w * w;
            h.ki[j] = m[j] * w * w * w;
            h.kd[j] = 3.0 * m[j] * w;
            h.i_max[j] = 0.5 * effort[j];
        }
        h
    }

    /// Time since the hold began \[s\].
    pub(crate) fn elapsed(&self) -> f64 {
        self.timer
    }

    /// One period `dt` at the measured `q` and estimated `qd`: adds the
    /// hold's torque to `tau_joint`; `true` once the brakes are due.
    pub(crate) fn step(
        &mut self,
        q: &JointArray,
        qd: &JointArray,
        n: usize,
        dt: f64,
        cfg: &GuideHoldConfig,
        tau_joint: &mut JointArray,
    ) -> bool {
        self.timer += dt;
        for j in 0..n {
            // pushed farther than MAX_HOLD_ERROR, the hold gives way and
            // holds where it was pushed to (it never swings the arm back
            // from afar)
            let mut e = self.q[j] - q[j];
            if e.abs() > MAX_HOLD_ERROR {
                self.q[j] = q[j] + MAX_HOLD_ERROR.copysign(e);
                e = MAX_HOLD_ERROR.copysign(e);
            }
            self.integral[j] += e * dt;
            // anti-windup: the integral term stays within +-i_max
            if self.ki[j] > 0.0 {
                let lim = self.i_max[j] / self.ki[j];
                self.integral[j] = self.integral[j].clamp(-lim, lim);
            }
            tau_joint[j] += self.kp[j] * e + self.ki[j] * self.integral[j] - self.kd[j] * qd[j];
        }
        self.timer >= cfg.brake_after
    }
}
