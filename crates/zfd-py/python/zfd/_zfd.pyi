"""Type stubs of the native module zfd._zfd (import zfd, which re-exports it).

Units SI everywhere: m, kg, s, rad, N*m, A, V, ohm, H, Wb.
Array arguments take one state (shape (dof,)) or a batch (shape (N, dof)) of
float64; other float arrays and lists are converted. A wrong shape raises
ValueError naming the shape expected and the shape given.
"""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
NDArray = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]
#: A payload or tool: (mass, (x, y, z)), (mass, (x, y, z), (ixx, ixy, ixz,
#: iyy, iyz, izz)), a dict with mass, com and optionally inertia, or
#: "MASS@X,Y,Z" (kg, m in the flange frame, kg*m^2 about the COM).
PayloadArg = Union[
    Tuple[float, Sequence[float]],
    Tuple[float, Sequence[float], Sequence[float]],
    Dict[str, Any],
    str,
    None,
]
Frame = Union[int, str]

__version__: str
MAX_JOINTS: int
FULL_MODE_INERTIA_GAIN: float

class ZfdError(Exception):
    """Base of every error zfd raises (besides ValueError, TypeError, FileNotFoundError)."""

class ModelError(ZfdError):
    """A robot or motor model was refused (bad file, bad parameter)."""

class UrdfError(ModelError):
    """A URDF could not be parsed or describes what zfd does not model."""

class SimulationError(ZfdError):
    """A simulation could not be set up or run."""

class LogError(ZfdError):
    """An MCAP log could not be written or read."""

