#!/usr/bin/env python3
"""Checks that two `zfd` binaries give the same results: a refactoring's
"no behaviour change" check (issue 15).

    .venv/bin/python tools/same_output.py OLD_ZFD NEW_ZFD [--quick] [--new-key K] [--new-field F]

For each run of a matrix (the paper arm in every scenario and mode, the UR10
with its drives file, the Panda with locked fingers and auto drives, a
mismatched model), both binaries are run with the same seed, `--json` and
`--out`. Compared:

- the `--json` summaries, key for key, floats bit for bit, except `wall_time_s` and `realtime_factor`, which are wall
  clock;
- the MCAP logs, read with the independent `mcap` reader: every schema,
  channel and message (topic, log and publish time, sequence, data bytes)
  equal, every metadata record equal except the same two wall-clock keys
  inside `zfd.summary`'s JSON (the files' bytes differ only there and in
  what that changes: chunk and summary offsets, CRCs).

Exits 0 when everything is equal, 1 with the first difference of each run
otherwise. Needs the `mcap` package (tools/requirements-dev.txt).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader

WALL_KEYS = ("wall_time_s", "realtime_factor")
REPO = Path(__file__).resolve().parents[1]

PANDA = [
    "--robot", "tests/data/panda.urdf", "--drives", "auto",
    "--lock", "panda_finger_joint1=0,panda_finger_joint2=0",
]
UR10 = ["--robot", "tests/data/ur10_robot.urdf", "--drives", "tests/data/ur10.drives.json"]
SCENARIOS = ["drag-j2", "hold", "drag-release", "cartesian-drag", "teach-replay",
             "friction-sweep", "excitation"]


def matrix(quick: bool) -> list[list[str]]:
    runs: list[list[str]] = []
    modes = ["full"] if quick else ["full", "gravity-friction", "gravity"]
    for s in SCENARIOS:
        for m in modes:
            runs.append(["--scenario", s, "--mode", m, "--duration", "1.5"])
    for s in ["drag-j2", "hold", "drag-release"]:
        runs.append(UR10 + ["--scenario", s, "--duration", "1.5"])
        runs.append(PANDA + ["--scenario", s, "--duration", "1.5"])
    runs.append(["--scenario", "drag-release", "--mass-scale", "1.2", "--friction-spread",
                 "0.3", "--seed", "7", "--duration", "3"])
    runs.append(["--scenario", "drag-j2", "--ideal-sensors", "--substeps", "3",
                 "--decimate", "7", "--duration", "1"])
    return runs


# keys NEW may have that OLD lacks (--new-key), in the summary and in the
# log's `zfd.run` options: a step that adds a field changes nothing else
NEW_KEYS: set[str] = set()
# fields of the log's JSON messages NEW writes and OLD lacks (--new-field):
# dropped from both sides' messages and schemas before they are compared
NEW_FIELDS: set[str] = set()


def without_new_fields(data: bytes, schema: bool) -> bytes:
    if not NEW_FIELDS:
        return data
    d = json.loads(data)
    if schema:
        for f in NEW_FIELDS:
            d.get("properties", {}).pop(f, None)
            if f in d.get("required", []):
                d["required"].remove(f)
    else:
        for f in NEW_FIELDS:
            d.pop(f, None)
    return json.dumps(d, sort_keys=True).encode()


def summary(text: str) -> dict:
    d = json.loads(text)
    for k in WALL_KEYS:
        d.pop(k, None)
    for k in NEW_KEYS:
        d.pop(k, None)
    return d


def options(text: str) -> dict:
    d = json.loads(text)
    for k in NEW_KEYS:
        d.pop(k, None)
    return d


def log_content(path: Path) -> dict:
    out: dict = {"schemas": {}, "channels": {}, "messages": [], "metadata": {}}
    with path.open("rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None:
                data = schema.data
                if schema.encoding == "jsonschema":
                    data = without_new_fields(data, True)
                out["schemas"][schema.id] = (schema.name, schema.encoding, data)
            out["channels"][channel.id] = (channel.topic, channel.message_encoding,
                                           channel.schema_id, dict(channel.metadata))
            data = message.data
            if channel.message_encoding == "json":
                data = without_new_fields(data, False)
            out["messages"].append((channel.id, message.sequence, message.log_time,
                                    message.publish_time, data))
        for m in reader.iter_metadata():
            md = dict(m.metadata)
            if m.name == "zfd.summary" and "json" in md:
                md["json"] = summary(md["json"])
            if m.name == "zfd.run" and "options_json" in md:
                md["options_json"] = options(md["options_json"])
            out["metadata"][m.name] = md
    return out


def first_difference(a: dict, b: dict) -> str | None:
    for key in ("schemas", "channels", "metadata"):
        if a[key] != b[key]:
            return f"{key} differ"
    if len(a["messages"]) != len(b["messages"]):
        return f"{len(a['messages'])} messages against {len(b['messages'])}"
    for i, (x, y) in enumerate(zip(a["messages"], b["messages"])):
        if x != y:
            return f"message {i} differs (channel {x[0]}, log time {x[2]} ns)"
    return None


def run(zfd: str, args: list[str], out: Path) -> str:
    # a fixed log start where the binary has one (its logs' times are real times)
    helps = subprocess.run([zfd, "simulate", "--help"], capture_output=True, text=True).stdout
    start = ["--log-start", "2026-01-01T00:00:00Z"] if "--log-start" in helps else []
    r = subprocess.run([zfd, "simulate", *args, *start, "--json", "--out", str(out)], cwd=REPO,
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise SystemExit(f"{zfd} simulate {' '.join(args)} failed: {r.stderr.strip()}")
    return r.stdout


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("old", help="the baseline zfd binary")
    p.add_argument("new", help="the zfd binary under test")
    p.add_argument("--quick", action="store_true", help="full mode only")
    p.add_argument("--new-key", action="append", default=[], metavar="KEY",
                   help="a key only NEW writes (in the summary and the run's options): "
                        "ignored; repeat for several")
    p.add_argument("--new-field", action="append", default=[], metavar="FIELD",
                   help="a field of the log's JSON messages only NEW writes: dropped from "
                        "both sides' messages and schemas; repeat for several")
    a = p.parse_args()
    NEW_KEYS.update(a.new_key)
    NEW_FIELDS.update(a.new_field)
    failures = 0
    runs = matrix(a.quick)
    with tempfile.TemporaryDirectory() as tmp:
        for k, args in enumerate(runs):
            la, lb = Path(tmp, f"old{k}.mcap"), Path(tmp, f"new{k}.mcap")
            sa, sb = summary(run(a.old, args, la)), summary(run(a.new, args, lb))
            diff = None
            if sa != sb:
                keys = sorted(k for k in sa.keys() | sb.keys() if sa.get(k) != sb.get(k))
                diff = f"summary differs in {keys}"
            else:
                diff = first_difference(log_content(la), log_content(lb))
            print(f"{'same' if diff is None else 'DIFF'}  {' '.join(args)}"
                  + ("" if diff is None else f": {diff}"))
            failures += diff is not None
            la.unlink()
            lb.unlink()
    print(f"{len(runs) - failures} of {len(runs)} runs the same")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
