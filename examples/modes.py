"""The three compensation modes side by side on one drag (scenario
drag-j2: joint 2 dragged from 0 to 30 degrees): the torque the operator's
hand applies to joint 2 over time.

gravity: gravity only (the classical drag); gravity-friction: what the
paper says the maker ships; full: the paper's dynamics model (gravity,
friction, inertia, Coriolis, rotor).

    python examples/modes.py [--out DIR] [--seed 0]

Writes DIR/modes.png (default: the current directory). The README's
figure is docs/modes.png: maintainers regenerate it with `python tools/figures.py`.
"""

import argparse
import datetime
import sys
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


MODES = ("gravity", "gravity-friction", "full")


def main() -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="output folder (default: the current directory)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)

    traces = {m: zfd.simulate("drag-j2", mode=m, seed=a.seed, decimate=10) for m in MODES}
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), dpi=120, sharey=True)
    for ax, m in zip(axes, MODES):
        tr = traces[m]
        s = tr.summary
        ax.plot(tr.t, tr.tau_operator[:, 1], color="tab:red", lw=1)
        ax.set_title(f"{m}\neffort rms {s['effort_rms']:.2f} N*m, peak {s['effort_peak']:.2f} N*m", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        ax2 = ax.twinx()
        ax2.plot(tr.t, np.degrees(tr.q[:, 1]), color="0.5", ls="--", lw=1)
        ax2.set_ylim(-5, 40)
        if m == MODES[-1]:
            ax2.set_ylabel("joint 2 angle [deg] (dashed)")
        else:
            ax2.set_yticklabels([])
    axes[0].set_ylabel("operator torque on joint 2 [N*m]")
    fig.suptitle("Dragging joint 2 from 0 to 30 deg under the three compensation modes", fontsize=11)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    stamp(fig)
    path = a.out / "modes.png"
    fig.savefig(path)
    print(path)
    return path


if __name__ == "__main__":
    main()
