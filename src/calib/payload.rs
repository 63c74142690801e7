//! The payload wizard (`zfd calibrate payload`): the mass and centre of
//! mass of a load at the flange, identified on the virtual arm from a few
//! well-spread poses, as cobot makers' payload wizards do.
//!
//! The true arm carries the payload; the controller's model does not (or
//! carries a prior, `--tool`). The controller tracks, with its computed
//! torque, a reference that visits [`PayloadOptions::poses`] poses chosen
//! for their information on `(m, m c)` (greedy D-optimal among wrist
//! orientations, so that every component of the COM is seen). At each pose
//! every joint sweeps slowly through `+-amplitude` and back: a joint at rest
//! holds any torque within its static friction band (on the paper arm's
//! wrist 0.96 N*m, as much as a 2 kg payload's moment), while a sliding one
//! has a friction of known sign, which the two passes' mean cancels. Per
//! pose and joint, the measured joint torque (from the measured currents:
//! `r Te` less the rotor's losses) less the bare model's torque (rigid
//! body, rotor inertia, friction) is averaged over the middle of each pass
//! (speed at least half its peak), the two passes' means are averaged, and
//! the rows of all poses are fitted by weighted least squares to the
//! gravity torque of a point mass at the flange (`payload_fit`). The
//! inertia is identified only with [`PayloadOptions::inertia`]: an
//! exciting wrist trajectory after the poses (`payload_inertia`); without
//! it `null` (the sweeps are slow).

use std::path::PathBuf;

use serde::Serialize;
use zfd_core::{rnea, JointFriction, Payload, Robot, SignModel, Workspace};
use zfd_pmsm::{Dq, Pmsm};

use super::payload_fit::{fit, gravity_regressor, pose_rows, PassSums, Row};
use super::payload_inertia::{about_com, consistent, wrist_excitation, InertiaFit};
use super::payload_log::WizardLog;
use super::CalibError;
use crate::fit::{clamp_in, fitted_pose, TRACKING_POSE};
use crate::hardware::{Mismatch, PlantOptions, SensorNoise, VirtualHardware};
use crate::scenario::move_between;
use zfd_control::{
    motor_params_for, Controller, ControllerConfig, Hardware, Reference, SafetyFlags, Sensors,
};

/// Settings of [`identify_payload`].
#[derive(Clone, Debug, PartialEq)]
pub struct PayloadOptions {
    /// The load the true arm carries (unknown to the controller).
    pub payload: Payload,
    /// The controller's model of it during the wizard (0 kg: none): the
    /// tracking is better with it; the result is the whole payload either way.
    pub prior: Payload,
    /// Poses visited (at least 3; default 8).
    pub poses: usize,
    /// Sensor noise (default: [`SensorNoise::default`]).
    pub noise: Option<SensorNoise>,
    /// Seed of the noise.
    pub seed: u64,
    /// Half-range of each pose's sweep \[rad or m\] (default 0.06).
    pub amplitude: f64,
    /// Peak speed of the sweeps \[rad/s or m/s\] (default 0.12).
    pub speed: f64,
    /// Log the run to this MCAP file (`None`, the default: no log); every
    /// 10th measured tick (every 50th tick) is logged, and the wizard's
    /// options and poses are stored in its `zfd.run` metadata, so that
    /// [`super::identify_payload_from_log`] replays it.
    pub log: Option<PathBuf>,
    /// Also identify the inertia (default `false`): after the static
    /// poses the wrist follows an exciting trajectory (`payload_inertia`).
    pub inertia: bool,
    /// A request to stop the wizard early (Ctrl-C; `None`: it runs to the
    /// end), read once per tick: it then ends with
    /// [`CalibError::Interrupted`], its log finished (status `interrupted`).
    pub stop: Option<crate::StopFlag>,
}

impl Default for PayloadOptions {
    fn default() -> Self {
        Self {
            payload: Payload::default(),
            prior: Payload::default(),
            poses: 8,
            noise: Some(SensorNoise::default()),
            seed: 0,
            amplitude: 0.06,
            speed: 0.12,
            log: None,
            inertia: false,
            stop: None,
        }
    }
}

