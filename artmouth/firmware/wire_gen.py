"""Render the wire declaration (:mod:`artmouth.firmware.wire_spec`) and the law's slots into C, Python and docs.

Outputs (paths relative to the repository):

- ``firmware/src/wire_gen.h``: version, sizes, frame types, error codes, status flags, fault codes,
  each payload's length and field offsets (``AM_OFF_<PAYLOAD>_<FIELD>``), the payload structs and
  their codec prototypes (whole file);
- ``firmware/src/protocol.c``: those codecs, one ``am_put_*``/``am_get_*`` per field (the block between
  ``/* <wire codecs> ... */`` and ``/* </wire codecs> */``, next to the field helpers they inline);
- ``firmware/src/slots_gen.h``: ``am_law_params``/``am_law_state`` from the ``P_``/``S_`` declarations
  of ``artmouth/kernels/law.py`` and ``am_safety_params`` from the declared safety fields (whole file);
- ``artmouth/firmware/wire.py``: the block between ``# <wire>`` and ``# </wire>`` (constants,
  ``struct`` formats, numpy dtypes);
- ``docs/wire-protocol.md``: the blocks between ``<!-- <wire NAME> ... -->`` and ``<!-- </wire NAME> -->``.

``python -m artmouth.firmware.wire_gen`` rewrites what is stale; ``--check`` only reports it (exit 1).
"""

from __future__ import annotations

import json
import sys
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

from artmouth.firmware import wire_spec as S
from artmouth.kernels.layout import declared_slots

ROOT = Path(__file__).resolve().parents[2]
_BY = "generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen"
_C_TYPES = {"u8": "uint8_t", "u16": "uint16_t", "u32": "uint32_t", "f32": "float", "f64": "double", "char": "char"}
_PY_CODES = {"u8": "B", "u16": "H", "u32": "I", "f32": "f", "f64": "d"}
_NP_CODES = {"u8": "u1", "u16": "<u2", "u32": "<u4", "f32": "<f4", "f64": "<f8"}


def law_slots() -> dict[str, list[tuple[str, str]]]:
    """The law's P_ (parameters) and S_ (state) slots, as declared in artmouth/kernels/law.py."""
    return declared_slots("law.py")


def counts() -> dict[str, int]:
    """The named element counts of :data:`wire_spec.COUNTS`."""
    slots = law_slots()
    named = {name: len(S.SAFETY) if src == "SAFETY" else len(slots[src]) for name, src in S.COUNTS.items()}
    return {**named, "BUILD_ID_LEN": S.BUILD_ID_LEN, "BOARD_LEN": S.BOARD_LEN}


def check_spec() -> None:
    """Raise ValueError on an inconsistent declaration (a code or name twice, an unknown payload, too long)."""
    n = counts()
    keyed: tuple[tuple[str, list[int | str]], ...] = (
        ("frame code", [f.code for f in S.FRAMES]), ("frame name", [f.name for f in S.FRAMES]),
        ("payload", [p.name for p in S.PAYLOADS]))
    for what, names in keyed:
        twice = sorted({x for x in names if names.count(x) > 1}, key=str)
        if twice:
            raise ValueError(f"{what} {twice[0]} declared twice")
    for f in S.FRAMES:
        for ref in (f.payload, f.entry):
            if ref:
                S.payload(ref)
        if (f.sender == "fw") != bool(f.code & S.REPLY_BIT):
            raise ValueError(f"frame {f.name}: only firmware frames have bit 7 set")
    for p in S.PAYLOADS:
        for fld in p.fields:
            if fld.type not in S.SIZES:
                raise ValueError(f"field {p.name}.{fld.name}: unknown type {fld.type!r}")
        if p.size(n) > S.PAYLOAD_MAX:
            raise ValueError(f"payload {p.name} of {p.size(n)} bytes > {S.PAYLOAD_MAX}")
    if sorted(S.C_CODECS) != sorted(p.name for p in S.PAYLOADS if p.c_struct):
        raise ValueError(f"C_CODECS {S.C_CODECS} are not the payloads with a C struct")


