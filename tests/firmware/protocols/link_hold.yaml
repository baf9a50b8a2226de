# A short hold for the link-fault tests (tests/firmware/test_verify.py): small blocks and a
# generous engine watchdog, so that the slow UART0 lockstep (~300-1800 periods/s) never looks
# like a stalled loop; the link faults are injected by artmouth.firmware.linkfaults.
version: 1
description: ramp to 300 Pa and hold (link-fault tests)
controller:
  type: adaptive
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 300.0, duration_s: 0.3}
  - {type: hold, duration_s: 1.0}
recording:
  block_ms: 10.0
safety:
  max_pressure_pa: 1000.0
  max_rate_pa_s: 1000.0
  watchdog_s: 60.0
seed: 4