class Robot:
    """A robot arm's model (immutable): kinematics, inertials, friction, drive trains.

    Dynamics are rigid-body only (no friction, no rotor inertia); each method
    takes one state (dof,) or a batch (N, dof); batches release the GIL.
    """

    @staticmethod
    def paper_arm() -> Robot:
        """The paper's 6-joint arm (LIU et al. 2022, Table 1), with friction and drive trains."""
    @staticmethod
    def from_urdf(
        path_or_xml: Union[str, "os.PathLike[str]"],
        locked_joints: Optional[Dict[str, float]] = None,
        *,
        drives: Union[str, "os.PathLike[str]", Dict[str, Any], None] = None,
        lock: Optional[Dict[str, float]] = None,
    ) -> Robot:
        """From a URDF path, or URDF text (a str starting with "<"); locked_joints (or lock) {name: value [rad or m]}; drives: a drives file's path, a dict with its content, or "auto" (docs/drives.md)."""
    @staticmethod
    def from_json(
        path: Union[str, "os.PathLike[str]"],
        *,
        drives: Union[str, "os.PathLike[str]", Dict[str, Any], None] = None,
        lock: Optional[Dict[str, float]] = None,
    ) -> Robot:
        """From a JSON model file (MDH or tree form), or JSON text (a str starting with "{"); drives and lock as for from_urdf."""
    def with_drives(self, drives: Union[str, "os.PathLike[str]", Dict[str, Any]]) -> Robot:
        """The same robot with drive data: a drives file's path, a dict with its content, or "auto"."""
    @property
    def drive_sources(self) -> List[str]:
        """Per joint: "drives-file", "model", "urdf", "auto" or "placeholder"."""
    @property
    def motor_names(self) -> List[Optional[str]]:
        """Per joint: its motor type (a key of the model's motors), or None."""
    def to_urdf(self) -> str:
        """The model as URDF text."""
    def to_json(self) -> str:
        """The model as JSON model-file text, for every robot (MDH form or tree form); from_json reads it back bit for bit."""
    def with_locked_joints(self, locked_joints: Dict[str, float]) -> Robot:
        """The same robot with the named joints locked at the given values [rad or m]."""
    def with_gravity(self, gravity: Sequence[float]) -> Robot:
        """The same robot under another gravity vector [m/s^2, base frame]."""
    @property
    def dof(self) -> int:
        """Number of moving joints."""
    @property
    def name(self) -> str: ...
    @property
    def warnings(self) -> List[str]:
        """What the loader accepted with a remark, one sentence each."""
    @property
    def joint_names(self) -> List[str]:
        """Joint names in model order (the order of every vector)."""
    @property
    def frame_names(self) -> List[str]:
        """Frames: the joints' (index i = joint i), then the links'."""
    @property
    def gravity(self) -> NDArray:
        """Gravity, base frame [m/s^2], shape (3,)."""
    @property
    def total_mass(self) -> float:
        """Total moving mass [kg]."""
    @property
    def gear_ratios(self) -> NDArray:
        """Gear ratios r (motor angle = r q), shape (dof,)."""
    @property
    def rotor_inertias(self) -> NDArray:
        """Rotor inertias Jm, motor side [kg*m^2], shape (dof,)."""
    @property
    def armature(self) -> NDArray:
        """Jm r^2 [kg*m^2], the rotor inertia seen at the joints, shape (dof,)."""
    @property
    def friction(self) -> Dict[str, NDArray]:
        """{"viscous": Fv [N*m*s/rad], "coulomb": Fc [N*m]}, each (dof,)."""
    @property
    def position_limits(self) -> NDArray:
        """(dof, 2): lower, upper [rad or m]."""
    def rnea(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """tau = H(q) qdd + C(q, qd) qd + G(q) [N*m]: (dof,) -> (dof,), (N, dof) -> (N, dof)."""
    def mass_matrix(self, q: ArrayLike, *, out: Optional[NDArray] = None) -> NDArray:
        """H(q) [kg*m^2]: (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof)."""
    def coriolis_matrix(
        self, q: ArrayLike, qd: ArrayLike, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """C(q, qd) [N*m*s/rad], Christoffel form: (dof,) -> (dof, dof), (N, dof) -> (N, dof, dof)."""
    def gravity_torque(self, q: ArrayLike, *, out: Optional[NDArray] = None) -> NDArray:
        """G(q) [N*m]: (dof,) -> (dof,), (N, dof) -> (N, dof)."""
    def nonlinear_effects(
        self, q: ArrayLike, qd: ArrayLike, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """C(q, qd) qd + G(q) [N*m]."""
    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """qdd = H^-1 (tau - C qd - G) [rad/s^2]."""
    def fk(
        self, q: ArrayLike, frame: Optional[Frame] = None, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """Base-frame pose of `frame` (default -1: the last joint's frame), 4x4 [m]: (4, 4) or (N, 4, 4)."""
    def jacobian(
        self, q: ArrayLike, frame: Optional[Frame] = None, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """Geometric Jacobian of `frame`, rows [v; w] in base coordinates: (6, dof) or (N, 6, dof)."""

class Compensator:
    """The zero-force-drag compensator:
    tau_m = T (kg G + ki (H qdd + C qd) + kv Fv qd + kc Fc s(qd)) + ki Jm r qdd, T = diag(1/r).

    Gains default to the mode's (gravity: 1,0,0,0; gravity-friction: 1,1,1,0; full: 1,1,1,1).
    sign: "tanh" (tanh(qd / velocity_scale), default scale 0.01 rad/s), "sign" (sign(0) = 0),
    or "linear" (saturated outside |qd| < velocity_scale).

    NOTE the inertia gain of "full" differs from the simulation's: here ki = 1 (the paper's),
    while simulate(mode="full") runs the 10 kHz loop with ki = FULL_MODE_INERTIA_GAIN (0.6).
    To reproduce a trace's terms from its q_est, qd_est, qdd_est, pass
    inertia_gain=zfd.FULL_MODE_INERTIA_GAIN.
    """

    def __init__(
        self,
        robot: Robot,
        mode: str = "full",
        gravity_gain: Union[float, Sequence[float], None] = None,
        viscous_gain: Union[float, Sequence[float], None] = None,
        coulomb_gain: Union[float, Sequence[float], None] = None,
        inertia_gain: Union[float, Sequence[float], None] = None,
        *,
        sign: str = "tanh",
        velocity_scale: float = 0.01,
    ) -> None: ...
    def motor_torque(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, out: Optional[NDArray] = None
    ) -> NDArray:
        """Motor-side command [N*m at the motor shaft]: (dof,) or (N, dof)."""
    def terms(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Dict[str, NDArray]:
        """Joint-side terms [N*m] (gravity, coulomb, viscous, inertial, coriolis, rotor, tau_joint) and tau_motor."""
    @property
    def mode(self) -> str: ...
    @property
    def gains(self) -> Dict[str, float]: ...
    @property
    def joint_gains(self) -> List[Dict[str, float]]: ...
    @property
    def sign(self) -> str: ...
    @property
    def velocity_scale(self) -> Optional[float]: ...
    @property
    def robot(self) -> Robot: ...

class Pmsm:
    """A PMSM in the dq frame (amplitude-invariant Park; Te = 1.5 np ((Ld - Lq) id iq + psi iq)).

    Pmsm("A") / Pmsm("B"): the paper arm's motors; or every parameter by keyword (SI).
    """

    def __init__(
        self,
        preset: Optional[str] = None,
        *,
        pole_pairs: Optional[int] = None,
        rs: Optional[float] = None,
        ld: Optional[float] = None,
        lq: Optional[float] = None,
        flux_linkage: Optional[float] = None,
        rotor_inertia: Optional[float] = None,
        viscous_damping: Optional[float] = None,
        rated_current: Optional[float] = None,
        max_current: Optional[float] = None,
        dc_bus_voltage: Optional[float] = None,
    ) -> None: ...
    def simulate(
        self,
        t: ArrayLike,
        ud: Union[float, ArrayLike],
        uq: Union[float, ArrayLike],
        load_torque: Union[float, ArrayLike, None] = None,
        substeps: int = 1,
        locked_rotor: bool = False,
        initial_state: Union[Dict[str, float], Sequence[float], None] = None,
    ) -> Dict[str, NDArray]:
        """RK4 over the times t [s], inputs at t[k] held on [t[k], t[k+1]); returns t, id, iq [A], w [rad/s], theta [rad], Te [N*m]."""
    def torque(self, id: float, iq: float) -> float:
        """Te [N*m] for dq currents [A]."""
    @property
    def params(self) -> Dict[str, float]: ...

class RawTrace:
    """The raw ticks of a run or a log (zfd.Trace wraps it)."""

    def arrays(self) -> Dict[str, Any]: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def summary(self) -> Optional[Dict[str, Any]]: ...
    @property
    def run(self) -> Dict[str, str]: ...
    @property
    def robot(self) -> Optional[Robot]: ...
    def __len__(self) -> int: ...
    def to_mcap(self, path: PathLike) -> None: ...

class PreparedRun:
    """A run's configuration from simulate's arguments, checked, not yet run."""

    @property
    def realtime(self) -> bool: ...

def prepare_run(
    scenario: str = "drag-j2",
    mode: str = "full",
    duration: Optional[float] = None,
    seed: int = 0,
    *,
    ideal_sensors: bool = False,
    coulomb_gain: Union[float, Sequence[float], None] = None,
    viscous_gain: Union[float, Sequence[float], None] = None,
    gravity_gain: Union[float, Sequence[float], None] = None,
    inertia_gain: Union[float, Sequence[float], None] = None,
    mass_scale: float = 1.0,
    friction_scale: float = 1.0,
    friction_spread: float = 0.0,
    substeps: int = 1,
    robot: Union[Robot, str, None] = None,
    plant: Union[Robot, str, None] = None,
    decimate: int = 1,
    realtime: bool = False,
    drives: Union[str, Dict[str, Any], None] = None,
    lock: Union[Mapping[str, float], Sequence[Tuple[str, float]], None] = None,
    drive_mode: str = "voltage",
    drive_loop_rate: float = 20000.0,
    guiding: str = "always",
    payload: PayloadArg = None,
    tool: Union[PayloadArg, PathLike] = None,
    startup_comp: bool = False,
    startup_amplitude: float = 1.0,
    estimator: str = "auto",
    stribeck_ratio: float = 1.2,
    hand_inertia: float = 0.0,
    load_friction: Optional[float] = None,
    thermal: Optional[bool] = None,
    thermal_speedup: Optional[float] = None,
) -> PreparedRun: ...
def run_trace(run: PreparedRun) -> RawTrace:
    """Runs it; the trace (every decimate-th tick). Releases the GIL."""
def run_summary(run: PreparedRun) -> str:
    """Runs it, no trace kept; its summary without the wall-clock figures, as JSON."""
def run_summaries(
    runs: Sequence[PreparedRun], progress: Optional[Callable[[int, int], Any]] = None
) -> List[str]:
    """run_summary of each, in order, on all cores with the GIL released."""
def read_mcap(path: PathLike) -> RawTrace: ...
def scenarios() -> List[Tuple[str, float, str]]:
    """(name, default duration [s], description) of each scenario."""

class IdentificationError(ZfdError): ...

def identify(
    trace: RawTrace,
    robot: Optional[Robot] = None,
    state: str = "auto",
    params: str = "auto",
    stribeck_velocity: Optional[float] = None,
    min_speed: float = 0.04,
    friction_model: str = "standard",
) -> Tuple[str, str, str]:
    """(report JSON, identified model file JSON or None, report text)."""
    ...

class PayloadError(ModelError): ...

def identify_payload(
    robot: Union[Robot, str, None] = None,
    payload: PayloadArg = None,
    seed: int = 0,
    *,
    tool: Union[PayloadArg, PathLike] = None,
    poses: int = 8,
    ideal_sensors: bool = False,
    drives: Union[str, Dict[str, Any], None] = None,
    lock: Union[Mapping[str, float], Sequence[Tuple[str, float]], None] = None,
    inertia: bool = False,
) -> str:
    """The payload wizard's identification as JSON."""
    ...

JOINT_CHANNELS: List[str]
TERM_CHANNELS: List[str]
CHANNEL_DESCRIPTIONS: List[Tuple[str, str]]