/// An identified payload (`zfd calibrate payload --json`; `--out` writes
/// it, and `--tool` reads it back).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PayloadIdentification {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the flange frame (the last joint's child link) \[m\].
    pub com: [f64; 3],
    /// Inertia about the COM, flange-frame axes, `[ixx, ixy, ixz, iyy,
    /// iyz, izz]` \[kg*m^2\] (`null`: not identified, without
    /// [`PayloadOptions::inertia`]).
    pub inertia: Option<[f64; 6]>,
    /// Standard error of `mass` \[kg\], from the fit's residuals.
    pub mass_std: f64,
    /// Standard errors of `com` \[m\].
    pub com_std: [f64; 3],
    /// Standard errors of `inertia` (`null`: not identified).
    pub inertia_std: Option<[f64; 6]>,
    /// How it was identified.
    pub identification: PayloadReport,
}

/// The wizard's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PayloadReport {
    /// `"wizard"`: static poses with slow two-way sweeps on the virtual arm;
    /// `"wizard-log"`: the same, identified from the log of such a run.
    pub method: String,
    /// The poses visited \[rad or m\].
    pub poses: Vec<Vec<f64>>,
    /// Joints whose torques were fitted (a vertical first axis carries none).
    pub joints: Vec<String>,
    /// RMS of the fit's residuals per joint used \[N*m\].
    pub residual_rms: Vec<f64>,
    /// Equations fitted (poses x joints used).
    pub equations: usize,
    /// Simulated duration of the wizard \[s\] (with the excitation); of a
    /// log cut short, the time it holds.
    pub duration_s: f64,
    /// Whether the wizard's run completed. `false`: the log of a run cut
    /// short (interrupted, or recovered with `zfd log recover`), fitted
    /// from the poses measured before the cut.
    pub complete: bool,
    /// The poses whose two passes were measured and fitted (all of them,
    /// when the run completed).
    pub poses_measured: usize,
    /// The inertia's excitation, if run ([`PayloadOptions::inertia`]).
    pub excitation: Option<ExcitationReport>,
    /// Seed.
    pub seed: u64,
    /// Whether the sensors were noisy.
    pub sensor_noise: bool,
}

/// The inertia's excitation and fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExcitationReport {
    /// Joints excited and fitted (the wrist).
    pub joints: Vec<String>,
    /// Duration of the excitation \[s\].
    pub duration_s: f64,
    /// The excitation's base frequency \[Hz\].
    pub base_hz: f64,
    /// RMS of the fit's residuals per wrist joint \[N*m\].
    pub residual_rms: Vec<f64>,
    /// Equations fitted.
    pub equations: usize,
    /// The dynamic fit's own mass \[kg\] and first moment `m c` \[kg*m\]
    /// (not the result: the static wizard's are).
    pub mass: f64,
    /// See `mass`.
    pub first_moment: [f64; 3],
    /// Whether the fitted inertia about the COM was not physically
    /// consistent (a negative principal moment, or `I1 + I2 < I3`, as
    /// noise makes of a small one) and was moved to the nearest that is
    /// (principal moments clamped and projected, axes kept).
    pub projected: bool,
}

impl PayloadIdentification {
    /// The identified payload (a point mass unless the inertia was
    /// identified).
    pub fn payload(&self) -> Result<Payload, CalibError> {
        Ok(
            Payload::new(self.mass, self.com, self.inertia.unwrap_or_default())
                .map_err(zfd_core::ModelError::from)?,
        )
    }
}

/// Base frequency of the inertia's excitation \[Hz\].
const EXCITE_HZ: f64 = 0.4;
/// Periods of the inertia's excitation.
const EXCITE_PERIODS: u32 = 4;
/// Half-width of the excitation's smoothing window, in decimated ticks
/// (20 ms at the default 10 kHz).
const SMOOTH: usize = 40;
/// Scale of the wrist's built-in velocity amplitudes (before the limits).
const EXCITE_SCALE: f64 = 1.5;

