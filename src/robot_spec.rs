//! Which robot a run uses, as the CLI and Python name it: a model
//! (`paper-arm`, a `.json` model file or a `.urdf`), the joints to lock, and
//! where the drives come from. One loader for every command, so that
//! `zfd simulate`, `zfd model ...` and `zfd.simulate(...)` build the same arm.

use zfd_core::{AutoDriveReport, DrivesFile, ModelError, Robot};

/// A robot as the user named it.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSpec {
    /// `paper-arm` (built in), or a path to a `.json` model file or a `.urdf`.
    pub model: String,
    /// `--drives`: a drives file (JSON keyed by joint name) or `auto`.
    pub drives: Option<String>,
    /// `--lock NAME=VALUE,...`: joints fixed at a position \[rad or m\].
    pub lock: Vec<(String, f64)>,
}

impl RobotSpec {
    /// The built-in paper arm, nothing locked, its own drives.
    pub fn paper_arm() -> Self {
        Self::new("paper-arm")
    }

    /// `model` with nothing locked and the model's own drives.
    pub fn new(model: impl Into<String>) -> Self {
        Self {
            model: model.into(),
            drives: None,
            lock: Vec::new(),
        }
    }
}

/// Why a robot spec could not be loaded: each names the option (`--robot`,
/// `--lock`, `--drives`) and the file, then what its loader said.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// A `--lock` item that is not `NAME=VALUE` with a finite number.
    #[error("--lock {item:?}: {reason}")]
    LockSyntax {
        /// The item.
        item: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A joint named twice in `--lock`.
    #[error("--lock: joint {0:?} is named twice")]
    LockTwice(String),
    /// The model refused a lock (no such joint, a fixed joint, ...).
    #[error("--lock: {0}")]
    Lock(#[source] ModelError),
    /// `--robot` is neither `paper-arm` nor a `.json` or `.urdf` file.
    #[error("--robot {0:?}: expected paper-arm, a .json model file or a .urdf")]
    UnknownKind(String),
    /// The model file was refused.
    #[error("--robot {name}: {source}")]
    Model {
        /// The `--robot` value.
        name: String,
        /// What the loader said.
        #[source]
        source: ModelError,
    },
    /// The drives file was refused.
    #[error("--drives {path}: {source}")]
    Drives {
        /// The `--drives` path.
        path: String,
        /// What the loader said.
        #[source]
        source: ModelError,
    },
    /// `--drives auto` could not size a drive.
    #[error("--drives auto: {0}")]
    AutoDrive(#[source] ModelError),
}

/// Parses `--lock NAME=VALUE,NAME=VALUE` (values in rad or m).
pub fn parse_lock(s: &str) -> Result<Vec<(String, f64)>, LoadError> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for item in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
        let syntax = |reason: String| LoadError::LockSyntax {
            item: item.to_string(),
            reason,
        };
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| syntax("expected NAME=VALUE".into()))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(syntax("the joint name is empty".into()));
        }
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| syntax(format!("{value:?} is not a number")))?;
        if !v.is_finite() {
            return Err(syntax("the value must be finite".into()));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(LoadError::LockTwice(name.to_string()));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}

/// Loads the robot `spec` names (see [`load_robot_with_report`]).
pub fn load_robot(spec: &RobotSpec) -> Result<Robot, LoadError> {
    load_robot_with_report(spec).map(|(r, _)| r)
}

/// Loads the robot `spec` names, in this order: the model, with its
/// locked joints (a URDF's on the raw tree, before the joint-count limit);
/// a drives file's data (`--drives FILE`, highest precedence; its entries
/// for locked joints are dropped with them); then `--drives auto` (or a
/// drives file's `"auto": true`) sizes the joints whose drive is still a
/// placeholder or has no motor (the lowest precedence). Returns what `auto`
/// chose, if it ran, for the CLI's table.
pub fn load_robot_with_report(
    spec: &RobotSpec,
) -> Result<(Robot, Option<AutoDriveReport>), LoadError> {
    let name = &spec.model;
    let lock: Vec<(&str, f64)> = spec.lock.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let model_err = |source| LoadError::Model {
        name: name.clone(),
        source,
    };
    let robot = if name == "paper-arm" {
        let r = Robot::paper_arm();
        if lock.is_empty() {
            r
        } else {
            r.with_locked_joints(&lock).map_err(LoadError::Lock)?
        }
    } else {
        let path = std::path::Path::new(name);
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            // locks on the raw tree, before the joint-count limit
            "json" => Robot::from_json_file_locked(path, &lock).map_err(model_err)?,
            "urdf" | "xml" => Robot::from_urdf_file_locked(path, &lock).map_err(model_err)?,
            _ => return Err(LoadError::UnknownKind(name.clone())),
        }
    };
    let (robot, auto) = match spec.drives.as_deref() {
        None => (robot, false),
        Some("auto") => (robot, true),
        Some(path) => {
            let drives_err = |source| LoadError::Drives {
                path: path.to_string(),
                source,
            };
            let mut file = DrivesFile::from_file(path).map_err(drives_err)?;
            file.joints
                .retain(|j, _| !spec.lock.iter().any(|(n, _)| n == j));
            let r = robot.with_drives_file(&file).map_err(drives_err)?;
            (r, file.auto)
        }
    };
    if !auto {
        return Ok((robot, None));
    }
    let (robot, report) = robot.with_auto_drives().map_err(LoadError::AutoDrive)?;
    Ok((robot, Some(report)))
}
