//! MCAP logs of a simulated run (see [`McapLogger`] for the file layout).

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::ffi::OsString;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};
use nalgebra::Matrix3;
use zfd_core::{fk, Robot, Workspace};

use crate::log_ring::Ring;
use crate::record::{JointArray, TickRecord, MAX_JOINTS};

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
    /// An option or argument is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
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

/// Target uncompressed chunk size \[bytes\] (about 1800 ticks of the paper
/// arm at decimation 1): large against zstd's multi-threaded job size, so
/// that little of the compression waits at a chunk's end.
const CHUNK_SIZE: u64 = 8 << 20;

/// zstd level: 1, the fastest non-negative level (the library default, 3,
/// is about 4x slower on these logs for a 15 % smaller file). The negative
/// ("fast") levels drop zstd's entropy coding of literals, which is what
/// compresses the digits: level -3 saves a third of zstd's instructions
/// (callgrind) but makes the file 1.7 times larger.
const ZSTD_LEVEL: u32 = 1;

/// zstd worker threads: 1 moves the compression off the writer thread, so
/// that formatting and compression run side by side (zstd's multi-threaded
/// output does not depend on timing, so files stay deterministic).
const ZSTD_WORKERS: u32 = 1;

struct Channels {
    joint_states: u16,
    joint_estimate: u16,
    compensator: u16,
    motors: u16,
    operator: u16,
    tf: u16,
}

/// A link frame published on `/tf`: its index in [`Robot::frames`] and the
/// message text between the timestamp and the translation.
struct TfFrame {
    index: usize,
    middle: Vec<u8>,
}

struct Inner {
    writer: Writer<BufWriter<File>>,
    partial: PathBuf,
    path: PathBuf,
    robot: Robot,
    ws: Workspace,
    n: usize,
    ch: Channels,
    /// `"name":[...]` of `/joint_states`, with its leading comma.
    names_json: Vec<u8>,
    tf: Vec<TfFrame>,
    buf: Vec<u8>,
    seq: u32,
    ticks_logged: u64,
    messages: u64,
    run: BTreeMap<String, String>,
}

/// Writes an MCAP log of [`TickRecord`]s, readable by Foxglove as it is.
///
/// [`McapLogger`] turns the [`TickRecord`]s of the control loop into an
/// [MCAP](https://mcap.dev) file of JSON messages, each channel with a JSON
/// Schema (schema encoding `jsonschema`, message encoding `json`), zstd
/// compressed chunks, the robot's URDF attached, and the run's description
/// as metadata. [`read_log`] reads such a file back into [`TickRecord`]s.
///
/// # Topics
///
/// | topic | schema | content (per joint unless stated) |
/// | --- | --- | --- |
/// | `/joint_states` | `zfd.JointStates` | `name`, true `position` \[rad\], `velocity` \[rad/s\], `effort` = `tau_joint` \[N*m\]; plus `tick` and `t` \[s\] |
/// | `/joint_estimate` | `zfd.JointEstimate` | `position` = `q_est` \[rad\], `velocity` = `qd_est` \[rad/s\], `acceleration` = `qdd_est` \[rad/s^2\] |
/// | `/compensator` | `zfd.Compensator` | `gravity`, `coulomb`, `viscous`, `inertial`, `coriolis`, `rotor` \[N*m, joint side\], `tau_motor_cmd` \[N*m, motor side\], `safety` (bits) |
/// | `/motors` | `zfd.Motors` | `i_d`, `i_q`, `i_d_ref`, `i_q_ref` \[A\], `u_d`, `u_q` \[V\] |
/// | `/operator` | `zfd.Operator` | `tau_operator` \[N*m\], `force_operator` (3, base frame) \[N\] |
/// | `/tf` | `foxglove.FrameTransform` | base link -> link frame pose (translation \[m\], unit quaternion `x y z w`) |
/// | `/robot_description` | `zfd.RobotDescription` | `data`: the URDF text, one message at t = 0 |
///
/// Every per-tick message carries `timestamp {sec, nsec}` (the simulated
/// time) and `tick`. The message's log time and publish time are the
/// simulated time in ns, `round(t * 1e9)`; its sequence number is the count
/// of ticks logged before it (wrapping at `u32`).
///
/// # Message counts
///
/// With `T` records given to [`McapLogger::log`] with ticks `0..T` and
/// decimation `k`, each of the five per-tick channels holds `ceil(T / k)`
/// messages, `/tf` holds `ceil(T / k) * L` where `L` is
/// [`McapLogger::tf_frames`]`.len()` (every link frame that moves with a
/// joint; 6 for [`zfd_core::Robot::paper_arm`]), and `/robot_description`
/// holds 1.
///
/// # Other records
///
/// * Attachment `robot.urdf` (media type `application/xml`): the URDF.
/// * Metadata `zfd.run`: the [`RunInfo`] fields, `status` (`complete`, or
///   `incomplete` when the logger was dropped without [`McapLogger::finish`]),
///   the robot, the decimation and the counts.
/// * Metadata `zfd.summary` (key `json`), when [`McapLogger::finish`] is given
///   a summary.
///
/// # Conventions
///
/// Floats are written with `zmij` (shortest text that parses back to the
/// same `f64`, e.g. `0.1`, `-0.0`, `1e-7`, `1.5e+300`), so a finite value
/// reads back exactly; NaN and infinities are
/// written as JSON `null` and read back as NaN. The `/tf` poses are derived
/// display data and are written in single precision (shortest `f32` text,
/// about 1e-7 relative), which halves their size and formatting cost.
/// Nothing in the file depends on the wall clock: the same records give the
/// same bytes.
///
/// The file is written to `<path>.partial` and renamed to `path` once it is
/// complete; if the logger is dropped unfinished (an error or a panic
/// upstream), the drop completes the file and renames it, so `path` is either
/// absent or a valid MCAP file.
///
/// # Threads and cost
///
/// [`log`](Self::log) runs on the caller's thread (the control loop's): it
/// copies the record into a lock-free queue of 2048 records (about 0.1 us)
/// and returns. A writer thread, started by [`create`](Self::create), takes
/// the records in order, computes the `/tf` poses, formats the JSON and
/// hands the messages to the `mcap` writer; zstd (level 1) compresses the
/// chunks on one more thread of its own. The output depends only on the
/// records, never on the timing of the threads. If the writer falls behind,
/// the queue fills and `log` waits: nothing is dropped.
///
/// A logged tick of the paper arm is 11 messages, about 4.4 kB of JSON
/// (1.3 kB after zstd). Per logged tick, the writer thread executes about
/// 100 000 instructions (60 % of them in the `mcap` crate: its per-message
/// bookkeeping and the seven small writes per message into zstd's stream;
/// 35 % formatting the 124 doubles and 42 singles, the FK and the queue) and
/// zstd's thread about 110 000; the control loop's thread about 600. On the
/// project's 2-core machine that is some 20 us of CPU per logged tick: the
/// bench `log/record_all_channels/paper-arm` (from `create` to the end of
/// `finish`) is bounded by the slower of the two threads when the cores are
/// free, by their sum when they are busy. Use `decimate` for long runs.
///
/// # Example
///
/// ```no_run
/// # use zfd::{McapLogger, LogOptions, RunInfo, TickRecord};
/// let robot = zfd_core::Robot::paper_arm();
/// let info = RunInfo { scenario: "hold".into(), ..Default::default() };
/// let mut log = McapLogger::create("run.mcap".as_ref(), &robot, &info, LogOptions::default())?;
/// let rec = TickRecord { n: 6, ..Default::default() };
/// log.log(&rec)?;
/// let stats = log.finish(Some("{\"ok\":true}"))?;
/// assert_eq!(stats.ticks_logged, 1);
/// # Ok::<(), zfd::LogError>(())
/// ```
pub struct McapLogger {
    state: State,
    /// The `.partial` file being written.
    partial: PathBuf,
    n: usize,
    decimate: u64,
    /// Ticks handed to the writer thread.
    ticks: u64,
    /// Names of the `/tf` child frames.
    tf_names: Vec<String>,
}