def _entry_max(f: S.Frame) -> int:
    n = counts()
    return (S.PAYLOAD_MAX - S.payload(f.payload).size(n)) // S.payload(f.entry).size(n)


def _entry_frames() -> list[S.Frame]:
    return [f for f in S.FRAMES if f.entry]


# ------------------------------------------------------------------ C
def _off(p: S.Payload, fld: S.Field) -> str:
    return f"AM_OFF_{p.name}_{fld.name.upper()}"


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def c_header() -> str:
    """firmware/src/wire_gen.h."""
    n = counts()
    out = [f"/* The wire protocol's layout, {_BY}: do not edit.",
           " * docs/wire-protocol.md describes it; protocol.h declares the framing (COBS, CRC) around it. */",
           "#ifndef AM_WIRE_GEN_H", "#define AM_WIRE_GEN_H", "", "#include <stdint.h>", "",
           "/* protocol versions: " + "; ".join(S.VERSION_HISTORY) + ".",
           " * Overridable to build a mismatching test firmware. */",
           "#ifndef AM_PROTOCOL_VERSION", f"#define AM_PROTOCOL_VERSION {S.PROTOCOL_VERSION}", "#endif"]
    parts = ("MAJOR", "MINOR", "PATCH")
    out += [f"#define AM_FW_VERSION_{part} {v}" for part, v in zip(parts, S.FW_VERSION, strict=True)]
    out += ["", f"#define AM_HEADER_LEN {S.HEADER_LEN} /* type + seq */", f"#define AM_CRC_LEN {S.CRC_LEN}",
            f"#define AM_PAYLOAD_MAX {S.PAYLOAD_MAX}",
            "#define AM_RAW_MAX (AM_HEADER_LEN + AM_PAYLOAD_MAX + AM_CRC_LEN)",
            "#define AM_WIRE_MAX (AM_RAW_MAX + AM_RAW_MAX / 254 + 2) /* COBS overhead + delimiter */",
            f"#define AM_BUILD_ID_LEN {S.BUILD_ID_LEN}", f"#define AM_BOARD_LEN {S.BOARD_LEN}",
            f"#define AM_SETTINGS_N_LAW {n['N_LAW']}", f"#define AM_SETTINGS_N_SAFETY {n['N_SAFETY']}", "",
            "enum am_frame_type {"]
    rows = [(f.code, f"AM_T_{f.name}", f"{f.sender}" + (f": {f.answer}" if f.answer else "")) for f in S.FRAMES]
    rows.append((S.REPLY_BIT, "AM_T_REPLY", "bit set on every firmware reply"))
    out += [f"    {name} = 0x{code:02X}, /* {_comment(doc)} */" for code, name, doc in sorted(rows)]
    out += ["};", "", "enum am_error_code {"]
    out += [f"    AM_E_{name} = {k}, /* {_comment(when)} */" for k, (name, _msg, when) in enumerate(S.ERRORS)]
    out += ["};", "", "/* status flags (the status:u16 fields) */", "enum {"]
    out += [f"    AM_STATUS_{name} = 1u << {k}, /* {_comment(doc)} */" for k, (name, doc) in enumerate(S.STATUS)]
    out += ["};", "", "/* fault codes (fault:u8): the kernel's FAULT_* plus the link's */", "enum {"]
    out += [f"    AM_FAULT_{name} = {k}, /* {_comment(doc)} */" for k, (name, doc) in enumerate(S.FAULTS)]
    out += ["};", "", "/* payloads: field offsets and lengths (bytes) */"]
    for p in S.PAYLOADS:
        for fld, at in p.offsets(n):
            out.append(f"#define {_off(p, fld)} {at} /* {_type_str(fld, n)} */")
        out.append(f"#define {p.len_macro} {p.size(n)}")
    for f in _entry_frames():
        hdr, entry = S.payload(f.payload), S.payload(f.entry)
        out.append(f"#define AM_{f.name}_MAX ((AM_PAYLOAD_MAX - {hdr.len_macro}) / {entry.len_macro}) "
                   f"/* {_entry_max(f)} */")
    out += ["", "/* typed payloads */"]
    for p in S.PAYLOADS:
        if not p.c_struct:
            continue
        out.append("typedef struct {")
        for fld in p.fields:
            if fld.name == "reserved":
                continue
            dim = f"[{_c_count(fld, n)}]" if fld.count != 1 else ""
            doc = f" /* {_comment(fld.doc)} */" if fld.doc else ""
            out.append(f"    {_C_TYPES[fld.type]} {fld.name}{dim};{doc}")
        out.append(f"}} {p.c_struct};")
    out.append("")
    for p in S.PAYLOADS:
        if p.c_struct:
            short = p.c_struct.removeprefix("am_")
            out += [f"void am_encode_{short}(const {p.c_struct} *x, uint8_t *b);",
                    f"void am_decode_{short}(const uint8_t *b, {p.c_struct} *x);"]
    out += ["", "#endif", ""]
    return "\n".join(out)


