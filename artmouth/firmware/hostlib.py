"""ctypes binding of ``libartmouth_fw.so``: the firmware's own C sources built for the host.

:class:`HostLaw` runs ``am_law_step`` (the port of ``controller_step``) on the arrays
``pack_controller`` produces; :class:`HostControl` runs the whole firmware period (safety
layer, controller or fail-safe, flow-limit ceiling, DAC); :class:`HostApp` feeds bytes to the
firmware's protocol engine. No build dependency beyond gcc and make.
"""

from __future__ import annotations

import ctypes as C
from functools import cache
from pathlib import Path
from typing import cast

import numpy as np

from artmouth.firmware import build as _build

N_LAW, N_STATE, N_SAFETY = 33, 11, 25
_D = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_U = np.ctypeslib.ndpointer(dtype=np.uint32, flags="C_CONTIGUOUS")
_B = C.c_char_p


@cache
def load(path: str | None = None) -> C.CDLL:
    """Build (if needed) and load the host library."""
    lib_path = Path(path) if path else _build.build("host-lib")
    lib = C.CDLL(str(lib_path))
    sig = {
        "am_host_abi_version": (C.c_int, []),
        "am_host_build_id": (C.c_char_p, []),
        "am_host_law_init": (None, [_D, _D]),
        "am_host_law_step": (C.c_double, [_D, _D, C.c_double, C.c_double, C.c_double]),
        "am_host_law_run": (None, [_D, _D, C.c_long, _D, _D, _D, _D, C.c_void_p]),
        "am_host_quantise": (C.c_double, [C.c_double, C.c_double, C.c_double]),
        "am_host_control_size": (C.c_long, []),
        "am_host_control_configure": (C.c_int, [C.c_void_p, _D, _D]),
        "am_host_control_set_law_state": (None, [C.c_void_p, _D]),
        "am_host_control_get_state": (None, [C.c_void_p, _D, _D, _U]),
        "am_host_control_close": (None, [C.c_void_p]),
        "am_host_control_link_elapsed": (None, [C.c_void_p, C.c_uint]),
        "am_host_control_link_ok": (None, [C.c_void_p]),
        "am_host_control_run": (None, [C.c_void_p, C.c_long, _D, _D, _D, _D, _D, _D, _D, _U, _U]),
        "am_host_crc16": (C.c_uint, [_B, C.c_long]),
        "am_host_crc32": (C.c_uint, [_B, C.c_long]),
        "am_host_frame_encode": (C.c_long, [C.c_uint, C.c_uint, _B, C.c_long, C.c_char_p, C.c_long]),
        "am_host_frame_decode": (C.c_int, [_B, C.c_long, C.POINTER(C.c_uint), C.POINTER(C.c_uint),
                                           C.c_char_p, C.POINTER(C.c_long)]),
        "am_host_app_init": (C.c_long, [C.c_int, C.c_char_p, C.c_long]),
        "am_host_app_feed": (C.c_long, [_B, C.c_long, C.c_char_p, C.c_long]),
        "am_host_app_tick": (C.c_long, [C.c_uint, C.c_char_p, C.c_long]),
        "am_host_app_period": (C.c_double, [C.c_double]),
        "am_host_app_poll": (C.c_long, [C.c_char_p, C.c_long]),
        "am_host_app_periods": (None, [C.c_long, _D, _D]),
        "am_host_app_stream_info": (None, [_U]),
    }
    for name, (res, args) in sig.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = res, args
    if lib.am_host_abi_version() != 1:
        raise RuntimeError("libartmouth_fw.so: unexpected ABI version")
    return lib


