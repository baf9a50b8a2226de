"""Synthetic recordings with known answers, built here (independently of the
analysis code) and handed to the tests through fixtures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from artmouth.acoustics import Recording

F1, W, RHO = 392.0, 4.5e-3, 1.2


def pressure_for(theta: float | np.ndarray) -> np.ndarray:
    """Pm (Pa) giving a dimensionless jet velocity theta (Bernoulli)."""
    return 0.5 * RHO * (np.asarray(theta) * F1 * W) ** 2


@dataclass
class Truth:
    """Regime thresholds of the synthetic instrument (theta)."""

    onset_up: float = 5.0
    up_12: float = 10.6
    down_21: float = 8.6
    offset_down: float = 4.6
    # (theta_lo, theta_hi, mode, level_db re regime-1 reference amplitude, direction)
    whistles: list = field(default_factory=list)


def _smooth_indicator(x: np.ndarray, n: int) -> np.ndarray:
    k = np.ones(n) / n
    return np.convolve(x.astype(float), k, mode="same")


def ramp_recording(truth: Truth | None = None, *, duration_s: float = 24.0, n_cycles: int = 1,
                   theta_max: float = 13.0, fs: float = 50_000.0, fs_pm: float = 25_000.0,
                   noise_pa: float = 0.5, turbulence: float = 0.01, pm_noise_pa: float = 0.5,
                   drift: float = 0.15, a1: float = 300.0, a2: float = 250.0,
                   f2_ratio: float = 2.02, seed: int = 1, tones: bool = True,
                   mode_frequencies=None) -> Recording:
    """Triangular Pm ramps (linear in pressure) from ~0 to theta_max and back,
    ``n_cycles`` times; regimes switch at the Truth thresholds; amplitudes drift
    slowly; white noise growing with Pm; optional whistle-tone islands."""
    tr = truth or Truth()
    rng = np.random.default_rng(seed)
    p_max = float(pressure_for(theta_max))

    def pm_of(t):
        phase = (t / duration_s * n_cycles) % 1.0
        tri = 1 - np.abs(2 * phase - 1)  # 0 -> 1 -> 0 per cycle
        return 1.0 + (p_max - 1.0) * tri, np.where(phase < 0.5, 1, -1)

    n = int(duration_s * fs)
    t = np.arange(n) / fs
    pm, up = pm_of(t)
    th = np.sqrt(2 * pm / RHO) / (F1 * W)
    x = (noise_pa + turbulence * pm) * rng.standard_normal(n)
    if tones:
        reg = np.where(up > 0, (th >= tr.onset_up).astype(int) + (th >= tr.up_12),
                       np.where(th >= tr.down_21, 2, np.where(th >= tr.offset_down, 1, 0)))
        fade = int(0.01 * fs)
        drift_t = 1 + drift * np.sin(2 * np.pi * t / 7.0 + 0.3)
        f_r1 = F1 * (1 + 0.003 * (th - 8))
        f_r2 = f2_ratio * F1 * (1 + 0.002 * (th - 10))
        ph1 = 2 * np.pi * np.cumsum(f_r1) / fs
        ph2 = 2 * np.pi * np.cumsum(f_r2) / fs + 1.0
        g1 = _smooth_indicator(reg == 1, fade)
        g2 = _smooth_indicator(reg == 2, fade)
        s1 = sum(h * np.sin(k * ph1 + 0.4 * k) for k, h in enumerate((1, 0.35, 0.12, 0.05), 1))
        s2 = sum(h * np.sin(k * ph2 + 0.2 * k) for k, h in enumerate((1, 0.25, 0.08), 1))
        x += a1 * (0.6 + 0.04 * th) * drift_t * g1 * s1 + a2 * (0.6 + 0.03 * th) * drift_t * g2 * s2
        modes = np.asarray(mode_frequencies if mode_frequencies is not None
                           else F1 * np.arange(1, 9))
        for lo, hi, mode, level_db, direction in tr.whistles:
            sel = ((th >= lo) & (th <= hi) & ((up > 0) if direction == "up" else (up < 0)))
            env = _smooth_indicator(sel, int(0.005 * fs))
            fw = modes[mode - 1] * (1.0 + 0.004 * (th - lo))
            x += a1 * 10 ** (level_db / 20) * env * np.sin(2 * np.pi * np.cumsum(fw) / fs)
    m = int(duration_s * fs_pm)
    tm = np.arange(m) / fs_pm
    pm_m, _ = pm_of(tm)
    pm_meas = pm_m + pm_noise_pa * rng.standard_normal(m)
    return Recording(x, fs, pm_meas, fs_pm, F1, W, RHO,
                     mode_frequencies_hz=None if mode_frequencies is None else tuple(modes),
                     target_pa=pm_m, source="synthetic ramp")


def steady_recording(sections, *, fs: float = 50_000.0, theta: float = 7.0,
                     noise_pa: float = 0.5, seed: int = 2) -> Recording:
    """Constant Pm; ``sections`` is a list of (duration_s, kind) with kind
    "periodic" (regime 1), "quasi" (regime 1 + an inharmonic line at 2.37 f1 and
    its combination tones) or "silent"."""
    rng = np.random.default_rng(seed)
    parts = []
    t0 = 0.0
    for dur, kind in sections:
        n = int(dur * fs)
        t = t0 + np.arange(n) / fs
        x = noise_pa * rng.standard_normal(n)
        p1 = 2 * np.pi * F1 * 1.003 * t
        if kind in ("periodic", "quasi"):
            x += 200 * (np.sin(p1) + 0.3 * np.sin(2 * p1 + 0.5) + 0.1 * np.sin(3 * p1))
        if kind == "quasi":
            pb = 2 * np.pi * 2.37 * F1 * t + 0.7
            x += 200 * (0.3 * np.sin(pb) + 0.08 * np.sin(pb - p1) + 0.06 * np.sin(pb + p1))
        parts.append(x)
        t0 += dur
    x = np.concatenate(parts)
    fs_pm = 25_000.0
    pm = np.full(int(len(x) / fs * fs_pm), float(pressure_for(theta)))
    pm += 0.3 * rng.standard_normal(len(pm))
    return Recording(x, fs, pm, fs_pm, F1, W, RHO, source="synthetic steady")


def namespace():
    """Namespace of the generators above."""
    class S:
        pass
    ns = S()
    ns.Truth, ns.ramp, ns.steady, ns.pressure_for = Truth, ramp_recording, steady_recording, pressure_for
    ns.F1, ns.W, ns.RHO = F1, W, RHO
    return ns
