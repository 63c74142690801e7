//! Calibration: the paper's friction-gain sweep (its section 4), and
//! identification of friction and inertial parameters from a logged run.
//!
//! # The sweep
//!
//! [`sweep()`] runs `drag-j2` and `drag-release` for every pair of Coulomb and
//! viscous compensation gains of one joint, in parallel, and scores each pair
//! by the operator's effort, whether the drag reached its target, runaway and
//! jamming ([`SweepPoint`]). Only that joint's compensation changes: the
//! controller's model gets the joint's friction scaled by the gains
//! ([`zfd_core::JointFriction::scaled`]) while the plant keeps the true friction
//! ([`crate::SimConfig::plant_friction`]); the other joints keep gain 1.
//!
//! # Identification
//!
//! [`identify()`] fits, by linear least squares,
//!
//! ```text
//! tau_joint + tau_hand - Jm r^2 qdd - r^2 b qd
//!     = Y_base(q, qd, qdd) pi_base + Fv qd + Fc+ [qd > 0] - Fc- [qd < 0]
//!       (+ (Fs+ - Fc+) e(qd) [qd > 0] - (Fs- - Fc-) e(qd) [qd < 0]),  e = exp(-(qd / vs)^2)
//! ```
//!
//! per joint and sample: `tau_joint = r Te` from the motor currents, the
//! known rotor terms (inertia `Jm r^2` and the motor's viscous loss `b`,
//! from the model's drive and motor data) moved to the left, `Y_base` the
//! columns of the regressor ([`zfd_core::regressor`]) that are independent
//! over all states ([`zfd_core::BaseParameters`]), and per joint viscous, Coulomb in
//! both directions and optionally a Stribeck excess with a given Stribeck
//! velocity. Samples of a joint slower than [`IdentifyOptions::min_speed`] are
//! left out of that joint's equation: at rest the friction is anywhere in the
//! static band, and near zero speed the Stribeck term and the smooth sign
//! are not the model's. Samples are averaged in blocks (regressor rows and
//! torques alike, so the fit stays exact) and accumulated into normal
//! equations, so a run of any length needs no memory beyond one block.
//!
//! [`ParameterSet::Friction`] fits the friction only, with the rigid-body
//! torque of the given model subtracted (the right choice for a
//! `friction-sweep`, which moves one joint at a time about one pose and
//! excites few inertial combinations); [`ParameterSet::Full`] fits the base
//! inertial parameters as well (for an `excitation` run);
//! [`ParameterSet::Auto`] takes `Full` when its column-scaled condition
//! number is at most [`IdentifyOptions::max_condition`].
//!
//! # Files
//!
//! One job per file: [`sweep`](fn@sweep) (the paper's gain sweep),
//! `identify` (the least-squares fit and its report), `regressor` (the
//! identification's columns and block-averaged equations from the records),
//! `least_squares` (normal equations and their column-scaled solve),
//! `from_log` (reading a run's MCAP log for identification), `excitation`
//! (designing an exciting trajectory), `payload` and `payload_fit` (the
//! payload wizard and its least squares) and `runs` (the simulations for
//! identification and for comparing two controller models).

use std::path::PathBuf;

use zfd_core::ModelError;

use crate::log::LogError;
use crate::sim::SimError;

mod excitation;
mod from_log;
mod identify;
mod least_squares;
mod payload;
mod payload_fit;
mod payload_inertia;
mod payload_log;
mod regressor;
mod runs;
mod sweep;

pub use excitation::{excitation_condition, optimise_excitation, ExcitationOptions};
pub use from_log::{identify_log, read_records, LoggedRunInfo};
pub use identify::{
    identification_json, identify, FrictionModel, Identification, IdentifyOptions, Parameter,
    ParameterSet, StateSource, Validation, LOAD_MIN_SPREAD,
};
pub use payload::{
    identify_payload, ExcitationReport, PayloadIdentification, PayloadOptions, PayloadReport,
};
pub use payload_log::identify_payload_from_log;
pub use runs::{compare_drag, record_run};
pub use sweep::{sweep, JamCriteria, SweepOptions, SweepPoint, SweepResult};

