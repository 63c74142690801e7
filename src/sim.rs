//! A whole run: virtual hardware + controller + operator at 10 kHz, the
//! metrics of the run and its summary.
//!
//! [`run`] builds the virtual plant and hands it to the loop, which is
//! generic over the drives ([`Hardware`]) and what the simulation knows of
//! the true arm behind them ([`PlantTruth`]). A tick: read the sensors, the
//! task's reference ([`operator::Task`]), the controller's step, the hand
//! on the true arm ([`operator::Operator`]), the metrics
//! ([`metrics::Metrics`]), the record ([`recorder::Recorder`]), write.

mod feel;
mod metrics;
mod operator;
mod realtime;
mod recorder;
pub(crate) use recorder::fill as fill_record;
mod teach;

use std::time::Instant;

use serde::Serialize;
use zfd_core::{Gains, JointFriction, Mode, Payload, Robot};

use crate::hardware::{Mismatch, PlantOptions, PlantTruth, SensorNoise, VirtualHardware};
use crate::preflight::{check_inertia_at, first_non_finite};
use crate::scenario::{FourierTrajectory, Hand, Scenario, ScenarioError, ScenarioKind};
use zfd_control::{check_has_mass, DriveMode, Guiding, Hardware, HardwareError, Sensors};
use zfd_control::{Controller, ControllerConfig, Reference, SafetyConfig, StartupConfig};
use zfd_control::{JointArray, TickRecord, MAX_JOINTS};

use metrics::{Metrics, RunEnd};
use operator::{Operator, Task};
pub use realtime::JitterStats;
use realtime::Realtime;
use recorder::Recorder;

/// Everything a run needs. `SimConfig::new(scenario)` gives the defaults.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// The controller's model (the plant is this model with `mismatch`).
    pub robot: Robot,
    /// Scenario.
    pub scenario: ScenarioKind,
    /// Compensation mode.
    pub mode: Mode,
    /// Gains (default: [`crate::loop_gains`] of the mode).
    pub gains: Gains,
    /// Gains joint by joint, in place of `gains` (`None`: `gains` for
    /// every joint).
    pub joint_gains: Option<Vec<Gains>>,
    /// Simulated duration \[s\] (default: the scenario's).
    pub duration: f64,
    /// Seed of noise and mismatch draws.
    pub seed: u64,
    /// Sensor noise (`None`: ideal sensors; encoders are quantised anyway).
    pub noise: Option<SensorNoise>,
    /// Model mismatch of the plant.
    pub mismatch: Mismatch,
    /// RK4 substeps per period.
    pub substeps: u32,
    /// Control rate \[Hz\].
    pub rate_hz: f64,
    /// Pace the loop to the wall clock.
    pub realtime: bool,
    /// Keep every k-th tick in the returned trace (0: keep none).
    pub trace_decimate: u32,
    /// The plant's friction before `mismatch`, one per joint (`None`: the
    /// model's). Lets the controller's model (`robot`) carry other friction
    /// than the true arm: a calibration sweep or an identified model.
    pub plant_friction: Option<Vec<JointFriction>>,
    /// The trajectory of [`ScenarioKind::Excitation`] (`None`:
    /// [`FourierTrajectory::paper_arm`]).
    pub excitation: Option<FourierTrajectory>,
    /// What the controller sends the drives (default: dq voltages from its
    /// own FOC; [`DriveMode::Torque`]: torque set-points, the drives run
    /// their own current loops).
    pub drive_mode: DriveMode,
    /// Rate of the drives' current loops in torque mode \[Hz\] (a whole
    /// multiple of `rate_hz`; default 20 kHz).
    pub drive_loop_hz: f64,
    /// When the controller compensates: always (default), or while the
    /// hand holds the guiding button (the hand holds it while it guides).
    pub guiding: Guiding,
    /// The controller's safety settings: walls, velocity limit, the
    /// runaway, fall and collision detectors (`None`: the mode's,
    /// [`SafetyConfig::for_mode`]).
    pub safety: Option<SafetyConfig>,
    /// The controller's model of the tool at the flange (0 kg: none): the
    /// controller runs on `robot` with it ([`Robot::with_payload`]), the
    /// plant is `robot` without it, with `mismatch.payload` instead.
    pub tool: Payload,
    /// The controller's start-up (breakaway) compensation of joints at
    /// rest (default: off, [`StartupConfig::default`]; on:
    /// [`StartupConfig::on`]).
    pub startup: StartupConfig,
    /// The controller's state estimator (`None`: the mode's,
    /// [`zfd_control::Estimator::for_mode`]).
    pub estimator: Option<zfd_control::Estimator>,
    /// The true arm's static over Coulomb friction where the model has no
    /// Stribeck term (default 1.2; 1 ..= 3: [`PlantOptions::stribeck_ratio`]).
    pub stribeck_ratio: f64,
    /// The true friction's load-dependent and thermal terms
    /// ([`crate::plant_friction`]; default: the model's load term only).
    pub friction_effects: crate::FrictionEffects,
    /// The inertia of the operator's own arm about each joint a hand on
    /// joints drives \[kg*m^2\] (default 0: a massless spring-damper). The
    /// true arm carries it while the hand holds it; the controller does not
    /// know of it. The efforts are then the torque at the handle, the
    /// hand's spring-damper torque less what accelerates the operator's arm
    /// (docs/architecture.md, "The operator's inertia").
    pub hand_inertia: f64,
    /// A request to stop the run early (`None`: it runs to the end). Read
    /// every 16th tick; a stopped run returns its output so far, marked
    /// [`Summary::interrupted`] ([`crate::interrupt`]).
    pub stop: Option<crate::StopFlag>,
}

