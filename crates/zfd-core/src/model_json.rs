//! The tree form of a JSON model file: the kinematic tree of any robot (a
//! URDF-built one, or an MDH arm with locked joints) as joints with their
//! parent and child links, origins, axes and the child links' inertials.
//!
//! The limits, friction, drive and motor sections are those of the MDH
//! form ([`ModelFile`]): one entry per *moving* joint, in the order of
//! `tree.joints` (fixed joints skipped).
//!
//! Written by [`Robot::to_model_file`] and read by [`ModelFile::to_robot`]
//! bit for bit: every number is written in the shortest form that reads
//! back to the same `f64`, an origin rotation is written as the URDF's
//! roll-pitch-yaw when the model has it and as the exact row-major matrix
//! otherwise, and an inertia tensor as its six entries when it is exactly
//! symmetric and as the full matrix otherwise (a URDF inertial rotated into
//! its link frame can be asymmetric in the last bit).

use crate::prelude::*;
use alloc::collections::BTreeMap;

use nalgebra::{Matrix3, Vector3};

use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::friction::JointFriction;
use crate::inertial::Inertial;
use crate::io::ModelFile;
use crate::model::{rpy_to_matrix, JointLimits, JointType, RawJoint, Robot};

/// A kinematic tree in a model file (the `tree` section).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeSpec {
    /// The root link (fixed to the world; it carries no inertial).
    pub base_link: String,
    /// The joints, each after the joint whose child is its parent link.
    pub joints: Vec<TreeJoint>,
}

/// One joint of a [`TreeSpec`] and the inertial of its child link.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeJoint {
    /// Joint name.
    pub name: String,
    /// `"revolute"` (`"continuous"` is read as revolute), `"prismatic"` or
    /// `"fixed"`.
    #[serde(rename = "type")]
    pub joint_type: String,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// The joint frame in the parent link frame:
    /// `x_parent = R x_joint + xyz`.
    pub origin: OriginSpec,
    /// Joint axis in the joint frame (any length > 0; moving joints only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// Inertial of the child link in the joint (child link) frame; none: a
    /// massless link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertial: Option<TreeInertial>,
}

