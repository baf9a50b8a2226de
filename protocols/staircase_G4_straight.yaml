# Static thresholds of the straight G4 head by a staircase: the mouth pressure
# is held at evenly spaced levels, each for a settle time and then a measurement, up from 100 Pa
# (theta 7.11, regime 1) to 170 Pa (theta 9.25) and back down. The regime of each hold is read over
# its last hold_s (tools/regime_ends.py, artmouth.instruments.branches.staircase); a threshold is
# bracketed between the last hold in one regime and the first in the other, with the step as its
# resolution (1 Pa: 0.03-0.04 in theta here). Unlike a ramp, a hold gives a delayed bifurcation time
# to finish, so what is left is noise and the escape time from near a fold longer than the hold.
# Same instrument, controller and noise as ramp_G4 (the paper's fig. 19 head, undithered adaptive PI).
# The chamfered head's: staircase_G4.yaml.
version: 1
description: staircase 100 -> 170 -> 100 Pa in 1 Pa steps (1 s settle + 0.5 s measurement per level), alto recorder G4, straight flue channel without chamfers
rig:
  preset: default
instrument:
  model: recorder
  fingering: G4_bore
  geometry: jetdrive_straight
  acoustic: true
controller:
  type: adaptive
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 100.0, duration_s: 3.0}
  - {type: hold, duration_s: 1.0}
  - {type: staircase, low_pa: 100.0, high_pa: 170.0, step_pa: 1.0, settle_s: 1.0, hold_s: 0.5, move_s: 0.05}
recording:
  output: "runs/{name}_{timestamp}.mcap"
safety:
  max_pressure_pa: 1000.0
  max_rate_pa_s: 100.0
metadata:
  operator: artmouth
  notes: static thresholds (docs/regime-ends.md)
seed: 1
