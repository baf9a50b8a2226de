"""One run for a report: its file, metadata, acoustic analysis and regulation quality.

:func:`load_run` opens an MCAP run through the front door (:func:`artmouth.io.acoustic_input.open_mcap`),
refuses a run without acoustic data, analyses it streamed as ``artmouth analyze`` does
(:func:`artmouth.io.acoustic_input.stream_run`; a run kept in memory the same way) and measures how
well the mouth pressure followed its target, in Pa and as the scatter of the instrument's control
variable it causes at each regime transition (:func:`artmouth.acoustics.control_variable.scatter`;
theta ~ sqrt(Pm), so d(theta)/theta = dPm/(2 Pm)): a poor regulation must not pass for an
instrument effect.

Every error names the run (its path) and the problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from artmouth.acoustics import AnalysisResult, AnalysisSettings
from artmouth.acoustics.control_variable import ControlVariable, scatter
from artmouth.acoustics.recording import PressureChannel
from artmouth.errors import ArtmouthError, InputFileError
from artmouth.io.recorded import RecordedRun

if TYPE_CHECKING:
    from artmouth.io.reader import Run

#: Half-width (s) of the window around a transition where the local tracking error is taken.
TRANSITION_WINDOW_S = 0.5
#: Start-up time (s) left out of the whole-run error statistics (valve opening, first settle).
SKIP_START_S = 0.5


@dataclass(frozen=True)
class PressureTrace(PressureChannel):
    """The mouth pressure of a run at its full control rate, from the analysed start (``t0_s``): measured
    ``mouth_pa`` and ``target_pa`` (Pa) at ``mouth_rate_hz`` (Hz), with the instrument's f1 (Hz) and W (m),
    what the regulation statistics and figure need (the acoustic pressure is not kept)."""

    mouth_pa: np.ndarray
    mouth_rate_hz: float
    target_pa: np.ndarray | None
    f1_hz: float
    W_m: float | None
    source: str

    def pressure(self) -> tuple[np.ndarray, float]:
        """``(mouth_pa, mouth_rate_hz)``."""
        return self.mouth_pa, self.mouth_rate_hz


@dataclass(frozen=True)
class TransitionRegulation:
    """Tracking error around one transition: rms of measured - target (Pa) within
    +-TRANSITION_WINDOW_S, and the theta scatter it causes."""

    direction: str
    from_regime: int
    to_regime: int
    time_s: float
    pressure_pa: float
    theta: float
    rms_error_pa: float
    theta_jitter: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RegulationQuality:
    """Tracking error statistics of one run (Pa): measured - target (what the controller
    sees) and, on a simulated rig, true - target; per-transition local errors."""

    mean_error_pa: float
    rms_error_pa: float
    max_abs_error_pa: float
    p95_abs_error_pa: float
    true_mean_error_pa: float | None
    true_rms_error_pa: float | None
    relative_rms_error: float  #: rms error / mean target over the analysed part
    transitions: list[TransitionRegulation] = field(default_factory=list)
    #: the window (s, recording time) the statistics cover: after SKIP_START_S, up to the run's end
    #: (the fail-safe tail after it left out)
    window_s: tuple[float, float] = (SKIP_START_S, math.inf)

    @property
    def max_theta_jitter(self) -> float:
        """Largest theta scatter at a transition caused by the regulation (0 if none)."""
        return max((t.theta_jitter for t in self.transitions), default=0.0)

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "transitions"}
        d["max_theta_jitter"] = self.max_theta_jitter
        d["transitions"] = [t.to_dict() for t in self.transitions]
        return d


@dataclass(frozen=True)
class RunAnalysis:
    """A run ready for a report."""

    path: Path
    label: str
    metadata: dict
    status: str
    duration_s: float
    recording: PressureTrace
    result: AnalysisResult
    regulation: RegulationQuality
    #: stretches left out of the thresholds and statistics, ``(name, t_start_s, t_stop_s)``
    #: (recording time): the start ramp and the fail-safe tail (:func:`run_spans`)
    spans: tuple[tuple[str, float, float], ...] = ()
    #: the instrument's control variable (theta of a recorder; None without W)
    control_variable: ControlVariable | None = None

    @property
    def instrument(self) -> dict:
        return dict(self.metadata.get("instrument") or {})

    @property
    def fingering(self) -> str | None:
        return self.instrument.get("fingering")

    @property
    def geometry(self) -> str | None:
        return self.instrument.get("geometry")

    def display_spectrogram(self):
        """The fig. 20 spectrogram (bins f1/200, :func:`artmouth.acoustics.spectrogram.display_spectrogram`)
        of the acoustic pressure from the analysed start, read again from the run's file through the front
        door (the analysis keeps no signal); None for a run with no file (kept in memory)."""
        from artmouth.acoustics.plotting import spectrogram_band
        from artmouth.acoustics.spectrogram import display_spectrogram
        from artmouth.io.acoustic_input import close_run, open_mcap

        if not self.path.is_file():
            return None
        rec = self.result.recording
        run = open_mcap(self.path)
        try:
            a = run.acoustic_arrays(max(0.0, float(rec.meta.get("t0_s", 0.0)) - 1e-12))
        finally:
            close_run(run)
        x = np.asarray(a["p_acoustic_pa"], dtype=np.float64)
        return display_spectrogram(x, rec.acoustic_rate_hz, rec.f1_hz, spectrogram_band(self.result)[1])

    def describe(self) -> dict:
        """The metadata table row: geometry, fingering, controller, seed, date, ..."""
        m, inst = self.metadata, self.instrument
        ctrl = m.get("controller") or {}
        proto = m.get("protocol") or {}
        sw = m.get("software") or {}
        return {
            "run": self.label,
            "file": str(self.path),
            "protocol": proto.get("name"),
            "geometry": inst.get("geometry"),
            "fingering": inst.get("fingering"),
            "f1_hz": self.recording.f1_hz,
            "W_m": self.recording.W_m,
            "controller": ctrl.get("type"),
            "seed": m.get("seed"),
            "date": m.get("start_time_utc"),
            "status": self.status,
            "duration_s": self.duration_s,
            "artmouth": sw.get("artmouth"),
        }


def _run_error(path: Path, exc: ArtmouthError) -> ArtmouthError:
    """The same error, its message prefixed with the run's path unless it names it."""
    msg = " ".join(str(exc).split())
    if str(path) in msg or path.name in msg:
        return exc
    cls = InputFileError if isinstance(exc, InputFileError) else ArtmouthError
    return cls(f"{path}: {msg}")


