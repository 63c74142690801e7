//! URDF in and out: [`Robot::from_urdf_str`], [`Robot::from_urdf_file`],
//! [`Robot::from_urdf_str_locked`] and [`Robot::to_urdf`].
//!
//! # The reader: roxmltree, behind limits
//!
//! The XML is read with [roxmltree](https://docs.rs/roxmltree), and the URDF
//! interpreted here (not with urdf-rs's serde structs). Why:
//!
//! * it reports where: every node has its byte range, so each error names
//!   the line of the element it is about;
//! * it survives hostile input: its parser keeps open elements on a heap
//!   stack, not the call stack (1 000 000 nested elements parse in 0.4 s
//!   and are then refused), its tree is a flat vector (dropped without
//!   recursion), and with a DTD it guards entity expansion (references
//!   nested at most 10 deep, at most 255 references per reference: the
//!   billion laughs are refused at once);
//! * it lets unknown elements and attributes be ignored, as urdfdom does
//!   (`<texture/>`, `<gazebo>`, `<ros2_control>`, `<sensor>`, ...), where
//!   urdf-rs's serde schema refused a `<texture/>` without `filename`.
//!
//! roxmltree checks namespaces, urdfdom does not: a prefix used but not
//! declared (`<drake:gear_ratio>` without `xmlns:drake`) is declared on the
//! root element and the text read again, with a warning (at most 8
//! prefixes; the line numbers stay those of the file).
//!
//! On top of it, limits, each a typed error:
//! [`MAX_URDF_BYTES`] (checked before reading a file whole),
//! [`MAX_URDF_NODES`] (memory), [`MAX_URDF_DEPTH`] (nesting). Every error
//! message is short: names are cut at 60 characters, lists of names at a
//! few entries (`"4 root links: a, b, c and 99 997 more"`).
//!
//! # What is read
//!
//! * `<link>`: its `<inertial>` (`<origin>`, `<mass>`, `<inertia>`). A link
//!   without `<inertial>` is massless (a kinematics-only URDF loads; the
//!   loop refuses to simulate a model without mass). Inertias are checked
//!   by [`Inertial::check`](crate::Inertial::check): positive semi-definite
//!   (a point mass is physical), the triangle inequality within the
//!   rounding tolerance [`INERTIA_REL_TOL`](crate::INERTIA_REL_TOL) (with a
//!   warning).
//! * `<joint>`: `type` (revolute, continuous, prismatic, fixed; floating
//!   and planar are refused), `<origin>`, `<parent>`, `<child>`, `<axis>`
//!   (default `1 0 0`, as urdfdom), `<limit>` (a zero velocity or effort,
//!   or bounds `0 0`, mean none, as before), `<dynamics damping friction>`
//!   (viscous and Coulomb friction, joint side), `<mimic>` (see below).
//! * `<transmission>` (see the `transmission` submodule): ROS 1 and
//!   ros2_control simple transmissions and Drake's `drake:gear_ratio` /
//!   `drake:rotor_inertia` give the joint's drive
//!   ([`crate::DriveSource::Urdf`]); joints without keep
//!   the placeholder (r = 1, Jm = 0).
//! * Gravity is `(0, 0, -9.81)` m/s^2 in the root link's frame.
//!
//! # Mimic joints
//!
//! zfd does not model the mimic constraint. A mimic joint is never ignored:
//! it is an error ([`ModelError::MimicJoint`]) naming it and its master,
//! unless its master is locked (or fixed): then it is locked too, at
//! `multiplier * master + offset` (Pinocchio's convention), with a warning.
//!
//! # Locks
//!
//! [`Robot::from_urdf_str_locked`] locks joints on the raw tree, before the
//! [`MAX_DOF`](crate::MAX_DOF) limit is checked: a 50-joint chain with 34
//! joints locked loads.

mod export;
mod transmission;
mod xml;
pub use export::DRAKE_NAMESPACE;
pub use transmission::ZFD_NAMESPACE;

use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Read as _;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use roxmltree::Node;

use xml::{check_depth, declare_prefixes, parse_raw, xml_error};
pub(crate) use xml::{short, Lines};

