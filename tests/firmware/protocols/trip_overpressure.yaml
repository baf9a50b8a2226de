# A run that trips on overpressure: holding 450 Pa against a 500 Pa limit, the supply line jumps
# from 4 to 6 bar at 0.6 s; the valve's flow jumps before the controller can react and the
# filtered pressure, extrapolated by its rate over the look-ahead, crosses the limit (the
# look-ahead filters exercise the float64 safety code). Used by tests/firmware/test_verify.py.
version: 1
description: hold 450 Pa, 500 Pa limit, supply step to 6 bar at 0.6 s (trip "overpressure")
rig:  # no reducer declared: the 6 bar network itself is the highest supply (the default reducer relieves at 2.5 bar)
  overrides: {supply: {regulator: null}}
controller:
  type: fixed
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 450.0, duration_s: 0.45}
  - {type: hold, duration_s: 1.5}
faults:
  - {type: supply_step, at_s: 0.6, value: 6.0}
safety:
  max_pressure_pa: 500.0
  max_rate_pa_s: 1000.0
seed: 2