/// One min-jerk move of the wizard's reference; `pass` tags the measured
/// ones with their pose and direction (0 down, 1 up).
#[derive(Clone, Debug)]
pub(super) struct Segment {
    from: Vec<f64>,
    to: Vec<f64>,
    t0: f64,
    t1: f64,
    pass: Option<(usize, usize)>,
}

/// Pause at each pose before its sweep \[s\].
const DWELL: f64 = 0.3;
/// Peak speed of the moves between poses \[rad/s\].
const MOVE_SPEED: f64 = 1.0;
/// Part of a pass that is measured, as a fraction of its duration: the
/// middle, where the min-jerk speed is above 0.55 of its peak (symmetric,
/// so that both passes cover the same positions).
const WINDOW: (f64, f64) = (0.25, 0.75);
/// Measure every k-th tick.
pub(super) const DECIMATE: u64 = 5;
/// Log every k-th tick (a multiple of [`DECIMATE`]; every 5 ms at the
/// default 10 kHz, about 20 MB for the default wizard).
pub(super) const LOG_DECIMATE: u64 = 50;

/// Identifies the payload on the virtual arm `robot` (the bare model; the
/// true arm carries `opts.payload`). With [`PayloadOptions::log`] the run
/// is logged (every measured tick; [`super::identify_payload_from_log`] replays
/// it).
pub fn identify_payload(
    robot: &Robot,
    opts: &PayloadOptions,
) -> Result<PayloadIdentification, CalibError> {
    check_options(opts)?;
    let poses = wizard_poses(robot, opts.poses)?;
    let segments = timeline(&poses, opts.amplitude, opts.speed);
    let q0 = segments[0].from.clone();
    let plant = PlantOptions {
        noise: opts.noise,
        seed: opts.seed,
        mismatch: Mismatch {
            payload: opts.payload,
            ..Mismatch::default()
        },
        ..PlantOptions::default()
    };
    let mut hw = VirtualHardware::new(robot, &q0, plant.clone())?;
    let model = robot.with_payload(&opts.prior)?;
    let mut ccfg = ControllerConfig::for_mode(zfd_core::Mode::Full);
    ccfg.period = plant.period;
    let mut ctrl = Controller::new(&model, hw.encoder_counts_per_rev(), ccfg)?;
    let mut meas = Measure::new(robot, &poses, &segments)?;
    let dt = plant.period;
    let end = segments.last().map_or(0.0, |s| s.t1);
    let q_end = segments.last().map_or(q0.clone(), |s| s.to.clone());
    let excite = opts
        .inertia
        .then(|| wrist_excitation(robot, &q_end, EXCITE_HZ, EXCITE_PERIODS, EXCITE_SCALE));
    let total = end + excite.as_ref().map_or(0.0, |f| f.duration());
    let mut ifit = InertiaFit::new(robot);
    // the excitation's decimated ticks: the measured position and currents
    let mut trace: Vec<(Vec<f64>, Vec<Dq>)> = Vec::new();
    let ticks = (total / dt).ceil() as u64;
    let mut logger = match &opts.log {
        Some(path) => Some(WizardLog::create(path, robot, opts, &poses, total)?),
        None => None,
    };
    let mut sensors = Sensors::default();
    let mut r = Reference::default();
    for k in 0..ticks {
        let t = k as f64 * dt;
        if opts
            .stop
            .as_ref()
            .is_some_and(crate::StopFlag::is_requested)
        {
            if let Some(log) = logger {
                log.logger.finish_interrupted(None)?;
            }
            return Err(CalibError::Interrupted { t });
        }
        let (pass, exciting) = match &excite {
            Some(f) if t >= end => {
                let (q, qd, qdd) = f.reference(&q_end, t - end);
                (r.q, r.qd, r.qdd) = (q, qd, qdd);
                (None, true)
            }
            _ => (meas.reference(t, &mut r), false),
        };
        hw.read(&mut sensors);
        let cmd = ctrl.step(&sensors, Some(&r));
        let tel = ctrl.telemetry();
        if tel.flags.contains(SafetyFlags::SENSOR_FAULT) {
            return Err(sensor_fault(t));
        }
        if let Some(log) = logger.as_mut() {
            log.tick(k, t, &hw, tel)?;
        }
        if pass.is_some() && k % DECIMATE == 0 {
            meas.sample(t, &tel.q, &tel.qd, |j| tel.i_meas[j])?;
        }
        if exciting && k % DECIMATE == 0 {
            let n = robot.dof();
            trace.push((tel.q[..n].to_vec(), tel.i_meas[..n].to_vec()));
        }
        hw.write(&cmd);
    }
    if let Some(log) = logger {
        log.finish()?;
    }
    if hw.q().iter().chain(hw.qd()).any(|v| !v.is_finite()) {
        return Err(CalibError::Wizard(
            "the simulated state became non-finite".into(),
        ));
    }
    let f = meas.fit()?;
    let info = RunFacts {
        method: "wizard",
        duration: total,
        seed: opts.seed,
        sensor_noise: opts.noise.is_some(),
        complete: true,
        poses_measured: meas.poses_measured(),
    };
    let mut id = result(robot, &f, poses, &info);
    if let Some(exc) = &excite {
        // velocity and acceleration by a zero-phase local quadratic fit
        // of the position (the controller's estimates lag)
        let n = robot.dof();
        let h = DECIMATE as f64 * dt;
        let w = SMOOTH as isize;
        let kbar = (-w..=w).map(|k| (k * k) as f64).sum::<f64>() / (2 * w + 1) as f64;
        let s1: f64 = (-w..=w).map(|k| (k * k) as f64).sum();
        let s2: f64 = (-w..=w).map(|k| ((k * k) as f64 - kbar).powi(2)).sum();
        let (mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n]);
        for i in SMOOTH..trace.len().saturating_sub(SMOOTH) {
            for j in 0..n {
                let (mut b, mut c) = (0.0, 0.0);
                for k in -w..=w {
                    let x = trace[(i as isize + k) as usize].0[j];
                    b += k as f64 * x;
                    c += ((k * k) as f64 - kbar) * x;
                }
                qd[j] = b / s1 / h;
                qdd[j] = 2.0 * c / s2 / (h * h);
            }
            let (q, cur) = &trace[i];
            meas.qdd.copy_from_slice(&qdd);
            meas.unexplained(q, &qd, |j| cur[j])?;
            ifit.sample(robot, q, &qd, &qdd, &meas.y)?;
        }
        let fi = ifit.fit()?;
        let (inertia, projected) = consistent(&about_com(&fi.inertia_o, id.mass, &id.com));
        id.inertia = Some(inertia);
        id.inertia_std = Some(fi.inertia_o_std);
        let n = robot.dof();
        id.identification.excitation = Some(ExcitationReport {
            joints: robot.joint_names()[n.saturating_sub(3)..].to_vec(),
            duration_s: exc.duration(),
            base_hz: exc.base_hz,
            residual_rms: fi.residual_rms.clone(),
            equations: fi.rows,
            mass: fi.theta[0],
            first_moment: [fi.theta[1], fi.theta[2], fi.theta[3]],
            projected,
        });
    }
    Ok(id)
}

