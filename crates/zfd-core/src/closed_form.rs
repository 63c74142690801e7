//! Closed-form 3-joint Lagrangian model, eq (4) of the paper:
//!
//! ```text
//! tau = H(q) qdd + C(q) [qd1^2, qd2^2, qd3^2] + F(q) [qd1 qd2, qd1 qd3, qd2 qd3] + G(q)
//! ```
//!
//! * `H` the 3 x 3 joint-space inertia matrix (symmetric, kg*m^2),
//! * `C` the centrifugal coefficients, `C_ij = Gamma_ijj` (kg*m^2),
//! * `F` the Coriolis coefficients, `F_i,(jk) = 2 Gamma_ijk` for the pairs
//!   `(j, k) = (1, 2), (1, 3), (2, 3)` (kg*m^2),
//! * `G = dP/dq` the gravity torque (N*m),
//!
//! with `Gamma_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i)` the
//! Christoffel symbols, so that `C qd^2 + F qdqd` is exactly
//! [`coriolis_matrix`](crate::coriolis_matrix)` * qd`. Torques are joint
//! side, rigid bodies only (no friction, no rotor inertia) unless a method
//! says otherwise; angles in rad, SI units.
//!
//! Two models:
//!
//! * [`ClosedForm3`]: joints 1-3 of any MDH arm with joints 4.. locked at a
//!   chosen configuration and their links (plus an optional payload) lumped
//!   into link 3. The expressions were generated symbolically by
//!   `tools/gen_closed_form.py` (Lagrangian from the MDH kinematics, the
//!   MDH parameters, gravity and the 3 x 10 inertial parameters as
//!   symbols); the parameters are combined once, at construction, into
//!   derived constants, so a changed mass or payload needs no regeneration.
//!   Two generated variants: one specialised to the paper arm's kinematic
//!   pattern (alpha_1 = +90 deg, alpha_2 = 0, gravity along joint 1's axis;
//!   chosen at construction when the robot matches it exactly) and a general
//!   one for any other arm.
//! * [`PaperPlanarModel`]: the paper's printed planar model (six mass
//!   elements m1..m6, distances l2..l6), derived again and corrected; the
//!   differences from the print are listed in `docs/paper-errata.md`.

use crate::prelude::*;
#[cfg(not(feature = "std"))]
use nalgebra::ComplexField as _; // sqrt, ln, sin_cos through libm

mod generated;
mod paper;

use nalgebra::{ArrayStorage, Matrix3, Vector3};

use crate::compensator::Gains;
use crate::error::{ModelError, Result};
use crate::friction::{JointFriction, SignModel};
use crate::inertial::Inertial;
use crate::model::{JointType, MdhExtras, Robot};
use wide::f64x2;
use zfd_math as trig;

pub use paper::PaperPlanarModel;

use generated::{
    arm3_constants, arm3_hcfg, arm3_pair_constants, arm3_tau, elbow_constants, elbow_hcfg,
    elbow_pair_constants, elbow_tau, ARM3_NK, ARM3_NKP, ARM3_NP, ELBOW_NK, ELBOW_NKP, M3,
};

/// The generated code the model evaluates, with its derived constants.
///
/// Both variants come from the same derivation in `tools/gen_closed_form.py`;
/// the specialised one has the structural zeros of its twists and gravity
/// direction substituted before simplification, so it has fewer terms.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // built once; boxing would add an indirection per call
enum Kernel {
    /// Any twists alpha_1, alpha_2 and any gravity direction.
    General([f64; ARM3_NK], [f64x2; ARM3_NKP]),
    /// alpha_1 = +90 deg and alpha_2 = 0 exactly (joints 2, 3 parallel and
    /// perpendicular to joint 1, as on the paper arm), gravity along joint 1's axis.
    Elbow([f64; ELBOW_NK], [f64x2; ELBOW_NKP]),
}

/// The four coefficient blocks of eq (4) at one configuration.
///
/// Row `i` is joint `i + 1`'s equation. `f`'s columns are the velocity
/// products `[qd1 qd2, qd1 qd3, qd2 qd3]` in that order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eq4 {
    /// Inertia matrix `H(q)` \[kg*m^2\], symmetric positive definite.
    pub h: Matrix3<f64>,
    /// Centrifugal coefficients `C(q)` multiplying `[qd1^2, qd2^2, qd3^2]` \[kg*m^2\].
    pub c: Matrix3<f64>,
    /// Coriolis coefficients `F(q)` multiplying `[qd1 qd2, qd1 qd3, qd2 qd3]` \[kg*m^2\].
    pub f: Matrix3<f64>,
    /// Gravity torque `G(q)` \[N*m\].
    pub g: Vector3<f64>,
}

