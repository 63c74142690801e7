//! # zfd-core: the arm's dynamics, friction, drive train and the zero-force-drag compensator
//!
//! Rigid-body dynamics of a serial (or tree-shaped) arm built from a
//! modified-DH table (Craig), a URDF or a JSON model file, after LIU et al.,
//! "Research on zero-force drag of cooperative manipulator based on
//! dynamics" (2022):
//!
//! ```text
//! tau = H(q) qdd + C(q, qd) qd + G(q)                         eq (3), rigid bodies
//! tau_f = Fv qd + Fc s(qd)                                    eq (7)-(8), joint side
//! tau_m = T (H qdd + C qd + G + tau_f) + Jm r qdd,  T = diag(1/r)   eq (9), (10), (13)
//! ```
//!
//! # Conventions
//!
//! * SI units: m, kg, s, rad, N*m; joint side unless named `motor`.
//! * Frames: the base frame is the model's root; joint `i`'s frame is MDH
//!   frame `i` (Craig: `T(i-1 -> i) = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`)
//!   or the URDF joint's child-link frame. Link inertials are about their
//!   centre of mass, in the link's frame.
//! * Gravity is a vector in the base frame (the paper arm's is `(0, 0, -9.81)`).
//! * `C(q, qd)` is the Christoffel-consistent Coriolis matrix
//!   (`dH/dt = C + C^T`), as Pinocchio's `computeCoriolisMatrix`.
//! * Jacobians: rows `[v; w]`, linear then angular velocity of the frame
//!   origin, in base coordinates.
//! * Rotor inertia `Jm` is motor side; seen at the joint it is `Jm r^2` on
//!   `H`'s diagonal (Pinocchio's `armature`).
//!
//! # Use
//!
//! ```
//! use zfd_core::{gravity_torque, rnea, Compensator, Mode, Robot, Workspace};
//! let robot = Robot::paper_arm();
//! let mut ws = Workspace::new(&robot);
//! let q = [0.0, 0.5, -0.3, 0.0, 0.2, 0.0];
//! let g = gravity_torque(&robot, &mut ws, &q)?.clone();
//! let tau = rnea(&robot, &mut ws, &q, &[0.0; 6], &[0.0; 6])?;
//! assert!((tau - g).amax() < 1e-12);
//! let mut comp = Compensator::new(&robot, Mode::Full);
//! let out = comp.compute(&q, &[0.0, 0.1, 0.0, 0.0, 0.0, 0.0], &[0.0; 6])?;
//! assert_eq!(out.tau_motor.len(), 6);
//! # Ok::<(), zfd_core::ModelError>(())
//! ```
//!
//! A [`Robot`] is immutable; every algorithm borrows it with a
//! [`Workspace`] made once for it, and allocates nothing.
//!
//! # Features
//!
//! * `std` (default): the file loaders ([`Robot::from_urdf_file`]-style
//!   constructors, drives files from a path, the URDF reader and writer) and
//!   `std::error::Error` on [`ModelError`]. Without it the crate is
//!   `#![no_std]` with `alloc`: models come from MDH tables or JSON text
//!   (the paper arm included), and every algorithm, the friction, the drive
//!   train and the compensator are there.
#![deny(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

/// What std's prelude gives and `alloc` has to be asked for.
mod prelude {
    pub(crate) use alloc::format;
    pub(crate) use alloc::string::{String, ToString};
    pub(crate) use alloc::vec;
    pub(crate) use alloc::vec::Vec;
}

mod auto_drive;
mod closed_form;
mod compensator;
mod drive;
mod drives_file;
mod dynamics;
mod error;
mod friction;
mod inertial;
mod io;
mod lock;
mod model;
mod model_json;
mod payload;
mod regressor;
#[cfg(feature = "std")]
mod urdf;
mod warning;
mod workspace;

pub use auto_drive::{gravity_torque_bounds, AutoDriveChoice, AutoDriveReport, AutoDriveRule};
pub use closed_form::{ClosedForm3, Eq4, PaperPlanarModel};
pub use compensator::{Compensator, Gains, Mode, Terms};
pub use drive::{DriveSource, DriveTrain};
pub use drives_file::{DrivesFile, JointDriveSpec, JointFrictionSpec, JointLimitsSpec};
pub use dynamics::{
    coriolis_matrix, fk, forward_dynamics, forward_dynamics_armature, gravity_torque, jacobian,
    kinetic_energy, mass_matrix, nonlinear_effects, potential_energy, rnea,
};
pub use error::{ModelError, Result, UnknownName};
pub use friction::{
    FrictionThermal, JointFriction, PreparedFriction, SignModel, Stribeck, MAX_LOAD_COEFFICIENT,
};
pub use inertial::{Inertial, INERTIA_ABS_TOL_M2, INERTIA_REL_TOL};
pub use io::{
    ControlSpec, DriveSpec, FrictionSpec, LimitsSpec, LinkSpec, ModelFile, PAPER_ARM_JSON,
};
pub use model::{Frame, JointLimits, JointType, MdhExtras, MdhJoint, MotorSpec, Robot, MAX_DOF};
pub use model_json::{InertiaSpec, OriginSpec, TreeInertial, TreeJoint, TreeSpec};
pub use payload::{Payload, PayloadError, ToolFile, MAX_PAYLOAD_COM_M, MAX_PAYLOAD_KG};
pub use regressor::{
    regressor, BaseParameters, RegressorWorkspace, PARAMETER_NAMES, PARAMETER_UNITS,
    PARAMS_PER_BODY,
};
#[cfg(feature = "std")]
pub use urdf::{DRAKE_NAMESPACE, MAX_URDF_BYTES, MAX_URDF_DEPTH, MAX_URDF_NODES, ZFD_NAMESPACE};
pub use warning::ModelWarning;
pub use workspace::{Pose, Workspace};
