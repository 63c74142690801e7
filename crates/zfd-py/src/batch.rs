//! Batch evaluation of the per-state algorithms of `zfd-core`: pure Rust,
//! no Python here (the `#[pymethods]` only convert arrays around it).
//!
//! A batch is `n` states laid out row-major (`n x dof` per input); each
//! state's output has a fixed length and is written row-major into one
//! `n x out_len` buffer. Large batches are split over rayon's threads, one
//! [`Workspace`] per chunk, so a state never allocates. The result does not
//! depend on the split: each state is computed on its own.

use rayon::prelude::*;
use zfd_core::{
    coriolis_matrix, fk, forward_dynamics, gravity_torque, jacobian, mass_matrix,
    nonlinear_effects, rnea, Compensator, ModelError, Robot, Workspace,
};

/// Below this many states a batch runs on the calling thread.
const PARALLEL_MIN_STATES: usize = 4096;

/// The shape of one state's output (a vector or a matrix), without allocating.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    dims: [usize; 2],
    ndim: usize,
}

impl Shape {
    /// The dimensions.
    pub fn dims(&self) -> &[usize] {
        &self.dims[..self.ndim]
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.dims().iter().product()
    }

    /// Whether it holds no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A quantity computed per state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// `rnea(q, qd, qdd)`: dof values \[N*m\].
    Rnea,
    /// `H(q)`: dof x dof, row-major \[kg*m^2\].
    MassMatrix,
    /// `C(q, qd)`: dof x dof, row-major \[N*m*s/rad\].
    Coriolis,
    /// `G(q)`: dof values \[N*m\].
    Gravity,
    /// `C(q, qd) qd + G(q)`: dof values \[N*m\].
    NonlinearEffects,
    /// `qdd = H^-1 (tau - C qd - G)`: dof values \[rad/s^2\].
    ForwardDynamics,
    /// The base-frame pose of a frame: 4 x 4, row-major \[m\].
    Pose(usize),
    /// The geometric Jacobian of a frame: 6 x dof, row-major.
    Jacobian(usize),
}

impl Quantity {
    /// Number of inputs (each of length dof): `q`, then `qd`, then `qdd` or `tau`.
    pub fn inputs(self) -> usize {
        match self {
            Quantity::Rnea | Quantity::ForwardDynamics => 3,
            Quantity::Coriolis | Quantity::NonlinearEffects => 2,
            Quantity::MassMatrix
            | Quantity::Gravity
            | Quantity::Pose(_)
            | Quantity::Jacobian(_) => 1,
        }
    }

    /// Shape of one state's output.
    pub fn shape(self, dof: usize) -> Shape {
        let (dims, ndim) = match self {
            Quantity::Rnea
            | Quantity::Gravity
            | Quantity::NonlinearEffects
            | Quantity::ForwardDynamics => ([dof, 0], 1),
            Quantity::MassMatrix | Quantity::Coriolis => ([dof, dof], 2),
            Quantity::Pose(_) => ([4, 4], 2),
            Quantity::Jacobian(_) => ([6, dof], 2),
        };
        Shape { dims, ndim }
    }

    /// Computes one state into `out` (length: the product of [`Self::shape`]).
    pub fn eval(
        self,
        robot: &Robot,
        ws: &mut Workspace,
        x: [&[f64]; 3],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = robot.dof();
        match self {
            Quantity::Rnea => out.copy_from_slice(rnea(robot, ws, x[0], x[1], x[2])?.as_slice()),
            Quantity::Gravity => out.copy_from_slice(gravity_torque(robot, ws, x[0])?.as_slice()),
            Quantity::NonlinearEffects => {
                out.copy_from_slice(nonlinear_effects(robot, ws, x[0], x[1])?.as_slice())
            }
            Quantity::ForwardDynamics => {
                out.copy_from_slice(forward_dynamics(robot, ws, x[0], x[1], x[2])?.as_slice())
            }
            Quantity::MassMatrix => row_major(mass_matrix(robot, ws, x[0])?, n, n, out),
            Quantity::Coriolis => row_major(coriolis_matrix(robot, ws, x[0], x[1])?, n, n, out),
            Quantity::Pose(frame) => {
                let poses = fk(robot, ws, x[0])?;
                let p = poses.get(frame).ok_or(ModelError::UnknownFrame {
                    index: frame,
                    count: poses.len(),
                })?;
                let m = p.to_homogeneous();
                for r in 0..4 {
                    for c in 0..4 {
                        out[4 * r + c] = m[(r, c)];
                    }
                }
            }
            Quantity::Jacobian(frame) => row_major(jacobian(robot, ws, x[0], frame)?, 6, n, out),
        }
        Ok(())
    }
}

