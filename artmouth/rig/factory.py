"""Which rig a plan runs on: the embedded simulated rig (``sim``), the firmware in QEMU against the simulated
plant (``pil``: semihosting link, ``pil:uart``: UART0), or a board running the firmware on a serial port
(``serial:PORT``, e.g. ``serial:/dev/ttyACM0``)."""

from __future__ import annotations

from artmouth.errors import ParameterError
from artmouth.rig.simulated import SimulatedRig

TARGETS = ("sim", "pil", "pil:uart")
#: targets whose rig lives in a higher-level unit: target -> "module:factory(plan, seed, target, instrument)"
_PLUGINS = {"pil": "artmouth.firmware.rig:make_pil_rig", "pil:uart": "artmouth.firmware.rig:make_pil_rig"}


def make_rig(plan, seed: int, target: str = "sim"):
    """The rig of a plan (:class:`artmouth.protocol.plan.Plan`): its parameters, and the instrument model
    when the instrument sounds."""
    if target not in TARGETS and not target.startswith("serial:"):
        raise ParameterError("--target", target, "one of " + ", ".join(TARGETS) + " or serial:PORT")
    if target.startswith("serial:"):  # the board is the plant: no instrument model, no simulated plant
        import importlib

        return importlib.import_module("artmouth.firmware.serial_rig").make_serial_rig(plan, seed, target)
    from artmouth.rig.instrument import instrument_for

    instrument = instrument_for(plan.protocol.instrument, seed=seed, pm_max_pa=plan.protocol.safety.max_pressure_pa,
                                environment=plan.environment if plan.protocol.environment else None)
    if target in _PLUGINS:
        # imported by name when asked (QEMU and the cross compiler only then): the firmware unit builds on
        # this one (its PilRig steps the simulated plant), so a static import would be a cycle
        import importlib

        module, attr = _PLUGINS[target].split(":")
        return getattr(importlib.import_module(module), attr)(plan, seed, target, instrument)
    return SimulatedRig(plan.rig, seed=seed, instrument=instrument, model=plan.model, declared=plan.nominal_rig)
