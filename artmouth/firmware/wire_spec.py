"""The wire protocol's one declaration: frame types, error codes, flags, faults and payload layouts.

Everything the host and the firmware must agree on byte for byte is declared here once, as data.
:mod:`artmouth.firmware.wire_gen` renders it into the C header ``firmware/src/wire_gen.h``, the
generated block of :mod:`artmouth.firmware.wire` (its ``struct`` formats, numpy dtypes and
constants) and the tables of ``docs/wire-protocol.md``; the law's parameter and state slots come
from the ``P_``/``S_`` declarations of :mod:`artmouth.kernels.law` (``firmware/src/slots_gen.h``).
After an edit here, run ``python -m artmouth.firmware.wire_gen`` (``--check``: exit 1 when a
generated file is stale; ``tests/firmware/test_wire_gen.py`` runs it).

All fields are little-endian. Field types: ``u8 u16 u32`` unsigned integers, ``f32 f64`` IEEE-754
binary32/binary64, ``char`` a byte of a NUL-padded string; ``count`` > 1 makes an array. A field
named ``reserved`` is written as zeros and ignored when read.
"""

from __future__ import annotations

from dataclasses import dataclass

PROTOCOL_VERSION = 4  #: hosts and firmwares of different versions refuse each other at HELLO
#: what each protocol version changed (the C header and the docs repeat it)
VERSION_HISTORY = ("2: board streaming (STREAM, TARGETS, TELEMETRY)",
                   "3: law state of 11 values (S_K_HOLD)",
                   "4: 25 safety parameters (the armature governor of the flow-limit interlock)")
FW_VERSION = (0, 2, 0)  #: the firmware's version (major, minor, patch) in its banner
HEADER_LEN = 5  #: type u8 + seq u32 (bytes)
CRC_LEN = 2  #: crc16 (bytes)
PAYLOAD_MAX = 480  #: the longest payload (bytes)
BUILD_ID_LEN = 16  #: the banner's build id (bytes, NUL-padded)
BOARD_LEN = 16  #: the banner's board name (bytes, NUL-padded)


@dataclass(frozen=True)
class Field:
    """One field of a payload: its name, type, element count and meaning."""

    name: str
    type: str
    count: int | str = 1  #: an element count, or the name of one in :data:`COUNTS` (the slot layouts)
    doc: str = ""

    def n(self, counts: dict[str, int]) -> int:
        """The element count, a named count looked up in ``counts``."""
        return counts[self.count] if isinstance(self.count, str) else self.count

    def size(self, counts: dict[str, int]) -> int:
        """Bytes on the wire."""
        return SIZES[self.type] * self.n(counts)


@dataclass(frozen=True)
class Payload:
    """A fixed-layout payload (or the fixed header or repeated entry of a variable one)."""

    name: str  #: upper case; the C length macro is ``c_len`` or ``AM_LEN_<name>``
    fields: tuple[Field, ...]
    c_len: str = ""  #: the C length macro, when not ``AM_LEN_<name>``
    c_struct: str = ""  #: the C struct the firmware decodes it into, if any

    def size(self, counts: dict[str, int]) -> int:
        """Bytes on the wire."""
        return sum(f.size(counts) for f in self.fields)

    @property
    def len_macro(self) -> str:
        return self.c_len or f"AM_LEN_{self.name}"

    def offsets(self, counts: dict[str, int]) -> list[tuple[Field, int]]:
        """Each field with its byte offset in the payload."""
        out, at = [], 0
        for f in self.fields:
            out.append((f, at))
            at += f.size(counts)
        return out


@dataclass(frozen=True)
class Frame:
    """One frame type: code, name, who sends it, its payload (a Payload name, ``""`` = empty) and answer."""

    code: int
    name: str
    sender: str  #: "host" or "fw"
    payload: str
    answer: str = ""
    entry: str = ""  #: the repeated entry after a fixed header (TARGETS, TELEMETRY)
    entries: str = ""  #: the allowed entry counts, for the docs
    detailed: bool = False  #: the docs describe its payload in a section of its own


