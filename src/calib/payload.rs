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
//! inertia is not identified (the sweeps are slow; `null`).

use serde::Serialize;
use zfd_core::{rnea, JointFriction, Payload, Robot, SignModel, Workspace};
use zfd_pmsm::Pmsm;

use super::payload_fit::{fit, gravity_regressor, pose_rows, PassSums, Row};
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
    /// Inertia about the COM: not identified (`null`).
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
    /// `"wizard"`: static poses with slow two-way sweeps on the virtual arm.
    pub method: String,
    /// The poses visited \[rad or m\].
    pub poses: Vec<Vec<f64>>,
    /// Joints whose torques were fitted (a vertical first axis carries none).
    pub joints: Vec<String>,
    /// RMS of the fit's residuals per joint used \[N*m\].
    pub residual_rms: Vec<f64>,
    /// Equations fitted (poses x joints used).
    pub equations: usize,
    /// Simulated duration of the wizard \[s\].
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Whether the sensors were noisy.
    pub sensor_noise: bool,
}

impl PayloadIdentification {
    /// The identified payload (a point mass).
    pub fn payload(&self) -> Result<Payload, CalibError> {
        Ok(Payload::point(self.mass, self.com).map_err(zfd_core::ModelError::from)?)
    }
}

/// One min-jerk move of the wizard's reference; `pass` tags the measured
/// ones with their pose and direction (0 down, 1 up).
#[derive(Clone, Debug)]
struct Segment {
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
const DECIMATE: u64 = 5;

/// Identifies the payload on the virtual arm `robot` (the bare model; the
/// true arm carries `opts.payload`).
pub fn identify_payload(
    robot: &Robot,
    opts: &PayloadOptions,
) -> Result<PayloadIdentification, CalibError> {
    check_options(opts)?;
    let n = robot.dof();
    let poses = wizard_poses(robot, opts.poses)?;
    let segments = timeline(robot, &poses, opts);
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
    let mut meas = Measure::new(robot)?;
    let mut sums = vec![[PassSums::new(n), PassSums::new(n)]; poses.len()];
    let dt = plant.period;
    let end = segments.last().map_or(0.0, |s| s.t1);
    let ticks = (end / dt).ceil() as u64;
    let mut sensors = Sensors::default();
    let mut r = Reference::default();
    let mut seg = 0;
    for k in 0..ticks {
        let t = k as f64 * dt;
        while seg + 1 < segments.len() && t >= segments[seg].t1 {
            seg += 1;
        }
        let s = &segments[seg];
        for j in 0..n {
            (r.q[j], r.qd[j], r.qdd[j]) = move_between(s.from[j], s.to[j], s.t0, s.t1, t);
        }
        hw.read(&mut sensors);
        let cmd = ctrl.step(&sensors, Some(&r));
        let tel = ctrl.telemetry();
        if tel.flags.contains(SafetyFlags::SENSOR_FAULT) {
            return Err(CalibError::Wizard(format!(
                "the controller stopped on a sensor fault at t = {t:.3} s"
            )));
        }
        if let Some((pose, dir)) = s.pass {
            let x = (t - s.t0) / (s.t1 - s.t0);
            if k % DECIMATE == 0 && x >= WINDOW.0 && x <= WINDOW.1 {
                meas.sample(tel, &r, &mut sums[pose][dir])?;
            }
        }
        hw.write(&cmd);
    }
    if hw.q().iter().chain(hw.qd()).any(|v| !v.is_finite()) {
        return Err(CalibError::Wizard(
            "the simulated state became non-finite".into(),
        ));
    }
    let rows: Vec<Row> = sums.iter().flat_map(|[d, u]| pose_rows(d, u)).collect();
    let f = fit(&rows, n)?;
    Ok(result(robot, &f, poses, end, opts))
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
fn result(
    robot: &Robot,
    f: &super::payload_fit::Fit,
    poses: Vec<Vec<f64>>,
    duration: f64,
    opts: &PayloadOptions,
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
            method: "wizard".into(),
            poses,
            joints: f
                .joints
                .iter()
                .map(|&j| robot.joint_names()[j].clone())
                .collect(),
            residual_rms: f.residual_rms.clone(),
            equations: f.rows,
            duration_s: duration,
            seed: opts.seed,
            sensor_noise: opts.noise.is_some(),
        },
    }
}

/// What one measured tick gives: the torque the bare model does not
/// explain, and the payload regressor, per joint.
struct Measure<'a> {
    robot: &'a Robot,
    ws: Workspace,
    motors: Vec<Pmsm>,
    friction: Vec<JointFriction>,
    armature: Vec<f64>,
    y: Vec<f64>,
    a: Vec<[f64; 4]>,
}

impl<'a> Measure<'a> {
    fn new(robot: &'a Robot) -> Result<Self, CalibError> {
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
            ws: Workspace::new(robot),
            motors,
            friction: robot.friction().to_vec(),
            armature: robot.armature(),
            y: vec![0.0; n],
            a: vec![[0.0; 4]; n],
        })
    }

    /// `r Te` from the measured currents, less the rotor's viscous loss and
    /// inertia and the model's rigid-body torque and friction, at the
    /// controller's estimate of the state (the reference's acceleration).
    fn sample(
        &mut self,
        tel: &zfd_control::Telemetry,
        r: &Reference,
        sums: &mut PassSums,
    ) -> Result<(), CalibError> {
        let n = self.robot.dof();
        let (q, qd) = (&tel.q[..n], &tel.qd[..n]);
        let tau_model = rnea(self.robot, &mut self.ws, q, qd, &r.qdd[..n])?;
        for j in 0..n {
            let gear = self.robot.drive()[j].gear_ratio;
            let motor = &self.motors[j];
            let tau = gear * motor.torque(tel.i_meas[j])
                - gear * gear * motor.params().viscous_loss * qd[j];
            self.y[j] = tau
                - tau_model[j]
                - self.armature[j] * r.qdd[j]
                - self.friction[j].torque(qd[j], &SignModel::Sign);
        }
        gravity_regressor(self.robot, &mut self.ws, q, &mut self.a)?;
        sums.add(&self.y, &self.a);
        Ok(())
    }
}

/// The wizard's reference: from the first pose, for each pose a move
/// there, a dwell, a move to `+amplitude` on every joint, the measured
/// passes down to `-amplitude` and back up, and a move back to the pose.
fn timeline(robot: &Robot, poses: &[Vec<f64>], opts: &PayloadOptions) -> Vec<Segment> {
    let n = robot.dof();
    let a = opts.amplitude;
    // a min-jerk move of length d peaks at 1.875 d / T
    let pass = 1.875 * 2.0 * a / opts.speed;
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
