"""Export a run to parquet, CSV or WAV.

* ``parquet`` / ``csv``: one table, ``t_s`` (float64, s since run start) plus the
  chosen signals in stored precision (float32).  Signals of one rate only: the
  control signals (default: all of them) *or* ``p_acoustic_pa``.  Parquet needs
  ``pyarrow`` (zstd-compressed, one row group per ~10 s of data).
* ``wav``: one signal (default ``p_acoustic_pa``) so a person can listen to the
  run, at its own sample rate.  ``wav_format="pcm16"`` (default) writes 16-bit PCM
  normalised so that the largest |value| in the window is 0.99 of full scale
  (the scale, Pa per full scale, is returned and printed by the CLI);
  ``wav_format="float32"`` writes IEEE-float samples in Pa, unscaled (for
  analysis programs; most players clip values beyond +-1).

The run is read in 10 s windows, so memory stays flat for long runs.  Output is
written to ``OUT.partial`` and renamed when complete: a failed export leaves no
half-written file; an existing output is refused unless ``force`` (see
:mod:`artmouth.outputs`).  A run whose summary section is damaged is refused (its
indexes may hide part of the data: ``artmouth recover`` rebuilds them), and a
whole-run export whose row count differs from the run's ``run_end`` count is
refused too, so a partial table is never written silently.

Holes (a run rebuilt by ``artmouth recover`` from a damaged file, or blocks the
writer dropped): the exported samples keep their times, so ``t_s`` jumps over a
hole in a table, and a WAV gets silence (zeros) there so that its timeline stays
the run's.  Every hole in the window is returned in ``gaps`` (``start_s``,
``end_s``, ``duration_s``, ``samples`` missing at the exported rate), with the
holes the recovery recorded past the data's end.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from artmouth import outputs
from artmouth.errors import InputFileError, ParameterError

from . import schemas as S
from .gaps import jumps
from .reader import Run, _check_window, open_run

FORMATS = ("parquet", "csv", "wav")
WAV_FORMATS = ("pcm16", "float32")
_WINDOW_S = 10.0


def export(
    run_path,
    to: str,
    signals=None,
    start_s: float | None = None,
    end_s: float | None = None,
    out=None,
    wav_format: str = "pcm16",
    force: bool = False,
) -> dict:
    """Export ``run_path``; returns ``output``, ``format``, ``rows`` (samples read), ``signals``,
    ``rate_hz``, ``start_s``, ``end_s``, ``size_bytes``, ``gaps`` (and ``pa_full_scale`` for
    PCM WAV, ``silence_samples`` for WAV)."""
    if to not in FORMATS:
        raise ParameterError("to", to, " | ".join(FORMATS))
    if wav_format not in WAV_FORMATS:
        raise ParameterError("wav_format", wav_format, " | ".join(WAV_FORMATS))
    if out is None:
        raise ParameterError("out", None, "an output path")
    if isinstance(signals, str):
        signals = [s.strip() for s in signals.split(",") if s.strip()]
    start_s, end_s = _check_window(start_s, end_s)
    src = run_path.path if isinstance(run_path, Run) else run_path
    outputs.check_output(out, inputs=(src,), force=force)
    run = run_path if isinstance(run_path, Run) else open_run(run_path)
    run.check_integrity()
    topic, names = _choose(run, to, signals)
    rate = _rate(run, topic)
    duration = run.duration_s
    if start_s is not None and duration > 0 and start_s >= duration:
        raise ParameterError("start", start_s, f"< run duration ({duration:g} s)")
    t0 = start_s or 0.0
    t1 = end_s if end_s is not None else max(duration, 0.0) + 1.0  # +1 s: whatever follows

    out = Path(out)
    holes: list[tuple[float, float]] = []
    windows = lambda holes=None: _windows(run, topic, names, t0, t1, rate, holes)  # noqa: E731
    with outputs.atomic_output(out, inputs=(src,), force=force) as tmp:
        if to == "csv":
            rows = _csv(tmp, windows(holes), names)
            extra: dict[str, float | None] = {}
        elif to == "parquet":
            rows = _parquet(tmp, windows(holes), names)
            extra = {}
        else:
            rows, extra = _wav(tmp, windows, names[0], rate, wav_format, t0, holes)
        if start_s is None and end_s is None:
            _check_rows(run, topic, rows)
    return {
        "output": str(out),
        "format": to if to != "wav" else f"wav ({wav_format})",
        "rows": rows,
        "signals": list(names),
        "rate_hz": rate,
        "start_s": t0,
        "end_s": end_s,
        "size_bytes": out.stat().st_size,
        "gaps": _gaps(run, holes, rate, t0, t1),
        **extra,
    }


def _gaps(run: Run, holes: list[tuple[float, float]], rate: float, t0: float, t1: float) -> list[dict]:
    """The holes seen in the exported samples, plus the recorded gaps in ``[t0, t1)`` none of them covers
    (a lost end of the run: no sample follows it)."""
    spans = list(holes)
    for g in run.gaps:
        a, b = float(g["start_s"]), float(g["end_s"])
        if a < t1 and b > t0 and not any(a < hb and b > ha for ha, hb in holes):
            spans.append((max(a, t0), min(b, t1)))
    return [{"start_s": a, "end_s": b, "duration_s": b - a, "samples": round((b - a) * rate)}
            for a, b in sorted(spans)]


def _check_rows(run: Run, topic: str, rows: int) -> None:
    """A whole-run export must hold every sample the writer counted in ``run_end``."""
    key = "acoustic_samples" if topic == S.ACOUSTIC_TOPIC else "control_samples"
    expected = (run.run_end or {}).get(key)
    if isinstance(expected, int) and rows != expected:
        raise InputFileError(f"{run.path}: read {rows} of the {expected} samples its run_end counts; "
                             f"refusing to export part of the run: `artmouth recover {run.path} FIXED.mcap` "
                             "rebuilds it from the data")


def _choose(run: Run, to: str, signals) -> tuple[str, tuple[str, ...]]:
    control = run.signals(S.CONTROL_TOPIC)
    acoustic = run.signals(S.ACOUSTIC_TOPIC)
    if not signals:
        signals = list(acoustic[:1]) if to == "wav" else list(control)
    for s in signals:
        if s not in control and s not in acoustic:
            raise ParameterError("signal", s, f"one of {', '.join(control + acoustic)}")
    in_acoustic = [s for s in signals if s in acoustic]
    if in_acoustic and len(in_acoustic) != len(signals):
        raise ParameterError(
            "signals", ",".join(signals), "signals of one rate: control signals, or p_acoustic_pa alone"
        )
    if to == "wav" and len(signals) != 1:
        raise ParameterError("signals", ",".join(signals), "exactly one signal for WAV")
    topic = S.ACOUSTIC_TOPIC if in_acoustic else S.CONTROL_TOPIC
    counts = {c.topic: c.messages for c in run.channels()}
    if counts.get(topic, 0) == 0:
        what = "acoustic" if topic == S.ACOUSTIC_TOPIC else "control"
        raise InputFileError(f"{run.path}: has no {what} samples (rig without a sounding instrument?)")
    return topic, tuple(dict.fromkeys(signals))


def _rate(run: Run, topic: str) -> float:
    for c in run.channels():
        if c.topic == topic and c.sample_rate_hz:
            return c.sample_rate_hz
    raise InputFileError(f"{run.path}: {topic} has no sample rate")


def _windows(run: Run, topic: str, names, t0: float, t1: float, rate: float, holes: list | None = None):
    """Yield ``(t_s, {name: array})`` over successive 10 s windows; append the ``(start_s, end_s)`` of
    each hole in the samples (from ``t0`` on) to ``holes``."""
    a = t0
    last = t0 - 1.0 / rate  # a sample at t0 follows it without a hole
    while a < t1:
        b = min(a + _WINDOW_S, t1)
        ts: list[np.ndarray] = []
        parts: dict[str, list[np.ndarray]] = {k: [] for k in names}
        for t, arrays, _ in run.iter_blocks(topic, a, b, names):
            ts.append(t)
            for k in names:
                parts[k].append(arrays[k])
        if ts:
            t = np.concatenate(ts)
            if holes is not None:
                holes.extend(jumps(t, rate, before=last))
            last = float(t[-1])
            yield t, {k: np.concatenate(v) for k, v in parts.items()}
        a = b


def _csv(path: Path, windows, names) -> int:
    import pandas as pd  # here only: the package's commands that never write CSV do not import it

    rows = 0
    with open(path, "w", newline="") as f:
        header = True
        for t, arrays in windows:
            pd.DataFrame({"t_s": t, **arrays}).to_csv(f, index=False, header=header)
            header = False
            rows += len(t)
        if header:  # nothing in the window: still a valid CSV with its header
            f.write(",".join(("t_s",) + tuple(names)) + "\n")
    return rows


def _parquet(path: Path, windows, names) -> int:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParameterError("to", "parquet", "csv or wav (parquet needs the pyarrow package)") from None
    schema = pa.schema([("t_s", pa.float64())] + [(k, pa.float32()) for k in names])
    rows = 0
    with pq.ParquetWriter(path, schema, compression="zstd") as w:
        for t, arrays in windows:
            w.write_table(pa.table({"t_s": t, **arrays}, schema=schema))
            rows += len(t)
    return rows


def _wav(path: Path, windows, name: str, rate: float, fmt: str, t0: float, holes: list):
    """Write the WAV; returns ``(samples read, extra)``.  Holes become silence: frame ``k`` always
    holds the sample of index ``ceil(t0 * fs) + k``, so the WAV keeps the run's timeline."""
    fs = int(round(rate))
    if abs(fs - rate) > 1e-9 * rate or fs <= 0:
        raise ParameterError("sample rate", rate, "an integer number of Hz for WAV")
    scale = 1.0
    extra = {}
    if fmt == "pcm16":
        peak = 0.0
        for _, arrays in windows():
            a = arrays[name]
            finite = a[np.isfinite(a)]
            if finite.size:
                peak = max(peak, float(np.abs(finite).max()))
        scale = 0.99 * 32767.0 / peak if peak > 0 else 1.0
        extra = {"pa_full_scale": (32767.0 / scale) if peak > 0 else None, "peak_pa": peak}
    width = 2 if fmt == "pcm16" else 4
    n = read = 0
    first = int(np.ceil(t0 * fs - 1e-6))  # the index of frame 0
    with open(path, "wb") as f:
        f.write(_wav_header(fs, width, fmt, 0))
        for t, arrays in windows(holes):
            a = np.asarray(arrays[name], np.float64)
            a = np.where(np.isfinite(a), a, 0.0)
            if fmt == "pcm16":
                data = np.clip(np.round(a * scale), -32768, 32767).astype("<i2")
            else:
                data = a.astype("<f4")
            read += len(data)
            frames = np.rint(t * fs).astype(np.int64) - first - n  # where each sample goes from here on
            if len(frames) and (frames[0] != 0 or frames[-1] != len(frames) - 1):  # a hole: silence in it
                padded = np.zeros(int(frames[-1]) + 1, data.dtype)
                padded[frames] = data
                data = padded
            n += len(data)
            if n * width > 0xFFFFFFFF - 64:
                raise ParameterError("window", f"{n / fs:g} s", "less than 4 GiB of WAV data: export a shorter window")
            f.write(data.tobytes())
        f.seek(0)
        f.write(_wav_header(fs, width, fmt, n))
    return read, {**extra, "silence_samples": n - read}


def _wav_header(fs: int, width: int, fmt: str, n: int) -> bytes:
    data_bytes = n * width
    if fmt == "pcm16":
        fmt_chunk = struct.pack("<4sIHHIIHH", b"fmt ", 16, 1, 1, fs, fs * width, width, 8 * width)
        fact = b""
    else:  # IEEE float: fmt chunk with cbSize = 0, and the 'fact' chunk non-PCM data requires
        fmt_chunk = struct.pack("<4sIHHIIHHH", b"fmt ", 18, 3, 1, fs, fs * width, width, 8 * width, 0)
        fact = struct.pack("<4sII", b"fact", 4, n)
    body = b"WAVE" + fmt_chunk + fact + struct.pack("<4sI", b"data", data_bytes)
    return struct.pack("<4sI", b"RIFF", len(body) + data_bytes) + body
