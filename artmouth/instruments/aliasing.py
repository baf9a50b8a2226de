"""Spectral purity of a synthesised pressure: non-harmonic lines and aliases.

A sampled non-linear source folds its harmonics above fs/2 back into the band,
at ``|k f0 - j fs|``. This module measures, on steady segments of a pressure
signal, the largest spectral *line* that is not a harmonic of the fundamental,
in dB below the fundamental, and tells aliases from other non-harmonic lines:

* a **line** is a local maximum of the Blackman-Harris (4-term, sidelobes
  -92 dB) amplitude spectrum at least ``LINE_PROMINENCE_DB`` above the median of
  the spectrum within +-``FLOOR_HALF_WIDTH_HZ`` (turbulence noise and the noise
  bumps of the pipe resonances are not lines);
* a line is **harmonic** when it lies within the harmonic tolerance of k*f0
  (k >= 1): the window's main lobe plus k*HARMONIC_SPREAD*f0 (the f0 of a steady
  segment wanders by up to STEADY_REL, harmonic k by k times that), f0 being
  refined by least squares on the strong harmonics;
* a non-harmonic line is an **alias** when it lies within
  ``ALIAS_TOL_BINS`` bins plus k*F0_ERROR_BINS bins of ``|k f0 - j fs|`` for
  some harmonic k above fs/2 (j = 1..ALIAS_FOLDS): an alias family sits at the
  exact offset (-j fs mod f0) from the harmonics, fixed by fs;
* otherwise it is a **pipe**-mode combination, which the physics allows, when
  it lies within PIPE_PULL_BANDWIDTHS bandwidths f_p/Q_p (plus the main lobe)
  of ``+-f_p + k f0`` for a pipe mode (f_p, Q_p) of the fingering: a pipe mode
  that sounds weakly (or is driven by the turbulence) besides the regime,
  pulled off its resonance by the jet's phase, mixes with the harmonics
  through the jet's non-linearity (quasi-periodic regimes, the Eb fingering's
  inharmonic modes); a line at a pipe resonance itself (k = 0) is a pipe line
  before any alias test;
* a **sideband** when it lies within the harmonic tolerance of ``k f0 +- m f_m``
  (m = 1..SIDEBAND_ORDERS) for a known modulation frequency f_m of the run (its
  dither, ``modulation_hz``): the mouth pressure's ripple modulates the jet, a
  physical line, not a defect of the synthesis;
* any other non-harmonic line is "other".

A segment is **periodic** when no pipe-mode combination reaches PERIODIC_DB
re the fundamental; otherwise it is quasi-periodic, which the frame detector
of :mod:`artmouth.acoustics` counts, and the alias test is unreliable there
(pipe and alias lines are both combs of spacing f0; only their offsets differ).

Two uses. **Aliasing** is a defect of the synthesis, tested:
on noise-free steady holds no alias line at or above ALIAS_MAX_DB re the
fundamental, and no line that moves when the output rate changes
(:func:`moving_lines`: an alias sits at ``|k f0 - j fs|``, a physical line does
not depend on fs). The **physical** non-harmonic lines (sidebands, pipe-mode
combinations, noise-driven lines at a pipe resonance, transients) are
predictions of the model: :attr:`SegmentPurity.lines` lists them with their
levels, with no pass/fail. Known limit: an alias within a pipe mode's
combination band is taken for the pipe line.

A segment is **steady** when its fundamental is sounding (within
``SOUNDING_DB`` of the loudest segment's) and the same, to ``STEADY_REL`` of
f0, in both halves of the segment (no regime change, no glide).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

LINE_PROMINENCE_DB = 15.0   #: a line stands this far above the local median (dB)
FLOOR_HALF_WIDTH_HZ = 150.0  #: half-width of the local-median window (Hz)
HARMONIC_TOL_BINS = 4.0     #: main-lobe half-width of the Blackman-Harris window (bins)
STEADY_REL = 2e-3           #: f0 of the two halves agree to this fraction
HARMONIC_SPREAD = STEADY_REL  #: harmonic k of a steady f0 spreads over +-k*HARMONIC_SPREAD*f0
ALIAS_TOL_BINS = 0.5        #: alias tolerance: this many bins plus k times the f0 error
F0_ERROR_BINS = 0.002       #: error of the least-squares f0 (bins); harmonic k's alias moves k times it
ALIAS_FOLDS = 2             #: aliases |k f0 - j fs| are sought for j = 1..ALIAS_FOLDS (source harmonics up to 2.5 fs)
SOUNDING_DB = 40.0          #: fundamental within this of the loudest segment's
MIN_F0_HZ = 100.0
PIPE_PULL_BANDWIDTHS = 2.0  #: a weak pipe mode sounds within this many bandwidths f_p/Q_p of its resonance
PERIODIC_DB = -60.0         #: a segment is periodic when no pipe-mode combination reaches this level
ALIAS_MAX_DB = -60.0        #: the alias test: no alias line at or above this, dB re the fundamental
SIDEBAND_ORDERS = 2         #: modulation sidebands k f0 +- m f_m are sought for m = 1..SIDEBAND_ORDERS
TWO_RATES = (50_000.0, 60_000.0)  #: the alias test's two output rates (Hz)
#: the alias test's noise-free holds: (fingering, head, theta, kicked mode), a stable stretch of each regime
#: of the predictive heads (docs/branches.md)
TWO_RATE_HOLDS = (("G4_bore", "jetdrive_straight", 6.0, 1), ("G4_bore", "jetdrive_straight", 12.0, 2),
                  ("G4_bore", "jetdrive_chamfered", 8.0, 1), ("G4_bore", "jetdrive_chamfered", 12.0, 2),
                  ("Eb_bore", "jetdrive_chamfered", 6.0, 1))


@dataclass
class Line:
    f_hz: float
    level_db: float  #: re the fundamental's amplitude
    kind: str        #: "alias" (|k f0 - j fs|), "pipe" (+-f_p + k f0), "sideband" (k f0 +- m f_m) or "other"
    k: int = 0       #: the aliased harmonic (alias); the combination's order k (pipe: 0 at the resonance itself)


@dataclass
class SegmentPurity:
    t_s: float       #: segment centre (s)
    f0_hz: float
    fundamental_db: float  #: amplitude of the fundamental (dB re 1 Pa, window-corrected)
    worst: Line | None     #: the largest alias or "other" line (what the criterion counts)
    worst_alias: Line | None
    worst_pipe: Line | None = None  #: the largest pipe-mode combination (physics; not counted)
    lines: list[Line] = field(default_factory=list)  #: every non-harmonic line, by frequency
    df_hz: float = 0.0     #: the spectrum's bin width (Hz)

    def worst_of(self, kind: str) -> Line | None:
        """The largest line of one kind ("alias", "pipe", "sideband", "other"), None when there is none."""
        of = [ln for ln in self.lines if ln.kind == kind]
        return max(of, key=lambda ln: ln.level_db) if of else None

    @property
    def worst_db(self) -> float:
        """Largest non-harmonic line, dB re the fundamental (-inf when none)."""
        return self.worst.level_db if self.worst else -math.inf

    @property
    def worst_alias_db(self) -> float:
        return self.worst_alias.level_db if self.worst_alias else -math.inf

    @property
    def worst_pipe_db(self) -> float:
        return self.worst_pipe.level_db if self.worst_pipe else -math.inf

    @property
    def periodic(self) -> bool:
        """No pipe-mode combination at or above PERIODIC_DB (not a quasi-periodic regime)."""
        return self.worst_pipe_db < PERIODIC_DB


def _bh4(n: int) -> np.ndarray:
    a = (0.35875, 0.48829, 0.14128, 0.01168)
    x = 2.0 * np.pi * np.arange(n) / n
    return a[0] - a[1] * np.cos(x) + a[2] * np.cos(2 * x) - a[3] * np.cos(3 * x)


def _spectrum(x: np.ndarray, fs: float):
    n = len(x)
    w = _bh4(n)
    mag = np.abs(np.fft.rfft((x - np.mean(x)) * w)) * (2.0 / np.sum(w))
    return np.fft.rfftfreq(n, 1.0 / fs), 20.0 * np.log10(mag + 1e-30)


def _peak(f, db, i):
    """Parabolic interpolation of a peak on the dB spectrum: (frequency, level)."""
    if i <= 0 or i >= len(db) - 1:
        return f[i], db[i]
    a, b, c = db[i - 1], db[i], db[i + 1]
    den = a - 2 * b + c
    d = 0.5 * (a - c) / den if den != 0 else 0.0
    return f[i] + d * (f[1] - f[0]), b - 0.25 * (a - c) * d


def _fundamental(f, db, fmax):
    """Lowest strong peak whose multiples carry the strong peaks: (f0, level)."""
    band = (f >= MIN_F0_HZ) & (f <= fmax)
    idx = np.flatnonzero(band)
    i_max = idx[np.argmax(db[idx])]
    top = db[i_max]
    # candidates: local maxima within 30 dB of the strongest, lowest first
    cand = [i for i in idx[1:-1] if db[i] >= top - 30.0 and db[i] >= db[i - 1] and db[i] >= db[i + 1]]
    fp, _ = _peak(f, db, i_max)
    for i in cand:
        fc, lc = _peak(f, db, i)
        r = fp / fc
        if abs(r - round(r)) < 0.02:
            return fc, lc, i
    return fp, top, i_max


def segment_purity(x, fs: float, t_s: float = 0.0, fmax_hz: float | None = None,
                   pipe_modes=(), modulation_hz=()) -> SegmentPurity:
    """Purity of one segment ``x`` sampled at ``fs`` (Hz); lines up to ``fmax_hz`` (default fs/2).

    pipe_modes: (f_p Hz, Q_p) of the fingering's modes, for the pipe-combination test;
    modulation_hz: known modulation frequencies (Hz, e.g. the run's dither), for the sideband test.
    """
    x = np.asarray(x, dtype=np.float64)
    f, db = _spectrum(x, fs)
    df = f[1] - f[0]
    fmax = fs / 2.0 if fmax_hz is None else min(fmax_hz, fs / 2.0)
    f0, l0, i0 = _fundamental(f, db, min(fmax, 5000.0))
    # refine f0 on the strong harmonics (least squares through the origin)
    num = den = 0.0
    for k in range(1, int(fmax / f0) + 1):
        j = int(round(k * f0 / df))
        lo, hi = max(j - 3, 1), min(j + 4, len(db) - 1)
        if hi <= lo:
            break
        i: int | np.integer[Any] = lo + int(np.argmax(db[lo:hi]))  # also the loop over numpy indices below
        if db[i] < l0 - 50.0:
            continue
        fk, _ = _peak(f, db, i)
        num += k * fk
        den += k * k
    if den > 0:
        f0 = num / den
    tol = HARMONIC_TOL_BINS * df
    # local floor: running median of the dB spectrum
    hw = max(int(FLOOR_HALF_WIDTH_HZ / df), 8)
    step = max(hw // 4, 1)
    centres = np.arange(0, len(db), step)
    med = np.array([np.median(db[max(c - hw, 0):c + hw + 1]) for c in centres])
    floor = np.interp(np.arange(len(db)), centres, med)
    is_max = np.zeros(len(db), bool)
    is_max[1:-1] = (db[1:-1] >= db[:-2]) & (db[1:-1] > db[2:])
    cand = np.flatnonzero(is_max & (db > floor + LINE_PROMINENCE_DB) & (f > MIN_F0_HZ / 2) & (f <= fmax))
    kmax = int((ALIAS_FOLDS + 0.5) * fs / f0) + 1
    ks = np.arange(int(fs / 2 / f0) + 1, kmax + 1)
    alias_f = np.concatenate([np.abs(ks * f0 - j * fs) for j in range(1, ALIAS_FOLDS + 1)])
    alias_k = np.concatenate([ks] * ALIAS_FOLDS)
    worst = worst_alias = worst_pipe = None
    lines: list[Line] = []
    for i in cand:
        fp, lp = _peak(f, db, i)
        k = max(int(round(fp / f0)), 1)
        if abs(fp - k * f0) <= tol + k * HARMONIC_SPREAD * f0:
            continue  # harmonic (tolerance: main lobe plus the spread of a steady f0)
        j = int(np.argmin(np.abs(alias_f - fp)))
        ka = int(alias_k[j])
        line = Line(fp, lp - l0, "other")
        if _pipe_combination(fp, f0, pipe_modes, tol, orders=(0,)) is not None:
            # at a pipe resonance itself: a pipe component first of all
            line = Line(fp, lp - l0, "pipe", 0)
            lines.append(line)
            if worst_pipe is None or line.level_db > worst_pipe.level_db:
                worst_pipe = line
            continue
        if abs(alias_f[j] - fp) <= (ALIAS_TOL_BINS + ka * F0_ERROR_BINS) * df:
            line = Line(fp, lp - l0, "alias", ka)
            if worst_alias is None or line.level_db > worst_alias.level_db:
                worst_alias = line
        elif _sideband(fp, f0, modulation_hz, tol):
            lines.append(Line(fp, lp - l0, "sideband"))
            continue
        elif (order := _pipe_combination(fp, f0, pipe_modes, tol)) is not None:
            line = Line(fp, lp - l0, "pipe", order)
            lines.append(line)
            if worst_pipe is None or line.level_db > worst_pipe.level_db:
                worst_pipe = line
            continue
        lines.append(line)
        if worst is None or line.level_db > worst.level_db:
            worst = line
    return SegmentPurity(t_s, f0, l0, worst, worst_alias, worst_pipe, sorted(lines, key=lambda ln: ln.f_hz), df)


def _sideband(fp, f0, modulation_hz, tol) -> bool:
    """Is ``fp`` a modulation sideband k f0 +- m f_m (k >= 0, m = 1..SIDEBAND_ORDERS) of a known f_m?"""
    for fm in modulation_hz:
        for m in range(1, SIDEBAND_ORDERS + 1):
            for sgn in (1.0, -1.0):
                c = fp - sgn * m * fm
                k = round(c / f0)
                if k >= 0 and abs(c - k * f0) <= tol + k * HARMONIC_SPREAD * f0:
                    return True
    return False


def _pipe_combination(fp, f0, pipe_modes, tol, orders=None) -> int | None:
    """The order k when ``fp`` is within a mode's half-bandwidth of +-f_p + k f0 (k in ``orders``;
    None: any), else None."""
    for fm, qm in pipe_modes:
        half = tol + PIPE_PULL_BANDWIDTHS * fm / qm
        for sgn in (1.0, -1.0):
            r = (fp - sgn * fm) / f0
            k = round(r)
            if orders is not None and k not in orders:
                continue
            if abs(r - k) * f0 <= half:
                return int(k)
    return None


def moving_lines(a: SegmentPurity, b: SegmentPurity, level_db: float = ALIAS_MAX_DB) -> list[Line]:
    """Lines at or above ``level_db`` (re the fundamental) in one of two analyses of the same steady sound at
    two output rates that have no counterpart in the other (within the harmonic tolerance of its frequency):
    an alias moves with fs (``|k f0 - j fs|``), a line of the physics does not."""
    out = []
    for x, y in ((a, b), (b, a)):
        df = max(x.df_hz, y.df_hz)
        for ln in x.lines:
            if ln.level_db < level_db:
                continue
            k = max(int(round(ln.f_hz / x.f0_hz)), 1)
            tol = HARMONIC_TOL_BINS * df + k * HARMONIC_SPREAD * x.f0_hz
            if not any(abs(m.f_hz - ln.f_hz) <= tol for m in y.lines):
                out.append(ln)
    return out


def steady_segments(p, fs: float, seg_s: float = 0.2, hop_s: float = 1.0, t0_s: float = 0.0):
    """Steady segments of ``p``: list of (start index, stop index)."""
    p = np.asarray(p, dtype=np.float64)
    n = int(round(seg_s * fs))
    h = int(round(hop_s * fs))
    starts = list(range(0, len(p) - n + 1, h))
    found = []
    for s in starts:
        x = p[s:s + n]
        if not np.any(x):
            continue
        half = n // 2
        f_a, db_a = _spectrum(x[:half], fs)
        f_b, db_b = _spectrum(x[half:], fs)
        fa, la, _ = _fundamental(f_a, db_a, 5000.0)
        fb, _, _ = _fundamental(f_b, db_b, 5000.0)
        if abs(fa - fb) <= STEADY_REL * fa + 0.2 * (f_a[1] - f_a[0]):
            found.append((s, s + n, la))
    if not found:
        return []
    loud = max(la for _, _, la in found)
    return [(a, b) for a, b, la in found if la >= loud - SOUNDING_DB]


def run_purity(p, fs: float, seg_s: float = 0.2, hop_s: float = 1.0, fmax_hz: float | None = None,
               pipe_modes=(), modulation_hz=()):
    """Purity of every steady segment of a run's pressure ``p`` (list of :class:`SegmentPurity`)."""
    p = np.asarray(p, dtype=np.float64)
    return [segment_purity(p[a:b], fs, t_s=(a + b) / 2 / fs, fmax_hz=fmax_hz, pipe_modes=pipe_modes,
                           modulation_hz=modulation_hz)
            for a, b in steady_segments(p, fs, seg_s, hop_s)]


def hold_purity(fingering, geometry, theta: float, mode: int, fs: float, seconds: float = 1.6,
                analysed_s: float = 0.4) -> SegmentPurity:
    """Purity of the last ``analysed_s`` of a noise-free steady hold (turbulence off, pipe mode ``mode``
    kicked, constant Pm at ``theta``; :func:`artmouth.instruments.branches.holds.hold`) at output rate ``fs``."""
    from .branches.holds import hold
    from .recorder import RecorderModel

    m = RecorderModel(fingering, geometry, acoustic_rate_hz=fs, seed=1, pm_max_pa=1500.0, turbulence_coefficient=0.0)
    p = hold(m, theta, seconds, mode)
    return segment_purity(p[-int(analysed_s * fs):], fs, pipe_modes=[(md.f, md.Q) for md in m.fingering.modes])
