"""The firmware's protocol engine (src/app.c, host build): handshake, settings hash, exchange,
errors, sequence gaps, heartbeat, close, stop, link watchdog. Same code as in the PIL ELF."""

from __future__ import annotations

import numpy as np
import pytest
from fw_helpers import LAW_CASES, bits, record, safety_params_from_rig

from artmouth.firmware import wire as W


@pytest.fixture(scope="module")
def rec():
    rig, s, t, _ = LAW_CASES["step-3kpa-adaptive"]
    r = record(rig, s, t)
    r["sp"] = safety_params_from_rig(r["q"])
    return r


@pytest.fixture()
def link(hostlib):
    from artmouth.firmware.pil import FirmwareLink
    from artmouth.firmware.qemu import HostAppTransport

    lk = FirmwareLink(HostAppTransport(), timeout_s=1.0)
    lk.wait_banner()
    return lk


@pytest.mark.host_cc
def test_handshake(link, hostlib):
    b = link.hello()
    assert b.protocol_version == W.PROTOCOL_VERSION and b.board == "host"
    assert b.build_id == hostlib.load().am_host_build_id().decode()
    from artmouth.firmware import build

    assert b.build_id == build.build_id()  # the host recomputes the id the Makefile compiled in


def test_settings_hash_echoed(link, rec):
    link.hello()
    h = link.configure(rec["cp"], rec["sp"])
    assert h == W.settings_hash(rec["cp"], rec["sp"])


def test_corrupt_settings_refused(link, rec):
    link.hello()
    payload = bytearray(W.encode_settings(rec["cp"], rec["sp"]))
    payload[20] ^= 0x10
    seq = link.send(W.SETTINGS, bytes(payload))
    fw_hash, accepted, reason = W.decode_settings_ack(link.receive(W.SETTINGS_ACK, seq))
    assert not accepted and reason == W.E_SETTINGS_HASH
    assert fw_hash == W.crc32(bytes(payload[4:-4]))  # it echoes what it computed


def test_invalid_settings_refused(link, rec):
    from artmouth.firmware.pil import FirmwareError

    bad = rec["cp"].copy()
    bad[3], bad[4] = 5.0, 1.0  # umin > umax
    with pytest.raises(FirmwareError) as e:
        link.configure(bad, rec["sp"])
    assert e.value.code == W.E_SETTINGS_INVALID


@pytest.mark.host_cc
def test_exchange_equals_host_control(link, rec, hostlib):
    link.hello()
    link.configure(rec["cp"], rec["sp"])
    link.set_law_state(rec["cs"])
    n = 500
    got = [link.exchange(rec["target_pa"][k], rec["measured_pa"][k], 0.0, rec["ceiling_v"][k]) for k in range(n)]
    c = hostlib.HostControl(rec["cp"], rec["sp"])
    c.set_law_state(rec["cs"])
    ref = c.run(rec["target_pa"][:n], rec["measured_pa"][:n], ceiling_v=rec["ceiling_v"][:n])
    assert np.array_equal(bits(np.array([g.command_v for g in got])), bits(ref["command_v"]))
    assert np.array_equal(bits(np.array([g.k_hat for g in got])), bits(ref["k_hat"]))
    assert all(g.status & W.ST_RUNNING for g in got)
    st = link.get_state()
    assert np.array_equal(bits(st["law"]), bits(c.state()["law"])) and st["index"] == n


@pytest.mark.parametrize("what,code", [("crc", W.E_CRC), ("unknown", W.E_UNKNOWN_TYPE), ("length", W.E_LENGTH),
                                       ("unconfigured", W.E_NOT_CONFIGURED), ("version", W.E_VERSION),
                                       ("cobs", W.E_FRAMING), ("too-long", W.E_TOO_LONG)])
def test_error_frames(link, what, code):
    from artmouth.firmware.pil import FirmwareError

    if what == "crc":
        raw = bytes([W.HEARTBEAT]) + link.seq.to_bytes(4, "little")
        bad_crc = (W.crc16(raw) ^ 0x0101).to_bytes(2, "little")
        link.t.write(W.cobs_encode(raw + bad_crc) + b"\x00")
    elif what == "unknown":
        link.send(0x55, b"")
    elif what == "length":
        link.send(W.EXCHANGE, b"\x01\x02")
    elif what == "unconfigured":
        link.send(W.EXCHANGE, W.encode_exchange(0.0, 0.0, 0.0, 1.0))
    elif what == "version":
        link.send(W.HELLO, W.encode_hello(99))
    elif what == "cobs":
        link.t.write(b"\x05\x11\x22\x00")
    else:
        link.t.write(b"\x55" * (W.WIRE_MAX + 5) + b"\x00")
    with pytest.raises(FirmwareError) as e:
        link.receive(W.HEARTBEAT_ACK, None)
    assert e.value.code == code
    assert link.heartbeat()["frames_ok"] >= 1  # and the link goes on