use crate::drive::{DriveSource, DriveTrain};
use crate::error::{ModelError, Result};
use crate::friction::JointFriction;
use crate::inertial::Inertial;
use crate::lock::{capped_list, lock_raw, unknown_lock};
use crate::model::{rpy_to_matrix, JointLimits, JointType, MotorSpec, RawJoint, Robot};
use crate::warning::ModelWarning;

/// Largest URDF text zfd reads \[bytes\]: 32 MiB. The largest URDFs of
/// example-robot-data are about 1 MB; a file this size is refused before it
/// is read whole.
pub const MAX_URDF_BYTES: usize = 32 << 20;

/// Largest number of XML nodes (elements, text, comments) in a URDF:
/// 2 000 000 (a 10 MB file of one-line links has about 900 000). It bounds
/// the reader's memory to a few hundred MB.
pub const MAX_URDF_NODES: u32 = 2_000_000;

/// Deepest nesting of elements in a URDF: 100 (a URDF needs about 6:
/// robot, link, visual, geometry, mesh; Gazebo plugins a few more).
pub const MAX_URDF_DEPTH: usize = 100;

/// How many warnings a load keeps; past it, one
/// [`ModelWarning::More`] counts the rest.
const MAX_WARNINGS: usize = 50;

/// What the reader needs around it: the line index and the warnings.
pub(crate) struct Ctx {
    pub(crate) lines: Lines,
    pub(crate) warnings: Vec<ModelWarning>,
    dropped: usize,
}

impl Ctx {
    pub(crate) fn warn(&mut self, w: ModelWarning) {
        if self.warnings.len() < MAX_WARNINGS {
            self.warnings.push(w);
        } else {
            self.dropped += 1;
        }
    }

    pub(crate) fn line(&self, n: Node<'_, '_>) -> u32 {
        self.lines.line(n.range().start)
    }

    /// An [`ModelError::UrdfInvalid`] about element `n` of `owner`
    /// (e.g. `joint "j2"`).
    pub(crate) fn invalid(&self, owner: &str, n: Node<'_, '_>, message: String) -> ModelError {
        ModelError::UrdfInvalid {
            element: format!("{owner} <{}>", n.tag_name().name()),
            line: self.line(n),
            message,
        }
    }
}

/// Element children of `n` with local name `tag` and no namespace.
pub(crate) fn children<'a, 'i: 'a>(
    n: Node<'a, 'i>,
    tag: &'a str,
) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    n.children().filter(move |c| {
        c.is_element() && c.tag_name().name() == tag && c.tag_name().namespace().is_none()
    })
}

/// The first element child of `n` named `tag` (no namespace).
pub(crate) fn child<'a, 'i: 'a>(n: Node<'a, 'i>, tag: &'a str) -> Option<Node<'a, 'i>> {
    children(n, tag).next()
}

/// A number attribute; `None` if absent.
pub(crate) fn attr_f64(ctx: &Ctx, owner: &str, n: Node<'_, '_>, name: &str) -> Result<Option<f64>> {
    let Some(v) = n.attribute(name) else {
        return Ok(None);
    };
    parse_f64(v).map(Some).ok_or_else(|| {
        ctx.invalid(
            owner,
            n,
            format!("attribute {name}={:?} is not a number", short(v)),
        )
    })
}

/// A number as URDF writes it (surrounding blanks allowed).
pub(crate) fn parse_f64(v: &str) -> Option<f64> {
    v.trim().parse::<f64>().ok()
}

/// A three-number attribute (`"x y z"`); `None` if absent.
fn attr_vec3(ctx: &Ctx, owner: &str, n: Node<'_, '_>, name: &str) -> Result<Option<[f64; 3]>> {
    let Some(v) = n.attribute(name) else {
        return Ok(None);
    };
    let parts: Vec<Option<f64>> = v.split_whitespace().take(4).map(parse_f64).collect();
    match parts.as_slice() {
        [Some(a), Some(b), Some(c)] => Ok(Some([*a, *b, *c])),
        _ => Err(ctx.invalid(
            owner,
            n,
            format!("attribute {name}={:?} is not three numbers", short(v)),
        )),
    }
}

/// A required string attribute.
fn required<'a>(ctx: &Ctx, owner: &str, n: Node<'a, '_>, name: &str) -> Result<&'a str> {
    n.attribute(name)
        .ok_or_else(|| ctx.invalid(owner, n, format!("attribute {name} is missing")))
}

