"""The paper's section-4 calibration: sweep the Coulomb and viscous
compensation gains on a drag-and-release and map the operator's effort.

Too little compensation and the arm is heavy to drag; too much and it runs
away after release (the runaway detector fires: cells marked with an X).

    python examples/calibration_sweep.py [--out DIR] [--mode gravity-friction] [--n 5] [--lo 0.5] [--hi 1.5]

Writes DIR/calibration_sweep.png (default: the current directory). The
README's figure is docs/calibration_sweep.png: maintainers regenerate it with
`python tools/figures.py`. The runs release the GIL, so they go two at a time.
"""

import argparse
import datetime
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import zfd  # noqa: E402


def stamp(fig) -> None:
    """The command, zfd's version and the date (UTC), bottom right: the
    README's figures say what produced them."""
    cmd = " ".join(["python", f"examples/{Path(__file__).name}", *sys.argv[1:]])
    day = datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    fig.text(0.995, 0.004, f"{cmd}  |  zfd {zfd.__version__}  |  {day}", ha="right", va="bottom", fontsize=6, color="0.45")


def main() -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="output folder (default: the current directory)")
    ap.add_argument("--mode", default="gravity-friction")
    ap.add_argument("--n", type=int, default=5, help="grid points per gain")
    ap.add_argument("--lo", type=float, default=0.5)
    ap.add_argument("--hi", type=float, default=1.5)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)

    kc = np.linspace(a.lo, a.hi, a.n)  # Coulomb gains (columns)
    kv = np.linspace(a.lo, a.hi, a.n)  # viscous gains (rows)
    cells = [(i, j) for i in range(a.n) for j in range(a.n)]

    def run(cell):
        i, j = cell
        tr = zfd.simulate(
            "drag-release", mode=a.mode, seed=a.seed, coulomb_gain=kc[j], viscous_gain=kv[i], decimate=1000
        )
        return cell, tr.summary

    effort = np.zeros((a.n, a.n))
    runaway = np.zeros((a.n, a.n), dtype=bool)
    drift = np.zeros((a.n, a.n))
    with ThreadPoolExecutor(max_workers=2) as pool:
        for (i, j), s in pool.map(run, cells):
            effort[i, j] = s["effort_rms"]
            runaway[i, j] = s["runaway"]
            drift[i, j] = s["drift_displacement"]

    fig, ax = plt.subplots(figsize=(6.5, 5.2), dpi=120)
    step = (a.hi - a.lo) / max(a.n - 1, 1)
    extent = (a.lo - step / 2, a.hi + step / 2, a.lo - step / 2, a.hi + step / 2)
    im = ax.imshow(effort, origin="lower", extent=extent, cmap="viridis", aspect="auto")
    fig.colorbar(im, ax=ax, label="operator effort, rms [N*m]")
    for i in range(a.n):
        for j in range(a.n):
            ax.text(kc[j], kv[i], f"{effort[i, j]:.2f}", ha="center", va="center", fontsize=7, color="w")
            if runaway[i, j]:
                ax.plot(kc[j], kv[i], marker="x", ms=22, mew=2.5, color="red")
    ax.plot([], [], "x", color="red", ms=10, mew=2, label="runaway detected after release")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_xlabel("Coulomb compensation gain kc")
    ax.set_ylabel("viscous compensation gain kv")
    ax.set_xticks(kc)
    ax.set_yticks(kv)
    ax.set_title(f"drag-release, {a.mode} mode: operator effort over the gains")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    stamp(fig)
    path = a.out / "calibration_sweep.png"
    fig.savefig(path)
    print(path)
    print("runaway cells (kv, kc):", [(float(kv[i]), float(kc[j])) for i, j in zip(*np.nonzero(runaway))])
    return path


if __name__ == "__main__":
    main()
