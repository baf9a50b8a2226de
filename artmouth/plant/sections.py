"""The sections of the rig's parameters, with units and paper defaults: one frozen dataclass per part of the rig.

The supply (and its reducer), the DAC, the current amplifier, the servo-valve, the mouth cavity, the load, the
sensor, the loop's timing and the safety layer's limits. :class:`artmouth.plant.parameters.RigParameters`
gathers them; its :meth:`~artmouth.plant.parameters.RigParameters.validate` checks every value
(:mod:`artmouth.plant.validation`). Defaults follow the paper and ``shared/design/modelling-notes.md``; the
choices the paper leaves open are documented on each field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

from artmouth.constants import T_AMBIENT_K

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


__all__ = [
    "NETWORK_BAR", "SUPPLY_BOUND_BAR", "SupplyParameters", "RegulatorParameters", "DacParameters",
    "AmplifierParameters", "ValveParameters", "CavityParameters", "LoadParameters", "SensorParameters",
    "LoopParameters", "SafetyParameters",
]
