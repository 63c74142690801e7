//! `zfd.Pmsm`: a PMSM in the dq frame (presets or parameters) and its
//! simulation over sampled inputs (the pure-Rust loop is [`crate::motor`]).

use numpy::{PyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use zfd_pmsm::{MotorParams, MotorState, Pmsm};

use super::convert::{arg, owned, shape_str};
use super::errors::motor_err;

/// A permanent-magnet synchronous motor in the rotor (dq) frame,
/// amplitude-invariant Park transform:
///
///     Ld did/dt = -Rs id + np w Lq iq + ud
///     Lq diq/dt = -Rs iq - np w Ld id - np w psi + uq
///     J  dw/dt  = Te - TL - b w,   Te = 1.5 np ((Ld - Lq) id iq + psi iq)
///
/// Pmsm(preset="A" | "B") for the paper arm's motors (A: salient, joints
/// 1-3; B: wrist), or the parameters by keyword (SI: ohm, H, Wb, kg*m^2,
/// N*m*s/rad, A, V); keywords given with a preset override it.
#[pyclass(name = "Pmsm", module = "zfd", frozen)]
pub struct PyPmsm {
    motor: Pmsm,
}

fn f64_samples(name: &str, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(vec![x; n]);
    }
    let a = arg(name, obj)?;
    let s = a.shape();
    if s != [n] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a scalar or shape ({n},) (the shape of t), got {}",
            shape_str(s)
        )));
    }
    Ok(owned(&a))
}

fn initial_state(obj: Option<&Bound<'_, PyAny>>) -> PyResult<MotorState> {
    let Some(o) = obj else {
        return Ok(MotorState::default());
    };
    if let Ok(d) = o.cast::<PyDict>() {
        let mut x = MotorState::default();
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let val: f64 = v.extract()?;
            match key.as_str() {
                "id" => x.id = val,
                "iq" => x.iq = val,
                "w" => x.w = val,
                "theta" => x.theta = val,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "initial_state: unknown key {other:?} (id, iq, w, theta)"
                    )))
                }
            }
        }
        return Ok(x);
    }
    let v: Vec<f64> = o.extract().map_err(|_| {
        PyTypeError::new_err("initial_state: expected a dict {id, iq, w, theta} or 4 numbers")
    })?;
    match v.as_slice() {
        [id, iq, w, theta] => Ok(MotorState {
            id: *id,
            iq: *iq,
            w: *w,
            theta: *theta,
        }),
        _ => Err(PyValueError::new_err(format!(
            "initial_state: expected shape (4,) (id, iq, w, theta), got ({},)",
            v.len()
        ))),
    }
}

#[pymethods]
impl PyPmsm {
    #[new]
    #[pyo3(signature = (preset = None, *, pole_pairs = None, rs = None, ld = None, lq = None, flux_linkage = None, rotor_inertia = None, viscous_damping = None, rated_current = None, max_current = None, dc_bus_voltage = None))]
    fn py_new(
        preset: Option<&str>,
        pole_pairs: Option<u32>,
        rs: Option<f64>,
        ld: Option<f64>,
        lq: Option<f64>,
        flux_linkage: Option<f64>,
        rotor_inertia: Option<f64>,
        viscous_damping: Option<f64>,
        rated_current: Option<f64>,
        max_current: Option<f64>,
        dc_bus_voltage: Option<f64>,
    ) -> PyResult<Self> {
        let custom = [
            rs.is_some(),
            ld.is_some(),
            lq.is_some(),
            flux_linkage.is_some(),
            rotor_inertia.is_some(),
            pole_pairs.is_some(),
        ];
        let mut p = match preset {
            Some("A") | Some("a") => MotorParams::preset_a(),
            Some("B") | Some("b") => MotorParams::preset_b(),
            Some(other) => {
                return Err(PyValueError::new_err(format!(
                    "unknown preset {other:?} (one of: A, B)"
                )))
            }
            None if custom.iter().any(|&c| c) => {
                if !custom.iter().all(|&c| c) {
                    return Err(PyTypeError::new_err(
                        "Pmsm without a preset needs pole_pairs, rs, ld, lq, flux_linkage and rotor_inertia",
                    ));
                }
                MotorParams {
                    viscous_loss: 0.0,
                    rated_current: 1e6,
                    max_current: 1e6,
                    dc_bus_voltage: 1e6,
                    ..MotorParams::preset_a()
                }
            }
            None => MotorParams::preset_a(),
        };
        if let Some(x) = pole_pairs {
            p.pole_pairs = x;
        }
        for (dst, v) in [
            (&mut p.rs, rs),
            (&mut p.ld, ld),
            (&mut p.lq, lq),
            (&mut p.flux_linkage, flux_linkage),
            (&mut p.rotor_inertia, rotor_inertia),
            (&mut p.viscous_loss, viscous_damping),
            (&mut p.rated_current, rated_current),
            (&mut p.max_current, max_current),
            (&mut p.dc_bus_voltage, dc_bus_voltage),
        ] {
            if let Some(x) = v {
                *dst = x;
            }
        }
        Ok(Self {
            motor: Pmsm::new(p).map_err(motor_err)?,
        })
    }