/// `<origin xyz rpy>` (identity if absent).
fn origin(ctx: &Ctx, owner: &str, parent: Node<'_, '_>) -> Result<([f64; 3], [f64; 3])> {
    match child(parent, "origin") {
        None => Ok(([0.0; 3], [0.0; 3])),
        Some(o) => Ok((
            attr_vec3(ctx, owner, o, "xyz")?.unwrap_or([0.0; 3]),
            attr_vec3(ctx, owner, o, "rpy")?.unwrap_or([0.0; 3]),
        )),
    }
}

/// A `<link>`: its name, its inertial in the link frame, where it is.
struct ULink<'a> {
    name: &'a str,
    inertial: Inertial,
    pos: usize,
}

fn read_link<'a>(ctx: &Ctx, n: Node<'a, '_>) -> Result<ULink<'a>> {
    let name = required(ctx, "link", n, "name")?;
    let owner = format!("link {:?}", short(name));
    let inertial = match child(n, "inertial") {
        None => Inertial::zero(),
        Some(ine) => {
            let (xyz, rpy) = origin(ctx, &owner, ine)?;
            let mass_el = child(ine, "mass")
                .ok_or_else(|| ctx.invalid(&owner, ine, "<mass> is missing".into()))?;
            let mass = attr_f64(ctx, &owner, mass_el, "value")?
                .ok_or_else(|| ctx.invalid(&owner, mass_el, "attribute value is missing".into()))?;
            let i_el = child(ine, "inertia")
                .ok_or_else(|| ctx.invalid(&owner, ine, "<inertia> is missing".into()))?;
            let mut e = [0.0; 6];
            for (k, a) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
                .iter()
                .enumerate()
            {
                e[k] = attr_f64(ctx, &owner, i_el, a)?.ok_or_else(|| {
                    ctx.invalid(&owner, i_el, format!("attribute {a} is missing"))
                })?;
            }
            let [ixx, ixy, ixz, iyy, iyz, izz] = e;
            let local = Inertial {
                mass,
                com: Vector3::zeros(),
                inertia: Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz),
            };
            local.transformed(&rpy_to_matrix(rpy), &Vector3::from(xyz))
        }
    };
    Ok(ULink {
        name,
        inertial,
        pos: n.range().start,
    })
}

/// A `<mimic>`: the master joint, `q = multiplier * q_master + offset`.
struct UMimic<'a> {
    master: &'a str,
    multiplier: f64,
    offset: f64,
    line: u32,
}

/// A `<joint>`, as written.
struct UJoint<'a> {
    name: &'a str,
    kind: Option<JointType>,
    parent: &'a str,
    child: &'a str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limits: JointLimits,
    friction: JointFriction,
    mimic: Option<UMimic<'a>>,
    pos: usize,
}

fn read_joint<'a>(ctx: &Ctx, n: Node<'a, '_>) -> Result<UJoint<'a>> {
    let name = required(ctx, "joint", n, "name")?;
    let owner = format!("joint {:?}", short(name));
    let type_name = required(ctx, &owner, n, "type")?;
    let kind = match type_name {
        "revolute" | "continuous" => Some(JointType::Revolute),
        "prismatic" => Some(JointType::Prismatic),
        "fixed" => None,
        other => {
            return Err(ModelError::UnsupportedJoint {
                joint: short(name),
                kind: short(other),
            })
        }
    };
    let link_of = |tag: &'static str| -> Result<&'a str> {
        let el =
            child(n, tag).ok_or_else(|| ctx.invalid(&owner, n, format!("<{tag}> is missing")))?;
        required(ctx, &owner, el, "link")
    };
    let parent = link_of("parent")?;
    let child_link = link_of("child")?;
    let (xyz, rpy) = origin(ctx, &owner, n)?;
    let axis = match child(n, "axis") {
        Some(a) => attr_vec3(ctx, &owner, a, "xyz")?.unwrap_or([1.0, 0.0, 0.0]),
        None => [1.0, 0.0, 0.0],
    };
    let continuous = type_name == "continuous";
    // URDF: a zero velocity or effort limit means none; a continuous
    // joint (or a revolute one with both bounds 0) has no position limit
    let mut limits = JointLimits::default();
    if let Some(l) = child(n, "limit") {
        let get = |a: &str| attr_f64(ctx, &owner, l, a).map(|v| v.unwrap_or(0.0));
        let (lower, upper) = (get("lower")?, get("upper")?);
        let unlimited = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        limits.velocity = unlimited(get("velocity")?);
        limits.effort = unlimited(get("effort")?);
        if !(continuous || (lower == 0.0 && upper == 0.0)) {
            limits.lower = lower;
            limits.upper = upper;
        }
    }
    let friction = match child(n, "dynamics") {
        None => JointFriction::default(),
        Some(d) => {
            let get = |a: &str| attr_f64(ctx, &owner, d, a).map(|v| v.unwrap_or(0.0));
            JointFriction::new(get("damping")?, get("friction")?)
        }
    };
    let mimic = match child(n, "mimic") {
        None => None,
        Some(m) => Some(UMimic {
            master: required(ctx, &owner, m, "joint")?,
            multiplier: attr_f64(ctx, &owner, m, "multiplier")?.unwrap_or(1.0),
            offset: attr_f64(ctx, &owner, m, "offset")?.unwrap_or(0.0),
            line: ctx.line(m),
        }),
    };
    Ok(UJoint {
        name,
        kind,
        parent,
        child: child_link,
        xyz,
        rpy,
        axis,
        limits,
        friction,
        mimic,
        pos: n.range().start,
    })
}

