//! Drive data from a URDF's `<transmission>` elements, in the conventions
//! that exist:
//!
//! * ROS 1 (`transmission_interface/SimpleTransmission`):
//!   `<transmission><type>..</type><joint name/><actuator
//!   name><mechanicalReduction>r</mechanicalReduction></actuator></transmission>`,
//!   and the older form with `<mechanicalReduction>` directly in the
//!   transmission (PR2) or in its `<joint>`;
//! * ros2_control: `<ros2_control><transmission><plugin>..</plugin><joint
//!   name><mechanical_reduction>r</mechanical_reduction></joint></transmission></ros2_control>`;
//! * Drake: `<drake:gear_ratio value="r"/>` and `<drake:rotor_inertia
//!   value="Jm"/>` in the `<actuator>` (any namespace prefix bound to a
//!   URI; Drake's is `http://drake.mit.edu`).
//!
//! * zfd's own, for what no convention has: `<zfd:motor name="A"
//!   pole_pairs rs ld lq flux_linkage rated_current max_current
//!   dc_bus_voltage [viscous_damping]/>` in the `<actuator>` (the PMSM of
//!   [`MotorSpec`], SI units; namespace [`ZFD_NAMESPACE`]), which
//!   [`Robot::to_urdf`](crate::Robot::to_urdf) writes so that an exported
//!   model simulates as the original. Other tools ignore it.
//!
//! A transmission that gives only a reduction of 1 (no rotor inertia, no
//! motor) is the placeholder most URDFs carry (the stock UR5's and UR10's):
//! its joint keeps [`DriveSource::Placeholder`], so the loop refuses it
//! rather than run a direct drive nobody specified.
//!
//! The gear ratio r is motor turns per joint turn; the rotor inertia Jm is
//! motor side \[kg*m^2\] (reflected: Jm r^2, as Drake's and ours). A negative
//! reduction (ROS allows it: a reversed motor) gives the gear ratio |r|
//! with a warning; zero or not a number is an error. Several values for one
//! joint must agree. A transmission that is not a simple one-joint one (a
//! differential, a four-bar, a gripper) is not read, with a warning; so is
//! one naming a joint the URDF does not have (a model cut from a larger
//! one, such as example-robot-data's `talos_left_arm.urdf`, keeps them; its
//! dynamics are whole). Two transmissions for one joint are an error.

use std::collections::{BTreeMap, HashMap};

use roxmltree::Node;

use super::{attr_f64, child, children, parse_f64, short, Ctx};
use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::model::{MotorSpec, RawJoint};
use crate::warning::ModelWarning;

/// The `<transmission>` elements of `robot`: its children, and those of its
/// `<ros2_control>` children.
fn transmissions<'a, 'i>(robot: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
    let mut out: Vec<Node<'a, 'i>> = children(robot, "transmission").collect();
    for rc in children(robot, "ros2_control") {
        out.extend(children(rc, "transmission"));
    }
    out
}

/// The transmission's type as written: `<type>`, `type=""` or `<plugin>`.
fn kind_of(t: Node<'_, '_>) -> Option<String> {
    child(t, "type")
        .or_else(|| child(t, "plugin"))
        .and_then(|n| n.text())
        .map(|s| s.trim().to_string())
        .or_else(|| t.attribute("type").map(str::to_string))
}

/// zfd's XML namespace, for `<zfd:motor>` in a transmission's actuator and
/// `<zfd:drives>` in the robot (what no URDF convention carries).
pub const ZFD_NAMESPACE: &str = "urn:zfd:urdf";

/// Element children of `n` with local name `tag` in some namespace
/// (`drake:gear_ratio`).
fn namespaced<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| {
        c.is_element() && c.tag_name().namespace().is_some() && c.tag_name().name() == tag
    })
}

/// One transmission's data for its joint.
struct Found<'a> {
    joint: &'a str,
    /// (value, where it was written)
    reductions: Vec<(f64, &'static str)>,
    rotor_inertia: Option<f64>,
    motor: Option<(String, MotorSpec)>,
}

/// A `<zfd:motor>` element: the motor type's name and parameters.
fn read_motor(ctx: &Ctx, owner: &str, m: Node<'_, '_>) -> Result<(String, MotorSpec)> {
    let need = |name: &str| -> Result<f64> {
        attr_f64(ctx, owner, m, name)?
            .ok_or_else(|| ctx.invalid(owner, m, format!("<zfd:motor> has no {name}")))
    };
    let name = m
        .attribute("name")
        .ok_or_else(|| ctx.invalid(owner, m, "<zfd:motor> has no name".into()))?;
    let pp = need("pole_pairs")?;
    if !(pp >= 1.0 && pp.fract() == 0.0 && pp <= f64::from(u32::MAX)) {
        return Err(ctx.invalid(
            owner,
            m,
            format!("pole_pairs {pp} is not a whole number >= 1"),
        ));
    }
    let spec = MotorSpec {
        pole_pairs: pp as u32,
        rs: need("rs")?,
        ld: need("ld")?,
        lq: need("lq")?,
        flux_linkage: need("flux_linkage")?,
        rated_current: need("rated_current")?,
        max_current: need("max_current")?,
        dc_bus_voltage: need("dc_bus_voltage")?,
        viscous_damping: attr_f64(ctx, owner, m, "viscous_damping")?,
    };
    Ok((short(name), spec))
}