def run_spans(events, metadata: dict, t0_s: float, duration_s: float) -> tuple[tuple[str, float, float], ...]:
    """The stretches of a run that are not its protocol's quasi-static measurement, from its
    events (a DataFrame with ``t_s``, ``kind``, ``index``; run time) and metadata, in recording
    time (s, ``t0_s`` subtracted): the start ramp (a first trajectory segment of type ``ramp``
    from 0 Pa, followed by others) and the fail-safe tail (after the last segment's end, up to
    ``duration_s``). Empty without events."""
    if events is None or len(events) == 0 or "kind" not in events:
        return ()
    kinds = events["kind"].astype(str).to_numpy()
    t = events["t_s"].to_numpy(dtype=float) - t0_s
    idx = events["index"].to_numpy() if "index" in events else np.full(len(t), np.nan)
    traj = list(((metadata.get("protocol") or {}).get("trajectory")) or [])
    out = []
    ends = t[kinds == "segment_end"]
    first = traj[0] if traj else {}
    if (len(traj) > 1 and first.get("type") == "ramp" and float(first.get("from_pa", 0.0) or 0.0) == 0.0):
        end0 = t[(kinds == "segment_end") & (idx == 0)]
        if len(end0):
            out.append(("start ramp", 0.0, float(end0[0])))
    if len(ends) and duration_s > float(ends.max()):
        out.append(("fail-safe tail", float(ends.max()), float(duration_s)))
    return tuple(out)


