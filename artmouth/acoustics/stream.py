"""The analysis on a stream of blocks, in bounded memory.

:class:`StreamAnalyzer` is fed acoustic and mouth-pressure samples block by block (any
block lengths, the two channels independently) and computes, as the samples arrive:
the one-period mode amplitudes and the detection spectrogram (:class:`OnlineSTFT`:
the same frames and the same values as :func:`.stft.amplitude_frames` on the whole
signal), the classifier's per-frame features (:func:`.regimes.frame_features`, row
by row), and theta on both frame grids (:class:`OnlineFrameMeans`: the same running
sum as :func:`.jet.frame_means`). Only per-frame numbers are kept (about 100 bytes
per detection frame and 8 bytes per mode and one-period frame), never the samples
or the spectrogram (a time-decimated copy of at most ``keep_spectrogram_frames``
rows is kept for fig. 20); :meth:`StreamAnalyzer.finish` runs the remaining stages on
them with the code of the whole-array path, so the result on a whole file is the
result of :func:`.analysis.analyze` (the tests compare them).

Live: after every block, :meth:`StreamAnalyzer.poll` returns the new
:class:`LiveFrame` values (time, theta, Pm, a causal regime estimate) and the
transitions seen since (:class:`LiveTransition`: a new dominant mode that lasted
``min_run_s`` and was steady, dated at its first frame). The live regime uses only
past frames; the offline classification also looks ahead (steadiness over
``steady_s`` around each frame, sweeps, whistle islands), so the two may differ
around a change. With ``keep_result=False`` nothing grows
with the length of the stream (the live use during a run).

Pure computation: arrays in, values out (no file, engine or I/O import here; the
file readers are :func:`iter_wav_blocks` and :func:`artmouth.io.acoustic_input.analyse_mcap`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import scipy.fft
from numpy.lib.stride_tricks import sliding_window_view

from artmouth.errors import ArtmouthError, InputFileError, ParameterError

from .analysis_settings import AnalysisSettings
from .jet import jet_from_pressure
from .recording import RHO_DEFAULT, PressureChannel, _positive, modulation_frequencies
from .regimes import FrameFeatures, classify_features, frame_features, nearest_mode
from .spectrogram import Spectrogram
from .stft import (
    _CHUNK_SAMPLES,
    ModeAmplitudes,
    band_peaks,
    interior_slices,
    make_stft,
    peak_bands,
    window_enbw_hz,
)

_FEATURE_FIELDS = ("floor_pa", "amp", "freq", "power", "candidate", "line_row", "line_hz", "line_amp",
                   "comb_hz", "odd_rel_db", "doubled", "top_amp")


class OnlineSTFT:
    """Interior frames of a :class:`scipy.signal.ShortTimeFFT` computed as samples
    arrive: :meth:`feed` returns ``(t_s, A[frame, bin])`` for the frames completed by
    the new samples, equal to :func:`.stft.amplitude_frames` on the whole signal. Holds
    at most one window plus one block of samples."""

    def __init__(self, sft, bins=None, dtype=np.float64):
        self.sft, self.dtype = sft, dtype
        self.n, self.hop, self.mfft = sft.m_num, sft.hop, sft.mfft
        self.win = (np.asarray(sft.win).real * (2.0 / np.sum(sft.win.real))).astype(dtype)
        self.p0 = sft.lower_border_end[1]
        self.start0 = self.p0 * self.hop - sft.m_num_mid
        self.sel = slice(None) if bins is None else bins
        self.n_cols = sft.f_pts if bins is None else len(np.arange(sft.f_pts)[self.sel])
        # FFT chunk: the rows are transformed independently, so any chunk gives the same
        # values; a small one bounds the temporaries (the whole-array path uses 4 M samples)
        self.step = max(1, min(_CHUNK_SAMPLES, 1 << 18) // max(self.mfft, self.n))
        self.buf = np.zeros(0, dtype)
        self.buf_start = 0  # absolute index of buf[0]
        self.frames = 0  # frames returned so far
        self.samples = 0  # samples received

    def feed(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=self.dtype)
        self.buf = np.concatenate((self.buf, x)) if len(self.buf) else x
        self.samples += len(x)
        first = self.start0 + self.frames * self.hop
        avail = 0
        if self.samples - first >= self.n:
            avail = (self.samples - first - self.n) // self.hop + 1
        out = np.empty((avail, self.n_cols), dtype=self.dtype)
        if avail:
            off = first - self.buf_start
            frames = sliding_window_view(self.buf[off:], self.n)[::self.hop][:avail]
            for i in range(0, avail, self.step):
                z = scipy.fft.rfft(frames[i:i + self.step] * self.win, n=self.mfft, axis=1)
                out[i:i + self.step] = np.abs(z[:, self.sel])
        t = np.arange(self.p0 + self.frames, self.p0 + self.frames + avail) * self.sft.delta_t
        self.frames += avail
        nxt = self.start0 + self.frames * self.hop
        if nxt > self.buf_start:
            cut = min(nxt - self.buf_start, len(self.buf))
            self.buf = self.buf[cut:].copy()
            self.buf_start += cut
        return t, out

    def expected_frames(self) -> int:
        """Frame count of the whole signal received so far (raises when not even one
        window fits, as the whole-array path does)."""
        p0, p1 = interior_slices(self.sft, self.samples)
        return p1 - p0


class OnlineFrameMeans:
    """:func:`.jet.frame_means` of a signal arriving in blocks, on the frames centred
    at ``(p0 + k) * delta_t`` (k = 0, 1, ...): the same running sum (``np.cumsum`` is
    sequential), so the same values. Keeps the running sum over one frame width."""

    def __init__(self, rate_hz: float, width_s: float, p0: int, delta_t: float):
        self.rate, self.half = rate_hz, 0.5 * width_s * rate_hz
        self.p0, self.delta_t = p0, delta_t
        self.c = np.zeros(1)  # running sum c[c_start:]; c[0] = 0
        self.c_start = 0
        self.n = 0  # samples received
        self.k = 0  # frames resolved
        self._grow = 4096

    def _bounds(self, k0: int, k1: int):
        centre = (np.arange(self.p0 + k0, self.p0 + k1) * self.delta_t) * self.rate
        i0 = np.floor(centre - self.half).astype(np.int64)
        i1 = np.floor(centre + self.half).astype(np.int64)
        return i0, i1

    def feed(self, x: np.ndarray) -> np.ndarray:
        """Add samples; returns the means of the frames they complete."""
        x = np.asarray(x, dtype=np.float64)
        if len(x):
            c = np.cumsum(np.concatenate((self.c[-1:], x)))
            self.c = np.concatenate((self.c, c[1:]))
            self.n += len(x)
        # frames whose window ends within the samples received
        k1 = self.k
        while True:
            i0, i1 = self._bounds(k1, k1 + self._grow)
            i0 = np.maximum(i0, 0)
            ok = np.maximum(i1, i0 + 1) <= self.n
            m = int(np.argmin(ok)) if not ok.all() else len(ok)
            k1 += m
            if m < len(ok):
                break
        out = self._means(self.k, k1, self.n)
        self.k = k1
        # keep the running sum from the next frame's start
        j0 = max(0, int(self._bounds(self.k, self.k + 1)[0][0]))
        j0 = min(j0, self.n)
        if j0 > self.c_start:
            self.c = self.c[j0 - self.c_start:].copy()
            self.c_start = j0
        return out

    def _means(self, k0: int, k1: int, n: int) -> np.ndarray:
        if k1 <= k0:
            return np.zeros(0)
        i0, i1 = self._bounds(k0, k1)
        i0 = np.clip(i0, 0, n - 1)
        i1 = np.clip(i1, i0 + 1, n)
        c = self.c
        return (c[i1 - self.c_start] - c[i0 - self.c_start]) / (i1 - i0)

    def finish(self, n_frames: int) -> np.ndarray:
        """Means of the frames ``[resolved, n_frames)`` clipped to the signal's end."""
        if self.n < 1:
            raise ArtmouthError("mouth pressure has 0 samples; need at least 2")
        out = self._means(self.k, n_frames, self.n)
        self.k = max(self.k, n_frames)
        return out


