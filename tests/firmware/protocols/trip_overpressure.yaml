# A run that trips on overpressure: holding 300 Pa against a 600 Pa limit, a noise burst on the
# sensor (x400) from 0.6 s makes the filtered reading, extrapolated by its rate over the
# look-ahead, cross the trip threshold (the look-ahead filters exercise the float64 safety
# code). A supply step no longer trips it: the flow-limit interlock keeps the true pressure
# below the limit (docs/flow-limit-bound.md). Used by tests/firmware/test_verify.py.
version: 1
description: hold 300 Pa, 600 Pa limit, sensor noise burst x400 at 0.6 s (trip "overpressure")
controller:
  type: adaptive
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 300.0, duration_s: 0.45}
  - {type: hold, duration_s: 1.5}
faults:
  - {type: noise_burst, at_s: 0.6, value: 400.0}
safety:
  max_pressure_pa: 600.0
  max_rate_pa_s: 1000.0
seed: 2
