//! The zero-force-drag compensator, eq (9)-(10) and (13)-(16) of the paper.
//!
//! Given the estimated joint state it returns the motor-side torque that
//! makes the arm feel weightless:
//!
//! ```text
//! tau_m = T (kg G + ki (H qdd + C qd) + kv Fv qd + kc N s(qd)) + ki Jm r qdd,   T = diag(1/r)
//! ```
//!
//! with per-term gains `kg` (gravity), `ki` (inertial, including
//! Coriolis/centrifugal and the rotor), `kv` (viscous), `kc` (Coulomb) and a
//! sign function `s` ([`SignModel`]). `N` is the Coulomb level of the
//! direction of motion, `Fc + mu |G_j(q)|` when the model's friction has a
//! load coefficient `mu` ([`JointFriction::load`]; the model's own gravity
//! `G(q)`, with gain 1, computed in the same call), and the Stribeck excess
//! if the model has one; [`Compensator::coulomb_levels`] gives a joint's
//! levels at the last computed state. The three presets of [`Mode`] are the
//! classical gravity-only drag, what the paper says the maker ships (gravity
//! and friction), and the paper's full model.
//!
//! One call runs a split RNEA (an inertial channel `H qdd` and a velocity
//! channel `C qd` sharing the joint transforms) and the composite gravity
//! pass, so the breakdown by term comes without a second pass over the arm.

use crate::prelude::*;
use nalgebra::{DVector, Vector3};

use crate::dynamics::{joint_transforms_local, rot_mul, rot_tr_mul};
use crate::error::{ModelError, Result, UnknownName};
use crate::friction::{JointFriction, SignModel};
use crate::model::{Body, JointType, Robot};
use crate::workspace::{check_input, Workspace};

/// Preset compensation modes.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[strum(
    serialize_all = "kebab-case",
    parse_err_ty = UnknownName,
    parse_err_fn = unknown_mode
)]
pub enum Mode {
    /// Gravity only: the classical drag (gains 1, 0, 0, 0).
    Gravity,
    /// Gravity and friction: what the paper says the maker ships (1, 1, 1, 0).
    GravityFriction,
    /// The paper's full model: gravity, friction, inertia, Coriolis and rotor.
    #[default]
    Full,
}

impl Mode {
    /// The mode's name as the CLI spells it: `gravity`, `gravity-friction`, `full`.
    pub fn name(&self) -> &'static str {
        self.into()
    }

    /// All modes.
    pub const ALL: [Mode; 3] = [Mode::Gravity, Mode::GravityFriction, Mode::Full];
}

fn unknown_mode(s: &str) -> UnknownName {
    UnknownName::new("mode", s, <Mode as strum::VariantNames>::VARIANTS)
}

/// Per-term compensation gains (dimensionless; 1 = the model's value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Gravity gain.
    pub gravity: f64,
    /// Viscous friction gain.
    pub viscous: f64,
    /// Coulomb friction gain.
    pub coulomb: f64,
    /// Inertial gain: `H qdd`, `C qd` and the rotor term.
    pub inertia: f64,
}

impl Gains {
    /// The gains of a preset mode.
    pub fn for_mode(mode: Mode) -> Self {
        let (g, f, i) = match mode {
            Mode::Gravity => (1.0, 0.0, 0.0),
            Mode::GravityFriction => (1.0, 1.0, 0.0),
            Mode::Full => (1.0, 1.0, 1.0),
        };
        Self {
            gravity: g,
            viscous: f,
            coulomb: f,
            inertia: i,
        }
    }

    fn validate(&self) -> Result<()> {
        for (what, v) in [
            ("gravity gain", self.gravity),
            ("viscous gain", self.viscous),
            ("coulomb gain", self.coulomb),
            ("inertia gain", self.inertia),
        ] {
            if !v.is_finite() {
                return Err(ModelError::InvalidParameter {
                    what,
                    name: "compensator".into(),
                    value: v,
                    reason: "must be finite",
                });
            }
        }
        Ok(())
    }
}

