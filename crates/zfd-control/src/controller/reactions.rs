//! What the controller does when a detector fires: the fall and
//! collision detectors' ticks on the momentum observer's residual, the
//! naming of a fall's cause at rest, and the hold of a pose (the guiding
//! button's, a fall's, a collision's) that ends the drag.

use super::{Controller, Phase, SafetyEvent};
use crate::fall::{FallCause, FallDetector, FallInputs};
use crate::guiding::GuideHold;
use crate::math::{norm, sqrt};
use crate::record::JointArray;

impl Controller {
    /// [`crate::Guiding::Button`]: nothing while the button is held; released,
    /// the hold of the pose where it was released added to `tau_joint`.
    /// Returns whether the brakes are due.
    pub(super) fn guide(
        &mut self,
        pressed: bool,
        q_meas: &JointArray,
        tau_joint: &mut JointArray,
    ) -> bool {
        if pressed {
            self.hold = None;
            return false;
        }
        if self.hold.is_none() {
            self.hold = Some(self.new_hold(q_meas));
        }
        self.step_hold(q_meas, tau_joint)
    }

    /// The fall detector's evaluation on this tick's residual (the fit
    /// only when the motion is driven by it and speeding up); on a fall,
    /// the hold of the pose where it began.
    pub(super) fn detect_fall(&mut self) {
        let n = self.n;
        let cfg = self.cfg.safety.fall;
        let r = *self.observer.residual();
        self.fall.track_rest(&cfg, &self.qd, n, self.cfg.period);
        self.fall.track_residual(&r, n);
        if !FallDetector::may_be_falling(&cfg, &r, &self.qd, &self.qdd, n) {
            self.fall.clear();
            return;
        }
        let hand_budget = self.hand_budget();
        if !self.update_flange_jacobian() {
            return;
        }
        let g = self.comp.robot().gravity();
        let x = FallInputs {
            r: &r,
            gravity_model: &self.gravity_model,
            jacobian: &self.flange_jac,
            g,
            hand_budget,
            n,
        };
        if let Some((cause, start)) = self.fall.evaluate(&cfg, &x, &self.q, self.cfg.period) {
            self.event.get_or_insert(SafetyEvent::Fall(cause));
            self.fall_joint = (0..n)
                .max_by(|&a, &b| self.qd[a].abs().total_cmp(&self.qd[b].abs()))
                .unwrap_or(0);
            self.start_safe_hold(&start);
        }
    }

    /// While a fall's hold keeps the arm at rest, before the brakes, the
    /// cause's estimate from the residual there (the gravity error alone,
    /// no motion, no lag), low-pass filtered over 50 ms. A residual that
    /// has gone at rest (under the detector's smallest share of `|G|`, half
    /// a second into the hold) was no gravity error but over-compensated
    /// friction: the event becomes a runaway of the joint that was fastest.
    pub(super) fn refine_fall(&mut self) {
        let n = self.n;
        let Some(SafetyEvent::Fall(old)) = self.event else {
            return;
        };
        let settling = self.hold.map_or(0.0, |h| h.elapsed());
        let braking = settling + self.cfg.period >= self.cfg.guide_hold.brake_after;
        if settling < 0.3 || braking || self.qd[..n].iter().any(|v| v.abs() > 0.005) {
            return;
        }
        if !self.update_flange_jacobian() {
            return;
        }
        let g = self.comp.robot().gravity();
        let x = FallInputs {
            r: self.observer.residual(),
            gravity_model: &self.gravity_model,
            jacobian: &self.flange_jac,
            g,
            hand_budget: 0.0,
            n,
        };
        let r_size = norm(&x.r[..n]);
        let g_size = norm(&self.gravity_model[..n]);
        if settling >= 0.5 && r_size < self.cfg.safety.fall.min_share * g_size {
            self.event = Some(SafetyEvent::Runaway {
                joint: self.fall_joint,
            });
            self.runaway_fired = true;
            return;
        }
        let a = self.cfg.period / 0.05;
        let new = match (old, crate::fall::refit(old, &x)) {
            (
                FallCause::MassError { scale: s0, held },
                Some(FallCause::MassError { scale, .. }),
            ) => FallCause::MassError {
                scale: s0 + a * (scale - s0),
                held,
            },
            (FallCause::Load { mass: m0, held }, Some(FallCause::Load { mass, .. })) => {
                FallCause::Load {
                    mass: m0 + a * (mass - m0),
                    held,
                }
            }
            (o, _) => o,
        };
        self.event = Some(SafetyEvent::Fall(new));
    }