def _c_count(fld: S.Field, n: dict[str, int]) -> str:
    """A C array's dimension: the macro of a named count, else the number."""
    return f"AM_{fld.count}" if isinstance(fld.count, str) and fld.type == "char" else str(fld.n(n))


def c_codecs() -> str:
    """The generated block of firmware/src/protocol.c: encode/decode of each payload that has a C struct.

    In protocol.c, next to the field helpers (am_put_f64, ...) they inline.
    """
    n = counts()
    out: list[str] = []
    for p in map(S.payload, S.C_CODECS):
        short = p.c_struct.removeprefix("am_")
        enc, dec = [], []
        for fld, _at in p.offsets(n):
            at = _off(p, fld)
            if fld.name == "reserved":
                enc += [f"    b[{at} + {i}] = 0;" if i else f"    b[{at}] = 0;" for i in range(fld.size(n))]
            elif fld.type == "char":
                cnt = _c_count(fld, n)
                enc.append(f"    for (int i = 0; i < {cnt}; i++)\n        b[{at} + i] = (uint8_t)x->{fld.name}[i];")
                dec.append(f"    for (int i = 0; i < {cnt}; i++)\n        x->{fld.name}[i] = (char)b[{at} + i];")
            elif fld.type == "u8":
                enc.append(f"    b[{at}] = x->{fld.name};")
                dec.append(f"    x->{fld.name} = b[{at}];")
            else:
                enc.append(f"    am_put_{fld.type}(b + {at}, x->{fld.name});")
                dec.append(f"    x->{fld.name} = am_get_{fld.type}(b + {at});")
        out += [f"void am_encode_{short}(const {p.c_struct} *x, uint8_t *b)", "{", *enc, "}", "",
                f"void am_decode_{short}(const uint8_t *b, {p.c_struct} *x)", "{", *dec, "}", ""]
    return "\n".join(out[:-1])


