"""zfd.Robot against the Pinocchio reference data (tests/data/dynamics-*.json).

Every function on the whole batch (N = 200 states) and state by state; a
single-state call and the batch call run the same Rust function, so they
must agree bit for bit. Tolerances as in tests/reference_dynamics.rs:
|ours - ref| <= 1e-9 max(1, |ref|) per entry, forward dynamics 1e-8
relative to the state's max |qdd| (the light wrist makes H ill-conditioned).
"""

import json
from pathlib import Path

import numpy as np
import pytest

import zfd

DATA = Path(__file__).resolve().parents[1] / "data"
TOL = 1e-9


def load(name):
    d = json.loads((DATA / f"dynamics-{name}.json").read_text())
    meta, data = d["meta"], d["data"]
    n = meta["nv"]
    arr = {k: np.asarray(v, dtype=float) for k, v in data.items() if k != "label"}
    for k in ("M", "C", "M_armature"):
        if k in arr:
            arr[k] = arr[k].reshape(-1, n, n)
    arr["pose_last"] = arr["pose_last"].reshape(-1, 4, 4)
    return meta, arr


def robot_for(meta):
    locked = meta.get("locked_joints")
    if isinstance(locked, list):
        locked = {x["name"]: x["value"] for x in locked}
    r = zfd.Robot.from_urdf(DATA / meta["urdf_file"], locked_joints=locked)
    return r.with_gravity(meta["gravity"])


def close(ours, ref, tol=TOL):
    err = np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() <= tol, f"max scaled error {err.max():e}"


# The reference files whose model zfd cannot load yet as the file describes
# it, with the reason (the same list as NOT_YET_LOADABLE in
# tests/reference_dynamics.rs): skipped, and a test fails once one loads.
NOT_YET_LOADABLE = {
    "hyq": "its 1e-6 kg feet have moments [~0, ~0, 3e-6]: not positive definite by rounding, and 100 % off the triangle inequality",
    "panda": "mimic joints are not simulated: with its master free the model is refused (the locked variant loads)",
    "mimic-gripper": "mimic joints are not simulated: with its master free the model is refused (the locked variant loads)",
}
ALL_CASES = sorted(p.name[len("dynamics-") : -len(".json")] for p in DATA.glob("dynamics-*.json"))
CASES = [c for c in ALL_CASES if c not in NOT_YET_LOADABLE]


@pytest.fixture(scope="module", params=CASES)
def case(request):
    meta, arr = load(request.param)
    return request.param, robot_for(meta), meta, arr


def loads_as_described(name):
    meta, _ = load(name)
    try:
        r = robot_for(meta)
    except (zfd.ZfdError, ValueError):  # refused (ValueError: a lock the bindings reject)
        return False
    return r.joint_names == meta["joint_names"]


@pytest.mark.parametrize("name", sorted(NOT_YET_LOADABLE))
def test_not_yet_loadable_is_still_not(name):
    assert name in ALL_CASES, f"NOT_YET_LOADABLE names {name}, which has no reference file"
    if loads_as_described(name):
        pytest.fail(f"dynamics-{name}.json now loads as described: remove it from NOT_YET_LOADABLE")
    pytest.skip(NOT_YET_LOADABLE[name])


def test_model_matches_meta(case):
    _, robot, meta, _ = case
    assert robot.dof == meta["nv"]
    assert robot.joint_names == meta["joint_names"]
    np.testing.assert_array_equal(robot.gravity, meta["gravity"])


def test_batch_against_reference(case):
    """Every field the file has that the bindings compute (rigid bodies)."""
    _, r, meta, a = case
    q, v, acc = a["q"], a["v"], a["a"]
    pose = meta.get("pose_joint", -1)
    checks = {
        "tau": lambda: r.rnea(q, v, acc),
        "M": lambda: r.mass_matrix(q),
        "C": lambda: r.coriolis_matrix(q, v),
        "g": lambda: r.gravity_torque(q),
        "nle": lambda: r.nonlinear_effects(q, v),
        "pose_last": lambda: r.fk(q, frame=pose),
        # the Jacobian's smallest singular value (frame-independent)
        "jac_sigma_min": lambda: np.linalg.svd(r.jacobian(q, frame=pose), compute_uv=False).min(axis=1),
    }
    done = []
    for field, f in checks.items():
        if field in a:
            close(f(), a[field])
            done.append(field)
    assert {"tau", "M", "C", "g", "pose_last"} <= set(done)
    if "qdd_aba" in a:
        qdd = r.forward_dynamics(q, v, a["tau_aba"])
        scale = np.maximum(1.0, np.abs(a["qdd_aba"]).max(axis=1, keepdims=True))
        assert (np.abs(qdd - a["qdd_aba"]) / scale).max() <= 1e-8