impl SimConfig {
    /// Defaults for a scenario on the paper arm: full mode, the scenario's
    /// duration, seed 0, default sensor noise, no mismatch, 1 substep, 10 kHz.
    pub fn new(scenario: ScenarioKind) -> Self {
        Self {
            robot: Robot::paper_arm(),
            scenario,
            mode: Mode::Full,
            gains: zfd_control::loop_gains(Mode::Full),
            joint_gains: None,
            duration: scenario.default_duration(),
            seed: 0,
            noise: Some(SensorNoise::default()),
            mismatch: Mismatch::default(),
            substeps: 1,
            rate_hz: 10_000.0,
            realtime: false,
            trace_decimate: 0,
            plant_friction: None,
            excitation: None,
            drive_mode: DriveMode::Voltage,
            drive_loop_hz: crate::drive_loops::DEFAULT_DRIVE_LOOP_HZ,
            guiding: Guiding::Always,
            safety: None,
            tool: Payload::default(),
            startup: StartupConfig::default(),
            estimator: None,
            stribeck_ratio: PlantOptions::default().stribeck_ratio,
            friction_effects: crate::FrictionEffects::default(),
            hand_inertia: 0.0,
            stop: None,
        }
    }

    /// The estimator the loop runs where none is given
    /// ([`SimConfig::estimator`] `None`, the CLI's `--estimator auto`): the
    /// mode's, but the kinematic one when an inertia gain is above
    /// [`zfd_control::MODEL_ESTIMATOR_MAX_GAIN`]
    /// ([`zfd_control::Estimator::for_gain`]).
    pub fn auto_estimator(&self) -> zfd_control::Estimator {
        zfd_control::Estimator::for_gain(self.mode, self.max_inertia_gain())
    }

    /// The largest inertia gain of any joint.
    pub fn max_inertia_gain(&self) -> f64 {
        match &self.joint_gains {
            Some(each) => each.iter().map(|g| g.inertia).fold(0.0, f64::max),
            None => self.gains.inertia,
        }
    }

    /// Sets the mode and its gains ([`crate::loop_gains`]).
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self.gains = zfd_control::loop_gains(mode);
        self.joint_gains = None;
        self
    }
}

