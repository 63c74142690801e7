"""The examples run and write their figures (into a temporary folder)."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = {
    "fig7.py": "fig7.png",
    "calibration_sweep.py": "calibration_sweep.png",
    "modes.py": "modes.png",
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
