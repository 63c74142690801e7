//! The paper's printed closed-form model (section 1, h11 ... g1), derived
//! again and corrected.

#[cfg(not(feature = "std"))]
use nalgebra::ComplexField as _; // sqrt, ln, sin_cos through libm
use nalgebra::Vector3;

use super::generated::planar_hcfg;
use super::Eq4;
use crate::error::{ModelError, Result};
use crate::inertial::Inertial;
use crate::model::{MdhExtras, MdhJoint, Robot};

/// The paper's planar 3-R model: parallel joint axes, gravity in the plane,
/// six mass elements (three motors, three links), as its printed `h11`,
/// `h12`, `h13`, `c11`, `c12`, `c13`, `g1` describe, extended to the full
/// 3 x 3 `H`, `C`, `F` and `G` of eq (4) and corrected (the differences
/// from the print are listed in `docs/paper-errata.md`).
///
/// # Geometry and conventions
///
/// Angles `q1`, `q1 + q2`, `q1 + q2 + q3` of links 1, 2, 3 are measured from
/// the horizontal `x` axis of the plane, `y` points up, gravity is `-g y`
/// (so `G` has the paper's `g cos` terms). Joint 2 is `l3` from joint 1
/// along link 1, joint 3 is `l5` from joint 2 along link 2.
///
/// | element | mass | where | moves with |
/// |---|---|---|---|
/// | motor 1 | `m1` | at joint 1 | link 1 |
/// | link 1  | `m2` | `l2` from joint 1 along link 1 | link 1 |
/// | motor 2 | `m3` | at joint 2 | link 2 |
/// | link 2  | `m4` | `l4` from joint 2 along link 2 | link 2 |
/// | motor 3 | `m5` | at joint 3 | link 2 |
/// | link 3  | `m6` | `l6` from joint 3, pointing *backwards* (towards joint 2) | link 3 |
///
/// `Jm1 .. Jm6` are the elements' moments of inertia about axes through
/// their own centres of mass, parallel to the joints \[kg*m^2\] (the paper's
/// `m l^2` terms are the parallel-axis parts). Which body each `Jm` rotates
/// with follows from the printed `h12`, `h13` (`Jm3, Jm4, Jm5` appear in `h12`
/// but not in `h13`).
///
/// The verified entries (sympy, `tools/gen_closed_form.py`;
/// `s23 = sin(q2 + q3)`, `c123 = cos(q1 + q2 + q3)`, ...):
///
/// ```text
/// h11 = Jm1+..+Jm6 + m2 l2^2 + (m3+m4+m5+m6) l3^2 + m4 l4^2 + (m5+m6) l5^2 + m6 l6^2
///       + 2 l3 (m4 l4 + (m5+m6) l5) c2 - 2 m6 l5 l6 c3 - 2 m6 l3 l6 c23
/// h12 = Jm3+..+Jm6 + m4 l4^2 + (m5+m6) l5^2 + m6 l6^2
///       + l3 (m4 l4 + (m5+m6) l5) c2 - 2 m6 l5 l6 c3 - m6 l3 l6 c23
/// h13 = Jm6 + m6 l6^2 - m6 l5 l6 c3 - m6 l3 l6 c23
/// h22 = Jm3+..+Jm6 + m4 l4^2 + (m5+m6) l5^2 + m6 l6^2 - 2 m6 l5 l6 c3
/// h23 = Jm6 + m6 l6^2 - m6 l5 l6 c3,          h33 = Jm6 + m6 l6^2
/// c11 = 0,  c12 = -l3 (m4 l4 + (m5+m6) l5) s2 + m6 l3 l6 s23,  c13 = m6 l6 (l5 s3 + l3 s23)
/// c21 = -c12,  c22 = 0,  c23 = m6 l5 l6 s3
/// c31 = -c13,  c32 = -m6 l5 l6 s3,  c33 = 0
/// F (columns qd1 qd2, qd1 qd3, qd2 qd3):
///   row 1: 2 c12, 2 c13, 2 c13;   row 2: 0, 2 c23, 2 c23;   row 3: 2 c32, 0, 0
/// g1 = g [(m2 l2 + (m3+m4+m5+m6) l3) c1 + (m4 l4 + (m5+m6) l5) c12 - m6 l6 c123]
/// g2 = g [(m4 l4 + (m5+m6) l5) c12 - m6 l6 c123],   g3 = -g m6 l6 c123
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperPlanarModel {
    /// Motor 1 mass \[kg\] (at joint 1).
    pub m1: f64,
    /// Link 1 mass \[kg\].
    pub m2: f64,
    /// Motor 2 mass \[kg\] (at joint 2).
    pub m3: f64,
    /// Link 2 mass \[kg\].
    pub m4: f64,
    /// Motor 3 mass \[kg\] (at joint 3).
    pub m5: f64,
    /// Link 3 mass \[kg\].
    pub m6: f64,
    /// Joint 1 to the centre of mass of link 1 \[m\].
    pub l2: f64,
    /// Joint 1 to joint 2 \[m\].
    pub l3: f64,
    /// Joint 2 to the centre of mass of link 2 \[m\].
    pub l4: f64,
    /// Joint 2 to joint 3 \[m\].
    pub l5: f64,
    /// Joint 3 to the centre of mass of link 3, measured backwards \[m\].
    pub l6: f64,
    /// Motor 1's moment of inertia about its centre \[kg*m^2\].
    pub jm1: f64,
    /// Link 1's moment of inertia about its centre of mass \[kg*m^2\].
    pub jm2: f64,
    /// Motor 2's moment of inertia about its centre \[kg*m^2\].
    pub jm3: f64,
    /// Link 2's moment of inertia about its centre of mass \[kg*m^2\].
    pub jm4: f64,
    /// Motor 3's moment of inertia about its centre \[kg*m^2\].
    pub jm5: f64,
    /// Link 3's moment of inertia about its centre of mass \[kg*m^2\].
    pub jm6: f64,
    /// Gravitational acceleration, in the plane \[m/s^2\].
    pub g: f64,
}