/// The metrics of a run (the CLI's `--json`).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Compensation mode.
    pub mode: String,
    /// What the controller sent the drives: `voltage` (its own FOC) or
    /// `torque` (set-points for the drives' current loops).
    pub drive_mode: String,
    /// When the controller compensated: `always` or `button` (while the
    /// hand held the guiding button).
    pub guiding: String,
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Whether the run's goal was reached (target within 1 deg / 1 cm at
    /// the end and, in the drags, the joints the hand does not drive
    /// within 1 deg / 1 cm of where they were throughout; or held / replayed / tracked within tolerance) with no
    /// safety reaction on the way and the drives saturated on at most 1 %
    /// of the ticks (see `stopped_by`).
    pub reached_target: bool,
    /// What made the result not count, if anything: the runaway detector,
    /// a sensor fault, a virtual wall, or drive saturation on more than
    /// 1 % of the ticks (`null` when nothing did).
    pub stopped_by: Option<String>,
    /// Why the goal was missed when no reaction stopped the run (`null`
    /// when it was reached, or `stopped_by` says why): in the drags, the
    /// dragged joint short of its target, or a joint the hand does not
    /// drive moved more than 1 deg (1 cm) from where it was (the arm fell
    /// or slid under the hand), the worse first when both; in the others,
    /// what their goal says: the hold's 1e-3 rad, the Cartesian drag's
    /// 1 cm, the replay's 0.01, the collision's 20 ms, the tracking
    /// scenarios' runaway or safety events.
    pub missed_because: Option<String>,
    /// RMS of the operator's effort while the hand touches the arm (N*m, or
    /// N for Cartesian scenarios); `null` where no hand touches it.
    pub effort_rms: Option<f64>,
    /// Peak operator effort (`null` where no hand touches the arm).
    pub effort_peak: Option<f64>,
    /// Start-up effort: the peak operator effort before the motion the hand
    /// drives first exceeds 0.01 rad/s (its fastest joint; 0.01 m/s at the
    /// flange for Cartesian hands) — the breakaway the operator pulls
    /// (`null` where no hand touches the arm).
    pub startup_effort: Option<f64>,
    /// The inertia the hand feels, per joint: `m` of the least-squares fit
    /// `tau_hand = m qdd + b qd + c` over the ticks the hand drags \[kg*m^2
    /// or kg\]; `null` for a joint the hand does not drive or that moved
    /// too little to fit (the whole list `null` without a hand).
    pub apparent_inertia: Option<Vec<Option<f64>>>,
    /// The damping the hand feels, per joint: `b` of the same fit
    /// \[N*m*s/rad or N*s/m\].
    pub apparent_damping: Option<Vec<Option<f64>>>,
    /// RMS of the effort from the first tick the motion the hand drives
    /// exceeds 0.01 rad/s (0.01 m/s at the flange; as `startup_effort`) on:
    /// the drag without its start-up breakaway (`null` where no hand
    /// touches the arm or nothing moved).
    pub effort_rms_moving: Option<f64>,
    /// Peak effort over the same ticks.
    pub effort_peak_moving: Option<f64>,
    /// Unit of the effort: "N*m" or "N".
    pub effort_unit: String,
    /// Energy the operator put into the arm \[J\] (`null` without a hand).
    pub operator_energy_j: Option<f64>,
    /// RMS of the hand's target error while it pulls \[rad or m\] (`null`
    /// without a hand).
    pub target_error_rms: Option<f64>,
    /// Max target error.
    pub target_error_max: Option<f64>,
    /// RMS over the ticks of the largest joint error against the tracking
    /// reference, `max_j |q_j - q_ref,j|` \[rad or m\]: friction-sweep and
    /// excitation (`null` elsewhere).
    pub tracking_error_rms: Option<f64>,
    /// Its largest value.
    pub tracking_error_max: Option<f64>,
    /// Final joint positions \[rad\].
    pub final_q: Vec<f64>,
    /// Largest deviation from the start pose of the joints the hand does not
    /// drive (every joint for `hold`) \[rad\]; `null` where no joint holds.
    pub max_hold_error: Option<f64>,
    /// Largest joint speed in the second after the hand lets go \[rad/s\]
    /// (drag-release; `null` elsewhere).
    pub drift_speed: Option<f64>,
    /// Largest displacement from the release pose in that second \[rad\].
    pub drift_displacement: Option<f64>,
    /// Whether the runaway detector fired.
    pub runaway: bool,
    /// Whether the fall detector fired (`stopped_by` names the cause).
    pub fall_detected: bool,
    /// When the first runaway, fall or collision reaction began \[s\]
    /// (null: none).
    pub stopped_at_s: Option<f64>,
    /// Whether the collision detector fired.
    pub collision_detected: bool,
    /// `collision` only: from the flange's first contact with the wall to
    /// the detection \[ms\] (null: no contact or no detection; negative: it
    /// fired before the contact).
    pub collision_detection_ms: Option<f64>,
    /// RMS over joints and ticks of the momentum observer's external
    /// torque against the true one (the hand's, and the wall's in
    /// `collision`), while the controller compensates with the brakes off
    /// \[N*m\] (null: no such tick).
    pub observer_error_rms: Option<f64>,
    /// The same for the filtered estimate (model torque minus motor
    /// torque, 10 ms) that the runaway detector reads \[N*m\].
    pub estimate_error_rms: Option<f64>,
    /// Number of safety events (walls, velocity limit, runaway, sensor faults; rising edges).
    pub safety_events: u64,
    /// Ticks with a torque, current or voltage saturation.
    pub saturations: u64,
    /// Ticks whose computation missed its deadline (real-time mode).
    pub deadline_misses: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Wall-clock time of the run \[s\].
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
    /// Replay error of teach-replay: max |q - q_recorded| \[rad\] (`null`
    /// elsewhere).
    pub replay_error_max: Option<f64>,
    /// Replay error RMS \[rad\].
    pub replay_error_rms: Option<f64>,
    /// Jitter statistics (real-time mode only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<JitterStats>,
    /// `drag-cycle` only: the effort RMS over the run's first
    /// [`WARM_WINDOW`] (20 s, five cycles) \[N*m\] ...
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort_rms_first: Option<f64>,
    /// ... and over its last (how the feel drifts as the joints warm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort_rms_last: Option<f64>,
    /// The true friction's thermal factor per joint at the end (1: cold;
    /// thermal runs only, [`crate::plant_friction`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_factor: Option<Vec<f64>>,
    /// Ticks the log dropped because its writer fell behind and its queue
    /// was full ([`WhenFull::Drop`](crate::WhenFull::Drop)); present when
    /// the run was logged (set by the caller that logged it: the CLI).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_dropped_ticks: Option<u64>,
    /// Whether the run was stopped early by its [`SimConfig::stop`] flag
    /// (Ctrl-C): the metrics cover the `ticks` run, `reached_target` is
    /// false and `stopped_by` says `interrupted` (unless a safety reaction
    /// came first). Written only when true.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub interrupted: bool,
}

