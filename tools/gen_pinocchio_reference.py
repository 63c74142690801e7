#!/usr/bin/env python3
"""Regenerate the Pinocchio reference data ``tests/data/dynamics-*.json``.

Run by hand, from the repository root, with a Python that has Pinocchio 4.1.0
(PyPI ``pin``) and numpy (the project itself never needs either)::

    /tmp/pinenv/bin/python tools/gen_pinocchio_reference.py            # write every file
    /tmp/pinenv/bin/python tools/gen_pinocchio_reference.py ur10 panda # only these
    /tmp/pinenv/bin/python tools/gen_pinocchio_reference.py --check    # compare, write nothing
    /tmp/pinenv/bin/python tools/gen_pinocchio_reference.py --list     # the robots it knows

``--check`` regenerates in memory and reports, per file, whether the text is
byte-identical to the committed one and the largest relative difference of
the numbers (exit 1 if a difference exceeds 1e-15 or a file is missing).

Each robot is one entry of ``ROBOTS`` below: the URDF in ``tests/data``, the
seed, optional locked joints (``pinocchio.buildReducedModel``), whether the
URDF's ``<mimic>`` tags are applied (``buildModelFromUrdf(..., mimic=True)``)
and an optional SRDF with ``<rotor_params>`` for the drive-train fields. The
output format is the one ``tests/reference_dynamics.rs`` reads and documents
itself in each file's ``meta`` block (fields, units, conventions, sampling);
``tests/data/README.md`` says where every URDF comes from.

Sampling: ``numpy.random.default_rng(seed)``; then, as arrays of shape
(N, nv), in this order: q ~ U(lower, upper position limit), v ~ U(-2, 2),
a ~ U(-2, 2), tau_aba ~ U(-1, 1) * effort limit. Robots flagged ``special``
get a few hand-made states appended (labelled, see ``special_states``).

Mimic models (pin 4.1.0): ``aba`` refuses JointModelMimic, so ``qdd_aba`` is
``numpy.linalg.solve(crba, tau_aba - nle)`` there; ``buildReducedModel`` on a
mimic model whose master is locked fails ("Mimic joint index is lower than
its directing joint"), so a locked mimic variant is reduced from the model
without mimic, locking the master at its value and the mimicking joint at
``multiplier * value + offset`` (what "the mimic follows" means); its meta
lists only the master in ``locked_joints``. Both are cross-checked against
the model without mimic (``self_checks``).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
N_STATES = 200
ERD = "example-robot-data 6.0.0 (PyPI example-robot-data, robots/{})"

# name -> spec. "source" is the provenance sentence written into meta.
ROBOTS: dict[str, dict] = {
    "paper-arm": {
        "urdf": "paper-arm.urdf",
        "seed": 1001,
        "srdf": "paper-arm.srdf",
        "gravity_from_json": "paper-arm.json",
        "source": "paper-arm.urdf (made from paper-arm.json by the shared mdh_to_urdf.py)",
        "jac": True,
    },
    "ur5": {
        "urdf": "ur5_robot.urdf",
        "seed": 1002,
        "erd": "ur_description/urdf/ur5_robot.urdf",
    },
    "ur10": {
        "urdf": "ur10_robot.urdf",
        "seed": 1003,
        "erd": "ur_description/urdf/ur10_robot.urdf",
        "jac": True,
        "special": True,
    },
    "panda": {
        "urdf": "panda.urdf",
        "seed": 1004,
        "erd": "panda_description/urdf/panda.urdf",
        "mimic": True,
        "jac": True,
        "special": True,
    },
    "panda-locked-fingers": {
        "urdf": "panda.urdf",
        "seed": 1005,
        "erd": "panda_description/urdf/panda.urdf",
        # both fingers, each at the value its own joint has when the
        # master is at 0.02 m (multiplier 1, offset 0): valid with or
        # without the mimic tag applied
        "locked": [("panda_finger_joint1", 0.02), ("panda_finger_joint2", 0.02)],
        "jac": True,
        "special": True,
    },
    "xarm7": {
        "urdf": "xarm7.urdf",
        "seed": 1006,
        "erd": "xarm_description/urdf/xarm7.urdf",
        "jac": True,
        "special": True,
    },
    "z1": {
        "urdf": "z1.urdf",
        "seed": 1007,
        "erd": "z1_description/urdf/z1.urdf",
        "jac": True,
        "special": True,
    },
    "so100": {
        "urdf": "so100.urdf",
        "seed": 1008,
        "erd": "so_arm_description/urdf/so100.urdf",
        "jac": True,
        "special": True,
    },
    "so101": {
        "urdf": "so101.urdf",
        "seed": 1011,
        "erd": "so_arm_description/urdf/so101.urdf",
        "jac": True,
        "special": True,
    },
    "talos-left-arm": {
        "urdf": "talos_left_arm.urdf",
        "note": "its six <mimic> tags are on fixed joints (the gripper's fingers), which stay "
        "fixed: Pinocchio gives the same 7-joint model with mimic=True",
        "seed": 1012,
        "erd": "talos_data/robots/talos_left_arm.urdf",
        "jac": True,
        "special": True,
    },
    "hyq": {
        "urdf": "hyq_no_sensors.urdf",
        "note": "a quadruped on a fixed base (no root joint: the four legs are branches of the "
        "trunk, as zfd loads a tree)",
        "seed": 1013,
        "erd": "hyq_description/robots/hyq_no_sensors.urdf",
        "jac": True,
        "special": True,
    },
    "mimic-gripper": {
        "urdf": "mimic-gripper.urdf",
        "seed": 1009,
        "source": "mimic-gripper.urdf, written for zfd (3-joint arm + 2-finger gripper, "
        "finger_right_joint = -1 * finger_left_joint + 0.005)",
        "mimic": True,
        "jac": True,
        "special": True,
    },
    "mimic-gripper-locked": {
        "urdf": "mimic-gripper.urdf",
        "seed": 1010,
        "source": "mimic-gripper.urdf, written for zfd (3-joint arm + 2-finger gripper, "
        "finger_right_joint = -1 * finger_left_joint + 0.005)",
        "mimic": True,
        "locked": [("finger_left_joint", 0.015)],
        "jac": True,
        "special": True,
    },
}

UNITS = {
    "q": "rad",
    "v": "rad/s",
    "a": "rad/s^2",
    "tau": "N*m",
    "M": "kg*m^2",
    "C": "N*m*s/rad (= kg*m^2/s)",
    "pose": "m (translation), rotation dimensionless",
    "gravity": "m/s^2",
}
UNITS_PRISMATIC = (
    "a prismatic joint's entries are in m, m/s, m/s^2 and N (its rows and "
    "columns of M and C in kg, kg*m and kg/s, kg*m/s accordingly)"
)

SAMPLING = (
    "numpy.random.default_rng(seed): q ~ U(lower, upper position limit) per joint "
    "([-pi, pi] where a limit is missing), v, a ~ U(-2, 2), tau_aba ~ U(-1, 1) * "
    "effort limit; rows labelled other than 'random' are hand-made special states"
)
LAYOUT = (
    "data.<field> is a list with one entry per state (same index across fields); "
    "vectors are lists of nv floats, matrices flattened row-major; floats written "
    "with 17 significant digits"
)
ARMATURE_CONVENTION = (
    "pinocchio 4.1.0: model.armature (one value per velocity dof) is added as tau += "
    "armature .* a at the end of rnea, M.diagonal() += armature at the end of crba, and "
    "to the joint-space articulated inertia (StU += armature) in aba, i.e. aba solves "
    "(M + diag(armature)) qdd = tau - nle; nonLinearEffects, computeGeneralizedGravity "
    "and computeCoriolisMatrix ignore it. model.damping / friction parsed from the URDF "
    "<dynamics> are NOT used by rnea/crba/aba. pin.loadRotorParameters(model, srdf) sets "
    "armature += rotor_inertia * gear_ratio^2 (see {srdf})."
)


def fields_doc(nv: int, pose_joint: str, mimic: bool, drive: bool, jac: bool, special: bool) -> dict:
    """The meta.fields block: what every data field is."""
    qdd = (
        "forward dynamics M^-1 (tau_aba - nle), computed as numpy.linalg.solve(pin.crba(q), "
        "tau_aba - pin.nonLinearEffects(q, v)) because pin.aba refuses mimic joints in "
        "4.1.0; no armature, no friction [rad/s^2]"
        if mimic
        else "forward dynamics pin.aba(q, v, tau_aba) = M^-1 (tau_aba - nle) [rad/s^2]; no "
        "armature, no friction (light distal links give |qdd| up to ~1e4-1e5 here: compare "
        "relative to the magnitude)"
    )
    f = {
        "label": "per-state tag: 'random' or the special case it is (singular / zero-velocity / limits)",
        "q": f"joint positions, {nv} per state [rad] (model joint order, see joint_names)",
        "v": "joint velocities [rad/s]",
        "a": "joint accelerations [rad/s^2]",
        "tau": "inverse dynamics pin.rnea(q, v, a) = M(q) a + C(q, v) v + g(q) [N*m]; rigid bodies only: no friction, no armature/rotor inertia",
        "M": f"joint-space inertia matrix pin.crba(q), full symmetric, {nv}x{nv} row-major [kg*m^2]",
        "C": f"Coriolis/centrifugal matrix pin.computeCoriolisMatrix(q, v), {nv}x{nv} row-major, the Christoffel form C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) v_k, so dM/dt = C + C^T (C is not unique in general; only C v is) [N*m*s/rad]",
        "nle": "pin.nonLinearEffects(q, v) = C(q, v) v + g(q) [N*m]",
        "g": "generalized gravity pin.computeGeneralizedGravity(q) = rnea(q, 0, 0) [N*m]",
        "tau_aba": "the random joint torque fed to aba [N*m] (uniform in +-effort limit)",
        "qdd_aba": qdd,
        "pose_last": f"base-frame pose of the last joint's frame ('{pose_joint}', Pinocchio data.oMi[last]) at q: 4x4 homogeneous matrix, row-major [m]",
    }
    if special:
        f["label"] = (
            "per-state tag: 'random', or the special state it is: zero-pose / lower-limits / "
            "upper-limits / zero-velocity / at-rest (see meta.special_states)"
        )
    if mimic:
        f["C"] = (
            f"Coriolis/centrifugal matrix, {nv}x{nv} row-major, the Christoffel form of M (as for "
            "the other robots), computed as G^T C_full(G q + o, G v) G with C_full = "
            "pin.computeCoriolisMatrix of the model without mimic and q_full = G q + o the mimic "
            "map (exact: G is constant). Not pin.computeCoriolisMatrix of the mimic model: in "
            "pin 4.1.0 its master rows and columns are wrong (C v + g != nle; the deviation is "
            "meta.self_checks...info_pin_coriolis_on_mimic_model_vs_projected_full) [N*m*s/rad]"
        )
    if drive:
        f.update(
            {
                "tau_friction": "joint-side friction Fv * v + Fc * sign(v), sign(0) = 0 [N*m]",
                "tau_motor": "motor-side torque of the full drive model, per joint: (1/r) * (M a + C v + g + Fv v + Fc sign(v)) + Jm * r * a, r = gear_ratio, Jm = rotor_inertia (motor side) [N*m at the motor shaft]",
                "tau_joint_drive": "joint-side torque of the same drive model: M a + C v + g + Jm r^2 a + Fv v + Fc sign(v) = r * tau_motor [N*m]",
                "tau_armature": "pin.rnea with model.armature = Jm * r^2: M a + C v + g + diag(Jm r^2) a, no friction [N*m]",
                "M_armature": "pin.crba with model.armature = Jm * r^2: M + diag(Jm r^2), row-major [kg*m^2]",
                "qdd_aba_armature": "pin.aba(q, v, tau_aba) with model.armature = Jm r^2: (M + diag(Jm r^2))^-1 (tau_aba - nle), no friction [rad/s^2]",
                "qdd_drive": "forward dynamics of the full drive model for joint-side input tau_aba: (M + diag(Jm r^2))^-1 (tau_aba - nle - Fv v - Fc sign(v)) [rad/s^2]",
            }
        )
    if jac:
        f["jac_sigma_min"] = (
            f"smallest singular value of the 6x{nv} joint Jacobian of the last joint "
            "(pin.computeJointJacobian, local frame); ~0 at singular configurations"
        )
    return f


# ---------------------------------------------------------------- models


def mimic_tags(urdf: Path) -> list[dict]:
    """The URDF's <mimic> tags: [{name, master, multiplier, offset}]."""
    out = []
    for j in ET.parse(urdf).getroot().iter("joint"):
        m = j.find("mimic")
        if m is not None:
            out.append(
                {
                    "name": j.get("name"),
                    "master": m.get("joint"),
                    "multiplier": float(m.get("multiplier", "1")),
                    "offset": float(m.get("offset", "0")),
                }
            )
    return out


