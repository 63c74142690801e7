//! The controller of the 10 kHz loop: state estimation from encoder counts,
//! the zero-force-drag compensator, safety, torque -> current reference and
//! the FOC current loops.

use alloc::vec::Vec;
use zfd_core::{Compensator, Gains, Mode, ModelError, Robot, SignModel, Workspace};
use zfd_pmsm::{CurrentController, CurrentStrategy, Dq, Pmsm};

use crate::collision::{CollisionConfig, CollisionDetector};
pub use crate::estimator::Estimator;
use crate::estimator::StateEstimator;
use crate::fall::{FallCause, FallConfig, FallDetector};
use crate::guiding::{GuideHold, GuideHoldConfig, Guiding};
use crate::hardware::{
    check_has_mass, current_loop, motor_params_for, DriveCommand, DriveMode, HardwareError, Sensors,
};
use crate::observer::{MomentumObserver, ObserverConfig};
use crate::record::{JointArray, TermsRecord, MAX_JOINTS};
use crate::safety::SafetyFlags;
use crate::startup::{Startup, StartupConfig};

/// Safety settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyConfig {
    /// Margin inside the position limits where the virtual wall starts
    /// \[rad or m\]; a joint whose range is shorter than 4 margins gets a
    /// quarter of its range instead (a gripper finger's 0.04 m).
    pub wall_margin: f64,
    /// Wall stiffness \[N*m/rad\] and damping \[N*m*s/rad\].
    pub wall_stiffness: f64,
    /// Wall damping \[N*m*s/rad\].
    pub wall_damping: f64,
    /// Fraction of the velocity limit above which damping is added.
    pub velocity_fraction: f64,
    /// Damping added above it \[N*m*s/rad\].
    pub velocity_damping: f64,
    /// Runaway detector: minimum speed \[rad/s\] ...
    pub runaway_speed: f64,
    /// ... estimated external torque opposing the motion by more than this
    /// fraction of the joint's Coulomb level (+ 0.05 N*m) ...
    pub runaway_torque_fraction: f64,
    /// ... for this long \[s\] while speeding up.
    pub runaway_time: f64,
    /// Damping of the braking that follows a runaway \[N*m*s/rad\].
    pub brake_damping: f64,
    /// Whether the runaway detector is on.
    pub runaway_detection: bool,
    /// The fall detector.
    pub fall: FallConfig,
    /// The collision detector.
    pub collision: CollisionConfig,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            wall_margin: 0.05,
            wall_stiffness: 200.0,
            wall_damping: 20.0,
            velocity_fraction: 0.8,
            velocity_damping: 20.0,
            runaway_speed: 0.02,
            runaway_torque_fraction: 0.2,
            runaway_time: 0.1,
            brake_damping: 30.0,
            runaway_detection: true,
            fall: FallConfig::default(),
            collision: CollisionConfig::default(),
        }
    }
}

impl SafetyConfig {
    /// The defaults for a compensation mode: every detector on, but the
    /// fall detector in [`Mode::Full`] only. In `gravity` and
    /// `gravity-friction` the hand carries the arm's inertia (and in
    /// `gravity` its friction): a drag's push then shows in the momentum
    /// observer as a torque of a fifth of the arm's gravity, shaped like it
    /// (the joints it does not push are held by their static friction in
    /// the ratio of the inertia coupling, which is close to gravity's),
    /// and the detector cannot tell it from a 20 % mass error (measured on
    /// the paper arm's drag-j2: 3.9 N*m against |G| = 19.6 N*m).
    ///
    /// The collision detector's thresholds are doubled in those modes: the
    /// hand also stops the arm's inertia (and its friction), and at the
    /// end of a taught segment its torque against the motion reaches the
    /// full mode's thresholds.
    pub fn for_mode(mode: Mode) -> Self {
        let mut s = Self::default();
        s.fall.enabled = mode == Mode::Full;
        if mode != Mode::Full {
            s.collision.min_torque *= 2.0;
            s.collision.share *= 2.0;
        }
        s
    }
}

/// A reference trajectory sample for the tracking mode \[rad, rad/s, rad/s^2\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// Position.
    pub q: JointArray,
    /// Velocity.
    pub qd: JointArray,
    /// Acceleration.
    pub qdd: JointArray,
}

