"""Board streaming in the firmware's protocol engine (src/app.c, host build, board mode): STREAM, the
ring of target entries (indexed by entry, out of order and resent entries accepted, late ones refused),
one entry per `decimation` timer periods, TELEMETRY blocks, the underrun rule (hold, count, latch
after link_timeout periods) and the bit-identity of the streamed periods with the firmware's period."""

from __future__ import annotations

import numpy as np
import pytest
from fw_helpers import LAW_CASES, bits, record, safety_params_from_rig

from artmouth.firmware import wire as W

D = 5  # board periods per entry in these tests


@pytest.fixture(scope="module")
def rec():
    rig, s, t, _ = LAW_CASES["step-3kpa-adaptive"]
    r = record(rig, s, t)
    r["sp"] = safety_params_from_rig(r["q"])
    return r


class Board:
    """The host library's app in board mode, with frame helpers."""

    def __init__(self, hostlib, rec, link_timeout=0, decimation=D, prefill=4):
        self.app = hostlib.HostApp(lockstep=False)
        self.reader = W.FrameReader()
        self.seq = 0
        sp = rec["sp"].copy()
        sp[W.SAFETY_FIELDS.index("link_timeout")] = link_timeout
        self.sp = sp
        assert self.request(W.HELLO, W.encode_hello())[0] == W.BANNER
        assert W.decode_settings_ack(self.request(W.SETTINGS, W.encode_settings(rec["cp"], sp))[2])[1]
        t, _, p = self.request(W.STREAM, W.encode_stream(decimation, prefill))
        assert t == W.STREAM_ACK, W.decode_error(p)
        self.ack = W.decode_stream_ack(p)

    def request(self, ftype, payload):
        out = self.reader.feed(self.app.feed(W.encode_frame(ftype, self.seq, payload)))
        self.seq += 1
        assert len(out) == 1, out
        return W.decode_frame(out[0])

    def targets(self, first, target, ceiling=10.0):
        t = np.atleast_1d(np.asarray(target, dtype=np.float64))
        ft, _, p = self.request(W.TARGETS, W.encode_targets(first, t, np.zeros_like(t), np.full(t.shape, ceiling)))
        assert ft == W.TARGETS_ACK, W.decode_error(p)
        return W.decode_targets_ack(p)

    def periods(self, measured):
        cmds, tm = [], []
        for m in measured:
            cmds.append(self.app.period(m))
            for frame in self.reader.feed(self.app.poll()):
                ftype, seq, payload = W.decode_frame(frame)
                assert ftype == W.TELEMETRY and seq == 0
                tm.append(W.decode_telemetry(payload))
        return np.array(cmds), tm


@pytest.mark.host_cc
def test_stream_needs_settings_and_valid_values(hostlib, rec):
    app = hostlib.HostApp(lockstep=False)
    reader = W.FrameReader()
    (f,) = reader.feed(app.feed(W.encode_frame(W.STREAM, 0, W.encode_stream(10, 8))))
    t, _, p = W.decode_frame(f)
    assert t == W.ERROR and W.decode_error(p)[0] == W.E_NOT_CONFIGURED
    b = Board(hostlib, rec)
    for dec, pre in ((0, 8), (10, 0), (10, b.ack["capacity"] + 1)):
        t, _, p = b.request(W.STREAM, W.encode_stream(dec, pre))
        assert t == W.ERROR and W.decode_error(p)[0] == W.E_STREAM
    assert b.ack["capacity"] == 512 and b.ack["per_frame"] == 16


@pytest.mark.host_cc
def test_the_ring_is_indexed_by_entry(hostlib, rec):
    b = Board(hostlib, rec, prefill=4)
    a = b.targets(2, [300.0, 300.0])  # out of order: 2..3 before 0..1
    assert (a.next, a.head, a.accepted) == (0, 0, 2) and not a.status & W.ST_STREAMING
    a = b.targets(0, [100.0, 200.0])
    assert (a.next, a.accepted, a.free) == (4, 2, 512 - 4) and a.status & W.ST_STREAMING  # prefill reached
    a = b.targets(1, [200.0])  # a resend of an entry already there: accepted again, nothing changes
    assert a.next == 4 and a.accepted == 1
    a = b.targets(4 + 512, [1.0])  # beyond the ring
    assert a.accepted == 0
    cmds, _ = b.periods(rec["measured_pa"][:3 * D])  # three entries run
    a = b.targets(0, [999.0, 999.0])  # late: those entries ran
    assert a.accepted == 0 and a.head == 3 and a.next == 4


