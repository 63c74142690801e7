//! Locking joints on a model's raw tree (before its bodies are built, so
//! before the joint-count limit), and the capped name lists of messages.

use crate::prelude::*;
use nalgebra::Rotation3;

use crate::error::{ModelError, Result};
use crate::model::{JointType, RawJoint};

/// A list of names for a message, capped: `"a, b, c and 47 more"`.
pub(crate) fn capped_list<S: AsRef<str>>(names: &[S], shown: usize) -> String {
    let mut out: Vec<String> = names
        .iter()
        .take(shown)
        .map(|n| crate::error::short(n.as_ref()))
        .collect();
    if names.len() > shown {
        out.push(format!("{} more", names.len() - shown));
        let last = out.pop().unwrap_or_default();
        return format!("{} and {last}", out.join(", "));
    }
    out.join(", ")
}

/// Locks the named moving joints of a raw tree at the given positions
/// \[rad or m\]: each becomes a fixed joint whose origin carries the
/// joint's motion at that value. Unknown (or fixed) names are an error
/// listing a few moving joints.
pub(crate) fn lock_raw(raw: &mut [RawJoint], locked: &[(&str, f64)]) -> Result<()> {
    for &(name, value) in locked {
        if !value.is_finite() {
            return Err(ModelError::NonFiniteParameter {
                what: "locked joint value",
                name: name.to_string(),
            });
        }
        let Some(rj) = raw.iter_mut().find(|r| r.name == name && r.kind.is_some()) else {
            return Err(unknown_lock(raw, name));
        };
        let n = rj.axis.norm();
        if n < 1e-12 {
            return Err(ModelError::ZeroAxis {
                joint: rj.name.clone(),
            });
        }
        let axis = rj.axis / n;
        match rj.kind {
            Some(JointType::Revolute) => {
                let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), value);
                rj.rot *= r.matrix();
                rj.origin_rpy = None;
            }
            Some(JointType::Prismatic) => rj.pos += rj.rot * axis * value,
            None => {}
        }
        rj.kind = None;
    }
    Ok(())
}

/// The error for locking `name`, which is not a moving joint of `raw`.
pub(crate) fn unknown_lock(raw: &[RawJoint], name: &str) -> ModelError {
    let moving: Vec<&str> = raw
        .iter()
        .filter(|r| r.kind.is_some())
        .map(|r| r.name.as_str())
        .collect();
    ModelError::UnknownLock {
        joint: crate::error::short(name),
        known: capped_list(&moving, 5),
    }
}