/// Settings of the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Compensation mode.
    pub mode: Mode,
    /// Gains (default: the mode's).
    pub gains: Gains,
    /// Gains joint by joint, in place of `gains` (`None`: `gains` for
    /// every joint).
    pub joint_gains: Option<Vec<Gains>>,
    /// Sign model of the Coulomb compensation.
    pub sign: SignModel,
    /// Estimator.
    pub estimator: Estimator,
    /// Safety.
    pub safety: SafetyConfig,
    /// Control period \[s\].
    pub period: f64,
    /// Tracking (computed torque) stiffness \[1/s^2\] and damping \[1/s\], used
    /// when a reference is given: `qdd_cmd = qdd_ref + kp e + kd e_dot`.
    pub tracking_kp: f64,
    /// Tracking damping \[1/s\].
    pub tracking_kd: f64,
    /// What the drives take: dq voltages from the controller's own FOC
    /// (default) or motor torque set-points for the drives' current loops.
    pub drive_mode: DriveMode,
    /// When the controller compensates: always (default), or while the
    /// guiding button is held (released: hold the pose, then brake).
    pub guiding: Guiding,
    /// The hold after the guiding button is released.
    pub guide_hold: GuideHoldConfig,
    /// The momentum observer of the external torque.
    pub observer: ObserverConfig,
    /// The start-up (breakaway) compensation of joints at rest.
    pub startup: StartupConfig,
}

impl ControllerConfig {
    /// Defaults for a mode.
    pub fn for_mode(mode: Mode) -> Self {
        Self {
            mode,
            gains: loop_gains(mode),
            joint_gains: None,
            sign: SignModel::Tanh {
                velocity_scale: 0.01,
            },
            estimator: Estimator::for_mode(mode),
            safety: SafetyConfig::for_mode(mode),
            period: 1e-4,
            tracking_kp: 400.0,
            tracking_kd: 40.0,
            drive_mode: DriveMode::Voltage,
            guiding: Guiding::Always,
            guide_hold: GuideHoldConfig::default(),
            observer: ObserverConfig::default(),
            startup: StartupConfig::default(),
        }
    }
}

/// Inertia gain of the loop's `full` mode.
///
/// The paper's model has `ki = 1`: the arm's apparent inertia `M (1 - ki)`
/// is then zero, and against a massless hand no loop with a lag is stable
/// at it (the hand's damping `c` against an apparent inertia under about
/// `c` times the loop's lag excites it; docs/architecture.md, "The inertia
/// term"). A real operator's arm brings its own inertia, and with it the
/// kinematic estimator's loop is stable at `ki = 1` (0.3 kg*m^2 on the
/// paper arm's joint 2; "The operator's inertia" there). With
/// the kinematic estimator (12 ms of lag) the effort grows again above
/// `ki = 0.6` and at 1 drag-j2's free joints wander by 0.2 rad; with the
/// model's ([`crate::EstimatorKind::Model`], the default in `full`) it
/// falls down to `ki` = 0.8-0.9, and the loop is stable to 0.92 and
/// oscillates from 0.94. The gain stays at 0.6 for the detectors: the
/// lighter the arm, the faster a mass error moves it, and above 0.6 the
/// fall detector misses a model 20 % heavier than the arm (its free joints
/// rise by 2 to 2.7 rad on the paper arm, with either estimator).
/// `--inertia-gain` sets another value (at 0.8 drag-j2's effort after
/// breakaway is 38 % of gravity and friction compensation's, for a model
/// known to a few per cent).
pub const FULL_MODE_INERTIA_GAIN: f64 = 0.6;

/// The gains the loop uses for a mode: the mode's, with
/// [`FULL_MODE_INERTIA_GAIN`] in `full`.
pub fn loop_gains(mode: Mode) -> Gains {
    let mut g = Gains::for_mode(mode);
    if mode == Mode::Full {
        g.inertia = FULL_MODE_INERTIA_GAIN;
    }
    g
}