def build(spec: dict) -> tuple[pin.Model, pin.Model | None, list[dict]]:
    """The model the file describes, the model without mimic (for the
    cross-checks; None when the spec does not apply mimic) and the mimic tags."""
    urdf = DATA / spec["urdf"]
    tags = mimic_tags(urdf)
    plain = pin.buildModelFromUrdf(str(urdf))
    mimic = spec.get("mimic", False) and bool(tags)
    locked = spec.get("locked", [])
    if locked:
        q_ref = pin.neutral(plain)
        lock = dict(locked)
        # the mimic follows its locked master
        if mimic:
            for t in tags:
                if t["master"] in lock:
                    lock[t["name"]] = t["multiplier"] * lock[t["master"]] + t["offset"]
        ids = []
        for name, value in lock.items():
            jid = plain.getJointId(name)
            assert jid < plain.njoints, f"{name}: no such joint"
            q_ref[plain.idx_qs[jid]] = value
            ids.append(jid)
        return pin.buildReducedModel(plain, sorted(ids), q_ref), None, tags
    if mimic:
        return pin.buildModelFromUrdf(str(urdf), mimic=True), plain, tags
    return plain, None, tags


def dof_joints(model: pin.Model) -> list[int]:
    """Joint ids that carry a velocity dof (a mimic joint has nv = 0)."""
    return [i for i in range(1, model.njoints) if model.nvs[i] > 0]


def limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = np.array(model.lowerPositionLimit, dtype=float)
    hi = np.array(model.upperPositionLimit, dtype=float)
    bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (np.abs(lo) > 1e10) | (np.abs(hi) > 1e10)
    lo[bad], hi[bad] = -math.pi, math.pi
    effort = np.array(model.effortLimit, dtype=float)
    assert np.all(np.isfinite(effort) & (effort > 0)), "every joint needs an effort limit"
    return lo, hi, effort


def special_states(lo, hi, effort, rng_seed: int) -> list[tuple[str, np.ndarray, ...]]:
    """Hand-made states: the zero pose clamped into the limits (often a
    singular one), each limit, and a state at rest (v = 0)."""
    nv = len(lo)
    rng = np.random.default_rng(rng_seed + 100000)
    v, a = rng.uniform(-2, 2, nv), rng.uniform(-2, 2, nv)
    t = rng.uniform(-1, 1, nv) * effort
    q0 = np.clip(np.zeros(nv), lo, hi)
    mid = 0.5 * (lo + hi)
    z = np.zeros(nv)
    return [
        ("zero-pose", q0, v, a, t),
        ("lower-limits", lo.copy(), v, a, t),
        ("upper-limits", hi.copy(), v, a, t),
        ("zero-velocity", mid, z, a, t),
        ("at-rest", mid, z, z, t),
    ]


