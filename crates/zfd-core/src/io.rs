//! Model files: the JSON schema of `paper-arm.json` and the built-in paper
//! arm (URDF in and out is in `urdf`).

use crate::prelude::*;
use alloc::collections::BTreeMap;
#[cfg(feature = "std")]
use std::path::Path;

use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::friction::{FrictionThermal, JointFriction, Stribeck};
use crate::inertial::Inertial;
use crate::model::{JointLimits, MdhExtras, MdhJoint, MotorSpec, Robot};
use crate::model_json::TreeSpec;

/// The built-in paper arm's model file, `paper-arm.json`.
///
/// Provenance: copied from the project's shared models
/// (`shared/models/paper-arm.json`): the kinematics are the paper's Table 1
/// (LIU et al. 2022); inertial, friction, drive and motor data are fixed
/// plausible values for a UR3-class arm (the paper publishes none).
pub const PAPER_ARM_JSON: &str = include_str!("../data/paper-arm.json");

/// A JSON model file (schema of `paper-arm.json`). Unknown fields are an
/// error, so that a typo never silently drops a parameter.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Model name.
    pub name: String,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Free text stating the units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    /// Free-text statement of the conventions, by topic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convention: Option<BTreeMap<String, String>>,
    /// Gravity in the base frame \[m/s^2\].
    pub gravity: [f64; 3],
    /// The modified-DH table (empty in the tree form).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<MdhJoint>,
    /// Link inertials (link i in MDH frame i; empty in the tree form).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<LinkSpec>,
    /// The tree form: any robot's kinematic tree and link inertials, in
    /// place of `joints` and `links` (see [`TreeSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree: Option<TreeSpec>,
    /// Joint limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsSpec>,
    /// Joint-side friction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionSpec>,
    /// Drive trains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveSpec>,
    /// Motor types by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motors: Option<BTreeMap<String, MotorSpec>>,
    /// Control settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlSpec>,
}