/// What the controller did in one tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct Telemetry {
    /// Estimated positions.
    pub q: JointArray,
    /// Estimated velocities.
    pub qd: JointArray,
    /// Estimated accelerations.
    pub qdd: JointArray,
    /// Compensator terms.
    pub terms: TermsRecord,
    /// Final motor torque command \[N*m motor side\].
    pub tau_motor: JointArray,
    /// Current references \[A\].
    pub i_ref: [Dq; MAX_JOINTS],
    /// Measured dq currents \[A\].
    pub i_meas: [Dq; MAX_JOINTS],
    /// Commanded voltages \[V\].
    pub u: [Dq; MAX_JOINTS],
    /// Estimated external torque, low-pass filtered \[N*m\].
    pub tau_ext: JointArray,
    /// External torque by the momentum observer \[N*m\].
    pub tau_obs: JointArray,
    /// Safety bits.
    pub flags: SafetyFlags,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Normal,
    Braking,
    Holding,
    /// A fall or a collision: the hold of a pose, then the brakes.
    SafeHold,
    Stopped,
}

/// The first safety reaction of a run: what stopped the drag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyEvent {
    /// A joint sped up against the external torque (over-compensation):
    /// braked to rest and held there.
    Runaway {
        /// The joint (index from 0).
        joint: usize,
    },
    /// The arm accelerated with no operator (see `FallConfig`): held where
    /// the fall began, then braked.
    Fall(FallCause),
    /// A collision: held where it was detected, then braked.
    Collision {
        /// The joint whose residual crossed its threshold first.
        joint: usize,
    },
}

mod reactions;
mod start_up;

/// The zero-force-drag controller. One [`Controller::step`] per period.
#[derive(Debug)]
pub struct Controller {
    cfg: ControllerConfig,
    n: usize,
    comp: Compensator,
    tracker: Compensator,
    motors: Vec<Pmsm>,
    foc: Vec<CurrentController>,
    strategy: Vec<CurrentStrategy>,
    gear: JointArray,
    lower: JointArray,
    upper: JointArray,
    wall_margin: JointArray,
    vmax: JointArray,
    tau_max_motor: JointArray,
    /// Effort limits, joint side \[N*m or N\].
    effort: JointArray,
    coulomb: JointArray,
    counts_to_rad: f64,
    est: StateEstimator,
    q: JointArray,
    qd: JointArray,
    qdd: JointArray,
    tau_ext: JointArray,
    runaway_timer: JointArray,
    phase: Phase,
    hold_q: JointArray,
    rest_timer: f64,
    runaway_fired: bool,
    event: Option<SafetyEvent>,
    fall: FallDetector,
    /// The fastest joint when the fall detector fired.
    fall_joint: usize,
    collision: CollisionDetector,
    /// The flange's Jacobian, 6 x n, world frame (rows: linear, angular),
    /// computed when the fall detector fits.
    flange_jac: [JointArray; 6],
    telemetry: Telemetry,
    /// The model's workspace, for the hold's inertia (`Guiding::Button`).
    ws: Workspace,
    /// Rotor inertia seen at each joint, `Jm r^2`.
    armature: JointArray,
    /// The hold while the guiding button is released.
    hold: Option<GuideHold>,
    /// The momentum observer.
    observer: MomentumObserver,
    /// The model's `G + C qd + F` at the estimate (this tick).
    nonlinear: JointArray,
    /// The model's `G` at the estimate (this tick).
    gravity_model: JointArray,
    /// Rotor viscous loss seen at each joint, `r^2 b` \[N*m*s/rad\].
    rotor_damping: JointArray,
    /// The start-up compensation.
    startup: Startup,
    /// The diagonal of the mass matrix with the rotors, `M_jj`, at the
    /// last tick's estimate.
    inertia_diag: JointArray,
}