def drive_params(model: pin.Model, srdf: Path) -> dict:
    pin.loadRotorParameters(model, str(srdf), False)
    r = np.array(model.rotorGearRatio, dtype=float)
    jm = np.array(model.rotorInertia, dtype=float)
    return {
        "gear_ratio_r": r.tolist(),
        "rotor_inertia_Jm": jm.tolist(),
        "viscous_Fv": np.array(model.damping, dtype=float).tolist(),
        "coulomb_Fc": np.array(model.friction, dtype=float).tolist(),
        "armature_Jm_r2": (jm * r * r).tolist(),
    }


# ---------------------------------------------------------------- compute


def compute(model, spec, drive, states, plain=None, tags=()):
    """Every data field, state by state, plus the self-checks."""
    mimic = any(model.joints[i].shortname() == "JointModelMimic" for i in range(1, model.njoints))
    d = model.createData()
    if mimic:
        G, off = mimic_map(model, plain, tags)
        dp = plain.createData()
    last = dof_joints(model)[-1]
    out = {k: [] for k in ["label", "q", "v", "a", "tau", "M", "C", "nle", "g", "tau_aba", "qdd_aba", "pose_last"]}
    if drive:
        for k in ["tau_friction", "tau_motor", "tau_joint_drive", "tau_armature", "M_armature", "qdd_aba_armature", "qdd_drive"]:
            out[k] = []
        arm_model = model.copy()
        arm = np.array(drive["armature_Jm_r2"])
        arm_model.armature = arm
        da = arm_model.createData()
        r, jm = np.array(drive["gear_ratio_r"]), np.array(drive["rotor_inertia_Jm"])
        fv, fc = np.array(drive["viscous_Fv"]), np.array(drive["coulomb_Fc"])
    if spec.get("jac"):
        out["jac_sigma_min"] = []
    checks = {"rnea_vs_Ma_Cv_g": 0.0, "nle_vs_Cv_g": 0.0, "aba_vs_M_solve": 0.0, "M_symmetry": 0.0}
    for label, q, v, a, t in states:
        tau = pin.rnea(model, d, q, v, a).copy()
        M = pin.crba(model, d, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        if mimic:
            # pin 4.1.0's computeCoriolisMatrix is wrong on mimic models
            # (see mimic_checks); G is constant, so the Christoffel form of
            # M = G^T M_full G is G^T C_full(G q + o, G v) G
            C = G.T @ pin.computeCoriolisMatrix(plain, dp, G @ q + off, G @ v) @ G
        else:
            C = pin.computeCoriolisMatrix(model, d, q, v).copy()
        nle = pin.nonLinearEffects(model, d, q, v).copy()
        g = pin.computeGeneralizedGravity(model, d, q).copy()
        if mimic:
            qdd = np.linalg.solve(M, t - nle)
        else:
            qdd = pin.aba(model, d, q, v, t).copy()
        pin.forwardKinematics(model, d, q)
        pose = d.oMi[last].homogeneous.copy()
        for k, x in zip(out, [label, q, v, a, tau, M, C, nle, g, t, qdd, pose]):
            out[k].append(x)
        scale = max(1.0, np.abs(tau).max())
        checks["rnea_vs_Ma_Cv_g"] = max(checks["rnea_vs_Ma_Cv_g"], np.abs(tau - (M @ a + C @ v + g)).max() / scale)
        checks["nle_vs_Cv_g"] = max(checks["nle_vs_Cv_g"], np.abs(nle - (C @ v + g)).max() / max(1.0, np.abs(nle).max()))
        sol = np.linalg.solve(M, t - nle)
        checks["aba_vs_M_solve"] = max(checks["aba_vs_M_solve"], np.abs(qdd - sol).max() / max(1.0, np.abs(sol).max()))
        raw = pin.crba(model, d, q)
        checks["M_symmetry"] = max(checks["M_symmetry"], float(np.abs(raw - raw.T).max()))
        if drive:
            fr = fv * v + fc * np.sign(v)
            out["tau_friction"].append(fr)
            out["tau_motor"].append((tau + fr) / r + jm * r * a)
            out["tau_joint_drive"].append(tau + jm * r * r * a + fr)
            out["tau_armature"].append(pin.rnea(arm_model, da, q, v, a).copy())
            Ma = pin.crba(arm_model, da, q).copy()
            out["M_armature"].append(np.triu(Ma) + np.triu(Ma, 1).T)
            out["qdd_aba_armature"].append(pin.aba(arm_model, da, q, v, t).copy())
            out["qdd_drive"].append(pin.aba(arm_model, da, q, v, t - fr).copy())
        if spec.get("jac"):
            J = pin.computeJointJacobian(model, d, q, last)
            out["jac_sigma_min"].append(float(np.linalg.svd(J, compute_uv=False).min()))
    checks["C_vs_christoffel_fd"] = christoffel_check(model, states[:5], out["C"][:5])
    if drive:
        checks.update(drive_checks(out, arm, r))
    return out, checks, model.names[last]


def christoffel_check(model, states, cs) -> float:
    """max |C - C_christoffel(central differences of crba, h = 1e-6)|, relative
    to max(1, |C|): FD truncation and rounding put it near 1e-10."""
    d = model.createData()
    h, worst = 1e-6, 0.0
    for (_, q, v, _a, _t), Cp in zip(states, cs):
        n = len(q)
        dM = []
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            mp, mm = pin.crba(model, d, q + e).copy(), pin.crba(model, d, q - e).copy()
            mp, mm = np.triu(mp) + np.triu(mp, 1).T, np.triu(mm) + np.triu(mm, 1).T
            dM.append((mp - mm) / (2 * h))
        C = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                C[i, j] = sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * v[k] for k in range(n))
        worst = max(worst, np.abs(C - Cp).max() / max(1.0, np.abs(Cp).max()))
    return float(worst)


