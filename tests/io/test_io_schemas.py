"""Protobuf wire format and descriptors built by hand with numpy."""

import struct

import numpy as np
import pytest

from artmouth.io import schemas as S


def test_varint_known_values():
    assert S.varint(0) == b"\x00"
    assert S.varint(1) == b"\x01"
    assert S.varint(300) == b"\xac\x02"
    assert S.varint(2**64 - 1) == b"\xff" * 9 + b"\x01"
    with pytest.raises(ValueError):
        S.varint(-1)


def test_descriptor_round_trip_and_field_numbers():
    spec = S.control_spec()
    back = S.MessageSpec.from_descriptor_set(spec.descriptor_set(), "artmouth.ControlBlock")
    assert back == spec
    assert spec.field("start_index").number == 1 and spec.field("sample_rate_hz").number == 2
    assert {f.name: f.number for f in spec.array_fields} == S.CONTROL_FIELD_NUMBERS
    with pytest.raises(S.WireError):
        S.MessageSpec.from_descriptor_set(spec.descriptor_set(), "artmouth.Nope")


def test_unknown_signal_gets_free_number():
    spec = S.control_spec(("target_pa", "new_signal"))
    assert spec.field("new_signal").number == 32


def test_block_encoding_is_packed_protobuf():
    codec = S.BlockCodec(S.acoustic_spec())
    a = np.array([1.0, -2.5, np.nan], np.float32)
    data = codec.encode(7, 50_000.0, {"p_acoustic_pa": a})
    # field 1 varint 7, field 2 fixed64 50000.0, field 3 length 12 + raw floats
    assert data == b"\x08\x07" + b"\x11" + struct.pack("<d", 50_000.0) + b"\x1a\x0c" + a.tobytes()
    start, rate, arrays = codec.decode(data)
    assert (start, rate) == (7, 50_000.0)
    assert arrays["p_acoustic_pa"].tobytes() == a.tobytes()


def test_decoder_accepts_unpacked_elements_and_skips_unknown_fields():
    codec = S.BlockCodec(S.acoustic_spec())
    data = b"\x08\x05" + b"\x1d" + struct.pack("<f", 1.5) + b"\x1d" + struct.pack("<f", 2.5) + b"\xa0\x06\x01"
    start, _, arrays = codec.decode(data)
    assert start == 5 and arrays["p_acoustic_pa"].tolist() == [1.5, 2.5]


def test_float64_field_supported():
    spec = S.MessageSpec("X", (S.Field("start_index", 1, "uint64"), S.Field("sample_rate_hz", 2, "double"),
                               S.Field("v", 3, "repeated double")))
    spec = S.MessageSpec.from_descriptor_set(spec.descriptor_set(), "artmouth.X")
    codec = S.BlockCodec(spec)
    v = np.array([1e-300, np.pi])
    assert codec.decode(codec.encode(0, 1.0, {"v": v}))[2]["v"].tobytes() == v.tobytes()


def test_truncated_message_raises():
    codec = S.BlockCodec(S.acoustic_spec())
    data = codec.encode(1, 10.0, {"p_acoustic_pa": np.ones(4, np.float32)})
    with pytest.raises(S.WireError):
        codec.decode(data[:-3])


def test_telemetry_fixed_layout_and_generic_fallback():
    codec = S.TelemetryCodec(S.telemetry_spec())
    n = 4
    values = {f: np.arange(n, dtype=float) + i for i, f in enumerate(codec.fields)}
    raw = codec.encode_many(values)
    assert len(raw) == n * codec.message_size
    msgs = [raw[i * codec.message_size : (i + 1) * codec.message_size] for i in range(n)]
    fast = codec.decode_fixed(np.frombuffer(raw, np.uint8).reshape(n, -1))
    slow = codec.decode_many(msgs + [b"\x09" + struct.pack("<d", 9.0)])  # a short message: generic path
    for f in codec.fields:
        assert np.array_equal(fast[f], slow[f][:n])
        assert np.array_equal(fast[f], values[f].astype(codec.spec.field(f).dtype))
    assert slow["t_s"][n] == 9.0 and np.isnan(slow["error_pa"][n])
