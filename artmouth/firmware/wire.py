"""Wire protocol codec, the Python twin of ``firmware/src/protocol.c`` (``docs/wire-protocol.md``).

The constants, payload lengths and ``struct`` formats between ``# <wire>`` and ``# </wire>`` are
generated from :mod:`artmouth.firmware.wire_spec` (``python -m artmouth.firmware.wire_gen``), as are
the firmware's ``wire_gen.h``, ``slots_gen.h`` and codecs and the tables of the docs: edit the declaration.

A frame on the wire is ``COBS(raw) + b"\\x00"`` where ``raw = type u8 | seq u32 | payload |
crc16 u16`` (little-endian; CRC-16/CCITT-FALSE over type, seq and payload). The firmware's
replies set bit 7 of the request type and echo its sequence number.
"""

from __future__ import annotations

import binascii
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from artmouth.errors import ArtmouthError

# <wire> generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen
#: 2: board streaming (STREAM, TARGETS, TELEMETRY); 3: law state of 11 values (S_K_HOLD); 4: 25 safety parameters
#: (the armature governor of the flow-limit interlock)
PROTOCOL_VERSION = 4
HEADER_LEN = 5
CRC_LEN = 2
PAYLOAD_MAX = 480
RAW_MAX = HEADER_LEN + PAYLOAD_MAX + CRC_LEN
WIRE_MAX = RAW_MAX + RAW_MAX // 254 + 2

# frame types
HELLO = 0x01  #: host: BANNER, or ERROR `VERSION`
BANNER = 0x81  #: fw: sent once at boot (seq 0) and in reply to HELLO
SETTINGS = 0x02  #: host: SETTINGS_ACK
SETTINGS_ACK = 0x82  #: fw
SET_STATE = 0x03  #: host: STATE_SET_ACK, ERROR `NOT_CONFIGURED`
STATE_SET_ACK = 0x83  #: fw
GET_STATE = 0x04  #: host: STATE
STATE = 0x84  #: fw
EXCHANGE = 0x10  #: host: EXCHANGE_REPLY, ERROR `NOT_CONFIGURED`
EXCHANGE_REPLY = 0x90  #: fw
STREAM = 0x12  #: host: STREAM_ACK, ERROR `NOT_CONFIGURED` / `STREAM` (board mode)
STREAM_ACK = 0x92  #: fw
TARGETS = 0x11  #: host: TARGETS_ACK, ERROR `STREAM` (no stream) / `LENGTH`
TARGETS_ACK = 0x91  #: fw
TELEMETRY = 0xC0  #: fw: unsolicited, seq 0
HEARTBEAT = 0x20  #: host: HEARTBEAT_ACK
HEARTBEAT_ACK = 0xA0  #: fw
CLOSE = 0x30  #: host: CLOSE_ACK; latches the fail-safe state
CLOSE_ACK = 0xB0  #: fw
STOP = 0x31  #: host: STOP_ACK; clean stop
STOP_ACK = 0xB1  #: fw
ERROR = 0xFF  #: fw
REPLY_BIT = 0x80
TYPE_NAMES = {
    HELLO: "hello",
    BANNER: "banner",
    SETTINGS: "settings",
    SETTINGS_ACK: "settings_ack",
    SET_STATE: "set_state",
    STATE_SET_ACK: "state_set_ack",
    GET_STATE: "get_state",
    STATE: "state",
    EXCHANGE: "exchange",
    EXCHANGE_REPLY: "exchange_reply",
    STREAM: "stream",
    STREAM_ACK: "stream_ack",
    TARGETS: "targets",
    TARGETS_ACK: "targets_ack",
    TELEMETRY: "telemetry",
    HEARTBEAT: "heartbeat",
    HEARTBEAT_ACK: "heartbeat_ack",
    CLOSE: "close",
    CLOSE_ACK: "close_ack",
    STOP: "stop",
    STOP_ACK: "stop_ack",
    ERROR: "error",
}

