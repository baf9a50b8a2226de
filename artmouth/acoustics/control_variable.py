"""The instrument's control variable, and the one resolver of a run's instrument data.

A report states each threshold as the value of the instrument's dimensionless control variable at
the mouth pressure Pm of the regime change. :class:`ControlVariable` is what a report may ask of one:
its name, symbol and unit, its value at a mouth pressure, the pressure at a value, and its
logarithmic sensitivities (``d ln value / d ln input``), from which the uncertainty budget and the
regulation's theta scatter follow (``d value / value = sum_i s_i d x_i / x_i``).

- :class:`JetVelocityRatio`: a flue instrument's theta = Uj / (f1 W), Uj = sqrt(2 Pm / rho)
  (eq. 14 of the paper): sensitivities Pm +1/2, rho -1/2, f1 -1, W -1.
- :class:`PressureRatio`: a reed's gamma = Pm / pM (pM the reed's closing pressure, Pa):
  sensitivities Pm +1, pM -1. No reed instrument records pM yet, so :func:`resolve_instrument` does
  not return one; a reed's resolver returns it through the same interface.

:func:`resolve_instrument` decides f1, W, rho, the pipe modes and the fingering of a recording once,
from the run's metadata and the caller's overrides (given > metadata > the fingering's note), and
returns its control variable (None without W: no theta). The analysis of a file, the reports and
the live view all take these values from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .jet import pressure_for_theta, theta
from .recording import run_air


@runtime_checkable
class ControlVariable(Protocol):
    """A dimensionless control variable of the mouth pressure (see the module docstring)."""

    @property
    def name(self) -> str:
        """What it is, in words."""

    @property
    def symbol(self) -> str:
        """How the reports write it (``theta``, ``gamma``)."""

    @property
    def unit(self) -> str:
        """Its unit ("" when dimensionless)."""

    def value(self, pm_pa):
        """The variable at mouth pressure(s) ``pm_pa`` (Pa); array in, array out."""

    def pressure_for(self, value):
        """The mouth pressure (Pa) at which the variable takes ``value``."""

    def sensitivities(self) -> dict[str, float]:
        """``d ln value / d ln x`` for each input x (``pm_pa`` and the instrument's parameters)."""

    def inputs(self) -> dict[str, float]:
        """The instrument parameters the variable depends on (name: value, SI units)."""


@dataclass(frozen=True)
class JetVelocityRatio:
    """theta = Uj / (f1 W) of a flue instrument: f1 (Hz), W (m, flue exit to labium), rho (kg/m^3)."""

    f1_hz: float
    W_m: float
    rho_kg_m3: float
    name: str = "dimensionless jet velocity"
    symbol: str = "theta"
    unit: str = ""

    def value(self, pm_pa):
        return theta(np.asarray(pm_pa, dtype=np.float64), self.f1_hz, self.W_m, self.rho_kg_m3)

    def pressure_for(self, value):
        return pressure_for_theta(value, self.f1_hz, self.W_m, self.rho_kg_m3)

    def sensitivities(self) -> dict[str, float]:
        return {"pm_pa": 0.5, "rho_kg_m3": -0.5, "f1_hz": -1.0, "W_m": -1.0}

    def inputs(self) -> dict[str, float]:
        return {"f1_hz": self.f1_hz, "W_m": self.W_m, "rho_kg_m3": self.rho_kg_m3}


@dataclass(frozen=True)
class PressureRatio:
    """gamma = Pm / pM of a reed instrument: pM (Pa), the pressure that closes the reed."""

    closing_pressure_pa: float
    name: str = "dimensionless mouth pressure"
    symbol: str = "gamma"
    unit: str = ""

    def value(self, pm_pa):
        return np.asarray(pm_pa, dtype=np.float64) / self.closing_pressure_pa

    def pressure_for(self, value):
        return np.asarray(value, dtype=np.float64) * self.closing_pressure_pa

    def sensitivities(self) -> dict[str, float]:
        return {"pm_pa": 1.0, "closing_pressure_pa": -1.0}

    def inputs(self) -> dict[str, float]:
        return {"closing_pressure_pa": self.closing_pressure_pa}


def scatter(cv: ControlVariable, value: float, pm_pa: float, pm_error_pa: float) -> float:
    """The scatter of ``cv`` around ``value`` caused by a mouth-pressure error ``pm_error_pa`` (Pa) at
    ``pm_pa`` (Pa): ``value * s_pm * dPm / Pm`` (Pm floored at 1e-9 Pa)."""
    return value * cv.sensitivities()["pm_pa"] * pm_error_pa / max(float(pm_pa), 1e-9)


def pressure_uncertainty(cv: ControlVariable, value: float, u_value: float, pm_pa: float) -> float:
    """The mouth-pressure uncertainty (Pa) that a variable's uncertainty ``u_value`` at ``value``
    stands for at ``pm_pa`` (Pa): ``Pm * (u / value) / s_pm`` (theta: 2 Pm u / theta); NaN unless
    ``value`` > 0."""
    return pm_pa * u_value / value / cv.sensitivities()["pm_pa"] if value > 0 else float("nan")


@dataclass(frozen=True)
class ResolvedInstrument:
    """A recording's instrument data, decided once (see :func:`resolve_instrument`): f1 (Hz; None when
    neither given, logged nor implied by a fingering), W (m; None: no theta), rho (kg/m^3) and the
    environment it came from, the pipe modes (Hz; None: ``k f1``), the fingering, and the
    metadata's ``fingering``/``geometry`` strings to keep in the recording's meta."""

    f1_hz: float | None
    W_m: float | None
    rho_kg_m3: float
    environment: dict[str, Any]
    mode_frequencies_hz: tuple[float, ...] | None
    fingering: str | None
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def control_variable(self) -> ControlVariable | None:
        """theta of this flue instrument (None without f1 or W)."""
        if self.f1_hz is None or self.W_m is None:
            return None
        return JetVelocityRatio(float(self.f1_hz), float(self.W_m), self.rho_kg_m3)


def resolve_instrument(metadata: dict | None = None, *, f1_hz: float | None = None, W_m: float | None = None,
                       rho_kg_m3: float | None = None, fingering: str | None = None,
                       mode_frequencies_hz: tuple[float, ...] | None = None) -> ResolvedInstrument:
    """The instrument of a recording: each value given here, else the run metadata's ``instrument``
    (``f1_hz``, ``W_m``, ``mode_frequencies_hz``, ``fingering``), else (f1 only) the fingering's note
    frequency; rho as :func:`artmouth.acoustics.recording.run_air` decides it."""
    from .readers import note_frequency

    meta = dict(metadata or {})
    inst = dict(meta.get("instrument") or {})
    if fingering is None:
        fingering = inst.get("fingering")
    if f1_hz is None:
        f1_hz = inst.get("f1_hz")
    if f1_hz is None and fingering:
        f1_hz = note_frequency(fingering)
    if W_m is None:
        W_m = inst.get("W_m")
    if mode_frequencies_hz is None and inst.get("mode_frequencies_hz"):
        mode_frequencies_hz = tuple(float(f) for f in inst["mode_frequencies_hz"])
    rho, environment = run_air(meta, rho_kg_m3)
    labels = {k: inst[k] for k in ("fingering", "geometry") if isinstance(inst.get(k), str)}
    return ResolvedInstrument(f1_hz, W_m, rho, environment, mode_frequencies_hz, fingering, labels)


__all__ = ["ControlVariable", "JetVelocityRatio", "PressureRatio", "ResolvedInstrument", "pressure_uncertainty",
           "resolve_instrument", "scatter"]
