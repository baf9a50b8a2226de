"""File integrity: a damaged summary is detected, and a SIGKILL loses about one second of a run."""

import os
import signal
import struct
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
from corpus import make_good_run, run_bad_input_case
from fixtures.synthetic_blocks import synthetic_blocks
from mcap.reader import make_reader

from artmouth.errors import InputFileError
from artmouth.io import RunWriter, export, open_run, recover
from artmouth.io._mcapw import McapFileWriter


def _summary_start(data: bytes) -> int:
    return struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("integrity") / "good.mcap"
    return path, make_good_run(path)


def _flipped(tmp_path, data: bytes, offset: int):
    bad = bytearray(data)
    bad[offset] ^= 0xFF
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(bad))
    return path


def test_every_flipped_summary_byte_is_detected(tmp_path, good):
    """Flip each byte of the summary and footer in turn: the reader refuses the file, or reports it damaged."""
    _, data = good
    opened = 0
    for offset in range(_summary_start(data), len(data) - 8):
        path = _flipped(tmp_path, data, offset)
        try:
            run = open_run(path)
        except InputFileError as e:
            assert "recover" in str(e) and "\n" not in str(e)
            continue
        opened += 1
        assert run.integrity, f"flipped byte at {offset} not detected"
        with pytest.raises(InputFileError, match="damaged summary section"):
            run.check_integrity()
    assert opened > 0  # some flips leave a parseable summary: those are the dangerous ones


def _parseable_damage(tmp_path, data: bytes):
    """A flipped byte in the chunk index that still parses (the quiet kind of damage)."""
    for offset in range(_summary_start(data), len(data) - 8):
        path = _flipped(tmp_path, data, offset)
        try:
            if open_run(path).integrity:
                return path
        except InputFileError:
            pass
    raise AssertionError("no parseable damage found")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "artmouth.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def test_inspect_warns_and_export_refuses_a_damaged_summary(tmp_path, good):
    path = _parseable_damage(tmp_path, good[1])
    p = _cli("inspect", path)
    assert p.returncode == 0 and "Traceback" not in p.stderr
    warnings = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(warnings) == 1 and warnings[0].startswith("warning: ") and "recover" in warnings[0]
    assert "[summary damaged]" in next(ln for ln in p.stdout.splitlines() if ln.startswith("status"))
    out = tmp_path / "x.csv"
    p = _cli("export", path, "--to", "csv", "-o", out)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ")
    assert "damaged summary" in lines[0] and "artmouth recover" in lines[0]
    assert not out.exists() and not list(tmp_path.glob("*.partial"))
    fixed = tmp_path / "fixed.mcap"
    recover(path, fixed)  # the advice works: the data section is intact
    assert not open_run(fixed).integrity
    assert export(fixed, "csv", out=out)["rows"] == 25_000