class _RowFile:
    """Rows of float64 appended to an anonymous temporary file (page cache, not the
    process's memory), read back by row range."""

    def __init__(self, n_cols: int):
        import tempfile

        self.f = tempfile.TemporaryFile(prefix="artmouth-stream-")
        self.n_cols, self.rows = n_cols, 0

    def append(self, a: np.ndarray) -> None:
        a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, self.n_cols)
        self.f.seek(0, 2)
        self.f.write(a.tobytes())
        self.rows += len(a)

    def read(self, r0: int, r1: int) -> np.ndarray:
        r0, r1 = max(0, r0), min(self.rows, r1)
        if r1 <= r0:
            return np.zeros((0, self.n_cols))
        self.f.flush()
        self.f.seek(r0 * self.n_cols * 8)
        return np.fromfile(self.f, np.float64, (r1 - r0) * self.n_cols).reshape(-1, self.n_cols)


class DiskRows:
    """A read-only 2-D float64 array kept in a temporary file: ``a[i0:i1, k]`` and
    ``a[i0:i1]`` read only those rows; ``np.asarray(a)`` reads them all (the figures)."""

    def __init__(self, rows: _RowFile, n_rows: int, col: int | None = None):
        self._rows, self._n, self._col = rows, n_rows, col
        self.dtype = np.dtype(np.float64)

    @property
    def shape(self):
        return (self._n,) if self._col is not None else (self._n, self._rows.n_cols)

    def __len__(self):
        return self._n

    def _read(self, r0, r1):
        a = self._rows.read(r0, min(r1, self._n))
        return a[:, self._col] if self._col is not None else a

    def __getitem__(self, key):
        rows, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        if isinstance(rows, slice):
            r0, r1, step = rows.indices(self._n)
            a = self._read(r0, r1)[::step] if step > 0 else np.asarray(self)[rows]
        else:
            a = np.asarray(self)[rows]
        return a[(slice(None),) + rest] if rest else a

    def __array__(self, dtype=None, copy=None):
        a = self._read(0, self._n)
        return a if dtype is None else a.astype(dtype)


