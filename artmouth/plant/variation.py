"""Plant variation: a simulated rig drawn around its declared parameters from declared tolerances.

A lab knows its rig only through datasheets and identification; two valves of one
type, two amplifier boards, two mouth cavities differ. :func:`draw_plant` draws
one such rig: every parameter of :data:`TOLERANCES` is moved uniformly within its
tolerance (relative ones multiply, absolute ones add) by a generator seeded from
the variation seed alone, so one seed is one plant, whatever the run's noise seed.
The drawn values are returned with the nominal ones (the run logs both).

The tolerances and their sources:

- ``valve.kv`` ±10 %: the paper's own rig measures 0.052 against a datasheet 0.04
  (fig. 4); flow coefficients of proportional valves are quoted ±10 %.
- ``valve.armature_frequency_hz`` ±10 %, ``valve.armature_damping`` ±30 %: spring
  and moving mass tolerances set the resonance; the damping (eddy currents, guide
  friction) is the least controlled of the two (the paper estimates both "roughly").
- ``valve.hysteresis_ma`` ±50 % (the play's width) and ``valve.i_open_ma`` ±10 mA
  (the taring spring's preload): fig. 5 shows both change with P1 by this order.
- ``valve.stiction_ma`` 0 .. 3 mA (added to the nominal): fig. 15's sudden release
  near 6.8 V; up to half the nominal 6 mA play.
- ``amplifier.offset_ma`` ±4 mA: 2 % of the 200 mA at 0 V (1 % shunt and reference).
- ``cavity.volume_m3`` ±10 %: how much of the socket and the instrument's windway
  counts as mouth volume.
- ``sensor.gain_error`` ±1 %: span tolerance of a calibrated piezoresistive sensor;
  ``sensor.offset_pa`` ±1 Pa: the residual after zeroing at rest.
- ``supply.p1_rel_bar`` ±0.05 bar: set-point accuracy of a pressure regulator read
  on a class 2.5 gauge of 2 bar; ``supply.drift_rms_bar`` 0 .. 0.01 bar (added): the
  slow drift of a compressor-fed line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from artmouth.errors import ParameterError
from artmouth.plant.parameters import RigParameters
from artmouth.rng import check_seed

#: domain separator of the variation's generator (so it never shares a stream with the rig's noise)
_STREAM = 0x706C616E74  # "plant"


@dataclass(frozen=True)
class Tolerance:
    """How one parameter ``section.name`` varies: ``kind`` "rel" (x (1 + u t)), "abs" (x + u t) or
    "add" (x + t (u + 1) / 2, one-sided), with u uniform in [-1, 1]."""

    section: str
    name: str
    kind: str
    tolerance: float
    unit: str = ""

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}"

    def bounds(self, nominal: float) -> tuple[float, float]:
        """Smallest and largest value a draw can give (in the parameter's unit)."""
        if self.kind == "rel":
            return nominal * (1 - self.tolerance), nominal * (1 + self.tolerance)
        if self.kind == "abs":
            return nominal - self.tolerance, nominal + self.tolerance
        return nominal, nominal + self.tolerance

    def apply(self, nominal: float, u: float) -> float:
        if self.kind == "rel":
            return nominal * (1.0 + u * self.tolerance)
        if self.kind == "abs":
            return nominal + u * self.tolerance
        return nominal + 0.5 * (u + 1.0) * self.tolerance

    def describe(self) -> str:
        if self.kind == "rel":
            return f"±{100 * self.tolerance:g} %"
        if self.kind == "abs":
            return f"±{self.tolerance:g} {self.unit}".rstrip()
        return f"+0..{self.tolerance:g} {self.unit}".rstrip()


#: The declared tolerances, in draw order (see the module docstring for their sources).
TOLERANCES: tuple[Tolerance, ...] = (
    Tolerance("valve", "kv", "rel", 0.10, "m^3/h"),
    Tolerance("valve", "armature_frequency_hz", "rel", 0.10, "Hz"),
    Tolerance("valve", "armature_damping", "rel", 0.30),
    Tolerance("valve", "hysteresis_ma", "rel", 0.50, "mA"),
    Tolerance("valve", "i_open_ma", "abs", 10.0, "mA"),
    Tolerance("valve", "stiction_ma", "add", 3.0, "mA"),
    Tolerance("amplifier", "offset_ma", "abs", 4.0, "mA"),
    Tolerance("cavity", "volume_m3", "rel", 0.10, "m^3"),
    Tolerance("sensor", "gain_error", "abs", 0.01),
    Tolerance("sensor", "offset_pa", "abs", 1.0, "Pa"),
    Tolerance("supply", "p1_rel_bar", "abs", 0.05, "bar"),
    Tolerance("supply", "drift_rms_bar", "add", 0.01, "bar"),
)


@dataclass(frozen=True)
class DrawnPlant:
    """One drawn rig: its parameters and, per varied parameter, nominal and drawn values."""

    seed: int
    params: RigParameters
    values: dict[str, dict[str, Any]]  #: "section.name" -> {"nominal", "drawn", "tolerance"}

    def to_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, "values": self.values}


def draw_plant(nominal: RigParameters, seed: int, where: str = "--plant-variation") -> DrawnPlant:
    """The rig of variation ``seed`` around ``nominal`` (reproducible from the seed, within the tolerances)."""
    seed = check_seed(where, seed)
    u = np.random.default_rng(np.random.SeedSequence([seed, _STREAM])).uniform(-1.0, 1.0, len(TOLERANCES))
    overrides: dict[str, dict[str, float]] = {}
    values = {}
    d = nominal.to_dict()
    for tol, ui in zip(TOLERANCES, u, strict=False):
        x0 = float(d[tol.section][tol.name])
        x = tol.apply(x0, float(ui))
        overrides.setdefault(tol.section, {})[tol.name] = x
        values[tol.key] = {"nominal": x0, "drawn": x, "tolerance": tol.describe()}
    try:
        params = nominal.with_overrides(overrides)
    except ParameterError as exc:
        raise ParameterError(where, seed, f"a variation seed whose plant is valid around this rig ({exc})") from None
    return DrawnPlant(seed, params, values)


__all__ = ["Tolerance", "TOLERANCES", "DrawnPlant", "draw_plant"]
