"""Reads logs written by `zfd simulate` with readers independent of zfd: the
`mcap` package, and `mcap-protobuf-support`, which decodes each message with
the FileDescriptorSet its schema record carries (MCAP's protobuf profile).

Needs: mcap, mcap-protobuf-support (protobuf), lz4 and zstandard (chunks), and
pytest. The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import json
import math
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
DURATION = 0.2
DECIMATE = 10
RATE_HZ = 10_000
ZFD_CHANNELS = ["/joint_estimate", "/compensator", "/motors", "/operator"]
SCHEMAS = {
    "/joint_states": "foxglove.JointStates",
    "/joint_estimate": "zfd.JointEstimate",
    "/compensator": "zfd.Compensator",
    "/motors": "zfd.Motors",
    "/operator": "zfd.Operator",
    "/tf": "foxglove.FrameTransforms",
    "/robot_description": "foxglove.RobotDescription",
}
# 2020-01-01T00:00:00Z [ns]
Y2020 = 1_577_836_800_000_000_000


def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    return Path(b) if b else REPO / "target" / "release" / "zfd"


def simulate(out: Path, *args: str) -> None:
    exe = zfd_bin()
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release)")
    subprocess.run(
        [str(exe), "simulate", *args, "--out", str(out)],
        check=True,
        timeout=300,
        stdout=subprocess.DEVNULL,
    )
    assert out.exists()
    assert not Path(str(out) + ".partial").exists()


def read(path: Path):
    """Summary, decoded messages, attachments and metadata of a log."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        messages = [
            (channel.topic, schema.name, message, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages()
        ]
        attachments = list(reader.iter_attachments())
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, attachments, metadata


def urdf_joints(urdf: bytes) -> set:
    """(parent link, child link) of every joint of a URDF."""
    root = ET.fromstring(urdf)
    return {
        (j.find("parent").get("link"), j.find("child").get("link")) for j in root.findall("joint")
    }


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "run.mcap"
    simulate(
        out, "--scenario", "hold", "--duration", str(DURATION), "--decimate", str(DECIMATE),
        "--diag-rate", "all", "--tf-rate", "100",
    )
    return read(out)


@pytest.fixture(scope="module")
def ur10(tmp_path_factory):
    """A stock URDF arm at the default log settings."""
    out = tmp_path_factory.mktemp("mcap") / "ur10.mcap"
    simulate(
        out, "--robot", str(DATA / "ur10_robot.urdf"), "--drives", str(DATA / "ur10.drives.json"),
        "--scenario", "hold", "--duration", str(DURATION),
    )
    return read(out)


def test_channels_and_schemas(paper):
    summary, _, _, _ = paper
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(SCHEMAS)
    for topic, ch in topics.items():
        assert ch.message_encoding == "protobuf", topic
        schema = summary.schemas[ch.schema_id]
        assert schema.name == SCHEMAS[topic], topic
        assert schema.encoding == "protobuf", topic


def test_every_message_decodes(paper):
    _, messages, _, _ = paper
    names = None
    for topic, schema, m, d in messages:
        assert d.DESCRIPTOR.full_name == schema, topic
        assert m.log_time == m.publish_time
        assert m.log_time > Y2020, "log times are real times"
        if topic == "/robot_description":
            assert d.format == "urdf"
            assert d.data.lstrip().startswith(b"<?xml")
            continue
        if topic == "/tf":
            for t in d.transforms:
                q = t.rotation
                assert abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1.0) < 1e-12
                assert t.timestamp.seconds * 1_000_000_000 + t.timestamp.nanos == m.log_time
            continue
        assert d.timestamp.seconds * 1_000_000_000 + d.timestamp.nanos == m.log_time
        if topic == "/joint_states":
            names = names or [j.name for j in d.joints]
            assert [j.name for j in d.joints] == names
            for j in d.joints:
                assert j.HasField("position") and j.HasField("velocity") and j.HasField("effort")
        else:
            assert len(d.position if topic == "/joint_estimate" else
                       d.gravity if topic == "/compensator" else
                       d.i_q if topic == "/motors" else d.tau_operator) == len(names)
    assert names == ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]


def test_message_counts(paper):
    summary, messages, _, _ = paper
    expected = math.ceil(DURATION * RATE_HZ / DECIMATE)
    counts = {}
    for topic, _, _, _ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert counts["/joint_states"] == expected
    for topic in ZFD_CHANNELS:
        assert counts[topic] == expected, (topic, counts)
    assert counts["/tf"] == math.ceil(DURATION * 100)
    assert counts["/robot_description"] == 1
    by_id = {c.id: c.topic for c in summary.channels.values()}
    stats = {by_id[k]: v for k, v in summary.statistics.channel_message_counts.items()}
    assert stats == counts