pub(super) fn sensor_fault(t: f64) -> CalibError {
    CalibError::Wizard(format!(
        "the controller stopped on a sensor fault at t = {t:.3} s"
    ))
}

/// What the report says of the run besides the fit.
pub(super) struct RunFacts {
    pub(super) method: &'static str,
    pub(super) duration: f64,
    pub(super) seed: u64,
    pub(super) sensor_noise: bool,
    pub(super) complete: bool,
    pub(super) poses_measured: usize,
}

fn check_options(opts: &PayloadOptions) -> Result<(), CalibError> {
    opts.payload
        .validate()
        .map_err(zfd_core::ModelError::from)?;
    opts.prior.validate().map_err(zfd_core::ModelError::from)?;
    let range = |what, value: f64, ok: bool, reason| {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(CalibError::OutOfRange {
                what,
                value,
                reason,
            })
        }
    };
    range(
        "poses",
        opts.poses as f64,
        (3..=64).contains(&opts.poses),
        "3 to 64",
    )?;
    range(
        "sweep amplitude [rad]",
        opts.amplitude,
        opts.amplitude > 0.0 && opts.amplitude <= 0.5,
        "in (0, 0.5]",
    )?;
    range(
        "sweep speed [rad/s]",
        opts.speed,
        opts.speed > 0.0 && opts.speed <= 1.0,
        "in (0, 1]",
    )
}

