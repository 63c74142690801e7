//! The one error type of `zfd-core`.

use crate::prelude::*;

/// Everything that can go wrong in `zfd-core`: bad model files, bad
/// parameters, bad input vectors.
///
/// Variants carry the numbers that make the message useful. Algorithms on a
/// valid [`Robot`](crate::Robot) only ever return [`ModelError::DofMismatch`]
/// or [`ModelError::NonFinite`] (input checks), or
/// [`ModelError::SingularMassMatrix`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A vector or table had the wrong number of entries.
    #[error("{what}: expected {expected} values, found {found}")]
    DofMismatch {
        /// Which input (e.g. `"q"`, `"links"`).
        what: &'static str,
        /// The robot's number of joints (or the expected length).
        expected: usize,
        /// What was given.
        found: usize,
    },
    /// An input contained NaN or an infinite value.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first bad entry.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A model parameter was NaN or infinite.
    #[error("{what} of {name} is not finite")]
    NonFiniteParameter {
        /// Which parameter.
        what: &'static str,
        /// The joint or link it belongs to.
        name: String,
    },
    /// A link had a negative mass.
    #[error("link {link}: mass {mass} kg is negative")]
    NegativeMass {
        /// Link name.
        link: String,
        /// The mass given.
        mass: f64,
    },
    /// A link's inertia tensor (about its centre of mass) is not positive
    /// semi-definite, beyond the rounding tolerance.
    #[error("link {link}: inertia tensor is not positive semi-definite (smallest principal moment {min_eigenvalue:e} kg*m^2, beyond the rounding tolerance)")]
    InertiaNotPositiveDefinite {
        /// Link name.
        link: String,
        /// Smallest eigenvalue of the tensor.
        min_eigenvalue: f64,
    },
    /// A link's principal moments of inertia violate the triangle inequality
    /// (no real mass distribution has them).
    #[error("link {link}: principal moments {moments:?} kg*m^2 violate the triangle inequality I1 + I2 >= I3 beyond the rounding tolerance (no mass distribution has them)")]
    InertiaTriangleInequality {
        /// Link name.
        link: String,
        /// The principal moments, ascending.
        moments: [f64; 3],
    },
    /// A payload refused ([`Robot::with_payload`](crate::Robot::with_payload)).
    #[error(transparent)]
    Payload(#[from] crate::payload::PayloadError),
    /// A parameter was outside its valid range (a non-positive gear ratio,
    /// a negative friction coefficient, an inverted limit, ...).
    #[error("{what} of {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Joint or link name.
        name: String,
        /// The value given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The model has no moving joint, or more than [`MAX_DOF`](crate::MAX_DOF).
    #[error("a model must have 1 to {max} moving joints, this one has {found}")]
    UnsupportedDof {
        /// Joints found.
        found: usize,
        /// Upper limit supported.
        max: usize,
    },
    /// A URDF is larger than [`MAX_URDF_BYTES`](crate::MAX_URDF_BYTES).
    #[error("URDF: {bytes} bytes is larger than the limit of {limit} bytes")]
    UrdfTooLarge {
        /// Size of the text given.
        bytes: usize,
        /// The limit.
        limit: usize,
    },
    /// A URDF is not well-formed XML (or hits one of the XML reader's
    /// limits: nodes, entity expansion).
    #[error("URDF line {line}, column {column}: {message}")]
    UrdfXml {
        /// 1-based line of the fault.
        line: u32,
        /// 1-based column.
        column: u32,
        /// What the XML reader said.
        message: String,
    },
    /// A URDF nests elements deeper than [`MAX_URDF_DEPTH`](crate::MAX_URDF_DEPTH).
    #[error("URDF line {line}: elements nested more than {limit} deep")]
    UrdfTooDeep {
        /// Line of the first element past the limit.
        line: u32,
        /// The limit.
        limit: usize,
    },
    /// A URDF element is missing something or holds a bad value.
    #[error("URDF line {line}, {element}: {message}")]
    UrdfInvalid {
        /// The element, with the link or joint it belongs to
        /// (e.g. `joint "j2" <limit>`).
        element: String,
        /// 1-based line of the element.
        line: u32,
        /// What is wrong (the attribute, the value given, what it must be).
        message: String,
    },
    /// A mimic joint whose master moves: zfd does not model the constraint.
    #[error("URDF line {line}: joint {joint:?} mimics joint {master:?}, which zfd does not model; lock {master:?} (its follower is then locked at multiplier * value + offset) or remove the <mimic> element")]
    MimicJoint {
        /// The mimicking joint.
        joint: String,
        /// The joint it follows.
        master: String,
        /// Line of its `<mimic>` element.
        line: u32,
    },
    /// A `<transmission>` zfd cannot read (an unknown joint, a zero or
    /// conflicting reduction).
    #[error("URDF line {line}, transmission {transmission:?}: {message}")]
    Transmission {
        /// Transmission name.
        transmission: String,
        /// Line of the `<transmission>` element.
        line: u32,
        /// What is wrong.
        message: String,
    },
    /// A URDF joint names a link that does not exist.
    #[error("URDF line {line}, joint {joint:?}: {role} link {link:?} does not exist")]
    MissingLink {
        /// Joint name.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link name.
        link: String,
        /// Line of the joint.
        line: u32,
    },
    /// The URDF's links do not form a tree (a cycle, two parents, or no single root).
    #[error("URDF kinematic structure is not a tree: {0}")]
    NotATree(String),
    /// A joint type zfd does not model.
    #[error("joint {joint}: type {kind} is not supported (only revolute, continuous, prismatic and fixed)")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// URDF type name.
        kind: String,
    },
    /// A joint axis of zero length.
    #[error("joint {joint}: axis has zero length")]
    ZeroAxis {
        /// Joint name.
        joint: String,
    },
    /// A joint named (to lock it, or as a frame) that the model does not have.
    #[error("no joint named {0:?}")]
    UnknownJoint(String),
    /// A joint to lock that the model does not have (or that is fixed).
    #[error("cannot lock joint {joint:?}: the model has no moving joint of that name (its moving joints: {known})")]
    UnknownLock {
        /// The name given.
        joint: String,
        /// A few of the model's moving joints (a capped list).
        known: String,
    },
    /// A JSON model file could not be read or parsed (unknown fields included).
    #[error("model file: {0}")]
    Json(String),
    /// A drives file (`--drives FILE`) was refused: an unknown joint or
    /// motor, a bad value; the message names it.
    #[error("drives file: {0}")]
    DrivesFile(String),
    /// A joint has no motor (or names a motor the model does not list):
    /// the loop cannot drive it.
    #[error("joint {joint} has no motor{detail} (its drive: {drive_source}, r = {gear_ratio}): give its drive data with --drives FILE, or size one with --drives auto (docs/drives.md)")]
    NoMotor {
        /// Joint name.
        joint: String,
        /// `""`, or what is wrong with the motor named.
        detail: String,
        /// Where the joint's drive came from ([`DriveSource::name`](crate::DriveSource::name)).
        drive_source: &'static str,
        /// Its gear ratio.
        gear_ratio: f64,
    },
    /// A placeholder drive (r = 1, no rotor: nothing gave one) whose motor
    /// cannot hold the arm.
    #[error("joint {joint}: its drive is a placeholder (r = {gear_ratio}, nothing gave one) whose motor gives at most {peak_torque:.3} N*m, less than the arm's gravity load of up to {gravity_bound:.2} N*m over its range: give its drive data with --drives FILE, or --drives auto (docs/drives.md)")]
    PlaceholderDrive {
        /// Joint name.
        joint: String,
        /// Its gear ratio.
        gear_ratio: f64,
        /// Joint-side torque at the motor's maximum current \[N*m\].
        peak_torque: f64,
        /// Bound of its gravity torque over the range \[N*m\].
        gravity_bound: f64,
    },
    /// `--drives auto` could not size a joint's drive (the message says why).
    #[error("auto drive sizing: {0}")]
    AutoDrive(String),
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        message: String,
    },
    /// A frame index past the model's frames.
    #[error("frame {index} does not exist (the model has {count} frames)")]
    UnknownFrame {
        /// Requested index.
        index: usize,
        /// Frames available.
        count: usize,
    },
    /// The mass matrix could not be factorised (a massless chain end).
    #[error("mass matrix is not positive definite: forward dynamics is undefined")]
    SingularMassMatrix,
}

/// Result alias of `zfd-core`.
pub type Result<T, E = ModelError> = core::result::Result<T, E>;

/// A name cut for a message: at most 60 characters.
pub(crate) fn short(name: &str) -> String {
    cut(name, 60)
}

/// `s` cut at `max` characters.
pub(crate) fn cut(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    let head: String = s.chars().take(max).collect();
    format!("{head}...")
}

/// A name that is not one of the names a setting takes (a mode, a
/// scenario, a drive mode): what was given, and every name it could be.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {name:?} (one of: {})", .known.join(", "))]
pub struct UnknownName {
    /// What the name was for (`"mode"`).
    pub what: &'static str,
    /// The name given.
    pub name: String,
    /// The names it takes.
    pub known: &'static [&'static str],
}

impl UnknownName {
    /// `name`, not among `known`, for `what`.
    pub fn new(what: &'static str, name: &str, known: &'static [&'static str]) -> Self {
        Self {
            what,
            name: name.to_string(),
            known,
        }
    }
}
