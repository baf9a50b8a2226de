"""The paper's experiments as plans: each builds a validated protocol, runs it through the engine, measures.

- :mod:`artmouth.experiments.plans`: a protocol value from rig parameters, controller settings, a target;
- :mod:`artmouth.experiments.regulation`: section IV (steady error, steps, ramps, dither hysteresis, limit cycles);
- :mod:`artmouth.experiments.identification`: section III (kv, valve, armature, process) and their data sets.
"""
