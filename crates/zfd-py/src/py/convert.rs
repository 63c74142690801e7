//! Arrays in and out: numpy (or list) arguments as float64 arrays, the
//! shape checks of one state `(dof,)` or a batch `(N, dof)`, the fast
//! path of a single-state call, and results as new arrays or into `out=`.

use std::sync::{Mutex, MutexGuard};

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArrayDyn, PyArrayLikeDyn, PyArrayMethods,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use zfd_core::MAX_DOF;

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a panic while holding the lock cannot leave the scratch space invalid
    // (every call rewrites what it reads), so a poisoned lock is used as is
    m.lock().unwrap_or_else(|p| p.into_inner())
}
pub(super) type Arg<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

pub(super) fn arg<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Arg<'py>> {
    obj.extract::<Arg<'py>>().map_err(|e| {
        PyTypeError::new_err(format!(
            "{name}: expected an array (or list) of floats, got {} ({e})",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ))
    })
}

pub(super) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Single state (`None`) or a batch of `N` states (`Some(N)`): every input
/// must be `(dof,)`, or all `(N, dof)` with the same `N`.
pub(super) fn classify(
    dof: usize,
    args: &[(&str, &PyReadonlyArrayDyn<'_, f64>)],
) -> PyResult<Option<usize>> {
    let (name0, a0) = args[0];
    let s0 = a0.shape();
    let batch = match s0 {
        [n] if *n == dof => None,
        [n, d] if *d == dof => Some(*n),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{name0}: expected shape ({dof},) or (N, {dof}), got {}",
                shape_str(s0)
            )))
        }
    };
    for &(name, a) in &args[1..] {
        if a.shape() != s0 {
            return Err(PyValueError::new_err(format!(
                "{name}: expected shape {} (the shape of {name0}), got {}",
                shape_str(s0),
                shape_str(a.shape())
            )));
        }
    }
    Ok(batch)
}

/// The values, row-major, as an owned buffer.
pub(super) fn owned(a: &PyReadonlyArrayDyn<'_, f64>) -> Vec<f64> {
    match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    }
}

/// The values of a single state: borrowed when contiguous.
pub(super) fn state<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>, buf: &'a mut Vec<f64>) -> &'a [f64] {
    match a.as_slice() {
        Ok(s) => s,
        Err(_) => {
            *buf = a.as_array().iter().copied().collect();
            buf
        }
    }
}

/// The fast path of a single-state call: copies a 1-D, C-contiguous float64
/// numpy array of length `n` into `dst`, skipping numpy's borrow tracking
/// (the one cost that would dominate a sub-microsecond call). Returns
/// `false` (and copies nothing) for anything else, which then takes the
/// general, checked path.
#[allow(unsafe_code)]
pub(super) fn fast_state(obj: &Bound<'_, PyAny>, n: usize, dst: &mut [f64; MAX_DOF]) -> bool {
    let Ok(a) = obj.cast::<PyArray1<f64>>() else {
        return false;
    };
    if n > MAX_DOF || a.len() != n || !a.is_c_contiguous() {
        return false;
    }
    // SAFETY: `a` is a float64 array of `n` contiguous elements (checked
    // above); we hold the GIL (the `Bound` proves it) and copy the values out
    // at once without running any Python code, so no Python thread can
    // resize, free or write the buffer meanwhile. The only other writers
    // could be Rust code holding a numpy read-write borrow in a detached
    // thread; this crate never keeps one across `detach` (batch inputs are
    // copied before the GIL is released, outputs written after).
    match unsafe { a.as_slice() } {
        Ok(s) => {
            dst[..n].copy_from_slice(s);
            true
        }
        Err(_) => false,
    }
}
/// `values` (row-major, of shape `shape`) as a new array, or copied into `out`.
pub(super) fn emit<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
    out: Option<Bound<'py, PyArrayDyn<f64>>>,
) -> PyResult<Bound<'py, PyAny>> {
    match out {
        None => {
            if shape.len() == 1 {
                return Ok(PyArray1::from_vec(py, values).into_any());
            }
            let a = ArrayD::from_shape_vec(IxDyn(shape), values)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok(a.into_pyarray(py).into_any())
        }
        Some(o) => {
            if o.shape() != shape {
                return Err(PyValueError::new_err(format!(
                    "out: expected shape {}, got {}",
                    shape_str(shape),
                    shape_str(o.shape())
                )));
            }
            {
                let mut w = o
                    .try_readwrite()
                    .map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
                match w.as_slice_mut() {
                    Ok(s) => s.copy_from_slice(&values),
                    Err(_) => {
                        let mut v = w.as_array_mut();
                        for (d, s) in v.iter_mut().zip(values.iter()) {
                            *d = *s;
                        }
                    }
                }
            }
            Ok(o.into_any())
        }
    }
}

/// One state's output, no intermediate `Vec` for the common vector case.
pub(super) fn emit_slice<'py>(
    py: Python<'py>,
    values: &[f64],
    shape: &[usize],
    out: Option<Bound<'py, PyArrayDyn<f64>>>,
) -> PyResult<Bound<'py, PyAny>> {
    if out.is_none() && shape.len() == 1 {
        return Ok(PyArray1::from_slice(py, values).into_any());
    }
    emit(py, values.to_vec(), shape, out)
}

/// A gain argument: a number for every joint, or a sequence of numbers
/// (one per joint); `None` for an absent or `None` argument.
pub(super) fn per_joint(
    name: &str,
    v: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<zfd::PerJoint>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Some(zfd::PerJoint::All(x)));
    }
    v.extract::<Vec<f64>>()
        .map(|xs| Some(zfd::PerJoint::Each(xs)))
        .map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "{name}: expected a number or a sequence of numbers (one per joint)"
            ))
        })
}
