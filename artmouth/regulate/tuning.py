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
- :func:`tune_from_identification`: the paper's tuning rules applied to an
  identified plant (a rig calibration file), see :data:`TUNING_RULES`.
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
from artmouth.regulate.calibration import Calibration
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


def choose_beta(rig: lin.Plant, points: Sequence[float], settings: ControllerSettings | None = None,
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


# ------------------------------------------------------------------ tuning rules from an identification
#: The rules, as the run's metadata and the docs state them (paper IV.A.4-5).
TUNING_RULES = {
    "dither": "square wave whose armature swing is half the identified hysteresis width (the play): "
              "A = 0.5 valve.hysteresis_ma / (amplifier.gain_ma_per_v S) (V), S the steady peak of the identified "
              "armature's response to a unit square at the dither frequency (2.15 on the declared valve: the "
              "resonance amplifies the square, so half the width on the command would swing the armature over the "
              "whole play); frequency: the square of a whole number n = round(rate / (2 f_armature)) of control "
              "periods per half period nearest the identified armature resonance, f = rate / (2 n) (240 Hz at "
              "25 kHz: n = 52, 240.38 Hz)",
    "beta": "the largest beta of eq. 27 (bisection, 0.05 % in beta, between 1e-3 and 10) whose loop keeps a gain "
            "margin >= 2 dB and a phase margin >= 45 deg at the protocol's highest target pressure on the "
            "identified linear model (eq. 19 with ri = c Pm^n, nu, Ksv and the armature of the calibration; the "
            "controller's notch at the tuned dither frequency included)",
}
#: the fields each rule sets (a protocol's own value of one of them is kept)
DITHER_FIELDS = ("dither_shape", "dither_amplitude_v", "dither_frequency_hz")
BETA_FIELDS = ("beta",)


def square_dither_frequency_hz(target_hz: float, control_rate_hz: float) -> tuple[float, int]:
    """The square wave's frequency nearest ``target_hz`` with a whole number n of control periods per half
    period, and n: f = rate / (2 n). The law's phase accumulator then switches on the same sample every
    half period (a period that is not a whole number of samples jitters by one sample)."""
    for name, v in (("armature frequency", target_hz), ("control rate", control_rate_hz)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(name, v, "a finite frequency > 0 Hz")
    n = max(1, round(control_rate_hz / (2.0 * target_hz)))
    return control_rate_hz / (2.0 * n), n


def square_swing(armature_hz: float, damping: float, half_period_samples: int, control_rate_hz: float) -> float:
    """Steady peak |x| of the armature (eq. 5, unit static gain) driven by a +-1 square of ``half_period_samples``
    control periods per half, held over each period (the exact ZOH model the rig runs, plant/armature.py)."""
    from artmouth.plant.armature import zoh_matrix

    if not (math.isfinite(damping) and damping > 0):
        raise ParameterError("armature.damping", damping, "a finite damping > 0")
    m = zoh_matrix(armature_hz, damping, 1.0 / control_rate_hz)
    n = int(half_period_samples)
    settle = max(int(math.ceil(10.0 / (damping * 2 * math.pi * armature_hz) * control_rate_hz / (2 * n))), 4)
    state, peak = np.zeros(3), 0.0
    for period in range(settle + 1):  # ~10 decay times, then the peak over one more period
        for k in range(2 * n):
            state[2] = 1.0 if k < n else -1.0
            state = m @ state
            if period == settle:
                peak = max(peak, abs(float(state[0])))
    return peak


@dataclass(frozen=True)
class DitherTuning:
    """The dither of the paper's rule (:data:`TUNING_RULES`) for one identified valve."""

    amplitude_v: float  #: command amplitude whose armature swing is half the identified play (V)
    frequency_hz: float  #: the realisable square frequency nearest the armature resonance (Hz)
    half_period_samples: int  #: control periods per half period
    swing: float  #: the armature's steady peak per unit square amplitude at that frequency
    hysteresis_ma: float  #: identified friction play width (mA)
    gain_ma_per_v: float  #: identified amplifier gain (mA/V)
    armature_hz: float  #: identified armature resonance (Hz)
    damping: float  #: identified armature damping

    def overrides(self) -> dict:
        return {"dither_shape": "square", "dither_amplitude_v": self.amplitude_v,
                "dither_frequency_hz": self.frequency_hz}

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def tune_dither(hysteresis_ma: float, gain_ma_per_v: float, armature_hz: float, damping: float,
                control_rate_hz: float = 25_000.0) -> DitherTuning:
    """The paper's dither (IV.A.5, fig. 15): a square near the armature resonance swinging the armature by half
    the hysteresis width (:data:`TUNING_RULES`)."""
    if not (isinstance(hysteresis_ma, (int, float)) and math.isfinite(hysteresis_ma) and hysteresis_ma >= 0):
        raise ParameterError("valve.hysteresis_ma", hysteresis_ma, "a finite width >= 0 mA")
    if not (isinstance(gain_ma_per_v, (int, float)) and math.isfinite(gain_ma_per_v) and gain_ma_per_v > 0):
        raise ParameterError("amplifier.gain_ma_per_v", gain_ma_per_v, "a finite gain > 0 mA/V")
    f, n = square_dither_frequency_hz(armature_hz, control_rate_hz)
    swing = square_swing(armature_hz, damping, n, control_rate_hz)
    return DitherTuning(0.5 * hysteresis_ma / (gain_ma_per_v * swing), f, n, swing, float(hysteresis_ma),
                        float(gain_ma_per_v), float(armature_hz), float(damping))


def _fit(calibration: Calibration, section: str, key: str) -> float:
    try:
        return float(calibration.data[section][key]["value"])
    except (KeyError, TypeError):
        raise ParameterError(f"calibration.{section}.{key}", "missing",
                             "a value (artmouth identify all writes it; the tuning rules need it)") from None


@dataclass(frozen=True)
class IdentificationTuning:
    """A controller tuned from an identification, and what each rule chose."""

    settings: ControllerSettings
    highest_pa: float  #: the operating point of the beta rule (Pa)
    dither: DitherTuning | None  #: None: the controller has no dither, or the protocol sets its own
    beta: BetaChoice | None  #: None: no adaptive ki, an open loop, or the protocol sets its own beta
    kept: tuple[str, ...] = ()  #: fields the protocol set itself, left as they are
    #: the tuned loop's margins at the lower targets (:func:`beta_points` grid) that miss the spec: the
    #: rule checks only the highest target (paper IV.A.4), so these are reported, not corrected
    short_of_spec: tuple[lin.LoopMargins, ...] = ()

    def to_dict(self) -> dict:
        return {"rules": TUNING_RULES, "highest_pa": self.highest_pa,
                "dither": self.dither.to_dict() if self.dither else None,
                "beta": self.beta.to_dict() if self.beta else None, "kept": list(self.kept),
                "short_of_spec": [m.to_dict() for m in self.short_of_spec], "warning": self.warning()}

    def warning(self, spec: MarginSpec | None = None) -> str | None:
        """One line when the tuned loop misses the margin spec below the rule's operating point, else None."""
        if not self.short_of_spec:
            return None
        spec = spec or MarginSpec()
        worst = min(self.short_of_spec, key=lambda m: (m.closed_loop_stable, m.gain_margin_db))
        return (f"controller tuned from the identification: beta = {self.settings.beta:.4g} keeps GM >= "
                f"{spec.gain_margin_db:g} dB / PM >= {spec.phase_margin_deg:g} deg at {self.highest_pa:g} Pa (the "
                f"paper's rule) but not at {len(self.short_of_spec)} lower target(s): at {worst.pm0_pa:.3g} Pa GM "
                f"{worst.gain_margin_db:.2f} dB, PM {worst.phase_margin_deg:.1f} deg"
                f"{'' if worst.closed_loop_stable else ', closed loop unstable'} on the identified model; "
                "set controller.settings.beta lower to keep them")


def beta_points(settings: ControllerSettings, highest_pa: float, all_points: bool) -> tuple[float, ...]:
    """Where the beta rule checks the margins: the highest target; with ``all_points`` also a log grid of 7
    points from the K_hat floor's pressure (below it ki no longer grows) up to it (Pa)."""
    if not all_points or highest_pa <= settings.k_floor_pressure_pa:
        return (float(highest_pa),)
    return tuple(float(p) for p in np.geomspace(settings.k_floor_pressure_pa, highest_pa, 7))


def tune_from_identification(settings: ControllerSettings, calibration: Calibration, highest_pa: float,
                             control_rate_hz: float = 25_000.0, spec: MarginSpec | None = None,
                             keep: Sequence[str] = (), max_pressure_pa: float = math.inf,
                             all_points: bool = False) -> IdentificationTuning:
    """``settings`` retuned by :data:`TUNING_RULES` from ``calibration``.

    ``settings`` must have its plant-dependent defaults resolved from that calibration
    (:func:`artmouth.regulate.resolve.resolve_settings`). A controller with a dither gets the rule's
    dither; an adaptive-ki feedback controller gets the rule's beta at ``highest_pa`` (0: no closed-loop
    target, no beta). Fields named in ``keep`` (the protocol's own values) are left alone.
    ``all_points`` (not the paper's rule; a variant the robustness bench reports apart): the margins must
    hold at every point of :func:`beta_points`. ParameterError when no beta meets the margins.
    """
    spec = spec or MarginSpec()
    kept = tuple(k for k in (*DITHER_FIELDS, *BETA_FIELDS) if k in keep)
    s = settings.validate()
    dither = None
    if s.dither_shape != "none" and not any(k in keep for k in DITHER_FIELDS):
        play, gain, fr, xi = (_fit(calibration, *key) for key in (
            ("valve", "hysteresis_ma"), ("amplifier", "gain_ma_per_v"), ("armature", "frequency_hz"),
            ("armature", "damping")))
        dither = tune_dither(play, gain, fr, xi, control_rate_hz)
        s = s.with_overrides(dither.overrides())
    beta = None
    if not s.open_loop and s.gain_schedule == "adaptive_ki" and "beta" not in keep and highest_pa > 0:
        plant = lin.IdentifiedPlant.of(calibration, max_pressure_pa)
        try:
            beta = choose_beta(plant, beta_points(s, highest_pa, all_points), s, spec, all_points=all_points)
        except ParameterError:
            raise ParameterError(
                "controller (tuned from the identification)", f"kp = {s.kp_v_per_kpa:g} V/kPa",
                f"a loop some beta keeps at GM >= {spec.gain_margin_db:g} dB and PM >= {spec.phase_margin_deg:g} deg "
                f"at {highest_pa:g} Pa{' and below' if all_points else ''} on the identified plant "
                f"(armature {plant.armature_hz:.4g} Hz, damping "
                f"{plant.armature_damping:.3g}); none does: lower controller.settings.kp_v_per_kpa or set "
                "controller.settings.beta") from None
        s = beta.settings
        short = tuple(m for m in lin.margins_table(plant, beta_points(s, highest_pa, True), s) if not spec.met(m))
    else:
        short = ()
    return IdentificationTuning(s, float(highest_pa), dither, beta, kept, short)


__all__ = ["MarginSpec", "PITuning", "tune_pi", "BetaChoice", "choose_beta", "StepPrediction", "predict_steps",
           "TUNING_RULES", "beta_points", "square_dither_frequency_hz", "square_swing", "DitherTuning", "tune_dither",
           "IdentificationTuning",
           "tune_from_identification"]
