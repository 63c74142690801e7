#!/usr/bin/env python3
"""Which URDFs of a folder zfd loads, next to Pinocchio.

For every *.urdf under ROOT: `zfd model show --robot FILE` (the first
line of its error, or its warnings) and, when pinocchio is importable,
`pinocchio.buildModelFromUrdf(FILE)`. Prints one line per file and the
counts. Not a test: it needs a pinocchio install and example-robot-data
(e.g. `pip install pin example-robot-data`), which the project does not.

    python tools/urdf_survey.py --zfd target/release/zfd ROOT
"""

import argparse
import glob
import os
import subprocess
import sys


def zfd_load(zfd, path):
    p = subprocess.run([zfd, "model", "show", "--robot", path],
                       capture_output=True, text=True, timeout=60)
    err = [l for l in p.stderr.splitlines() if l.startswith("zfd: error")]
    warns = [l for l in p.stderr.splitlines() if l.startswith("zfd: warning")]
    if p.returncode != 0:
        return False, (err[0] if err else p.stderr.strip()[:200]), warns
    dof = p.stdout.split(":")[1].split("joints")[0].strip() if ":" in p.stdout else "?"
    return True, f"{dof} joints", warns


def pin_load(path):
    try:
        import pinocchio
    except ImportError:
        return None, "pinocchio not installed"
    try:
        m = pinocchio.buildModelFromUrdf(path)
        return True, f"nq {m.nq}"
    except Exception as e:  # noqa: BLE001 - any refusal counts
        return False, str(e).splitlines()[0][:150]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--zfd", default="target/release/zfd")
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.root, "**", "*.urdf"), recursive=True))
    nz = npin = 0
    for f in files:
        okz, whyz, warns = zfd_load(a.zfd, f)
        okp, whyp = pin_load(f)
        nz += okz
        npin += bool(okp)
        name = os.path.relpath(f, a.root)
        print(f"{'ok ' if okz else 'NO '} {'ok ' if okp else 'NO '} {name}: zfd {whyz}; "
              f"pinocchio {whyp}; {len(warns)} warnings")
        for w in warns[:3]:
            print(f"        {w[:200]}")
    print(f"{len(files)} URDFs: zfd loads {nz}, pinocchio loads {npin}")


if __name__ == "__main__":
    sys.exit(main())