/// Where the logger's file is.
enum State {
    /// The writer thread formats and writes what the ring brings.
    Running {
        ring: Arc<Ring>,
        writer: JoinHandle<(Inner, Result<(), LogError>)>,
    },
    /// The writer thread has stopped (an error); the file is to be closed.
    Stopped(Box<Inner>),
    /// The file is closed (or lost with a panicked writer thread).
    Done,
}

/// Records the writer thread's queue holds (about 1.4 kB each): 0.2 s of
/// the 10 kHz loop, so that a chunk's end (the writer waits for its
/// compression) does not stall the loop.
const RING_RECORDS: usize = 2048;

impl std::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLogger")
            .field("ticks_logged", &self.ticks)
            .field("messages", &self.messages_written())
            .finish_non_exhaustive()
    }
}

fn partial_path(path: &Path) -> PathBuf {
    let mut s: OsString = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

impl McapLogger {
    /// Creates `<path>.partial`, writes the schemas, channels, the URDF
    /// (attachment and `/robot_description` message at t = 0), ready for
    /// [`log`](Self::log). `path` itself appears on [`finish`](Self::finish)
    /// (or drop).
    ///
    /// Errors: [`LogError::InvalidOption`] for `decimate == 0`,
    /// [`LogError::Io`] if the file cannot be created (e.g. a missing
    /// directory; reported under `path`, not the `.partial` name),
    /// [`LogError::Mcap`] if writing the header fails.
    pub fn create(
        path: &Path,
        robot: &Robot,
        info: &RunInfo,
        opts: LogOptions,
    ) -> Result<Self, LogError> {
        if opts.decimate == 0 {
            return Err(LogError::InvalidOption("decimate must be >= 1".into()));
        }
        let n = robot.dof();
        if n > MAX_JOINTS {
            return Err(LogError::InvalidOption(format!(
                "robot has {n} joints, the log handles at most {MAX_JOINTS}"
            )));
        }
        let partial = partial_path(path);
        // reported under the caller's path: `<path>.partial` is our detail,
        // and what fails (a missing directory, no permission) is the same
        let file = File::create(&partial).map_err(|source| LogError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mcap_err = |source| LogError::Mcap {
            path: partial.clone(),
            source,
        };
        let wopts = WriteOptions::new()
            .compression(opts.compression.then_some(Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(ZSTD_WORKERS)
            .library(concat!("zfd ", env!("CARGO_PKG_VERSION"), " (mcap-rs)"));
        let mut writer = wopts
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mcap_err)?;

        let base = robot
            .frames()
            .iter()
            .find(|f| f.joint().is_none())
            .map(|f| f.name.clone())
            .unwrap_or_else(|| "base_link".to_string());
        let no_meta = BTreeMap::new();
        let mut channel = |topic: &str, schema: &str, text: String| {
            let sid = writer.add_schema(schema, "jsonschema", text.as_bytes())?;
            writer.add_channel(sid, topic, "json", &no_meta)
        };
        let ch = (|| -> Result<Channels, mcap::McapError> {
            Ok(Channels {
                joint_states: channel(
                    TOPIC_JOINT_STATES,
                    "zfd.JointStates",
                    schema_joint_states(),
                )?,
                joint_estimate: channel(
                    TOPIC_JOINT_ESTIMATE,
                    "zfd.JointEstimate",
                    schema_joint_estimate(),
                )?,
                compensator: channel(TOPIC_COMPENSATOR, "zfd.Compensator", schema_compensator())?,
                motors: channel(TOPIC_MOTORS, "zfd.Motors", schema_motors())?,
                operator: channel(TOPIC_OPERATOR, "zfd.Operator", schema_operator())?,
                tf: channel(
                    TOPIC_TF,
                    "foxglove.FrameTransform",
                    schema_frame_transform(),
                )?,
            })
        })()
        .map_err(mcap_err)?;
        let desc = channel(
            TOPIC_ROBOT_DESCRIPTION,
            "zfd.RobotDescription",
            schema_robot_description(),
        )
        .map_err(mcap_err)?;

        let urdf = robot.to_urdf();
        writer
            .attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: URDF_ATTACHMENT.into(),
                media_type: "application/xml".into(),
                data: Cow::Borrowed(urdf.as_bytes()),
            })
            .map_err(mcap_err)?;
        let mut buf = Vec::with_capacity(urdf.len() + 64);
        buf.extend_from_slice(b"{\"data\":");
        push_json_str(&mut buf, &urdf);
        buf.push(b'}');
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: desc,
                    sequence: 0,
                    log_time: 0,
                    publish_time: 0,
                },
                &buf,
            )
            .map_err(mcap_err)?;
        buf.clear();

        let mut names_json = b",\"name\":[".to_vec();
        for (i, name) in robot.joint_names().iter().enumerate() {
            if i > 0 {
                names_json.push(b',');
            }
            push_json_str(&mut names_json, name);
        }
        names_json.push(b']');

        let tf: Vec<TfFrame> = robot
            .frames()
            .iter()
            .enumerate()
            .skip(n)
            .filter(|(_, f)| f.joint().is_some())
            .map(|(index, f)| {
                let mut middle = b",\"parent_frame_id\":".to_vec();
                push_json_str(&mut middle, &base);
                middle.extend_from_slice(b",\"child_frame_id\":");
                push_json_str(&mut middle, &f.name);
                middle.extend_from_slice(b",\"translation\":{\"x\":");
                TfFrame { index, middle }
            })
            .collect();

        let mut run = BTreeMap::new();
        run.insert("scenario".into(), info.scenario.clone());
        run.insert("mode".into(), info.mode.clone());
        run.insert("seed".into(), info.seed.to_string());
        run.insert("duration_s".into(), fmt_f64(info.duration_s));
        run.insert("options_json".into(), info.options_json.clone());
        run.insert("robot".into(), robot.name().to_string());
        run.insert("dof".into(), n.to_string());
        run.insert("base_frame".into(), base);
        run.insert("decimate".into(), opts.decimate.to_string());
        run.insert("compression".into(), opts.compression.to_string());
        run.insert("zfd_version".into(), env!("CARGO_PKG_VERSION").into());
        run.insert("time_unit".into(), "ns of simulated time".into());

        let tf_names = tf
            .iter()
            .map(|f| robot.frames()[f.index].name.clone())
            .collect();
        let inner = Inner {
            writer,
            partial,
            path: path.to_path_buf(),
            robot: robot.clone(),
            ws: Workspace::new(robot),
            n,
            ch,
            names_json,
            tf,
            buf: Vec::with_capacity(4096),
            seq: 0,
            ticks_logged: 0,
            messages: 1,
            run,
        };
        let ring = Arc::new(Ring::new(RING_RECORDS));
        let queue = Arc::clone(&ring);
        let spawned = std::thread::Builder::new()
            .name("zfd-mcap-writer".into())
            .spawn(move || writer_thread(inner, &queue));
        let writer = match spawned {
            Ok(w) => w,
            Err(source) => {
                return Err(LogError::Io {
                    path: partial_path(path),
                    source,
                })
            }
        };
        Ok(Self {
            state: State::Running { ring, writer },
            partial: partial_path(path),
            n,
            decimate: u64::from(opts.decimate),
            ticks: 0,
            tf_names,
        })
    }

    /// Logs one tick: if `rec.tick % decimate == 0`, hands a copy of `rec`
    /// to the writer thread (which formats and writes all per-tick
    /// channels), else does nothing. Allocates nothing and takes no lock; it
    /// waits only while the writer thread's queue is full.
    ///
    /// Errors: [`LogError::DofMismatch`] if `rec.n` is not the robot's
    /// joint count; a write failure of the writer thread ([`LogError::Mcap`],
    /// [`LogError::Io`]) at the first call after it happened (the logger is
    /// then unusable; drop it to close the file as far as it goes).
    pub fn log(&mut self, rec: &TickRecord) -> Result<(), LogError> {
        let State::Running { ring, writer } = &self.state else {
            return Err(LogError::Finished);
        };
        if !rec.tick.is_multiple_of(self.decimate) {
            return Ok(());
        }
        if rec.n != self.n {
            return Err(LogError::DofMismatch {
                tick: rec.tick,
                expected: self.n,
                found: rec.n,
            });
        }
        if ring.failed() || !ring.push(rec, writer.thread()) {
            return Err(self.stop().err().unwrap_or(LogError::Finished));
        }
        self.ticks += 1;
        Ok(())
    }

    /// Whether [`McapLogger::log`] would keep tick `tick` (decimation), so
    /// a caller can skip assembling the records it would drop.
    pub fn wants(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.decimate)
    }

    /// Messages logged so far on all channels (the `/robot_description`
    /// message included; those of ticks still queued for the writer thread
    /// too).
    pub fn messages_written(&self) -> u64 {
        1 + self.ticks * (5 + self.tf_names.len() as u64)
    }

    /// Ticks logged so far (after decimation; those still queued for the
    /// writer thread included).
    pub fn ticks_logged(&self) -> u64 {
        self.ticks
    }

    /// Names of the link frames published on `/tf` each logged tick (child
    /// frames; the parent is the base link).
    pub fn tf_frames(&self) -> Vec<&str> {
        self.tf_names.iter().map(String::as_str).collect()
    }

    /// Lets the writer thread write everything queued and stop; the file
    /// stays open (`State::Stopped`). Returns the writer's error, if any.
    fn stop(&mut self) -> Result<(), LogError> {
        match std::mem::replace(&mut self.state, State::Done) {
            State::Running { ring, writer } => {
                ring.close(writer.thread());
                match writer.join() {
                    Ok((inner, result)) => {
                        self.state = State::Stopped(Box::new(inner));
                        result
                    }
                    Err(_) => Err(LogError::WriterPanicked {
                        path: self.partial.clone(),
                    }),
                }
            }
            other => {
                self.state = other;
                Ok(())
            }
        }
    }

    /// Waits for the writer thread to write every queued tick, writes the
    /// metadata (`zfd.run` with status `complete`, and `zfd.summary` with key
    /// `json` if `summary_json` is given), finishes the MCAP file, and renames
    /// `<path>.partial` to `path`.
    ///
    /// On error the `.partial` file is left in place (closed as far as it
    /// goes, status `incomplete`, if the error was the writer thread's) and
    /// `path` is not created.
    pub fn finish(mut self, summary_json: Option<&str>) -> Result<LogStats, LogError> {
        if matches!(self.state, State::Done) {
            return Err(LogError::Finished);
        }
        self.stop()?;
        match std::mem::replace(&mut self.state, State::Done) {
            State::Stopped(inner) => inner.close("complete", summary_json),
            _ => Err(LogError::Finished),
        }
    }
}