impl Eq4 {
    /// `tau = H qdd + C qd^2 + F qdqd + G` \[N*m\] for joint velocities `qd`
    /// \[rad/s\] and accelerations `qdd` \[rad/s^2\].
    #[inline]
    pub fn tau(&self, qd: &[f64; 3], qdd: &[f64; 3]) -> Vector3<f64> {
        self.h * Vector3::from(*qdd) + self.c * squares(qd) + self.f * products(qd) + self.g
    }

    /// The velocity part `C qd^2 + F qdqd` \[N*m\] (the Coriolis and
    /// centrifugal torque, = Christoffel-form `C(q, qd) qd`).
    #[inline]
    pub fn velocity_torque(&self, qd: &[f64; 3]) -> Vector3<f64> {
        self.c * squares(qd) + self.f * products(qd)
    }

    /// From the matrices as arrays of their columns (nalgebra's storage: no shuffling).
    #[inline]
    fn from_columns(h: M3, c: M3, f: M3, g: [f64; 3]) -> Self {
        Self {
            h: Matrix3::from_data(ArrayStorage(h)),
            c: Matrix3::from_data(ArrayStorage(c)),
            f: Matrix3::from_data(ArrayStorage(f)),
            g: Vector3::from(g),
        }
    }
}

/// `[qd1^2, qd2^2, qd3^2]`.
#[inline]
pub(crate) fn squares(qd: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(qd[0] * qd[0], qd[1] * qd[1], qd[2] * qd[2])
}

/// `[qd1 qd2, qd1 qd3, qd2 qd3]`.
#[inline]
pub(crate) fn products(qd: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(qd[0] * qd[1], qd[0] * qd[2], qd[1] * qd[2])
}

/// The closed-form dynamics of joints 1-3 of an MDH arm (eq (4)), with the
/// joints after the third locked and their links, plus an optional payload,
/// lumped into link 3 as one rigid body.
///
/// Equal to the general algorithms ([`rnea`](crate::rnea),
/// [`mass_matrix`](crate::mass_matrix), ...) run on
/// [`ClosedForm3::reduced_robot`] (to rounding, ~1e-15 relative), at a
/// fraction of the cost. Evaluation allocates nothing and cannot fail: the
/// inputs are fixed-size arrays; a non-finite input gives a non-finite result
/// (except `q1` when gravity is along joint 1's axis: nothing depends on it then).
///
/// Frames and conventions are the robot's: `q` are the model's joint
/// coordinates of joints 1-3 (the MDH `theta_offset` is added inside), the
/// gravity vector the robot's, in the base frame.
///
/// Two generated variants: when alpha_1 is exactly +90 deg, alpha_2 exactly
/// 0 and gravity exactly along joint 1's axis (the paper arm, upright), the
/// code specialised to that pattern (a fraction of the terms; see
/// [`ClosedForm3::is_specialised`]); otherwise the general code. Both keep
/// a, d, gravity and the inertial parameters as constants of the model.
#[derive(Clone, Debug)]
pub struct ClosedForm3 {
    kernel: Kernel,
    /// Whether gravity has a component perpendicular to joint 1's axis
    /// (then G depends on q1 and its sine and cosine are needed).
    g_horizontal: bool,
    offset: [f64; 3],
    inertials: [Inertial; 3],
    friction: [JointFriction; 3],
    gear_ratio: [f64; 3],
    rotor_inertia: [f64; 3],
    reduced: Robot,
}

