//! The logger: [`McapLogger`] and its writer thread, which encodes each
//! queued tick and hands the messages to the log's file (`file`) and to the
//! live view (`live`). What the messages hold is `encode`'s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

#[cfg(feature = "live")]
use std::sync::Arc;

use zfd_core::{fk, Robot, Workspace};

use super::encode::{robot_description, TickEncoder};
use super::file::{partial_path, FileOut};
#[cfg(feature = "live")]
use super::live::{LiveChannel, LiveServer};
use super::schema::{channel_specs, ChannelSpec, Kind};
use super::{LogError, LogOptions, LogStats, RunInfo, WhenFull};
use crate::log_ring::{ring, Consumer, Producer, Pushed};
use zfd_control::{TickRecord, MAX_JOINTS};

/// The writer thread's side of the logger: where the messages go (the
/// file, the live view, or both) and what it needs to turn records into
/// messages.
struct Inner {
    file: Option<FileOut>,
    #[cfg(feature = "live")]
    live: Option<Arc<LiveServer>>,
    robot: Robot,
    ws: Workspace,
    n: usize,
    enc: TickEncoder,
    /// Log time of simulated time 0 \[ns since the Unix epoch\].
    start_ns: u64,
    /// The last record's tick and simulated time (the tick period, for
    /// readers of ticks that carry no tick: `/joint_states`).
    last: (u64, f64),
    ticks_logged: u64,
    messages: u64,
    run: BTreeMap<String, String>,
}

