//! Models from Python arguments: a path or the text itself, the CLI's
//! robot specs, locked joints (`{name: value}`) and drive data (a drives
//! file, a dict with its content, or "auto").

use std::path::{Path, PathBuf};

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use zfd_core::Robot;

use super::errors::{input_err, model_err, require_file};

pub(super) fn locked_pairs(d: &Bound<'_, PyDict>) -> PyResult<Vec<(String, f64)>> {
    d.iter()
        .map(|(k, v)| {
            let name: String = k.extract().map_err(|_| {
                PyTypeError::new_err("locked_joints: keys must be joint names (str)")
            })?;
            let value: f64 = v.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "locked_joints[{name:?}]: expected a number [rad or m]"
                ))
            })?;
            Ok((name, value))
        })
        .collect()
}

fn lock_joints(robot: Robot, locked: Option<&Bound<'_, PyDict>>) -> PyResult<Robot> {
    match locked {
        None => Ok(robot),
        Some(d) => {
            let pairs = locked_pairs(d)?;
            let refs: Vec<(&str, f64)> = pairs.iter().map(|(n, v)| (n.as_str(), *v)).collect();
            robot.with_locked_joints(&refs).map_err(input_err)
        }
    }
}

/// `locked_joints` and `lock` are the same argument: at most one of them.
pub(super) fn lock_arg<'a, 'py>(
    locked_joints: Option<&'a Bound<'py, PyDict>>,
    lock: Option<&'a Bound<'py, PyDict>>,
) -> PyResult<Option<&'a Bound<'py, PyDict>>> {
    match (locked_joints, lock) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(
            "give the locked joints as lock= or as locked_joints=, not both",
        )),
        (a, b) => Ok(a.or(b)),
    }
}

/// Drive data and locked joints, in the CLI's order: the drives file
/// (`drives`: a path, a dict with its content, or "auto"), the locked
/// joints, then the auto sizing (for "auto" or a file's `"auto": true`).
pub(super) fn with_drives(
    robot: Robot,
    drives: Option<&Bound<'_, PyAny>>,
    lock: Option<&Bound<'_, PyDict>>,
    locked_already: &[(String, f64)],
) -> PyResult<Robot> {
    let (robot, auto) = match drives {
        None => (robot, false),
        Some(d) => {
            let file = if let Ok(dict) = d.cast::<PyDict>() {
                let json = d.py().import("json")?.call_method1("dumps", (dict,))?;
                let text: String = json.extract()?;
                Some(zfd_core::DrivesFile::from_json_str(&text).map_err(model_err)?)
            } else {
                let (text, path) = text_or_path(d).map_err(|_| {
                    PyTypeError::new_err("drives: expected a path, a dict or \"auto\"")
                })?;
                if text.as_deref() == Some("auto") {
                    None
                } else {
                    require_file(&path)?;
                    Some(zfd_core::DrivesFile::from_file(&path).map_err(model_err)?)
                }
            };
            match file {
                None => (robot, true),
                Some(mut f) => {
                    f.joints
                        .retain(|j, _| !locked_already.iter().any(|(n, _)| n == j));
                    (robot.with_drives_file(&f).map_err(model_err)?, f.auto)
                }
            }
        }
    };
    let robot = lock_joints(robot, lock)?;
    if auto {
        Ok(robot.with_auto_drives().map_err(model_err)?.0)
    } else {
        Ok(robot)
    }
}

/// A str or os.PathLike as a path; a str is returned as text too.
pub(super) fn text_or_path(obj: &Bound<'_, PyAny>) -> PyResult<(Option<String>, PathBuf)> {
    if let Ok(s) = obj.cast::<PyString>() {
        let s: String = s.extract()?;
        return Ok((Some(s.clone()), PathBuf::from(s)));
    }
    let p: PathBuf = obj
        .extract()
        .map_err(|_| PyTypeError::new_err("expected a str or an os.PathLike"))?;
    Ok((None, p))
}

/// Loads a robot as the CLI's `--robot` does: `paper-arm`, a `.json` model
/// file or a `.urdf` / `.xml` file, with the joints of `lock` locked: a
/// URDF's on its raw tree while it is read (as the CLI's `--lock` does, so
/// that a `<mimic>` joint locked with its master loads), other models after.
pub(super) fn load_robot_spec_locked(spec: &str, lock: &[(String, f64)]) -> PyResult<Robot> {
    let refs: Vec<(&str, f64)> = lock.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let locked = |r: Robot| -> PyResult<Robot> {
        if refs.is_empty() {
            Ok(r)
        } else {
            r.with_locked_joints(&refs).map_err(input_err)
        }
    };
    if spec == "paper-arm" {
        return locked(Robot::paper_arm());
    }
    let path = Path::new(spec);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "json" => {
            require_file(path)?;
            locked(Robot::from_json_file(path).map_err(model_err)?)
        }
        "urdf" | "xml" => {
            require_file(path)?;
            Robot::from_urdf_file_locked(path, &refs).map_err(input_err)
        }
        _ => Err(PyValueError::new_err(format!(
            "robot {spec:?}: expected a Robot, \"paper-arm\", a .json model file or a .urdf"
        ))),
    }
}
