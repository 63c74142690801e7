//! A GRID file's `option = value` onto a run's options ([`RunSpec`]): the
//! simulate options as `zfd.simulate` spells them (the CLI's flags in
//! snake_case), each value checked for its type (and its name, for the
//! scenario, mode and the other names) where it is read.

use toml::Value;
use zfd_core::{Mode, Payload, ToolFile};

use super::grid::GridError;
use crate::options::{PerJoint, SimOptions};
use crate::robot_spec::RobotSpec;
use crate::scenario::ScenarioKind;

/// The options a sweep takes (a GRID file's keys, `zfd.sweep`'s config
/// keys are `zfd.simulate`'s).
pub const OPTION_KEYS: &[&str] = &[
    "scenario",
    "mode",
    "duration",
    "seed",
    "robot",
    "drives",
    "lock",
    "plant",
    "ideal_sensors",
    "coulomb_gain",
    "viscous_gain",
    "gravity_gain",
    "inertia_gain",
    "mass_scale",
    "friction_scale",
    "friction_spread",
    "payload",
    "tool",
    "stribeck_ratio",
    "hand_inertia",
    "load_friction",
    "thermal",
    "thermal_speedup",
    "startup_comp",
    "startup_amplitude",
    "estimator",
    "substeps",
    "drive_mode",
    "drive_loop_rate",
    "guiding",
];

/// One run as a GRID file gives it: the simulate options, the robot, and
/// the files read when its configuration is built.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The simulate options.
    pub options: SimOptions,
    /// The robot (`robot`, `drives`, `lock`).
    pub robot: RobotSpec,
    /// `plant`: the true arm's friction from this model.
    pub plant: Option<String>,
    /// `tool` given as a tool file's path.
    pub tool_file: Option<String>,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            options: SimOptions::default(),
            robot: RobotSpec::paper_arm(),
            plant: None,
            tool_file: None,
        }
    }
}

/// What a value is, for a type error: `a string "x"`, `an array`, ...
pub(super) fn kind(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {s:?}"),
        Value::Integer(i) => format!("the integer {i}"),
        Value::Float(f) => format!("the number {f:?}"),
        Value::Boolean(b) => format!("the boolean {b}"),
        Value::Datetime(d) => format!("the date {d}"),
        Value::Array(_) => format!("the array {}", describe_value(v)),
        Value::Table(_) => format!("the table {}", describe_value(v)),
    }
}

/// A value as JSON writes it (TOML's inline form but for tables:
/// `{"mass":2.0}`), cut at 80 characters.
pub(super) fn describe_value(v: &Value) -> String {
    let s = match v {
        Value::Float(f) => format!("{f:?}"),
        other => serde_json::to_string(other).unwrap_or_else(|_| format!("{other:?}")),
    };
    if s.chars().count() > 80 {
        let cut: String = s.chars().take(77).collect();
        format!("{cut}...")
    } else {
        s
    }
}

/// `key` (found at `at`) is an option of a sweep.
pub(super) fn check_key(at: &str, key: &str) -> Result<(), GridError> {
    if OPTION_KEYS.contains(&key) {
        return Ok(());
    }
    let why = match key {
        "realtime" => {
            "not a sweep option (a sweep does not pace its runs to the wall clock)".into()
        }
        "decimate" | "out" => "not a sweep option (a sweep keeps no trace or log)".into(),
        _ => format!(
            "not a simulate option; the options are {}",
            OPTION_KEYS.join(", ")
        ),
    };
    Err(GridError::UnknownKey {
        key: at.into(),
        why,
    })
}

/// Checks that `key = v` (found at `at`) is a value the option takes.
pub(super) fn check(at: &str, key: &str, v: &Value) -> Result<(), GridError> {
    RunSpec::default().set(at, key, v)
}

fn type_err(at: &str, expected: &'static str, v: &Value) -> GridError {
    GridError::Type {
        key: at.into(),
        expected,
        found: kind(v),
    }
}

fn refuse(at: &str, v: &Value, reason: impl Into<String>) -> GridError {
    GridError::Value {
        key: at.into(),
        value: describe_value(v),
        reason: reason.into(),
    }
}