# error codes (ERROR frames, SETTINGS_ACK.reason)
E_OK = 0  #: no error
E_CRC = 1  #: CRC mismatch
E_FRAMING = 2  #: invalid COBS, or shorter than a header and its CRC
E_TOO_LONG = 3  #: no delimiter within the longest frame
E_UNKNOWN_TYPE = 4  #: a type this firmware does not know
E_LENGTH = 5  #: payload length wrong for its type (detail: length received)
E_NOT_CONFIGURED = 6  #: EXCHANGE, SET_STATE or STREAM before accepted settings (or after STOP)
E_VERSION = 7  #: HELLO with another protocol version (detail: the firmware's)
E_LINK_LOST = 8  #: unsolicited, once, when the watchdog trips (detail: the fault code)
E_SETTINGS_HASH = 9  #: (SETTINGS_ACK reason) the carried hash is not the computed one
E_SETTINGS_INVALID = 10  #: (SETTINGS_ACK reason) parameters out of range or not finite
E_BUFFER = 11  #: an output buffer is too small (the C codec API only, never on the wire)
#: STREAM with a decimation outside 1..1000 or a prefill outside 1..capacity (detail: the decimation); TARGETS while
#: no stream runs
E_STREAM = 12
ERROR_NAMES = (
    "ok",
    "CRC mismatch",
    "bad framing (COBS or too short)",
    "frame too long",
    "unknown frame type",
    "wrong payload length",
    "not configured",
    "protocol version mismatch",
    "link lost",
    "settings hash mismatch",
    "settings invalid",
    "buffer too small",
    "stream refused (decimation or prefill out of range, or targets while not streaming)",
)

# status flags
ST_CONFIGURED = 1 << 0  #: settings accepted
ST_RUNNING = 1 << 1  #: the controller computed this command
ST_FAULT = 1 << 2  #: a trip is latched (the fault code says which)
ST_CLOSED = 1 << 3  #: the host's close is latched
ST_LINK_LOST = 1 << 4  #: the link watchdog tripped
ST_CEILING = 1 << 5  #: the flow-limit interlock (its governor) cut the command
ST_SEQ_GAP = 1 << 6  #: a sequence number was skipped since the last reply
ST_UNDERRUN = 1 << 7  #: board streaming: this entry found the ring empty (last setpoints held)
ST_STREAMING = 1 << 8  #: board streaming: the timer's periods consume the ring

# fault codes: the kernel's FAULT_* and the link's
FAULT_NONE = 0
FAULT_OVERPRESSURE = 1
FAULT_RATE = 2
FAULT_NAN = 3
FAULT_STUCK = 4
FAULT_SATURATION = 5
FAULT_LINK_LOST = 6
FAULT_UNDERRUN = 7
FAULT_NAMES = (
    "none",
    "overpressure",
    "pressure rate",
    "sensor reading not a number",
    "sensor reading stuck",
    "sensor at full scale",
    "link lost",
    "target stream ran out (ring underrun)",
)

N_LAW = 33  #: the P_ slots of artmouth.kernels.law
N_LAW_STATE = 11  #: the S_ slots of artmouth.kernels.law
N_SAFETY = 25
#: the safety layer's parameters, in the order of ``am_safety_params`` (firmware/src/slots_gen.h)
SAFETY_FIELDS = (
    "enabled",
    "p_max_pa",
    "rate_max_pa_s",
    "lead_s",
    "a_p",
    "a_r",
    "a_rs",
    "rate_hz",
    "stuck_n",
    "stuck_v",
    "sens_fs_pa",
    "sens_lsb_pa",
    "noise_expected",
    "safe_cmd_v",
    "ctrl_umax_v",
    "dac_lsb_v",
    "dac_range_v",
    "link_timeout",
    "gov_omega_lo",
    "gov_omega_hi",
    "gov_xi_lo",
    "gov_xi_hi",
    "play_min_v",
    "play_max_v",
    "gov_initial_v",
)

