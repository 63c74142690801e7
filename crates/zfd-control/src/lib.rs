//! # zfd-control: one tick of the zero-force-drag controller
//!
//! What would run on a drive's microcontroller (or in the real-time thread
//! of a drive bus master), without std and without allocating in a tick:
//!
//! ```text
//! Sensors (encoder counts, phase currents)
//!   -> decode      counts -> joint angle through the gear, i_abc -> i_dq
//!   -> estimate    third-order observer: q, qd, qdd (the model's
//!                  acceleration for the measured torques as its input)
//!   -> compensate  zfd_core::Compensator (gravity, friction, inertia), or
//!                  computed-torque tracking of a Reference
//!   -> safety      walls, velocity limit, runaway detector, sensor faults
//!   -> drive       joint torque -> motor torque (T = 1 / r) -> current
//!                  reference (MTPA or id = 0) -> FOC -> dq voltages
//! -> DriveCommand
//! ```
//!
//! [`Controller::step`] is the tick; [`Hardware`] is the one trait the
//! controller meets the drives at (the simulator's virtual hardware in the
//! `zfd` crate, a drive bus on a real arm); [`TickRecord`] is what a tick
//! records, a fixed-size `Copy` value.
//!
//! # Features
//!
//! * `std` (default): `std::error::Error` on the errors and zfd-core's file
//!   loaders. Without it the crate is `#![no_std]` (with `alloc` for the
//!   model, built once before the loop starts).
#![deny(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

/// What std's prelude gives and `alloc` has to be asked for.
mod prelude {
    pub(crate) use alloc::format;
    pub(crate) use alloc::string::{String, ToString};
}

mod collision;
mod controller;
mod estimator;
mod fall;
mod guiding;
mod hardware;
mod math;
mod observer;
mod record;
mod safety;
mod startup;

pub use collision::CollisionConfig;
pub use controller::{
    check_model, loop_gains, Controller, ControllerConfig, Estimator, Reference, SafetyConfig,
    SafetyEvent, Telemetry, FULL_MODE_INERTIA_GAIN,
};
pub use estimator::{EstimatorKind, MODEL_ESTIMATOR_MAX_GAIN};
pub use fall::{FallCause, FallConfig};
pub use guiding::{GuideHoldConfig, Guiding};
pub use hardware::{
    check_has_mass, current_loop, motor_params_for, DriveCommand, DriveMode, Hardware,
    HardwareError, Sensors,
};
pub use observer::ObserverConfig;
pub use record::{
    JointArray, JointChannel, Message, TermsRecord, TickRecord, JOINT_CHANNELS, MAX_JOINTS,
};
pub use safety::SafetyFlags;
pub use startup::StartupConfig;
