//! What a loader accepted but a user should know: warnings are data
//! ([`Robot::warnings`](crate::Robot::warnings)), never prints; the CLI
//! prints each as one `zfd: warning: ...` line.

use crate::prelude::*;
use core::fmt;

/// One thing a model loader accepted with a remark.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ModelWarning {
    /// A link's principal moments break positive semi-definiteness or the
    /// triangle inequality by no more than
    /// [`INERTIA_REL_TOL`](crate::INERTIA_REL_TOL) of the largest moment
    /// plus [`INERTIA_ABS_TOL_M2`](crate::INERTIA_ABS_TOL_M2) times the mass:
    /// rounding of the printed values, accepted as given.
    InertiaRounding {
        /// Link name.
        link: String,
        /// Principal moments, ascending \[kg*m^2\].
        moments: [f64; 3],
        /// `max(-I1, I3 - I1 - I2)` \[kg*m^2\]: how far the moments are off.
        excess: f64,
    },
    /// A `<mechanicalReduction>` is negative: a reversed motor direction
    /// (ROS allows it); its magnitude is taken as the gear ratio.
    NegativeReduction {
        /// Transmission name.
        transmission: String,
        /// The joint it drives.
        joint: String,
        /// The value given.
        value: f64,
    },
    /// A `<transmission>` that is not a simple one-joint transmission
    /// (a differential, a four-bar, a gripper): not read; its joints keep
    /// whatever drive data they have otherwise.
    TransmissionIgnored {
        /// Transmission name.
        transmission: String,
        /// Its type as the file gives it (`"?"` if none).
        kind: String,
        /// Line of the `<transmission>` element.
        line: u32,
    },
    /// A simple transmission naming a joint the URDF does not have (a model
    /// cut from a larger one keeps them): not read.
    TransmissionUnknownJoint {
        /// Transmission name.
        transmission: String,
        /// The joint it names.
        joint: String,
        /// Line of the `<transmission>` element.
        line: u32,
    },
    /// A mimic joint locked because its master is: at
    /// `multiplier * master + offset`.
    MimicLocked {
        /// The mimicking joint.
        joint: String,
        /// Its master.
        master: String,
        /// The position it was locked at \[rad or m\].
        value: f64,
    },
    /// A namespace prefix used but not declared (`<drake:gear_ratio>`
    /// without `xmlns:drake`): urdfdom does not check, so zfd reads the file
    /// as if it were declared.
    UndeclaredNamespace {
        /// The prefix.
        prefix: String,
    },
    /// More warnings than a load keeps (50): how many were left out.
    More {
        /// Warnings not kept.
        count: usize,
    },
}

impl ModelWarning {
    /// Whether the warning is about an inertial (recomputed whenever the
    /// model's bodies are rebuilt).
    pub(crate) fn is_inertial(&self) -> bool {
        matches!(self, ModelWarning::InertiaRounding { .. })
    }
}

impl fmt::Display for ModelWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelWarning::InertiaRounding {
                link,
                moments,
                excess,
            } => write!(
                f,
                "link {link}: principal moments [{:e}, {:e}, {:e}] kg*m^2 are off a physical \
                 inertia by {excess:e} kg*m^2, within the rounding tolerance: accepted as given",
                moments[0], moments[1], moments[2]
            ),
            ModelWarning::NegativeReduction {
                transmission,
                joint,
                value,
            } => write!(
                f,
                "transmission {transmission}: mechanical reduction {value} of joint {joint} is \
                 negative (a reversed motor); gear ratio {} taken",
                value.abs()
            ),
            ModelWarning::TransmissionIgnored {
                transmission,
                kind,
                line,
            } => write!(
                f,
                "URDF line {line}: transmission {transmission} of type {kind} is not a simple \
                 one-joint transmission: not read"
            ),
            ModelWarning::TransmissionUnknownJoint {
                transmission,
                joint,
                line,
            } => write!(
                f,
                "URDF line {line}: transmission {transmission} names joint {joint}, which the URDF \
                 does not have: not read"
            ),
            ModelWarning::MimicLocked {
                joint,
                master,
                value,
            } => write!(
                f,
                "joint {joint} mimics the locked joint {master}: locked too, at {value}"
            ),
            ModelWarning::UndeclaredNamespace { prefix } => write!(
                f,
                "namespace prefix {prefix} is used but not declared (xmlns:{prefix}): read as \
                 if it were"
            ),
            ModelWarning::More { count } => write!(f, "and {count} more warnings"),
        }
    }
}
