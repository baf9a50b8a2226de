"""The wire format's one declaration: the generated C, Python and docs are current, and say the same thing.

``python -m artmouth.firmware.wire_gen --check`` in test form (no compiler needed): every output regenerated
from artmouth/firmware/wire_spec.py and the law's slot declarations must equal the file in the tree.
"""

from __future__ import annotations

import difflib
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from artmouth.firmware import wire as W
from artmouth.firmware import wire_gen as G
from artmouth.firmware import wire_spec as S


def test_generated_files_are_current():
    stale = G.stale()
    diffs = []
    for rel, new in stale.items():
        old = (G.ROOT / rel).read_text().splitlines()
        diffs += list(difflib.unified_diff(old, new.splitlines(), rel, f"{rel} (regenerated)", lineterm="", n=1))
    assert not stale, "stale generated files; run python -m artmouth.firmware.wire_gen\n" + "\n".join(diffs[:60])


def _copy_outputs(tmp_path: Path) -> Path:
    for rel in G.OUTPUTS:
        dst = tmp_path / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(G.ROOT / rel, dst)
    return tmp_path


def test_check_finds_a_hand_edit_and_the_writer_repairs_it(tmp_path, capsys):
    root = _copy_outputs(tmp_path)
    doc = root / "docs/wire-protocol.md"
    doc.write_text(doc.read_text().replace("| 0x10 | host→fw | EXCHANGE |", "| 0x11 | host→fw | EXCHANGE |"))
    h = root / "firmware/src/wire_gen.h"
    h.write_text(h.read_text().replace("#define AM_LEN_EXCHANGE 32", "#define AM_LEN_EXCHANGE 33"))
    (root / "firmware/src/slots_gen.h").unlink()
    assert set(G.stale(root)) == {"docs/wire-protocol.md", "firmware/src/wire_gen.h", "firmware/src/slots_gen.h"}
    assert G.main(["--check"], root=root) == 1
    assert "stale: docs/wire-protocol.md" in capsys.readouterr().out
    assert G.main([], root=root) == 0
    assert G.stale(root) == {}
    assert (root / "docs/wire-protocol.md").read_text() == (G.ROOT / "docs/wire-protocol.md").read_text()


def test_a_block_without_its_markers_is_refused():
    with pytest.raises(ValueError, match="0 opening markers"):
        G.replace_block("no markers\n", "frames", "x", "<!-- <wire {name}> {by} -->", "<!-- </wire {name}> -->")
    with pytest.raises(ValueError, match="no closing marker"):
        G.replace_block("# <wire> x\nbody\n", "wire", "x", "# <{name}> {by}", "# </{name}>")


def test_an_inconsistent_declaration_is_refused(monkeypatch):
    monkeypatch.setattr(S, "FRAMES", (*S.FRAMES, S.Frame(0x10, "EXCHANGE2", "host", "EXCHANGE")))
    with pytest.raises(ValueError, match="frame code 16 declared twice"):
        G.check_spec()
    monkeypatch.setattr(S, "FRAMES", (S.Frame(0x05, "PING", "fw", ""),))
    with pytest.raises(ValueError, match="only firmware frames have bit 7"):
        G.check_spec()
    monkeypatch.setattr(S, "FRAMES", ())
    monkeypatch.setattr(S, "PAYLOADS", (S.Payload("BIG", (S.Field("x", "f64", 61),)),))
    with pytest.raises(ValueError, match="payload BIG of 488 bytes > 480"):
        G.check_spec()
    monkeypatch.setattr(S, "PAYLOADS", (S.Payload("ODD", (S.Field("x", "i24"),)),))
    with pytest.raises(ValueError, match="unknown type 'i24'"):
        G.check_spec()