impl Drop for McapLogger {
    fn drop(&mut self) {
        let _ = self.stop();
        if let State::Stopped(inner) = std::mem::replace(&mut self.state, State::Done) {
            let _ = inner.close("incomplete", None);
        }
    }
}

/// The writer thread: formats and writes each queued record until the queue
/// is closed and empty, or a write fails.
fn writer_thread(mut inner: Inner, ring: &Ring) -> (Inner, Result<(), LogError>) {
    let mut rec = TickRecord::default();
    while ring.pop(&mut rec) {
        if let Err(e) = inner.log(&rec) {
            ring.fail();
            return (inner, Err(e));
        }
    }
    (inner, Ok(()))
}

impl Inner {
    fn mcap_err(&self, source: mcap::McapError) -> LogError {
        LogError::Mcap {
            path: self.partial.clone(),
            source,
        }
    }

    fn log(&mut self, rec: &TickRecord) -> Result<(), LogError> {
        let n = self.n;
        if rec.n != n {
            return Err(LogError::DofMismatch {
                tick: rec.tick,
                expected: n,
                found: rec.n,
            });
        }
        let ns = time_ns(rec.t);
        let header = |channel_id| MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        let mut ts = [0u8; 64];
        let (ts_len, tf_ts_len) = {
            let mut c = SliceWriter::new(&mut ts);
            c.put(b"{\"timestamp\":{\"sec\":");
            c.put_u64(ns / 1_000_000_000);
            c.put(b",\"nsec\":");
            c.put_u64(ns % 1_000_000_000);
            c.put(b"}");
            let tf_len = c.len;
            c.put(b",\"tick\":");
            c.put_u64(rec.tick);
            (c.len, tf_len)
        };
        let ts = &ts[..ts_len];
        let buf = &mut self.buf;
        let w = &mut self.writer;
        let r = rec;
        let mut fmt = zmij::Buffer::new();
        let mut result = Ok(());
        let mut emit = |w: &mut Writer<_>, ch: u16, buf: &Vec<u8>| {
            if result.is_ok() {
                result = w.write_to_known_channel(&header(ch), buf);
            }
        };

        // /joint_states
        buf.clear();
        buf.extend_from_slice(ts);
        buf.extend_from_slice(b",\"t\":");
        push_f64(buf, &mut fmt, r.t);
        buf.extend_from_slice(&self.names_json);
        push_field(buf, &mut fmt, b"position", &r.q[..n]);
        push_field(buf, &mut fmt, b"velocity", &r.qd[..n]);
        push_field(buf, &mut fmt, b"effort", &r.tau_joint[..n]);
        buf.push(b'}');
        emit(w, self.ch.joint_states, buf);

        // /joint_estimate
        buf.clear();
        buf.extend_from_slice(ts);
        push_field(buf, &mut fmt, b"position", &r.q_est[..n]);
        push_field(buf, &mut fmt, b"velocity", &r.qd_est[..n]);
        push_field(buf, &mut fmt, b"acceleration", &r.qdd_est[..n]);
        buf.push(b'}');
        emit(w, self.ch.joint_estimate, buf);

        // /compensator
        let t = &r.terms;
        buf.clear();
        buf.extend_from_slice(ts);
        push_field(buf, &mut fmt, b"gravity", &t.gravity[..n]);
        push_field(buf, &mut fmt, b"coulomb", &t.coulomb[..n]);
        push_field(buf, &mut fmt, b"viscous", &t.viscous[..n]);
        push_field(buf, &mut fmt, b"inertial", &t.inertial[..n]);
        push_field(buf, &mut fmt, b"coriolis", &t.coriolis[..n]);
        push_field(buf, &mut fmt, b"rotor", &t.rotor[..n]);
        push_field(buf, &mut fmt, b"tau_motor_cmd", &r.tau_motor_cmd[..n]);
        buf.extend_from_slice(b",\"safety\":");
        push_u64(buf, u64::from(r.safety));
        buf.push(b'}');
        emit(w, self.ch.compensator, buf);

        // /motors
        buf.clear();
        buf.extend_from_slice(ts);
        push_field(buf, &mut fmt, b"i_d", &r.i_d[..n]);
        push_field(buf, &mut fmt, b"i_q", &r.i_q[..n]);
        push_field(buf, &mut fmt, b"i_d_ref", &r.i_d_ref[..n]);
        push_field(buf, &mut fmt, b"i_q_ref", &r.i_q_ref[..n]);
        push_field(buf, &mut fmt, b"u_d", &r.u_d[..n]);
        push_field(buf, &mut fmt, b"u_q", &r.u_q[..n]);
        buf.push(b'}');
        emit(w, self.ch.motors, buf);

        // /operator
        buf.clear();
        buf.extend_from_slice(ts);
        push_field(buf, &mut fmt, b"tau_operator", &r.tau_operator[..n]);
        push_field(buf, &mut fmt, b"force_operator", &r.force_operator);
        buf.push(b'}');
        emit(w, self.ch.operator, buf);

        // /tf: FrameTransform's timestamp has no "tick"; cut it off.
        let tf_ts = &ts[..tf_ts_len];
        let poses = fk(&self.robot, &mut self.ws, &r.q[..n]).ok();
        for f in &self.tf {
            let (p, quat) = match poses {
                Some(poses) => {
                    let pose = &poses[f.index];
                    (
                        [pose.translation.x, pose.translation.y, pose.translation.z],
                        quaternion(&pose.rotation),
                    )
                }
                None => ([f64::NAN; 3], [f64::NAN; 4]),
            };
            buf.clear();
            buf.extend_from_slice(tf_ts);
            buf.extend_from_slice(&f.middle);
            push_f32(buf, &mut fmt, p[0]);
            buf.extend_from_slice(b",\"y\":");
            push_f32(buf, &mut fmt, p[1]);
            buf.extend_from_slice(b",\"z\":");
            push_f32(buf, &mut fmt, p[2]);
            buf.extend_from_slice(b"},\"rotation\":{\"x\":");
            push_f32(buf, &mut fmt, quat[0]);
            buf.extend_from_slice(b",\"y\":");
            push_f32(buf, &mut fmt, quat[1]);
            buf.extend_from_slice(b",\"z\":");
            push_f32(buf, &mut fmt, quat[2]);
            buf.extend_from_slice(b",\"w\":");
            push_f32(buf, &mut fmt, quat[3]);
            buf.extend_from_slice(b"}}");
            emit(w, self.ch.tf, buf);
        }
        result.map_err(|e| self.mcap_err(e))?;
        self.messages += 5 + self.tf.len() as u64;
        self.seq = self.seq.wrapping_add(1);
        self.ticks_logged += 1;
        Ok(())
    }

