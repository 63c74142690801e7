//! The drive train of one joint, eq (9), (10) and (13) of the paper.
//!
//! * motor angle = `r` x joint angle (`r` the gear ratio, > 0);
//! * joint torque = `r` x motor torque (an ideal, lossless gearbox:
//!   `T = diag(1/r)` maps joint torque to motor torque);
//! * the rotor inertia `Jm` is about the motor shaft (motor side); seen from
//!   the joint it adds `Jm r^2` to the diagonal of `H` (the plant's view, the
//!   same as Pinocchio's `armature`), and at the motor it costs the rotor
//!   torque `Jm (r qdd)` on top of the reflected joint torque.

use crate::error::{ModelError, Result};
use crate::prelude::*;

/// Where a joint's drive data came from, highest precedence first: what a
/// user of the model sees in `zfd model show`, and what decides whether the
/// loop may run it (a [`DriveSource::Placeholder`] drive that cannot hold
/// the arm is refused, never silently simulated).
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
pub enum DriveSource {
    /// A drives file (`--drives FILE`), keyed by joint name.
    DrivesFile,
    /// The model file itself: a JSON model's `drive` section.
    Model,
    /// The URDF: a ROS `<transmission>` or Drake's `drake:gear_ratio` /
    /// `drake:rotor_inertia`.
    Urdf,
    /// Sized by `--drives auto` from the robot's limits and gravity load.
    Auto,
    /// Nothing gave one: r = 1, Jm = 0 (what most URDFs in the wild carry).
    Placeholder,
}

impl DriveSource {
    /// Short name, as `zfd model show` prints it.
    pub fn name(&self) -> &'static str {
        self.into()
    }
}

/// Gear ratio and rotor inertia of one joint's drive.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveTrain {
    /// Gear ratio r (motor turns per joint turn), > 0.
    pub gear_ratio: f64,
    /// Rotor inertia Jm about the motor shaft \[kg*m^2\], motor side.
    pub rotor_inertia: f64,
    /// Name of the motor type (a key of the model file's `motors`), if any.
    pub motor: Option<String>,
}

impl Default for DriveTrain {
    /// A direct drive without rotor: r = 1, Jm = 0.
    fn default() -> Self {
        Self {
            gear_ratio: 1.0,
            rotor_inertia: 0.0,
            motor: None,
        }
    }
}

impl DriveTrain {
    /// Checks `r > 0` and `Jm >= 0`, both finite.
    pub fn validate(&self, joint: &str) -> Result<()> {
        if !(self.gear_ratio.is_finite() && self.gear_ratio > 0.0) {
            return Err(ModelError::InvalidParameter {
                what: "gear ratio",
                name: joint.into(),
                value: self.gear_ratio,
                reason: "must be positive and finite",
            });
        }
        if !(self.rotor_inertia.is_finite() && self.rotor_inertia >= 0.0) {
            return Err(ModelError::InvalidParameter {
                what: "rotor inertia",
                name: joint.into(),
                value: self.rotor_inertia,
                reason: "must be >= 0 and finite",
            });
        }
        Ok(())
    }

    /// Joint-side torque to motor-side torque: `tau / r` \[N*m\].
    #[inline]
    pub fn joint_to_motor_torque(&self, tau_joint: f64) -> f64 {
        tau_joint / self.gear_ratio
    }

    /// Motor-side torque to joint-side torque: `r tau_m` \[N*m\].
    #[inline]
    pub fn motor_to_joint_torque(&self, tau_motor: f64) -> f64 {
        tau_motor * self.gear_ratio
    }

    /// Joint angle, velocity or acceleration to the motor's: `r x`.
    #[inline]
    pub fn joint_to_motor(&self, x_joint: f64) -> f64 {
        x_joint * self.gear_ratio
    }

    /// Motor angle, velocity or acceleration to the joint's: `x / r`.
    #[inline]
    pub fn motor_to_joint(&self, x_motor: f64) -> f64 {
        x_motor / self.gear_ratio
    }

    /// Rotor inertia reflected to the joint, `Jm r^2` \[kg*m^2\]
    /// (Pinocchio's `armature`).
    #[inline]
    pub fn reflected_inertia(&self) -> f64 {
        self.rotor_inertia * self.gear_ratio * self.gear_ratio
    }

    /// The motor's own rotor torque `Jm r qdd` \[N*m, motor side\].
    #[inline]
    pub fn rotor_torque(&self, qdd_joint: f64) -> f64 {
        self.rotor_inertia * self.gear_ratio * qdd_joint
    }
}