/// The raw tree of a URDF with its locks applied, and the loader's warnings.
struct Loaded {
    name: String,
    root: String,
    raw: Vec<RawJoint>,
    warnings: Vec<ModelWarning>,
    /// Motor types of `<zfd:motor>` elements.
    motors: BTreeMap<String, MotorSpec>,
    /// `<zfd:drives encoder_counts_per_rev control_rate_hz>`.
    encoder_counts_per_rev: Option<u64>,
    control_rate_hz: Option<f64>,
}

fn load(text: &str, locks: &[(&str, f64)]) -> Result<Loaded> {
    if text.len() > MAX_URDF_BYTES {
        return Err(ModelError::UrdfTooLarge {
            bytes: text.len(),
            limit: MAX_URDF_BYTES,
        });
    }
    let patched: (String, Vec<String>);
    let (doc, text, prefixes) = match parse_raw(text) {
        Ok(doc) => (doc, text, &[][..]),
        Err(roxmltree::Error::UnknownNamespace(first, pos)) => match declare_prefixes(text, &first)
        {
            None => {
                return Err(xml_error(
                    text,
                    roxmltree::Error::UnknownNamespace(first, pos),
                ))
            }
            Some(p) => {
                patched = p;
                let t = patched.0.as_str();
                (
                    parse_raw(t).map_err(|e| xml_error(t, e))?,
                    t,
                    &patched.1[..],
                )
            }
        },
        Err(e) => return Err(xml_error(text, e)),
    };
    check_depth(&doc, text)?;
    let mut ctx = Ctx {
        lines: Lines::new(text),
        warnings: Vec::new(),
        dropped: 0,
    };
    for p in prefixes {
        ctx.warn(ModelWarning::UndeclaredNamespace { prefix: short(p) });
    }
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(ctx.invalid(
            "the root element",
            robot,
            "a URDF's root element must be <robot>".into(),
        ));
    }
    let name = short(robot.attribute("name").unwrap_or("robot"));
    let mut links: Vec<ULink<'_>> = Vec::new();
    let mut joints: Vec<UJoint<'_>> = Vec::new();
    for n in robot.children().filter(|c| c.is_element()) {
        if n.tag_name().namespace().is_some() {
            continue;
        }
        match n.tag_name().name() {
            "link" => links.push(read_link(&ctx, n)?),
            "joint" => joints.push(read_joint(&ctx, n)?),
            _ => {} // material, gazebo, transmission (below), ...: as urdfdom
        }
    }
    let order = tree_order(&ctx, &links, &joints)?;
    let link_of: HashMap<&str, &ULink<'_>> = links.iter().map(|l| (l.name, l)).collect();
    let mut raw: Vec<RawJoint> = Vec::with_capacity(order.len());
    for &(k, parent) in &order {
        let j = &joints[k];
        raw.push(RawJoint {
            name: j.name.to_string(),
            kind: j.kind,
            parent,
            parent_link: j.parent.to_string(),
            child_link: j.child.to_string(),
            rot: rpy_to_matrix(j.rpy),
            origin_rpy: Some(j.rpy),
            pos: Vector3::from(j.xyz),
            axis: Vector3::from(j.axis),
            inertial: link_of[j.child].inertial,
            limits: j.limits,
            friction: j.friction,
            drive: DriveTrain::default(),
            drive_source: DriveSource::Placeholder,
        });
    }
    let motors = transmission::apply(&mut ctx, robot, &mut raw)?;
    let (encoder_counts_per_rev, control_rate_hz) = zfd_drives(&ctx, robot)?;
    let mimics: Vec<(usize, &UMimic<'_>)> = order
        .iter()
        .enumerate()
        .filter_map(|(i, &(k, _))| joints[k].mimic.as_ref().map(|m| (i, m)))
        .collect();
    // unknown lock names first (a typo is named as such, not as a mimic)
    let moving: HashSet<&str> = raw
        .iter()
        .filter(|r| r.kind.is_some())
        .map(|r| r.name.as_str())
        .collect();
    if let Some(&(n, _)) = locks.iter().find(|(n, _)| !moving.contains(n)) {
        return Err(unknown_lock(&raw, n));
    }
    let all_locks = resolve_mimics(&mut ctx, &raw, &mimics, locks)?;
    let refs: Vec<(&str, f64)> = all_locks.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    lock_raw(&mut raw, &refs)?;
    // the joint count, before the bodies are built
    let moving = raw.iter().filter(|r| r.kind.is_some()).count();
    if moving == 0 || moving > crate::MAX_DOF {
        return Err(ModelError::UnsupportedDof {
            found: moving,
            max: crate::MAX_DOF,
        });
    }
    if ctx.dropped > 0 {
        ctx.warnings.push(ModelWarning::More { count: ctx.dropped });
    }
    Ok(Loaded {
        name,
        root: order_root(&links, &joints),
        raw,
        warnings: ctx.warnings,
        motors,
        encoder_counts_per_rev,
        control_rate_hz,
    })
}

