//! The least-squares identification of friction and base inertial
//! parameters from a run's records ([`identify`]), its options, its result
//! and what the result gives: a model, a model file, a validation on
//! another run, a text report and JSON.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;
use zfd_core::{JointFriction, ModelFile, Robot, Stribeck, UnknownName};

use super::least_squares::Normal;
use super::regressor::{for_each_row, Layout};
use super::CalibError;
use zfd_control::TickRecord;

/// Which state the regressor is evaluated at.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case", parse_err_ty = UnknownName, parse_err_fn = unknown_state_source)]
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
        self.into()
    }
}

fn unknown_state_source(s: &str) -> UnknownName {
    UnknownName::new(
        "state source",
        s,
        <StateSource as strum::VariantNames>::VARIANTS,
    )
}

/// Which parameters are fitted.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case", parse_err_ty = UnknownName, parse_err_fn = unknown_parameter_set)]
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
        self.into()
    }
}

fn unknown_parameter_set(s: &str) -> UnknownName {
    UnknownName::new(
        "parameter set",
        s,
        <ParameterSet as strum::VariantNames>::VARIANTS,
    )
}

/// Which friction model is fitted per joint.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Serialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case", parse_err_ty = UnknownName, parse_err_fn = unknown_friction_model)]
pub enum FrictionModel {
    /// Viscous and Coulomb (and the Stribeck excess with a Stribeck velocity).
    #[default]
    Standard,
    /// `Standard` plus the load coefficient `mu` of each joint: the column
    /// `|G_j(q)| s(qd)`, `G_j` the model's gravity torque
    /// ([`zfd_core::JointFriction::load`]). A joint whose gravity load does
    /// not vary enough over its equations (a vertical base joint's is
    /// always 0) keeps `mu = 0`, with a note: see [`LOAD_MIN_SPREAD`].
    Load,
}

impl FrictionModel {
    /// CLI name.
    pub fn name(&self) -> &'static str {
        self.into()
    }
}

fn unknown_friction_model(s: &str) -> UnknownName {
    UnknownName::new(
        "friction model",
        s,
        <FrictionModel as strum::VariantNames>::VARIANTS,
    )
}

/// A joint's load coefficient is fitted only where its gravity load
/// `|G_j|` spans at least this fraction of its largest value over the
/// joint's equations, and at least this fraction of its model Coulomb
/// level (a spread below it moves the level by less than 1 % at `mu =
/// 0.1`): otherwise the column `|G_j| s(qd)` is (nearly) the Coulomb
/// column times a constant, and the two cannot be told apart.
pub const LOAD_MIN_SPREAD: f64 = 0.1;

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
    /// The friction model (default [`FrictionModel::Standard`];
    /// [`FrictionModel::Load`] adds the load coefficient).
    pub friction_model: FrictionModel,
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
            friction_model: FrictionModel::Standard,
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
    pub(super) layout: Layout,
    #[serde(skip)]
    pub(super) theta: Vec<f64>,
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
/// [`CalibError::OutOfRange`] for bad options.
pub fn identify(
    records: &[TickRecord],
    robot: &Robot,
    opts: &IdentifyOptions,
) -> Result<Identification, CalibError> {
    check_input(records, robot, opts)?;
    let mut lay = Layout::new(robot, opts)?;
    let eqs = accumulate(records, robot, &lay, opts)?;
    let names = column_names(&lay, robot);
    let fit = solve(&eqs, &lay, &names, opts)?;
    lay.full = fit.full;
    let mut notes = fit.notes;
    // the parameters, and the friction they give
    let parameters = parameters_of(&lay, robot, &names, &fit.theta, &fit.se);
    let friction = friction_of(&lay, robot, &fit.theta, &mut notes);
    let rows = eqs.full.rows;
    Ok(Identification {
        options: opts.clone(),
        fitted: if fit.full {
            ParameterSet::Full
        } else {
            ParameterSet::Friction
        },
        parameters,
        friction,
        condition_number: fit.cond,
        condition_number_full: fit.cond_full,
        equations: rows,
        samples: records.len(),
        residual_rms: (fit.rss / rows.max(1) as f64).sqrt(),
        torque_rms: (eqs.sum_y2 / rows.max(1) as f64).sqrt(),
        notes,
        layout: lay,
        theta: fit.theta,
    })
}

