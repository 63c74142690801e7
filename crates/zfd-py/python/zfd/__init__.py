"""zfd: zero-force drag (hand-guiding) of collaborative arms.

The arm's rigid-body dynamics, the zero-force-drag compensator, the joint
PMSMs and the 10 kHz virtual-hardware simulator of the Rust library zfd,
numpy in, numpy out. SI units everywhere (m, kg, s, rad, N*m, A, V).

    >>> import numpy as np, zfd
    >>> arm = zfd.Robot.paper_arm()
    >>> tau = arm.rnea(np.zeros(6), np.zeros(6), np.zeros(6))   # = gravity torque
    >>> trace = zfd.simulate("drag-j2", mode="full", duration=0.5)
    >>> trace.summary["effort_rms"]  # N*m                      # doctest: +SKIP

Every dynamics call takes one state (shape (dof,)) or a batch (N, dof).
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Union

import numpy as np

from . import _zfd
from ._zfd import (
    FULL_MODE_INERTIA_GAIN,
    MAX_JOINTS,
    Compensator,
    IdentificationError,
    LogError,
    ModelError,
    PayloadError,
    Pmsm,
    Robot,
    SimulationError,
    UrdfError,
    ZfdError,
    scenarios,
)

__version__: str = _zfd.__version__

__all__ = [
    "Robot",
    "Compensator",
    "Pmsm",
    "Trace",
    "SimulatedTrace",
    "simulate",
    "sweep",
    "sweep_table",
    "SweepResults",
    "read_mcap",
    "identify",
    "identify_payload",
    "scenarios",
    "ZfdError",
    "ModelError",
    "UrdfError",
    "SimulationError",
    "LogError",
    "IdentificationError",
    "PayloadError",
    "MAX_JOINTS",
    "JOINT_CHANNELS",
    "TERM_CHANNELS",
    "CHANNEL_DESCRIPTIONS",
    "FULL_MODE_INERTIA_GAIN",
    "__version__",
]

#: Per-joint channels of a trace, each an array (N, dof) (the native module's
#: list, from zfd's one declaration of a tick's channels).
JOINT_CHANNELS = tuple(_zfd.JOINT_CHANNELS)
#: The compensator's terms, ``trace.terms[name]`` (N, dof).
TERM_CHANNELS = tuple(_zfd.TERM_CHANNELS)
#: What each per-joint channel is, unit in brackets (as the MCAP log's schemas say).
CHANNEL_DESCRIPTIONS = dict(_zfd.CHANNEL_DESCRIPTIONS)


class Trace:
    """The ticks of a simulation (or of an MCAP log), as numpy arrays.

    Attributes (N ticks kept, n joints):

    * ``t`` (N,) simulated time at the start of the tick [s]; ``tick`` (N,) tick index.
    * ``q``, ``qd`` (N, n) the true joint state [rad, rad/s].
    * ``q_est``, ``qd_est``, ``qdd_est`` (N, n) the controller's estimate [rad, rad/s, rad/s^2];
      ``tau_ext_est`` (N, n) the external torque its momentum observer estimates [N*m].
    * ``tau_operator`` (N, n) the operator's hand, joint side [N*m];
      ``force_operator`` (N, 3) at the flange, base frame [N] (Cartesian scenarios).
    * ``tau_joint`` (N, n) the torque the motors deliver through the gears [N*m];
      ``tau_motor_cmd`` (N, n) the motor torque commanded [N*m, motor side].
    * ``i_d``, ``i_q``, ``i_d_ref``, ``i_q_ref`` (N, n) motor currents and
      references [A]; ``u_d``, ``u_q`` (N, n) commanded voltages [V].
    * ``terms`` dict of (N, n) arrays, joint side [N*m], gains applied:
      gravity, coulomb, viscous, inertial, coriolis, rotor.
    * ``safety`` (N,) uint32 bits; ``flags`` dict of (N,) bool arrays by
      name (wall, velocity_limit, torque_saturated, current_saturated,
      voltage_saturated, runaway, sensor_fault, braked, fall, collision).
    * ``summary`` the run's metrics (the CLI's ``--json``), ``run`` its
      description, ``joint_names``, ``robot`` (or None).
    """

    t: np.ndarray
    tick: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_est: np.ndarray
    qd_est: np.ndarray
    qdd_est: np.ndarray
    tau_ext_est: np.ndarray
    tau_operator: np.ndarray
    tau_joint: np.ndarray
    tau_motor_cmd: np.ndarray
    i_d: np.ndarray
    i_q: np.ndarray
    i_d_ref: np.ndarray
    i_q_ref: np.ndarray
    u_d: np.ndarray
    u_q: np.ndarray
    force_operator: np.ndarray
    safety: np.ndarray
    terms: Dict[str, np.ndarray]
    flags: Dict[str, np.ndarray]
    summary: Optional[Dict[str, Any]]
    run: Dict[str, str]
    joint_names: List[str]
    robot: Optional[Robot]

    def __init__(self, raw: _zfd.RawTrace) -> None:
        self._raw = raw
        for k, v in raw.arrays().items():
            setattr(self, k, v)
        self.summary = raw.summary
        self.run = raw.run
        self.joint_names = raw.joint_names
        self.robot = raw.robot

    def __len__(self) -> int:
        return len(self._raw)

    def __repr__(self) -> str:
        s = self.summary or {}
        return (
            f"Trace({len(self)} ticks, joints={self.joint_names}, "
            f"scenario={s.get('scenario', self.run.get('scenario'))!r}, "
            f"mode={s.get('mode', self.run.get('mode'))!r})"
        )

    def to_mcap(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes the trace as an MCAP log (Foxglove opens it; ``read_mcap`` reads it back).
        Ctrl-C raises KeyboardInterrupt and leaves the file finished with the
        ticks written so far (its ``run["status"]`` is ``"interrupted"``)."""
        self._raw.to_mcap(os.fspath(path))


