"""The one front door: any recording file (and a separate pressure log) as calibrated blocks for the
streaming analyzer.

:func:`open_source` opens a file through :mod:`.channel_files` (audio, TDMS, HDF5, MATLAB, CSV), picks
the acoustic and the mouth-pressure channels by name or index, and :meth:`SoundSource.blocks` yields
``(acoustic_pa, mouth_pa or None)`` blocks of ``block_s`` seconds, each channel at its own rate, in
bounded memory (a v5 MATLAB file and a CSV are held whole). A separate pressure log
(:class:`PressureLog`) is read on its own clock, mapped onto the sound's with
``t_log = offset_s + t_sound * (1 + drift_ppm * 1e-6)`` and resampled (linear interpolation) at its
own rate onto the sound's clock; only the span both cover is analysed. :func:`analyze_path` feeds
:class:`artmouth.acoustics.stream.StreamAnalyzer` (an MCAP run goes to
:func:`artmouth.io.acoustic_input.analyse_mcap`), :func:`align` measures the offset and drift (the alignment aid).

Lives in the I/O layer (unit ``sources``): it reads files (libsndfile, npTDMS, h5py) and dispatches to the MCAP reader,
neither of which the acoustics (computation, a lower layer) may import.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from artmouth.acoustics.calibration import CALIBRATED, UNCALIBRATED
from artmouth.acoustics.channel_checks import ChannelChecks
from artmouth.acoustics.control_variable import resolve_instrument
from artmouth.errors import ArtmouthError, InputFileError, ParameterError

from .channel_files import ChannelFile, open_channels

#: the mouth channel when none is named: the second channel of a file that has two or more
AUTO = "auto"


@dataclass(frozen=True)
class PressureLog:
    """A separate mouth-pressure log: file, channel (name or index), its clock against the sound's
    (``offset_s``, s; ``drift_ppm``), and its rate when the file does not state one (Hz)."""

    path: Path
    channel: str | int | None = None
    offset_s: float = 0.0
    drift_ppm: float = 0.0
    rate_hz: float | None = None


@dataclass(frozen=True)
class Calibration:
    """Pa per raw unit of the microphone (None: uncalibrated, 1 unit = full scale) and how it was found;
    the mouth sensor's ``Pa = gain * raw + offset_pa``, then the mean over the first ``zero_s`` s
    (a stretch at zero pressure) subtracted when given."""

    acoustic_pa_per_unit: float | None = None
    acoustic_note: str = ""
    mouth_gain: float = 1.0
    mouth_offset_pa: float = 0.0
    mouth_zero_s: float | None = None

    @property
    def level_reference(self) -> str:
        return UNCALIBRATED if self.acoustic_pa_per_unit is None else CALIBRATED


def _finite(option: str, value, allow_zero: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(option, value, "a finite number") from None
    if not math.isfinite(v) or (not allow_zero and v == 0):
        raise ParameterError(option, value, "a finite number" + ("" if allow_zero else " other than 0"))
    return v


class SoundSource:
    """An opened recording (see the module docstring). ``span_s``: the analysed span (s from the
    sound's first sample); ``warnings()`` after :meth:`blocks` has run: the channel checks."""

    def __init__(self, path: str | Path, acoustic: str | int = 0, mouth: str | int | None = AUTO,
                 pressure_log: PressureLog | None = None, rate_hz: float | None = None,
                 calibration: Calibration | None = None, block_s: float = 5.0,
                 on_warning: Callable[[str], None] | None = None):
        self.path = Path(path)
        self.cal = calibration or Calibration()
        self.block_s = block_s
        self.on_warning = on_warning or (lambda m: None)
        self.f: ChannelFile = open_channels(self.path, rate_hz)
        self.log_file: ChannelFile | None = None
        try:
            self._setup(acoustic, mouth, pressure_log, rate_hz)
        except BaseException:
            self.close()
            raise

    def _setup(self, acoustic, mouth, log, rate_hz) -> None:
        f = self.f
        self.ia = f.index(acoustic, "--acoustic-channel")
        self.fs = f.rates[self.ia]
        self.n_ac = f.lengths[self.ia]
        if self.n_ac == 0:
            raise InputFileError(f"{self.path.name}: channel {f.names[self.ia]!r} holds no samples")
        self.log = log
        self.im: int | None = None
        self.mouth_file: ChannelFile | None = None
        self.fs_m: float | None = None
        if log is not None:
            if mouth not in (None, AUTO):
                raise ParameterError("--mouth-channel", mouth, "no mouth channel with --pm-log (the log gives Pm)")
            self.log_file = open_channels(log.path, log.rate_hz or rate_hz)
            self.mouth_file = self.log_file
            self.im = self.log_file.index(log.channel if log.channel is not None else 0, "--pm-channel")
        elif mouth == AUTO:
            self.im = 1 if len(f.names) > 1 and self.ia != 1 else (0 if len(f.names) > 1 and self.ia != 0 else None)
            if self.im is not None:  # the auto-picked channel needs a sample rate too (one error line)
                self.im = f.index(self.im, "--mouth-channel")
            self.mouth_file = f if self.im is not None else None
        elif mouth is not None:
            self.im = f.index(mouth, "--mouth-channel")
            if self.im == self.ia:
                raise ParameterError("--mouth-channel", mouth, f"a channel other than the acoustic channel "
                                     f"{f.names[self.ia]!r}")
            self.mouth_file = f
        T = self.n_ac / self.fs
        lo, hi = 0.0, T
        if self.mouth_file is not None and self.im is not None:
            mf = self.mouth_file
            self.fs_m = mf.rates[self.im]
            n_m = mf.lengths[self.im]
            if n_m < 2:
                raise InputFileError(f"{mf.path.name}: mouth channel {mf.names[self.im]!r} has {n_m} samples")
            if log is None:
                hi = min(T, n_m / self.fs_m)
            else:
                a, b = self._log_span(n_m)
                lo, hi = max(0.0, a), min(T, b)
                if not hi > lo:
                    raise InputFileError(
                        f"--pm-log {log.path.name} covers {a:.6g}..{b:.6g} s of {self.path.name}'s clock, the "
                        f"sound 0..{T:.6g} s: they do not overlap (allowed: a log during the sound; shift it with "
                        "--pm-offset, or measure the offset with `artmouth align`)")
                if hi - lo < T - max(0.05, 0.01 * T):
                    self.on_warning(f"--pm-log {log.path.name} covers {hi - lo:.6g} s of the {T:.6g} s of "
                                    f"{self.path.name}: analysing the {lo:.6g}..{hi:.6g} s they share")
        else:
            self.fs_m = None
        self.span_s = (lo, hi)
        self.zero_pa = 0.0
        if self.cal.mouth_zero_s is not None and self.mouth_file is not None:
            z = self._mouth_at(0, max(2, int(round(self.cal.mouth_zero_s * (self.fs_m or 1)))))[0]
            self.zero_pa = float(np.mean(z))
        full = self.mouth_file.full_scale[self.im] if self.mouth_file is not None and self.im is not None else None
        same = self.mouth_file is f and self.fs_m == self.fs
        self.checks = ChannelChecks(self.mouth_name or "", full, self.fs if same else None)

    # ------------------------------------------------------------------ description
    @property
    def names(self) -> list[str]:
        return list(self.f.names)

    @property
    def acoustic_name(self) -> str:
        return self.f.names[self.ia]

    @property
    def mouth_name(self) -> str | None:
        if self.mouth_file is None or self.im is None:
            return None
        name = self.mouth_file.names[self.im]
        return name if self.log is None else f"{self.log.path.name}:{name}"

    @property
    def duration_s(self) -> float:
        return self.span_s[1] - self.span_s[0]

    def meta(self) -> dict:
        """What the JSON's recording summary states about the source."""
        cal = self.cal
        m: dict = {"format": self.f.kind, "acoustic_channel": self.acoustic_name,
                   "calibration": "uncalibrated" if cal.acoustic_pa_per_unit is None else cal.acoustic_note,
                   "level_reference": cal.level_reference, "t0_s": self.span_s[0]}
        if self.mouth_name is not None:
            m["mouth_channel"] = self.mouth_name
            m["mouth_calibration"] = (f"Pa = {cal.mouth_gain:g} * raw + {cal.mouth_offset_pa:g}"
                                      + (f" - {self.zero_pa:.4g} (zero: mean of the first {cal.mouth_zero_s:g} s)"
                                         if cal.mouth_zero_s is not None else ""))
        if self.log is not None:
            m.update(pm_log=str(self.log.path), pm_offset_s=self.log.offset_s, pm_drift_ppm=self.log.drift_ppm)
        return m

    # ------------------------------------------------------------------ the log's clock
    def _log_index(self, t_sound: np.ndarray | float):
        """Fractional sample index in the log of a sound time (s from the sound's first sample)."""
        assert self.log is not None and self.log_file is not None and self.im is not None
        lg, lf = self.log, self.log_file
        t_log = lg.offset_s + (self.f.start_s + np.asarray(t_sound, np.float64)) * (1 + lg.drift_ppm * 1e-6)
        return (t_log - lf.start_s) * lf.rates[self.im]

    def _log_span(self, n_m: int) -> tuple[float, float]:
        """The sound times (s) of the log's first and last samples."""
        assert self.log is not None and self.log_file is not None and self.im is not None
        lg, lf = self.log, self.log_file
        rate = lf.rates[self.im]

        def t_of(u):
            return (lf.start_s + u / rate - lg.offset_s) / (1 + lg.drift_ppm * 1e-6) - self.f.start_s

        return t_of(0.0), t_of(n_m - 1.0)

    def _mouth_at(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """Mouth samples ``[k0, k1)`` of the analysis clock (rate ``fs_m``, from ``span_s[0]``): (Pa, raw)."""
        assert self.mouth_file is not None and self.im is not None and self.fs_m is not None
        mf, c = self.mouth_file, self.cal
        if self.log is None:
            s0 = int(round(self.span_s[0] * self.fs_m))
            raw = mf.read(self.im, s0 + k0, s0 + k1)
        else:
            u = self._log_index(self.span_s[0] + np.arange(k0, k1) / self.fs_m)
            if not len(u):
                return np.zeros(0), np.zeros(0)
            a = max(0, int(math.floor(u.min())))
            b = min(mf.lengths[self.im], int(math.ceil(u.max())) + 1)
            seg = mf.read(self.im, a, b)
            raw = np.interp(u, np.arange(a, a + len(seg)), seg)
        return c.mouth_gain * raw + c.mouth_offset_pa - self.zero_pa, raw

    # ------------------------------------------------------------------ the stream
    def blocks(self) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
        """``(acoustic_pa, mouth_pa or None)`` of each ``block_s`` of the analysed span."""
        lo, hi = self.span_s
        i0, i1 = int(round(lo * self.fs)), int(round(hi * self.fs))
        step = max(1, int(round(self.block_s * self.fs)))
        k_total = int(round((hi - lo) * self.fs_m)) if self.fs_m else 0
        scale = self.cal.acoustic_pa_per_unit or 1.0
        self.n_blocks = 0
        for i in range(i0, i1, step):
            j = min(i + step, i1)
            ac = self.f.read(self.ia, i, j) * scale
            pm = None
            if self.fs_m is not None:
                k0 = int(round((i - i0) / self.fs * self.fs_m))
                k1 = k_total if j == i1 else int(round((j - i0) / self.fs * self.fs_m))
                pm, raw = self._mouth_at(k0, k1)
                self.checks.add_mouth(pm, raw)
                if self.checks.fs is not None:
                    self.checks.add_pair(ac, pm)
            self.n_blocks += 1
            yield ac, pm

    def warnings(self) -> list[str]:
        """The channel checks' findings (after :meth:`blocks`)."""
        return self.checks.warnings() if self.fs_m is not None else []

    def read_acoustic(self, t0_s: float, t1_s: float) -> np.ndarray:
        """Acoustic samples (Pa, or full-scale units uncalibrated) between two sound times (s)."""
        return self.f.read(self.ia, int(round(t0_s * self.fs)), int(round(t1_s * self.fs))) * (
            self.cal.acoustic_pa_per_unit or 1.0)

    def close(self) -> None:
        self.f.close()
        if self.log_file is not None:
            self.log_file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_source(path: str | Path, acoustic: str | int = 0, mouth: str | int | None = AUTO, **kwargs) -> SoundSource:
    """Open ``path`` (see :class:`SoundSource`); ``mouth=None``: acoustic only; ``"auto"``: the second
    channel of a file that has two or more."""
    return SoundSource(path, acoustic, mouth, **kwargs)


def microphone_scale(calibrator: str | Path, level_db: float, channel: str | int = 0,
                     rate_hz: float | None = None) -> tuple[float, str]:
    """Pa per raw unit from a calibrator recording (its first 10 s of ``channel``)."""
    from artmouth.acoustics.calibration import pa_per_unit_from_calibrator

    f = open_channels(calibrator, rate_hz)
    try:
        ch = f.index(channel, "--acoustic-channel")
        rate = f.rates[ch]
        x = f.read(ch, 0, int(10 * rate))
    finally:
        f.close()
    return pa_per_unit_from_calibrator(x, rate, level_db, source=f"--mic-calibrator {Path(calibrator).name}")


def analyze_path(path: str | Path, settings=None, *, acoustic: str | int = 0, mouth: str | int | None = AUTO,
                 pressure_log: PressureLog | None = None, rate_hz: float | None = None,
                 calibration: Calibration | None = None, f1_hz: float | None = None, W_m: float | None = None,
                 rho_kg_m3: float | None = None, fingering: str | None = None,
                 mode_frequencies_hz: tuple[float, ...] | None = None,
                 on_warning: Callable[[str], None] | None = None, block_s: float = 5.0,
                 stats: dict | None = None):
    """The analysis of any recording, streamed (:class:`artmouth.acoustics.stream.StreamAnalyzer`; without a
    mouth pressure acoustic-only, without W no theta); an MCAP
    run through :func:`artmouth.io.acoustic_input.analyse_mcap` (its channels, calibration and instrument are its own).
    ``stats`` (a dict) receives how the file was read: ``blocks``, ``block_samples`` (the largest)."""
    from artmouth.acoustics.stream import StreamAnalyzer

    warn = on_warning or (lambda m: None)
    p = Path(path)
    if p.suffix.lower() == ".mcap":
        from artmouth.io.acoustic_input import analyse_mcap

        return analyse_mcap(p, settings, f1_hz=f1_hz, W_m=W_m, rho_kg_m3=rho_kg_m3, fingering=fingering,
                            mode_frequencies_hz=mode_frequencies_hz)
    with SoundSource(p, acoustic, mouth, pressure_log, rate_hz, calibration, block_s, warn) as src:
        inst = resolve_instrument(None, f1_hz=f1_hz, W_m=W_m, rho_kg_m3=rho_kg_m3, fingering=fingering,
                                  mode_frequencies_hz=mode_frequencies_hz)
        if inst.f1_hz is None:
            raise ArtmouthError(f"missing f1 for {p.name}: give the first pipe-mode frequency "
                                "in Hz (--f1) or a fingering (--fingering)")
        meta = {**src.meta(), **({"fingering": fingering} if fingering else {})}
        sa = StreamAnalyzer(src.fs, src.fs_m, inst.f1_hz, inst.W_m, rho_kg_m3, inst.mode_frequencies_hz, settings,
                            live=False, source=str(p), meta=meta)
        largest = 0
        for ac, pm in src.blocks():
            largest = max(largest, len(ac))
            sa.feed_acoustic(ac)
            if pm is not None:
                sa.feed_mouth(pm)
        if stats is not None:
            stats.update(blocks=src.n_blocks, block_samples=largest)
        result = sa.finish()
        for w in src.warnings():  # after the analysis: a failed one says only its error
            warn(w)
        return result


def align(path: str | Path, log: PressureLog, *, acoustic: str | int = 0, rate_hz: float | None = None,
          window_s: float = 60.0, frame_s: float = 0.005, max_lag_s: float = 30.0):
    """:class:`artmouth.acoustics.alignment.Alignment` of ``log`` with the sound of ``path``: the level
    envelope against Pm in the first and the last ``window_s``, the lag searched within ``max_lag_s`` of
    ``log``'s own offset and drift (reads only those windows)."""
    from artmouth.acoustics.alignment import combine, frame_rms_db, means_at, window_offset

    f = open_channels(path, rate_hz)
    lf = open_channels(log.path, log.rate_hz or rate_hz)
    try:
        ia = f.index(acoustic, "--acoustic-channel")
        im = lf.index(log.channel if log.channel is not None else 0, "--pm-channel")
        fs, fl = f.rates[ia], lf.rates[im]
        T = f.lengths[ia] / fs
        w = min(window_s, T / 2)
        if w < 160 * frame_s:
            raise InputFileError(f"{Path(path).name} lasts {T:.3g} s: too short to align "
                                 f"(needs >= {320 * frame_s:g} s)")
        out = []
        centres = []
        for t0 in (0.0, T - w):
            env, dt = frame_rms_db(f.read(ia, int(round(t0 * fs)), int(round((t0 + w) * fs))), fs, frame_s)
            guess = log.offset_s + (f.start_s + t0) * (1 + log.drift_ppm * 1e-6)  # log time of the window start
            a = max(0, int(math.floor((guess - max_lag_s - lf.start_s) * fl)))
            b = min(lf.lengths[im], int(math.ceil((guess + w + max_lag_s - lf.start_s) * fl)))
            pm = means_at(lf.read(im, a, b), fl, dt)
            if len(pm) < len(env):
                raise InputFileError(f"--pm-log {log.path.name} does not cover the {'first' if t0 == 0 else 'last'} "
                                     f"{w:.3g} s of {Path(path).name} within {max_lag_s:g} s (give --pm-offset or "
                                     "a longer --max-lag)")
            # an envelope frame holds samples [j m, (j + 1) m): from half a sample before its first
            out.append(window_offset(env, f.start_s + t0 - 0.5 / fs, pm, lf.start_s + a / fl, dt))
            centres.append(f.start_s + t0 + w / 2)
        return combine(out[0], out[1], (centres[0], centres[1]))
    finally:
        f.close()
        lf.close()


__all__ = ["AUTO", "Calibration", "PressureLog", "SoundSource", "align", "analyze_path", "microphone_scale",
           "open_source"]