def test_sequences_per_channel_and_times_in_order(paper):
    _, messages, _, _ = paper
    per = {}
    for topic, _, m, _ in messages:
        per.setdefault(topic, []).append(m)
    for topic, ms in per.items():
        assert [m.sequence for m in ms] == list(range(len(ms))), topic
    times = [m.log_time for m in per["/joint_states"]]
    step = round(DECIMATE / RATE_HZ * 1e9)
    assert all(b - a == step for a, b in zip(times, times[1:]))


def test_tf_pairs_are_joints_of_the_urdf(paper, ur10):
    for log in (paper, ur10):
        _, messages, attachments, _ = log
        urdf = next(a for a in attachments if a.name == "robot.urdf").data
        joints = urdf_joints(urdf)
        desc = next(d for t, _, _, d in messages if t == "/robot_description")
        assert desc.data == urdf
        for topic, _, _, d in messages:
            if topic == "/tf":
                pairs = {(t.parent_frame_id, t.child_frame_id) for t in d.transforms}
                assert pairs == joints


def test_default_rates_on_another_arm(ur10):
    _, messages, _, metadata = ur10
    counts = {}
    for topic, _, _, _ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    ticks = round(DURATION * RATE_HZ)
    assert counts["/joint_states"] == ticks, "joint states at every tick"
    assert counts["/motors"] == ticks // 10, "zfd's channels at 1 kHz"
    assert counts["/tf"] == ticks // 100, "/tf at 100 Hz"
    assert metadata["zfd.run"]["compression"] == "lz4"


def test_attachment_and_metadata(paper):
    _, _, attachments, metadata = paper
    urdf = [a for a in attachments if a.name == "robot.urdf"]
    assert len(urdf) == 1
    assert urdf[0].media_type == "application/xml"
    run = metadata["zfd.run"]
    assert run["status"] == "complete"
    assert run["scenario"] == "hold"
    assert run["decimate"] == str(DECIMATE)
    json.loads(metadata["zfd.summary"]["json"])


def test_log_start_fixes_the_file(tmp_path):
    """--log-start: the same seed gives the same messages, at the given time."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    args = ["--duration", "0.05", "--log-start", "2026-01-01T00:00:00Z"]
    simulate(a, *args)
    simulate(b, *args)
    ma, mb = read(a)[1], read(b)[1]
    assert [m.data for _, _, m, _ in ma] == [m.data for _, _, m, _ in mb]
    first = min(m.log_time for _, _, m, _ in ma)
    assert first == 1_767_225_600_000_000_000


def test_json_format(tmp_path):
    """--log-format json: the same schemas' fields as JSON, JSON Schemas."""
    out = tmp_path / "run.mcap"
    simulate(out, "--duration", "0.02", "--log-format", "json", "--compression", "zstd")
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for c in summary.channels.values():
            assert c.message_encoding == "json"
            s = summary.schemas[c.schema_id]
            assert s.encoding == "jsonschema" and s.name == SCHEMAS[c.topic]
            json.loads(s.data)
        for schema, channel, m in reader.iter_messages():
            v = json.loads(m.data)
            if channel.topic == "/joint_states":
                assert {"name", "position", "velocity", "effort"} <= set(v["joints"][0])


@pytest.mark.parametrize("compression", ["lz4", "zstd", "none"])
def test_several_chunks_with_every_crc(tmp_path, compression):
    """Every channel at every tick for 2 s (several 8 MiB chunks), each
    compression: the stream reader checks every chunk's CRC and the data
    section's; the summary's counts and chunk indexes match what the file
    holds; the seeking reader (chunk CRCs too) yields every message."""
    out = tmp_path / "run.mcap"
    simulate(
        out, "--duration", "2", "--diag-rate", "all", "--tf-rate", "10000",
        "--compression", compression, "--log-start", "2026-01-01T00:00:00Z",
    )
    chunks, messages = [], 0
    for r in StreamReader(str(out), validate_crcs=True, emit_chunks=True).records:
        if isinstance(r, Chunk):
            chunks.append(r)
            messages += sum(isinstance(c, Message) for c in breakup_chunk(r, validate_crc=True))
    assert len(chunks) >= 4, "the schemas' chunk, the description's, 20 000 ticks"
    assert {c.compression for c in chunks} == {"" if compression == "none" else compression}
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == messages == 1 + 6 * 20_000
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) == len(chunks)
        starts = sorted(i.chunk_start_offset for i in summary.chunk_indexes)
        assert all(i.compression == chunks[0].compression for i in summary.chunk_indexes)
        assert len(set(starts)) == len(chunks)
        assert sum(1 for _ in reader.iter_messages()) == messages


def test_default_size_of_a_10_s_run(tmp_path):
    """At most 6 MB per simulated second at the default settings (joint
    states at every tick): measured on a 10 s drag of the paper arm."""
    out = tmp_path / "run.mcap"
    simulate(out, "--duration", "10")
    mb_per_s = out.stat().st_size / 1e6 / 10
    print(f"default log: {mb_per_s:.2f} MB per simulated second")
    assert mb_per_s <= 6.0
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {c.topic: c.id for c in summary.channels.values()}
    assert summary.statistics.channel_message_counts[by_topic["/joint_states"]] == 100_000
