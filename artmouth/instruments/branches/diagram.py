"""The branch diagram of a recorder head: periodic regimes 1 and 2 against theta, with their stability.

:func:`compute_branches` builds the kernel's model (:class:`RecorderModel`, noise off), seeds each
regime from a short hold of the time-domain kernel with that pipe mode kicked (the seed is only
Newton's starting guess: the branch points solve the harmonic-balance equations), corrects it at
the seed theta, and continues it both ways in theta by pseudo-arclength until it leaves the theta
range or its amplitude vanishes (a Hopf point of the rest state). Every point gets its Floquet
exponents by Hill's method (:mod:`.stability`).
"""

from __future__ import annotations

import math

import numpy as np

from artmouth.errors import ParameterError

from ..jet_response import BAND
from ..recorder import RecorderModel
from .continuation import ContinuationError, continue_branch, newton
from .harmonic_balance import PeriodicModel
from .holds import hold, periodic_fit
from .result import Branch, Branches
from .stability import classify, floquet_exponents

SEED_THETA = {1: 6.0, 2: 12.0}  #: where each regime is seeded (inside the shipped heads' regimes)
SEED_SECONDS = 1.0  #: length of the seeding hold (s); the last 30 % is fitted
MODE_TOLERANCE = 0.06  #: a harmonic within 6 % of a pipe mode is that mode's line (as acoustics.stft.mode_amplitudes)


def validate_theta_range(model: RecorderModel, theta_range: tuple[float, float]) -> tuple[float, float]:
    """The theta range, checked: finite, increasing, and where the jet's response is fitted.

    The stability jet is fitted over St = w b/Uj in :data:`~artmouth.instruments.jet_response.BAND`:
    at pipe mode 1 St = 2 pi f1 b/(theta f1 W), so theta in [2 pi b/(W St_max), 2 pi b/(W St_min)].
    """
    lo, hi = (float(v) for v in theta_range)
    b_over_w = model.geometry.half_width_over_h * model.geometry.h_m / model.W_m
    t_min = max(2 * math.pi * b_over_w / BAND[1], float(model.theta(model.pm_min_pa)))
    t_max = 2 * math.pi * b_over_w / BAND[0]
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ParameterError("theta range", (lo, hi), "two finite values, the lower first")
    for name, v in (("theta_min", lo), ("theta_max", hi)):
        if not t_min <= v <= t_max:
            raise ParameterError(name, v, f"within the model's validity {t_min:.2f}-{t_max:.2f} (the jet's "
                                 f"response is fitted for St {BAND[0]:g}-{BAND[1]:g} at pipe mode 1)")
    return lo, hi


def _validate_geometry(geometry, overrides: dict) -> None:
    """Refuse a geometry (preset or file) or an override outside its documented physical range
    (:data:`~artmouth.instruments.parameter_table.RANGES`)."""
    from ..parameter_table import RANGES, in_range, outside_range

    if isinstance(geometry, str):
        bad = outside_range(geometry)
        if bad:
            raise ParameterError(f"geometry {geometry}", bad[0].split(" = ")[0], f"every field within its physical "
                                 f"range: {'; '.join(bad)}")
    for name, value in overrides.items():
        if in_range(name, float(value)) is False:
            r = RANGES[name]
            raise ParameterError(name, value, f"within its physical range {r.lo:g}-{r.hi:g} {r.unit}")


def seed_point(pm: PeriodicModel, theta: float, regime: int) -> np.ndarray:
    """A converged branch point ``[x, theta]`` of regime ``regime`` at ``theta``, from a kicked hold."""
    model = pm.model
    p = hold(model, theta, SEED_SECONDS, kick_mode=regime)
    rate = model.acoustic_rate_hz
    f, amps = periodic_fit(p[-int(0.3 * SEED_SECONDS * rate):], rate, pm.H)
    f_mode = model.mode_frequencies_hz[regime - 1]
    if not abs(f / f_mode - 1.0) < MODE_TOLERANCE or not np.isfinite(f):
        raise ContinuationError(f"no regime {regime} at theta = {theta:g}: the kernel's hold with pipe mode {regime} "
                                f"kicked plays {f:.1f} Hz (mode {regime}: {f_mode:.1f} Hz)")
    w = 2 * math.pi * f
    z = np.exp(1j * pm.h * w * pm.T)
    q = pm.resonator(z) * amps / pm.microphone(z)  # the flow's harmonics from the microphone's
    q = q * np.exp(-1j * np.angle(q[0]) * pm.h)  # phase condition: Im Q_1 = 0
    y = np.append(pm.pack(w, q), theta)
    try:
        y, _ = newton(pm, y, fixed_theta=True)
    except (ArithmeticError, np.linalg.LinAlgError):
        raise ContinuationError(f"the harmonic balance of regime {regime} did not converge at the seed theta = "
                                f"{theta:g} (f = {f:.2f} Hz)") from None
    return y


