"""(e) Processor-in-the-loop as a rig: ``artmouth firmware verify``, ``PilRig`` and link faults.

The firmware ELF in QEMU mps2-an500 regulates the simulated plant (stepped on the host by
artmouth.kernels.pil_plant) through the one engine; the same protocol on the simulated rig must
give the same DAC commands (within 1 LSB: in fact bit for bit), the same mean error (within
0.05 Pa) and the same trip in the same control period. Link faults between host and firmware
(corrupted bytes either way, a dropped frame, a stalled host, a firmware reset) must each be
detected, logged, and end the run aborted with the valve in its fail-safe state, without hanging
(every wait has a timeout; QEMU is killed). Skipped, with what to install, without the tools.
"""

from __future__ import annotations

import json
import os
import signal
import tempfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from fw_helpers import skip_unless

from artmouth.cli import main
from artmouth.firmware import wire as W

PROTOCOLS = Path(__file__).parent / "protocols"


@pytest.fixture(scope="module")
def pil_tools():
    skip_unless("pil-sh")
    from artmouth.firmware import build as fwbuild

    fwbuild.build("pil-sh")


def _verify(protocol, seconds=2.0, **kw):
    from artmouth.commands.firmware import verify

    return verify(str(protocol), seconds, **kw)


def _agrees(r):
    assert r["max_command_diff_lsb"] <= 1.0, r
    assert abs(r["mean_error_diff_pa"]) <= 0.05, r
    assert r["bit_identical"], "every control signal of every period, bit for bit"
    assert r["samples"] == r["sim"]["samples"] == r["pil"]["samples"] > 0
    assert r["link"]["crc_errors"] == 0 and r["link"]["timeouts"] == 0 and r["link"]["link_lost"] is None
    assert r["firmware"]["board"] == "mps2-an500-sh" and r["firmware"]["build_id"]


