//! Rigid-body inertial parameters and their checks.

use crate::prelude::*;
use nalgebra::{Matrix3, Vector3};

use crate::error::{ModelError, Result};
use crate::warning::ModelWarning;

/// Relative tolerance on a link's principal moments, as a fraction of the
/// largest: moments off a physical inertia (a negative moment, or
/// `I1 + I2 < I3`) by at most this much (plus [`INERTIA_ABS_TOL_M2`] times
/// the mass) are accepted with a warning.
///
/// Why 1e-3: URDF exporters print inertias with 5 to 6 significant digits
/// (`%g`). Rounding each of the six entries by half a unit in the 5th digit
/// (5e-5 relative) moves each principal moment by at most the spectral norm
/// of the rounding, `<= 3 * 5e-5 I3`, and the triangle sum `I1 + I2 - I3` by
/// at most 3 times that, `4.5e-4 I3`: 1e-3 covers it with a factor 2. It
/// refuses every real violation in example-robot-data 6.0.0: the smallest
/// there is 1.8e-3 (romeo_laas_small's `LShoulderYaw_link`, a model that
/// also has principal moments of -5 % of the largest), the next 8.8e-2.
pub const INERTIA_REL_TOL: f64 = 1e-3;

/// Absolute tolerance on a link's principal moments, per kg of its mass
/// \[m^2\]: `(1 um)^2`. A body whose moments are this small has a radius of
/// gyration of a micrometre: a point mass, whatever the sign of the digits
/// a CAD export left there (iCub's URDF has moments of 1e-20 kg*m^2 of
/// either sign on 1 kg links).
pub const INERTIA_ABS_TOL_M2: f64 = 1e-12;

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
    /// semi-definite tensor (zero rotational inertia is a point mass)
    /// whose principal moments satisfy the triangle inequality
    /// `I1 + I2 >= I3` (a massless body must have a zero tensor).
    ///
    /// Moments that miss by at most the rounding tolerance (see
    /// [`INERTIA_REL_TOL`]) are accepted: [`Inertial::check`] says so with a
    /// warning, this function silently.
    pub fn validate(&self, link: &str) -> Result<()> {
        self.check(link).map(|_| ())
    }

    /// [`Inertial::validate`], returning the warning for moments accepted
    /// within the rounding tolerance.
    ///
    /// With principal moments `I1 <= I2 <= I3`, the *excess* is
    /// `max(-I1, I3 - I1 - I2, 0)`: how far they are from a real mass
    /// distribution. Up to `1e-9 I3` it is the eigen-solver's rounding
    /// (silently accepted); up to `INERTIA_REL_TOL * I3 +
    /// INERTIA_ABS_TOL_M2 * mass` it is accepted with
    /// [`ModelWarning::InertiaRounding`]; beyond, it is an error.
    pub fn check(&self, link: &str) -> Result<Option<ModelWarning>> {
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
            return Ok(None);
        }
        let mut ev: [f64; 3] = sym.symmetric_eigenvalues().into();
        ev.sort_by(f64::total_cmp);
        let scale = ev[2].max(0.0);
        let excess = (-ev[0]).max(ev[2] - ev[0] - ev[1]).max(0.0);
        if excess <= 1e-9 * scale {
            return Ok(None);
        }
        if excess <= INERTIA_REL_TOL * scale + INERTIA_ABS_TOL_M2 * self.mass {
            return Ok(Some(ModelWarning::InertiaRounding {
                link: link.to_string(),
                moments: ev,
                excess,
            }));
        }
        if -ev[0] >= ev[2] - ev[0] - ev[1] {
            return Err(ModelError::InertiaNotPositiveDefinite {
                link: link.to_string(),
                min_eigenvalue: ev[0],
            });
        }
        Err(ModelError::InertiaTriangleInequality {
            link: link.to_string(),
            moments: ev,
        })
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
