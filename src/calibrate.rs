//! Calibration: the paper's friction-gain sweep (its section 4), and
//! identification of friction and inertial parameters from a logged run.
//!
//! # The sweep
//!
//! [`sweep`] runs `drag-j2` and `drag-release` for every pair of Coulomb and
//! viscous compensation gains of one joint, in parallel, and scores each pair
//! by the operator's effort, whether the drag reached its target, runaway and
//! jamming ([`SweepPoint`]). Only that joint's compensation changes: the
//! controller's model gets the joint's friction scaled by the gains
//! ([`JointFriction::scaled`]) while the plant keeps the true friction
//! ([`SimConfig::plant_friction`]); the other joints keep gain 1.
//!
//! # Identification
//!
//! [`identify`] fits, by linear least squares,
//!
//! ```text
//! tau_joint + tau_hand - Jm r^2 qdd - r^2 b qd
//!     = Y_base(q, qd, qdd) pi_base + Fv qd + Fc+ [qd > 0] - Fc- [qd < 0]
//!       (+ (Fs+ - Fc+) e(qd) [qd > 0] - (Fs- - Fc-) e(qd) [qd < 0]),  e = exp(-(qd / vs)^2)
//! ```
//!
//! per joint and sample: `tau_joint = r Te` from the motor currents, the
//! known rotor terms (inertia `Jm r^2` and the motor's viscous loss `b`,
//! from the model's drive and motor data) moved to the left, `Y_base` the
//! columns of the regressor ([`zfd_core::regressor`]) that are independent
//! over all states ([`BaseParameters`]), and per joint viscous, Coulomb in
//! both directions and optionally a Stribeck excess with a given Stribeck
//! velocity. Samples of a joint slower than [`IdentifyOptions::min_speed`] are
//! left out of that joint's equation: at rest the friction is anywhere in the
//! static band, and near zero speed the Stribeck term and the smooth sign
//! are not the model's. Samples are averaged in blocks (regressor rows and
//! torques alike, so the fit stays exact) and accumulated into normal
//! equations, so a run of any length needs no memory beyond one block.
//!
//! [`ParameterSet::Friction`] fits the friction only, with the rigid-body
//! torque of the given model subtracted (the right choice for a
//! `friction-sweep`, which moves one joint at a time about one pose and
//! excites few inertial combinations); [`ParameterSet::Full`] fits the base
//! inertial parameters as well (for an `excitation` run);
//! [`ParameterSet::Auto`] takes `Full` when its column-scaled condition
//! number is at most [`IdentifyOptions::max_condition`].
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;
use zfd_core::{
    regressor, BaseParameters, JointFriction, Mode, ModelError, ModelFile, RegressorWorkspace,
    Robot, Stribeck,
};

use crate::hardware::{motor_params_for, SensorNoise};
use crate::mcap_log::{read_log, LogError};
use crate::record::TickRecord;
use crate::scenario::{FourierTrajectory, ScenarioKind};
use crate::sim::{run, SimConfig, SimError, Summary, TickSink};

/// Errors of calibration and identification.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// The log could not be read (not a file, not MCAP, malformed).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The log lacks a channel the identification needs.
    #[error("{path}: missing channel {topic} (needed for {why})")]
    MissingChannel {
        /// The log.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What it is needed for.
        why: &'static str,
    },
    /// The log's joints are not the robot's.
    #[error("the log's joints {log:?} are not the model's {model:?} (pass the run's model with --robot)")]
    JointMismatch {
        /// Joint names in the log.
        log: Vec<String>,
        /// Joint names of the model.
        model: Vec<String>,
    },
    /// Too few usable samples for the parameters.
    #[error("not enough usable samples: {rows} equations for {parameters} parameters (does the run move its joints faster than {min_speed} rad/s?)")]
    NotEnoughData {
        /// Equations (rows) kept.
        rows: usize,
        /// Parameters to fit.
        parameters: usize,
        /// The speed threshold \[rad/s\].
        min_speed: f64,
    },
    /// The regressor is rank-deficient: the run does not excite some
    /// parameters (a run without motion, or a joint that never moves in one
    /// direction).
    #[error("rank-deficient regressor (condition number {condition:.3e}): the run does not excite {}", .unexcited.join(", "))]
    RankDeficient {
        /// Column-scaled condition number of the regressor.
        condition: f64,
        /// Parameters with (almost) no excitation.
        unexcited: Vec<String>,
    },
    /// The model was refused (bad identified values, wrong sizes).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A simulation of the sweep failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An option is out of range.
    #[error("{0}")]
    Invalid(String),
    /// Writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        message: String,
    },
}

// ---------------------------------------------------------------------------
// Identification
// ---------------------------------------------------------------------------

/// Which state the regressor is evaluated at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StateSource {
    /// The controller's estimates `q_est`, `qd_est`, with the acceleration
    /// by a central difference of `qd_est` (the observer's own `qdd_est`
    /// lags the true one by about `3 / wo` = 12 ms; a central difference
    /// offline has no lag). What a real arm offers.
    Estimated,
    /// The controller's estimates as they are, `qdd_est` included (lagged).
    EstimatedRaw,
    /// The simulator's true `q`, `qd`, with the acceleration by a central
    /// difference of `qd` (for `--ideal-sensors` runs: the reference case).
    True,
}

impl StateSource {
    /// CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            StateSource::Estimated => "estimated",
            StateSource::EstimatedRaw => "estimated-raw",
            StateSource::True => "true",
        }
    }
}

impl core::str::FromStr for StateSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "estimated" => Ok(Self::Estimated),
            "estimated-raw" => Ok(Self::EstimatedRaw),
            "true" => Ok(Self::True),
            _ => Err(format!(
                "unknown state source {s:?} (one of: estimated, estimated-raw, true)"
            )),
        }
    }
}

/// Which parameters are fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParameterSet {
    /// Friction only; the rigid-body torque is the model's.
    Friction,
    /// Base inertial parameters and friction.
    Full,
    /// `Full` if its condition number is at most
    /// [`IdentifyOptions::max_condition`], else `Friction`.
    Auto,
}

impl ParameterSet {
    /// CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            ParameterSet::Friction => "friction",
            ParameterSet::Full => "full",
            ParameterSet::Auto => "auto",
        }
    }
}

impl core::str::FromStr for ParameterSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "friction" => Ok(Self::Friction),
            "full" => Ok(Self::Full),
            "auto" => Ok(Self::Auto),
            _ => Err(format!(
                "unknown parameter set {s:?} (one of: friction, full, auto)"
            )),
        }
    }
}

/// Settings of [`identify`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifyOptions {
    /// State the regressor is evaluated at (default: estimated).
    pub state: StateSource,
    /// Parameters fitted (default: auto).
    pub parameters: ParameterSet,
    /// A joint's equation is used only where its speed is at least this
    /// \[rad/s\] over the whole block (default 0.04: below the friction
    /// sweep's slowest level, 0.05, and where the true Stribeck excess
    /// `0.2 Fc exp(-(v / 0.02)^2)` is below 0.4 % of Fc).
    pub min_speed: f64,
    /// Separate Coulomb levels for the two directions (default `true`).
    pub asymmetric_coulomb: bool,
    /// Fit a Stribeck excess with this Stribeck velocity \[rad/s\] (default
    /// `None`: no Stribeck term).
    pub stribeck_velocity: Option<f64>,
    /// Samples are averaged over blocks of this duration \[s\] (default
    /// 1e-3: 10 ticks at 10 kHz; at least one sample).
    pub block_time: f64,
    /// Largest column-scaled condition number for which `Auto` fits the
    /// inertial parameters (default 1000).
    pub max_condition: f64,
    /// A joint's equation is used only where its jerk (a central
    /// difference of the acceleration over +-10 ms) is at most this
    /// \[rad/s^3\] (default 250; `None`: no limit). The observer's
    /// velocity error grows as `3 qddd / wo^2`: about 0.09 rad/s in the
    /// friction sweep's 50 ms speed ramps (jerk ~1800 rad/s^3), against
    /// 0.002 rad/s on the excitation (jerk below ~60 rad/s^3).
    pub max_jerk: Option<f64>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            state: StateSource::Estimated,
            parameters: ParameterSet::Auto,
            min_speed: 0.04,
            asymmetric_coulomb: true,
            stribeck_velocity: None,
            block_time: 1e-3,
            max_condition: 1000.0,
            max_jerk: Some(250.0),
        }
    }
}

