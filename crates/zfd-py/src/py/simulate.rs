//! `zfd.simulate` (a scenario on the virtual hardware at 10 kHz, as `zfd
//! simulate` runs it) and `zfd.scenarios`.

use std::collections::BTreeMap;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use zfd::{RunInfo, SimOptions};
use zfd_core::Robot;

use super::convert::per_joint;
use super::errors::{input_err, sim_err, ModelError, SimulationError};
use super::interrupt::interruptible;
use super::load::{load_robot_spec_locked, locked_pairs, text_or_path, with_drives};
use super::payload::payload_arg;
use super::robot::PyRobot;
use super::trace::PyRawTrace;

/// A robot argument: a `Robot`, `"paper-arm"` or a model file path (with
/// the spec string), the joints of `lock` locked (a URDF's while it is
/// read, as the CLI's `--lock`: a Panda's mimic fingers lock).
pub(super) fn robot_arg(
    what: &str,
    r: &Bound<'_, PyAny>,
    lock: &[(String, f64)],
) -> PyResult<(Robot, String)> {
    if let Ok(r) = r.cast::<PyRobot>() {
        let r = r.get();
        let robot = apply_lock(r.robot.clone(), lock)?;
        return Ok((robot, r.robot.name().to_string()));
    }
    let (_, p) = text_or_path(r).map_err(|_| {
        PyTypeError::new_err(format!("{what}: expected a Robot, \"paper-arm\" or a path"))
    })?;
    let spec = p.to_string_lossy().into_owned();
    Ok((load_robot_spec_locked(&spec, lock)?, spec))
}

/// `simulate(lock=...)`: a dict `{name: value}` or a sequence of
/// `(name, value)` pairs \[rad or m\], checked as `--lock` is (finite
/// values, no name twice).
pub(super) fn lock_pairs_arg(lock: &Bound<'_, PyAny>) -> PyResult<Vec<(String, f64)>> {
    let pairs = if let Ok(d) = lock.cast::<PyDict>() {
        locked_pairs(d)?
    } else {
        let bad = || {
            PyTypeError::new_err(
                "lock: expected a dict {name: value} or a list of (name, value) pairs",
            )
        };
        let mut out = Vec::new();
        for item in lock.try_iter().map_err(|_| bad())? {
            let pair: (String, f64) = item?.extract().map_err(|_| bad())?;
            out.push(pair);
        }
        out
    };
    let text: Vec<String> = pairs.iter().map(|(n, v)| format!("{n}={v:e}")).collect();
    if pairs
        .iter()
        .any(|(n, _)| n.contains(',') || n.contains('='))
    {
        return Err(PyValueError::new_err(
            "lock: joint names may not contain ',' or '='",
        ));
    }
    zfd::parse_lock(&text.join(","))
        .map_err(|e| PyValueError::new_err(e.to_string().replace("--lock", "lock")))
}

/// `robot` with the joints of `lock` locked (the CLI's `--lock`).
pub(super) fn apply_lock(robot: Robot, lock: &[(String, f64)]) -> PyResult<Robot> {
    if lock.is_empty() {
        return Ok(robot);
    }
    let refs: Vec<(&str, f64)> = lock.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    robot.with_locked_joints(&refs).map_err(input_err)
}

/// A run's configuration, built from `zfd.simulate`'s arguments and
/// checked (everything a run checks before its first tick), not yet run:
/// `run_trace` runs it for `zfd.simulate`, `run_summary` and
/// `run_summaries` (py/sweep.rs) for `zfd.sweep`.
#[pyclass(name = "PreparedRun", module = "zfd._zfd", frozen)]
pub struct PyPreparedRun {
    pub(super) cfg: zfd::SimConfig,
    pub(super) info: RunInfo,
}

#[pymethods]
impl PyPreparedRun {
    /// Whether the run is paced to the wall clock (`realtime=True`).
    #[getter]
    fn realtime(&self) -> bool {
        self.cfg.realtime
    }
}

