"""zfd.Compensator against the reference tau_motor (the drive model with
every gain 1 and the exact sign, sign(0) = 0) and its own term split."""

import json
from pathlib import Path

import numpy as np
import pytest

import zfd

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def ref():
    d = json.loads((DATA / "dynamics-paper-arm.json").read_text())["data"]
    return {k: np.asarray(v, dtype=float) for k, v in d.items() if k != "label"}


def test_motor_torque_against_reference(ref):
    c = zfd.Compensator(zfd.Robot.paper_arm(), "full", sign="sign")
    tm = c.motor_torque(ref["q"], ref["v"], ref["a"])
    err = np.abs(tm - ref["tau_motor"]) / np.maximum(1.0, np.abs(ref["tau_motor"]))
    assert err.max() <= 1e-9
    t = c.terms(ref["q"], ref["v"], ref["a"])
    np.testing.assert_allclose(t["tau_joint"], ref["tau_joint_drive"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(t["coulomb"] + t["viscous"], ref["tau_friction"], rtol=1e-9, atol=1e-9)
    for k in range(0, 200, 13):
        np.testing.assert_array_equal(c.motor_torque(ref["q"][k], ref["v"][k], ref["a"][k]), tm[k])


def test_terms_split_and_sum(ref):
    r = zfd.Robot.paper_arm()
    c = zfd.Compensator(r, "full", sign="sign")
    q, v, a = ref["q"][:20], ref["v"][:20], ref["a"][:20]
    t = c.terms(q, v, a)
    assert set(t) == {"gravity", "coulomb", "viscous", "inertial", "coriolis", "rotor", "tau_joint", "tau_motor"}
    total = sum(t[k] for k in ("gravity", "coulomb", "viscous", "inertial", "coriolis", "rotor"))
    np.testing.assert_allclose(total, t["tau_joint"], atol=1e-12)
    np.testing.assert_allclose(t["tau_motor"], t["tau_joint"] / r.gear_ratios, atol=1e-15)
    np.testing.assert_allclose(t["gravity"], r.gravity_torque(q), atol=1e-12)
    np.testing.assert_allclose(t["inertial"] + t["coriolis"] + t["gravity"], r.rnea(q, v, a), atol=1e-10)
    np.testing.assert_allclose(t["rotor"], r.armature * a, atol=1e-12)
    single = c.terms(q[3], v[3], a[3])
    for k in t:
        np.testing.assert_array_equal(single[k], t[k][3])


def test_modes_gains_and_sign():
    r = zfd.Robot.paper_arm()
    q, v, a = np.full(6, 0.3), np.full(6, 0.05), np.full(6, 1.0)
    g = zfd.Compensator(r, "gravity")
    assert g.gains == {"gravity": 1.0, "viscous": 0.0, "coulomb": 0.0, "inertia": 0.0}
    gf = zfd.Compensator(r, "gravity-friction")
    assert gf.gains == {"gravity": 1.0, "viscous": 1.0, "coulomb": 1.0, "inertia": 0.0}
    full = zfd.Compensator(r)
    assert full.mode == "full" and full.sign == "tanh" and full.velocity_scale == 0.01
    tg = g.terms(q, v, a)
    assert np.all(tg["coulomb"] == 0) and np.all(tg["inertial"] == 0)
    half = zfd.Compensator(r, "full", coulomb_gain=0.5, sign="sign")
    one = zfd.Compensator(r, "full", sign="sign")
    np.testing.assert_allclose(half.terms(q, v, a)["coulomb"], 0.5 * one.terms(q, v, a)["coulomb"])
    # tanh sign: tanh(qd / scale) of the Coulomb level
    c = zfd.Compensator(r, "full", sign="tanh", velocity_scale=0.1)
    np.testing.assert_allclose(c.terms(q, v, a)["coulomb"], r.friction["coulomb"] * np.tanh(v / 0.1), rtol=1e-12)
    lin = zfd.Compensator(r, "full", sign="linear", velocity_scale=0.1)
    np.testing.assert_allclose(lin.terms(q, v, a)["coulomb"], r.friction["coulomb"] * 0.5, rtol=1e-12)
    assert "Compensator(" in repr(c)
    assert c.robot.dof == 6
    out = np.empty((2, 6))
    c.motor_torque(np.tile(q, (2, 1)), np.tile(v, (2, 1)), np.tile(a, (2, 1)), out=out)
    np.testing.assert_array_equal(out[1], c.motor_torque(q, v, a))


def test_full_mode_inertia_gain_differs_from_the_loops():
    """Compensator's "full" is the paper's (inertia gain 1); the simulation's
    full mode runs at FULL_MODE_INERTIA_GAIN. With that gain, the terms
    recomputed from a trace's estimated state are the trace's own, exactly;
    with the default they differ, as the docstring says."""
    assert zfd.FULL_MODE_INERTIA_GAIN == 0.6
    r = zfd.Robot.paper_arm()
    assert zfd.Compensator(r, "full").gains["inertia"] == 1.0
    assert "FULL_MODE_INERTIA_GAIN" in zfd.Compensator.__doc__
    tr = zfd.simulate("drag-j2", mode="full", duration=1.2, decimate=10)
    loop = zfd.Compensator(r, "full", inertia_gain=zfd.FULL_MODE_INERTIA_GAIN)
    t = loop.terms(tr.q_est, tr.qd_est, tr.qdd_est)
    for k in tr.terms:
        np.testing.assert_array_equal(t[k], tr.terms[k], err_msg=k)
    paper = zfd.Compensator(r, "full").terms(tr.q_est, tr.qd_est, tr.qdd_est)
    assert np.abs(paper["inertial"] - tr.terms["inertial"]).max() > 0.1


def test_per_joint_gains_scale_their_joint_only():
    r = zfd.Robot.paper_arm()
    q, qd, qdd = [0.1, 0.5, -0.4, 0.2, 0.3, 0.1], [0.2] * 6, [0.5] * 6
    base = zfd.Compensator(r, "full").terms(q, qd, qdd)
    c = zfd.Compensator(r, "full", coulomb_gain=[1, 2, 1, 1, 1, 1])
    t = c.terms(q, qd, qdd)
    assert t["coulomb"][1] == 2 * base["coulomb"][1]
    np.testing.assert_array_equal(np.delete(t["tau_motor"], 1), np.delete(base["tau_motor"], 1))
    assert [g["coulomb"] for g in c.joint_gains] == [1, 2, 1, 1, 1, 1]
    same = zfd.Compensator(r, "full", coulomb_gain=[1.0] * 6).terms(q, qd, qdd)
    np.testing.assert_array_equal(same["tau_motor"], base["tau_motor"])
    with pytest.raises(ValueError, match="2 values for a robot of 6 joints"):
        zfd.Compensator(r, "full", coulomb_gain=[1, 2])
    with pytest.raises(ValueError, match="finite"):
        zfd.Compensator(r, "full", gravity_gain=[1, 1, float("nan"), 1, 1, 1])
    with pytest.raises(TypeError, match="viscous_gain"):
        zfd.Compensator(r, "full", viscous_gain="x")