/// One identified parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    /// Name, e.g. `viscous_joint2`, `coulomb+_joint2`, or a base
    /// parameter's combination `Izz_joint1 + 0.0697*m_joint2`.
    pub name: String,
    /// Identified value (in `unit`).
    pub value: f64,
    /// Standard error (`sqrt` of the diagonal of `sigma^2 (W^T W)^-1`,
    /// `sigma^2` the residual variance; residuals of neighbouring blocks
    /// are correlated, so this is a lower bound) \[same unit\].
    pub std_error: f64,
    /// The given model's value of the same parameter.
    pub model_value: f64,
    /// Unit.
    pub unit: String,
}

/// The result of [`identify`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identification {
    /// The options used.
    pub options: IdentifyOptions,
    /// The parameter set fitted (`Friction` or `Full`, never `Auto`).
    pub fitted: ParameterSet,
    /// Every fitted parameter, base inertial ones (if any) first, then the
    /// friction per joint.
    pub parameters: Vec<Parameter>,
    /// The identified friction, one per joint (negative Coulomb levels
    /// clamped to 0).
    #[serde(skip)]
    pub friction: Vec<JointFriction>,
    /// Column-scaled condition number of the regressor that was solved.
    pub condition_number: f64,
    /// Column-scaled condition number of the full regressor (base inertial
    /// parameters and friction), whichever set was fitted.
    pub condition_number_full: f64,
    /// Equations used (joint-blocks).
    pub equations: usize,
    /// Samples (records) read.
    pub samples: usize,
    /// RMS of the residual \[N*m\].
    pub residual_rms: f64,
    /// RMS of the measured torque over the same equations \[N*m\].
    pub torque_rms: f64,
    /// Notes (clamped values, choices made).
    pub notes: Vec<String>,
    #[serde(skip)]
    layout: Layout,
    #[serde(skip)]
    theta: Vec<f64>,
}

/// How well an identified model predicts a run's joint torques.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Validation {
    /// RMS of predicted minus measured torque over all equations \[N*m\].
    pub error_rms: f64,
    /// RMS of the measured torque over the same equations \[N*m\].
    pub torque_rms: f64,
    /// `error_rms / torque_rms`.
    pub relative: f64,
    /// Per joint: (error RMS, torque RMS) \[N*m\].
    pub per_joint: Vec<(f64, f64)>,
    /// Equations compared.
    pub equations: usize,
}

/// Column layout of the identification regressor.
#[derive(Clone, Debug, PartialEq, Default)]
struct Layout {
    n: usize,
    /// Structural base parameters (indices into pi).
    base: Vec<usize>,
    base_names: Vec<String>,
    base_model: Vec<f64>,
    /// Model pi (for the friction-only target).
    pi_model: Vec<f64>,
    /// Columns per joint for friction: viscous, coulomb+, coulomb- (same as
    /// + when symmetric), stribeck+, stribeck-.
    asym: bool,
    stribeck: Option<f64>,
    friction_per_joint: usize,
    /// Whether the inertial columns are in the fitted set.
    full: bool,
    /// Known drive-train terms per joint: Jm r^2, r^2 b.
    armature: Vec<f64>,
    rotor_loss: Vec<f64>,
}

impl Layout {
    fn new(robot: &Robot, opts: &IdentifyOptions) -> Result<Self, CalibError> {
        let n = robot.dof();
        let base = BaseParameters::compute(robot, 40, 1)?;
        let pi = robot.inertial_parameters();
        let names = robot.inertial_parameter_names();
        let fpj = 2
            + usize::from(opts.asymmetric_coulomb)
            + opts
                .stribeck_velocity
                .map_or(0, |_| 1 + usize::from(opts.asymmetric_coulomb));
        let mut rotor_loss = Vec::with_capacity(n);
        for j in 0..n {
            let r = robot.drive()[j].gear_ratio;
            rotor_loss.push(r * r * motor_params_for(robot, j)?.viscous_loss);
        }
        Ok(Self {
            n,
            base_names: base.describe(&names),
            base_model: base.reduce(&pi),
            base: base.independent,
            pi_model: pi,
            asym: opts.asymmetric_coulomb,
            stribeck: opts.stribeck_velocity,
            friction_per_joint: fpj,
            full: true,
            armature: robot.armature(),
            rotor_loss,
        })
    }

    fn nb(&self) -> usize {
        self.base.len()
    }

    /// Columns of the full set: base, then friction.
    fn ncols(&self) -> usize {
        self.nb() + self.friction_per_joint * self.n
    }

    fn friction_names(&self, robot: &Robot) -> Vec<(String, &'static str)> {
        let mut v = Vec::new();
        for name in robot.joint_names() {
            v.push((format!("viscous_{name}"), "N*m*s/rad"));
            if self.asym {
                v.push((format!("coulomb+_{name}"), "N*m"));
                v.push((format!("coulomb-_{name}"), "N*m"));
            } else {
                v.push((format!("coulomb_{name}"), "N*m"));
            }
            if self.stribeck.is_some() {
                if self.asym {
                    v.push((format!("stribeck_excess+_{name}"), "N*m"));
                    v.push((format!("stribeck_excess-_{name}"), "N*m"));
                } else {
                    v.push((format!("stribeck_excess_{name}"), "N*m"));
                }
            }
        }
        v
    }

    fn friction_model(&self, robot: &Robot) -> Vec<f64> {
        let mut v = Vec::new();
        for f in robot.friction() {
            v.push(f.viscous);
            v.push(f.coulomb_positive);
            if self.asym {
                v.push(f.coulomb_negative);
            }
            if self.stribeck.is_some() {
                let (sp, sn) = f.stribeck.map_or((0.0, 0.0), |s| {
                    (
                        s.static_positive - f.coulomb_positive,
                        s.static_negative - f.coulomb_negative,
                    )
                });
                v.push(sp);
                if self.asym {
                    v.push(sn);
                }
            }
        }
        v
    }

    /// Fills the friction columns of joint `j` for one sample (added, for
    /// block averaging).
    fn add_friction(&self, j: usize, qd: f64, w: f64, phi: &mut [f64]) {
        let o = self.nb() + self.friction_per_joint * j;
        let s = if qd > 0.0 { 1.0 } else { -1.0 };
        let mut c = o;
        phi[c] += w * qd;
        c += 1;
        if self.asym {
            if s > 0.0 {
                phi[c] += w;
            } else {
                phi[c + 1] -= w;
            }
            c += 2;
        } else {
            phi[c] += w * s;
            c += 1;
        }
        if let Some(vs) = self.stribeck {
            let e = (-(qd / vs) * (qd / vs)).exp();
            if self.asym {
                if s > 0.0 {
                    phi[c] += w * e;
                } else {
                    phi[c + 1] -= w * e;
                }
            } else {
                phi[c] += w * s * e;
            }
        }
    }
}

/// The state of every record by the chosen source, and its validity.
struct States {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    jerk: Vec<f64>,
    valid: Vec<bool>,
}