/// Builds and checks a run of a scenario on the virtual hardware at 10
/// kHz, as `zfd simulate` does with the same options (the CLI's flags in
/// snake_case).
#[pyfunction]
#[pyo3(signature = (scenario = "drag-j2", mode = "full", duration = None, seed = 0, *, ideal_sensors = false, coulomb_gain = None, viscous_gain = None, gravity_gain = None, inertia_gain = None, mass_scale = 1.0, friction_scale = 1.0, friction_spread = 0.0, substeps = 1, robot = None, plant = None, decimate = 1, realtime = false, drives = None, lock = None, drive_mode = "voltage", drive_loop_rate = 20000.0, guiding = "always", payload = None, tool = None, startup_comp = false, startup_amplitude = 1.0, estimator = "auto", stribeck_ratio = 1.2, hand_inertia = 0.0, load_friction = None, thermal = None, thermal_speedup = None))]
pub(super) fn prepare_run(
    scenario: &str,
    mode: &str,
    duration: Option<f64>,
    seed: u64,
    ideal_sensors: bool,
    coulomb_gain: Option<&Bound<'_, PyAny>>,
    viscous_gain: Option<&Bound<'_, PyAny>>,
    gravity_gain: Option<&Bound<'_, PyAny>>,
    inertia_gain: Option<&Bound<'_, PyAny>>,
    mass_scale: f64,
    friction_scale: f64,
    friction_spread: f64,
    substeps: u32,
    robot: Option<&Bound<'_, PyAny>>,
    plant: Option<&Bound<'_, PyAny>>,
    decimate: u32,
    realtime: bool,
    drives: Option<&Bound<'_, PyAny>>,
    lock: Option<&Bound<'_, PyAny>>,
    drive_mode: &str,
    drive_loop_rate: f64,
    guiding: &str,
    payload: Option<&Bound<'_, PyAny>>,
    tool: Option<&Bound<'_, PyAny>>,
    startup_comp: bool,
    startup_amplitude: f64,
    estimator: &str,
    stribeck_ratio: f64,
    hand_inertia: f64,
    load_friction: Option<f64>,
    thermal: Option<bool>,
    thermal_speedup: Option<f64>,
) -> PyResult<PyPreparedRun> {
    let lock = match lock {
        Some(l) if !l.is_none() => lock_pairs_arg(l)?,
        _ => Vec::new(),
    };
    let (robot, spec) = match robot {
        None => (
            apply_lock(Robot::paper_arm(), &lock)?,
            "paper-arm".to_string(),
        ),
        Some(r) => robot_arg("robot", r, &lock)?,
    };
    // a drives file's entries for the locked joints go with them
    let robot = with_drives(robot, drives, None, &lock)?;
    let plant_friction = match plant {
        None => None,
        Some(p) => {
            let (plant, spec) = robot_arg("plant", p, &lock)?;
            if plant.dof() != robot.dof() {
                return Err(PyValueError::new_err(format!(
                    "plant {spec} has {} joints, robot has {}",
                    plant.dof(),
                    robot.dof()
                )));
            }
            Some(plant.friction().to_vec())
        }
    };
    zfd::check_model(&robot).map_err(|e| ModelError::new_err(e.to_string()))?;
    let opts = SimOptions {
        scenario: scenario.into(),
        mode: mode.into(),
        duration,
        seed,
        ideal_sensors,
        coulomb_gain: per_joint("coulomb_gain", coulomb_gain)?,
        viscous_gain: per_joint("viscous_gain", viscous_gain)?,
        gravity_gain: per_joint("gravity_gain", gravity_gain)?,
        inertia_gain: per_joint("inertia_gain", inertia_gain)?,
        mass_scale,
        friction_scale,
        friction_spread,
        substeps,
        realtime,
        decimate,
        drive_mode: drive_mode.into(),
        drive_loop_hz: drive_loop_rate,
        guiding: guiding.into(),
        payload: payload_arg("payload", payload, false)?,
        tool: payload_arg("tool", tool, true)?,
        startup_comp,
        startup_amplitude,
        estimator: estimator.into(),
        stribeck_ratio,
        hand_inertia,
        load_friction,
        thermal,
        thermal_speedup,
    };
    let mut cfg = opts
        .to_config(robot)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    cfg.plant_friction = plant_friction;
    let info = RunInfo {
        scenario: cfg.scenario.name().into(),
        mode: cfg.mode.name().into(),
        seed,
        duration_s: cfg.duration,
        options_json: opts.options_json(&cfg, &spec),
    };
    zfd::check_config(&cfg).map_err(sim_err)?;
    Ok(PyPreparedRun { cfg, info })
}

/// Runs a prepared run; the raw trace (every `decimate`-th tick). Releases
/// the GIL; Ctrl-C stops the run and raises KeyboardInterrupt (within 0.1 s).
#[pyfunction]
pub(super) fn run_trace(py: Python<'_>, run: &Bound<'_, PyPreparedRun>) -> PyResult<PyRawTrace> {
    let PyPreparedRun { cfg, info } = run.get();
    let stop = zfd::StopFlag::new();
    let mut cfg = cfg.clone();
    cfg.stop = Some(stop.clone());
    let out = interruptible(py, &stop, || zfd::run(&cfg, None, None))?.map_err(sim_err)?;
    let to_json = |s: &zfd::Summary| {
        serde_json::to_string(s).map_err(|e| SimulationError::new_err(e.to_string()))
    };
    let summary_json = to_json(&out.summary)?;
    let mut run = BTreeMap::new();
    run.insert("scenario".into(), info.scenario.clone());
    run.insert("mode".into(), info.mode.clone());
    run.insert("seed".into(), info.seed.to_string());
    run.insert("duration_s".into(), info.duration_s.to_string());
    run.insert("options_json".into(), info.options_json.clone());
    Ok(PyRawTrace {
        complete: Vec::new(),
        records: out.trace,
        joint_names: out.joint_names,
        summary_json: Some(summary_json),
        run,
        robot: Some(cfg.robot.clone()),
        info: info.clone(),
    })
}

/// The scenarios: [(name, default duration [s], description)].
#[pyfunction]
pub(super) fn scenarios() -> Vec<(&'static str, f64, &'static str)> {
    zfd::ScenarioKind::ALL
        .iter()
        .map(|k| (k.name(), k.default_duration(), k.description()))
        .collect()
}