/// The windows of [`Summary::effort_rms_first`] and
/// [`Summary::effort_rms_last`] \[s\]: five `drag-cycle` cycles.
pub const WARM_WINDOW: f64 = 5.0 * crate::scenario::DRAG_CYCLE_PERIOD;

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The metrics.
    pub summary: Summary,
    /// The kept ticks (every `trace_decimate`-th).
    pub trace: Vec<TickRecord>,
    /// Joint names.
    pub joint_names: Vec<String>,
}

/// What a [`TickSink`] fails with: its own error (a logger's
/// [`LogError`](crate::LogError)), boxed, kept as the source of
/// [`SimError::Sink`].
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Something that receives the ticks of a run (a logger).
pub trait TickSink {
    /// Called for each tick that [`TickSink::wants`]; an error aborts the run.
    fn tick(&mut self, rec: &TickRecord) -> Result<(), SinkError>;

    /// Whether tick `tick` is wanted (default: every tick). A decimating
    /// logger says no to the ticks it would drop, so that the run does not
    /// assemble their 1.4 kB records.
    fn wants(&self, tick: u64) -> bool {
        let _ = tick;
        true
    }
}

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Building the hardware or the controller failed.
    #[error(transparent)]
    Hardware(#[from] HardwareError),
    /// A setting out of its range.
    #[error("{what} = {value} is invalid: {reason}")]
    InvalidSetting {
        /// Which setting (`"duration [s]"`, `"control rate [Hz]"`).
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The excitation trajectory given is not one.
    #[error("excitation trajectory: frequency, fade and periods must be positive, coefficients finite and of one shape")]
    InvalidExcitation,
    /// The sink (logger) failed.
    #[error("log: {0}")]
    Sink(#[source] SinkError),
    /// The scenario does not fit the arm.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The plant's inertia is singular at the start pose.
    #[error("the mass matrix (with rotor inertia) is not positive definite at the start pose: joint {joint} has no inertia of its own (Cholesky pivot {pivot:e}, largest diagonal {scale:e}); give the links after it mass or its drive a rotor inertia")]
    NotPositiveDefinite {
        /// The joint whose pivot failed.
        joint: String,
        /// The pivot \[kg*m^2 or kg\].
        pivot: f64,
        /// The largest diagonal entry it is compared with.
        scale: f64,
    },
    /// The trace asked for would not fit in memory.
    #[error("a trace of {ticks} ticks at decimate={decimate} would take {gb:.1} GB (at most {limit_gb:.0} GB are kept in memory): pass decimate={suggest} or more, or a shorter duration, or log the run to a file (zfd simulate --out)")]
    TraceTooLarge {
        /// Ticks of the run.
        ticks: u64,
        /// Every how many ticks the trace keeps.
        decimate: u32,
        /// What it would take \[GB\].
        gb: f64,
        /// The limit, [`TRACE_LIMIT_BYTES`] \[GB\].
        limit_gb: f64,
        /// The smallest decimation that fits.
        suggest: u64,
    },
    /// The simulated state became NaN or infinite.
    #[error("the simulation diverged at t = {t:.4} s: joint {joint}'s position or velocity is not finite (q = {q}, qd = {qd}); the run is stopped")]
    NonFinite {
        /// Simulated time \[s\].
        t: f64,
        /// The first joint with a non-finite value.
        joint: String,
        /// Its position.
        q: f64,
        /// Its velocity.
        qd: f64,
    },
}

/// Checks, before a run, that `cfg`'s robot can be simulated: it has
/// mass, its scenario fits it ([`Scenario::for_robot`]) and its mass matrix
/// with rotor inertia is positive definite at the start pose. [`run`] does
/// the same; the CLI calls it before it creates a log file.
pub fn check_start(cfg: &SimConfig) -> Result<(), SimError> {
    start(cfg).map(|_| ())
}

/// The most memory a run's trace may take \[bytes\]: 2 GB, a 150 s run
/// with every tick kept. Above it a run refuses to start
/// ([`SimError::TraceTooLarge`]) rather than reserve the memory (or grow
/// into it) and fail late.
pub const TRACE_LIMIT_BYTES: u64 = 2_000_000_000;

fn check_trace_size(cfg: &SimConfig) -> Result<(), SimError> {
    if cfg.trace_decimate == 0 || !(cfg.duration * cfg.rate_hz).is_finite() {
        return Ok(());
    }
    let ticks = (cfg.duration * cfg.rate_hz).round().max(0.0) as u64;
    let per = std::mem::size_of::<TickRecord>() as u64;
    let bytes = (ticks / u64::from(cfg.trace_decimate) + 1).saturating_mul(per);
    if bytes <= TRACE_LIMIT_BYTES {
        return Ok(());
    }
    let fit = (TRACE_LIMIT_BYTES / per).saturating_sub(1).max(1);
    Err(SimError::TraceTooLarge {
        ticks,
        decimate: cfg.trace_decimate,
        gb: bytes as f64 / 1e9,
        limit_gb: TRACE_LIMIT_BYTES as f64 / 1e9,
        suggest: ticks.div_ceil(fit).max(u64::from(cfg.trace_decimate) + 1),
    })
}

fn start(cfg: &SimConfig) -> Result<Scenario, SimError> {
    check_trace_size(cfg)?;
    check_has_mass(&cfg.robot)?;
    let scen = Scenario::for_robot(cfg.scenario, &cfg.robot)?;
    check_inertia_at(&cfg.robot, &scen.q0)?;
    Ok(scen)
}

/// Runs a scenario to the end. `sink` receives every tick it [`TickSink::wants`]; `progress` is
/// called every 1000 ticks with the fraction done.
pub fn run(
    cfg: &SimConfig,
    sink: Option<&mut dyn TickSink>,
    progress: Option<&mut dyn FnMut(f64)>,
) -> Result<RunOutput, SimError> {
    let setup = Setup::new(cfg)?;
    // the plant is the model without the controller's tool
    let plant = setup.plant_robot.as_ref().unwrap_or(&cfg.robot);
    let cfg = setup.cfg.as_ref().unwrap_or(cfg);
    let mut hw = VirtualHardware::new(plant, &setup.scen.q0, setup.plant_opts)?;
    run_on(cfg, setup.scen, &mut hw, sink, progress)
}

/// Checks everything [`run`] checks before its first tick, without
/// running: the settings, the model, the scenario on the arm, the start
/// pose's inertia, the plant's options (mismatch, Stribeck ratio, load and
/// thermal terms). A sweep calls it for every configuration before it
/// runs any (`zfd sweep`, `zfd.sweep`), so that a bad one is named at once.
pub fn check_config(cfg: &SimConfig) -> Result<(), SimError> {
    let setup = Setup::new(cfg)?;
    let plant = setup.plant_robot.as_ref().unwrap_or(&cfg.robot);
    crate::hardware::check_plant_options(plant, &setup.scen.q0, &setup.plant_opts)?;
    Ok(())
}

/// What [`run`] builds before its first tick.
struct Setup {
    /// The configuration with the controller's tool in its model (`None`:
    /// no tool, the configuration as given).
    cfg: Option<SimConfig>,
    /// The plant's model where its friction is not the model's.
    plant_robot: Option<Robot>,
    scen: Scenario,
    plant_opts: PlantOptions,
}

impl Setup {
    fn new(cfg: &SimConfig) -> Result<Self, SimError> {
        if !(cfg.duration.is_finite() && cfg.duration > 0.0) {
            return Err(SimError::InvalidSetting {
                what: "duration [s]",
                value: cfg.duration,
                reason: "must be > 0",
            });
        }
        if !(cfg.rate_hz.is_finite() && cfg.rate_hz >= 100.0 && cfg.rate_hz <= 1e6) {
            return Err(SimError::InvalidSetting {
                what: "control rate [Hz]",
                value: cfg.rate_hz,
                reason: "must be in [100, 1e6]",
            });
        }
        let robot = &cfg.robot;
        let n = robot.dof();
        if n > MAX_JOINTS {
            return Err(HardwareError::TooManyJoints {
                found: n,
                max: MAX_JOINTS,
            }
            .into());
        }
        // the plant: the model without the controller's tool
        let plant_robot = match &cfg.plant_friction {
            Some(f) => Some(robot.with_friction(f).map_err(HardwareError::from)?),
            None => None,
        };
        let with_tool = if cfg.tool.is_none() {
            None
        } else {
            Some(SimConfig {
                robot: robot.with_payload(&cfg.tool).map_err(HardwareError::from)?,
                ..cfg.clone()
            })
        };
        let c = with_tool.as_ref().unwrap_or(cfg);
        let scen = start(c)?;
        let hand_inertia = hand_inertia_per_joint(cfg.hand_inertia, &scen)?;
        let plant_opts = PlantOptions {
            period: 1.0 / c.rate_hz,
            substeps: c.substeps,
            noise: c.noise,
            mismatch: c.mismatch,
            seed: c.seed,
            drive_loop_hz: c.drive_loop_hz,
            stribeck_ratio: c.stribeck_ratio,
            effects: c.friction_effects,
            hand_inertia,
            ..PlantOptions::default()
        };
        Ok(Self {
            cfg: with_tool,
            plant_robot,
            scen,
            plant_opts,
        })
    }
}

/// The operator's arm's inertia `m` on each joint `scen`'s hand drives;
/// refused unless 0 where the hand is not on joints.
fn hand_inertia_per_joint(m: f64, scen: &Scenario) -> Result<JointArray, SimError> {
    let mut out = [0.0; MAX_JOINTS];
    if m == 0.0 {
        return Ok(out);
    }
    if !(m.is_finite() && m > 0.0) {
        return Err(SimError::InvalidSetting {
            what: "hand inertia [kg*m^2]",
            value: m,
            reason:
                "must be >= 0 (the inertia of the operator's arm about a joint the hand drives)",
        });
    }
    match &scen.hand {
        Hand::Joint { joints, .. } => {
            for &j in joints {
                out[j] = m;
            }
            Ok(out)
        }
        _ => Err(SimError::InvalidSetting {
            what: "hand inertia [kg*m^2]",
            value: m,
            reason: "applies to a hand on joints (drag-j2, drag-release, teach-replay, drag-cycle); this scenario's hand is at the flange, or it has none",
        }),
    }
}

/// The loop of [`run`] on any drives `hw` whose true plant the simulation
/// can see, standing at `scen`'s start pose.
fn run_on<H: Hardware + PlantTruth>(
    cfg: &SimConfig,
    mut scen: Scenario,
    hw: &mut H,
    sink: Option<&mut dyn TickSink>,
    mut progress: Option<&mut dyn FnMut(f64)>,
) -> Result<RunOutput, SimError> {
    let robot = &cfg.robot;
    let dt = 1.0 / cfg.rate_hz;
    let ticks = (cfg.duration * cfg.rate_hz).round() as u64;
    if !hw.supports(cfg.drive_mode) {
        return Err(HardwareError::UnsupportedDriveMode {
            mode: cfg.drive_mode.name(),
        }
        .into());
    }
    let mut ccfg = ControllerConfig::for_mode(cfg.mode);
    ccfg.gains = cfg.gains;
    ccfg.joint_gains = cfg.joint_gains.clone();
    ccfg.period = dt;
    ccfg.drive_mode = cfg.drive_mode;
    ccfg.guiding = cfg.guiding;
    ccfg.startup = cfg.startup;
    ccfg.estimator = cfg.estimator.unwrap_or_else(|| cfg.auto_estimator());
    if let Some(s) = cfg.safety {
        ccfg.safety = s;
    }
    let ctrl = Controller::new(robot, hw.encoder_counts_per_rev(), ccfg)?;
    let hand = Operator::new(robot, &mut scen, cfg.hand_inertia, dt)?;
    let task = Task::new(cfg, &scen)?;
    let metrics = Metrics::new(cfg, &scen, &task, dt);
    let mut lp = Loop {
        robot,
        dt,
        hw,
        ctrl,
        scen,
        hand,
        task,
        metrics,
        recorder: Recorder::new(robot.dof(), ticks, cfg.trace_decimate, sink),
        sensors: Sensors::default(),
        r: Reference::default(),
    };
    let mut rt = cfg.realtime.then(Realtime::start);
    let stop = cfg.stop.as_ref();
    let mut ran = ticks;
    let wall0 = Instant::now();
    for k in 0..ticks {
        if let Some(rt) = rt.as_mut() {
            rt.wait(k, dt);
        }
        let t0 = Instant::now();
        lp.tick(k)?;
        if let Some(rt) = rt.as_mut() {
            rt.done(k, dt, t0);
        }
        if k % 1000 == 0 {
            if let Some(p) = progress.as_mut() {
                p(k as f64 / ticks as f64);
            }
        }
        // every 16th tick (1.6 ms of a real-time run): out of the way of
        // the tick's own work
        if k % 16 == 15 && stop.is_some_and(crate::StopFlag::is_requested) {
            ran = k + 1;
            break;
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    let mut out = lp.finish(cfg, ran, wall, rt)?;
    if ran < ticks {
        let s = &mut out.summary;
        s.interrupted = true;
        s.reached_target = false;
        s.stopped_by
            .get_or_insert_with(|| crate::interrupt::STOPPED_BY_INTERRUPT.into());
    }
    Ok(out)
}

/// The state of a run between ticks.
struct Loop<'a, 's, H> {
    /// The controller's model.
    robot: &'a Robot,
    dt: f64,
    hw: &'a mut H,
    ctrl: Controller,
    scen: Scenario,
    hand: Operator<'a>,
    task: Task,
    metrics: Metrics,
    recorder: Recorder<'s>,
    sensors: Sensors,
    /// The tracking reference's storage, reused (only its first n entries
    /// are written and read).
    r: Reference,
}

impl<H: Hardware + PlantTruth> Loop<'_, '_, H> {
    /// Tick `k`: sensors, reference, controller, the hand on the true arm,
    /// metrics, record, command.
    #[inline]
    fn tick(&mut self, k: u64) -> Result<(), SimError> {
        let t = k as f64 * self.dt;
        self.hw.read(&mut self.sensors);
        // the tracking reference, if the task has one
        let tracking = self
            .task
            .reference(&self.scen, t, &self.ctrl.telemetry().q, &mut self.r);
        let cmd = self.ctrl.step(&self.sensors, tracking.then_some(&self.r));
        let tel = self.ctrl.telemetry();
        // the hand acts on the true arm
        let q = self.hw.q().to_vec_array();
        let qd = self.hw.qd().to_vec_array();
        let n = self.robot.dof();
        if let Some(j) = first_non_finite(&q[..n], &qd[..n]) {
            return Err(self.non_finite(t, j, q[j], qd[j]));
        }
        let active = self.scen.hand_active(t) && self.task.hand_may_act(t);
        let hand = self.hand.act(&self.scen, t, &q, &qd, active)?;
        // metrics on the true state
        self.metrics
            .observe(t, &q, &qd, &hand, tel, tracking.then_some(&self.r));
        self.task.observe(t, tel, &q);
        self.recorder
            .record(k, t, (&q, &qd), tel, &hand, &*self.hw)?;
        let mut external = hand.drive;
        for (e, w) in external.iter_mut().zip(&hand.tau_env) {
            *e += w;
        }
        self.hw.set_external_torque(&external);
        self.hw.set_hand_held(hand.held);
        // the hand holds the guiding button while it guides
        self.hw.set_guide_button(hand.touching);
        self.hw.write(&cmd);
        Ok(())
    }

    fn non_finite(&self, t: f64, j: usize, q: f64, qd: f64) -> SimError {
        SimError::NonFinite {
            t,
            joint: self.robot.joint_names()[j].clone(),
            q,
            qd,
        }
    }

    /// The run's output after `ticks` in `wall` seconds.
    fn finish(
        mut self,
        cfg: &SimConfig,
        ticks: u64,
        wall: f64,
        rt: Option<Realtime>,
    ) -> Result<RunOutput, SimError> {
        let (q, qd) = (self.hw.q(), self.hw.qd());
        if let Some(j) = first_non_finite(q, qd) {
            return Err(self.non_finite(ticks as f64 * self.dt, j, q[j], qd[j]));
        }
        let final_q = q.to_vec();
        let final_x = match cfg.scenario {
            ScenarioKind::CartesianDrag | ScenarioKind::Collision => {
                Some(self.hand.flange_position(&final_q)?)
            }
            _ => None,
        };
        let end = RunEnd {
            ticks,
            final_q,
            final_x,
            runaway: self.ctrl.runaway_fired(),
            event: self.ctrl.safety_event(),
            replay: self.task.replay_error(),
            wall,
            deadline_misses: rt.as_ref().map_or(0, |r| r.misses),
            realtime: rt.map(Realtime::finish),
        };
        let mut summary = self.metrics.finish(cfg, &self.scen, end);
        summary.friction_factor = self.hw.friction_factors();
        Ok(RunOutput {
            summary,
            trace: self.recorder.into_trace(),
            joint_names: self.robot.joint_names().to_vec(),
        })
    }
}

trait ToArray {
    fn to_vec_array(&self) -> JointArray;
}

impl ToArray for [f64] {
    fn to_vec_array(&self) -> JointArray {
        let mut a = [0.0; MAX_JOINTS];
        a[..self.len()].copy_from_slice(self);
        a
    }
}
