//! `zfd.Robot`: the arm's model, its properties and its dynamics
//! quantities (one state or a batch; a batch releases the GIL).

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use zfd_core::{Robot, Workspace, MAX_DOF};

use super::convert::{arg, classify, emit, emit_slice, fast_state, lock, owned, state};
use super::errors::{batch_err, input_err, model_err, require_file};
use super::load::{lock_arg, locked_pairs, text_or_path, with_drives};
use crate::batch::{self, Quantity};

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
    pub(super) robot: Robot,
    ws: Mutex<Workspace>,
}

impl PyRobot {
    pub(super) fn new(robot: Robot) -> Self {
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

/// Writes `Robot`'s `#[pymethods]` block: the methods given after the two
/// lists as they are, then one method per dynamics quantity (pyo3 takes one
/// `#[pymethods]` block per class and no macro inside it, hence a macro
/// around the whole block). The doc comments become the docstrings.
///
/// * `quantities`: `fn name(x, ...) -> Variant;` is the method
///   `name(x, ..., *, out=None)` computing `Quantity::Variant` from the
///   inputs `x, ...` (named so in the shape errors);
/// * `framed`: `fn name(q, frame) -> Variant;` is the method
///   `name(q, frame=None, *, out=None)` computing `Quantity::Variant(frame)`
///   (see [`PyRobot::frame`]; by default the last joint's frame).
///
/// Both take one state or a batch through [`PyRobot::eval`] (a batch
/// releases the GIL).
macro_rules! robot_pymethods {
    (
        quantities {
            $($(#[doc = $doc:tt])* fn $name:ident($($x:ident),+) -> $what:ident;)*
        }
        framed {
            $($(#[doc = $fdoc:tt])* fn $fname:ident(q, frame) -> $fwhat:ident;)*
        }
        $($methods:tt)*
    ) => {
        #[pymethods]
        impl PyRobot {
            $($methods)*
            $(
                $(#[doc = $doc])*
                #[pyo3(signature = ($($x),+, *, out = None))]
                fn $name<'py>(
                    &self,
                    py: Python<'py>,
                    $($x: &Bound<'py, PyAny>,)+
                    out: Option<Bound<'py, PyArrayDyn<f64>>>,
                ) -> PyResult<Bound<'py, PyAny>> {
                    self.eval(py, Quantity::$what, &[$((stringify!($x), $x)),+], out)
                }
            )*
            $(
                $(#[doc = $fdoc])*
                #[pyo3(signature = (q, frame = None, *, out = None))]
                fn $fname<'py>(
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
                    self.eval(py, Quantity::$fwhat(f), &[("q", q)], out)
                }
            )*
        }
    };
}

robot_pymethods! {
    quantities {
        /// Inverse dynamics (RNEA): tau = H(q) qdd + C(q, qd) qd + G(q) [N*m],
        /// rigid bodies only. q [rad], qd [rad/s], qdd [rad/s^2]; shape (dof,)
        /// -> (dof,), or (N, dof) -> (N, dof).
        fn rnea(q, qd, qdd) -> Rnea;

        /// Joint-space inertia matrix H(q) [kg*m^2] (CRBA), rigid bodies only:
        /// (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof).
        fn mass_matrix(q) -> MassMatrix;

        /// Coriolis matrix C(q, qd) [N*m*s/rad], Christoffel form (dH/dt = C + C^T):
        /// (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof).
        fn coriolis_matrix(q, qd) -> Coriolis;

        /// Generalised gravity G(q) [N*m] (= rnea(q, 0, 0)): (dof,) -> (dof,), (N, dof) -> (N, dof).
        fn gravity_torque(q) -> Gravity;

        /// Nonlinear effects C(q, qd) qd + G(q) [N*m]: (dof,) -> (dof,), (N, dof) -> (N, dof).
        fn nonlinear_effects(q, qd) -> NonlinearEffects;

        /// Forward dynamics qdd = H^-1 (tau - C qd - G) [rad/s^2], rigid bodies
        /// only (Pinocchio's aba without armature): (dof,) -> (dof,), (N, dof) -> (N, dof).
        fn forward_dynamics(q, qd, tau) -> ForwardDynamics;
    }
    framed {
        /// Forward kinematics: the base-frame pose of `frame` as a 4x4 homogeneous
        /// matrix [m]: (dof,) -> (4, 4), (N, dof) -> (N, 4, 4). `frame`: an index
        /// into frame_names, a name, or negative counted back from the last joint
        /// (-1: the last joint's frame, the flange).
        fn fk(q, frame) -> Pose;

        /// Geometric Jacobian of `frame` (see fk): rows [v; w], the linear velocity
        /// of the frame's origin [m/s] then the angular velocity [rad/s], base-frame
        /// coordinates: (dof,) -> (6, dof), (N, dof) -> (N, 6, dof).
        fn jacobian(q, frame) -> Jacobian;
    }

    // the other methods, written out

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

    /// Pickling: the robot as its JSON model file, which `from_json` reads
    /// back bit for bit (a sweep's configurations go to other processes).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.get().robot.to_model_file().to_json_string(),)))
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

    /// Joint friction: {"viscous": Fv [N*m*s/rad], "coulomb": Fc for qd > 0
    /// [N*m], "load": the load coefficient mu (Coulomb levels Fc + mu |G_j(q)|)},
    /// arrays (dof,).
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
        d.set_item(
            "load",
            PyArray1::from_vec(py, f.iter().map(|x| x.load).collect()),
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
}