def c_slots() -> str:
    """firmware/src/slots_gen.h: the float64 layouts SETTINGS and STATE carry, field for field."""
    slots, n = law_slots(), counts()
    out = ["/* The law's parameter and state structs, from the P_/S_ declarations of artmouth/kernels/law.py, and",
           f" * the safety parameters; {_BY}: do not edit.",
           " * Each struct is the float64 array of its slots, in order, so that the host fills it from the array",
           " * (pack_controller(), the settings frame) byte for byte. */",
           "#ifndef AM_SLOTS_GEN_H", "#define AM_SLOTS_GEN_H", "",
           f"#define AM_LAW_N_PARAMS {n['N_LAW']}", f"#define AM_LAW_N_STATE {n['N_LAW_STATE']}",
           f"#define AM_SAFETY_N_PARAMS {n['N_SAFETY']}", ""]
    for prefix, struct, what in (("P_", "am_law_params", "the controller's parameters"),
                                 ("S_", "am_law_state", "the controller's state")):
        out += [f"/* {what}: the {prefix}* slots of artmouth/kernels/law.py */", "typedef struct {"]
        out += [f"    double {name.lower()}; /* {prefix}{name} {k}: {_comment(doc)} */"
                for k, (name, doc) in enumerate(slots[prefix])]
        out += [f"}} {struct};", ""]
    out += ["/* the safety layer's parameters (SETTINGS carries them as-is) */", "typedef struct {"]
    out += [f"    double {name}; /* {k}{' ' + src if src else ''}: {_comment(doc)} */"
            for k, (name, src, doc) in enumerate(S.SAFETY)]
    out += ["} am_safety_params;", "",
            '_Static_assert(sizeof(am_law_params) == AM_LAW_N_PARAMS * sizeof(double), "params layout = P_* array");',
            '_Static_assert(sizeof(am_law_state) == AM_LAW_N_STATE * sizeof(double), "state layout = S_* array");',
            '_Static_assert(sizeof(am_safety_params) == AM_SAFETY_N_PARAMS * sizeof(double), "safety layout");',
            "", "#endif", ""]
    return "\n".join(out)


# ------------------------------------------------------------------ Python
def _q(text: str) -> str:
    """A Python string literal in double quotes."""
    return json.dumps(text, ensure_ascii=False)


def _py(code: str, doc: str = "") -> list[str]:
    """A line of generated Python with its ``#:`` comment, the comment above it when the line would be too long."""
    if not doc:
        return [code]
    if len(code) + 5 + len(doc) <= 116:
        return [f"{code}  #: {doc}"]
    return [*textwrap.wrap(doc, 116, initial_indent="#: ", subsequent_indent="#: "), code]


def struct_format(p: S.Payload) -> str:
    """The payload's ``struct`` format (little-endian; runs of one type merged, reserved bytes as pad)."""
    n = counts()
    runs: list[list] = []
    for fld in p.fields:
        if fld.name == "reserved":
            code, k = "x", fld.size(n)
        elif fld.type == "char":
            runs.append([fld.n(n), "s"])  # a string is one item: never merged
            continue
        else:
            code, k = _PY_CODES[fld.type], fld.n(n)
        if runs and runs[-1][1] == code:
            runs[-1][0] += k
        else:
            runs.append([k, code])
    return "<" + "".join(f"{k if k > 1 else ''}{code}" for k, code in runs)


