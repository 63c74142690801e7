//! The robot model: an immutable kinematic tree of rigid bodies with joint
//! limits, friction and drive-train data, built from a modified-DH table, a
//! URDF or a JSON model file.
//!
//! # Frames
//!
//! Every moving joint `i` has a *joint frame*: for an MDH table it is Craig's
//! frame `i`, for a URDF the frame of the joint's child link (Pinocchio's
//! `oMi\[i\]`). Its pose in the base frame at configuration `q` is what
//! [`fk`](crate::fk) returns. Link inertials are given in these frames.
//!
//! Internally each body is described in a frame whose z axis is the joint
//! axis, so that every joint is a rotation about (or translation along) z;
//! the user's frame is recovered by a constant rotation. Fixed joints are
//! merged into their parent body, and locked joints (see
//! [`Robot::with_locked_joints`]) become fixed joints.

use crate::prelude::*;
use alloc::collections::BTreeMap;
#[cfg(not(feature = "std"))]
use nalgebra::ComplexField as _; // sqrt, ln, sin_cos through libm

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::friction::{FrictionThermal, JointFriction};
use crate::inertial::Inertial;
use crate::payload::Payload;
use crate::warning::ModelWarning;

mod build;

/// Largest number of moving joints a model may have.
pub const MAX_DOF: usize = 16;

/// The motion a joint allows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about the joint axis; `q` in rad.
    Revolute,
    /// Translation along the joint axis; `q` in m.
    Prismatic,
}

/// Position, velocity and effort limits of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit \[rad or m\] (may be `-inf`).
    pub lower: f64,
    /// Upper position limit \[rad or m\] (may be `+inf`).
    pub upper: f64,
    /// Velocity limit \[rad/s or m/s\] (may be `+inf`).
    pub velocity: f64,
    /// Torque or force limit, joint side \[N*m or N\] (may be `+inf`).
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }
}

/// A joint of the tree as it was described (before fixed joints are merged).
#[derive(Clone, Debug)]
pub(crate) struct RawJoint {
    pub name: String,
    /// `None`: fixed joint.
    pub kind: Option<JointType>,
    /// Index of the raw joint whose child link is this joint's parent link;
    /// `None` for the base link.
    pub parent: Option<usize>,
    pub parent_link: String,
    pub child_link: String,
    /// Joint origin in the parent link frame: x_parent = rot * x_joint + pos.
    pub rot: Matrix3<f64>,
    /// The roll-pitch-yaw `rot` was built from, when the model gave one (a
    /// URDF origin): written back as it was, so that exports round-trip
    /// bit for bit.
    pub origin_rpy: Option<[f64; 3]>,
    pub pos: Vector3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Inertial of the child link, in the child link frame.
    pub inertial: Inertial,
    pub limits: JointLimits,
    pub friction: JointFriction,
    pub drive: DriveTrain,
    /// Where `drive` came from.
    pub drive_source: DriveSource,
}

/// One moving body, in its internal frame (z = joint axis).
#[derive(Clone, Debug)]
pub(crate) struct Body {
    /// Parent body, `None` for the base.
    pub parent: Option<usize>,
    /// Joint placement in the parent's internal frame at q = 0.
    pub rot0: Matrix3<f64>,
    /// The structure of `rot0`, for the hot loops (MDH twists of 0 and
    /// +-90 degrees are permutations).
    pub rot0_kind: Rot0,
    pub pos0: Vector3<f64>,
    pub kind: JointType,
    pub mass: f64,
    /// First moment m c in the internal frame \[kg*m\].
    pub h: Vector3<f64>,
    /// Centre of mass in the internal frame \[m\].
    pub com: Vector3<f64>,
    /// Rotational inertia about the COM, internal axes.
    pub inertia_c: Matrix3<f64>,
    /// Rotational inertia about the internal origin.
    pub inertia_o: Matrix3<f64>,
    /// Rotation from the user's joint frame to the internal one:
    /// R_base_user = R_base_internal * user_rot.
    pub user_rot: Matrix3<f64>,
    /// Mass of the subtree this body carries (itself included) \[kg\]:
    /// configuration-independent, like the next two.
    pub subtree_mass: f64,
    /// For a revolute joint, the configuration-independent part of adding
    /// this subtree's composite inertia to the parent's (the parent's own
    /// inertia about its origin plus `M (|p|^2 1 - p p^T)`, `M` the subtree
    /// mass, `p = pos0`), as `(xx, xy, xz, yy, yz, zz)` in the parent's frame.
    pub crba_inertia0: [f64; 6],
    /// Likewise for the first moment: the parent's own `h` plus `M p`.
    pub crba_moment0: Vector3<f64>,
}