impl Controller {
    /// A controller for `model`, whose motor encoders have `counts_per_rev`.
    pub fn new(
        model: &Robot,
        counts_per_rev: u64,
        cfg: ControllerConfig,
    ) -> Result<Self, HardwareError> {
        let n = model.dof();
        if n > MAX_JOINTS {
            return Err(HardwareError::TooManyJoints {
                found: n,
                max: MAX_JOINTS,
            });
        }
        if !(cfg.period > 0.0 && cfg.period.is_finite()) {
            return Err(HardwareError::InvalidSetting {
                what: "period",
                value: cfg.period,
                reason: "must be > 0",
            });
        }
        if counts_per_rev == 0 {
            return Err(HardwareError::InvalidSetting {
                what: "encoder counts per revolution",
                value: 0.0,
                reason: "must be > 0",
            });
        }
        if let Some((what, value, reason)) = cfg.startup.invalid() {
            return Err(HardwareError::InvalidSetting {
                what,
                value,
                reason,
            });
        }
        let mut comp = Compensator::new(model, cfg.mode)
            .with_gains(cfg.gains)?
            .with_sign_model(cfg.sign)?;
        if let Some(g) = &cfg.joint_gains {
            comp = comp.with_joint_gains(g)?;
        }
        // tracking is computed torque on the full model, whatever the drag mode
        let tracker = Compensator::new(model, Mode::Full).with_sign_model(cfg.sign)?;
        let mut motors = Vec::with_capacity(n);
        let mut foc = Vec::with_capacity(n);
        let mut strategy = Vec::with_capacity(n);
        let fs = 1.0 / cfg.period;
        for j in 0..n {
            let p = motor_params_for(model, j)?;
            let m = Pmsm::new(p).map_err(|source| HardwareError::Motor { joint: j, source })?;
            let (f, s) = current_loop(&m, j, fs)?;
            foc.push(f);
            strategy.push(s);
            motors.push(m);
        }
        let mut gear = [1.0; MAX_JOINTS];
        let mut lower = [f64::NEG_INFINITY; MAX_JOINTS];
        let mut upper = [f64::INFINITY; MAX_JOINTS];
        let mut vmax = [f64::INFINITY; MAX_JOINTS];
        let mut wall_margin = [0.0; MAX_JOINTS];
        let mut tau_max_motor = [f64::INFINITY; MAX_JOINTS];
        let mut effort = [f64::INFINITY; MAX_JOINTS];
        let mut coulomb = [0.0; MAX_JOINTS];
        for j in 0..n {
            gear[j] = model.drive()[j].gear_ratio;
            let l = model.limits()[j];
            lower[j] = l.lower;
            upper[j] = l.upper;
            wall_margin[j] = cfg.safety.wall_margin.min(0.25 * (l.upper - l.lower));
            vmax[j] = l.velocity;
            tau_max_motor[j] = l.effort / gear[j];
            effort[j] = l.effort;
            let f = model.friction()[j];
            coulomb[j] = f.coulomb_positive.max(f.coulomb_negative);
        }
        let mut armature = [0.0; MAX_JOINTS];
        for (j, a) in model.armature().into_iter().enumerate().take(n) {
            armature[j] = a;
        }
        let mut rotor_damping = [0.0; MAX_JOINTS];
        for j in 0..n {
            rotor_damping[j] = gear[j] * gear[j] * motors[j].params().viscous_loss;
        }
        let startup = Startup::new(cfg.startup, model.friction(), comp.joint_gains());
        Ok(Self {
            n,
            comp,
            tracker,
            motors,
            foc,
            strategy,
            gear,
            lower,
            upper,
            wall_margin,
            vmax,
            tau_max_motor,
            effort,
            coulomb,
            counts_to_rad: core::f64::consts::TAU / counts_per_rev as f64,
            est: StateEstimator::new(cfg.estimator),
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            qdd: [0.0; MAX_JOINTS],
            tau_ext: [0.0; MAX_JOINTS],
            runaway_timer: [0.0; MAX_JOINTS],
            phase: Phase::Normal,
            hold_q: [0.0; MAX_JOINTS],
            rest_timer: 0.0,
            runaway_fired: false,
            event: None,
            fall: FallDetector::new(),
            fall_joint: 0,
            collision: CollisionDetector::new(),
            flange_jac: [[0.0; MAX_JOINTS]; 6],
            telemetry: Telemetry::default(),
            ws: Workspace::new(model),
            armature,
            hold: None,
            observer: MomentumObserver::new(&cfg.observer),
            nonlinear: [0.0; MAX_JOINTS],
            gravity_model: [0.0; MAX_JOINTS],
            rotor_damping,
            startup,
            inertia_diag: [0.0; MAX_JOINTS],
            cfg,
        })
    }

    /// Whether the runaway detector has fired in this run.
    pub fn runaway_fired(&self) -> bool {
        self.runaway_fired
    }

    /// The first safety reaction of the run, if any.
    pub fn safety_event(&self) -> Option<SafetyEvent> {
        self.event
    }

