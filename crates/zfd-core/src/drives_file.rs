//! Drives files (`--drives FILE`): per-joint drive data for any robot, keyed
//! by joint name, with the same fields (and names) as a model file's
//! `drive`, `friction`, `motors` and limits sections. See `docs/drives.md`.
//!
//! ```json
//! {
//!   "motors": {"M330": {"pole_pairs": 5, "rs": 0.26, "ld": 0.00028, "lq": 0.00036,
//!                       "flux_linkage": 0.0088, "rated_current": 9.0,
//!                       "max_current": 20.0, "dc_bus_voltage": 48.0}},
//!   "motor_encoder_counts_per_rev": 131072,
//!   "joints": {
//!     "shoulder_lift_joint": {"gear_ratio": 101, "rotor_inertia": 1.2e-4, "motor": "M330",
//!                             "friction": {"viscous": 10.0, "coulomb": 8.0},
//!                             "limits": {"effort": 330, "velocity": 2.16}}
//!   }
//! }
//! ```
//!
//! What a joint's entry gives replaces the model's value; what it leaves
//! out, and the joints the file leaves out, keep the model's. Unknown
//! fields, unknown joints and unknown motors are errors that name them.

use crate::prelude::*;
use alloc::collections::BTreeMap;
#[cfg(feature = "std")]
use std::path::Path;

use crate::drive::DriveSource;
use crate::error::{ModelError, Result};
use crate::friction::{JointFriction, Stribeck};
use crate::model::{MotorSpec, Robot};

/// A drives file.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivesFile {
    /// Free text (provenance of the values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Free text stating the units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    /// Motor types by name (the model file's `motors` schema); a name here
    /// replaces the model's motor of that name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub motors: BTreeMap<String, MotorSpec>,
    /// Motor encoder counts per motor revolution (one for the whole arm, as
    /// in the model file's `drive` section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_encoder_counts_per_rev: Option<u64>,
    /// Size every joint whose drive is still a placeholder after this file
    /// by the rule of `--drives auto` (default `false`).
    #[serde(default, skip_serializing_if = "core::ops::Not::not")]
    pub auto: bool,
    /// Per-joint data, keyed by joint name.
    pub joints: BTreeMap<String, JointDriveSpec>,
}

/// One joint's entry of a drives file; every field is optional.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointDriveSpec {
    /// Gear ratio r (motor turns per joint turn, or motor rad per joint m), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear_ratio: Option<f64>,
    /// Rotor inertia about the motor shaft \[kg*m^2\], >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_inertia: Option<f64>,
    /// The motor: a name (a key of the file's or the model's `motors`) or
    /// an inline motor object (the `motors` schema; it is listed under the
    /// joint's name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor: Option<MotorRef>,
    /// Joint-side friction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<JointFrictionSpec>,
    /// Joint limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<JointLimitsSpec>,
}

/// A motor named or given inline.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum MotorRef {
    /// A key of `motors`.
    Name(String),
    /// A motor given in place.
    Inline(MotorSpec),
}

impl<'de> serde::Deserialize<'de> for MotorRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
        use serde::de::Error;
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::String(s) => Ok(MotorRef::Name(s)),
            v @ serde_json::Value::Object(_) => serde_json::from_value(v)
                .map(MotorRef::Inline)
                .map_err(|e| D::Error::custom(format!("inline motor: {e}"))),
            _ => Err(D::Error::custom(
                "motor: expected a motor name (a key of `motors`) or a motor object",
            )),
        }
    }
}

/// A joint's friction in a drives file (joint side; the model file's
/// `friction` fields, one value each).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFrictionSpec {
    /// Viscous coefficient \[N*m*s/rad\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous: Option<f64>,
    /// Coulomb level (both directions unless `coulomb_negative` is given) \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb: Option<f64>,
    /// Coulomb level for negative velocity (a magnitude) \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb_negative: Option<f64>,
    /// Static (breakaway) level \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_static: Option<f64>,
    /// Static level for negative velocity \[N*m\] (default `stribeck_static`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_static_negative: Option<f64>,
    /// Stribeck velocity \[rad/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_velocity: Option<f64>,
    /// Load coefficient `mu` (dimensionless, 0..=1): the Coulomb levels
    /// grow by `mu |G_j(q)|` ([`JointFriction::load`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<f64>,
}

/// A joint's limits in a drives file.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitsSpec {
    /// Velocity limit \[rad/s or m/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// Effort (torque or force) limit, joint side \[N*m or N\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
    /// `[lower, upper]` \[rad or m\]; `null` for an unbounded side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[Option<f64>; 2]>,
}