/// Computes (q, qd, qdd) per record (`n` values each, record-major) and the
/// jerk by a central difference of qdd over +-`jerk_span` seconds.
///
/// The controller's estimates are its observer's prediction for the next
/// tick, so [`StateSource::Estimated`] moves them back by one control
/// period (`q - T qd`, `qd - T qdd`, `T` from the records' tick numbers).
fn compute_states(recs: &[TickRecord], src: StateSource, n: usize, jerk_span: f64) -> States {
    let m = recs.len();
    let mut st = States {
        q: vec![0.0; m * n],
        qd: vec![0.0; m * n],
        qdd: vec![0.0; m * n],
        jerk: vec![0.0; m * n],
        valid: vec![false; m],
    };
    // the control period, from tick numbers and times
    let period = if m >= 2 && recs[m - 1].tick > recs[0].tick {
        (recs[m - 1].t - recs[0].t) / (recs[m - 1].tick - recs[0].tick) as f64
    } else {
        0.0
    };
    for k in 0..m {
        let r = &recs[k];
        let o = k * n;
        match src {
            StateSource::EstimatedRaw => {
                st.q[o..o + n].copy_from_slice(&r.q_est[..n]);
                st.qd[o..o + n].copy_from_slice(&r.qd_est[..n]);
                st.qdd[o..o + n].copy_from_slice(&r.qdd_est[..n]);
                st.valid[k] = true;
            }
            StateSource::Estimated | StateSource::True => {
                if k == 0 || k + 1 >= m {
                    continue;
                }
                let (a, b) = (&recs[k - 1], &recs[k + 1]);
                let dt = b.t - a.t;
                if !(dt > 0.0 && dt.is_finite()) {
                    continue;
                }
                for j in 0..n {
                    if src == StateSource::Estimated {
                        let qdd = (b.qd_est[j] - a.qd_est[j]) / dt;
                        st.q[o + j] = r.q_est[j] - period * r.qd_est[j];
                        st.qd[o + j] = r.qd_est[j] - period * qdd;
                        st.qdd[o + j] = qdd;
                    } else {
                        st.q[o + j] = r.q[j];
                        st.qd[o + j] = r.qd[j];
                        st.qdd[o + j] = (b.qd[j] - a.qd[j]) / dt;
                    }
                }
                st.valid[k] = true;
            }
        }
    }
    let dt_rec = if m >= 2 {
        ((recs[m - 1].t - recs[0].t) / (m - 1) as f64).max(1e-9)
    } else {
        1e-4
    };
    let h = ((jerk_span / dt_rec).round() as usize).max(1);
    let had = st.valid.clone();
    for k in 0..m {
        if k < h || k + h >= m || !had[k - h] || !had[k + h] {
            st.valid[k] = false;
            continue;
        }
        let dt = recs[k + h].t - recs[k - h].t;
        for j in 0..n {
            st.jerk[k * n + j] = (st.qdd[(k + h) * n + j] - st.qdd[(k - h) * n + j]) / dt;
        }
    }
    st
}

/// One block-averaged equation: joint, regressor row (full layout), the
/// measured torque and the known drive-train and model torques.
struct Row<'a> {
    joint: usize,
    phi: &'a [f64],
    /// `tau_joint + tau_hand` \[N*m\].
    measured: f64,
    /// Known rotor terms `Jm r^2 qdd + r^2 b qd` \[N*m\].
    rotor: f64,
    /// The model's rigid-body torque `Y pi_model` \[N*m\].
    rigid_model: f64,
}