    fn close(mut self, status: &str, summary_json: Option<&str>) -> Result<LogStats, LogError> {
        self.run.insert("status".into(), status.into());
        self.run
            .insert("ticks_logged".into(), self.ticks_logged.to_string());
        self.run
            .insert("messages".into(), self.messages.to_string());
        let run = Metadata {
            name: RUN_METADATA.into(),
            metadata: std::mem::take(&mut self.run),
        };
        self.writer
            .write_metadata(&run)
            .map_err(|e| self.mcap_err(e))?;
        if let Some(json) = summary_json {
            let mut metadata = BTreeMap::new();
            metadata.insert("json".to_string(), json.to_string());
            self.writer
                .write_metadata(&Metadata {
                    name: SUMMARY_METADATA.into(),
                    metadata,
                })
                .map_err(|e| self.mcap_err(e))?;
        }
        self.writer.finish().map_err(|e| self.mcap_err(e))?;
        let Inner {
            writer,
            partial,
            path,
            ticks_logged,
            messages,
            ..
        } = self;
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| LogError::Io { path: p, source }
        };
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_err(&partial))?;
        let bytes = file.metadata().map_err(io_err(&partial))?.len();
        drop(file);
        std::fs::rename(&partial, &path).map_err(io_err(&path))?;
        Ok(LogStats {
            path,
            ticks_logged,
            messages,
            bytes,
        })
    }
}

