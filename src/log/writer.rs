//! The logger: [`McapLogger`] and its writer thread, from the `.partial`
//! file's creation (header, channels, URDF) to its metadata, end and
//! rename. What the messages hold is `schema`'s.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};
use zfd_core::{fk, Robot, Workspace};

use super::schema::{encode_robot_description, Channels, TickEncoder};
use super::URDF_ATTACHMENT;
use super::{LogError, LogOptions, LogStats, RunInfo, RUN_METADATA, SUMMARY_METADATA};
use crate::log_ring::{ring, Consumer, Producer};
use zfd_control::{TickRecord, MAX_JOINTS};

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

/// The writer thread's side of the logger: the MCAP writer and what it
/// needs to turn records into messages.
struct Inner {
    writer: Writer<BufWriter<File>>,
    partial: PathBuf,
    path: PathBuf,
    robot: Robot,
    ws: Workspace,
    n: usize,
    enc: TickEncoder,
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
/// as metadata. [`read_log`](super::read_log) reads such a file back into [`TickRecord`]s.
///
/// # Topics
///
/// | topic | schema | content (per joint unless stated) |
/// | --- | --- | --- |
/// | `/joint_states` | `zfd.JointStates` | `name`, true `position` \[rad\], `velocity` \[rad/s\], `effort` = `tau_joint` \[N*m\]; plus `tick` and `t` \[s\] |
/// | `/joint_estimate` | `zfd.JointEstimate` | `position` = `q_est` \[rad\], `velocity` = `qd_est` \[rad/s\], `acceleration` = `qdd_est` \[rad/s^2\], `external_torque` = `tau_ext_est` (the momentum observer) \[N*m\] |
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
/// * Metadata `zfd.run`: the [`RunInfo`] fields, `status` (`complete`,
///   `interrupted` from [`McapLogger::finish_interrupted`], or
///   `incomplete` when the logger was dropped without [`McapLogger::finish`]),
///   the robot, the decimation and the counts.
/// * Metadata `zfd.summary` (key `json`), when [`McapLogger::finish`] is given
///   a summary.
///
/// # Conventions
///
/// The messages are written by serde_json, whose floats are `zmij`'s
/// (shortest text that parses back to the same `f64`, e.g. `0.1`, `-0.0`,
/// `1e-7`, `1.5e+300`), so a finite value reads back exactly; NaN and
/// infinities are written as JSON `null` and read back as NaN. The `/tf` poses are derived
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
        ring: Producer,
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
    /// Errors: [`LogError::ZeroDecimate`] for `decimate == 0`, [`LogError::TooManyJoints`],
    /// [`LogError::Io`] if the file cannot be created (e.g. a missing
    /// directory; reported under `path`, not the `.partial` name),
    /// [`LogError::Mcap`] if writing the header fails.
    pub fn create(
        path: &Path,
        robot: &Robot,
        info: &RunInfo,
        opts: LogOptions,
    ) -> Result<Self, LogError> {
        check_options(robot, opts)?;
        let n = robot.dof();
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
        let mut writer = open_mcap(file, opts).map_err(mcap_err)?;
        let (ch, desc) = Channels::add(&mut writer).map_err(mcap_err)?;
        write_robot(&mut writer, robot, desc).map_err(mcap_err)?;
        let enc = TickEncoder::new(ch, robot);
        let run = run_metadata(info, robot, opts, enc.base());
        let tf_names = enc.tf_names();
        let inner = Inner {
            writer,
            partial,
            path: path.to_path_buf(),
            robot: robot.clone(),
            ws: Workspace::new(robot),
            n,
            enc,
            seq: 0,
            ticks_logged: 0,
            messages: 1,
            run,
        };
        let (ring, queue) = ring(RING_RECORDS);
        let spawned = std::thread::Builder::new()
            .name("zfd-mcap-writer".into())
            .spawn(move || writer_thread(inner, queue));
        let writer = spawned.map_err(|source| LogError::Io {
            path: partial_path(path),
            source,
        })?;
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
        let State::Running { ring, writer } = &mut self.state else {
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
    pub fn finish(self, summary_json: Option<&str>) -> Result<LogStats, LogError> {
        self.finish_as("complete", summary_json)
    }

    /// [`finish`](Self::finish) for a run stopped early (Ctrl-C): the
    /// same, with `zfd.run`'s status `interrupted`.
    pub fn finish_interrupted(self, summary_json: Option<&str>) -> Result<LogStats, LogError> {
        self.finish_as("interrupted", summary_json)
    }

    fn finish_as(mut self, status: &str, summary_json: Option<&str>) -> Result<LogStats, LogError> {
        if matches!(self.state, State::Done) {
            return Err(LogError::Finished);
        }
        self.stop()?;
        match std::mem::replace(&mut self.state, State::Done) {
            State::Stopped(inner) => inner.close(status, summary_json),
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
fn writer_thread(mut inner: Inner, mut ring: Consumer) -> (Inner, Result<(), LogError>) {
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
        let sequence = self.seq;
        let w = &mut self.writer;
        let emit = |channel_id, msg: &[u8]| {
            let header = MessageHeader {
                channel_id,
                sequence,
                log_time: ns,
                publish_time: ns,
            };
            w.write_to_known_channel(&header, msg)
        };
        let poses = fk(&self.robot, &mut self.ws, &rec.q[..n]).ok();
        let result = self.enc.encode(rec, ns, poses, emit);
        result.map_err(|e| self.mcap_err(e))?;
        self.messages += self.enc.messages_per_tick();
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

/// `decimate >= 1`, and a robot the records can hold.
fn check_options(robot: &Robot, opts: LogOptions) -> Result<(), LogError> {
    if opts.decimate == 0 {
        return Err(LogError::ZeroDecimate);
    }
    let n = robot.dof();
    if n > MAX_JOINTS {
        return Err(LogError::TooManyJoints {
            found: n,
            max: MAX_JOINTS,
        });
    }
    Ok(())
}

/// The MCAP writer on `file`: header written, chunks as set above.
fn open_mcap(file: File, opts: LogOptions) -> Result<Writer<BufWriter<File>>, McapError> {
    WriteOptions::new()
        .compression(opts.compression.then_some(Compression::Zstd))
        .chunk_size(Some(CHUNK_SIZE))
        .compression_level(ZSTD_LEVEL)
        .compression_threads(ZSTD_WORKERS)
        .library(concat!("zfd ", env!("CARGO_PKG_VERSION"), " (mcap-rs)"))
        .create(BufWriter::with_capacity(1 << 16, file))
}

/// The URDF: attachment `robot.urdf`, and the one message of
/// `/robot_description` (channel `desc`) at t = 0.
fn write_robot(
    writer: &mut Writer<BufWriter<File>>,
    robot: &Robot,
    desc: u16,
) -> Result<(), McapError> {
    let urdf = robot.to_urdf();
    writer.attach(&Attachment {
        log_time: 0,
        create_time: 0,
        name: URDF_ATTACHMENT.into(),
        media_type: "application/xml".into(),
        data: Cow::Borrowed(urdf.as_bytes()),
    })?;
    let mut buf = Vec::with_capacity(urdf.len() + 64);
    encode_robot_description(&mut buf, &urdf)?;
    writer.write_to_known_channel(
        &MessageHeader {
            channel_id: desc,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        &buf,
    )
}

/// The `zfd.run` metadata known at creation (the counts and `status` are
/// added at the end).
fn run_metadata(
    info: &RunInfo,
    robot: &Robot,
    opts: LogOptions,
    base: &str,
) -> BTreeMap<String, String> {
    let mut run = BTreeMap::new();
    run.insert("scenario".into(), info.scenario.clone());
    run.insert("mode".into(), info.mode.clone());
    run.insert("seed".into(), info.seed.to_string());
    // JSON number text: zmij's shortest, `null` if not finite
    let duration = serde_json::to_string(&info.duration_s).unwrap_or_default();
    run.insert("duration_s".into(), duration);
    run.insert("options_json".into(), info.options_json.clone());
    run.insert("robot".into(), robot.name().to_string());
    run.insert("dof".into(), robot.dof().to_string());
    run.insert("base_frame".into(), base.to_string());
    run.insert("decimate".into(), opts.decimate.to_string());
    run.insert("compression".into(), opts.compression.to_string());
    run.insert("zfd_version".into(), env!("CARGO_PKG_VERSION").into());
    run.insert("time_unit".into(), "ns of simulated time".into());
    run
}

/// Simulated time \[s\] to ns, `round(t * 1e9)`, saturating (NaN and
/// negative times give 0).
fn time_ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}
