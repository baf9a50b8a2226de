"""The front door of an artmouth MCAP run (or of one kept in memory): opened once, analysed streamed.

:func:`open_mcap` opens a run file (every command and report that reads a run opens it here);
:func:`stream_run` analyses an open :class:`artmouth.io.recorded.RecordedRun` (a file's or a memory
run) window by window through :class:`artmouth.acoustics.stream.StreamAnalyzer`, the analysis
``artmouth analyze``, the reports and the campaigns share. :func:`recording_from_run` is the whole-array
view of an open run, for the fits that need all samples at once (``artmouth calibrate``, ``--pm-from``).
The instrument (f1, W, rho, pipe modes, its control variable) is decided by
:func:`artmouth.acoustics.control_variable.resolve_instrument`, here as for any other recording.

Uses the run's ``/acoustic`` (``t_s``, ``p_acoustic_pa``) and ``/control`` (``t_s``,
``pm_measured_pa``, ``target_pa``) signals and ``metadata["instrument"]``. Both signals are cut to
their common start; ``meta["t0_s"]`` keeps that start.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from artmouth.acoustics.control_variable import ResolvedInstrument, resolve_instrument
from artmouth.acoustics.recording import Recording
from artmouth.errors import ArtmouthError, InputFileError
from artmouth.io.recorded import RecordedRun

if TYPE_CHECKING:
    from artmouth.io.reader import Run

ACOUSTIC_TOPIC, CONTROL_TOPIC = "/acoustic", "/control"  #: the run file's topics


class NoAcousticSignal(InputFileError):
    """The run holds no acoustic samples (a rig without a microphone, or a silent instrument)."""


def _rate(t: np.ndarray, what: str, source: str) -> float:
    if len(t) < 2:
        raise InputFileError(f"{source}: {what} has {len(t)} samples; need at least 2")
    step = float(np.median(np.diff(t)))
    if not step > 0:
        raise InputFileError(f"{source}: {what} times do not increase")
    return 1.0 / step


def _column(df, name: str, what: str, source: str) -> np.ndarray:
    if name not in df.columns:
        raise InputFileError(f"{source}: {what} has no column {name!r} "
                             f"(columns: {', '.join(map(str, df.columns))})")
    return df[name].to_numpy(dtype=np.float64)


def run_modulation_hz(meta: dict) -> list[float]:
    """The modulation frequencies a run imposed on the mouth pressure (Hz): the controller's dither
    when it was on. Their sidebands k f0 +- j fm are not quasi-periodicity (:mod:`artmouth.acoustics.regimes`)."""
    c = meta.get("controller") or {}
    f, a = c.get("dither_frequency_hz"), c.get("dither_amplitude_v")
    if isinstance(f, (int, float)) and f > 0 and isinstance(a, (int, float)) and a > 0 \
            and c.get("dither_shape", "sine") != "none":
        return [float(f)]
    return []


def open_mcap(path: str | Path) -> Run:
    """Open an artmouth MCAP run for reading: the one opener of a run file. Errors name the file
    (missing, a directory, unreadable); close the run when done."""
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: run file not found")
    if p.is_dir():
        raise InputFileError(f"{p}: is a directory, not a run file")
    from artmouth.io import open_run

    try:
        return open_run(p)
    except ArtmouthError:
        raise
    except (OSError, ValueError) as e:
        raise InputFileError(f"{p}: cannot read the run ({e})") from None


def close_run(run: RecordedRun) -> None:
    """Free an opened run (a memory run's :meth:`close`; a file's :class:`~artmouth.io.reader.Run` holds
    no handle)."""
    close = getattr(run, "close", None)
    if callable(close):
        close()


def run_instrument(run: RecordedRun, **overrides) -> ResolvedInstrument:
    """The instrument of an open run: its metadata with ``overrides`` (f1_hz, W_m, rho_kg_m3,
    fingering, mode_frequencies_hz) given precedence (:func:`resolve_instrument`)."""
    return resolve_instrument(run.metadata, **overrides)


def _meta(run: RecordedRun, inst: ResolvedInstrument, t0: float) -> dict:
    return {**inst.labels, "modulation_hz": run_modulation_hz(dict(run.metadata or {})), "t0_s": t0,
            "environment": inst.environment}


def recording_from_run(run: RecordedRun, *, source: str = "<mcap run>", **overrides) -> Recording:
    """The whole-array Recording of an open run; ``overrides`` (f1_hz, W_m, rho_kg_m3, fingering,
    mode_frequencies_hz) take precedence over the metadata."""
    inst = run_instrument(run, **overrides)
    ac, ct = run.acoustic(), run.control()
    t_ac = _column(ac, "t_s", "acoustic data", source)
    p_ac = _column(ac, "p_acoustic_pa", "acoustic data", source)
    t_ct = _column(ct, "t_s", "control data", source)
    pm = _column(ct, "pm_measured_pa", "control data", source)
    target = ct["target_pa"].to_numpy(dtype=np.float64) if "target_pa" in ct.columns else None
    if len(t_ac) == 0:
        raise NoAcousticSignal(f"{source}: the run has no acoustic signal (silent rig?)")
    t0 = max(float(t_ac[0]), float(t_ct[0]) if len(t_ct) else float(t_ac[0]))
    ia, ic = np.searchsorted(t_ac, t0 - 1e-12), np.searchsorted(t_ct, t0 - 1e-12)
    # f1 and W may still be None here: Recording rejects that ("missing f1 (Hz): it is required")
    return Recording(
        p_ac[ia:], _rate(t_ac, "acoustic data", source), pm[ic:],
        _rate(t_ct, "control data", source), cast(float, inst.f1_hz), cast(float, inst.W_m),
        inst.rho_kg_m3, mode_frequencies_hz=inst.mode_frequencies_hz,
        target_pa=None if target is None else target[ic:], source=source, meta=_meta(run, inst, t0))


class _MedianStep:
    """The median of the successive differences of a time stream, exactly as
    ``np.median(np.diff(t))`` on the whole stream (a histogram of the few distinct
    step values, not the times)."""

    def __init__(self) -> None:
        self.counts: dict[float, int] = {}
        self.last: float | None = None
        self.n_t = 0

    def add(self, t: np.ndarray) -> None:
        if not len(t):
            return
        self.n_t += len(t)
        d = np.diff(np.concatenate(([self.last], t)) if self.last is not None else t)
        self.last = float(t[-1])
        vals, counts = np.unique(d, return_counts=True)
        for v, c in zip(vals.tolist(), counts.tolist(), strict=False):
            self.counts[v] = self.counts.get(v, 0) + c

    def rate(self, what: str, source: str) -> float:
        if self.n_t < 2:
            raise InputFileError(f"{source}: {what} has {self.n_t} samples; need at least 2")
        vals = sorted(self.counts)
        cum = np.cumsum([self.counts[v] for v in vals])
        n = int(cum[-1])

        def at(i):
            return vals[int(np.searchsorted(cum, i, side="right"))]

        step = at(n // 2) if n % 2 else float(np.mean(np.array([at(n // 2 - 1), at(n // 2)])))
        if not step > 0:
            raise InputFileError(f"{source}: {what} times do not increase")
        return 1.0 / step


def _windows(run: RecordedRun, topic: str, signals: list[str], window_s: float):
    """``(t, {signal: array})`` of a topic, read window by window (half-open windows of ``window_s``,
    the first and the last open-ended, so every sample is read once; bounded memory)."""
    duration = float(run.duration_s or 0.0)
    n = max(1, int(np.ceil(duration / window_s)) + 1)
    for w in range(n):
        start = None if w == 0 else w * window_s
        end = None if w == n - 1 else (w + 1) * window_s
        if topic == ACOUSTIC_TOPIC:
            arrays = run.acoustic_arrays(start, end)
        else:
            arrays = run.control_arrays(start, end, signals=[k for k in signals if k in run.signals(topic)])
        t = arrays.get("t_s")
        if t is not None and len(t):
            yield t, arrays


def stream_run(run: RecordedRun, settings=None, *, source: str = "<mcap run>", window_s: float = 5.0,
               **overrides):
    """The analysis of an open run (a file's or one kept in memory), read window by window
    (:func:`_windows`): the same result as ``analyze(recording_from_run(run))`` in bounded memory.
    ``overrides`` (f1_hz, W_m, rho_kg_m3, fingering, mode_frequencies_hz) take precedence over the
    metadata; without W no theta. Two passes: the first finds each topic's start and sample rate, the second feeds the
    analyser; a run file whose streams are contiguous takes one (:func:`artmouth.io.run_stream.stream_file`)."""
    from artmouth.acoustics.stream import StreamAnalyzer

    inst = run_instrument(run, **overrides)

    def analyzer(fs: float, fs_pm: float, t0: float):
        if inst.f1_hz is None:
            raise ArtmouthError("missing f1 (Hz): it is required")
        return StreamAnalyzer(fs, fs_pm, inst.f1_hz, inst.W_m, inst.rho_kg_m3, inst.mode_frequencies_hz, settings,
                              live=False, source=source, meta=_meta(run, inst, t0))

    from artmouth.io.reader import Run

    if isinstance(run, Run):  # a run file: one pass when its streams are contiguous (the same result)
        from artmouth.io.run_stream import stream_file

        result = stream_file(run, analyzer, source)
        if result is not None:
            return result
    steps: dict[str, _MedianStep] = {}
    first: dict[str, float] = {}
    for topic, sig in ((ACOUSTIC_TOPIC, ["p_acoustic_pa"]), (CONTROL_TOPIC, ["pm_measured_pa"])):
        m = _MedianStep()
        for t, _ in _windows(run, topic, sig, window_s):
            first.setdefault(topic, float(t[0]))
            m.add(t)
        steps[topic] = m
    if ACOUSTIC_TOPIC not in first:
        raise NoAcousticSignal(f"{source}: the run has no acoustic signal (silent rig?)")
    fs = steps[ACOUSTIC_TOPIC].rate("acoustic data", source)
    fs_pm = steps[CONTROL_TOPIC].rate("control data", source)
    t0 = max(first[ACOUSTIC_TOPIC], first.get(CONTROL_TOPIC, first[ACOUSTIC_TOPIC]))
    sa = analyzer(fs, fs_pm, t0)
    cut = t0 - 1e-12
    ac = _windows(run, ACOUSTIC_TOPIC, ["p_acoustic_pa"], window_s)
    ct = _windows(run, CONTROL_TOPIC, ["pm_measured_pa", "target_pa"], window_s)
    # interleave by time so that live-style state stays small
    ac_t, ct_t = 0.0, 0.0
    ac_done = ct_done = False
    while not (ac_done and ct_done):
        if not ac_done and (ct_done or ac_t <= ct_t):
            blk = next(ac, None)
            if blk is None:
                ac_done = True
                continue
            t, a = blk
            i = int(np.searchsorted(t, cut))
            if i < len(t):
                sa.feed_acoustic(a["p_acoustic_pa"][i:].astype(np.float64))
            ac_t = float(t[-1])
        else:
            blk = next(ct, None)
            if blk is None:
                ct_done = True
                continue
            t, a = blk
            i = int(np.searchsorted(t, cut))
            if i < len(t):
                target = a.get("target_pa")
                sa.feed_mouth(a["pm_measured_pa"][i:].astype(np.float64),
                              None if target is None else target[i:].astype(np.float64))
            ct_t = float(t[-1])
    return sa.finish()


def analyse_mcap(path: str | Path, settings=None, **overrides):
    """Open an MCAP run (:func:`open_mcap`) and analyse it streamed (:func:`stream_run`)."""
    run = open_mcap(path)
    try:
        return stream_run(run, settings, source=str(path), **overrides)
    finally:
        close_run(run)


def acoustic_segment(path: str | Path, t0_s: float, t1_s: float, rate_hz: float, start_s: float) -> np.ndarray:
    """The acoustic samples (Pa) ``round(t0_s rate) .. round(t1_s rate)`` (exclusive) of an MCAP run counted
    from its analysed start ``start_s`` (s, run time; the result's ``t0_s``), read from that window only."""
    half = 0.5 / rate_hz
    run = open_mcap(path)
    try:
        a = run.acoustic_arrays(start_s + round(t0_s * rate_hz) / rate_hz - half,
                                start_s + round(t1_s * rate_hz) / rate_hz - half)
    finally:
        close_run(run)
    return np.asarray(a["p_acoustic_pa"], dtype=np.float64)


def recording_with_mouth_from_run(path: str | Path, run_path: str | Path, *, acoustic_channel: int = 0,
                                  acoustic_scale: float = 1.0, on_warning: Callable[[str], None] | None = None,
                                  **overrides) -> Recording:
    """The acoustic pressure of a WAV or CSV (``artmouth export --to wav`` writes one, or a separate
    recorder) with the mouth pressure, f1, W and rho of the MCAP run it was recorded with.

    A WAV starts at the run's t = 0; a CSV's time column is read on the run's clock (s). Both signals
    are cut to the time span they share; spans that do not overlap are refused, and a WAV (or a CSV
    starting at 0) whose duration differs from the run's by more than 1 % is reported through
    ``on_warning``. Each keeps its own sample rate. An integer WAV is normalised to full scale, so
    give ``acoustic_scale`` (Pa at full scale: ``export`` prints it), or export ``--wav-format float32``.
    """
    import dataclasses

    from artmouth.acoustics.readers import _scale, read_csv_timed, read_wav

    p = Path(path)
    if not p.exists():
        raise InputFileError(f"recording not found: {p}")
    if p.suffix.lower() == ".wav":
        rate, data = read_wav(p)
        start = 0.0
    elif p.suffix.lower() in (".csv", ".txt"):
        rate, data, _, start = read_csv_timed(p)
    else:
        raise InputFileError(f"{p}: --pm-from takes a WAV or CSV recording, got {p.suffix or 'no suffix'}")
    if not 0 <= acoustic_channel < data.shape[1]:
        raise InputFileError(f"{p}: --acoustic-channel {acoustic_channel} does not exist "
                             f"(the file has {data.shape[1]} channel(s))")
    run = open_mcap(run_path)
    try:
        base = recording_from_run(run, source=str(run_path), **overrides)
    finally:
        close_run(run)
    acoustic = data[:, acoustic_channel] * _scale(acoustic_scale, "--acoustic-scale")
    t0 = float(base.meta["t0_s"])
    base_pm, base_rate = base.pressure()
    run_s, rec_s = len(base_pm) / base_rate, len(acoustic) / rate
    lo, hi = max(start, t0), min(start + rec_s, t0 + run_s)
    if not hi > lo:
        raise InputFileError(f"--pm-from {run_path}: the run spans {t0:.6g}..{t0 + run_s:.6g} s, {p.name} "
                             f"{start:.6g}..{start + rec_s:.6g} s: they do not overlap (allowed: a recording "
                             "during the run; a CSV's times are the run's clock, a WAV starts at its t = 0)")
    if start == 0.0 and abs(rec_s - run_s) > 0.01 * run_s and on_warning is not None:
        on_warning(f"{p.name} lasts {rec_s:.6g} s, the run {Path(run_path).name} {run_s:.6g} s "
                   f"({100 * abs(rec_s - run_s) / run_s:.0f} % apart) and it has no time offset: both taken to "
                   f"start at the run's t = 0, analysing the {hi - lo:.6g} s they share")
    ia, ib = int(round((lo - start) * rate)), int(round((hi - start) * rate))
    ma, mb = int(round((lo - t0) * base_rate)), int(round((hi - t0) * base_rate))
    target = None if base.target_pa is None else base.target_pa[ma:mb]
    return dataclasses.replace(base, acoustic_pa=np.ascontiguousarray(acoustic[ia:ib], dtype=np.float64),
                               acoustic_rate_hz=float(rate), mouth_pa=base_pm[ma:mb], target_pa=target,
                               meta={**base.meta, "t0_s": lo},
                               source=f"{p} (mouth pressure from {run_path})")
