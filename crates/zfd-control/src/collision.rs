//! Collision detection during a drag, on the momentum observer's external
//! torque `r`.
//!
//! The operator's hand and an obstacle both show in `r`. Two things tell
//! them apart:
//!
//! * **frequency**: a hand's torque changes over a tenth of a second or
//!   more; a stiff obstacle's rises within milliseconds. The detector looks
//!   at `r` less its low-pass (`r_fast = r - r_slow`, time constant
//!   [`CollisionConfig::slow_time`]);
//! * **direction**: a hand drags the arm, its torque does work on it; an
//!   obstacle stops it, its torque opposes the motion. The detector takes
//!   the part of `r_fast` against the recent direction of motion (the
//!   low-passed velocity): `opposing = -r_fast . qd_slow / |qd_slow|`.
//!
//! It fires when `opposing` exceeds [`CollisionConfig::min_torque`] and
//! [`CollisionConfig::share`] of the model's `|G|` (the joint torques of a
//! large arm are larger) for [`CollisionConfig::time`], while the arm moves
//! (`|qd_slow|` over [`CollisionConfig::min_speed`]). The controller then
//! stops: it holds the pose where the collision was detected (the guiding
//! button's hold) and brakes after the hold's time.

use crate::math::sqrt;
use crate::record::{JointArray, MAX_JOINTS};

/// Settings of the collision detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionConfig {
    /// Whether it runs (during drags).
    pub enabled: bool,
    /// Time constant of `r_slow` and of the direction of motion \[s\]
    /// (default 0.05).
    pub slow_time: f64,
    /// Smallest opposing torque \[N*m\] (default 6: the largest a drag's
    /// breakaway or stop makes on the paper arm is 1.4, a hand braking a
    /// joint whose friction is over-compensated twice, the calibration
    /// sweep's corner, more than 3).
    pub min_torque: f64,
    /// Smallest opposing torque as a share of `|G(q)|` (default 0.15: the
    /// largest a drag makes is 0.035 |G| on the UR10, 0.07 on the paper
    /// arm).
    pub share: f64,
    /// How long it must last \[s\] (default 0.002).
    pub time: f64,
    /// Smallest speed of the motion \[rad/s\] (default 0.02).
    pub min_speed: f64,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            slow_time: 0.05,
            min_torque: 6.0,
            share: 0.15,
            time: 0.002,
            min_speed: 0.02,
        }
    }
}

/// The detector's state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CollisionDetector {
    r_slow: JointArray,
    qd_slow: JointArray,
    timer: f64,
    started: bool,
}

impl CollisionDetector {
    pub(crate) fn new() -> Self {
        Self {
            r_slow: [0.0; MAX_JOINTS],
            qd_slow: [0.0; MAX_JOINTS],
            timer: 0.0,
            started: false,
        }
    }

    /// One tick, `dt` after the last: the residual `r`, the estimated
    /// velocity `qd`, the size of the model's gravity `g_size`; the joint
    /// whose fast residual is the largest once a collision is detected.
    pub(crate) fn step(
        &mut self,
        cfg: &CollisionConfig,
        r: &JointArray,
        qd: &JointArray,
        g_size: f64,
        n: usize,
        dt: f64,
    ) -> Option<usize> {
        if !self.started {
            self.r_slow = *r;
            self.started = true;
        }
        let a = dt / (dt + cfg.slow_time);
        let (mut p, mut vv, mut top, mut joint) = (0.0, 0.0, 0.0, 0);
        for j in 0..n {
            let fast = r[j] - self.r_slow[j];
            p += fast * self.qd_slow[j];
            vv += self.qd_slow[j] * self.qd_slow[j];
            if fast.abs() > top {
                top = fast.abs();
                joint = j;
            }
            self.r_slow[j] += a * (r[j] - self.r_slow[j]);
            self.qd_slow[j] += a * (qd[j] - self.qd_slow[j]);
        }
        let speed = sqrt(vv);
        let opposing = if speed > cfg.min_speed {
            -p / speed
        } else {
            0.0
        };
        if opposing > cfg.min_torque.max(cfg.share * g_size) {
            self.timer += dt;
        } else {
            self.timer = 0.0;
        }
        (self.timer >= cfg.time).then_some(joint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_against_the_motion_is_a_collision_and_a_push_along_it_is_not() {
        let cfg = CollisionConfig::default();
        let mut qd = [0.0; MAX_JOINTS];
        qd[1] = 0.3;
        for sign in [1.0, -1.0] {
            let mut d = CollisionDetector::new();
            let mut r = [0.0; MAX_JOINTS];
            let mut hit = None;
            for k in 0..2000 {
                if k == 1000 {
                    r[1] = -sign * 10.0; // against the motion (sign 1)
                }
                if let Some(j) = d.step(&cfg, &r, &qd, 20.0, 3, 1e-4) {
                    hit = Some((k, j));
                    break;
                }
            }
            if sign > 0.0 {
                let (k, j) = hit.expect("detected");
                assert_eq!(j, 1);
                assert!(k - 1000 <= 30, "{k}");
            } else {
                assert_eq!(hit, None);
            }
        }
    }
}
