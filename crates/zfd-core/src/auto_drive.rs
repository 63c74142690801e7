//! `--drives auto`: a drive for every joint that has none, sized from the
//! robot itself. See `docs/drives.md` for the rule and a worked example.
//!
//! # The rule ([`AutoDriveRule`], defaults in brackets)
//!
//! For each joint whose drive is a placeholder (see
//! [`Robot::is_placeholder_drive`]) or that has no motor:
//!
//! 1. **Load.** `G` = an upper bound of the joint's gravity torque over its
//!    whole range ([`gravity_torque_bounds`]). The peak torque needed is
//!    `T_peak = max(effort limit, m G)` and the continuous torque
//!    `T_cont = m G`, with the margin `m` \[1.5\]: the arm holds itself at
//!    two thirds of its rated current at worst, and reaches the URDF's
//!    effort limit at the maximum current.
//! 2. **Gear.** A placeholder gets a strain-wave gear of ratio \[101\]
//!    (revolute joints, as the paper arm) or a ball screw of lead 5 mm,
//!    `r = 2 pi / 0.005` rad/m (prismatic joints); a joint whose ratio the
//!    model gives keeps it.
//! 3. **Motor.** Scaled from the paper arm's motors (its model file's `A`
//!    and `B`, with its rotor inertias 3.3e-5 and 5e-6 kg*m^2): the one
//!    that needs the least scaling (`|ln s|` smallest), scaled in stack
//!    length by
//!    `s = max(T_peak / (r Kt I_max), T_cont / (r Kt I_rated))`
//!    (`Kt = 1.5 p psi`, the amplitude-invariant torque constant; at least
//!    \[0.25\]): flux linkage, resistance, inductances and rotor inertia
//!    scale with `s`, currents stay. Then, if the back-EMF at the velocity
//!    limit, `p r v psi`, would exceed \[0.8\] of the voltage circle
//!    `V_dc / sqrt(3)` (the rest is left for the resistive and inductive
//!    drops), the winding is rewound with `w < 1` times the turns: flux
//!    linkage x `w`, resistance and inductances x `w^2`, currents / `w`
//!    (torque per ampere-turn unchanged). A joint without a velocity limit
//!    is sized for \[pi rad/s\] (revolute) or \[0.25 m/s\] (prismatic).
//! 4. **Friction**, only where the model gives none (all zero): viscous
//!    \[0.06 s/rad\] x `T_peak` and Coulomb \[0.05\] x `T_peak`, the ratios of
//!    the paper arm's joints to their torque limits (56 N*m: 3.0-3.5
//!    N*m*s/rad and 2.5-3.0 N*m).
//!
//! The values are plausible for a cobot of that size, not any vendor's.

use crate::prelude::*;
use core::fmt::Write as _;
#[cfg(not(feature = "std"))]
use nalgebra::ComplexField as _; // sqrt, ln, sin_cos through libm

use nalgebra::Vector3;

use crate::drive::DriveSource;
use crate::drives_file::validate_motor;
use crate::error::{ModelError, Result};
use crate::friction::JointFriction;
use crate::model::{JointType, MotorSpec, Robot};

/// Constants of the sizing rule (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct AutoDriveRule {
    /// Gear ratio given to a revolute placeholder.
    pub gear_ratio_revolute: f64,
    /// Gear ratio given to a prismatic placeholder \[motor rad per joint m\].
    pub gear_ratio_prismatic: f64,
    /// Margin on the gravity bound (continuous and peak).
    pub gravity_margin: f64,
    /// Fraction of the voltage circle the back-EMF may take at the
    /// velocity limit.
    pub back_emf_fraction: f64,
    /// Velocity assumed where the model gives none \[rad/s\] (revolute).
    pub default_velocity_revolute: f64,
    /// Velocity assumed where the model gives none \[m/s\] (prismatic).
    pub default_velocity_prismatic: f64,
    /// Smallest stack-length scale of a motor.
    pub min_scale: f64,
    /// Viscous friction per N*m of `T_peak` \[s/rad\].
    pub viscous_per_torque: f64,
    /// Coulomb friction per N*m of `T_peak`.
    pub coulomb_per_torque: f64,
}