/// The structure of a joint's fixed rotation, detected once when the model
/// is built: MDH links with twists of 0 or +-90 degrees need no
/// multiplications for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rot0 {
    /// The identity.
    Identity,
    /// RotX(+90 deg): (x, y, z) -> (x, -z, y).
    XPos,
    /// RotX(-90 deg): (x, y, z) -> (x, z, -y).
    XNeg,
    /// Anything else (the full matrix is used).
    General,
}

impl Rot0 {
    /// Classifies a rotation matrix (entries within 1e-14 of the pattern).
    pub(crate) fn classify(r: &Matrix3<f64>) -> Self {
        let close = |m: Matrix3<f64>| (r - m).amax() < 1e-14;
        if close(Matrix3::identity()) {
            Rot0::Identity
        } else if close(Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)) {
            Rot0::XPos
        } else if close(Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)) {
            Rot0::XNeg
        } else {
            Rot0::General
        }
    }

    /// The exact matrix of a structured kind (`None` for General).
    pub(crate) fn exact(&self) -> Option<Matrix3<f64>> {
        match self {
            Rot0::Identity => Some(Matrix3::identity()),
            Rot0::XPos => Some(Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)),
            Rot0::XNeg => Some(Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)),
            Rot0::General => None,
        }
    }
}

/// A named frame rigidly attached to a body (or to the base).
#[derive(Clone, Debug)]
pub struct Frame {
    /// Frame name: a joint name for the joint frames, a link name otherwise.
    pub name: String,
    /// Body it moves with (index of a moving joint), `None` for the base.
    pub(crate) body: Option<usize>,
    /// Placement in the body's internal frame.
    pub(crate) rot: Matrix3<f64>,
    pub(crate) pos: Vector3<f64>,
}

impl Frame {
    /// Index of the moving joint this frame moves with (`None`: the base).
    pub fn joint(&self) -> Option<usize> {
        self.body
    }
}

/// One joint of a modified-DH table (Craig):
/// `T(i-1 -> i) = RotX(alpha) TransX(a) RotZ(theta + theta_offset) TransZ(d)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MdhJoint {
    /// Joint name.
    pub name: String,
    /// Link twist alpha_{i-1} \[rad\].
    pub alpha: f64,
    /// Link length a_{i-1} \[m\].
    pub a: f64,
    /// Link offset d_i \[m\].
    pub d: f64,
    /// Constant added to the joint angle \[rad\].
    #[serde(default)]
    pub theta_offset: f64,
    /// `"revolute"` (default) or `"prismatic"` (then q adds to d).
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub joint_type: Option<String>,
}

/// An electrical motor type as listed in a model file (its use is the
/// motor crate's business; zfd-core only carries it).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// Pole pairs.
    pub pole_pairs: u32,
    /// Stator resistance \[ohm\].
    pub rs: f64,
    /// d-axis inductance \[H\].
    pub ld: f64,
    /// q-axis inductance \[H\].
    pub lq: f64,
    /// Permanent-magnet flux linkage (amplitude-invariant) \[Wb\].
    pub flux_linkage: f64,
    /// Rated current \[A\].
    pub rated_current: f64,
    /// Maximum current \[A\].
    pub max_current: f64,
    /// DC bus voltage \[V\].
    pub dc_bus_voltage: f64,
    /// Viscous loss of the rotor \[N*m*s/rad\] (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous_damping: Option<f64>,
}

