"""A Monte Carlo of the drag on a Dask cluster: how the feel and the hold
after release spread over a production batch (zfd.sweep, issue 19).

Each run is drag-release in full mode: the hand drags the second joint 30
degrees and lets go at 2.5 s. Random per run: the true arm's friction
spread (each joint's friction x 1 +- s, s uniform in [0, 0.3]), a payload
unknown to the controller (0 to 1.5 kg, 5 cm out on the flange axis) and
the seed of the sensor noise and of the friction draw. Plotted: the
distribution of the release drift (the largest displacement in the second
after the hand lets go) and of the operator's RMS effort, and the effort
against the payload.

    pip install ".[examples]"                 # zfd, matplotlib, dask[distributed]
    python examples/monte_carlo.py            # 1000 runs on a LocalCluster of this machine
    python examples/monte_carlo.py --runs 200 --out figs
    python examples/monte_carlo.py --scheduler tcp://10.0.0.5:8786   # a running Dask cluster
    python examples/monte_carlo.py --ray      # Ray's Pool (pip install ray)
    python examples/monte_carlo.py --local    # no cluster: zfd.sweep's own threads

On a real cluster every worker needs zfd installed (the same version: the
summaries are the same bits on every machine of one kind). Writes
monte_carlo.png into --out (default: the current directory) and prints
its name, after the wall time and the runs per second on stderr.
"""

import argparse
import os
import random
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import zfd  # noqa: E402

STAMP = f"python examples/monte_carlo.py, zfd {zfd.__version__}"


def configs(runs: int, seed: int):
    """The runs' simulate arguments, drawn from `seed` (reproducible)."""
    rng = random.Random(seed)
    out = []
    for _ in range(runs):
        out.append(
            {
                "scenario": "drag-release",
                "mode": "full",
                "friction_spread": rng.uniform(0.0, 0.3),
                "payload": (rng.uniform(0.0, 1.5), (0.0, 0.0, 0.05)),
                "seed": rng.randrange(1 << 31),
            }
        )
    return out


def timed(cfgs, executor=None):
    """zfd.sweep and its wall time [s] (a cluster's start-up left out)."""
    t0 = time.perf_counter()
    res = zfd.sweep(cfgs, executor=executor)
    return res, time.perf_counter() - t0


def run(cfgs, args):
    """zfd.sweep on the executor the arguments name: (results, the sweep's
    wall time [s], what ran them)."""
    if args.local:
        return (*timed(cfgs), "zfd.sweep in-process threads")
    if args.ray:
        import ray
        from ray.util.multiprocessing import Pool

        ray.init(address=args.ray_address, ignore_reinit_error=True)
        try:
            with Pool() as pool:
                return (*timed(cfgs, pool), "Ray Pool")
        finally:
            ray.shutdown()
    from dask.distributed import Client, LocalCluster

    if args.scheduler:
        with Client(args.scheduler) as client:
            return (*timed(cfgs, client.get_executor()), f"Dask at {args.scheduler}")
    workers = args.workers or os.cpu_count() or 2
    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster, Client(cluster) as client:
        return (*timed(cfgs, client.get_executor()), f"Dask LocalCluster, {workers} workers")


def plot(cfgs, res, out: Path, how: str) -> Path:
    drift = np.array([r["drift_displacement"] for r in res], dtype=float)
    effort = np.array([r["effort_rms"] for r in res], dtype=float)
    payload = np.array([c["payload"][0] for c in cfgs])
    spread = np.array([c["friction_spread"] for c in cfgs])
    held = np.array([r["reached_target"] for r in res])
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    ax[0].hist(np.degrees(drift), bins=40, color="tab:blue")
    ax[0].set_xlabel("release drift: largest displacement in 1 s [deg]")
    ax[0].set_ylabel("runs")
    ax[0].set_yscale("log")
    ax[0].set_title(f"after release: {held.mean():.0%} of runs hold within 1 deg")
    ax[1].hist(effort, bins=40, color="tab:orange")
    ax[1].set_xlabel("operator effort, RMS [N*m]")
    ax[1].set_title(f"effort: median {np.median(effort):.2f}, 95th pct {np.percentile(effort, 95):.2f} N*m")
    fell = np.array([bool(r["fall_detected"]) for r in res])
    drifted = ~fell & (drift > np.radians(1.0))
    for mask, label, color in [
        (~fell & ~drifted, "holds after release", "tab:green"),
        (fell, "fall detector caught it", "tab:purple"),
        (drifted, "drifts > 1 deg, not caught", "tab:red"),
    ]:
        ax[2].scatter(payload[mask], effort[mask], s=10, color=color, label=f"{label} ({mask.sum()})")
    ax[2].set_xlabel("payload unknown to the controller [kg]")
    ax[2].set_ylabel("operator effort, RMS [N*m]")
    ax[2].legend(fontsize=8)
    ax[2].set_title(f"friction spread up to {spread.max():.2f}")
    fig.suptitle(f"drag-release, full mode: {len(res)} runs ({how})")
    fig.text(0.99, 0.01, STAMP, ha="right", va="bottom", fontsize=7, color="gray")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    path = out / "monte_carlo.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=1000, help="runs (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the draws")
    p.add_argument("--scheduler", help="a Dask scheduler's address (default: a LocalCluster here)")
    p.add_argument("--workers", type=int, help="the LocalCluster's worker processes (default: one per core)")
    p.add_argument("--ray", action="store_true", help="Ray's multiprocessing Pool instead of Dask")
    p.add_argument("--ray-address", help="with --ray: a Ray cluster's address (default: start one here)")
    p.add_argument("--local", action="store_true", help="no cluster: zfd.sweep's in-process threads")
    p.add_argument("--out", type=Path, default=Path("."), help="folder of the figure")
    args = p.parse_args()
    if args.runs < 1:
        p.error("--runs must be >= 1")
    cfgs = configs(args.runs, args.seed)
    t0 = time.perf_counter()
    res, wall, how = run(cfgs, args)
    total = time.perf_counter() - t0
    print(
        f"{len(res)} runs in {wall:.1f} s: {len(res) / wall:.1f} runs/s ({how}; {total:.1f} s with its start-up)",
        file=sys.stderr,
    )
    args.out.mkdir(parents=True, exist_ok=True)
    path = plot(cfgs, res, args.out, how)
    print(path.name if args.out == Path(".") else path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