@pytest.mark.host_cc
def test_streamed_periods_equal_the_firmware_period_and_telemetry_reports_them(hostlib, rec):
    """Entries of D periods: the commands are the firmware's control period on the held setpoints, bit for bit;
    one telemetry sample per entry (its last period; float32 of the float64 values), 16 per frame."""
    n_entries = 40
    targets = np.linspace(0.0, 3000.0, n_entries).astype(np.float32).astype(np.float64)
    b = Board(hostlib, rec, prefill=n_entries)
    for k in range(0, n_entries, 16):
        b.targets(k, targets[k:k + 16], ceiling=rec["ceiling_v"][1])
    n = n_entries * D
    meas = rec["measured_pa"][:n]
    cmds, tm = b.periods(meas)
    c = hostlib.HostControl(rec["cp"], b.sp)
    ref = c.run(np.repeat(targets, D), meas, ceiling_v=np.float32(rec["ceiling_v"][1]).astype(np.float64))
    assert np.array_equal(bits(cmds), bits(ref["command_v"]))
    assert [first for first, _, _ in tm] == [0, 16]  # the third block (8 of 16) is not full yet
    s = np.concatenate([x for _, x, _ in tm])
    last = np.arange(32) * D + D - 1
    assert np.array_equal(s["command_v"], ref["command_v"][last].astype(np.float32))
    assert np.array_equal(s["measured_pa"], meas[last].astype(np.float32))
    assert np.array_equal(s["target_pa"], targets[:32].astype(np.float32))
    assert np.array_equal(s["k_hat"], ref["k_hat"][last].astype(np.float32))
    assert np.all(s["status"] & W.ST_STREAMING) and not np.any(s["status"] & W.ST_UNDERRUN)


@pytest.mark.host_cc
def test_an_underrun_holds_counts_and_latches_after_link_timeout(hostlib, rec):
    """The ring runs dry: the last setpoints are held, each empty entry counted and flagged; heartbeats keep the
    link watchdog quiet, but link_timeout periods of underrun latch fault 7 (fail-safe), reported once."""
    timeout = 7 * D
    b = Board(hostlib, rec, link_timeout=timeout, prefill=2)
    b.targets(0, [500.0, 600.0])
    cmds, _ = b.periods(rec["measured_pa"][:2 * D])
    assert b.app.stream_info()["underruns"] == 0
    fed = []
    for k in range(10):  # 10 entries' worth of periods with no targets, a heartbeat every entry
        t, _, p = b.request(W.HEARTBEAT, b"")
        assert t == W.HEARTBEAT_ACK
        c, _ = b.periods(rec["measured_pa"][2 * D + k * D:3 * D + k * D])
        fed.append(c)
    info = b.app.stream_info()
    assert info["underruns"] == 10 and info["fault"] == W.FAULT_UNDERRUN
    c = hostlib.HostControl(rec["cp"], b.sp)
    ref = c.run(np.r_[np.full(D, 500.0), np.full(11 * D, 600.0)], rec["measured_pa"][:12 * D],
                ceiling_v=10.0)["command_v"]
    got = np.concatenate([cmds] + fed)
    trip = 2 * D + timeout - 1  # the period at which the underrun has lasted link_timeout periods
    assert np.array_equal(bits(got[:trip]), bits(ref[:trip]))  # held: the controller kept regulating at 600
    assert np.all(got[trip:] == -10.0)
    a = b.targets(12, [600.0])
    assert a.fault == W.FAULT_UNDERRUN and a.status & W.ST_FAULT and a.underruns == 10
    (frame,) = b.reader.feed(b.app.tick(0))
    ftype, _, payload = W.decode_frame(frame)
    assert ftype == W.ERROR and W.decode_error(payload)[:1] == (W.E_LINK_LOST,) and W.decode_error(payload)[2] == 7


@pytest.mark.host_cc
def test_telemetry_carries_the_underrun_flag(hostlib, rec):
    b = Board(hostlib, rec, prefill=1)
    b.targets(0, [100.0])
    _, tm = b.periods(rec["measured_pa"][:16 * D])
    (first, s, under), = tm
    assert first == 0 and under == 15
    assert not s["status"][0] & W.ST_UNDERRUN and np.all(s["status"][1:] & W.ST_UNDERRUN)
    assert np.all(s["target_pa"] == 100.0)  # held