def test_sequence_gap_flagged(link, rec):
    link.hello()
    link.configure(rec["cp"], rec["sp"])
    r = link.exchange(0.0, 0.0, 0.0, 5.0)
    assert not r.status & W.ST_SEQ_GAP
    link.seq += 3  # three frames "lost"
    r = link.exchange(0.0, 0.1, 0.0, 5.0)
    assert r.status & W.ST_SEQ_GAP
    r = link.exchange(0.0, 0.2, 0.0, 5.0)
    assert not r.status & W.ST_SEQ_GAP  # reported once


def test_close_then_rearm(link, rec):
    link.hello()
    link.configure(rec["cp"], rec["sp"])
    assert link.exchange(1000.0, 0.0, 0.0, 5.0).command_v > -10.0
    status, fault = link.close_valve()
    assert status & W.ST_CLOSED and fault == 0
    r = link.exchange(1000.0, 0.0, 0.0, 5.0)
    assert r.command_v == -10.0 and not r.status & W.ST_RUNNING
    link.configure(rec["cp"], rec["sp"])  # new settings re-arm, like Rig.configure
    assert link.exchange(1000.0, 0.0, 0.0, 5.0).status & W.ST_RUNNING


def test_stop(link, rec):
    from artmouth.firmware.pil import FirmwareError

    link.hello()
    link.configure(rec["cp"], rec["sp"])
    status, _ = link.stop()
    assert status & W.ST_CLOSED
    with pytest.raises(FirmwareError) as e:  # after a stop the firmware needs new settings
        link.exchange(0.0, 0.0, 0.0, 5.0)
    assert e.value.code == W.E_NOT_CONFIGURED


def test_link_watchdog_reports_and_fails_safe(link, rec):
    link.hello()
    sp = rec["sp"].copy()
    sp[W.SAFETY_FIELDS.index("link_timeout")] = 250  # 10 ms
    link.configure(rec["cp"], sp)
    assert link.exchange(1000.0, 0.0, 0.0, 5.0).status & W.ST_RUNNING
    link.t.tick(200)
    assert link.exchange(1000.0, 0.0, 0.0, 5.0).fault == 0  # a frame resets the watchdog
    link.t.tick(249)
    assert link.heartbeat()["fault"] == 0
    link.t.tick(250)
    r = link.exchange(1000.0, 0.0, 0.0, 5.0)
    assert link.async_errors and link.async_errors[0][0] == W.E_LINK_LOST
    assert r.fault == W.FAULT_LINK_LOST and r.command_v == -10.0 and r.status & W.ST_LINK_LOST


@pytest.mark.host_cc
def test_board_mode_periods_use_the_latest_setpoints(hostlib, rec):
    """Board mode (the Nucleo's): EXCHANGE sets target/excitation/ceiling, the timer's periods use the ADC reading."""
    app = hostlib.HostApp(lockstep=False)
    reader = W.FrameReader()

    def request(ftype, payload, seq):
        out = reader.feed(app.feed(W.encode_frame(ftype, seq, payload)))
        assert len(out) == 1
        return W.decode_frame(out[0])

    assert app.period(100.0) == -10.0  # before settings: the fail-safe command
    assert request(W.HELLO, W.encode_hello(), 0)[0] == W.BANNER
    sp = rec["sp"].copy()
    sp[W.SAFETY_FIELDS.index("link_timeout")] = 100
    t, _, p = request(W.SETTINGS, W.encode_settings(rec["cp"], sp), 1)
    assert W.decode_settings_ack(p)[1]
    t, _, p = request(W.SET_STATE, W.encode_law_state(rec["cs"]), 2)
    n = 50
    ceiling = rec["ceiling_v"][1]
    t, _, p = request(W.EXCHANGE, W.encode_exchange(rec["target_pa"][0], 12345.0, 0.0, ceiling), 3)
    first = W.decode_exchange_reply(p)
    assert first.command_v == -10.0  # the reply carries the last period's result: none run yet
    got = [app.period(rec["measured_pa"][k]) for k in range(n)]  # 50 timer periods, ADC readings
    c = hostlib.HostControl(rec["cp"], sp)
    c.set_law_state(rec["cs"])
    ref = c.run(np.full(n, rec["target_pa"][0]), rec["measured_pa"][:n], ceiling_v=ceiling)
    assert np.array_equal(bits(np.array(got)), bits(ref["command_v"]))  # measured 12345 in the frame was ignored
    t, _, p = request(W.EXCHANGE, W.encode_exchange(rec["target_pa"][0], 0.0, 0.0, ceiling), 4)
    assert bits(np.array([W.decode_exchange_reply(p).command_v]))[0] == bits(np.array([got[-1]]))[0]
    # the watchdog counts the timer's periods: 100 without a frame -> link lost, fail-safe
    for _ in range(99):
        app.period(rec["measured_pa"][n])
    assert app.period(rec["measured_pa"][n]) == -10.0
    (frame,) = reader.feed(app.tick(0))  # the board's main loop reports it once
    ftype, _, payload = W.decode_frame(frame)
    assert ftype == W.ERROR and W.decode_error(payload)[0] == W.E_LINK_LOST
    assert app.tick(0) == b""
