"""The firmware in QEMU as a :class:`~artmouth.rig.interface.Rig`: processor-in-the-loop (``--target pil``).

The controller and the safety layer are the Cortex-M7 firmware's (``firmware/``), running
unchanged in ``qemu-system-arm -M mps2-an500``; the plant is the simulated rig's, stepped on
the host around each exchange (:mod:`artmouth.kernels.pil_plant`: the reading of the period,
then the plant on the firmware's DAC command). One EXCHANGE frame per control period,
lockstep. With the same parameters and seed a PIL run reproduces the simulated rig's run
sample for sample (``artmouth firmware verify``).

Link faults (a corrupted or undecodable frame, an error frame, no reply within the timeout,
the firmware restarting, QEMU exiting) raise :class:`LinkLost` from :meth:`PilRig.run_block`
after QEMU is killed: the engine turns it into an aborted run, its clean-up then drives the
host plant with the fail-safe command (what the firmware's link watchdog does on a board)
and records the valve's measured state. The firmware's own link watchdog (no frame for
``link_timeout_s``) reports the fault "link lost" like any trip; over semihosting the firmware's
SysTick stands still while it waits for the host, so the host applies that rule itself (a gap
longer than the link timeout between two frames: :class:`LinkLost`). :meth:`PilRig.close_valve`
never raises: the clean-up must run whole.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.firmware import build as fwbuild
from artmouth.firmware import wire as W
from artmouth.firmware.board_output import read_double, symbol_address
from artmouth.firmware.linked import FirmwareMismatch, LinkedRig, LinkLost, safety_params
from artmouth.firmware.linkfaults import qmp_args
from artmouth.firmware.pil import FirmwareError, FirmwareLink
from artmouth.kernels import loop as K
from artmouth.kernels import pil_plant as PK
from artmouth.plant.parameters import RigParameters
from artmouth.rig.interface import InjectsFaults, Presets
from artmouth.rig.simulated import _ROWS, SimulatedRig
from artmouth.signals import SignalBlock

if TYPE_CHECKING:
    from artmouth.firmware.qemu import QemuSemihosting, QemuUart

#: transports: name -> (make target of the ELF, board name in its banner)
TRANSPORTS = {"semihosting": ("pil-sh", "mps2-an500-sh"), "uart": ("pil", "mps2-an500")}


class PilRig(LinkedRig, Presets, InjectsFaults):
    """The firmware (QEMU) regulating the simulated plant (host), one frame per control period.

    >>> rig = PilRig(RigParameters(), seed=1)
    >>> rig.connect()                       # QEMU, banner, HELLO (identity, versions, build id)
    >>> rig.configure(resolve_settings(controller_preset("adaptive"), RigParameters())); rig.warm_up()
    >>> block = rig.run_block(np.full(2500, 500.0))

    transport: ``semihosting`` (two FIFOs, ~10^4 periods/s) or ``uart`` (UART0 on stdio, ~10^3
    periods/s, the one whose SysTick link watchdog sees a stalled host). ``link_timeout_s``: the
    firmware's watchdog (0 = off); ``reply_timeout_s``: how long the host waits for a reply.
    ``wrap_transport``: a callable wrapping the byte transport (fault injection in tests).
    """

    kind = "pil"

    def __init__(self, params: RigParameters | None = None, seed: int = 0, instrument=None, *,
                 transport: str = "semihosting", elf: str | Path | None = None, link_timeout_s: float = 2.0,
                 reply_timeout_s: float = 5.0, cpu: int | None = None, wrap_transport=None, qemu_args=(),
                 model=None, declared: RigParameters | None = None):
        if transport not in TRANSPORTS:
            raise ParameterError("transport", transport, "one of " + ", ".join(TRANSPORTS))
        super().__init__(SimulatedRig(params, seed=seed, instrument=instrument, model=model, declared=declared), seed,
                         link_timeout_s=link_timeout_s, reply_timeout_s=reply_timeout_s)
        self.instrument = instrument
        self.transport_name = transport
        self._elf = Path(elf) if elf is not None else None
        self._cpu, self._wrap, self._qemu_args = cpu, wrap_transport, tuple(qemu_args)
        self._qmp_path: str | None = None  # QEMU's monitor socket: the board's DAC register, read without the link
        self._qmp_dir: str | None = None
        self._dac_address: int | None = None
        self._board: dict | None = None  # the board's own output, observed at the end (or when QEMU had to stop)
        self._qemu: QemuSemihosting | QemuUart | None = None
        self._fault_code = 0
        self._last_command_v = self.params.fail_safe_command_v
        self._last_current_ma = self.params.fail_safe_current_ma
        self._meter_rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
        self._last_frame_t = time.monotonic()
        self._exchanges = 0
        # periods of a block the link failed in, logged with the next block
        self._partial: tuple[np.ndarray, np.ndarray] | None = None
        self._safe_cmd = float(K._quantise(self._sim._q[K.Q_SAFE_CMD], self._sim._q[K.Q_DAC_LSB],
                                           self._sim._q[K.Q_DAC_RANGE]))

    # ------------------------------------------------------------ the link
    def connect(self) -> W.Banner:
        """Start QEMU and shake hands: banner, HELLO, protocol version, parameter counts, build id."""
        if self.link is not None:
            # set by hello(); still None only if an earlier connect() failed after the link was made
            return cast(W.Banner, self.banner)
        target, board = TRANSPORTS[self.transport_name]
        from artmouth.firmware import qemu

        elf = self._elf or cast(Path, fwbuild.build(target))  # "pil" and "pil-sh" build an ELF
        make = qemu.QemuSemihosting if self.transport_name == "semihosting" else qemu.QemuUart
        self._dac_address = symbol_address(elf)
        args = self._qemu_args
        if "-qmp" in args:  # the caller's monitor (a reset test): the same socket
            self._qmp_path = args[args.index("-qmp") + 1].split(",")[0].removeprefix("unix:")
        elif self.transport_name == "uart":  # (over semihosting the monitor cannot answer: _observe_board)
            self._qmp_dir = tempfile.mkdtemp(prefix="artmouth-qmp-")
            self._qmp_path = os.path.join(self._qmp_dir, "qmp")
            args = (*args, *qmp_args(self._qmp_path))
        self._qemu = make(elf, cpu=self._cpu, extra_args=args)
        try:
            t = self._qemu if self._wrap is None else self._wrap(self._qemu)
            self.link = FirmwareLink(t, timeout_s=self.reply_timeout_s)
            self.link.wait_banner(timeout_s=max(self.reply_timeout_s, 10.0))
            try:
                self.banner = self.link.hello()
            except FirmwareError as exc:
                if exc.code == W.E_VERSION or "speaks protocol" in str(exc) or "parameters, the host" in str(exc):
                    raise FirmwareMismatch(f"the firmware in {elf} does not match this host: {exc}") from None
                raise FirmwareError(f"the firmware in {elf} did not answer the handshake: {exc}", exc.code) from None
            if self._elf is None:
                expected = fwbuild.build_id()
                if self.banner.build_id != expected:
                    raise FirmwareMismatch(f"the firmware's build id {self.banner.build_id} is not the sources' "
                                           f"{expected}: rebuild it (artmouth firmware build)")
            self._log(f"connected: {self.banner.board} firmware {'.'.join(map(str, self.banner.firmware_version))} "
                      f"build {self.banner.build_id}, protocol {self.banner.protocol_version}")
        except BaseException:
            self._kill()
            raise
        return self.banner

    def _kill(self) -> None:
        if self._qemu is not None and self._board is None:  # the board's output, seen before QEMU goes
            self._board = self._observe_board(wait_s=0.0)
        q, self._qemu = self._qemu, None
        if q is not None:
            q.close()
        if self._qmp_dir is not None:
            shutil.rmtree(self._qmp_dir, ignore_errors=True)
            self._qmp_dir = None

    def _observe_board(self, wait_s: float) -> dict:
        """The board's own output, its emulated DAC register read through QEMU's monitor: whether it is the
        fail-safe command, waiting up to ``wait_s`` for the board's own watchdog to get there."""
        if self.transport_name == "semihosting":  # the vCPU waits in SYS_READ holding QEMU's lock: no monitor
            return {"observed": None, "dac_v": None, "note": "not observable over semihosting (the firmware waits "
                    "in a blocking read that holds QEMU's monitor; over UART0 it is read)"}
        if self._qemu is None or self._qmp_path is None or self._dac_address is None:
            return {"observed": False, "dac_v": None, "note": "fail-safe not observed: QEMU is not running"}
        deadline = time.monotonic() + wait_s
        while True:
            try:
                v = read_double(self._qmp_path, self._dac_address)
            except (OSError, ValueError) as e:
                return {"observed": False, "dac_v": None, "note": f"fail-safe not observed: QEMU's monitor: {e}"}
            if v == self._safe_cmd:
                return {"observed": True, "dac_v": v, "note": f"the board's DAC register reads {v:g} V, its "
                        "fail-safe command (QEMU's monitor)"}
            if time.monotonic() >= deadline:
                why = ("the firmware is blocked in a semihosting read: its watchdog cannot run"
                       if self.transport_name == "semihosting" and self._dead is not None else
                       f"not there {wait_s:g} s after the end")
                return {"observed": False, "dac_v": v, "note": f"fail-safe not observed: the board's DAC register "
                        f"reads {v:g} V ({why})"}
            time.sleep(0.02)

    def _loss_note(self) -> str:
        return ("QEMU stopped" if self.transport_name == "semihosting" else "the board's watchdog takes over") + \
            ", valve in its fail-safe state"

    def _after_loss(self) -> None:
        """Over UART0 QEMU runs on until the end, so that the board's own watchdog can be seen to command its
        fail-safe state (its DAC register, :meth:`valve_state`); over semihosting the firmware waits in a
        blocking read: QEMU is stopped now."""
        if self.transport_name == "semihosting":
            self._kill()

    def _send_settings(self) -> None:
        sim = self._sim
        timeout = round(self.link_timeout_s * self.control_rate_hz) if self.link_timeout_s > 0 else 0
        sp = safety_params(sim._q, link_timeout=float(timeout))
        link = cast(FirmwareLink, self.link)  # called once connected
        try:
            self.settings_hash = link.configure(sim._cp, sp)
            link.set_law_state(sim._cs)
        except FirmwareError as exc:
            if exc.code in (W.E_SETTINGS_HASH, W.E_SETTINGS_INVALID):
                raise FirmwareMismatch(str(exc)) from None
            raise
        self._armed = True
        self._closed = False
        self._fault, self._fault_code = None, 0
        self._last_frame_t = time.monotonic()
        self._exchanges = 0  # since these settings

    def _link_up(self) -> bool:
        return self.link is not None and self._dead is None and self._qemu is not None

    def _send_stop(self) -> None:
        """STOP: the firmware exits (QEMU ends with it)."""
        cast(FirmwareLink, self.link).stop()

    def _disconnect(self) -> None:
        self._kill()

    def __del__(self):
        try:
            self._kill()
        except Exception:  # noqa: BLE001
            pass

    # ------------------------------------------------------------ Rig
    def configure(self, controller) -> None:
        """Load resolved controller settings (the host checks and packs them); the firmware gets them at
        warm-up (or now, if connected), with their hash checked. New settings re-arm a tripped or closed
        firmware."""
        with self._lock:
            self._sim.configure(controller)
            self._armed = False
            self._close_pending = False
            if self.link is not None and self._dead is None and self._index > 0:
                self._send_settings()

    def set_pressure(self, pm_pa: float) -> None:
        """Start from an equilibrium at Pm: the host plant, and the controller state sent to the firmware."""
        self._sim.set_pressure(pm_pa)
        self._armed = False

    def warm_up(self) -> None:
        """Compile the plant kernel, start QEMU, shake hands, send the settings and check their hash."""
        q, x = self._sim._q.copy(), self._sim._x.copy()
        rng = self._sim._rng.copy()
        PK.sense(q, x, rng)
        PK.actuate(q, x, rng, self._safe_cmd, np.zeros((K.N_OUT, 1)), 0, self._sim._ip, self._sim._ist.copy(),
                   self._sim._irng.copy(), np.zeros(64), 0)
        with self._lock:
            if self._dead is not None:
                raise LinkLost(f"the link to the firmware is gone: {self._dead}")
            self.connect()
            if not self._armed:
                try:
                    self._send_settings()
                except BaseException:
                    self._kill()
                    raise

    def run_block(self, target_pa: np.ndarray, excitation_v: np.ndarray | None = None) -> SignalBlock:
        target = np.ascontiguousarray(target_pa, dtype=np.float64)
        n = target.shape[0]
        exc = np.zeros(n) if excitation_v is None else np.ascontiguousarray(excitation_v, dtype=np.float64)
        if exc.shape != target.shape:
            raise ValueError("excitation_v must have the shape of target_pa")
        sim = self._sim
        q, x, rng, ip, ist, irng = sim._q, sim._x, sim._rng, sim._ip, sim._ist, sim._irng
        m_ac = sim._acoustic_per_control
        out = np.empty((K.N_OUT, n))
        acoustic = np.empty(n * m_ac)
        a_idx = 0
        with self._lock:
            if n and self._dead is None and (self.link is None or not self._armed):
                raise ArtmouthError("the PIL rig is not ready: call warm_up() first")
            # link, send and recv are used only while self._dead is None: the link is then set (checked above)
            link = cast(FirmwareLink, self.link)
            enc = W.encode_exchange
            send = cast("Callable[[int, bytes], int]", link.send if link else None)
            recv = cast("Callable[[int, int], bytes]", link.receive if link else None)
            first_fault = -1
            timeout = self.link_timeout_s
            host_watchdog = timeout > 0 and self.transport_name == "semihosting"
            for k in range(n):
                m = PK.sense(q, x, rng)
                if self._dead is None:
                    if self._close_pending:
                        self._close_now()
                    gap = time.monotonic() - self._last_frame_t
                    rearm = timeout > 0 and gap > 0.5 * timeout and self._exchanges == 0
                    try:
                        if rearm:  # start-up took long (subscribers, compilation) and no period has run yet
                            self._log(f"{gap:.2f} s between the settings and the first period: settings sent again")
                            was_closed = self._closed
                            self._send_settings()
                            if was_closed:  # new settings re-arm: a close asked for meanwhile stays
                                cast(FirmwareLink, self.link).close_valve()
                                self._closed = True
                        t0 = time.perf_counter()
                        seq = send(W.EXCHANGE, enc(target[k], m, exc[k], x[K.X_CMD_CEIL]))
                        r = W.decode_exchange_reply(recv(W.EXCHANGE_REPLY, seq))
                        dt = time.perf_counter() - t0
                    except (ArtmouthError, OSError, EOFError, ValueError) as e:
                        reason = self._lose(f"{type(e).__name__}: {e} (period {self._index + k})")
                        self._stash(k, m, target[k], out, acoustic, a_idx)
                        raise LinkLost(f"link to the firmware lost at t = "
                                       f"{(self._index + k) / self.control_rate_hz:.5f}"
                                       f" s: {reason}; QEMU stopped, valve commanded to its fail-safe state") from None
                    now = time.monotonic()
                    if host_watchdog and not rearm and now - self._last_frame_t > timeout:
                        # over semihosting the firmware's SysTick stands still while it waits for the host, so
                        # its link watchdog cannot see a stalled host: the host applies the same rule
                        reason = self._lose(f"{now - self._last_frame_t:.2f} s without a frame > link timeout "
                                            f"{timeout:g} s (host-side link watchdog, semihosting) "
                                            f"(period {self._index + k})")
                        self._stash(k, m, target[k], out, acoustic, a_idx)
                        raise LinkLost(f"link to the firmware lost at t = "
                                       f"{(self._index + k) / self.control_rate_hz:.5f}"
                                       f" s: {reason}; QEMU stopped, valve commanded to its fail-safe state")
                    self._last_frame_t = now
                    self._exchanges += 1
                    st = link.stats
                    st.round_trips += 1
                    st.round_trip_s += dt
                    if dt > st.worst_latency_s:
                        st.worst_latency_s = dt
                    command, k_hat, ki = r.command_v, r.k_hat, r.ki
                    if r.fault and first_fault < 0 and self._fault is None:
                        first_fault, self._fault_code = k, r.fault
                else:  # no firmware: the fail-safe command (its watchdog's, on a board)
                    command, k_hat, ki = self._safe_cmd, np.nan, np.nan
                a_idx = PK.actuate(q, x, rng, command, out, k, ip, ist, irng, acoustic, a_idx)
                out[K.OUT_TARGET, k] = target[k]
                out[K.OUT_MEASURED, k] = m
                out[K.OUT_KHAT, k] = k_hat
                out[K.OUT_KI, k] = ki
            if first_fault >= 0:
                self._record_fault(self._fault_code, self._index + first_fault)
        if self._partial is not None:  # the periods run before the link failed: logged with this block
            p_out, p_ac = self._partial
            self._partial = None
            out, acoustic = np.concatenate([p_out, out], axis=1), np.concatenate([p_ac, acoustic])
            n = out.shape[1]
        block = SignalBlock(self._index, self.control_rate_hz, {name: out[row] for name, row in _ROWS.items()},
                            acoustic_start_index=self._index * m_ac, acoustic_rate_hz=self.control_rate_hz * m_ac,
                            acoustic={"p_acoustic_pa": acoustic} if m_ac else {})
        se = self.params.sensor
        if se.flow_meter_noise_m3s > 0.0:  # the simulated rig's meter noise, drawn the same way
            block.control["flow_m3s"] += se.flow_meter_noise_m3s * self._meter_rng.standard_normal(n)
        if se.position_noise > 0.0:
            block.control["opening"] += se.position_noise * self._meter_rng.standard_normal(n)
        self._index += n
        if n:
            self._last_command_v = out[K.OUT_COMMAND, n - 1]
            self._last_current_ma = out[K.OUT_CURRENT, n - 1]
        return block

    def _stash(self, k: int, m: float, target_k: float, out, acoustic, a_idx: int) -> None:
        """The link failed in period ``k`` of a block: the plant gets the fail-safe command from that period on,
        and periods 0..k are kept for the next block (the engine's closing log), which starts where this one
        did: the file keeps every period, none twice."""
        sim = self._sim
        a_idx = PK.actuate(sim._q, sim._x, sim._rng, self._safe_cmd, out, k, sim._ip, sim._ist, sim._irng,
                           acoustic, a_idx)
        out[K.OUT_TARGET, k], out[K.OUT_MEASURED, k] = target_k, m
        out[K.OUT_KHAT, k] = out[K.OUT_KI, k] = np.nan
        self._partial = (out[:, :k + 1].copy(), acoustic[:a_idx].copy())

    def _close_now(self) -> None:
        self._close_pending = False
        try:
            cast(FirmwareLink, self.link).close_valve()  # called only while the link lives
            self._closed = True
            self._last_frame_t = time.monotonic()
        except (ArtmouthError, OSError, EOFError) as e:
            self._lose(f"no answer to CLOSE: {e}")

    def finish(self) -> SignalBlock:
        """Nothing held back: lockstep, each period is exchanged as it comes (an empty block)."""
        return self.run_block(np.zeros(0))

    def _can_close(self) -> bool:
        return self._dead is None and self.link is not None and self._qemu is not None

    def valve_state(self) -> dict:
        """Measured at the host plant; with the link's statistics, the firmware's identity and the board's own
        output, its DAC register read through QEMU's monitor (they end up in the run's ``fail_safe`` event).
        After a link loss the board's watchdog is waited for (``link_timeout_s`` and a margin)."""
        with self._lock:
            if self._board is None:
                self._board = self._observe_board(wait_s=self.link_timeout_s + 0.5 if self._dead else 0.5)
                if self._dead is not None:  # the board has been seen (or not): QEMU's part is over
                    self._kill()
        return {"command_v": float(self._last_command_v), "current_ma": float(self._last_current_ma),
                "opening": float(self._sim._x[K.X_OPENING]), "link": self.link_statistics(),
                "firmware": self.firmware_identity(), "board": dict(self._board)}

    def flow_limit_command_v(self) -> float | None:
        return self._sim.flow_limit_command_v()

    FAULTS = SimulatedRig.FAULTS  #: all on the host plant side

    def inject(self, kind: str, value: float | None = None) -> None:
        """Start a fault of the simulated plant (sensor, supply, valve, leak, noise) on the host side."""
        self._sim.inject(kind, value)

    def clear(self, kind: str) -> None:
        self._sim.clear(kind)

    @property
    def true_pressure_pa(self) -> float:
        return self._sim.true_pressure_pa

    # ------------------------------------------------------------ description
    def _transport_identity(self) -> dict:
        target, board = TRANSPORTS[self.transport_name]
        return {"transport": self.transport_name, "machine": "qemu-system-arm -M mps2-an500", "make_target": target}

    def link_statistics(self) -> dict:
        d = self.link.stats.to_dict() if self.link is not None else {}
        d.update(periods=self._index, link_lost=self._dead, link_timeout_s=self.link_timeout_s,
                 reply_timeout_s=self.reply_timeout_s)
        return d

    def describe(self) -> dict:
        d = {"kind": "pil", "seed": self.seed, "parameters": self.params.to_dict(),
             "controller_model": self._sim.model.describe(),
             "firmware": self.firmware_identity(), "link": self.link_statistics()}
        if self.instrument is not None:
            d["instrument"] = self.instrument.metadata()
        return d


def make_pil_rig(plan, seed: int, target: str = "pil", instrument=None) -> PilRig:
    """The PIL rig of a plan (``artmouth.rig.factory.make_rig(plan, seed, "pil" | "pil:uart")``), connected:
    QEMU runs and the firmware is identified before the run's metadata is written."""
    rig = PilRig(plan.rig, seed=seed, instrument=instrument,
                 transport="uart" if target == "pil:uart" else "semihosting", model=plan.model,
                 declared=plan.nominal_rig)
    rig.connect()
    return rig