/// Walks the records in blocks and calls `f` for every usable equation.
fn for_each_row(
    recs: &[TickRecord],
    robot: &Robot,
    lay: &Layout,
    opts: &IdentifyOptions,
    mut f: impl FnMut(&Row<'_>),
) -> Result<(), CalibError> {
    let n = robot.dof();
    let p = lay.ncols();
    let mut rws = RegressorWorkspace::new(robot);
    let st = compute_states(recs, opts.state, n, JERK_SPAN);
    let dt = if recs.len() >= 2 {
        ((recs[recs.len() - 1].t - recs[0].t) / (recs.len() - 1) as f64).max(1e-9)
    } else {
        1e-4
    };
    let block = ((opts.block_time / dt).round() as usize).max(1);
    let max_jerk = opts.max_jerk.unwrap_or(f64::INFINITY);
    let mut phi = vec![vec![0.0; p]; n];
    let mut meas = vec![0.0; n];
    let mut rotor = vec![0.0; n];
    let mut rigid = vec![0.0; n];
    let mut sign = vec![0i8; n];
    let mut ok = vec![true; n];
    let mut k = 0;
    while k < recs.len() {
        let end = (k + block).min(recs.len());
        for j in 0..n {
            phi[j].fill(0.0);
            meas[j] = 0.0;
            rotor[j] = 0.0;
            rigid[j] = 0.0;
            sign[j] = 0;
            ok[j] = true;
        }
        let mut count = 0usize;
        for kk in k..end {
            if !st.valid[kk] {
                continue;
            }
            let o = kk * n;
            let (q, qd, qdd) = (&st.q[o..o + n], &st.qd[o..o + n], &st.qdd[o..o + n]);
            // rows of joints too slow, reversing or too jerky anywhere in
            // the block are dropped
            for j in 0..n {
                let s = if qd[j] >= opts.min_speed {
                    1
                } else if qd[j] <= -opts.min_speed {
                    -1
                } else {
                    0
                };
                if s == 0 || (sign[j] != 0 && sign[j] != s) || st.jerk[o + j].abs() > max_jerk {
                    ok[j] = false;
                }
                sign[j] = s;
            }
            if !ok.iter().any(|&o| o) {
                continue;
            }
            let y = match regressor(robot, &mut rws, q, qd, qdd) {
                Ok(y) => y,
                Err(_) => {
                    // a NaN in the log: drop the block for every joint
                    ok.fill(false);
                    continue;
                }
            };
            count += 1;
            let r = &recs[kk];
            for j in 0..n {
                if !ok[j] {
                    continue;
                }
                let pj = &mut phi[j];
                for (c, &col) in lay.base.iter().enumerate() {
                    pj[c] += y[(j, col)];
                }
                let mut rm = 0.0;
                for (c, &v) in lay.pi_model.iter().enumerate() {
                    rm += y[(j, c)] * v;
                }
                rigid[j] += rm;
                lay.add_friction(j, qd[j], 1.0, pj);
                meas[j] += r.tau_joint[j] + r.tau_operator[j];
                rotor[j] += lay.armature[j] * qdd[j] + lay.rotor_loss[j] * qd[j];
            }
        }
        if count > 0 {
            let w = 1.0 / count as f64;
            for j in 0..n {
                if !ok[j] || !meas[j].is_finite() {
                    continue;
                }
                for v in phi[j].iter_mut() {
                    *v *= w;
                }
                f(&Row {
                    joint: j,
                    phi: &phi[j],
                    measured: meas[j] * w,
                    rotor: rotor[j] * w,
                    rigid_model: rigid[j] * w,
                });
            }
        }
        k = end;
    }
    Ok(())
}

/// Half-width of the central difference that estimates the jerk \[s\].
const JERK_SPAN: f64 = 0.01;

/// Normal equations of a column subset.
struct Normal {
    cols: Vec<usize>,
    n: DMatrix<f64>,
    b: DVector<f64>,
    yy: f64,
    rows: usize,
}

impl Normal {
    fn new(cols: Vec<usize>) -> Self {
        let p = cols.len();
        Self {
            cols,
            n: DMatrix::zeros(p, p),
            b: DVector::zeros(p),
            yy: 0.0,
            rows: 0,
        }
    }

    fn add(&mut self, phi: &[f64], y: f64) {
        let p = self.cols.len();
        for a in 0..p {
            let va = phi[self.cols[a]];
            if va == 0.0 {
                continue;
            }
            self.b[a] += va * y;
            for b in a..p {
                self.n[(a, b)] += va * phi[self.cols[b]];
            }
        }
        self.yy += y * y;
        self.rows += 1;
    }

    /// Solves; returns (theta, std errors, condition number, rss) or the
    /// unexcited columns.
    #[allow(clippy::type_complexity)]
    fn solve(&self) -> (Option<(Vec<f64>, Vec<f64>, f64)>, f64, Vec<usize>) {
        let p = self.cols.len();
        let mut nm = self.n.clone();
        for a in 0..p {
            for b in 0..a {
                nm[(a, b)] = nm[(b, a)];
            }
        }
        // column scaling: unit-norm columns of W
        let d: Vec<f64> = (0..p).map(|a| nm[(a, a)].max(0.0).sqrt()).collect();
        let dead: Vec<usize> = (0..p).filter(|&a| d[a] <= 1e-12).collect();
        if !dead.is_empty() || self.rows < p {
            return (None, f64::INFINITY, dead);
        }
        let mut s = nm.clone();
        for a in 0..p {
            for b in 0..p {
                s[(a, b)] /= d[a] * d[b];
            }
        }
        let eig = s.clone().symmetric_eigen();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        let mut lo_idx = 0;
        for (k, &l) in eig.eigenvalues.iter().enumerate() {
            if l < lo {
                lo = l;
                lo_idx = k;
            }
            hi = hi.max(l);
        }
        let cond = if lo > 0.0 {
            (hi / lo).sqrt()
        } else {
            f64::INFINITY
        };
        if !(cond.is_finite() && cond < 1e8) {
            // the weakest direction names the unexcited parameters
            let v = eig.eigenvectors.column(lo_idx);
            let mut idx: Vec<usize> = (0..p).filter(|&a| v[a].abs() > 0.3).collect();
            if idx.is_empty() {
                idx.push(v.iamax());
            }
            return (None, cond, idx);
        }
        // solve the scaled system by the eigen-decomposition
        let bs = DVector::from_iterator(p, (0..p).map(|a| self.b[a] / d[a]));
        let vt_b = eig.eigenvectors.transpose() * bs;
        let mut z = DVector::zeros(p);
        for k in 0..p {
            z[k] = vt_b[k] / eig.eigenvalues[k];
        }
        let x_s = &eig.eigenvectors * z;
        let theta: Vec<f64> = (0..p).map(|a| x_s[a] / d[a]).collect();
        let th = DVector::from_vec(theta.clone());
        let rss = (self.yy - 2.0 * th.dot(&self.b) + (th.transpose() * &nm * &th)[(0, 0)]).max(0.0);
        let dof = (self.rows - p).max(1) as f64;
        let sigma2 = rss / dof;
        // (W^T W)^-1 = D^-1 V L^-1 V^T D^-1
        let mut se = vec![0.0; p];
        for a in 0..p {
            let mut acc = 0.0;
            for k in 0..p {
                let v = eig.eigenvectors[(a, k)];
                acc += v * v / eig.eigenvalues[k];
            }
            se[a] = (sigma2 * acc).sqrt() / d[a];
        }
        (Some((theta, se, rss)), cond, Vec::new())
    }
}

/// Identifies friction (and, with an exciting run, the base inertial
/// parameters) of `robot` from a run's records (see the module
/// documentation for the equation and [`IdentifyOptions`] for the choices).
///
/// `robot` is the model of the run: its kinematics, drive trains and motors
/// are taken as known, its inertials are the prior for
/// [`ParameterSet::Friction`] and the reference values reported.
///
/// Errors: [`CalibError::JointMismatch`] if the records have another joint
/// count, [`CalibError::NotEnoughData`] if too few equations remain,
/// [`CalibError::RankDeficient`] if the run does not excite every fitted
/// parameter (no motion, a joint that never moves in one direction),
/// [`CalibError::Invalid`] for bad options.
pub fn identify(
    records: &[TickRecord],
    robot: &Robot,
    opts: &IdentifyOptions,
) -> Result<Identification, CalibError> {
    let n = robot.dof();
    if !(opts.min_speed.is_finite() && opts.min_speed > 0.0) {
        return Err(CalibError::Invalid(format!(
            "min speed must be > 0 rad/s, got {}",
            opts.min_speed
        )));
    }
    if !(opts.block_time.is_finite() && opts.block_time >= 0.0) {
        return Err(CalibError::Invalid(format!(
            "block time must be >= 0 s, got {}",
            opts.block_time
        )));
    }
    if let Some(vs) = opts.stribeck_velocity {
        if !(vs.is_finite() && vs > 0.0) {
            return Err(CalibError::Invalid(format!(
                "Stribeck velocity must be > 0 rad/s, got {vs}"
            )));
        }
    }
    if let Some(r) = records.iter().find(|r| r.n != n) {
        return Err(CalibError::JointMismatch {
            log: (0..r.n).map(|j| format!("joint {}", j + 1)).collect(),
            model: robot.joint_names().to_vec(),
        });
    }
    let mut lay = Layout::new(robot, opts)?;
    let p = lay.ncols();
    let nb = lay.nb();
    let mut full = Normal::new((0..p).collect());
    let mut fric = Normal::new((nb..p).collect());
    let mut sum_y2 = 0.0;
    let mut per_joint = vec![0usize; n];
    for_each_row(records, robot, &lay, opts, |row| {
        let y = row.measured - row.rotor;
        full.add(row.phi, y);
        fric.add(row.phi, y - row.rigid_model);
        sum_y2 += row.measured * row.measured;
        per_joint[row.joint] += 1;
    })?;
    let rows = full.rows;
    let still: Vec<String> = (0..n)
        .filter(|&j| per_joint[j] == 0)
        .map(|j| {
            format!(
                "the friction of {} (it never moves at >= {} rad/s)",
                robot.joint_names()[j],
                opts.min_speed
            )
        })
        .collect();
    if !still.is_empty() {
        return Err(CalibError::RankDeficient {
            condition: f64::INFINITY,
            unexcited: still,
        });
    }
    let names_f = lay.friction_names(robot);
    let mut names: Vec<(String, String)> = lay
        .base_names
        .iter()
        .map(|s| (s.clone(), "SI".to_string()))
        .collect();
    names.extend(names_f.iter().map(|(a, u)| (a.clone(), u.to_string())));
    let needed = match opts.parameters {
        ParameterSet::Friction => p - nb,
        _ => p,
    };
    if rows < needed.max(1) {
        return Err(CalibError::NotEnoughData {
            rows,
            parameters: needed,
            min_speed: opts.min_speed,
        });
    }
    let (sol_full, cond_full, dead_full) = full.solve();
    let use_full = match opts.parameters {
        ParameterSet::Full => true,
        ParameterSet::Friction => false,
        ParameterSet::Auto => sol_full.is_some() && cond_full <= opts.max_condition,
    };
    let mut notes = Vec::new();
    let (theta, se, rss, cond) = if use_full {
        match sol_full {
            Some((t, s, r)) => (t, s, r, cond_full),
            None => {
                return Err(CalibError::RankDeficient {
                    condition: cond_full,
                    unexcited: dead_full.iter().map(|&c| names[c].0.clone()).collect(),
                })
            }
        }
    } else {
        let (sol, cond, dead) = fric.solve();
        match sol {
            Some((t, s, r)) => {
                let mut th = lay.base_model.clone();
                th.extend(t);
                let mut ss = vec![0.0; nb];
                ss.extend(s);
                if opts.parameters == ParameterSet::Auto {
                    notes.push(format!(
                        "inertial parameters not fitted: the full regressor's condition number is {cond_full:.3e} > {:.0}; the model's rigid-body torque is used",
                        opts.max_condition
                    ));
                }
                (th, ss, r, cond)
            }
            None => {
                return Err(CalibError::RankDeficient {
                    condition: cond,
                    unexcited: dead.iter().map(|&c| names[nb + c].0.clone()).collect(),
                })
            }
        }
    };
    lay.full = use_full;
    // the parameters, and the friction they give
    let fmodel = lay.friction_model(robot);
    let mut parameters = Vec::with_capacity(p);
    if use_full {
        for c in 0..nb {
            parameters.push(Parameter {
                name: names[c].0.clone(),
                value: theta[c],
                std_error: se[c],
                model_value: lay.base_model[c],
                unit: base_unit(&lay.base_names[c]).into(),
            });
        }
    }
    for c in nb..p {
        parameters.push(Parameter {
            name: names[c].0.clone(),
            value: theta[c],
            std_error: se[c],
            model_value: fmodel[c - nb],
            unit: names[c].1.clone(),
        });
    }
    let mut friction = Vec::with_capacity(n);
    for j in 0..n {
        let o = nb + lay.friction_per_joint * j;
        let mut c = o;
        let fv = theta[c];
        c += 1;
        let (cp, cn) = if lay.asym {
            c += 2;
            (theta[o + 1], theta[o + 2])
        } else {
            c += 1;
            (theta[o + 1], theta[o + 1])
        };
        let strib = lay.stribeck.map(|vs| {
            let (ep, en) = if lay.asym {
                (theta[c], theta[c + 1])
            } else {
                (theta[c], theta[c])
            };
            (ep, en, vs)
        });
        let name = &robot.joint_names()[j];
        let clamp = |v: f64, what: &str, notes: &mut Vec<String>| {
            if v < 0.0 {
                notes.push(format!(
                    "{what} of {name} identified as {v:.4}, clamped to 0"
                ));
                0.0
            } else {
                v
            }
        };
        let fv = clamp(fv, "viscous friction", &mut notes);
        let cp = clamp(cp, "Coulomb friction (+)", &mut notes);
        let cn = clamp(cn, "Coulomb friction (-)", &mut notes);
        friction.push(JointFriction {
            viscous: fv,
            coulomb_positive: cp,
            coulomb_negative: cn,
            stribeck: strib.map(|(ep, en, vs)| Stribeck {
                static_positive: cp + ep.max(0.0),
                static_negative: cn + en.max(0.0),
                velocity: vs,
            }),
        });
    }
    Ok(Identification {
        options: opts.clone(),
        fitted: if use_full {
            ParameterSet::Full
        } else {
            ParameterSet::Friction
        },
        parameters,
        friction,
        condition_number: cond,
        condition_number_full: cond_full,
        equations: rows,
        samples: records.len(),
        residual_rms: (rss / rows.max(1) as f64).sqrt(),
        torque_rms: (sum_y2 / rows.max(1) as f64).sqrt(),
        notes,
        layout: lay,
        theta,
    })
}

fn base_unit(desc: &str) -> &'static str {
    // the leading standard parameter names the unit of the combination
    if desc.starts_with("m_") {
        "kg"
    } else if desc.starts_with("mc") {
        "kg*m"
    } else {
        "kg*m^2"
    }
}