impl PaperPlanarModel {
    /// Checks every parameter is finite and the masses and moments of
    /// inertia are non-negative.
    ///
    /// # Errors
    ///
    /// [`ModelError::NonFiniteParameter`] or [`ModelError::InvalidParameter`]
    /// naming the parameter.
    pub fn validate(&self) -> Result<()> {
        let named = [
            ("m1", self.m1, true),
            ("m2", self.m2, true),
            ("m3", self.m3, true),
            ("m4", self.m4, true),
            ("m5", self.m5, true),
            ("m6", self.m6, true),
            ("l2", self.l2, false),
            ("l3", self.l3, false),
            ("l4", self.l4, false),
            ("l5", self.l5, false),
            ("l6", self.l6, false),
            ("Jm1", self.jm1, true),
            ("Jm2", self.jm2, true),
            ("Jm3", self.jm3, true),
            ("Jm4", self.jm4, true),
            ("Jm5", self.jm5, true),
            ("Jm6", self.jm6, true),
            ("g", self.g, false),
        ];
        for (name, v, nonneg) in named {
            if !v.is_finite() {
                return Err(ModelError::NonFiniteParameter {
                    what: "planar model parameter",
                    name: name.into(),
                });
            }
            if nonneg && v < 0.0 {
                return Err(ModelError::InvalidParameter {
                    what: "planar model parameter",
                    name: name.into(),
                    value: v,
                    reason: "must be >= 0",
                });
            }
        }
        Ok(())
    }

    /// `H(q)`, `C(q)`, `F(q)` and `G(q)` of eq (4) at `q` \[rad\].
    pub fn hcfg(&self, q: &[f64; 3]) -> Eq4 {
        let sc = |a: f64| {
            let (s, c) = a.sin_cos();
            [s, c]
        };
        let angles = [
            q[0],
            q[1],
            q[2],
            q[0] + q[1],
            q[1] + q[2],
            q[0] + q[1] + q[2],
        ];
        let m = [self.m1, self.m2, self.m3, self.m4, self.m5, self.m6];
        let l = [self.l2, self.l3, self.l4, self.l5, self.l6];
        let jm = [self.jm1, self.jm2, self.jm3, self.jm4, self.jm5, self.jm6];
        let (h, c, f, g) = planar_hcfg(&m, &l, &jm, self.g, angles.map(sc));
        Eq4::from_columns(h, c, f, g)
    }

    /// Inverse dynamics `tau = H qdd + C qd^2 + F qdqd + G` \[N*m\].
    pub fn tau(&self, q: &[f64; 3], qd: &[f64; 3], qdd: &[f64; 3]) -> Vector3<f64> {
        self.hcfg(q).tau(qd, qdd)
    }

    /// The same chain as a general [`Robot`] (MDH, all `alpha = 0`: joint
    /// axes along the base `z`; `a_1 = l3`, `a_2 = l5`; gravity `(0, -g, 0)`),
    /// each element a thin disc `diag(Jm/2, Jm/2, Jm)` about its centre, so
    /// that the general algorithms can check the closed form.
    ///
    /// # Errors
    ///
    /// Those of [`PaperPlanarModel::validate`] and of [`Robot::from_mdh`]
    /// (an element with mass but `Jm = 0`, alone on its body's x axis, has
    /// no positive-definite inertia).
    pub fn to_robot(&self) -> Result<Robot> {
        self.validate()?;
        let el = |m: f64, x: f64, j: f64| {
            Inertial::new(m, [x, 0.0, 0.0], [0.5 * j, 0.5 * j, j, 0.0, 0.0, 0.0])
        };
        let links = [
            el(self.m1, 0.0, self.jm1).combined(&el(self.m2, self.l2, self.jm2)),
            el(self.m3, 0.0, self.jm3)
                .combined(&el(self.m4, self.l4, self.jm4))
                .combined(&el(self.m5, self.l5, self.jm5)),
            el(self.m6, -self.l6, self.jm6),
        ];
        let joint = |name: &str, a: f64| MdhJoint {
            name: name.into(),
            alpha: 0.0,
            a,
            d: 0.0,
            theta_offset: 0.0,
            joint_type: None,
        };
        let table = [
            joint("joint1", 0.0),
            joint("joint2", self.l3),
            joint("joint3", self.l5),
        ];
        Robot::from_mdh(
            "paper-planar",
            &table,
            &links,
            [0.0, -self.g, 0.0],
            MdhExtras::default(),
        )
    }
}