fn number(at: &str, v: &Value) -> Result<f64, GridError> {
    match v {
        Value::Integer(i) => Ok(*i as f64),
        Value::Float(f) if f.is_finite() => Ok(*f),
        Value::Float(_) => Err(refuse(at, v, "not a finite number")),
        _ => Err(type_err(at, "a number", v)),
    }
}

fn text<'a>(at: &str, v: &'a Value) -> Result<&'a str, GridError> {
    v.as_str().ok_or_else(|| type_err(at, "a string", v))
}

fn boolean(at: &str, v: &Value) -> Result<bool, GridError> {
    v.as_bool().ok_or_else(|| type_err(at, "true or false", v))
}

fn whole(at: &str, v: &Value, max: u64) -> Result<u64, GridError> {
    match v {
        Value::Integer(i) if *i >= 0 && (*i as u64) <= max => Ok(*i as u64),
        Value::Integer(_) => Err(refuse(at, v, format!("a whole number in 0..={max}"))),
        _ => Err(type_err(at, "a whole number", v)),
    }
}

/// A gain: one number for every joint, or an array of one per joint.
fn per_joint(at: &str, v: &Value) -> Result<PerJoint, GridError> {
    match v {
        Value::Array(xs) => {
            if xs.is_empty() {
                return Err(refuse(at, v, "an empty list of gains"));
            }
            xs.iter()
                .map(|x| number(at, x))
                .collect::<Result<_, _>>()
                .map(PerJoint::Each)
        }
        _ => number(at, v).map(PerJoint::All).map_err(|e| match e {
            GridError::Type { key, found, .. } => GridError::Type {
                key,
                expected: "a number, or an array of one per joint",
                found,
            },
            e => e,
        }),
    }
}

/// A payload: `"MASS@X,Y,Z"` (or with `@IXX,...`), a mass alone (kg, at
/// the flange frame's origin), or a table with `mass`, `com` and
/// optionally `inertia`.
fn payload(at: &str, v: &Value) -> Result<Payload, GridError> {
    let p = match v {
        Value::String(s) => s.parse::<Payload>(),
        Value::Table(_) => {
            let json = serde_json::to_string(v).map_err(|e| refuse(at, v, e.to_string()))?;
            ToolFile::parse(&json)
        }
        Value::Integer(_) | Value::Float(_) => Payload::point(number(at, v)?, [0.0; 3]),
        _ => {
            return Err(type_err(
                at,
                "\"MASS@X,Y,Z\", a mass in kg, or a table {mass, com, inertia}",
                v,
            ))
        }
    };
    p.map_err(|e| refuse(at, v, e.to_string()))
}

fn name_of<T: core::str::FromStr>(at: &str, v: &Value) -> Result<String, GridError>
where
    T::Err: std::fmt::Display,
{
    let s = text(at, v)?;
    s.parse::<T>().map_err(|e| refuse(at, v, e.to_string()))?;
    Ok(s.to_string())
}

impl RunSpec {
    /// A run's spec from its options, in order (a later key overrides).
    pub fn from_options(opts: &[(String, Value)]) -> Result<Self, GridError> {
        let mut s = Self::default();
        for (k, v) in opts {
            s.set(k, k, v)?;
        }
        Ok(s)
    }

