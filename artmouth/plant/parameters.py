"""Every physical parameter of the simulated rig, with units and paper defaults.

The rig is the paper's fig. 1 and 3: compressed-air supply P1 -> proportional
servo-valve (Burkert 2832) driven by a 16-bit +/-10 V DAC and a 20 mA/V current
amplifier -> 30 cm^3 mouth cavity -> instrument (flow load) with a pressure
sensor read by a 16-bit ADC. Defaults follow the paper and
``shared/design/modelling-notes.md``; the choices the paper leaves open are
documented on each field.

Parameters are plain frozen dataclasses. Override them from Python with
:meth:`RigParameters.with_overrides` (nested dicts) or from YAML with
:func:`load_rig_parameters`; every value is checked by :meth:`RigParameters.validate`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from artmouth.constants import PA_PER_BAR, PATM_PA, RHO_NORMAL, T_AMBIENT_K, air_density
from artmouth.errors import InputFileError, ParameterError
from artmouth.yamlio import load_yaml

#: The building's compressed-air network upstream of the reducer (bar, relative): the paper's section II.A,
#: "the maximum pressure available is around 6 bars" (and its introduction: "~ 6 bars").
NETWORK_BAR = 6.0
#: Upper bound of every supply value the rig accepts (bar): the simulated valve's calibrated range.
SUPPLY_BOUND_BAR = 10.0


@dataclass(frozen=True)
class RegulatorParameters:
    """The pressure reducer between the network and the valve (the paper's fig. 1 and section II.A).

    It holds P1 at ``set_point_bar`` within ``accuracy_bar``; its relief valve vents
    above ``relief_bar``, so no supply above that reaches the valve.
    """

    #: set point (bar, relative): the paper's fig. 4 operating point, the default rig.supply.p1_rel_bar
    set_point_bar: float = 1.5
    #: set-point accuracy (bar); the paper gives none: +/-0.05 bar, a set point read on a class 2.5 gauge of
    #: 2 bar (the tolerance of rig.supply.p1_rel_bar in artmouth.plant.variation)
    accuracy_bar: float = 0.05
    #: relief pressure (bar, relative). ASSUMPTION: the paper gives no relief value; a relieving reducer's relief
    #: (or a safety valve on its outlet) is set above its set point, here 1 bar above the 1.5 bar set point,
    #: well below the 6 bar network.
    relief_bar: float = 2.5


@dataclass(frozen=True)
class SupplyParameters:
    """Compressed-air supply upstream of the valve: the network, its reducer and P1.

    The default 1.5 bar (relative) is the paper's fig. 4 operating point: full
    opening then gives about 29 L/min, so the recorder load reaches 3 kPa at 75 %
    of the valve's range, and the valve stays supercritical (P1 > 2 P2) over the
    whole target range. It also sets the valve gain Ksv with which the paper's
    kp = 3 V/kPa keeps a positive gain margin (Ksv / (nu s) dominates at 240 Hz).
    The highest supply the valve can see is the reducer's ``relief_bar``, or without
    a reducer (``regulator: null``) the network pressure ``network_bar``.
    """

    p1_rel_bar: float = 1.5  #: supply pressure above atmosphere (bar)
    temperature_k: float = T_AMBIENT_K  #: air temperature, valve and cavity (K)
    fluctuation_amplitude_bar: float = 0.0  #: sinusoidal supply fluctuation amplitude (bar)
    fluctuation_period_s: float = 20.0  #: period of that fluctuation (s)
    drift_rms_bar: float = 0.0  #: rms of a slow random (Ornstein-Uhlenbeck) drift of P1 (bar)
    drift_time_s: float = 5.0  #: correlation time of the random drift (s)
    line_time_s: float = 0.05  #: time constant with which the supply line follows a change of P1 (s)
    network_bar: float = NETWORK_BAR  #: network pressure upstream of the reducer (bar, relative)
    #: the pressure reducer; None: none declared, the network feeds the valve directly
    regulator: RegulatorParameters | None = field(default_factory=RegulatorParameters)


@dataclass(frozen=True)
class DacParameters:
    """DAC that sends the command voltage Vdac to the amplifier."""

    bits: int = 16
    range_v: float = 10.0  #: symmetric range: -range_v .. +range_v (V)


@dataclass(frozen=True)
class AmplifierParameters:
    """Voltage-to-current amplifier: i = offset + gain * V, clipped to [i_min, i_max].

    Read as +/-10 V -> 0..400 mA (20 mA/V, 200 mA at 0 V): the valve's linear range
    250..400 mA then lies at 2.5..10 V, as the paper's stiction jump near 6.8 V
    and its kp = 3 V/kPa require (modelling notes).
    """

    gain_ma_per_v: float = 20.0
    offset_ma: float = 200.0
    i_min_ma: float = 0.0
    i_max_ma: float = 400.0


@dataclass(frozen=True)
class ValveParameters:
    """Proportional servo-valve: armature dynamics, friction, opening and flow law.

    The armature is a second-order system (eq. 5) driven by the coil current; its
    output is expressed as an equivalent current (mA). Friction is a play
    (backlash) operator of width ``hysteresis_ma`` on that output (paper III.A.4,
    fig. 5). The opening x rises linearly from the opening current to
    ``i_full_ma``. Opening current and play width depend on P1 (fig. 5): a larger
    supply pressure compensates more of the taring spring, so the valve opens at a
    lower current; it also presses the armature harder on its guide, so friction
    grows. Both are linear in P1 around ``p1_ref_rel_bar``.
    """

    kv: float = 0.052  #: flow coefficient, identified (m^3/h); datasheet: 0.04
    armature_frequency_hz: float = 240.0  #: armature resonance omega_r / 2 pi (Hz)
    armature_damping: float = 0.3  #: armature damping ratio xi
    i_full_ma: float = 400.0  #: current of full opening (mA)
    i_open_ma: float = 250.0  #: opening current at the reference supply pressure (mA)
    i_open_slope_ma_per_bar: float = -12.0  #: change of opening current per bar of P1
    hysteresis_ma: float = 6.0  #: friction play width at the reference supply (mA; 0.3 V)
    hysteresis_slope_ma_per_bar: float = 1.0  #: change of play width per bar of P1
    p1_ref_rel_bar: float = 1.5  #: supply pressure at which the two values above hold (bar)
    friction: bool = True  #: switch the friction play on/off
    #: stiction (paper IV.A.5, fig. 15: "around Vdac = 6.8 V, a rapid increase in the volume flow ... a
    #: sudden release of the armature"): a sliding armature that reaches ``stiction_spot_ma`` sticks there,
    #: and breaks away only once the drive exceeds the play by this much more (mA); it then jumps by it.
    #: 0 = off (the default rig, on which the paper's claims are calibrated).
    stiction_ma: float = 0.0
    stiction_spot_ma: float = 336.0  #: armature position of the sticky spot (mA); 336 mA = 6.8 V through the amplifier

    def opening_current_ma(self, p1_rel_bar: float) -> float:
        """Current at which the valve starts to open for a supply P1 (mA)."""
        return self.i_open_ma + self.i_open_slope_ma_per_bar * (p1_rel_bar - self.p1_ref_rel_bar)

    def hysteresis_width_ma(self, p1_rel_bar: float) -> float:
        """Width of the friction play for a supply P1 (mA); 0 when friction is off."""
        if not self.friction:
            return 0.0
        w = self.hysteresis_ma + self.hysteresis_slope_ma_per_bar * (p1_rel_bar - self.p1_ref_rel_bar)
        return max(w, 0.0)


@dataclass(frozen=True)
class CavityParameters:
    """Artificial-mouth cavity (paper eq. 11-13): compliance nu = V / (n Patm).

    The paper takes the compression as isothermal (n = 1, "slow variations of
    pressure"); a 30 cm^3 cavity with metal walls is closer to adiabatic (n = 1.4)
    at 100-300 Hz, where the loop's crossover lies: the thermal diffusion length
    sqrt(D / (pi f)) = 0.1-0.2 mm is small beside the cavity's ~15 mm half-width.
    """

    volume_m3: float = 30e-6  #: internal volume (m^3); paper: 30 cm^3
    polytropic_index: float = 1.0  #: n of p V^n = const: 1 isothermal (the paper), 1.4 adiabatic (air)


@dataclass(frozen=True)
class LoadParameters:
    """What the mouth blows into.

    ``kind = "recorder"``: quasi-static Bernoulli inlet flow Ql = alpha sqrt(Pm)
    with alpha = S sqrt(2/rho) (eq. 14). S is the *effective* flue-exit area: an
    alto recorder windway of about 1 mm x 8 mm with a discharge coefficient of
    about 0.6 for the boundary layers of the long channel, S = 5e-6 m^2; with it
    3 kPa needs 21 L/min, inside the valve's range at the default supply. An instrument
    model (the recorder's acoustics) plugs in through :mod:`artmouth.rig.instrument`.
    ``kind = "leak"``: the paper's adjustable leak (an orifice of area
    ``leak_area_m2``; also Bernoulli) with a rigid cavity. A leak can also be
    added in parallel to the recorder.
    """

    kind: str = "recorder"  #: "recorder" or "leak"
    recorder_area_m2: float = 5e-6  #: effective flue-exit area S (m^2)
    leak_area_m2: float = 0.0  #: effective area of the adjustable leak (m^2)


@dataclass(frozen=True)
class SensorParameters:
    """Mouth-pressure sensor and its 16-bit ADC.

    Measured = ADC(true Pm + white noise + turbulent noise). The turbulent part is
    the pressure fluctuation of the valve's jet at the sensor port; the paper
    sees it grow with the valve flow (IV.B). It is modelled as low-pass filtered
    Gaussian noise whose rms grows as the square of the flow (the dynamic
    pressure of the jet): ``turbulence_pa * (Qi / turbulence_ref_flow_m3s)**2``.
    """

    sensitivity_v_per_pa: float = 1e-3  #: sensor output per Pa (V/Pa): 10 V at 10 kPa
    adc_bits: int = 16
    adc_range_v: float = 10.0  #: symmetric ADC range (V); LSB = 2 range / 2**bits
    white_noise_pa: float = 0.5  #: rms of the sensor's white noise (Pa)
    turbulence_pa: float = 8.0  #: rms of the turbulent noise at the reference flow (Pa)
    turbulence_ref_flow_m3s: float = 4.8e-4  #: reference flow, about full opening (m^3/s)
    turbulence_cutoff_hz: float = 2000.0  #: bandwidth of the turbulent noise (Hz)
    noise: bool = True  #: switch both noises on/off
    flow_meter_noise_m3s: float = 0.0  #: rms noise of the flow meter's reading per sample (m^3/s); 0: the true flow
    position_noise: float = 0.0  #: rms noise of the armature-position sensor per sample (fraction of stroke)
    gain_error: float = 0.0  #: relative calibration error of the sensor's gain: reads (1 + gain_error) Pm
    offset_pa: float = 0.0  #: zero offset of the sensor (Pa): reads Pm + offset_pa at rest
    #: declared tolerance of the gain's calibration (|gain_error| at most this): the overpressure trip fires
    #: at max_pressure_pa (1 - gain_tolerance), less the zero's residual, so that a sensor reading low trips
    #: in time; 1 %: span tolerance of a calibrated piezoresistive sensor
    gain_tolerance: float = 0.01
    #: zero the sensor before the run, valve closed and mouth at rest (standard on rigs): the mean of
    #: ``auto_zero_s`` of readings is subtracted from every reading; its residual bound is 4 sigma / sqrt(N)
    #: of the white noise plus half an LSB
    auto_zero: bool = True
    auto_zero_s: float = 0.1
    #: declared bound of |offset_pa| when auto_zero is off (Pa): the residual of a zeroing done by hand
    offset_tolerance_pa: float = 1.0

    @property
    def lsb_pa(self) -> float:
        """Pressure step of one ADC count (Pa)."""
        return cast(float, 2.0 * self.adc_range_v / 2**self.adc_bits / self.sensitivity_v_per_pa)  # int ** int: Any

    @property
    def full_scale_pa(self) -> float:
        """Pressure at which the ADC saturates (Pa)."""
        return self.adc_range_v / self.sensitivity_v_per_pa

    def auto_zero_samples(self, control_rate_hz: float) -> int:
        """Readings averaged by the auto-zero."""
        return max(int(round(self.auto_zero_s * control_rate_hz)), 1)

    def zero_residual_pa(self, control_rate_hz: float) -> float:
        """Bound of the zero's error after the auto-zero, or the declared offset tolerance without it (Pa)."""
        if not self.auto_zero:
            return self.offset_tolerance_pa
        sigma = self.white_noise_pa if self.noise else 0.0
        return 4.0 * sigma / math.sqrt(self.auto_zero_samples(control_rate_hz)) + 0.5 * self.lsb_pa


@dataclass(frozen=True)
class LoopParameters:
    """Timing of the real-time loop."""

    control_rate_hz: float = 25_000.0  #: controller rate (Hz); paper: 40 us
    plant_substeps: int = 4  #: plant integration steps per control period


@dataclass(frozen=True)
class SafetyParameters:
    """Limits the rig refuses to exceed, and its interlocks (the safety layer).

    The safety layer sits between controller and valve and checks every reading:
    a reading that is not a number or at the ADC's full scale, a measured pressure
    (filtered 1 ms) above ``max_pressure_pa``, a rate (filtered 10 ms) above
    ``trip_rate_pa_s``, or a reading frozen for ``stuck_sensor_s`` (with the sensor's
    noise on, or while the command moved more than ``stuck_command_v``) trips it:
    the valve is commanded closed from that control period on.

    Physical ranges (:meth:`RigParameters.validate`), where a value outside would defeat
    or blind a trip:

    - ``stuck_command_v``: one DAC step (2 ``rig.dac.range_v`` / 2^bits) <= value <=
      ``rig.dac.range_v``. Below one step any code change counts as a move; above half the
      DAC's span the command cannot move that far within the valve's working commands
      (2.5..10 V on the shipped rig; only a swing from the fail-safe command could), so a
      noise-free sensor frozen while the valve is open would never trip.
    - ``trip_lead_s``: 0 < value <= one armature period 1 / ``rig.valve.armature_frequency_hz``
      (4.2 ms at 240 Hz). At 0 the trip waits until the limit is crossed and the valve's
      closing time adds its overshoot; the valve closes within about half a period, so a
      lead beyond a whole period only anticipates what cannot happen before it closes (an
      early trip on every fast rise near the limit).
    """

    #: highest target and highest mouth pressure allowed (Pa). 6 kPa: the paper's section IV steps go to 3 kPa,
    #: and under the flow-limit bound (docs/flow-limit-bound.md) the declared rig reaches about 73 % of it
    max_pressure_pa: float = 6000.0
    interlocks: bool = True  #: switch the safety layer on/off
    #: trip on a faster change (Pa/s): a valve stuck open fills the mouth at ~1.6 MPa/s, regulated steps stay below
    trip_rate_pa_s: float = 500_000.0
    stuck_sensor_s: float = 0.1  #: a reading unchanged this long is stuck (s)
    stuck_command_v: float = 0.5  #: ... or unchanged while the command moved this much (V)
    trip_lead_s: float = 0.6e-3  #: the overpressure trip looks this far ahead (s): the valve's closing time


@dataclass(frozen=True)
class RigParameters:
    """All parameters of the simulated rig."""

    supply: SupplyParameters = field(default_factory=SupplyParameters)
    dac: DacParameters = field(default_factory=DacParameters)
    amplifier: AmplifierParameters = field(default_factory=AmplifierParameters)
    valve: ValveParameters = field(default_factory=ValveParameters)
    cavity: CavityParameters = field(default_factory=CavityParameters)
    load: LoadParameters = field(default_factory=LoadParameters)
    sensor: SensorParameters = field(default_factory=SensorParameters)
    loop: LoopParameters = field(default_factory=LoopParameters)
    safety: SafetyParameters = field(default_factory=SafetyParameters)

    # ----------------------------------------------------------------- derived
    @property
    def rho(self) -> float:
        """Density of the air in the mouth and the jet (kg/m^3)."""
        return air_density(self.supply.temperature_k, PATM_PA)

    @property
    def nu_m3_per_pa(self) -> float:
        """Cavity compliance nu = V / (n Patm) (m^3/Pa); n = 1: isothermal, as the paper (eq. 11-13)."""
        return self.cavity.volume_m3 / (self.cavity.polytropic_index * PATM_PA)

    @property
    def load_alpha(self) -> float:
        """alpha of Ql = alpha sqrt(Pm) for the whole quasi-static load (m^3/s/Pa^0.5)."""
        area = self.load.leak_area_m2
        if self.load.kind == "recorder":
            area += self.load.recorder_area_m2
        return area * math.sqrt(2.0 / self.rho)

    @property
    def fail_safe_command_v(self) -> float:
        """The fail-safe command (V): the DAC's most negative code.

        Every end of a run (trip, abort, interrupt, exit) sends it. Through the
        amplifier it gives the minimum current, at which the valve is closed
        whatever the supply pressure; :meth:`validate` refuses a rig on which it
        is not (0 V would be 200 mA, above the opening current at high P1).
        """
        return -self.dac.range_v

    @property
    def trip_pressure_pa(self) -> float:
        """Reading above which the overpressure trip fires (Pa): ``safety.max_pressure_pa`` for the most
        adverse declared calibration, a sensor reading ``gain_tolerance`` low with the zero's residual."""
        se = self.sensor
        return self.safety.max_pressure_pa * (1.0 - se.gain_tolerance) - se.zero_residual_pa(
            self.loop.control_rate_hz)

    @property
    def fail_safe_current_ma(self) -> float:
        """Coil current of the fail-safe command (mA)."""
        a = self.amplifier
        return min(max(a.offset_ma + a.gain_ma_per_v * self.fail_safe_command_v, a.i_min_ma), a.i_max_ma)

    @property
    def highest_supply_bar(self) -> float:
        """Highest value of the nominal supply (bar, relative): P1 + fluctuation + 4 sigma drift.

        The flow-limit interlock's initial ceiling uses it; the rig's safety layer then
        recomputes the ceiling from the supply it reads. The bound of every supply the
        run can see is :attr:`supply_bound_bar`.
        """
        s = self.supply
        return s.p1_rel_bar + s.fluctuation_amplitude_bar + 4.0 * s.drift_rms_bar

    @property
    def supply_bound_bar(self) -> float:
        """Highest supply the run can see (bar, relative): the reducer's relief, else the network pressure."""
        s = self.supply
        return s.network_bar if s.regulator is None else s.regulator.relief_bar

    @property
    def supply_bound_field(self) -> str:
        """The user-facing field that sets :attr:`supply_bound_bar`."""
        return "rig.supply.network_bar" if self.supply.regulator is None else "rig.supply.regulator.relief_bar"

    def supply_interval_bar(self, steps: tuple[float, ...] = ()) -> tuple[float, float]:
        """Lowest and highest supply the run can see (bar, relative).

        Lowest: the nominal P1 less its fluctuation and 4 sigma of drift, the reducer's
        set point less its accuracy, and every injected supply step (never below 0).
        Highest: :attr:`supply_bound_bar`, or a step above it (which the plan refuses).
        """
        (lowest, _), (highest, _) = self._supply_ends(steps)
        return lowest, highest

    def _supply_ends(self, steps: tuple[float, ...] = (), step_field: str = "") -> tuple[tuple[float, str], ...]:
        """(lowest, field that sets it), (highest, field that sets it)."""
        s = self.supply
        low = [(s.p1_rel_bar, "rig.supply.p1_rel_bar")]
        if s.fluctuation_amplitude_bar > 0.0:
            low.append((s.p1_rel_bar - s.fluctuation_amplitude_bar, "rig.supply.fluctuation_amplitude_bar"))
        if s.drift_rms_bar > 0.0:
            low.append((s.p1_rel_bar - s.fluctuation_amplitude_bar - 4.0 * s.drift_rms_bar, "rig.supply.drift_rms_bar"))
        if s.regulator is not None:
            low.append((s.regulator.set_point_bar - s.regulator.accuracy_bar, "rig.supply.regulator.accuracy_bar"))
        low += [(v, step_field) for v in steps]
        lowest = min(low, key=lambda e: e[0])
        high = [(self.supply_bound_bar, self.supply_bound_field)] + [(v, step_field) for v in steps]
        highest = max(high, key=lambda e: e[0])
        return (max(lowest[0], 0.0), lowest[1]), highest

    def check_valve_closes(self, steps: tuple[float, ...] = (), step_field: str = "faults.value") -> None:
        """Refuse a rig whose fail-safe command does not close the valve at every supply the run can see.

        Over the whole interval :meth:`supply_interval_bar` the opening current
        ``i_open_ma + i_open_slope_ma_per_bar (P1 - p1_ref_rel_bar)`` must lie in
        [0, i_full_ma), and the armature at the fail-safe current plus half the friction
        play (the play can hold it that far above) must stay below it by at least 1 mA.
        The opening current is linear in P1 and the play convex (max(linear, 0)), so both
        conditions hold over the interval when they hold at its two ends (the slope may have
        either sign). The error names the field that sets the failing end.
        """
        v = self.valve
        for p1, where in self._supply_ends(steps, step_field):
            i_open = v.opening_current_ma(p1)
            held = self.fail_safe_current_ma + 0.5 * v.hysteresis_width_ma(p1)
            at = (f"at P1 = {p1:.4g} bar the valve opens at rig.valve.i_open_ma + rig.valve.i_open_slope_ma_per_bar "
                  f"x (P1 - rig.valve.p1_ref_rel_bar) = {i_open:.1f} mA")
            if not 0.0 <= i_open < v.i_full_ma:
                raise ParameterError(where, round(p1, 4),
                                     f"a supply at which 0 <= opening current < rig.valve.i_full_ma = {v.i_full_ma:g} "
                                     f"mA: {at} (beyond i_full the fail-safe command opens the valve)")
            if not held + 1.0 <= i_open:
                raise ParameterError(where, round(p1, 4),
                                     f"a supply against which the valve closes: {at} but the fail-safe current "
                                     f"holds it at up to {held:.1f} mA (lower the supply, or the amplifier's "
                                     "minimum current)")

    def max_flow_m3s(self, p1_rel_bar: float | None = None) -> float:
        """Valve flow at full opening, supercritical law eq. 4 (m^3/s at ambient density)."""
        from artmouth.kernels.valve import valve_flow_m3s  # local: avoids an import cycle

        p1 = self.supply.p1_rel_bar if p1_rel_bar is None else p1_rel_bar
        q: float = valve_flow_m3s(self.valve.kv, 1.0, (p1 * PA_PER_BAR + PATM_PA), PATM_PA,
                                  self.supply.temperature_k, self.rho)  # a compiled kernel: untyped for mypy
        return q

    # ------------------------------------------------------------- overrides
    def with_overrides(self, overrides: dict[str, Any] | None) -> RigParameters:
        """Return a copy with nested overrides, e.g. ``{"valve": {"friction": False}}``.

        ``{"supply": {"regulator": {...}}}`` overrides fields of the reducer, ``{"supply": {"regulator": None}}``
        declares none (the network feeds the valve).
        """
        if not overrides:
            return self
        if not isinstance(overrides, dict):
            raise ParameterError("rig", overrides, "a mapping of sections to values")
        new = {}
        for section, values in overrides.items():
            if section not in {f.name for f in dataclasses.fields(self)}:
                raise ParameterError(f"rig.{section}", values,
                                     "one of " + ", ".join(f.name for f in dataclasses.fields(self)))
            new[section] = _replace(getattr(self, section), values, f"rig.{section}")
        return dataclasses.replace(self, **new).validate()

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain-dict form (for logs and metadata)."""
        return dataclasses.asdict(self)

    # ------------------------------------------------------------ validation
    def validate(self) -> RigParameters:
        """Check every value and their consistency; raise :class:`ParameterError`."""
        s, d, a, v, c, ld, se, lo, sa = (self.supply, self.dac, self.amplifier, self.valve,
                                          self.cavity, self.load, self.sensor, self.loop, self.safety)
        _positive("rig.supply.network_bar", s.network_bar, upper=SUPPLY_BOUND_BAR)
        if s.regulator is not None:
            r = s.regulator
            _positive("rig.supply.regulator.set_point_bar", r.set_point_bar, upper=s.network_bar)
            _nonneg("rig.supply.regulator.accuracy_bar", r.accuracy_bar, upper=r.set_point_bar)
            if not r.set_point_bar + r.accuracy_bar < r.relief_bar <= s.network_bar:
                raise ParameterError("rig.supply.regulator.relief_bar", r.relief_bar,
                                     f"set_point_bar + accuracy_bar = {r.set_point_bar + r.accuracy_bar:g} < value <= "
                                     f"rig.supply.network_bar = {s.network_bar:g} bar")
        bound = self.supply_bound_bar
        bound_field = self.supply_bound_field
        _positive("rig.supply.p1_rel_bar", s.p1_rel_bar)
        if s.p1_rel_bar > bound:
            raise ParameterError("rig.supply.p1_rel_bar", s.p1_rel_bar,
                                 f"0 < value <= the highest supply {bound_field} = {bound:g} bar")
        _positive("rig.supply.temperature_k", s.temperature_k, upper=400.0)
        _nonneg("rig.supply.fluctuation_amplitude_bar", s.fluctuation_amplitude_bar, upper=s.p1_rel_bar)
        if s.p1_rel_bar + s.fluctuation_amplitude_bar > bound:
            raise ParameterError("rig.supply.fluctuation_amplitude_bar", s.fluctuation_amplitude_bar,
                                 f"<= {bound_field} - rig.supply.p1_rel_bar = {bound - s.p1_rel_bar:g} bar "
                                 "(the supply never exceeds the highest one)")
        _positive("rig.supply.fluctuation_period_s", s.fluctuation_period_s)
        _nonneg("rig.supply.drift_rms_bar", s.drift_rms_bar, upper=s.p1_rel_bar)
        _positive("rig.supply.drift_time_s", s.drift_time_s)
        _positive("rig.supply.line_time_s", s.line_time_s, upper=100.0)
        _int_range("rig.dac.bits", d.bits, 4, 32)
        _positive("rig.dac.range_v", d.range_v, upper=100.0)
        _positive("rig.amplifier.gain_ma_per_v", a.gain_ma_per_v)
        _finite("rig.amplifier.offset_ma", a.offset_ma, -10_000.0, 10_000.0)
        _nonneg("rig.amplifier.i_min_ma", a.i_min_ma)
        _positive("rig.amplifier.i_max_ma", a.i_max_ma, upper=10_000.0)
        if not a.i_max_ma > a.i_min_ma:
            raise ParameterError("rig.amplifier.i_max_ma", a.i_max_ma, f"> i_min_ma = {a.i_min_ma}")
        _positive("rig.valve.kv", v.kv, upper=10.0)
        _positive("rig.valve.armature_frequency_hz", v.armature_frequency_hz)
        _positive("rig.valve.armature_damping", v.armature_damping, upper=10.0)
        _positive("rig.valve.i_full_ma", v.i_full_ma)
        _nonneg("rig.valve.hysteresis_ma", v.hysteresis_ma, upper=v.i_full_ma)
        _finite("rig.valve.i_open_ma", v.i_open_ma)
        _finite("rig.valve.i_open_slope_ma_per_bar", v.i_open_slope_ma_per_bar, -1000.0, 1000.0)
        _finite("rig.valve.hysteresis_slope_ma_per_bar", v.hysteresis_slope_ma_per_bar, -1000.0, 1000.0)
        _nonneg("rig.valve.p1_ref_rel_bar", v.p1_ref_rel_bar, upper=10.0)
        _nonneg("rig.valve.stiction_ma", v.stiction_ma, upper=50.0)
        _finite("rig.valve.stiction_spot_ma", v.stiction_spot_ma, 0.0, v.i_full_ma)
        _positive("rig.cavity.volume_m3", c.volume_m3, upper=1.0)
        _finite("rig.cavity.polytropic_index", c.polytropic_index, 1.0, 1.4)
        if ld.kind not in ("recorder", "leak"):
            raise ParameterError("rig.load.kind", ld.kind, "'recorder' or 'leak'")
        _nonneg("rig.load.recorder_area_m2", ld.recorder_area_m2, upper=1e-3)
        _nonneg("rig.load.leak_area_m2", ld.leak_area_m2, upper=1e-3)
        if self.load_alpha <= 0.0:
            raise ParameterError("rig.load.leak_area_m2", ld.leak_area_m2,
                                 "> 0 when the load has no recorder (a closed cavity cannot be regulated)")
        _positive("rig.sensor.sensitivity_v_per_pa", se.sensitivity_v_per_pa)
        _int_range("rig.sensor.adc_bits", se.adc_bits, 4, 32)
        _positive("rig.sensor.adc_range_v", se.adc_range_v)
        _nonneg("rig.sensor.white_noise_pa", se.white_noise_pa, upper=1000.0)
        _nonneg("rig.sensor.turbulence_pa", se.turbulence_pa, upper=1000.0)
        _positive("rig.sensor.turbulence_ref_flow_m3s", se.turbulence_ref_flow_m3s)
        _nonneg("rig.sensor.flow_meter_noise_m3s", se.flow_meter_noise_m3s, upper=1e-2)
        _nonneg("rig.sensor.position_noise", se.position_noise, upper=1.0)
        _finite("rig.sensor.gain_tolerance", se.gain_tolerance, 0.0, 0.1)
        _finite("rig.sensor.gain_error", se.gain_error, -0.1, 0.1)
        if abs(se.gain_error) > se.gain_tolerance:
            raise ParameterError("rig.sensor.gain_error", se.gain_error,
                                 f"within the declared calibration tolerance +/- rig.sensor.gain_tolerance = "
                                 f"{se.gain_tolerance:g}: the overpressure trip assumes it (a wider tolerance "
                                 "trips earlier)")
        _finite("rig.sensor.offset_pa", se.offset_pa, -100.0, 100.0)
        if not isinstance(se.auto_zero, bool):
            raise ParameterError("rig.sensor.auto_zero", se.auto_zero, "true or false")
        _positive("rig.sensor.auto_zero_s", se.auto_zero_s, upper=10.0)
        _finite("rig.sensor.offset_tolerance_pa", se.offset_tolerance_pa, 0.0, 100.0)
        if not se.auto_zero and abs(se.offset_pa) > se.offset_tolerance_pa:
            raise ParameterError("rig.sensor.offset_pa", se.offset_pa,
                                 f"within +/- rig.sensor.offset_tolerance_pa = {se.offset_tolerance_pa:g} Pa without "
                                 "the auto-zero (rig.sensor.auto_zero: false): the overpressure trip assumes it")
        _positive("rig.sensor.turbulence_cutoff_hz", se.turbulence_cutoff_hz, upper=lo.control_rate_hz / 2)
        _positive("rig.loop.control_rate_hz", lo.control_rate_hz, upper=1e6)
        _int_range("rig.loop.plant_substeps", lo.plant_substeps, 1, 64)
        nyquist = lo.control_rate_hz / 2
        if v.armature_frequency_hz >= nyquist:
            raise ParameterError("rig.valve.armature_frequency_hz", v.armature_frequency_hz,
                                 f"< half the control rate ({nyquist} Hz)")
        _positive("rig.safety.max_pressure_pa", sa.max_pressure_pa, upper=se.full_scale_pa)
        _positive("rig.safety.trip_rate_pa_s", sa.trip_rate_pa_s)
        _positive("rig.safety.stuck_sensor_s", sa.stuck_sensor_s, upper=60.0)
        dac_step = 2.0 * d.range_v / 2**d.bits
        _finite("rig.safety.stuck_command_v", sa.stuck_command_v)
        if not dac_step <= sa.stuck_command_v <= d.range_v:
            raise ParameterError("rig.safety.stuck_command_v", sa.stuck_command_v,
                                 f"one DAC step ({dac_step:.3g} V) <= value <= rig.dac.range_v = {d.range_v:g} V (a "
                                 "larger move never happens within the valve's working commands)")
        period = 1.0 / v.armature_frequency_hz
        _finite("rig.safety.trip_lead_s", sa.trip_lead_s)
        if not 0.0 < sa.trip_lead_s <= period:
            raise ParameterError("rig.safety.trip_lead_s", sa.trip_lead_s,
                                 f"0 < value <= one armature period 1 / rig.valve.armature_frequency_hz = "
                                 f"{period * 1e3:.3g} ms (the valve's closing time is a fraction of it)")
        self.check_valve_closes()
        return self


def load_rig_parameters(path: str | Path, base: RigParameters | None = None) -> RigParameters:
    """Read rig overrides from a YAML file (same nesting as :class:`RigParameters`)."""
    data = load_yaml(path) or {}
    try:
        return (base or RigParameters()).with_overrides(data)
    except ParameterError as exc:
        raise InputFileError(f"{path}: {exc}") from None


# ------------------------------------------------------------------ helpers
#: Sub-sections inside a section, by field name: a mapping overrides their fields, null removes them.
_SUBSECTIONS: dict[str, type[Any]] = {"regulator": RegulatorParameters}


def _replace(current: Any, values: Any, where: str) -> Any:
    """``current`` (a parameter dataclass) with the overrides ``values`` (a mapping) applied, checked by type."""
    if not isinstance(values, dict):
        raise ParameterError(where, values, "a mapping of parameter names to values")
    names = {f.name: f for f in dataclasses.fields(current)}
    updates = {}
    for key, value in values.items():
        if key not in names:
            raise ParameterError(f"{where}.{key}", value, "one of " + ", ".join(names))
        if key in _SUBSECTIONS:
            sub = getattr(current, key)
            updates[key] = None if value is None else _replace(_SUBSECTIONS[key]() if sub is None else sub,
                                                                value, f"{where}.{key}")
        else:
            updates[key] = _coerce(f"{where}.{key}", value, names[key].type)
    return dataclasses.replace(current, **updates)


def _coerce(name: str, value: Any, type_name: Any) -> Any:
    t = type_name if isinstance(type_name, str) else getattr(type_name, "__name__", str(type_name))
    if t == "bool":
        if isinstance(value, bool):
            return value
        raise ParameterError(name, value, "true or false")
    if t == "int":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                (isinstance(value, float) and not value.is_integer()):  # also NaN and inf
            raise ParameterError(name, value, "an integer")
        return int(value)
    if t == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, "a number")
        try:
            return float(value)
        except OverflowError:  # an integer beyond 1.8e308
            raise ParameterError(name, value, "a finite number") from None
    if t == "str":
        if not isinstance(value, str):
            raise ParameterError(name, value, "a string")
        return value
    return value


def _finite(name: str, value: float, lower: float = -math.inf, upper: float = math.inf) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")
    if not lower <= value <= upper:
        raise ParameterError(name, value, f"{lower:g} <= value <= {upper:g}")


def _positive(name: str, value: float, upper: float = math.inf) -> None:
    _finite(name, value)
    if not 0.0 < value <= upper:
        raise ParameterError(name, value, f"0 < value <= {upper:g}")


def _nonneg(name: str, value: float, upper: float = math.inf) -> None:
    _finite(name, value)
    if not 0.0 <= value <= upper:
        raise ParameterError(name, value, f"0 <= value <= {upper:g}")


def _int_range(name: str, value: int, lo: int, hi: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise ParameterError(name, value, f"an integer in [{lo}, {hi}]")


__all__ = [
    "RigParameters", "SupplyParameters", "RegulatorParameters", "DacParameters", "AmplifierParameters",
    "ValveParameters", "CavityParameters", "LoadParameters", "SensorParameters",
    "LoopParameters", "SafetyParameters", "load_rig_parameters", "RHO_NORMAL",
]
