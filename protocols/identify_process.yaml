# Identification experiment 'process' (artmouth.experiments.identification), as a protocol;
# written by `artmouth design experiment process --profile`. Run and fit it with
#   artmouth protocol run identify_process.yaml -o process.mcap && artmouth identify process process.mcap
# The valve is driven open loop by the `command` profile (V); the trajectory only sets the length.
version: 1
description: 'identification: process gain and time constant (figs. 6-8): 12 operating points 10-3000 Pa, command
  steps of 0.1 V (open loop)'
rig:
  overrides:
    sensor: {flow_meter_noise_m3s: 1.6666666666666667e-06, position_noise: 0.002}
instrument: {acoustic: false}
controller: {type: open-loop}
trajectory:
- {type: hold, pressure_pa: 0.0, duration_s: 2.21}
safety: {max_pressure_pa: 10000.0, track_error_pa: 'off'}
command:
- {type: hold, command_v: 2.3, duration_s: 0.05}
- {type: ramp, from_v: 2.3, to_v: 2.947, duration_s: 0.02}
- {type: hold, command_v: 2.947, duration_s: 0.08}
- {type: hold, command_v: 3.047, duration_s: 0.08}
- {type: ramp, from_v: 3.047, to_v: 3.0349, duration_s: 0.02}
- {type: hold, command_v: 3.0349, duration_s: 0.08}
- {type: hold, command_v: 3.1349, duration_s: 0.08}
- {type: ramp, from_v: 3.1349, to_v: 3.1488, duration_s: 0.02}
- {type: hold, command_v: 3.1488, duration_s: 0.08}
- {type: hold, command_v: 3.2488, duration_s: 0.08}
- {type: ramp, from_v: 3.2488, to_v: 3.2965, duration_s: 0.02}
- {type: hold, command_v: 3.2965, duration_s: 0.08}
- {type: hold, command_v: 3.3965, duration_s: 0.08}
- {type: ramp, from_v: 3.3965, to_v: 3.4878, duration_s: 0.02}
- {type: hold, command_v: 3.4878, duration_s: 0.08}
- {type: hold, command_v: 3.5878, duration_s: 0.08}
- {type: ramp, from_v: 3.5878, to_v: 3.7358, duration_s: 0.02}
- {type: hold, command_v: 3.7358, duration_s: 0.08}
- {type: hold, command_v: 3.8358, duration_s: 0.08}
- {type: ramp, from_v: 3.8358, to_v: 4.0571, duration_s: 0.02}
- {type: hold, command_v: 4.0571, duration_s: 0.08}
- {type: hold, command_v: 4.1571, duration_s: 0.08}
- {type: ramp, from_v: 4.1571, to_v: 4.4736, duration_s: 0.02}
- {type: hold, command_v: 4.4736, duration_s: 0.08}
- {type: hold, command_v: 4.5736, duration_s: 0.08}
- {type: ramp, from_v: 4.5736, to_v: 5.0134, duration_s: 0.02}
- {type: hold, command_v: 5.0134, duration_s: 0.08}
- {type: hold, command_v: 5.1134, duration_s: 0.08}
- {type: ramp, from_v: 5.1134, to_v: 5.7128, duration_s: 0.02}
- {type: hold, command_v: 5.7128, duration_s: 0.08}
- {type: hold, command_v: 5.8128, duration_s: 0.08}
- {type: ramp, from_v: 5.8128, to_v: 6.6194, duration_s: 0.02}
- {type: hold, command_v: 6.6194, duration_s: 0.08}
- {type: hold, command_v: 6.7194, duration_s: 0.08}
- {type: ramp, from_v: 6.7194, to_v: 7.7942, duration_s: 0.02}
- {type: hold, command_v: 7.7942, duration_s: 0.08}
- {type: hold, command_v: 7.8942, duration_s: 0.08}
metadata: {experiment: process, identify_with: artmouth identify process RUN.mcap}
seed: 1
