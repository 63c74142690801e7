//! A payload or tool: a rigid body bolted to the arm's flange, and
//! [`Robot::with_payload`](crate::Robot::with_payload), the one function
//! that adds it to a model.
//!
//! # Conventions
//!
//! * The *flange frame* is the frame of the last moving joint's child link
//!   (joint `dof - 1`'s frame, the one [`fk`](crate::fk) returns last among
//!   the joint frames): for an MDH table Craig's frame `n`, for a URDF the
//!   child link of the last moving joint (`wrist_3_link` on a UR,
//!   `panda_link7` on a Panda, whose `panda_link8` flange is 0.107 m further
//!   along its z axis).
//! * `com` is the payload's centre of mass in that frame \[m\].
//! * `inertia` is the rotational inertia about the centre of mass, axes
//!   parallel to the flange frame \[kg*m^2\], as the six numbers
//!   `[ixx, ixy, ixz, iyy, iyz, izz]` (the order of URDF's `<inertia>`
//!   attributes; off-diagonals are `+Ixy` etc. as in URDF). All zero (the
//!   default) is a point mass.
//!
//! The payload's inertial is combined with the last link's by the
//! parallel-axis theorem ([`Inertial::combined`]).

use crate::prelude::*;
use core::str::FromStr;
#[cfg(not(feature = "std"))]
use nalgebra::ComplexField as _; // sqrt through libm

use crate::inertial::Inertial;

/// The heaviest payload accepted \[kg\]: 10 t, more than the largest robot
/// arm's rated payload (2.3 t); past it a number is a typo (`2e4` for
/// `2.4`), not a load.
pub const MAX_PAYLOAD_KG: f64 = 1e4;

/// The farthest centre of mass accepted from the flange origin \[m\]: no
/// tool reaches 10 m past a flange.
pub const MAX_PAYLOAD_COM_M: f64 = 10.0;

/// A rigid body at the flange: mass, centre of mass and inertia in the
/// flange frame.
///
/// * The flange frame is the frame of the last moving joint's child link
///   (joint `dof - 1`'s frame, the last joint frame [`fk`](crate::fk)
///   returns): Craig's frame `n` for an MDH table; for a URDF the child
///   link of the last moving joint (`wrist_3_link` on a UR, `panda_link7`
///   on a Panda, whose `panda_link8` flange is 0.107 m further along z).
/// * `com` is the centre of mass in that frame \[m\].
/// * `inertia` is about the centre of mass, axes parallel to the flange
///   frame, `[ixx, ixy, ixz, iyy, iyz, izz]` (URDF's attribute order,
///   `+Ixy` off-diagonals as in URDF) \[kg*m^2\]; all zero is a point mass.
///
/// [`Robot::with_payload`](crate::Robot::with_payload) combines it with the
/// last link by the parallel-axis theorem ([`Inertial::combined`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Payload {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the flange frame \[m\].
    pub com: [f64; 3],
    /// Inertia about the centre of mass, flange-frame axes, `[ixx, ixy,
    /// ixz, iyy, iyz, izz]` \[kg*m^2\] (zeros: a point mass).
    pub inertia: [f64; 6],
}

/// A payload refused: a bad number or a body no mass distribution has.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PayloadError {
    /// The text is not `MASS@X,Y,Z` (or `MASS@X,Y,Z@IXX,IXY,IXZ,IYY,IYZ,IZZ`).
    #[error("payload {input:?}: {reason} (expected MASS@X,Y,Z or MASS@X,Y,Z@IXX,IXY,IXZ,IYY,IYZ,IZZ: kg, m in the flange frame, kg*m^2 about the COM)")]
    Syntax {
        /// What was given.
        input: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A value is NaN or infinite.
    #[error("payload {what} is not finite ({value})")]
    NonFinite {
        /// `"mass"`, `"com"` or `"inertia"`.
        what: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A negative mass.
    #[error("payload mass {0} kg is negative")]
    NegativeMass(f64),
    /// A mass past [`MAX_PAYLOAD_KG`].
    #[error("payload mass {mass} kg is more than {max} kg (no arm carries that)")]
    TooHeavy {
        /// The mass given \[kg\].
        mass: f64,
        /// The limit \[kg\].
        max: f64,
    },
    /// A centre of mass farther than [`MAX_PAYLOAD_COM_M`] from the flange.
    #[error("payload centre of mass is {distance} m from the flange, more than {max} m")]
    ComTooFar {
        /// Its distance \[m\].
        distance: f64,
        /// The limit \[m\].
        max: f64,
    },
    /// Rotational inertia on a massless payload.
    #[error("a payload of 0 kg cannot have rotational inertia")]
    InertiaWithoutMass,
    /// The inertia tensor is not positive semi-definite.
    #[error("payload inertia is not positive semi-definite (smallest principal moment {min_eigenvalue:e} kg*m^2)")]
    InertiaNotPositiveSemiDefinite {
        /// The smallest principal moment.
        min_eigenvalue: f64,
    },
    /// The principal moments violate `I1 + I2 >= I3`.
    #[error("payload principal moments {moments:?} kg*m^2 violate the triangle inequality I1 + I2 >= I3 (no mass distribution has them)")]
    InertiaTriangleInequality {
        /// The principal moments, ascending.
        moments: [f64; 3],
    },
    /// A tool file that is not JSON of the expected shape.
    #[error("tool file: {0}")]
    Json(String),
}

/// The JSON of a tool file (`zfd simulate --tool FILE`): `mass`, `com`
/// and an optional `inertia`, and what `zfd calibrate payload --out`
/// writes besides (the standard errors and the identification's report),
/// which is read and ignored.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolFile {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the flange frame \[m\].
    pub com: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the COM \[kg*m^2\]; `null` or
    /// absent: a point mass (or, from an identification, not identified).
    #[serde(default)]
    pub inertia: Option<[f64; 6]>,
    /// Standard error of `mass` \[kg\] (an identification's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_std: Option<f64>,
    /// Standard errors of `com` \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com_std: Option<[f64; 3]>,
    /// Standard errors of `inertia` (`null`: not identified).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_std: Option<[f64; 6]>,
    /// How it was identified (free-form; ignored when read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identification: Option<serde_json::Value>,
}

