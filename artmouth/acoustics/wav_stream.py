"""A WAV file analysed block by block (:func:`analyze_file`), in the memory of the streaming analyser.

:func:`iter_wav_blocks` reads the blocks (normalised as :func:`.readers.read_wav`); an MCAP run is
analysed by :func:`artmouth.io.acoustic_input.analyse_mcap`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from artmouth.errors import ArtmouthError, InputFileError, ParameterError

from .analysis_settings import AnalysisSettings


def iter_wav_blocks(path: str | Path, block_frames: int = 1 << 18):
    """``(rate_hz, samples[n, channels])`` blocks of a WAV file, normalised as
    :func:`.readers.read_wav` does (integer full scale to [-1, 1), floats as they
    are). 24-bit files, which cannot be mapped, are read whole; a file shorter than its
    header says is refused (:func:`.readers.check_wav_length`)."""
    from scipy.io import wavfile

    from .readers import check_wav_length, read_wav

    p = Path(path)
    check_wav_length(p)  # a file cut short is refused, not analysed as if whole
    try:
        rate, mm = wavfile.read(p, mmap=True)
    except ValueError:
        rate, data = read_wav(p)  # 24-bit: not mappable
        for i in range(0, len(data), block_frames):
            yield rate, data[i:i + block_frames]
        return
    except FileNotFoundError:
        raise InputFileError(f"recording not found: {p}") from None
    except (EOFError, OSError) as e:
        raise InputFileError(f"unsupported or malformed WAV file {p.name}: {e}") from None
    dtype, shape, offset = mm.dtype, mm.shape, mm.offset
    del mm  # never touched: the samples are read block by block below
    n = shape[0]
    ch = 1 if len(shape) == 1 else shape[1]
    with open(p, "rb") as f:
        for i in range(0, n, block_frames):
            m = min(block_frames, n - i)
            f.seek(offset + i * ch * dtype.itemsize)
            data = np.fromfile(f, dtype=dtype, count=m * ch).reshape(m, ch)
            if dtype == np.uint8:
                x = (data.astype(np.float64) - 128.0) / 128.0
            elif np.issubdtype(dtype, np.signedinteger):
                x = data.astype(np.float64) / float(2 ** (8 * dtype.itemsize - 1))
            elif np.issubdtype(dtype, np.floating):
                x = data.astype(np.float64)
            else:
                raise InputFileError(f"unsupported WAV sample type {dtype} in {p.name}")
            yield float(rate), x


def analyze_file(path: str | Path, settings: AnalysisSettings | None = None, *,
                 acoustic_channel: int = 0, mouth_channel: int | None = 1, acoustic_scale: float = 1.0,
                 mouth_scale: float = 1.0, f1_hz: float | None = None, W_m: float | None = None,
                 rho_kg_m3: float | None = None, fingering: str | None = None,
                 mode_frequencies_hz: tuple[float, ...] | None = None):
    """:func:`.readers.load_recording` + :func:`.analysis.analyze`, streamed: a WAV
    or MCAP file is read block by block (a CSV is read whole); same result. ``mouth_channel=None``:
    acoustic-only (no Pm, no theta); ``W_m=None``: Pm without theta."""
    from .readers import _scale, load_recording, note_frequency

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".mcap":
        raise InputFileError(f"{p}: an MCAP run is analysed by artmouth.io.acoustic_input.analyse_mcap "
                             "(artmouth analyze does)")
    if suffix != ".wav":
        from .analysis import analyze

        rec = load_recording(p, acoustic_channel=acoustic_channel, mouth_channel=mouth_channel,
                             acoustic_scale=acoustic_scale, mouth_scale=mouth_scale, f1_hz=f1_hz,
                             W_m=W_m, rho_kg_m3=rho_kg_m3, fingering=fingering,
                             mode_frequencies_hz=mode_frequencies_hz)
        return analyze(rec, settings)
    blocks = iter_wav_blocks(p)
    try:
        rate, first = next(blocks)
    except StopIteration:
        raise InputFileError(f"WAV file {p.name} holds no samples") from None
    nch = first.shape[1]
    for index, option in ((acoustic_channel, "acoustic-channel"), (mouth_channel, "mouth-channel")):
        if index is None and option == "mouth-channel":
            continue
        if not isinstance(index, (int, np.integer)) or not 0 <= index < nch:
            raise ParameterError(option, index, f"0..{nch - 1} ({p.name} has {nch} channel"
                                 f"{'s' if nch != 1 else ''})")
    if acoustic_channel == mouth_channel:
        raise ParameterError("mouth-channel", mouth_channel, "a channel other than the "
                             f"acoustic channel {acoustic_channel}")
    ka, km = _scale(acoustic_scale, "acoustic-scale"), _scale(mouth_scale, "mouth-scale")
    if f1_hz is None and fingering is not None:
        f1_hz = note_frequency(fingering)
    if f1_hz is None:
        raise ArtmouthError(f"missing f1 for {p.name}: give the first pipe-mode frequency "
                            "in Hz (--f1) or a fingering (--fingering)")
    from .stream import StreamAnalyzer  # here: stream.py re-exports this module's functions

    names = [f"channel {i}" for i in range(nch)]
    sa = StreamAnalyzer(rate, None if mouth_channel is None else rate, f1_hz, W_m, rho_kg_m3,
                        mode_frequencies_hz, settings, live=False, source=str(p),
                        meta={"acoustic_channel": names[acoustic_channel],
                              **({"mouth_channel": names[mouth_channel]} if mouth_channel is not None else {}),
                              **({"fingering": fingering} if fingering else {})})
    block = first
    while block is not None:
        sa.feed_acoustic(block[:, acoustic_channel] * ka)
        if mouth_channel is not None:
            sa.feed_mouth(block[:, mouth_channel] * km)
        block = next(blocks, (None, None))[1]
    return sa.finish()


__all__ = ["analyze_file", "iter_wav_blocks"]