impl Default for AutoDriveRule {
    fn default() -> Self {
        Self {
            gear_ratio_revolute: 101.0,
            gear_ratio_prismatic: core::f64::consts::TAU / 0.005,
            gravity_margin: 1.5,
            back_emf_fraction: 0.8,
            default_velocity_revolute: core::f64::consts::PI,
            default_velocity_prismatic: 0.25,
            min_scale: 0.25,
            viscous_per_torque: 0.06,
            coulomb_per_torque: 0.05,
        }
    }
}

/// What `--drives auto` chose for one joint.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoDriveChoice {
    /// Joint name.
    pub joint: String,
    /// Bound of the gravity torque over the range \[N*m or N\].
    pub gravity_bound: f64,
    /// The effort limit of the model (`inf`: none).
    pub effort_limit: f64,
    /// Gear ratio (chosen, or the model's).
    pub gear_ratio: f64,
    /// Whether the gear ratio was chosen here (a placeholder) or kept.
    pub gear_chosen: bool,
    /// Reference motor scaled: `"A"` or `"B"` of the paper arm.
    pub base_motor: &'static str,
    /// Stack-length scale `s`.
    pub scale: f64,
    /// Winding factor `w` (1: the reference winding).
    pub winding: f64,
    /// Name of the motor in the model's `motors` (`auto-<joint>`).
    pub motor: String,
    /// The motor.
    pub spec: MotorSpec,
    /// Rotor inertia \[kg*m^2\], motor side.
    pub rotor_inertia: f64,
    /// Joint-side torque at the maximum current, `r Kt I_max`.
    pub peak_torque: f64,
    /// Joint-side torque at the rated current, `r Kt I_rated`.
    pub rated_torque: f64,
    /// Joint-side velocity at which the back-EMF fills the voltage circle.
    pub no_load_velocity: f64,
    /// Friction set by the rule (`None`: the model's kept).
    pub friction: Option<JointFriction>,
}

/// Everything `--drives auto` chose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AutoDriveReport {
    /// One entry per joint it sized (model order).
    pub choices: Vec<AutoDriveChoice>,
}