# payloads: lengths (bytes), struct formats; the repeated entries as numpy dtypes
LEN_HELLO = 2
_HELLO = struct.Struct("<H")
LEN_BANNER = 42
_BANNER = struct.Struct("<H3Bx16s16sH2B")
LEN_SETTINGS = 472
_SETTINGS = struct.Struct("<2B2x58dI")
LEN_SETTINGS_ACK = 6
_SETTINGS_ACK = struct.Struct("<I2B")
LEN_LAW_STATE = 88
_LAW_STATE = struct.Struct("<11d")
LEN_STATE = 164
_STATE = struct.Struct("<19d2I2BH")
LEN_EXCHANGE = 32
_EXCHANGE = struct.Struct("<4d")
LEN_EXCHANGE_REPLY = 27
_EXCHANGE_REPLY = struct.Struct("<3dHB")
LEN_STREAM = 4
_STREAM = struct.Struct("<2H")
LEN_STREAM_ACK = 8
_STREAM_ACK = struct.Struct("<3HBx")
LEN_TARGETS_HDR = 8
_TARGETS_HDR = struct.Struct("<IB3x")
TARGET_ENTRY = np.dtype([  # 12 bytes
    ("target_pa", "<f4"),
    ("excitation_v", "<f4"),
    ("ceiling_v", "<f4"),
])
LEN_TARGETS_ACK = 18
_TARGETS_ACK = struct.Struct("<2IH2BHI")
LEN_TELEMETRY_HDR = 8
_TELEMETRY_HDR = struct.Struct("<IBxH")
TELEMETRY_SAMPLE = np.dtype([  # 23 bytes
    ("target_pa", "<f4"),
    ("measured_pa", "<f4"),
    ("command_v", "<f4"),
    ("k_hat", "<f4"),
    ("ki", "<f4"),
    ("status", "<u2"),
    ("fault", "u1"),
])
LEN_HEARTBEAT_ACK = 16
_HEARTBEAT_ACK = struct.Struct("<HBx3I")
LEN_STATUS = 3
_STATUS = struct.Struct("<HB")
LEN_ERROR = 4
_ERROR = struct.Struct("<2BH")
TARGETS_MAX = (PAYLOAD_MAX - LEN_TARGETS_HDR) // TARGET_ENTRY.itemsize  # 39
TELEMETRY_MAX = (PAYLOAD_MAX - LEN_TELEMETRY_HDR) // TELEMETRY_SAMPLE.itemsize  # 20
# </wire>


class WireError(ArtmouthError):
    """A frame that cannot be decoded, or an error the firmware reported."""

    def __init__(self, code: int, message: str):
        self.code = code
        super().__init__(message)


# ------------------------------------------------------------------ checksums, COBS
def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF): binascii's CRC-CCITT from 0xFFFF."""
    return binascii.crc_hqx(data, 0xFFFF)


def crc32(data: bytes) -> int:
    """CRC-32 (zlib's): the settings hash."""
    return zlib.crc32(data) & 0xFFFFFFFF


def cobs_encode(data: bytes) -> bytes:
    """Consistent overhead byte stuffing (no delimiter appended)."""
    out = bytearray()
    for part in bytes(data).split(b"\x00"):
        while len(part) >= 254:  # a full block of 254 non-zero bytes: code 0xFF, no implied zero
            out.append(0xFF)
            out += part[:254]
            part = part[254:]
            if not part:
                break
        else:
            out.append(len(part) + 1)
            out += part
            continue
        out.append(1)  # the zero after a full block (or the end) starts an empty block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        i += 1
        if code == 0 or i + code - 1 > n or 0 in data[i:i + code - 1]:
            raise WireError(E_FRAMING, "bad COBS block")
        out += data[i:i + code - 1]
        i += code - 1
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# ------------------------------------------------------------------ frames
def encode_frame(ftype: int, seq: int, payload: bytes = b"") -> bytes:
    """One frame on the wire, its 0x00 delimiter included."""
    if len(payload) > PAYLOAD_MAX:
        raise WireError(E_TOO_LONG, f"payload of {len(payload)} bytes > {PAYLOAD_MAX}")
    raw = struct.pack("<BI", ftype, seq & 0xFFFFFFFF) + bytes(payload)
    raw += struct.pack("<H", crc16(raw))
    return cobs_encode(raw) + b"\x00"


