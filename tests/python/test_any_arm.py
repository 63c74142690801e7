"""zfd.simulate on arms other than the paper arm's six joints: `lock=`
(a dict or a list of pairs, as the CLI's --lock), the same summary as the
CLI, and the refusals of a model the loop cannot simulate (one line, a
zfd.ZfdError subclass), never a NaN summary.

The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest

import zfd

REPO = Path(__file__).resolve().parents[2]
WALL = {"wall_time_s", "realtime_factor"}


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    exe = Path(b) if b else REPO / "target" / "release" / "zfd"
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release --bin zfd)")
    return exe


def quiet(summary):
    return {k: v for k, v in summary.items() if k not in WALL}


@pytest.mark.parametrize("lock", [{"joint6": 0.1}, [("joint6", 0.1)], (("joint6", 0.1),)])
def test_lock_forms_agree_with_the_cli(lock):
    py = zfd.simulate("hold", duration=0.2, lock=lock).summary
    assert len(py["final_q"]) == 5
    p = subprocess.run(
        [str(zfd_bin()), "simulate", "--scenario", "hold", "--duration", "0.2", "--lock", "joint6=0.1", "--json"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    assert quiet(py) == quiet(json.loads(p.stdout))


def test_lock_errors():
    with pytest.raises(ValueError, match="nope"):
        zfd.simulate("hold", duration=0.1, lock={"nope": 0.0})
    with pytest.raises(TypeError, match="lock"):
        zfd.simulate("hold", duration=0.1, lock=3)
    with pytest.raises(TypeError, match="lock"):
        zfd.simulate("hold", duration=0.1, lock=[("joint6",)])
    with pytest.raises(ValueError, match="finite"):
        zfd.simulate("hold", duration=0.1, lock={"joint6": math.inf})
    with pytest.raises(ValueError, match="twice"):
        zfd.simulate("hold", duration=0.1, lock=[("joint6", 0.0), ("joint6", 0.1)])


BARE = """<robot name="bare">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="60" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="60" velocity="2"/></joint>
</robot>
"""


def test_kinematics_only_urdf_is_refused(tmp_path):
    path = tmp_path / "bare.urdf"
    path.write_text(BARE)
    with pytest.raises(zfd.ZfdError, match="mass") as e:
        zfd.simulate("hold", duration=0.1, robot=path)
    assert "\n" not in str(e.value)
    p = subprocess.run(
        [str(zfd_bin()), "simulate", "--robot", str(path), "--scenario", "hold", "--json"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zfd: error: ") and "mass" in lines[0], p.stderr


def test_a_urdf_path_with_mimic_fingers_locked():
    """robot= a Panda URDF's path with its mimic fingers locked, as the CLI's
    --robot panda.urdf --lock ...: the lock goes on while the URDF is read
    (it was refused, the mimic joint met before the lock); the same run as
    with a Robot loaded with the same lock, and as the CLI."""
    urdf = REPO / "tests" / "data" / "panda.urdf"
    lock = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    by_path = zfd.simulate("hold", duration=0.1, robot=str(urdf), drives="auto", lock=lock).summary
    robot = zfd.Robot.from_urdf(str(urdf), locked_joints=lock)
    by_robot = zfd.simulate("hold", duration=0.1, robot=robot, drives="auto").summary
    assert quiet(by_path) == quiet(by_robot)
    cli = subprocess.run(
        [str(zfd_bin()), "simulate", "--scenario", "hold", "--duration", "0.1", "--robot", str(urdf),
         "--drives", "auto", "--lock", "panda_finger_joint1=0,panda_finger_joint2=0", "--json"],
        capture_output=True, text=True, check=True,
    )
    assert quiet(json.loads(cli.stdout)) == quiet(by_path)
    with pytest.raises(ValueError, match="nope"):
        zfd.simulate("hold", duration=0.1, robot=str(urdf), lock={"nope": 0.0})