/// The identification from the fit: `c = h / m`, its standard errors by
/// the delta method on the fit's covariance.
pub(super) fn result(
    robot: &Robot,
    f: &super::payload_fit::Fit,
    poses: Vec<Vec<f64>>,
    info: &RunFacts,
) -> PayloadIdentification {
    let m = f.theta[0];
    let h = [f.theta[1], f.theta[2], f.theta[3]];
    let com = h.map(|x| x / m);
    let com_std = core::array::from_fn(|i| {
        // c_i = h_i / m: gradient (-h_i / m^2 on m, 1 / m on h_i)
        let (gm, gh) = (-h[i] / (m * m), 1.0 / m);
        let v = gm * gm * f.cov[(0, 0)]
            + 2.0 * gm * gh * f.cov[(0, i + 1)]
            + gh * gh * f.cov[(i + 1, i + 1)];
        v.max(0.0).sqrt()
    });
    PayloadIdentification {
        mass: m,
        com,
        inertia: None,
        mass_std: f.cov[(0, 0)].max(0.0).sqrt(),
        com_std,
        inertia_std: None,
        identification: PayloadReport {
            method: info.method.into(),
            poses,
            joints: f
                .joints
                .iter()
                .map(|&j| robot.joint_names()[j].clone())
                .collect(),
            residual_rms: f.residual_rms.clone(),
            equations: f.rows,
            duration_s: info.duration,
            complete: info.complete,
            poses_measured: info.poses_measured,
            excitation: None,
            seed: info.seed,
            sensor_noise: info.sensor_noise,
        },
    }
}

/// The wizard's measurement, shared by the live run and the replay of its
/// log: the reference at a tick's time, and for the ticks in a pass's
/// measured window, the torque the bare model does not explain and the
/// payload regressor, per joint, summed per pose and pass.
pub(super) struct Measure<'a> {
    robot: &'a Robot,
    segments: &'a [Segment],
    /// The segment of the last [`reference`](Self::reference) call.
    seg: usize,
    /// The measured pass of the last reference, if in its window.
    pass: Option<(usize, usize)>,
    qdd: Vec<f64>,
    sums: Vec<[PassSums; 2]>,
    ws: Workspace,
    motors: Vec<Pmsm>,
    friction: Vec<JointFriction>,
    armature: Vec<f64>,
    y: Vec<f64>,
    a: Vec<[f64; 4]>,
}

impl<'a> Measure<'a> {
    pub(super) fn new(
        robot: &'a Robot,
        poses: &[Vec<f64>],
        segments: &'a [Segment],
    ) -> Result<Self, CalibError> {
        let n = robot.dof();
        let mut motors = Vec::with_capacity(n);
        for j in 0..n {
            let p = motor_params_for(robot, j)?;
            motors.push(
                Pmsm::new(p)
                    .map_err(|source| zfd_control::HardwareError::Motor { joint: j, source })?,
            );
        }
        Ok(Self {
            robot,
            segments,
            seg: 0,
            pass: None,
            qdd: vec![0.0; n],
            sums: vec![[PassSums::new(n), PassSums::new(n)]; poses.len()],
            ws: Workspace::new(robot),
            motors,
            friction: robot.friction().to_vec(),
            armature: robot.armature(),
            y: vec![0.0; n],
            a: vec![[0.0; 4]; n],
        })
    }