    /// The last tick's telemetry.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// The settings.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// One control period: read the sensors, estimate, compensate, run the
    /// current loops; returns the command to write. With `reference`, the
    /// controller tracks it (computed torque on the model) instead of
    /// compensating for drag.
    pub fn step(&mut self, s: &Sensors, reference: Option<&Reference>) -> DriveCommand {
        let mut cmd = DriveCommand {
            mode: self.cfg.drive_mode,
            ..DriveCommand::default()
        };
        // 1. decode and check the sensors
        let mut q_meas = [0.0; MAX_JOINTS];
        let mut i_dq = [Dq::default(); MAX_JOINTS];
        if !self.decode(s, &mut q_meas, &mut i_dq) || self.phase == Phase::Stopped {
            self.sensor_stop();
            cmd.brake = true;
            return cmd;
        }
        // 2. estimate
        let delivered = self.delivered(&i_dq);
        self.estimate(&q_meas, &delivered);
        // 3. compensate (or track)
        let tracking = reference.is_some();
        let mut tau_joint = [0.0; MAX_JOINTS];
        let mut tau_model = [0.0; MAX_JOINTS];
        if !self.compensate(reference, &mut tau_joint, &mut tau_model) {
            // finite inputs of the right length cannot fail; be safe anyway
            self.phase = Phase::Stopped;
            cmd.brake = true;
            self.telemetry.flags = SafetyFlags::SENSOR_FAULT | SafetyFlags::BRAKED;
            return cmd;
        }
        let compensating = self.cfg.guiding == Guiding::Always || s.guide_button;
        if self.cfg.startup.enabled && self.phase == Phase::Normal {
            self.start_up(reference, compensating, &mut tau_joint, &mut tau_model);
        }
        if !tracking {
            self.estimate_external_torque(&tau_model, &delivered);
        }
        self.observe(&delivered);
        // with the guiding button the operator's hand is on the arm while
        // it compensates, and the button's release holds it: no fall to
        // look for
        let always_on = self.cfg.guiding == Guiding::Always;
        if !tracking && always_on && self.phase == Phase::Normal && self.cfg.safety.fall.enabled {
            self.detect_fall();
        }
        self.detect_collision(!tracking && compensating);
        let mut flags = SafetyFlags::empty();
        if self.phase == Phase::SafeHold {
            self.refine_fall();
            cmd.brake = self.step_hold(&q_meas, &mut tau_joint);
            flags |= match self.event {
                Some(SafetyEvent::Collision { .. }) => SafetyFlags::COLLISION,
                _ => SafetyFlags::FALL,
            };
        }
        // the guiding button: released, hold the pose (then brake)
        if !tracking && self.cfg.guiding == Guiding::Button && self.phase == Phase::Normal {
            cmd.brake = self.guide(s.guide_button, &q_meas, &mut tau_joint);
        }
        // 4. safety
        if !tracking && self.phase == Phase::Normal {
            flags |= self.limit(&mut tau_joint);
        }
        flags |= self.brake(&mut tau_joint);
        // 5. motor torque, saturation, current reference, FOC (voltage mode)
        flags |= self.drive(s, &tau_joint, &i_dq);
        cmd.tau_motor = self.telemetry.tau_motor;
        if self.cfg.drive_mode == DriveMode::Voltage {
            cmd.u_dq = self.telemetry.u;
        }
        let t = &mut self.telemetry;
        t.q = self.q;
        t.qd = self.qd;
        t.qdd = self.qdd;
        t.i_meas = i_dq;
        t.tau_ext = self.tau_ext;
        if cmd.brake {
            flags |= SafetyFlags::BRAKED;
        }
        t.flags = flags;
        cmd
    }

    /// Decodes the sensors: the joint angles from the encoder counts into
    /// `q_meas`, the dq currents from the phase currents into `i_dq`;
    /// `false` (and no currents) when a value is NaN or out of range.
    #[inline]
    fn decode(&self, s: &Sensors, q_meas: &mut JointArray, i_dq: &mut [Dq; MAX_JOINTS]) -> bool {
        let mut sensor_ok = true;
        for j in 0..self.n {
            let c = s.encoder_counts[j];
            let theta_m = c as f64 * self.counts_to_rad;
            q_meas[j] = theta_m / self.gear[j];
            let a = s.i_abc[j];
            let lim = 3.0 * self.motors[j].params().max_current;
            if c == i64::MAX || c == i64::MIN || !q_meas[j].is_finite() || q_meas[j].abs() > 1e3 {
                sensor_ok = false;
            }
            if !(a.a.is_finite() && a.b.is_finite() && a.c.is_finite())
                || a.a.abs() > lim
                || a.b.abs() > lim
            {
                sensor_ok = false;
            }
        }
        if !sensor_ok {
            return false;
        }
        for j in 0..self.n {
            let np = self.motors[j].params().pole_pairs;
            let theta_m = s.encoder_counts[j] as f64 * self.counts_to_rad;
            let theta_e = zfd_pmsm::electrical_angle(np, theta_m);
            i_dq[j] = zfd_pmsm::park(zfd_pmsm::clarke(s.i_abc[j]), theta_e);
        }
        true
    }

