# Identification experiment 'kv' (artmouth.experiments.identification), as a protocol;
# written by `artmouth design experiment kv --profile`. Run and fit it with
#   artmouth protocol run identify_kv.yaml -o kv.mcap && artmouth identify kv kv.mcap
# The valve is driven open loop by the `command` profile (V); the trajectory only sets the length.
version: 1
description: 'identification: kv identification (fig. 4): full opening, supply swept 0.1-1.5 bar, flow-meter reading
  (open loop)'
rig:
  overrides:
    supply: {p1_rel_bar: 0.8, fluctuation_amplitude_bar: 0.7, fluctuation_period_s: 8.0}
    sensor: {flow_meter_noise_m3s: 1.6666666666666667e-06, position_noise: 0.002}
instrument: {model: leak, acoustic: false, leak_area_m2: 2.0e-05}
controller: {type: open-loop}
trajectory:
- {type: hold, pressure_pa: 0.0, duration_s: 8.05}
safety: {max_pressure_pa: 10000.0, track_error_pa: 'off'}
command:
- {type: hold, command_v: 0.0, duration_s: 0.05}
- {type: hold, command_v: 10.0, duration_s: 8.0}
metadata: {experiment: kv, identify_with: artmouth identify kv RUN.mcap}
seed: 1
