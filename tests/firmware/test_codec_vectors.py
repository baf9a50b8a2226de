"""(c) The Python codec and the C codec against the same byte vectors (tests/firmware/vectors)."""

from __future__ import annotations

import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fw_helpers import skip_unless

from artmouth.firmware import build as fwbuild
from artmouth.firmware import wire as W

VECTORS = Path(__file__).parent / "vectors" / "wire_vectors.txt"


def load_vectors(path=VECTORS):
    out = []
    for line in path.read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        name, kind, *fields = line.split(" ")
        out.append((name, kind, dict(f.split("=", 1) for f in fields)))
    return out


def _int(v: str) -> int:
    return int(v, 0)


def _f(v: str) -> float:
    return float.fromhex(v) if v != "nan" else float("nan")


def _same(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


def expected_frame(kind, f):
    """(type, seq, payload) a vector describes."""
    seq = _int(f["seq"])
    if kind == "frame":
        return _int(f["type"]), seq, bytes.fromhex(f["payload"])
    if kind == "hello":
        return W.HELLO, seq, W.encode_hello(_int(f["version"]))
    if kind == "banner":
        b = W.Banner(_int(f["version"]), tuple(int(x) for x in f["fw"].split(".")), f["build"], f["board"],
                     _int(f["max_payload"]), _int(f["n_law"]), _int(f["n_safety"]))
        return W.BANNER, seq, W.encode_banner(b)
    if kind == "exchange":
        return W.EXCHANGE, seq, W.encode_exchange(*(_f(f[k]) for k in ("target", "measured", "excitation", "ceiling")))
    if kind == "reply":
        r = W.Reply(_f(f["command"]), _f(f["k_hat"]), _f(f["ki"]), _int(f["status"]), _int(f["fault"]))
        return W.EXCHANGE_REPLY, seq, W.encode_exchange_reply(r)
    if kind == "settings":
        law = np.array([_f(v) for v in f["law"].split(",")])
        safety = np.array([_f(v) for v in f["safety"].split(",")])
        assert W.settings_hash(law, safety) == _int(f["hash"])
        return W.SETTINGS, seq, W.encode_settings(law, safety)
    if kind == "settings_ack":
        return W.SETTINGS_ACK, seq, W.encode_settings_ack(_int(f["hash"]), bool(_int(f["accepted"])), _int(f["reason"]))
    if kind == "error":
        return W.ERROR, seq, W.encode_error(_int(f["code"]), _int(f["ref"]), _int(f["detail"]))
    if kind == "stream":
        return W.STREAM, seq, W.encode_stream(_int(f["decimation"]), _int(f["prefill"]))
    if kind == "stream_ack":
        return W.STREAM_ACK, seq, W.encode_stream_ack(*(_int(f[k]) for k in ("decimation", "prefill", "capacity",
                                                                               "per_frame")))
    if kind == "targets":
        cols = [[_f(v) for v in f[k].split(",")] for k in ("target", "excitation", "ceiling")]
        return W.TARGETS, seq, W.encode_targets(_int(f["first"]), *cols)
    if kind == "targets_ack":
        a = W.TargetsAck(*(_int(f[k]) for k in ("next", "head", "free", "accepted", "fault", "status", "underruns")))
        return W.TARGETS_ACK, seq, W.encode_targets_ack(a)
    if kind == "telemetry":
        names = W.TELEMETRY_SAMPLE.names
        n = len(f["target_pa"].split(","))
        tm = np.zeros(n, dtype=W.TELEMETRY_SAMPLE)
        for k in names:
            conv = _f if W.TELEMETRY_SAMPLE[k].kind == "f" else _int
            tm[k] = [conv(v) for v in f[k].split(",")]
        return W.TELEMETRY, seq, W.encode_telemetry(_int(f["first"]), tm, _int(f["underruns"]))
    raise AssertionError(kind)


VECS = load_vectors()
FRAMES = [(n, k, f) for n, k, f in VECS if k not in ("crc", "cobs", "bad")]


def test_vectors_cover_every_kind():
    kinds = {k for _, k, _ in VECS}
    assert kinds >= {"crc", "cobs", "frame", "hello", "banner", "exchange", "reply", "settings", "settings_ack",
                     "stream", "stream_ack", "targets", "targets_ack", "telemetry",
                     "error", "bad"}


@pytest.mark.parametrize("name,kind,f", [v for v in VECS if v[1] in ("crc", "cobs")], ids=lambda v: str(v)[:30])
def test_python_checksums_and_cobs(name, kind, f):
    data = bytes.fromhex(f["data"])
    if kind == "crc":
        assert W.crc16(data) == _int(f["crc16"]) and W.crc32(data) == _int(f["crc32"])
    else:
        assert W.cobs_encode(data) == bytes.fromhex(f["cobs"])
        assert W.cobs_decode(bytes.fromhex(f["cobs"])) == data


@pytest.mark.parametrize("name,kind,f", FRAMES, ids=[v[0] for v in FRAMES])
def test_python_frames(name, kind, f):
    t, seq, payload = expected_frame(kind, f)
    wire_bytes = bytes.fromhex(f["wire"])
    assert W.encode_frame(t, seq, payload) == wire_bytes
    assert W.decode_frame(wire_bytes) == (t, seq, payload)
    if kind == "exchange":
        got = W.decode_exchange(payload)
        assert all(_same(a, _f(f[k]))
                   for a, k in zip(got, ("target", "measured", "excitation", "ceiling"), strict=False))
    if kind == "targets":
        first, e = W.decode_targets(payload)
        assert first == _int(f["first"])
        for col, key in (("target_pa", "target"), ("excitation_v", "excitation"), ("ceiling_v", "ceiling")):
            assert all(_same(float(a), _f(b)) for a, b in zip(e[col], f[key].split(","), strict=False))
    if kind == "targets_ack":
        a = W.decode_targets_ack(payload)
        assert (a.next, a.head, a.free, a.underruns) == tuple(_int(f[k]) for k in ("next", "head", "free", "underruns"))
    if kind == "telemetry":
        first, tm, under = W.decode_telemetry(payload)
        assert first == _int(f["first"]) and under == _int(f["underruns"])
        assert all(_same(float(a), _f(b)) for a, b in zip(tm["measured_pa"], f["measured_pa"].split(","), strict=False))
        assert [int(v) for v in tm["fault"]] == [_int(v) for v in f["fault"].split(",")]
    if kind == "reply":
        r = W.decode_exchange_reply(payload)
        assert _same(r.command_v, _f(f["command"])) and r.status == _int(f["status"]) and r.fault == _int(f["fault"])
    if kind == "banner":
        b = W.decode_banner(payload)
        assert b.board == f["board"] and b.build_id == f["build"]
    if kind == "settings":
        law, safety, h = W.decode_settings(payload)
        assert h == _int(f["hash"])
        corrupt = bytearray(payload)
        corrupt[10] ^= 1
        with pytest.raises(W.WireError) as e:
            W.decode_settings(bytes(corrupt))
        assert e.value.code == W.E_SETTINGS_HASH


@pytest.mark.parametrize("name,kind,f", [v for v in VECS if v[1] == "bad"], ids=lambda v: str(v)[:30])
def test_python_refuses_bad_frames(name, kind, f):
    with pytest.raises(W.WireError) as e:
        W.decode_frame(bytes.fromhex(f["wire"]))
    assert e.value.code == _int(f["expect"])


def test_python_reader_splits_a_stream():
    stream = b"".join(bytes.fromhex(f["wire"]) for _, _, f in FRAMES)
    r = W.FrameReader()
    blocks = []
    for i in range(0, len(stream), 7):  # arbitrary chunking
        blocks += r.feed(stream[i:i + 7])
    assert [W.decode_frame(b) for b in blocks] == [expected_frame(k, f) for _, k, f in FRAMES]


@pytest.mark.host_cc
@pytest.mark.parametrize("name,kind,f", FRAMES + [v for v in VECS if v[1] == "bad"], ids=lambda v: str(v)[:30])
def test_c_codec_through_the_host_library(hostlib, name, kind, f):
    wire_bytes = bytes.fromhex(f["wire"])
    rc, t, seq, payload = hostlib.c_frame_decode(wire_bytes[:-1])
    if kind == "bad":
        assert rc == _int(f["expect"])
        return
    assert rc == 0 and (t, seq, payload) == expected_frame(kind, f)
    assert hostlib.c_frame_encode(t, seq, payload) == wire_bytes


def _c_test_program():
    skip_unless("codec-test")
    return fwbuild.build("codec-test")


def test_c_test_program_passes_the_vectors():
    exe = _c_test_program()
    r = subprocess.run([str(exe), str(VECTORS)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 failures" in r.stdout


def test_c_test_program_fails_on_a_wrong_vector(tmp_path):
    """The C check can fail: one flipped wire byte in an exchange vector is reported."""
    exe = _c_test_program()
    lines = VECTORS.read_text().splitlines()
    for i, line in enumerate(lines):
        if line.startswith("exchange-typical"):
            head, hexwire = line.rsplit("wire=", 1)
            b = bytearray.fromhex(hexwire)
            b[10] = b[10] ^ 0x04 or 0x01
            lines[i] = head + "wire=" + b.hex()
    bad = tmp_path / "vectors.txt"
    bad.write_text("\n".join(lines) + "\n")
    r = subprocess.run([str(exe), str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "FAIL exchange-typical" in r.stdout