class SimulatedTrace(Trace):
    """The Trace of a run of ``simulate``: it always has its ``summary``
    (typed ``Dict[str, Any]``, not Optional, so ``trace.summary["effort_rms"]``
    type-checks). A Trace of ``read_mcap`` may lack one (a log cut short)."""

    summary: Dict[str, Any]

    def __init__(self, raw: _zfd.RawTrace) -> None:
        super().__init__(raw)
        if self.summary is None:  # the native simulate always gives one
            raise SimulationError("simulate returned no summary")


def simulate(
    scenario: str = "drag-j2",
    mode: str = "full",
    duration: Optional[float] = None,
    seed: int = 0,
    **options: Any,
) -> SimulatedTrace:
    """Runs a scenario on the 10 kHz virtual hardware; the same run as
    ``zfd simulate --scenario SCENARIO --mode MODE ...`` with the same options.

    scenario: see ``zfd.scenarios()`` (drag-j2, drag-release, hold, ...).
    mode: "gravity", "gravity-friction" or "full".
    duration: simulated time [s] (default: the scenario's).
    seed: seed of sensor noise and random mismatch.
    options (the CLI's flags in snake_case): ideal_sensors (bool),
    coulomb_gain, viscous_gain, gravity_gain, inertia_gain (a float for
    every joint, or a list with one per joint; default the mode's loop
    gains), mass_scale, friction_scale, friction_spread
    (plant mismatch), substeps (RK4 substeps per 100 us), robot (a Robot,
    "paper-arm" or a .json / .urdf path), plant (the true arm's friction from
    another model, same forms), drives (drive data for the robot: a drives
    file's path, a dict with its content, or "auto"; see docs/drives.md),
    lock (joints fixed at a position [rad or m] before the run and before
    auto sizing, as ``--lock``: a dict ``{"panda_finger_joint1": 0.0}`` or a
    list of ``(name, value)`` pairs; the plant is locked the same way),
    decimate (keep every k-th tick in the trace, default 1), realtime (pace
    to the wall clock), drive_mode ("voltage", the default: the controller
    runs every motor's FOC current loop and sends dq voltages; "torque":
    motor torque set-points, each drive closes its own current loop as a
    CiA 402 drive in cyclic synchronous torque mode does), drive_loop_rate
    (the drives' current-loop rate in torque mode [Hz], a whole multiple of
    the 10 kHz control rate, default 20000), guiding ("always" or
    "button"), payload (a load the true arm carries at its flange that the
    controller's model does not have: ``(mass, (x, y, z))``, ``(mass, (x,
    y, z), (ixx, ixy, ixz, iyy, iyz, izz))``, a dict with ``mass``, ``com``
    and optionally ``inertia``, or ``"MASS@X,Y,Z"``; kg, the centre of mass
    in m in the flange frame (the last joint's child link), the inertia
    about it in kg*m^2; as ``--payload``), tool (the controller's model of
    the tool: the same forms, or a tool file's path, e.g. what
    ``identify_payload`` returns or ``zfd calibrate payload --out``
    writes; as ``--tool``), estimator ("auto", the default: the model's
    acceleration estimate in full mode, the kinematic one in the others;
    "model" or "kinematic"; as ``--estimator``). A bad payload or tool
    raises PayloadError. startup_comp (default False; True as
    ``--startup-comp``: the start-up compensation of joints at rest, a
    dither of the Coulomb level latched to the direction a joint slips in;
    off by default because it cuts each joint's hold margin: a model error
    the arm would have held by friction can then move it) and
    startup_amplitude (the dither as a multiple of the Coulomb level, 0 to
    3, default 1; as ``--startup-amplitude``).
    The true arm's friction (docs/calibration.md, "Friction as real joints
    have it"): stribeck_ratio (breakaway over Coulomb friction where the
    model has no Stribeck term, 1 to 3, default 1.2), load_friction (the
    true load coefficient mu of every joint, Coulomb levels
    ``Fc + mu |G_j(q)|``, 0 to 1; default the model's), thermal (True: the
    friction falls as the joints warm, about -20 % after the 10 min
    ``drag-cycle``; False: it stays cold; None, the default: as the model
    file's ``friction.thermal`` says), thermal_speedup (run the thermal
    model K times faster; implies thermal). hand_inertia (kg*m^2, 0 to
    100, default 0: a massless hand; as ``--hand-inertia``): the inertia of
    the operator's own arm about each joint a hand on joints drives
    (drag-j2, drag-release, teach-replay, drag-cycle; other scenarios raise
    ValueError), carried by the true arm while the hand holds it; the
    efforts are then the torque at the handle. A forearm and hand of 1.5 kg
    at 0.45 m is 0.3 about the paper arm's joint 2; with about 0.1 or more
    there, inertia_gain=1 (the paper's) is stable, with a massless hand it
    is not. Out-of-range values raise ValueError.

    Returns a SimulatedTrace (a Trace); ``trace.summary`` is the CLI's
    ``--json``. Releases the GIL. Ctrl-C (SIGINT) stops the run and raises
    KeyboardInterrupt within 0.1 s.
    """
    raw = _zfd.run_trace(_prepare(scenario, mode, duration, seed, options))
    return SimulatedTrace(raw)