/// The file as parsed before its joints: each joint's entry is parsed
/// on its own, so that an error names the joint.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    units: Option<String>,
    #[serde(default)]
    motors: BTreeMap<String, MotorSpec>,
    #[serde(default)]
    motor_encoder_counts_per_rev: Option<u64>,
    #[serde(default)]
    auto: bool,
    joints: BTreeMap<String, serde_json::Value>,
}

fn err(msg: impl Into<String>) -> ModelError {
    ModelError::DrivesFile(msg.into())
}

/// Checks a motor's ratings: positive and finite, `max_current >=
/// rated_current`, at least one pole pair.
pub(crate) fn validate_motor(name: &str, m: &MotorSpec) -> Result<()> {
    let bad = |what: &'static str, value: f64, reason: &'static str| ModelError::InvalidParameter {
        what,
        name: format!("motor {name}"),
        value,
        reason,
    };
    if m.pole_pairs == 0 {
        return Err(bad("pole pairs", 0.0, "must be >= 1"));
    }
    for (what, v) in [
        ("stator resistance", m.rs),
        ("d-axis inductance", m.ld),
        ("q-axis inductance", m.lq),
        ("flux linkage", m.flux_linkage),
        ("rated current", m.rated_current),
        ("maximum current", m.max_current),
        ("DC bus voltage", m.dc_bus_voltage),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(what, v, "must be positive and finite"));
        }
    }
    if m.max_current < m.rated_current {
        return Err(bad(
            "maximum current",
            m.max_current,
            "must be >= the rated current",
        ));
    }
    if let Some(b) = m.viscous_damping {
        if !(b.is_finite() && b >= 0.0) {
            return Err(bad("viscous damping", b, "must be >= 0 and finite"));
        }
    }
    Ok(())
}

