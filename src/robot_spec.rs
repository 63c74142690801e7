//! Which robot a run uses, as the CLI and Python name it: a model
//! (`paper-arm`, a `.json` model file or a `.urdf`), the joints to lock, and
//! where the drives come from. One loader for every command, so that
//! `zfd simulate`, `zfd model ...` and `zfd.simulate(...)` build the same arm.

use zfd_core::Robot;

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

/// Parses `--lock NAME=VALUE,NAME=VALUE` (values in rad or m).
pub fn parse_lock(s: &str) -> Result<Vec<(String, f64)>, String> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for item in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| format!("--lock {item:?}: expected NAME=VALUE"))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(format!("--lock {item:?}: the joint name is empty"));
        }
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("--lock {item:?}: {value:?} is not a number"))?;
        if !v.is_finite() {
            return Err(format!("--lock {item:?}: the value must be finite"));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(format!("--lock: joint {name:?} is named twice"));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}

/// Loads the robot `spec` names: the model, then the locked joints, then
/// the drives.
pub fn load_robot(spec: &RobotSpec) -> Result<Robot, String> {
    let name = &spec.model;
    let lock: Vec<(&str, f64)> = spec.lock.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let robot = if name == "paper-arm" {
        if lock.is_empty() {
            Robot::paper_arm()
        } else {
            Robot::paper_arm()
                .with_locked_joints(&lock)
                .map_err(|e| format!("--lock: {e}"))?
        }
    } else {
        let path = std::path::Path::new(name);
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        // the locks go on the raw tree, before the joint-count limit
        let r = match ext.as_str() {
            "json" => Robot::from_json_file_locked(path, &lock),
            "urdf" | "xml" => Robot::from_urdf_file_locked(path, &lock),
            _ => {
                return Err(format!(
                    "--robot {name:?}: expected paper-arm, a .json model file or a .urdf"
                ))
            }
        };
        r.map_err(|e| format!("--robot {name}: {e}"))?
    };
    finish(spec, robot)
}

/// The steps after the model and its locks: the drives.
fn finish(spec: &RobotSpec, robot: Robot) -> Result<Robot, String> {
    if let Some(d) = &spec.drives {
        return Err(format!("--drives {d}: drive files are not implemented yet"));
    }
    Ok(robot)
}