impl Identification {
    /// The model with the identified friction (inertials: the given
    /// model's; the identified base parameters do not determine the links'
    /// inertials, see `docs/calibration.md`).
    pub fn identified_robot(&self, robot: &Robot) -> Result<Robot, CalibError> {
        Ok(robot.with_friction(&self.friction)?)
    }

    /// The identified model as a JSON model file (schema of
    /// `paper-arm.json`; asymmetric Coulomb levels in `coulomb_negative`).
    /// Any robot has one (the tree form for a URDF model).
    pub fn model_file(&self, robot: &Robot) -> Result<ModelFile, CalibError> {
        let r = self.identified_robot(robot)?;
        let mut m = r.to_model_file();
        m.description = Some(format!(
                "{}: friction identified by zfd calibrate identify ({} parameters, {} equations, condition number {:.1}, state {})",
                robot.name(),
                self.fitted.name(),
                self.equations,
                self.condition_number,
                self.options.state.name()
            ));
        Ok(m)
    }

    /// Predicts the joint torques of another run with the identified
    /// parameters and compares them with its measured ones, over the
    /// equations the same options select (moving joints, averaged blocks).
    pub fn validate(
        &self,
        records: &[TickRecord],
        robot: &Robot,
    ) -> Result<Validation, CalibError> {
        let n = robot.dof();
        if robot.dof() != self.layout.n {
            return Err(CalibError::JointMismatch {
                log: vec![format!("{} joints", self.layout.n)],
                model: robot.joint_names().to_vec(),
            });
        }
        if let Some(r) = records.iter().find(|r| r.n != n) {
            return Err(CalibError::JointMismatch {
                log: (0..r.n).map(|j| format!("joint {}", j + 1)).collect(),
                model: robot.joint_names().to_vec(),
            });
        }
        let lay = &self.layout;
        let nb = lay.nb();
        let mut e2 = vec![0.0; n];
        let mut t2 = vec![0.0; n];
        let mut cnt = vec![0usize; n];
        for_each_row(records, robot, lay, &self.options, |row| {
            let mut pred = row.rotor;
            if lay.full {
                for c in 0..nb {
                    pred += row.phi[c] * self.theta[c];
                }
            } else {
                pred += row.rigid_model;
            }
            for c in nb..lay.ncols() {
                pred += row.phi[c] * self.theta[c];
            }
            let e = pred - row.measured;
            e2[row.joint] += e * e;
            t2[row.joint] += row.measured * row.measured;
            cnt[row.joint] += 1;
        })?;
        let total: usize = cnt.iter().sum();
        if total == 0 {
            return Err(CalibError::NotEnoughData {
                rows: 0,
                parameters: 1,
                min_speed: self.options.min_speed,
            });
        }
        let error_rms = (e2.iter().sum::<f64>() / total as f64).sqrt();
        let torque_rms = (t2.iter().sum::<f64>() / total as f64).sqrt();
        Ok(Validation {
            error_rms,
            torque_rms,
            relative: error_rms / torque_rms.max(1e-300),
            per_joint: (0..n)
                .map(|j| {
                    let c = cnt[j].max(1) as f64;
                    ((e2[j] / c).sqrt(), (t2[j] / c).sqrt())
                })
                .collect(),
            equations: total,
        })
    }

    /// A text report: the fit, then one line per parameter.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "identified {} parameters from {} samples ({} equations, state {}, |qd| >= {} rad/s)",
            self.fitted.name(),
            self.samples,
            self.equations,
            self.options.state.name(),
            self.options.min_speed
        );
        let _ = writeln!(
            s,
            "  condition number {:.1} (full regressor {:.3e}), residual rms {:.4} N*m of torque rms {:.3} N*m ({:.2} %)",
            self.condition_number,
            self.condition_number_full,
            self.residual_rms,
            self.torque_rms,
            100.0 * self.residual_rms / self.torque_rms.max(1e-300)
        );
        for note in &self.notes {
            let _ = writeln!(s, "  note: {note}");
        }
        let _ = writeln!(
            s,
            "  {:<44} {:>12} {:>11} {:>12}  unit",
            "parameter", "value", "std err", "model"
        );
        for p in &self.parameters {
            let _ = writeln!(
                s,
                "  {:<44} {:>12.5} {:>11.2e} {:>12.5}  {}",
                shorten(&p.name, 44),
                p.value,
                p.std_error,
                p.model_value,
                p.unit
            );
        }
        s
    }
}

fn shorten(s: &str, w: usize) -> String {
    if s.chars().count() <= w {
        s.to_string()
    } else {
        let t: String = s.chars().take(w - 3).collect();
        format!("{t}...")
    }
}

/// Reads a log and identifies from it ([`identify`]). With `state = None`
/// the state source follows the run: the true state for an
/// `--ideal-sensors` run (as the log's `zfd.run` options say), the
/// estimates otherwise.
///
/// Errors, besides those of [`identify`]: [`CalibError::Log`] if the file is
/// not a readable zfd MCAP log, [`CalibError::MissingChannel`] if it lacks
/// `/joint_estimate` (estimated state) or `/operator`, and
/// [`CalibError::JointMismatch`] if its joints are not the model's.
pub fn identify_log(
    path: &Path,
    robot: &Robot,
    opts: &IdentifyOptions,
    state: Option<StateSource>,
) -> Result<(Identification, LoggedRunInfo), CalibError> {
    let (recs, info) = read_records(path, robot)?;
    let mut o = opts.clone();
    o.state = state.unwrap_or(if info.ideal_sensors {
        StateSource::True
    } else {
        StateSource::Estimated
    });
    if o.state != StateSource::True && !info.topics.iter().any(|t| t == "/joint_estimate") {
        return Err(CalibError::MissingChannel {
            path: path.to_path_buf(),
            topic: "/joint_estimate".into(),
            why: "the estimated state",
        });
    }
    Ok((identify(&recs, robot, &o)?, info))
}

/// What [`read_records`] learnt about a log besides its records.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoggedRunInfo {
    /// Scenario of the run.
    pub scenario: String,
    /// Whether the run had ideal sensors.
    pub ideal_sensors: bool,
    /// Channels (topics) in the file.
    pub topics: Vec<String>,
    /// Records read.
    pub records: usize,
}

/// Reads a log's records for identification and checks them against the
/// model: the joints must be the model's, and the file must have the
/// `/joint_states` and `/operator` channels.
pub fn read_records(
    path: &Path,
    robot: &Robot,
) -> Result<(Vec<TickRecord>, LoggedRunInfo), CalibError> {
    let run = read_log(path)?;
    let topics = channel_topics(path);
    for (topic, why) in [
        ("/joint_states", "positions, velocities and joint torques"),
        ("/operator", "the hand's torque"),
    ] {
        if !topics.iter().any(|t| t == topic) {
            return Err(CalibError::MissingChannel {
                path: path.to_path_buf(),
                topic: topic.into(),
                why,
            });
        }
    }
    if run.joint_names != robot.joint_names() {
        return Err(CalibError::JointMismatch {
            log: run.joint_names.clone(),
            model: robot.joint_names().to_vec(),
        });
    }
    let ideal = run
        .run
        .get("options_json")
        .and_then(|s| serde_json::from_str::<serde_json::Value>(s).ok())
        .and_then(|v| v.get("ideal_sensors").and_then(|b| b.as_bool()))
        .unwrap_or(false);
    let info = LoggedRunInfo {
        scenario: run.run.get("scenario").cloned().unwrap_or_default(),
        ideal_sensors: ideal,
        topics,
        records: run.records.len(),
    };
    Ok((run.records, info))
}

/// Topics of an MCAP file's channels (from its summary section; empty if it
/// cannot be read, which [`read_log`] reports first).
fn channel_topics(path: &Path) -> Vec<String> {
    let Ok(data) = std::fs::read(path) else {
        return Vec::new();
    };
    let mut topics = Vec::new();
    if let Ok(Some(summary)) = mcap::Summary::read(&data) {
        for c in summary.channels.values() {
            topics.push(c.topic.clone());
        }
    }
    topics.sort();
    topics.dedup();
    topics
}