impl DrivesFile {
    /// Parses a drives file from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self> {
        let raw: RawFile = serde_json::from_str(text).map_err(|e| err(e.to_string()))?;
        let mut joints = BTreeMap::new();
        for (name, v) in raw.joints {
            let spec: JointDriveSpec =
                serde_json::from_value(v).map_err(|e| err(format!("joint {name:?}: {e}")))?;
            joints.insert(name, spec);
        }
        Ok(Self {
            description: raw.description,
            units: raw.units,
            motors: raw.motors,
            motor_encoder_counts_per_rev: raw.motor_encoder_counts_per_rev,
            auto: raw.auto,
            joints,
        })
    }

    /// Reads a drives file.
    #[cfg(feature = "std")]
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let p = path.as_ref();
        let text = std::fs::read_to_string(p).map_err(|e| ModelError::Io {
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json_str(&text)
    }

    /// Pretty JSON.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

fn apply_friction(f: &mut JointFriction, s: &JointFrictionSpec, joint: &str) -> Result<()> {
    if let Some(v) = s.viscous {
        f.viscous = v;
    }
    if let Some(c) = s.coulomb {
        f.coulomb_positive = c;
        f.coulomb_negative = c;
    }
    if let Some(c) = s.coulomb_negative {
        f.coulomb_negative = c;
    }
    if let Some(mu) = s.load {
        f.load = mu;
    }
    let any_stribeck = s.stribeck_static.is_some()
        || s.stribeck_velocity.is_some()
        || s.stribeck_static_negative.is_some();
    if any_stribeck {
        let mut st = match (f.stribeck, s.stribeck_static, s.stribeck_velocity) {
            (Some(st), _, _) => st,
            (None, Some(level), Some(velocity)) => Stribeck {
                static_positive: level,
                static_negative: level,
                velocity,
            },
            _ => {
                return Err(err(format!(
                    "joint {joint:?}: friction.stribeck_static and stribeck_velocity go together (the model has no Stribeck friction to complete)"
                )))
            }
        };
        if let Some(level) = s.stribeck_static {
            st.static_positive = level;
            st.static_negative = level;
        }
        if let Some(level) = s.stribeck_static_negative {
            st.static_negative = level;
        }
        if let Some(v) = s.stribeck_velocity {
            st.velocity = v;
        }
        f.stribeck = Some(st);
    }
    f.validate(joint)
}

/// Names for an error message: at most 12, then how many more.
pub(crate) fn name_list(names: &[String]) -> String {
    let mut s = names
        .iter()
        .take(12)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > 12 {
        s.push_str(&format!(", ... ({} in all)", names.len()));
    }
    s
}

impl Robot {
    /// The same robot with the drives file's data: for each joint it names,
    /// the gear ratio, rotor inertia, motor, friction and limits it gives
    /// replace the model's (the drive's source becomes
    /// [`DriveSource::DrivesFile`] when it gives a gear ratio, rotor inertia
    /// or motor); everything else keeps the model's. Does not apply the
    /// file's `auto` (see [`Robot::with_auto_drives`]).
    ///
    /// # Errors
    /// [`ModelError::DrivesFile`] for an unknown joint, a fixed joint or an
    /// unknown motor; [`ModelError::InvalidParameter`] for a bad value.
    pub fn with_drives_file(&self, file: &DrivesFile) -> Result<Robot> {
        let mut motors = self.motors.clone();
        for (name, m) in &file.motors {
            validate_motor(name, m)?;
            motors.insert(name.clone(), m.clone());
        }
        let mut raw = self.raw.clone();
        for (joint, spec) in &file.joints {
            let rj = match raw.iter_mut().find(|r| &r.name == joint) {
                Some(r) if r.kind.is_some() => r,
                Some(_) => {
                    return Err(err(format!(
                        "joint {joint:?} is fixed (or locked): a drives file gives data for moving joints only"
                    )))
                }
                None => {
                    return Err(err(format!(
                        "no joint named {joint:?} in model {} (its joints: {})",
                        self.name,
                        name_list(&self.joint_names)
                    )))
                }
            };
            let mut drive_given = false;
            if let Some(r) = spec.gear_ratio {
                rj.drive.gear_ratio = r;
                drive_given = true;
            }
            if let Some(j) = spec.rotor_inertia {
                rj.drive.rotor_inertia = j;
                drive_given = true;
            }
            match &spec.motor {
                Some(MotorRef::Name(m)) => {
                    if !motors.contains_key(m) {
                        let known: Vec<String> = motors.keys().cloned().collect();
                        return Err(err(format!(
                            "joint {joint:?}: motor {m:?} is not in `motors` (known: {})",
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                name_list(&known)
                            }
                        )));
                    }
                    rj.drive.motor = Some(m.clone());
                    drive_given = true;
                }
                Some(MotorRef::Inline(m)) => {
                    validate_motor(joint, m)?;
                    if motors.get(joint).is_some_and(|old| old != m) {
                        return Err(err(format!(
                            "joint {joint:?}: its inline motor would replace the motor type named {joint:?}; name the motor in `motors` instead"
                        )));
                    }
                    motors.insert(joint.clone(), m.clone());
                    rj.drive.motor = Some(joint.clone());
                    drive_given = true;
                }
                None => {}
            }
            rj.drive.validate(joint)?;
            if drive_given {
                rj.drive_source = DriveSource::DrivesFile;
            }
            if let Some(f) = &spec.friction {
                apply_friction(&mut rj.friction, f, joint)?;
            }
            if let Some(l) = &spec.limits {
                if let Some(v) = l.velocity {
                    rj.limits.velocity = v;
                }
                if let Some(e) = l.effort {
                    rj.limits.effort = e;
                }
                if let Some([lo, hi]) = l.position {
                    rj.limits.lower = lo.unwrap_or(f64::NEG_INFINITY);
                    rj.limits.upper = hi.unwrap_or(f64::INFINITY);
                }
            }
        }
        let encoder = file
            .motor_encoder_counts_per_rev
            .or(self.encoder_counts_per_rev);
        if encoder == Some(0) {
            return Err(err("motor_encoder_counts_per_rev must be > 0"));
        }
        self.rebuilt(raw, motors, encoder)
    }

    /// The robot rebuilt from edited raw joints (the MDH table kept).
    pub(crate) fn rebuilt(
        &self,
        raw: Vec<crate::model::RawJoint>,
        motors: BTreeMap<String, MotorSpec>,
        encoder_counts_per_rev: Option<u64>,
    ) -> Result<Robot> {
        let mut r = Robot::from_raw(
            self.name.clone(),
            self.base_link.clone(),
            self.gravity,
            raw,
            motors,
            encoder_counts_per_rev,
            self.control_rate_hz,
            None,
        )?;
        r.mdh = self.mdh.clone();
        r.friction_thermal = self.friction_thermal;
        Ok(r)
    }

    /// Sets each moving joint's drive source (one per joint).
    pub(crate) fn set_drive_sources(&mut self, sources: &[DriveSource]) {
        self.drive_source = sources.to_vec();
        for (k, rj) in self
            .raw
            .iter_mut()
            .filter(|rj| rj.kind.is_some())
            .enumerate()
        {
            rj.drive_source = sources[k];
        }
    }
}