SIZES = {"u8": 1, "u16": 2, "u32": 4, "f32": 4, "f64": 8, "char": 1}


def _f64s(*names: str) -> tuple[Field, ...]:
    return tuple(Field(n, "f64") for n in names)


#: the named element counts: the law's parameter (P_) and state (S_) slots travel as float64 arrays in the order
#: of their declarations in artmouth/kernels/law.py, the safety parameters in the order of :data:`SAFETY`
COUNTS = {"N_LAW": "P_", "N_LAW_STATE": "S_", "N_SAFETY": "SAFETY"}
#: (the banner's strings count in BUILD_ID_LEN and BOARD_LEN)

#: the safety layer's parameters, in the order of am_safety_params: (name, the kernel slot it comes from, meaning)
SAFETY = (
    ("enabled", "Q_SAFE_ON", "interlocks on (1) or off (0)"),
    ("p_max_pa", "Q_SAFE_PMAX", "overpressure limit (Pa)"),
    ("rate_max_pa_s", "Q_SAFE_RATE", "rate trip (Pa/s)"),
    ("lead_s", "Q_SAFE_LEAD", "overpressure look-ahead (s)"),
    ("a_p", "Q_SAFE_A_P", "one-pole coefficient of the pressure filter, 0.2 ms"),
    ("a_r", "Q_SAFE_A_R", "one-pole coefficient of the rate filter, 0.5 ms"),
    ("a_rs", "Q_SAFE_A_RS", "one-pole coefficient of the slow rate filter, 10 ms"),
    ("rate_hz", "Q_RATE_HZ", "control rate (Hz)"),
    ("stuck_n", "Q_STUCK_N", "periods of a frozen reading"),
    ("stuck_v", "Q_STUCK_V", "command change that starts the stuck count of a noise-free frozen reading (V)"),
    ("sens_fs_pa", "Q_SENS_FS", "sensor full scale (Pa)"),
    ("sens_lsb_pa", "Q_SENS_LSB", "sensor LSB (Pa)"),
    ("noise_expected", "Q_NOISE", "1: a reading frozen stuck_n periods is stuck, command or not"),
    ("safe_cmd_v", "Q_SAFE_CMD", "the fail-safe command (V; the DAC's most negative code, -10 V)"),
    ("ctrl_umax_v", "Q_CTRL_UMAX", "the controller's own upper clamp (V)"),
    ("dac_lsb_v", "Q_DAC_LSB", "DAC LSB (V)"),
    ("dac_range_v", "Q_DAC_RANGE", "DAC range +- (V)"),
    ("link_timeout", "", "periods without a valid frame -> link lost; 0 = off"),
    ("gov_omega_lo", "Q_GOV_OMEGA_LO", "armature governor: lowest declared resonance (rad/s)"),
    ("gov_omega_hi", "Q_GOV_OMEGA_HI", "armature governor: highest declared resonance (rad/s)"),
    ("gov_xi_lo", "Q_GOV_XI_LO", "armature governor: lowest declared damping"),
    ("gov_xi_hi", "Q_GOV_XI_HI", "armature governor: highest declared damping"),
    ("play_min_v", "Q_PLAY_MIN_V", "narrowest half play (V)"),
    ("play_max_v", "Q_PLAY_MAX_V", "widest half play plus stiction (V)"),
    ("gov_initial_v", "Q_GOV_INITIAL_V", "the armature's position at the start (V)"),
)

