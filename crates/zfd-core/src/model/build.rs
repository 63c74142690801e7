//! Building a [`Robot`] from its raw tree, in steps: validate every joint,
//! merge fixed joints into the body they hang from (normalising each moving
//! joint's axis to the internal z), precompute the configuration-independent
//! quantities of the bodies, and list the frames.

use crate::prelude::*;
use alloc::collections::{BTreeMap, BTreeSet};

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::{
    finite_param, Body, Frame, JointType, MdhJoint, MotorSpec, RawJoint, Robot, Rot0, MAX_DOF,
};
use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::friction::JointFriction;
use crate::inertial::Inertial;
use crate::model::JointLimits;
use crate::warning::ModelWarning;

impl Robot {
    /// Builds the model from its raw tree: validates, merges fixed joints,
    /// normalises every joint axis to internal z.
    pub(crate) fn from_raw(
        name: String,
        base_link: String,
        gravity: Vector3<f64>,
        raw: Vec<RawJoint>,
        motors: BTreeMap<String, MotorSpec>,
        encoder_counts_per_rev: Option<u64>,
        control_rate_hz: Option<f64>,
        mdh: Option<Vec<MdhJoint>>,
    ) -> Result<Self> {
        finite_param("gravity", &name, gravity.as_slice())?;
        let mut warnings: Vec<ModelWarning> = Vec::new();
        for (j, rj) in raw.iter().enumerate() {
            if let Some(w) = validate_joint(j, rj)? {
                warnings.push(w);
            }
        }
        let Merged {
            mut bodies,
            inertials,
            joint_names,
            limits,
            friction,
            drive,
            drive_source,
            joint_frames,
            link_frames,
        } = merge_fixed_joints(&base_link, &raw);
        let n = bodies.len();
        if n == 0 || n > MAX_DOF {
            return Err(ModelError::UnsupportedDof {
                found: n,
                max: MAX_DOF,
            });
        }
        precompute(&mut bodies, &inertials);
        let frames = frame_list(joint_frames, link_frames);
        let is_revolute_chain = bodies
            .iter()
            .enumerate()
            .all(|(i, b)| b.kind == JointType::Revolute && b.parent == i.checked_sub(1));
        Ok(Self {
            name,
            gravity,
            base_link,
            raw,
            bodies,
            joint_names,
            limits,
            friction,
            drive,
            drive_source,
            frames,
            motors,
            encoder_counts_per_rev,
            control_rate_hz,
            friction_thermal: None,
            mdh,
            is_revolute_chain,
            warnings,
        })
    }
}

/// Checks raw joint `j`: finite origin and axis, a valid inertial (its
/// remark, if any, is returned), its parent before it, and for a moving
/// joint its limits, friction, drive train and a non-zero axis.
fn validate_joint(j: usize, rj: &RawJoint) -> Result<Option<ModelWarning>> {
    finite_param("origin", &rj.name, rj.rot.as_slice())?;
    finite_param("origin", &rj.name, rj.pos.as_slice())?;
    finite_param("axis", &rj.name, rj.axis.as_slice())?;
    let warning = rj.inertial.check(&rj.child_link)?;
    if let Some(p) = rj.parent {
        if p >= j {
            return Err(ModelError::NotATree(format!(
                "joint {} comes before its parent",
                rj.name
            )));
        }
    }
    if rj.kind.is_none() {
        return Ok(warning);
    }
    let lim = rj.limits;
    if lim.lower.is_nan() || lim.upper.is_nan() || lim.lower > lim.upper {
        return Err(ModelError::InvalidParameter {
            what: "position limits",
            name: rj.name.clone(),
            value: lim.lower,
            reason: "lower must be <= upper",
        });
    }
    for (what, v) in [
        ("velocity limit", lim.velocity),
        ("effort limit", lim.effort),
    ] {
        if v.is_nan() || v < 0.0 {
            return Err(ModelError::InvalidParameter {
                what,
                name: rj.name.clone(),
                value: v,
                reason: "must be >= 0",
            });
        }
    }
    rj.friction.validate(&rj.name)?;
    rj.drive.validate(&rj.name)?;
    if rj.axis.norm() < 1e-12 {
        return Err(ModelError::ZeroAxis {
            joint: rj.name.clone(),
        });
    }
    Ok(warning)
}

/// The moving bodies of a validated raw tree and what goes with them, one
/// entry per moving joint (the bodies' mass properties not yet filled in).
struct Merged {
    bodies: Vec<Body>,
    /// Each body's inertial (its fixed children merged in), internal frame.
    inertials: Vec<Inertial>,
    joint_names: Vec<String>,
    limits: Vec<JointLimits>,
    friction: Vec<JointFriction>,
    drive: Vec<DriveTrain>,
    drive_source: Vec<DriveSource>,
    /// Joint `i`'s frame at index `i`.
    joint_frames: Vec<Frame>,
    /// The base link's frame, then every raw joint's child link frame.
    link_frames: Vec<Frame>,
}