impl ClosedForm3 {
    /// Builds the closed form of joints 1-3 of `robot`.
    ///
    /// * `robot` must have been built from an MDH table ([`Robot::mdh`] is
    ///   `Some`: [`Robot::from_mdh`], a JSON model, [`Robot::paper_arm`]),
    ///   with at least 3 joints, the first three revolute.
    /// * `locked`: the positions \[rad, or m for a prismatic joint\] at which
    ///   joints 4.. are held, one per joint after the third (`&[]` for a
    ///   3-joint arm; zeros for the default configuration).
    /// * `payload`: an extra rigid body attached to the last link, its
    ///   inertial given in the last joint's (the flange's) MDH frame.
    ///
    /// The links after the third and the payload are merged into link 3 once
    /// here; the inertial parameters are then combined into the closed
    /// form's constants.
    ///
    /// # Errors
    ///
    /// [`ModelError::InvalidParameter`] if the robot is not an MDH model or
    /// one of its first three joints is prismatic,
    /// [`ModelError::DofMismatch`] if it has fewer than 3 joints or `locked`
    /// has the wrong length, [`ModelError::NonFiniteParameter`] for a
    /// non-finite locked value, and the inertial checks' errors for a bad
    /// payload.
    pub fn new(robot: &Robot, locked: &[f64], payload: Option<&Inertial>) -> Result<Self> {
        let table = robot.mdh().ok_or_else(|| ModelError::InvalidParameter {
            what: "model kind",
            name: robot.name().to_string(),
            value: f64::NAN,
            reason: "the closed form needs a model built from an MDH table",
        })?;
        let n = robot.dof();
        if n < 3 || table.len() != n {
            return Err(ModelError::DofMismatch {
                what: "joints of the closed-form model (at least)",
                expected: 3,
                found: n.min(table.len()),
            });
        }
        let types = robot.joint_types();
        for (i, jt) in types.iter().take(3).enumerate() {
            if *jt != JointType::Revolute {
                return Err(ModelError::InvalidParameter {
                    what: "joint type",
                    name: robot.joint_names()[i].clone(),
                    value: f64::NAN,
                    reason: "joints 1-3 of the closed form must be revolute",
                });
            }
        }
        if locked.len() != n - 3 {
            return Err(ModelError::DofMismatch {
                what: "locked joint values",
                expected: n - 3,
                found: locked.len(),
            });
        }
        let mut links = robot.body_inertials();
        if let Some(p) = payload {
            p.validate("payload")?;
            links[n - 1] = links[n - 1].combined(p);
        }
        let extras = MdhExtras {
            limits: Some(robot.limits().to_vec()),
            friction: Some(robot.friction().to_vec()),
            drive: Some(robot.drive().to_vec()),
            motors: robot.motors().clone(),
            encoder_counts_per_rev: robot.encoder_counts_per_rev(),
            control_rate_hz: robot.control_rate_hz(),
        };
        let full = Robot::from_mdh(robot.name(), table, &links, robot.gravity(), extras)?;
        let lock: Vec<(&str, f64)> = robot.joint_names()[3..]
            .iter()
            .map(String::as_str)
            .zip(locked.iter().copied())
            .collect();
        let reduced = if lock.is_empty() {
            full
        } else {
            full.with_locked_joints(&lock)?
        };
        let bodies = reduced.body_inertials();
        let inertials = [bodies[0], bodies[1], bodies[2]];

        let g = robot.gravity();
        let (sa0, ca0) = table[0].alpha.sin_cos();
        // gravity in frame 1 at theta_1 = 0: RotX(alpha_0)^T g
        let g0 = [g[0], ca0 * g[1] + sa0 * g[2], -sa0 * g[1] + ca0 * g[2]];
        // with a component perpendicular to joint 1's axis, G depends on q1
        let g_horizontal = g0[0] != 0.0 || g0[1] != 0.0;

        let mut p = [0.0; ARM3_NP];
        let (sa1, ca1) = table[1].alpha.sin_cos();
        let (sa2, ca2) = table[2].alpha.sin_cos();
        p[..11].copy_from_slice(&[
            sa1, ca1, table[1].a, table[1].d, sa2, ca2, table[2].a, table[2].d, g0[0], g0[1], g0[2],
        ]);
        for (b, inr) in inertials.iter().enumerate() {
            let h = inr.first_moment();
            let io = inr.inertia_about_origin();
            let base = 11 + 10 * b;
            p[base..base + 10].copy_from_slice(&[
                inr.mass,
                h.x,
                h.y,
                h.z,
                io[(0, 0)],
                io[(1, 1)],
                io[(2, 2)],
                io[(0, 1)],
                io[(0, 2)],
                io[(1, 2)],
            ]);
        }
        // The specialised code only for exactly its pattern (the general code
        // is equal to rounding there too, just slower).
        let elbow = table[1].alpha == core::f64::consts::FRAC_PI_2
            && table[2].alpha == 0.0
            && !g_horizontal;
        let kernel = if elbow {
            let k = elbow_constants(&p);
            Kernel::Elbow(k, elbow_pair_constants(&k))
        } else {
            let k = arm3_constants(&p);
            Kernel::General(k, arm3_pair_constants(&k))
        };
        let friction = reduced.friction();
        let drive = reduced.drive();
        Ok(Self {
            kernel,
            g_horizontal,
            offset: [
                table[0].theta_offset,
                table[1].theta_offset,
                table[2].theta_offset,
            ],
            inertials,
            friction: [friction[0], friction[1], friction[2]],
            gear_ratio: [
                drive[0].gear_ratio,
                drive[1].gear_ratio,
                drive[2].gear_ratio,
            ],
            rotor_inertia: [
                drive[0].rotor_inertia,
                drive[1].rotor_inertia,
                drive[2].rotor_inertia,
            ],
            reduced,
        })
    }

    /// The 3-joint model the closed form is equivalent to: the robot with
    /// the payload merged into its last link and joints 4.. locked
    /// ([`Robot::with_locked_joints`]). Run the general algorithms on it to
    /// compare.
    pub fn reduced_robot(&self) -> &Robot {
        &self.reduced
    }

