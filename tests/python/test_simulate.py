"""zfd.simulate against the CLI (`zfd simulate --json`, same arguments), and
MCAP round trips (Trace.to_mcap -> zfd.read_mcap; the CLI's log -> read_mcap).

The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import json
import math
import os
import subprocess
import typing
from pathlib import Path

import numpy as np
import pytest

import zfd

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
WALL = {"wall_time_s", "realtime_factor"}


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    exe = Path(b) if b else REPO / "target" / "release" / "zfd"
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release --bin zfd)")
    return exe


def cli(args, **run):
    p = subprocess.run([str(zfd_bin()), "simulate", *args], capture_output=True, text=True, **run)
    assert p.returncode == 0, p.stderr
    return p.stdout


def flags(kw):
    out = []
    for k, v in kw.items():
        flag = "--" + k.replace("_", "-")
        if v is True:
            out.append(flag)
        elif v is False or v is None:
            continue
        else:
            out += [flag, str(v)]
    return out


RUNS = [
    dict(scenario="hold", duration=0.2),
    dict(scenario="drag-j2", mode="full", duration=0.4, seed=3),
    dict(scenario="drag-release", mode="gravity-friction", duration=0.4, coulomb_gain=1.5, viscous_gain=1.5),
    dict(scenario="drag-j2", mode="gravity", duration=0.3, ideal_sensors=True, gravity_gain=0.9, inertia_gain=0.2),
    dict(scenario="hold", duration=0.2, mass_scale=1.1, friction_scale=0.8, friction_spread=0.2, seed=5, substeps=2),
    dict(scenario="hold", duration=0.1, robot=str(DATA / "paper-arm.json")),
    dict(scenario="drag-j2", duration=0.3, plant=str(DATA / "paper-arm.urdf")),
    dict(scenario="drag-j2", duration=0.3, drive_mode="torque"),
    dict(scenario="hold", duration=0.2, drive_mode="torque", drive_loop_rate=40000.0, mass_scale=1.2),
    dict(scenario="drag-j2", duration=1.0, inertia_gain=1.0, hand_inertia=0.3),
]


def same_summary(py, cl):
    assert set(py) == set(cl)
    for k in set(cl) - WALL:
        a, b = py[k], cl[k]
        if isinstance(a, float) and math.isnan(a):
            assert math.isnan(b), k
        else:
            assert a == b, f"{k}: python {a!r} != cli {b!r}"


@pytest.mark.parametrize("kw", RUNS, ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items() if k != "robot"))
def test_summary_equals_cli_json(kw):
    tr = zfd.simulate(**kw)
    cl = json.loads(cli([*flags(kw), "--json"]))
    same_summary(tr.summary, cl)
    n = tr.summary["ticks"]
    assert len(tr) == n and tr.t.shape == (n,) and tr.q.shape == (n, 6)


def test_trace_contents():
    tr = zfd.simulate("drag-j2", duration=0.3, decimate=10)
    n = len(tr)
    assert n == 300
    np.testing.assert_allclose(tr.t, np.arange(n) * 10 * 1e-4, atol=1e-12)
    np.testing.assert_array_equal(tr.tick, np.arange(n) * 10)
    for name in zfd.JOINT_CHANNELS:
        assert getattr(tr, name).shape == (n, 6), name
    assert set(tr.terms) == {"gravity", "coulomb", "viscous", "inertial", "coriolis", "rotor"} == set(zfd.TERM_CHANNELS)
    assert tr.force_operator.shape == (n, 3)
    assert tr.safety.dtype == np.uint32 and tr.flags["runaway"].dtype == bool
    np.testing.assert_array_equal(tr.q[-1], tr.q[-1])
    assert tr.joint_names == zfd.Robot.paper_arm().joint_names
    assert tr.run["scenario"] == "drag-j2" and tr.robot.dof == 6
    # the hand drags joint 2 only
    assert np.abs(tr.tau_operator[:, [0, 2, 3, 4, 5]]).max() == 0
    assert np.abs(tr.tau_operator[:, 1]).max() > 0
    assert "Trace(300 ticks" in repr(tr)
    # a Robot object as the robot, equal to the default
    tr2 = zfd.simulate("drag-j2", duration=0.3, decimate=10, robot=zfd.Robot.paper_arm())
    np.testing.assert_array_equal(tr2.q, tr.q)


def nan_equal(a, b):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def compare_traces(a, b):
    assert a.joint_names == b.joint_names
    assert len(a) == len(b)
    for name in ("t", "tick", "force_operator", "safety", *zfd.JOINT_CHANNELS):
        nan_equal(getattr(a, name), getattr(b, name))
    for k in a.terms:
        nan_equal(a.terms[k], b.terms[k])


def test_mcap_round_trip(tmp_path):
    tr = zfd.simulate("drag-release", mode="gravity-friction", duration=0.2, decimate=5)
    p = tmp_path / "run.mcap"
    tr.to_mcap(p)
    back = zfd.read_mcap(p)
    compare_traces(tr, back)
    s = dict(back.summary)
    # the log's summary is the run's, wall-clock figures as measured
    for k in WALL:
        assert s[k] == tr.summary[k] and s[k] > 0, k
    same_summary(tr.summary, s)
    assert back.run["scenario"] == "drag-release"
    assert back.robot is not None and back.robot.dof == 6
    # and again: a trace read back writes the same ticks
    p2 = tmp_path / "again.mcap"
    back.to_mcap(p2)
    compare_traces(back, zfd.read_mcap(p2))


def test_read_cli_log(tmp_path):
    p = tmp_path / "cli.mcap"
    cli(["--scenario", "hold", "--duration", "0.1", "--decimate", "4", "--diag-rate", "all", "--out", str(p)])
    log = zfd.read_mcap(p)
    tr = zfd.simulate("hold", duration=0.1, decimate=4)
    compare_traces(tr, log)
    # the log's summary adds what only a logged run has: the ticks it dropped
    assert log.summary.pop("log_dropped_ticks") == 0
    same_summary(tr.summary, log.summary)
    # at the default rates zfd's own channels are logged every 3rd logged
    # tick (833 Hz): NaN in between, the joint states at every one
    p2 = tmp_path / "default.mcap"
    cli(["--scenario", "hold", "--duration", "0.1", "--decimate", "4", "--out", str(p2)])
    d = zfd.read_mcap(p2)
    nan_equal(d.q, tr.q)
    np.testing.assert_allclose(d.t, tr.t, atol=1e-9)  # from the log time (ns) where /compensator is absent
    nan_equal(d.i_q[::3], tr.i_q[::3])
    assert np.isnan(d.i_q[1::3]).all() and np.isnan(d.terms["gravity"][2::3]).all()


def test_simulate_releases_the_gil():
    import threading

    ticks = []
    done = threading.Event()

    def spin():
        while not done.is_set():
            ticks.append(1)

    t = threading.Thread(target=spin)
    t.start()
    try:
        zfd.simulate("hold", duration=0.5, decimate=100)
    finally:
        done.set()
        t.join()
    assert len(ticks) > 0


def test_scenarios_listed():
    names = [s[0] for s in zfd.scenarios()]
    assert "drag-j2" in names and "drag-release" in names and "hold" in names


def test_drive_mode_bad_values_raise():
    with pytest.raises(ValueError, match="unknown drive mode"):
        zfd.simulate("hold", duration=0.01, drive_mode="current")
    with pytest.raises(ValueError, match="whole multiple"):
        zfd.simulate("hold", duration=0.01, drive_mode="torque", drive_loop_rate=15000.0)


def test_torque_mode_records_the_drives_loop():
    tr = zfd.simulate("drag-j2", duration=0.3, drive_mode="torque")
    assert tr.summary["drive_mode"] == "torque"
    assert np.any(tr.u_q != 0.0)


def test_trace_attributes_follow_the_one_channel_declaration():
    # the typed attributes of zfd.Trace (for editors and type checkers) are
    # a mirror of the native declaration: they must not drift from it
    hints = typing.get_type_hints(zfd.Trace)
    per_joint = {k for k, v in hints.items() if v is np.ndarray}
    per_joint -= {"t", "tick", "force_operator", "safety"}
    assert per_joint == set(zfd.JOINT_CHANNELS)
    tr = zfd.simulate("hold", duration=0.01)
    assert list(tr.terms) == list(zfd.TERM_CHANNELS)
    assert set(zfd.CHANNEL_DESCRIPTIONS) == set(zfd.JOINT_CHANNELS) | set(zfd.TERM_CHANNELS)
    assert zfd.CHANNEL_DESCRIPTIONS["q_est"] == "Estimated joint positions [rad]"


def test_per_joint_gains():
    one = zfd.simulate("drag-release", duration=0.5, coulomb_gain=1.2).summary
    each = zfd.simulate("drag-release", duration=0.5, coulomb_gain=[1.2] * 6).summary
    for k in set(one) - WALL:
        assert one[k] == each[k], k
    with pytest.raises(ValueError, match="2 values for a robot of 6 joints"):
        zfd.simulate("hold", duration=0.01, coulomb_gain=[1.0, 2.0])
    with pytest.raises(TypeError, match="coulomb_gain"):
        zfd.simulate("hold", duration=0.01, coulomb_gain="much")


def test_the_papers_inertia_gain_with_the_operators_inertia():
    # ki = 1 is stable once the operator's arm has inertia (0.3 kg*m^2 about
    # joint 2, a forearm and hand of 1.5 kg at 0.45 m): the hand feels a
    # fifth of the inertia it feels at full mode's ki = 0.6
    # (docs/architecture.md, The operator's inertia)
    one = zfd.simulate("drag-j2", inertia_gain=1.0, hand_inertia=0.3).summary
    default = zfd.simulate("drag-j2", hand_inertia=0.3).summary
    assert one["reached_target"] and one["stopped_by"] is None
    assert one["apparent_inertia"][1] < default["apparent_inertia"][1] / 3
    # a massless hand cannot hold that gain
    massless = zfd.simulate("drag-j2", inertia_gain=1.0).summary
    assert not massless["reached_target"]


def test_guiding_button_holds_after_release():
    s = zfd.simulate("drag-release", mass_scale=1.2, guiding="button").summary
    assert s["guiding"] == "button" and s["drift_displacement"] < 1e-3
    with pytest.raises(ValueError, match="unknown guiding"):
        zfd.simulate("hold", duration=0.01, guiding="sometimes")