@pytest.mark.qemu
def test_verify_ramp_G4_cli_json(pil_tools):
    """The must-show: ``artmouth firmware verify ramp_G4.yaml --seconds 2 --json`` (the recorder sounding)."""
    r = CliRunner().invoke(main, ["firmware", "verify", "ramp_G4.yaml", "--seconds", "2", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    print({k: d[k] for k in ("max_command_diff_lsb", "mean_error_diff_pa", "samples", "wall_s",
                             "firmware_instructions_per_step")})
    _agrees(d)
    assert d["samples"] >= 50_000  # 2 s of trajectory (+ the 0.1 s closing log)
    assert d["acoustic"]["on"] and d["acoustic"]["bit_identical"]
    assert d["sim"]["status"] == d["pil"]["status"] == "complete"
    ins = d["firmware_instructions_per_step"]
    assert ins is None or 50 < ins < 19_200  # counted by the TCG plugin when it builds


@pytest.mark.qemu
def test_verify_hold_500Pa(pil_tools):
    r = _verify("hold_500Pa.yaml", 2.0, count_instructions=False)
    _agrees(r)
    assert r["trajectory_samples"] >= 50_000  # the wait_until_settled counts as its window: >= 2 s


@pytest.mark.qemu
def test_verify_a_drawn_plant(pil_tools):
    """The plant's stiction, sensor gain and offset, supply drift and the logged supply pressure: the same in
    the PIL plant (artmouth.kernels.pil_plant) as in the rig kernel, bit for bit."""
    r = _verify(PROTOCOLS / "drawn_plant.yaml", 2.0, count_instructions=False)
    _agrees(r)


@pytest.mark.qemu
@pytest.mark.parametrize("name,reason", [("trip_stuck_sensor", "sensor reading stuck"),
                                         ("trip_overpressure", "overpressure")])
def test_verify_a_trip_in_the_same_period(pil_tools, name, reason):
    r = _verify(PROTOCOLS / f"{name}.yaml", 2.0, count_instructions=False)
    _agrees(r)
    assert r["sim"]["trip"] is not None and r["sim"]["trip"]["reason"] == reason
    assert r["pil"]["trip"] == r["sim"]["trip"]  # same reason, same period, same value (bits)
    assert r["sim"]["status"] == r["pil"]["status"] == "aborted"


@pytest.mark.qemu
def test_verify_from_an_equilibrium_start(pil_tools, tmp_path):
    """start.equilibrium_pa: the host plant and the firmware's controller state (SET_STATE) start there."""
    p = tmp_path / "eq.yaml"
    p.write_text("version: 1\ncontroller: {type: adaptive}\nstart: {equilibrium_pa: 300.0}\n"
                 "trajectory:\n  - {type: hold, pressure_pa: 300.0, duration_s: 0.4}\n"
                 "safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 1000.0}\nseed: 5\n")
    _agrees(_verify(p, 0.4, count_instructions=False))


@pytest.mark.qemu
def test_protocol_run_target_pil_writes_the_same_schema(pil_tools, tmp_path):
    from artmouth.io import open_run

    out = {}
    for target in ("sim", "pil"):
        out[target] = tmp_path / f"{target}.mcap"
        r = CliRunner().invoke(main, ["protocol", "run", str(PROTOCOLS / "trip_overpressure.yaml"), "--target", target,
                                      "-o", str(out[target]), "--quiet"])
        assert r.exit_code == 3, r.output  # it trips: aborted
    sim, pil = open_run(out["sim"]), open_run(out["pil"])
    schema = lambda run: sorted((c.topic, c.schema, c.encoding, c.signals) for c in run.channels())  # noqa: E731
    assert sorted(sim.signals()) == sorted(pil.signals()) and schema(sim) == schema(pil)
    assert pil.metadata["rig"]["kind"] == "pil"
    fw = pil.metadata["rig"]["firmware"]
    assert fw["board"] == "mps2-an500-sh" and fw["build_id"] and fw["protocol_version"] == W.PROTOCOL_VERSION
    assert "frames_sent" in pil.metadata["rig"]["link"]
    ev = pil.events()
    fs = ev[ev["kind"] == "fail_safe"].to_dict("records")[0]
    assert fs["closed"] and fs["link"]["frames_sent"] > 17_000 and fs["link"]["crc_errors"] == 0
    assert fs["firmware"]["settings_hash"].startswith("0x")
    assert pil.run_end["status"] == sim.run_end["status"] == "aborted"
    a, b = sim.control_arrays(), pil.control_arrays()
    assert np.array_equal(a["command_v"], b["command_v"])


def test_missing_tools_is_one_error_line(monkeypatch, tmp_path):
    """No cross compiler or QEMU: one ``error:`` line naming what to install, exit 2 (no tools needed)."""
    from artmouth.firmware import build as fwbuild

    monkeypatch.setattr(fwbuild, "missing_tools", lambda target: ["arm-none-eabi-gcc", "qemu-system-arm"])
    for args in (["firmware", "verify", "ramp_G4.yaml", "--json"], ["firmware", "build"],
                 ["protocol", "run", "hold_500Pa.yaml", "--target", "pil", "-o", str(tmp_path / "x.mcap")]):
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 2, (args, r.output)
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:"), r.output
        assert "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm" in lines[0]


def test_unknown_target_is_refused():
    r = CliRunner().invoke(main, ["protocol", "run", "hold_500Pa.yaml", "--target", "serial:/dev/nothing"])
    assert r.exit_code == 2 and r.output.startswith("error: --target"), r.output


# ---------------------------------------------------------------- link faults
def _faulty_run(kind, transport, at, link_timeout_s=None, stall_s=1.5):
    """The link_hold protocol's first 0.3 s on a PilRig whose link gets one fault at host frame ``at``."""
    from artmouth.commands.firmware import truncate_plan
    from artmouth.engine import Collector, run
    from artmouth.engine.interrupts import StopFlag
    from artmouth.firmware.linkfaults import FaultyTransport, qmp_args
    from artmouth.firmware.rig import LinkLost, PilRig
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan

    plan = truncate_plan(make_plan(load_protocol(str(PROTOCOLS / "link_hold.yaml")).protocol), 0.3)
    if link_timeout_s is None:  # short only where a stall is the fault: elsewhere a loaded machine must not trip it
        link_timeout_s = 0.3 if kind == "stall" else 10.0
    d = tempfile.mkdtemp(prefix="artmouth-qmp-")
    qmp = os.path.join(d, "qmp")
    box = {}

    def wrap(t):
        box["t"] = FaultyTransport(t, kind, at, stall_s=stall_s, qmp=qmp)
        return box["t"]

    rig = PilRig(plan.rig, seed=1, transport=transport, reply_timeout_s=3.0, link_timeout_s=link_timeout_s,
                 wrap_transport=wrap, qemu_args=qmp_args(qmp) if kind == "reset" else ())
    keep = Collector(closing=True)
    raised = None
    try:
        rig.connect()
        proc = rig._qemu.proc
        try:
            run(plan, rig, [keep], stop=StopFlag())
        except LinkLost as exc:
            raised = exc
    finally:
        rig.stop()
        os.rmdir(d) if os.path.isdir(d) and not os.listdir(d) else None
    return rig, keep, raised, proc, box["t"]


def _ended_safe(rig, keep):
    assert keep.stopped is not None and keep.stopped.status == "aborted", keep.stopped
    fs = [e for e in keep.events if e["kind"] == "fail_safe"]
    assert fs and fs[0]["measured"] and fs[0]["closed"], fs
    assert fs[0]["command_v"] == rig.params.fail_safe_command_v
    last = keep.blocks[-1].control["command_v"]  # the closing log: the fail-safe command throughout
    assert np.all(last[-100:] == rig.params.fail_safe_command_v)


@pytest.mark.qemu
@pytest.mark.parametrize("kind,transport,needle", [
    ("corrupt", "semihosting", "CRC mismatch"),              # the firmware's CRC check: ERROR frame
    ("corrupt_reply", "semihosting", "CRC mismatch"),        # the host's CRC check
    pytest.param("drop", "semihosting", "no frame from the firmware",  # the reply timeout
                 marks=[pytest.mark.realtime, pytest.mark.slow]),
    pytest.param("stall", "semihosting", "host-side link watchdog",  # semihosting: the firmware's SysTick cannot see it
                 marks=[pytest.mark.realtime, pytest.mark.slow]),
    ("reset", "uart", "restarted"),                          # QMP system_reset: a boot banner mid-run
])
def test_link_fault_is_detected_and_ends_fail_safe(pil_tools, kind, transport, needle):
    if transport == "uart":
        skip_unless("pil")
    rig, keep, raised, proc, t = _faulty_run(kind, transport, at=5 + (300 if transport == "uart" else 2000))
    assert t.injected_at is not None
    assert raised is not None and needle in str(raised), raised  # LinkLost: the engine aborted, then re-raised
    assert needle in keep.stopped.reason and "fail-safe" in keep.stopped.reason
    assert any("link lost" in line and needle in line for line in rig.log), rig.log  # logged
    _ended_safe(rig, keep)
    assert proc.poll() is not None and rig._qemu is None  # QEMU killed
    t_s = np.concatenate([b.t_s for b in keep.blocks])  # every period logged once, none lost to the failure
    assert np.array_equal(t_s, np.arange(t_s.size) / rig.control_rate_hz)
    lost_at = int(str(raised).split("(period ")[1].split(")")[0])
    cmd = np.concatenate([b.control["command_v"] for b in keep.blocks])
    assert np.all(cmd[lost_at:] == rig.params.fail_safe_command_v)  # from the failing period on
    assert rig.link_statistics()["link_lost"]
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_stalled_host_trips_the_firmware_link_watchdog(pil_tools):
    """Over UART0 the firmware's SysTick runs while it waits: no frame for 0.3 s -> its fault "link lost"."""
    skip_unless("pil")
    rig, keep, raised, proc, t = _faulty_run("stall", "uart", at=5 + 100, stall_s=1.5)
    assert raised is None
    assert keep.stopped.reason.startswith("safety: link lost"), keep.stopped.reason
    trip = [e for e in keep.events if e["kind"] == "safety_trip"]
    assert trip and trip[0]["reason"] == "link lost"
    assert any("firmware fault: link lost" in line for line in rig.log), rig.log
    assert rig.link_statistics()["error_frames"] >= 1  # the unsolicited LINK_LOST error frame
    _ended_safe(rig, keep)
    assert proc.poll() is not None  # stopped cleanly at the end


@pytest.mark.qemu
@pytest.mark.realtime
def test_ctrl_c_mid_run_ends_fail_safe(pil_tools):
    """SIGINT (the engine's flag) during a PIL run: interrupted, the firmware's CLOSE, the valve closed."""
    from artmouth.commands.firmware import truncate_plan
    from artmouth.engine import Collector, Subscriber, run
    from artmouth.engine.interrupts import StopFlag
    from artmouth.firmware.rig import PilRig
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan

    plan = truncate_plan(make_plan(load_protocol(str(PROTOCOLS / "link_hold.yaml")).protocol), 0.5)
    stop = StopFlag()

    class CtrlC(Subscriber):
        n = 0

        def block(self, block, segment):
            self.n += 1
            if self.n == 20:
                stop.signum = signal.SIGINT

    rig = PilRig(plan.rig, seed=1)
    keep = Collector(closing=True)
    try:
        res = run(plan, rig, [keep, CtrlC()], stop=stop)
    finally:
        rig.stop()
    assert res.status == "interrupted" and res.exit_code == 130
    assert rig._closed  # the firmware acknowledged CLOSE
    _ended_safe_interrupted = [e for e in keep.events if e["kind"] == "fail_safe"][0]
    assert _ended_safe_interrupted["closed"]
    assert np.all(keep.blocks[-1].control["command_v"][-100:] == rig.params.fail_safe_command_v)


# ---------------------------------------------------------------- bad firmware, bad settings
class _Rewrite:
    """A transport that rewrites whole frames: ``tx(type, seq, payload)`` / ``rx(...)`` return new payloads."""

    def __init__(self, t, tx=None, rx=None):
        from artmouth.firmware import wire as W

        self.t, self.tx, self.rx, self.W = t, tx, rx, W
        self.reader = W.FrameReader()

    def write(self, data):
        if self.tx is not None:
            ftype, seq, payload = self.W.decode_frame(data)
            data = self.W.encode_frame(ftype, seq, self.tx(ftype, payload))
        self.t.write(data)

    def read(self, timeout_s):
        data = self.t.read(timeout_s)
        if self.rx is None or not data:
            return data
        out = b""
        for block in self.reader.feed(data):
            ftype, seq, payload = self.W.decode_frame(block)
            out += self.W.encode_frame(ftype, seq, self.rx(ftype, payload))
        return out

    def close(self):
        self.t.close()


def _connect_and_arm(wrap):
    from artmouth.firmware.rig import PilRig
    from artmouth.plant.parameters import RigParameters
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings

    rig = PilRig(RigParameters(), seed=0, wrap_transport=wrap, reply_timeout_s=3.0)
    try:
        rig.configure(resolve_settings(controller_preset("adaptive"), RigParameters()))
        rig.warm_up()
    finally:
        qemu = rig._qemu
        rig.stop()
    return rig, qemu


@pytest.mark.qemu
def test_a_settings_hash_mismatch_is_refused(pil_tools):
    """A settings frame altered on the way (its CRC-16 recomputed, so only the hash can tell): the firmware
    echoes the hash of what it received, the host refuses to run."""
    from artmouth.firmware import wire as W
    from artmouth.firmware.rig import FirmwareMismatch

    def tx(ftype, payload):
        if ftype != W.SETTINGS:
            return payload
        b = bytearray(payload)
        b[4] ^= 0x01  # the lowest bit of the first law parameter
        return bytes(b)

    with pytest.raises(FirmwareMismatch, match="settings hash"):
        _connect_and_arm(lambda t: _Rewrite(t, tx=tx))


@pytest.mark.qemu
def test_a_protocol_version_mismatch_is_refused(pil_tools):
    from artmouth.firmware import wire as W
    from artmouth.firmware.rig import FirmwareMismatch

    def rx(ftype, payload):
        if ftype != W.BANNER:
            return payload
        return (W.PROTOCOL_VERSION + 1).to_bytes(2, "little") + payload[2:]

    with pytest.raises(FirmwareMismatch, match=f"protocol {W.PROTOCOL_VERSION + 1}"):
        _connect_and_arm(lambda t: _Rewrite(t, rx=rx))


@pytest.mark.qemu
def test_a_stale_firmware_is_refused(pil_tools, monkeypatch):
    from artmouth.firmware import build as fwbuild
    from artmouth.firmware.rig import FirmwareMismatch

    real = fwbuild.build
    monkeypatch.setattr(fwbuild, "build_id", lambda fw_dir=None: "0123456789abcdef")
    monkeypatch.setattr(fwbuild, "build", lambda target, fw_dir=None: real(target, fw_dir))
    with pytest.raises(FirmwareMismatch, match="rebuild"):
        _connect_and_arm(None)


@pytest.mark.qemu
def test_firmware_build_command(pil_tools):
    r = CliRunner().invoke(main, ["firmware", "build", "--board", "pil"])
    assert r.exit_code == 0, r.output
    assert "pil-sh:" in r.output and "artmouth-pil.elf" in r.output


def test_pil_rig_is_a_rig_and_needs_no_tools_to_exist():
    """The class implements the interface; constructing it starts nothing (QEMU starts at connect/warm_up)."""
    from artmouth.firmware.rig import PilRig
    from artmouth.rig.interface import Rig

    rig = PilRig()
    assert isinstance(rig, Rig) and rig._qemu is None
    assert rig.describe()["kind"] == "pil" and rig.safety_status() is None
    rig.close_valve()  # no link yet: nothing to send, never raises
    with pytest.raises(Exception, match="fault.type"):
        rig.inject("no_such_fault")


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_a_link_loss_finishes_the_run_file(pil_tools, tmp_path, monkeypatch):
    """``run_protocol(target="pil")`` with a reply dropped mid-run: LinkLost (exit code 3) reaches the caller
    after the engine finished the MCAP file (status aborted, the reason, the valve measured closed)."""
    from artmouth.firmware import rig as fwrig
    from artmouth.firmware.linkfaults import FaultyTransport
    from artmouth.io import open_run
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    def make(plan, seed, target="pil", instrument=None):
        rig = fwrig.PilRig(plan.rig, seed=seed, instrument=instrument, reply_timeout_s=2.0,
                           wrap_transport=lambda t: FaultyTransport(t, "drop", at_frame=5 + 3000))
        rig.connect()
        return rig

    monkeypatch.setattr(fwrig, "make_pil_rig", make)
    out = tmp_path / "lost.mcap"
    with pytest.raises(fwrig.LinkLost) as e:
        run_protocol(load_protocol(str(PROTOCOLS / "link_hold.yaml")), output=out, target="pil")
    assert e.value.exit_code == 3 and "no frame from the firmware" in str(e.value)
    run = open_run(out)
    assert run.run_end["status"] == "aborted" and "no frame from the firmware" in run.run_end["reason"]
    ev = run.events()
    fs = ev[ev["kind"] == "fail_safe"].to_dict("records")[0]
    assert fs["closed"] and fs["link"]["timeouts"] == 1 and fs["link"]["link_lost"]
    assert run.metadata["rig"]["kind"] == "pil"


@pytest.mark.qemu
@pytest.mark.realtime
def test_a_slow_start_re_arms_and_keeps_a_close(pil_tools):
    """A long pause between the settings and the first period (compilation, subscribers) re-sends the
    settings instead of tripping the link watchdog; the run is still the simulated rig's, bit for bit;
    a close asked for before the first period stays latched through that re-arm."""
    import time

    from artmouth.firmware.rig import PilRig
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    target = np.full(2000, 400.0)
    sim = SimulatedRig(seed=2)
    sim.configure(resolve_settings(controller_preset("adaptive"), sim.model))
    ref = sim.run_block(target).control["command_v"]
    for close in (False, True):
        rig = PilRig(seed=2, link_timeout_s=0.2)
        try:
            rig.configure(resolve_settings(controller_preset("adaptive"), sim.model))
            rig.warm_up()
            if close:
                rig.close_valve()
            time.sleep(0.3)
            out = rig.run_block(target).control["command_v"]
        finally:
            rig.stop()
        assert any("settings sent again" in line for line in rig.log), rig.log
        if close:
            assert np.all(out[1:] == rig.params.fail_safe_command_v)
        else:
            assert np.array_equal(out, ref)