def regulation_quality(recording: PressureTrace, result: AnalysisResult,
                       true_pa: np.ndarray | None = None, stop_s: float = math.inf,
                       control_variable: ControlVariable | None = None) -> RegulationQuality:
    """Tracking error of ``recording`` (needs its target) and around each transition, from
    SKIP_START_S to ``stop_s`` (s, recording time: the run's end, so the fail-safe tail's
    target of 0 Pa is left out); the scatter of the transition's ``control_variable`` value it causes
    (NaN without one: no W, no theta)."""
    cv = control_variable
    if recording.target_pa is None:
        raise ArtmouthError(f"{recording.source}: the run has no pressure target; "
                            "its regulation quality cannot be measured")
    meas, rate = recording.pressure()
    target = recording.target_pa
    n = min(len(meas), len(target), int(math.floor(stop_s * rate - 0.5)) + 1 if math.isfinite(stop_s) else len(meas))
    err = meas[:n] - target[:n]
    k0 = min(int(round(SKIP_START_S * rate)), max(n - 1, 0))
    e = err[k0:]
    if e.size == 0:
        raise ArtmouthError(f"{recording.source}: the run is too short to measure its regulation")
    tmean = float(np.mean(np.abs(target[k0:n])))
    true_mean = true_rms = None
    if true_pa is not None and len(true_pa) and np.isfinite(true_pa).all():
        m = min(len(true_pa), n)
        te = true_pa[k0:m] - target[k0:m]
        if te.size:
            true_mean, true_rms = float(te.mean()), float(np.sqrt(np.mean(te ** 2)))
    half = int(round(TRANSITION_WINDOW_S * rate))
    trs = []
    for tr in result.transitions:
        c = int(round(tr.time_s * rate))
        w = err[max(0, c - half):min(n, c + half + 1)]
        if w.size == 0:
            continue
        rms = float(np.sqrt(np.mean(w ** 2)))
        trs.append(TransitionRegulation(tr.direction, tr.from_regime, tr.to_regime, tr.time_s,
                                        tr.pressure_pa, tr.theta, rms,
                                        math.nan if cv is None else scatter(cv, tr.theta, tr.pressure_pa, rms)))
    return RegulationQuality(
        mean_error_pa=float(e.mean()), rms_error_pa=float(np.sqrt(np.mean(e ** 2))),
        max_abs_error_pa=float(np.max(np.abs(e))),
        p95_abs_error_pa=float(np.percentile(np.abs(e), 95)),
        true_mean_error_pa=true_mean, true_rms_error_pa=true_rms,
        relative_rms_error=float(np.sqrt(np.mean(e ** 2)) / tmean) if tmean > 0 else math.nan,
        transitions=trs, window_s=(k0 / rate, (n - 1) / rate))


def load_run(path: str | Path, settings: AnalysisSettings | None = None,
             label: str | None = None) -> RunAnalysis:
    """Open (:func:`artmouth.io.acoustic_input.open_mcap`), check and analyse one MCAP run; errors name the run."""
    from artmouth.io.acoustic_input import close_run

    p = Path(path)
    run = _open(p)
    try:
        return analyse_run(run, p, settings, label)
    finally:
        close_run(run)