def test_single_equals_batch(case):
    """One state at a time gives exactly the batch's rows (same Rust code)."""
    _, r, _, a = case
    q, v, acc, tau = a["q"], a["v"], a["a"], a["tau_aba"]
    batch = {
        "rnea": r.rnea(q, v, acc),
        "M": r.mass_matrix(q),
        "C": r.coriolis_matrix(q, v),
        "g": r.gravity_torque(q),
        "fd": r.forward_dynamics(q, v, tau),
        "fk": r.fk(q),
        "J": r.jacobian(q),
    }
    for k in range(0, len(q), 7):
        np.testing.assert_array_equal(r.rnea(q[k], v[k], acc[k]), batch["rnea"][k])
        np.testing.assert_array_equal(r.mass_matrix(q[k]), batch["M"][k])
        np.testing.assert_array_equal(r.coriolis_matrix(q[k], v[k]), batch["C"][k])
        np.testing.assert_array_equal(r.gravity_torque(q[k]), batch["g"][k])
        np.testing.assert_array_equal(r.forward_dynamics(q[k], v[k], tau[k]), batch["fd"][k])
        np.testing.assert_array_equal(r.fk(q[k]), batch["fk"][k])
        np.testing.assert_array_equal(r.jacobian(q[k]), batch["J"][k])
        close(r.rnea(q[k], v[k], acc[k]), a["tau"][k])


def test_large_batch_parallel_equals_serial():
    """A batch big enough to be split over threads gives the per-state results."""
    r = zfd.Robot.paper_arm()
    rng = np.random.default_rng(7)
    q, v, acc = (rng.uniform(-2, 2, (20000, 6)) for _ in range(3))
    tau = r.rnea(q, v, acc)
    for k in (0, 4095, 4096, 12345, 19999):
        np.testing.assert_array_equal(tau[k], r.rnea(q[k], v[k], acc[k]))


def test_paper_arm_builtin_matches_its_urdf():
    meta, a = load("paper-arm")
    r = zfd.Robot.paper_arm()
    close(r.rnea(a["q"], a["v"], a["a"]), a["tau"])
    close(r.mass_matrix(a["q"]), a["M"])


def test_physics_identities():
    """tau = H qdd + C qd + G; g = rnea(q, 0, 0); fd inverts rnea; dH/dt = C + C^T."""
    r = zfd.Robot.paper_arm()
    rng = np.random.default_rng(3)
    q, v, acc = (rng.uniform(-1.5, 1.5, (50, 6)) for _ in range(3))
    H, C, g = r.mass_matrix(q), r.coriolis_matrix(q, v), r.gravity_torque(q)
    tau = r.rnea(q, v, acc)
    np.testing.assert_allclose(tau, np.einsum("nij,nj->ni", H, acc) + np.einsum("nij,nj->ni", C, v) + g, atol=1e-10)
    np.testing.assert_allclose(r.rnea(q, 0 * v, 0 * acc), g, atol=1e-12)
    np.testing.assert_allclose(r.forward_dynamics(q, v, tau), acc, atol=1e-7)
    h = 1e-7
    dH = (r.mass_matrix(q + h * v) - r.mass_matrix(q - h * v)) / (2 * h)
    np.testing.assert_allclose(dH, C + C.transpose(0, 2, 1), atol=1e-6)


def test_jacobian_by_finite_differences():
    """The Jacobian's linear rows are d(fk translation)/dq, step 1e-7."""
    r = zfd.Robot.paper_arm()
    q = np.array([0.3, -0.4, 0.9, 0.2, -0.7, 0.5])
    J = r.jacobian(q)
    h = 1e-7
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        dx = (r.fk(q + dq)[:3, 3] - r.fk(q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, j], dx, atol=1e-6)


