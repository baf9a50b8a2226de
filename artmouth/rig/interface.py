"""The interface every rig implements, simulated or hardware.

A rig runs the controller in its own real-time loop (the simulated rig in a
compiled kernel, a hardware rig on its real-time target) and exchanges blocks
with Python: a block of pressure targets (and an optional additive command
excitation) in, a :class:`~artmouth.signals.SignalBlock` out. Whatever ends a
run, the caller calls :meth:`Rig.close_valve`, logs a little longer and reads
:meth:`Rig.valve_state` to record that the valve really closed.

Beyond :class:`Rig`, what a rig *can* do is declared by the small capability
protocols below, each a base class of the rigs that have it and checked with
``isinstance`` by the engine and the runner (never ``hasattr``):

- :class:`Presets`: starts from an equilibrium (a protocol's ``start.equilibrium_pa``);
- :class:`InjectsFaults`: injects the plant faults of a protocol's ``faults`` (a stall is the engine's own);
- :class:`Stoppable`: ends cleanly after the run (a board's STOP, QEMU ended);
- :class:`KeepsAlive`: keeps its link alive while the run's start is held (a live view waiting).

``tests/architecture/test_rig_capabilities.py`` holds every rig class of the package to
the capabilities it declares, and to declaring every one it has.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from artmouth.regulate.settings import ControllerSettings
from artmouth.signals import SignalBlock


@runtime_checkable
class Rig(Protocol):
    """A blowing machine with a regulated mouth pressure."""

    @property
    def control_rate_hz(self) -> float:
        """Rate of the rig's blocks and records (Hz): the control loop's, or for a board that streams decimated
        telemetry (the serial rig) the record's, the board's loop running that many times faster."""

    @property
    def max_pressure_pa(self) -> float:
        """Highest mouth pressure the rig accepts as a target (Pa)."""

    def configure(self, controller: ControllerSettings) -> None:
        """Load controller settings (takes effect at the next block)."""

    def run_block(self, target_pa: np.ndarray, excitation_v: np.ndarray | None = None) -> SignalBlock:
        """Run one block of control periods and return its signals."""

    def finish(self) -> SignalBlock:
        """The trajectory has been sent in full: run what the rig still holds of it (a board's ring of
        setpoints) and return those periods' signals (none on a rig that runs each block as it comes)."""

    def warm_up(self) -> None:
        """Be ready to run (compile, connect, handshake) without moving the valve."""

    def close_valve(self) -> None:
        """Command the fail-safe state (minimum current: valve closed at any supply), latched until configured."""

    def valve_state(self) -> dict:
        """Measured valve state at the last period: ``command_v``, ``current_ma``, ``opening``."""

    def safety_status(self) -> dict | None:
        """The rig's safety trip (``reason``, ``value``, ``t_s``), or None while healthy."""

    def flow_limit_command_v(self) -> float | None:
        """The command ceiling of the flow-limit interlock (V), or None when there is none."""

    def describe(self) -> dict:
        """Parameters of the rig, for the run's metadata."""


@runtime_checkable
class Presets(Protocol):
    """A rig that can start from an equilibrium instead of rest (the simulated plant, and its PIL host side)."""

    def set_pressure(self, pm_pa: float) -> None:
        """Put the plant and the controller at the equilibrium of mouth pressure ``pm_pa`` (Pa)."""


@runtime_checkable
class InjectsFaults(Protocol):
    """A rig whose plant takes injected faults (sensor, supply, valve, leak, noise: ``SimulatedRig.FAULTS``)."""

    def inject(self, kind: str, value: float | None = None) -> None:
        """Start fault ``kind`` (its ``value`` in the fault's unit); a kind the rig has not: ParameterError."""

    def clear(self, kind: str) -> None:
        """End fault ``kind``."""


@runtime_checkable
class Stoppable(Protocol):
    """A rig with a clean stop once the run has ended (a board's STOP; QEMU ended; a port closed)."""

    def stop(self) -> None:
        """Stop cleanly and release the link; never raises."""


@runtime_checkable
class KeepsAlive(Protocol):
    """A rig whose link needs traffic while the run's start is held (no block runs meanwhile)."""

    def keep_alive(self) -> None:
        """Keep the link alive (called at least every 0.1 s while the start is held); never moves the valve."""


#: the capability protocols, for the architecture test and the docs
CAPABILITIES: tuple[type, ...] = (Presets, InjectsFaults, Stoppable, KeepsAlive)
