"""Recordings made elsewhere: WAV (multichannel, integer or float) and CSV readers.

Integer WAV samples are normalised to [-1, 1) of full scale, float samples are taken
as they are; each channel is then multiplied by its scale (Pa per unit). Channels
are numbered from 0. A CSV has a header, a first column of times in s (named t, t_s,
time or time_s) and one column per channel.
"""

from __future__ import annotations

import re
import struct
import wave
from pathlib import Path

import numpy as np

from artmouth.errors import ArtmouthError, InputFileError, ParameterError

from .recording import RHO_DEFAULT, Recording

_TIME_NAMES = {"t", "t_s", "time", "time_s", "seconds"}
_NOTE = re.compile(r"^([A-Ga-g])([#b]?)(-?\d)$")
_SEMITONE = {"C": -9, "D": -7, "E": -5, "F": -4, "G": -2, "A": 0, "B": 2}


def note_frequency(name: str, a4_hz: float = 440.0) -> float:
    """Equal-tempered frequency (Hz) of a fingering named by its note, e.g. "G4" ->
    392.0 Hz, "Eb5" -> 622.3 Hz."""
    m = _NOTE.match(str(name).strip())
    if not m:
        raise ParameterError("fingering", name, "a note name such as G4, Eb5 or F#4")
    letter, accidental, octave = m.groups()
    n = _SEMITONE[letter.upper()] + {"#": 1, "b": -1, "": 0}[accidental] + 12 * (int(octave) - 4)
    return round(a4_hz * 2 ** (n / 12), 2)


def _channel(data: np.ndarray, index: int, option: str, path: Path) -> np.ndarray:
    n = data.shape[1]
    if not isinstance(index, (int, np.integer)) or not 0 <= index < n:
        raise ParameterError(option, index, f"0..{n - 1} ({path.name} has {n} channel"
                             f"{'s' if n != 1 else ''})")
    return data[:, index]


