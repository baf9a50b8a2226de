"""WAV files read block by block as :func:`artmouth.acoustics.readers.read_wav` reads them whole, and the
streamed analysis's refusals of bad arguments (one line naming the value)."""

import numpy as np
import pytest
from scipy.io import wavfile

from artmouth.acoustics.readers import read_wav
from artmouth.acoustics.wav_stream import analyze_file, iter_wav_blocks
from artmouth.errors import ArtmouthError, InputFileError, ParameterError

RATE = 8000


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.int32, np.float32])
def test_blocks_are_the_whole_files_samples(tmp_path, dtype):
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.9, 0.9, (1000, 2))
    if dtype == np.uint8:
        raw = np.round(x * 127 + 128).astype(np.uint8)
    elif dtype == np.float32:
        raw = x.astype(np.float32)
    else:
        raw = np.round(x * (2 ** (8 * np.dtype(dtype).itemsize - 1) - 1)).astype(dtype)
    p = tmp_path / "x.wav"
    wavfile.write(p, RATE, raw)
    blocks = list(iter_wav_blocks(p, block_frames=300))
    assert [len(b) for _, b in blocks] == [300, 300, 300, 100] and all(r == RATE for r, _ in blocks)
    np.testing.assert_array_equal(np.concatenate([b for _, b in blocks]), read_wav(p)[1])


def test_a_24_bit_file_is_read_whole_then_cut(tmp_path):
    p = tmp_path / "x24.wav"
    n = 500
    frames = (np.arange(n, dtype=np.int64) * 1000 - 250_000).astype("<i4")
    data = b"".join(int(v).to_bytes(4, "little", signed=True)[:3] for v in frames)
    header = (b"RIFF" + (36 + len(data)).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
              + (1).to_bytes(2, "little") + (1).to_bytes(2, "little") + RATE.to_bytes(4, "little")
              + (RATE * 3).to_bytes(4, "little") + (3).to_bytes(2, "little") + (24).to_bytes(2, "little")
              + b"data" + len(data).to_bytes(4, "little"))
    p.write_bytes(header + data)
    blocks = list(iter_wav_blocks(p, block_frames=200))
    assert [len(b) for _, b in blocks] == [200, 200, 100]
    np.testing.assert_array_equal(np.concatenate([b for _, b in blocks]), read_wav(p)[1])


@pytest.mark.filterwarnings("ignore::scipy.io.wavfile.WavFileWarning")  # the junk header, on purpose
def test_bad_files_and_arguments_are_refused(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        list(iter_wav_blocks(tmp_path / "none.wav"))
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF....WAVEjunk")
    with pytest.raises(InputFileError):
        list(iter_wav_blocks(bad))
    with pytest.raises(InputFileError, match="analyse_mcap"):
        analyze_file(tmp_path / "run.mcap")
    p = tmp_path / "two.wav"
    wavfile.write(p, RATE, np.zeros((RATE, 2), np.int16))
    with pytest.raises(ParameterError, match="acoustic-channel"):
        analyze_file(p, acoustic_channel=2)
    with pytest.raises(ParameterError, match="mouth-channel"):
        analyze_file(p, acoustic_channel=1, mouth_channel=1)
    with pytest.raises(ArtmouthError, match="missing f1"):
        analyze_file(p)
    empty = tmp_path / "empty.wav"
    wavfile.write(empty, RATE, np.zeros((0, 2), np.int16))
    with pytest.raises(InputFileError, match="no samples"):
        analyze_file(empty, f1_hz=400.0)
