"""zfd.identify: the Python face of `zfd calibrate identify`.

A noise-free friction sweep (ideal sensors, true state) determines each
joint's viscous and Coulomb friction; the plant's true friction is the
model's (plus a Stribeck excess that is negligible above the sweep's
0.05 rad/s), so the identified values must be within 1 % of the model's.
"""

import numpy as np
import pytest

import zfd


@pytest.fixture(scope="module")
def sweep():
    # the whole sweep (30 s, every joint), keeping every 10th tick: the
    # identification averages over 1 ms blocks anyway
    return zfd.simulate("friction-sweep", ideal_sensors=True, decimate=10)


def test_friction_is_recovered(sweep):
    arm = zfd.Robot.paper_arm()
    out = zfd.identify(sweep, arm)
    assert out["condition_number"] > 1.0
    model = zfd.Robot.from_json(out["model_json"])
    true = arm.friction
    got = model.friction
    for key in ("viscous", "coulomb"):
        t = np.asarray(true[key])
        g = np.asarray(got[key])
        assert np.max(np.abs(g - t) / t) < 0.01, (key, g, t)
    assert "viscous" in out["report"]


def test_bad_traces_raise(sweep):
    hold = zfd.simulate("hold", duration=0.2, ideal_sensors=True)
    with pytest.raises(zfd.IdentificationError):
        zfd.identify(hold)
    with pytest.raises(ValueError):
        zfd.identify(sweep, state="sideways")
    with pytest.raises(ValueError):
        zfd.identify(sweep, params="everything")


def test_a_cli_log_at_the_default_rates(tmp_path):
    """A log whose zfd channels are decimated (the CLI's default: 1 kHz,
    NaN between) identifies from the ticks that have every channel."""
    import os
    import subprocess
    from pathlib import Path

    # $ZFD_BIN if set (tools/check.sh sets it), else <repo>/target/release/zfd
    exe = Path(os.environ.get("ZFD_BIN") or Path(__file__).resolve().parents[2] / "target" / "release" / "zfd")
    out = tmp_path / "sweep.mcap"
    subprocess.run(
        [str(exe), "simulate", "--scenario", "friction-sweep", "--ideal-sensors",
         "--decimate", "2", "--out", str(out)],
        check=True, capture_output=True, timeout=300,
    )
    log = zfd.read_mcap(out)
    assert np.isnan(log.tau_operator[1]).all() and not np.isnan(log.tau_operator[5]).any()
    arm = zfd.Robot.paper_arm()
    got = zfd.Robot.from_json(zfd.identify(log, arm)["model_json"]).friction
    for key in ("viscous", "coulomb"):
        t, g = np.asarray(arm.friction[key]), np.asarray(got[key])
        assert np.max(np.abs(g - t) / t) < 0.01, (key, g, t)
