//! A whole run: virtual hardware + controller + operator at 10 kHz, the
//! metrics of the run and its summary.

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use serde::Serialize;
use zfd_core::{fk, jacobian, Gains, JointFriction, Mode, Robot, Workspace};

use crate::controller::{Controller, ControllerConfig, Reference, SafetyFlags};
use crate::hardware::{
    Hardware, HardwareError, Mismatch, PlantOptions, SensorNoise, Sensors, VirtualHardware,
};
use crate::preflight::{check_has_mass, check_inertia_at, first_non_finite};
use crate::record::{JointArray, TickRecord, MAX_JOINTS};
use crate::scenario::{FourierTrajectory, Hand, Scenario, ScenarioError, ScenarioKind, TeachPhase};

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
}

impl SimConfig {
    /// Defaults for a scenario on the paper arm: full mode, the scenario's
    /// duration, seed 0, default sensor noise, no mismatch, 1 substep, 10 kHz.
    pub fn new(scenario: ScenarioKind) -> Self {
        Self {
            robot: Robot::paper_arm(),
            scenario,
            mode: Mode::Full,
            gains: crate::controller::loop_gains(Mode::Full),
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
        }
    }

    /// Sets the mode and its gains ([`crate::loop_gains`]).
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self.gains = crate::controller::loop_gains(mode);
        self
    }
}

/// Jitter statistics of a real-time run \[us\].
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct JitterStats {
    /// Per-tick compute time percentiles \[us\]: p50, p99, p99.9, max.
    pub compute_us: [f64; 4],
    /// Wake-up lateness against the absolute deadline \[us\]: p50, p99, p99.9, max.
    pub period_jitter_us: [f64; 4],
    /// Histogram of wake-up lateness: upper bin edges \[us\] and counts.
    pub jitter_histogram: Vec<(f64, u64)>,
    /// Whether SCHED_FIFO was granted.
    pub sched_fifo: bool,
    /// Whether memory locking succeeded.
    pub memory_locked: bool,
    /// Why SCHED_FIFO was refused (errno, limit) and how to grant it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sched_fifo_refused: Option<String>,
    /// Why memory locking was refused (errno, limit) and how to grant it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory_lock_refused: Option<String>,
}

/// The metrics of a run (the CLI's `--json`).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Compensation mode.
    pub mode: String,
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Whether the run's goal was reached (target within 1 deg / 1 cm at
    /// the end, or held / replayed within tolerance).
    pub reached_target: bool,
    /// RMS of the operator's effort while the hand touches the arm (N*m, or
    /// N for Cartesian scenarios).
    pub effort_rms: f64,
    /// Peak operator effort.
    pub effort_peak: f64,
    /// Unit of the effort: "N*m" or "N".
    pub effort_unit: String,
    /// Energy the operator put into the arm \[J\].
    pub operator_energy_j: f64,
    /// RMS and max of the hand's target error while it pulls \[rad or m\].
    pub target_error_rms: f64,
    /// Max target error.
    pub target_error_max: f64,
    /// Final joint positions \[rad\].
    pub final_q: Vec<f64>,
    /// Largest deviation from the start pose of the joints the hand does not
    /// drive (every joint for `hold`) \[rad\].
    pub max_hold_error: f64,
    /// Largest joint speed in the second after the hand lets go \[rad/s\].
    pub drift_speed: f64,
    /// Largest displacement from the release pose in that second \[rad\].
    pub drift_displacement: f64,
    /// Whether the runaway detector fired.
    pub runaway: bool,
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
    /// Replay error of teach-replay: max |q - q_recorded| \[rad\] (0 otherwise).
    pub replay_error_max: f64,
    /// Replay error RMS \[rad\].
    pub replay_error_rms: f64,
    /// Jitter statistics (real-time mode only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<JitterStats>,
}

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

