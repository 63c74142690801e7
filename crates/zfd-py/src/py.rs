//! The `#[pyclass]`es and `#[pyfunction]`s: conversions only.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArrayDyn, PyArrayLikeDyn, PyArrayMethods,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{
    PyException, PyFileNotFoundError, PyIndexError, PyOSError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use zfd::{LogError as RsLogError, RunInfo, SimError, TickRecord};
use zfd_core::{
    Compensator, Gains, Mode, ModelError as RsModelError, Robot, SignModel, Workspace, MAX_DOF,
};
use zfd_pmsm::{MotorParams, MotorState, Pmsm, PmsmError};

use crate::batch::{self, BatchError, Quantity, TERM_NAMES};
use zfd::SimOptions;

create_exception!(
    zfd,
    ZfdError,
    PyException,
    "Base of every error zfd raises (besides ValueError for bad array shapes or values, TypeError, FileNotFoundError)."
);
create_exception!(
    zfd,
    ModelError,
    ZfdError,
    "A robot or motor model was refused (bad file, bad parameter)."
);
create_exception!(
    zfd,
    UrdfError,
    ModelError,
    "A URDF could not be parsed or describes what zfd does not model."
);
create_exception!(
    zfd,
    SimulationError,
    ZfdError,
    "A simulation could not be set up or run."
);
create_exception!(
    zfd,
    LogError,
    ZfdError,
    "An MCAP log could not be written or read."
);
create_exception!(
    zfd,
    IdentificationError,
    ZfdError,
    "Parameters could not be identified from a trace (too little motion, a rank-deficient regressor)."
);

// ---------------------------------------------------------------------------
// errors
// ---------------------------------------------------------------------------

/// A model error from loading or building a model.
fn model_err(e: RsModelError) -> PyErr {
    match e {
        RsModelError::UrdfTooLarge { .. }
        | RsModelError::UrdfXml { .. }
        | RsModelError::UrdfTooDeep { .. }
        | RsModelError::UrdfInvalid { .. }
        | RsModelError::MimicJoint { .. }
        | RsModelError::Transmission { .. }
        | RsModelError::MissingLink { .. }
        | RsModelError::NotATree(_)
        | RsModelError::UnsupportedJoint { .. }
        | RsModelError::ZeroAxis { .. } => UrdfError::new_err(e.to_string()),
        RsModelError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => ModelError::new_err(e.to_string()),
    }
}

/// A model error from an algorithm call: bad inputs are `ValueError`.
fn input_err(e: RsModelError) -> PyErr {
    match e {
        RsModelError::DofMismatch { .. } | RsModelError::NonFinite { .. } => {
            PyValueError::new_err(e.to_string())
        }
        RsModelError::UnknownFrame { .. } => PyIndexError::new_err(e.to_string()),
        RsModelError::UnknownJoint(_) | RsModelError::UnknownLock { .. } => {
            PyValueError::new_err(e.to_string())
        }
        other => model_err(other),
    }
}

fn batch_err(e: BatchError) -> PyErr {
    let msg = e.to_string();
    match e.error {
        RsModelError::DofMismatch { .. } | RsModelError::NonFinite { .. } => {
            PyValueError::new_err(msg)
        }
        RsModelError::UnknownFrame { .. } => PyIndexError::new_err(msg),
        _ => ModelError::new_err(msg),
    }
}

fn motor_err(e: PmsmError) -> PyErr {
    ModelError::new_err(format!("motor: {e}"))
}

fn log_err(e: RsLogError) -> PyErr {
    match &e {
        RsLogError::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err((2, e.to_string(), path.display().to_string()))
        }
        _ => LogError::new_err(e.to_string()),
    }
}

fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::Hardware(zfd::HardwareError::Model(m)) => model_err(m),
        SimError::Invalid(m) => PyValueError::new_err(m),
        SimError::Sink(m) => LogError::new_err(m),
        other => SimulationError::new_err(other.to_string()),
    }
}

/// `FileNotFoundError` (errno 2, with the file name) if `path` does not exist.
fn require_file(path: &Path) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err((
            2,
            "No such file or directory",
            path.display().to_string(),
        )))
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a panic while holding the lock cannot leave the scratch space invalid
    // (every call rewrites what it reads), so a poisoned lock is used as is
    m.lock().unwrap_or_else(|p| p.into_inner())
}

// ---------------------------------------------------------------------------
// arrays in
// ---------------------------------------------------------------------------

type Arg<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

fn arg<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Arg<'py>> {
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

