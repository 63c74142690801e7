"""Drive data for any robot from Python: drives files (path or dict),
"auto", locked joints, the JSON form of every robot, placeholder refusal."""

import json
from pathlib import Path

import numpy as np
import pytest

import zfd

DATA = Path(__file__).resolve().parents[1] / "data"
UR5 = DATA / "ur5_robot.urdf"
UR10 = DATA / "ur10_robot.urdf"
UR10_DRIVES = DATA / "ur10.drives.json"


def test_from_urdf_with_a_drives_file():
    r = zfd.Robot.from_urdf(UR10, drives=UR10_DRIVES)
    assert r.drive_sources == ["drives-file"] * 6
    assert list(r.gear_ratios) == [101.0] * 6
    assert r.motor_names[0] == "M330" and r.motor_names[5] == "M54"
    assert r.friction["viscous"][0] == 12.0
    # the same from a path string and from the file's content as a dict
    r2 = zfd.Robot.from_urdf(str(UR10), drives=str(UR10_DRIVES))
    r3 = zfd.Robot.from_urdf(UR10, drives=json.loads(UR10_DRIVES.read_text()))
    assert r2.to_json() == r.to_json() == r3.to_json()


def test_placeholders_stay_until_auto():
    r = zfd.Robot.from_urdf(UR5)
    assert r.drive_sources == ["placeholder"] * 6
    assert r.motor_names == [None] * 6
    with pytest.raises(zfd.ZfdError, match="--drives"):
        zfd.simulate("hold", duration=0.01, robot=UR5)
    a = zfd.Robot.from_urdf(UR5, drives="auto", lock={"wrist_3_joint": 0.0})
    assert a.dof == 5
    assert a.drive_sources == ["auto"] * 5
    assert all(m.startswith("auto-") for m in a.motor_names)
    assert np.all(a.gear_ratios == 101.0)
    assert a.to_json() == r.with_locked_joints({"wrist_3_joint": 0.0}).with_drives("auto").to_json()
    with pytest.raises(ValueError, match="not both"):
        zfd.Robot.from_urdf(UR5, {"wrist_3_joint": 0.0}, lock={"wrist_3_joint": 0.0})


def test_simulate_with_drives_holds_the_ur5():
    tr = zfd.simulate("hold", duration=0.5, robot=UR5, drives="auto", decimate=100)
    s = tr.summary
    assert s["saturations"] == 0
    assert s["max_hold_error"] < 1e-3
    # a Robot with its drives gives the same run
    r = zfd.Robot.from_urdf(UR5, drives="auto")
    s2 = zfd.simulate("hold", duration=0.5, robot=r, decimate=100).summary
    for k in ("max_hold_error", "effort_rms", "final_q", "saturations"):
        assert s[k] == s2[k]


def test_every_robot_has_a_json_form_that_reads_back():
    robots = [
        zfd.Robot.paper_arm(),
        zfd.Robot.from_urdf(UR5),
        zfd.Robot.from_urdf(UR10, drives=UR10_DRIVES, lock={"wrist_3_joint": 0.3}),
    ]
    for r in robots:
        text = r.to_json()
        back = zfd.Robot.from_json(text)
        assert back.to_json() == text
        q = np.linspace(-0.5, 0.7, r.dof)
        qd = np.linspace(0.2, -0.3, r.dof)
        assert np.array_equal(r.rnea(q, qd, q), back.rnea(q, qd, q))
        assert r.to_urdf().startswith("<?xml")
    # the paper arm keeps its MDH form
    assert "alpha" in robots[0].to_json()
    assert json.loads(robots[1].to_json())["tree"]["base_link"] == "world"


def test_drives_file_errors_are_zfd_errors():
    with pytest.raises(zfd.ZfdError, match="elbow"):
        zfd.Robot.from_urdf(UR5, drives={"joints": {"elbow": {"gear_ratio": 101}}})
    with pytest.raises(zfd.ZfdError, match="`gear`"):
        zfd.Robot.from_urdf(UR5, drives={"joints": {"elbow_joint": {"gear": 101}}})
    with pytest.raises(zfd.ZfdError, match="gear ratio"):
        zfd.Robot.from_urdf(UR5, drives={"joints": {"elbow_joint": {"gear_ratio": 0}}})
    with pytest.raises(FileNotFoundError):
        zfd.Robot.from_urdf(UR5, drives=DATA / "missing.drives.json")
    with pytest.raises(TypeError):
        zfd.Robot.from_urdf(UR5, drives=3)
