"""How the drag feels under the three compensation modes, with start-up
compensation off and on (scenario drag-j2: joint 2 dragged from 0 to 30
degrees): the start-up, RMS and peak effort of the operator's hand, and the
apparent inertia and damping it feels at joint 2 (the least-squares fit
tau_hand = m qdd + b qd + c over the drag, as `zfd feel` prints).

    python examples/feel.py [--out DIR] [--seed 0] [--robot ROBOT --drives DRIVES]
                            [--hand-inertia KG_M2]

Writes DIR/feel.png (default: the current directory). Gravity mode has no
start-up compensation (it compensates no friction), so its two bars match.
With --hand-inertia (the operator's own arm's inertia about the dragged
joint, e.g. 0.3 on the paper arm) every run carries it, and a fourth group
runs full mode at the paper's inertia gain, 1, which needs it to be stable
(docs/architecture.md, "The operator's inertia").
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

MODES = ("gravity", "gravity-friction", "full")


def stamp(fig) -> None:
    """The command, zfd's version and the date (UTC), bottom right."""
    cmd = " ".join(["python", f"examples/{Path(__file__).name}", *sys.argv[1:]])
    day = datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    fig.text(0.995, 0.004, f"{cmd}  |  zfd {zfd.__version__}  |  {day}", ha="right", va="bottom", fontsize=6, color="0.45")


def main() -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="output folder (default: the current directory)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", default=None, help="a .urdf or .json model (default: the paper arm)")
    ap.add_argument("--drives", default=None, help="drive data for --robot (a drives file or 'auto')")
    ap.add_argument("--hand-inertia", type=float, default=0.0,
                    help="the operator's arm's inertia about the dragged joint [kg*m^2] (default 0: a massless hand)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    extra = {}
    if a.robot:
        extra["robot"] = a.robot
        extra["drives"] = a.drives

    extra["hand_inertia"] = a.hand_inertia
    groups = list(MODES) + (["full, ki 1"] if a.hand_inertia > 0 else [])
    runs = {}
    for m in groups:
        mode, gain = ("full", {"inertia_gain": 1.0}) if m == "full, ki 1" else (m, {})
        for on in (False, True):
            s = zfd.simulate("drag-j2", mode=mode, seed=a.seed, decimate=1000, startup_comp=on, **gain, **extra).summary
            runs[(m, on)] = s
    dragged = next(j for j, v in enumerate(runs[(MODES[0], False)]["apparent_inertia"]) if v is not None)
    unit = runs[(MODES[0], False)]["effort_unit"]

    panels = [
        ("start-up effort", lambda s: s["startup_effort"], f"[{unit}]"),
        ("effort RMS", lambda s: s["effort_rms"], f"[{unit}]"),
        ("effort peak", lambda s: s["effort_peak"], f"[{unit}]"),
        (f"apparent inertia, joint {dragged + 1}", lambda s: s["apparent_inertia"][dragged], "[kg*m^2]"),
        (f"apparent damping, joint {dragged + 1}", lambda s: s["apparent_damping"][dragged], "[N*m*s/rad]"),
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(15, 3.8), dpi=120)
    x = np.arange(len(groups))
    w = 0.38
    for ax, (title, get, yunit) in zip(axes, panels):
        for k, on in enumerate((False, True)):
            vals = [get(runs[(m, on)]) for m in groups]
            vals = [np.nan if v is None else v for v in vals]
            bars = ax.bar(x + (k - 0.5) * w, vals, w, label="start-up comp " + ("on" if on else "off"),
                          color="tab:blue" if on else "0.6")
            for b, v in zip(bars, vals):
                if np.isfinite(v):
                    ax.annotate(f"{v:.2f}", (b.get_x() + b.get_width() / 2, v), ha="center",
                                va="bottom" if v >= 0 else "top", fontsize=6)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_xticks(x)
        ax.set_xticklabels(groups, fontsize=7)
        ax.set_title(f"{title} {yunit}", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    robot = a.robot or "paper arm"
    hand = f", operator's inertia {a.hand_inertia} kg*m^2" if a.hand_inertia > 0 else ""
    fig.suptitle(f"The feel of drag-j2 ({robot}, seed {a.seed}{hand}): the modes, start-up compensation off and on", fontsize=11)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    stamp(fig)
    path = a.out / "feel.png"
    fig.savefig(path)
    print(path)
    return path


if __name__ == "__main__":
    main()
