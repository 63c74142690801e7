//! The controller's side of the start-up (breakaway) compensation
//! ([`crate::startup`]): what the joints at rest get this tick, and where
//! it goes.

use super::Controller;
use crate::record::{JointArray, MAX_JOINTS};
use crate::Reference;

impl Controller {
    /// The start-up torque of this tick (the caller checks it is on and
    /// the drag is in its normal phase): while compensating, the dither
    /// or the latched push of the joints at rest; while tracking
    /// `reference`, the push in its direction. Added to the command, to
    /// the model's torque and to its `G + C qd + F` (the model's friction
    /// at rest is the static friction that takes it up), and to the
    /// telemetry's Coulomb term.
    #[inline]
    pub(super) fn start_up(
        &mut self,
        reference: Option<&Reference>,
        compensating: bool,
        tau_joint: &mut JointArray,
        tau_model: &mut JointArray,
    ) {
        self.startup.set_gravity(&self.gravity_model);
        let mut u = [0.0; MAX_JOINTS];
        match reference {
            Some(r) => self.startup.track(&self.qd, &r.qd, &self.cfg.sign, &mut u),
            None if compensating => {
                let unbalanced = self.unbalanced_inertia(tau_model);
                let (sign, dt) = (&self.cfg.sign, self.cfg.period);
                self.startup.step(&self.qd, &unbalanced, sign, dt, &mut u);
            }
            None => return,
        }
        for j in 0..self.n {
            tau_joint[j] += u[j];
            tau_model[j] += u[j];
            self.nonlinear[j] += u[j];
            self.telemetry.terms.coulomb[j] += u[j];
        }
    }

    /// The inertial torque the loop's gains leave on each joint: the loop's
    /// inertial terms less the model's (`tau_model` without its gravity and
    /// friction), less the joint's own acceleration's share `(ki - 1) M_jj
    /// qdd_j` (given back at rest, it would cancel the joint's own inertia).
    #[inline]
    fn unbalanced_inertia(&self, tau_model: &JointArray) -> JointArray {
        let mut unbalanced = [0.0; MAX_JOINTS];
        let rec = &self.telemetry.terms;
        let friction = self.comp.robot().friction();
        let gains = self.comp.joint_gains();
        for j in 0..self.n {
            let v = self.qd[j];
            // the model's friction as the compensator has it, load term included
            let g = self.gravity_model[j];
            let f = friction[j].viscous_torque(v)
                + friction[j].coulomb_torque_loaded(v, &self.cfg.sign, g);
            let nominal = tau_model[j] - g - f;
            let own = (gains[j].inertia - 1.0) * self.inertia_diag[j] * self.qdd[j];
            unbalanced[j] = rec.inertial[j] + rec.coriolis[j] + rec.rotor[j] - nominal - own;
        }
        unbalanced
    }
}
