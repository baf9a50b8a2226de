"""Which rig a plan runs on: the embedded simulated rig (``sim``), later a board (``serial:PORT``, ``pil``)."""

from __future__ import annotations

from artmouth.errors import ParameterError
from artmouth.rig.simulated import SimulatedRig

TARGETS = ("sim",)


def make_rig(plan, seed: int, target: str = "sim"):
    """The rig of a plan (:class:`artmouth.protocol.plan.Plan`): its parameters, and the instrument model
    when the instrument sounds."""
    if target != "sim":
        raise ParameterError("--target", target, "one of " + ", ".join(TARGETS))
    inst = plan.protocol.instrument
    instrument = None
    if inst.model == "recorder" and inst.acoustic:
        from artmouth.rig.instrument import make_instrument

        instrument = make_instrument(inst.fingering, inst.geometry, seed=seed,
                                     pm_max_pa=plan.protocol.safety.max_pressure_pa)
    return SimulatedRig(plan.rig, seed=seed, instrument=instrument)