def drive_checks(out, arm, r) -> dict:
    c = {k: 0.0 for k in ["armature_rnea_minus_rnea_vs_Ja", "armature_crba_minus_crba_vs_diag", "armature_aba_vs_solve", "r_tau_motor_vs_tau_joint_drive"]}
    for s in range(len(out["q"])):
        a, t = out["a"][s], out["tau_aba"][s]
        c["armature_rnea_minus_rnea_vs_Ja"] = max(c["armature_rnea_minus_rnea_vs_Ja"], np.abs(out["tau_armature"][s] - out["tau"][s] - arm * a).max())
        c["armature_crba_minus_crba_vs_diag"] = max(c["armature_crba_minus_crba_vs_diag"], np.abs(out["M_armature"][s] - out["M"][s] - np.diag(arm)).max())
        sol = np.linalg.solve(out["M_armature"][s], t - out["nle"][s])
        c["armature_aba_vs_solve"] = max(c["armature_aba_vs_solve"], np.abs(out["qdd_aba_armature"][s] - sol).max() / max(1.0, np.abs(sol).max()))
        c["r_tau_motor_vs_tau_joint_drive"] = max(c["r_tau_motor_vs_tau_joint_drive"], np.abs(r * out["tau_motor"][s] - out["tau_joint_drive"][s]).max())
    return {k: float(x) for k, x in c.items()}


