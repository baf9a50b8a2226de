"""The controller's plant-dependent defaults, resolved once from the plant model.

A :class:`~artmouth.regulate.settings.ControllerSettings` may leave to the plant model
the opening command V0 (estimator offset, integrator start), K0 at the reference
point, the floor of K_hat (K at ``k_floor_pressure_pa``) and tau/K of the
pole-compensating schedule; its lower clamp is kept one margin below V0 so that
the controller can always close the valve. :func:`resolve_settings` fills them from
a :class:`~artmouth.regulate.calibration.PlantModel`: a rig calibration from
identification, or the static model of the *declared* rig parameters (never the
drawn plant of a plant variation). The plan resolves its
controller with it, once (:func:`artmouth.protocol.plan.make_plan`), and logs the result; the
simulated rig and the linear models use the resolved values, so every consumer sees the same
numbers. A rig does not resolve: it checks (:func:`check_resolved`) and refuses settings that
were not resolved.
"""

from __future__ import annotations

import dataclasses

from artmouth.plant.parameters import RigParameters
from artmouth.regulate.calibration import NominalModel, PlantModel
from artmouth.regulate.settings import ControllerSettings

#: The controller's lower clamp is never above V0 minus this (V): it can always close the valve.
CLOSING_MARGIN_V = 0.5


def resolve_settings(settings: ControllerSettings, plant: RigParameters | PlantModel) -> ControllerSettings:
    """``settings`` with every plant-dependent default filled in from ``plant`` (idempotent).

    ``plant``: a :class:`PlantModel`, or rig parameters (their nominal model).
    """
    s = settings.validate()
    model = NominalModel(plant) if isinstance(plant, RigParameters) else plant
    v0 = model.opening_command_v()
    pick = lambda value, default: default if value is None else value  # noqa: E731
    return dataclasses.replace(
        s,
        estimator_offset_v=pick(s.estimator_offset_v, v0),
        integrator_start_v=pick(s.integrator_start_v, v0),
        k_ref_kpa_per_v=pick(s.k_ref_kpa_per_v, model.k_static_kpa_per_v(s.reference_pressure_pa)),
        k_floor_kpa_per_v=pick(s.k_floor_kpa_per_v, model.k_static_kpa_per_v(s.k_floor_pressure_pa)),
        tau_per_k_s=pick(s.tau_per_k_s, model.tau_per_k()),
        command_min_v=min(s.command_min_v, v0 - CLOSING_MARGIN_V),
    ).validate()


#: The settings' fields left to the plant model (None until :func:`resolve_settings` fills them).
PLANT_DEFAULTS = ("estimator_offset_v", "integrator_start_v", "k_ref_kpa_per_v", "k_floor_kpa_per_v", "tau_per_k_s")


class UnresolvedSettings(ValueError):
    """Controller settings handed to a rig without their plant-dependent defaults resolved (a program error:
    the plan resolves them, :func:`resolve_settings`)."""


def check_resolved(settings: ControllerSettings, model: PlantModel) -> ControllerSettings:
    """``settings`` unchanged when they were resolved for ``model``; raise :class:`UnresolvedSettings` otherwise.

    Resolved: every field of :data:`PLANT_DEFAULTS` set, and the lower clamp at least
    :data:`CLOSING_MARGIN_V` below the model's opening command V0 (V). Nothing is computed
    but V0: the settings are not resolved again.
    """
    missing = [name for name in PLANT_DEFAULTS if getattr(settings, name) is None]
    if missing:
        raise UnresolvedSettings(f"controller settings with {', '.join(missing)} unresolved: resolve them "
                                 "for the rig's plant model (artmouth.regulate.resolve.resolve_settings) first")
    v0 = model.opening_command_v()
    if settings.command_min_v > v0 - CLOSING_MARGIN_V:
        raise UnresolvedSettings(f"controller settings with command_min_v = {settings.command_min_v:g} V above "
                                 f"V0 - {CLOSING_MARGIN_V:g} V = {v0 - CLOSING_MARGIN_V:g} V of the rig's plant "
                                 "model: resolved for another model, or not at all")
    return settings