    /// The safe stop of a sensor fault (and every tick after it): current
    /// loops reset, no voltage (the caller engages the brakes).
    fn sensor_stop(&mut self) {
        self.phase = Phase::Stopped;
        for foc in &mut self.foc {
            foc.reset();
        }
        self.telemetry.flags = SafetyFlags::SENSOR_FAULT | SafetyFlags::BRAKED;
        self.telemetry.u = [Dq::default(); MAX_JOINTS];
        self.telemetry.tau_motor = [0.0; MAX_JOINTS];
    }

    /// One step of the [`Estimator`] on the measured angles (the first
    /// step starts it at them) and the motors' torque (`delivered`, less
    /// the rotors' viscous loss at the last estimate).
    #[inline]
    fn estimate(&mut self, q_meas: &JointArray, delivered: &JointArray) {
        let mut tau = [0.0; MAX_JOINTS];
        for j in 0..self.n {
            tau[j] = delivered[j] - self.rotor_damping[j] * self.qd[j];
        }
        self.est.step(q_meas, &tau, self.n, self.cfg.period);
        (self.q, self.qd, self.qdd) = (self.est.q, self.est.qd, self.est.qdd);
    }

    /// The compensator's joint torque at the estimate (drag), or computed
    /// torque toward `reference` (tracking); its terms go into the
    /// telemetry. Writes the joint torque into `tau_joint` and the model's
    /// nominal joint torque into `tau_model`; `false` if the compensator
    /// refused the state.
    #[inline]
    fn compensate(
        &mut self,
        reference: Option<&Reference>,
        tau_joint: &mut JointArray,
        tau_model: &mut JointArray,
    ) -> bool {
        let n = self.n;
        let (q, qd, qdd) = (&self.q[..n], &self.qd[..n], &self.qdd[..n]);
        let mut qdd_cmd = [0.0; MAX_JOINTS];
        if let Some(r) = reference {
            for j in 0..n {
                qdd_cmd[j] = r.qdd[j]
                    + self.cfg.tracking_kp * (r.q[j] - q[j])
                    + self.cfg.tracking_kd * (r.qd[j] - qd[j]);
            }
        } else {
            qdd_cmd[..n].copy_from_slice(qdd);
        }
        let comp = if reference.is_some() {
            &mut self.tracker
        } else {
            &mut self.comp
        };
        let Ok(terms) = comp.compute(q, qd, &qdd_cmd[..n]) else {
            return false;
        };
        // straight into the telemetry (its first n entries; the rest stay 0)
        let rec = &mut self.telemetry.terms;
        for j in 0..n {
            rec.gravity[j] = terms.gravity[j];
            rec.coulomb[j] = terms.coulomb[j];
            rec.viscous[j] = terms.viscous[j];
            rec.inertial[j] = terms.inertial[j];
            rec.coriolis[j] = terms.coriolis[j];
            rec.rotor[j] = terms.rotor[j];
            tau_joint[j] = terms.tau_joint[j];
        }
        for j in 0..n {
            tau_model[j] = terms.nominal_joint[j];
            self.nonlinear[j] = terms.nominal_nonlinear[j];
            self.gravity_model[j] = terms.nominal_gravity[j];
        }
        true
    }

    /// The joint torque the motors deliver through the gears, `r Te`, from
    /// the measured currents `i_dq`.
    #[inline]
    fn delivered(&self, i_dq: &[Dq; MAX_JOINTS]) -> JointArray {
        let mut d = [0.0; MAX_JOINTS];
        for j in 0..self.n {
            d[j] = self.gear[j] * self.motors[j].torque(i_dq[j]);
        }
        d
    }

