"""Which rig a plan runs on: the registry of ``--target`` values and :func:`make_rig`.

This unit registers the embedded simulated rig (``sim``); the firmware unit registers, in
:mod:`artmouth.firmware.targets`, the firmware in QEMU against the simulated plant (``pil``:
semihosting link, ``pil:uart``: UART0) and a board running the firmware on a serial port
(``serial:PORT``, e.g. ``serial:/dev/ttyACM0``). The firmware unit builds on this one (its rigs
step or pack a simulated rig), so it registers itself here rather than being imported from
here; whoever makes rigs from a ``--target`` (:mod:`artmouth.runner`) imports it first.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from artmouth.errors import ParameterError
from artmouth.rig.instrument import seeded_copy
from artmouth.rig.interface import Rig
from artmouth.rig.simulated import SimulatedRig

#: makes the rig of a target: ``(plan, seed, target, instrument model or None) -> Rig``
RigMaker = Callable[[Any, int, str, Any], Rig]


@dataclass(frozen=True)
class RigTarget:
    """One ``--target`` value: an exact name (``pil``) or, with ``prefix``, a family (``serial:`` + port)."""

    name: str  #: the target, or its prefix (ends with ``:``)
    make: RigMaker
    prefix: bool = False
    sounds: bool = True  #: the rig simulates the instrument (it gets the plan's instrument model)
    usage: str = ""  #: how a prefixed target is written, for the error message (``serial:PORT``)

    def matches(self, target: str) -> bool:
        return target.startswith(self.name) if self.prefix else target == self.name


_REGISTRY: dict[str, RigTarget] = {}


def register(target: RigTarget) -> None:
    """Add a target (a name registered again is replaced: a module imported twice registers the same)."""
    _REGISTRY[target.name] = target


def targets() -> tuple[RigTarget, ...]:
    """The registered targets, in registration order."""
    return tuple(_REGISTRY.values())


def target_names() -> str:
    """The registered targets as an error message lists them: ``sim, pil, pil:uart or serial:PORT``."""
    exact = [t.name for t in _REGISTRY.values() if not t.prefix]
    families = [t.usage or t.name for t in _REGISTRY.values() if t.prefix]
    return ", ".join(exact) + "".join(f" or {f}" for f in families)


def make_rig(plan, seed: int, target: str = "sim") -> Rig:
    """The rig of a plan (:class:`artmouth.protocol.plan.Plan`) on a registered ``target``: its parameters,
    and, when the instrument sounds (on a rig that simulates it), the plan's recorder model as the rig's own
    copy seeded with ``seed`` (:func:`artmouth.rig.instrument.seeded_copy`: the plan's model is built once,
    by the plan, and stays at rest for another run)."""
    entry = next((t for t in _REGISTRY.values() if t.matches(target)), None)
    if entry is None:
        raise ParameterError("--target", target, "one of " + target_names())
    instrument = seeded_copy(plan.sounding_model, seed) if entry.sounds else None
    return entry.make(plan, seed, target, instrument)


def _simulated(plan, seed: int, target: str, instrument) -> SimulatedRig:
    return SimulatedRig(plan.rig, seed=seed, instrument=instrument, model=plan.model, declared=plan.nominal_rig)


register(RigTarget("sim", _simulated))