    /// The three lumped bodies (link 3 includes links 4.. and the payload),
    /// each in its joint's MDH frame, inertia about the centre of mass.
    pub fn body_inertials(&self) -> &[Inertial; 3] {
        &self.inertials
    }

    /// Whether the specialised code for the paper arm's kinematic pattern
    /// (alpha_1 = +90 deg, alpha_2 = 0, gravity along joint 1's axis) is
    /// used; `false`: the general code (any MDH twists and gravity).
    pub fn is_specialised(&self) -> bool {
        matches!(self.kernel, Kernel::Elbow(..))
    }

    /// `[[s1, c1], [s2, c2], [s3, c3]]`: sine and cosine of theta_1, theta_2
    /// and of theta_3, or of theta_2 + theta_3 if `absolute` (the variant
    /// for parallel joints 2 and 3 takes the absolute angle of link 3). `s1 =
    /// c1 = 0` unless gravity has a component perpendicular to joint 1's
    /// axis: G does not depend on q1 otherwise.
    #[inline(always)]
    fn trig(&self, q: &[f64; 3], absolute: bool) -> [[f64; 2]; 3] {
        let theta2 = q[1] + self.offset[1];
        let theta3 = q[2] + self.offset[2];
        let [[s2, c2], [s3, c3]] =
            trig::sincos2([theta2, if absolute { theta2 + theta3 } else { theta3 }]);
        let (s1, c1) = if self.g_horizontal {
            libm::sincos(q[0] + self.offset[0])
        } else {
            (0.0, 0.0)
        };
        [[s1, c1], [s2, c2], [s3, c3]]
    }

    /// `H(q)`, `C(q)`, `F(q)` and `G(q)` of eq (4) at `q` \[rad\] (joints 1-3).
    #[inline]
    pub fn hcfg(&self, q: &[f64; 3]) -> Eq4 {
        let (h, c, f, g) = match &self.kernel {
            Kernel::Elbow(k, _) => elbow_hcfg(k, self.trig(q, true)),
            Kernel::General(k, _) => arm3_hcfg(k, self.trig(q, false)),
        };
        Eq4::from_columns(h, c, f, g)
    }

    /// Inverse dynamics `tau = H qdd + C qd^2 + F qdqd + G` \[N*m\], joint
    /// side, rigid bodies only, from `q` \[rad\], `qd` \[rad/s\], `qdd`
    /// \[rad/s^2\] (evaluated directly, without forming the matrices).
    #[inline]
    pub fn tau(&self, q: &[f64; 3], qd: &[f64; 3], qdd: &[f64; 3]) -> Vector3<f64> {
        Vector3::from(match &self.kernel {
            Kernel::Elbow(k, kp) => elbow_tau(k, kp, self.trig(q, true), *qd, *qdd),
            Kernel::General(k, kp) => arm3_tau(k, kp, self.trig(q, false), *qd, *qdd),
        })
    }

    /// Gravity torque `G(q)` \[N*m\].
    #[inline]
    pub fn gravity_torque(&self, q: &[f64; 3]) -> Vector3<f64> {
        self.tau(q, &[0.0; 3], &[0.0; 3])
    }

    /// The zero-force-drag compensator's motor-side torque [N*m, motor
    /// side] for joints 1-3, computed on the closed form: the same equation
    /// as [`Compensator`](crate::Compensator),
    ///
    /// ```text
    /// tau_m = (1/r) (kg G + ki (H qdd + C qd^2 + F qdqd) + kv Fv qd + kc N s(qd)) + ki Jm r qdd
    /// ```
    ///
    /// with the robot's friction (joint side, Stribeck term included if the
    /// model has one) and drive trains (gear ratio `r`, rotor inertia `Jm`
    /// motor side) of joints 1-3, the gains `gains` and the sign function
    /// `sign` of the Coulomb term. Gains and sign model are used as given
    /// (validate them once with [`Compensator::with_gains`](crate::Compensator::with_gains)
    /// / [`SignModel::validate`] if they come from a user).
    pub fn motor_torque(
        &self,
        q: &[f64; 3],
        qd: &[f64; 3],
        qdd: &[f64; 3],
        gains: &Gains,
        sign: &SignModel,
    ) -> Vector3<f64> {
        let e = self.hcfg(q);
        let inertial = e.h * Vector3::from(*qdd) + e.velocity_torque(qd);
        Vector3::from_fn(|i, _| {
            let f = &self.friction[i];
            let r = self.gear_ratio[i];
            let joint = gains.gravity * e.g[i]
                + gains.inertia * inertial[i]
                + gains.viscous * f.viscous_torque(qd[i])
                + gains.coulomb * f.coulomb_torque(qd[i], sign);
            joint / r + gains.inertia * self.rotor_inertia[i] * r * qdd[i]
        })
    }
}