def _prepare(
    scenario: str, mode: str, duration: Optional[float], seed: int, options: Dict[str, Any]
) -> _zfd.PreparedRun:
    """simulate's arguments as a checked, not yet run, configuration."""
    options = dict(options)
    for key in ("robot", "plant"):
        r = options.get(key)
        if r is not None and not isinstance(r, Robot):
            options[key] = os.fspath(r)
    d = options.get("drives")
    if d is not None and not isinstance(d, (str, dict)):
        options["drives"] = os.fspath(d)
    try:
        return _zfd.prepare_run(scenario, mode, duration, seed, **options)
    except TypeError as e:  # an unknown keyword: name the function the user called
        if str(e).startswith("prepare_run()"):
            raise TypeError("simulate()" + str(e)[len("prepare_run()") :]) from None
        raise


def _prepare_config(config: Mapping[str, Any]) -> _zfd.PreparedRun:
    """A sweep's configuration (a dict of simulate's keyword arguments), checked."""
    if not isinstance(config, Mapping):
        raise TypeError(f"expected a dict of simulate's keyword arguments, got {type(config).__name__}")
    options = dict(config)
    scenario = options.pop("scenario", "drag-j2")
    mode = options.pop("mode", "full")
    duration = options.pop("duration", None)
    seed = options.pop("seed", 0)
    return _prepare(scenario, mode, duration, seed, options)