/// Something that receives the ticks of a run (a logger).
pub trait TickSink {
    /// Called for each tick that [`TickSink::wants`]; an error aborts the run.
    fn tick(&mut self, rec: &TickRecord) -> Result<(), String>;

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
    /// A setting is invalid.
    #[error("{0}")]
    Invalid(String),
    /// The sink (logger) failed.
    #[error("log: {0}")]
    Sink(String),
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

struct Stats {
    effort_sq: f64,
    effort_n: u64,
    effort_peak: f64,
    energy: f64,
    terr_sq: f64,
    terr_n: u64,
    terr_max: f64,
    hold_err: f64,
    release_q: Option<JointArray>,
    drift_speed: f64,
    drift_disp: f64,
    events: u64,
    saturations: u64,
    prev_flags: u32,
    replay_sq: f64,
    replay_n: u64,
    replay_max: f64,
}

/// Checks, before a run, that `cfg`'s robot can be simulated: it has
/// mass, its scenario fits it ([`Scenario::for_robot`]) and its mass matrix
/// with rotor inertia is positive definite at the start pose. [`run`] does
/// the same; the CLI calls it before it creates a log file.
pub fn check_start(cfg: &SimConfig) -> Result<(), SimError> {
    start(cfg).map(|_| ())
}

fn start(cfg: &SimConfig) -> Result<Scenario, SimError> {
    check_has_mass(&cfg.robot)?;
    let scen = Scenario::for_robot(cfg.scenario, &cfg.robot)?;
    check_inertia_at(&cfg.robot, &scen.q0)?;
    Ok(scen)
}

/// Runs a scenario to the end. `sink` receives every tick it [`TickSink::wants`]; `progress` is
/// called every 1000 ticks with the fraction done.
pub fn run(
    cfg: &SimConfig,
    mut sink: Option<&mut dyn TickSink>,
    mut progress: Option<&mut dyn FnMut(f64)>,
) -> Result<RunOutput, SimError> {
    if !(cfg.duration.is_finite() && cfg.duration > 0.0) {
        return Err(SimError::Invalid(format!(
            "duration must be positive, got {}",
            cfg.duration
        )));
    }
    if !(cfg.rate_hz.is_finite() && cfg.rate_hz >= 100.0 && cfg.rate_hz <= 1e6) {
        return Err(SimError::Invalid(format!(
            "control rate must be in [100, 1e6] Hz, got {}",
            cfg.rate_hz
        )));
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
    let dt = 1.0 / cfg.rate_hz;
    let ticks = (cfg.duration * cfg.rate_hz).round() as u64;
    let mut scen = start(cfg)?;
    let plant_opts = PlantOptions {
        period: dt,
        substeps: cfg.substeps,
        noise: cfg.noise,
        mismatch: cfg.mismatch,
        seed: cfg.seed,
        ..PlantOptions::default()
    };
    let plant_robot = match &cfg.plant_friction {
        Some(f) => Some(robot.with_friction(f).map_err(HardwareError::from)?),
        None => None,
    };
    let mut hw = VirtualHardware::new(plant_robot.as_ref().unwrap_or(robot), &scen.q0, plant_opts)?;
    let mut ccfg = ControllerConfig::for_mode(cfg.mode);
    ccfg.gains = cfg.gains;
    ccfg.period = dt;
    let mut ctrl = Controller::new(robot, hw.encoder_counts_per_rev(), ccfg)?;
    let mut ws = Workspace::new(robot);
    let flange = n - 1;
    if matches!(scen.hand, Hand::Cartesian { .. }) {
        scen.x0 = fk(robot, &mut ws, &scen.q0).map_err(HardwareError::from)?[flange].translation;
    }
    let driven: Vec<bool> = (0..n)
        .map(|j| match &scen.hand {
            Hand::Joint { joints, .. } => joints.contains(&j),
            Hand::Cartesian { .. } => true,
            Hand::None => false,
        })
        .collect();
    // drift after release is a metric of drag-release only (teach-replay's
    // hand lets go to hand over to the tracking controller)
    let release_time = match &scen.hand {
        Hand::Joint { release, .. } if cfg.scenario == ScenarioKind::DragRelease => *release,
        _ => None,
    };
    let teach = cfg.scenario == ScenarioKind::TeachReplay;
    let sweep = cfg.scenario == ScenarioKind::FrictionSweep;
    let excite = cfg.scenario == ScenarioKind::Excitation;
    let excitation = match (&cfg.excitation, excite) {
        (Some(f), true) if !f.is_valid() => {
            return Err(SimError::Invalid(
                "excitation trajectory: frequency, fade and periods must be positive, coefficients finite and of one shape".into(),
            ))
        }
        (Some(f), _) => f.clone(),
        (None, true) => FourierTrajectory::paper_arm().fitted(robot, &scen.q0),
        (None, false) => FourierTrajectory::paper_arm(),
    };
    let mut recording: Vec<(JointArray, JointArray, JointArray)> = Vec::new();
    if teach {
        recording.reserve(((Scenario::teach_end() - 0.5) * cfg.rate_hz) as usize + 2);
    }
    let mut return_from: Option<JointArray> = None;
    let mut stats = Stats {
        effort_sq: 0.0,
        effort_n: 0,
        effort_peak: 0.0,
        energy: 0.0,
        terr_sq: 0.0,
        terr_n: 0,
        terr_max: 0.0,
        hold_err: 0.0,
        release_q: None,
        drift_speed: 0.0,
        drift_disp: 0.0,
        events: 0,
        saturations: 0,
        prev_flags: 0,
        replay_sq: 0.0,
        replay_n: 0,
        replay_max: 0.0,
    };
    let mut trace = Vec::new();
    if cfg.trace_decimate > 0 {
        trace.reserve((ticks / cfg.trace_decimate as u64 + 1) as usize);
    }
    let mut sensors = Sensors::default();
    let mut rt = cfg.realtime.then(Realtime::start);
    let wall0 = Instant::now();
    let mut rec = TickRecord {
        n,
        ..TickRecord::default()
    };
    // the tracking reference's storage, reused (only its first n entries
    // are written and read)
    let mut r = Reference::default();
    for k in 0..ticks {
        if let Some(rt) = rt.as_mut() {
            rt.wait(k, dt);
        }
        let t0 = Instant::now();
        let t = k as f64 * dt;
        hw.read(&mut sensors);
        // the tracking reference, if the scenario uses one
        let mut reference = None;
        if sweep {
            let (q, qd, qdd) = scen.sweep_reference(t);
            r = Reference { q, qd, qdd };
            reference = Some(&r);
        } else if excite {
            let (q, qd, qdd) = excitation.reference(&scen.q0, t);
            r = Reference { q, qd, qdd };
            reference = Some(&r);
        } else if teach {
            match Scenario::teach_phase(t) {
                TeachPhase::Return | TeachPhase::Replay | TeachPhase::Done
                    if !recording.is_empty() =>
                {
                    let start = Scenario::teach_end();
                    let rs = Scenario::replay_start();
                    let from = *return_from.get_or_insert(ctrl.telemetry().q);
                    if t < rs {
                        let (q_rec0, _, _) = recording[0];
                        for j in 0..n {
                            let (p, v, a) =
                                crate::scenario::move_between(from[j], q_rec0[j], start, rs, t);
                            r.q[j] = p;
                            r.qd[j] = v;
                            r.qdd[j] = a;
                        }
                    } else {
                        let idx =
                            (((t - rs) * cfg.rate_hz).round() as usize).min(recording.len() - 1);
                        let (q, qd, qdd) = recording[idx];
                        r = Reference { q, qd, qdd };
                    }
                    reference = Some(&r);
                }
                _ => {}
            }
        }
        let cmd = ctrl.step(&sensors, reference);
        let tel = ctrl.telemetry();
        // the hand acts on the true arm
        let q = hw.q().to_vec_array();
        let qd = hw.qd().to_vec_array();
        if let Some(j) = first_non_finite(&q[..n], &qd[..n]) {
            return Err(SimError::NonFinite {
                t,
                joint: robot.joint_names()[j].clone(),
                q: q[j],
                qd: qd[j],
            });
        }
        let mut tau_op = [0.0; MAX_JOINTS];
        let mut force = [0.0; 3];
        let active =
            scen.hand_active(t) && !(teach && Scenario::teach_phase(t) != TeachPhase::Teach);
        match &scen.hand {
            Hand::Joint {
                joints,
                stiffness,
                damping,
                ..
            } if active => {
                let (qt, qdt) = scen.joint_target(t);
                let mut e2 = 0.0;
                let mut f2 = 0.0;
                for &j in joints {
                    let e = qt[j] - q[j];
                    tau_op[j] = stiffness * e + damping * (qdt[j] - qd[j]);
                    e2 += e * e;
                    f2 += tau_op[j] * tau_op[j];
                }
                stats.note_effort(f2.sqrt(), e2.sqrt());
            }
            Hand::Cartesian { stiffness, damping } if active => {
                let x =
                    fk(robot, &mut ws, &q[..n]).map_err(HardwareError::from)?[flange].translation;
                let jac = jacobian(robot, &mut ws, &q[..n], flange).map_err(HardwareError::from)?;
                let mut xd = Vector3::zeros();
                for j in 0..n {
                    for a in 0..3 {
                        xd[a] += jac[(a, j)] * qd[j];
                    }
                }
                let (xt, xdt) = scen.cartesian_target(t);
                let f = (xt - x) * *stiffness + (xdt - xd) * *damping;
                for j in 0..n {
                    tau_op[j] = (0..3).map(|a| jac[(a, j)] * f[a]).sum();
                }
                force = [f.x, f.y, f.z];
                stats.note_effort(f.norm(), (xt - x).norm());
            }
            _ => {}
        }
        for j in 0..n {
            stats.energy += tau_op[j] * qd[j] * dt;
        }
        // metrics on the true state
        for j in 0..n {
            if !driven[j] && !sweep && !teach && !excite {
                stats.hold_err = stats.hold_err.max((q[j] - scen.q0[j]).abs());
            }
        }
        if let Some(rel) = release_time {
            if t >= rel && t < rel + 1.0 {
                let rq = *stats.release_q.get_or_insert(q);
                for j in 0..n {
                    stats.drift_speed = stats.drift_speed.max(qd[j].abs());
                    stats.drift_disp = stats.drift_disp.max((q[j] - rq[j]).abs());
                }
            }
        }
        if teach && Scenario::teach_phase(t) == TeachPhase::Teach {
            recording.push((tel.q, tel.qd, tel.qdd));
        }
        if teach && Scenario::teach_phase(t) == TeachPhase::Replay {
            let idx = (((t - Scenario::replay_start()) * cfg.rate_hz).round() as usize)
                .min(recording.len().max(1) - 1);
            if let Some((qr, _, _)) = recording.get(idx) {
                let mut e = 0.0f64;
                for j in 0..n {
                    e = e.max((q[j] - qr[j]).abs());
                }
                stats.replay_max = stats.replay_max.max(e);
                stats.replay_sq += e * e;
                stats.replay_n += 1;
            }
        }
        let flags = tel.flags.0;
        if flags & SafetyFlags::SATURATIONS != 0 {
            stats.saturations += 1;
        }
        stats.events += (flags & !stats.prev_flags & SafetyFlags::EVENTS).count_ones() as u64;
        stats.prev_flags = flags;
        // the record of this tick
        let to_sink = sink.as_ref().is_some_and(|s| s.wants(k));
        let to_trace = cfg.trace_decimate > 0 && k % cfg.trace_decimate as u64 == 0;
        if to_sink || to_trace {
            rec.tick = k;
            rec.t = t;
            rec.q = q;
            rec.qd = qd;
            rec.q_est = tel.q;
            rec.qd_est = tel.qd;
            rec.qdd_est = tel.qdd;
            rec.tau_operator = tau_op;
            rec.tau_motor_cmd = tel.tau_motor;
            rec.terms = tel.terms;
            for j in 0..n {
                let i = hw.currents(j);
                rec.i_d[j] = i.d;
                rec.i_q[j] = i.q;
                rec.i_d_ref[j] = tel.i_ref[j].d;
                rec.i_q_ref[j] = tel.i_ref[j].q;
                rec.u_d[j] = tel.u[j].d;
                rec.u_q[j] = tel.u[j].q;
                rec.tau_joint[j] = hw.joint_torque(j);
            }
            rec.force_operator = force;
            rec.safety = flags;
            if let (true, Some(s)) = (to_sink, sink.as_mut()) {
                s.tick(&rec).map_err(SimError::Sink)?;
            }
            if to_trace {
                trace.push(rec);
            }
        }
        hw.set_external_torque(&tau_op);
        hw.write(&cmd);
        if let Some(rt) = rt.as_mut() {
            rt.done(k, dt, t0);
        }
        if k % 1000 == 0 {
            if let Some(p) = progress.as_mut() {
                p(k as f64 / ticks as f64);
            }
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    if let Some(j) = first_non_finite(hw.q(), hw.qd()) {
        return Err(SimError::NonFinite {
            t: ticks as f64 * dt,
            joint: robot.joint_names()[j].clone(),
            q: hw.q()[j],
            qd: hw.qd()[j],
        });
    }
    let final_q = hw.q().to_vec();
    let (effort_rms, target_rms) = (
        (stats.effort_sq / stats.effort_n.max(1) as f64).sqrt(),
        (stats.terr_sq / stats.terr_n.max(1) as f64).sqrt(),
    );
    let replay_rms = (stats.replay_sq / stats.replay_n.max(1) as f64).sqrt();
    let reached = match cfg.scenario {
        ScenarioKind::DragJ2 | ScenarioKind::DragRelease => {
            let j = scen.drag_joint;
            let tol = match robot.joint_types()[j] {
                zfd_core::JointType::Revolute => 1f64.to_radians(),
                zfd_core::JointType::Prismatic => 0.01,
            };
            ((final_q[j] - scen.q0[j]) - scen.drag_move).abs() <= tol
        }
        ScenarioKind::Hold => stats.hold_err <= 1e-3,
        ScenarioKind::CartesianDrag => {
            let x = fk(robot, &mut ws, &final_q).map_err(HardwareError::from)?[flange].translation;
            (x - (scen.x0 + scen.dx)).norm() <= 0.01
        }
        ScenarioKind::FrictionSweep | ScenarioKind::Excitation => {
            !ctrl.runaway_fired() && stats.events == 0
        }
        ScenarioKind::TeachReplay => stats.replay_n > 0 && stats.replay_max <= 0.01,
    };
    let summary = Summary {
        scenario: cfg.scenario.name().into(),
        mode: cfg.mode.name().into(),
        duration_s: ticks as f64 * dt,
        reached_target: reached,
        effort_rms,
        effort_peak: stats.effort_peak,
        effort_unit: if matches!(scen.hand, Hand::Cartesian { .. }) {
            "N"
        } else {
            "N*m"
        }
        .into(),
        operator_energy_j: stats.energy,
        target_error_rms: target_rms,
        target_error_max: stats.terr_max,
        final_q,
        max_hold_error: stats.hold_err,
        drift_speed: stats.drift_speed,
        drift_displacement: stats.drift_disp,
        runaway: ctrl.runaway_fired(),
        safety_events: stats.events,
        saturations: stats.saturations,
        deadline_misses: rt.as_ref().map_or(0, |r| r.misses),
        ticks,
        wall_time_s: wall,
        realtime_factor: ticks as f64 * dt / wall.max(1e-12),
        replay_error_max: stats.replay_max,
        replay_error_rms: replay_rms,
        realtime: rt.map(Realtime::finish),
    };
    Ok(RunOutput {
        summary,
        trace,
        joint_names: robot.joint_names().to_vec(),
    })
}

impl Stats {
    fn note_effort(&mut self, effort: f64, target_err: f64) {
        self.effort_sq += effort * effort;
        self.effort_n += 1;
        self.effort_peak = self.effort_peak.max(effort);
        self.terr_sq += target_err * target_err;
        self.terr_n += 1;
        self.terr_max = self.terr_max.max(target_err);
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

/// Histogram with log-spaced bins from 0.1 us to 100 ms (no allocation per sample).
struct Histogram {
    counts: [u64; 64],
    max: f64,
}

impl Histogram {
    const LO: f64 = 0.1;
    const PER_DECADE: f64 = 10.0;

    fn new() -> Self {
        Self {
            counts: [0; 64],
            max: 0.0,
        }
    }

    fn bin(us: f64) -> usize {
        if us <= Self::LO {
            0
        } else {
            (((us / Self::LO).log10() * Self::PER_DECADE).ceil() as usize).min(63)
        }
    }

    fn edge(b: usize) -> f64 {
        Self::LO * 10f64.powf(b as f64 / Self::PER_DECADE)
    }

    fn add(&mut self, us: f64) {
        self.counts[Self::bin(us.max(0.0))] += 1;
        self.max = self.max.max(us);
    }

    fn quantile(&self, p: f64) -> f64 {
        let total: u64 = self.counts.iter().sum();
        let target = (p * total as f64).ceil() as u64;
        let mut acc = 0;
        for (b, &c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= target.max(1) {
                return Self::edge(b).min(self.max);
            }
        }
        self.max
    }

    fn stats(&self) -> [f64; 4] {
        [
            self.quantile(0.5),
            self.quantile(0.99),
            self.quantile(0.999),
            self.max,
        ]
    }
}

/// Pacing to the wall clock: absolute deadlines, sleep then spin.
struct Realtime {
    start: Instant,
    compute: Histogram,
    jitter: Histogram,
    misses: u64,
    fifo: crate::rt::Grant,
    locked: crate::rt::Grant,
}

impl Realtime {
    fn start() -> Self {
        let (fifo, locked) = crate::rt::try_realtime();
        Self {
            start: Instant::now(),
            compute: Histogram::new(),
            jitter: Histogram::new(),
            misses: 0,
            fifo,
            locked,
        }
    }

    fn wait(&mut self, k: u64, dt: f64) {
        let deadline = self.start + Duration::from_secs_f64(k as f64 * dt);
        let now = Instant::now();
        if deadline > now {
            let left = deadline - now;
            if left > Duration::from_micros(80) {
                std::thread::sleep(left - Duration::from_micros(60));
            }
            while Instant::now() < deadline {
                std::hint::spin_loop();
            }
        }
        let late = Instant::now().saturating_duration_since(deadline);
        self.jitter.add(late.as_secs_f64() * 1e6);
    }

    fn done(&mut self, k: u64, dt: f64, t0: Instant) {
        let end = Instant::now();
        self.compute.add((end - t0).as_secs_f64() * 1e6);
        let next = self.start + Duration::from_secs_f64((k + 1) as f64 * dt);
        if end > next {
            self.misses += 1;
        }
    }

    fn finish(self) -> JitterStats {
        let hist = self
            .jitter
            .counts
            .iter()
            .enumerate()
            .filter(|(_, &c)| c > 0)
            .map(|(b, &c)| (Histogram::edge(b), c))
            .collect();
        JitterStats {
            compute_us: self.compute.stats(),
            period_jitter_us: self.jitter.stats(),
            jitter_histogram: hist,
            sched_fifo: self.fifo.is_ok(),
            memory_locked: self.locked.is_ok(),
            sched_fifo_refused: self.fifo.err(),
            memory_lock_refused: self.locked.err(),
        }
    }
}
