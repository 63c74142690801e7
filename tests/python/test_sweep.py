"""zfd.sweep (issue 19): the summaries of many runs, in order, the same
dicts bit for bit whatever ran them — in-process on Rust threads, one by
one, a ProcessPoolExecutor, a Dask LocalCluster of two worker processes,
Ray's Pool when Ray is installed — every configuration checked before any
runs, a bad one named by its index; and `zfd sweep GRID` (the CLI) against
zfd.sweep.

The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import csv
import json
import os
import pickle
import subprocess
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

import zfd

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
WALL = {"wall_time_s", "realtime_factor"}

# short runs: drag-release's hand pulls from 0.5 s; gains, seeds and a payload vary
CONFIGS = [
    {"scenario": "drag-release", "duration": 0.6, "coulomb_gain": c, "seed": s}
    for c in (0.5, 1.5)
    for s in (0, 1)
] + [
    {"scenario": "drag-j2", "duration": 0.6, "mode": "gravity-friction", "payload": (1.0, (0, 0, 0.05))},
    {"scenario": "hold", "duration": 0.3, "friction_spread": 0.2, "mass_scale": 1.1, "seed": 3},
]


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    exe = Path(b) if b else REPO / "target" / "release" / "zfd"
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release --bin zfd)")
    return exe


@pytest.fixture(scope="module")
def serial():
    """The configurations one by one, in this process."""
    return [zfd._sweep_one(c) for c in CONFIGS]


def test_in_process_equals_one_by_one_and_simulate(serial):
    res = zfd.sweep(CONFIGS, progress=False)
    assert isinstance(res, list) and len(res) == len(CONFIGS)
    assert list(res) == serial
    # each row is simulate's summary less the wall-clock figures
    for c, row in zip(CONFIGS, res):
        s = zfd.simulate(**c).summary
        assert {k: v for k, v in s.items() if k not in WALL} == row
        assert not WALL & row.keys()
    # in order: the rows name their runs
    assert [r["scenario"] for r in res] == [c["scenario"] for c in CONFIGS]
    assert res.configs == CONFIGS


def test_process_pool_equals_serial(serial):
    with ProcessPoolExecutor(max_workers=2) as ex:
        res = zfd.sweep(CONFIGS, executor=ex, progress=False)
    assert list(res) == serial


def test_dask_local_cluster_equals_serial(serial):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is in tools/requirements-dev.txt")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster, distributed.Client(cluster) as client:
        res = zfd.sweep(CONFIGS, executor=client.get_executor(), progress=False)
    assert list(res) == serial


def test_ray_pool_equals_serial(serial):
    ray = pytest.importorskip("ray")
    from ray.util.multiprocessing import Pool

    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True)
    try:
        with Pool(processes=2) as pool:
            res = zfd.sweep(CONFIGS, executor=pool, progress=False)
    finally:
        ray.shutdown()
    assert list(res) == serial


def test_any_arm_and_robot_objects_pickle():
    """A grid over robot with stock URDFs (the UR10 with its drives file,
    the Panda sized by drives='auto' with its fingers locked, as a Robot);
    a Robot object pickles (as its JSON model, read back bit for bit)."""
    ur10 = zfd.Robot.from_urdf(DATA / "ur10_robot.urdf", drives=DATA / "ur10.drives.json")
    assert pickle.loads(pickle.dumps(ur10)).to_json() == ur10.to_json()
    # (a Panda from its path with lock= is refused by simulate too: its mimic
    # fingers are read before the lock; the Robot takes the lock as it loads)
    panda = zfd.Robot.from_urdf(
        DATA / "panda.urdf", drives="auto", lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    )
    configs = [
        {"scenario": "hold", "duration": 0.3, "robot": "paper-arm"},
        {"scenario": "hold", "duration": 0.3, "robot": str(DATA / "ur10_robot.urdf"), "drives": str(DATA / "ur10.drives.json")},
        {"scenario": "hold", "duration": 0.3, "robot": ur10},
        {"scenario": "drag-j2", "duration": 0.3, "robot": panda},
    ]
    here = zfd.sweep(configs, progress=False)
    assert [len(r["final_q"]) for r in here] == [6, 6, 6, 7]
    assert here[1] == here[2]  # the file and the object are the same arm
    with ProcessPoolExecutor(max_workers=2) as ex:
        assert list(zfd.sweep(configs, executor=ex, progress=False)) == list(here)


@pytest.mark.parametrize(
    "bad,exc,words",
    [
        ({"coulomb_gain": -1.0}, ValueError, "coulomb_gain"),
        ({"coulomb_gain": [1.0, 1.0]}, ValueError, "coulomb_gain: 2 values"),
        ({"mass_scale": float("nan")}, ValueError, "mass scale"),
        ({"duration": float("nan")}, ValueError, "duration"),
        ({"scenario": "drag-j9"}, ValueError, "drag-j9"),
        ({"colomb_gain": 1.0}, TypeError, "colomb_gain"),
        ({"payload": "heavy"}, zfd.PayloadError, "payload"),
        ({"robot": "no/such/arm.urdf"}, FileNotFoundError, "arm.urdf"),
        ({"realtime": True}, ValueError, "realtime"),
        ("drag-j2", TypeError, "dict"),
    ],
)
def test_a_bad_configuration_is_named_before_anything_runs(bad, exc, words):
    configs = [CONFIGS[0], CONFIGS[1], bad]
    with pytest.raises(exc) as e:
        zfd.sweep(configs, progress=False)
    assert str(e.value).startswith("configs[2]: ") and words in str(e.value), str(e.value)
    # the executors' path checks the same, here, before anything is submitted
    with ProcessPoolExecutor(max_workers=1) as ex:
        with pytest.raises(exc, match=r"^configs\[2\]: "):
            zfd.sweep(configs, executor=ex, progress=False)


def test_not_an_executor_and_the_empty_sweep():
    with pytest.raises(TypeError, match="executor"):
        zfd.sweep(CONFIGS[:1], executor=object(), progress=False)
    assert zfd.sweep([], progress=False) == []


def test_an_exception_in_progress_cancels_the_runs_left():
    """Ctrl-C, or an exception in the progress callback, stops an
    in-process sweep: the runs not yet started are skipped, it raises."""
    prepared = [zfd._prepare_config(dict(c, duration=1.0)) for c in CONFIGS * 8]
    calls = []

    def stop(done, total):
        calls.append((done, total))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        zfd._zfd.run_summaries(prepared, stop)
    assert calls == [(0, len(prepared))]


def test_progress_on_stderr_that_is_no_terminal(capsys):
    zfd.sweep(CONFIGS[:2], progress=True)
    err = capsys.readouterr().err
    assert "zfd.sweep: 2/2 runs" in err


def test_table_and_pandas():
    res = zfd.sweep(CONFIGS[:2], progress=False)
    t = res.table()
    assert t["coulomb_gain"] == [0.5, 0.5] and t["seed"] == [0, 1]
    assert t["effort_rms"] == [r["effort_rms"] for r in res]
    assert list(t).count("scenario") == 1
    assert zfd.sweep_table(CONFIGS[:2], res) == t
    pickled = pickle.loads(pickle.dumps(res))
    assert pickled == res and pickled.configs == res.configs
    pd = pytest.importorskip("pandas")
    df = res.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == 2


def test_cli_grid_sweep_equals_zfd_sweep(tmp_path):
    """`zfd sweep GRID` over two options: one row per run, first option
    outermost, each the summary zfd.sweep gives for the same options."""
    grid = tmp_path / "grid.toml"
    grid.write_text(
        'scenario = "drag-release"\nduration = 0.6\n[grid]\ncoulomb_gain = [0.5, 1.5]\nseed = [0, 1]\n'
    )
    out = tmp_path / "results.csv"
    p = subprocess.run([str(zfd_bin()), "sweep", str(grid), "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "4 runs" in p.stdout and "runs/s" in p.stdout
    rows = list(csv.DictReader(out.open()))
    assert [(r["run"], r["coulomb_gain"], r["seed"]) for r in rows] == [
        ("0", "0.5", "0"),
        ("1", "0.5", "1"),
        ("2", "1.5", "0"),
        ("3", "1.5", "1"),
    ]
    res = zfd.sweep(CONFIGS[:4], progress=False)
    for r, s in zip(rows, res):
        assert float(r["effort_rms"]) == s["effort_rms"]
        assert json.loads(r["final_q"]) == s["final_q"]
        assert r["reached_target"] == str(s["reached_target"]).lower()
        assert r["drift_speed"] == "" and s["drift_speed"] is None
