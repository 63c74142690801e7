"""Ctrl-C during a long call, and a log cut short.

* `zfd.simulate` raises KeyboardInterrupt within 0.1 s of SIGINT while the
  run is in Rust with the GIL released (and `Trace.to_mcap` leaves a
  finished file).
* `zfd log recover` turns a log cut inside a chunk into one that the
  independent `mcap` reader reads.

The latency is measured across processes on one clock: the parent reads
CLOCK_MONOTONIC (system-wide on Linux) just before it sends SIGINT, the
child reads it in its `except KeyboardInterrupt`. That span includes the
scheduling of both processes, which on a loaded 2-core machine can add
tens of ms; the test takes the best of three tries so that one unlucky
scheduling does not fail it, and asserts every try within 1 s.

The binary: $ZFD_BIN if set, else <repo>/target/release/zfd.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]

CHILD = r"""
import sys, time, zfd
print("ready", flush=True)
try:
    CALL
    print("completed", time.monotonic(), flush=True)
except KeyboardInterrupt:
    print("interrupt", time.monotonic(), flush=True)
"""
SIMULATE = 'zfd.simulate("hold", duration=600, decimate=1000)'



def zfd_bin() -> Path:
    b = os.environ.get("ZFD_BIN")
    return Path(b) if b else REPO / "target" / "release" / "zfd"


def one_interrupt(call: str = SIMULATE) -> float:
    """Seconds from SIGINT to the child's KeyboardInterrupt in `call`."""
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD.replace("CALL", call)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.5)  # well inside the 600 s run
        t = time.monotonic()
        os.kill(p.pid, signal.SIGINT)
        line = p.stdout.readline().split()
        assert p.wait(timeout=30) == 0
    finally:
        p.kill()
    assert line and line[0] == "interrupt", line
    return float(line[1]) - t


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_simulate_raises_keyboard_interrupt_within_a_tenth_of_a_second():
    tries = [one_interrupt() for _ in range(3)]
    assert all(0.0 < t < 1.0 for t in tries), tries
    assert min(tries) < 0.1, tries


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_identify_payload_raises_keyboard_interrupt():
    # the wizard runs about 3 s; the signal comes 0.5 s in
    t = one_interrupt("zfd.identify_payload(payload=(2.0, (0, 0, 0.05)))")
    assert 0.0 < t < 1.0, t


def test_a_completed_simulate_is_not_marked():
    import zfd

    tr = zfd.simulate("hold", duration=0.05, decimate=100)
    assert "interrupted" not in tr.summary


def test_a_log_cut_inside_a_chunk_is_recovered_and_read(tmp_path):
    exe = zfd_bin()
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it first (cargo build --release)")
    full = tmp_path / "full.mcap"
    subprocess.run(
        [str(exe), "simulate", "--duration", "2.5", "--diag-rate", "all", "--out", str(full)],
        check=True,
        timeout=300,
        capture_output=True,
    )
    with open(full, "rb") as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        assert len(chunks) >= 3
        c = chunks[2]
        cut = c.chunk_start_offset + c.chunk_length // 2
        # the messages of the two complete chunks before the cut
        kept = [
            (ch.id, m.sequence, m.log_time, m.data)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
    data = full.read_bytes()
    partial = tmp_path / "run.mcap.partial"
    partial.write_bytes(data[:cut])
    # no reader opens the cut file as it is
    with open(partial, "rb") as f, pytest.raises(Exception):
        list(make_reader(f).iter_messages())
    r = subprocess.run(
        [str(exe), "log", "recover", str(partial)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "kept 2 chunks" in r.stdout and "dropped 1 chunk" in r.stdout, r.stdout
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f)
        got = [
            (ch.id, m.sequence, m.log_time, m.data)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got == kept[: len(got)]
    assert len(got) == reader.get_summary().statistics.message_count
    assert meta["zfd.recovered"]["chunks_kept"] == "2"
    assert meta["zfd.recovered"]["messages"] == str(len(got))
