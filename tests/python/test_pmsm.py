"""zfd.Pmsm against the scipy DOP853 reference runs (tests/data/pmsm-*.json).

Their inputs: the constant-input cases are the same under any hold; the
sinusoidal case integrates its input formulas continuously (README-pmsm.md),
so a zero-order hold per 10 us sample is ~1e-2 A away, and a finer hold
(inputs at the interval midpoints, 1 us) converges to it.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import zfd

DATA = Path(__file__).resolve().parents[1] / "data"


def cases():
    for m in ("A", "B"):
        d = json.loads((DATA / f"pmsm-{m}.json").read_text())
        for name, meta in d["meta"]["cases"].items():
            yield pytest.param(m, name, meta, d["data"][name], id=f"{m}-{name}")


def motor(meta):
    return zfd.Pmsm(
        pole_pairs=meta["pole_pairs"],
        rs=meta["Rs"],
        ld=meta["Ld"],
        lq=meta["Lq"],
        flux_linkage=meta["psi"],
        rotor_inertia=meta["J"],
        viscous_damping=meta["b"],
    )


@pytest.mark.parametrize("m,name,meta,data", list(cases()))
def test_reference(m, name, meta, data):
    mot = motor(meta)
    t = np.asarray(data["t"])
    ref = {k: np.asarray(v) for k, v in data.items()}
    x0 = meta["initial_state"]
    out = mot.simulate(t, ref["ud"], ref["uq"], ref["TL"], locked_rotor=meta["rotor_locked"], initial_state=x0)
    assert set(out) == {"t", "id", "iq", "w", "theta", "Te"}
    if name != "sinusoidal":
        for k in ("id", "iq", "w", "theta", "Te"):
            scale = max(1.0, np.abs(ref[k]).max())
            assert np.abs(out[k] - ref[k]).max() <= 1e-7 * scale, k
    else:
        # zero-order hold of the sampled inputs: close, not exact
        assert np.abs(out["iq"] - ref["iq"]).max() < 0.1
        # a 1 us hold at the interval midpoints converges to the continuous input
        assert meta["ud"].startswith("1 * cos(2 pi 300 t)")
        assert meta["uq"].startswith("4 * sin(2 pi 200 t)")
        tl = float(meta["TL"].split()[0])
        np.testing.assert_allclose(ref["ud"], np.cos(2 * math.pi * 300 * t), atol=1e-12)
        np.testing.assert_allclose(ref["uq"], 4 * np.sin(2 * math.pi * 200 * t), atol=1e-12)
        h = 1e-6
        tf = np.arange(len(t) * 10 - 9) * h
        tm = tf + h / 2
        fine = mot.simulate(tf, np.cos(2 * math.pi * 300 * tm), 4 * np.sin(2 * math.pi * 200 * tm), tl)
        for k in ("id", "iq", "w"):
            scale = max(1.0, np.abs(ref[k]).max())
            assert np.abs(fine[k][::10] - ref[k]).max() <= 1e-4 * scale, k


def test_presets_scalars_and_state():
    a = zfd.Pmsm("A")
    assert a.params["pole_pairs"] == 5 and a.params["rs"] == 0.26
    assert zfd.Pmsm().params == a.params
    b = zfd.Pmsm("B")
    assert b.params["ld"] == b.params["lq"]
    assert a.torque(0.0, 2.0) == pytest.approx(1.5 * 5 * 0.0088 * 2.0, rel=1e-15)
    t = np.arange(101) * 1e-5
    r1 = a.simulate(t, 0.0, 2.0, locked_rotor=True)
    # locked rotor: iq = uq / Rs (1 - exp(-Rs t / Lq)), id = 0
    np.testing.assert_allclose(r1["iq"], 2.0 / 0.26 * (1 - np.exp(-0.26 * t / 0.00036)), atol=1e-9)
    assert np.all(r1["w"] == 0) and np.all(r1["id"] == 0)
    # substeps refine; a preset with an override
    r2 = a.simulate(t, 0.0, 2.0, locked_rotor=True, substeps=4)
    np.testing.assert_allclose(r2["iq"], r1["iq"], atol=1e-9)
    heavy = zfd.Pmsm("A", rotor_inertia=1e-3)
    assert heavy.params["rotor_inertia"] == 1e-3
    # initial state, as a dict or 4 numbers
    s1 = a.simulate(t[:3], 0.0, 0.0, initial_state={"iq": 1.0, "w": 10.0})
    s2 = a.simulate(t[:3], 0.0, 0.0, initial_state=[0.0, 1.0, 10.0, 0.0])
    assert s1["iq"][0] == 1.0 and s1["w"][0] == 10.0
    for k in s1:
        np.testing.assert_array_equal(s1[k], s2[k])
    assert "Pmsm(" in repr(a)