// ---------------------------------------------------------------------------
// JSON output
// ---------------------------------------------------------------------------

/// Simulated time \[s\] to ns, `round(t * 1e9)`, saturating (NaN and
/// negative times give 0).
fn time_ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

fn fmt_f64(x: f64) -> String {
    let mut b = Vec::new();
    push_f64(&mut b, &mut zmij::Buffer::new(), x);
    String::from_utf8(b).unwrap_or_default()
}

#[inline]
fn push_f64(buf: &mut Vec<u8>, fmt: &mut zmij::Buffer, x: f64) {
    if x.is_finite() {
        buf.extend_from_slice(fmt.format_finite(x).as_bytes());
    } else {
        buf.extend_from_slice(b"null");
    }
}

/// A derived display value in single precision (shortest `f32` text, about
/// 7 significant digits): half the text of an `f64`, and cheaper to format.
#[inline]
fn push_f32(buf: &mut Vec<u8>, fmt: &mut zmij::Buffer, x: f64) {
    let x = x as f32;
    if x.is_finite() {
        buf.extend_from_slice(fmt.format_finite(x).as_bytes());
    } else {
        buf.extend_from_slice(b"null");
    }
}

#[inline]
fn push_field(buf: &mut Vec<u8>, fmt: &mut zmij::Buffer, key: &[u8], v: &[f64]) {
    buf.extend_from_slice(b",\"");
    buf.extend_from_slice(key);
    buf.extend_from_slice(b"\":[");
    for (i, &x) in v.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        push_f64(buf, fmt, x);
    }
    buf.push(b']');
}

/// The decimal digits of `v`, written into the end of `tmp`.
#[inline]
fn u64_digits(v: u64, tmp: &mut [u8; 20]) -> &[u8] {
    let mut i = tmp.len();
    let mut v = v;
    loop {
        i -= 1;
        tmp[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    &tmp[i..]
}

#[inline]
fn push_u64(buf: &mut Vec<u8>, v: u64) {
    let mut tmp = [0u8; 20];
    buf.extend_from_slice(u64_digits(v, &mut tmp));
}

/// Writes into a fixed array (for the per-tick timestamp prefix).
struct SliceWriter<'a> {
    out: &'a mut [u8],
    len: usize,
}

impl<'a> SliceWriter<'a> {
    fn new(out: &'a mut [u8]) -> Self {
        Self { out, len: 0 }
    }
    fn put(&mut self, s: &[u8]) {
        self.out[self.len..self.len + s.len()].copy_from_slice(s);
        self.len += s.len();
    }
    fn put_u64(&mut self, v: u64) {
        let mut tmp = [0u8; 20];
        self.put(u64_digits(v, &mut tmp));
    }
}

fn push_json_str(buf: &mut Vec<u8>, s: &str) {
    buf.push(b'"');
    for c in s.chars() {
        match c {
            '"' => buf.extend_from_slice(b"\\\""),
            '\\' => buf.extend_from_slice(b"\\\\"),
            '\n' => buf.extend_from_slice(b"\\n"),
            '\r' => buf.extend_from_slice(b"\\r"),
            '\t' => buf.extend_from_slice(b"\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(buf, "\\u{:04x}", c as u32);
            }
            c => {
                let mut tmp = [0u8; 4];
                buf.extend_from_slice(c.encode_utf8(&mut tmp).as_bytes());
            }
        }
    }
    buf.push(b'"');
}

/// Unit quaternion `[x, y, z, w]` (`w >= 0`) of a rotation matrix
/// (Shepperd's branch on the largest diagonal term).
fn quaternion(m: &Matrix3<f64>) -> [f64; 4] {
    let (m00, m01, m02) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (m10, m11, m12) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (m20, m21, m22) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    let tr = m00 + m11 + m22;
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    } else if m00 > m11 && m00 > m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    } else if m11 > m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    };
    let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let k = if q[3] < 0.0 { -1.0 / norm } else { 1.0 / norm };
    [q[0] * k, q[1] * k, q[2] * k, q[3] * k]
}

