"""The seam where an instrument model plugs into the simulated rig.

The rig's kernel advances the instrument at the acoustic rate on the mouth
pressure; the instrument returns the flow leaving the mouth (its load on the
cavity) and the acoustic pressure in the pipe. Today's instrument is the jet-drive
recorder of :mod:`artmouth.instruments`; selecting recorder vs leak is the rig's
``load.kind``.

Windway. The recorder model gives its windway the inertance of the channel's air
(rho lc / (h bw)), the friction of its unsteady flow and the back-action of the
window's acoustic pressure (two-way coupling; protocol ``instrument.windway:
dynamic``). Coupled to the 30 cm^3 mouth it forms a Helmholtz resonator at 126 Hz,
inside the regulation loop's bandwidth: with it, the paper's adaptive PI (kp = 3 V/kPa,
adaptive ki, with or without dither) is unstable at 10 and 300 Pa in this model
(docs/windway.md: the margins, and the physics tried), whereas the paper regulates its
recorder from 10 Pa up and identifies the process as the first-order resistive load of
eq. 18. Protocols therefore choose: ``quasi-static`` (the default, Bernoulli jet velocity
of the mouth pressure, one-way) or ``dynamic``.
"""

from __future__ import annotations

import copy

from artmouth.errors import ParameterError
from artmouth.plant.parameters import RigParameters


def make_instrument(fingering: str | None = None, geometry: str | None = None, *, acoustic_rate_hz: float = 50_000.0,
                    seed: int = 0, pm_max_pa: float = 5000.0, windway_inertia: bool = False, environment=None):
    """Build the recorder model that the simulated rig advances in its loop (None: the default
    fingering and head, :mod:`artmouth.defaults`).

    ``environment`` (:class:`artmouth.environment.Environment`): the air it blows (temperature
    and moist-air density); None: dry air at 20 degC and 1 atm.
    """
    from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
    from artmouth.instruments import RecorderModel

    fingering = DEFAULT_FINGERING if fingering is None else fingering
    geometry = DEFAULT_GEOMETRY if geometry is None else geometry
    overrides = {} if windway_inertia else {"channel_length_m": 0.0}
    if environment is not None:
        overrides["temperature_k"] = environment.temperature_k
        overrides["air_density_kg_m3"] = environment.air_density_kg_m3
    return RecorderModel(fingering, geometry, acoustic_rate_hz=acoustic_rate_hz, seed=seed,
                         pm_max_pa=pm_max_pa, **overrides)


def instrument_for(section, *, seed: int, pm_max_pa: float, environment=None):
    """The recorder model of a protocol's ``instrument`` section (None when it does not sound)."""
    if section.model != "recorder" or not section.acoustic:
        return None
    return make_instrument(section.fingering, section.geometry, seed=seed, pm_max_pa=pm_max_pa,
                           windway_inertia=section.windway == "dynamic", environment=environment)


def seeded_copy(model, seed: int):
    """A rig's own copy of a plan's recorder ``model``: the same parameters (shared, read only), its state at
    rest and its noise generator seeded with ``seed``; ``model`` itself is left as it was (a plan may run
    again). None for None."""
    if model is None:
        return None
    own = copy.copy(model)
    own.reset(seed)
    return own


def with_instrument_load(params: RigParameters, model) -> RigParameters:
    """``params`` with the sounding recorder's own flue as the quasi-static load (the controller's
    references, the static model): the one place this is decided; ``model`` None: ``params`` unchanged."""
    if model is None:
        return params
    return params.with_overrides({"load": {"recorder_area_m2": model.flue_area_m2}})


def check_instrument_load(params: RigParameters, model, where: str = "rig.load") -> None:
    """Refuse (:class:`ParameterError`) rig parameters whose load is not the attached recorder's flue
    (:func:`with_instrument_load` sets it)."""
    if params.load.kind != "recorder":
        raise ParameterError(f"{where}.kind", params.load.kind, "'recorder' when an instrument model is attached")
    if params.load.recorder_area_m2 != model.flue_area_m2:
        raise ParameterError(f"{where}.recorder_area_m2", params.load.recorder_area_m2,
                             f"the attached recorder's flue area {model.flue_area_m2:g} m^2 "
                             "(artmouth.rig.instrument.with_instrument_load)")


def describe_instrument(fingering: str, geometry: str, *, acoustic: bool = True,
                        control_rate_hz: float = 25_000.0, environment=None, pm_max_pa: float = 5000.0) -> dict:
    """Constants of a recorder (f1, W, rho, modes, flue) without running it; ``pm_max_pa``: the highest
    mouth pressure the run may reach (its interlock), which bounds the jet's shortest delay."""
    return describe_model(make_instrument(fingering, geometry, environment=environment, pm_max_pa=pm_max_pa),
                          acoustic)


def describe_model(model, acoustic: bool = True) -> dict:
    """A recorder model's constants (f1, W, rho, modes, flue, acoustic rate) for a plan: its metadata, the
    acoustic rate 0 when the recording keeps no acoustic signal."""
    meta = model.metadata()
    meta["acoustic"] = bool(acoustic)
    if not acoustic:
        meta["acoustic_rate_hz"] = 0.0
    return meta