    /// The reference at `t` (non-decreasing from call to call) into `r`;
    /// the pose and direction (0 down, 1 up) of the pass whose measured
    /// window `t` is in, if any.
    pub(super) fn reference(&mut self, t: f64, r: &mut Reference) -> Option<(usize, usize)> {
        let segs = self.segments;
        while self.seg + 1 < segs.len() && t >= segs[self.seg].t1 {
            self.seg += 1;
        }
        let s = &segs[self.seg];
        for j in 0..self.robot.dof() {
            (r.q[j], r.qd[j], r.qdd[j]) = move_between(s.from[j], s.to[j], s.t0, s.t1, t);
            self.qdd[j] = r.qdd[j];
        }
        let x = (t - s.t0) / (s.t1 - s.t0);
        self.pass = s.pass.filter(|_| x >= WINDOW.0 && x <= WINDOW.1);
        self.pass
    }

    /// Samples the tick of the last [`reference`](Self::reference) (which
    /// must be in a measured window; `t` only names it in errors): `r Te`
    /// from the currents `current(j)`, less the rotor's viscous loss and
    /// inertia and the model's rigid-body torque and friction, at the state
    /// `(q, qd)` (the controller's estimate) and the reference's
    /// acceleration.
    pub(super) fn sample(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        current: impl Fn(usize) -> Dq,
    ) -> Result<(), CalibError> {
        let n = self.robot.dof();
        let Some((pose, dir)) = self.pass else {
            return Err(CalibError::Wizard(format!(
                "t = {t:.3} s is outside the measured windows"
            )));
        };
        self.unexplained(q, qd, current)?;
        gravity_regressor(self.robot, &mut self.ws, &q[..n], &mut self.a)?;
        self.sums[pose][dir].add(&self.y, &self.a);
        Ok(())
    }

    /// The torque the bare model does not explain into `self.y`: `r Te`
    /// from the currents less the rotor's viscous loss and inertia and the
    /// model's rigid-body torque and friction at `(q, qd)` and `self.qdd`.
    fn unexplained(
        &mut self,
        q: &[f64],
        qd: &[f64],
        current: impl Fn(usize) -> Dq,
    ) -> Result<(), CalibError> {
        let n = self.robot.dof();
        let (q, qd) = (&q[..n], &qd[..n]);
        let tau_model = rnea(self.robot, &mut self.ws, q, qd, &self.qdd)?;
        for j in 0..n {
            let gear = self.robot.drive()[j].gear_ratio;
            let motor = &self.motors[j];
            let tau =
                gear * motor.torque(current(j)) - gear * gear * motor.params().viscous_loss * qd[j];
            self.y[j] = tau
                - tau_model[j]
                - self.armature[j] * self.qdd[j]
                - self.friction[j].torque(qd[j], &SignModel::Sign);
        }
        Ok(())
    }

    /// The fit of all poses' rows.
    /// The fit over the poses whose two passes were measured (a pose with
    /// one pass would not cancel the sliding friction).
    pub(super) fn fit(&self) -> Result<super::payload_fit::Fit, CalibError> {
        let rows: Vec<Row> = self
            .sums
            .iter()
            .filter(|[d, u]| d.count > 0 && u.count > 0)
            .flat_map(|[d, u]| pose_rows(d, u))
            .collect();
        fit(&rows, self.robot.dof())
    }

    /// How many poses had both passes measured.
    pub(super) fn poses_measured(&self) -> usize {
        self.sums
            .iter()
            .filter(|[d, u]| d.count > 0 && u.count > 0)
            .count()
    }
}