fn row_major(m: &nalgebra::DMatrix<f64>, rows: usize, cols: usize, out: &mut [f64]) {
    for r in 0..rows {
        for c in 0..cols {
            out[r * cols + c] = m[(r, c)];
        }
    }
}

/// A batch error: the index of the first failing state and what failed.
#[derive(Debug)]
pub struct BatchError {
    /// Index of the state.
    pub state: usize,
    /// The error of that state.
    pub error: ModelError,
}

impl std::fmt::Display for BatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "state {}: {}", self.state, self.error)
    }
}

/// Runs `per_state` over `n` states. `inputs[k]` holds input `k` of every
/// state, row-major (`n * dof` values); `out_len` values per state.
/// `per_state` gets its own scratch value (made by `make_scratch`, once per
/// chunk). Returns `n * out_len` values, or the error of the first failing
/// state.
pub fn run_batch<S, M, F>(
    n: usize,
    dof: usize,
    inputs: &[Vec<f64>],
    out_len: usize,
    make_scratch: M,
    per_state: F,
) -> Result<Vec<f64>, BatchError>
where
    M: Fn() -> S + Sync,
    F: Fn(&mut S, [&[f64]; 3], &mut [f64]) -> Result<(), ModelError> + Sync,
{
    let mut out = vec![0.0; n * out_len];
    if n == 0 || out_len == 0 {
        return Ok(out);
    }
    let state_inputs = |k: usize| -> [&[f64]; 3] {
        let get = |i: usize| {
            inputs
                .get(i)
                .map_or(&[][..], |v| &v[k * dof..(k + 1) * dof])
        };
        [get(0), get(1), get(2)]
    };
    let run_chunk = |first: usize, chunk: &mut [f64]| -> Result<(), BatchError> {
        let mut scratch = make_scratch();
        for (i, o) in chunk.chunks_exact_mut(out_len).enumerate() {
            let k = first + i;
            per_state(&mut scratch, state_inputs(k), o)
                .map_err(|error| BatchError { state: k, error })?;
        }
        Ok(())
    };
    if n < PARALLEL_MIN_STATES {
        run_chunk(0, &mut out)?;
        return Ok(out);
    }
    let threads = rayon::current_num_threads().max(1);
    let per_chunk = n.div_ceil(threads * 4).max(1024);
    let results: Vec<Result<(), BatchError>> = out
        .par_chunks_mut(per_chunk * out_len)
        .enumerate()
        .map(|(c, chunk)| run_chunk(c * per_chunk, chunk))
        .collect();
    // the first failing state (chunks are in order)
    results.into_iter().find(Result::is_err).unwrap_or(Ok(()))?;
    Ok(out)
}

/// One quantity over a batch of states.
pub fn quantity_batch(
    robot: &Robot,
    q: Quantity,
    n: usize,
    inputs: &[Vec<f64>],
) -> Result<Vec<f64>, BatchError> {
    let dof = robot.dof();
    let out_len = q.shape(dof).len();
    run_batch(
        n,
        dof,
        inputs,
        out_len,
        || Workspace::new(robot),
        |ws, x, o| q.eval(robot, ws, x, o),
    )
}

/// Names of the compensator's outputs, in the order [`compensator_eval`] writes them.
pub const TERM_NAMES: [&str; 8] = [
    "gravity",
    "coulomb",
    "viscous",
    "inertial",
    "coriolis",
    "rotor",
    "tau_joint",
    "tau_motor",
];

/// One compensator state: the 8 vectors of [`TERM_NAMES`], dof each, one after the other.
pub fn compensator_eval(
    comp: &mut Compensator,
    x: [&[f64]; 3],
    out: &mut [f64],
) -> Result<(), ModelError> {
    let t = comp.compute(x[0], x[1], x[2])?;
    let n = t.tau_joint.len();
    for (k, v) in [
        &t.gravity,
        &t.coulomb,
        &t.viscous,
        &t.inertial,
        &t.coriolis,
        &t.rotor,
        &t.tau_joint,
        &t.tau_motor,
    ]
    .into_iter()
    .enumerate()
    {
        out[k * n..(k + 1) * n].copy_from_slice(v.as_slice());
    }
    Ok(())
}

/// The compensator over a batch: `n * 8 * dof` values (per state, the 8
/// vectors of [`TERM_NAMES`]).
pub fn compensator_batch(
    comp: &Compensator,
    n: usize,
    inputs: &[Vec<f64>],
) -> Result<Vec<f64>, BatchError> {
    let dof = comp.robot().dof();
    run_batch(
        n,
        dof,
        inputs,
        TERM_NAMES.len() * dof,
        || comp.clone(),
        compensator_eval,
    )
}