def python_block() -> str:
    """The generated block of artmouth/firmware/wire.py."""
    n = counts()
    out = [*_py(f"PROTOCOL_VERSION = {S.PROTOCOL_VERSION}", "; ".join(S.VERSION_HISTORY)),
           f"HEADER_LEN = {S.HEADER_LEN}", f"CRC_LEN = {S.CRC_LEN}", f"PAYLOAD_MAX = {S.PAYLOAD_MAX}",
           "RAW_MAX = HEADER_LEN + PAYLOAD_MAX + CRC_LEN", "WIRE_MAX = RAW_MAX + RAW_MAX // 254 + 2", "",
           "# frame types"]
    for f in S.FRAMES:
        out += _py(f"{f.name} = 0x{f.code:02X}", f.sender + (f": {f.answer}" if f.answer else ""))
    out.append(f"REPLY_BIT = 0x{S.REPLY_BIT:02X}")
    out.append("TYPE_NAMES = {")
    out += [f"    {f.name}: {_q(f.name.lower())}," for f in S.FRAMES]
    out += ["}", "", "# error codes (ERROR frames, SETTINGS_ACK.reason)"]
    for k, (name, _msg, when) in enumerate(S.ERRORS):
        out += _py(f"E_{name} = {k}", when)
    out.append("ERROR_NAMES = (")
    out += [f"    {_q(msg)}," for _name, msg, _when in S.ERRORS]
    out += [")", "", "# status flags"]
    for k, (name, doc) in enumerate(S.STATUS):
        out += _py(f"ST_{name} = 1 << {k}", doc)
    out += ["", "# fault codes: the kernel's FAULT_* and the link's"]
    out += [f"FAULT_{name} = {k}" for k, (name, _doc) in enumerate(S.FAULTS)]
    out.append("FAULT_NAMES = (")
    out += [f"    {_q(doc)}," for _name, doc in S.FAULTS]
    out += [")", "", f"N_LAW = {n['N_LAW']}  #: the P_ slots of artmouth.kernels.law",
            f"N_LAW_STATE = {n['N_LAW_STATE']}  #: the S_ slots of artmouth.kernels.law",
            f"N_SAFETY = {n['N_SAFETY']}",
            "#: the safety layer's parameters, in the order of ``am_safety_params`` (firmware/src/slots_gen.h)",
            "SAFETY_FIELDS = ("]
    out += [f"    {_q(name)}," for name, _src, _doc in S.SAFETY]
    out += [")", "", "# payloads: lengths (bytes), struct formats; the repeated entries as numpy dtypes"]
    entries = {f.entry for f in S.FRAMES if f.entry}
    for p in S.PAYLOADS:
        if p.name in entries:
            cols = [f"({_q(fld.name)}, {_q(_NP_CODES[fld.type])})" for fld in p.fields]
            out += [f"{p.name} = np.dtype([  # {p.size(n)} bytes", *(f"    {c}," for c in cols), "])"]
        else:
            out += [f"LEN_{p.name} = {p.size(n)}", f"_{p.name} = struct.Struct({_q(struct_format(p))})"]
    for f in _entry_frames():
        hdr, entry = S.payload(f.payload), S.payload(f.entry)
        out.append(f"{f.name}_MAX = (PAYLOAD_MAX - LEN_{hdr.name}) // {entry.name}.itemsize  # {_entry_max(f)}")
    return "\n".join(out)


# ------------------------------------------------------------------ docs
def _wire_max() -> int:
    raw = S.HEADER_LEN + S.PAYLOAD_MAX + S.CRC_LEN
    return raw + raw // 254 + 2


def _type_str(fld: S.Field, n: dict[str, int]) -> str:
    return f"{fld.type}[{fld.n(n)}]" if fld.count != 1 else fld.type


def _fields_str(p: S.Payload) -> str:
    n = counts()
    return "`" + " ".join(f"{fld.name}:{_type_str(fld, n)}" for fld in p.fields) + "`"


def _frame_payload(f: S.Frame) -> str:
    n = counts()
    if not f.payload:
        return "empty"
    p = S.payload(f.payload)
    if f.entry:
        e = S.payload(f.entry)
        rng = f.entries.format(max=_entry_max(f))
        return (f"{_fields_str(p)} + n × {_fields_str(e)} ({p.size(n)} + {e.size(n)} n, n = {rng})")
    if f.detailed:
        return f"see below ({p.size(n)})"
    return f"{_fields_str(p)} ({p.size(n)})"


