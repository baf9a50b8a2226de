"""Controller settings (paper section IV) and named presets.

Units follow the paper's controller conventions: the error is in kPa and the
command in V, so kp is in V/kPa and ki in V/(kPa s). The online estimator's K is
Pm / (Vdac - V0) in kPa/V, with V0 the command at which the valve opens.

Every feature is switchable and they combine freely:

- PI (eq. 20-21, kd = 0) with conditional-integration anti-windup and command
  clamping; the integral is accumulated as I += ki e dt so that a varying ki
  never makes the command jump.
- ``gain_schedule``:
    * ``"fixed"``: constant kp, ki;
    * ``"adaptive_ki"``: the paper's ki = beta ki0 K0 / K_hat (eq. 27) with the
      gradient estimator of K (eq. 24-26);
    * ``"pole_compensating"`` (beyond the paper): the estimated process time
      constant tau_hat = 2 nu K_hat / Ksv (eq. 18-19 with ri = 2 K / Ksv) sets
      ki = kp / tau_hat, so the PI zero cancels the operating-point-dependent pole
      and the open loop kp Ksv / (nu s) A(s) no longer depends on Pm: the paper's
      "perfect homogenisation".
- dither (square or sine), Coulomb-type offset, feed-forward (static part plus
  filtered derivative of the target), and an open-loop mode for identification.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from artmouth.errors import ParameterError

SCHEDULES = ("fixed", "adaptive_ki", "pole_compensating")
DITHER_SHAPES = ("none", "square", "sine")


@dataclass(frozen=True)
class ControllerSettings:
    """Settings of the mouth-pressure controller; see the module docstring."""

    open_loop: bool = False  #: True: no feedback, command = feed-forward + excitation (+ dither)
    kp_v_per_kpa: float = 3.0  #: proportional gain (V/kPa); paper: 3
    ki_v_per_kpa_s: float = 700.0  #: integral gain at the reference point (V/(kPa s)); paper: 700
    command_min_v: float = 0.0  #: lower clamp of the PI command (V)
    command_max_v: float = 10.0  #: upper clamp of the PI command (V)
    integrator_start_v: float | None = None  #: integral term at start (V); None: the valve's opening command V0
    gain_schedule: str = "fixed"  #: "fixed", "adaptive_ki" or "pole_compensating"
    # online estimator of K (eq. 24-26)
    estimator_gamma: float = 100.0  #: gradient gain gamma (1/(V^2 s)), continuous-time
    estimator_offset_v: float | None = None  #: V0 of K = Pm/(Vdac - V0) (V); None: the rig's opening command
    estimator_lowpass_s: float = 0.0  #: time constant of a low-pass on K_hat (s); 0 = off (not in the paper)
    k_ref_kpa_per_v: float | None = None  #: K0, K at the reference point (kPa/V); None: from the rig model
    k_floor_kpa_per_v: float | None = None  #: floor of K_hat (kPa/V); None: K at k_floor_pressure_pa from the rig model
    k_floor_pressure_pa: float = 10.0  #: operating point whose K floors K_hat (Pa): the paper's lowest pressure
    reference_pressure_pa: float = 3000.0  #: operating point where ki0 (and K0) hold (Pa)
    beta: float = 1.0  #: proportionality constant of eq. 27
    tau_per_k_s: float | None = None  #: tau_hat / K_hat = 2 nu / Ksv (s V/kPa); None: from the rig model
    ki_max_v_per_kpa_s: float = 1.0e5  #: upper bound of the scheduled ki (V/(kPa s))
    # friction compensation
    dither_shape: str = "none"  #: "none", "square" or "sine"
    dither_amplitude_v: float = 0.0  #: dither amplitude (V)
    dither_frequency_hz: float = 240.0  #: dither frequency (Hz); best near the armature resonance
    dither_notch: bool = False  #: notch the measured pressure at the dither frequency (not in the paper)
    dither_notch_q: float = 0.7  #: quality factor of that notch
    coulomb_offset_v: float = 0.0  #: offset added in the direction the target moves (V)
    coulomb_rate_threshold_pa_s: float = 1.0  #: target slope below which no offset is added (Pa/s)
    feedforward_static_v: float = 0.0  #: static feed-forward command (V)
    feedforward_derivative_v_per_kpa_s: float = 0.0  #: gain on the filtered target derivative (V s/kPa)
    feedforward_filter_s: float = 0.005  #: time constant of the derivative filter (s)

    def with_overrides(self, overrides: dict[str, Any] | None) -> ControllerSettings:
        """Return a copy with the given fields replaced (names as above)."""
        if not overrides:
            return self
        names = {f.name for f in dataclasses.fields(self)}
        for key, value in overrides.items():
            if key not in names:
                raise ParameterError(f"controller.{key}", value, "one of " + ", ".join(sorted(names)))
        return dataclasses.replace(self, **overrides).validate()

    def validate(self) -> ControllerSettings:
        """Check ranges; raise :class:`ParameterError` naming the field."""
        def num(name, lo=-math.inf, hi=math.inf, optional=False, strict_lo=False):
            value = getattr(self, name)
            if value is None and optional:
                return
            # -inf < x < inf refuses NaN and inf (math.isfinite would overflow on a huge int)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and -math.inf < value < math.inf
            ok = ok and (value > lo if strict_lo else value >= lo) and value <= hi
            if not ok:
                op = ">" if strict_lo else ">="
                raise ParameterError(f"controller.{name}", value, f"a number {op} {lo:g} and <= {hi:g}")

        if not isinstance(self.open_loop, bool):
            raise ParameterError("controller.open_loop", self.open_loop, "true or false")
        num("kp_v_per_kpa", 0.0, 1e4)
        num("ki_v_per_kpa_s", 0.0, 1e7)
        num("command_min_v", -10.0, 10.0)
        num("command_max_v", -10.0, 10.0)
        if self.command_max_v <= self.command_min_v:
            raise ParameterError("controller.command_max_v", self.command_max_v,
                                 f"> command_min_v = {self.command_min_v}")
        if self.gain_schedule not in SCHEDULES:
            raise ParameterError("controller.gain_schedule", self.gain_schedule, "one of " + ", ".join(SCHEDULES))
        num("integrator_start_v", -10.0, 10.0, optional=True)
        num("estimator_gamma", 0.0, 1e7, strict_lo=True)
        num("estimator_offset_v", -10.0, 10.0, optional=True)
        num("estimator_lowpass_s", 0.0, 100.0)
        num("k_ref_kpa_per_v", 0.0, 1e6, optional=True, strict_lo=True)
        num("k_floor_kpa_per_v", 0.0, 1e6, optional=True, strict_lo=True)
        num("reference_pressure_pa", 0.0, 1e6, strict_lo=True)
        num("k_floor_pressure_pa", 0.0, 1e6, strict_lo=True)
        num("beta", 0.0, 1e3, strict_lo=True)
        num("tau_per_k_s", 0.0, 1e3, optional=True, strict_lo=True)
        num("ki_max_v_per_kpa_s", 0.0, 1e8, strict_lo=True)
        if self.dither_shape not in DITHER_SHAPES:
            raise ParameterError("controller.dither_shape", self.dither_shape, "one of " + ", ".join(DITHER_SHAPES))
        num("dither_amplitude_v", 0.0, 10.0)
        num("dither_notch_q", 0.0, 100.0, strict_lo=True)
        if not isinstance(self.dither_notch, bool):
            raise ParameterError("controller.dither_notch", self.dither_notch, "true or false")
        num("dither_frequency_hz", 0.0, 1e5, strict_lo=True)
        num("coulomb_offset_v", 0.0, 10.0)
        num("coulomb_rate_threshold_pa_s", 0.0, 1e9)
        num("feedforward_static_v", -10.0, 10.0)
        num("feedforward_derivative_v_per_kpa_s", -1e3, 1e3)
        num("feedforward_filter_s", 0.0, 10.0, strict_lo=True)
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: The tuned dither: a 240 Hz square (the armature resonance) whose amplitude moves the
#: armature by just over half the friction play. The paper's rule "half the hysteresis
#: width" (0.15 V for a 0.3 V play) is stated on the command; the armature's resonance
#: amplifies the square's fundamental about 2.1x, so 0.08 V already removes the
#: hysteresis (~400x) while 0.15 V leaves a 20-80 Pa rms ripple at 240 Hz in the mouth.
#: The notch keeps the loop from amplifying what ripple remains; the 20 ms low-pass on
#: K_hat keeps the dither from modulating ki (modelling notes). With a calibration the run's
#: dither and beta come from the identification instead (artmouth.regulate.tuning.TUNING_RULES).
_DITHER = {"dither_shape": "square", "dither_amplitude_v": 0.08, "dither_frequency_hz": 240.0,
           "dither_notch": True, "estimator_lowpass_s": 0.02}

#: beta = 0.7 for the adaptive PI used with friction: with beta = 1 the low-pressure end
#: (where the process pole has moved up towards the armature resonance) keeps < 1 dB of
#: gain margin, and the valve's friction then sustains oscillations on ramps below
#: ~100 Pa. The paper tunes beta for exactly this ("to avoid over compensation").

#: Named controllers: the paper's steps from a fixed PI to its final choice, and beyond.
PRESETS: dict[str, dict[str, Any]] = {
    "fixed": {},
    "adaptive": {"gain_schedule": "adaptive_ki"},
    "adaptive-dither": {"gain_schedule": "adaptive_ki", "beta": 0.7, **_DITHER},
    "pole-compensating": {"gain_schedule": "pole_compensating", "kp_v_per_kpa": 1.5},
    "pole-compensating-dither": {"gain_schedule": "pole_compensating", "kp_v_per_kpa": 1.5, **_DITHER},
    "open-loop": {"open_loop": True},
}

#: One-line description of each preset, for help texts.
PRESET_HELP: dict[str, str] = {
    "fixed": "PI with constant gains kp = 3 V/kPa, ki = 700 V/(kPa s) (paper eq. 21)",
    "adaptive": "PI whose ki follows the online estimate of K (paper eq. 24-27, beta = 1)",
    "adaptive-dither": "adaptive PI (beta = 0.7) plus a tuned 240 Hz square dither (the paper's final choice)",
    "pole-compensating": "PI whose zero tracks the estimated process pole (beyond the paper)",
    "pole-compensating-dither": "pole-compensating PI plus the 240 Hz square dither",
    "open-loop": "no feedback: the command is the feed-forward plus the excitation signal",
}


def controller_preset(name: str, **overrides: Any) -> ControllerSettings:
    """Settings of a named controller (see :data:`PRESETS`), with optional overrides."""
    if name not in PRESETS:
        raise ParameterError("controller", name, "one of " + ", ".join(PRESETS))
    return ControllerSettings().with_overrides({**PRESETS[name], **overrides}).validate()
