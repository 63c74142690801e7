"""Counts what a Foxglove WebSocket client receives of a live run.

    .venv/bin/python tools/live_view_count.py [SIMULATE OPTIONS...]

Starts `zfd simulate --live 127.0.0.1:0 --live-wait 10 OPTIONS` (the binary:
$ZFD_BIN, else target/release/zfd), connects with the `websockets` package
(subprotocol foxglove.websocket.v1), subscribes to every advertised channel,
counts the binary messageData frames until the server closes, and prints the
count and the run's own lines on deadlines, jitter and the live view. The
figures of docs/logs.md ("Live view") come from it, e.g.
`tools/live_view_count.py --realtime --duration 3`.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

from websockets.sync.client import connect

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    exe = os.environ.get("ZFD_BIN") or str(REPO / "target" / "release" / "zfd")
    p = subprocess.Popen(
        [exe, "simulate", "--live", "127.0.0.1:0", "--live-wait", "10", *sys.argv[1:]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    line = p.stderr.readline()
    m = re.search(r"ws://\S+", line)
    if not m:
        p.kill()
        print(line + p.stderr.read(), file=sys.stderr, end="")
        return 2
    frames = 0
    with connect(m.group(0), subprotocols=["foxglove.websocket.v1"], max_size=None) as ws:
        ws.recv()  # serverInfo
        adv = json.loads(ws.recv())
        subs = [{"id": i, "channelId": c["id"]} for i, c in enumerate(adv["channels"])]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        try:
            while True:
                if isinstance(ws.recv(timeout=20), bytes):
                    frames += 1
        except Exception:  # the server closed (or went quiet): done
            pass
    out, _ = p.communicate()
    print(f"received {frames} messages")
    for line in out.splitlines():
        if any(k in line for k in ("live view", "deadline", "wall time", "period jitter  ")):
            print(line)
    return p.returncode


if __name__ == "__main__":
    sys.exit(main())