/// The compensator's output for one state: the motor-side command and its
/// breakdown by term. Term vectors are joint side \[N*m\], gains applied, and
/// sum to `tau_joint`; `tau_motor = tau_joint / r` per joint.
#[derive(Clone, Debug)]
pub struct Terms {
    /// Gravity `kg G(q)`.
    pub gravity: DVector<f64>,
    /// Coulomb `kc N s(qd)` (Stribeck and the load term `mu |G(q)|`
    /// included, if the model has them).
    pub coulomb: DVector<f64>,
    /// Viscous `kv Fv qd`.
    pub viscous: DVector<f64>,
    /// Inertial `ki H(q) qdd`.
    pub inertial: DVector<f64>,
    /// Coriolis and centrifugal `ki C(q, qd) qd`.
    pub coriolis: DVector<f64>,
    /// Rotor inertia seen at the joint `ki Jm r^2 qdd` (= r x the motor's `Jm r qdd`).
    pub rotor: DVector<f64>,
    /// Sum of the terms, joint side.
    pub tau_joint: DVector<f64>,
    /// The command, motor side: `tau_joint / r`.
    pub tau_motor: DVector<f64>,
    /// The model's own joint torque with every gain at 1 (rigid body,
    /// friction with this sign model, rotor), whatever the gains: what the
    /// arm needs to follow `(q, qd, qdd)` by the model. A controller compares
    /// it with the torque the motors deliver to estimate external (operator)
    /// torque.
    pub nominal_joint: DVector<f64>,
    /// The model's gravity `G(q)` with gain 1, whatever the gains (the fall
    /// detector's hypothesis of a mass error).
    pub nominal_gravity: DVector<f64>,
    /// The model's `G(q) + C(q, qd) qd + F(qd)` with every gain at 1:
    /// `nominal_joint` without the acceleration's `H qdd` and rotor terms
    /// (a momentum observer's input).
    pub nominal_nonlinear: DVector<f64>,
}

impl Terms {
    fn zeros(n: usize) -> Self {
        let z = DVector::zeros(n);
        Self {
            gravity: z.clone(),
            coulomb: z.clone(),
            viscous: z.clone(),
            inertial: z.clone(),
            coriolis: z.clone(),
            rotor: z.clone(),
            tau_joint: z.clone(),
            tau_motor: z.clone(),
            nominal_joint: z.clone(),
            nominal_gravity: z.clone(),
            nominal_nonlinear: z,
        }
    }
}

/// The zero-force-drag compensator: owns its model, gains and buffers; one
/// [`Compensator::compute`] per control tick, no allocation.
#[derive(Clone, Debug)]
pub struct Compensator {
    robot: Robot,
    ws: Workspace,
    /// The gains of each joint.
    gains: Vec<Gains>,
    mode: Mode,
    sign: SignModel,
    friction: Vec<JointFriction>,
    out: Terms,
}

impl Compensator {
    /// A compensator for `robot` with the gains of `mode`, the model's own
    /// friction and a smooth sign `tanh(qd / 0.01 rad/s)`.
    pub fn new(robot: &Robot, mode: Mode) -> Self {
        let n = robot.dof();
        Self {
            robot: robot.clone(),
            ws: Workspace::new(robot),
            gains: vec![Gains::for_mode(mode); n],
            mode,
            sign: SignModel::Tanh {
                velocity_scale: 0.01,
            },
            friction: robot.friction().to_vec(),
            out: Terms::zeros(n),
        }
    }

    /// Replaces the gains of every joint (the mode's name is kept for
    /// reporting).
    pub fn with_gains(mut self, gains: Gains) -> Result<Self> {
        gains.validate()?;
        self.gains.fill(gains);
        Ok(self)
    }

    /// Replaces the gains joint by joint: `gains[i]` for joint `i` (a
    /// calibration that found one joint's friction wrong, say).
    pub fn with_joint_gains(mut self, gains: &[Gains]) -> Result<Self> {
        if gains.len() != self.robot.dof() {
            return Err(ModelError::DofMismatch {
                what: "joint gains",
                expected: self.robot.dof(),
                found: gains.len(),
            });
        }
        for g in gains {
            g.validate()?;
        }
        self.gains.copy_from_slice(gains);
        Ok(self)
    }

    /// Replaces the sign model of the Coulomb term.
    pub fn with_sign_model(mut self, sign: SignModel) -> Result<Self> {
        sign.validate()?;
        self.sign = sign;
        Ok(self)
    }

    /// Replaces the friction model the compensator uses (e.g. identified).
    pub fn with_friction(mut self, friction: &[JointFriction]) -> Result<Self> {
        if friction.len() != self.robot.dof() {
            return Err(ModelError::DofMismatch {
                what: "friction",
                expected: self.robot.dof(),
                found: friction.len(),
            });
        }
        for (f, n) in friction.iter().zip(self.robot.joint_names()) {
            f.validate(n)?;
        }
        self.friction = friction.to_vec();
        Ok(self)
    }

    /// The gains in use: the first joint's, which are every joint's unless
    /// [`Compensator::with_joint_gains`] set them apart.
    pub fn gains(&self) -> Gains {
        self.gains[0]
    }

