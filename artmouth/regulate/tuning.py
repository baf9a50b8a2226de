"""Controller synthesis on the linear models (paper IV.A.3-4): PI gains, beta of eq. 27, predicted steps.

- :func:`tune_pi`: the kp, ki that give the largest integral gain (the best
  low-frequency tracking: the paper's "asymptotic static error compensated by
  ki") while keeping a gain margin and a phase margin at a reference operating
  point. For each kp of a grid the largest admissible ki is found by bisection
  (margins fall as ki grows), then the best kp is refined.
- :func:`choose_beta`: beta of eq. 27 at the highest operating point (the paper:
  "tuned by examining the bode diagrams at the operating point with the most
  important Pm0, to avoid over compensation"): the largest beta whose ki there
  keeps the margins; the margins it gives at every other point are reported.
- :func:`predict_steps`: closed-loop step responses of eq. 23 at a list of
  points (python-control ``step_response`` and ``step_info``), figs. 12-13.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import control as ct
import numpy as np

from artmouth.errors import ParameterError
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import linear as lin
from artmouth.regulate.settings import ControllerSettings
from artmouth.regulate.step_metrics import step_metrics


@dataclass(frozen=True)
class MarginSpec:
    """Minimum gain margin (dB) and phase margin (deg)."""

    gain_margin_db: float = 2.0
    phase_margin_deg: float = 45.0

    def __post_init__(self):
        if not (math.isfinite(self.gain_margin_db) and 0 < self.gain_margin_db <= 40):
            raise ParameterError("gain_margin_db", self.gain_margin_db, "0 < value <= 40 dB")
        if not (math.isfinite(self.phase_margin_deg) and 0 < self.phase_margin_deg < 90):
            raise ParameterError("phase_margin_deg", self.phase_margin_deg, "0 < value < 90 deg")

    def met(self, m: lin.LoopMargins) -> bool:
        return (m.closed_loop_stable and m.gain_margin_db >= self.gain_margin_db - 1e-9
                and m.phase_margin_deg >= self.phase_margin_deg - 1e-9)


@dataclass(frozen=True)
class PITuning:
    kp: float  #: V/kPa
    ki: float  #: V/(kPa s)
    reference_pa: float
    spec: MarginSpec
    margins: lin.LoopMargins  #: at the reference point

    def to_dict(self) -> dict:
        return {"kp_v_per_kpa": self.kp, "ki_v_per_kpa_s": self.ki, "reference_pa": self.reference_pa,
                "spec": dataclasses.asdict(self.spec), "margins": self.margins.to_dict()}


def _meets(h: ct.TransferFunction, gains: lin.PIGains, spec: MarginSpec) -> bool:
    """The spec on L = C H, without the bandwidth (the inner loop of the searches)."""
    loop = lin.controller_tf(gains) * h
    if not lin.is_stable(ct.feedback(loop, 1)):
        return False
    gm, pm, *_ = ct.stability_margins(loop)
    gm_db = 20 * math.log10(gm) if gm is not None and np.isfinite(gm) and gm > 0 else math.inf
    pm = pm if np.isfinite(pm) else math.inf
    return gm_db >= spec.gain_margin_db - 1e-9 and pm >= spec.phase_margin_deg - 1e-9


def _max_ki(rig, pm0, kp, spec, ki_hi=1e6, iters=40) -> float:
    h = lin.plant_tf(rig, pm0)

    def ok(ki: float) -> bool:
        return _meets(h, lin.PIGains(kp, ki), spec)

    lo, hi = 0.0, 1.0
    if not ok(1e-6):
        return 0.0
    while ok(hi) and hi < ki_hi:
        lo, hi = hi, hi * 4.0
    for _ in range(iters):
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        if lo > 0 and hi / lo < 1.002:
            break
    return lo


def tune_pi(rig: RigParameters, reference_pa: float = 3000.0, spec: MarginSpec | None = None,
            kp_range: tuple[float, float] = (0.05, 20.0), grid: int = 16) -> PITuning:
    """kp, ki maximising ki under the margin spec at ``reference_pa``; ParameterError if no gain meets it."""
    spec = spec or MarginSpec()
    (pm0,) = lin.check_points([reference_pa], rig)
    kps = np.geomspace(*kp_range, grid)
    kis = np.array([_max_ki(rig, pm0, kp, spec, iters=14) for kp in kps])
    if not np.any(kis > 0):
        raise ParameterError("margin spec", f"GM >= {spec.gain_margin_db} dB, PM >= {spec.phase_margin_deg} deg",
                             f"a spec some PI can meet at {pm0:g} Pa")
    k = int(np.argmax(kis))
    lo, hi = kps[max(k - 1, 0)], kps[min(k + 1, grid - 1)]
    # golden-section refinement of kp on the (unimodal near its peak) max-ki curve
    g = (math.sqrt(5) - 1) / 2
    a, b = math.log(lo), math.log(hi)
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = _max_ki(rig, pm0, math.exp(c), spec), _max_ki(rig, pm0, math.exp(d), spec)
    for _ in range(12):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = _max_ki(rig, pm0, math.exp(c), spec)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = _max_ki(rig, pm0, math.exp(d), spec)
    kp, ki = (math.exp(c), fc) if fc >= fd else (math.exp(d), fd)
    if ki < kis[k]:
        kp, ki = float(kps[k]), float(kis[k])
    return PITuning(float(kp), float(ki), pm0, spec, lin.loop_margins(rig, pm0, lin.PIGains(kp, ki)))


@dataclass(frozen=True)
class BetaChoice:
    beta: float
    highest_pa: float
    settings: ControllerSettings  #: the adaptive settings with this beta
    margins: tuple[lin.LoopMargins, ...]  #: at every point, with this beta

    def to_dict(self) -> dict:
        return {"beta": self.beta, "highest_pa": self.highest_pa, "margins": [m.to_dict() for m in self.margins]}


def choose_beta(rig: RigParameters, points: Sequence[float], settings: ControllerSettings | None = None,
                spec: MarginSpec | None = None, beta_max: float = 10.0, all_points: bool = False) -> BetaChoice:
    """Largest beta (eq. 27) whose ki at the highest point keeps the margin spec there.

    With ``all_points`` the spec must hold at every point (the low-pressure end,
    where the process pole has moved up towards the armature resonance, is then
    usually the binding one).
    """
    spec = spec or MarginSpec()
    pts = lin.check_points(points, rig)
    top = max(pts)
    base = (settings or ControllerSettings()).with_overrides({"gain_schedule": "adaptive_ki"})
    check = pts if all_points else (top,)

    def met(beta: float) -> bool:
        return all(spec.met(lin.loop_margins(rig, p, base.with_overrides({"beta": beta}))) for p in check)

    if not met(1e-3):
        raise ParameterError("margin spec", f"GM >= {spec.gain_margin_db} dB, PM >= {spec.phase_margin_deg} deg",
                             f"a spec the kp = {base.kp_v_per_kpa:g} V/kPa adaptive PI can meet at {top:g} Pa")
    lo, hi = 1e-3, beta_max
    if met(hi):
        lo = hi
    else:
        for _ in range(50):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if met(mid) else (lo, mid)
            if hi / lo < 1.0005:
                break
    chosen = base.with_overrides({"beta": float(lo)})
    return BetaChoice(float(lo), top, chosen, tuple(lin.margins_table(rig, pts, chosen)))


@dataclass(frozen=True)
class StepPrediction:
    """Linear closed-loop step response (eq. 23) at one point, unit step of the target.

    Metrics from :func:`artmouth.regulate.step_metrics.step_metrics` (2 % band), as for the simulated steps.
    """

    pm0_pa: float
    t_s: np.ndarray
    response: np.ndarray
    rise_time_s: float
    settling_time_s: float
    overshoot: float  #: fraction of the final value

    def to_dict(self) -> dict:
        return {"pm0_pa": self.pm0_pa, "rise_time_s": self.rise_time_s,
                "settling_time_s": self.settling_time_s, "overshoot": self.overshoot}


def predict_steps(rig: RigParameters, points: Sequence[float], controller: ControllerSettings | lin.PIGains,
                  duration_s: float | None = None, samples: int = 4000) -> list[StepPrediction]:
    """Step responses of the closed loop at each point; an unstable closed loop is refused (ModelError)."""
    pts = lin.check_points(points, rig)
    loops = [lin.closed_loop_tf(rig, p, controller, require_stable=True) for p in pts]
    if duration_s is None:
        slowest = max(-1.0 / max(np.real(g.poles())) for g in loops)
        duration_s = min(max(8.0 * slowest, 0.02), 5.0)
    t = np.linspace(0.0, duration_s, samples)
    out = []
    for p, g in zip(pts, loops, strict=False):
        r = ct.step_response(g, t)
        y = np.asarray(r.outputs).ravel()
        m = step_metrics(np.asarray(r.time), y)  # the definitions the simulated steps use
        out.append(StepPrediction(p, np.asarray(r.time), y, m.rise_time_s, m.settling_time_s, m.overshoot))
    return out


__all__ = ["MarginSpec", "PITuning", "tune_pi", "BetaChoice", "choose_beta", "StepPrediction", "predict_steps"]