def decode_frame(block: bytes) -> tuple[int, int, bytes]:
    """Decode one COBS block (with or without its delimiter): (type, seq, payload)."""
    if block.endswith(b"\x00"):
        block = block[:-1]
    raw = cobs_decode(block)
    if len(raw) < HEADER_LEN + CRC_LEN:
        raise WireError(E_FRAMING, f"frame of {len(raw)} bytes is shorter than a header and its CRC")
    body, crc = raw[:-CRC_LEN], struct.unpack("<H", raw[-CRC_LEN:])[0]
    if crc16(body) != crc:
        raise WireError(E_CRC, "CRC mismatch")
    ftype, seq = struct.unpack("<BI", body[:HEADER_LEN])
    return ftype, seq, body[HEADER_LEN:]


class FrameReader:
    """Accumulates received bytes and yields complete COBS blocks."""

    def __init__(self):
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        self._buf += data
        blocks: list[bytes] = []
        while True:
            i = self._buf.find(0)
            if i < 0:
                if len(self._buf) > WIRE_MAX:
                    self._buf.clear()
                    raise WireError(E_TOO_LONG, "no delimiter within the longest frame")
                return blocks
            block = bytes(self._buf[:i])
            del self._buf[:i + 1]
            if block:
                blocks.append(block)


# ------------------------------------------------------------------ payloads
@dataclass(frozen=True)
class Banner:
    protocol_version: int
    firmware_version: tuple[int, int, int]
    build_id: str
    board: str
    max_payload: int
    n_law: int
    n_safety: int


def encode_hello(version: int = PROTOCOL_VERSION) -> bytes:
    return _HELLO.pack(version)


def decode_hello(payload: bytes) -> int:
    _check_len(payload, LEN_HELLO, HELLO)
    return int(_HELLO.unpack(payload)[0])


def encode_banner(b: Banner) -> bytes:
    return _BANNER.pack(b.protocol_version, *b.firmware_version, b.build_id.encode().ljust(16, b"\0")[:16],
                        b.board.encode().ljust(16, b"\0")[:16], b.max_payload, b.n_law, b.n_safety)


def decode_banner(payload: bytes) -> Banner:
    _check_len(payload, LEN_BANNER, BANNER)
    v, a, b, c, bid, board, mp, nl, ns = _BANNER.unpack(payload)
    return Banner(v, (a, b, c), bid.rstrip(b"\0").decode(errors="replace"),
                  board.rstrip(b"\0").decode(errors="replace"), mp, nl, ns)


def settings_bytes(law: np.ndarray, safety: np.ndarray) -> bytes:
    """The parameter bytes the settings hash covers (33 + 18 float64, little-endian)."""
    law = np.ascontiguousarray(law, dtype="<f8")
    safety = np.ascontiguousarray(safety, dtype="<f8")
    if law.shape != (N_LAW,) or safety.shape != (N_SAFETY,):
        raise WireError(E_LENGTH, f"settings need {N_LAW} law and {N_SAFETY} safety parameters, "
                                  f"got {law.shape} and {safety.shape}")
    return law.tobytes() + safety.tobytes()


def settings_hash(law: np.ndarray, safety: np.ndarray) -> int:
    return crc32(settings_bytes(law, safety))


def encode_settings(law: np.ndarray, safety: np.ndarray, hash_: int | None = None) -> bytes:
    body = settings_bytes(law, safety)
    h = crc32(body) if hash_ is None else hash_
    return struct.pack("<BBH", N_LAW, N_SAFETY, 0) + body + struct.pack("<I", h)


def decode_settings(payload: bytes) -> tuple[np.ndarray, np.ndarray, int]:
    """(law, safety, hash carried); raises on a count or hash mismatch."""
    _check_len(payload, LEN_SETTINGS, SETTINGS)
    nl, ns, _ = struct.unpack("<BBH", payload[:4])
    if (nl, ns) != (N_LAW, N_SAFETY):
        raise WireError(E_LENGTH, f"settings counts {nl}/{ns}, expected {N_LAW}/{N_SAFETY}")
    body = payload[4:-4]
    h = struct.unpack("<I", payload[-4:])[0]
    if crc32(body) != h:
        raise WireError(E_SETTINGS_HASH, "settings hash mismatch")
    v = np.frombuffer(body, dtype="<f8").astype(np.float64)
    return v[:N_LAW].copy(), v[N_LAW:].copy(), h


def encode_settings_ack(hash_: int, accepted: bool, reason: int) -> bytes:
    return _SETTINGS_ACK.pack(hash_, 1 if accepted else 0, reason)


