"""Reads a log written by `zfd simulate` with the independent `mcap` package.

Needs: mcap (PyPI, with zstandard for the zstd chunks) and pytest.
The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]
DURATION = 0.2
DECIMATE = 10
RATE_HZ = 10_000
PER_TICK = ["/joint_states", "/joint_estimate", "/compensator", "/motors", "/operator"]
SCHEMAS = {
    "/joint_states": "zfd.JointStates",
    "/joint_estimate": "zfd.JointEstimate",
    "/compensator": "zfd.Compensator",
    "/motors": "zfd.Motors",
    "/operator": "zfd.Operator",
    "/tf": "foxglove.FrameTransform",
    "/robot_description": "zfd.RobotDescription",
}


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    return Path(b) if b else REPO / "target" / "release" / "zfd"


@pytest.fixture(scope="module")
def log_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mcap") / "run.mcap"
    exe = zfd_bin()
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release)")
    subprocess.run(
        [
            str(exe),
            "simulate",
            "--scenario",
            "hold",
            "--duration",
            str(DURATION),
            "--decimate",
            str(DECIMATE),
            "--out",
            str(out),
        ],
        check=True,
        timeout=300,
    )
    assert out.exists()
    assert not Path(str(out) + ".partial").exists()
    return out


@pytest.fixture(scope="module")
def contents(log_file):
    with open(log_file, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [
            (channel.topic, schema.name if schema else None, message)
            for schema, channel, message in reader.iter_messages()
        ]
        attachments = list(reader.iter_attachments())
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, attachments, metadata


def test_channels_and_schemas(contents):
    summary, _, _, _ = contents
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(SCHEMAS)
    for topic, ch in topics.items():
        assert ch.message_encoding == "json", topic
        schema = summary.schemas[ch.schema_id]
        assert schema.name == SCHEMAS[topic], topic
        assert schema.encoding == "jsonschema", topic
        js = json.loads(schema.data)
        assert js["type"] == "object"
        assert "properties" in js


def test_message_counts(contents):
    summary, messages, _, _ = contents
    ticks = round(DURATION * RATE_HZ)
    expected = math.ceil(ticks / DECIMATE)
    counts = {}
    for topic, _, _ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    for topic in PER_TICK:
        assert counts.get(topic) == expected, (topic, counts)
    assert counts["/robot_description"] == 1
    # /tf: a whole number of link frames per logged tick.
    assert counts["/tf"] > 0 and counts["/tf"] % expected == 0
    # The statistics record agrees with what was read.
    by_id = {c.id: c.topic for c in summary.channels.values()}
    stats = {by_id[k]: v for k, v in summary.statistics.channel_message_counts.items()}
    assert stats == counts


def test_every_message_is_json(contents):
    _, messages, _, _ = contents
    names = None
    for topic, _, m in messages:
        v = json.loads(m.data)  # raises on invalid JSON (NaN would be invalid)
        assert m.log_time == m.publish_time
        if topic == "/robot_description":
            assert v["data"].lstrip().startswith("<?xml")
            continue
        ts = v["timestamp"]
        assert ts["sec"] * 1_000_000_000 + ts["nsec"] == m.log_time
        if topic == "/joint_states":
            names = names or v["name"]
            assert v["name"] == names
            for k in ("position", "velocity", "effort"):
                assert len(v[k]) == len(names)
        elif topic == "/tf":
            q = v["rotation"]
            norm = math.sqrt(sum(q[k] ** 2 for k in "xyzw"))
            assert abs(norm - 1.0) < 1e-5
            assert set(v["translation"]) == {"x", "y", "z"}
            assert v["parent_frame_id"] and v["child_frame_id"]


def test_log_times_in_order(contents):
    _, messages, _, _ = contents
    times = [m.log_time for t, _, m in messages if t == "/joint_states"]
    assert times == sorted(times)
    step = round(DECIMATE / RATE_HZ * 1e9)
    assert all(b - a == step for a, b in zip(times, times[1:]))


def test_attachment_and_metadata(contents):
    _, _, attachments, metadata = contents
    urdf = [a for a in attachments if a.name == "robot.urdf"]
    assert len(urdf) == 1
    assert urdf[0].media_type == "application/xml"
    assert b"<robot" in urdf[0].data
    run = metadata["zfd.run"]
    assert run["status"] == "complete"
    assert run["scenario"] == "hold"
    assert run["decimate"] == str(DECIMATE)
    if "zfd.summary" in metadata:
        json.loads(metadata["zfd.summary"]["json"])