// ---------------------------------------------------------------------------
// Excitation trajectories
// ---------------------------------------------------------------------------

/// Settings of [`optimise_excitation`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExcitationOptions {
    /// Base frequency \[Hz\].
    pub base_hz: f64,
    /// Harmonics per joint.
    pub harmonics: usize,
    /// Full periods of the run.
    pub periods: u32,
    /// Fade-in / fade-out time \[s\].
    pub fade: f64,
    /// Largest excursion from the start pose per joint \[rad\].
    pub max_excursion: f64,
    /// Largest speed, as a fraction of each joint's velocity limit (and at
    /// most 1.5 rad/s).
    pub speed_fraction: f64,
    /// Largest acceleration \[rad/s^2\].
    pub max_acceleration: f64,
    /// Largest torque, as a fraction of each joint's limit.
    pub torque_fraction: f64,
    /// Search iterations.
    pub iterations: usize,
    /// Time samples per period where the condition number is evaluated.
    pub samples: usize,
    /// Seed of the search.
    pub seed: u64,
    /// Start pose \[rad\] (default: the `excitation` scenario's).
    pub q0: Option<Vec<f64>>,
}

impl Default for ExcitationOptions {
    fn default() -> Self {
        Self {
            base_hz: 0.2,
            harmonics: 4,
            periods: 2,
            fade: 0.5,
            max_excursion: 1.0,
            speed_fraction: 0.4,
            max_acceleration: 6.0,
            torque_fraction: 0.7,
            iterations: 1500,
            samples: 200,
            seed: 1,
            q0: None,
        }
    }
}

/// Condition number of the identification regressor (base inertial
/// parameters and asymmetric friction, columns scaled to unit norm) along
/// one period of `traj` about `q0`, with the rows of joints slower than
/// 0.04 rad/s left out as [`identify`] does. `INFINITY` if rank-deficient.
pub fn excitation_condition(
    robot: &Robot,
    traj: &FourierTrajectory,
    q0: &[f64],
    samples: usize,
) -> Result<f64, CalibError> {
    let opts = IdentifyOptions::default();
    let lay = Layout::new(robot, &opts)?;
    let mut rws = RegressorWorkspace::new(robot);
    Ok(condition_of(robot, &lay, &mut rws, traj, q0, samples, None)?.0)
}

/// Condition number along a trajectory and whether it respects the torque
/// limits (`limits` = `(fraction, torque limits)`).
fn condition_of(
    robot: &Robot,
    lay: &Layout,
    rws: &mut RegressorWorkspace,
    traj: &FourierTrajectory,
    q0: &[f64],
    samples: usize,
    limits: Option<(f64, &[f64])>,
) -> Result<(f64, bool), CalibError> {
    let n = robot.dof();
    let p = lay.ncols();
    let mut nrm = Normal::new((0..p).collect());
    let period = 1.0 / traj.base_hz;
    let t0 = traj.fade;
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut phi = vec![0.0; p];
    let mut torque_ok = true;
    let pi = &lay.pi_model;
    for s in 0..samples.max(1) {
        let t = t0 + period * s as f64 / samples.max(1) as f64;
        for j in 0..n {
            let (a, b, c) = traj.eval_joint(j, t);
            q[j] = q0[j] + a;
            qd[j] = b;
            qdd[j] = c;
        }
        let y = regressor(robot, rws, &q, &qd, &qdd)?;
        for j in 0..n {
            if let Some((frac, lim)) = limits {
                let mut tau = lay.armature[j] * qdd[j];
                for (c, &v) in pi.iter().enumerate() {
                    tau += y[(j, c)] * v;
                }
                let f = robot.friction()[j];
                tau += f.viscous * qd[j] + f.coulomb_positive.max(f.coulomb_negative);
                if tau.abs() > frac * lim[j] {
                    torque_ok = false;
                }
            }
            if qd[j].abs() < 0.04 {
                continue;
            }
            phi.fill(0.0);
            for (c, &col) in lay.base.iter().enumerate() {
                phi[c] = y[(j, col)];
            }
            lay.add_friction(j, qd[j], 1.0, &mut phi);
            nrm.add(&phi, 0.0);
        }
    }
    let (_, cond, _) = nrm.solve();
    Ok((cond, torque_ok))
}

/// Designs an excitation trajectory for `robot`: a finite Fourier series
/// per joint ([`FourierTrajectory`]) whose identification regressor has a
/// small condition number, within an excursion, speed, acceleration and
/// torque budget. A (1+1) evolution strategy on the coefficients: each
/// candidate is scaled per joint so that its tightest limit is just met,
/// and kept if it lowers the condition number. Returns the trajectory and
/// its condition number. Deterministic for a seed.
pub fn optimise_excitation(
    robot: &Robot,
    opts: &ExcitationOptions,
) -> Result<(FourierTrajectory, f64), CalibError> {
    let n = robot.dof();
    if opts.harmonics == 0 || opts.samples < 10 || !(opts.base_hz > 0.0 && opts.fade > 0.0) {
        return Err(CalibError::Invalid(
            "excitation: harmonics >= 1, samples >= 10, base frequency and fade > 0".into(),
        ));
    }
    let q0 = opts
        .q0
        .clone()
        .unwrap_or_else(|| ScenarioKind::Excitation.initial_q(robot));
    if q0.len() != n {
        return Err(CalibError::Invalid(format!(
            "excitation: start pose has {} joints, the model {n}",
            q0.len()
        )));
    }
    let lay = Layout::new(robot, &IdentifyOptions::default())?;
    let mut rws = RegressorWorkspace::new(robot);
    let lim: Vec<f64> = robot.limits().iter().map(|l| l.effort).collect();
    let vmax: Vec<f64> = robot
        .limits()
        .iter()
        .map(|l| (opts.speed_fraction * l.velocity).min(1.5))
        .collect();
    let h = opts.harmonics;
    let mut rng = crate::rng::Rng::new(opts.seed);
    let make = |c: &[f64]| -> FourierTrajectory {
        let mut t = FourierTrajectory {
            base_hz: opts.base_hz,
            periods: opts.periods,
            fade: opts.fade,
            a: (0..n)
                .map(|j| c[j * 2 * h..j * 2 * h + h].to_vec())
                .collect(),
            b: (0..n)
                .map(|j| c[j * 2 * h + h..(j + 1) * 2 * h].to_vec())
                .collect(),
        };
        // scale each joint to its tightest limit
        let w = core::f64::consts::TAU * opts.base_hz;
        for j in 0..n {
            let (mut mq, mut mv, mut ma) = (0.0f64, 0.0f64, 0.0f64);
            for s in 0..opts.samples {
                let tt = s as f64 / (opts.samples as f64 * opts.base_hz);
                let (mut f, mut fd, mut fdd) = (0.0, 0.0, 0.0);
                for l in 0..h {
                    let wl = w * (l + 1) as f64;
                    let (sn, cs) = (wl * tt).sin_cos();
                    f += (t.a[j][l] * sn - t.b[j][l] * cs) / wl;
                    fd += t.a[j][l] * cs + t.b[j][l] * sn;
                    fdd += wl * (t.b[j][l] * cs - t.a[j][l] * sn);
                }
                mq = mq.max(f.abs());
                mv = mv.max(fd.abs());
                ma = ma.max(fdd.abs());
            }
            let k = (opts.max_excursion / mq.max(1e-12))
                .min(vmax[j] / mv.max(1e-12))
                .min(opts.max_acceleration / ma.max(1e-12));
            for l in 0..h {
                t.a[j][l] *= k;
                t.b[j][l] *= k;
            }
        }
        t
    };
    let dim = n * 2 * h;
    let mut best: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
    let mut traj = make(&best);
    let (mut cost, mut ok) = condition_of(
        robot,
        &lay,
        &mut rws,
        &traj,
        &q0,
        opts.samples,
        Some((opts.torque_fraction, &lim)),
    )?;
    if !ok {
        cost = f64::INFINITY;
    }
    let mut sigma = 0.3;
    for _ in 0..opts.iterations {
        let cand: Vec<f64> = best.iter().map(|&c| c + sigma * rng.normal()).collect();
        let t = make(&cand);
        let (c, tok) = condition_of(
            robot,
            &lay,
            &mut rws,
            &t,
            &q0,
            opts.samples,
            Some((opts.torque_fraction, &lim)),
        )?;
        if tok && c < cost {
            best = cand;
            traj = t;
            cost = c;
            ok = true;
            sigma *= 1.5;
        } else {
            sigma *= 0.9;
        }
        sigma = sigma.clamp(0.01, 1.0);
    }
    if !ok {
        return Err(CalibError::Invalid(
            "excitation: no trajectory within the torque limits was found".into(),
        ));
    }
    Ok((traj, cost))
}

