"""Payload and tool (issue 16, item 1): zfd.identify_payload (the payload
wizard of ``zfd calibrate payload``) and simulate(payload=..., tool=...)."""

import json
import os
import pathlib

import pytest

import zfd

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"


def check(id_, mass, com):
    assert abs(id_["mass"] - mass) / mass < 0.03, id_
    err = sum((a - b) ** 2 for a, b in zip(id_["com"], com)) ** 0.5
    assert err < 5e-3, id_
    assert id_["mass_std"] > 0 and len(id_["com_std"]) == 3
    # not identified: None, not 0
    assert id_["inertia"] is None and id_["inertia_std"] is None


@pytest.mark.parametrize("seed", [0, 3])
def test_identify_payload_on_the_paper_arm(seed):
    check(zfd.identify_payload(payload=(2.0, (0.0, 0.0, 0.05)), seed=seed), 2.0, (0, 0, 0.05))


def test_identify_an_offset_payload_on_the_ur10_given_as_a_dict():
    id_ = zfd.identify_payload(
        robot=DATA / "ur10_robot.urdf",
        drives=DATA / "ur10.drives.json",
        payload={"mass": 1.5, "com": [0.03, -0.02, 0.08]},
        seed=1,
    )
    check(id_, 1.5, (0.03, -0.02, 0.08))
    assert "wrist_3_joint" in id_["identification"]["joints"]


def test_the_identified_tool_makes_drag_release_hold(tmp_path):
    payload = (2.0, (0.0, 0.0, 0.05))
    tool = zfd.identify_payload(payload=payload, seed=2)
    s = zfd.simulate("drag-release", payload=payload, tool=tool, decimate=1000).summary
    assert s["reached_target"] and s["drift_displacement"] < 1e-3, s
    # the same through a tool file (a path or a PathLike)
    path = tmp_path / "tool.json"
    path.write_text(json.dumps(tool))
    for t in (path, os.fspath(path)):
        s2 = zfd.simulate("drag-release", payload="2.0@0,0,0.05", tool=t, decimate=1000).summary
        assert s2["final_q"] == s["final_q"]
    # without it the run runs (what it does is another item's)
    zfd.simulate("drag-release", payload=payload, decimate=1000)


def test_no_payload_or_zero_kg_changes_nothing():
    a = zfd.simulate("hold", duration=0.2).summary
    b = zfd.simulate("hold", duration=0.2, payload=(0.0, (0, 0, 0)), tool=(0.0, (0.1, 0, 0))).summary
    for k in ("wall_time_s", "realtime_factor"):
        a.pop(k)
        b.pop(k)
    assert a == b


@pytest.mark.parametrize(
    "payload, match",
    [
        ("2.0", "separated by @"),
        ("2@1,2", "needs 3 numbers"),
        ((-1.0, (0, 0, 0)), "negative"),
        ((float("nan"), (0, 0, 0)), "not finite"),
        ((1.0, (0, 0, float("inf"))), "not finite"),
        ((1e9, (0, 0, 0)), "more than"),
        ((1.0, (0, 0, 0), (-1, 0, 0, 1, 0, 1)), "positive semi-definite"),
        ({"mass": 1.0}, "missing field `com`"),
        ({"mass": -2.0, "com": [0, 0, 0]}, "negative"),
    ],
)
def test_hostile_payloads_raise_payload_error(payload, match):
    with pytest.raises(zfd.PayloadError, match=match):
        zfd.simulate("hold", duration=0.01, payload=payload)
    with pytest.raises(zfd.PayloadError, match=match):
        zfd.identify_payload(payload=payload)


def test_hostile_tools(tmp_path):
    assert issubclass(zfd.PayloadError, zfd.ModelError)
    with pytest.raises(FileNotFoundError):
        zfd.simulate("hold", duration=0.01, tool=tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(zfd.PayloadError, match="tool file"):
        zfd.simulate("hold", duration=0.01, tool=bad)
    with pytest.raises(TypeError, match="payload"):
        zfd.simulate("hold", duration=0.01, payload=3.0)
    with pytest.raises(ValueError, match="poses"):
        zfd.identify_payload(payload=(1.0, (0, 0, 0.1)), poses=2)