    /// The estimated external torque, low-pass filtered (10 ms): what the
    /// model says the motion needs (`tau_model`) minus what the motors
    /// deliver (`delivered`). The runaway detector reads it.
    #[inline]
    fn estimate_external_torque(&mut self, tau_model: &JointArray, delivered: &JointArray) {
        let dt = self.cfg.period;
        let alpha = dt / (dt + 0.01);
        for j in 0..self.n {
            let est = tau_model[j] - delivered[j];
            self.tau_ext[j] += alpha * (est - self.tau_ext[j]);
        }
    }

    /// One step of the momentum observer on the motors' torque
    /// (`delivered`, less the rotors' viscous loss) and the model at the
    /// estimate; its residual into the telemetry.
    #[inline]
    fn observe(&mut self, delivered: &JointArray) {
        let n = self.n;
        let mut tau = [0.0; MAX_JOINTS];
        for j in 0..n {
            tau[j] = delivered[j] - self.rotor_damping[j] * self.qd[j];
        }
        // a state the compensator took is finite: CRBA cannot fail on it
        if let Ok(h) = zfd_core::mass_matrix(self.comp.robot(), &mut self.ws, &self.q[..n]) {
            let arm = &self.armature;
            let m = |i: usize, j: usize| h[(i, j)] + if i == j { arm[i] } else { 0.0 };
            for j in 0..n {
                self.inertia_diag[j] = m(j, j);
            }
            self.observer
                .step(m, &self.qd, &tau, &self.nonlinear, n, self.cfg.period);
            if self.est.uses_model() {
                let r = self.observer.residual();
                self.est.set_model(m, r, &self.nonlinear, n);
            }
        }
        self.telemetry.tau_obs = *self.observer.residual();
    }

    /// The limits of the drag: virtual walls, the velocity limit's damping,
    /// and the runaway detector (which starts the braking). Adds to
    /// `tau_joint`; returns the safety bits.
    #[inline]
    fn limit(&mut self, tau_joint: &mut JointArray) -> SafetyFlags {
        let n = self.n;
        let dt = self.cfg.period;
        let sc = self.cfg.safety;
        let (q, qd, qdd) = (&self.q, &self.qd, &self.qdd);
        let mut flags = SafetyFlags::empty();
        for j in 0..n {
            let lo = self.lower[j] + self.wall_margin[j];
            let hi = self.upper[j] - self.wall_margin[j];
            if q[j] < lo {
                tau_joint[j] += sc.wall_stiffness * (lo - q[j]) - sc.wall_damping * qd[j].min(0.0);
                flags |= SafetyFlags::WALL;
            } else if q[j] > hi {
                tau_joint[j] += sc.wall_stiffness * (hi - q[j]) - sc.wall_damping * qd[j].max(0.0);
                flags |= SafetyFlags::WALL;
            }
            let vl = sc.velocity_fraction * self.vmax[j];
            if qd[j].abs() > vl {
                tau_joint[j] -= sc.velocity_damping * (qd[j].abs() - vl) * qd[j].signum();
                flags |= SafetyFlags::VELOCITY_LIMIT;
            }
            if sc.runaway_detection {
                // Runaway: the joint speeds up while the estimated
                // external torque opposes the motion, i.e. the energy
                // comes from the drive (over-compensation), not the hand.
                let opposing = self.tau_ext[j] * qd[j].signum()
                    < -(sc.runaway_torque_fraction * self.coulomb[j] + 0.05);
                let speeding_up = qd[j] * qdd[j] > 0.0 && qd[j].abs() > sc.runaway_speed;
                if opposing && speeding_up {
                    self.runaway_timer[j] += dt;
                } else {
                    self.runaway_timer[j] = 0.0;
                }
                if self.runaway_timer[j] >= sc.runaway_time && self.phase == Phase::Normal {
                    self.phase = Phase::Braking;
                    self.runaway_fired = true;
                    self.event.get_or_insert(SafetyEvent::Runaway { joint: j });
                }
            }
        }
        flags
    }