impl ToolFile {
    /// The tool's payload, checked.
    pub fn payload(&self) -> Result<Payload, PayloadError> {
        Payload::new(self.mass, self.com, self.inertia.unwrap_or_default())
    }

    /// Parses a tool file's text and checks its payload.
    pub fn parse(text: &str) -> Result<Payload, PayloadError> {
        let f: ToolFile =
            serde_json::from_str(text).map_err(|e| PayloadError::Json(e.to_string()))?;
        f.payload()
    }
}

impl Payload {
    /// A checked payload ([`Payload::validate`]).
    pub fn new(mass: f64, com: [f64; 3], inertia: [f64; 6]) -> Result<Self, PayloadError> {
        let p = Self { mass, com, inertia };
        p.validate()?;
        Ok(p)
    }

    /// A point mass at `com`, checked.
    pub fn point(mass: f64, com: [f64; 3]) -> Result<Self, PayloadError> {
        Self::new(mass, com, [0.0; 6])
    }

    /// Whether it adds nothing (0 kg).
    pub fn is_none(&self) -> bool {
        self.mass == 0.0
    }

    /// Checks the payload: finite values, `0 <= mass <= MAX_PAYLOAD_KG`,
    /// the COM within [`MAX_PAYLOAD_COM_M`], and an inertia a body can have
    /// (positive semi-definite, principal moments on the triangle
    /// inequality, within the rounding tolerance of
    /// [`Inertial::check`]; zero on a massless payload).
    pub fn validate(&self) -> Result<(), PayloadError> {
        let nf = |what, value: f64| PayloadError::NonFinite { what, value };
        if !self.mass.is_finite() {
            return Err(nf("mass", self.mass));
        }
        if let Some(&c) = self.com.iter().find(|c| !c.is_finite()) {
            return Err(nf("com", c));
        }
        if let Some(&i) = self.inertia.iter().find(|i| !i.is_finite()) {
            return Err(nf("inertia", i));
        }
        if self.mass < 0.0 {
            return Err(PayloadError::NegativeMass(self.mass));
        }
        if self.mass > MAX_PAYLOAD_KG {
            return Err(PayloadError::TooHeavy {
                mass: self.mass,
                max: MAX_PAYLOAD_KG,
            });
        }
        let [x, y, z] = self.com;
        let distance = (x * x + y * y + z * z).sqrt();
        if distance > MAX_PAYLOAD_COM_M {
            return Err(PayloadError::ComTooFar {
                distance,
                max: MAX_PAYLOAD_COM_M,
            });
        }
        if self.mass == 0.0 {
            return if self.inertia.iter().all(|&i| i == 0.0) {
                Ok(())
            } else {
                Err(PayloadError::InertiaWithoutMass)
            };
        }
        match self.inertial().check("payload") {
            Ok(_) => Ok(()),
            Err(crate::ModelError::InertiaNotPositiveDefinite { min_eigenvalue, .. }) => {
                Err(PayloadError::InertiaNotPositiveSemiDefinite { min_eigenvalue })
            }
            Err(crate::ModelError::InertiaTriangleInequality { moments, .. }) => {
                Err(PayloadError::InertiaTriangleInequality { moments })
            }
            // finite, non-negative and symmetric by construction
            Err(_) => Err(PayloadError::InertiaNotPositiveSemiDefinite {
                min_eigenvalue: f64::NAN,
            }),
        }
    }

    /// The payload as a rigid body in the flange frame.
    pub fn inertial(&self) -> Inertial {
        let [ixx, ixy, ixz, iyy, iyz, izz] = self.inertia;
        // Inertial::new takes [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
        Inertial::new(self.mass, self.com, [ixx, iyy, izz, ixy, ixz, iyz])
    }