/// The robot-wide drive settings of a `<zfd:drives>` element, if any:
/// motor encoder counts per revolution and the control rate \[Hz\].
fn zfd_drives(ctx: &Ctx, robot: Node<'_, '_>) -> Result<(Option<u64>, Option<f64>)> {
    let Some(d) = robot.children().find(|c| {
        c.is_element()
            && c.tag_name().namespace() == Some(transmission::ZFD_NAMESPACE)
            && c.tag_name().name() == "drives"
    }) else {
        return Ok((None, None));
    };
    let owner = "<zfd:drives>";
    let counts = match attr_f64(ctx, owner, d, "encoder_counts_per_rev")? {
        None => None,
        Some(c) if c >= 1.0 && c.fract() == 0.0 && c < 9.0e15 => Some(c as u64),
        Some(c) => {
            return Err(ctx.invalid(
                owner,
                d,
                format!("encoder_counts_per_rev {c} is not a whole number >= 1"),
            ))
        }
    };
    let rate = attr_f64(ctx, owner, d, "control_rate_hz")?;
    if let Some(r) = rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(ctx.invalid(owner, d, format!("control_rate_hz {r} must be > 0")));
        }
    }
    Ok((counts, rate))
}

/// The root link (exactly one exists once `tree_order` succeeded).
fn order_root(links: &[ULink<'_>], joints: &[UJoint<'_>]) -> String {
    let children: HashSet<&str> = joints.iter().map(|j| j.child).collect();
    links
        .iter()
        .find(|l| !children.contains(l.name))
        .map_or_else(String::new, |l| l.name.to_string())
}

