//! `zfd._zfd.RawTrace` (wrapped by `zfd.Trace`): the ticks of a run or a
//! log as numpy arrays, its summary and description, writing it as MCAP
//! and `read_mcap` reading one back.

use std::collections::BTreeMap;
use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use zfd::{LogError as RsLogError, RunInfo, TickRecord};
use zfd_core::Robot;

use super::convert::emit;
use super::errors::{log_err, require_file, LogError};
use super::interrupt::interruptible;
use super::robot::PyRobot;

/// The raw result of a run or a log: the ticks and what describes them.
/// `zfd.Trace` (python/zfd/__init__.py) wraps it with numpy attributes.
#[pyclass(name = "RawTrace", module = "zfd._zfd", frozen)]
pub struct PyRawTrace {
    pub(super) records: Vec<TickRecord>,
    pub(super) joint_names: Vec<String>,
    /// The run's summary (the CLI's `--json`), or a log's own, verbatim; a
    /// log of this trace gets it as it is, wall-clock figures included.
    pub(super) summary_json: Option<String>,
    pub(super) run: BTreeMap<String, String>,
    pub(super) robot: Option<Robot>,
    pub(super) info: RunInfo,
    /// Per record, whether it has every channel (a log's zfd channels may be
    /// decimated: NaN between); empty: all have.
    pub(super) complete: Vec<bool>,
}

/// The per-joint channels of a trace outside `terms`, by name, in
/// [`zfd::JOINT_CHANNELS`]'s order (the one declaration of a tick's channels).
pub(super) fn joint_channels() -> Vec<&'static str> {
    zfd::JOINT_CHANNELS
        .iter()
        .filter(|c| !c.term)
        .map(|c| c.name)
        .collect()
}

/// The compensator's terms (`trace.terms`), by name.
pub(super) fn term_channels() -> Vec<&'static str> {
    zfd::JOINT_CHANNELS
        .iter()
        .filter(|c| c.term)
        .map(|c| c.name)
        .collect()
}

/// Each channel's description, unit in brackets (the log's JSON Schema's).
pub(super) fn channel_descriptions() -> Vec<(&'static str, &'static str)> {
    zfd::JOINT_CHANNELS
        .iter()
        .map(|c| (c.name, c.description))
        .collect()
}

fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

#[pymethods]
impl PyRawTrace {
    /// Every channel as numpy arrays: {"t" (N,), "tick" (N,) int64, the
    /// per-joint channels (N, dof), "force_operator" (N, 3), "safety" (N,)
    /// uint32, "terms": {name: (N, dof)}, "flags": {name: (N,) bool}}.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.joint_names.len();
        let recs = &self.records;
        let rows = recs.len();
        let d = PyDict::new(py);
        d.set_item(
            "t",
            PyArray1::from_vec(py, recs.iter().map(|r| r.t).collect()),
        )?;
        d.set_item(
            "tick",
            PyArray1::from_vec(py, recs.iter().map(|r| r.tick as i64).collect()),
        )?;
        let terms = PyDict::new(py);
        for c in &zfd::JOINT_CHANNELS {
            let values: Vec<f64> = recs
                .iter()
                .flat_map(|r| c.get(r).iter().copied().take(n))
                .collect();
            let a = emit(py, values, &[rows, n], None)?;
            if c.term {
                terms.set_item(c.name, a)?;
            } else {
                d.set_item(c.name, a)?;
            }
        }
        d.set_item("terms", terms)?;
        let f: Vec<f64> = recs.iter().flat_map(|r| r.force_operator).collect();
        d.set_item("force_operator", emit(py, f, &[rows, 3], None)?)?;
        d.set_item(
            "safety",
            PyArray1::from_vec(py, recs.iter().map(|r| r.safety).collect()),
        )?;
        let flags = PyDict::new(py);
        for (name, bit) in zfd::SafetyFlags::named_bits() {
            let bit = bit.bits();
            flags.set_item(
                name,
                PyArray1::from_vec(py, recs.iter().map(|r| r.safety & bit != 0).collect()),
            )?;
        }
        d.set_item("flags", flags)?;
        Ok(d)
    }

    /// Joint names.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    /// The run's metrics (the CLI's --json) as a dict, or None (a log without one).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.summary_json
            .as_deref()
            .map(|s| json_loads(py, s))
            .transpose()
    }

    /// The run's description (the log's zfd.run record): scenario, mode, seed,
    /// duration_s, options_json (str values).
    #[getter]
    fn run<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.run {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The robot the run used, if known (a log keeps it as URDF).
    #[getter]
    fn robot(&self) -> Option<PyRobot> {
        self.robot.clone().map(PyRobot::new)
    }

    /// Number of ticks kept.
    fn __len__(&self) -> usize {
        self.records.len()
    }

    /// Writes the ticks as an MCAP log (Foxglove opens it; `zfd.read_mcap`
    /// reads it back), with the robot's URDF, the run's description and its
    /// summary (as measured, wall-clock figures included, as the CLI's logs).
    /// Ctrl-C raises KeyboardInterrupt and leaves the file finished with
    /// the ticks written so far (its `zfd.run` status `interrupted`).
    fn to_mcap(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let robot = self
            .robot
            .as_ref()
            .ok_or_else(|| LogError::new_err("to_mcap: this trace has no robot model"))?;
        let summary = self.summary_json.clone();
        let records = &self.records;
        let info = &self.info;
        // Ctrl-C stops the writing: the file is finished as far as it got
        // (status `interrupted`) and KeyboardInterrupt raised
        let stop = zfd::StopFlag::new();
        let write = || -> Result<(), RsLogError> {
            // the trace as it is: every channel of every record, none dropped
            let opts = zfd::LogOptions {
                diag_decimate: 1,
                tf_decimate: 1,
                when_full: zfd::WhenFull::Wait,
                ..zfd::LogOptions::default()
            };
            let mut l = zfd::McapLogger::create(&path, robot, info, opts)?;
            for r in records {
                if stop.is_requested() {
                    l.finish_interrupted(summary.as_deref())?;
                    return Ok(());
                }
                l.log(r)?;
            }
            l.finish(summary.as_deref())?;
            Ok(())
        };
        interruptible(py, &stop, write)?.map_err(log_err)
    }
}
/// Reads an MCAP log written by `zfd simulate --out` or `Trace.to_mcap`.
/// Raises FileNotFoundError, LogError (not MCAP, not a zfd log).
#[pyfunction]
pub(super) fn read_mcap(py: Python<'_>, path: PathBuf) -> PyResult<PyRawTrace> {
    require_file(&path)?;
    let l = py.detach(|| zfd::read_log(&path)).map_err(log_err)?;
    let robot = l.urdf.as_deref().and_then(|u| Robot::from_urdf_str(u).ok());
    let get = |k: &str| l.run.get(k).cloned().unwrap_or_default();
    let info = RunInfo {
        scenario: get("scenario"),
        mode: get("mode"),
        seed: get("seed").parse().unwrap_or(0),
        duration_s: get("duration_s").parse().unwrap_or(0.0),
        options_json: get("options_json"),
    };
    Ok(PyRawTrace {
        complete: l.complete,
        records: l.records,
        joint_names: l.joint_names,
        summary_json: l.summary_json,
        run: l.run,
        robot,
        info,
    })
}