def decode_settings_ack(payload: bytes) -> tuple[int, bool, int]:
    _check_len(payload, LEN_SETTINGS_ACK, SETTINGS_ACK)
    h, ok, reason = _SETTINGS_ACK.unpack(payload)
    return h, bool(ok), reason


def encode_law_state(state: np.ndarray) -> bytes:
    s = np.ascontiguousarray(state, dtype="<f8")
    if s.shape != (N_LAW_STATE,):
        raise WireError(E_LENGTH, f"the law state has {N_LAW_STATE} values")
    return s.tobytes()


def decode_law_state(payload: bytes) -> np.ndarray:
    _check_len(payload, LEN_LAW_STATE, SET_STATE)
    return np.frombuffer(payload, dtype="<f8").astype(np.float64)


def decode_state(payload: bytes) -> dict:
    _check_len(payload, LEN_STATE, STATE)
    v = _STATE.unpack(payload)
    n = N_LAW_STATE
    return {"law": np.array(v[:n]), "safety": np.array(v[n:n + 8]), "index": v[n + 8], "fault_index": v[n + 9],
            "fault": v[n + 10], "closed": v[n + 11], "status": v[n + 12]}


def encode_state(law: np.ndarray, safety: np.ndarray, index: int, fault_index: int, fault: int, closed: int,
                 status: int) -> bytes:
    return _STATE.pack(*map(float, law), *map(float, safety), index, fault_index, fault, closed, status)


def encode_exchange(target_pa: float, measured_pa: float, excitation_v: float, ceiling_v: float) -> bytes:
    return _EXCHANGE.pack(target_pa, measured_pa, excitation_v, ceiling_v)


def decode_exchange(payload: bytes) -> tuple[float, float, float, float]:
    _check_len(payload, _EXCHANGE.size, EXCHANGE)
    return _EXCHANGE.unpack(payload)


@dataclass(frozen=True)
class Reply:
    command_v: float
    k_hat: float
    ki: float
    status: int
    fault: int


def encode_exchange_reply(r: Reply) -> bytes:
    return _EXCHANGE_REPLY.pack(r.command_v, r.k_hat, r.ki, r.status, r.fault)


def decode_exchange_reply(payload: bytes) -> Reply:
    _check_len(payload, LEN_EXCHANGE_REPLY, EXCHANGE_REPLY)
    return Reply(*_EXCHANGE_REPLY.unpack(payload))


# ------------------------------------------------------------------ board streaming
def encode_stream(decimation: int, prefill: int) -> bytes:
    return _STREAM.pack(decimation, prefill)


def decode_stream(payload: bytes) -> tuple[int, int]:
    _check_len(payload, _STREAM.size, STREAM)
    return _STREAM.unpack(payload)


def encode_stream_ack(decimation: int, prefill: int, capacity: int, per_frame: int) -> bytes:
    return _STREAM_ACK.pack(decimation, prefill, capacity, per_frame)


def decode_stream_ack(payload: bytes) -> dict:
    _check_len(payload, _STREAM_ACK.size, STREAM_ACK)
    d, p, c, f = _STREAM_ACK.unpack(payload)
    return {"decimation": d, "prefill": p, "capacity": c, "per_frame": f}


def encode_targets(first: int, target_pa, excitation_v, ceiling_v) -> bytes:
    """Ring entries ``first .. first + n - 1`` (float32 on the wire: the firmware converts them once)."""
    t = np.atleast_1d(np.asarray(target_pa, dtype=np.float64))
    n = t.shape[0]
    if not 1 <= n <= TARGETS_MAX:
        raise WireError(E_LENGTH, f"a targets frame carries 1..{TARGETS_MAX} entries, not {n}")
    e = np.empty(n, dtype=TARGET_ENTRY)
    e["target_pa"], e["excitation_v"], e["ceiling_v"] = t, excitation_v, ceiling_v
    return _TARGETS_HDR.pack(first & 0xFFFFFFFF, n) + e.tobytes()