def _pressure_trace(run: RecordedRun, result: AnalysisResult, source: str) -> tuple[PressureTrace, np.ndarray | None]:
    """The run's measured and target mouth pressure (and, on a simulated rig, the true one) from the
    analysed start ``t0_s`` at the control rate, as the analysis read them."""
    rec = result.recording
    t0 = float(rec.meta.get("t0_s", 0.0))
    names = [k for k in ("pm_measured_pa", "target_pa", "pm_true_pa") if k in run.signals()]
    ct = run.control_arrays(signals=names)
    i0 = int(np.searchsorted(ct["t_s"], t0 - 1e-12))

    def cut(k: str) -> np.ndarray | None:
        return np.asarray(ct[k][i0:], dtype=np.float64) if k in ct else None

    pm = cut("pm_measured_pa")
    if pm is None:
        raise InputFileError(f"{source}: control data has no column 'pm_measured_pa'")
    if rec.mouth_rate_hz is None:
        raise InputFileError(f"{source}: the run has no mouth pressure")
    trace = PressureTrace(pm, float(rec.mouth_rate_hz), cut("target_pa"), float(rec.f1_hz), rec.W_m, source)
    return trace, cut("pm_true_pa")


def analyse_run(run: RecordedRun, path: Path, settings: AnalysisSettings | None = None,
                label: str | None = None) -> RunAnalysis:
    """Analyse an open run (a file's :class:`artmouth.io.reader.Run`, or a
    :class:`artmouth.engine.memory_log.MemoryRun`) through the front door's
    :func:`artmouth.io.acoustic_input.stream_run`; ``path`` names it in errors."""
    from artmouth.io.acoustic_input import NoAcousticSignal, run_instrument, stream_run

    p = Path(path)
    try:
        try:
            result = stream_run(run, settings, source=str(p))
        except NoAcousticSignal:
            raise InputFileError(f"{p}: the run has no acoustic data (recorded without the "
                                 "acoustic pressure or with a silent instrument); a report needs it") from None
        trace, true = _pressure_trace(run, result, str(p))
        cv = run_instrument(run).control_variable
        meta = dict(run.metadata or {})
        spans = run_spans(run.events(), meta, float(result.recording.meta.get("t0_s", 0.0)),
                          result.recording.duration_s)
        tail = [a for name, a, _ in spans if name == "fail-safe tail"]
        quality = regulation_quality(trace, result, true, tail[0] if tail else math.inf, cv)
        return RunAnalysis(p, label or p.stem, meta, run.status, float(run.duration_s), trace, result,
                           quality, spans, cv)
    except ArtmouthError as e:
        raise _run_error(p, e) from None


def _open(p: Path) -> Run:
    from artmouth.io.acoustic_input import open_mcap

    try:
        return open_mcap(p)
    except ArtmouthError as e:
        raise _run_error(p, e) from None


def precheck(paths, allow_mixed: bool = False) -> None:
    """Cheap checks of several runs before any analysis (metadata and channel counts
    only): each file is a readable run with acoustic data; the fingerings agree unless
    ``allow_mixed``."""
    from artmouth.io.acoustic_input import close_run

    first = None
    for p in map(Path, paths):
        run = _open(p)
        try:
            n_ac = sum(c.messages for c in run.channels() if c.topic == "/acoustic")
            if n_ac == 0:
                raise InputFileError(f"{p}: the run has no acoustic data (recorded without the "
                                     "acoustic pressure or with a silent instrument); a report needs it")
            fingering = (run.metadata.get("instrument") or {}).get("fingering")
        finally:
            close_run(run)
        if first is None:
            first = (p, fingering)
        elif str(fingering) != str(first[1]) and not allow_mixed:
            raise ArtmouthError(f"{p}: fingering {fingering} differs from {first[0]} ({first[1]}); "
                                "thresholds of different fingerings are not comparable "
                                "(use --allow-mixed to compare them anyway)")


def load_runs(paths, settings: AnalysisSettings | None = None) -> list[RunAnalysis]:
    """Load several runs; labels are the file stems, made unique."""
    labels: list[str] = []
    for p in paths:
        stem = Path(p).stem
        label, k = stem, 2
        while label in labels:
            label, k = f"{stem}-{k}", k + 1
        labels.append(label)
    return [load_run(p, settings, label) for p, label in zip(paths, labels, strict=False)]