class DiskJetFrames:
    """:class:`.jet.JetFrames` whose Pm lives in a temporary file (the one-period grid
    of a long recording): arrays computed when read."""

    def __init__(self, t_s: np.ndarray, pm: DiskRows | None, f1_hz: float, W_m: float | None, rho: float):
        self.t_s, self._pm, self._c = t_s, pm, (f1_hz, W_m, rho)

    @property
    def pm_pa(self) -> np.ndarray:
        return np.full(len(self.t_s), np.nan) if self._pm is None else np.asarray(self._pm)

    @property
    def uj_m_s(self) -> np.ndarray:
        return np.sqrt(2.0 * np.maximum(self.pm_pa, 0.0) / self._c[2])

    @property
    def theta(self) -> np.ndarray:
        f1, W, _ = self._c
        return self.uj_m_s / (f1 * W) if W is not None else np.full(len(self.t_s), np.nan)


class _Decimated:
    """Every ``step``-th item of a stream, at most ``2 * limit`` kept (the step doubles)."""

    parts: list[np.ndarray]

    def __init__(self, limit: int):
        self.limit, self.step, self.count, self.parts, self.kept = limit, 1, 0, [], 0

    def add(self, rows: np.ndarray) -> None:
        n = len(rows)
        first = (-self.count) % self.step
        if first < n:
            part = np.array(rows[first::self.step])
            self.parts.append(part)
            self.kept += len(part)
        self.count += n
        if self.kept > 2 * self.limit:
            a = np.concatenate(self.parts)[::2].copy()
            self.parts, self.kept = [a], len(a)
            self.step *= 2

    def array(self, empty_shape=(0,), dtype=np.float64) -> np.ndarray:
        return np.concatenate(self.parts) if self.parts else np.zeros(empty_shape, dtype)


@dataclass(frozen=True)
class LiveFrame:
    """One detection frame as seen during the stream: centre time (s), frame-mean Pm
    (Pa), theta, the current regime (pipe mode, 0 = silent: the last one confirmed
    by the run tracker, see :meth:`StreamAnalyzer._live_frame`) and its line's
    amplitude in this frame (Pa; 0 when it is not the dominant line)."""

    t_s: float
    pm_pa: float
    theta: float
    regime: int
    amplitude_pa: float