// ---------------------------------------------------------------------------
// JSON Schemas
// ---------------------------------------------------------------------------

fn time_schema(description: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

fn number_array(description: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "array",
        "description": description,
        "items": {"type": ["number", "null"]}
    })
}

/// A per-tick message schema: timestamp, tick, then the given fields.
fn tick_schema(
    title: &str,
    description: &str,
    arrays: &[(&str, &str)],
    extra: &[(&str, serde_json::Value)],
) -> String {
    let mut props = serde_json::Map::new();
    props.insert(
        "timestamp".into(),
        time_schema("Simulated time of the tick"),
    );
    props.insert(
        "tick".into(),
        serde_json::json!({"type": "integer", "minimum": 0, "description": "Control tick index from 0"}),
    );
    let mut required: Vec<&str> = vec!["timestamp", "tick"];
    for (k, v) in extra {
        props.insert((*k).into(), v.clone());
        required.push(k);
    }
    for (k, d) in arrays {
        props.insert((*k).into(), number_array(d));
        required.push(k);
    }
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": required,
    })
    .to_string()
}

fn schema_joint_states() -> String {
    tick_schema(
        "zfd.JointStates",
        "True joint states of the simulated arm (sensor_msgs/JointState style)",
        &[
            ("position", "True joint positions [rad]"),
            ("velocity", "True joint velocities [rad/s]"),
            (
                "effort",
                "Joint torque the motors deliver through the gears [N*m]",
            ),
        ],
        &[
            (
                "t",
                serde_json::json!({"type": ["number", "null"], "description": "Simulated time [s]"}),
            ),
            (
                "name",
                serde_json::json!({"type": "array", "items": {"type": "string"}, "description": "Joint names"}),
            ),
        ],
    )
}

fn schema_joint_estimate() -> String {
    tick_schema(
        "zfd.JointEstimate",
        "The controller's joint-state estimate from the encoders",
        &[
            ("position", "Estimated joint positions [rad]"),
            ("velocity", "Estimated joint velocities [rad/s]"),
            ("acceleration", "Estimated joint accelerations [rad/s^2]"),
        ],
        &[],
    )
}

fn schema_compensator() -> String {
    tick_schema(
        "zfd.Compensator",
        "Zero-force-drag compensator terms (joint side, gains applied) and the motor command",
        &[
            ("gravity", "Gravity term [N*m]"),
            ("coulomb", "Coulomb (and Stribeck) friction term [N*m]"),
            ("viscous", "Viscous friction term [N*m]"),
            ("inertial", "Inertial term H qdd [N*m]"),
            ("coriolis", "Coriolis and centrifugal term C qd [N*m]"),
            ("rotor", "Rotor inertia term Jm r^2 qdd [N*m]"),
            (
                "tau_motor_cmd",
                "Motor torque requested after safety and saturation [N*m, motor side]",
            ),
        ],
        &[(
            "safety",
            serde_json::json!({"type": "integer", "minimum": 0, "description": "Safety state bits of the tick"}),
        )],
    )
}

fn schema_motors() -> String {
    tick_schema(
        "zfd.Motors",
        "PMSM dq currents, references and voltages per joint",
        &[
            ("i_d", "d-axis currents [A]"),
            ("i_q", "q-axis currents [A]"),
            ("i_d_ref", "d-axis current references [A]"),
            ("i_q_ref", "q-axis current references [A]"),
            ("u_d", "Commanded d-axis voltages [V]"),
            ("u_q", "Commanded q-axis voltages [V]"),
        ],
        &[],
    )
}

fn schema_operator() -> String {
    tick_schema(
        "zfd.Operator",
        "What the operator's hand applies",
        &[
            ("tau_operator", "Operator torque, joint side [N*m]"),
            (
                "force_operator",
                "Operator force at the flange, base frame, x y z [N]",
            ),
        ],
        &[],
    )
}

fn schema_robot_description() -> String {
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "zfd.RobotDescription",
        "description": "The robot's URDF (std_msgs/String style)",
        "type": "object",
        "properties": {"data": {"type": "string", "description": "URDF text"}},
        "required": ["data"],
    })
    .to_string()
}

fn schema_frame_transform() -> String {
    let number = |d: &str| serde_json::json!({"type": "number", "description": d});
    serde_json::json!({
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "$comment": "Foxglove schema foxglove.FrameTransform",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of transform"),
            "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
            "child_frame_id": {"type": "string", "description": "Name of the child frame"},
            "translation": {
                "title": "foxglove.Vector3",
                "description": "Translation component of the transform",
                "type": "object",
                "properties": {
                    "x": number("x coordinate length"),
                    "y": number("y coordinate length"),
                    "z": number("z coordinate length")
                }
            },
            "rotation": {
                "title": "foxglove.Quaternion",
                "description": "Rotation component of the transform",
                "type": "object",
                "properties": {
                    "x": number("x value"),
                    "y": number("y value"),
                    "z": number("z value"),
                    "w": number("w value")
                }
            }
        }
    })
    .to_string()
}

// ---------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------

/// A log read back by [`read_log`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoggedRun {
    /// Joint names (from `/joint_states`).
    pub joint_names: Vec<String>,
    /// One record per logged tick, in file order, rebuilt from the
    /// per-tick channels. Every logged field comes back exactly; NaN and
    /// infinities come back as NaN; entries past `n` are zero.
    pub records: Vec<TickRecord>,
    /// The `zfd.run` metadata (empty if absent).
    pub run: BTreeMap<String, String>,
    /// The `zfd.summary` metadata's `json` value, if present.
    pub summary_json: Option<String>,
    /// The `robot.urdf` attachment, if present.
    pub urdf: Option<String>,
}

