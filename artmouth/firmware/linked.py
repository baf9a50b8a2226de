"""What the firmware rigs share: a controller on the far side of a link, a simulated rig on the host side.

:class:`LinkedRig` is the base of :class:`~artmouth.firmware.rig.PilRig` (the firmware in QEMU, the
plant simulated on the host) and :class:`~artmouth.firmware.serial_rig.SerialRig` (a board, the plant
real). The host side is a :class:`~artmouth.rig.simulated.SimulatedRig` that checks (resolved) and packs
the settings the firmware gets (and, for PIL, steps the plant). The base holds what both do alike: the
operator's link log, the lost link (recorded once, the valve then in its fail-safe state), the clean
stop (:class:`~artmouth.rig.interface.Stoppable`), the latched close that another thread may ask for
mid-block, the firmware's safety trip, and the firmware's identity. What differs - the transport, how
a block is exchanged, how a close is sent - the subclasses say through the hooks named ``_link_up``,
``_send_stop``, ``_disconnect``, ``_can_close``, ``_close_now``, ``_loss_note`` and ``_after_loss``.

Link faults raise :class:`LinkLost` (exit code 3: the run is aborted, its file finished); a firmware
that is not the one these sources build raises :class:`FirmwareMismatch`.
"""

from __future__ import annotations

import threading
from abc import abstractmethod
from typing import Any, ClassVar, cast

import numpy as np

from artmouth.errors import ArtmouthError
from artmouth.firmware import wire as W
from artmouth.firmware.pil import FirmwareLink
from artmouth.kernels import loop as K
from artmouth.rig.interface import Rig, Stoppable
from artmouth.rig.simulated import SimulatedRig


class LinkLost(ArtmouthError):
    """The link to the firmware failed mid-run; QEMU was stopped and the valve is in its fail-safe state."""

    exit_code = 3  # the run's file says "aborted": the exit code agrees


class FirmwareMismatch(ArtmouthError):
    """The firmware is not the one the host expects (protocol, parameter counts, build id, settings hash)."""


def safety_params(q: np.ndarray, link_timeout: float = 0.0) -> np.ndarray:
    """The firmware's safety parameters from the simulated rig's plant array (kernel ``Q_*``)."""
    return W.pack_safety(
        enabled=q[K.Q_SAFE_ON], p_max_pa=q[K.Q_SAFE_PMAX], rate_max_pa_s=q[K.Q_SAFE_RATE], lead_s=q[K.Q_SAFE_LEAD],
        a_p=q[K.Q_SAFE_A_P], a_r=q[K.Q_SAFE_A_R], a_rs=q[K.Q_SAFE_A_RS], rate_hz=q[K.Q_RATE_HZ],
        stuck_n=q[K.Q_STUCK_N], stuck_v=q[K.Q_STUCK_V], sens_fs_pa=q[K.Q_SENS_FS], sens_lsb_pa=q[K.Q_SENS_LSB],
        noise_expected=q[K.Q_NOISE], safe_cmd_v=q[K.Q_SAFE_CMD], ctrl_umax_v=q[K.Q_CTRL_UMAX],
        dac_lsb_v=q[K.Q_DAC_LSB], dac_range_v=q[K.Q_DAC_RANGE], link_timeout=link_timeout,
        gov_omega_lo=q[K.Q_GOV_OMEGA_LO], gov_omega_hi=q[K.Q_GOV_OMEGA_HI],
        gov_xi_lo=q[K.Q_GOV_XI_LO], gov_xi_hi=q[K.Q_GOV_XI_HI], play_min_v=q[K.Q_PLAY_MIN_V],
        play_max_v=q[K.Q_PLAY_MAX_V], gov_initial_v=q[K.Q_GOV_INITIAL_V])


