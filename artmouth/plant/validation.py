"""The checks of the rig's parameters: every value within its physical range, and their consistency.

:func:`validate_rig` is :meth:`artmouth.plant.parameters.RigParameters.validate`; every error is a
:class:`~artmouth.errors.ParameterError` naming the field (``rig.<section>.<name>``), its value and what is
allowed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from artmouth.errors import ParameterError
from artmouth.plant.sections import SUPPLY_BOUND_BAR

if TYPE_CHECKING:
    from artmouth.plant.parameters import RigParameters


def validate_rig(rig: RigParameters) -> None:
    """Check every value of ``rig`` and their consistency; raise :class:`ParameterError`."""
    s, d, a, v, c, ld, se, lo, sa = (rig.supply, rig.dac, rig.amplifier, rig.valve,
                                      rig.cavity, rig.load, rig.sensor, rig.loop, rig.safety)
    _positive("rig.supply.network_bar", s.network_bar, upper=SUPPLY_BOUND_BAR)
    if s.regulator is not None:
        r = s.regulator
        _positive("rig.supply.regulator.set_point_bar", r.set_point_bar, upper=s.network_bar)
        _nonneg("rig.supply.regulator.accuracy_bar", r.accuracy_bar, upper=r.set_point_bar)
        if not r.set_point_bar + r.accuracy_bar < r.relief_bar <= s.network_bar:
            raise ParameterError("rig.supply.regulator.relief_bar", r.relief_bar,
                                 f"set_point_bar + accuracy_bar = {r.set_point_bar + r.accuracy_bar:g} < value <= "
                                 f"rig.supply.network_bar = {s.network_bar:g} bar")
    bound = rig.supply_bound_bar
    bound_field = rig.supply_bound_field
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
    if rig.load_alpha <= 0.0:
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
    rig.check_valve_closes()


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


__all__ = ["validate_rig"]
