//! `zfd.identify`: friction and base inertial parameters from a trace, as
//! `zfd calibrate identify` does from a log.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use zfd_core::Robot;

use super::errors::calib_err;
use super::robot::PyRobot;
use super::trace::PyRawTrace;

/// Identifies joint friction (and, when the data excites them, the base
/// inertial parameters) from a trace by least squares on the dynamic
/// regressor, as `zfd calibrate identify` does from a log.
///
/// `robot` is the model the trace was run with (default: the paper arm);
/// `state` "auto" (the true state for ideal-sensor runs, else the
/// estimate), "estimated", "estimated-raw" or "true"; `params` "auto",
/// "friction" or "full"; `stribeck_velocity` [rad/s] fits a Stribeck term;
/// `friction_model` "standard" or "load" (also the load coefficient of each
/// joint, as `--friction-model load`).
/// Returns (report as JSON, the identified model file as JSON text (any
/// robot has one), the report as text). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (trace, robot = None, state = "auto", params = "auto", stribeck_velocity = None, min_speed = 0.04, friction_model = "standard"))]
pub(super) fn identify(
    py: Python<'_>,
    trace: &PyRawTrace,
    robot: Option<PyRef<'_, PyRobot>>,
    state: &str,
    params: &str,
    stribeck_velocity: Option<f64>,
    min_speed: f64,
    friction_model: &str,
) -> PyResult<(String, String, String)> {
    let robot = robot
        .map(|r| r.robot.clone())
        .unwrap_or_else(Robot::paper_arm);
    let ideal = trace
        .run
        .get("options_json")
        .and_then(|o| serde_json::from_str::<serde_json::Value>(o).ok())
        .and_then(|v| v.get("ideal_sensors").and_then(|b| b.as_bool()))
        .unwrap_or(false);
    let mut opts = zfd::IdentifyOptions {
        parameters: params
            .parse()
            .map_err(|e: zfd_core::UnknownName| PyValueError::new_err(e.to_string()))?,
        stribeck_velocity,
        min_speed,
        friction_model: friction_model
            .parse()
            .map_err(|e: zfd_core::UnknownName| PyValueError::new_err(e.to_string()))?,
        ..zfd::IdentifyOptions::default()
    };
    opts.state = match state {
        "auto" => {
            if ideal {
                zfd::StateSource::True
            } else {
                zfd::StateSource::Estimated
            }
        }
        other => other
            .parse()
            .map_err(|e: zfd_core::UnknownName| PyValueError::new_err(e.to_string()))?,
    };
    // a log whose zfd channels are decimated identifies from the ticks that
    // have every channel, as `zfd calibrate identify --from` does
    let records: Vec<_> = if trace.complete.is_empty() {
        trace.records.clone()
    } else {
        trace
            .records
            .iter()
            .zip(&trace.complete)
            .filter_map(|(r, &c)| c.then_some(*r))
            .collect()
    };
    let (id, file) = py
        .detach(|| -> Result<_, zfd::CalibError> {
            let id = zfd::identify(&records, &robot, &opts)?;
            let file = id.model_file(&robot)?;
            Ok((id, file))
        })
        .map_err(calib_err)?;
    let json = serde_json::to_string(&id).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((json, file.to_json_string(), id.report()))
}
