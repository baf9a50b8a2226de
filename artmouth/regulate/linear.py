"""Linearised models of the rig at an operating point (paper eq. 17-23), as python-control objects.

Units (the controller's conventions, modelling notes): the command is in V, the
pressure in **kPa**, so that the plant H(s) is in kPa/V and the PI controller C(s)
in V/kPa multiplies it without conversion::

    A(s)  = wr^2 / (s^2 + 2 xi wr s + wr^2)                     armature, eq. 5
    P(s)  = ri / (1 + nu ri s)                 [Pa s/m^3]        process, eq. 18
    H(s)  = 1e-3 ri Ksv A(s) / (1 + nu ri s)   [kPa/V]           eq. 19
    C(s)  = kp + ki / s                        [V/kPa]           eq. 21
    L(s)  = C(s) H(s)                                            eq. 22
    G(s)  = L / (1 + L)                                          eq. 23

with ri = 2 sqrt(Pm0) / alpha (eq. 17), nu = V / Patm and Ksv the slope of the
static valve characteristic (flow per volt above the opening command). Friction
is left out of these models (it is the describing function of
:mod:`artmouth.regulate.describing`); so is the 40 us sampling, whose half-period
delay costs 1.7 deg at 240 Hz (``delay_s`` adds it as a Pade approximation).

The controller of a :class:`~artmouth.regulate.settings.ControllerSettings` is
linearised at each point with the gain schedule frozen at its steady value
there: fixed -> (kp, ki); adaptive_ki -> ki = beta ki0 K0 / K(Pm0) (eq. 27);
pole_compensating -> ki = kp / tau_hat(Pm0). A notch on the measured pressure at
the dither frequency (``dither_notch``) is part of C(s); the dither itself is not
(it is in the describing function of the friction).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import control as ct
import numpy as np

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.plant import static_model as sm
from artmouth.plant.parameters import RigParameters
from artmouth.regulate.calibration import Calibration
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import ControllerSettings


class ModelError(ArtmouthError):
    """A model request that cannot be honoured (improper, unstable where stability is required)."""


@dataclass(frozen=True)
class IdentifiedPlant:
    """The linear model of a plant known through its identification (a rig calibration file).

    Eq. 17-19 with the identified numbers instead of the declared parameters: ri = c Pm0^n
    (the process fit, Pa s/m^3), nu = tau / ri (m^3/Pa), Ksv (m^3/s per V, the valve fit through the
    identified amplifier gain), the armature's frequency (Hz) and damping, and the controller's own
    V0 and K(Pm) (the calibration's controller section). Every function of this module that takes a
    rig takes one of these too (no windway: the windway is an instrument's, not identified).
    """

    ksv_m3s_per_v: float
    armature_hz: float
    armature_damping: float
    nu_m3_per_pa: float
    ri_coefficient: float  #: c of ri = c Pm^n (Pa^(1-n) s/m^3)
    ri_exponent: float  #: n
    calibration: Calibration
    #: safety limit of the rig it identifies (Pa): operating points above it are refused
    max_pressure_pa: float = math.inf

    @classmethod
    def of(cls, calibration: Calibration, max_pressure_pa: float = math.inf) -> IdentifiedPlant:
        """The linear model of ``calibration``; ParameterError naming a fit the file lacks."""
        d = calibration.data

        def get(section: str, key: str) -> float:
            try:
                return float(d[section][key]["value"])
            except (KeyError, TypeError):
                raise ParameterError(f"calibration.{section}.{key}", "missing",
                                     "a value (artmouth identify all writes it; the linear model needs it)") from None

        return cls(get("valve", "ksv_m3s_per_v"), get("armature", "frequency_hz"), get("armature", "damping"),
                   get("process", "nu_m3_per_pa"), get("process", "coefficient"), get("process", "exponent"),
                   calibration, float(max_pressure_pa))

    def ri(self, pm0_pa: float) -> float:
        """Differential flow resistance at Pm0 (Pa s/m^3), the process fit's power law."""
        return self.ri_coefficient * pm0_pa ** self.ri_exponent


Plant = RigParameters | IdentifiedPlant


@dataclass(frozen=True)
class OperatingPoint:
    """The linearisation of the rig at a mouth pressure Pm0."""

    pm0_pa: float  #: mouth pressure (Pa)
    ri_pa_s_per_m3: float  #: differential flow resistance ri (eq. 17)
    tau_s: float  #: process time constant nu ri (eq. 18)
    ksv_m3s_per_v: float  #: static valve gain Ksv
    armature_hz: float  #: wr / 2 pi
    armature_damping: float  #: xi
    command_v: float  #: steady command that holds Pm0 (no friction)
    k_kpa_per_v: float  #: K = Pm0 / (Vdac - V0), the estimator's quantity (eq. 24)

    @property
    def dc_gain_kpa_per_v(self) -> float:
        """|H(0)| = ri Ksv (kPa/V)."""
        return 1e-3 * self.ri_pa_s_per_m3 * self.ksv_m3s_per_v


def check_points(points: Iterable[float], rig: Plant | None = None) -> tuple[float, ...]:
    """Validate operating points: finite, > 0 Pa and (with a rig) within its safety limit."""
    pts = tuple(points)
    if not pts:
        raise ParameterError("points", [], "at least one operating point (Pa)")
    out = []
    for p in pts:
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p <= 0:
            raise ParameterError("operating point", p, "a finite pressure > 0 Pa")
        limit = _max_pressure(rig)
        if p > limit:
            raise ParameterError("operating point", p, f"<= the rig's safety limit {limit:g} Pa")
        out.append(float(p))
    return tuple(out)


def _max_pressure(rig: Plant | None) -> float:
    if rig is None:
        return math.inf
    return rig.max_pressure_pa if isinstance(rig, IdentifiedPlant) else rig.safety.max_pressure_pa


def _armature(rig: Plant) -> tuple[float, float]:
    """Armature frequency (Hz) and damping of a rig or an identified plant."""
    if isinstance(rig, IdentifiedPlant):
        return rig.armature_hz, rig.armature_damping
    return rig.valve.armature_frequency_hz, rig.valve.armature_damping


def operating_point(rig: Plant, pm0_pa: float) -> OperatingPoint:
    """Linearisation data of ``rig`` (or an identified plant) at ``pm0_pa`` (eq. 17-19)."""
    (pm0,) = check_points([pm0_pa], rig)
    if isinstance(rig, IdentifiedPlant):
        model = rig.calibration
        ri, k = rig.ri(pm0), model.k_static_kpa_per_v(pm0)
        return OperatingPoint(
            pm0_pa=pm0, ri_pa_s_per_m3=ri, tau_s=rig.nu_m3_per_pa * ri, ksv_m3s_per_v=rig.ksv_m3s_per_v,
            armature_hz=rig.armature_hz, armature_damping=rig.armature_damping,
            command_v=model.opening_command_v() + 1e-3 * pm0 / k, k_kpa_per_v=k)
    ri = sm.process_gain_pa_s_per_m3(rig, pm0)
    return OperatingPoint(
        pm0_pa=pm0, ri_pa_s_per_m3=ri, tau_s=rig.nu_m3_per_pa * ri,
        ksv_m3s_per_v=sm.valve_gain_m3s_per_v(rig),
        armature_hz=rig.valve.armature_frequency_hz, armature_damping=rig.valve.armature_damping,
        command_v=sm.command_for_pressure(rig, pm0), k_kpa_per_v=sm.k_static_kpa_per_v(rig, pm0))


# ------------------------------------------------------------------ transfer functions
def _tag(pm0_pa: float) -> str:
    """An operating point in a system's name (python-control refuses '.' in names): 26.3 Pa -> 26p3."""
    return f"{pm0_pa:g}".replace(".", "p")


def armature_tf(rig: Plant) -> ct.TransferFunction:
    """A(s), eq. 5 (unit static gain)."""
    f, xi = _armature(rig)
    w = 2.0 * math.pi * f
    return ct.tf([w * w], [1.0, 2.0 * xi * w, w * w], name="A", inputs="i", outputs="y")


@dataclass(frozen=True)
class Windway:
    """The instrument's windway as a branch of the load (two-way coupling: the instrument loads the mouth).

    Z(s) = ri + R_v s T_v / (1 + s T_v) + s L: the quasi-static resistance of the jet (eq. 17) in
    series with the inertance of the channel's air and the friction of its unsteady flow above the
    viscous diffusion time (what :mod:`artmouth.kernels.recorder` integrates). The window's acoustic
    pressure (the pipe below its first resonance) is left out of this linear branch.
    """

    inertance_pa_s2_per_m3: float  #: L = rho lc / (h bw)
    resistance_pa_s_per_m3: float  #: R_v = 12 mu lc / (h^3 bw)
    viscous_time_s: float  #: T_v = (h/2)^2 / nu

    @classmethod
    def of(cls, model) -> Windway:
        """The windway of a :class:`~artmouth.instruments.recorder.RecorderModel`."""
        return cls(model.windway_inertance, model.windway_resistance, model.windway_viscous_time_s)

    def helmholtz_hz(self, rig: RigParameters) -> float:
        """Resonance of the mouth cavity's compliance with the windway's inertance (Hz)."""
        return 1.0 / (2.0 * math.pi * math.sqrt(self.inertance_pa_s2_per_m3 * rig.nu_m3_per_pa))


def with_windway(model, rig: RigParameters) -> tuple[Windway, RigParameters]:
    """A recorder model's windway and ``rig`` loaded by its flue (load area = the flue's effective area)."""
    return Windway.of(model), rig.with_overrides({"load": {"recorder_area_m2": model.flue_area_m2}})


def process_tf(rig: Plant, pm0_pa: float, windway: Windway | None = None) -> ct.TransferFunction:
    """P(s) = pm / qi (Pa per m^3/s): ri / (1 + nu ri s), eq. 18; with a windway Z / (1 + nu s Z)."""
    op = operating_point(rig, pm0_pa)
    if windway is None:
        return ct.tf([op.ri_pa_s_per_m3], [op.tau_s, 1.0], name=f"P({_tag(op.pm0_pa)} Pa)", inputs="qi", outputs="pm")
    if isinstance(rig, IdentifiedPlant):
        raise ModelError("windway: an identified plant has no windway branch (the linear model is the identified one)")
    s = ct.tf("s")
    tv = windway.viscous_time_s
    z = op.ri_pa_s_per_m3 + windway.resistance_pa_s_per_m3 * tv * s / (1 + tv * s) + windway.inertance_pa_s2_per_m3 * s
    p = ct.minreal(z / (1 + rig.nu_m3_per_pa * s * z), verbose=False)
    return ct.tf(p, name=f"P({_tag(op.pm0_pa)} Pa, windway)", inputs="qi", outputs="pm")


def plant_tf(rig: Plant, pm0_pa: float, delay_s: float = 0.0,
             windway: Windway | None = None) -> ct.TransferFunction:
    """H(s) = pm / Vdac (kPa/V), eq. 19; ``delay_s`` > 0 appends a 3rd-order Pade delay."""
    op = operating_point(rig, pm0_pa)
    h = 1e-3 * op.ksv_m3s_per_v * process_tf(rig, op.pm0_pa, windway) * armature_tf(rig)
    if delay_s:
        if not (math.isfinite(delay_s) and delay_s > 0):
            raise ParameterError("delay_s", delay_s, "a finite delay >= 0 s")
        h = h * ct.tf(*ct.pade(delay_s, 3))
    return ct.tf(h, name=f"H({_tag(op.pm0_pa)} Pa)", inputs="u", outputs="pm")


@dataclass(frozen=True)
class PIGains:
    """Gains of a PI(D) at one operating point (V/kPa, V/(kPa s), V s/kPa)."""

    kp: float
    ki: float
    kd: float = 0.0
    derivative_filter_s: float = 0.0  #: time constant of the derivative's low-pass (s); 0: none
    notch_hz: float = 0.0  #: notch on the measured pressure at the dither frequency (Hz); 0: none
    notch_q: float = 0.7


def controller_gains(settings: ControllerSettings | PIGains, rig: Plant, pm0_pa: float) -> PIGains:
    """Gains of a controller at Pm0, its gain schedule frozen at its steady value there."""
    if isinstance(settings, PIGains):
        return settings
    s = settings.validate()
    if s.open_loop:
        raise ModelError("controller: an open-loop controller has no loop model (choose a feedback preset)")
    notch = {}
    if s.dither_notch and s.dither_shape != "none" and s.dither_amplitude_v > 0:
        notch = {"notch_hz": s.dither_frequency_hz, "notch_q": s.dither_notch_q}
    if s.gain_schedule == "fixed":
        return PIGains(s.kp_v_per_kpa, s.ki_v_per_kpa_s, **notch)
    # the plant-dependent defaults, as the rig resolves them (an identified plant: from its calibration)
    s = resolve_settings(s, rig.calibration if isinstance(rig, IdentifiedPlant) else rig)
    # resolve_settings fills k_floor_kpa_per_v, k_ref_kpa_per_v and tau_per_k_s (never None after it)
    k = max(operating_point(rig, pm0_pa).k_kpa_per_v, cast(float, s.k_floor_kpa_per_v))
    if s.gain_schedule == "adaptive_ki":
        ki = s.beta * s.ki_v_per_kpa_s * cast(float, s.k_ref_kpa_per_v) / k
    else:
        ki = s.kp_v_per_kpa / (cast(float, s.tau_per_k_s) * k)
    return PIGains(s.kp_v_per_kpa, min(ki, s.ki_max_v_per_kpa_s), **notch)


def controller_tf(gains: PIGains) -> ct.TransferFunction:
    """C(s) = kp + ki/s (+ kd s / (1 + Tf s)), eq. 21 (V/kPa), times the dither notch if any. Improper C is refused."""
    for name, v in (("kp", gains.kp), ("ki", gains.ki), ("kd", gains.kd),
                    ("derivative_filter_s", gains.derivative_filter_s)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ParameterError(f"controller.{name}", v, "a finite number >= 0")
    if gains.kp == 0 and gains.ki == 0 and gains.kd == 0:
        raise ParameterError("controller", "kp = ki = kd = 0", "at least one non-zero gain")
    if gains.kd > 0 and gains.derivative_filter_s <= 0:
        raise ModelError(f"controller: kd = {gains.kd:g} without a derivative filter gives an improper C(s) "
                         "(numerator of higher degree than denominator); give derivative_filter_s > 0")
    s = ct.tf("s")
    c = ct.tf([gains.kp], [1.0])
    if gains.ki > 0:
        c = c + gains.ki / s
    if gains.kd > 0:
        c = c + gains.kd * s / (1 + gains.derivative_filter_s * s)
    if gains.notch_hz > 0:  # the controller's notch at the dither frequency (continuous equivalent)
        w0 = 2 * math.pi * gains.notch_hz
        c = c * ct.tf([1.0, 0.0, w0 * w0], [1.0, w0 / gains.notch_q, w0 * w0])
    c = ct.tf(c, name="C", inputs="e", outputs="u")
    _check_proper(c, "C(s)")
    return c


def _check_proper(sys: ct.TransferFunction, what: str) -> None:
    num, den = sys.num[0][0], sys.den[0][0]
    num = np.trim_zeros(np.atleast_1d(num), "f")
    den = np.trim_zeros(np.atleast_1d(den), "f")
    if num.size > den.size:
        raise ModelError(f"{what} is improper (numerator degree {num.size - 1} > denominator degree {den.size - 1})")


def open_loop_tf(rig: Plant, pm0_pa: float, controller: ControllerSettings | PIGains,
                 delay_s: float = 0.0, windway: Windway | None = None) -> ct.TransferFunction:
    """L(s) = C(s) H(s), eq. 22."""
    c = controller_tf(controller_gains(controller, rig, pm0_pa))
    loop = ct.tf(c * plant_tf(rig, pm0_pa, delay_s, windway), name=f"L({_tag(pm0_pa)} Pa)", inputs="e", outputs="pm")
    _check_proper(loop, "L(s)")
    return loop


def closed_loop_tf(rig: Plant, pm0_pa: float, controller: ControllerSettings | PIGains,
                   delay_s: float = 0.0, require_stable: bool = False) -> ct.TransferFunction:
    """G(s) = L / (1 + L), eq. 23; ``require_stable`` raises :class:`ModelError` if it is not."""
    g = ct.tf(ct.feedback(open_loop_tf(rig, pm0_pa, controller, delay_s), 1),
              name=f"G({_tag(pm0_pa)} Pa)", inputs="target", outputs="pm")
    if require_stable and not is_stable(g):
        worst = max(g.poles(), key=lambda p: p.real)
        raise ModelError(f"closed loop at {pm0_pa:g} Pa is unstable (pole {worst.real:.4g}{worst.imag:+.4g}j rad/s): "
                         "lower kp or ki")
    return g


def is_stable(sys: ct.LTI) -> bool:
    """All poles in the open left half-plane."""
    return bool(np.all(np.real(sys.poles()) < 0))


# ------------------------------------------------------------------ margins
@dataclass(frozen=True)
class LoopMargins:
    """Stability and performance figures of the loop at one operating point."""

    pm0_pa: float
    gain_margin_db: float  #: inf when the phase never crosses -180 deg
    phase_margin_deg: float
    phase_crossover_hz: float
    gain_crossover_hz: float
    stability_margin: float  #: min |1 + L(jw)| (the vector margin)
    bandwidth_hz: float  #: -3 dB bandwidth of the closed loop G
    closed_loop_stable: bool
    plant_dc_gain_db: float  #: 20 log10 |H(0)| (kPa/V)
    kp: float
    ki: float

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in self.__dict__.items()}


def loop_margins(rig: Plant, pm0_pa: float, controller: ControllerSettings | PIGains,
                 delay_s: float = 0.0, windway: Windway | None = None) -> LoopMargins:
    """Gain and phase margins (python-control ``stability_margins``) and closed-loop bandwidth.

    With a ``windway`` the loop can cross 0 dB several times (the cavity-windway resonance): the
    margins are python-control's smallest ones, and ``closed_loop_stable`` comes from the poles.
    """
    gains = controller_gains(controller, rig, pm0_pa)
    loop = open_loop_tf(rig, pm0_pa, gains, delay_s, windway)
    gm, pm, sm_, wpc, wgc, _ = ct.stability_margins(loop)
    g = ct.feedback(loop, 1)
    stable = is_stable(g)
    bw = float(ct.bandwidth(g)) if stable else float("nan")
    h = plant_tf(rig, pm0_pa, windway=windway)

    def to_db(x: float | None) -> float:
        return 20.0 * math.log10(x) if x is not None and np.isfinite(x) and x > 0 else float("inf")

    return LoopMargins(
        pm0_pa=float(pm0_pa), gain_margin_db=to_db(gm), phase_margin_deg=float(pm) if np.isfinite(pm) else float("inf"),
        phase_crossover_hz=float(wpc) / (2 * math.pi) if np.isfinite(wpc) else float("nan"),
        gain_crossover_hz=float(wgc) / (2 * math.pi) if np.isfinite(wgc) else float("nan"),
        stability_margin=float(sm_), bandwidth_hz=bw / (2 * math.pi), closed_loop_stable=stable,
        plant_dc_gain_db=20.0 * math.log10(abs(float(ct.dcgain(h)))), kp=gains.kp, ki=gains.ki)


def margins_table(rig: Plant, points: Sequence[float], controller: ControllerSettings | PIGains,
                  delay_s: float = 0.0, windway: Windway | None = None) -> list[LoopMargins]:
    """:func:`loop_margins` for each operating point."""
    return [loop_margins(rig, p, controller, delay_s, windway) for p in check_points(points, rig)]


def low_frequency_gain_difference_db(rig: RigParameters, low_pa: float = 10.0, high_pa: float = 3000.0) -> dict:
    """Gain difference of H(s) (eq. 19) between two points: from the formula and from python-control.

    ``formula_db`` = 20 log10(ri(high) / ri(low)) = 10 log10(high / low) (eq. 17);
    ``dcgain_db`` from ``ct.dcgain`` and ``frequency_response_db`` from ``ct.frequency_response``
    at 0.1 Hz, on the same transfer-function objects.
    """
    lo, hi = check_points([low_pa, high_pa], rig)
    h_lo, h_hi = plant_tf(rig, lo), plant_tf(rig, hi)
    formula = 20.0 * math.log10(operating_point(rig, hi).ri_pa_s_per_m3 / operating_point(rig, lo).ri_pa_s_per_m3)
    dc = 20.0 * math.log10(abs(float(ct.dcgain(h_hi))) / abs(float(ct.dcgain(h_lo))))
    w = 2 * math.pi * 0.1
    fr = ct.frequency_response([h_lo, h_hi], [w])
    mags = [float(np.squeeze(r.magnitude)) for r in fr]
    return {"low_pa": lo, "high_pa": hi, "formula_db": formula, "dcgain_db": dc,
            "frequency_response_db": 20.0 * math.log10(mags[1] / mags[0])}


__all__ = [
    "ModelError", "IdentifiedPlant", "Plant", "OperatingPoint", "PIGains", "Windway", "with_windway", "LoopMargins",
    "check_points",
    "operating_point",
    "armature_tf", "process_tf", "plant_tf", "controller_gains", "controller_tf", "open_loop_tf",
    "closed_loop_tf", "is_stable", "loop_margins", "margins_table", "low_frequency_gain_difference_db",
]
