//! The simulator's options as the CLI spells them (`zfd simulate --...`),
//! turned into a [`SimConfig`]: the one mapping that both the CLI and the
//! Python bindings use, so that `zfd.simulate(...)` and `zfd simulate` run
//! the same thing.

use crate::{loop_gains, DriveMode, Mismatch, ScenarioKind, SensorNoise, SimConfig};
use zfd_core::{Gains, Mode, Payload, PayloadError, Robot, ToolFile, UnknownName};

/// The options of `zfd simulate` (flags in snake_case), with the CLI's defaults.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// `--scenario`.
    pub scenario: String,
    /// `--mode`.
    pub mode: String,
    /// `--duration` \[s\] (None: the scenario's).
    pub duration: Option<f64>,
    /// `--seed`.
    pub seed: u64,
    /// `--ideal-sensors`.
    pub ideal_sensors: bool,
    /// `--coulomb-gain`: one value for every joint, or one per joint.
    pub coulomb_gain: Option<PerJoint>,
    /// `--viscous-gain`: one value for every joint, or one per joint.
    pub viscous_gain: Option<PerJoint>,
    /// `--gravity-gain`: one value for every joint, or one per joint.
    pub gravity_gain: Option<PerJoint>,
    /// `--inertia-gain`: one value for every joint, or one per joint.
    pub inertia_gain: Option<PerJoint>,
    /// `--mass-scale`.
    pub mass_scale: f64,
    /// `--friction-scale`.
    pub friction_scale: f64,
    /// `--friction-spread`.
    pub friction_spread: f64,
    /// `--substeps`.
    pub substeps: u32,
    /// `--realtime`.
    pub realtime: bool,
    /// `--decimate` (of the returned trace).
    pub decimate: u32,
    /// `--drive-mode`: `voltage` (the controller's FOC) or `torque` (the
    /// drives' own current loops).
    pub drive_mode: String,
    /// `--drive-loop-rate` \[Hz\]: the drives' current loops in torque mode.
    pub drive_loop_hz: f64,
    /// `--guiding`: `always` or `button`.
    pub guiding: String,
    /// `--payload`: a load on the true arm's flange that the controller's
    /// model does not have (`None` or 0 kg: none).
    pub payload: Option<Payload>,
    /// `--tool`: the controller's model of the tool at the flange (`None`:
    /// none), e.g. an identified payload ([`load_tool`]).
    pub tool: Option<Payload>,
    /// `--startup-comp`: the start-up (breakaway) compensation of joints
    /// at rest (off by default).
    pub startup_comp: bool,
    /// `--startup-amplitude`: the start-up dither's amplitude as a
    /// multiple of the model's Coulomb level (default 1; 0 ..= 3): what it
    /// cuts from the start-up effort it also cuts from each joint's hold
    /// margin (docs/scenarios.md, Start-up compensation).
    pub startup_amplitude: f64,
    /// `--estimator`: `model` (the model's acceleration for the measured
    /// torques, corrected from the encoders), `kinematic` (from the
    /// encoders alone) or `auto` (the mode's: `model` in `full`).
    pub estimator: String,
    /// `--stribeck-ratio`: the true arm's static over Coulomb friction where
    /// the model has no Stribeck term (1 ..= 3, default 1.2).
    pub stribeck_ratio: f64,
    /// `--hand-inertia`: the inertia of the operator's own arm about each
    /// joint a hand on joints drives \[kg*m^2\] (0 ..= 100; default 0, a
    /// massless hand; [`SimConfig::hand_inertia`]).
    pub hand_inertia: f64,
    /// `--load-friction`: the true arm's load coefficient `mu` of every
    /// joint, Coulomb levels `Fc + mu |G_j(q)|` (0 ..= 1; `None`: the
    /// model's `friction.load`, none on the built-in arms).
    pub load_friction: Option<f64>,
    /// `--thermal` (`Some(true)`: the true friction falls as the joints
    /// warm, with the model's `friction.thermal` or the default
    /// parameters, [`crate::plant_friction`]) or `--no-thermal`
    /// (`Some(false)`: it stays cold); `None`: as the model file says.
    pub thermal: Option<bool>,
    /// `--thermal-speedup`: the thermal model runs this many times faster
    /// (its time constant and heat capacities divided by it: the drift of
    /// `K` times the run's duration, in a short run); implies `thermal`.
    pub thermal_speedup: Option<f64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            scenario: "drag-j2".into(),
            mode: "full".into(),
            duration: None,
            seed: 0,
            ideal_sensors: false,
            coulomb_gain: None,
            viscous_gain: None,
            gravity_gain: None,
            inertia_gain: None,
            mass_scale: 1.0,
            friction_scale: 1.0,
            friction_spread: 0.0,
            substeps: 1,
            realtime: false,
            decimate: 1,
            drive_mode: DriveMode::default().name().into(),
            drive_loop_hz: crate::drive_loops::DEFAULT_DRIVE_LOOP_HZ,
            guiding: zfd_control::Guiding::default().name().into(),
            payload: None,
            tool: None,
            startup_comp: false,
            startup_amplitude: zfd_control::StartupConfig::on().amplitude,
            estimator: "auto".into(),
            stribeck_ratio: crate::PlantOptions::default().stribeck_ratio,
            hand_inertia: 0.0,
            load_friction: None,
            thermal: None,
            thermal_speedup: None,
        }
    }
}