/// [`identify`]'s checks of its options and of the records' joint count.
fn check_input(
    records: &[TickRecord],
    robot: &Robot,
    opts: &IdentifyOptions,
) -> Result<(), CalibError> {
    let n = robot.dof();
    if !(opts.min_speed.is_finite() && opts.min_speed > 0.0) {
        return Err(CalibError::OutOfRange {
            what: "min speed [rad/s]",
            value: opts.min_speed,
            reason: "> 0",
        });
    }
    if !(opts.block_time.is_finite() && opts.block_time >= 0.0) {
        return Err(CalibError::OutOfRange {
            what: "block time [s]",
            value: opts.block_time,
            reason: ">= 0",
        });
    }
    if let Some(vs) = opts.stribeck_velocity {
        if !(vs.is_finite() && vs > 0.0) {
            return Err(CalibError::OutOfRange {
                what: "Stribeck velocity [rad/s]",
                value: vs,
                reason: "> 0",
            });
        }
    }
    if let Some(r) = records.iter().find(|r| r.n != n) {
        return Err(CalibError::JointMismatch {
            log: (0..r.n).map(|j| format!("joint {}", j + 1)).collect(),
            model: robot.joint_names().to_vec(),
        });
    }
    Ok(())
}

/// The normal equations of a run: of the full set (base inertial
/// parameters and friction), and of the friction alone with the model's
/// rigid-body torque subtracted.
struct Equations {
    full: Normal,
    fric: Normal,
    /// Sum of the squared measured torques \[N^2*m^2\].
    sum_y2: f64,
    /// The load columns left out, and why.
    notes: Vec<String>,
}

/// Accumulates the normal equations of every usable row of the records;
/// [`CalibError::RankDeficient`] if a joint has no row at all.
fn accumulate(
    records: &[TickRecord],
    robot: &Robot,
    lay: &Layout,
    opts: &IdentifyOptions,
) -> Result<Equations, CalibError> {
    let n = robot.dof();
    let p = lay.ncols();
    let nb = lay.nb();
    let mut full = Normal::new((0..p).collect());
    let mut fric = Normal::new((nb..p).collect());
    let mut sum_y2 = 0.0;
    let mut per_joint = vec![0usize; n];
    let mut load_range = vec![(f64::INFINITY, 0.0f64); n];
    for_each_row(records, robot, lay, opts, |row| {
        let y = row.measured - row.rotor;
        full.add(row.phi, y);
        fric.add(row.phi, y - row.rigid_model);
        sum_y2 += row.measured * row.measured;
        per_joint[row.joint] += 1;
        let r = &mut load_range[row.joint];
        *r = (r.0.min(row.load), r.1.max(row.load));
    })?;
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
    // the load columns of joints whose gravity load hardly varies are left out
    let mut unloaded = Vec::new();
    let mut notes = Vec::new();
    if let Some(off) = lay.load_offset() {
        for (j, &(lo, hi)) in load_range.iter().enumerate() {
            let f = &robot.friction()[j];
            let fc = f.coulomb_positive.max(f.coulomb_negative);
            let spread = hi - lo;
            if !(spread >= LOAD_MIN_SPREAD * hi && spread >= LOAD_MIN_SPREAD * fc && spread > 0.0) {
                unloaded.push(nb + lay.friction_per_joint * j + off);
                notes.push(format!(
                    "load coefficient of {} not fitted (0): its gravity load spans only {lo:.3}..{hi:.3} N*m over its equations; its Coulomb level absorbs the load",
                    robot.joint_names()[j]
                ));
            }
        }
    }
    if !unloaded.is_empty() {
        full = full.without(&unloaded);
        fric = fric.without(&unloaded);
    }
    Ok(Equations {
        full,
        fric,
        sum_y2,
        notes,
    })
}

/// The solution `t` of the columns `cols` spread into a vector of `p`
/// (the full layout), `fill` elsewhere.
fn scatter(cols: &[usize], t: &[f64], p: usize, fill: f64) -> Vec<f64> {
    let mut v = vec![fill; p];
    for (&c, &x) in cols.iter().zip(t) {
        v[c] = x;
    }
    v
}

/// Name and unit of every column of the full layout.
fn column_names(lay: &Layout, robot: &Robot) -> Vec<(String, String)> {
    let names_f = lay.friction_names(robot);
    let mut names: Vec<(String, String)> = lay
        .base_names
        .iter()
        .map(|s| (s.clone(), "SI".to_string()))
        .collect();
    names.extend(names_f.iter().map(|(a, u)| (a.clone(), u.to_string())));
    names
}

