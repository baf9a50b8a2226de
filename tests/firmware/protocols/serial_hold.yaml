# The serial-rig tests (tests/firmware/test_serial_rig.py): a ramp to 500 Pa and a hold, run on the
# virtual board (artmouth.firmware.virtual_board) through --target serial:PORT.
version: 1
description: ramp to 500 Pa and hold (serial rig on the virtual board)
controller:
  type: adaptive
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 500.0, duration_s: 0.3}
  - {type: hold, duration_s: 1.2}
recording:
  block_ms: 40.0
safety:
  # a board's supply is not measured: the flow-limit interlock holds this limit at every supply the run can
  # see (the reducer's 2.5 bar relief), where 500 Pa needs a limit well above 1500 Pa (docs/flow-limit-bound.md)
  max_pressure_pa: 3000.0
seed: 4