def _sweep_one(config: Mapping[str, Any]) -> Dict[str, Any]:
    """One configuration of a sweep, run where this is called (an
    executor's worker): its summary, as ``zfd.sweep`` returns it. A
    top-level function, so that executors pickle it by name."""
    out: Dict[str, Any] = json.loads(_zfd.run_summary(_prepare_config(config)))
    return out


def _indexed(e: Exception, i: int) -> Exception:
    """``e`` again, of its type, with ``configs[i]: `` before its message."""
    try:
        return type(e)(f"configs[{i}]: {e}")
    except Exception:  # an exception type that takes other arguments
        return e


class _Progress:
    """``zfd.sweep``'s progress on stderr: tqdm's bar when tqdm is
    installed; else a counter redrawn in place on a terminal, and a line
    per tenth of the runs where stderr is no terminal (a log, a notebook)."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.bar: Any = None
        try:
            from tqdm.auto import tqdm  # optional

            self.bar = tqdm(total=total, desc="zfd.sweep", unit="run")
        except ImportError:
            pass
        err = sys.stderr
        self.tty = bool(err is not None and hasattr(err, "isatty") and err.isatty())

    def _write(self, text: str) -> None:
        err = sys.stderr
        if err is None:
            return
        try:
            err.write(text)
            err.flush()
        except (OSError, ValueError):  # a closed or broken stderr
            pass

    def update(self, done: int, total: Optional[int] = None) -> None:
        if done <= self.done:
            return
        before, self.done = self.done, done
        if self.bar is not None:
            self.bar.update(done - before)
        elif self.tty:
            self._write(f"\rzfd.sweep: {done}/{self.total} runs")
        elif done == self.total or (10 * done) // self.total != (10 * before) // self.total:
            self._write(f"zfd.sweep: {done}/{self.total} runs\n")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.tty and self.done:
            self._write("\n")


class SweepResults(List[Dict[str, Any]]):
    """What ``zfd.sweep`` returns: a list of summary dicts, one per
    configuration and in their order, with the configurations themselves
    as ``configs``. ``table()`` joins both into columns
    (``sweep_table``), ``to_pandas()`` into a DataFrame (pandas needed)."""

    configs: List[Dict[str, Any]]

    def __init__(self, results: Iterable[Dict[str, Any]], configs: Iterable[Mapping[str, Any]]) -> None:
        super().__init__(results)
        self.configs = [dict(c) for c in configs]

    def table(self) -> Dict[str, List[Any]]:
        """The columns of ``sweep_table(self.configs, self)``."""
        return sweep_table(self.configs, self)

    def to_pandas(self) -> Any:
        """A pandas DataFrame, a row per run: its options, then its summary."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError("SweepResults.to_pandas needs pandas (pip install pandas)") from e
        return pandas.DataFrame(self.table())


def sweep_table(
    configs: Iterable[Mapping[str, Any]], results: Iterable[Mapping[str, Any]]
) -> Dict[str, List[Any]]:
    """A sweep as columns, a row per run: every option any configuration
    sets (None where a configuration leaves it out, for its default), then
    every key of the summaries that is no option (``scenario``, ``mode``
    once). What ``zfd sweep``'s CSV holds, as a dict of lists."""
    configs = [dict(c) for c in configs]
    results = [dict(r) for r in results]
    if len(configs) != len(results):
        raise ValueError(f"{len(configs)} configurations for {len(results)} results")
    keys: List[str] = []
    for c in configs:
        keys += [k for k in c if k not in keys]
    summary_keys: List[str] = []
    for r in results:
        summary_keys += [k for k in r if k not in keys and k not in summary_keys]
    table: Dict[str, List[Any]] = {}
    for k in keys:
        table[k] = [c.get(k) for c in configs]
    for k in summary_keys:
        table[k] = [r.get(k) for r in results]
    return table