/// The immutable robot model. Build it with [`Robot::from_mdh`],
/// [`Robot::from_urdf_str`], [`Robot::from_urdf_file`],
/// [`Robot::from_json_str`], [`Robot::from_json_file`] or
/// [`Robot::paper_arm`]; algorithms take it by reference together with a
/// [`Workspace`](crate::Workspace).
#[derive(Clone, Debug)]
pub struct Robot {
    pub(crate) name: String,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) base_link: String,
    pub(crate) raw: Vec<RawJoint>,
    pub(crate) bodies: Vec<Body>,
    pub(crate) joint_names: Vec<String>,
    pub(crate) limits: Vec<JointLimits>,
    pub(crate) friction: Vec<JointFriction>,
    pub(crate) drive: Vec<DriveTrain>,
    pub(crate) drive_source: Vec<DriveSource>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) motors: BTreeMap<String, MotorSpec>,
    pub(crate) encoder_counts_per_rev: Option<u64>,
    pub(crate) control_rate_hz: Option<f64>,
    /// The friction's thermal drift, if the model file gives it.
    pub(crate) friction_thermal: Option<FrictionThermal>,
    /// The MDH table, when the model was built from one (for export).
    pub(crate) mdh: Option<Vec<MdhJoint>>,
    /// A serial chain of revolute joints only (see `revolute_chain`),
    /// decided once: the unrolled kernels dispatch on it.
    pub(crate) is_revolute_chain: bool,
    /// What the loader accepted with a remark (see [`Robot::warnings`]).
    pub(crate) warnings: Vec<ModelWarning>,
}

/// Everything an MDH-built robot has besides its table.
#[derive(Clone, Debug, Default)]
pub struct MdhExtras {
    /// Link limits, one per joint (default: none).
    pub limits: Option<Vec<JointLimits>>,
    /// Joint friction, one per joint (default: none).
    pub friction: Option<Vec<JointFriction>>,
    /// Drive trains, one per joint (default: r = 1, Jm = 0).
    pub drive: Option<Vec<DriveTrain>>,
    /// Motor types by name.
    pub motors: BTreeMap<String, MotorSpec>,
    /// Motor encoder resolution \[counts per motor revolution\].
    pub encoder_counts_per_rev: Option<u64>,
    /// Control rate \[Hz\].
    pub control_rate_hz: Option<f64>,
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<()> {
    if expected != found {
        return Err(ModelError::DofMismatch {
            what,
            expected,
            found,
        });
    }
    Ok(())
}

fn finite_param(what: &'static str, name: &str, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFiniteParameter {
            what,
            name: name.to_string(),
        })
    }
}

/// URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
pub(crate) fn rpy_to_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

impl Robot {
    /// Builds a serial arm from a modified-DH table (Craig) and the link
    /// inertials (link i in frame i).
    pub fn from_mdh(
        name: &str,
        table: &[MdhJoint],
        links: &[Inertial],
        gravity: [f64; 3],
        extras: MdhExtras,
    ) -> Result<Self> {
        Self::from_mdh_locked(name, table, links, gravity, extras, &[])
    }