#: error codes (ERROR frames, SETTINGS_ACK.reason): (C name suffix, the host's message, when)
ERRORS = (
    ("OK", "ok", "no error"),
    ("CRC", "CRC mismatch", "CRC mismatch"),
    ("FRAMING", "bad framing (COBS or too short)", "invalid COBS, or shorter than a header and its CRC"),
    ("TOO_LONG", "frame too long", "no delimiter within the longest frame"),
    ("UNKNOWN_TYPE", "unknown frame type", "a type this firmware does not know"),
    ("LENGTH", "wrong payload length", "payload length wrong for its type (detail: length received)"),
    ("NOT_CONFIGURED", "not configured", "EXCHANGE, SET_STATE or STREAM before accepted settings (or after STOP)"),
    ("VERSION", "protocol version mismatch", "HELLO with another protocol version (detail: the firmware's)"),
    ("LINK_LOST", "link lost", "unsolicited, once, when the watchdog trips (detail: the fault code)"),
    ("SETTINGS_HASH", "settings hash mismatch", "(SETTINGS_ACK reason) the carried hash is not the computed one"),
    ("SETTINGS_INVALID", "settings invalid", "(SETTINGS_ACK reason) parameters out of range or not finite"),
    ("BUFFER", "buffer too small", "an output buffer is too small (the C codec API only, never on the wire)"),
    ("STREAM", "stream refused (decimation or prefill out of range, or targets while not streaming)",
     "STREAM with a decimation outside 1..1000 or a prefill outside 1..capacity (detail: the decimation); "
     "TARGETS while no stream runs"),
)

#: status flags (bit i of the status:u16 fields): (name, meaning)
STATUS = (
    ("CONFIGURED", "settings accepted"),
    ("RUNNING", "the controller computed this command"),
    ("FAULT", "a trip is latched (the fault code says which)"),
    ("CLOSED", "the host's close is latched"),
    ("LINK_LOST", "the link watchdog tripped"),
    ("CEILING", "the flow-limit interlock (its governor) cut the command"),
    ("SEQ_GAP", "a sequence number was skipped since the last reply"),
    ("UNDERRUN", "board streaming: this entry found the ring empty (last setpoints held)"),
    ("STREAMING", "board streaming: the timer's periods consume the ring"),
)

#: fault codes (fault:u8): the kernel's FAULT_* then the link's: (C name suffix, the host's message)
FAULTS = (
    ("NONE", "none"),
    ("OVERPRESSURE", "overpressure"),
    ("RATE", "pressure rate"),
    ("NAN", "sensor reading not a number"),
    ("STUCK", "sensor reading stuck"),
    ("SATURATION", "sensor at full scale"),
    ("LINK_LOST", "link lost"),
    ("UNDERRUN", "target stream ran out (ring underrun)"),
)