    /// The tool file of this payload (no standard errors).
    pub fn to_tool_file(&self) -> ToolFile {
        ToolFile {
            mass: self.mass,
            com: self.com,
            inertia: Some(self.inertia),
            mass_std: None,
            com_std: None,
            inertia_std: None,
            identification: None,
        }
    }
}

impl FromStr for Payload {
    type Err = PayloadError;

    /// `MASS@X,Y,Z` or `MASS@X,Y,Z@IXX,IXY,IXZ,IYY,IYZ,IZZ` (kg, m, kg*m^2),
    /// checked.
    fn from_str(s: &str) -> Result<Self, PayloadError> {
        let syntax = |reason: String| PayloadError::Syntax {
            input: s.to_string(),
            reason,
        };
        let parts: Vec<&str> = s.split('@').collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(syntax(
                "give the mass and the centre of mass, separated by @".into(),
            ));
        }
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| syntax(format!("{t:?} is not a number")))
        };
        let list = |t: &str, n: usize, what: &str| -> Result<Vec<f64>, PayloadError> {
            let v: Vec<f64> = t.split(',').map(num).collect::<Result<_, _>>()?;
            if v.len() == n {
                Ok(v)
            } else {
                Err(syntax(format!("{what} needs {n} numbers, got {}", v.len())))
            }
        };
        let mass = num(parts[0])?;
        let c = list(parts[1], 3, "the centre of mass X,Y,Z")?;
        let mut inertia = [0.0; 6];
        if let Some(t) = parts.get(2) {
            let i = list(t, 6, "the inertia IXX,IXY,IXZ,IYY,IYZ,IZZ")?;
            inertia.copy_from_slice(&i);
        }
        Payload::new(mass, [c[0], c[1], c[2]], inertia)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_refuses() {
        let p: Payload = "2.0@0,0,0.05".parse().unwrap();
        assert_eq!(p.mass, 2.0);
        assert_eq!(p.com, [0.0, 0.0, 0.05]);
        let p: Payload = "1@0,0,0@0.01,0,0,0.01,0,0.01".parse().unwrap();
        assert_eq!(p.inertia[3], 0.01);
        for bad in [
            "2.0",
            "2@1,2",
            "x@0,0,0",
            "1@0,0,0@1,2",
            "1@0,0,0@0,0@1",
            "",
        ] {
            assert!(
                matches!(bad.parse::<Payload>(), Err(PayloadError::Syntax { .. })),
                "{bad}"
            );
        }
        assert_eq!(
            "-1@0,0,0".parse::<Payload>(),
            Err(PayloadError::NegativeMass(-1.0))
        );
        assert!(matches!(
            "nan@0,0,0".parse::<Payload>(),
            Err(PayloadError::NonFinite { what: "mass", .. })
        ));
        assert!(matches!(
            "1@0,0,inf".parse::<Payload>(),
            Err(PayloadError::NonFinite { what: "com", .. })
        ));
        assert!(matches!(
            "1e9@0,0,0".parse::<Payload>(),
            Err(PayloadError::TooHeavy { .. })
        ));
        assert!(matches!(
            "1@0,0,100".parse::<Payload>(),
            Err(PayloadError::ComTooFar { .. })
        ));
        assert!(matches!(
            "1@0,0,0@-1,0,0,1,0,1".parse::<Payload>(),
            Err(PayloadError::InertiaNotPositiveSemiDefinite { .. })
        ));
        assert!(matches!(
            "1@0,0,0@1,0,0,1,0,5".parse::<Payload>(),
            Err(PayloadError::InertiaTriangleInequality { .. })
        ));
        assert_eq!(
            "0@0,0,0@1,0,0,1,0,1".parse::<Payload>(),
            Err(PayloadError::InertiaWithoutMass)
        );
    }

    #[test]
    fn tool_files() {
        let p = ToolFile::parse(r#"{"mass": 1.5, "com": [0.03, -0.02, 0.08]}"#).unwrap();
        assert_eq!(p, Payload::point(1.5, [0.03, -0.02, 0.08]).unwrap());
        let p = ToolFile::parse(
            r#"{"mass": 1.5, "com": [0, 0, 0.08], "inertia": null, "mass_std": 0.01,
                "com_std": [0.001, 0.001, 0.001], "identification": {"poses": 8}}"#,
        )
        .unwrap();
        assert_eq!(p.mass, 1.5);
        for bad in [
            "not json",
            r#"{"com": [0, 0, 0]}"#,
            r#"{"mass": 1}"#,
            r#"{"mass": 1, "com": [0, 0]}"#,
            r#"{"mass": 1, "com": [0, 0, 0], "inertai": null}"#,
        ] {
            assert!(
                matches!(ToolFile::parse(bad), Err(PayloadError::Json(_))),
                "{bad}"
            );
        }
        assert_eq!(
            ToolFile::parse(r#"{"mass": -1, "com": [0, 0, 0]}"#),
            Err(PayloadError::NegativeMass(-1.0))
        );
    }
}