class LinkedRig(Rig, Stoppable):
    """A rig whose controller is firmware at the far end of a link (see the module docstring).

    ``sim``: the host side (settings; for PIL the plant); ``link_timeout_s``: the firmware's link watchdog
    (0 = off); ``reply_timeout_s``: how long the host waits for a reply (s).
    """

    #: board periods per recorded sample (a board that streams decimated telemetry sets its own)
    decimation: int = 1
    #: the log line of a firmware fault, formatted with its ``name``, board period ``index`` and ``value``
    FAULT_LOG: ClassVar[str] = "firmware fault: {name} at period {index} (value {value:.6g})"

    def __init__(self, sim: SimulatedRig, seed: int, *, link_timeout_s: float, reply_timeout_s: float):
        self._sim = sim
        self.params, self.seed = sim.params, seed
        self.link_timeout_s = float(link_timeout_s)
        self.reply_timeout_s = float(reply_timeout_s)
        self.link: FirmwareLink | None = None
        self.banner: W.Banner | None = None
        self.settings_hash: int | None = None  #: echoed by the firmware for the settings it accepted
        self.log: list[str] = []  #: what happened on the link, for the operator
        self._lock = threading.RLock()
        self._dead: str | None = None  # why the link is gone (None while it lives)
        self._armed = False  # settings accepted for the current configuration
        self._close_pending = False  # a close asked for (maybe from another thread), sent before the next period
        self._closed = False  # the firmware acknowledged CLOSE
        self._fault: dict | None = None
        self._index = 0  # samples exchanged (recorded periods)

    # ------------------------------------------------------------ the link
    def _log(self, message: str) -> None:
        self.log.append(message)

    def _lose(self, reason: str) -> str:
        """The link failed (recorded once, with :meth:`_loss_note`): the valve is in its fail-safe state from now
        on; then :meth:`_after_loss`. Returns why the link is gone (the first reason)."""
        if self._dead is None:
            self._dead = reason
            self._log(f"link lost: {reason}; {self._loss_note()}")
        self._after_loss()
        return self._dead

    def _loss_note(self) -> str:
        """What happens to the valve once the link is lost, for the log."""
        return f"the board's watchdog commands the fail-safe state within {self.link_timeout_s:g} s"

    def _after_loss(self) -> None:
        """What the transport does once the link is lost (nothing: the board's watchdog acts)."""

    def _link_up(self) -> bool:
        """Whether the link lives (a frame can be sent)."""
        return self.link is not None and self._dead is None

    @abstractmethod
    def _send_stop(self) -> None:
        """The STOP frame: fail-safe command, settings dropped."""

    @abstractmethod
    def _disconnect(self) -> None:
        """End the transport (idempotent)."""

    def stop(self) -> None:
        """Clean stop (STOP: fail-safe command, settings dropped) and the transport ended; never raises."""
        with self._lock:
            if self._link_up():
                try:
                    self._send_stop()
                except (ArtmouthError, OSError, EOFError):
                    pass
            self._disconnect()

    # ------------------------------------------------------------ the close
    def _can_close(self) -> bool:
        """Whether a CLOSE can be sent now (else the fail-safe state is the link watchdog's)."""
        return self.link is not None

    @abstractmethod
    def _close_now(self) -> None:
        """Send CLOSE (the link is up); a close that gets no answer loses the link."""

    def close_valve(self) -> None:
        """The firmware's CLOSE (fail-safe command from the next period, latched); never raises.

        From another thread (the engine's watchdog) while a block runs, the close is sent before the next
        period (or block); without a link the fail-safe command is already the one that acts."""
        self._close_pending = True
        if not self._lock.acquire(timeout=0.0 if threading.current_thread() is not threading.main_thread() else 1.0):
            return
        try:
            if self._can_close():
                self._close_now()
            else:
                self._close_pending = False
        finally:
            self._lock.release()

    # ------------------------------------------------------------ the firmware's trip
    def _record_fault(self, code: int, period: int) -> None:
        """The firmware reported fault ``code`` at about board period ``period``: its exact period and value
        are read from the firmware's state (when the link still answers), then kept and logged."""
        value, index = float("nan"), period
        try:
            s = cast(FirmwareLink, self.link).get_state()  # a fault came over the link
            value, index = float(s["safety"][7]), int(s["fault_index"])
        except (ArtmouthError, OSError, EOFError) as e:
            self._log(f"fault {code}: state not read ({e})")
        name = W.FAULT_NAMES[code] if 0 <= code < len(W.FAULT_NAMES) else f"fault {code}"
        self._fault = {"code": code, "reason": name, "t_s": index / self.board_rate_hz, "value": value}
        self._log(self.FAULT_LOG.format(name=name, index=index, value=value))

    def safety_status(self) -> dict | None:
        return self._fault

    @property
    def fault(self) -> dict | None:
        """The firmware's safety trip (``code``, ``reason``, ``t_s``, ``value``), or None."""
        return self._fault

    # ------------------------------------------------------------ rates and settings
    @property
    def board_rate_hz(self) -> float:
        """The firmware's control rate (Hz)."""
        return self._sim.control_rate_hz

    @property
    def control_rate_hz(self) -> float:
        """The rate of this rig's blocks and records: the board's periods / :attr:`decimation` (Hz)."""
        return self._sim.control_rate_hz / self.decimation

    @property
    def max_pressure_pa(self) -> float:
        return self._sim.max_pressure_pa

    @property
    def controller(self):
        """The controller settings as the host resolved them (what the firmware gets)."""
        return self._sim.controller

    # ------------------------------------------------------------ description
    @abstractmethod
    def _transport_identity(self) -> dict[str, Any]:
        """The transport's part of :meth:`firmware_identity`."""

    def firmware_identity(self) -> dict:
        """The transport, then the firmware's banner (board, version, build id, protocol) and the settings'
        hash, once known."""
        d = self._transport_identity()
        if self.banner is not None:
            b = self.banner
            d.update(board=b.board, version=".".join(map(str, b.firmware_version)), build_id=b.build_id,
                     protocol_version=b.protocol_version)
        if self.settings_hash is not None:
            d["settings_hash"] = f"0x{self.settings_hash:08x}"
        return d