fn shape_str(shape: &[usize]) -> String {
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
fn classify(dof: usize, args: &[(&str, &PyReadonlyArrayDyn<'_, f64>)]) -> PyResult<Option<usize>> {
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
fn owned(a: &PyReadonlyArrayDyn<'_, f64>) -> Vec<f64> {
    match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    }
}

/// The values of a single state: borrowed when contiguous.
fn state<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>, buf: &'a mut Vec<f64>) -> &'a [f64] {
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
fn fast_state(obj: &Bound<'_, PyAny>, n: usize, dst: &mut [f64; MAX_DOF]) -> bool {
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

// ---------------------------------------------------------------------------
// arrays out
// ---------------------------------------------------------------------------

/// `values` (row-major, of shape `shape`) as a new array, or copied into `out`.
fn emit<'py>(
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
fn emit_slice<'py>(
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

// ---------------------------------------------------------------------------
// Robot
// ---------------------------------------------------------------------------

/// A robot arm's model (immutable): kinematics, inertials, friction, drive
/// trains. Units SI: m, kg, s, rad, N*m; modified DH (Craig) or URDF frames;
/// gravity a base-frame vector [m/s^2].
///
/// Every dynamics method takes one state (arrays of shape (dof,)) or a batch
/// (shape (N, dof)) and returns arrays of the matching shape; batches release
/// the GIL. Rigid bodies only (no friction, no rotor inertia): the
/// quantities of Pinocchio's rnea, crba, computeCoriolisMatrix,
/// computeGeneralizedGravity, aba, oMi and the LOCAL_WORLD_ALIGNED Jacobian.
#[pyclass(name = "Robot", module = "zfd", frozen)]
pub struct PyRobot {
    robot: Robot,
    ws: Mutex<Workspace>,
}

impl PyRobot {
    fn new(robot: Robot) -> Self {
        let ws = Mutex::new(Workspace::new(&robot));
        Self { robot, ws }
    }

    /// A frame argument: an index into `frame_names`, a negative index
    /// counted back from the last joint (-1: the last joint's frame), or a name.
    fn frame(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        let nf = self.robot.frames().len();
        let n = self.robot.dof() as i64;
        if let Ok(name) = frame.cast::<PyString>() {
            let name: String = name.extract()?;
            let name = name.as_str();
            return self
                .robot
                .frame_index(name)
                .map_err(|_| PyValueError::new_err(format!("no frame named {name:?}")));
        }
        let i: i64 = frame.extract().map_err(|_| {
            PyTypeError::new_err("frame: expected an int (frame index) or a str (frame name)")
        })?;
        let k = if i < 0 { n + i } else { i };
        if k < 0 || k as usize >= nf {
            return Err(PyIndexError::new_err(format!(
                "frame {i} does not exist (the model has {nf} frames, {n} of them joints)"
            )));
        }
        Ok(k as usize)
    }

    /// One state from stack buffers (the fast path): no allocation but the
    /// output array.
    fn eval_one<'py>(
        &self,
        py: Python<'py>,
        what: Quantity,
        xs: &[[f64; MAX_DOF]; 3],
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.robot.dof();
        let mut o = [0.0f64; 6 * MAX_DOF];
        let shape = what.shape(n);
        let len = shape.len();
        if len > o.len() {
            return self.eval_general_one(py, what, xs);
        }
        {
            let mut ws = lock(&self.ws);
            what.eval(
                &self.robot,
                &mut ws,
                [&xs[0][..n], &xs[1][..n], &xs[2][..n]],
                &mut o[..len],
            )
            .map_err(input_err)?;
        }
        if shape.dims().len() == 1 {
            Ok(PyArray1::from_slice(py, &o[..len]).into_any())
        } else {
            emit(py, o[..len].to_vec(), shape.dims(), None)
        }
    }

    fn eval_general_one<'py>(
        &self,
        py: Python<'py>,
        what: Quantity,
        xs: &[[f64; MAX_DOF]; 3],
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.robot.dof();
        let shape = what.shape(n);
        let mut o = vec![0.0; shape.len()];
        {
            let mut ws = lock(&self.ws);
            what.eval(
                &self.robot,
                &mut ws,
                [&xs[0][..n], &xs[1][..n], &xs[2][..n]],
                &mut o,
            )
            .map_err(input_err)?;
        }
        emit(py, o, shape.dims(), None)
    }

    /// Evaluates `what` on one state or a batch.
    fn eval<'py>(
        &self,
        py: Python<'py>,
        what: Quantity,
        inputs: &[(&str, &Bound<'py, PyAny>)],
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.robot.dof();
        let mut xs = [[0.0f64; MAX_DOF]; 3];
        if out.is_none()
            && inputs
                .iter()
                .zip(xs.iter_mut())
                .all(|((_, o), x)| fast_state(o, dof, x))
        {
            return self.eval_one(py, what, &xs);
        }
        let arrays = inputs
            .iter()
            .map(|(name, o)| arg(name, o))
            .collect::<PyResult<Vec<_>>>()?;
        let named: Vec<(&str, &PyReadonlyArrayDyn<'py, f64>)> = inputs
            .iter()
            .zip(&arrays)
            .map(|((name, _), a)| (*name, &**a))
            .collect();
        let shape1 = what.shape(dof);
        match classify(dof, &named)? {
            None => {
                let mut bufs: [Vec<f64>; 3] = Default::default();
                let [b0, b1, b2] = &mut bufs;
                let x0 = arrays.first().map_or(&[][..], |a| state(a, b0));
                let x1 = arrays.get(1).map_or(&[][..], |a| state(a, b1));
                let x2 = arrays.get(2).map_or(&[][..], |a| state(a, b2));
                let len = shape1.len();
                let mut o = [0.0f64; 64];
                let mut big = Vec::new();
                let dst: &mut [f64] = if len <= 64 {
                    &mut o[..len]
                } else {
                    big.resize(len, 0.0);
                    &mut big
                };
                {
                    let mut ws = lock(&self.ws);
                    what.eval(&self.robot, &mut ws, [x0, x1, x2], dst)
                        .map_err(input_err)?;
                }
                emit_slice(py, dst, shape1.dims(), out)
            }
            Some(n) => {
                let owned_in: Vec<Vec<f64>> = arrays.iter().map(|a| owned(a)).collect();
                let robot = &self.robot;
                let values = py
                    .detach(|| batch::quantity_batch(robot, what, n, &owned_in))
                    .map_err(batch_err)?;
                let mut shape = vec![n];
                shape.extend_from_slice(shape1.dims());
                emit(py, values, &shape, out)
            }
        }
    }
}

fn locked_pairs(d: &Bound<'_, PyDict>) -> PyResult<Vec<(String, f64)>> {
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
fn lock_arg<'a, 'py>(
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
fn with_drives(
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
fn text_or_path(obj: &Bound<'_, PyAny>) -> PyResult<(Option<String>, PathBuf)> {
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
/// file or a `.urdf` / `.xml` file.
fn load_robot_spec(spec: &str) -> PyResult<Robot> {
    if spec == "paper-arm" {
        return Ok(Robot::paper_arm());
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
            Robot::from_json_file(path).map_err(model_err)
        }
        "urdf" | "xml" => {
            require_file(path)?;
            Robot::from_urdf_file(path).map_err(model_err)
        }
        _ => Err(PyValueError::new_err(format!(
            "robot {spec:?}: expected a Robot, \"paper-arm\", a .json model file or a .urdf"
        ))),
    }
}

#[pymethods]
impl PyRobot {
    /// The paper's 6-joint arm (LIU et al. 2022, Table 1; the parameters of
    /// tests/data/paper-arm.json), with its friction and drive trains.
    #[staticmethod]
    fn paper_arm() -> Self {
        Self::new(Robot::paper_arm())
    }

    /// A robot from a URDF: a file path, or the XML text itself (a str that
    /// starts with "<" after whitespace). `locked_joints` (or `lock`,
    /// {name: value [rad or m]}) locks those joints and merges their bodies
    /// into the parents. `drives`: drive data (a drives file's path, a dict
    /// with its content, or "auto"; see docs/drives.md). Gravity is
    /// (0, 0, -9.81) m/s^2 in the root link's frame.
    ///
    /// Raises FileNotFoundError, UrdfError (parse or structure), ModelError
    /// (bad parameters, a bad drives file), ValueError (unknown locked joint).
    #[staticmethod]
    #[pyo3(signature = (path_or_xml, locked_joints = None, *, drives = None, lock = None))]
    fn from_urdf(
        py: Python<'_>,
        path_or_xml: &Bound<'_, PyAny>,
        locked_joints: Option<&Bound<'_, PyDict>>,
        drives: Option<&Bound<'_, PyAny>>,
        lock: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let locked_joints = lock_arg(locked_joints, lock)?;
        let (text, path) = text_or_path(path_or_xml)?;
        let pairs = match locked_joints {
            Some(d) => locked_pairs(d)?,
            None => Vec::new(),
        };
        let refs: Vec<(&str, f64)> = pairs.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        // the locks are applied on the raw tree, before the joint-count limit
        let robot = match text {
            Some(t) if t.trim_start().starts_with('<') => {
                py.detach(|| Robot::from_urdf_str_locked(&t, &refs))
            }
            _ => {
                require_file(&path)?;
                py.detach(|| Robot::from_urdf_file_locked(&path, &refs))
            }
        }
        .map_err(input_err)?;
        // the locks are in; a drives file's entries for them go with them
        Ok(Self::new(with_drives(robot, drives, None, &pairs)?))
    }

    /// A robot from a JSON model file (the schema of paper-arm.json: MDH
    /// table or tree, inertials, friction, drive trains, motors), or the
    /// JSON text itself (a str that starts with "{"). Unknown fields are an
    /// error. `drives` and `lock` as for from_urdf().
    #[staticmethod]
    #[pyo3(signature = (path, *, drives = None, lock = None))]
    fn from_json(
        path: &Bound<'_, PyAny>,
        drives: Option<&Bound<'_, PyAny>>,
        lock: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (text, p) = text_or_path(path)?;
        let robot = match text {
            Some(t) if t.trim_start().starts_with('{') => {
                Robot::from_json_str(&t).map_err(model_err)?
            }
            _ => {
                require_file(&p)?;
                Robot::from_json_file(&p).map_err(model_err)?
            }
        };
        Ok(Self::new(with_drives(robot, drives, lock, &[])?))
    }

    /// The same robot with drive data: a drives file's path, a dict with
    /// its content, or "auto" (see docs/drives.md).
    fn with_drives(&self, drives: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self::new(with_drives(
            self.robot.clone(),
            Some(drives),
            None,
            &[],
        )?))
    }

    /// Where each joint's drive data came from: "drives-file", "model",
    /// "urdf", "auto" or "placeholder" (nothing gave one: r = 1, no motor).
    #[getter]
    fn drive_sources(&self) -> Vec<&'static str> {
        self.robot.drive_source().iter().map(|s| s.name()).collect()
    }

    /// The motor type of each joint (a key of the model's motors; None: none).
    #[getter]
    fn motor_names(&self) -> Vec<Option<String>> {
        self.robot.drive().iter().map(|d| d.motor.clone()).collect()
    }

    /// The model as URDF text (inertials, limits, friction as <dynamics>).
    fn to_urdf(&self) -> String {
        self.robot.to_urdf()
    }

    /// The model as JSON model-file text, for every robot: the MDH form for
    /// an MDH arm, the tree form otherwise (URDF-built or with locked
    /// joints). from_json() reads it back to the same model, bit for bit.
    fn to_json(&self) -> String {
        self.robot.to_model_file().to_json_string()
    }

    /// The same robot with the named joints locked ({name: value}).
    fn with_locked_joints(&self, locked_joints: &Bound<'_, PyDict>) -> PyResult<Self> {
        let pairs = locked_pairs(locked_joints)?;
        let refs: Vec<(&str, f64)> = pairs.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        self.robot
            .with_locked_joints(&refs)
            .map(Self::new)
            .map_err(input_err)
    }

    /// The same robot under another gravity vector [m/s^2, base frame].
    fn with_gravity(&self, gravity: [f64; 3]) -> PyResult<Self> {
        self.robot
            .with_gravity(gravity)
            .map(Self::new)
            .map_err(model_err)
    }

    /// Number of moving joints.
    #[getter]
    fn dof(&self) -> usize {
        self.robot.dof()
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        self.robot.name()
    }

    /// What the loader accepted with a remark (an inertia within the
    /// rounding tolerance, a transmission not read, a mimic joint locked
    /// with its master), one sentence each; empty for a clean model.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.robot
            .warnings()
            .iter()
            .map(|w| w.to_string())
            .collect()
    }

    /// Joint names, in model order (the order of every vector).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.robot.joint_names().to_vec()
    }

    /// Frame names: the joints' frames first (index i = joint i), then the link frames.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.robot.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Gravity, base frame [m/s^2], shape (3,).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.robot.gravity())
    }

    /// Total moving mass [kg].
    #[getter]
    fn total_mass(&self) -> f64 {
        self.robot.total_mass()
    }

    /// Gear ratios r (motor angle = r q), shape (dof,).
    #[getter]
    fn gear_ratios<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.robot.drive().iter().map(|d| d.gear_ratio).collect();
        PyArray1::from_vec(py, v)
    }

    /// Rotor inertias Jm, motor side [kg*m^2], shape (dof,).
    #[getter]
    fn rotor_inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.robot.drive().iter().map(|d| d.rotor_inertia).collect();
        PyArray1::from_vec(py, v)
    }

    /// Rotor inertia seen at the joints, Jm r^2 [kg*m^2] (Pinocchio's armature), shape (dof,).
    #[getter]
    fn armature<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.robot.armature())
    }

    /// Joint friction: {"viscous": Fv [N*m*s/rad], "coulomb": Fc for qd > 0 [N*m]}, arrays (dof,).
    #[getter]
    fn friction<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let f = self.robot.friction();
        d.set_item(
            "viscous",
            PyArray1::from_vec(py, f.iter().map(|x| x.viscous).collect()),
        )?;
        d.set_item(
            "coulomb",
            PyArray1::from_vec(py, f.iter().map(|x| x.coulomb_positive).collect()),
        )?;
        Ok(d)
    }

    /// Position limits [rad or m], shape (dof, 2): lower, upper.
    #[getter]
    fn position_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self
            .robot
            .limits()
            .iter()
            .flat_map(|l| [l.lower, l.upper])
            .collect();
        emit(py, v, &[self.robot.dof(), 2], None)
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name={:?}, dof={}, joints={:?})",
            self.robot.name(),
            self.robot.dof(),
            self.robot.joint_names()
        )
    }

    /// Inverse dynamics (RNEA): tau = H(q) qdd + C(q, qd) qd + G(q) [N*m],
    /// rigid bodies only. q [rad], qd [rad/s], qdd [rad/s^2]; shape (dof,)
    /// -> (dof,), or (N, dof) -> (N, dof).
    #[pyo3(signature = (q, qd, qdd, *, out = None))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(
            py,
            Quantity::Rnea,
            &[("q", q), ("qd", qd), ("qdd", qdd)],
            out,
        )
    }

    /// Joint-space inertia matrix H(q) [kg*m^2] (CRBA), rigid bodies only:
    /// (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof).
    #[pyo3(signature = (q, *, out = None))]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, Quantity::MassMatrix, &[("q", q)], out)
    }

    /// Coriolis matrix C(q, qd) [N*m*s/rad], Christoffel form (dH/dt = C + C^T):
    /// (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof).
    #[pyo3(signature = (q, qd, *, out = None))]
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, Quantity::Coriolis, &[("q", q), ("qd", qd)], out)
    }

    /// Generalised gravity G(q) [N*m] (= rnea(q, 0, 0)): (dof,) -> (dof,), (N, dof) -> (N, dof).
    #[pyo3(signature = (q, *, out = None))]
    fn gravity_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, Quantity::Gravity, &[("q", q)], out)
    }

    /// Nonlinear effects C(q, qd) qd + G(q) [N*m]: (dof,) -> (dof,), (N, dof) -> (N, dof).
    #[pyo3(signature = (q, qd, *, out = None))]
    fn nonlinear_effects<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, Quantity::NonlinearEffects, &[("q", q), ("qd", qd)], out)
    }

    /// Forward dynamics qdd = H^-1 (tau - C qd - G) [rad/s^2], rigid bodies
    /// only (Pinocchio's aba without armature): (dof,) -> (dof,), (N, dof) -> (N, dof).
    #[pyo3(signature = (q, qd, tau, *, out = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.eval(
            py,
            Quantity::ForwardDynamics,
            &[("q", q), ("qd", qd), ("tau", tau)],
            out,
        )
    }

    /// Forward kinematics: the base-frame pose of `frame` as a 4x4 homogeneous
    /// matrix [m]: (dof,) -> (4, 4), (N, dof) -> (N, 4, 4). `frame`: an index
    /// into frame_names, a name, or negative counted back from the last joint
    /// (-1: the last joint's frame, the flange).
    #[pyo3(signature = (q, frame = None, *, out = None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let f = match frame {
            Some(f) => self.frame(f)?,
            None => self.robot.dof() - 1,
        };
        self.eval(py, Quantity::Pose(f), &[("q", q)], out)
    }

    /// Geometric Jacobian of `frame` (see fk): rows [v; w], the linear velocity
    /// of the frame's origin [m/s] then the angular velocity [rad/s], base-frame
    /// coordinates: (dof,) -> (6, dof), (N, dof) -> (N, 6, dof).
    #[pyo3(signature = (q, frame = None, *, out = None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let f = match frame {
            Some(f) => self.frame(f)?,
            None => self.robot.dof() - 1,
        };
        self.eval(py, Quantity::Jacobian(f), &[("q", q)], out)
    }
}