def decode_targets(payload: bytes) -> tuple[int, np.ndarray]:
    if len(payload) < _TARGETS_HDR.size:
        raise WireError(E_LENGTH, f"targets payload of {len(payload)} bytes")
    first, n = _TARGETS_HDR.unpack(payload[:_TARGETS_HDR.size])
    _check_len(payload, _TARGETS_HDR.size + n * TARGET_ENTRY.itemsize, TARGETS)
    return first, np.frombuffer(payload[_TARGETS_HDR.size:], dtype=TARGET_ENTRY)


@dataclass(frozen=True)
class TargetsAck:
    next: int  #: the first entry >= head the ring does not hold: the host continues (or resends) from there
    head: int  #: the next entry the timer runs
    free: int  #: entries the ring can take from ``next`` on
    accepted: int  #: entries of the acknowledged frame stored
    fault: int
    status: int
    underruns: int  #: entries that found the ring empty so far


def encode_targets_ack(a: TargetsAck) -> bytes:
    return _TARGETS_ACK.pack(a.next, a.head, a.free, a.accepted, a.fault, a.status, a.underruns)


def decode_targets_ack(payload: bytes) -> TargetsAck:
    _check_len(payload, _TARGETS_ACK.size, TARGETS_ACK)
    return TargetsAck(*_TARGETS_ACK.unpack(payload))


def encode_telemetry(first: int, samples: np.ndarray, underruns: int) -> bytes:
    s = np.ascontiguousarray(samples, dtype=TELEMETRY_SAMPLE)
    return _TELEMETRY_HDR.pack(first & 0xFFFFFFFF, s.shape[0], underruns & 0xFFFF) + s.tobytes()


def decode_telemetry(payload: bytes) -> tuple[int, np.ndarray, int]:
    """(first entry, samples (a TELEMETRY_SAMPLE array), underruns mod 2^16)."""
    if len(payload) < _TELEMETRY_HDR.size:
        raise WireError(E_LENGTH, f"telemetry payload of {len(payload)} bytes")
    first, n, under = _TELEMETRY_HDR.unpack(payload[:_TELEMETRY_HDR.size])
    _check_len(payload, _TELEMETRY_HDR.size + n * TELEMETRY_SAMPLE.itemsize, TELEMETRY)
    return first, np.frombuffer(payload[_TELEMETRY_HDR.size:], dtype=TELEMETRY_SAMPLE), under


def encode_heartbeat_ack(status: int, fault: int, frames_ok: int, frames_bad: int, periods: int) -> bytes:
    return _HEARTBEAT_ACK.pack(status, fault, frames_ok, frames_bad, periods)


def decode_heartbeat_ack(payload: bytes) -> dict:
    _check_len(payload, _HEARTBEAT_ACK.size, HEARTBEAT_ACK)
    st, fault, ok, bad, periods = _HEARTBEAT_ACK.unpack(payload)
    return {"status": st, "fault": fault, "frames_ok": ok, "frames_bad": bad, "periods": periods}


def encode_status(status: int, fault: int) -> bytes:
    return _STATUS.pack(status, fault)


def decode_status(payload: bytes) -> tuple[int, int]:
    _check_len(payload, _STATUS.size, CLOSE_ACK)
    return _STATUS.unpack(payload)


def encode_error(code: int, ref_type: int, detail: int) -> bytes:
    return _ERROR.pack(code, ref_type, detail)


def decode_error(payload: bytes) -> tuple[int, int, int]:
    _check_len(payload, _ERROR.size, ERROR)
    return _ERROR.unpack(payload)


def error_message(code: int) -> str:
    return ERROR_NAMES[code] if 0 <= code < len(ERROR_NAMES) else f"error {code}"


def _check_len(payload: bytes, n: int, ftype: int) -> None:
    if len(payload) != n:
        raise WireError(E_LENGTH, f"{TYPE_NAMES.get(ftype, hex(ftype))} payload of {len(payload)} bytes, expected {n}")


def pack_safety(**values: float) -> np.ndarray:
    """The safety parameters in firmware order from named values (:data:`SAFETY_FIELDS`; all required)."""
    missing = [f for f in SAFETY_FIELDS if f not in values]
    extra = [k for k in values if k not in SAFETY_FIELDS]
    if missing or extra:
        raise ArtmouthError(f"safety parameters: missing {missing}, unknown {extra}")
    return np.array([float(values[f]) for f in SAFETY_FIELDS])
