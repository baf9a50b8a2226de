"""WAV/CSV readers, the MCAP adapter (with a fake run) and bad inputs."""

import struct

import numpy as np
import pandas as pd
import pytest
from scipy.io import wavfile

from artmouth.acoustics import Recording
from artmouth.acoustics.readers import load_recording, note_frequency
from artmouth.errors import ArtmouthError, InputFileError, ParameterError
from artmouth.io.acoustic_input import recording_from_run

FS = 8000


def _signals(n=FS):
    t = np.arange(n) / FS
    return 0.5 * np.sin(2 * np.pi * 392 * t), 0.1 + 0.0 * t


def test_wav_float_and_int_with_scales(tmp_path):
    ac, pm = _signals()
    wavfile.write(tmp_path / "f.wav", FS, np.stack([pm, ac, ac], 1).astype(np.float32))
    rec = load_recording(tmp_path / "f.wav", acoustic_channel=2, mouth_channel=0,
                         acoustic_scale=200.0, mouth_scale=1000.0, f1_hz=392, W_m=4.5e-3)
    assert rec.acoustic_rate_hz == FS and rec.rho_kg_m3 == pytest.approx(1.20456, abs=1e-5)  # nominal air, CIPM-2007
    np.testing.assert_allclose(rec.acoustic_pa, 200 * ac, atol=1e-4)
    np.testing.assert_allclose(rec.mouth_pa, 100.0, rtol=1e-6)
    i16 = np.round(np.stack([ac, pm], 1) * 32767).astype(np.int16)
    wavfile.write(tmp_path / "i.wav", FS, i16)
    rec = load_recording(tmp_path / "i.wav", acoustic_scale=200.0, mouth_scale=1000.0,
                         fingering="G4", W_m=4.5e-3)
    assert rec.f1_hz == 392.0
    np.testing.assert_allclose(rec.acoustic_pa, 200 * ac, atol=0.02)
    i32 = np.round(np.stack([ac, pm], 1) * 2**31 * 0.999).astype(np.int32)
    wavfile.write(tmp_path / "i32.wav", FS, i32)
    rec = load_recording(tmp_path / "i32.wav", f1_hz=392, W_m=4.5e-3, mouth_scale=1000.0)
    np.testing.assert_allclose(rec.mouth_pa, 99.9, rtol=1e-4)


def test_csv_with_time_column(tmp_path):
    ac, pm = _signals()
    t = np.arange(len(ac)) / FS
    pd.DataFrame({"t_s": t, "p_mouth": 300 * pm, "p_pipe": 100 * ac}).to_csv(tmp_path / "r.csv",
                                                                           index=False)
    rec = load_recording(tmp_path / "r.csv", acoustic_channel=1, mouth_channel=0, f1_hz=392,
                         W_m=4.5e-3)
    assert rec.acoustic_rate_hz == pytest.approx(FS)
    np.testing.assert_allclose(rec.acoustic_pa, 100 * ac, atol=1e-9)
    assert rec.meta["acoustic_channel"] == "p_pipe"


def test_note_frequency():
    assert note_frequency("G4") == 392.0
    assert note_frequency("Eb5") == pytest.approx(622.25, abs=0.01)
    with pytest.raises(ParameterError, match="H9"):
        note_frequency("H9")


def _write(path, ac, pm):
    wavfile.write(path, FS, np.stack([ac, pm], 1).astype(np.float32))
    return path


def test_wrong_channel_index(tmp_path):
    p = _write(tmp_path / "a.wav", *_signals())
    with pytest.raises(ParameterError, match=r"acoustic-channel = 3 .*0\.\.1"):
        load_recording(p, acoustic_channel=3, f1_hz=392, W_m=4.5e-3)


def test_missing_f1_is_an_error_missing_w_gives_no_theta(tmp_path):
    p = _write(tmp_path / "a.wav", *_signals())
    with pytest.raises(ArtmouthError, match="missing f1"):
        load_recording(p, W_m=4.5e-3)
    rec = load_recording(p, f1_hz=392)  # Pm without W: no theta (issue 28, item 4)
    assert rec.has_pressure and not rec.has_theta
    mono = load_recording(p, f1_hz=392, mouth_channel=None)
    assert not mono.has_pressure and mono.mouth_rate_hz is None


def test_nan_and_all_zero_mouth(tmp_path):
    ac, pm = _signals()
    bad = ac.copy()
    bad[100] = np.nan
    with pytest.raises(ArtmouthError, match=r"NaN.*sample 100"):
        load_recording(_write(tmp_path / "n.wav", bad, pm), f1_hz=392, W_m=4.5e-3)
    with pytest.raises(ArtmouthError, match="all zero"):
        load_recording(_write(tmp_path / "z.wav", ac, 0 * pm), f1_hz=392, W_m=4.5e-3)