def _scale(value: float, option: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v == 0:
        raise ParameterError(option, value, "a finite non-zero number (Pa per unit)")
    return v


def check_wav_length(path: str | Path) -> None:
    """Refuse a WAV whose header declares more sample data than the file holds (a recording or copy cut
    short): the RIFF (or RIFX, RF64 with its ``ds64`` sizes) ``data`` chunk size against the file size.
    scipy warns and libsndfile clamps silently: either would analyse the part as if it were the whole."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            size = f.seek(0, 2)
            f.seek(0)
            head = f.read(12)
            if len(head) < 12 or head[8:12] != b"WAVE" or head[:4] not in (b"RIFF", b"RIFX", b"RF64"):
                return  # not a RIFF WAV: the reader says what it is
            end = "<" if head[:4] != b"RIFX" else ">"
            pos, ds64_data, block_align, rate = 12, None, 0, 0
            while pos + 8 <= size:
                f.seek(pos)
                cid, n = struct.unpack(end + "4sI", f.read(8))
                body = f.read(min(n, 28))
                if cid == b"ds64" and len(body) >= 16:
                    ds64_data = struct.unpack("<Q", body[8:16])[0]
                elif cid == b"fmt " and len(body) >= 14:
                    rate = struct.unpack(end + "I", body[4:8])[0]
                    block_align = struct.unpack(end + "H", body[12:14])[0]
                elif cid == b"data":
                    declared = ds64_data if head[:4] == b"RF64" and n == 0xFFFFFFFF and ds64_data else n
                    held = size - (pos + 8)
                    if held < declared:
                        raise InputFileError(f"truncated WAV file {p.name}: its header declares "
                                             f"{_wav_amount(declared, block_align, rate)} of samples, the file "
                                             f"holds {_wav_amount(held, block_align, rate)} (a recording or copy "
                                             "cut short?)")
                    return
                pos += 8 + n + (n & 1)
    except FileNotFoundError:
        raise InputFileError(f"recording not found: {p}") from None
    except OSError as e:
        raise InputFileError(f"cannot read {p}: {e.strerror or e}") from None


def _wav_amount(n_bytes: int, block_align: int, rate: int) -> str:
    if block_align and rate:
        return f"{n_bytes // block_align} frames ({n_bytes // block_align / rate:.4g} s)"
    return f"{n_bytes} bytes"


def read_wav(path: str | Path) -> tuple[float, np.ndarray]:
    """``(rate_hz, samples[n, channels])`` normalised to full scale (float64); a WAV cut short is refused
    (:func:`check_wav_length`)."""
    from scipy.io import wavfile

    p = Path(path)
    check_wav_length(p)
    try:
        rate, data = wavfile.read(p, mmap=False)
    except FileNotFoundError:
        raise InputFileError(f"recording not found: {p}") from None
    except (ValueError, EOFError, wave.Error) as e:
        raise InputFileError(f"unsupported or malformed WAV file {p.name}: {e} "
                             "(supported: PCM 8/16/24/32-bit integer, 32/64-bit float)") from None
    except OSError as e:
        raise InputFileError(f"cannot read {p}: {e.strerror or e}") from None
    data = np.asarray(data)
    if data.ndim == 1:
        data = data[:, None]
    if data.dtype == np.uint8:
        x = (data.astype(np.float64) - 128.0) / 128.0
    elif np.issubdtype(data.dtype, np.signedinteger):
        x = data.astype(np.float64) / float(2 ** (8 * data.dtype.itemsize - 1))
    elif np.issubdtype(data.dtype, np.floating):
        x = data.astype(np.float64)
    else:
        raise InputFileError(f"unsupported WAV sample type {data.dtype} in {p.name}")
    return float(rate), x


def read_csv(path: str | Path) -> tuple[float, np.ndarray, list[str]]:
    """``(rate_hz, samples[n, channels], channel_names)`` of a CSV with a time column."""
    rate, values, names, _ = read_csv_timed(path)
    return rate, values, names


def read_csv_timed(path: str | Path) -> tuple[float, np.ndarray, list[str], float]:
    """:func:`read_csv` and the time of the first sample (s, the file's clock)."""
    import pandas as pd

    p = Path(path)
    try:
        df = pd.read_csv(p)
    except FileNotFoundError:
        raise InputFileError(f"recording not found: {p}") from None
    except (ValueError, OSError, pd.errors.ParserError) as e:
        raise InputFileError(f"cannot read CSV {p.name}: {str(e).splitlines()[0]}") from None
    cols = [str(c).strip() for c in df.columns]
    if not cols or cols[0].lower() not in _TIME_NAMES:
        raise InputFileError(f"CSV {p.name}: first column must be the time in s, named one of "
                             f"{sorted(_TIME_NAMES)}; found {cols[0] if cols else 'no column'!r}")
    if len(cols) < 2:
        raise InputFileError(f"CSV {p.name} has no data column after the time column")
    try:
        values = df.to_numpy(dtype=np.float64)
    except ValueError:
        raise InputFileError(f"CSV {p.name} holds non-numeric values") from None
    t = values[:, 0]
    if len(t) < 2 or not np.all(np.isfinite(t)):
        raise InputFileError(f"CSV {p.name}: the time column needs >= 2 finite values")
    dt = np.diff(t)
    step = float(np.median(dt))
    if step <= 0 or np.max(np.abs(dt - step)) > 0.01 * step:
        raise InputFileError(f"CSV {p.name}: times are not evenly spaced (median step {step:g} s)")
    return 1.0 / step, values[:, 1:], cols[1:], float(t[0])


def load_recording(path: str | Path, *, acoustic_channel: int = 0, mouth_channel: int | None = 1,
                   acoustic_scale: float = 1.0, mouth_scale: float = 1.0,
                   f1_hz: float | None = None, W_m: float | None = None,
                   rho_kg_m3: float | None = None, fingering: str | None = None,
                   mode_frequencies_hz: tuple[float, ...] | None = None) -> Recording:
    """Read a WAV or CSV recording into a Recording (an MCAP run:
    :func:`artmouth.io.acoustic_input.recording_from_run`)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".mcap":
        raise InputFileError(f"{p}: an MCAP run is read through artmouth.io.acoustic_input.open_mcap "
                             "(artmouth analyze does)")
    if suffix == ".wav":
        rate, data = read_wav(p)
        names = [f"channel {i}" for i in range(data.shape[1])]
    elif suffix in (".csv", ".txt"):
        rate, data, names = read_csv(p)
    else:
        raise InputFileError(f"unsupported recording type {suffix or '(none)'!r} for {p.name}: "
                             "use .wav, .csv or .mcap")
    if acoustic_channel == mouth_channel:
        raise ParameterError("mouth-channel", mouth_channel, "a channel other than the "
                             f"acoustic channel {acoustic_channel}")
    ac = _channel(data, acoustic_channel, "acoustic-channel", p) * _scale(acoustic_scale,
                                                                          "acoustic-scale")
    pm = None if mouth_channel is None else \
        _channel(data, mouth_channel, "mouth-channel", p) * _scale(mouth_scale, "mouth-scale")
    if f1_hz is None and fingering is not None:
        f1_hz = note_frequency(fingering)
    if f1_hz is None:
        raise ArtmouthError(f"missing f1 for {p.name}: give the first pipe-mode frequency "
                            "in Hz (--f1) or a fingering (--fingering)")
    return Recording(ac, rate, pm, None if pm is None else rate, f1_hz, W_m,
                     RHO_DEFAULT if rho_kg_m3 is None else rho_kg_m3,
                     mode_frequencies_hz=mode_frequencies_hz, source=str(p),
                     meta={"acoustic_channel": names[acoustic_channel],
                           **({"mouth_channel": names[mouth_channel]} if mouth_channel is not None else {}),
                           **({"fingering": fingering} if fingering else {})})
