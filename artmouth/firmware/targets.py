"""The firmware rigs as ``--target`` values, registered in :mod:`artmouth.rig.factory`.

``pil`` and ``pil:uart``: the firmware in QEMU against the simulated plant (semihosting link, UART0),
given the plan's instrument model; ``serial:PORT``: a board on a serial port (the board is the plant:
no instrument model). Each rig's module is imported when its target is asked for (QEMU, the cross
compiler and pyserial only then); importing this one registers the targets and costs nothing more.
"""

from __future__ import annotations

from artmouth.rig.factory import RigTarget, register
from artmouth.rig.interface import Rig


def _pil(plan, seed: int, target: str, instrument) -> Rig:
    from artmouth.firmware.rig import make_pil_rig

    return make_pil_rig(plan, seed, target, instrument)


def _serial(plan, seed: int, target: str, instrument) -> Rig:
    from artmouth.firmware.serial_rig import make_serial_rig

    return make_serial_rig(plan, seed, target)


register(RigTarget("pil", _pil))
register(RigTarget("pil:uart", _pil))
register(RigTarget("serial:", _serial, prefix=True, sounds=False, usage="serial:PORT"))