/// Merges every fixed joint's child link into the body it hangs from (its
/// inertial and its link frame), and makes a body of every moving joint,
/// in its internal frame ([`moving_body`]). `raw` must have passed
/// [`validate_joint`].
fn merge_fixed_joints(base_link: &str, raw: &[RawJoint]) -> Merged {
    // Per raw joint: (body, rot, pos) of its child link frame relative to
    // the internal frame of the body it belongs to.
    let mut ctx: Vec<(Option<usize>, Matrix3<f64>, Vector3<f64>)> = Vec::with_capacity(raw.len());
    let mut out = Merged {
        bodies: Vec::new(),
        inertials: Vec::new(),
        joint_names: Vec::new(),
        limits: Vec::new(),
        friction: Vec::new(),
        drive: Vec::new(),
        drive_source: Vec::new(),
        joint_frames: Vec::new(),
        link_frames: vec![Frame {
            name: base_link.to_string(),
            body: None,
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }],
    };
    for rj in raw {
        let (pb, pr, pp) = match rj.parent {
            None => (None, Matrix3::identity(), Vector3::zeros()),
            Some(p) => ctx[p],
        };
        let rot_o = pr * rj.rot;
        let pos_o = pr * rj.pos + pp;
        let Some(kind) = rj.kind else {
            if let Some(b) = pb {
                out.inertials[b] =
                    out.inertials[b].combined(&rj.inertial.transformed(&rot_o, &pos_o));
            }
            ctx.push((pb, rot_o, pos_o));
            out.link_frames.push(Frame {
                name: rj.child_link.clone(),
                body: pb,
                rot: rot_o,
                pos: pos_o,
            });
            continue;
        };
        let b = out.bodies.len();
        let (body, to_internal) = moving_body(rj, kind, pb, &rot_o, pos_o);
        out.bodies.push(body);
        out.inertials
            .push(rj.inertial.transformed(&to_internal, &Vector3::zeros()));
        ctx.push((Some(b), to_internal, Vector3::zeros()));
        out.joint_names.push(rj.name.clone());
        out.limits.push(rj.limits);
        out.friction.push(rj.friction);
        out.drive.push(rj.drive.clone());
        out.drive_source.push(rj.drive_source);
        for (frames, name) in [
            (&mut out.joint_frames, &rj.name),
            (&mut out.link_frames, &rj.child_link),
        ] {
            frames.push(Frame {
                name: name.clone(),
                body: Some(b),
                rot: to_internal,
                pos: Vector3::zeros(),
            });
        }
    }
    out
}

/// The body of moving joint `rj`, placed at `(rot_o, pos_o)` in the internal
/// frame of its parent body `parent`, with its axis normalised to the
/// internal z, and the rotation from the joint's frame to its internal one.
fn moving_body(
    rj: &RawJoint,
    kind: JointType,
    parent: Option<usize>,
    rot_o: &Matrix3<f64>,
    pos_o: Vector3<f64>,
) -> (Body, Matrix3<f64>) {
    let ra = rotation_z_to(&(rj.axis / rj.axis.norm()));
    let rot0 = rot_o * ra;
    let rot0_kind = Rot0::classify(&rot0);
    let body = Body {
        parent,
        // a structured rotation is stored exactly, so that the fast paths
        // and the full matrix agree
        rot0: rot0_kind.exact().unwrap_or(rot0),
        rot0_kind,
        pos0: pos_o,
        kind,
        mass: 0.0,
        h: Vector3::zeros(),
        com: Vector3::zeros(),
        inertia_c: Matrix3::zeros(),
        inertia_o: Matrix3::zeros(),
        user_rot: ra.transpose(),
        subtree_mass: 0.0,
        crba_inertia0: [0.0; 6],
        crba_moment0: Vector3::zeros(),
    };
    (body, ra.transpose())
}

/// A rotation taking the z axis onto `axis` (unit).
fn rotation_z_to(axis: &Vector3<f64>) -> Matrix3<f64> {
    let z = Vector3::z();
    if (axis - z).norm() < 1e-15 {
        return Matrix3::identity();
    }
    if (axis + z).norm() < 1e-15 {
        return *Rotation3::from_axis_angle(&Vector3::x_axis(), core::f64::consts::PI).matrix();
    }
    *Rotation3::rotation_between(&z, axis)
        .expect("axis is not antiparallel to z")
        .matrix()
}

/// Fills in the bodies' mass properties from their (merged) inertials, then
/// the configuration-independent quantities of the algorithms: subtree
/// masses and the constant parts of the CRBA's composite-inertia update.
fn precompute(bodies: &mut [Body], inertials: &[Inertial]) {
    let n = bodies.len();
    for (b, inr) in bodies.iter_mut().zip(inertials) {
        b.mass = inr.mass;
        b.com = inr.com;
        b.h = inr.first_moment();
        b.inertia_c = inr.inertia;
        b.inertia_o = inr.inertia_about_origin();
    }
    // subtree masses (a parent always comes before its children), then
    // the constant parts of the composite-inertia update into the parent
    for i in (0..n).rev() {
        bodies[i].subtree_mass += bodies[i].mass;
        if let Some(k) = bodies[i].parent {
            let m = bodies[i].subtree_mass;
            bodies[k].subtree_mass += m;
        }
    }
    for i in 0..n {
        if let Some(k) = bodies[i].parent {
            let (m, p) = (bodies[i].subtree_mass, bodies[i].pos0);
            let io = bodies[k].inertia_o;
            let p2 = p.norm_squared();
            bodies[i].crba_inertia0 = [
                io[(0, 0)] + m * (p2 - p.x * p.x),
                io[(0, 1)] - m * p.x * p.y,
                io[(0, 2)] - m * p.x * p.z,
                io[(1, 1)] + m * (p2 - p.y * p.y),
                io[(1, 2)] - m * p.y * p.z,
                io[(2, 2)] + m * (p2 - p.z * p.z),
            ];
            bodies[i].crba_moment0 = bodies[k].h + p * m;
        }
    }
}

/// The robot's frames: joint frames first (index `i` = joint `i`), then
/// every link frame whose name is not already a frame's.
fn frame_list(mut frames: Vec<Frame>, link_frames: Vec<Frame>) -> Vec<Frame> {
    // (a set: a URDF may have many thousands of fixed-joint links)
    let mut taken: BTreeSet<String> = frames.iter().map(|f| f.name.clone()).collect();
    for f in link_frames {
        if taken.insert(f.name.clone()) {
            frames.push(f);
        }
    }
    frames
}