    /// [`Robot::from_mdh`] with the named joints locked at the given
    /// positions \[rad or m\] before the [`MAX_DOF`] limit is checked (see
    /// [`Robot::with_locked_joints`]; a locked model has no MDH table).
    pub fn from_mdh_locked(
        name: &str,
        table: &[MdhJoint],
        links: &[Inertial],
        gravity: [f64; 3],
        extras: MdhExtras,
        locked: &[(&str, f64)],
    ) -> Result<Self> {
        let n = table.len();
        check_len("links", n, links.len())?;
        if let Some(l) = &extras.limits {
            check_len("limits", n, l.len())?;
        }
        if let Some(f) = &extras.friction {
            check_len("friction", n, f.len())?;
        }
        if let Some(d) = &extras.drive {
            check_len("drive", n, d.len())?;
        }
        let mut raw = Vec::with_capacity(n);
        for (i, jt) in table.iter().enumerate() {
            finite_param(
                "MDH parameters",
                &jt.name,
                &[jt.alpha, jt.a, jt.d, jt.theta_offset],
            )?;
            let kind = match jt.joint_type.as_deref() {
                None | Some("revolute") => JointType::Revolute,
                Some("prismatic") => JointType::Prismatic,
                Some(other) => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: jt.name.clone(),
                        kind: other.to_string(),
                    })
                }
            };
            let (sa, ca) = jt.alpha.sin_cos();
            let rot =
                rpy_to_matrix([jt.alpha, 0.0, 0.0]) * rpy_to_matrix([0.0, 0.0, jt.theta_offset]);
            raw.push(RawJoint {
                name: jt.name.clone(),
                kind: Some(kind),
                parent: i.checked_sub(1),
                parent_link: if i == 0 {
                    "base_link".into()
                } else {
                    format!("link{i}")
                },
                child_link: format!("link{}", i + 1),
                rot,
                origin_rpy: None,
                pos: Vector3::new(jt.a, -jt.d * sa, jt.d * ca),
                axis: Vector3::z(),
                inertial: links[i],
                limits: extras
                    .limits
                    .as_ref()
                    .map_or_else(JointLimits::default, |l| l[i]),
                friction: extras
                    .friction
                    .as_ref()
                    .map_or_else(JointFriction::default, |f| f[i]),
                drive: extras
                    .drive
                    .as_ref()
                    .map_or_else(DriveTrain::default, |d| d[i].clone()),
                drive_source: if extras.drive.is_some() {
                    DriveSource::Model
                } else {
                    DriveSource::Placeholder
                },
            });
        }
        if !locked.is_empty() {
            crate::lock::lock_raw(&mut raw, locked)?;
        }
        Self::from_raw(
            name.to_string(),
            "base_link".into(),
            Vector3::from(gravity),
            raw,
            extras.motors,
            extras.encoder_counts_per_rev,
            extras.control_rate_hz,
            locked.is_empty().then(|| table.to_vec()),
        )
    }

    /// A reduced model: the named joints are locked at the given positions
    /// \[rad or m\] and their child bodies merged into their parents (as one
    /// does with a gripper's fingers). Friction and drive data of the locked
    /// joints are dropped.
    pub fn with_locked_joints(&self, locked: &[(&str, f64)]) -> Result<Self> {
        let mut raw = self.raw.clone();
        crate::lock::lock_raw(&mut raw, locked)?;
        let mut r = Self::from_raw(
            self.name.clone(),
            self.base_link.clone(),
            self.gravity,
            raw,
            self.motors.clone(),
            self.encoder_counts_per_rev,
            self.control_rate_hz,
            None,
        )?;
        r.keep_loader_warnings(&self.warnings);
        r.friction_thermal = self.friction_thermal;
        Ok(r)
    }

    /// Keeps the loader's warnings of `from` (the inertial ones are
    /// recomputed by `from_raw` for the new bodies).
    pub(crate) fn keep_loader_warnings(&mut self, from: &[ModelWarning]) {
        let inertial = core::mem::take(&mut self.warnings);
        self.warnings = from.iter().filter(|w| !w.is_inertial()).cloned().collect();
        self.warnings.extend(inertial);
    }

    /// What the loader accepted with a remark: inertias within the rounding
    /// tolerance, transmissions not read, negative reductions, mimic joints
    /// locked with their master. Empty for a clean model.
    pub fn warnings(&self) -> &[ModelWarning] {
        &self.warnings
    }

    /// The same robot under another gravity vector \[m/s^2, base frame\].
    pub fn with_gravity(&self, gravity: [f64; 3]) -> Result<Self> {
        finite_param("gravity", &self.name, &gravity)?;
        let mut r = self.clone();
        r.gravity = Vector3::from(gravity);
        Ok(r)
    }

    /// The same robot with other joint friction (one per joint).
    pub fn with_friction(&self, friction: &[JointFriction]) -> Result<Self> {
        check_len("friction", self.dof(), friction.len())?;
        for (f, n) in friction.iter().zip(&self.joint_names) {
            f.validate(n)?;
        }
        let mut r = self.clone();
        r.friction = friction.to_vec();
        for (k, rj) in r.raw.iter_mut().filter(|rj| rj.kind.is_some()).enumerate() {
            rj.friction = friction[k];
        }
        Ok(r)
    }

    /// The same robot with other drive trains (one per joint), marked as
    /// the model's own ([`DriveSource::Model`]).
    pub fn with_drive(&self, drive: &[DriveTrain]) -> Result<Self> {
        self.with_drive_from(drive, DriveSource::Model)
    }

    /// The same robot with other drive trains (one per joint) from `source`.
    pub fn with_drive_from(&self, drive: &[DriveTrain], source: DriveSource) -> Result<Self> {
        check_len("drive", self.dof(), drive.len())?;
        for (d, n) in drive.iter().zip(&self.joint_names) {
            d.validate(n)?;
        }
        let mut r = self.clone();
        r.drive = drive.to_vec();
        r.drive_source = vec![source; drive.len()];
        for (k, rj) in r.raw.iter_mut().filter(|rj| rj.kind.is_some()).enumerate() {
            rj.drive = drive[k].clone();
            rj.drive_source = source;
        }
        Ok(r)
    }

    /// The same robot with every link mass, first moment and inertia scaled
    /// by `factor` (> 0): a model-mismatch knob.
    pub fn with_scaled_inertials(&self, factor: f64) -> Result<Self> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(ModelError::InvalidParameter {
                what: "mass scale",
                name: self.name.clone(),
                value: factor,
                reason: "must be positive and finite",
            });
        }
        let mut raw = self.raw.clone();
        for rj in raw.iter_mut() {
            rj.inertial.mass *= factor;
            rj.inertial.inertia *= factor;
        }
        self.with_raw_inertials(raw)
    }

    /// The same robot carrying `payload` at its flange: the payload's
    /// mass, centre of mass and inertia (in the flange frame, the last
    /// moving joint's child link; see [`Payload`]) combined with that
    /// link's by the parallel-axis theorem. A payload of 0 kg gives the
    /// robot unchanged (bit for bit).
    pub fn with_payload(&self, payload: &Payload) -> Result<Self> {
        payload.validate()?;
        if payload.is_none() {
            return Ok(self.clone());
        }
        let mut raw = self.raw.clone();
        let Some(last) = raw.iter_mut().filter(|rj| rj.kind.is_some()).last() else {
            return Err(ModelError::UnsupportedDof {
                found: 0,
                max: MAX_DOF,
            });
        };
        last.inertial = last.inertial.combined(&payload.inertial());
        self.with_raw_inertials(raw)
    }

    /// The robot rebuilt with other inertials in `raw` (the rest, the MDH
    /// table and the loader's warnings kept).
    fn with_raw_inertials(&self, raw: Vec<RawJoint>) -> Result<Self> {
        let mut r = self.rebuilt(raw, self.motors.clone(), self.encoder_counts_per_rev)?;
        r.keep_loader_warnings(&self.warnings);
        Ok(r)
    }

    /// A serial chain (body `i`'s parent is `i - 1`) of revolute joints
    /// only: the structure the unrolled kernels exploit.
    #[inline]
    pub(crate) fn revolute_chain(&self) -> bool {
        self.is_revolute_chain
    }

    /// Number of moving joints.
    #[inline]
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The joints of the description, fixed ones included, as (parent
    /// link, child link), in the order [`Robot::to_urdf`] writes them: the
    /// tree of a transform tree (`/tf`) that matches the URDF.
    pub fn link_pairs(&self) -> impl Iterator<Item = (&str, &str)> + '_ {
        self.raw
            .iter()
            .map(|r| (r.parent_link.as_str(), r.child_link.as_str()))
    }

    /// Name of the base link (the root of [`Robot::link_pairs`]).
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// Names of the moving joints, in model order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Index of a moving joint by name.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joint_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| ModelError::UnknownJoint(name.to_string()))
    }

    /// Gravity in the base frame \[m/s^2\].
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity.into()
    }

    /// Joint limits, one per joint.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Joint friction (the model's), one per joint.
    pub fn friction(&self) -> &[JointFriction] {
        &self.friction
    }

    /// Drive trains, one per joint.
    pub fn drive(&self) -> &[DriveTrain] {
        &self.drive
    }

    /// Where each joint's drive data came from.
    pub fn drive_source(&self) -> &[DriveSource] {
        &self.drive_source
    }

    /// Motor types by name, as the model file lists them.
    pub fn motors(&self) -> &BTreeMap<String, MotorSpec> {
        &self.motors
    }

    /// Motor encoder resolution \[counts per motor revolution\], if given.
    pub fn encoder_counts_per_rev(&self) -> Option<u64> {
        self.encoder_counts_per_rev
    }

    /// Control rate of the model file \[Hz\], if given.
    pub fn control_rate_hz(&self) -> Option<f64> {
        self.control_rate_hz
    }

    /// The friction's thermal drift of the model file (`friction.thermal`),
    /// if given: what a plant with temperature does (the compensator does
    /// not use it).
    pub fn friction_thermal(&self) -> Option<FrictionThermal> {
        self.friction_thermal
    }

    /// The same robot with the friction's thermal drift `thermal` (`None`:
    /// none), checked.
    pub fn with_friction_thermal(&self, thermal: Option<FrictionThermal>) -> Result<Self> {
        if let Some(t) = &thermal {
            t.validate()?;
        }
        let mut r = self.clone();
        r.friction_thermal = thermal;
        Ok(r)
    }

    /// The joint type of each moving joint.
    pub fn joint_types(&self) -> Vec<JointType> {
        self.bodies.iter().map(|b| b.kind).collect()
    }

    /// Parent joint of each moving joint (`None`: attached to the base).
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.bodies.iter().map(|b| b.parent).collect()
    }

    /// The named frames: index `i < dof` is joint `i`'s frame; then the
    /// links (the base link and every link merged by a fixed joint).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Index of a frame by name (a joint name or a link name).
    pub fn frame_index(&self, name: &str) -> Result<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| ModelError::UnknownJoint(name.to_string()))
    }

    /// The MDH table the model was built from, if it was.
    pub fn mdh(&self) -> Option<&[MdhJoint]> {
        self.mdh.as_deref()
    }

    /// Inertial of each moving body (links merged by fixed joints included),
    /// expressed in the joint's frame.
    pub fn body_inertials(&self) -> Vec<Inertial> {
        self.bodies
            .iter()
            .map(|b| {
                Inertial {
                    mass: b.mass,
                    com: b.com,
                    inertia: b.inertia_c,
                }
                .transformed(&b.user_rot.transpose(), &Vector3::zeros())
            })
            .collect()
    }

    /// Total moving mass \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Reflected rotor inertia `Jm r^2` of each joint \[kg*m^2\].
    pub fn armature(&self) -> Vec<f64> {
        self.drive
            .iter()
            .map(DriveTrain::reflected_inertia)
            .collect()
    }
}
