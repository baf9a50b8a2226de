"""Truncated and killed files: recover every complete chunk."""

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from io_helpers import stored, write_run
from mcap.reader import make_reader

from artmouth.errors import InputFileError
from artmouth.io import open_run, recover


def _chunks(path):
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
        return sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset), {c.id: c.topic for c in s.channels.values()}


@pytest.fixture(scope="module")
def run6s(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run6s.mcap"
    blocks = write_run(path, 6.0, acoustic_rate_hz=0.0)
    return path, blocks


@pytest.mark.parametrize("k", [1, 3])
def test_cut_inside_a_chunk_keeps_all_earlier_chunks(tmp_path, run6s, k):
    path, blocks = run6s
    chunks, topics = _chunks(path)
    assert len(chunks) > 4
    cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(path.read_bytes()[:cut])
    with pytest.raises(InputFileError, match="broken.mcap.*recover"):
        open_run(broken)
    fixed = tmp_path / "fixed.mcap"
    res = recover(broken, fixed)
    assert res["chunks"] == k and not res["complete"] and res["truncated_at"] == chunks[k].chunk_start_offset
    expect = {}
    for c in chunks[:k]:
        for cid in c.message_index_offsets:
            with open(path, "rb") as f:
                f.seek(c.message_index_offsets[cid] + 11)
                n = int.from_bytes(f.read(4), "little") // 16
            expect[topics[cid]] = expect.get(topics[cid], 0) + n
    assert res["messages"] == expect
    run = open_run(fixed)
    assert run.status == "crashed" and run.run_end["recovered"] is True
    ctrl = run.control_arrays()
    n = len(ctrl["target_pa"])
    assert n == expect["/control"] * 500
    assert ctrl["target_pa"].tobytes() == stored(blocks, "target_pa")[:n].tobytes()
    assert run.run_end["control_samples"] == n and run.duration_s == n / 25_000
    assert run.metadata["instrument"]["f1_hz"] == 392.0
    assert run.attachments()["protocol.yaml"].startswith(b"name:")


def test_cut_in_summary_recovers_everything_and_keeps_run_end(tmp_path, run6s):
    path, blocks = run6s
    data = path.read_bytes()
    broken = tmp_path / "b.mcap"
    broken.write_bytes(data[: len(data) - 100])
    res = recover(broken, tmp_path / "f.mcap")
    run = open_run(tmp_path / "f.mcap")
    assert res["complete"] and run.status == "complete"
    assert run.control_arrays()["pm_measured_pa"].tobytes() == stored(blocks, "pm_measured_pa").tobytes()
    assert len(run.telemetry()) == 6000 and len(run.events()) == len(open_run(path).events())


def test_corrupt_chunk_is_skipped_and_counted(tmp_path, run6s):
    path, _ = run6s
    chunks, _ = _chunks(path)
    data = bytearray(path.read_bytes())
    c = chunks[2]
    data[c.chunk_start_offset + c.chunk_length - 50] ^= 0xFF  # inside the compressed bytes
    broken = tmp_path / "flip.mcap"
    broken.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match="flip.mcap: corrupt chunk"):
        open_run(broken).control()
    res = recover(broken, tmp_path / "f.mcap")
    assert res["chunks_corrupt"] == 1 and res["chunks"] == len(chunks) - 1


def test_recover_errors(tmp_path):
    with pytest.raises(InputFileError, match="nope.mcap: no such file"):
        recover(tmp_path / "nope.mcap", tmp_path / "x.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello world, not mcap")
    with pytest.raises(InputFileError, match="junk.mcap: not an MCAP file"):
        recover(junk, tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "x.mcap.partial").exists()


@pytest.mark.subprocess
def test_sigkill_loses_at_most_the_unflushed_second(tmp_path):
    """A writer killed with SIGKILL: everything up to its last flush comes back."""
    path = tmp_path / "killed.mcap"
    code = f"""
import sys, time
sys.path.insert(0, {str(Path(__file__).resolve().parents[1])!r})
from artmouth.io import RunWriter
from fixtures.synthetic_blocks import synthetic_blocks
w = RunWriter({str(path)!r}, {{"seed": 5}})
for i, b in enumerate(synthetic_blocks(8.0, acoustic_rate_hz=50000.0)):
    w.write_block(b)
    if i == 199:  # 4 s written: a segment change, flushed
        w.flush(wait=True)
        print("flushed", flush=True)
# the remaining 4 s are queued but maybe not on disk; now hang until killed
time.sleep(60)
"""
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "flushed"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait(30)
    partial = tmp_path / "killed.mcap.partial"  # the run's file until finish() renames it
    assert not path.exists() and partial.exists()
    with pytest.raises(InputFileError, match="killed.mcap.partial"):
        open_run(path)
    with pytest.raises(InputFileError):
        open_run(partial)
    res = recover(partial, tmp_path / "fixed.mcap")
    run = open_run(tmp_path / "fixed.mcap")
    n = len(run.control_arrays(signals=["target_pa"])["t_s"])
    assert n >= 4 * 25_000 and res["messages"]["/control"] * 500 == n
    assert run.status == "crashed"
    t = run.control_arrays()["t_s"]
    assert np.array_equal(t, np.arange(len(t)) / 25_000.0)  # no hole in what came back
