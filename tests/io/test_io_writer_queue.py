"""The writer never blocks the control loop: the queue design, asserted without timing."""

import threading

import numpy as np
from fixtures.synthetic_blocks import synthetic_blocks
from mcap.reader import make_reader

from artmouth.io import RunWriter, open_run


def _stall_compression(w):
    """Make the writer thread hang inside chunk compression until released."""
    entered, release = threading.Event(), threading.Event()
    real = w._mcap.finalize_chunk

    def stalled():
        entered.set()
        release.wait(60)
        real()

    w._mcap.finalize_chunk = stalled
    return entered, release


def test_block_writes_return_while_the_writer_is_compressing(tmp_path):
    blocks = list(synthetic_blocks(1.0, acoustic_rate_hz=0))
    w = RunWriter(tmp_path / "q.mcap", {}, queue_size=len(blocks))
    entered, release = _stall_compression(w)
    w.write_block(blocks[0])
    w.flush()  # the writer thread now compresses, and stalls there
    assert entered.wait(30)
    for b in blocks[1:]:
        assert w.write_block(b) is True  # each returns: it only queues
    assert w._thread.is_alive() and not release.is_set()
    assert w._queue.qsize() == len(blocks) - 1  # all still waiting, nothing was written by the caller
    release.set()
    summary = w.finish()
    assert summary["blocks"] == len(blocks)
    assert open_run(tmp_path / "q.mcap").control_arrays()["target_pa"].size == sum(b.n for b in blocks)


def test_full_queue_drops_and_counts_with_on_full_drop(tmp_path):
    path = tmp_path / "drop.mcap"
    blocks = list(synthetic_blocks(0.42, acoustic_rate_hz=0))  # 21 blocks
    w = RunWriter(path, {}, queue_size=5, on_full="drop")
    entered, release = _stall_compression(w)
    w.write_block(blocks[0])
    w.flush()  # taken by the writer thread, which stalls in compression
    assert entered.wait(30)
    results = [w.write_block(b) for b in blocks[1:20]]
    assert results == [True] * 5 + [False] * 14  # a queue of 5, then drops: never a wait
    assert w.dropped_blocks == 14
    release.set()
    w.flush(wait=True)
    assert w.write_block(blocks[20]) is True  # room again
    end = w.finish()
    assert end["dropped_blocks"] == 14 and end["blocks"] == 7 and end["blocks_offered"] == 21
    with open(path, "rb") as f:
        seqs = [m.sequence for _, _, m in make_reader(f).iter_messages(topics=["/control"])]
    assert seqs == [0, 1, 2, 3, 4, 5, 20]  # the gap reveals the dropped blocks
    kept = open_run(path).control_arrays()["target_pa"]
    expect = [b.control["target_pa"] for b in blocks[:6] + blocks[20:]]
    assert np.array_equal(kept, np.concatenate(expect).astype(np.float32))


def test_flush_wait_puts_data_in_the_file(tmp_path):
    path = tmp_path / "f.mcap"
    w = RunWriter(path, {})
    partial = w.partial_path  # the file while the run is written
    size0 = partial.stat().st_size
    for b in synthetic_blocks(0.2, acoustic_rate_hz=0):
        w.write_block(b)
    w.flush(wait=True)
    assert partial.stat().st_size > size0 + 0.2 * 25_000 * 9 * 4 * 0.3  # the chunk is on disk
    assert not path.exists()
    w.finish()
    assert path.exists() and not partial.exists()