    /// Sets option `key` (written at `at`, for errors) to `v`.
    pub(super) fn set(&mut self, at: &str, key: &str, v: &Value) -> Result<(), GridError> {
        let o = &mut self.options;
        match key {
            "scenario" => o.scenario = name_of::<ScenarioKind>(at, v)?,
            "mode" => o.mode = name_of::<Mode>(at, v)?,
            "duration" => o.duration = Some(number(at, v)?),
            "seed" => o.seed = whole(at, v, i64::MAX as u64)?,
            "ideal_sensors" => o.ideal_sensors = boolean(at, v)?,
            "coulomb_gain" => o.coulomb_gain = Some(per_joint(at, v)?),
            "viscous_gain" => o.viscous_gain = Some(per_joint(at, v)?),
            "gravity_gain" => o.gravity_gain = Some(per_joint(at, v)?),
            "inertia_gain" => o.inertia_gain = Some(per_joint(at, v)?),
            "mass_scale" => o.mass_scale = number(at, v)?,
            "friction_scale" => o.friction_scale = number(at, v)?,
            "friction_spread" => o.friction_spread = number(at, v)?,
            "stribeck_ratio" => o.stribeck_ratio = number(at, v)?,
            "hand_inertia" => o.hand_inertia = number(at, v)?,
            "load_friction" => o.load_friction = Some(number(at, v)?),
            "thermal" => o.thermal = Some(boolean(at, v)?),
            "thermal_speedup" => o.thermal_speedup = Some(number(at, v)?),
            "startup_comp" => o.startup_comp = boolean(at, v)?,
            "startup_amplitude" => o.startup_amplitude = number(at, v)?,
            "estimator" => {
                let e = text(at, v)?;
                if !["auto", "model", "kinematic"].contains(&e) {
                    return Err(refuse(at, v, "auto, model or kinematic"));
                }
                o.estimator = e.into();
            }
            "substeps" => o.substeps = whole(at, v, 1000)? as u32,
            "drive_mode" => o.drive_mode = name_of::<crate::DriveMode>(at, v)?,
            "drive_loop_rate" => o.drive_loop_hz = number(at, v)?,
            "guiding" => o.guiding = name_of::<zfd_control::Guiding>(at, v)?,
            "payload" => o.payload = Some(payload(at, v)?),
            "tool" => match v {
                Value::String(s) if !s.contains('@') => {
                    o.tool = None;
                    self.tool_file = Some(s.clone());
                }
                _ => {
                    o.tool = Some(payload(at, v)?);
                    self.tool_file = None;
                }
            },
            "robot" => self.set_robot(at, v)?,
            "drives" => self.robot.drives = Some(text(at, v)?.to_string()),
            "lock" => self.robot.lock = lock(at, v)?,
            "plant" => self.plant = Some(text(at, v)?.to_string()),
            _ => check_key(at, key)?,
        }
        Ok(())
    }

    /// `robot = "MODEL"` or `robot = {model = "...", drives = "...", lock = {...}}`.
    fn set_robot(&mut self, at: &str, v: &Value) -> Result<(), GridError> {
        match v {
            Value::String(s) => {
                self.robot.model = s.clone();
                Ok(())
            }
            Value::Table(t) => {
                let mut spec = RobotSpec::paper_arm();
                let mut has_model = false;
                for (k, x) in t {
                    let at = format!("{at}.{k}");
                    match k.as_str() {
                        "model" => {
                            spec.model = text(&at, x)?.to_string();
                            has_model = true;
                        }
                        "drives" => spec.drives = Some(text(&at, x)?.to_string()),
                        "lock" => spec.lock = lock(&at, x)?,
                        _ => {
                            return Err(GridError::UnknownKey {
                                key: at,
                                why: "a robot table takes model, drives and lock".into(),
                            })
                        }
                    }
                }
                if !has_model {
                    return Err(refuse(at, v, "a robot table needs its model"));
                }
                self.robot = spec;
                Ok(())
            }
            _ => Err(type_err(
                at,
                "a model (\"paper-arm\", a .json or .urdf path) or a table {model, drives, lock}",
                v,
            )),
        }
    }
}

/// `lock = {name = value, ...}` or `"NAME=VALUE,..."` (the CLI's form).
fn lock(at: &str, v: &Value) -> Result<Vec<(String, f64)>, GridError> {
    let text = match v {
        Value::String(s) => s.clone(),
        Value::Table(t) => {
            let mut items = Vec::new();
            for (k, x) in t {
                if k.contains(',') || k.contains('=') {
                    return Err(refuse(at, v, "joint names may not contain ',' or '='"));
                }
                items.push(format!("{k}={:e}", number(&format!("{at}.{k}"), x)?));
            }
            items.join(",")
        }
        _ => {
            return Err(type_err(
                at,
                "a table {joint = value} or \"NAME=VALUE,...\"",
                v,
            ))
        }
    };
    crate::parse_lock(&text).map_err(|e| refuse(at, v, e.to_string().replace("--lock", "lock")))
}