def mimic_map(model, plain, tags) -> tuple[np.ndarray, np.ndarray]:
    """G (plain.nv x model.nv) and o with q_full = G q + o for the model
    without mimic: identity on the independent joints, the multiplier in the
    master's column and the offset on each mimicking joint's row."""
    names = [plain.names[i] for i in range(1, plain.njoints)]
    red = [model.names[i] for i in dof_joints(model)]
    G = np.zeros((plain.nv, model.nv))
    off = np.zeros(plain.nv)
    for i, n in enumerate(names):
        if n in red:
            G[i, red.index(n)] = 1.0
    for t in tags:
        i = names.index(t["name"])
        G[i, red.index(t["master"])] = t["multiplier"]
        off[i] = t["offset"]
    return G, off


def mimic_checks(model, plain, tags, states) -> dict:
    """The mimic model against the model without mimic: q_full = G q + o,
    v_full = G v, a_full = G a, then tau = G^T tau_full, M = G^T M_full G,
    g = G^T g_full (relative to max(1, |ref|)); and how far pin 4.1.0's own
    computeCoriolisMatrix on the mimic model is from G^T C_full G (relative
    to max(1, |C|); it is wrong there: see meta.fields.C)."""
    G, off = mimic_map(model, plain, tags)
    dm, dp = model.createData(), plain.createData()
    worst = {"mimic_rnea_vs_projected_full": 0.0, "mimic_crba_vs_projected_full": 0.0, "mimic_gravity_vs_projected_full": 0.0}
    worst["info_pin_coriolis_on_mimic_model_vs_projected_full"] = 0.0
    for _, q, v, a, _t in states:
        qf, vf, af = G @ q + off, G @ v, G @ a
        tau = G.T @ pin.rnea(plain, dp, qf, vf, af)
        Mf = pin.crba(plain, dp, qf).copy()
        Mf = np.triu(Mf) + np.triu(Mf, 1).T
        M = G.T @ Mf @ G
        g = G.T @ pin.computeGeneralizedGravity(plain, dp, qf)
        Mm = pin.crba(model, dm, q).copy()
        Mm = np.triu(Mm) + np.triu(Mm, 1).T
        for k, ours, ref in [
            ("mimic_rnea_vs_projected_full", pin.rnea(model, dm, q, v, a), tau),
            ("mimic_crba_vs_projected_full", Mm, M),
            ("mimic_gravity_vs_projected_full", pin.computeGeneralizedGravity(model, dm, q), g),
            (
                "info_pin_coriolis_on_mimic_model_vs_projected_full",
                pin.computeCoriolisMatrix(model, dm, q, v),
                G.T @ pin.computeCoriolisMatrix(plain, dp, qf, vf) @ G,
            ),
        ]:
            worst[k] = max(worst[k], float(np.abs(ours - ref).max() / max(1.0, np.abs(ref).max())))
    return worst


# ---------------------------------------------------------------- output