/// Writes an MCAP log of [`TickRecord`]s, readable by Foxglove as it is.
///
/// [`McapLogger`] turns the [`TickRecord`]s of the control loop into an
/// [MCAP](https://mcap.dev) file in Foxglove's own schemas, protobuf-encoded
/// by default (each schema a `FileDescriptorSet`, as MCAP's protobuf profile
/// asks; [`LogFormat::Json`](super::LogFormat::Json) writes the same fields as JSON with JSON
/// Schemas), lz4-compressed chunks by default, the robot's URDF attached,
/// and the run's description as metadata. [`read_log`](super::read_log)
/// reads such a file back into [`TickRecord`]s. The `.proto` files are in the
/// repository's `proto/`; their Rust types are [`crate::proto`].
///
/// # Topics
///
/// | topic | schema | rate | content (per joint unless stated) |
/// | --- | --- | --- | --- |
/// | `/joint_states` | `foxglove.JointStates` | `decimate` | `name`, true `position` \[rad\], `velocity` \[rad/s\], `effort` = `tau_joint` \[N*m\] (`acceleration` absent) |
/// | `/joint_estimate` | `zfd.JointEstimate` | `diag_decimate` | `position` = `q_est`, `velocity` = `qd_est`, `acceleration` = `qdd_est`, `external_torque` = `tau_ext_est` |
/// | `/compensator` | `zfd.Compensator` | `diag_decimate` | `t` \[s\], `gravity`, `coulomb`, `viscous`, `inertial`, `coriolis`, `rotor` \[N*m, joint side\], `tau_motor_cmd` \[N*m, motor side\], `safety` (bits) |
/// | `/motors` | `zfd.Motors` | `diag_decimate` | `i_d`, `i_q`, `i_d_ref`, `i_q_ref` \[A\], `u_d`, `u_q` \[V\] |
/// | `/operator` | `zfd.Operator` | `diag_decimate` | `tau_operator` \[N*m\], `force_operator` (3, base frame) \[N\] |
/// | `/tf` | `foxglove.FrameTransforms` | `tf_decimate` | one transform per joint of the attached URDF (fixed joints included): parent link to child link ([`McapLogger::tf_pairs`]) |
/// | `/robot_description` | `foxglove.RobotDescription` | once | `format: urdf`, `data`: the URDF |
///
/// A channel logs the ticks with `tick % its decimation == 0`
/// ([`LogOptions`]); a decimation of 0 leaves it out. zfd's own messages
/// carry `timestamp` and `tick`.
///
/// # Time
///
/// A message's log time, publish time and `timestamp` are the run's start
/// ([`LogOptions::start_ns`], by default the wall clock at
/// [`create`](Self::create)) plus the tick's simulated time in ns,
/// `round(t * 1e9)`. Each channel numbers its messages from 0 (wrapping at
/// `u32`). With a fixed start, the same records give the same bytes.
///
/// # Other records
///
/// * Attachment `robot.urdf` (media type `application/xml`): the URDF.
/// * Metadata `zfd.run`, written at the start with status `running` and
///   again at the end (readers take the last): the [`RunInfo`] fields, `status` (`complete`,
///   `interrupted` from [`McapLogger::finish_interrupted`], or
///   `incomplete` when the logger was dropped without [`McapLogger::finish`]),
///   the robot, the rates, the format and compression, `log_start_ns` and
///   the counts.
/// * Metadata `zfd.summary` (key `json`), when [`McapLogger::finish`] is given
///   a summary.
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
/// and returns; when the queue is full it drops the tick and counts it
/// ([`McapLogger::dropped`], the metadata's `dropped_ticks`), or with
/// [`WhenFull::Wait`] waits for room. A writer thread, started by [`create`](Self::create), takes
/// the records in order, computes the `/tf` poses when `/tf` is due, encodes
/// the messages (prost) and hands them to the file's MCAP writer (zfd's
/// own, faster than the `mcap` crate's here), which lays each chunk out in
/// one buffer and compresses it at its end in one call (lz4 on that thread;
/// zstd on one more thread of its own). The output depends only on the
/// records and the start, never on the timing of the threads. With every
/// channel at every tick, the writer thread takes about 5.6 us per tick on
/// the project's machine (`log/record_all_channels/paper-arm`; 3.9 us
/// uncompressed), against the loop's 3-4 us tick:
/// `loop/tick_logging/paper-arm` is about 1.8 times `loop/tick/paper-arm`,
/// writer-bound. See docs/logs.md for sizes and why.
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
    /// The `.partial` file being written (empty without a file).
    partial: PathBuf,
    /// The live view, if any (the writer thread sends to it).
    #[cfg(feature = "live")]
    live: Option<Arc<LiveServer>>,
    n: usize,
    /// Each per-tick channel's decimation (`/robot_description` left out).
    every: Vec<u64>,
    /// Ticks handed to the writer thread.
    ticks: u64,
    /// Messages of those ticks, `/robot_description`'s included.
    messages: u64,
    /// Ticks dropped on a full queue ([`WhenFull::Drop`]).
    dropped: u64,
    when_full: WhenFull,
    /// The (parent, child) frames of `/tf`.
    tf_pairs: Vec<(String, String)>,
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
        Self::open(Some(path), None, robot, info, opts)
    }

    /// Like [`create`](Self::create), and serves the messages live as well
    /// (the live view, [`live`](Self::live)): a Foxglove WebSocket server
    /// on `live` (`HOST:PORT`, port 0 for a free one) with the log's
    /// channels, started before the file is created, so that a bad address
    /// or a port in use ([`LogError::Live`]) leaves no file. Without `path`
    /// no file is written: the writer thread encodes the messages for the
    /// live view only (and [`LogStats::path`] is `None`).
    #[cfg(feature = "live")]
    pub fn create_live(
        path: Option<&Path>,
        live: &str,
        robot: &Robot,
        info: &RunInfo,
        opts: LogOptions,
    ) -> Result<Self, LogError> {
        Self::open(path, Some(live), robot, info, opts)
    }

    /// The live view of a logger from [`create_live`](Self::create_live).
    #[cfg(feature = "live")]
    pub fn live(&self) -> Option<&LiveServer> {
        self.live.as_deref()
    }

    /// [`create`](Self::create) and [`create_live`](Self::create_live).
    fn open(
        path: Option<&Path>,
        #[cfg_attr(not(feature = "live"), allow(unused_variables))] live: Option<&str>,
        robot: &Robot,
        info: &RunInfo,
        opts: LogOptions,
    ) -> Result<Self, LogError> {
        check_options(robot, opts)?;
        let n = robot.dof();
        let specs = channel_specs(opts.format, |k| channel_decimate(opts, k));
        let urdf = robot.to_urdf();
        let description = robot_description(&urdf, opts.format);
        let start_ns = opts.start_ns.unwrap_or_else(wall_clock_ns);
        // the live view first: its errors leave no file behind
        #[cfg(feature = "live")]
        let live = match live {
            Some(addr) => Some(Arc::new(start_live(addr, &specs, &description, start_ns)?)),
            None => None,
        };
        let run = run_metadata(info, robot, opts, start_ns, &specs);
        // the run's description up front too (status `running`; the one
        // written at the end has the final status and counts), so that a
        // file cut short by a crash still has it after `zfd log recover`
        let mut running = run.clone();
        running.insert("status".into(), "running".into());
        let file = match path {
            Some(p) => Some(FileOut::create(
                p,
                opts,
                &specs,
                &urdf,
                &description,
                start_ns,
                running,
            )?),
            None => None,
        };
        let partial = path.map(partial_path).unwrap_or_default();
        let every: Vec<u64> = specs
            .iter()
            .filter(|c| c.kind != Kind::RobotDescription)
            .map(|c| c.decimate)
            .collect();
        let enc = TickEncoder::new(specs, robot, opts.format);
        let tf_pairs = enc.tf_pairs();
        let inner = Inner {
            file,
            #[cfg(feature = "live")]
            live: live.clone(),
            robot: robot.clone(),
            ws: Workspace::new(robot),
            n,
            enc,
            start_ns,
            last: (0, 0.0),
            ticks_logged: 0,
            messages: 1,
            run,
        };
        let (ring, queue) = ring(RING_RECORDS);
        let spawned = std::thread::Builder::new()
            .name("zfd-mcap-writer".into())
            .spawn(move || writer_thread(inner, queue));
        let writer = spawned.map_err(|source| LogError::Io {
            path: partial.clone(),
            source,
        })?;
        Ok(Self {
            state: State::Running { ring, writer },
            partial,
            #[cfg(feature = "live")]
            live,
            n,
            every,
            ticks: 0,
            messages: 1,
            dropped: 0,
            when_full: opts.when_full,
            tf_pairs,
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
        let due = self
            .every
            .iter()
            .filter(|&&k| rec.tick.is_multiple_of(k))
            .count();
        if due == 0 {
            return Ok(());
        }
        if rec.n != self.n {
            return Err(LogError::DofMismatch {
                tick: rec.tick,
                expected: self.n,
                found: rec.n,
            });
        }
        let queued = match self.when_full {
            WhenFull::Drop => match ring.try_push(rec, writer.thread()) {
                Pushed::Queued => true,
                Pushed::Dropped => {
                    self.dropped += 1;
                    return Ok(());
                }
                Pushed::Failed => false,
            },
            WhenFull::Wait => !ring.failed() && ring.push(rec, writer.thread()),
        };
        if !queued {
            return Err(self.stop().err().unwrap_or(LogError::Finished));
        }
        self.ticks += 1;
        self.messages += due as u64;
        Ok(())
    }

    /// Whether [`McapLogger::log`] would keep tick `tick` (decimation), so
    /// a caller can skip assembling the records it would drop.
    pub fn wants(&self, tick: u64) -> bool {
        self.every.iter().any(|&k| tick.is_multiple_of(k))
    }

    /// Messages logged so far on all channels (the `/robot_description`
    /// message included; those of ticks still queued for the writer thread
    /// too).
    pub fn messages_written(&self) -> u64 {
        self.messages
    }

    /// Ticks dropped so far because the writer thread's queue was full
    /// ([`WhenFull::Drop`]; always 0 with [`WhenFull::Wait`]).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Ticks logged so far (after decimation; those still queued for the
    /// writer thread included).
    pub fn ticks_logged(&self) -> u64 {
        self.ticks
    }

    /// The (parent, child) frames of the transforms of each `/tf` message:
    /// one per joint of the attached URDF, fixed joints included, in its
    /// order.
    pub fn tf_pairs(&self) -> &[(String, String)] {
        &self.tf_pairs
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
            State::Stopped(inner) => inner.close(status, summary_json, self.dropped),
            _ => Err(LogError::Finished),
        }
    }
}

