//! The controller of the 10 kHz loop: state estimation from encoder counts,
//! the zero-force-drag compensator, safety, torque -> current reference and
//! the FOC current loops.

use zfd_core::{Compensator, Gains, Mode, ModelError, Robot, SignModel};
use zfd_pmsm::{CurrentController, CurrentStrategy, Dq, FocConfig, Pmsm};

use crate::hardware::{motor_params_for, DriveCommand, HardwareError, Sensors};
use crate::record::{JointArray, TermsRecord, MAX_JOINTS};

/// Safety and saturation bits of one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SafetyFlags(pub u32);

impl SafetyFlags {
    /// A virtual wall (position limit) pushed back.
    pub const WALL: u32 = 1;
    /// The velocity limit added damping.
    pub const VELOCITY_LIMIT: u32 = 2;
    /// A motor torque was saturated.
    pub const TORQUE_SATURATED: u32 = 4;
    /// A current reference was limited.
    pub const CURRENT_SATURATED: u32 = 8;
    /// An inverter voltage limit was active.
    pub const VOLTAGE_SATURATED: u32 = 16;
    /// The runaway detector fired (the arm is being brought to rest).
    pub const RUNAWAY: u32 = 32;
    /// A sensor value was NaN or out of range: safe stop.
    pub const SENSOR_FAULT: u32 = 64;
    /// The brakes are engaged.
    pub const BRAKED: u32 = 128;
    /// Any saturation bit.
    pub const SATURATIONS: u32 =
        Self::TORQUE_SATURATED | Self::CURRENT_SATURATED | Self::VOLTAGE_SATURATED;
    /// Any safety-event bit.
    pub const EVENTS: u32 = Self::WALL | Self::VELOCITY_LIMIT | Self::RUNAWAY | Self::SENSOR_FAULT;
}

/// The state estimator: a third-order tracking observer per joint on the
/// encoder angle,
///
/// ```text
/// e = q_meas - q_hat
/// q_hat   += dt (qd_hat  + 3 wo e)
/// qd_hat  += dt (qdd_hat + 3 wo^2 e)
/// qdd_hat += dt wo^3 e
/// ```
///
/// (all three poles at `-wo`), which differentiates the quantised angle
/// without the noise of a raw finite difference; its lag is about `3 / wo`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    /// Observer bandwidth `wo` \[rad/s\].
    pub bandwidth: f64,
}

impl Default for Estimator {
    /// `wo = 2 pi 40 Hz`.
    fn default() -> Self {
        Self {
            bandwidth: core::f64::consts::TAU * 40.0,
        }
    }
}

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
        }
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
}

impl ControllerConfig {
    /// Defaults for a mode.
    pub fn for_mode(mode: Mode) -> Self {
        Self {
            mode,
            gains: loop_gains(mode),
            sign: SignModel::Tanh {
                velocity_scale: 0.01,
            },
            estimator: Estimator::default(),
            safety: SafetyConfig::default(),
            period: 1e-4,
            tracking_kp: 400.0,
            tracking_kd: 40.0,
        }
    }
}