def _levels(pm: PeriodicModel, x: np.ndarray, theta: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(f, harmonic levels dB re 20 uPa (amplitude), per-pipe-mode level (NaN: no harmonic near the mode))."""
    f, ph = pm.microphone_harmonics(x, theta)
    lev = 20 * np.log10(np.maximum(2 * np.abs(ph), 1e-30) / 20e-6)
    modes = np.full(len(pm.model.mode_frequencies_hz), np.nan)
    for n, fm in enumerate(pm.model.mode_frequencies_hz):
        near = np.abs(pm.h * f / fm - 1.0) < MODE_TOLERANCE
        if near.any():
            modes[n] = np.max(lev[near])
    return f, lev, modes


def _refine_change(pm: PeriodicModel, xs, ths, branch: Branch, change: dict, tol: float = 2e-3) -> dict:
    """A stability change located by bisection in theta (points at fixed theta, corrected from the
    bracket's stable end; Hill's method at each); the bracket as it was when a point does not converge
    (near a fold the branch is not a function of theta)."""
    a, b = change["between"]
    ia = int(np.argmin(np.abs(np.asarray(ths) - a)))
    y_a = np.append(xs[ia], ths[ia])
    stable_a = branch.stable[ia]
    lo, hi = a, b
    while abs(hi - lo) > tol:
        mid = 0.5 * (lo + hi)
        y = y_a.copy()
        y[-1] = mid
        try:
            y, _ = newton(pm, y, fixed_theta=True)
        except (ArithmeticError, np.linalg.LinAlgError):
            break
        stable, _, _ = classify(*floquet_exponents(pm, y[:-1], mid))
        if stable == stable_a:
            lo, y_a = mid, y
        else:
            hi = mid
    return {**change, "theta": 0.5 * (lo + hi), "between": sorted([lo, hi])}


def compute_branches(fingering="G4_bore", geometry="jetdrive_straight", theta_range=(3.0, 14.0), regimes=(1, 2),
                     harmonics: int = 24, points: int = 256, stability: bool = True, step: float = 0.15,
                     **overrides) -> Branches:
    """Branches of the periodic regimes ``regimes`` (pipe-mode numbers) over ``theta_range``.

    ``overrides`` are geometry fields (as for :class:`RecorderModel`), e.g. ``half_width_over_h``.
    Raises ParameterError for a theta range outside the model's validity or a geometry outside its
    parameter ranges, ContinuationError when a branch cannot be continued (never a partial diagram).
    """
    _validate_geometry(geometry, overrides)
    model = RecorderModel(fingering, geometry, turbulence_coefficient=0.0, **overrides)
    lo, hi = validate_theta_range(model, theta_range)
    pm = PeriodicModel(model, harmonics, points)
    out = []
    for regime in regimes:
        if regime not in SEED_THETA:
            raise ParameterError("regime", regime, f"one of {sorted(SEED_THETA)}")
        theta0 = min(max(SEED_THETA[regime], lo), hi)
        y0 = seed_point(pm, theta0, regime)
        down = continue_branch(pm, y0, -1.0, (lo, hi), step=step)
        up = continue_branch(pm, y0, +1.0, (lo, hi), step=step)
        xs = down.x[::-1] + up.x[1:]
        ths = down.theta[::-1] + up.theta[1:]
        rows = []
        for x, th in zip(xs, ths, strict=False):
            f, lev, modes = _levels(pm, x, th)
            if stability:
                ev, w = floquet_exponents(pm, x, th)
                stable, worst, _ = classify(ev, w)
            else:
                stable, worst = None, float("nan")
            rows.append((th, f, modes, lev[:8], stable, worst, abs(pm.unpack(x)[1][0]) * 2))
        branch = Branch.from_rows(regime, rows, pm.model.mode_frequencies_hz)
        if stability:
            branch.refined_changes = [_refine_change(pm, xs, ths, branch, c) for c in branch.stability_changes()]
        out.append(branch)
    return Branches(out, {"fingering": model.fingering.name, "geometry": model.geometry.name,
                          "theta_range": [lo, hi], "harmonics": pm.H, "points": pm.N,
                          "internal_rate_hz": model.internal_rate_hz, "overrides": dict(overrides),
                          "stability": "Hill's method, Beyn contour integral" if stability else "not computed",
                          "f1_hz": model.f1_hz, "W_m": model.W_m, "rho_kg_m3": model.rho})