PAYLOADS = (
    Payload("HELLO", (Field("protocol_version", "u16"),)),
    Payload("BANNER", (
        Field("protocol_version", "u16", doc=f"{PROTOCOL_VERSION}"),
        Field("fw_major", "u8", doc="firmware version ({}.{}.{})".format(*FW_VERSION)),
        Field("fw_minor", "u8"), Field("fw_patch", "u8"),
        Field("reserved", "u8"),
        Field("build_id", "char", "BUILD_ID_LEN", "NUL-padded: the first 16 hex digits of a SHA-256 over the "
              "firmware sources (`make build-id`; `artmouth.firmware.build.build_id()` recomputes it, so the "
              "host can tell a stale ELF)"),
        Field("board", "char", "BOARD_LEN", "NUL-padded: `mps2-an500`, `mps2-an500-sh`, `nucleo-h743zi`, `host`"),
        Field("max_payload", "u16", doc=f"{PAYLOAD_MAX}"),
        Field("n_law", "u8", doc="the law parameter count SETTINGS carries"),
        Field("n_safety", "u8", doc="the safety parameter count SETTINGS carries"),
    ), c_struct="am_banner"),
    Payload("SETTINGS", (
        Field("n_law", "u8", doc="the law parameter count"),
        Field("n_safety", "u8", doc="the safety parameter count"),
        Field("reserved", "u8", 2),
        Field("law", "f64", "N_LAW", "the controller parameters, in the order of the `P_*` slots of "
              "`artmouth/kernels/law.py` (exactly the array `pack_controller` returns; `am_law_params`)"),
        Field("safety", "f64", "N_SAFETY", "the safety parameters, order of `am_safety_params` (table below, "
              "`artmouth.firmware.wire.SAFETY_FIELDS`)"),
        Field("hash", "u32", doc="CRC-32 (zlib's `crc32`, polynomial 0x04C11DB7 reflected, init and final XOR "
              "0xFFFFFFFF) of the law and safety bytes"),
    )),
    Payload("SETTINGS_ACK", (Field("hash", "u32", doc="the CRC-32 the firmware computed"),
                             Field("accepted", "u8"), Field("reason", "u8", doc="an error code"))),
    Payload("LAW_STATE", (Field("law_state", "f64", "N_LAW_STATE", "the `S_*` slots of law.py"),)),
    Payload("STATE", (
        Field("law_state", "f64", "N_LAW_STATE", "the `S_*` slots of law.py"),
        Field("pf", "f64", doc="the safety layer's filtered pressure (Pa), NaN before the first reading"),
        Field("rate", "f64", doc="its 0.5 ms-filtered rate (Pa/s)"),
        Field("rate_slow", "f64", doc="its 10 ms-filtered rate (Pa/s)"),
        Field("stuck_count", "f64", doc="periods the reading has been frozen"),
        Field("stuck_last", "f64", doc="the last reading (Pa), NaN at start"),
        Field("stuck_cmd", "f64", doc="the command when the freeze began (V), NaN at start; +inf once it moved"),
        Field("last_cmd", "f64", doc="the last command before the DAC (V)"),
        Field("fault_value", "f64", doc="the value that tripped"),
        Field("index", "u32", doc="periods run"), Field("fault_index", "u32", doc="the period of the trip"),
        Field("fault", "u8", doc="the fault code"), Field("closed", "u8", doc="1: the host's close is latched"),
        Field("status", "u16", doc="the status flags"),
    )),
    Payload("EXCHANGE", _f64s("target_pa", "measured_pa", "excitation_v", "ceiling_v"), c_struct="am_exchange"),
    Payload("EXCHANGE_REPLY", (*_f64s("command_v", "k_hat", "ki"), Field("status", "u16"), Field("fault", "u8")),
            c_struct="am_exchange_reply"),
    Payload("STREAM", (Field("decimation", "u16"), Field("prefill", "u16"))),
    Payload("STREAM_ACK", (Field("decimation", "u16"), Field("prefill", "u16"), Field("capacity", "u16"),
                           Field("per_frame", "u8"), Field("reserved", "u8"))),
    Payload("TARGETS_HDR", (Field("first", "u32"), Field("n", "u8"), Field("reserved", "u8", 3)),
            c_len="AM_TARGETS_HDR"),
    Payload("TARGET_ENTRY", (Field("target_pa", "f32"), Field("excitation_v", "f32"), Field("ceiling_v", "f32")),
            c_len="AM_TARGET_ENTRY", c_struct="am_target_entry"),
    Payload("TARGETS_ACK", (Field("next", "u32"), Field("head", "u32"), Field("free", "u16"), Field("accepted", "u8"),
                            Field("fault", "u8"), Field("status", "u16"), Field("underruns", "u32")),
            c_struct="am_targets_ack"),
    Payload("TELEMETRY_HDR", (Field("first", "u32"), Field("n", "u8"), Field("reserved", "u8"),
                              Field("underruns", "u16", doc="mod 2^16")),
            c_len="AM_TELEMETRY_HDR"),
    Payload("TELEMETRY_SAMPLE", (Field("target_pa", "f32"), Field("measured_pa", "f32"), Field("command_v", "f32"),
                                 Field("k_hat", "f32"), Field("ki", "f32"), Field("status", "u16"),
                                 Field("fault", "u8")),
            c_len="AM_TELEMETRY_SAMPLE", c_struct="am_telemetry_sample"),
    Payload("HEARTBEAT_ACK", (Field("status", "u16"), Field("fault", "u8"), Field("reserved", "u8"),
                              Field("frames_ok", "u32"), Field("frames_bad", "u32"), Field("periods", "u32"))),
    Payload("STATUS", (Field("status", "u16"), Field("fault", "u8"))),
    Payload("ERROR", (Field("code", "u8"), Field("ref_type", "u8"), Field("detail", "u16"))),
)