def _run_on(executor: Any, configs: List[Dict[str, Any]], bar: Optional[_Progress]) -> List[Dict[str, Any]]:
    """The configurations on an executor: ``submit`` (a
    concurrent.futures.Executor, Dask's ``client.get_executor()``), else
    ``imap`` or ``map`` (a multiprocessing-style Pool, Ray's
    ``ray.util.multiprocessing.Pool``); results in order."""
    n = len(configs)
    out: List[Dict[str, Any]] = []
    if hasattr(executor, "submit"):
        futures = [executor.submit(_sweep_one, c) for c in configs]
        for i, f in enumerate(futures):
            try:
                out.append(f.result())
            except Exception as e:
                for g in futures[i + 1 :]:
                    g.cancel()
                raise _indexed(e, i) from e
            if bar is not None:
                bar.update(i + 1, n)
        return out
    mapper = getattr(executor, "imap", None) or getattr(executor, "map", None)
    if mapper is None:
        raise TypeError(
            "executor: expected an object with submit (a concurrent.futures.Executor, "
            "client.get_executor()) or map (a Pool), got " + type(executor).__name__
        )
    try:
        for r in mapper(_sweep_one, configs):
            out.append(r)
            if bar is not None:
                bar.update(len(out), n)
    except Exception as e:
        raise _indexed(e, len(out)) from e
    return out


def sweep(
    configs: Iterable[Mapping[str, Any]],
    executor: Any = None,
    progress: bool = True,
) -> SweepResults:
    """Runs many simulations and returns their summaries, in order.

    configs: dicts of ``simulate``'s keyword arguments (``scenario``,
    ``mode``, ``duration``, ``seed`` and every option), one per run.
    executor: None (the default) runs them here, on every core (Rust
    threads, the GIL released); or anything shaped like
    ``concurrent.futures.Executor`` (``submit`` or ``map``): a
    ``ProcessPoolExecutor``, a Dask client's ``client.get_executor()``,
    Ray's ``ray.util.multiprocessing.Pool``. There each configuration is
    pickled to a worker, which runs ``zfd._sweep_one`` (zfd must be
    installed where the workers run).
    progress: a progress count on stderr (tqdm's bar if tqdm is installed).

    Every configuration is checked before any runs: a bad one raises what
    ``simulate`` would (ValueError, TypeError, PayloadError, ModelError,
    FileNotFoundError, ...) with ``configs[i]: `` before the message, and
    nothing runs. A run that fails afterwards (a simulation that diverges)
    raises the same way, for the first such configuration; no partial
    results are returned.

    Returns a SweepResults: a list of dicts, each the run's ``summary``
    (``simulate(...).summary``) without the wall-clock figures
    (``wall_time_s``, ``realtime_factor``), so that a sweep gives the same
    dicts, bit for bit, whatever the executor; ``.configs``, ``.table()``,
    ``.to_pandas()``. No trace is kept. ``realtime=True`` is refused.
    """
    configs = [c for c in configs]
    prepared = []
    for i, c in enumerate(configs):
        try:
            prepared.append(_prepare_config(c))
        except Exception as e:
            raise _indexed(e, i) from e
    bar = _Progress(len(configs)) if progress and configs else None
    try:
        if executor is None:
            rows = _zfd.run_summaries(prepared, bar.update if bar is not None else None)
            results: List[Dict[str, Any]] = [json.loads(r) for r in rows]
        else:
            for i, p in enumerate(prepared):
                if p.realtime:
                    raise ValueError(
                        f"configs[{i}]: realtime=True: a sweep does not pace its runs to the wall clock"
                    )
            del prepared
            results = _run_on(executor, [dict(c) for c in configs], bar)
    finally:
        if bar is not None:
            bar.close()
    return SweepResults(results, configs)


def read_mcap(path: Union[str, "os.PathLike[str]"]) -> Trace:
    """Reads an MCAP log written by ``zfd simulate --out`` or ``Trace.to_mcap``."""
    return Trace(_zfd.read_mcap(os.fspath(path)))