/// A link's inertial in a model file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the link frame \[m\].
    pub com: [f64; 3],
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` about the COM \[kg*m^2\].
    pub inertia: [f64; 6],
}

/// Joint limits in a model file. JSON has no infinity: `null` stands for
/// "no limit" (a lower position bound of `-inf`, an upper one, a velocity
/// or a torque of `+inf`), and is written for every unlimited value.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// `[lower, upper]` per joint \[rad or m\].
    #[serde(with = "null_is_unbounded::pairs")]
    pub position: Vec<[f64; 2]>,
    /// Velocity limit per joint \[rad/s or m/s\].
    #[serde(with = "null_is_unbounded::values")]
    pub velocity: Vec<f64>,
    /// Torque (force) limit per joint, joint side \[N*m or N\].
    #[serde(with = "null_is_unbounded::values")]
    pub torque: Vec<f64>,
}

/// Serde adapters: a non-finite limit is written as `null`, and `null` is
/// read as the unbounded value (`-inf` for a lower bound, `+inf` otherwise).
pub(crate) mod null_is_unbounded {
    fn opt(x: f64) -> Option<f64> {
        x.is_finite().then_some(x)
    }

    /// `Vec<f64>` of upper limits.
    pub mod values {
        use crate::prelude::*;
        use serde::{Deserialize, Deserializer, Serializer};

        /// Writes `null` for a non-finite value.
        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(v.iter().map(|x| super::opt(*x)))
        }

        /// Reads `null` as `+inf`.
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            let v: Vec<Option<f64>> = Vec::deserialize(d)?;
            Ok(v.into_iter().map(|x| x.unwrap_or(f64::INFINITY)).collect())
        }
    }

    /// `Vec<[lower, upper]>`.
    pub mod pairs {
        use crate::prelude::*;
        use serde::{Deserialize, Deserializer, Serializer};

        /// Writes `null` for a non-finite bound.
        pub fn serialize<S: Serializer>(v: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(v.iter().map(|p| [super::opt(p[0]), super::opt(p[1])]))
        }

        /// Reads a `null` lower bound as `-inf`, an upper one as `+inf`.
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
            let v: Vec<[Option<f64>; 2]> = Vec::deserialize(d)?;
            Ok(v.into_iter()
                .map(|[l, u]| [l.unwrap_or(f64::NEG_INFINITY), u.unwrap_or(f64::INFINITY)])
                .collect())
        }
    }
}

/// Friction in a model file: `viscous * qd + coulomb * sign(qd)`, joint side.
///
/// Extension beyond the paper's schema: `coulomb_negative` (the Coulomb
/// level for negative velocity, a magnitude; default: `coulomb`) and
/// `stribeck_static` / `stribeck_velocity` (breakaway level \[N*m\] and
/// Stribeck velocity \[rad/s\]; `stribeck_static_negative` for the negative
/// direction, default `stribeck_static`) and `load` (the load coefficient
/// `mu` of each joint, dimensionless, 0..=1: the Coulomb and static levels
/// grow by `mu |G_j(q)|`, the joint's gravity torque; default none, see
/// [`JointFriction::load`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// Viscous coefficients \[N*m*s/rad\].
    pub viscous: Vec<f64>,
    /// Coulomb levels (positive direction, and both if no negative given) \[N*m\].
    pub coulomb: Vec<f64>,
    /// Coulomb levels for negative velocity \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb_negative: Option<Vec<f64>>,
    /// Static (breakaway) friction levels \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_static: Option<Vec<f64>>,
    /// Static friction levels for negative velocity \[N*m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_static_negative: Option<Vec<f64>>,
    /// Stribeck velocities \[rad/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stribeck_velocity: Option<Vec<f64>>,
    /// Load coefficients `mu` (dimensionless): Coulomb levels `Fc + mu |G_j(q)|`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<Vec<f64>>,
    /// The friction's thermal drift (one set for the arm; a plant's, not
    /// the compensator's): `alpha`, `time_constant`, `capacity_per_nm`,
    /// `max_drop`, all four ([`FrictionThermal`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<FrictionThermal>,
}

/// Drive trains in a model file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// Gear ratios.
    pub gear_ratio: Vec<f64>,
    /// Rotor inertias, motor side \[kg*m^2\].
    pub rotor_inertia: Vec<f64>,
    /// Motor type of each joint (keys of `motors`; `null`: none given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor: Option<Vec<Option<String>>>,
    /// Motor encoder counts per motor revolution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_encoder_counts_per_rev: Option<u64>,
    /// Per joint, `"model"` (the default) or `"placeholder"`: a drive that
    /// no source gave (r = 1, no rotor), kept as such so that the loop still
    /// refuses it after an export.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<Vec<String>>,
}

/// Control settings in a model file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// Control rate \[Hz\].
    pub rate_hz: f64,
}

fn len_ok<T>(what: &'static str, n: usize, v: &[T]) -> Result<()> {
    if v.len() != n {
        return Err(ModelError::DofMismatch {
            what,
            expected: n,
            found: v.len(),
        });
    }
    Ok(())
}

impl ModelFile {
    /// Parses a model file from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| ModelError::Json(e.to_string()))
    }

    /// Writes the model file as pretty JSON.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model file always serialises")
    }

    /// Builds the robot (MDH form or tree form).
    pub fn to_robot(&self) -> Result<Robot> {
        self.to_robot_locked(&[])
    }

    /// Builds the robot with the named joints locked at the given positions
    /// \[rad or m\]: an MDH table's before the [`MAX_DOF`](crate::MAX_DOF)
    /// limit is checked, a tree form's after it.
    pub fn to_robot_locked(&self, locked: &[(&str, f64)]) -> Result<Robot> {
        let mut r = self.to_robot_locked_cold(locked)?;
        if let Some(th) = self.friction.as_ref().and_then(|f| f.thermal) {
            th.validate()?;
            r.friction_thermal = Some(th);
        }
        Ok(r)
    }

    /// [`ModelFile::to_robot_locked`] without the friction's thermal section.
    fn to_robot_locked_cold(&self, locked: &[(&str, f64)]) -> Result<Robot> {
        if let Some(tree) = &self.tree {
            let r = self.tree_to_robot(tree)?;
            return if locked.is_empty() {
                Ok(r)
            } else {
                r.with_locked_joints(locked)
            };
        }
        let n = self.joints.len();
        len_ok("links", n, &self.links)?;
        let links: Vec<Inertial> = self
            .links
            .iter()
            .map(|l| Inertial::new(l.mass, l.com, l.inertia))
            .collect();
        let s = self.sections(n)?;
        let sources = s.drive_sources(n);
        let has_drive = s.extras.drive.is_some();
        let robot = Robot::from_mdh_locked(
            &self.name,
            &self.joints,
            &links,
            self.gravity,
            s.extras,
            locked,
        )?;
        if has_drive && sources.contains(&DriveSource::Placeholder) {
            // the sources of the joints that still move
            let kept: Vec<DriveSource> = self
                .joints
                .iter()
                .zip(&sources)
                .filter(|(j, _)| robot.joint_names().contains(&j.name))
                .map(|(_, s)| *s)
                .collect();
            let mut r = robot;
            r.set_drive_sources(&kept);
            return Ok(r);
        }
        Ok(robot)
    }

    /// The limits, friction, drive, motor and control sections for `n`
    /// moving joints, checked.
    pub(crate) fn sections(&self, n: usize) -> Result<Sections> {
        let mut extras = MdhExtras::default();
        let mut sources = None;
        if let Some(l) = &self.limits {
            len_ok("limits.position", n, &l.position)?;
            len_ok("limits.velocity", n, &l.velocity)?;
            len_ok("limits.torque", n, &l.torque)?;
            extras.limits = Some(
                (0..n)
                    .map(|i| JointLimits {
                        lower: l.position[i][0],
                        upper: l.position[i][1],
                        velocity: l.velocity[i],
                        effort: l.torque[i],
                    })
                    .collect(),
            );
        }
        if let Some(f) = &self.friction {
            len_ok("friction.viscous", n, &f.viscous)?;
            len_ok("friction.coulomb", n, &f.coulomb)?;
            let opt = |what: &'static str, v: &Option<Vec<f64>>| -> Result<()> {
                if let Some(v) = v {
                    len_ok(what, n, v)?;
                }
                Ok(())
            };
            opt("friction.coulomb_negative", &f.coulomb_negative)?;
            opt("friction.stribeck_static", &f.stribeck_static)?;
            opt(
                "friction.stribeck_static_negative",
                &f.stribeck_static_negative,
            )?;
            opt("friction.stribeck_velocity", &f.stribeck_velocity)?;
            opt("friction.load", &f.load)?;
            if f.stribeck_static.is_some() != f.stribeck_velocity.is_some() {
                return Err(ModelError::Json(
                    "friction: stribeck_static and stribeck_velocity go together".into(),
                ));
            }
            extras.friction = Some(
                (0..n)
                    .map(|i| {
                        let neg = f.coulomb_negative.as_ref().map_or(f.coulomb[i], |v| v[i]);
                        JointFriction {
                            viscous: f.viscous[i],
                            coulomb_positive: f.coulomb[i],
                            coulomb_negative: neg,
                            stribeck: match (&f.stribeck_static, &f.stribeck_velocity) {
                                (Some(s), Some(v)) => Some(Stribeck {
                                    static_positive: s[i],
                                    static_negative: f
                                        .stribeck_static_negative
                                        .as_ref()
                                        .map_or(s[i], |sn| sn[i]),
                                    velocity: v[i],
                                }),
                                _ => None,
                            },
                            load: f.load.as_ref().map_or(0.0, |v| v[i]),
                        }
                    })
                    .collect(),
            );
        }
        if let Some(d) = &self.drive {
            len_ok("drive.gear_ratio", n, &d.gear_ratio)?;
            len_ok("drive.rotor_inertia", n, &d.rotor_inertia)?;
            if let Some(m) = &d.motor {
                len_ok("drive.motor", n, m)?;
                for name in m.iter().flatten() {
                    if !self.motors.as_ref().is_some_and(|ms| ms.contains_key(name)) {
                        return Err(ModelError::Json(format!(
                            "drive.motor names motor type {name:?}, which `motors` does not list"
                        )));
                    }
                }
            }
            extras.drive = Some(
                (0..n)
                    .map(|i| DriveTrain {
                        gear_ratio: d.gear_ratio[i],
                        rotor_inertia: d.rotor_inertia[i],
                        motor: d.motor.as_ref().and_then(|m| m[i].clone()),
                    })
                    .collect(),
            );
            extras.encoder_counts_per_rev = d.motor_encoder_counts_per_rev;
            if let Some(src) = &d.source {
                len_ok("drive.source", n, src)?;
                sources = Some(
                    src.iter()
                        .map(|x| match x.as_str() {
                            "model" => Ok(DriveSource::Model),
                            "placeholder" => Ok(DriveSource::Placeholder),
                            other => Err(ModelError::Json(format!(
                                "drive.source: {other:?} is not \"model\" or \"placeholder\""
                            ))),
                        })
                        .collect::<Result<Vec<_>>>()?,
                );
            }
        }
        extras.motors = self.motors.clone().unwrap_or_default();
        extras.control_rate_hz = self.control.as_ref().map(|c| c.rate_hz);
        Ok(Sections { extras, sources })
    }
}

/// A model file's sections, checked: what [`Robot::from_mdh`] takes, and
/// the drive sources the file states.
pub(crate) struct Sections {
    pub extras: MdhExtras,
    pub sources: Option<Vec<DriveSource>>,
}

impl Sections {
    /// The drive source of each of the `n` joints: the file's, or `Model`
    /// for every joint when the file has a drive section (else placeholders).
    pub fn drive_sources(&self, n: usize) -> Vec<DriveSource> {
        match (&self.sources, &self.extras.drive) {
            (Some(s), _) => s.clone(),
            (None, Some(_)) => vec![DriveSource::Model; n],
            (None, None) => vec![DriveSource::Placeholder; n],
        }
    }
}

#[cfg(feature = "std")]
fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| ModelError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

impl Robot {
    /// The paper's arm, with exactly the parameters of `paper-arm.json`
    /// (embedded in the crate, see [`PAPER_ARM_JSON`]).
    pub fn paper_arm() -> Self {
        Self::from_json_str(PAPER_ARM_JSON).expect("the embedded paper arm is valid")
    }

    /// Builds a robot from the text of a JSON model file.
    pub fn from_json_str(text: &str) -> Result<Self> {
        ModelFile::from_json_str(text)?.to_robot()
    }

    #[cfg(feature = "std")]
    /// [`Robot::from_json_file`] with the named joints locked at the given
    /// positions \[rad or m\] (see [`ModelFile::to_robot_locked`]).
    pub fn from_json_file_locked(path: impl AsRef<Path>, locked: &[(&str, f64)]) -> Result<Self> {
        ModelFile::from_json_str(&read_text(path.as_ref())?)?.to_robot_locked(locked)
    }

    #[cfg(feature = "std")]
    /// Builds a robot from a JSON model file on disk.
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_json_str(&read_text(path.as_ref())?)
    }

    /// The model as a JSON model file, for every robot: the MDH form for a
    /// robot built from an MDH table (and not reduced since), the tree form
    /// ([`TreeSpec`]) otherwise. [`ModelFile::to_robot`] reads it back to
    /// the same model bit for bit.
    pub fn to_model_file(&self) -> ModelFile {
        let (joints, links, tree) = match &self.mdh {
            Some(table) => (
                table.clone(),
                self.body_inertials()
                    .iter()
                    .map(|i| LinkSpec {
                        mass: i.mass,
                        com: i.com.into(),
                        inertia: i.inertia_entries(),
                    })
                    .collect(),
                None,
            ),
            None => (Vec::new(), Vec::new(), Some(TreeSpec::of(self))),
        };
        let any_motor = self.drive.iter().any(|d| d.motor.is_some());
        let placeholder = self.drive_source.contains(&DriveSource::Placeholder);
        ModelFile {
            name: self.name.clone(),
            description: None,
            units: Some("SI: m, kg, kg*m^2, rad, s, N*m, N*m*s/rad".into()),
            convention: None,
            gravity: self.gravity(),
            joints,
            links,
            tree,
            limits: Some(LimitsSpec {
                position: self.limits.iter().map(|l| [l.lower, l.upper]).collect(),
                velocity: self.limits.iter().map(|l| l.velocity).collect(),
                torque: self.limits.iter().map(|l| l.effort).collect(),
            }),
            friction: Some(self.friction_spec()),
            drive: Some(DriveSpec {
                gear_ratio: self.drive.iter().map(|d| d.gear_ratio).collect(),
                rotor_inertia: self.drive.iter().map(|d| d.rotor_inertia).collect(),
                motor: any_motor.then(|| self.drive.iter().map(|d| d.motor.clone()).collect()),
                motor_encoder_counts_per_rev: self.encoder_counts_per_rev,
                source: placeholder.then(|| {
                    self.drive_source
                        .iter()
                        .map(|s| match s {
                            DriveSource::Placeholder => "placeholder".to_string(),
                            _ => "model".to_string(),
                        })
                        .collect()
                }),
            }),
            motors: (!self.motors.is_empty()).then(|| self.motors.clone()),
            control: self.control_rate_hz.map(|rate_hz| ControlSpec { rate_hz }),
        }
    }

    fn friction_spec(&self) -> FrictionSpec {
        let asym = self
            .friction
            .iter()
            .any(|f| f.coulomb_negative != f.coulomb_positive);
        let strib = self.friction.iter().any(|f| f.stribeck.is_some());
        let col = |g: &dyn Fn(&JointFriction) -> f64| self.friction.iter().map(g).collect();
        FrictionSpec {
            viscous: col(&|f| f.viscous),
            coulomb: col(&|f| f.coulomb_positive),
            coulomb_negative: asym.then(|| col(&|f| f.coulomb_negative)),
            stribeck_static: strib
                .then(|| col(&|f| f.stribeck.map_or(f.coulomb_positive, |s| s.static_positive))),
            stribeck_static_negative: strib
                .then(|| col(&|f| f.stribeck.map_or(f.coulomb_negative, |s| s.static_negative))),
            stribeck_velocity: strib.then(|| col(&|f| f.stribeck.map_or(1.0, |s| s.velocity))),
            load: self
                .friction
                .iter()
                .any(|f| f.load != 0.0)
                .then(|| col(&|f| f.load)),
            thermal: self.friction_thermal,
        }
    }
}
