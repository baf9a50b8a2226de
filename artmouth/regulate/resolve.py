"""The controller's plant-dependent defaults, resolved once from the plant model.

A :class:`~artmouth.regulate.settings.ControllerSettings` may leave to the plant
the opening command V0 (estimator offset, integrator start), K0 at the reference
point, the floor of K_hat (K at ``k_floor_pressure_pa``) and tau/K of the
pole-compensating schedule; its lower clamp is kept one margin below V0 so that
the controller can always close the valve. :func:`resolve_settings` fills them from
the static model (:mod:`artmouth.plant.static_model`). The plan resolves its
controller with it (and logs the result); the simulated rig and the linear models
use the resolved values, so every consumer sees the same numbers.
"""

from __future__ import annotations

import dataclasses

from artmouth.plant import static_model as sm
from artmouth.plant.parameters import RigParameters
from artmouth.regulate.settings import ControllerSettings

#: The controller's lower clamp is never above V0 minus this (V): it can always close the valve.
CLOSING_MARGIN_V = 0.5


def resolve_settings(settings: ControllerSettings, plant: RigParameters) -> ControllerSettings:
    """``settings`` with every plant-dependent default filled in (idempotent)."""
    s = settings.validate()
    v0 = sm.opening_command_v(plant)
    pick = lambda value, default: default if value is None else value  # noqa: E731
    return dataclasses.replace(
        s,
        estimator_offset_v=pick(s.estimator_offset_v, v0),
        integrator_start_v=pick(s.integrator_start_v, v0),
        k_ref_kpa_per_v=pick(s.k_ref_kpa_per_v, sm.k_static_kpa_per_v(plant, s.reference_pressure_pa)),
        k_floor_kpa_per_v=pick(s.k_floor_kpa_per_v, sm.k_static_kpa_per_v(plant, s.k_floor_pressure_pa)),
        tau_per_k_s=pick(s.tau_per_k_s, sm.tau_per_k_s_v_per_kpa(plant)),
        command_min_v=min(s.command_min_v, v0 - CLOSING_MARGIN_V),
    ).validate()
