"""The examples run and write their figures (into a temporary folder, or
where they run when no --out is given)."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = {
    "fig7.py": "fig7.png",
    "calibration_sweep.py": "calibration_sweep.png",
    "modes.py": "modes.png",
    "feel.py": "feel.png",
}


@pytest.mark.parametrize("script,png", EXAMPLES.items())
def test_example_writes_png(script, png, tmp_path):
    p = subprocess.run(
        [sys.executable, str(REPO / "examples" / script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    out = tmp_path / png
    assert out.exists() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_example_writes_into_the_current_directory_by_default(tmp_path):
    """Without --out an example writes where it runs, never the tracked
    docs/*.png (those are the maintainers', `python tools/figures.py`)."""
    docs = REPO / "docs" / "fig7.png"
    before = docs.read_bytes()
    p = subprocess.run(
        [sys.executable, str(REPO / "examples" / "fig7.py")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "fig7.png").stat().st_size > 10_000
    assert p.stdout.strip() == "fig7.png"
    assert docs.read_bytes() == before


def test_monte_carlo_on_a_small_local_cluster(tmp_path):
    """examples/monte_carlo.py (1000 runs by default) with 6 runs on a Dask
    LocalCluster of two worker processes: it runs and draws its figure."""
    pytest.importorskip("distributed", reason="dask[distributed] is in tools/requirements-dev.txt")
    p = subprocess.run(
        [sys.executable, str(REPO / "examples" / "monte_carlo.py"), "--runs", "6", "--workers", "2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "6 runs in" in p.stderr and "Dask LocalCluster, 2 workers" in p.stderr
    out = tmp_path / "monte_carlo.png"
    assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_feel_with_the_operators_inertia(tmp_path):
    """feel.py's fourth group: full mode at the paper's inertia gain, which
    needs the operator's own inertia to be stable."""
    p = subprocess.run(
        [sys.executable, str(REPO / "examples" / "feel.py"), "--hand-inertia", "0.3", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "feel.png").stat().st_size > 10_000