/// Reads a log written by [`McapLogger`] (a finished file, or one closed by
/// the logger's drop).
///
/// Errors: [`LogError::Io`] if the file cannot be read, [`LogError::Mcap`]
/// if it is not a valid MCAP file, [`LogError::MissingChannel`] if it has no
/// `/joint_states` channel, [`LogError::Malformed`] if a message is not the
/// JSON expected.
pub fn read_log(path: &Path) -> Result<LoggedRun, LogError> {
    let data = std::fs::read(path).map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mcap_err = |source| LogError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let malformed = |reason: String| LogError::Malformed {
        path: path.to_path_buf(),
        reason,
    };
    let mut out = LoggedRun::default();
    let mut topics = std::collections::BTreeSet::new();
    for rec in mcap::read::LinearReader::new(&data).map_err(mcap_err)? {
        match rec.map_err(mcap_err)? {
            mcap::records::Record::Metadata(m) if m.name == RUN_METADATA => out.run = m.metadata,
            mcap::records::Record::Metadata(mut m) if m.name == SUMMARY_METADATA => {
                out.summary_json = m.metadata.remove("json");
            }
            mcap::records::Record::Attachment { header, data, .. }
                if header.name == URDF_ATTACHMENT =>
            {
                out.urdf = Some(String::from_utf8_lossy(&data).into_owned());
            }
            mcap::records::Record::Channel(c) => {
                topics.insert(c.topic);
            }
            _ => {}
        }
    }
    if !topics.contains(TOPIC_JOINT_STATES) {
        return Err(LogError::MissingChannel {
            path: path.to_path_buf(),
            topic: TOPIC_JOINT_STATES.into(),
        });
    }
    let mut index: HashMap<u64, usize> = HashMap::new();
    for msg in mcap::MessageStream::new(&data).map_err(mcap_err)? {
        let msg = msg.map_err(mcap_err)?;
        let topic = msg.channel.topic.as_str();
        if topic == TOPIC_TF || topic == TOPIC_ROBOT_DESCRIPTION {
            continue;
        }
        let text = std::str::from_utf8(&msg.data)
            .map_err(|e| malformed(format!("{topic}: message is not UTF-8: {e}")))?;
        let v = Json::parse(text).map_err(|e| malformed(format!("{topic}: {e}")))?;
        let ctx = |e: String| malformed(format!("{topic} (sequence {}): {e}", msg.sequence));
        let tick = v
            .get("tick")
            .and_then(Json::as_u64)
            .ok_or_else(|| ctx("no integer \"tick\"".into()))?;
        let slot = *index.entry(tick).or_insert_with(|| {
            out.records.push(TickRecord {
                tick,
                ..Default::default()
            });
            out.records.len() - 1
        });
        let r = &mut out.records[slot];
        let arr = |key: &str, dst: &mut JointArray| -> Result<usize, LogError> {
            v.get(key)
                .ok_or_else(|| ctx(format!("no field \"{key}\"")))?
                .floats_into(dst)
                .map_err(|e| ctx(format!("\"{key}\": {e}")))
        };
        match topic {
            TOPIC_JOINT_STATES => {
                r.n = arr("position", &mut r.q)?;
                arr("velocity", &mut r.qd)?;
                arr("effort", &mut r.tau_joint)?;
                r.t = v
                    .get("t")
                    .and_then(Json::as_f64)
                    .ok_or_else(|| ctx("no number \"t\"".into()))?;
                if out.joint_names.is_empty() {
                    if let Some(Json::Arr(names)) = v.get("name") {
                        out.joint_names = names
                            .iter()
                            .map(|n| match n {
                                Json::Str(s) => s.to_string(),
                                _ => String::new(),
                            })
                            .collect();
                    }
                }
            }
            TOPIC_JOINT_ESTIMATE => {
                arr("position", &mut r.q_est)?;
                arr("velocity", &mut r.qd_est)?;
                arr("acceleration", &mut r.qdd_est)?;
            }
            TOPIC_COMPENSATOR => {
                let t = &mut r.terms;
                arr("gravity", &mut t.gravity)?;
                arr("coulomb", &mut t.coulomb)?;
                arr("viscous", &mut t.viscous)?;
                arr("inertial", &mut t.inertial)?;
                arr("coriolis", &mut t.coriolis)?;
                arr("rotor", &mut t.rotor)?;
                arr("tau_motor_cmd", &mut r.tau_motor_cmd)?;
                r.safety = v
                    .get("safety")
                    .and_then(Json::as_u64)
                    .and_then(|s| u32::try_from(s).ok())
                    .ok_or_else(|| ctx("no u32 \"safety\"".into()))?;
            }
            TOPIC_MOTORS => {
                arr("i_d", &mut r.i_d)?;
                arr("i_q", &mut r.i_q)?;
                arr("i_d_ref", &mut r.i_d_ref)?;
                arr("i_q_ref", &mut r.i_q_ref)?;
                arr("u_d", &mut r.u_d)?;
                arr("u_q", &mut r.u_q)?;
            }
            TOPIC_OPERATOR => {
                arr("tau_operator", &mut r.tau_operator)?;
                let mut f = [0.0; MAX_JOINTS];
                if arr("force_operator", &mut f)? != 3 {
                    return Err(ctx("\"force_operator\" must have 3 entries".into()));
                }
                r.force_operator.copy_from_slice(&f[..3]);
            }
            _ => {}
        }
    }
    Ok(out)
}

