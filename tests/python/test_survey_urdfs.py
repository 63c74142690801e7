"""tools/survey_urdfs.py on the project's own test robots (tests/data).

The binary: $ZFD_BIN if set, else <repo>/target/release/zfd. The .venv has no
Pinocchio, so its column reads "n/a" here; the survey still runs. Only what
does not depend on the URDF reader's current limits is asserted (which
files refuse, and why, changes as the reader grows).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
sys.path.insert(0, str(REPO / "tools"))

import survey_urdfs  # noqa: E402


def zfd_bin():
    b = os.environ.get("ZFD_BIN")
    exe = Path(b) if b else REPO / "target" / "release" / "zfd"
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release --bin zfd)")
    return exe


def test_survey_of_the_test_robots(tmp_path):
    out = tmp_path / "rows.json"
    p = subprocess.run(
        [sys.executable, str(REPO / "tools" / "survey_urdfs.py"), str(DATA), "--zfd", str(zfd_bin()), "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    rows = json.loads(out.read_text())
    urdfs = sorted(f.name for f in DATA.glob("*.urdf"))
    assert sorted(r["file"] for r in rows) == urdfs
    by = {r["file"]: r for r in rows}
    assert by["paper-arm.urdf"]["zfd_loads"] and by["paper-arm.urdf"]["zfd"] == "6 joints"
    assert by["xarm7.urdf"]["zfd"] == "7 joints"
    for r in rows:
        assert r["pinocchio_loads"] in (True, False, None)
        if not r["zfd_loads"]:
            # one line, the CLI's prefix and the path dropped
            assert r["zfd"] and "\n" not in r["zfd"] and not r["zfd"].startswith("zfd:")
    n_loads = sum(r["zfd_loads"] for r in rows)
    assert f"{len(rows)} URDFs: zfd loads {n_loads}, refuses {len(rows) - n_loads}" in p.stdout


def test_bad_folder_is_exit_2(tmp_path):
    p = subprocess.run(
        [sys.executable, str(REPO / "tools" / "survey_urdfs.py"), str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    assert "is not a folder" in p.stderr


def test_grouping_pattern():
    pat = survey_urdfs.pattern
    assert pat("link a_b.0: inertia tensor is not positive definite (smallest principal moment 0e0 kg*m^2)") == (
        "link <name>: inertia tensor is not positive definite (smallest principal moment 0 kg*m^2)"
    )
    assert pat("link x: smallest principal moment -3.5e-8 kg*m^2") == "link <name>: smallest principal moment <-x> kg*m^2"
    assert pat("a model must have 1 to 16 moving joints, this one has 19") == (
        "a model must have <x> to <x> moving joints, this one has <x>"
    )
    assert pat("URDF: custom: missing field `filename`") == "URDF: custom: missing field <name>"