def identify(
    trace: Trace,
    robot: Optional[Robot] = None,
    *,
    state: str = "auto",
    params: str = "auto",
    stribeck_velocity: Optional[float] = None,
    min_speed: float = 0.04,
    friction_model: str = "standard",
) -> Dict[str, Any]:
    """Identifies joint friction (viscous, Coulomb in both directions) and,
    when the data excites them, the base inertial parameters, from a trace
    (of ``simulate("friction-sweep", ...)``, ``"excitation"`` or
    ``read_mcap``), as ``zfd calibrate identify`` does.

    robot: the model the run used (default: the paper arm).
    state: "auto" (true state for ideal-sensor runs, else the estimate),
    "estimated", "estimated-raw" or "true".
    params: "auto", "friction" or "full".
    stribeck_velocity: fit a Stribeck term with this velocity [rad/s].
    min_speed: a joint's equation is used only above this speed [rad/s].
    friction_model: "standard" or "load" (also the load coefficient mu of
    each joint, Coulomb levels ``Fc + mu |G_j(q)|``; needs a run whose
    gravity loads vary, e.g. ``simulate("friction-sweep-load", ...)``).

    Returns a dict: every parameter with its value and standard error
    (``parameters``), ``condition_number``, ``residual_rms`` [N*m], ...,
    plus ``model_json`` (the identified model file, which
    ``Robot.from_json`` and ``simulate(robot=...)`` accept) and
    ``report`` (text). Raises IdentificationError when the trace does not
    determine the parameters. Releases the GIL.
    """
    import json

    raw = trace._raw if isinstance(trace, Trace) else trace
    report_json, model_json, report = _zfd.identify(
        raw, robot, state, params, stribeck_velocity, min_speed, friction_model
    )
    out: Dict[str, Any] = json.loads(report_json)
    out["model_json"] = model_json
    out["report"] = report
    return out


def identify_payload(
    robot: Union[Robot, str, "os.PathLike[str]", None] = None,
    payload: Any = None,
    seed: int = 0,
    *,
    tool: Any = None,
    poses: int = 8,
    ideal_sensors: bool = False,
    drives: Union[str, Dict[str, Any], "os.PathLike[str]", None] = None,
    lock: Any = None,
    inertia: bool = False,
) -> Dict[str, Any]:
    """The payload wizard on the virtual arm, as ``zfd calibrate payload``:
    identifies the mass and centre of mass of a load at the flange from a
    few well-spread poses, with standard errors.

    robot: a Robot, "paper-arm" (default) or a model path (the controller's
    model, without the payload); drives, lock: as for ``simulate``.
    payload: the load the virtual arm carries (the forms of
    ``simulate(payload=...)``).
    tool: the controller's prior model of it during the wizard (the forms
    of ``simulate(tool=...)``); the result is the whole payload either way.
    poses: poses visited (3 to 64). seed, ideal_sensors: the sensor noise.
    inertia: also identify the inertia about the COM (the wrist then
    follows an exciting trajectory; as ``--inertia``).

    Returns a dict: ``mass`` [kg], ``com`` (three floats [m], flange frame:
    the last joint's child link), ``mass_std``, ``com_std`` (standard
    errors from the fit's residuals), ``inertia`` and ``inertia_std``
    (six floats, ixx ixy ixz iyy iyz izz [kg*m^2] about the COM, flange
    frame, with ``inertia=True``; None: not identified) and ``identification`` (poses, joints used,
    residual RMS [N*m], ...). ``simulate(tool=...)`` takes the dict as it is.
    Raises PayloadError for a bad payload or tool. Releases the GIL.
    """
    import json

    if robot is not None and not isinstance(robot, Robot):
        robot = os.fspath(robot)
    if drives is not None and not isinstance(drives, (str, dict)):
        drives = os.fspath(drives)
    out: Dict[str, Any] = json.loads(
        _zfd.identify_payload(
            robot,
            payload,
            seed,
            tool=tool,
            poses=poses,
            ideal_sensors=ideal_sensors,
            drives=drives,
            lock=lock,
            inertia=inertia,
        )
    )
    return out
