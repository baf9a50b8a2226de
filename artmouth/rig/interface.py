"""The interface every rig implements, simulated or hardware.

A rig runs the controller in its own real-time loop (the simulated rig in a
compiled kernel, a hardware rig on its real-time target) and exchanges blocks
with Python: a block of pressure targets (and an optional additive command
excitation) in, a :class:`~artmouth.signals.SignalBlock` out. Whatever ends a
run, the caller calls :meth:`Rig.close_valve`, logs a little longer and reads
:meth:`Rig.valve_state` to record that the valve really closed.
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