fn read_one<'a>(ctx: &Ctx, t: Node<'a, '_>, name: &str) -> Result<Found<'a>> {
    let err = |message: String| ModelError::Transmission {
        transmission: short(name),
        line: ctx.line(t),
        message,
    };
    let owner = format!("transmission {:?}", short(name));
    let joint_el = child(t, "joint").ok_or_else(|| err("<joint> is missing".into()))?;
    let joint = joint_el
        .attribute("name")
        .ok_or_else(|| err("its <joint> has no name".into()))?;
    let text_value =
        |n: Node<'_, '_>, what: &'static str, out: &mut Vec<(f64, &'static str)>| -> Result<()> {
            for tag in ["mechanicalReduction", "mechanical_reduction"] {
                if let Some(r) = child(n, tag) {
                    let txt = r.text().unwrap_or("");
                    let v = parse_f64(txt).ok_or_else(|| {
                        err(format!(
                            "<{tag}> {:?} in {what} is not a number",
                            short(txt)
                        ))
                    })?;
                    out.push((v, what));
                }
            }
            Ok(())
        };
    let mut reductions: Vec<(f64, &'static str)> = Vec::new();
    text_value(t, "the transmission", &mut reductions)?;
    text_value(joint_el, "the <joint>", &mut reductions)?;
    let mut rotor_inertia = None;
    let mut motor = None;
    for a in children(t, "actuator") {
        if let Some(m) = a.children().find(|c| {
            c.is_element()
                && c.tag_name().namespace() == Some(ZFD_NAMESPACE)
                && c.tag_name().name() == "motor"
        }) {
            motor = Some(read_motor(ctx, &owner, m)?);
        }
        text_value(a, "the <actuator>", &mut reductions)?;
        if let Some(g) = namespaced(a, "gear_ratio") {
            let v = attr_f64(ctx, &owner, g, "value")?
                .ok_or_else(|| err("<drake:gear_ratio> has no value".into()))?;
            reductions.push((v, "<drake:gear_ratio>"));
        }
        if let Some(j) = namespaced(a, "rotor_inertia") {
            let v = attr_f64(ctx, &owner, j, "value")?
                .ok_or_else(|| err("<drake:rotor_inertia> has no value".into()))?;
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(format!(
                    "rotor inertia {v} kg*m^2 must be >= 0 and finite"
                )));
            }
            rotor_inertia = Some(v);
        }
    }
    for &(v, what) in &reductions {
        if !(v.is_finite() && v != 0.0) {
            return Err(err(format!(
                "mechanical reduction {v} in {what} of joint {:?} must be non-zero and finite",
                short(joint)
            )));
        }
    }
    if let Some(&(first, w0)) = reductions.first() {
        if let Some(&(v, w)) = reductions.iter().find(|(v, _)| v.abs() != first.abs()) {
            return Err(err(format!(
                "two reductions for joint {:?}: {first} in {w0} and {v} in {w}",
                short(joint)
            )));
        }
    }
    Ok(Found {
        joint,
        reductions,
        rotor_inertia,
        motor,
    })
}

/// Sets the drive of every joint a simple transmission gives data for;
/// returns the motor types its `<zfd:motor>` elements define.
pub(super) fn apply(
    ctx: &mut Ctx,
    robot: Node<'_, '_>,
    raw: &mut [RawJoint],
) -> Result<BTreeMap<String, MotorSpec>> {
    let mut motors: BTreeMap<String, MotorSpec> = BTreeMap::new();
    let by_name: HashMap<String, usize> = raw
        .iter()
        .enumerate()
        .map(|(i, r)| (r.name.clone(), i))
        .collect();
    let mut seen: HashMap<usize, String> = HashMap::new();
    for t in transmissions(robot) {
        let name = t.attribute("name").unwrap_or("?");
        let kind = kind_of(t);
        let n_joints = children(t, "joint").count();
        let simple = kind
            .as_deref()
            .map_or(n_joints == 1, |k| k.contains("SimpleTransmission"));
        if !simple || n_joints != 1 {
            let line = ctx.line(t);
            ctx.warn(ModelWarning::TransmissionIgnored {
                transmission: short(name),
                kind: short(kind.as_deref().unwrap_or("?")),
                line,
            });
            continue;
        }
        let found = read_one(ctx, t, name)?;
        let Some(&i) = by_name.get(found.joint) else {
            let line = ctx.line(t);
            ctx.warn(ModelWarning::TransmissionUnknownJoint {
                transmission: short(name),
                joint: short(found.joint),
                line,
            });
            continue;
        };
        // only interfaces, or the reduction-1 placeholder most URDFs carry
        // (the stock UR5's and UR10's): no drive data
        let placeholder = found.reductions.iter().all(|&(v, _)| v.abs() == 1.0)
            && found.rotor_inertia.is_none()
            && found.motor.is_none();
        if placeholder {
            continue;
        }
        if let Some(other) = seen.insert(i, name.to_string()) {
            return Err(ModelError::Transmission {
                transmission: short(name),
                line: ctx.line(t),
                message: format!(
                    "joint {:?} already has transmission {:?}",
                    short(found.joint),
                    short(&other)
                ),
            });
        }
        let r = found.reductions.first().map_or(1.0, |&(v, _)| v);
        if r < 0.0 {
            ctx.warn(ModelWarning::NegativeReduction {
                transmission: short(name),
                joint: short(found.joint),
                value: r,
            });
        }
        raw[i].drive = DriveTrain {
            gear_ratio: r.abs(),
            rotor_inertia: found.rotor_inertia.unwrap_or(0.0),
            motor: found.motor.as_ref().map(|(n, _)| n.clone()),
        };
        raw[i].drive_source = DriveSource::Urdf;
        if let Some((mname, spec)) = found.motor {
            if motors.get(&mname).is_some_and(|m| *m != spec) {
                return Err(ModelError::Transmission {
                    transmission: short(name),
                    line: ctx.line(t),
                    message: format!("motor {mname:?} is defined twice, with different parameters"),
                });
            }
            motors.insert(mname, spec);
        }
    }
    Ok(motors)
}
