"""The plant's friction as real joints have it, from Python: the
keywords of ``zfd.simulate`` (stribeck_ratio, load_friction, thermal,
thermal_speedup) and ``zfd.identify(friction_model="load")``, as the CLI's
``--stribeck-ratio``, ``--load-friction``, ``--thermal``,
``--thermal-speedup`` and ``--friction-model load``
(tests/friction_load.rs has the Rust checks)."""

import json

import pytest

import zfd


def test_load_coefficient_is_identified():
    # the load sweep (62 s) with a true load coefficient the model lacks
    tr = zfd.simulate("friction-sweep-load", ideal_sensors=True, decimate=10, load_friction=0.1)
    out = zfd.identify(tr, zfd.Robot.paper_arm(), friction_model="load", params="friction")
    mu = {p["name"]: p["value"] for p in out["parameters"] if p["name"].startswith("load_")}
    # joints 2-5 carry a varying gravity load; joint 1 (vertical) and 6 none
    for j in (2, 3, 4, 5):
        assert abs(mu[f"load_joint{j}"] - 0.1) < 0.01, mu
    assert mu["load_joint1"] == 0.0
    model = json.loads(out["model_json"])
    assert model["friction"]["load"][1] == pytest.approx(0.1, rel=0.01)


def test_warm_up_reports_the_thermal_factor():
    # 20 s at 30 times the thermal speed: the 10 min warm-up's drift
    t = zfd.simulate("drag-cycle", duration=20, thermal_speedup=30, decimate=1000)
    k = t.summary["friction_factor"]
    assert 0.75 < k[1] < 0.85 and all(x > 0.999 for i, x in enumerate(k) if i != 1)
    cold = zfd.simulate("drag-cycle", duration=20, decimate=1000)
    assert "friction_factor" not in cold.summary
    assert zfd.simulate("hold", duration=0.5, stribeck_ratio=3.0).summary["reached_target"]


@pytest.mark.parametrize(
    "kw",
    [
        dict(stribeck_ratio=3.5),
        dict(stribeck_ratio=float("nan")),
        dict(load_friction=-0.1),
        dict(load_friction=2.0),
        dict(thermal_speedup=0.0),
    ],
)
def test_bad_friction_options_raise(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        zfd.simulate("hold", duration=0.01, **kw)


def test_bad_friction_model_raises():
    tr = zfd.simulate("friction-sweep", duration=1.0, ideal_sensors=True, decimate=10)
    with pytest.raises(ValueError, match="friction model"):
        zfd.identify(tr, friction_model="stiction")
