# Identification experiment 'valve-1.5bar' (artmouth.experiments.identification), as a protocol;
# written by `artmouth design experiment valve --profile`. Run and fit it with
#   artmouth protocol run identify_valve.yaml -o valve.mcap && artmouth identify valve valve.mcap
# The valve is driven open loop by the `command` profile (V); the trajectory only sets the length.
version: 1
description: 'identification: static valve characteristic at P1 = 1.5 bar (fig. 5): command 2 -> 10 -> 2 V in 8
  s (open loop)'
rig:
  overrides:
    supply: {p1_rel_bar: 1.5}
    sensor: {flow_meter_noise_m3s: 1.6666666666666667e-06, position_noise: 0.002}
instrument: {model: leak, acoustic: false, leak_area_m2: 2.0e-05}
controller: {type: open-loop}
trajectory:
- {type: hold, pressure_pa: 0.0, duration_s: 8.2}
safety: {max_pressure_pa: 10000.0, track_error_pa: 'off'}
command:
- {type: hold, command_v: 2.0, duration_s: 0.2}
- {type: ramp, from_v: 2.0, to_v: 10.0, duration_s: 4.0}
- {type: ramp, from_v: 10.0, to_v: 2.0, duration_s: 4.0}
metadata: {experiment: valve-1.5bar, identify_with: artmouth identify valve RUN.mcap}
seed: 1