@dataclass(frozen=True)
class LiveTransition:
    """A regime change seen during the stream (regimes by pipe mode, 0 = silent):
    the new regime has been steady for ``min_run_s``; ``direction`` from the theta
    trend at that time ("up", "down" or "hold")."""

    t_s: float
    from_regime: int
    to_regime: int
    theta: float
    pm_pa: float
    direction: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class StreamRecording(PressureChannel):
    """What the result keeps of a streamed recording (the :class:`.Recording`
    summary; Pm and target decimated for the pressure figure: ``mouth_pa`` and
    ``target_pa`` are sampled at ``plot_rate_hz``)."""

    acoustic_rate_hz: float
    mouth_rate_hz: float | None
    f1_hz: float
    W_m: float | None
    rho_kg_m3: float
    mode_frequencies_hz: tuple | None
    n_acoustic: int
    mouth_pa: np.ndarray | None
    target_pa: np.ndarray | None
    source: str
    meta: dict = field(default_factory=dict)
    plot_rate_hz: float = 0.0

    @property
    def duration_s(self) -> float:
        return self.n_acoustic / self.acoustic_rate_hz

    def pressure(self) -> tuple[np.ndarray, float]:
        """``(mouth_pa, rate_hz)`` as kept (decimated: ``plot_rate_hz``); raises when acoustic-only."""
        if self.mouth_pa is None or self.mouth_rate_hz is None:
            raise ArtmouthError(f"{self.source} is acoustic-only: it has no mouth pressure")
        return self.mouth_pa, self.plot_rate_hz or self.mouth_rate_hz

    def summary(self) -> dict:
        return {
            "source": self.source, "mode": "with_pressure" if self.has_pressure else "acoustic_only",
            "duration_s": self.duration_s,
            "acoustic_rate_hz": self.acoustic_rate_hz, "mouth_rate_hz": self.mouth_rate_hz,
            "f1_hz": self.f1_hz, "W_m": self.W_m, "rho_kg_m3": self.rho_kg_m3,
            "mode_frequencies_hz": None if self.mode_frequencies_hz is None
            else list(self.mode_frequencies_hz),
            **{k: v for k, v in self.meta.items() if isinstance(v, (str, int, float))},
            **({"environment": self.meta["environment"]} if isinstance(self.meta.get("environment"), dict) else {}),
        }


def _finite(name: str, x: np.ndarray, offset: int, source: str) -> None:
    bad = ~np.isfinite(x)
    if bad.any():
        i = int(np.argmax(bad))
        where = f" in {source}" if source else ""
        raise ArtmouthError(f"{name}{where} has NaN/inf samples (first at sample {offset + i})")


