"""The laboratory's air: temperature, humidity, atmospheric pressure, and the density of moist air.

theta = Uj / (f1 W) with Uj = sqrt(2 Pm / rho) depends on the air density, which the
environment sets. :func:`moist_air_density` is the CIPM-2007 equation for the density of
moist air (A. Picard, R. S. Davis, M. Glaeser, K. Fujii, "Revised formula for the density
of moist air (CIPM-2007)", Metrologia 45 (2008) 149-155): rho = p Ma / (Z R T)
(1 - xv (1 - Mv / Ma)), with the saturation vapour pressure, enhancement factor and
compressibility Z of that paper, CO2 mole fraction 0.0004. The formula's own relative
uncertainty is 22e-6; it is specified for 15-27 degC and 60-110 kPa and is used here
over :data:`TEMPERATURE_RANGE_C` (its terms are smooth, the extrapolation error stays far
below the uncertainties of a lab's thermometer and hygrometer).

An :class:`Environment` carries the three readings and their standard uncertainties;
:meth:`Environment.density_budget` propagates them to rho (first-order, independent
inputs). Without readings the nominal (:data:`NOMINAL`: 20 degC, dry air, 101 325 Pa, the
simulated rig's air) is assumed with the wide uncertainties of :data:`UNLOGGED_U`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from artmouth.errors import ParameterError

TEMPERATURE_RANGE_C = (0.0, 40.0)  #: accepted air temperatures (degC)
HUMIDITY_RANGE_PERCENT = (0.0, 100.0)  #: relative humidity (%)
PRESSURE_RANGE_PA = (60_000.0, 110_000.0)  #: atmospheric pressure (Pa): sea level to ~4 km, any weather

R_MOLAR = 8.314472  #: molar gas constant used by CIPM-2007 (J/(mol K))
M_VAPOUR = 18.01528e-3  #: molar mass of water (kg/mol)
X_CO2 = 0.0004  #: CO2 mole fraction


def _saturation_vapour_pressure_pa(t_k: float) -> float:
    """psv(T) of CIPM-2007 (Pa)."""
    return math.exp(1.2378847e-5 * t_k * t_k - 1.9121316e-2 * t_k + 33.93711047 - 6.3431645e3 / t_k)


def moist_air_density(temperature_c: float, relative_humidity_percent: float, pressure_pa: float,
                      x_co2: float = X_CO2) -> float:
    """Density of moist air (kg/m^3), CIPM-2007 (see the module docstring)."""
    t = float(temperature_c)
    t_k = t + 273.15
    p = float(pressure_pa)
    h = float(relative_humidity_percent) / 100.0
    f = 1.00062 + 3.14e-8 * p + 5.6e-7 * t * t  # enhancement factor
    xv = h * f * _saturation_vapour_pressure_pa(t_k) / p  # mole fraction of water vapour
    z = (1.0 - p / t_k * (1.58123e-6 - 2.9331e-8 * t + 1.1043e-10 * t * t + (5.707e-6 - 2.051e-8 * t) * xv
                          + (1.9898e-4 - 2.376e-6 * t) * xv * xv)
         + (p / t_k) ** 2 * (1.83e-11 - 0.765e-8 * xv * xv))
    ma = (28.96546 + 12.011 * (x_co2 - 0.0004)) * 1e-3
    return p * ma / (z * R_MOLAR * t_k) * (1.0 - xv * (1.0 - M_VAPOUR / ma))


@dataclass(frozen=True)
class Environment:
    """Air temperature (degC), relative humidity (%), atmospheric pressure (Pa), their standard
    uncertainties, and where they come from (``source``: "protocol", "metadata", "nominal")."""

    temperature_c: float = 20.0
    relative_humidity_percent: float = 0.0
    pressure_pa: float = 101_325.0
    u_temperature_c: float = 0.5
    u_relative_humidity_percent: float = 3.0
    u_pressure_pa: float = 100.0
    source: str = "protocol"

    def validate(self, where: str = "environment") -> Environment:
        """Check the physical ranges; raise :class:`ParameterError` naming the field."""
        checks = (("temperature_c", *TEMPERATURE_RANGE_C, "degC"),
                  ("relative_humidity_percent", *HUMIDITY_RANGE_PERCENT, "%"),
                  ("pressure_pa", *PRESSURE_RANGE_PA, "Pa"),
                  ("u_temperature_c", 0.0, 10.0, "degC"), ("u_relative_humidity_percent", 0.0, 50.0, "%"),
                  ("u_pressure_pa", 0.0, 10_000.0, "Pa"))
        for name, lo, hi, unit in checks:
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and lo <= v <= hi
            if not ok:
                raise ParameterError(f"{where}.{name}", v, f"a number in [{lo:g}, {hi:g}] {unit}")
        return self

    @property
    def temperature_k(self) -> float:
        return self.temperature_c + 273.15

    @property
    def air_density_kg_m3(self) -> float:
        return moist_air_density(self.temperature_c, self.relative_humidity_percent, self.pressure_pa)

    def density_budget(self) -> dict:
        """rho (kg/m^3), its standard uncertainty and the contribution of each reading (kg/m^3).

        Sensitivities by central differences of :func:`moist_air_density`; the humidity is
        kept inside [0, 100] % (a one-sided difference at the bounds).
        """
        rho = self.air_density_kg_m3
        args = [self.temperature_c, self.relative_humidity_percent, self.pressure_pa]
        steps = (0.01, 0.1, 1.0)
        uncs = (self.u_temperature_c, self.u_relative_humidity_percent, self.u_pressure_pa)
        names = ("temperature", "relative_humidity", "pressure")
        terms = {}
        for i, (name, step, u) in enumerate(zip(names, steps, uncs, strict=False)):
            lo, hi = list(args), list(args)
            lo[i] -= step
            hi[i] += step
            if i == 1:
                lo[i], hi[i] = max(lo[i], 0.0), min(hi[i], 100.0)
            slope = (moist_air_density(*hi) - moist_air_density(*lo)) / (hi[i] - lo[i])
            terms[name] = abs(slope) * u
        terms["formula"] = 22e-6 * rho
        return {"rho_kg_m3": rho, "u_rho_kg_m3": math.sqrt(sum(v * v for v in terms.values())), "terms": terms}

    def to_dict(self) -> dict:
        return {**asdict(self), "air_density_kg_m3": self.air_density_kg_m3}

    @classmethod
    def from_dict(cls, d: dict, source: str | None = None) -> Environment:
        """From a protocol section or a run's metadata (extra keys such as the logged density ignored)."""
        keys = {f: d[f] for f in ("temperature_c", "relative_humidity_percent", "pressure_pa", "u_temperature_c",
                                  "u_relative_humidity_percent", "u_pressure_pa", "source") if f in d}
        if source is not None:
            keys["source"] = source
        return cls(**keys).validate()


#: Standard uncertainties assumed when the environment was not logged: any lab near sea level.
UNLOGGED_U = {"u_temperature_c": 3.0, "u_relative_humidity_percent": 30.0, "u_pressure_pa": 2000.0}

#: The air of the simulated rig when a protocol sets no environment (dry air at 20 degC and 1 atm),
#: with the uncertainties of an unlogged environment.
NOMINAL = Environment(20.0, 0.0, 101_325.0, source="nominal (not logged: 20 degC, dry air, 101325 Pa assumed)",
                      **UNLOGGED_U)


__all__ = ["Environment", "NOMINAL", "UNLOGGED_U", "moist_air_density", "TEMPERATURE_RANGE_C",
           "HUMIDITY_RANGE_PERCENT", "PRESSURE_RANGE_PA"]