// ---------------------------------------------------------------------------
// The paper's sweep
// ---------------------------------------------------------------------------

/// What counts as jamming in the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JamCriteria {
    /// Largest acceptable error to the hand's target while it pulls \[rad\]
    /// (default 5 deg: the arm lags or stalls behind the hand).
    pub target_error_max: f64,
    /// Velocity sign reversals of the dragged joint while the hand pulls it
    /// one way that count as stick-slip (default 2).
    pub reversals: u32,
    /// Hysteresis of a reversal: the speed must pass +-this \[rad/s\]
    /// (default 0.01).
    pub reversal_speed: f64,
}

impl Default for JamCriteria {
    fn default() -> Self {
        Self {
            target_error_max: 5f64.to_radians(),
            reversals: 2,
            reversal_speed: 0.01,
        }
    }
}

/// Settings of [`sweep`].
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// Joint whose compensation is swept (index from 0: the paper's joint
    /// 2 is 1).
    pub joint: usize,
    /// Coulomb compensation gains (1 = the model's Coulomb level).
    pub coulomb_gains: Vec<f64>,
    /// Viscous compensation gains.
    pub viscous_gains: Vec<f64>,
    /// Compensation mode.
    pub mode: Mode,
    /// Sensor noise of the runs.
    pub noise: Option<SensorNoise>,
    /// Seed of the runs.
    pub seed: u64,
    /// Jamming criteria.
    pub jam: JamCriteria,
}

impl SweepOptions {
    /// The default grid for the paper's joint 2 in `mode`: gains 0 to 2 in
    /// steps of 0.25 for both (81 pairs, 162 runs of 3.5 s).
    pub fn new(mode: Mode) -> Self {
        let g: Vec<f64> = (0..=8).map(|k| 0.25 * k as f64).collect();
        Self {
            joint: 1,
            coulomb_gains: g.clone(),
            viscous_gains: g,
            mode,
            noise: Some(SensorNoise::default()),
            seed: 0,
            jam: JamCriteria::default(),
        }
    }
}

/// One pair of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepPoint {
    /// Coulomb gain.
    pub coulomb_gain: f64,
    /// Viscous gain.
    pub viscous_gain: f64,
    /// Coulomb compensation of the joint \[N*m\] (gain x model level).
    pub coulomb_nm: f64,
    /// Viscous compensation of the joint \[N*m*s/rad\].
    pub viscous_nms: f64,
    /// Operator effort of `drag-j2`, RMS \[N*m\].
    pub effort_rms: f64,
    /// Peak operator effort of `drag-j2` \[N*m\].
    pub effort_peak: f64,
    /// Whether `drag-j2` reached 30 +- 1 deg.
    pub reached_target: bool,
    /// Largest target error while the hand pulls (`drag-j2`) \[rad\].
    pub target_error_max: f64,
    /// Velocity sign reversals of the joint while the hand pulls (`drag-j2`).
    pub reversals: u32,
    /// Whether `drag-release` stayed within 1 deg of the release pose target.
    pub release_holds: bool,
    /// Drift speed after release (`drag-release`) \[rad/s\].
    pub drift_speed: f64,
    /// Whether the runaway detector fired in either run.
    pub runaway: bool,
    /// Jamming: not reached, target error above the bound, or stick-slip
    /// (reversals at or above the criterion) in `drag-j2`.
    pub jam: bool,
    /// Acceptable: reached, no jam, no runaway, and the release holds.
    pub acceptable: bool,
}

/// The whole sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepResult {
    /// Mode.
    pub mode: String,
    /// Joint name.
    pub joint: String,
    /// The model's Coulomb level of the joint \[N*m\].
    pub model_coulomb: f64,
    /// The model's viscous coefficient of the joint \[N*m*s/rad\].
    pub model_viscous: f64,
    /// Every pair, Coulomb-major.
    pub points: Vec<SweepPoint>,
    /// Wall-clock time \[s\].
    pub wall_time_s: f64,
}

/// Counts velocity sign reversals of one joint while the hand pulls.
struct ReversalProbe {
    joint: usize,
    window: (f64, f64),
    speed: f64,
    state: i8,
    reversals: u32,
}

impl TickSink for ReversalProbe {
    fn tick(&mut self, rec: &TickRecord) -> Result<(), String> {
        if rec.t < self.window.0 || rec.t > self.window.1 || rec.tau_operator[self.joint] == 0.0 {
            return Ok(());
        }
        let v = rec.qd[self.joint];
        let s = if v > self.speed {
            1
        } else if v < -self.speed {
            -1
        } else {
            0
        };
        if s != 0 {
            if self.state != 0 && s != self.state {
                self.reversals += 1;
            }
            self.state = s;
        }
        Ok(())
    }
}

