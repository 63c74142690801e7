"""Regenerates the README's figures (docs/*.png) from the examples: the
maintainers' command, run after a change to the code a figure shows.

    python tools/figures.py [--out DIR]

Runs examples/fig7.py, examples/calibration_sweep.py and examples/modes.py
with ``--out docs`` (or DIR), each stamping its command, zfd's version and
the date into the figure. Needs the package and the examples' extra
installed (``pip install .[examples]``). Users who only want to see a figure
run an example without ``--out``: it writes into the current directory.
"""

import argparse
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = ("fig7.py", "calibration_sweep.py", "modes.py")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs", help="output folder, relative to the repository (default docs)")
    a = ap.parse_args()
    for script in EXAMPLES:
        cmd = [sys.executable, f"examples/{script}", "--out", a.out]
        print("+", " ".join(["python", *cmd[1:]]), flush=True)
        r = subprocess.run(cmd, cwd=REPO)
        if r.returncode != 0:
            print(f"figures: error: examples/{script} failed (exit {r.returncode})", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
