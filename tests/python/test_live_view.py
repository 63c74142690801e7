"""The live view (`zfd simulate --live`) seen by an independent client: the
`websockets` package speaking the Foxglove WebSocket protocol
(subprotocol foxglove.websocket.v1) as Foxglove does.

Each test starts a run with `--live 127.0.0.1:0` (a free port, read from
the run's stderr line) and `--live-wait` (the run starts once the client is
connected), connects, reads `serverInfo` and `advertise`, subscribes to
`/joint_states`, decodes the `messageData` frames it gets, and sees the
server close the connection (code 1000) when the run ends.

Needs: websockets (PyPI) and pytest.
The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import base64
import json
import os
import re
import struct
import subprocess
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosedOK, InvalidStatus
from websockets.sync.client import connect

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
SUBPROTOCOL = "foxglove.websocket.v1"
TOPICS = {
    "/joint_states",
    "/joint_estimate",
    "/compensator",
    "/motors",
    "/operator",
    "/tf",
    "/robot_description",
}
PAPER_ARM_JOINTS = [f"joint{i}" for i in range(1, 7)]
UR10_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
TIMEOUT = 60


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    exe = Path(b) if b else REPO / "target" / "release" / "zfd"
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release)")
    return exe


def start(*args: str) -> tuple[subprocess.Popen, str]:
    """Starts `zfd simulate --live 127.0.0.1:0 --live-wait 60 ARGS`; the
    process and its ws:// URL, from its stderr line."""
    proc = subprocess.Popen(
        [str(zfd_bin()), "simulate", "--live", "127.0.0.1:0", "--live-wait", str(TIMEOUT), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    for line in proc.stderr:
        m = re.fullmatch(r"zfd: live view on (ws://\S+) \(Foxglove: Open connection\)\n", line)
        if m:
            return proc, m.group(1)
    proc.kill()
    pytest.fail(f"no live view line on stderr (exit {proc.wait()})")


def decode_joint_states(payload: bytes, channel: dict) -> dict:
    """A /joint_states message of the advertised `channel` as a dict with
    `timestamp` {sec, nsec} and per joint `name`, `position`, `velocity`,
    `effort` (lists): foxglove.JointStates decoded with the FileDescriptorSet
    the channel advertises (the `protobuf` package, independent of zfd)."""
    if channel["encoding"] == "protobuf":
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for f in fds.file:
            pool.Add(f)
        desc = pool.FindMessageTypeByName(channel["schemaName"])
        msg = message_factory.GetMessageClass(desc).FromString(payload)
        return {
            "timestamp": {"sec": msg.timestamp.seconds, "nsec": msg.timestamp.nanos},
            "name": [j.name for j in msg.joints],
            "position": [j.position for j in msg.joints],
            "velocity": [j.velocity for j in msg.joints],
            "effort": [j.effort for j in msg.joints],
        }
    raise NotImplementedError(f"/joint_states in {channel['encoding']}")


def message_data(frame: bytes) -> tuple[int, int, bytes]:
    """A binary messageData frame: (subscription id, log time in ns, payload)."""
    assert frame[0] == 0x01, f"opcode {frame[0]}"
    sub, log_time = struct.unpack_from("<IQ", frame, 1)
    return sub, log_time, frame[13:]


def watch(url: str, joints: list[str], want: int = 20) -> dict:
    """Connects, checks the advertised channels, subscribes to
    /joint_states and reads `want` messages of it, then reads until the
    server closes. What it saw."""
    with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=TIMEOUT, max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(ws.recv(timeout=TIMEOUT))
        assert info["op"] == "serverInfo"
        assert info["name"].startswith("zfd")
        adv = json.loads(ws.recv(timeout=TIMEOUT))
        assert adv["op"] == "advertise"
        by_topic = {c["topic"]: c for c in adv["channels"]}
        assert set(by_topic) == TOPICS
        assert len({c["id"] for c in adv["channels"]}) == len(TOPICS)
        js = by_topic["/joint_states"]
        assert js["encoding"] == "protobuf"
        assert js["schemaEncoding"] == "protobuf"
        assert js["schemaName"] == "foxglove.JointStates"
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": js["id"]}]}))
        msgs = []
        while len(msgs) < want:
            frame = ws.recv(timeout=TIMEOUT)
            assert isinstance(frame, bytes), f"a text message after subscribing: {frame[:200]}"
            sub, log_time, payload = message_data(frame)
            assert sub == 7
            msgs.append((log_time, decode_joint_states(payload, js)))
        more = 0
        with pytest.raises(ConnectionClosedOK) as closed:
            while True:
                ws.recv(timeout=TIMEOUT)
                more += 1
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1000
    for log_time, m in msgs:
        assert m["name"] == joints
        for k in ("position", "velocity", "effort"):
            assert len(m[k]) == len(joints)
            assert all(isinstance(x, float) for x in m[k])
        assert log_time == m["timestamp"]["sec"] * 1_000_000_000 + m["timestamp"]["nsec"]
    times = [t for t, _ in msgs]
    assert times == sorted(times) and len(set(times)) == len(times)
    return {"messages": msgs, "more": more}


def finish(proc: subprocess.Popen) -> str:
    out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    return out


def test_the_paper_arm_live_with_a_log_file(tmp_path):
    log = tmp_path / "run.mcap"
    proc, url = start("--scenario", "drag-j2", "--duration", "1", "--realtime", "--out", str(log))
    try:
        # a client that does not speak the protocol is refused (and does
        # not count as the client --live-wait waits for)
        with pytest.raises(InvalidStatus) as refused:
            connect(url, open_timeout=TIMEOUT)
        assert refused.value.response.status_code == 400
        seen = watch(url, PAPER_ARM_JOINTS)
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    out = finish(proc)
    # a 1 s real-time run at 10 kHz: the client sees most of its 10 000 ticks
    assert len(seen["messages"]) + seen["more"] > 1000
    assert re.search(r"live view +1 clients, \d+ messages sent, \d+ lost", out)
    assert log.exists() and not Path(str(log) + ".partial").exists()


def test_a_ur10_live_without_a_log_file():
    urdf = DATA / "ur10_robot.urdf"
    drives = DATA / "ur10.drives.json"
    proc, url = start(
        "--robot", str(urdf), "--drives", str(drives), "--scenario", "hold", "--duration", "0.5",
        "--realtime", "--json",
    )
    try:
        watch(url, UR10_JOINTS)
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    out = finish(proc)
    assert json.loads(out)["ticks"] == 5000