class StreamAnalyzer:
    """Streaming analysis (see the module docstring). Rates in Hz, f1 in Hz, W in m.

    ``initial_regime``: the regime before the first sample (0: the instrument starts
    silent; a stream resumed after a gap passes the last regime it knew)."""

    def __init__(self, acoustic_rate_hz: float, mouth_rate_hz: float | None, f1_hz: float, W_m: float | None,
                 rho_kg_m3: float | None = None, mode_frequencies_hz=None,
                 settings: AnalysisSettings | None = None, *, keep_result: bool = True,
                 keep_spectrogram_frames: int = 3000, keep_pressure_points: int = 20_000,
                 live: bool = True, initial_regime: int = 0, source: str = "<stream>",
                 meta: dict | None = None):
        self.s = s = settings or AnalysisSettings()
        fs = _positive("acoustic_rate_hz", acoustic_rate_hz, "Hz")
        self.has_pm = mouth_rate_hz is not None  # else acoustic-only: no Pm, no theta
        self.fs_pm = _positive("mouth_rate_hz", mouth_rate_hz, "Hz") if self.has_pm else float("nan")
        f1 = _positive("f1", f1_hz, "Hz")
        self.W = None if W_m is None else _positive("W", W_m, "m")
        self.rho = _positive("rho", RHO_DEFAULT if rho_kg_m3 is None else rho_kg_m3, "kg/m^3")
        if f1 >= fs / 2:
            raise ParameterError("f1", f1, f"below the Nyquist frequency {fs / 2:g} Hz")
        if mode_frequencies_hz is not None:
            modes_t = tuple(_positive("mode frequency", f, "Hz") for f in mode_frequencies_hz)
            if not modes_t or any(b <= a for a, b in zip(modes_t, modes_t[1:], strict=False)):
                raise ParameterError("mode_frequencies_hz", mode_frequencies_hz,
                                     "a non-empty increasing list of frequencies (Hz)")
            mode_frequencies_hz = modes_t
            modes = np.asarray(modes_t[:s.n_modes])
        else:
            modes = f1 * np.arange(1, s.n_modes + 1)
        modes = modes[modes < 0.45 * fs]
        if len(modes) == 0:
            raise ArtmouthError(f"no pipe mode below the Nyquist frequency {fs / 2:g} Hz")
        self.fs, self.f1, self.modes = fs, f1, modes
        self.mode_frequencies_hz = mode_frequencies_hz
        self.keep_result, self.live, self.source = keep_result, live, source
        self.meta = dict(meta or {})

        # mode amplitudes (the strongest line in each mode's band)
        sa = make_stft(fs, f1, s.window_periods, s.hop_periods, s.window, s.oversample, fast_len=True)
        self.amp_bands = peak_bands(sa, modes, s.mode_tolerance)
        self.amp_sft = sa
        self.amp_stft = OnlineSTFT(sa, self.amp_bands.bins)
        self.amp_means = OnlineFrameMeans(self.fs_pm, sa.m_num / fs, sa.lower_border_end[1], sa.delta_t) \
            if self.has_pm else None
        # one-period frames: amplitudes and frame-mean Pm spilled to temporary files
        self.amp_rows = _RowFile(len(modes)) if keep_result else None
        self.amp_freq_rows = _RowFile(len(modes)) if keep_result else None
        self.amp_pm_rows = _RowFile(1) if keep_result else None
        # detection spectrogram
        fmax = modes[-1] * (1 + s.mode_tolerance) * s.fmax_factor
        if fmax >= fs / 2:
            fmax = fs / 2
        sd = make_stft(fs, f1, s.detect_window_periods, s.detect_hop_periods, s.detect_window,
                       fast_len=True, option="detect_window_periods")
        self.n_bins = min(sd.f_pts, int(np.ceil(fmax / sd.delta_f)) + 2)
        w = np.asarray(sd.win).real
        self.enbw = float(len(w) * np.sum(w**2) / np.sum(w) ** 2 * (sd.mfft / len(w)))
        self.det_sft = sd
        self.det_stft = OnlineSTFT(sd, slice(0, self.n_bins), np.float32)
        self.det_means = OnlineFrameMeans(self.fs_pm, sd.m_num / fs, sd.lower_border_end[1], sd.delta_t) \
            if self.has_pm else None
        # per-frame features, field by field (joined one field at a time at the end);
        # the mode amplitudes are spectrogram values, float32 exactly
        self.feature_parts: dict[str, list[np.ndarray]] = {f: [] for f in _FEATURE_FIELDS}
        self.n_det = 0
        self.freq_rows = _RowFile(len(modes)) if keep_result else None
        self.det_pm_parts: list[np.ndarray] = []
        self.spec_keep = _Decimated(keep_spectrogram_frames)
        self.spec_t_keep = _Decimated(keep_spectrogram_frames)
        self.pm_keep = _Decimated(keep_pressure_points)
        self.target_keep = _Decimated(keep_pressure_points)
        self.has_target: bool | None = None
        self.n_ac = self.n_pm = 0
        self.pm_nonzero = False
        #: acoustic samples gathered before a pass through the transforms
        self.batch_samples = max(1, int(0.02 * fs)) if live else 1 << 17
        self._ac_pending: list[np.ndarray] = []
        self._ac_pending_n = 0

        # live state
        self.hop_s = sd.hop / fs
        self.m_steady = max(4, int(round(s.steady_s / self.hop_s)))
        self.min_run = max(1, int(round(s.min_register_s / self.hop_s)))
        self.smooth_n = max(1, int(round(s.smooth_s / self.hop_s)))
        self._live_amp: deque = deque(maxlen=self.m_steady)
        self._pending_regime: deque = deque()  # (k, regime, amplitude) awaiting theta
        self._pending_pm: deque = deque()  # (k, pm) awaiting the acoustic frame
        self._k_ac = 0
        self._k_pm = 0
        self._theta_hist: deque = deque(maxlen=2 * self.smooth_n)
        self._run_regime, self._run_len, self._stable = 0, 0, int(initial_regime)
        self._run_confirmed, self._run_start = False, (0.0, 0.0, 0.0, 0)
        self._new_frames: list[LiveFrame] = []
        self.transitions: list[LiveTransition] = []
        self._reported = 0
        self.last: LiveFrame | None = None

    # ------------------------------------------------------------------ input
    def feed_acoustic(self, x: np.ndarray) -> None:
        """Acoustic pressure samples (Pa) following the previous ones. They are processed in batches
        (:attr:`batch_samples`: 20 ms live, 2^17 samples offline), which leaves the result unchanged
        (every stage is independent of the block lengths) and the per-call cost small."""
        x = np.asarray(x, dtype=np.float64)
        _finite("acoustic pressure", x, self.n_ac, self.source)
        self.n_ac += len(x)
        self._ac_pending.append(x)
        self._ac_pending_n += len(x)
        if self._ac_pending_n >= self.batch_samples:
            self._flush_acoustic()

    def _flush_acoustic(self) -> None:
        """Run the pending acoustic samples through the transforms and the features."""
        if not self._ac_pending_n:
            return
        x = np.concatenate(self._ac_pending) if len(self._ac_pending) > 1 else self._ac_pending[0]
        self._ac_pending, self._ac_pending_n = [], 0
        if self.keep_result:  # the one-period amplitudes serve the offline result only
            _, a = self.amp_stft.feed(x)
            if len(a):
                amp, freq = band_peaks(a, self.amp_bands, self.amp_sft.delta_f)
                cast(_RowFile, self.amp_rows).append(amp)  # not None: keep_result
                cast(_RowFile, self.amp_freq_rows).append(freq)
        t, A = self.det_stft.feed(x)
        if len(t):
            feats = frame_features(A, self.det_sft.delta_f, self.enbw, self.modes, self.s)
            if self.keep_result:
                cast(_RowFile, self.freq_rows).append(feats.freq)  # not None: keep_result
                for f in _FEATURE_FIELDS:
                    v = getattr(feats, f)
                    if f == "freq":
                        continue  # on disk: only the dominant mode's is read back
                    if f == "line_row":
                        v = v + self.n_det
                    elif f == "amp":
                        v = v.astype(np.float32)
                    self.feature_parts[f].append(v)
                self.n_det += len(t)
                self.spec_keep.add(A)
                self.spec_t_keep.add(t)
            if self.live:
                self._live_acoustic(feats)

    def feed_mouth(self, pm: np.ndarray, target: np.ndarray | None = None) -> None:
        """Mouth pressure samples (Pa), with the target (Pa) when there is one."""
        if not self.has_pm:
            raise ArtmouthError("this stream is acoustic-only (no mouth_rate_hz): it takes no mouth pressure")
        pm = np.asarray(pm, dtype=np.float64)
        _finite("mouth pressure", pm, self.n_pm, self.source)
        if target is not None:
            target = np.asarray(target, dtype=np.float64)
            _finite("target pressure", target, self.n_pm, self.source)
        if self.has_target is None:
            self.has_target = target is not None
        self.n_pm += len(pm)
        self.pm_nonzero = self.pm_nonzero or bool(np.any(pm))
        a = cast(OnlineFrameMeans, self.amp_means).feed(pm) if self.keep_result else None
        d = cast(OnlineFrameMeans, self.det_means).feed(pm)
        if self.keep_result:
            cast(_RowFile, self.amp_pm_rows).append(cast(np.ndarray, a))  # not None: keep_result
            self.det_pm_parts.append(d)
            self.pm_keep.add(pm)
            if self.has_target and target is not None:
                self.target_keep.add(target)
        if self.live:
            for v in d:
                self._pending_pm.append((self._k_pm, float(v)))
                self._k_pm += 1
            self._match()

    # ------------------------------------------------------------------ live
    def theta_of(self, pm_pa):
        if self.W is None:
            return np.nan * np.asarray(pm_pa, float)
        return np.sqrt(2.0 * np.maximum(pm_pa, 0.0) / self.rho) / (self.f1 * self.W)

    def _live_acoustic(self, feats: FrameFeatures) -> None:
        """Causal labels of the new frames: the register as offline (the pipe mode nearest the
        playing frequency, the frame's comb fundamental) when a mode line stands above the SNR,
        confirmed when the window of ``steady_s`` ending at the frame is steady (the offline
        test also accepts windows that end later)."""
        s = self.s
        n = len(feats.floor_pa)
        la = np.log(np.maximum(feats.amp, 1e-20))
        hist = np.concatenate([np.array(self._live_amp).reshape(-1, la.shape[1]), la])
        self._live_amp.extend(la[-self.m_steady:])
        m = self.m_steady
        steady = np.zeros(la.shape, bool)
        if len(hist) >= m:
            w = np.lib.stride_tricks.sliding_window_view(hist, m, axis=0)  # (windows, K, m)
            w = w[-n:] if len(w) >= n else w
            x = np.arange(m) - 0.5 * (m - 1)
            y = w - w.mean(axis=2, keepdims=True)
            slope = (y * x).sum(axis=2, keepdims=True) / np.sum(x * x)
            res = ((y - slope * x) ** 2).mean(axis=2)
            steady[n - len(w):] = res < s.steady_max ** 2
        above = feats.amp >= feats.floor_pa[:, None] * 10 ** (s.snr_db / 20)
        # the register as offline (the playing-frequency definition): the comb's fundamental,
        # doubled for a subharmonic, its nearest pipe mode; the dominant tonal line without lines
        comb = np.where(feats.doubled, 2 * feats.comb_hz, feats.comb_hz)
        rel = 10 ** (-s.dominance_db / 20)
        for mask, confirmed in ((above & steady, True), (above, False)):
            amp_t = np.where(mask, feats.amp, 0.0)
            strong = mask & (amp_t >= amp_t.max(axis=1, keepdims=True) * rel)
            dom = np.argmax(strong, axis=1)
            f_dom = feats.freq[np.arange(n), dom]
            play = np.where(np.isfinite(comb), comb, f_dom)
            reg = nearest_mode(play, self.modes)
            if confirmed:
                label_c, has_c = reg, mask.any(axis=1)
            else:
                label_u, has_u = reg, mask.any(axis=1)
        for i in range(n):
            if has_c[i]:
                label, conf = int(label_c[i]), True
                level = float(feats.amp[i, min(label, len(self.modes)) - 1]) if label else 0.0
            elif has_u[i]:
                label, conf = int(label_u[i]), False
                level = float(feats.amp[i, min(label, len(self.modes)) - 1]) if label else 0.0
            else:
                label, conf, level = 0, True, 0.0
            self._pending_regime.append((self._k_ac, label, conf, level))
            self._k_ac += 1
        self._match()

    def _match(self) -> None:
        t0, hop = self.det_stft.p0, self.det_sft.delta_t
        while self._pending_regime and not self.has_pm:  # acoustic-only: no Pm to wait for
            k, label, confirmed, level = self._pending_regime.popleft()
            self._live_frame((t0 + k) * hop, float("nan"), float("nan"), label, confirmed, level)
        while self._pending_regime and self._pending_pm:
            (k, label, confirmed, level), (kp, pm) = self._pending_regime[0], self._pending_pm[0]
            if k < kp:
                self._pending_regime.popleft()
                continue
            if kp < k:
                self._pending_pm.popleft()
                continue
            self._pending_regime.popleft()
            self._pending_pm.popleft()
            self._live_frame((t0 + k) * hop, pm, float(self.theta_of(pm)), label, confirmed, level)

    def _live_frame(self, t_s, pm, theta, label, confirmed, level) -> None:
        """Run tracker: a frame's label is the dominant mode above the SNR (0: none);
        a run of one label becomes the regime once it has lasted ``min_run_s``
        (silence: ``merge_gap_s``) and one of its frames was steady; the change is
        dated at the run's first frame."""
        self._theta_hist.append(theta)
        if label == self._run_regime and self._run_len:
            self._run_len += 1
            self._run_confirmed |= confirmed
        else:
            self._run_regime, self._run_len, self._run_confirmed = label, 1, confirmed
            self._run_start = (t_s, theta, pm, len(self._theta_hist))
        need = self.min_run if label else max(self.min_run, int(round(self.s.merge_gap_s / self.hop_s)))
        if self._run_len >= need and self._run_confirmed and label != self._stable:
            th = np.array(self._theta_hist)
            half = len(th) // 2
            trend = float(np.mean(th[half:]) - np.mean(th[:half])) if half else 0.0
            rate = trend / max(half * self.hop_s, 1e-9)  # theta per s
            direction = "up" if rate > 0.01 else "down" if rate < -0.01 else "hold"
            t0, th0, pm0, _ = self._run_start
            self.transitions.append(LiveTransition(t0, self._stable, label, th0, pm0, direction))
            self._stable = label
        f = LiveFrame(t_s, pm, theta, self._stable, level if label == self._stable else 0.0)
        self._new_frames.append(f)
        self.last = f

    def poll(self) -> tuple[list[LiveFrame], list[LiveTransition]]:
        """Frames and transitions that are new since the last call."""
        self._flush_acoustic()
        frames, self._new_frames = self._new_frames, []
        tr = self.transitions[self._reported:]
        self._reported = len(self.transitions)
        return frames, tr

    # ------------------------------------------------------------------ result
    def _features(self) -> FrameFeatures:
        """The stored features joined, each field's parts released once joined."""
        K = len(self.modes)
        empty: dict[str, np.ndarray] = {"amp": np.zeros((0, K), np.float32), "freq": np.zeros((0, K)),
                                        "candidate": np.zeros(0, bool), "line_row": np.zeros(0, np.int64),
                                        "line_amp": np.zeros(0, np.float32)}
        out: dict[str, Any] = {}  # ndarray fields, and freq as DiskRows (an array-like)
        out["freq"] = DiskRows(cast(_RowFile, self.freq_rows), self.n_det)
        for f in _FEATURE_FIELDS:
            if f == "freq":
                continue
            parts = self.feature_parts[f]
            a = np.concatenate(parts) if parts else empty.get(f, np.zeros(0))
            parts.clear()
            out[f] = a.astype(np.float64) if f == "amp" else a
        return FrameFeatures(**out)

    def finish(self):
        """The :class:`.analysis.AnalysisResult` of everything fed (needs
        ``keep_result=True``); equal to :func:`.analysis.analyze` on the whole arrays."""
        from .analysis import finish

        if not self.keep_result:
            raise ArtmouthError("this stream keeps no result (keep_result=False)")
        self._flush_acoustic()
        duration = self.n_ac / self.fs
        if self.has_pm and self.n_pm < 2:
            raise ArtmouthError(f"mouth pressure has {self.n_pm} samples; need at least 2")
        if self.has_pm and not self.pm_nonzero:
            raise ArtmouthError(f"mouth pressure channel is all zero in {self.source}: "
                                "wrong channel, or no pressure was recorded")
        mouth_s = self.n_pm / self.fs_pm if self.has_pm else duration
        if mouth_s < duration - max(0.05, 0.01 * duration):
            raise ArtmouthError(f"mouth pressure lasts {mouth_s:.4g} s but the acoustic signal "
                                f"{duration:.4g} s: the channels do not cover the same run")
        s, sa, sd = self.s, self.amp_sft, self.det_sft
        n_amp = self.amp_stft.expected_frames()
        n_det = self.det_stft.expected_frames()
        amp_a = DiskRows(self.amp_rows, n_amp)
        if self.has_pm:
            self.amp_pm_rows.append(cast(OnlineFrameMeans, self.amp_means).finish(n_amp))
            amp_pm: DiskRows | None = DiskRows(self.amp_pm_rows, n_amp, col=0)
            det_pm = np.concatenate(self.det_pm_parts + [cast(OnlineFrameMeans, self.det_means).finish(n_det)])[:n_det]
        else:
            amp_pm, det_pm = None, np.full(n_det, np.nan)
        t_amp = np.arange(sa.lower_border_end[1], sa.lower_border_end[1] + n_amp) * sa.delta_t
        t_det = np.arange(sd.lower_border_end[1], sd.lower_border_end[1] + n_det) * sd.delta_t
        amps = ModeAmplitudes(t_amp, np.asarray(self.modes, float), sa.f[self.amp_bands.nominal], amp_a,
                              sa.m_num / self.fs, sa.hop / self.fs,
                              DiskRows(cast(_RowFile, self.amp_freq_rows), n_amp), window_enbw_hz(sa))
        feats = self._features()
        spec = Spectrogram(self.spec_t_keep.array(), sd.f[:self.n_bins],
                           self.spec_keep.array((0, self.n_bins), np.float32),
                           sd.m_num / self.fs, sd.hop / self.fs, sd.delta_f, self.enbw)
        frames = classify_features(t_det, feats, sd.delta_f, spec.hop_s, self.modes, s,
                                   modulation_frequencies(self.meta, s))
        jet = jet_from_pressure(t_det, det_pm, self.f1, self.W, self.rho)
        amp_jet = DiskJetFrames(t_amp, amp_pm, self.f1, self.W, self.rho)
        step = self.pm_keep.step
        rec = StreamRecording(self.fs, self.fs_pm if self.has_pm else None, self.f1, self.W, self.rho,
                              self.mode_frequencies_hz, self.n_ac,
                              self.pm_keep.array() if self.has_pm else None,
                              self.target_keep.array() if self.has_target else None,
                              self.source, self.meta, self.fs_pm / step if self.has_pm else 0.0)
        return finish(rec, s, self.modes, amps, amp_jet, spec, frames, jet)


# ---------------------------------------------------------------------- file readers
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


__all__ = ["LiveFrame", "LiveTransition", "OnlineFrameMeans", "OnlineSTFT", "StreamAnalyzer",
           "analyze_file", "iter_wav_blocks"]