/// Depth-first order of the joints from the root link (children in file
/// order), each with the index (in that order) of its parent joint; or why
/// the links do not form a tree. Iterative: a chain of 100 000 joints does
/// not recurse.
fn tree_order(
    ctx: &Ctx,
    links: &[ULink<'_>],
    joints: &[UJoint<'_>],
) -> Result<Vec<(usize, Option<usize>)>> {
    let mut link_names: HashSet<&str> = HashSet::with_capacity(links.len());
    for l in links {
        if !link_names.insert(l.name) {
            return Err(ModelError::NotATree(format!(
                "two links are named {:?} (line {})",
                short(l.name),
                ctx.lines.line(l.pos)
            )));
        }
    }
    let mut joint_names: HashSet<&str> = HashSet::with_capacity(joints.len());
    let mut parent_of: HashMap<&str, usize> = HashMap::with_capacity(joints.len());
    for (k, j) in joints.iter().enumerate() {
        if !joint_names.insert(j.name) {
            return Err(ModelError::NotATree(format!(
                "two joints are named {:?} (line {})",
                short(j.name),
                ctx.lines.line(j.pos)
            )));
        }
        for (role, l) in [("parent", j.parent), ("child", j.child)] {
            if !link_names.contains(l) {
                return Err(ModelError::MissingLink {
                    joint: short(j.name),
                    role,
                    link: short(l),
                    line: ctx.lines.line(j.pos),
                });
            }
        }
        if let Some(&other) = parent_of.get(j.child) {
            return Err(ModelError::NotATree(format!(
                "link {:?} has two parent joints, {:?} and {:?} (line {})",
                short(j.child),
                short(joints[other].name),
                short(j.name),
                ctx.lines.line(j.pos)
            )));
        }
        parent_of.insert(j.child, k);
    }
    let roots: Vec<&str> = links
        .iter()
        .map(|l| l.name)
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    if roots.len() != 1 {
        return Err(ModelError::NotATree(if roots.is_empty() {
            "no root link (the joints form a cycle)".into()
        } else {
            format!(
                "{} root links (links no joint has as child): {}",
                roots.len(),
                capped_list(&roots, 3)
            )
        }));
    }
    let mut kids: HashMap<&str, Vec<usize>> = HashMap::new();
    for (k, j) in joints.iter().enumerate() {
        kids.entry(j.parent).or_default().push(k);
    }
    let mut order: Vec<(usize, Option<usize>)> = Vec::with_capacity(joints.len());
    let mut stack: Vec<(usize, Option<usize>)> = kids
        .get(roots[0])
        .map_or_else(Vec::new, |v| v.iter().rev().map(|&k| (k, None)).collect());
    while let Some((k, parent)) = stack.pop() {
        let idx = order.len();
        order.push((k, parent));
        if let Some(v) = kids.get(joints[k].child) {
            stack.extend(v.iter().rev().map(|&c| (c, Some(idx))));
        }
    }
    if order.len() != joints.len() {
        let reached: HashSet<usize> = order.iter().map(|&(k, _)| k).collect();
        let lost: Vec<&str> = (0..joints.len())
            .filter(|k| !reached.contains(k))
            .map(|k| joints[k].name)
            .collect();
        return Err(ModelError::NotATree(format!(
            "{} joints are not reachable from the root link {:?} (they form a cycle): {}",
            lost.len(),
            short(roots[0]),
            capped_list(&lost, 3)
        )));
    }
    Ok(order)
}

/// The user's locks plus the mimic joints locked with their masters; the
/// error for a mimic joint whose master moves.
fn resolve_mimics(
    ctx: &mut Ctx,
    raw: &[RawJoint],
    mimics: &[(usize, &UMimic<'_>)],
    locks: &[(&str, f64)],
) -> Result<Vec<(String, f64)>> {
    let mut locked: HashMap<String, f64> = HashMap::new();
    for &(n, v) in locks {
        if locked.insert(n.to_string(), v).is_some() {
            return Err(ModelError::InvalidParameter {
                what: "locked joint",
                name: short(n),
                value: v,
                reason: "is named twice",
            });
        }
    }
    let by_name: HashMap<&str, usize> = raw
        .iter()
        .enumerate()
        .map(|(i, r)| (r.name.as_str(), i))
        .collect();
    let mut out: Vec<(String, f64)> = locks.iter().map(|&(n, v)| (n.to_string(), v)).collect();
    // a mimic's master may itself be a mimic: resolve in passes
    let mut done = vec![false; mimics.len()];
    for _ in 0..=mimics.len() {
        let mut progress = false;
        for (m, &(i, mimic)) in mimics.iter().enumerate() {
            if done[m] {
                continue;
            }
            let joint = &raw[i];
            let Some(&mi) = by_name.get(mimic.master) else {
                return Err(ModelError::UrdfInvalid {
                    element: format!("joint {:?} <mimic>", short(&joint.name)),
                    line: mimic.line,
                    message: format!(
                        "names joint {:?}, which does not exist",
                        short(mimic.master)
                    ),
                });
            };
            // a fixed joint stays fixed, whatever its <mimic> says (Talos'
            // gripper links), even when its master moves
            if joint.kind.is_none() {
                done[m] = true;
                progress = true;
                continue;
            }
            let master_value = if raw[mi].kind.is_none() {
                Some(0.0)
            } else {
                locked.get(mimic.master).copied()
            };
            let Some(mv) = master_value else { continue };
            let value = mimic.multiplier * mv + mimic.offset;
            match locked.get(&joint.name) {
                Some(&given) => {
                    if (given - value).abs() > 1e-9 * (1.0 + value.abs()) {
                        return Err(ModelError::InvalidParameter {
                            what: "locked value of mimic joint",
                            name: short(&joint.name),
                            value: given,
                            reason: "must equal multiplier * master + offset (or leave it out)",
                        });
                    }
                }
                None => {
                    locked.insert(joint.name.clone(), value);
                    out.push((joint.name.clone(), value));
                    ctx.warn(ModelWarning::MimicLocked {
                        joint: short(&joint.name),
                        master: short(mimic.master),
                        value,
                    });
                }
            }
            done[m] = true;
            progress = true;
        }
        if !progress {
            break;
        }
    }
    if let Some((m, _)) = done.iter().enumerate().find(|(_, d)| !**d) {
        let (i, mimic) = mimics[m];
        return Err(ModelError::MimicJoint {
            joint: short(&raw[i].name),
            master: short(mimic.master),
            line: mimic.line,
        });
    }
    Ok(out)
}

/// Reads a file of at most [`MAX_URDF_BYTES`] (the size is checked before
/// the text is read).
fn read_limited(path: &Path) -> Result<String> {
    let io = |e: std::io::Error| ModelError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let f = std::fs::File::open(path).map_err(io)?;
    if let Ok(m) = f.metadata() {
        if m.len() > MAX_URDF_BYTES as u64 {
            return Err(ModelError::UrdfTooLarge {
                bytes: usize::try_from(m.len()).unwrap_or(usize::MAX),
                limit: MAX_URDF_BYTES,
            });
        }
    }
    let mut text = String::new();
    f.take(MAX_URDF_BYTES as u64 + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() > MAX_URDF_BYTES {
        return Err(ModelError::UrdfTooLarge {
            bytes: text.len(),
            limit: MAX_URDF_BYTES,
        });
    }
    Ok(text)
}

impl Robot {
    /// Builds a robot from URDF text (see the module doc of `urdf` for what
    /// is read and the limits): revolute, continuous and prismatic joints
    /// with any origin and axis; fixed joints merged into their parent
    /// body; floating and planar joints refused. `<dynamics damping
    /// friction>` are viscous and Coulomb friction, `<transmission>`s give
    /// the drives. Gravity is `(0, 0, -9.81)` m/s^2 in the root link's frame.
    /// What was accepted with a remark is in [`Robot::warnings`].
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        Self::from_urdf_str_locked(text, &[])
    }

    /// Builds a robot from a URDF file (see [`Robot::from_urdf_str`]).
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_urdf_str(&read_limited(path.as_ref())?)
    }

    /// [`Robot::from_urdf_str`] with the named joints locked at the given
    /// positions \[rad or m\] (their bodies merged into the parents), before
    /// the [`MAX_DOF`](crate::MAX_DOF) limit is checked. Mimic joints of a
    /// locked master are locked with it. An unknown name is
    /// [`ModelError::UnknownLock`].
    pub fn from_urdf_str_locked(text: &str, locked: &[(&str, f64)]) -> Result<Self> {
        let l = load(text, locked)?;
        let mut r = Self::from_raw(
            l.name,
            l.root,
            Vector3::new(0.0, 0.0, -9.81),
            l.raw,
            l.motors,
            l.encoder_counts_per_rev,
            l.control_rate_hz,
            None,
        )?;
        r.keep_loader_warnings(&l.warnings);
        Ok(r)
    }

    /// [`Robot::from_urdf_str_locked`] for a file.
    pub fn from_urdf_file_locked(path: impl AsRef<Path>, locked: &[(&str, f64)]) -> Result<Self> {
        Self::from_urdf_str_locked(&read_limited(path.as_ref())?, locked)
    }
}