def test_unsupported_wav_subtype(tmp_path):
    # a mu-law WAV (format tag 7): valid RIFF, but not a subtype we read
    data = bytes(800)
    fmt = struct.pack("<HHIIHH", 7, 2, FS, 2 * FS, 2, 8)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + \
        struct.pack("<I", len(data)) + data
    p = tmp_path / "mulaw.wav"
    p.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    with pytest.raises(InputFileError, match="unsupported or malformed WAV"):
        load_recording(p, f1_hz=392, W_m=4.5e-3)


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(InputFileError, match="unsupported recording type"):
        load_recording(tmp_path / "x.flac", f1_hz=392, W_m=4.5e-3)
    with pytest.raises(InputFileError, match="not found"):
        load_recording(tmp_path / "x.wav", f1_hz=392, W_m=4.5e-3)


def test_recording_validates_values():
    ac, pm = _signals()
    with pytest.raises(ParameterError, match="W = -1"):
        Recording(ac, FS, pm, FS, 392, -1)
    with pytest.raises(ParameterError, match="f1 = 5000"):
        Recording(ac, FS, pm, FS, 5000, 4.5e-3)


class FakeRun:
    """Just the open_run contract: acoustic(), control(), metadata."""

    def __init__(self, duration=1.0, fs=10_000, fs_ctl=2500):
        t = np.arange(int(duration * fs)) / fs
        self._ac = pd.DataFrame({"t_s": t, "p_acoustic_pa": 50 * np.sin(2 * np.pi * 392 * t)})
        tc = np.arange(int(duration * fs_ctl)) / fs_ctl
        self._ct = pd.DataFrame({"t_s": tc, "target_pa": 100 + 0 * tc,
                                 "pm_measured_pa": 100.5 + 0 * tc, "pm_true_pa": 100 + 0 * tc})
        self.metadata = {"instrument": {"fingering": "G4", "geometry": "chamfered",
                                        "f1_hz": 392.0, "mode_frequencies_hz": [392.0, 790.0],
                                        "W_m": 4.5e-3, "rho_kg_m3": 1.2}}
        self.closed = False

    def acoustic(self, start_s=None, end_s=None):
        return self._ac

    def acoustic_arrays(self, start_s=None, end_s=None):
        t = self._ac["t_s"].to_numpy()
        keep = (t >= (start_s if start_s is not None else -np.inf)) & (t < (end_s if end_s is not None else np.inf))
        return {k: self._ac[k].to_numpy()[keep] for k in self._ac.columns}

    def control(self, start_s=None, end_s=None):
        return self._ct

    def close(self):
        self.closed = True


def test_recording_from_fake_run():
    rec = recording_from_run(FakeRun(), source="fake.mcap")
    assert rec.f1_hz == 392.0 and rec.W_m == 4.5e-3 and rec.mode_frequencies_hz == (392.0, 790.0)
    assert rec.acoustic_rate_hz == pytest.approx(10_000) and rec.mouth_rate_hz == pytest.approx(2500)
    assert rec.mouth_pa[0] == 100.5 and rec.target_pa[0] == 100
    assert rec.meta["geometry"] == "chamfered"
    assert recording_from_run(FakeRun(), f1_hz=400.0).f1_hz == 400.0


def test_mcap_path_goes_through_open_run(tmp_path, monkeypatch):
    runs = []

    def open_run(path):
        runs.append(FakeRun())
        return runs[-1]

    import artmouth.io

    monkeypatch.setattr(artmouth.io, "open_run", open_run)
    p = tmp_path / "run.mcap"
    p.write_bytes(b"\x89MCAP0\r\n")
    from artmouth.io.acoustic_input import acoustic_segment, open_mcap, recording_from_run

    rec = recording_from_run(open_mcap(p), W_m=5e-3)
    assert rec.W_m == 5e-3 and rec.f1_hz == 392.0
    seg = acoustic_segment(p, 0.0, 0.01, 10_000.0, 0.0)  # 100 samples read through the same opener
    assert len(seg) == 100 and runs[1].closed


def test_fake_run_without_instrument_or_columns():
    run = FakeRun()
    run.metadata = {}
    with pytest.raises(ArtmouthError, match="missing f1"):
        recording_from_run(run)
    run._ct = run._ct.drop(columns=["pm_measured_pa"])
    with pytest.raises(InputFileError, match="pm_measured_pa"):
        recording_from_run(run, f1_hz=392, W_m=4.5e-3)