// ---------------------------------------------------------------------------
// Compensator
// ---------------------------------------------------------------------------

/// The zero-force-drag compensator (eq (9)-(16) of the paper):
///
///     tau_m = T (kg G + ki (H qdd + C qd) + kv Fv qd + kc Fc s(qd)) + ki Jm r qdd,  T = diag(1/r)
///
/// mode: "gravity" (gains 1, 0, 0, 0), "gravity-friction" (1, 1, 1, 0) or
/// "full" (1, 1, 1, 1: the paper's model); a gain given overrides the
/// mode's. sign: "tanh" (tanh(qd / velocity_scale), the default,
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

fn sign_name(s: SignModel) -> &'static str {
    match s {
        SignModel::Sign => "sign",
        SignModel::Tanh { .. } => "tanh",
        SignModel::Linear { .. } => "linear",
    }
}

fn gain_arg(name: &str, v: Option<f64>) -> PyResult<Option<f64>> {
    match v {
        Some(x) if !x.is_finite() => Err(PyValueError::new_err(format!(
            "{name} must be finite, got {x}"
        ))),
        other => Ok(other),
    }
}

#[pymethods]
impl PyCompensator {
    #[new]
    #[pyo3(signature = (robot, mode = "full", gravity_gain = None, viscous_gain = None, coulomb_gain = None, inertia_gain = None, *, sign = "tanh", velocity_scale = 0.01))]
    fn py_new(
        robot: &PyRobot,
        mode: &str,
        gravity_gain: Option<f64>,
        viscous_gain: Option<f64>,
        coulomb_gain: Option<f64>,
        inertia_gain: Option<f64>,
        sign: &str,
        velocity_scale: f64,
    ) -> PyResult<Self> {
        let m: Mode = mode.parse().map_err(|_| {
            PyValueError::new_err(format!(
                "unknown mode {mode:?} (one of: gravity, gravity-friction, full)"
            ))
        })?;
        let mut g = Gains::for_mode(m);
        if let Some(x) = gain_arg("gravity_gain", gravity_gain)? {
            g.gravity = x;
        }
        if let Some(x) = gain_arg("viscous_gain", viscous_gain)? {
            g.viscous = x;
        }
        if let Some(x) = gain_arg("coulomb_gain", coulomb_gain)? {
            g.coulomb = x;
        }
        if let Some(x) = gain_arg("inertia_gain", inertia_gain)? {
            g.inertia = x;
        }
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
        let k = TERM_NAMES.len() - 1;
        match b {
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
        let per = TERM_NAMES.len() * dof;
        for (k, name) in TERM_NAMES.iter().enumerate() {
            let a = match b {
                None => emit_slice(py, &v[k * dof..(k + 1) * dof], &[dof], None)?,
                Some(n) => {
                    let t: Vec<f64> = v
                        .chunks_exact(per)
                        .flat_map(|s| s[k * dof..(k + 1) * dof].iter().copied())
                        .collect();
                    emit(py, t, &[n, dof], None)?
                }
            };
            d.set_item(*name, a)?;
        }
        Ok(d)
    }

    /// The mode's name.
    #[getter]
    fn mode(&self) -> &'static str {
        lock(&self.comp).mode().name()
    }

