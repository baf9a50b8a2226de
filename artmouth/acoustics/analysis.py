"""Top level: :func:`analyze` turns a :class:`Recording` into an :class:`AnalysisResult`.

Pipeline: mode amplitudes (one-period STFT) and detection spectrogram -> theta per
frame -> frame classes -> sweeps -> whistle tones -> transitions -> hysteresis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from artmouth.errors import ArtmouthError

from .analysis_settings import AnalysisSettings
from .attacks import mark_attacks
from .jet import JetFrames, jet_frames
from .notes import Note, per_note
from .pitch import PitchCurve, off_mode_registers, pitch_curves
from .recording import Recording
from .regimes import BROADBAND, KIND_NAMES, NONPERIODIC, QUASI_PERIODIC, SILENT, FrameClasses, classify_frames
from .spectrogram import Spectrogram, spectrogram
from .stft import ModeAmplitudes, mode_amplitudes, noise_amplitude
from .sweeps import Sweep, segment_sweeps, smooth
from .transitions import DEFINITIONS, Hysteresis, Transition, find_transitions, hysteresis, oscillation_thresholds
from .uncertainty import Budget, resolution, threshold_budgets, whistle_budgets
from .whistle import WhistleTone, describe_islands, find_whistle_tones

#: The analysis JSON's schema name and version (docs/analysis-json.md): a change that renames,
#: removes or re-means a field bumps the number; added fields do not.
SCHEMA = "artmouth.analysis/2"


def level_reference(recording) -> str:
    """The levels' reference of a recording: "dB re 20 uPa" (calibrated, Pa) or "dB FS" (its meta says
    ``level_reference``: an uncalibrated microphone, 1 unit = full scale)."""
    from .calibration import CALIBRATED

    meta = getattr(recording, "meta", None) or {}
    return str(meta.get("level_reference", CALIBRATED))


#: a warning when a register plays (median) more than this many cents from its pipe mode
OFF_MODE_CENTS = 50.0


@dataclass(frozen=True)
class AnalysisResult:
    """Everything the analysis found; ``to_dict()`` is the JSON of ``artmouth analyze``.

    recording: the input; settings; modes_hz: mode frequencies used (Hz);
    amplitudes / amplitude_jet: one-period mode amplitudes and theta on their frames;
    spec / frames / jet: detection spectrogram, frame classes and theta on its frames;
    theta_smooth, pm_smooth: smoothed theta and Pm (Pa) on detection frames;
    sweeps, whistle_tones; transitions / hysteresis: regime changes and thresholds by the paper's
    amplitude-crossing definition (what ``reproduce`` and ``calibrate`` use); register_changes /
    register_hysteresis: by the playing frequency (:data:`.transitions.DEFINITIONS`);
    nonperiodic_fraction: fraction of sounding frames that are non-periodic; budgets: the
    thresholds', widths' and whistle tones' uncertainty budgets (:mod:`.uncertainty`); pitch: the
    playing frequency of each regime against Pm and theta (:mod:`.pitch`); warnings: doubts about the
    input (one line each); notes: with ``per_note`` or a fingering track, each note's f1 and name (:mod:`.notes`).
    """

    recording: Recording
    settings: AnalysisSettings
    modes_hz: np.ndarray
    amplitudes: ModeAmplitudes
    amplitude_jet: JetFrames
    spec: Spectrogram
    frames: FrameClasses
    jet: JetFrames
    theta_smooth: np.ndarray
    pm_smooth: np.ndarray
    sweeps: list[Sweep]
    transitions: list[Transition]
    hysteresis: list[Hysteresis]
    whistle_tones: list[WhistleTone]
    nonperiodic_fraction: float
    budgets: list[Budget] = field(default_factory=list)
    register_changes: list[Transition] = field(default_factory=list)
    register_hysteresis: list[Hysteresis] = field(default_factory=list)
    pitch: list[PitchCurve] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[Note] = field(default_factory=list)

    def frame_directions(self, t_s: np.ndarray) -> np.ndarray:
        """Sweep direction ("up", "down", "hold") at times ``t_s`` (s)."""
        bounds = np.array([sw.t_start_s for sw in self.sweeps[1:]])
        names = np.array([sw.direction for sw in self.sweeps])
        return names[np.searchsorted(bounds, t_s, side="right")]

    def kind_fractions(self) -> dict[str, float]:
        """Fraction of all frames of each kind."""
        n = max(1, len(self.frames.kind))
        return {name: float(np.sum(self.frames.kind == code) / n)
                for code, name in KIND_NAMES.items()}

    def to_pandas(self):
        """One row per detected regime change: direction, modes, theta and pressure with their uncertainties."""
        import pandas as pd

        return pd.DataFrame([tr.to_dict() for tr in self.transitions])

    def plot(self, ax=None, modes: tuple[int, ...] = (1, 2)):
        """The transition diagram (figs. 18-19): mode amplitudes against theta, one panel per direction."""
        from .plotting import transition_diagram

        return transition_diagram(self, ax, modes)

    def width_status(self, h: Hysteresis) -> dict:
        """``width_status`` ("resolved", "not resolved" when negative, None without a width) and
        ``width_interval`` (k = 1, from the width's budget; None without one) of a hysteresis pair."""
        if h.width is None:
            return {"width_status": None, "width_interval": None}
        pair = f"{h.from_regime}<->{h.to_regime}"
        b = next((b for b in self.budgets if b.quantity == "width" and b.pair == pair), None)
        r = resolution(h.width, 0.0 if b is None else b.combined)
        return {"width_status": r["status"], "width_interval": None if b is None else r["interval"]}

    def to_dict(self) -> dict:
        """JSON-ready summary (no per-frame arrays; NaN becomes None)."""
        k = self.frames.kind
        hop = self.spec.hop_s
        rec = {"calibration": "Pa", "level_reference": level_reference(self.recording),
               **self.recording.summary()}
        return _jsonable({
            "schema": SCHEMA,
            "recording": rec,
            "settings": self.settings.to_dict(),
            "modes_hz": [float(f) for f in self.modes_hz],
            "frames": {"count": int(len(k)), "hop_s": hop, "window_s": self.spec.window_s,
                       "fractions": self.kind_fractions()},
            "main_level_pa": self.frames.main_level_pa,
            "sweeps": [sw.to_dict() for sw in self.sweeps],
            "definitions": DEFINITIONS,
            "transitions": [tr.to_dict() for tr in self.transitions],
            "hysteresis": [{**h.to_dict(), **self.width_status(h), "definition": "amplitude_crossing"}
                           for h in self.hysteresis],
            "register_changes": [tr.to_dict() for tr in self.register_changes],
            "register_hysteresis": [{**h.to_dict(), "definition": "playing_frequency"}
                                    for h in self.register_hysteresis],
            "pitch_against_pressure": [c.to_dict() for c in self.pitch],
            "warnings": list(self.warnings),
            "notes": [n.to_dict() for n in self.notes],
            "uncertainty_budgets": [b.to_dict() for b in self.budgets],
            "oscillation": oscillation_thresholds(self.transitions),
            "whistle_tones": [w.to_dict() for w in self.whistle_tones],
            "nonperiodic_fraction": self.nonperiodic_fraction,
            "nonperiodic": {
                "quasi_periodic_s": float(np.sum(k == QUASI_PERIODIC) * hop),
                "broadband_s": float(np.sum(k == BROADBAND) * hop),
                "transitions_via_nonperiodic": int(sum(tr.via_nonperiodic_s > 0
                                                       for tr in self.transitions)),
            },
            "theta_range": [float(np.min(self.jet.theta)), float(np.max(self.jet.theta))],
        })


def _jsonable(x):
    """Plain Python containers and numbers; non-finite floats become None."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def analyze(recording: Recording, settings: AnalysisSettings | None = None) -> AnalysisResult:
    """Analyse one recording (see the module docstring for the stages)."""
    s = settings or AnalysisSettings()
    rec = recording
    fs, f1 = rec.acoustic_rate_hz, rec.f1_hz
    mouth_s = len(rec.pressure()[0]) / rec.pressure()[1] if rec.has_pressure else rec.duration_s
    if mouth_s < rec.duration_s - max(0.05, 0.01 * rec.duration_s):
        raise ArtmouthError(f"mouth pressure lasts {mouth_s:.4g} s but the acoustic signal "
                            f"{rec.duration_s:.4g} s: the channels do not cover the same run")
    modes = rec.modes(s.n_modes)
    if len(modes) == 0:
        raise ArtmouthError(f"no pipe mode below the Nyquist frequency {fs / 2:g} Hz")
    amps = mode_amplitudes(rec.acoustic_pa, fs, f1, modes, s.window_periods, s.hop_periods,
                           s.window, s.oversample, s.mode_tolerance)
    fmax = modes[-1] * (1 + s.mode_tolerance) * s.fmax_factor
    if fmax >= fs / 2:
        fmax = fs / 2
    spec = spectrogram(rec.acoustic_pa, fs, f1, fmax, s.detect_window_periods,
                       s.detect_hop_periods, s.detect_window)
    jet = jet_frames(rec.mouth_pa, rec.mouth_rate_hz, spec.t_s, spec.window_s, f1, rec.W_m,
                     rec.rho_kg_m3)
    amp_jet = jet_frames(rec.mouth_pa, rec.mouth_rate_hz, amps.t_s, amps.window_s, f1,
                         rec.W_m, rec.rho_kg_m3)
    frames = classify_frames(spec, modes, s, rec.modulation_hz(s))
    return finish(rec, s, modes, amps, amp_jet, spec, frames, jet)


def with_noise_floor(amps: ModeAmplitudes, frames: FrameClasses, spec: Spectrogram,
                     s: AnalysisSettings) -> ModeAmplitudes:
    """``amps`` with the noise's rms amplitude in its ENBW on its frames (Pa), from the detection
    frames' floor (the nearest detection frame), and the settings' ``floor_margin_db``."""
    if len(frames.t_s) == 0:
        return amps
    ft, t = frames.t_s, amps.t_s
    floor = np.empty(len(t))
    for a in range(0, len(t), _FLOOR_CHUNK):  # element by element: chunks bound the temporaries, not the values
        tt = t[a:a + _FLOOR_CHUNK]
        i = np.clip(np.searchsorted(ft, tt), 0, len(ft) - 1)
        j = np.clip(i - 1, 0, len(ft) - 1)
        near = np.where(np.abs(ft[j] - tt) < np.abs(ft[i] - tt), j, i)
        floor[a:a + len(tt)] = noise_amplitude(frames.floor_pa[near], spec.enbw_bins * spec.df_hz, amps.enbw_hz)
    return replace(amps, floor_pa=floor, floor_margin_db=s.floor_margin_db)


_FLOOR_CHUNK = 1 << 16  #: one-period frames given their noise floor at once


def finish(rec, s: AnalysisSettings, modes: np.ndarray, amps: ModeAmplitudes,
           amp_jet: JetFrames, spec: Spectrogram, frames: FrameClasses,
           jet: JetFrames) -> AnalysisResult:
    """The stages after frame classification, on per-frame arrays only (shared by
    :func:`analyze` and the streaming analyser of :mod:`.stream`)."""
    hop = spec.hop_s
    amps = with_noise_floor(amps, frames, spec, s)
    pm_smooth = smooth(jet.pm_pa, hop, s.smooth_s)
    theta_smooth = smooth(jet.theta, hop, s.smooth_s)
    sweeps = segment_sweeps(frames.t_s, jet.pm_pa, hop, s.smooth_s, s.sweep_fraction,
                            s.min_sweep_pa)
    notes: list[Note] = []
    track = [tuple(r) for r in s.fingering_track] or None
    if s.per_note or track:
        frames, notes = per_note(frames, hop, len(modes), s.note_gap_s, s.tuning_hz, track)
    frames = mark_attacks(frames, pm_smooth, sweeps, hop, s)
    if notes:  # the mode amplitudes are the given f1's bands: another note's levels are not in them
        islands: list[tuple] = []
    else:
        islands, frames = find_whistle_tones(frames, jet, sweeps, hop, s, pm_smooth)
    whistles = describe_islands(islands, frames, jet, theta_smooth, pm_smooth, sweeps, amps,
                                spec.window_s)
    pm_rate = rec.mouth_rate_hz if rec.has_pressure else None
    transitions = find_transitions(frames.by_amplitude(), jet, theta_smooth, pm_smooth, sweeps, hop, s,
                                   amps, spec.window_s, "amplitude_crossing", pm_rate)
    registers = find_transitions(frames, jet, theta_smooth, pm_smooth, sweeps, hop, s, amps,
                                 spec.window_s, "playing_frequency", pm_rate)
    sounding = int(np.sum(frames.kind != SILENT))
    nonper = int(np.sum(np.isin(frames.kind, NONPERIODIC)))
    fraction = nonper / sounding if sounding else 0.0
    warnings = []
    for n in notes:  # a note's fingering that its playing frequency does not match
        sel = (frames.t_s >= n.t_start_s) & (frames.t_s <= n.t_stop_s)
        off = off_mode_registers(replace(frames, t_s=frames.t_s[sel], kind=frames.kind[sel], regime=frames.regime[sel],
                                         f0_hz=frames.f0_hz[sel]), n.f1_hz * np.arange(1, len(modes) + 1),
                                 OFF_MODE_CENTS) if n.register_reference == "fingering" else []
        for reg, d in off:
            warnings.append(f"the note at {n.t_start_s:.2f}-{n.t_stop_s:.2f} s (fingering {n.note}) plays register "
                            f"{reg} {d:+.0f} cents from k f1 = {reg * n.f1_hz:.1f} Hz (median): more than "
                            f"{OFF_MODE_CENTS:g} cents from every pipe mode; check the fingering track")
    for reg, dev in off_mode_registers(frames, modes, OFF_MODE_CENTS) if not notes else []:
        mode = modes[min(reg, len(modes)) - 1]
        warnings.append(f"register {reg} plays {dev:+.0f} cents from its pipe mode {mode:.1f} Hz (median): more "
                        f"than {OFF_MODE_CENTS:g} cents from every pipe mode; check f1, the fingering or the mode "
                        "frequencies")
    return AnalysisResult(rec, s, modes, amps, amp_jet, spec, frames, jet, theta_smooth,
                          pm_smooth, sweeps, transitions, hysteresis(transitions), whistles,
                          float(fraction), (threshold_budgets(transitions, rec, s)
                                            + whistle_budgets(whistles, hop, rec, s)) if rec.W_m is not None else [],
                          registers, hysteresis(registers), pitch_curves(frames, jet, sweeps, modes), warnings,
                          notes)


__all__ = ["AnalysisResult", "analyze", "finish"]