    /// The gains of each joint.
    pub fn joint_gains(&self) -> &[Gains] {
        &self.gains
    }

    /// The preset the compensator was made from.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The sign model in use.
    pub fn sign_model(&self) -> SignModel {
        self.sign
    }

    /// The model.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The last output.
    pub fn terms(&self) -> &Terms {
        &self.out
    }

    /// The friction model in use, one per joint.
    pub fn friction(&self) -> &[JointFriction] {
        &self.friction
    }

    /// Joint `j`'s Coulomb and static (breakaway) levels \[N*m\] for the
    /// direction of `direction` (`>= 0`: positive), at the state of the last
    /// [`Compensator::compute`] (its gravity `G_j(q)`, the load torque of
    /// the load term): `(Fc + mu |G_j|, Fs + mu |G_j|)`, `Fs = Fc` without a
    /// Stribeck term ([`JointFriction::levels`]); the model's, without the
    /// Coulomb gain. Before any `compute`, at `G = 0`. Panics if `j` is not
    /// a joint.
    pub fn coulomb_levels(&self, j: usize, direction: f64) -> (f64, f64) {
        self.friction[j].levels(direction, self.out.nominal_gravity[j])
    }

    /// Computes the motor-side torque for the estimated state (`q` \[rad\],
    /// `qd` \[rad/s\], `qdd` \[rad/s^2\]) and its breakdown by term.
    pub fn compute(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<&Terms> {
        let n = self.robot.dof();
        check_input("q", n, q)?;
        check_input("qd", n, qd)?;
        check_input("qdd", n, qdd)?;
        let (robot, ws) = (&self.robot, &mut self.ws);
        joint_transforms_local(robot, ws, q);
        split_rnea(robot, ws, qd, qdd);
        let gains = &self.gains[..n];
        let sign = &self.sign;
        // every slice cut to n, so the loop carries no bounds checks
        let (fr, dr) = (&self.friction[..n], &robot.drive[..n]);
        let (qd, qdd) = (&qd[..n], &qdd[..n]);
        let (gv, hqv, cqv) = (
            &ws.gravity.as_slice()[..n],
            &ws.tau_inertial.as_slice()[..n],
            &ws.tau_velocity.as_slice()[..n],
        );
        let o = &mut self.out;
        let og = &mut o.gravity.as_mut_slice()[..n];
        let oi = &mut o.inertial.as_mut_slice()[..n];
        let oc = &mut o.coriolis.as_mut_slice()[..n];
        let ov = &mut o.viscous.as_mut_slice()[..n];
        let ocl = &mut o.coulomb.as_mut_slice()[..n];
        let or = &mut o.rotor.as_mut_slice()[..n];
        let otj = &mut o.tau_joint.as_mut_slice()[..n];
        let onj = &mut o.nominal_joint.as_mut_slice()[..n];
        let otm = &mut o.tau_motor.as_mut_slice()[..n];
        let ong = &mut o.nominal_gravity.as_mut_slice()[..n];
        let onl = &mut o.nominal_nonlinear.as_mut_slice()[..n];
        for i in 0..n {
            let (f, d, k) = (&fr[i], &dr[i], gains[i]);
            // the model's terms once, then the gains
            let viscous = f.viscous_torque(qd[i]);
            let coulomb = f.coulomb_torque_loaded(qd[i], sign, gv[i]);
            let rotor = d.reflected_inertia() * qdd[i];
            let (g, hq, cq) = (gv[i], hqv[i], cqv[i]);
            og[i] = k.gravity * g;
            oi[i] = k.inertia * hq;
            oc[i] = k.inertia * cq;
            ov[i] = k.viscous * viscous;
            ocl[i] = k.coulomb * coulomb;
            or[i] = k.inertia * rotor;
            let t = k.gravity * g
                + k.inertia * (hq + cq + rotor)
                + k.viscous * viscous
                + k.coulomb * coulomb;
            otj[i] = t;
            onj[i] = g + hq + cq + viscous + coulomb + rotor;
            ong[i] = g;
            onl[i] = g + cq + viscous + coulomb;
            otm[i] = t / d.gear_ratio;
        }
        Ok(&self.out)
    }
}

/// RNEA split into an inertial channel (`H qdd` into `ws.tau_inertial`) and a
/// velocity channel (`C qd` into `ws.tau_velocity`), and the gravity torque `G` into
/// `ws.gravity` from composite masses and first moments (as
/// [`gravity_passes`](crate::dynamics) does), all in the same two passes over
/// the arm.
fn split_rnea(robot: &Robot, ws: &mut Workspace, qd: &[f64], qdd: &[f64]) {
    let n = robot.dof();
    if robot.revolute_chain() {
        match n {
            6 => return split_rnea_chain::<6>(robot, ws, qd, qdd),
            7 => return split_rnea_chain::<7>(robot, ws, qd, qdd),
            _ => {}
        }
    }
    for i in 0..n {
        let b = &robot.bodies[i];
        let cs = ws.cs[i];
        let p = ws.pos[i];
        let z3 = Vector3::zeros();
        let (wp, wdp_v, ap_v, wdp_i, ap_i) = match b.parent {
            None => (z3, z3, z3, z3, z3),
            Some(k) => (
                ws.w[k],
                ws.wd[k],
                ws.a[k],
                ws.wd_inertial[k],
                ws.a_inertial[k],
            ),
        };
        let we = rot_tr_mul(b, cs, &wp);
        // the parents' accelerations last: they are on the chains from base to tip
        let av = rot_tr_mul(b, cs, &((wdp_v.cross(&p) + wp.cross(&wp.cross(&p))) + ap_v));
        let ai = rot_tr_mul(b, cs, &(wdp_i.cross(&p) + ap_i));
        let wdv_e = rot_tr_mul(b, cs, &wdp_v);
        let wdi_e = rot_tr_mul(b, cs, &wdp_i);
        // gravity in the body frame (kept in ws.f, unused by these passes)
        let gp = match b.parent {
            None => robot.gravity,
            Some(k) => ws.f[k],
        };
        ws.f[i] = rot_tr_mul(b, cs, &gp);
        ws.mc[i] = b.mass;
        ws.hc[i] = b.h;
        let v = qd[i];
        let (w, wdv, av, wdi, ai) = match b.kind {
            JointType::Revolute => (
                Vector3::new(we.x, we.y, we.z + v),
                Vector3::new(wdv_e.x + we.y * v, wdv_e.y - we.x * v, wdv_e.z),
                av,
                Vector3::new(wdi_e.x, wdi_e.y, wdi_e.z + qdd[i]),
                ai,
            ),
            JointType::Prismatic => (
                we,
                wdv_e,
                av + 2.0 * Vector3::new(we.y * v, -we.x * v, 0.0),
                wdi_e,
                ai + Vector3::new(0.0, 0.0, qdd[i]),
            ),
        };
        ws.w[i] = w;
        ws.wd[i] = wdv;
        ws.a[i] = av;
        ws.wd_inertial[i] = wdi;
        ws.a_inertial[i] = ai;
        let h = b.h;
        let io = &b.inertia_o;
        ws.f_velocity[i] = av * b.mass + wdv.cross(&h) + w.cross(&w.cross(&h));
        ws.m_velocity[i] = io * wdv + w.cross(&(io * w)) + h.cross(&av);
        ws.f_inertial[i] = ai * b.mass + wdi.cross(&h);
        ws.m_inertial[i] = io * wdi + h.cross(&ai);
    }
    let tau2 = &mut ws.tau_inertial.as_mut_slice()[..n];
    let tau3 = &mut ws.tau_velocity.as_mut_slice()[..n];
    let gravity = &mut ws.gravity.as_mut_slice()[..n];
    for i in (0..n).rev() {
        let b = &robot.bodies[i];
        let (f2, m2, f3, m3) = (
            ws.f_inertial[i],
            ws.m_inertial[i],
            ws.f_velocity[i],
            ws.m_velocity[i],
        );
        let (hc, g, mc) = (ws.hc[i], ws.f[i], ws.mc[i]);
        match b.kind {
            JointType::Revolute => {
                tau2[i] = m2.z;
                tau3[i] = m3.z;
                gravity[i] = -(hc.x * g.y - hc.y * g.x);
            }
            JointType::Prismatic => {
                tau2[i] = f2.z;
                tau3[i] = f3.z;
                gravity[i] = -mc * g.z;
            }
        }
        if let Some(k) = b.parent {
            let cs = ws.cs[i];
            let p = ws.pos[i];
            ws.mc[k] += mc;
            ws.hc[k] += rot_mul(b, cs, &hc) + p * mc;
            let rf2 = rot_mul(b, cs, &f2);
            let rf3 = rot_mul(b, cs, &f3);
            // the children's moments last: they are on the chains from tip to base
            ws.m_inertial[k] = (ws.m_inertial[k] + p.cross(&rf2)) + rot_mul(b, cs, &m2);
            ws.f_inertial[k] += rf2;
            ws.m_velocity[k] = (ws.m_velocity[k] + p.cross(&rf3)) + rot_mul(b, cs, &m3);
            ws.f_velocity[k] += rf3;
        }
    }
}

/// [`split_rnea`] for a serial chain of `N` revolute joints: the parent's
/// velocities and accelerations carried in registers, the base body's zero
/// parent motion and the base's unused force and moment left out, and the
/// composite first moment updated from its precomputed constant part
/// (`crba_moment0`: the parent's own `h` plus the subtree mass times the
/// offset).
fn split_rnea_chain<const N: usize>(robot: &Robot, ws: &mut Workspace, qd: &[f64], qdd: &[f64]) {
    let bodies: &[Body; N] = robot.bodies[..N].try_into().expect("N bodies");
    let cs: [(f64, f64); N] = ws.cs[..N].try_into().expect("N joints");
    let pos: [Vector3<f64>; N] = ws.pos[..N].try_into().expect("N joints");
    let (qd, qdd) = (&qd[..N], &qdd[..N]);
    let z3 = Vector3::zeros();
    // forces and moments of the inertial (2) and velocity (3) channels,
    // gravity in each body frame
    let (mut f2, mut m2, mut f3, mut m3, mut g) = ([z3; N], [z3; N], [z3; N], [z3; N], [z3; N]);
    // the base body: its parent, the fixed base, neither turns nor accelerates
    let b = &bodies[0];
    let mut w = Vector3::new(0.0, 0.0, qd[0]);
    let mut wdv = z3;
    let mut av = z3;
    let mut wdi = Vector3::new(0.0, 0.0, qdd[0]);
    let mut ai = z3;
    g[0] = rot_tr_mul(b, cs[0], &robot.gravity);
    for i in 0..N {
        let b = &bodies[i];
        if i > 0 {
            let (c, p) = (cs[i], pos[i]);
            // the parents' accelerations last: they are on the chains from base to tip
            let avn = rot_tr_mul(b, c, &((wdv.cross(&p) + w.cross(&w.cross(&p))) + av));
            let ain = rot_tr_mul(b, c, &(wdi.cross(&p) + ai));
            let we = rot_tr_mul(b, c, &w);
            let wdv_e = rot_tr_mul(b, c, &wdv);
            let wdi_e = rot_tr_mul(b, c, &wdi);
            g[i] = rot_tr_mul(b, c, &g[i - 1]);
            let v = qd[i];
            w = Vector3::new(we.x, we.y, we.z + v);
            wdv = Vector3::new(wdv_e.x + we.y * v, wdv_e.y - we.x * v, wdv_e.z);
            wdi = Vector3::new(wdi_e.x, wdi_e.y, wdi_e.z + qdd[i]);
            av = avn;
            ai = ain;
        }
        let h = b.h;
        let io = &b.inertia_o;
        f3[i] = av * b.mass + wdv.cross(&h) + w.cross(&w.cross(&h));
        m3[i] = io * wdv + w.cross(&(io * w)) + h.cross(&av);
        f2[i] = ai * b.mass + wdi.cross(&h);
        m2[i] = io * wdi + h.cross(&ai);
    }
    let tau2 = &mut ws.tau_inertial.as_mut_slice()[..N];
    let tau3 = &mut ws.tau_velocity.as_mut_slice()[..N];
    let gravity = &mut ws.gravity.as_mut_slice()[..N];
    // composite first moment of the current body
    let mut hc = bodies[N - 1].h;
    for i in (1..N).rev() {
        let b = &bodies[i];
        let (c, p) = (cs[i], pos[i]);
        tau2[i] = m2[i].z;
        tau3[i] = m3[i].z;
        gravity[i] = -(hc.x * g[i].y - hc.y * g[i].x);
        let rf2 = rot_mul(b, c, &f2[i]);
        let rf3 = rot_mul(b, c, &f3[i]);
        let rm2 = rot_mul(b, c, &m2[i]);
        let rm3 = rot_mul(b, c, &m3[i]);
        hc = rot_mul(b, c, &hc) + b.crba_moment0;
        if i > 1 {
            // the children's moments last: they are on the chains from tip to base
            m2[i - 1] = (m2[i - 1] + p.cross(&rf2)) + rm2;
            f2[i - 1] += rf2;
            m3[i - 1] = (m3[i - 1] + p.cross(&rf3)) + rm3;
            f3[i - 1] += rf3;
        } else {
            // into the base body: only the torques about its axis are needed
            tau2[0] = (m2[0].z + (p.x * rf2.y - p.y * rf2.x)) + rm2.z;
            tau3[0] = (m3[0].z + (p.x * rf3.y - p.y * rf3.x)) + rm3.z;
        }
    }
    gravity[0] = -(hc.x * g[0].y - hc.y * g[0].x);
}