    /// The gains in use: {"gravity", "viscous", "coulomb", "inertia"}.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = lock(&self.comp).gains();
        let d = PyDict::new(py);
        d.set_item("gravity", g.gravity)?;
        d.set_item("viscous", g.viscous)?;
        d.set_item("coulomb", g.coulomb)?;
        d.set_item("inertia", g.inertia)?;
        Ok(d)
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

// ---------------------------------------------------------------------------
// Pmsm
// ---------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------
// simulation, traces, logs
// ---------------------------------------------------------------------------

/// The raw result of a run or a log: the ticks and what describes them.
/// `zfd.Trace` (python/zfd/__init__.py) wraps it with numpy attributes.
#[pyclass(name = "RawTrace", module = "zfd._zfd", frozen)]
pub struct PyRawTrace {
    records: Vec<TickRecord>,
    joint_names: Vec<String>,
    /// The run's summary (the CLI's `--json`), or a log's own, verbatim; a
    /// log of this trace gets it as it is, wall-clock figures included.
    summary_json: Option<String>,
    run: BTreeMap<String, String>,
    robot: Option<Robot>,
    info: RunInfo,
}

/// The per-joint channels of a record, by name.
const JOINT_CHANNELS: [&str; 14] = [
    "q",
    "qd",
    "q_est",
    "qd_est",
    "qdd_est",
    "tau_operator",
    "tau_joint",
    "tau_motor_cmd",
    "i_d",
    "i_q",
    "i_d_ref",
    "i_q_ref",
    "u_d",
    "u_q",
];

fn channel(r: &TickRecord, name: &str) -> [f64; zfd::MAX_JOINTS] {
    match name {
        "q" => r.q,
        "qd" => r.qd,
        "q_est" => r.q_est,
        "qd_est" => r.qd_est,
        "qdd_est" => r.qdd_est,
        "tau_operator" => r.tau_operator,
        "tau_joint" => r.tau_joint,
        "tau_motor_cmd" => r.tau_motor_cmd,
        "i_d" => r.i_d,
        "i_q" => r.i_q,
        "i_d_ref" => r.i_d_ref,
        "i_q_ref" => r.i_q_ref,
        "u_d" => r.u_d,
        "u_q" => r.u_q,
        "gravity" => r.terms.gravity,
        "coulomb" => r.terms.coulomb,
        "viscous" => r.terms.viscous,
        "inertial" => r.terms.inertial,
        "coriolis" => r.terms.coriolis,
        "rotor" => r.terms.rotor,
        _ => [0.0; zfd::MAX_JOINTS],
    }
}

const SAFETY_FLAGS: [(&str, u32); 8] = [
    ("wall", zfd::SafetyFlags::WALL),
    ("velocity_limit", zfd::SafetyFlags::VELOCITY_LIMIT),
    ("torque_saturated", zfd::SafetyFlags::TORQUE_SATURATED),
    ("current_saturated", zfd::SafetyFlags::CURRENT_SATURATED),
    ("voltage_saturated", zfd::SafetyFlags::VOLTAGE_SATURATED),
    ("runaway", zfd::SafetyFlags::RUNAWAY),
    ("sensor_fault", zfd::SafetyFlags::SENSOR_FAULT),
    ("braked", zfd::SafetyFlags::BRAKED),
];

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
        let per_joint = |name: &str| -> Vec<f64> {
            recs.iter()
                .flat_map(|r| {
                    let c = channel(r, name);
                    c.into_iter().take(n)
                })
                .collect()
        };
        for name in JOINT_CHANNELS {
            d.set_item(name, emit(py, per_joint(name), &[rows, n], None)?)?;
        }
        let terms = PyDict::new(py);
        for name in [
            "gravity", "coulomb", "viscous", "inertial", "coriolis", "rotor",
        ] {
            terms.set_item(name, emit(py, per_joint(name), &[rows, n], None)?)?;
        }
        d.set_item("terms", terms)?;
        let f: Vec<f64> = recs.iter().flat_map(|r| r.force_operator).collect();
        d.set_item("force_operator", emit(py, f, &[rows, 3], None)?)?;
        d.set_item(
            "safety",
            PyArray1::from_vec(py, recs.iter().map(|r| r.safety).collect()),
        )?;
        let flags = PyDict::new(py);
        for (name, bit) in SAFETY_FLAGS {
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
    fn to_mcap(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let robot = self
            .robot
            .as_ref()
            .ok_or_else(|| LogError::new_err("to_mcap: this trace has no robot model"))?;
        let summary = self.summary_json.clone();
        let records = &self.records;
        let info = &self.info;
        py.detach(|| -> Result<(), RsLogError> {
            let mut l = zfd::McapLogger::create(&path, robot, info, zfd::LogOptions::default())?;
            for r in records {
                l.log(r)?;
            }
            l.finish(summary.as_deref())?;
            Ok(())
        })
        .map_err(log_err)
    }
}

/// A robot argument: a `Robot`, `"paper-arm"` or a model file path (with the spec string).
fn robot_arg(what: &str, r: &Bound<'_, PyAny>) -> PyResult<(Robot, String)> {
    if let Ok(r) = r.cast::<PyRobot>() {
        let r = r.get();
        return Ok((r.robot.clone(), r.robot.name().to_string()));
    }
    let (_, p) = text_or_path(r).map_err(|_| {
        PyTypeError::new_err(format!("{what}: expected a Robot, \"paper-arm\" or a path"))
    })?;
    let spec = p.to_string_lossy().into_owned();
    Ok((load_robot_spec(&spec)?, spec))
}

/// `simulate(lock=...)`: a dict `{name: value}` or a sequence of
/// `(name, value)` pairs \[rad or m\], checked as `--lock` is (finite
/// values, no name twice).
fn lock_pairs_arg(lock: &Bound<'_, PyAny>) -> PyResult<Vec<(String, f64)>> {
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
    zfd::parse_lock(&text.join(",")).map_err(|e| PyValueError::new_err(e.replace("--lock", "lock")))
}

/// `robot` with the joints of `lock` locked (the CLI's `--lock`).
fn apply_lock(robot: Robot, lock: &[(String, f64)]) -> PyResult<Robot> {
    if lock.is_empty() {
        return Ok(robot);
    }
    let refs: Vec<(&str, f64)> = lock.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    robot.with_locked_joints(&refs).map_err(input_err)
}

/// Runs a scenario on the virtual hardware at 10 kHz, as `zfd simulate`
/// does with the same options (the CLI's flags in snake_case). Returns the
/// raw trace (every `decimate`-th tick). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (scenario = "drag-j2", mode = "full", duration = None, seed = 0, *, ideal_sensors = false, coulomb_gain = None, viscous_gain = None, gravity_gain = None, inertia_gain = None, mass_scale = 1.0, friction_scale = 1.0, friction_spread = 0.0, substeps = 1, robot = None, plant = None, decimate = 1, realtime = false, drives = None, lock = None))]
fn simulate(
    py: Python<'_>,
    scenario: &str,
    mode: &str,
    duration: Option<f64>,
    seed: u64,
    ideal_sensors: bool,
    coulomb_gain: Option<f64>,
    viscous_gain: Option<f64>,
    gravity_gain: Option<f64>,
    inertia_gain: Option<f64>,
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
) -> PyResult<PyRawTrace> {
    let lock = match lock {
        Some(l) if !l.is_none() => lock_pairs_arg(l)?,
        _ => Vec::new(),
    };
    let (robot, spec) = match robot {
        None => (Robot::paper_arm(), "paper-arm".to_string()),
        Some(r) => robot_arg("robot", r)?,
    };
    let robot = apply_lock(robot, &lock)?;
    // a drives file's entries for the locked joints go with them
    let robot = with_drives(robot, drives, None, &lock)?;
    let plant_friction = match plant {
        None => None,
        Some(p) => {
            let (plant, spec) = robot_arg("plant", p)?;
            let plant = apply_lock(plant, &lock)?;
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
        coulomb_gain,
        viscous_gain,
        gravity_gain,
        inertia_gain,
        mass_scale,
        friction_scale,
        friction_spread,
        substeps,
        realtime,
        decimate,
    };
    let mut cfg = opts.to_config(robot).map_err(PyValueError::new_err)?;
    cfg.plant_friction = plant_friction;
    let info = RunInfo {
        scenario: cfg.scenario.name().into(),
        mode: cfg.mode.name().into(),
        seed,
        duration_s: cfg.duration,
        options_json: opts.options_json(&cfg, &spec),
    };
    let out = py.detach(|| zfd::run(&cfg, None, None)).map_err(sim_err)?;
    let to_json = |s: &zfd::Summary| {
        serde_json::to_string(s).map_err(|e| SimulationError::new_err(e.to_string()))
    };
    let summary_json = to_json(&out.summary)?;
    let mut run = BTreeMap::new();
    run.insert("scenario".into(), info.scenario.clone());
    run.insert("mode".into(), info.mode.clone());
    run.insert("seed".into(), seed.to_string());
    run.insert("duration_s".into(), info.duration_s.to_string());
    run.insert("options_json".into(), info.options_json.clone());
    Ok(PyRawTrace {
        records: out.trace,
        joint_names: out.joint_names,
        summary_json: Some(summary_json),
        run,
        robot: Some(cfg.robot),
        info,
    })
}

/// Reads an MCAP log written by `zfd simulate --out` or `Trace.to_mcap`.
/// Raises FileNotFoundError, LogError (not MCAP, not a zfd log).
#[pyfunction]
fn read_mcap(py: Python<'_>, path: PathBuf) -> PyResult<PyRawTrace> {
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
        records: l.records,
        joint_names: l.joint_names,
        summary_json: l.summary_json,
        run: l.run,
        robot,
        info,
    })
}