/// The wizard's reference: from the first pose, for each pose a move
/// there, a dwell, a move to `+amplitude` on every joint, the measured
/// passes down to `-amplitude` and back up, and a move back to the pose.
pub(super) fn timeline(poses: &[Vec<f64>], amplitude: f64, speed: f64) -> Vec<Segment> {
    let n = poses[0].len();
    let a = amplitude;
    // a min-jerk move of length d peaks at 1.875 d / T
    let pass = 1.875 * 2.0 * a / speed;
    let mut out: Vec<Segment> = Vec::new();
    let mut t = 0.0;
    let mut at = poses[0].clone();
    let mut push = |from: &[f64], to: &[f64], dur: f64, pass: Option<(usize, usize)>| {
        out.push(Segment {
            from: from.to_vec(),
            to: to.to_vec(),
            t0: t,
            t1: t + dur,
            pass,
        });
        t += dur;
    };
    for (k, c) in poses.iter().enumerate() {
        let d = at
            .iter()
            .zip(c)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        if d > 0.0 {
            push(&at, c, (1.875 * d / MOVE_SPEED).max(1.0), None);
        }
        push(c, c, DWELL, None);
        let hi: Vec<f64> = c.iter().map(|x| x + a).collect();
        let lo: Vec<f64> = c.iter().map(|x| x - a).collect();
        push(c, &hi, pass / 2.0, None);
        push(&hi, &lo, pass, Some((k, 0)));
        push(&lo, &hi, pass, Some((k, 1)));
        push(&hi, c, pass / 2.0, None);
        at = c.clone();
    }
    debug_assert!(out.iter().all(|s| s.from.len() == n));
    out
}

/// `count` poses about the tracking scenarios' start pose: candidates turn
/// the last three joints (the wrist) by 0 or +-90 deg and the second joint
/// by 0 or -0.3 rad, within the joints' ranges; the greedy choice maximises
/// the determinant of the information matrix of `(m, m c)`, each joint's
/// rows weighted by the inverse square of its Coulomb friction (its torque
/// is the cleaner the less friction it has). Ordered by nearest neighbour.
pub(super) fn wizard_poses(robot: &Robot, count: usize) -> Result<Vec<Vec<f64>>, CalibError> {
    let n = robot.dof();
    let home = fitted_pose(robot, &TRACKING_POSE);
    let limits = robot.limits();
    let wrist: Vec<usize> = (n.saturating_sub(3)..n).collect();
    let offsets = [
        0.0,
        core::f64::consts::FRAC_PI_2,
        -core::f64::consts::FRAC_PI_2,
    ];
    let mut candidates = Vec::new();
    for code in 0..offsets.len().pow(wrist.len() as u32) * 2 {
        let mut q = home.clone();
        let mut c = code;
        for &j in &wrist {
            q[j] = clamp_in(&limits[j], home[j] + offsets[c % 3]);
            c /= 3;
        }
        if c % 2 == 1 && n > 3 {
            q[1] = clamp_in(&limits[1], home[1] - 0.3);
        }
        candidates.push(q);
    }
    let w: Vec<f64> = robot
        .friction()
        .iter()
        .map(|f| {
            1.0 / (0.5 * (f.coulomb_positive + f.coulomb_negative))
                .max(0.05)
                .powi(2)
        })
        .collect();
    let mut ws = Workspace::new(robot);
    let mut rows = vec![[0.0; 4]; n];
    let mut infos = Vec::with_capacity(candidates.len());
    for q in &candidates {
        gravity_regressor(robot, &mut ws, q, &mut rows)?;
        let mut m = nalgebra::Matrix4::zeros();
        for (row, wj) in rows.iter().zip(&w) {
            let a = nalgebra::Vector4::from(*row);
            m += a * a.transpose() * *wj;
        }
        infos.push(m);
    }
    let mut total = nalgebra::Matrix4::identity() * 1e-9;
    let mut chosen: Vec<usize> = Vec::new();
    for _ in 0..count {
        let best = (0..candidates.len())
            .filter(|i| !chosen.contains(i))
            .max_by(|&a, &b| {
                (total + infos[a])
                    .determinant()
                    .total_cmp(&(total + infos[b]).determinant())
            });
        let Some(b) = best else { break };
        total += infos[b];
        chosen.push(b);
    }
    // visit them nearest first, from the home pose
    let mut order = Vec::with_capacity(chosen.len());
    let mut at = home;
    while !chosen.is_empty() {
        let dist = |i: usize| {
            at.iter()
                .zip(&candidates[i])
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let (k, _) = chosen
            .iter()
            .enumerate()
            .min_by(|a, b| dist(*a.1).total_cmp(&dist(*b.1)))
            .unwrap_or((0, &0));
        let i = chosen.remove(k);
        at = candidates[i].clone();
        order.push(candidates[i].clone());
    }
    Ok(order)
}