/// Errors of calibration and identification.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// The log could not be read (not a file, not MCAP, malformed).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The log lacks a channel the identification needs.
    #[error("{path}: missing channel {topic} (needed for {why})")]
    MissingChannel {
        /// The log.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What it is needed for.
        why: &'static str,
    },
    /// The log's joints are not the robot's.
    #[error("the log's joints {log:?} are not the model's {model:?} (pass the run's model with --robot)")]
    JointMismatch {
        /// Joint names in the log.
        log: Vec<String>,
        /// Joint names of the model.
        model: Vec<String>,
    },
    /// Too few usable samples for the parameters.
    #[error("not enough usable samples: {rows} equations for {parameters} parameters (does the run move its joints faster than {min_speed} rad/s?)")]
    NotEnoughData {
        /// Equations (rows) kept.
        rows: usize,
        /// Parameters to fit.
        parameters: usize,
        /// The speed threshold \[rad/s\].
        min_speed: f64,
    },
    /// The regressor is rank-deficient: the run does not excite some
    /// parameters (a run without motion, or a joint that never moves in one
    /// direction).
    #[error("rank-deficient regressor (condition number {condition:.3e}): the run does not excite {}", .unexcited.join(", "))]
    RankDeficient {
        /// Column-scaled condition number of the regressor.
        condition: f64,
        /// Parameters with (almost) no excitation.
        unexcited: Vec<String>,
    },
    /// The model was refused (bad identified values, wrong sizes).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A simulation of the sweep failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An option out of its range.
    #[error("{what} must be {reason}, got {value}")]
    OutOfRange {
        /// The option (`"min speed [rad/s]"`).
        what: &'static str,
        /// What was given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// A joint (1-based) the model does not have.
    #[error("joint {joint} does not exist (the model has {dof} joints: 1..{dof})")]
    NoSuchJoint {
        /// The joint asked for, from 1.
        joint: usize,
        /// The model's joints.
        dof: usize,
    },
    /// The drag scenarios of a sweep need a second joint to drag.
    #[error("the drag scenarios need at least 2 joints, the model has {0}")]
    TooFewJoints(usize),
    /// A sweep over no gains.
    #[error("empty gain grid")]
    EmptyGrid,
    /// The sweep engine failed (its thread pool, a cancelled sweep).
    #[error("sweep: {0}")]
    Sweep(String),
    /// Excitation design options out of range.
    #[error("excitation: harmonics >= 1, samples >= 10, base frequency and fade > 0")]
    ExcitationOptions,
    /// An excitation start pose of the wrong length.
    #[error("excitation: start pose has {found} joints, the model {expected}")]
    StartPose {
        /// Entries given.
        found: usize,
        /// The model's joints.
        expected: usize,
    },
    /// No candidate trajectory stayed within the torque limits.
    #[error("excitation: no trajectory within the torque limits was found")]
    NoFeasibleExcitation,
    /// Building the virtual hardware or the controller failed.
    #[error(transparent)]
    Hardware(#[from] zfd_control::HardwareError),
    /// The payload wizard's run failed.
    #[error("payload wizard: {0}")]
    Wizard(String),
    /// A log that is not a payload wizard's (`calibrate payload --from`).
    #[error("{path}: not a payload wizard log (its scenario is {scenario:?}); write one with `zfd calibrate payload --log FILE.mcap`")]
    NotAWizardLog {
        /// The log.
        path: PathBuf,
        /// Its `zfd.run` scenario (empty if none).
        scenario: String,
    },
    /// Writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        message: String,
    },
    /// The run was stopped by its stop flag (Ctrl-C) before it could
    /// identify anything.
    #[error("interrupted at t = {t:.3} s: nothing identified")]
    Interrupted {
        /// Simulated time at the stop \[s\].
        t: f64,
    },
}
