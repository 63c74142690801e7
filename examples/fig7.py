"""Redraws Fig. 7 of LIU et al. (2022): the compensation torques of joint 2
while an operator drags it from 0 to 30 degrees (scenario drag-j2, full
dynamics compensation).

Plots, for joint 2, the Coulomb and viscous friction compensation and the
dynamic compensation (gravity + inertial: H qdd + C qd + rotor) over time,
joint side [N*m], with the joint angle on a second axis.

    python examples/fig7.py [--out DIR] [--mode full] [--seed 0]

Writes DIR/fig7.png (default: the current directory). The README's
figure is docs/fig7.png: maintainers regenerate it with `python tools/figures.py`.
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


def main() -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="output folder (default: the current directory)")
    ap.add_argument("--mode", default="full")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)

    tr = zfd.simulate("drag-j2", mode=a.mode, seed=a.seed, decimate=10)
    j = 1  # joint 2
    t = tr.t
    terms = tr.terms
    coulomb = terms["coulomb"][:, j]
    viscous = terms["viscous"][:, j]
    dynamic = (terms["gravity"] + terms["inertial"] + terms["coriolis"] + terms["rotor"])[:, j]

    fig, (ax, axd) = plt.subplots(2, 1, figsize=(8, 6), dpi=120, sharex=True)
    ax.plot(t, coulomb, label="Coulomb friction compensation", color="tab:blue")
    ax.plot(t, viscous, label="viscous friction compensation", color="tab:orange")
    ax.set_ylabel("friction comp. [N*m]")
    ax.legend(loc="upper right", fontsize=8)
    axd.plot(t, dynamic, label="dynamic compensation (gravity + inertial)", color="tab:green")
    axd.set_ylabel("dynamic comp. [N*m]")
    axd.set_xlabel("time [s]")
    for x in (ax, axd):
        x.grid(True, alpha=0.3)
        x2 = x.twinx()
        x2.plot(t, np.degrees(tr.q[:, j]), color="0.5", ls="--", lw=1, label="joint 2 angle")
        x2.set_ylabel("joint 2 angle [deg]")
        x2.set_ylim(-3, 33)
    h1, l1 = axd.get_legend_handles_labels()
    h2, l2 = x2.get_legend_handles_labels()
    axd.legend(h1 + h2, l1 + l2, loc="center right", fontsize=8)
    s = tr.summary
    ax.set_title(
        f"Fig. 7: joint 2 dragged 0 -> 30 deg ({s['mode']} mode), operator effort rms {s['effort_rms']:.2f} N*m",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    stamp(fig)
    path = a.out / "fig7.png"
    fig.savefig(path)
    print(path)
    return path


if __name__ == "__main__":
    main()
