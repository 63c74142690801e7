//! Rigid-body inertial parameters and their checks.

use nalgebra::{Matrix3, Vector3};

use crate::error::{ModelError, Result};

/// Mass, centre of mass and rotational inertia of one rigid body, in the
/// frame of the link it belongs to.
///
/// * `mass` in kg,
/// * `com` in m, the centre of mass in the link frame,
/// * `inertia` in kg*m^2, the tensor about the centre of mass with axes
///   parallel to the link frame (off-diagonals are `+Ixy` etc., URDF style:
///   `[\[Ixx, Ixy, Ixz\], \[Ixy, Iyy, Iyz\], \[Ixz, Iyz, Izz\]]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the link frame \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, link-frame axes \[kg*m^2\].
    pub inertia: Matrix3<f64>,
}

impl Default for Inertial {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertial {
    /// A massless body.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// From a mass, a centre of mass and the six tensor entries
    /// `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` (the order of paper-arm.json).
    pub fn new(mass: f64, com: [f64; 3], i: [f64; 6]) -> Self {
        let [ixx, iyy, izz, ixy, ixz, iyz] = i;
        Self {
            mass,
            com: Vector3::from(com),
            inertia: Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz),
        }
    }

    /// The six tensor entries `[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`.
    pub fn inertia_entries(&self) -> [f64; 6] {
        let i = &self.inertia;
        [
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)],
        ]
    }

    /// Checks physical consistency: finite values, mass >= 0, a positive
    /// definite tensor satisfying the triangle inequality of principal
    /// moments (a massless body must have a zero tensor).
    pub fn validate(&self, link: &str) -> Result<()> {
        let finite = self.mass.is_finite()
            && self.com.iter().all(|v| v.is_finite())
            && self.inertia.iter().all(|v| v.is_finite());
        if !finite {
            return Err(ModelError::NonFiniteParameter {
                what: "inertial",
                name: link.to_string(),
            });
        }
        if self.mass < 0.0 {
            return Err(ModelError::NegativeMass {
                link: link.to_string(),
                mass: self.mass,
            });
        }
        let sym = 0.5 * (self.inertia + self.inertia.transpose());
        if (self.inertia - sym).amax() > 1e-12 * (1.0 + sym.amax()) {
            return Err(ModelError::InvalidParameter {
                what: "inertia tensor",
                name: link.to_string(),
                value: (self.inertia - sym).amax(),
                reason: "must be symmetric",
            });
        }
        if self.mass == 0.0 {
            if self.inertia.amax() != 0.0 {
                return Err(ModelError::InvalidParameter {
                    what: "inertia tensor",
                    name: link.to_string(),
                    value: self.inertia.amax(),
                    reason: "a massless link cannot have rotational inertia",
                });
            }
            return Ok(());
        }
        let mut ev: [f64; 3] = sym.symmetric_eigenvalues().into();
        ev.sort_by(f64::total_cmp);
        if ev[0] <= 0.0 {
            return Err(ModelError::InertiaNotPositiveDefinite {
                link: link.to_string(),
                min_eigenvalue: ev[0],
            });
        }
        // Principal moments of any mass distribution satisfy
        // I_a + I_b >= I_c; allow rounding of the eigen-solver.
        if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9) {
            return Err(ModelError::InertiaTriangleInequality {
                link: link.to_string(),
                moments: ev,
            });
        }
        Ok(())
    }

    /// The same body expressed in another frame: a point `x` of this frame is
    /// `rot * x + pos` there.
    pub fn transformed(&self, rot: &Matrix3<f64>, pos: &Vector3<f64>) -> Self {
        Self {
            mass: self.mass,
            com: rot * self.com + pos,
            inertia: rot * self.inertia * rot.transpose(),
        }
    }

    /// Two bodies rigidly joined (both expressed in the same frame).
    pub fn combined(&self, other: &Self) -> Self {
        let m = self.mass + other.mass;
        if m == 0.0 {
            return Self::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let shift = |b: &Self| -> Matrix3<f64> {
            let d = b.com - com;
            b.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
        };
        Self {
            mass: m,
            com,
            inertia: self.inertia + shift(self) + other.inertia + shift(other),
        }
    }

    /// First moment of mass `m c` \[kg*m\].
    pub fn first_moment(&self) -> Vector3<f64> {
        self.com * self.mass
    }

    /// Rotational inertia about the frame origin (parallel-axis theorem) \[kg*m^2\].
    pub fn inertia_about_origin(&self) -> Matrix3<f64> {
        let c = self.com;
        self.inertia + self.mass * (Matrix3::identity() * c.norm_squared() - c * c.transpose())
    }
}
