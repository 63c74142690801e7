//! `zfd.Compensator`: the zero-force-drag compensator's motor command and
//! its breakdown by term, for one state or a batch.

use std::sync::Mutex;

use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use zfd_core::{Compensator, Gains, Mode, SignModel};

use super::convert::{arg, classify, emit, emit_slice, lock, owned, per_joint, state};
use super::errors::{batch_err, input_err};
use super::robot::PyRobot;
use crate::batch::{self, TERM_NAMES};

/// The zero-force-drag compensator (eq (9)-(16) of the paper):
///
///     tau_m = T (kg G + ki (H qdd + C qd) + kv Fv qd + kc Fc s(qd)) + ki Jm r qdd,  T = diag(1/r)
///
/// mode: "gravity" (gains 1, 0, 0, 0), "gravity-friction" (1, 1, 1, 0) or
/// "full" (1, 1, 1, 1: the paper's model); a gain given overrides the
/// mode's, as one number for every joint or a list with one per joint
/// (``coulomb_gain=[1, 1.5, 1, 1, 1, 1]``; ``joint_gains`` reads them back).
/// sign: "tanh" (tanh(qd / velocity_scale), the default,
/// velocity_scale 0.01 rad/s), "sign" (exact, sign(0) = 0) or "linear"
/// (saturated outside |qd| < velocity_scale).
///
/// NOTE the inertia gain of "full" differs from the simulation's: here
/// ki = 1 (the paper's), while ``zfd.simulate(mode="full")`` and ``zfd
/// simulate`` run the 10 kHz loop with ki = ``zfd.FULL_MODE_INERTIA_GAIN``
/// (0.6: the estimated acceleration lags the true one, and ki = 1 leaves
/// the arm with almost no apparent inertia). To reproduce a trace's
/// ``terms`` from its ``q_est``, ``qd_est``, ``qdd_est``, pass
/// ``inertia_gain=zfd.FULL_MODE_INERTIA_GAIN``; with the default, the
/// inertial and rotor terms differ (by up to 1.24 N*m on joint 2 in drag-j2).
#[pyclass(name = "Compensator", module = "zfd", frozen)]
pub struct PyCompensator {
    comp: Mutex<Compensator>,
}

impl PyCompensator {
    /// The terms of one state or a batch: (`Some(n)` for a batch of `n`,
    /// per state the vectors of [`TERM_NAMES`] one after the other, dof). A
    /// batch runs on a copy of the compensator with the GIL released.
    fn eval<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<(Option<usize>, Vec<f64>, usize)> {
        let (qa, qda, qdda) = (arg("q", q)?, arg("qd", qd)?, arg("qdd", qdd)?);
        let dof = lock(&self.comp).robot().dof();
        let b = classify(dof, &[("q", &qa), ("qd", &qda), ("qdd", &qdda)])?;
        match b {
            None => {
                let mut o = vec![0.0; TERM_NAMES.len() * dof];
                let (mut b0, mut b1, mut b2) = (Vec::new(), Vec::new(), Vec::new());
                batch::compensator_eval(
                    &mut lock(&self.comp),
                    [
                        state(&qa, &mut b0),
                        state(&qda, &mut b1),
                        state(&qdda, &mut b2),
                    ],
                    &mut o,
                )
                .map_err(input_err)?;
                Ok((None, o, dof))
            }
            Some(n) => {
                let inputs = vec![owned(&qa), owned(&qda), owned(&qdda)];
                let comp = lock(&self.comp).clone();
                let v = py
                    .detach(|| batch::compensator_batch(&comp, n, &inputs))
                    .map_err(batch_err)?;
                Ok((Some(n), v, dof))
            }
        }
    }
}

/// Term `k` of [`TERM_NAMES`] out of what [`PyCompensator::eval`] gives
/// (one state: `(dof,)`; a batch of `n`: `(n, dof)`), as a new array or
/// into `out`.
fn term<'py>(
    py: Python<'py>,
    batch: Option<usize>,
    v: &[f64],
    dof: usize,
    k: usize,
    out: Option<Bound<'py, PyArrayDyn<f64>>>,
) -> PyResult<Bound<'py, PyAny>> {
    match batch {
        None => emit_slice(py, &v[k * dof..(k + 1) * dof], &[dof], out),
        Some(n) => {
            let t: Vec<f64> = v
                .chunks_exact(TERM_NAMES.len() * dof)
                .flat_map(|s| s[k * dof..(k + 1) * dof].iter().copied())
                .collect();
            emit(py, t, &[n, dof], out)
        }
    }
}

fn sign_name(s: SignModel) -> &'static str {
    match s {
        SignModel::Sign => "sign",
        SignModel::Tanh { .. } => "tanh",
        SignModel::Linear { .. } => "linear",
    }
}

/// A gain argument checked against `dof` joints (one value or one per
/// joint, finite); `None` when it was not given.
fn gain_arg(
    name: &'static str,
    v: Option<&Bound<'_, PyAny>>,
    dof: usize,
) -> PyResult<Option<zfd::PerJoint>> {
    let Some(p) = per_joint(name, v)? else {
        return Ok(None);
    };
    p.check_len(name, dof)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    if let Some(x) = p.values().iter().find(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite, got {x}"
        )));
    }
    Ok(Some(p))
}