fn calib_err(e: zfd::CalibError) -> PyErr {
    match e {
        zfd::CalibError::Model(m) => model_err(m),
        zfd::CalibError::Log(l) => log_err(l),
        zfd::CalibError::Invalid(m) => PyValueError::new_err(m),
        other => IdentificationError::new_err(other.to_string()),
    }
}

/// Identifies joint friction (and, when the data excites them, the base
/// inertial parameters) from a trace by least squares on the dynamic
/// regressor, as `zfd calibrate identify` does from a log.
///
/// `robot` is the model the trace was run with (default: the paper arm);
/// `state` "auto" (the true state for ideal-sensor runs, else the
/// estimate), "estimated", "estimated-raw" or "true"; `params` "auto",
/// "friction" or "full"; `stribeck_velocity` [rad/s] fits a Stribeck term.
/// Returns (report as JSON, the identified model file as JSON text (any
/// robot has one), the report as text). Releases the GIL.
#[pyfunction]
#[pyo3(signature = (trace, robot = None, state = "auto", params = "auto", stribeck_velocity = None, min_speed = 0.04))]
fn identify(
    py: Python<'_>,
    trace: &PyRawTrace,
    robot: Option<PyRef<'_, PyRobot>>,
    state: &str,
    params: &str,
    stribeck_velocity: Option<f64>,
    min_speed: f64,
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
            .map_err(|e: String| PyValueError::new_err(e))?,
        stribeck_velocity,
        min_speed,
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
            .map_err(|e: String| PyValueError::new_err(e))?,
    };
    let records = trace.records.clone();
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

/// The scenarios: [(name, default duration [s], description)].
#[pyfunction]
fn scenarios() -> Vec<(&'static str, f64, &'static str)> {
    zfd::ScenarioKind::ALL
        .iter()
        .map(|k| (k.name(), k.default_duration(), k.description()))
        .collect()
}

/// The native module `zfd._zfd` (import `zfd`, which re-exports it).
#[pymodule]
pub fn _zfd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ZfdError", py.get_type::<ZfdError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("IdentificationError", py.get_type::<IdentificationError>())?;
    m.add_class::<PyRobot>()?;
    m.add_class::<PyCompensator>()?;
    m.add_class::<PyPmsm>()?;
    m.add_class::<PyRawTrace>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add("JOINT_CHANNELS", JOINT_CHANNELS.to_vec())?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add("MAX_JOINTS", zfd::MAX_JOINTS)?;
    m.add("FULL_MODE_INERTIA_GAIN", zfd::FULL_MODE_INERTIA_GAIN)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
