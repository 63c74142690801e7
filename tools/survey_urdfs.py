#!/usr/bin/env python3
"""Try every URDF under a folder with the zfd CLI and with Pinocchio.

Usage (from the repository root, after ``cargo build --release --bin zfd``)::

    python3 tools/survey_urdfs.py FOLDER [--zfd PATH] [--python PY] [--json OUT]

    # the baseline of issue 14: the 69 URDFs of example-robot-data 6.0.0
    /tmp/pinenv/bin/python tools/survey_urdfs.py \\
        /tmp/pinenv/lib/python3.11/site-packages/cmeel.prefix/share/example-robot-data/robots

For each ``*.urdf`` (recursively, sorted) it runs ``zfd model show --robot
FILE`` and ``pinocchio.buildModelFromUrdf(FILE)``, each in its own process
with a time limit (so that a crash or a hang of either is a row of the
table, not the end of the survey), and prints one row per file: whether each
loads (zfd: the joint count; Pinocchio: nq / nv) or refuses it, with the
first line of the reason. Then the counts, and zfd's refusals grouped by
reason (names and numbers replaced by placeholders), most frequent first.

``--zfd`` is the CLI to run (default: ``$ZFD_BIN``, else
``target/release/zfd``, else ``zfd`` on PATH). ``--python`` is the
interpreter that has Pinocchio (default: this one); without Pinocchio the
Pinocchio column says so. ``--json OUT`` also writes the rows as JSON.
Exit code 0 whatever the rows say (it is a survey, not a test); 2 on bad
arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

TIMEOUT_S = 30.0

PIN_PROBE = r"""
import sys
try:
    import pinocchio as pin
except ImportError as e:
    print("NOPIN " + str(e)); sys.exit(0)
try:
    m = pin.buildModelFromUrdf(sys.argv[1])
except Exception as e:
    print("REFUSED " + (str(e).strip().splitlines() or [type(e).__name__])[0]); sys.exit(0)
print("OK %d %d" % (m.nq, m.nv))
"""


def default_zfd() -> str:
    if os.environ.get("ZFD_BIN"):
        return os.environ["ZFD_BIN"]
    local = Path(__file__).resolve().parent.parent / "target" / "release" / "zfd"
    if local.exists():
        return str(local)
    return shutil.which("zfd") or "zfd"


def first_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[0] if lines else ""


def try_zfd(zfd: str, urdf: Path) -> tuple[bool, str]:
    """(loads, joints or the first line of the reason)."""
    try:
        p = subprocess.run(
            [zfd, "model", "show", "--robot", str(urdf)],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return False, f"timed out after {TIMEOUT_S:.0f} s"
    if p.returncode == 0:
        m = re.search(r": (\d+) joints", first_line(p.stdout))
        return True, f"{m.group(1)} joints" if m else first_line(p.stdout)
    reason = first_line(p.stderr) or f"exit code {p.returncode}, no message"
    if p.returncode < 0:
        reason = f"killed by signal {-p.returncode}; " + reason
    # drop the "zfd: error: --robot PATH: " prefix: the row names the file
    reason = re.sub(r"^zfd: error: --robot \S+?: ", "", reason)
    return False, reason.removeprefix("zfd: error: ")


def try_pinocchio(python: str, urdf: Path) -> tuple[bool | None, str]:
    """(loads, nq/nv or the reason); None when Pinocchio is not there."""
    try:
        p = subprocess.run(
            [python, "-c", PIN_PROBE, str(urdf)],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return False, f"timed out after {TIMEOUT_S:.0f} s"
    out = first_line(p.stdout)
    if out.startswith("OK "):
        nq, nv = out.split()[1:3]
        return True, f"nq {nq}, nv {nv}"
    if out.startswith("NOPIN"):
        return None, "no pinocchio in " + python
    if out.startswith("REFUSED "):
        return False, out[len("REFUSED ") :]
    return False, f"exit code {p.returncode}: " + (first_line(p.stderr) or "no message")


def pattern(reason: str) -> str:
    """A refusal with its names and numbers replaced, for grouping (numbers
    keep their sign class: 0, <x> positive, <-x> negative)."""
    s = re.sub(r"\b(link|joint|element|material|frame) [\w./-]+:", r"\1 <name>:", reason)
    s = re.sub(r"\b(of) [\w./-]+ =", r"\1 <name> =", s)
    s = re.sub(r"[\"'`][^\"'`]*[\"'`]", "<name>", s)
    return re.sub(r"(?<![\w^.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", _number, s)


def _number(m: re.Match) -> str:
    """Zero stays 0 and a negative number is <-x>: both tell refusals apart
    (a zero moment from a negative one, no joints from too many)."""
    x = float(m.group(0))
    return "0" if x == 0 else "<-x>" if x < 0 else "<x>"


def main() -> int:
    ap = argparse.ArgumentParser(description="Try every URDF under a folder with zfd and Pinocchio.")
    ap.add_argument("folder", type=Path)
    ap.add_argument("--zfd", default=default_zfd(), help="the zfd CLI to run")
    ap.add_argument("--python", default=sys.executable, help="a Python that has pinocchio")
    ap.add_argument("--json", type=Path, help="also write the rows to this JSON file")
    args = ap.parse_args()
    if not args.folder.is_dir():
        print(f"survey_urdfs: error: {args.folder} is not a folder", file=sys.stderr)
        return 2
    files = sorted(args.folder.rglob("*.urdf"))
    if not files:
        print(f"survey_urdfs: error: no *.urdf under {args.folder}", file=sys.stderr)
        return 2
    rows = []
    for f in files:
        zok, zwhy = try_zfd(args.zfd, f)
        pok, pwhy = try_pinocchio(args.python, f)
        rows.append({"file": str(f.relative_to(args.folder)), "zfd_loads": zok, "zfd": zwhy, "pinocchio_loads": pok, "pinocchio": pwhy})
    width = max(len(r["file"]) for r in rows)
    print(f"{'file':<{width}}  {'zfd':<7} {'pinocchio':<9}  reason (zfd | pinocchio)")
    for r in rows:
        z = "loads" if r["zfd_loads"] else "REFUSED"
        p = {True: "loads", False: "REFUSED", None: "n/a"}[r["pinocchio_loads"]]
        print(f"{r['file']:<{width}}  {z:<7} {p:<9}  {r['zfd']} | {r['pinocchio']}")
    n = len(rows)
    zn = sum(r["zfd_loads"] for r in rows)
    pn = sum(r["pinocchio_loads"] is True for r in rows)
    both = sum(r["zfd_loads"] and r["pinocchio_loads"] is True for r in rows)
    only_pin = sum((not r["zfd_loads"]) and r["pinocchio_loads"] is True for r in rows)
    print(f"\n{n} URDFs: zfd loads {zn}, refuses {n - zn}; Pinocchio loads {pn}, refuses {n - pn}")
    print(f"both load {both}; Pinocchio loads but zfd refuses {only_pin}")
    groups = Counter(pattern(r["zfd"]) for r in rows if not r["zfd_loads"])
    if groups:
        print("\nzfd's refusals, grouped:")
        for pat, count in groups.most_common():
            example = next(r for r in rows if not r["zfd_loads"] and pattern(r["zfd"]) == pat)
            print(f"  {count:>3}  {pat}\n       e.g. {example['file']}: {example['zfd']}")
    prefused = [r for r in rows if r["pinocchio_loads"] is False]
    if prefused:
        print("\nPinocchio's refusals:")
        for r in prefused:
            print(f"  {r['file']}: {r['pinocchio']}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