def test_frames():
    r = zfd.Robot.paper_arm()
    q = np.full(6, 0.2)
    np.testing.assert_array_equal(r.fk(q), r.fk(q, frame=-1))
    np.testing.assert_array_equal(r.fk(q), r.fk(q, frame=5))
    np.testing.assert_array_equal(r.fk(q), r.fk(q, frame="joint6"))
    np.testing.assert_array_equal(r.fk(q, frame=-6), r.fk(q, frame="joint1"))
    base = r.fk(q, frame="base_link")
    np.testing.assert_array_equal(base, np.eye(4))
    assert r.jacobian(q, frame="link6").shape == (6, 6)
    assert r.frame_names[:6] == r.joint_names


def test_conversions_and_out():
    r = zfd.Robot.paper_arm()
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    ref = r.rnea(np.array(q), np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(r.rnea(q, [0] * 6, [0] * 6), ref)
    q32 = np.array(q, dtype=np.float32)
    np.testing.assert_allclose(r.rnea(q32, np.zeros(6, np.float32), np.zeros(6)), r.rnea(q32.astype(float), np.zeros(6), np.zeros(6)))
    # a non-contiguous view
    Q = np.tile(np.array(q), (4, 2))[:, ::2]
    Qc = np.ascontiguousarray(Q)
    np.testing.assert_array_equal(r.gravity_torque(Q), r.gravity_torque(Qc))
    # out= for batches (and single states)
    out = np.empty((4, 6))
    res = r.gravity_torque(Qc, out=out)
    assert res is out
    np.testing.assert_array_equal(out, r.gravity_torque(Qc))
    outM = np.empty((4, 6, 6))
    r.mass_matrix(Qc, out=outM)
    np.testing.assert_array_equal(outM, r.mass_matrix(Qc))
    out1 = np.empty(6)
    r.rnea(Qc[0], Qc[0], Qc[0], out=out1)
    np.testing.assert_array_equal(out1, r.rnea(Qc[0], Qc[0], Qc[0]))
    with pytest.raises(ValueError, match=r"out: expected shape \(4, 6\), got \(3, 6\)"):
        r.gravity_torque(Qc, out=np.empty((3, 6)))
    # empty batch
    assert r.rnea(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)


def test_model_io_round_trip(tmp_path):
    r = zfd.Robot.paper_arm()
    urdf = r.to_urdf()
    r2 = zfd.Robot.from_urdf(urdf)  # XML text
    p = tmp_path / "arm.urdf"
    p.write_text(urdf)
    r3 = zfd.Robot.from_urdf(p)  # a path
    q = np.linspace(-1, 1, 6)
    for x in (r2, r3):
        np.testing.assert_allclose(x.mass_matrix(q), r.mass_matrix(q), atol=1e-12)
    j = tmp_path / "arm.json"
    j.write_text(r.to_json())
    r4 = zfd.Robot.from_json(j)
    np.testing.assert_array_equal(r4.rnea(q, q, q), r.rnea(q, q, q))
    np.testing.assert_array_equal(zfd.Robot.from_json(DATA / "paper-arm.json").gravity_torque(q), r.gravity_torque(q))
    assert r.total_mass > 0 and r.armature.shape == (6,)
    assert r.position_limits.shape == (6, 2)
    assert set(r.friction) == {"viscous", "coulomb", "load"}


def test_locked_joints():
    full = zfd.Robot.paper_arm()
    urdf = full.to_urdf()
    locked = zfd.Robot.from_urdf(urdf, locked_joints={"joint6": 0.4, "joint5": -0.2})
    assert locked.dof == 4
    assert locked.joint_names == full.joint_names[:4]
    q4 = np.array([0.1, 0.2, -0.3, 0.4])
    q6 = np.concatenate([q4, [-0.2, 0.4]])
    # gravity on the remaining joints equals the full model's at the locked values
    np.testing.assert_allclose(locked.gravity_torque(q4), full.gravity_torque(q6)[:4], atol=1e-12)


def test_batch_releases_the_gil():
    """Another Python thread runs while a large batch is computed."""
    import threading

    r = zfd.Robot.paper_arm()
    Q = np.random.default_rng(0).uniform(-1, 1, (300000, 6))
    ticks = []
    done = threading.Event()

    def spin():
        while not done.is_set():
            ticks.append(1)

    t = threading.Thread(target=spin)
    t.start()
    try:
        for _ in range(3):
            r.rnea(Q, Q, Q)
    finally:
        done.set()
        t.join()
    assert len(ticks) > 0
