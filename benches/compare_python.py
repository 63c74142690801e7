"""Speed (and agreement) of zfd's Python bindings against Pinocchio (PyPI
`pin`) and the Robotics Toolbox (`roboticstoolbox-python`), on the same
paper-arm states, when they are installed (each is skipped cleanly if not).

    python benches/compare_python.py [--n 100000] [--repeat 7] [--markdown]

Measures: batch RNEA of N states (one call), and one single-state `rnea`
call all in (Python call, argument conversion, result array). Budgets:
batch <= 300 ns a state (30 ms for 100 000), single <= 0.5 us. Values must
agree with zfd's to 1e-9 (scaled) for a library to be listed as agreeing.
Prints a markdown table with the date and the machine.
"""

import argparse
import datetime
import os
import platform
import sys
import timeit
from pathlib import Path

import numpy as np

import zfd

REPO = Path(__file__).resolve().parents[1]
URDF = REPO / "tests" / "data" / "paper-arm.urdf"


def best(f, number, repeat):
    return min(timeit.repeat(f, number=number, repeat=repeat)) / number


def cpu_name():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def agree(a, b):
    return float((np.abs(a - b) / np.maximum(1.0, np.abs(b))).max())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()

    robot = zfd.Robot.paper_arm()
    rng = np.random.default_rng(1001)
    lim = robot.position_limits
    q = rng.uniform(lim[:, 0], lim[:, 1], (a.n, 6))
    qd = rng.uniform(-2, 2, (a.n, 6))
    qdd = rng.uniform(-2, 2, (a.n, 6))
    q1, qd1, qdd1 = q[0].copy(), qd[0].copy(), qdd[0].copy()
    ref = robot.rnea(q, qd, qdd)
    out = np.empty_like(ref)

    rows = []  # (library, what, time per state [ns], total, agreement)
    f = robot.rnea
    t_batch = best(lambda: f(q, qd, qdd), 1, a.repeat)
    rows.append(("zfd", f"batch rnea, {a.n} states", t_batch / a.n * 1e9, t_batch, "-"))
    t_out = best(lambda: f(q, qd, qdd, out=out), 1, a.repeat)
    rows.append(("zfd", f"batch rnea, {a.n} states, out=", t_out / a.n * 1e9, t_out, "-"))
    n1 = 200_000
    t_single = best(lambda: f(q1, qd1, qdd1), n1, a.repeat)
    rows.append(("zfd", "single-state rnea call", t_single * 1e9, t_single, "-"))
    m = min(a.n, 10_000)
    t_loop = best(lambda: [f(q[k], qd[k], qdd[k]) for k in range(m)], 1, a.repeat) / m
    rows.append(("zfd", "rnea in a Python loop (indexing included)", t_loop * 1e9, t_loop, "-"))

    notes = []
    try:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(str(URDF))
        model.gravity.linear = np.array(robot.gravity)
        data = model.createData()
        pin_rnea = pin.rnea
        tau = np.array([pin_rnea(model, data, q[k], qd[k], qdd[k]) for k in range(a.n)])
        err = agree(tau, ref)
        t = best(lambda: [pin_rnea(model, data, q[k], qd[k], qdd[k]) for k in range(a.n)], 1, max(1, a.repeat // 2))
        rows.append((f"pinocchio {pin.__version__}", f"rnea over {a.n} states (Python loop)", t / a.n * 1e9, t, f"{err:.1e}"))
        t1 = best(lambda: pin_rnea(model, data, q1, qd1, qdd1), n1, a.repeat)
        rows.append((f"pinocchio {pin.__version__}", "single-state rnea call", t1 * 1e9, t1, f"{err:.1e}"))
        if err > 1e-9:
            notes.append(f"pinocchio disagrees with zfd: {err:.2e}")
    except ImportError:
        notes.append("pinocchio (PyPI `pin`) not installed: skipped")
    try:
        import roboticstoolbox as rtb

        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rbt = rtb.Robot.URDF(str(URDF))
        rbt.gravity = np.array(robot.gravity)
        # rigid bodies only: the toolbox reads the URDF's <dynamics> as joint
        # friction and adds it in rne; zfd's rnea (and Pinocchio's) has none
        for link in rbt.links:
            link.B = 0.0
            link.Tc = np.zeros(2)
            link.Jm = 0.0
        m = min(a.n, 2000)
        tau = rbt.rne(q[:m], qd[:m], qdd[:m])
        err = agree(np.asarray(tau), ref[:m])
        t = best(lambda: rbt.rne(q[:m], qd[:m], qdd[:m]), 1, 3)
        rows.append((f"roboticstoolbox {rtb.__version__}", f"rne over {m} states", t / m * 1e9, t, f"{err:.1e}"))
        t1 = best(lambda: rbt.rne(q1, qd1, qdd1), 2000, 3)
        rows.append((f"roboticstoolbox {rtb.__version__}", "single-state rne call", t1 * 1e9, t1, f"{err:.1e}"))
        if err > 1e-9:
            notes.append(f"roboticstoolbox disagrees with zfd: {err:.2e}")
    except ImportError:
        notes.append("roboticstoolbox-python not installed: skipped")
    except Exception as e:  # a broken install must not hide zfd's figures
        notes.append(f"roboticstoolbox failed: {type(e).__name__}: {e}")

    now = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"zfd {zfd.__version__} Python bindings, {now}, {cpu_name()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, load {load:.1f}")
    print()
    print("| library | what | per state | total | max scaled diff vs zfd |")
    print("| --- | --- | ---: | ---: | ---: |")
    for lib, what, ns, total, err in rows:
        per = f"{ns:.0f} ns" if ns < 10_000 else f"{ns / 1000:.1f} us"
        tot = f"{total * 1e3:.1f} ms" if total >= 1e-3 else f"{total * 1e6:.2f} us"
        print(f"| {lib} | {what} | {per} | {tot} | {err} |")
    print()
    budget = [
        ("batch rnea <= 300 ns a state", t_batch / a.n <= 300e-9),
        ("single rnea <= 0.5 us", t_single <= 0.5e-6),
    ]
    for what, ok in budget:
        print(f"- {what}: {'met' if ok else 'NOT met'}")
    for n in notes:
        print(f"- {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