/// A simulate option refused by [`SimOptions::to_config`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptionsError {
    /// A scenario, mode or drive mode that does not exist.
    #[error(transparent)]
    UnknownName(#[from] UnknownName),
    /// A per-joint list of the wrong length.
    #[error("{what}: {found} values for a robot of {expected} joints (give one value, or one per joint)")]
    PerJointLength {
        /// The option.
        what: &'static str,
        /// The robot's joints.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A number out of its range.
    #[error("{what} must be {reason}, got {value}")]
    OutOfRange {
        /// The option (`"duration"`, `"coulomb_gain"`).
        what: &'static str,
        /// What was given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// An option that only means something with another one, given
    /// without it.
    #[error("{what} needs {needs}")]
    Needs {
        /// The option given.
        what: &'static str,
        /// The option it needs.
        needs: &'static str,
    },
    /// A payload or tool refused (bad number, impossible inertia).
    #[error(transparent)]
    Payload(#[from] PayloadError),
    /// A tool file that could not be read.
    #[error("--tool {path}: {message}")]
    ToolRead {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// A tool file whose content was refused.
    #[error("--tool {path}: {source}")]
    Tool {
        /// The file.
        path: String,
        /// What is wrong with it.
        source: PayloadError,
    },
}

/// Reads a tool file (`zfd simulate --tool FILE`, `zfd calibrate payload
/// --out` writes one): JSON with `mass` \[kg\], `com` (three numbers, m,
/// flange frame) and optionally `inertia` (`[ixx, ixy, ixz, iyy, iyz,
/// izz]` about the COM, kg*m^2; `null`: a point mass); see [`ToolFile`].
pub fn load_tool(path: &std::path::Path) -> Result<Payload, OptionsError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| OptionsError::ToolRead {
        path: shown.clone(),
        message: e.to_string(),
    })?;
    ToolFile::parse(&text).map_err(|source| OptionsError::Tool {
        path: shown,
        source,
    })
}

fn out_of_range(what: &'static str, value: f64, reason: &'static str) -> OptionsError {
    OptionsError::OutOfRange {
        what,
        value,
        reason,
    }
}

/// A setting given once for every joint or once per joint (`1.5`, or
/// `1,1.5,1,1,1,1` on the command line, a list in Python).
#[derive(Clone, Debug, PartialEq)]
pub enum PerJoint {
    /// The same value for every joint.
    All(f64),
    /// One value per joint, in the model's joint order.
    Each(Vec<f64>),
}

impl PerJoint {
    /// Joint `j`'s value.
    pub fn get(&self, j: usize) -> f64 {
        match self {
            PerJoint::All(x) => *x,
            PerJoint::Each(v) => v[j],
        }
    }

    /// Its values (one for [`PerJoint::All`]).
    pub fn values(&self) -> &[f64] {
        match self {
            PerJoint::All(x) => core::slice::from_ref(x),
            PerJoint::Each(v) => v,
        }
    }

    /// Checks that it gives one value, or one for each of `n` joints
    /// (option `what`, for the error).
    pub fn check_len(&self, what: &'static str, n: usize) -> Result<(), OptionsError> {
        match self {
            PerJoint::Each(xs) if xs.len() != n => Err(OptionsError::PerJointLength {
                what,
                expected: n,
                found: xs.len(),
            }),
            _ => Ok(()),
        }
    }
}

impl core::str::FromStr for PerJoint {
    type Err = String;

    /// `X` or `X1,X2,...` (the command line's form).
    fn from_str(s: &str) -> Result<Self, String> {
        let parse = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{t:?} is not a number"))
        };
        if s.contains(',') {
            s.split(',')
                .map(parse)
                .collect::<Result<_, _>>()
                .map(PerJoint::Each)
        } else {
            parse(s).map(PerJoint::All)
        }
    }
}

/// Checks a gain option against the robot's `n` joints.
fn check_gain(name: &'static str, v: &Option<PerJoint>, n: usize) -> Result<(), OptionsError> {
    let Some(v) = v else {
        return Ok(());
    };
    v.check_len(name, n)?;
    for &x in v.values() {
        if !x.is_finite() {
            return Err(out_of_range(name, x, "a finite number"));
        }
        if x < 0.0 {
            return Err(out_of_range(name, x, ">= 0"));
        }
    }
    Ok(())
}

impl SimOptions {
    /// The run's configuration on `robot` (already checked with
    /// [`crate::check_model`]), with the CLI's checks and messages.
    pub fn to_config(&self, robot: Robot) -> Result<SimConfig, OptionsError> {
        let scenario: ScenarioKind = self.scenario.parse()?;
        let mode: Mode = self.mode.parse()?;
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(out_of_range("duration", d, "a positive number of seconds"));
            }
            if d > 3600.0 {
                return Err(out_of_range(
                    "duration",
                    d,
                    "at most an hour (3600 s) of simulated time",
                ));
            }
        }
        if self.decimate == 0 {
            return Err(out_of_range("decimate", 0.0, ">= 1"));
        }
        if self.substeps == 0 {
            return Err(out_of_range("substeps", 0.0, ">= 1"));
        }
        let drive_mode: DriveMode = self.drive_mode.parse()?;
        let guiding: zfd_control::Guiding = self.guiding.parse()?;
        let mut cfg = SimConfig::new(scenario).with_mode(mode);
        cfg.robot = robot;
        cfg.seed = self.seed;
        cfg.realtime = self.realtime;
        cfg.substeps = self.substeps;
        cfg.drive_mode = drive_mode;
        cfg.guiding = guiding;
        cfg.drive_loop_hz = self.drive_loop_hz;
        cfg.estimator = match self.estimator.as_str() {
            "auto" => None,
            e => Some(zfd_control::Estimator::of_kind(e.parse().map_err(
                |_| UnknownName::new("estimator", e, &["auto", "kinematic", "model"]),
            )?)),
        };
        if let Some(d) = self.duration {
            cfg.duration = d;
        }
        cfg.noise = if self.ideal_sensors {
            None
        } else {
            Some(SensorNoise::default())
        };
        let n = cfg.robot.dof();
        let options = [
            ("coulomb_gain", &self.coulomb_gain),
            ("viscous_gain", &self.viscous_gain),
            ("gravity_gain", &self.gravity_gain),
            ("inertia_gain", &self.inertia_gain),
        ];
        for (name, v) in options {
            check_gain(name, v, n)?;
        }
        cfg.gains = self.joint_gains(mode, 0);
        let per_joint = options
            .iter()
            .any(|(_, v)| matches!(v, Some(PerJoint::Each(_))));
        cfg.joint_gains = per_joint.then(|| (0..n).map(|j| self.joint_gains(mode, j)).collect());
        cfg.mismatch = Mismatch {
            mass_scale: self.mass_scale,
            friction_scale: self.friction_scale,
            friction_spread: self.friction_spread,
            payload: self.payload.unwrap_or_default(),
        };
        cfg.mismatch.payload.validate()?;
        cfg.tool = self.tool.unwrap_or_default();
        cfg.tool.validate()?;
        cfg.trace_decimate = self.decimate;
        let m = self.hand_inertia;
        if !(m.is_finite() && (0.0..=100.0).contains(&m)) {
            return Err(out_of_range(
                "hand_inertia",
                m,
                "in [0, 100] kg*m^2 (the inertia of the operator's arm about a joint the hand drives; about 0.3 for a forearm and hand of 1.5 kg at 0.45 m, 2 at 1.15 m)",
            ));
        }
        cfg.hand_inertia = m;
        let a = self.startup_amplitude;
        if !self.startup_comp && a != Self::default().startup_amplitude {
            // an amplitude without the compensation would be ignored
            return Err(OptionsError::Needs {
                what: "startup_amplitude",
                needs: "startup_comp (the start-up compensation is off)",
            });
        }
        if !(a.is_finite() && (0.0..=3.0).contains(&a)) {
            return Err(out_of_range(
                "startup_amplitude",
                a,
                "in [0, 3] (a multiple of the model's Coulomb level)",
            ));
        }
        cfg.startup = if self.startup_comp {
            zfd_control::StartupConfig {
                amplitude: a,
                ..zfd_control::StartupConfig::on()
            }
        } else {
            zfd_control::StartupConfig::off()
        };
        self.friction_effects(&mut cfg)?;
        Ok(cfg)
    }

    /// The true friction's Stribeck ratio, load and thermal terms into
    /// `cfg`, checked.
    fn friction_effects(&self, cfg: &mut SimConfig) -> Result<(), OptionsError> {
        let r = self.stribeck_ratio;
        if !(r.is_finite() && (1.0..=crate::MAX_STRIBECK_RATIO).contains(&r)) {
            return Err(out_of_range(
                "stribeck_ratio",
                r,
                "in [1, 3] (breakaway up to 3 times the sliding friction)",
            ));
        }
        cfg.stribeck_ratio = r;
        if let Some(mu) = self.load_friction {
            if !(mu.is_finite() && (0.0..=zfd_core::MAX_LOAD_COEFFICIENT).contains(&mu)) {
                return Err(out_of_range(
                    "load_friction",
                    mu,
                    "in [0, 1] (dimensionless: Coulomb levels Fc + mu |G_j(q)|)",
                ));
            }
        }
        let params = cfg.robot.friction_thermal().unwrap_or_default();
        let thermal = match (self.thermal_speedup, self.thermal) {
            (Some(k), _) if !(k.is_finite() && k > 0.0 && k <= 1e4) => {
                return Err(out_of_range(
                    "thermal_speedup",
                    k,
                    "a positive factor, at most 1e4",
                ))
            }
            (Some(k), Some(false)) => {
                return Err(out_of_range(
                    "thermal_speedup",
                    k,
                    "given without the thermal model (no_thermal)",
                ))
            }
            (Some(k), _) => crate::ThermalSetting::On(params.sped_up(k)),
            (None, Some(true)) => crate::ThermalSetting::On(params),
            (None, Some(false)) => crate::ThermalSetting::Off,
            (None, None) => crate::ThermalSetting::Model,
        };
        cfg.friction_effects = crate::FrictionEffects {
            load: self.load_friction,
            thermal,
        };
        Ok(())
    }

    /// Joint `j`'s gains: the mode's, with what the gain options give.
    fn joint_gains(&self, mode: Mode, j: usize) -> Gains {
        let mut g = loop_gains(mode);
        let set = |v: &Option<PerJoint>, x: &mut f64| {
            if let Some(p) = v {
                *x = p.get(j);
            }
        };
        set(&self.coulomb_gain, &mut g.coulomb);
        set(&self.viscous_gain, &mut g.viscous);
        set(&self.gravity_gain, &mut g.gravity);
        set(&self.inertia_gain, &mut g.inertia);
        g
    }

    /// The options as the CLI writes them into a log's `zfd.run` record.
    pub fn options_json(&self, cfg: &SimConfig, robot_spec: &str) -> String {
        let g = cfg.gains;
        // a gain given per joint is written as its list
        let each = |v: &Option<PerJoint>, x: f64| match v {
            Some(PerJoint::Each(xs)) => serde_json::json!(xs),
            _ => serde_json::json!(x),
        };
        let mut js = serde_json::json!({
            "gains": {
                "gravity": each(&self.gravity_gain, g.gravity),
                "viscous": each(&self.viscous_gain, g.viscous),
                "coulomb": each(&self.coulomb_gain, g.coulomb),
                "inertia": each(&self.inertia_gain, g.inertia),
            },
            "ideal_sensors": self.ideal_sensors,
            "mass_scale": self.mass_scale,
            "friction_scale": self.friction_scale,
            "friction_spread": self.friction_spread,
            "substeps": self.substeps,
            "drive_mode": cfg.drive_mode.name(),
            "drive_loop_hz": cfg.drive_loop_hz,
            "guiding": cfg.guiding.name(),
            "estimator": cfg
                .estimator
                .unwrap_or_else(|| cfg.auto_estimator())
                .kind
                .name(),
            "decimate": self.decimate,
            "startup_comp": self.startup_comp,
            "robot": robot_spec,
        });
        // written only when given, so that a run without them logs what it did before
        if let Some(o) = js.as_object_mut() {
            if self.stribeck_ratio != crate::PlantOptions::default().stribeck_ratio {
                o.insert("stribeck_ratio".into(), self.stribeck_ratio.into());
            }
            if self.hand_inertia != 0.0 {
                o.insert("hand_inertia".into(), self.hand_inertia.into());
            }
            if self.startup_amplitude != Self::default().startup_amplitude {
                o.insert("startup_amplitude".into(), self.startup_amplitude.into());
            }
            if let Some(mu) = self.load_friction {
                o.insert("load_friction".into(), mu.into());
            }
            if let Some(th) = cfg.friction_effects.thermal.resolve(&cfg.robot) {
                o.insert(
                    "thermal".into(),
                    serde_json::json!({
                        "alpha": th.alpha,
                        "time_constant": th.time_constant,
                        "capacity_per_nm": th.capacity_per_nm,
                        "max_drop": th.max_drop,
                    }),
                );
            }
        }
        let body =
            |p: &Payload| serde_json::json!({"mass": p.mass, "com": p.com, "inertia": p.inertia});
        if let Some(o) = js.as_object_mut() {
            for (key, p) in [("payload", &self.payload), ("tool", &self.tool)] {
                if let Some(p) = p.filter(|p| !p.is_none()) {
                    o.insert(key.into(), body(&p));
                }
            }
        }
        js.to_string()
    }
}