    /// The size of the friction the compensator leaves to the hand at
    /// the estimated speed: `(1 - kc) Fc + (1 - kv) Fv |qd|` on the joints
    /// whose gains are under 1.
    fn hand_budget(&self) -> f64 {
        let gains = self.comp.joint_gains();
        let fr = self.comp.robot().friction();
        let mut sq = 0.0;
        for j in 0..self.n {
            let (k, f) = (gains[j], fr[j]);
            let b = (1.0 - k.coulomb).max(0.0) * self.coulomb[j]
                + (1.0 - k.viscous).max(0.0) * f.viscous * self.qd[j].abs();
            sq += b * b;
        }
        sqrt(sq)
    }

    /// The collision detector's tick (its filters run on every tick); a
    /// collision during a drag (`dragging`) stops the arm where it is.
    pub(super) fn detect_collision(&mut self, dragging: bool) {
        let n = self.n;
        let cfg = self.cfg.safety.collision;
        let g_size = norm(&self.gravity_model[..n]);
        let r = *self.observer.residual();
        let hit = self
            .collision
            .step(&cfg, &r, &self.qd, g_size, n, self.cfg.period);
        if let (Some(joint), true, true, true) =
            (hit, dragging, cfg.enabled, self.phase == Phase::Normal)
        {
            self.event.get_or_insert(SafetyEvent::Collision { joint });
            let q = self.q;
            self.start_safe_hold(&q);
        }
    }

    /// Starts the hold of `pose` (the guiding button's hold: PID on the
    /// encoder angles, brakes after its time) that a fall or a collision
    /// ends the drag with.
    pub(super) fn start_safe_hold(&mut self, pose: &JointArray) {
        self.hold = Some(self.new_hold(pose));
        self.phase = Phase::SafeHold;
    }

    /// A hold of `pose` (PID per joint, tuned from the joint inertias at
    /// the pose: `H`'s diagonal plus the rotors').
    fn new_hold(&mut self, pose: &JointArray) -> GuideHold {
        let n = self.n;
        let mut m = self.armature;
        if let Ok(h) = zfd_core::mass_matrix(self.comp.robot(), &mut self.ws, &pose[..n]) {
            for j in 0..n {
                m[j] += h[(j, j)];
            }
        }
        GuideHold::new(pose, &m, &self.effort, n, &self.cfg.guide_hold)
    }

    /// One period of the hold (the button's or a fall's or a collision's),
    /// added to `tau_joint`; whether the brakes are due (no hold: they are).
    pub(super) fn step_hold(&mut self, q_meas: &JointArray, tau_joint: &mut JointArray) -> bool {
        let (n, dt, cfg) = (self.n, self.cfg.period, self.cfg.guide_hold);
        match &mut self.hold {
            Some(h) => h.step(q_meas, &self.qd, n, dt, &cfg, tau_joint),
            None => true,
        }
    }

    /// The flange's Jacobian at the estimate into `flange_jac`; `false` if
    /// the model refused the state (a finite estimate cannot be).
    fn update_flange_jacobian(&mut self) -> bool {
        let n = self.n;
        let Ok(jac) = zfd_core::jacobian(self.comp.robot(), &mut self.ws, &self.q[..n], n - 1)
        else {
            return false;
        };
        for (a, row) in self.flange_jac.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate().take(n) {
                *v = jac[(a, j)];
            }
        }
        true
    }
}