#: the frame types, in the order the docs list them (requests next to their answers)
FRAMES = (
    Frame(0x01, "HELLO", "host", "HELLO", "BANNER, or ERROR `VERSION`"),
    Frame(0x81, "BANNER", "fw", "BANNER", "sent once at boot (seq 0) and in reply to HELLO", detailed=True),
    Frame(0x02, "SETTINGS", "host", "SETTINGS", "SETTINGS_ACK", detailed=True),
    Frame(0x82, "SETTINGS_ACK", "fw", "SETTINGS_ACK"),
    Frame(0x03, "SET_STATE", "host", "LAW_STATE", "STATE_SET_ACK, ERROR `NOT_CONFIGURED`"),
    Frame(0x83, "STATE_SET_ACK", "fw", "STATUS"),
    Frame(0x04, "GET_STATE", "host", "", "STATE"),
    Frame(0x84, "STATE", "fw", "STATE", detailed=True),
    Frame(0x10, "EXCHANGE", "host", "EXCHANGE", "EXCHANGE_REPLY, ERROR `NOT_CONFIGURED`"),
    Frame(0x90, "EXCHANGE_REPLY", "fw", "EXCHANGE_REPLY"),
    Frame(0x12, "STREAM", "host", "STREAM", "STREAM_ACK, ERROR `NOT_CONFIGURED` / `STREAM` (board mode)"),
    Frame(0x92, "STREAM_ACK", "fw", "STREAM_ACK"),
    Frame(0x11, "TARGETS", "host", "TARGETS_HDR", "TARGETS_ACK, ERROR `STREAM` (no stream) / `LENGTH`",
          entry="TARGET_ENTRY", entries="1..{max}"),
    Frame(0x91, "TARGETS_ACK", "fw", "TARGETS_ACK"),
    Frame(0xC0, "TELEMETRY", "fw", "TELEMETRY_HDR", "unsolicited, seq 0", entry="TELEMETRY_SAMPLE",
          entries="1..{max}"),
    Frame(0x20, "HEARTBEAT", "host", "", "HEARTBEAT_ACK"),
    Frame(0xA0, "HEARTBEAT_ACK", "fw", "HEARTBEAT_ACK"),
    Frame(0x30, "CLOSE", "host", "", "CLOSE_ACK; latches the fail-safe state"),
    Frame(0xB0, "CLOSE_ACK", "fw", "STATUS"),
    Frame(0x31, "STOP", "host", "", "STOP_ACK; clean stop"),
    Frame(0xB1, "STOP_ACK", "fw", "STATUS"),
    Frame(0xFF, "ERROR", "fw", "ERROR"),
)
REPLY_BIT = 0x80  #: set in the type of every firmware reply
#: the payloads with a C struct and codec, in the order of their codecs in protocol.c (that of the hand-written
#: codecs they replaced, so that the firmware image stayed byte for byte the same)
C_CODECS = ("TARGET_ENTRY", "TELEMETRY_SAMPLE", "TARGETS_ACK", "EXCHANGE", "EXCHANGE_REPLY", "BANNER")


def payload(name: str) -> Payload:
    """The payload declared under ``name``."""
    for p in PAYLOADS:
        if p.name == name:
            return p
    raise KeyError(name)