    /// After a runaway: brakes the arm (gravity + damping) until it rests,
    /// then holds it where it came to rest. Replaces `tau_joint`; returns
    /// the safety bits.
    #[inline]
    fn brake(&mut self, tau_joint: &mut JointArray) -> SafetyFlags {
        let n = self.n;
        let dt = self.cfg.period;
        let sc = self.cfg.safety;
        let gravity = &self.telemetry.terms.gravity;
        let (q, qd) = (&self.q, &self.qd);
        match self.phase {
            Phase::Braking => {
                let mut at_rest = true;
                for j in 0..n {
                    tau_joint[j] = gravity[j] - sc.brake_damping * qd[j];
                    if qd[j].abs() > 0.01 {
                        at_rest = false;
                    }
                }
                if at_rest {
                    self.rest_timer += dt;
                } else {
                    self.rest_timer = 0.0;
                }
                if self.rest_timer > 0.05 {
                    self.phase = Phase::Holding;
                    self.hold_q = self.q;
                }
                SafetyFlags::RUNAWAY
            }
            Phase::Holding => {
                for j in 0..n {
                    tau_joint[j] =
                        gravity[j] + 100.0 * (self.hold_q[j] - q[j]) - sc.brake_damping * qd[j];
                }
                SafetyFlags::RUNAWAY
            }
            _ => SafetyFlags::empty(),
        }
    }

    /// The drives: joint torque to motor torque (saturated), current
    /// reference (MTPA or id = 0) and, in [`DriveMode::Voltage`], FOC on the
    /// measured currents `i_dq`; the current references, voltages (zero in
    /// torque mode: the drives' own) and motor torques into the telemetry.
    /// Returns the saturation and fault bits.
    #[inline]
    fn drive(
        &mut self,
        s: &Sensors,
        tau_joint: &JointArray,
        i_dq: &[Dq; MAX_JOINTS],
    ) -> SafetyFlags {
        let mut flags = SafetyFlags::empty();
        let mut tau_motor = [0.0; MAX_JOINTS];
        for j in 0..self.n {
            let mut tm = tau_joint[j] / self.gear[j];
            let lim = self.tau_max_motor[j];
            if tm.abs() > lim {
                tm = tm.clamp(-lim, lim);
                flags |= SafetyFlags::TORQUE_SATURATED;
            }
            tau_motor[j] = tm;
            let iref = match self.motors[j].current_reference(tm, self.strategy[j]) {
                Ok(r) => {
                    if r.limited {
                        flags |= SafetyFlags::CURRENT_SATURATED;
                    }
                    r.current
                }
                Err(_) => Dq::default(),
            };
            if self.cfg.drive_mode == DriveMode::Torque {
                // the drive closes its own current loop on this set-point
                self.telemetry.i_ref[j] = iref;
                self.telemetry.u[j] = Dq::default();
                continue;
            }
            let theta_m = s.encoder_counts[j] as f64 * self.counts_to_rad;
            let w_m = self.gear[j] * self.qd[j];
            let out = self.foc[j].step_dq(i_dq[j], theta_m, w_m, iref);
            if out.voltage_limited {
                flags |= SafetyFlags::VOLTAGE_SATURATED;
            }
            if out.current_limited {
                flags |= SafetyFlags::CURRENT_SATURATED;
            }
            if out.fault.is_some() {
                flags |= SafetyFlags::SENSOR_FAULT;
            }
            self.telemetry.i_ref[j] = out.current_ref;
            self.telemetry.u[j] = out.voltage;
        }
        self.telemetry.tau_motor = tau_motor;
        flags
    }
}

/// Checks a model can be driven by the loop (used by the CLI before a run):
/// the joint count, that it has mass, the encoder, and
/// [`Robot::check_drives`] (a motor for every joint; no placeholder drive
/// that cannot hold the arm). The simulation (`zfd::run`) also checks the mass matrix at
/// the scenario's start pose (`zfd::check_start`).
pub fn check_model(robot: &Robot) -> Result<(), HardwareError> {
    if robot.dof() > MAX_JOINTS {
        return Err(HardwareError::TooManyJoints {
            found: robot.dof(),
            max: MAX_JOINTS,
        });
    }
    check_has_mass(robot)?;
    if robot.encoder_counts_per_rev() == Some(0) {
        return Err(ModelError::InvalidParameter {
            what: "encoder counts per revolution",
            name: robot.name().into(),
            value: 0.0,
            reason: "must be > 0",
        }
        .into());
    }
    // every joint has its motor, and no placeholder drive too weak to hold
    // the arm (a run that saturates on every tick is refused, not run)
    robot.check_drives()?;
    Ok(())
}