def _arr(x, n=None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if n is not None and a.shape != (n,):
        raise ValueError(f"expected {n} float64 values, got shape {a.shape}")
    return a


class HostLaw:
    """The C control law on a parameter array from ``pack_controller``."""

    def __init__(self, params: np.ndarray, state: np.ndarray | None = None):
        self.lib = load()
        self.params = _arr(params, N_LAW).copy()
        if state is None:
            self.state = np.zeros(N_STATE)
            self.lib.am_host_law_init(self.params, self.state)
        else:
            self.state = _arr(state, N_STATE).copy()

    def step(self, target_pa: float, measured_pa: float, excitation_v: float = 0.0) -> float:
        return self.lib.am_host_law_step(self.params, self.state, target_pa, measured_pa, excitation_v)

    def run(self, target_pa, measured_pa, excitation_v=None, record_state: bool = False):
        """Commands (V, before the DAC) for n periods; with record_state also the state after each."""
        t, m = _arr(target_pa), _arr(measured_pa)
        e = np.zeros_like(t) if excitation_v is None else _arr(excitation_v)
        n = t.shape[0]
        if m.shape != (n,) or e.shape != (n,):
            raise ValueError("inputs must have the same length")
        u = np.empty(n)
        states = np.empty((n, N_STATE)) if record_state else None
        self.lib.am_host_law_run(self.params, self.state, n, t, m, e, u,
                                 cast(np.ndarray, states).ctypes.data if record_state else None)
        return (u, states) if record_state else u


def quantise(x: float, lsb: float, full_scale: float) -> float:
    return load().am_host_quantise(x, lsb, full_scale)


class HostControl:
    """The whole firmware period (safety, controller or fail-safe, ceiling, DAC) on the host."""

    def __init__(self, law_params: np.ndarray, safety_params: np.ndarray):
        self.lib = load()
        self._buf = C.create_string_buffer(self.lib.am_host_control_size())
        if not self.lib.am_host_control_configure(self._buf, _arr(law_params, N_LAW), _arr(safety_params, N_SAFETY)):
            raise ValueError("the firmware refused these settings (not finite, or out of range)")

    def set_law_state(self, state: np.ndarray) -> None:
        self.lib.am_host_control_set_law_state(self._buf, _arr(state, N_STATE))

    def state(self) -> dict:
        law, sd, ints = np.zeros(N_STATE), np.zeros(8), np.zeros(6, dtype=np.uint32)
        self.lib.am_host_control_get_state(self._buf, law, sd, ints)
        return {"law": law, "safety": sd, "fault": int(ints[0]), "closed": int(ints[1]), "index": int(ints[2]),
                "fault_index": int(ints[3]), "since_frame": int(ints[4]), "clamped": int(ints[5])}

    def close(self) -> None:
        self.lib.am_host_control_close(self._buf)

    def link_elapsed(self, periods: int) -> None:
        self.lib.am_host_control_link_elapsed(self._buf, periods)

    def link_ok(self) -> None:
        self.lib.am_host_control_link_ok(self._buf)

    def run(self, target_pa, measured_pa, excitation_v=None, ceiling_v=None) -> dict:
        t, m = _arr(target_pa), _arr(measured_pa)
        n = t.shape[0]
        e = np.zeros(n) if excitation_v is None else _arr(excitation_v)
        c = np.full(n, 10.0) if ceiling_v is None else np.broadcast_to(_arr(ceiling_v), (n,)).copy()
        out: dict[str, np.ndarray] = {k: np.empty(n) for k in ("command_v", "k_hat", "ki")}
        fault, status = np.empty(n, dtype=np.uint32), np.empty(n, dtype=np.uint32)
        self.lib.am_host_control_run(self._buf, n, t, m, e, c, out["command_v"], out["k_hat"], out["ki"],
                                     fault, status)
        out["fault"], out["status"] = fault, status
        return out


class HostApp:
    """The firmware's protocol engine on the host (one instance per process): bytes in, bytes out."""

    def __init__(self, lockstep: bool = True, path: str | None = None):
        self.lib = load(path)  # path: another build of the library (e.g. a mismatching firmware)
        self._out = C.create_string_buffer(1 << 16)
        n = self.lib.am_host_app_init(1 if lockstep else 0, self._out, len(self._out))
        self.boot = self._out.raw[:n]  #: the banner the firmware sent at boot

    def feed(self, data: bytes) -> bytes:
        n = self.lib.am_host_app_feed(data, len(data), self._out, len(self._out))
        return self._out.raw[:n]

    def tick(self, periods: int) -> bytes:
        n = self.lib.am_host_app_tick(periods, self._out, len(self._out))
        return self._out.raw[:n]

    def period(self, measured_pa: float) -> float:
        """Board mode: one timer period with this ADC reading; the DAC command (V)."""
        return self.lib.am_host_app_period(measured_pa)

    def periods(self, measured_pa) -> np.ndarray:
        """Board mode: one timer period per reading, in C (no call per period); the DAC commands (V)."""
        m = _arr(measured_pa)
        out = np.empty_like(m)
        self.lib.am_host_app_periods(m.shape[0], m, out)
        return out

    def poll(self) -> bytes:
        """Board mode, main loop: the TELEMETRY frame of a full block, if one waits."""
        n = self.lib.am_host_app_poll(self._out, len(self._out))
        return self._out.raw[:n]

    def stream_info(self) -> dict:
        """Board streaming counters (state 0 off / 1 armed / 2 running, decimation, head, underruns, starved
        periods, telemetry blocks dropped) and the safety layer's fault and close latch."""
        v = np.zeros(8, dtype=np.uint32)
        self.lib.am_host_app_stream_info(v)
        keys = ("state", "decimation", "head", "underruns", "starved", "tm_dropped", "fault", "closed")
        return {k: int(x) for k, x in zip(keys, v, strict=False)}


def c_frame_encode(ftype: int, seq: int, payload: bytes) -> bytes:
    lib = load()
    out = C.create_string_buffer(1024)
    n = lib.am_host_frame_encode(ftype, seq, payload, len(payload), out, len(out))
    if n <= 0:
        raise ValueError("frame too long")
    return out.raw[:n]


def c_frame_decode(block: bytes) -> tuple[int, int, int, bytes]:
    """(error code, type, seq, payload) from the C decoder (block without its delimiter)."""
    lib = load()
    t, s, n = C.c_uint(), C.c_uint(), C.c_long()
    out = C.create_string_buffer(512)
    rc = lib.am_host_frame_decode(block, len(block), C.byref(t), C.byref(s), out, C.byref(n))
    return rc, t.value, s.value, out.raw[:n.value] if rc == 0 else b""
