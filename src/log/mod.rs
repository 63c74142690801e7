//! MCAP logs of a simulated run: [`McapLogger`] writes them (see it for
//! the file layout), [`read_log`] reads them back.
//!
//! * `writer`: the logger, its writer thread and the file's life
//!   (`.partial`, metadata, rename).
//! * `file` and `mcap_out`: the file's records, and the MCAP writer that
//!   lays them out in chunks (zfd's own, faster than the `mcap` crate's on
//!   the writer thread's hot path).
//! * `schema`: what the messages are: each channel's schema and the
//!   encoding of a tick's record into its messages (the one place a change
//!   of message encoding touches on the writing side).
//! * `reader`: [`read_log`], the records rebuilt from the messages.
//! * `recover`: [`recover_log`], a file cut short (`.partial`) made valid
//!   again (MCAP records only: any message encoding).

mod encode;
mod file;
pub mod live;
mod mcap_out;
pub mod proto;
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
    /// A channel's decimation is not a multiple of `decimate`.
    #[error("invalid option: {what} every {every} ticks is not a multiple of the log's decimation {decimate}")]
    BadDecimation {
        /// The channels concerned.
        what: &'static str,
        /// Their decimation.
        every: u32,
        /// [`LogOptions::decimate`].
        decimate: u32,
    },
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
    /// The live view could not start (a bad address, a port in use).
    #[cfg(feature = "live")]
    #[error(transparent)]
    Live(#[from] live::LiveError),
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

/// How a log's messages are encoded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::EnumString, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
pub enum LogFormat {
    /// Protobuf (schema encoding `protobuf`: each schema a
    /// `FileDescriptorSet`, as MCAP's protobuf profile asks). The default:
    /// compact and cheap to write.
    #[default]
    Protobuf,
    /// JSON (schema encoding `jsonschema`), the same fields and names;
    /// readable as text, about 2x larger and 2-3x slower to write.
    Json,
}

/// How a log's chunks are compressed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::EnumString, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
pub enum LogCompression {
    /// LZ4 (the default): fast to write and several times faster to read
    /// than zstd.
    #[default]
    Lz4,
    /// zstd level 1: about 13 % smaller files for about the same CPU when
    /// writing (on a thread of its own); several times slower to read.
    Zstd,
    /// No compression.
    None,
}

/// What [`McapLogger::log`] does when its writer thread has fallen behind
/// and its queue (2048 ticks) is full.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::EnumString, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
pub enum WhenFull {
    /// Drop the tick and count it ([`McapLogger::dropped`]): the control
    /// loop never waits for the writer. The default, and what a real-time
    /// loop needs.
    #[default]
    Drop,
    /// Wait for room: nothing is lost, the loop runs as slowly as the writer
    /// (for runs off the wall clock, where waiting costs only time).
    Wait,
}

/// Options of a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogOptions {
    /// Log `/joint_states` at the ticks with `tick % decimate == 0` (at
    /// least 1; 1 logs every tick).
    pub decimate: u32,
    /// Ticks between the messages of zfd's own channels (`/joint_estimate`,
    /// `/compensator`, `/motors`, `/operator`): a multiple of `decimate`, or
    /// 0 to leave them out. Default 10: 1 kHz at the 10 kHz loop, which
    /// keeps a default log under 6 MB per simulated second (every channel at
    /// every tick is about 11 MB/s: docs/logs.md).
    pub diag_decimate: u32,
    /// Ticks between the `/tf` messages (the link tree's poses, for
    /// viewing): a multiple of `decimate`, or 0 to leave `/tf` out (Foxglove
    /// then poses the arm from `/joint_states` and the URDF). Default 100:
    /// 100 Hz at the 10 kHz loop.
    pub tf_decimate: u32,
    /// Message encoding.
    pub format: LogFormat,
    /// Chunk compression.
    pub compression: LogCompression,
    /// Log time of simulated time 0 \[ns since the Unix epoch\]: `None`
    /// takes the wall clock when the log is created. Each message's log
    /// time (and its `timestamp`) is this plus the tick's simulated time.
    pub start_ns: Option<u64>,
    /// What a full queue does to a tick.
    pub when_full: WhenFull,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            decimate: 1,
            diag_decimate: 10,
            tf_decimate: 100,
            format: LogFormat::Protobuf,
            compression: LogCompression::Lz4,
            start_ns: None,
            when_full: WhenFull::Drop,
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
    /// The finished file (`None` for a logger of the live view only).
    pub path: Option<PathBuf>,
    /// Ticks logged (after decimation).
    pub ticks_logged: u64,
    /// Ticks dropped because the queue was full ([`WhenFull::Drop`]).
    pub dropped: u64,
    /// Messages written on all channels, `/robot_description` included.
    pub messages: u64,
    /// Size of the file \[bytes\] (0 without one).
    pub bytes: u64,
    /// What the live view did, if the logger had one.
    pub live: Option<live::LiveStats>,
}