def test_sizes_follow_the_law_declaration_and_the_known_frame_lengths():
    """Known answers: the lengths docs/wire-protocol.md has stated since protocol 4 (and the vectors carry)."""
    n = G.counts()
    assert (n["N_LAW"], n["N_LAW_STATE"], n["N_SAFETY"]) == (W.N_LAW, W.N_LAW_STATE, W.N_SAFETY) == (33, 11, 25)
    sizes = {p.name: p.size(n) for p in S.PAYLOADS}
    assert sizes == {"HELLO": 2, "BANNER": 42, "SETTINGS": 472, "SETTINGS_ACK": 6, "LAW_STATE": 88, "STATE": 164,
                     "EXCHANGE": 32, "EXCHANGE_REPLY": 27, "STREAM": 4, "STREAM_ACK": 8, "TARGETS_HDR": 8,
                     "TARGET_ENTRY": 12, "TARGETS_ACK": 18, "TELEMETRY_HDR": 8, "TELEMETRY_SAMPLE": 23,
                     "HEARTBEAT_ACK": 16, "STATUS": 3, "ERROR": 4}
    for p in S.PAYLOADS:
        gen = getattr(W, p.name, None)
        if isinstance(gen, np.dtype):
            assert gen.itemsize == sizes[p.name] and gen.names == tuple(f.name for f in p.fields)
        else:
            assert getattr(W, f"_{p.name}").size == getattr(W, f"LEN_{p.name}") == sizes[p.name], p.name
    assert (W.TARGETS_MAX, W.TELEMETRY_MAX, W.WIRE_MAX) == (39, 20, 490)


def test_the_python_codecs_put_each_field_at_its_declared_offset():
    """Encode distinct values with wire.py's codecs and read each field back at the declared offset."""
    n = G.counts()
    codes = {"u8": "B", "u16": "H", "u32": "I", "f32": "f", "f64": "d"}

    def fields(name: str, payload: bytes) -> dict:
        p = S.payload(name)
        return {f.name: struct.unpack_from("<" + codes[f.type], payload, at)[0]
                for f, at in p.offsets(n) if f.name != "reserved" and f.type in codes and f.count == 1}

    ack = W.TargetsAck(next=0x01020304, head=0x0A0B0C0D, free=511, accepted=16, fault=7, status=0x1FF,
                       underruns=0xDEADBEEF)
    assert fields("TARGETS_ACK", W.encode_targets_ack(ack)) == ack.__dict__
    r = W.Reply(command_v=-1.25, k_hat=3.5, ki=0.125, status=0x123, fault=5)
    assert fields("EXCHANGE_REPLY", W.encode_exchange_reply(r)) == r.__dict__
    hb = W.encode_heartbeat_ack(0x3, 2, 7, 9, 123456)
    assert fields("HEARTBEAT_ACK", hb) == {"status": 3, "fault": 2, "frames_ok": 7, "frames_bad": 9,
                                           "periods": 123456}
    assert hb[3] == 0  # reserved
    st = W.encode_state(np.arange(11.0), np.arange(8.0) + 100, 42, 41, 3, 1, 0x7)
    got = fields("STATE", st)
    assert got["pf"] == 100.0 and got["fault_value"] == 107.0
    assert (got["index"], got["fault_index"], got["fault"], got["closed"], got["status"]) == (42, 41, 3, 1, 7)
    b = W.Banner(4, (0, 2, 0), "0123456789abcdef", "host", 480, 33, 25)
    raw = W.encode_banner(b)
    off = dict((f.name, at) for f, at in S.payload("BANNER").offsets(n))
    assert raw[off["build_id"]:off["build_id"] + 16] == b"0123456789abcdef"
    assert raw[off["board"]:off["board"] + 4] == b"host" and raw[off["reserved"]] == 0
    assert fields("BANNER", raw)["max_payload"] == 480


def test_the_docs_table_lists_every_frame_type_once():
    text = (G.ROOT / "docs/wire-protocol.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| 0x")]
    assert sorted(int(r.split("|")[1], 16) for r in rows) == sorted(f.code for f in S.FRAMES)
    assert {v: k for k, v in W.TYPE_NAMES.items()}["exchange"] == W.EXCHANGE == 0x10
