//! Rigid-body algorithms on a [`Robot`](crate::Robot): kinematics, RNEA, mass matrix,
//! gravity, Coriolis matrix and forward dynamics.
//!
//! All take `(&Robot, &mut Workspace, ...)`, check their inputs (length and
//! finiteness, a few ns) and return a reference into the workspace. None
//! allocates. Vectors are in model joint order; torques in N*m (N for a
//! prismatic joint), joint side, rigid bodies only (no friction, no rotor
//! inertia) unless the name says otherwise.
//!
//! One file per algorithm family: `spatial` (the joint rotations and
//! transforms they share), `rnea` (inverse dynamics, nonlinear effects),
//! `gravity`, `crba` (mass matrix), `ldlt` (its factorisation),
//! `forward_dynamics`, `coriolis`, `kinematics` (FK, Jacobian) and
//! `energy`.

mod coriolis;
mod crba;
mod energy;
mod forward_dynamics;
mod gravity;
mod kinematics;
mod ldlt;
mod rnea;
mod spatial;

pub use coriolis::coriolis_matrix;
pub use crba::mass_matrix;
pub use energy::{kinetic_energy, potential_energy};
pub use forward_dynamics::{forward_dynamics, forward_dynamics_armature};
pub use gravity::gravity_torque;
pub use kinematics::{fk, jacobian};
pub use rnea::{nonlinear_effects, rnea};
pub(crate) use spatial::{joint_transforms, joint_transforms_local, rot_mul, rot_tr_mul};
