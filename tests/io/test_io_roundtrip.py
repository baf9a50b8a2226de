"""Write through RunWriter, read back through open_run and through the mcap package."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fixtures.synthetic_blocks import synthetic_blocks
from io_helpers import METADATA, START_NS, stored, write_run
from mcap.reader import make_reader

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.io import RunWriter, open_run
from artmouth.signals import CONTROL_SIGNALS, SignalBlock


def test_control_and_acoustic_bit_for_bit(run2s):
    path, blocks = run2s
    run = open_run(path)
    c = run.control_arrays()
    for name in CONTROL_SIGNALS:
        assert c[name].dtype == np.float32
        assert c[name].tobytes() == stored(blocks, name).tobytes(), name
    n = sum(b.n for b in blocks)
    assert np.array_equal(c["t_s"], np.arange(n) / 25_000.0)
    a = run.acoustic()
    assert list(a.columns) == ["t_s", "p_acoustic_pa"]
    assert a["p_acoustic_pa"].to_numpy().tobytes() == stored(blocks, "p_acoustic_pa", acoustic=True).tobytes()
    assert np.array_equal(a["t_s"].to_numpy(), np.arange(len(a)) / 50_000.0)
    df = run.control(signals=["pm_measured_pa"])
    assert list(df.columns) == ["t_s", "pm_measured_pa"] and len(df) == n


def test_windows_are_half_open_and_sample_exact(run2s):
    path, blocks = run2s
    run = open_run(path)
    w = run.control_arrays(0.5, 0.75, ["target_pa"])
    i0, i1 = int(0.5 * 25_000), int(0.75 * 25_000)
    assert w["t_s"][0] == i0 / 25_000 and len(w["t_s"]) == i1 - i0
    assert w["target_pa"].tobytes() == stored(blocks, "target_pa")[i0:i1].tobytes()
    # a window inside one block, not on block boundaries
    w = run.control_arrays(0.5013, 0.5071)
    assert len(w["t_s"]) == int(np.ceil(0.5071 * 25e3)) - int(np.ceil(0.5013 * 25e3))
    assert len(run.acoustic(1.0, 1.001)) == 50
    assert len(run.control(5.0, 6.0)) == 0
    with pytest.raises(ParameterError, match="start"):
        run.control(1.0, 0.5)
    with pytest.raises(ParameterError, match="bogus"):
        run.control(signals=["bogus"])


def test_telemetry_is_the_mean_per_ms_of_stored_samples(run2s):
    path, blocks = run2s
    tel = open_run(path).telemetry()
    assert len(tel) == 2000
    assert np.array_equal(tel["t_s"].to_numpy(), np.arange(2000) / 1000.0)
    for name in ("pm_measured_pa", "command_v", "k_hat_kpa_per_v"):
        expect = stored(blocks, name).astype(np.float64).reshape(-1, 25).mean(axis=1).astype(np.float32)
        assert np.array_equal(tel[name].to_numpy(), expect), name
    err = (stored(blocks, "target_pa").astype(float) - stored(blocks, "pm_measured_pa")).reshape(-1, 25).mean(axis=1)
    np.testing.assert_allclose(tel["error_pa"].to_numpy(), err, rtol=1e-5, atol=1e-4)


def test_metadata_events_attachments_and_run_end(run2s):
    path, blocks = run2s
    run = open_run(path)
    assert run.metadata == json.loads(json.dumps(METADATA))
    assert isinstance(run.metadata["instrument"], dict)
    assert run.metadata["instrument"]["mode_frequencies_hz"] == [392.0, 790.5, 1190.0]
    assert run.attachments() == {"protocol.yaml": b"name: ramp_test\nversion: 1\n"}
    assert run.run_end["status"] == "complete" and run.status == "complete"
    assert run.run_end["blocks"] == len(blocks) and run.run_end["dropped_blocks"] == 0
    assert run.duration_s == 2.0 and run.start_ns == START_NS
    ev = run.events()
    assert list(ev.columns[:2]) == ["t_s", "kind"] and len(ev) == 4
    assert ev["segment"].tolist() == [0, 1, 2, 3] and ev["t_s"].tolist() == [0.0, 0.5, 1.0, 1.5]
    ch = {c.topic: c for c in run.channels()}
    assert ch["/control"].messages == 100 and ch["/control"].sample_rate_hz == 25_000.0
    assert ch["/acoustic"].messages == 100 and ch["/acoustic"].sample_rate_hz == 50_000.0
    assert ch["/telemetry"].messages == 2000 and ch["/events"].messages == 4
    assert ch["/control"].schema == "artmouth.ControlBlock"


def test_log_time_and_sequence_seen_by_the_mcap_package(run2s):
    path, blocks = run2s
    with open(path, "rb") as f:
        reader = make_reader(f)
        msgs = [(ch.topic, m.log_time, m.sequence)
                for _, ch, m in reader.iter_messages(topics=["/control", "/acoustic"])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    ctrl = [(t, s) for topic, t, s in msgs if topic == "/control"]
    assert [s for _, s in ctrl] == list(range(len(blocks)))
    assert [t for t, _ in ctrl] == [START_NS + b.start_index * 1_000_000_000 // 25_000 for b in blocks]
    ac = [(t, s) for topic, t, s in msgs if topic == "/acoustic"]
    assert [t for t, _ in ac] == [START_NS + b.acoustic_start_index * 1_000_000_000 // 50_000 for b in blocks]
    assert json.loads(meta["run"]["instrument"]) == METADATA["instrument"]
    assert json.loads(meta["run_end"]["status"]) == "complete"


def test_log_time_integer_arithmetic_has_no_drift(tmp_path):
    # a block 10 h into the run at an awkward rate
    rate = 44_100.0
    start = 10 * 3600 * 44_100 + 7
    ctrl = {k: np.zeros(3) for k in CONTROL_SIGNALS}
    path = tmp_path / "drift.mcap"
    with RunWriter(path, {}, start_ns=START_NS) as w:
        w.write_block(SignalBlock(start, rate, ctrl))
    with open(path, "rb") as f:
        (_, _, m), = make_reader(f).iter_messages(topics=["/control"])
    assert m.log_time == START_NS + start * 1_000_000_000 // 44_100
    assert open_run(path).control_arrays()["t_s"][0] == start / rate


def test_silent_rig_has_no_acoustic_channel(tmp_path):
    path = tmp_path / "silent.mcap"
    blocks = write_run(path, 0.5, acoustic_rate_hz=0.0)
    run = open_run(path)
    assert "/acoustic" not in {c.topic for c in run.channels()}
    a = run.acoustic()
    assert list(a.columns) == ["t_s", "p_acoustic_pa"] and len(a) == 0
    assert run.control_arrays()["opening"].tobytes() == stored(blocks, "opening").tobytes()


def test_gap_in_sample_indices_closes_the_partial_millisecond(tmp_path):
    path = tmp_path / "gap.mcap"
    blocks = list(synthetic_blocks(0.1, block_s=0.0102, acoustic_rate_hz=0))  # 255 samples: not ms-aligned
    with RunWriter(path, {}, start_ns=START_NS) as w:
        for i, b in enumerate(blocks):
            if i == 3:
                continue  # a lost block
            w.write_block(b)
    run = open_run(path)
    kept = [b for i, b in enumerate(blocks) if i != 3]
    c = run.control_arrays()
    assert c["target_pa"].tobytes() == stored(kept, "target_pa").tobytes()
    idx = np.concatenate([b.start_index + np.arange(b.n) for b in kept])
    assert np.array_equal(c["t_s"], idx / 25_000.0)
    tel = run.telemetry()
    ms = np.unique(idx * 1000 // 25_000)
    assert np.array_equal(tel["t_s"].to_numpy(), ms / 1000.0)
    with open(path, "rb") as f:
        seqs = [m.sequence for _, _, m in make_reader(f).iter_messages(topics=["/control"])]
    assert seqs == list(range(len(kept)))  # the writer saw no drop: sequence is its own counter


@pytest.mark.parametrize(
    "exc, status", [(None, "complete"), (KeyboardInterrupt, "interrupted"), (RuntimeError, "aborted")]
)
def test_context_manager_always_finishes(tmp_path, exc, status):
    path = tmp_path / "cm.mcap"
    blocks = list(synthetic_blocks(0.2, acoustic_rate_hz=0))
    try:
        with RunWriter(path, {"seed": 1}) as w:
            for b in blocks:
                w.write_block(b)
            if exc is not None:
                raise exc("stop")
    except (KeyboardInterrupt, RuntimeError):
        pass
    run = open_run(path)
    assert run.status == status
    if exc is RuntimeError:
        assert run.run_end["reason"] == "RuntimeError: stop"
    assert len(run.control()) == sum(b.n for b in blocks)


def test_interrupted_finish(tmp_path):
    path = tmp_path / "int.mcap"
    blocks = write_run(path, 0.4, finish="interrupted")
    run = open_run(path)
    assert run.run_end["status"] == "interrupted" and run.run_end["reason"] == "test"
    assert len(run.control()) == sum(b.n for b in blocks)


@pytest.mark.subprocess
def test_forgotten_finish_at_program_end_leaves_a_valid_file(tmp_path):
    path = tmp_path / "forgot.mcap"
    code = (
        "import sys\n"
        f"sys.path.insert(0, {str(Path(__file__).parents[1])!r})\n"
        "from artmouth.io import RunWriter\n"
        "from fixtures.synthetic_blocks import synthetic_blocks\n"
        f"w = RunWriter({str(path)!r}, {{'seed': 2}})\n"
        "for b in synthetic_blocks(0.3, acoustic_rate_hz=0): w.write_block(b)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    run = open_run(path)
    assert run.status == "aborted" and "finish" in run.run_end["reason"]
    assert len(run.control()) == int(0.3 * 25_000)


def test_writer_errors(tmp_path):
    with pytest.raises(ArtmouthError, match="cannot write"):
        RunWriter(tmp_path / "no" / "dir" / "x.mcap", {})
    with pytest.raises(ParameterError, match="metadata"):
        RunWriter(tmp_path / "x.mcap", {"bad": object()})
    w = RunWriter(tmp_path / "y.mcap", {})
    bad = SignalBlock(0, 25_000.0, {"target_pa": np.zeros(3)})
    with pytest.raises(ParameterError, match="missing"):
        w.write_block(bad)
    with pytest.raises(ParameterError, match="status"):
        w.finish("done")
    w.finish("complete")
    with pytest.raises(ArtmouthError, match="already finished"):
        w.finish("complete")
    with pytest.raises(ArtmouthError, match="already finished"):
        w.write_event("x", 0.0)


def test_events_with_numpy_and_nan_fields(tmp_path):
    path = tmp_path / "ev.mcap"
    with RunWriter(path, {}) as w:
        w.write_event("fault", 1.25, value=np.float32(2.5), bad=float("nan"), where=np.array([1, 2]))
    ev = open_run(path).events()
    assert ev.loc[0, "kind"] == "fault" and ev.loc[0, "value"] == 2.5
    assert ev.loc[0, "bad"] is None and ev.loc[0, "where"] == [1, 2]
