# Rig overrides for `artmouth regulate --rig examples/my_rig.yaml` (same nesting as RigParameters,
# artmouth/plant/parameters.py): a rig with a 2 bar supply, a little less friction, a leak of 4 mm^2
# instead of a recorder, and a quieter pressure sensor.
supply: {p1_rel_bar: 2.0}
valve: {hysteresis_ma: 4.0, friction: true}
load: {kind: leak, leak_area_m2: 4.0e-6}
sensor: {white_noise_pa: 0.3}