fn gains_dict(py: Python<'_>, g: Gains) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gravity", g.gravity)?;
    d.set_item("viscous", g.viscous)?;
    d.set_item("coulomb", g.coulomb)?;
    d.set_item("inertia", g.inertia)?;
    Ok(d)
}

#[pymethods]
impl PyCompensator {
    #[new]
    #[pyo3(signature = (robot, mode = "full", gravity_gain = None, viscous_gain = None, coulomb_gain = None, inertia_gain = None, *, sign = "tanh", velocity_scale = 0.01))]
    fn py_new(
        robot: &PyRobot,
        mode: &str,
        gravity_gain: Option<&Bound<'_, PyAny>>,
        viscous_gain: Option<&Bound<'_, PyAny>>,
        coulomb_gain: Option<&Bound<'_, PyAny>>,
        inertia_gain: Option<&Bound<'_, PyAny>>,
        sign: &str,
        velocity_scale: f64,
    ) -> PyResult<Self> {
        let m: Mode = mode
            .parse()
            .map_err(|e: zfd_core::UnknownName| PyValueError::new_err(e.to_string()))?;
        let dof = robot.robot.dof();
        let given = [
            gain_arg("gravity_gain", gravity_gain, dof)?,
            gain_arg("viscous_gain", viscous_gain, dof)?,
            gain_arg("coulomb_gain", coulomb_gain, dof)?,
            gain_arg("inertia_gain", inertia_gain, dof)?,
        ];
        // joint j's gains: the mode's, with what the arguments give
        let joint = |j: usize| {
            let mut g = Gains::for_mode(m);
            let slots = [
                &mut g.gravity,
                &mut g.viscous,
                &mut g.coulomb,
                &mut g.inertia,
            ];
            for (slot, p) in slots.into_iter().zip(&given) {
                if let Some(p) = p {
                    *slot = p.get(j);
                }
            }
            g
        };
        let per_joint = given
            .iter()
            .any(|p| matches!(p, Some(zfd::PerJoint::Each(_))));
        let joint_gains: Vec<Gains> = (0..dof).map(joint).collect();
        let g = joint_gains[0];
        let s = match sign {
            "tanh" => SignModel::Tanh { velocity_scale },
            "sign" => SignModel::Sign,
            "linear" => SignModel::Linear {
                band: velocity_scale,
            },
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown sign {other:?} (one of: tanh, sign, linear)"
                )))
            }
        };
        let comp = Compensator::new(&robot.robot, m)
            .with_gains(g)
            .and_then(|c| {
                if per_joint {
                    c.with_joint_gains(&joint_gains)
                } else {
                    Ok(c)
                }
            })
            .and_then(|c| c.with_sign_model(s))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            comp: Mutex::new(comp),
        })
    }

    /// Motor-side command tau_m [N*m at the motor shaft] for the estimated
    /// state q [rad], qd [rad/s], qdd [rad/s^2]: (dof,) -> (dof,), (N, dof) -> (N, dof).
    #[pyo3(signature = (q, qd, qdd, *, out = None))]
    fn motor_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (b, v, dof) = self.eval(py, q, qd, qdd)?;
        term(py, b, &v, dof, TERM_NAMES.len() - 1, out)
    }

    /// The breakdown by term, joint side [N*m] with the gains applied:
    /// {"gravity", "coulomb", "viscous", "inertial" (H qdd), "coriolis" (C qd),
    /// "rotor" (Jm r^2 qdd), "tau_joint" (their sum), "tau_motor" (tau_joint / r,
    /// motor side)}, each (dof,) or (N, dof).
    fn terms<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (b, v, dof) = self.eval(py, q, qd, qdd)?;
        let d = PyDict::new(py);
        for (k, name) in TERM_NAMES.iter().enumerate() {
            d.set_item(*name, term(py, b, &v, dof, k, None)?)?;
        }
        Ok(d)
    }

    /// The mode's name.
    #[getter]
    fn mode(&self) -> &'static str {
        lock(&self.comp).mode().name()
    }

    /// The gains in use: {"gravity", "viscous", "coulomb", "inertia"} (the
    /// first joint's, which are every joint's unless given per joint).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        gains_dict(py, lock(&self.comp).gains())
    }

    /// The gains of each joint: a list of dicts as `gains`.
    #[getter]
    fn joint_gains<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let c = lock(&self.comp);
        c.joint_gains().iter().map(|g| gains_dict(py, *g)).collect()
    }

    /// The sign model: "sign", "tanh" or "linear".
    #[getter]
    fn sign(&self) -> &'static str {
        sign_name(lock(&self.comp).sign_model())
    }

    /// The sign model's velocity scale (tanh) or band (linear) [rad/s]; None for "sign".
    #[getter]
    fn velocity_scale(&self) -> Option<f64> {
        match lock(&self.comp).sign_model() {
            SignModel::Sign => None,
            SignModel::Tanh { velocity_scale } => Some(velocity_scale),
            SignModel::Linear { band } => Some(band),
        }
    }

    /// The compensator's model.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot::new(lock(&self.comp).robot().clone())
    }

    fn __repr__(&self) -> String {
        let c = lock(&self.comp);
        let g = c.gains();
        format!(
            "Compensator(mode={:?}, gravity_gain={}, viscous_gain={}, coulomb_gain={}, inertia_gain={}, sign={:?})",
            c.mode().name(),
            g.gravity,
            g.viscous,
            g.coulomb,
            g.inertia,
            sign_name(c.sign_model())
        )
    }
}