/// A joint origin: a translation and a rotation given either as URDF
/// roll-pitch-yaw (`R = Rz(yaw) Ry(pitch) Rx(roll)`, rad) or as the
/// row-major matrix `rotation` (exactly one of the two; neither: identity).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OriginSpec {
    /// Translation \[m\].
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw \[rad\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpy: Option<[f64; 3]>,
    /// Rotation matrix, row-major (rows of `R`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// A link inertial: mass, centre of mass and the tensor about the COM,
/// all in the link frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeInertial {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass \[m\].
    pub com: [f64; 3],
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` or a row-major 3x3 matrix
    /// \[kg*m^2\], about the COM.
    pub inertia: InertiaSpec,
}

/// An inertia tensor as six entries or as a full matrix.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum InertiaSpec {
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` (the order of `links` in the MDH form).
    Entries([f64; 6]),
    /// Row-major 3x3 matrix.
    Matrix([[f64; 3]; 3]),
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

fn from_rows(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}

impl TreeInertial {
    fn from_inertial(i: &Inertial) -> Self {
        let m = &i.inertia;
        let inertia = if m == &m.transpose() {
            InertiaSpec::Entries(i.inertia_entries())
        } else {
            InertiaSpec::Matrix(rows(m))
        };
        Self {
            mass: i.mass,
            com: i.com.into(),
            inertia,
        }
    }

    fn to_inertial(&self) -> Inertial {
        match &self.inertia {
            InertiaSpec::Entries(e) => Inertial::new(self.mass, self.com, *e),
            InertiaSpec::Matrix(r) => Inertial {
                mass: self.mass,
                com: Vector3::from(self.com),
                inertia: from_rows(r),
            },
        }
    }
}

impl TreeSpec {
    /// The tree of `robot` (fixed and locked joints included).
    pub(crate) fn of(robot: &Robot) -> Self {
        let joints = robot
            .raw
            .iter()
            .map(|r| {
                let joint_type = match r.kind {
                    None => "fixed",
                    Some(JointType::Revolute) => "revolute",
                    Some(JointType::Prismatic) => "prismatic",
                };
                let (rpy, rotation) = match r.origin_rpy {
                    Some(rpy) => (Some(rpy), None),
                    None if r.rot == Matrix3::identity() => (None, None),
                    None => (None, Some(rows(&r.rot))),
                };
                let i = &r.inertial;
                let massless =
                    i.mass == 0.0 && i.com == Vector3::zeros() && i.inertia.amax() == 0.0;
                TreeJoint {
                    name: r.name.clone(),
                    joint_type: joint_type.into(),
                    parent: r.parent_link.clone(),
                    child: r.child_link.clone(),
                    origin: OriginSpec {
                        xyz: r.pos.into(),
                        rpy,
                        rotation,
                    },
                    axis: r.kind.map(|_| r.axis.into()),
                    inertial: (!massless).then(|| TreeInertial::from_inertial(i)),
                }
            })
            .collect();
        Self {
            base_link: robot.base_link.clone(),
            joints,
        }
    }

    /// The raw joints of the tree, every moving one with the model file's
    /// limits, friction and drive (in moving-joint order), sources `Model`
    /// unless the file marks a joint's drive as a placeholder.
    pub(crate) fn raw_joints(
        &self,
        limits: Option<&[JointLimits]>,
        friction: Option<&[JointFriction]>,
        drive: Option<(&[DriveTrain], &[DriveSource])>,
    ) -> Result<Vec<RawJoint>> {
        let mut index_of_child: BTreeMap<&str, usize> = BTreeMap::new();
        let mut raw = Vec::with_capacity(self.joints.len());
        let mut k = 0usize;
        for (idx, j) in self.joints.iter().enumerate() {
            let kind = match j.joint_type.as_str() {
                "revolute" | "continuous" => Some(JointType::Revolute),
                "prismatic" => Some(JointType::Prismatic),
                "fixed" => None,
                other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: other.into(),
                    })
                }
            };
            let parent = if j.parent == self.base_link {
                None
            } else {
                Some(*index_of_child.get(j.parent.as_str()).ok_or_else(|| {
                    if self.joints.iter().any(|o| o.child == j.parent) {
                        ModelError::NotATree(format!(
                            "tree.joints: joint {} comes before the joint of its parent link {} (list every joint after its parent's)",
                            j.name, j.parent
                        ))
                    } else {
                        ModelError::Json(format!(
                            "tree.joints: joint {:?}: parent link {:?} does not exist",
                            j.name, j.parent
                        ))
                    }
                })?)
            };
            if j.child == self.base_link || index_of_child.insert(&j.child, idx).is_some() {
                return Err(ModelError::NotATree(format!(
                    "link {} has two parent joints",
                    j.child
                )));
            }
            let rot = match (&j.origin.rpy, &j.origin.rotation) {
                (Some(_), Some(_)) => {
                    return Err(ModelError::Json(format!(
                        "tree.joints: joint {}: give the origin's rpy or its rotation, not both",
                        j.name
                    )))
                }
                (Some(rpy), None) => rpy_to_matrix(*rpy),
                (None, Some(r)) => from_rows(r),
                (None, None) => Matrix3::identity(),
            };
            let axis = match (kind, j.axis) {
                (Some(_), None) => {
                    return Err(ModelError::Json(format!(
                        "tree.joints: moving joint {} has no axis",
                        j.name
                    )))
                }
                (_, a) => Vector3::from(a.unwrap_or([0.0, 0.0, 1.0])),
            };
            let (lim, fr, dr, src) = if kind.is_some() {
                let d = drive.map(|(d, s)| (d[k].clone(), s[k]));
                let out = (
                    limits.map_or_else(JointLimits::default, |l| l[k]),
                    friction.map_or_else(JointFriction::default, |f| f[k]),
                    d.as_ref().map_or_else(DriveTrain::default, |d| d.0.clone()),
                    d.map_or(DriveSource::Placeholder, |d| d.1),
                );
                k += 1;
                out
            } else {
                (
                    JointLimits::default(),
                    JointFriction::default(),
                    DriveTrain::default(),
                    DriveSource::Placeholder,
                )
            };
            raw.push(RawJoint {
                name: j.name.clone(),
                kind,
                parent,
                parent_link: j.parent.clone(),
                child_link: j.child.clone(),
                rot,
                origin_rpy: j.origin.rpy,
                pos: Vector3::from(j.origin.xyz),
                axis,
                inertial: j
                    .inertial
                    .as_ref()
                    .map_or_else(Inertial::zero, TreeInertial::to_inertial),
                limits: lim,
                friction: fr,
                drive: dr,
                drive_source: src,
            });
        }
        Ok(raw)
    }

    /// Number of moving joints.
    pub(crate) fn moving(&self) -> usize {
        self.joints
            .iter()
            .filter(|j| j.joint_type != "fixed")
            .count()
    }
}

impl ModelFile {
    /// Builds the robot of a tree-form model file.
    pub(crate) fn tree_to_robot(&self, tree: &TreeSpec) -> Result<Robot> {
        if !self.joints.is_empty() || !self.links.is_empty() {
            return Err(ModelError::Json(
                "a model file has an MDH table (joints, links) or a tree, not both".into(),
            ));
        }
        let n = tree.moving();
        let s = self.sections(n)?;
        let sources = s.drive_sources(n);
        let raw = tree.raw_joints(
            s.extras.limits.as_deref(),
            s.extras.friction.as_deref(),
            s.extras.drive.as_deref().map(|d| (d, sources.as_slice())),
        )?;
        Robot::from_raw(
            self.name.clone(),
            tree.base_link.clone(),
            Vector3::from(self.gravity),
            raw,
            s.extras.motors,
            s.extras.encoder_counts_per_rev,
            s.extras.control_rate_hz,
            None,
        )
    }
}
