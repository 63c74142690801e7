//! The simulator's options as the CLI spells them (`zfd simulate --...`),
//! turned into a [`SimConfig`]: the one mapping that both the CLI and the
//! Python bindings use, so that `zfd.simulate(...)` and `zfd simulate` run
//! the same thing.

use crate::{loop_gains, DriveMode, Mismatch, ScenarioKind, SensorNoise, SimConfig};
use zfd_core::{Mode, Robot, UnknownName};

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
    /// `--coulomb-gain`.
    pub coulomb_gain: Option<f64>,
    /// `--viscous-gain`.
    pub viscous_gain: Option<f64>,
    /// `--gravity-gain`.
    pub gravity_gain: Option<f64>,
    /// `--inertia-gain`.
    pub inertia_gain: Option<f64>,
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
}

fn out_of_range(what: &'static str, value: f64, reason: &'static str) -> OptionsError {
    OptionsError::OutOfRange {
        what,
        value,
        reason,
    }
}

fn check_gain(name: &'static str, v: Option<f64>) -> Result<Option<f64>, OptionsError> {
    match v {
        Some(x) if !x.is_finite() => Err(out_of_range(name, x, "a finite number")),
        Some(x) if x < 0.0 => Err(out_of_range(name, x, ">= 0")),
        other => Ok(other),
    }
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
        let mut cfg = SimConfig::new(scenario).with_mode(mode);
        cfg.robot = robot;
        cfg.seed = self.seed;
        cfg.realtime = self.realtime;
        cfg.substeps = self.substeps;
        cfg.drive_mode = drive_mode;
        cfg.drive_loop_hz = self.drive_loop_hz;
        if let Some(d) = self.duration {
            cfg.duration = d;
        }
        cfg.noise = if self.ideal_sensors {
            None
        } else {
            Some(SensorNoise::default())
        };
        let mut gains = loop_gains(mode);
        if let Some(x) = check_gain("coulomb_gain", self.coulomb_gain)? {
            gains.coulomb = x;
        }
        if let Some(x) = check_gain("viscous_gain", self.viscous_gain)? {
            gains.viscous = x;
        }
        if let Some(x) = check_gain("gravity_gain", self.gravity_gain)? {
            gains.gravity = x;
        }
        if let Some(x) = check_gain("inertia_gain", self.inertia_gain)? {
            gains.inertia = x;
        }
        cfg.gains = gains;
        cfg.mismatch = Mismatch {
            mass_scale: self.mass_scale,
            friction_scale: self.friction_scale,
            friction_spread: self.friction_spread,
        };
        cfg.trace_decimate = self.decimate;
        Ok(cfg)
    }

    /// The options as the CLI writes them into a log's `zfd.run` record.
    pub fn options_json(&self, cfg: &SimConfig, robot_spec: &str) -> String {
        let g = cfg.gains;
        serde_json::json!({
            "gains": {"gravity": g.gravity, "viscous": g.viscous, "coulomb": g.coulomb, "inertia": g.inertia},
            "ideal_sensors": self.ideal_sensors,
            "mass_scale": self.mass_scale,
            "friction_scale": self.friction_scale,
            "friction_spread": self.friction_spread,
            "substeps": self.substeps,
            "drive_mode": cfg.drive_mode.name(),
            "drive_loop_hz": cfg.drive_loop_hz,
            "decimate": self.decimate,
            "robot": robot_spec,
        })
        .to_string()
    }
}