/// Inertia gain of the loop's `full` mode.
///
/// The paper's model has `ki = 1`. In a loop the acceleration it multiplies
/// is an estimate that lags the true one (the observer's `3 / wo`), so with
/// `ki = 1` the arm's apparent inertia `H (1 - L(s))` is nearly zero at low
/// frequency and the drag becomes marginally stable: in `drag-j2` the free
/// joints wander by 0.2 rad. `ki = 0.6` keeps 40 % of the inertia, which
/// is stable and still lowers the operator's effort below gravity and
/// friction compensation alone; `--inertia-gain 1` gives the paper's value.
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
    /// Safety bits.
    pub flags: SafetyFlags,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Normal,
    Braking,
    Holding,
    Stopped,
}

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
    coulomb: JointArray,
    counts_to_rad: f64,
    initialised: bool,
    q: JointArray,
    qd: JointArray,
    qdd: JointArray,
    tau_ext: JointArray,
    runaway_timer: JointArray,
    phase: Phase,
    hold_q: JointArray,
    rest_timer: f64,
    runaway_fired: bool,
    telemetry: Telemetry,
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
        let comp = Compensator::new(model, cfg.mode)
            .with_gains(cfg.gains)?
            .with_sign_model(cfg.sign)?;
        // tracking is computed torque on the full model, whatever the drag mode
        let tracker = Compensator::new(model, Mode::Full).with_sign_model(cfg.sign)?;
        let mut motors = Vec::with_capacity(n);
        let mut foc = Vec::with_capacity(n);
        let mut strategy = Vec::with_capacity(n);
        let fs = 1.0 / cfg.period;
        for j in 0..n {
            let p = motor_params_for(model, j)?;
            let m = Pmsm::new(p).map_err(|source| HardwareError::Motor { joint: j, source })?;
            let wc = core::f64::consts::TAU * fs / zfd_pmsm::DEFAULT_BANDWIDTH_DIVISOR;
            let fc = FocConfig::from_bandwidth(&p, fs, wc)
                .map_err(|source| HardwareError::Motor { joint: j, source })?;
            foc.push(
                CurrentController::new(&m, fc)
                    .map_err(|source| HardwareError::Motor { joint: j, source })?,
            );
            strategy.push(if p.is_salient() {
                CurrentStrategy::Mtpa
            } else {
                CurrentStrategy::ZeroD
            });
            motors.push(m);
        }
        let mut gear = [1.0; MAX_JOINTS];
        let mut lower = [f64::NEG_INFINITY; MAX_JOINTS];
        let mut upper = [f64::INFINITY; MAX_JOINTS];
        let mut vmax = [f64::INFINITY; MAX_JOINTS];
        let mut wall_margin = [0.0; MAX_JOINTS];
        let mut tau_max_motor = [f64::INFINITY; MAX_JOINTS];
        let mut coulomb = [0.0; MAX_JOINTS];
        for j in 0..n {
            gear[j] = model.drive()[j].gear_ratio;
            let l = model.limits()[j];
            lower[j] = l.lower;
            upper[j] = l.upper;
            wall_margin[j] = cfg.safety.wall_margin.min(0.25 * (l.upper - l.lower));
            vmax[j] = l.velocity;
            tau_max_motor[j] = l.effort / gear[j];
            let f = model.friction()[j];
            coulomb[j] = f.coulomb_positive.max(f.coulomb_negative);
        }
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
            coulomb,
            counts_to_rad: core::f64::consts::TAU / counts_per_rev as f64,
            initialised: false,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            qdd: [0.0; MAX_JOINTS],
            tau_ext: [0.0; MAX_JOINTS],
            runaway_timer: [0.0; MAX_JOINTS],
            phase: Phase::Normal,
            hold_q: [0.0; MAX_JOINTS],
            rest_timer: 0.0,
            runaway_fired: false,
            telemetry: Telemetry::default(),
            cfg,
        })
    }

    /// Whether the runaway detector has fired in this run.
    pub fn runaway_fired(&self) -> bool {
        self.runaway_fired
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
        let n = self.n;
        let dt = self.cfg.period;
        let mut flags = 0u32;
        let mut cmd = DriveCommand::default();
        // 1. decode and check the sensors
        let mut q_meas = [0.0; MAX_JOINTS];
        let mut i_meas = [Dq::default(); MAX_JOINTS];
        let mut sensor_ok = true;
        for j in 0..n {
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
        if !sensor_ok || self.phase == Phase::Stopped {
            self.phase = Phase::Stopped;
            flags |= SafetyFlags::SENSOR_FAULT | SafetyFlags::BRAKED;
            cmd.brake = true;
            for foc in &mut self.foc {
                foc.reset();
            }
            self.telemetry.flags = SafetyFlags(flags);
            self.telemetry.u = [Dq::default(); MAX_JOINTS];
            self.telemetry.tau_motor = [0.0; MAX_JOINTS];
            return cmd;
        }
        // 2. estimate
        if !self.initialised {
            self.q = q_meas;
            self.initialised = true;
        }
        let wo = self.cfg.estimator.bandwidth;
        for j in 0..n {
            let e = q_meas[j] - self.q[j];
            self.q[j] += dt * (self.qd[j] + 3.0 * wo * e);
            self.qd[j] += dt * (self.qdd[j] + 3.0 * wo * wo * e);
            self.qdd[j] += dt * wo * wo * wo * e;
        }
        // 3. compensate (or track)
        let (q, qd, qdd) = (&self.q[..n], &self.qd[..n], &self.qdd[..n]);
        let mut qdd_cmd = [0.0; MAX_JOINTS];
        let tracking = reference.is_some();
        if let Some(r) = reference {
            for j in 0..n {
                qdd_cmd[j] = r.qdd[j]
                    + self.cfg.tracking_kp * (r.q[j] - q[j])
                    + self.cfg.tracking_kd * (r.qd[j] - qd[j]);
            }
        } else {
            qdd_cmd[..n].copy_from_slice(qdd);
        }
        let comp = if tracking {
            &mut self.tracker
        } else {
            &mut self.comp
        };
        let terms = match comp.compute(q, qd, &qdd_cmd[..n]) {
            Ok(t) => t,
            Err(_) => {
                // finite inputs of the right length cannot fail; be safe anyway
                self.phase = Phase::Stopped;
                cmd.brake = true;
                self.telemetry.flags = SafetyFlags(SafetyFlags::SENSOR_FAULT | SafetyFlags::BRAKED);
                return cmd;
            }
        };
        let mut tau_joint = [0.0; MAX_JOINTS];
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
        // estimated external torque: what the model says the motion needs
        // minus what the motors deliver (from the measured currents)
        let mut tau_model = [0.0; MAX_JOINTS];
        for j in 0..n {
            tau_model[j] = terms.nominal_joint[j];
        }
        let mut i_dq = [Dq::default(); MAX_JOINTS];
        for j in 0..n {
            let np = self.motors[j].params().pole_pairs;
            let theta_m = s.encoder_counts[j] as f64 * self.counts_to_rad;
            let theta_e = zfd_pmsm::electrical_angle(np, theta_m);
            i_dq[j] = zfd_pmsm::park(zfd_pmsm::clarke(s.i_abc[j]), theta_e);
            i_meas[j] = i_dq[j];
        }
        if !tracking {
            // first-order low-pass, 10 ms
            let alpha = dt / (dt + 0.01);
            for j in 0..n {
                let delivered = self.gear[j] * self.motors[j].torque(i_dq[j]);
                let est = tau_model[j] - delivered;
                self.tau_ext[j] += alpha * (est - self.tau_ext[j]);
            }
        }
        // 4. safety
        let sc = self.cfg.safety;
        if !tracking && self.phase == Phase::Normal {
            for j in 0..n {
                let lo = self.lower[j] + self.wall_margin[j];
                let hi = self.upper[j] - self.wall_margin[j];
                if q[j] < lo {
                    tau_joint[j] +=
                        sc.wall_stiffness * (lo - q[j]) - sc.wall_damping * qd[j].min(0.0);
                    flags |= SafetyFlags::WALL;
                } else if q[j] > hi {
                    tau_joint[j] +=
                        sc.wall_stiffness * (hi - q[j]) - sc.wall_damping * qd[j].max(0.0);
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
                    if self.runaway_timer[j] >= sc.runaway_time {
                        self.phase = Phase::Braking;
                        self.runaway_fired = true;
                    }
                }
            }
        }
        match self.phase {
            Phase::Braking => {
                flags |= SafetyFlags::RUNAWAY;
                let mut at_rest = true;
                for j in 0..n {
                    tau_joint[j] = terms.gravity[j] - sc.brake_damping * qd[j];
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
            }
            Phase::Holding => {
                flags |= SafetyFlags::RUNAWAY;
                for j in 0..n {
                    tau_joint[j] = terms.gravity[j] + 100.0 * (self.hold_q[j] - q[j])
                        - sc.brake_damping * qd[j];
                }
            }
            _ => {}
        }
        // 5. motor torque, saturation, current reference, FOC
        let mut tau_motor = [0.0; MAX_JOINTS];
        for j in 0..n {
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
            let theta_m = s.encoder_counts[j] as f64 * self.counts_to_rad;
            let w_m = self.gear[j] * qd[j];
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
            cmd.u_dq[j] = out.voltage;
            self.telemetry.i_ref[j] = out.current_ref;
            self.telemetry.u[j] = out.voltage;
        }
        let t = &mut self.telemetry;
        t.q = self.q;
        t.qd = self.qd;
        t.qdd = self.qdd;
        t.tau_motor = tau_motor;
        t.i_meas = i_meas;
        t.tau_ext = self.tau_ext;
        t.flags = SafetyFlags(flags);
        cmd
    }
}

/// Checks a model can be driven by the loop (used by the CLI before a run):
/// the joint count, that it has mass, the encoder, and
/// [`Robot::check_drives`] (a motor for every joint; no placeholder drive
/// that cannot hold the arm). [`crate::run`] also checks the mass matrix at
/// the scenario's start pose ([`crate::check_start`]).
pub fn check_model(robot: &Robot) -> Result<(), HardwareError> {
    if robot.dof() > MAX_JOINTS {
        return Err(HardwareError::TooManyJoints {
            found: robot.dof(),
            max: MAX_JOINTS,
        });
    }
    crate::preflight::check_has_mass(robot)?;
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