impl AutoDriveReport {
    /// The table the CLI prints: one line per joint sized.
    pub fn table(&self) -> String {
        let w = self
            .choices
            .iter()
            .map(|c| c.joint.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let mut s = String::new();
        if self.choices.is_empty() {
            s.push_str("drives auto: every joint has its drive and motor; nothing sized\n");
            return s;
        }
        let _ = writeln!(
            s,
            "drives auto: {} joint(s) sized (rule: docs/drives.md)",
            self.choices.len()
        );
        let _ = writeln!(
            s,
            "  {:<w$} {:>9} {:>9} {:>7} {:>4} {:>5} {:>5} {:>9} {:>9} {:>8} {:>9} {:>7} {:>7}",
            "joint",
            "G_max",
            "effort",
            "r",
            "ref",
            "s",
            "w",
            "T_peak",
            "T_rated",
            "v_max",
            "Jm",
            "Fv",
            "Fc"
        );
        for c in &self.choices {
            let (fv, fc) = c.friction.map_or(("model".into(), "model".into()), |f| {
                (
                    format!("{:.2}", f.viscous),
                    format!("{:.2}", f.coulomb_positive),
                )
            });
            let _ = writeln!(
                s,
                "  {:<w$} {:>9.2} {:>9.1} {:>7.1} {:>4} {:>5.2} {:>5.2} {:>9.1} {:>9.1} {:>8.2} {:>9.2e} {:>7} {:>7}",
                c.joint,
                c.gravity_bound,
                c.effort_limit,
                c.gear_ratio,
                c.base_motor,
                c.scale,
                c.winding,
                c.peak_torque,
                c.rated_torque,
                c.no_load_velocity,
                c.rotor_inertia,
                fv,
                fc
            );
        }
        let _ = writeln!(
            s,
            "  (G_max: gravity bound over the range; T_*: joint side at max / rated current; v_max: back-EMF limit; N*m, rad/s, kg*m^2)"
        );
        s
    }
}

/// The torque constant `Kt = 1.5 p psi` \[N*m/A\] (amplitude-invariant dq,
/// surface magnets: `Te = Kt iq`).
pub(crate) fn torque_constant(m: &MotorSpec) -> f64 {
    1.5 * f64::from(m.pole_pairs) * m.flux_linkage
}

/// An upper bound of each joint's gravity torque (force, for a prismatic
/// joint) over every configuration within the limits \[N*m or N\].
///
/// For a revolute joint `j`: the torque is `a . sum_b (r_b x m_b g)` over
/// the bodies `b` it carries (`r_b` from the joint's axis to `b`'s centre
/// of mass), at most `|g x a| sum_b m_b L_b`, with `L_b` the length of the
/// kinematic path from joint `j` to `b`'s centre of mass (the sum of the
/// joint offsets on the way, each prismatic joint's largest travel, and the
/// centre of mass offset), which no configuration exceeds. `|g x a|` is
/// exact for a joint attached to the base (its axis never moves: 0 for a
/// vertical base joint) and `|g|` otherwise. For a prismatic joint: the
/// carried mass times `|g . a|` (base joint) or `|g|`. The bound is reached
/// when the chain stretches out perpendicular to gravity, which a
/// shoulder joint can do. `+inf` when a prismatic joint on the way has no
/// position limit.
pub fn gravity_torque_bounds(robot: &Robot) -> Vec<f64> {
    let n = robot.dof();
    let g = robot.gravity;
    let gn = g.norm();
    let travel: Vec<f64> = (0..n)
        .map(|k| match robot.bodies[k].kind {
            JointType::Revolute => 0.0,
            JointType::Prismatic => {
                let l = robot.limits[k];
                l.lower.abs().max(l.upper.abs())
            }
        })
        .collect();
    (0..n)
        .map(|j| {
            let bj = &robot.bodies[j];
            let axis: Vector3<f64> = bj.rot0.column(2).into();
            let mut total = 0.0;
            let mut mass = 0.0;
            for b in j..n {
                // path from joint j to body b (b in j's subtree)
                let mut len = 0.0;
                let mut k = b;
                let mut inside = false;
                loop {
                    if k == j {
                        inside = true;
                        break;
                    }
                    len += robot.bodies[k].pos0.norm() + travel[k];
                    match robot.bodies[k].parent {
                        Some(p) if p >= j => k = p,
                        _ => break,
                    }
                }
                if !inside {
                    continue;
                }
                let body = &robot.bodies[b];
                mass += body.mass;
                total += body.mass * (len + body.com.norm());
            }
            let base = bj.parent.is_none();
            match bj.kind {
                JointType::Revolute => {
                    let gp = if base { g.cross(&axis).norm() } else { gn };
                    gp * total
                }
                JointType::Prismatic => {
                    let ga = if base { g.dot(&axis).abs() } else { gn };
                    ga * mass
                }
            }
        })
        .collect()
}

/// The paper arm's motors A and B and their rotor inertias (joints 1 and
/// 4 of its model file), the references of the rule.
fn references() -> Result<[(&'static str, MotorSpec, f64); 2]> {
    let p = Robot::paper_arm();
    let get = |name: &'static str, joint: usize| -> Result<(&'static str, MotorSpec, f64)> {
        let m = p.motors.get(name).cloned().ok_or_else(|| {
            ModelError::AutoDrive(format!("the paper arm's model has no motor {name}"))
        })?;
        Ok((name, m, p.drive[joint].rotor_inertia))
    };
    Ok([get("B", 3)?, get("A", 0)?])
}

/// A reference motor scaled for one joint.
struct Scaled {
    base: &'static str,
    spec: MotorSpec,
    /// The reference's rotor inertia \[kg*m^2\] (times `s` for the joint's).
    jm0: f64,
    s: f64,
    w: f64,
}

/// Step 3 of the rule: the reference needing the least scaling, scaled in
/// stack length for `t_peak` / `t_cont` at gear `r`, rewound for the
/// back-EMF at velocity `v`.
fn scale_motor(
    refs: &[(&'static str, MotorSpec, f64); 2],
    rule: &AutoDriveRule,
    t_peak: f64,
    t_cont: f64,
    r: f64,
    v: f64,
) -> Scaled {
    let fit = |m: &MotorSpec| {
        let kt = torque_constant(m);
        (t_peak / (r * kt * m.max_current)).max(t_cont / (r * kt * m.rated_current))
    };
    // the reference that needs the least scaling, either way
    let (sb, sa) = (fit(&refs[0].1), fit(&refs[1].1));
    let (base, spec0, jm0) = if sb.ln().abs() <= sa.ln().abs() {
        &refs[0]
    } else {
        &refs[1]
    };
    let s = fit(spec0).max(rule.min_scale);
    let p = f64::from(spec0.pole_pairs);
    let e_max = rule.back_emf_fraction * spec0.dc_bus_voltage / 3f64.sqrt();
    let e = p * r * v * spec0.flux_linkage * s;
    let w = if e > e_max { e_max / e } else { 1.0 };
    Scaled {
        base,
        spec: MotorSpec {
            pole_pairs: spec0.pole_pairs,
            rs: spec0.rs * s * w * w,
            ld: spec0.ld * s * w * w,
            lq: spec0.lq * s * w * w,
            flux_linkage: spec0.flux_linkage * s * w,
            rated_current: spec0.rated_current / w,
            max_current: spec0.max_current / w,
            dc_bus_voltage: spec0.dc_bus_voltage,
            viscous_damping: spec0.viscous_damping,
        },
        jm0: *jm0,
        s,
        w,
    }
}

impl Robot {
    /// [`Robot::with_auto_drives_rule`] with the default rule.
    pub fn with_auto_drives(&self) -> Result<(Robot, AutoDriveReport)> {
        self.with_auto_drives_rule(&AutoDriveRule::default())
    }

    /// The same robot with a drive sized by `rule` for every joint whose
    /// drive is a [`DriveSource::Placeholder`] (gear, motor, rotor inertia;
    /// source [`DriveSource::Auto`]) or that has no motor (a motor for its
    /// gear ratio; its source kept), and friction by the rule where the
    /// model gives no Coulomb friction (viscous and Coulomb both from the
    /// rule then: a lone URDF `damping` is a simulator's numerical damping). Joints with a drive and a motor are untouched.
    ///
    /// # Errors
    /// [`ModelError::AutoDrive`] when a joint's gravity load cannot be
    /// bounded (a prismatic joint without position limits on the way).
    pub fn with_auto_drives_rule(&self, rule: &AutoDriveRule) -> Result<(Robot, AutoDriveReport)> {
        let refs = references()?;
        let bounds = gravity_torque_bounds(self);
        let mut raw = self.raw.clone();
        let mut motors = self.motors.clone();
        let mut report = AutoDriveReport::default();
        let moving: Vec<usize> = (0..raw.len()).filter(|&i| raw[i].kind.is_some()).collect();
        for (j, &ri) in moving.iter().enumerate() {
            let placeholder = self.is_placeholder_drive(j);
            let has_motor = self.drive[j]
                .motor
                .as_ref()
                .is_some_and(|m| self.motors.contains_key(m));
            if !placeholder && has_motor {
                continue;
            }
            let name = self.joint_names[j].clone();
            let g = bounds[j];
            if !g.is_finite() {
                return Err(ModelError::AutoDrive(format!(
                    "joint {name}: its gravity load has no bound (a prismatic joint it carries has no position limits); give its drive in a drives file"
                )));
            }
            let kind = self.bodies[j].kind;
            let lim = self.limits[j];
            let effort = lim.effort;
            let t_cont = rule.gravity_margin * g;
            let t_peak = if effort.is_finite() {
                effort.max(t_cont)
            } else {
                t_cont
            };
            let r = if placeholder {
                match kind {
                    JointType::Revolute => rule.gear_ratio_revolute,
                    JointType::Prismatic => rule.gear_ratio_prismatic,
                }
            } else {
                self.drive[j].gear_ratio
            };
            let v = if lim.velocity.is_finite() && lim.velocity > 0.0 {
                lim.velocity
            } else {
                match kind {
                    JointType::Revolute => rule.default_velocity_revolute,
                    JointType::Prismatic => rule.default_velocity_prismatic,
                }
            };
            let Scaled {
                base,
                spec,
                jm0,
                s,
                w,
            } = scale_motor(&refs, rule, t_peak, t_cont, r, v);
            let p = f64::from(spec.pole_pairs);
            let motor = format!("auto-{name}");
            validate_motor(&motor, &spec)?;
            let kt = torque_constant(&spec);
            let rj = &mut raw[ri];
            let jm = if placeholder || rj.drive.rotor_inertia == 0.0 {
                jm0 * s
            } else {
                rj.drive.rotor_inertia
            };
            rj.drive.gear_ratio = r;
            rj.drive.rotor_inertia = jm;
            rj.drive.motor = Some(motor.clone());
            if placeholder {
                rj.drive_source = DriveSource::Auto;
            }
            // No Coulomb friction means the model gives none: every geared
            // joint has it. A URDF's lone `damping` (Panda's 0.003) is a
            // simulator's numerical damping, not a joint's friction.
            let f = &rj.friction;
            let frictionless =
                f.coulomb_positive == 0.0 && f.coulomb_negative == 0.0 && f.stribeck.is_none();
            let friction = frictionless.then(|| {
                JointFriction::new(
                    rule.viscous_per_torque * t_peak,
                    rule.coulomb_per_torque * t_peak,
                )
            });
            if let Some(f) = friction {
                rj.friction = f;
            }
            report.choices.push(AutoDriveChoice {
                joint: name,
                gravity_bound: g,
                effort_limit: effort,
                gear_ratio: r,
                gear_chosen: placeholder,
                base_motor: base,
                scale: s,
                winding: w,
                motor: motor.clone(),
                peak_torque: r * kt * spec.max_current,
                rated_torque: r * kt * spec.rated_current,
                no_load_velocity: spec.dc_bus_voltage / 3f64.sqrt() / (p * spec.flux_linkage * r),
                spec: spec.clone(),
                rotor_inertia: jm,
                friction,
            });
            motors.insert(motor, spec);
        }
        let robot = self.rebuilt(raw, motors, self.encoder_counts_per_rev)?;
        Ok((robot, report))
    }
}

impl Robot {
    /// Checks that the loop can drive every joint: each has a motor the
    /// model lists, and no placeholder drive (r = 1, nothing gave one) is
    /// too weak to hold the arm: its motor's peak torque `r Kt I_max` must
    /// reach the joint's gravity bound over its range
    /// ([`gravity_torque_bounds`], which bounds every start pose too).
    ///
    /// # Errors
    /// [`ModelError::NoMotor`] or [`ModelError::PlaceholderDrive`], naming
    /// the first joint that fails.
    pub fn check_drives(&self) -> Result<()> {
        let mut bounds: Option<Vec<f64>> = None;
        for (j, d) in self.drive.iter().enumerate() {
            let joint = &self.joint_names[j];
            let source = self.drive_source[j];
            let no_motor = |detail: String| ModelError::NoMotor {
                joint: joint.clone(),
                detail,
                drive_source: source.name(),
                gear_ratio: d.gear_ratio,
            };
            let m = match &d.motor {
                None => return Err(no_motor(String::new())),
                Some(name) => self.motors.get(name).ok_or_else(|| {
                    no_motor(format!(
                        " (motor type {name:?} is not in the model's motors)"
                    ))
                })?,
            };
            if self.is_placeholder_drive(j) {
                let g = bounds.get_or_insert_with(|| gravity_torque_bounds(self))[j];
                let peak = d.gear_ratio * torque_constant(m) * m.max_current;
                if peak.is_nan() || peak < g {
                    return Err(ModelError::PlaceholderDrive {
                        joint: joint.clone(),
                        gear_ratio: d.gear_ratio,
                        peak_torque: peak,
                        gravity_bound: g,
                    });
                }
            }
        }
        Ok(())
    }
}

impl Robot {
    /// Whether joint `j`'s drive is a placeholder: nothing gave one
    /// ([`DriveSource::Placeholder`]), or the URDF's transmission carries
    /// the reduction-1 stand-in that most URDFs in the wild do (r = 1, no
    /// rotor inertia, no motor).
    pub fn is_placeholder_drive(&self, j: usize) -> bool {
        let d = &self.drive[j];
        match self.drive_source[j] {
            DriveSource::Placeholder => true,
            DriveSource::Urdf => d.gear_ratio == 1.0 && d.rotor_inertia == 0.0 && d.motor.is_none(),
            _ => false,
        }
    }
}