/// Runs the paper's calibration sweep (see the module documentation).
/// `progress(done, total)` is called after each pair, from worker threads.
///
/// Errors: [`CalibError::Invalid`] for an empty grid, a negative or
/// non-finite gain or a joint out of range; [`CalibError::Sim`] if a run fails.
pub fn sweep(
    robot: &Robot,
    opts: &SweepOptions,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<SweepResult, CalibError> {
    let n = robot.dof();
    if opts.joint >= n {
        return Err(CalibError::Invalid(format!(
            "joint {} does not exist (the model has {n} joints: 1..{n})",
            opts.joint + 1
        )));
    }
    if n < 2 {
        return Err(CalibError::Invalid(
            "the drag scenarios need at least 2 joints".into(),
        ));
    }
    if opts.coulomb_gains.is_empty() || opts.viscous_gains.is_empty() {
        return Err(CalibError::Invalid("empty gain grid".into()));
    }
    for &g in opts.coulomb_gains.iter().chain(&opts.viscous_gains) {
        if !(g.is_finite() && g >= 0.0) {
            return Err(CalibError::Invalid(format!(
                "gains must be finite and >= 0, got {g}"
            )));
        }
    }
    let base = robot.friction()[opts.joint];
    let pairs: Vec<(f64, f64)> = opts
        .coulomb_gains
        .iter()
        .flat_map(|&c| opts.viscous_gains.iter().map(move |&v| (c, v)))
        .collect();
    let total = pairs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let t0 = std::time::Instant::now();
    let points: Result<Vec<SweepPoint>, CalibError> = pairs
        .par_iter()
        .map(|&(kc, kv)| {
            let p = sweep_point(robot, opts, kc, kv);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Some(f) = progress {
                f(d, total);
            }
            p
        })
        .collect();
    Ok(SweepResult {
        mode: opts.mode.name().into(),
        joint: robot.joint_names()[opts.joint].clone(),
        model_coulomb: base.coulomb_positive,
        model_viscous: base.viscous,
        points: points?,
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

fn sweep_point(
    robot: &Robot,
    opts: &SweepOptions,
    kc: f64,
    kv: f64,
) -> Result<SweepPoint, CalibError> {
    let j = opts.joint;
    let mut fr = robot.friction().to_vec();
    fr[j] = fr[j].scaled(kv, kc);
    let model = robot.with_friction(&fr)?;
    let run_one = |kind: ScenarioKind| -> Result<(Summary, u32), CalibError> {
        let mut cfg = SimConfig::new(kind).with_mode(opts.mode);
        cfg.robot = model.clone();
        cfg.plant_friction = Some(robot.friction().to_vec());
        cfg.noise = opts.noise;
        cfg.seed = opts.seed;
        let end = if kind == ScenarioKind::DragJ2 {
            2.5
        } else {
            2.0
        };
        let mut probe = ReversalProbe {
            joint: j,
            window: (0.5, end),
            speed: opts.jam.reversal_speed,
            state: 0,
            reversals: 0,
        };
        let out = run(&cfg, Some(&mut probe), None)?;
        Ok((out.summary, probe.reversals))
    };
    let (drag, rev) = run_one(ScenarioKind::DragJ2)?;
    let (rel, _) = run_one(ScenarioKind::DragRelease)?;
    let jam = !drag.reached_target
        || drag.target_error_max > opts.jam.target_error_max
        || rev >= opts.jam.reversals;
    let runaway = drag.runaway || rel.runaway;
    let f = robot.friction()[j];
    Ok(SweepPoint {
        coulomb_gain: kc,
        viscous_gain: kv,
        coulomb_nm: kc * f.coulomb_positive,
        viscous_nms: kv * f.viscous,
        effort_rms: drag.effort_rms,
        effort_peak: drag.effort_peak,
        reached_target: drag.reached_target,
        target_error_max: drag.target_error_max,
        reversals: rev,
        release_holds: rel.reached_target,
        drift_speed: rel.drift_speed,
        runaway,
        jam,
        acceptable: drag.reached_target && !jam && !runaway && rel.reached_target,
    })
}

impl SweepResult {
    /// The pair of least effort among the acceptable ones.
    pub fn best(&self) -> Option<&SweepPoint> {
        self.points
            .iter()
            .filter(|p| p.acceptable)
            .min_by(|a, b| a.effort_rms.total_cmp(&b.effort_rms))
    }

    /// The sweep as CSV text (header and one line per pair).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "mode,joint,coulomb_gain,viscous_gain,coulomb_nm,viscous_nms,effort_rms_nm,effort_peak_nm,reached_target,target_error_max_deg,reversals,release_holds,drift_speed_rad_s,runaway,jam,acceptable\n",
        );
        for p in &self.points {
            let _ = writeln!(
                s,
                "{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{:.4},{},{},{:.6},{},{},{}",
                self.mode,
                self.joint,
                p.coulomb_gain,
                p.viscous_gain,
                p.coulomb_nm,
                p.viscous_nms,
                p.effort_rms,
                p.effort_peak,
                p.reached_target,
                p.target_error_max.to_degrees(),
                p.reversals,
                p.release_holds,
                p.drift_speed,
                p.runaway,
                p.jam,
                p.acceptable
            );
        }
        s
    }

    /// A one-screen summary: a map of the grid (`.` acceptable, `R`
    /// runaway, `J` jam, `D` release drifts, `*` the best) and the best pair.
    pub fn summary_text(&self) -> String {
        let mut s = String::new();
        let mut cs: Vec<f64> = self.points.iter().map(|p| p.coulomb_gain).collect();
        let mut vs: Vec<f64> = self.points.iter().map(|p| p.viscous_gain).collect();
        cs.sort_by(f64::total_cmp);
        cs.dedup();
        vs.sort_by(f64::total_cmp);
        vs.dedup();
        let best = self.best();
        let _ = writeln!(
            s,
            "zfd calibrate sweep: {} in {} mode, {} pairs in {:.1} s (model: Coulomb {:.3} N*m, viscous {:.3} N*m*s/rad)",
            self.joint,
            self.mode,
            self.points.len(),
            self.wall_time_s,
            self.model_coulomb,
            self.model_viscous
        );
        let _ = writeln!(
            s,
            "  effort rms [N*m] of drag-j2; R runaway, J jam, D drifts after release, * best"
        );
        let _ = write!(s, "  {:>8} |", "kc \\ kv");
        for v in &vs {
            let _ = write!(s, " {v:>6.2}");
        }
        let _ = writeln!(s);
        for c in &cs {
            let _ = write!(s, "  {c:>8.2} |");
            for v in &vs {
                let p = self
                    .points
                    .iter()
                    .find(|p| p.coulomb_gain == *c && p.viscous_gain == *v);
                let cell = match p {
                    None => "     -".to_string(),
                    Some(p) if best.is_some_and(|b| std::ptr::eq(b, p)) => {
                        format!("{:>5.2}*", p.effort_rms)
                    }
                    Some(p) if p.runaway => "     R".into(),
                    Some(p) if p.jam => "     J".into(),
                    Some(p) if !p.release_holds => "     D".into(),
                    Some(p) => format!("{:>6.2}", p.effort_rms),
                };
                let _ = write!(s, " {cell}");
            }
            let _ = writeln!(s);
        }
        match best {
            Some(b) => {
                let _ = writeln!(
                    s,
                    "  best: Coulomb gain {:.2} ({:.3} N*m), viscous gain {:.2} ({:.3} N*m*s/rad): effort rms {:.3} N*m, peak {:.3} N*m",
                    b.coulomb_gain, b.coulomb_nm, b.viscous_gain, b.viscous_nms, b.effort_rms, b.effort_peak
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  best: none (no pair reached the target without runaway or jam)"
                );
            }
        }
        s
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a
/// rename (an error never leaves a half-written file).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CalibError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    let io = |p: &Path, e: std::io::Error| CalibError::Io {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    let mut f = std::fs::File::create(&tmp).map_err(|e| io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| io(&tmp, e))?;
    f.sync_all().map_err(|e| io(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(path, e)
    })
}

/// Gains of a `A:B:STEP` range, inclusive of `B` within rounding.
pub fn parse_range(spec: &str) -> Result<Vec<f64>, CalibError> {
    let parts: Vec<&str> = spec.split(':').collect();
    let num = |s: &str| -> Result<f64, CalibError> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| CalibError::Invalid(format!("range {spec:?}: {s:?} is not a number")))
    };
    match parts.as_slice() {
        [a] => Ok(vec![num(a)?]),
        [a, b, st] => {
            let (a, b, st) = (num(a)?, num(b)?, num(st)?);
            if st <= 0.0 || b < a {
                return Err(CalibError::Invalid(format!(
                    "range {spec:?}: need A <= B and STEP > 0"
                )));
            }
            let k = ((b - a) / st + 1e-9).floor() as usize;
            if k > 10_000 {
                return Err(CalibError::Invalid(format!(
                    "range {spec:?}: more than 10000 values"
                )));
            }
            Ok((0..=k).map(|i| a + st * i as f64).collect())
        }
        _ => Err(CalibError::Invalid(format!(
            "range {spec:?}: expected A:B:STEP or a single value"
        ))),
    }
}

/// Operator effort of `drag-j2` on the same plant with two controller
/// models: the plant's own (`plant`) and `model` (e.g. identified). The
/// plant's friction is `plant`'s in both runs; its inertials are the
/// controller model's (an identified model keeps the links). Returns the
/// two summaries (true model first).
pub fn compare_drag(
    plant: &Robot,
    model: &Robot,
    mode: Mode,
    noise: Option<SensorNoise>,
    seed: u64,
) -> Result<(Summary, Summary), CalibError> {
    if plant.joint_names() != model.joint_names() {
        return Err(CalibError::JointMismatch {
            log: model.joint_names().to_vec(),
            model: plant.joint_names().to_vec(),
        });
    }
    let go = |m: &Robot| -> Result<Summary, CalibError> {
        let mut cfg = SimConfig::new(ScenarioKind::DragJ2).with_mode(mode);
        cfg.robot = m.clone();
        cfg.plant_friction = Some(plant.friction().to_vec());
        cfg.noise = noise;
        cfg.seed = seed;
        Ok(run(&cfg, None, None)?.summary)
    };
    Ok((go(plant)?, go(model)?))
}

/// Runs a scenario for identification and returns its records (every
/// `decimate`-th tick; the identification's central differences then span
/// `2 decimate` ticks).
pub fn record_run(
    robot: &Robot,
    scenario: ScenarioKind,
    noise: Option<SensorNoise>,
    seed: u64,
    decimate: u32,
) -> Result<Vec<TickRecord>, CalibError> {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    cfg.noise = noise;
    cfg.seed = seed;
    cfg.trace_decimate = decimate.max(1);
    Ok(run(&cfg, None, None)?.trace)
}

/// Keys of a [`BTreeMap`] report for JSON output: the identification with
/// its friction per joint.
pub fn identification_json(ident: &Identification, robot: &Robot) -> serde_json::Value {
    let mut fr = BTreeMap::new();
    for (name, f) in robot.joint_names().iter().zip(&ident.friction) {
        fr.insert(
            name.clone(),
            serde_json::json!({
                "viscous": f.viscous,
                "coulomb_positive": f.coulomb_positive,
                "coulomb_negative": f.coulomb_negative,
            }),
        );
    }
    let mut v = serde_json::to_value(ident).unwrap_or(serde_json::Value::Null);
    if let serde_json::Value::Object(m) = &mut v {
        m.insert("friction".into(), serde_json::json!(fr));
    }
    v
}