def test_a_summary_that_omits_a_chunk_is_caught_despite_a_valid_crc(tmp_path, monkeypatch):
    """The summary is self-consistent (its CRC matches) but its chunk index lacks the last chunk."""
    real = McapFileWriter.finish

    def finish_without_last_chunk(self):
        self.finalize_chunk()
        self._chunk_indexes = self._chunk_indexes[:-1]
        real(self)

    monkeypatch.setattr(McapFileWriter, "finish", finish_without_last_chunk)
    path = tmp_path / "short.mcap"
    w = RunWriter(path, {}, chunk_size=64 * 1024)
    for b in synthetic_blocks(1.0, acoustic_rate_hz=0):
        w.write_block(b)
    w.finish()
    monkeypatch.undo()
    run = open_run(path)
    assert any("chunk index lists" in p for p in run.integrity), run.integrity
    with pytest.raises(InputFileError, match="recover"):
        export(path, "csv", out=tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()


def test_a_whole_run_export_never_writes_part_of_the_run(tmp_path, good):
    """Even with a summary that passes every check, rows missing against run_end are refused."""
    path, _ = good
    run = open_run(path)
    run.run_end = {**run.run_end, "control_samples": run.run_end["control_samples"] + 500}
    with pytest.raises(InputFileError, match="read 25000 of the 25500 samples"):
        export(run, "csv", out=tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()


# ------------------------------------------------------------------ bad run files: one error line, nothing lost
def _corrupt_chunk(data: bytes, tmp_path) -> bytes:
    """``data`` with one byte flipped inside the compressed bytes of its first chunk."""
    probe = tmp_path / "probe.mcap"
    probe.write_bytes(data)
    with open(probe, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    c = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    probe.unlink()
    bad = bytearray(data)
    bad[c.chunk_start_offset + c.chunk_length - 50] ^= 0xFF
    return bytes(bad)


BAD_RUN_FILES = [
    # id, args, files ("@corrupt": the good run with a corrupt chunk), substrings of the one error line
    ("recover a sound file", ["recover", "{dir}/r.mcap", "{dir}/f.mcap"], {"r.mcap": "@run"},
     ["{dir}/r.mcap", "nothing to recover", "complete and sound"]),
    ("recover an empty file", ["recover", "{dir}/e.mcap", "{dir}/f.mcap"], {"e.mcap": b""},
     ["{dir}/e.mcap", "empty file"]),
    ("recover a header without data", ["recover", "{dir}/h.mcap", "{dir}/f.mcap"], {"h.mcap": "@header"},
     ["{dir}/h.mcap", "nothing to recover"]),
    ("recover a directory", ["recover", "{dir}/d", "{dir}/f.mcap"], {"d/keep": "x"}, ["{dir}/d", "directory"]),
    ("recover with nothing to recover over a file (--force)", ["recover", "{dir}/h.mcap", "{dir}/f.mcap", "--force"],
     {"h.mcap": "@header", "f.mcap": "@run"}, ["{dir}/h.mcap", "nothing to recover"]),
    ("inspect an empty file", ["inspect", "{dir}/e.mcap"], {"e.mcap": b""}, ["{dir}/e.mcap", "empty file"]),
    ("export an empty file", ["export", "{dir}/e.mcap", "--to", "csv", "-o", "{dir}/o.csv"], {"e.mcap": b""},
     ["{dir}/e.mcap", "empty file"]),
    ("export a run with a corrupt chunk", ["export", "{dir}/c.mcap", "--to", "csv", "-o", "{dir}/o.csv"],
     {"c.mcap": "@corrupt"}, ["{dir}/c.mcap", "corrupt chunk at offset", "artmouth recover"]),
    ("export wav of a run with a corrupt chunk", ["export", "{dir}/c.mcap", "--to", "wav", "-o", "{dir}/o.wav"],
     {"c.mcap": "@corrupt"}, ["{dir}/c.mcap", "corrupt chunk at offset", "artmouth recover"]),
]


@pytest.mark.parametrize("name,args,files,needles", BAD_RUN_FILES, ids=[c[0] for c in BAD_RUN_FILES])
def test_bad_run_files_give_one_error_line(tmp_path, good, name, args, files, needles):
    """Exit 2, one ``error:`` line naming the file, no traceback, inputs unchanged, no output left."""
    _, data = good
    special = {"@corrupt": _corrupt_chunk(data, tmp_path), "@header": data[:200]}
    files = {k: special.get(v, v) if isinstance(v, str) else v for k, v in files.items()}
    run_bad_input_case(tmp_path, data, args, files, 2, needles, how="in-process")  # checks the old files kept
    assert not list(tmp_path.glob("*.partial")) and not list(tmp_path.glob("o.*"))
    assert (tmp_path / "f.mcap").exists() == ("f.mcap" in files)


# ------------------------------------------------------------------ the writer's backlog and SIGKILL
def test_the_writer_backlog_is_bounded_by_seconds_of_data(tmp_path):
    """With the writer thread stuck, the producer stops once ~1 s of samples waits (not 256 blocks)."""
    w = RunWriter(tmp_path / "b.mcap", {}, queue_size=1000)
    entered, release = threading.Event(), threading.Event()
    real = w._mcap.finalize_chunk

    def stalled():
        entered.set()
        release.wait(60)
        real()

    w._mcap.finalize_chunk = stalled
    blocks = list(synthetic_blocks(3.0, block_s=0.02, acoustic_rate_hz=0))
    w.write_block(blocks[0])
    w.flush()
    assert entered.wait(30)
    done = []

    def produce():
        for b in blocks[1:]:
            w.write_block(b)
            done.append(b)

    t = threading.Thread(target=produce)
    t.start()
    while len(done) < 50 and t.is_alive():  # 50 blocks = 1.0 s fit; the next one must wait
        time.sleep(0.01)
    t.join(0.5)
    assert t.is_alive() and len(done) == 50
    assert w._backlog_s == pytest.approx(1.0)
    release.set()
    t.join(60)
    end = w.finish()
    assert end["control_samples"] == sum(b.n for b in blocks)


SIGKILL_PROTOCOL = textwrap.dedent("""\
    version: 1
    instrument: {model: recorder, fingering: G4, geometry: chamfered}
    controller: {type: adaptive-dither}
    trajectory:
      - {type: up_down_ramp, low_pa: 10.0, high_pa: 300.0, up_s: 30.0, down_s: 30.0}
    safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 100.0}
    seed: 2
    """)

# Loaded by the child through PYTHONPATH: it records the simulated time the run has reached
# (after each block is handed to the writer) in a file, so the test knows it after the kill.
PROGRESS_HOOK = textwrap.dedent("""\
    import os
    if os.environ.get("AM_PROGRESS_FILE"):
        from artmouth.engine import progress
        _fd = os.open(os.environ["AM_PROGRESS_FILE"], os.O_WRONLY | os.O_CREAT, 0o644)
        _orig = progress.ProgressBar.__call__
        def _call(self, t_s, total_s, stats):
            os.pwrite(_fd, f"{t_s:20.6f}".encode(), 0)
            return _orig(self, t_s, total_s, stats)
        progress.ProgressBar.__call__ = _call
    """)

#: What a SIGKILL may lose: the writer's backlog (1 s of samples) plus the unflushed chunk (<= 1 s).
MAX_LOSS_S = 2.0


@pytest.mark.subprocess
@pytest.mark.parametrize("kill_at_s", [20.0, pytest.param(40.0, marks=pytest.mark.slow)])
def test_sigkill_of_a_run_loses_at_most_two_seconds(tmp_path, kill_at_s):
    (tmp_path / "hook").mkdir()
    (tmp_path / "hook" / "sitecustomize.py").write_text(PROGRESS_HOOK)
    proto, out, progress = tmp_path / "long.yaml", tmp_path / "run.mcap", tmp_path / "progress"
    proto.write_text(SIGKILL_PROTOCOL)
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "hook"), AM_PROGRESS_FILE=str(progress))
    p = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "protocol", "run", str(proto), "-o", str(out)],
                         env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while p.poll() is None and time.monotonic() - t0 < 300:
            text = progress.read_text() if progress.exists() else ""
            if text.strip() and float(text) >= kill_at_s:
                break
            time.sleep(0.002)
        assert p.poll() is None, "the run ended before it could be killed"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait(60)
    reached = float(progress.read_text())
    assert kill_at_s <= reached < 60.0  # mid-run
    partial = out.with_name(out.name + ".partial")
    assert not out.exists() and partial.exists()  # an unfinished run never has the final name
    fixed = tmp_path / "fixed.mcap"
    recover(partial, fixed)
    run = open_run(fixed)
    t = run.control_arrays(signals=["target_pa"])["t_s"]
    assert np.array_equal(t, np.arange(t.size) / 25_000.0)  # no hole in what came back
    assert run.status == "crashed"
    assert reached - MAX_LOSS_S <= run.duration_s <= reached
