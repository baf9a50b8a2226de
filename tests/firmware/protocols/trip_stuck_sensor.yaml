# A run that trips: the sensor freezes at 0.8 s during a 300 Pa hold; the safety layer must
# see the frozen (noise-free) reading after stuck_sensor_s and fail safe. Used by
# tests/firmware/test_verify.py: the firmware must trip in the same control period as the rig.
version: 1
description: ramp to 300 Pa, hold; the pressure sensor sticks at 0.8 s (trip "sensor reading stuck")
controller:
  type: adaptive
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 300.0, duration_s: 0.5}
  - {type: hold, duration_s: 1.5}
faults:
  - {type: sensor_stuck, at_s: 0.8}
safety:
  max_pressure_pa: 1000.0
  max_rate_pa_s: 1000.0
seed: 3