def doc_blocks() -> dict[str, str]:
    """The generated blocks of docs/wire-protocol.md, by name."""
    n = counts()
    frames = ["| type | dir | name | payload (bytes) | answer |", "|---|---|---|---|---|"]
    frames += [f"| 0x{f.code:02X} | {'host→fw' if f.sender == 'host' else 'fw→host'} | {f.name} | "
               f"{_frame_payload(f)} | {f.answer} |" for f in S.FRAMES]
    summary = (f"Protocol version **{S.PROTOCOL_VERSION}** ({'; '.join(S.VERSION_HISTORY)}). Payloads of at most "
               f"{S.PAYLOAD_MAX} bytes; a frame of at most {S.HEADER_LEN + S.PAYLOAD_MAX + S.CRC_LEN} raw bytes, "
               f"{_wire_max()} on the wire with its COBS overhead and delimiter.")
    blocks = {"summary": summary, "frames": "\n".join(frames)}
    for name in ("BANNER", "SETTINGS", "STATE"):
        p = S.payload(name)
        rows = ["| offset | field | |", "|---|---|---|"]
        rows += [f"| {at} | `{fld.name}:{_type_str(fld, n)}` | {fld.doc} |" for fld, at in p.offsets(n)]
        blocks[name.lower()] = "\n".join(rows)
    rows = ["| # | name | kernel slot | meaning |", "|---|---|---|---|"]
    rows += [f"| {k} | `{name}` | {src and f'`{src}`'} | {doc} |" for k, (name, src, doc) in enumerate(S.SAFETY)]
    blocks["safety"] = "\n".join(rows)
    rows = ["| code | name | when |", "|---|---|---|"]
    rows += [f"| {k} | {name} | {when} |" for k, (name, _msg, when) in enumerate(S.ERRORS)]
    blocks["errors"] = "\n".join(rows)
    rows = ["| bit | flag | meaning |", "|---|---|---|"]
    rows += [f"| {k} | {name} | {doc} |" for k, (name, doc) in enumerate(S.STATUS)]
    blocks["status"] = "\n".join(rows)
    rows = ["| code | fault |", "|---|---|"]
    rows += [f"| {k} | {doc} |" for k, (_name, doc) in enumerate(S.FAULTS)]
    blocks["faults"] = "\n".join(rows)
    return blocks


# ------------------------------------------------------------------ files
def replace_block(text: str, name: str, body: str, opener: str, closer: str) -> str:
    """``text`` with the lines between the marker lines of block ``name`` replaced by ``body``.

    ``opener``/``closer`` are format strings of the marker lines with ``{name}`` and ``{by}``.
    """
    begin, end = opener.format(name=name, by=_BY), closer.format(name=name, by=_BY)
    lines = text.split("\n")
    head = begin.split(">")[0] + ">"
    starts = [i for i, line in enumerate(lines) if line.startswith(head)]
    if len(starts) != 1:
        raise ValueError(f"block {name!r}: {len(starts)} opening markers {head!r}")
    stops = [i for i, line in enumerate(lines) if line == end and i > starts[0]]
    if not stops:
        raise ValueError(f"block {name!r}: no closing marker {end!r}")
    lines[starts[0]:stops[0] + 1] = [begin, *body.split("\n"), end]
    return "\n".join(lines)


def _protocol_c(old: str) -> str:
    return replace_block(old, "codecs", c_codecs(), "/* <wire {name}> {by} */", "/* </wire {name}> */")


def _wire_py(old: str) -> str:
    return replace_block(old, "wire", python_block(), "# <{name}> {by}", "# </{name}>")


def _doc(old: str) -> str:
    for name, body in doc_blocks().items():
        old = replace_block(old, name, body, "<!-- <wire {name}> {by} -->", "<!-- </wire {name}> -->")
    return old


#: each output: path -> a function of its present text giving the text it should have
OUTPUTS: dict[str, Callable[[str], str]] = {
    "firmware/src/wire_gen.h": lambda _old: c_header(),
    "firmware/src/protocol.c": _protocol_c,
    "firmware/src/slots_gen.h": lambda _old: c_slots(),
    "artmouth/firmware/wire.py": _wire_py,
    "docs/wire-protocol.md": _doc,
}


def stale(root: Path = ROOT) -> dict[str, str]:
    """The outputs under ``root`` whose text differs from what the declaration gives: path -> the new text."""
    check_spec()
    out = {}
    for rel, render in OUTPUTS.items():
        path = root / rel
        old = path.read_text() if path.is_file() else ""
        new = render(old)
        if new != old:
            out[rel] = new
    return out


def main(argv: Sequence[str] | None = None, root: Path = ROOT) -> int:
    """Rewrite the stale outputs under ``root`` (or, with ``--check``, list them and exit 1)."""
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    todo = stale(root)
    for rel, new in todo.items():
        if not check:
            (root / rel).write_text(new)
        print(f"{'stale' if check else 'rewritten'}: {rel}")
    return 1 if (check and todo) else 0


if __name__ == "__main__":
    sys.exit(main())
