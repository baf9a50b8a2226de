# Identification experiment 'armature' (artmouth.experiments.identification), as a protocol;
# written by `artmouth design experiment armature --profile`. Run and fit it with
#   artmouth protocol run identify_armature.yaml -o armature.mcap && artmouth identify armature armature.mcap
# The valve is driven open loop by the `command` profile (V); the trajectory only sets the length.
version: 1
description: "identification: armature resonance and damping: chirp 20-800 Hz, \xB11.2 V around 6.6 V (open loop)"
rig:
  overrides:
    sensor: {flow_meter_noise_m3s: 1.6666666666666667e-06, position_noise: 0.002}
instrument: {model: leak, acoustic: false, leak_area_m2: 2.0e-05}
controller: {type: open-loop}
trajectory:
- {type: hold, pressure_pa: 0.0, duration_s: 2.1}
safety: {max_pressure_pa: 10000.0, track_error_pa: 'off'}
command:
- {type: hold, command_v: 6.6, duration_s: 0.1}
- {type: chirp, bias_v: 6.6, amplitude_v: 1.2, f0_hz: 20.0, f1_hz: 800.0, duration_s: 2.0}
metadata: {experiment: armature, identify_with: artmouth identify armature RUN.mcap}
seed: 1
