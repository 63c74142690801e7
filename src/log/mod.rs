//! MCAP logs of a simulated run: [`McapLogger`] writes them (see it for
//! the file layout), [`read_log`] reads them back.
//!
//! * `writer`: the logger, its writer thread and the file's life
//!   (`.partial`, metadata, rename).
//! * `schema`: what the messages are: each channel's schema and the
//!   encoding of a tick's record into its messages (the one place a change
//!   of message encoding touches on the writing side).
//! * `reader`: [`read_log`], the records rebuilt from the messages.
//! * `recover`: [`recover_log`], a file cut short (`.partial`) made valid
//!   again (MCAP records only: any message encoding).

mod reader;
mod recover;
mod schema;
mod writer;

use std::path::PathBuf;

pub use reader::{read_log, LoggedRun};
pub use recover::{recover_log, RecoverStats, RECOVERED_METADATA};
pub use writer::McapLogger;

/// Topic of the true joint states.
pub const TOPIC_JOINT_STATES: &str = "/joint_states";
/// Topic of the controller's joint-state estimate.
pub const TOPIC_JOINT_ESTIMATE: &str = "/joint_estimate";
/// Topic of the compensator's terms, command and safety bits.
pub const TOPIC_COMPENSATOR: &str = "/compensator";
/// Topic of the motors' dq currents and voltages.
pub const TOPIC_MOTORS: &str = "/motors";
/// Topic of the operator's torque and force.
pub const TOPIC_OPERATOR: &str = "/operator";
/// Topic of the link poses (`foxglove.FrameTransform`).
pub const TOPIC_TF: &str = "/tf";
/// Topic of the URDF text (one message at t = 0).
pub const TOPIC_ROBOT_DESCRIPTION: &str = "/robot_description";

/// Name of the URDF attachment.
pub const URDF_ATTACHMENT: &str = "robot.urdf";
/// Name of the run metadata record.
pub const RUN_METADATA: &str = "zfd.run";
/// Name of the summary metadata record (key `json`).
pub const SUMMARY_METADATA: &str = "zfd.summary";

/// Errors of writing or reading a log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer or reader failed (this includes I/O errors while
    /// writing chunks).
    #[error("{path}: MCAP error: {source}")]
    Mcap {
        /// The file concerned.
        path: PathBuf,
        /// The `mcap` crate's error.
        #[source]
        source: mcap::McapError,
    },
    /// The file is MCAP but not a zfd log as expected (bad JSON, missing
    /// field, wrong type).
    #[error("{path}: malformed log: {reason}")]
    Malformed {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A topic needed to rebuild the records is not in the file.
    #[error("{path}: missing channel {topic}")]
    MissingChannel {
        /// The file concerned.
        path: PathBuf,
        /// The missing topic.
        topic: String,
    },
    /// A record's joint count differs from the robot's.
    #[error("record of tick {tick} has {found} joints, the robot {expected}")]
    DofMismatch {
        /// Tick of the record.
        tick: u64,
        /// The robot's number of joints.
        expected: usize,
        /// The record's `n`.
        found: usize,
    },
    /// `decimate` was 0.
    #[error("invalid option: decimate must be >= 1")]
    ZeroDecimate,
    /// A robot with more joints than a record holds.
    #[error("invalid option: robot has {found} joints, the log handles at most {max}")]
    TooManyJoints {
        /// The robot's joints.
        found: usize,
        /// [`MAX_JOINTS`](zfd_control::MAX_JOINTS).
        max: usize,
    },
    /// The logger was used after [`McapLogger::finish`] or after its writer
    /// thread stopped on an error (that error was returned once, by the call
    /// that found it).
    #[error("the logger is finished or has failed")]
    Finished,
    /// The writer thread panicked (a bug): the file is left as far as it was
    /// written, under its `.partial` name.
    #[error("{path}: the log writer thread panicked; the file is left as written")]
    WriterPanicked {
        /// The `.partial` file.
        path: PathBuf,
    },
    /// [`recover_log`] found nothing to recover: not an MCAP file, empty,
    /// cut inside its header, or the output is the input.
    #[error("{path}: {reason}")]
    NotRecoverable {
        /// The input file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// Options of a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogOptions {
    /// Log the ticks with `tick % decimate == 0` (at least 1; 1 logs all).
    pub decimate: u32,
    /// Compress chunks with zstd (default `true`).
    pub compression: bool,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            decimate: 1,
            compression: true,
        }
    }
}

/// What the run was, written as the metadata record `zfd.run`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// Scenario name (e.g. `hold`).
    pub scenario: String,
    /// Compensation mode name.
    pub mode: String,
    /// Random seed of the run.
    pub seed: u64,
    /// Simulated duration asked for \[s\].
    pub duration_s: f64,
    /// The run's full options as JSON text (stored verbatim).
    pub options_json: String,
}

/// What [`McapLogger::finish`] reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogStats {
    /// The finished file.
    pub path: PathBuf,
    /// Ticks logged (after decimation).
    pub ticks_logged: u64,
    /// Messages written on all channels, `/robot_description` included.
    pub messages: u64,
    /// Size of the file \[bytes\].
    pub bytes: u64,
}