/// The solution of the fitted set, in the full layout (the model's base
/// parameters, with a zero standard error, when only friction is fitted).
struct Fit {
    /// Whether the inertial parameters were fitted.
    full: bool,
    theta: Vec<f64>,
    se: Vec<f64>,
    /// Residual sum of squares \[N^2*m^2\].
    rss: f64,
    /// Condition number of the solved regressor.
    cond: f64,
    /// Condition number of the full regressor.
    cond_full: f64,
    notes: Vec<String>,
}

/// Chooses the parameter set (`opts.parameters`, `Auto` by the full
/// regressor's condition number) and solves it.
fn solve(
    eqs: &Equations,
    lay: &Layout,
    names: &[(String, String)],
    opts: &IdentifyOptions,
) -> Result<Fit, CalibError> {
    let p = lay.ncols();
    let nb = lay.nb();
    let rows = eqs.full.rows;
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
    let (sol_full, cond_full, dead_full) = eqs.full.solve();
    let use_full = match opts.parameters {
        ParameterSet::Full => true,
        ParameterSet::Friction => false,
        ParameterSet::Auto => sol_full.is_some() && cond_full <= opts.max_condition,
    };
    let mut notes = eqs.notes.clone();
    let (theta, se, rss, cond) = if use_full {
        match sol_full {
            Some((t, s, r)) => (
                scatter(&eqs.full.cols, &t, p, 0.0),
                scatter(&eqs.full.cols, &s, p, 0.0),
                r,
                cond_full,
            ),
            None => {
                return Err(CalibError::RankDeficient {
                    condition: cond_full,
                    unexcited: dead_full
                        .iter()
                        .map(|&c| names[eqs.full.cols[c]].0.clone())
                        .collect(),
                })
            }
        }
    } else {
        let (sol, cond, dead) = eqs.fric.solve();
        match sol {
            Some((t, s, r)) => {
                let mut th = scatter(&eqs.fric.cols, &t, p, 0.0);
                th[..nb].copy_from_slice(&lay.base_model);
                let ss = scatter(&eqs.fric.cols, &s, p, 0.0);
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
                    unexcited: dead
                        .iter()
                        .map(|&c| names[eqs.fric.cols[c]].0.clone())
                        .collect(),
                })
            }
        }
    };
    Ok(Fit {
        full: use_full,
        theta,
        se,
        rss,
        cond,
        cond_full,
        notes,
    })
}

/// The fitted parameters (base inertial ones if fitted, then friction)
/// beside the model's values.
fn parameters_of(
    lay: &Layout,
    robot: &Robot,
    names: &[(String, String)],
    theta: &[f64],
    se: &[f64],
) -> Vec<Parameter> {
    let p = lay.ncols();
    let nb = lay.nb();
    let fmodel = lay.friction_model(robot);
    let mut parameters = Vec::with_capacity(p);
    if lay.full {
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
    parameters
}

/// The friction per joint that the parameters give, negative levels
/// clamped to 0 (with a note each).
fn friction_of(
    lay: &Layout,
    robot: &Robot,
    theta: &[f64],
    notes: &mut Vec<String>,
) -> Vec<JointFriction> {
    let n = robot.dof();
    let nb = lay.nb();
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
        let load = lay.load_offset().map_or(0.0, |off| theta[o + off]);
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
        let fv = clamp(fv, "viscous friction", notes);
        let cp = clamp(cp, "Coulomb friction (+)", notes);
        let cn = clamp(cn, "Coulomb friction (-)", notes);
        let mut load = clamp(load, "load coefficient", notes);
        if load > zfd_core::MAX_LOAD_COEFFICIENT {
            notes.push(format!(
                "load coefficient of {name} identified as {load:.4}, clamped to {}",
                zfd_core::MAX_LOAD_COEFFICIENT
            ));
            load = zfd_core::MAX_LOAD_COEFFICIENT;
        }
        friction.push(JointFriction {
            viscous: fv,
            coulomb_positive: cp,
            coulomb_negative: cn,
            stribeck: strib.map(|(ep, en, vs)| Stribeck {
                static_positive: cp + ep.max(0.0),
                static_negative: cn + en.max(0.0),
                velocity: vs,
            }),
            load,
        });
    }
    friction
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
                "load": f.load,
            }),
        );
    }
    let mut v = serde_json::to_value(ident).unwrap_or(serde_json::Value::Null);
    if let serde_json::Value::Object(m) = &mut v {
        m.insert("friction".into(), serde_json::json!(fr));
    }
    v
}