    /// Integrates the motor over the sample times t [s] (1-D, strictly
    /// increasing) with RK4, `substeps` steps per interval; the inputs at
    /// t[k] -- ud, uq [V], load_torque [N*m], arrays of len(t) or scalars --
    /// are held on [t[k], t[k+1]) (zero-order hold). `locked_rotor` holds
    /// w = 0. `initial_state`: {id, iq, w, theta} (default all 0).
    ///
    /// Returns {"t", "id", "iq" [A], "w" [rad/s, mechanical], "theta" [rad,
    /// mechanical, not wrapped], "Te" [N*m]} at the times t (sample 0 is the
    /// initial state). Releases the GIL.
    #[pyo3(signature = (t, ud, uq, load_torque = None, substeps = 1, locked_rotor = false, initial_state = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        ud: &Bound<'py, PyAny>,
        uq: &Bound<'py, PyAny>,
        load_torque: Option<&Bound<'py, PyAny>>,
        substeps: u32,
        locked_rotor: bool,
        initial_state: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ta = arg("t", t)?;
        if ta.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "t: expected shape (N,), got {}",
                shape_str(ta.shape())
            )));
        }
        let tv = owned(&ta);
        let n = tv.len();
        let udv = f64_samples("ud", ud, n)?;
        let uqv = f64_samples("uq", uq, n)?;
        let tlv = match load_torque {
            Some(o) => f64_samples("load_torque", o, n)?,
            None => vec![0.0; n],
        };
        let x0 = self::initial_state(initial_state)?;
        let motor = self.motor;
        let r = py
            .detach(|| crate::motor::run(&motor, &tv, &udv, &uqv, &tlv, substeps, locked_rotor, x0))
            .map_err(PyValueError::new_err)?;
        let d = PyDict::new(py);
        d.set_item("t", PyArray1::from_vec(py, tv))?;
        d.set_item("id", PyArray1::from_vec(py, r.id))?;
        d.set_item("iq", PyArray1::from_vec(py, r.iq))?;
        d.set_item("w", PyArray1::from_vec(py, r.w))?;
        d.set_item("theta", PyArray1::from_vec(py, r.theta))?;
        d.set_item("Te", PyArray1::from_vec(py, r.te))?;
        Ok(d)
    }

    /// Electromagnetic torque Te = 1.5 np ((Ld - Lq) id iq + psi iq) [N*m] for currents [A].
    fn torque(&self, id: f64, iq: f64) -> f64 {
        self.motor.torque(zfd_pmsm::Dq { d: id, q: iq })
    }

    /// The parameters: {pole_pairs, rs, ld, lq, flux_linkage, rotor_inertia,
    /// viscous_damping, rated_current, max_current, dc_bus_voltage} (SI).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.motor.params();
        let d = PyDict::new(py);
        d.set_item("pole_pairs", p.pole_pairs)?;
        d.set_item("rs", p.rs)?;
        d.set_item("ld", p.ld)?;
        d.set_item("lq", p.lq)?;
        d.set_item("flux_linkage", p.flux_linkage)?;
        d.set_item("rotor_inertia", p.rotor_inertia)?;
        d.set_item("viscous_damping", p.viscous_loss)?;
        d.set_item("rated_current", p.rated_current)?;
        d.set_item("max_current", p.max_current)?;
        d.set_item("dc_bus_voltage", p.dc_bus_voltage)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let p = self.motor.params();
        format!(
            "Pmsm(pole_pairs={}, rs={}, ld={}, lq={}, flux_linkage={}, rotor_inertia={}, viscous_damping={})",
            p.pole_pairs, p.rs, p.ld, p.lq, p.flux_linkage, p.rotor_inertia, p.viscous_loss
        )
    }
}