/// A parsed JSON value (numbers kept as text, parsed exactly on demand).
#[derive(Debug)]
enum Json<'a> {
    Null,
    Bool(#[allow(dead_code)] bool),
    Num(&'a str),
    Str(Cow<'a, str>),
    Arr(Vec<Json<'a>>),
    Obj(Vec<(Cow<'a, str>, Json<'a>)>),
}

impl<'a> Json<'a> {
    fn parse(text: &'a str) -> Result<Self, String> {
        let mut p = JsonParser {
            s: text.as_bytes(),
            text,
            i: 0,
        };
        let v = p.value(0)?;
        p.ws();
        if p.i != p.s.len() {
            return Err(format!("trailing characters at byte {}", p.i));
        }
        Ok(v)
    }

    fn get(&self, key: &str) -> Option<&Json<'a>> {
        match self {
            Json::Obj(fields) => fields.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    fn as_u64(&self) -> Option<u64> {
        match self {
            Json::Num(s) => s.parse().ok(),
            _ => None,
        }
    }

    /// A number (exact), or NaN for `null`.
    fn as_f64(&self) -> Option<f64> {
        match self {
            Json::Num(s) => s.parse().ok(),
            Json::Null => Some(f64::NAN),
            _ => None,
        }
    }

    /// An array of numbers or nulls into `dst`; returns its length.
    fn floats_into(&self, dst: &mut JointArray) -> Result<usize, String> {
        let Json::Arr(items) = self else {
            return Err("not an array".into());
        };
        if items.len() > dst.len() {
            return Err(format!("{} entries, at most {}", items.len(), dst.len()));
        }
        for (d, item) in dst.iter_mut().zip(items) {
            *d = item.as_f64().ok_or("not a number")?;
        }
        Ok(items.len())
    }
}

struct JsonParser<'a> {
    s: &'a [u8],
    text: &'a str,
    i: usize,
}

impl<'a> JsonParser<'a> {
    fn ws(&mut self) {
        while self.i < self.s.len() && matches!(self.s[self.i], b' ' | b'\t' | b'\n' | b'\r') {
            self.i += 1;
        }
    }

    fn err<T>(&self, what: &str) -> Result<T, String> {
        Err(format!("{what} at byte {}", self.i))
    }

    fn lit(&mut self, word: &str, v: Json<'a>) -> Result<Json<'a>, String> {
        if self.s[self.i..].starts_with(word.as_bytes()) {
            self.i += word.len();
            Ok(v)
        } else {
            self.err("invalid literal")
        }
    }

    fn value(&mut self, depth: usize) -> Result<Json<'a>, String> {
        if depth > 64 {
            return self.err("nesting too deep");
        }
        self.ws();
        match self.s.get(self.i) {
            None => self.err("unexpected end"),
            Some(b'n') => self.lit("null", Json::Null),
            Some(b't') => self.lit("true", Json::Bool(true)),
            Some(b'f') => self.lit("false", Json::Bool(false)),
            Some(b'"') => Ok(Json::Str(self.string()?)),
            Some(b'[') => {
                self.i += 1;
                let mut items = Vec::new();
                self.ws();
                if self.s.get(self.i) == Some(&b']') {
                    self.i += 1;
                    return Ok(Json::Arr(items));
                }
                loop {
                    items.push(self.value(depth + 1)?);
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(b']') => {
                            self.i += 1;
                            return Ok(Json::Arr(items));
                        }
                        _ => return self.err("expected ',' or ']'"),
                    }
                }
            }
            Some(b'{') => {
                self.i += 1;
                let mut fields = Vec::new();
                self.ws();
                if self.s.get(self.i) == Some(&b'}') {
                    self.i += 1;
                    return Ok(Json::Obj(fields));
                }
                loop {
                    self.ws();
                    if self.s.get(self.i) != Some(&b'"') {
                        return self.err("expected a key");
                    }
                    let k = self.string()?;
                    self.ws();
                    if self.s.get(self.i) != Some(&b':') {
                        return self.err("expected ':'");
                    }
                    self.i += 1;
                    let v = self.value(depth + 1)?;
                    fields.push((k, v));
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {
                            self.i += 1;
                            return Ok(Json::Obj(fields));
                        }
                        _ => return self.err("expected ',' or '}'"),
                    }
                }
            }
            Some(c) if *c == b'-' || c.is_ascii_digit() => {
                let start = self.i;
                while self.i < self.s.len()
                    && matches!(
                        self.s[self.i],
                        b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E'
                    )
                {
                    self.i += 1;
                }
                let num = &self.text[start..self.i];
                if num.parse::<f64>().is_err() {
                    return self.err("invalid number");
                }
                Ok(Json::Num(num))
            }
            Some(_) => self.err("unexpected character"),
        }
    }

    fn string(&mut self) -> Result<Cow<'a, str>, String> {
        self.i += 1; // opening quote
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i] != b'"' && self.s[self.i] != b'\\' {
            self.i += 1;
        }
        if self.s.get(self.i) == Some(&b'"') {
            self.i += 1;
            return Ok(Cow::Borrowed(&self.text[start..self.i - 1]));
        }
        let mut out = String::from(&self.text[start..self.i]);
        loop {
            match self.s.get(self.i) {
                None => return self.err("unterminated string"),
                Some(b'"') => {
                    self.i += 1;
                    return Ok(Cow::Owned(out));
                }
                Some(b'\\') => {
                    let e = self.s.get(self.i + 1).copied();
                    self.i += 2;
                    match e {
                        Some(b'"') => out.push('"'),
                        Some(b'\\') => out.push('\\'),
                        Some(b'/') => out.push('/'),
                        Some(b'b') => out.push('\u{8}'),
                        Some(b'f') => out.push('\u{c}'),
                        Some(b'n') => out.push('\n'),
                        Some(b'r') => out.push('\r'),
                        Some(b't') => out.push('\t'),
                        Some(b'u') => {
                            let hex = self
                                .text
                                .get(self.i..self.i + 4)
                                .and_then(|h| u32::from_str_radix(h, 16).ok());
                            let Some(code) = hex else {
                                return self.err("bad \\u escape");
                            };
                            self.i += 4;
                            // Surrogate pairs are not produced by the logger;
                            // decode what is valid, replace the rest.
                            out.push(char::from_u32(code).unwrap_or('\u{fffd}'));
                        }
                        _ => return self.err("bad escape"),
                    }
                }
                Some(_) => {
                    let rest = &self.text[self.i..];
                    let end = rest.find(['"', '\\']).unwrap_or(rest.len());
                    out.push_str(&rest[..end]);
                    self.i += end;
                }
            }
        }
    }
}
