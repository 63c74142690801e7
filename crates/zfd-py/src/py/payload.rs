//! Payloads and tools: the `payload=` and `tool=` arguments of
//! `zfd.simulate` and `zfd.identify_payload` (the payload wizard, as `zfd
//! calibrate payload` runs it).

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use zfd::PayloadOptions;
use zfd_core::{Payload, ToolFile};

use super::errors::{calib_err, payload_err, require_file};
use super::interrupt::interruptible;
use super::load::{text_or_path, with_drives};
use super::simulate::{apply_lock, lock_pairs_arg, robot_arg};

/// A payload or tool argument: `(mass, (x, y, z))`, `(mass, (x, y, z),
/// (ixx, ixy, ixz, iyy, iyz, izz))`, a dict with the tool file's keys
/// (`mass`, `com`, optional `inertia`; what `identify_payload` returns is
/// one), `"MASS@X,Y,Z"` (the CLI's form) or, where `file_ok`, a tool
/// file's path. `None` and 0 kg: none.
pub(super) fn payload_arg(
    what: &str,
    obj: Option<&Bound<'_, PyAny>>,
    file_ok: bool,
) -> PyResult<Option<Payload>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let json = obj.py().import("json")?.call_method1("dumps", (d,))?;
        let text: String = json.extract()?;
        return ToolFile::parse(&text).map(Some).map_err(payload_err);
    }
    let is_text = obj.cast::<PyString>().is_ok();
    if is_text || (file_ok && obj.hasattr("__fspath__")?) {
        let (text, path) = text_or_path(obj)?;
        if let Some(t) = text.as_deref().filter(|t| !file_ok || t.contains('@')) {
            return t.parse::<Payload>().map(Some).map_err(payload_err);
        }
        if file_ok {
            require_file(&path)?;
            return zfd::load_tool(&path)
                .map(Some)
                .map_err(|e| super::errors::PayloadError::new_err(e.to_string()));
        }
    }
    let bad = || {
        PyTypeError::new_err(format!(
            "{what}: expected (mass, (x, y, z)), (mass, (x, y, z), (ixx, ixy, ixz, iyy, iyz, izz)), a dict with mass, com and inertia, or \"MASS@X,Y,Z\"{}",
            if file_ok { ", or a tool file's path" } else { "" }
        ))
    };
    let items: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .map_err(|_| bad())?
        .collect::<PyResult<_>>()
        .map_err(|_| bad())?;
    let mass: f64 = match items.first() {
        Some(m) => m.extract().map_err(|_| bad())?,
        None => return Err(bad()),
    };
    let com: [f64; 3] = match items.get(1) {
        Some(c) => c.extract().map_err(|_| bad())?,
        None => return Err(bad()),
    };
    let inertia: [f64; 6] = match items.get(2) {
        Some(i) if !i.is_none() => i.extract().map_err(|_| bad())?,
        _ => [0.0; 6],
    };
    if items.len() > 3 {
        return Err(bad());
    }
    Payload::new(mass, com, inertia)
        .map(Some)
        .map_err(payload_err)
}

/// The payload wizard on the virtual arm, as `zfd calibrate payload`:
/// returns the identification as JSON (`mass`, `com`, `mass_std`,
/// `com_std`, `inertia` and `inertia_std`: six floats with `inertia`, else
/// null, `identification`).
/// Releases the GIL; Ctrl-C stops the wizard and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (robot = None, payload = None, seed = 0, *, tool = None, poses = 8, ideal_sensors = false, drives = None, lock = None, inertia = false))]
#[allow(clippy::too_many_arguments)]
pub(super) fn identify_payload(
    py: Python<'_>,
    robot: Option<&Bound<'_, PyAny>>,
    payload: Option<&Bound<'_, PyAny>>,
    seed: u64,
    tool: Option<&Bound<'_, PyAny>>,
    poses: usize,
    ideal_sensors: bool,
    drives: Option<&Bound<'_, PyAny>>,
    lock: Option<&Bound<'_, PyAny>>,
    inertia: bool,
) -> PyResult<String> {
    let lock = match lock {
        Some(l) if !l.is_none() => lock_pairs_arg(l)?,
        _ => Vec::new(),
    };
    let robot = match robot {
        None => zfd_core::Robot::paper_arm(),
        Some(r) => robot_arg("robot", r, &[])?.0,
    };
    let robot = apply_lock(robot, &lock)?;
    let robot = with_drives(robot, drives, None, &lock)?;
    zfd::check_model(&robot).map_err(|e| super::errors::ModelError::new_err(e.to_string()))?;
    let stop = zfd::StopFlag::new();
    let opts = PayloadOptions {
        payload: payload_arg("payload", payload, false)?.unwrap_or_default(),
        prior: payload_arg("tool", tool, true)?.unwrap_or_default(),
        poses,
        noise: (!ideal_sensors).then(zfd::SensorNoise::default),
        seed,
        inertia,
        // Ctrl-C stops the wizard and raises KeyboardInterrupt
        stop: Some(stop.clone()),
        ..PayloadOptions::default()
    };
    let id =
        interruptible(py, &stop, || zfd::identify_payload(&robot, &opts))?.map_err(calib_err)?;
    serde_json::to_string(&id).map_err(|e| PyTypeError::new_err(e.to_string()))
}