impl Drop for McapLogger {
    fn drop(&mut self) {
        let _ = self.stop();
        if let State::Stopped(inner) = std::mem::replace(&mut self.state, State::Done) {
            let _ = inner.close("incomplete", None, self.dropped);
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
            path: self
                .file
                .as_ref()
                .map(|f| f.partial().to_path_buf())
                .unwrap_or_default(),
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
        let ns = self.start_ns.saturating_add(time_ns(rec.t));
        let mut file = self.file.as_mut();
        #[cfg(feature = "live")]
        let live = self.live.as_deref();
        let mut messages = 0;
        let emit = |k: usize, sequence, msg: &[u8]| {
            messages += 1;
            if let Some(f) = file.as_mut() {
                f.write(k, sequence, ns, msg)?;
            }
            #[cfg(feature = "live")]
            if let Some(l) = live {
                l.send(k, ns, msg);
            }
            Ok(())
        };
        let poses = if self.enc.wants_tf(rec.tick) {
            fk(&self.robot, &mut self.ws, &rec.q[..n]).ok()
        } else {
            None
        };
        let result = self.enc.encode(rec, ns, poses, emit);
        self.messages += messages;
        result.map_err(|e| self.mcap_err(e))?;
        self.ticks_logged += 1;
        self.last = (rec.tick, rec.t);
        Ok(())
    }

    /// Finishes the file (metadata with `status`, the summary, the end, the
    /// rename) and closes the live view.
    fn close(
        mut self,
        status: &str,
        summary_json: Option<&str>,
        dropped: u64,
    ) -> Result<LogStats, LogError> {
        self.run.insert("status".into(), status.into());
        self.run.insert("dropped_ticks".into(), dropped.to_string());
        if let (tick @ 1.., t) = self.last {
            // JSON number text: zmij's shortest
            let period = serde_json::to_string(&(t / tick as f64)).unwrap_or_default();
            self.run.insert("tick_period_s".into(), period);
        }
        self.run
            .insert("ticks_logged".into(), self.ticks_logged.to_string());
        self.run
            .insert("messages".into(), self.messages.to_string());
        #[cfg(feature = "live")]
        let live = self.live.take().map(|l| l.close());
        #[cfg(not(feature = "live"))]
        let live = None;
        let (path, bytes) = match self.file.take() {
            Some(f) => {
                let (path, bytes) = f.close(std::mem::take(&mut self.run), summary_json)?;
                (Some(path), bytes)
            }
            None => (None, 0),
        };
        Ok(LogStats {
            path,
            ticks_logged: self.ticks_logged,
            dropped,
            messages: self.messages,
            bytes,
            live,
        })
    }
}

/// The live view on `addr`, advertising `specs`, with the one
/// `/robot_description` message (`description`) latched for every client.
#[cfg(feature = "live")]
fn start_live(
    addr: &str,
    specs: &[ChannelSpec],
    description: &[u8],
    start_ns: u64,
) -> Result<LiveServer, LogError> {
    let channels: Vec<LiveChannel> = specs
        .iter()
        .map(|c| LiveChannel {
            topic: c.topic().into(),
            message_encoding: c.message_encoding.into(),
            schema_name: c.schema_name.into(),
            schema_encoding: c.schema_encoding.into(),
            schema: c.schema.clone(),
        })
        .collect();
    let server = LiveServer::start(addr, &channels)?;
    if let Some(k) = specs.iter().position(|c| c.kind == Kind::RobotDescription) {
        server.latch(k, start_ns, description);
    }
    Ok(server)
}

/// `decimate >= 1`, the other channels' decimations multiples of it, and a
/// robot the records can hold.
fn check_options(robot: &Robot, opts: LogOptions) -> Result<(), LogError> {
    if opts.decimate == 0 {
        return Err(LogError::ZeroDecimate);
    }
    for (what, every) in [
        ("zfd's channels", opts.diag_decimate),
        ("/tf", opts.tf_decimate),
    ] {
        if !every.is_multiple_of(opts.decimate) {
            return Err(LogError::BadDecimation {
                what,
                every,
                decimate: opts.decimate,
            });
        }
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

/// The decimation of a channel (0: not logged; `/robot_description`: 1, it
/// is always there).
fn channel_decimate(opts: LogOptions, kind: Kind) -> u64 {
    u64::from(match kind {
        Kind::JointStates => opts.decimate,
        Kind::Zfd(_) => opts.diag_decimate,
        Kind::Tf => opts.tf_decimate,
        Kind::RobotDescription => 1,
    })
}

/// The wall clock \[ns since the Unix epoch\] (0 before 1970).
fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The `zfd.run` metadata known at creation (the counts and `status` are
/// added at the end).
fn run_metadata(
    info: &RunInfo,
    robot: &Robot,
    opts: LogOptions,
    start_ns: u64,
    channels: &[ChannelSpec],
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
    run.insert("base_frame".into(), robot.base_link().to_string());
    run.insert("decimate".into(), opts.decimate.to_string());
    for c in channels {
        if c.kind != Kind::RobotDescription {
            let topic = c.kind.topic().0;
            run.insert(format!("decimate{topic}"), c.decimate.to_string());
        }
    }
    let format: &str = opts.format.into();
    run.insert("format".into(), format.into());
    let compression: &str = opts.compression.into();
    run.insert("compression".into(), compression.into());
    run.insert("zfd_version".into(), env!("CARGO_PKG_VERSION").into());
    run.insert("log_start_ns".into(), start_ns.to_string());
    run.insert(
        "time_unit".into(),
        "log time: ns since the Unix epoch, log_start_ns + simulated time".into(),
    );
    run
}

/// Simulated time \[s\] to ns, `round(t * 1e9)`, saturating (NaN and
/// negative times give 0).
fn time_ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}