def fmt_meta(o, ind: int) -> str:
    """JSON with 2-space indent, lists of scalars on one line (the layout of
    the committed files)."""
    pad = "  " * ind
    if isinstance(o, dict):
        if not o:
            return "{}"
        items = [f"{pad}  {json.dumps(k)}: {fmt_meta(v, ind + 1)}" for k, v in o.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(o, list) and all(not isinstance(x, (dict, list)) for x in o):
        return json.dumps(o)
    if isinstance(o, list):
        items = [f"{pad}  {fmt_meta(v, ind + 1)}" for v in o]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(o)


def g17(x) -> str:
    s = "%.17g" % float(x)
    assert math.isfinite(float(x)), "non-finite reference value"
    return s


def fmt_row(x) -> str:
    return "[" + ",".join(g17(e) for e in np.asarray(x).ravel()) + "]"


def render(meta: dict, data: dict) -> str:
    parts = []
    for k, rows in data.items():
        if k == "label":
            parts.append(f'    "label": {json.dumps(rows, separators=(",", ":"))}')
        elif k == "jac_sigma_min":
            parts.append(f'    "{k}": [' + ",".join(g17(x) for x in rows) + "]")
        else:
            body = ",\n".join("      " + fmt_row(r) for r in rows)
            parts.append(f'    "{k}": [\n{body}\n    ]')
    return '{\n  "meta": ' + fmt_meta(meta, 1) + ',\n  "data": {\n' + ",\n".join(parts) + "\n  }\n}\n"


def make(name: str) -> str:
    spec = ROBOTS[name]
    model, plain, tags = build(spec)
    lo, hi, effort = limits(model)
    nv = model.nv
    rng = np.random.default_rng(spec["seed"])
    q = rng.uniform(lo, hi, size=(N_STATES, nv))
    v = rng.uniform(-2, 2, size=(N_STATES, nv))
    a = rng.uniform(-2, 2, size=(N_STATES, nv))
    t = rng.uniform(-1, 1, size=(N_STATES, nv)) * effort
    states = [("random", q[i], v[i], a[i], t[i]) for i in range(N_STATES)]
    if spec.get("special"):
        states += special_states(lo, hi, effort, spec["seed"])
    gravity = [0.0, 0.0, -9.81]
    gnote = "Pinocchio's default model.gravity (0, 0, -9.81) in the URDF root frame"
    if "gravity_from_json" in spec:
        gravity = json.loads((DATA / spec["gravity_from_json"]).read_text())["gravity"]
        gnote = f"from {spec['gravity_from_json']} 'gravity' (base frame)"
    model.gravity.linear = np.array(gravity, dtype=float)
    # on a copy: loadRotorParameters also adds the armature to the model
    drive = drive_params(model.copy(), DATA / spec["srdf"]) if "srdf" in spec else None
    data, checks, last_name = compute(model, spec, drive, states, plain, tags)
    mimic = plain is not None
    if mimic:
        checks.update(mimic_checks(model, plain, tags, states))
    meta = meta_block(name, spec, model, gravity, gnote, drive, checks, last_name, mimic, tags)
    return render(meta, data)


def meta_block(name, spec, model, gravity, gnote, drive, checks, last_name, mimic, tags) -> dict:
    joints = [model.names[i] for i in dof_joints(model)]
    if "erd" in spec:
        how = "pin.buildModelFromUrdf (no geometry, " + (
            "mimic=True: the <mimic> tags applied)" if mimic else "mimic tags not applied)"
        )
        source = f"{spec['urdf']} -- unchanged copy of {ERD.format(spec['erd'])}, loaded with {how}"
    else:
        source = spec["source"] + (", loaded with pin.buildModelFromUrdf(..., mimic=True)" if mimic else "")
    if "note" in spec:
        source += "; " + spec["note"]
    locked = spec.get("locked")
    mimic_locked = bool(locked and spec.get("mimic") and tags)
    if locked:
        source += "; joints locked by pin.buildReducedModel"
        if mimic_locked:
            source += (
                " of the model without mimic, the master at its value and the mimicking "
                "joint at multiplier * value + offset (pin 4.1.0's buildReducedModel refuses "
                "to lock the master of a mimic model)"
            )
    prismatic = any(model.joints[i].shortname().startswith("JointModelP") for i in dof_joints(model))
    meta = {
        "generator": "tools/gen_pinocchio_reference.py; pinocchio {} (PyPI 'pin'), numpy {}, python {}".format(
            pin.__version__, np.__version__, platform.python_version()
        ),
        "robot": name,
        "source_model": source,
        "urdf_file": spec["urdf"],
        "urdf_file_note": "the URDF's file name; a data-driven test finds it beside this file",
        "gravity": list(gravity),
        "gravity_note": gnote,
        "joint_names": joints,
    }
    if locked:
        meta["locked_joints"] = {k: v for k, v in locked}
        meta["locked_joints_note"] = (
            "joint name -> the value it is locked at [rad or m]; a joint that mimics a locked "
            "master follows it (multiplier * value + offset) and is not listed"
            if mimic_locked
            else "joint name -> the value it is locked at [rad or m]; the model is built without "
            "the <mimic> tags, so a mimicking joint is listed with the value its mimic gives"
        )
    if mimic or mimic_locked:
        meta["mimic_joints"] = tags
        meta["mimic_joints_note"] = (
            "q(name) = multiplier * q(master) + offset; the mimicking joint carries no "
            "coordinate: q, v, a, tau and M are over the independent joints only, its "
            "effort enters the master's row (tau_master = tau_master_full + multiplier * "
            "tau_mimic_full)"
        )
    meta.update({"nq": model.nq, "nv": model.nv, "n_states": N_STATES, "seed": spec["seed"]})
    if spec.get("special"):
        meta["n_special_states"] = 5
    meta["sampling"] = SAMPLING
    if spec.get("special"):
        meta["special_states"] = (
            "appended after the random ones, from default_rng(seed + 100000) for v, a, tau_aba: "
            "'zero-pose' q = 0 clamped into the limits, 'lower-limits' / 'upper-limits' q at "
            "each limit, 'zero-velocity' q at mid-range with v = 0, 'at-rest' mid-range, v = a = 0"
        )
    meta["units"] = dict(UNITS, **({"prismatic": UNITS_PRISMATIC} if prismatic else {}))
    meta["layout"] = LAYOUT
    meta["fields"] = fields_doc(
        model.nv, last_name, mimic, drive is not None, spec.get("jac", False), spec.get("special", False)
    )
    if last_name != model.names[model.njoints - 1]:
        meta["pose_joint"] = last_name
        meta["pose_joint_note"] = (
            "pose_last and jac_sigma_min are of this joint: the last one that carries a "
            "coordinate (the model's last joint mimics another)"
        )
    meta["self_checks_max_abs_or_rel_error"] = checks
    if drive is not None:
        meta["drive_parameters"] = drive
        meta["pinocchio_armature_convention"] = ARMATURE_CONVENTION.format(srdf=spec["srdf"])
        meta["json_model"] = (
            "paper-arm.json (convention block: modified DH (Craig), inertia about COM in frame i, "
            "friction joint side, rotor inertia motor side reflected as Jm r^2)"
        )
    return meta


def max_rel_diff(a, b) -> float:
    """Largest |a - b| / max(1, |b|) over every number of two JSON trees."""
    if isinstance(b, dict):
        if set(a) != set(b):
            return math.inf
        return max([max_rel_diff(a[k], b[k]) for k in b] or [0.0])
    if isinstance(b, list):
        if not isinstance(a, list) or len(a) != len(b):
            return math.inf
        return max([max_rel_diff(x, y) for x, y in zip(a, b)] or [0.0])
    if isinstance(b, (int, float)) and not isinstance(b, bool):
        return abs(a - b) / max(1.0, abs(b))
    return 0.0 if a == b else math.inf


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robots", nargs="*", help="robots to make (default: all of --list)")
    ap.add_argument("--check", action="store_true", help="compare with the committed files, write nothing")
    ap.add_argument("--list", action="store_true", help="print the robots and exit")
    args = ap.parse_args()
    if args.list:
        for k, s in ROBOTS.items():
            print(f"{k:<22} {s['urdf']}")
        return 0
    names = args.robots or list(ROBOTS)
    unknown = [n for n in names if n not in ROBOTS]
    if unknown:
        print(f"unknown robot(s) {unknown}; known: {list(ROBOTS)}", file=sys.stderr)
        return 2
    status = 0
    for n in names:
        text = make(n)
        path = DATA / f"dynamics-{n}.json"
        if args.check:
            if not path.exists():
                print(f"{path.name}: missing")
                status = 1
                continue
            old = path.read_text()
            diff = max_rel_diff(json.loads(text)["data"], json.loads(old)["data"])
            same = "byte-identical" if text == old else "text differs"
            print(f"{path.name}: {same}; data max relative difference {diff:.3e}")
            if diff > 1e-15:
                status = 1
        else:
            path.write_text(text)
            print(f"wrote {path.relative_to(DATA.parent.parent)} ({len(text)} bytes)")
    return status


if __name__ == "__main__":
    sys.exit(main())
