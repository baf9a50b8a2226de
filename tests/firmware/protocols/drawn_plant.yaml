# A drawn plant for the PIL bit-identity test (tests/firmware/test_verify.py): plant variation 7
# has stiction (1.6 mA at the sticky spot 336 mA, which the ramp crosses near 2 kPa), a sensor gain
# and offset error, a supply drift; a supply drop exercises the logged supply pressure.
version: 1
description: ramp to 2.5 kPa and hold on drawn plant 7 (PIL identity of the plant's new paths)
rig:
  plant_variation: 7
instrument: {model: recorder, acoustic: false}
controller:
  type: adaptive-dither
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 2500.0, duration_s: 1.2}
  - {type: hold, duration_s: 0.8}
faults:
  - {type: supply_step, at_s: 1.5, value: 1.3}
safety:
  max_pressure_pa: 4000.0
  max_rate_pa_s: 5000.0
seed: 5
