"""The serial rig's costs: the board-mode period against the bare control step, and a run on the virtual board.

- the firmware's board-mode period in streaming (ring lookup, the control step, the telemetry sample;
  ``am_app_period`` of ``src/app.c``) against the same period in setpoint mode (the control step on the
  latest EXCHANGE setpoint), both as C loops of the host library on x86-64 on the same readings (the
  commands are checked equal), median of 15 runs of 5 000 (the ring holds 5 120) periods in the same process: the ratio
  estimates what streaming adds per period (x86 time is not M7 cycles; the M7 count of the
  control step is ~283 instructions, bench_firmware.py);
- ``artmouth protocol run serial_hold.yaml --target serial:PTY`` against ``artmouth firmware
  virtual-board`` (real time): the board's periods/s and lag, the link statistics, the bytes per period.

    python bench/bench_serial.py [--no-run] [--quick]

``--quick``: 3 repeats of the period cost and 500 periods per instruction count (a smoke run of every
part; the run on the virtual board is the same, 1.5 s of real time). The count needs QEMU and the cross
compiler, and is skipped (said so) without them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import IO, cast

import numpy as np

from artmouth.firmware import build as fwbuild
from artmouth.firmware import hostlib as H
from artmouth.firmware import wire as W

ROOT = Path(__file__).resolve().parents[1]
HOLD = ROOT / "tests/firmware/protocols/serial_hold.yaml"


def _settings():
    from artmouth.firmware.rig import safety_params
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    sim = SimulatedRig(seed=1)
    sim.configure(resolve_settings(controller_preset("adaptive"), sim.model))
    return sim._cp, safety_params(sim._q, link_timeout=0.0)


def period_cost(n: int = 5000, repeats: int = 15, decimation: int = 10) -> dict:
    cp, sp = _settings()
    rng = np.random.default_rng(0)
    meas = 500.0 + rng.normal(0.0, 1.0, n)
    app = H.HostApp(lockstep=False)
    reader = W.FrameReader()
    seq = [0]

    def req(t, p):
        out = app.feed(W.encode_frame(t, seq[0], p))
        seq[0] += 1
        return reader.feed(out)

    req(W.HELLO, W.encode_hello())
    req(W.SETTINGS, W.encode_settings(cp, sp))
    stream, bare = [], []
    for _ in range(repeats):
        # setpoint mode (no stream: the EXCHANGE's latest setpoint): the control period alone
        req(W.SETTINGS, W.encode_settings(cp, sp))
        req(W.EXCHANGE, W.encode_exchange(500.0, 0.0, 0.0, 10.0))
        t0 = time.perf_counter()
        ref = app.periods(meas)
        bare.append((time.perf_counter() - t0) / n)
        # streaming: the same periods through the ring, the telemetry samples included
        req(W.SETTINGS, W.encode_settings(cp, sp))
        req(W.STREAM, W.encode_stream(decimation, 1))
        entries = -(-n // decimation)
        for k in range(0, entries, 39):
            m = min(39, entries - k)
            req(W.TARGETS, W.encode_targets(k, np.full(m, 500.0), np.zeros(m), np.full(m, 10.0)))
        t0 = time.perf_counter()
        got = app.periods(meas)
        stream.append((time.perf_counter() - t0) / n)
        assert np.array_equal(got, ref)  # the same commands, bit for bit
        while app.poll():
            pass
    s, b = statistics.median(stream), statistics.median(bare)
    return {"stream_ns_per_period": s * 1e9, "control_ns_per_period": b * 1e9, "ratio": s / b}


def qemu_period_count(n: int = 5000, decimation: int = 10) -> dict | None:
    """Instructions per board-mode period on the Cortex-M7 (QEMU mps2-an500, TCG plugin), streaming vs setpoint.

    A temporary copy of firmware/ is built with two bench-only edits (the sources are not touched): the
    semihosting HAL runs in board mode and runs one timer period (``am_app_period``, reading 500 Pa plus a
    0.1 Pa step pattern) per HEARTBEAT-sized frame it receives once the host says so, and the linker puts
    ``am_app_period`` (with the ring and telemetry code inlined in it) inside the counted range next to the
    control code. Instructions per period = (range count with n periods - with 0) / n.
    """
    import shutil

    from artmouth.firmware.pil import FirmwareLink
    from artmouth.firmware.qemu import QemuSemihosting

    if fwbuild.missing_tools("pil-sh") or fwbuild.missing_tools("qemu"):
        return None
    plugin = fwbuild.build("plugin")
    cp, sp = _settings()
    with tempfile.TemporaryDirectory() as d:
        fw = Path(d) / "firmware"
        shutil.copytree(ROOT / "firmware", fw, ignore=shutil.ignore_patterns("build"))
        hal = (fw / "hal/pil_mps2.c").read_text()
        hal = hal.replace("am_app_init(&app, BOARD, io_write, 1);", "am_app_init(&app, BOARD, io_write, 0);")
        loop = "        for (int i = 0; i < (int)sizeof buf - left; i++)\n            am_app_rx_byte(&app, buf[i]);"
        assert loop in hal
        hal = hal.replace(loop, """        for (int i = 0; i < (int)sizeof buf - left; i++) {
            am_app_rx_byte(&app, buf[i]);
        if (app.frames_ok != bench_seen) { /* bench: a frame after the GET_STATE marker runs one period */
            bench_seen = app.frames_ok;
            if (bench_on) {
                am_app_period(&app, 500.0 + 0.1 * (double)(bench_k++ & 7u));
                am_app_poll(&app);
            } else if (app.ctrl.configured && app.stream.state != AM_STREAM_ARMED && bench_marker++ == 1) {
                bench_on = 1;
            }
        }
        }""")
        hal = hal.replace("static am_app app;",
                          "static am_app app;\nstatic uint32_t bench_seen, bench_on, bench_k, bench_marker;")
        (fw / "hal/pil_mps2.c").write_text(hal)
        ld = (fw / "hal/mps2_an500.ld").read_text()
        ld = ld.replace("        *control.o(.text .text.*)\n",
                        "        *control.o(.text .text.*)\n        *app.o(.text.am_app_period)\n")
        (fw / "hal/mps2_an500.ld").write_text(ld)
        r = subprocess.run(["make", "-C", str(fw), "pil-sh"], capture_output=True, text=True)
        if r.returncode:
            raise RuntimeError(r.stderr[-2000:])
        elf = fw / "build/pil-sh/artmouth-pil-sh.elf"
        syms = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
        addr = {ln.split()[2]: int(ln.split()[0], 16) for ln in syms.splitlines() if len(ln.split()) == 3}
        lo, hi = addr["__control_start"], addr["__control_end"]

        def count(mode: str, periods: int) -> int:
            out = Path(d) / f"counts-{mode}-{periods}"
            q = QemuSemihosting(elf, cpu=None, plugin=f"{plugin},start={lo:#x},end={hi:#x},out={out}")
            try:
                link = FirmwareLink(q, timeout_s=60.0)
                link.wait_banner()
                link.hello()
                link.configure(cp, sp)
                if mode == "stream":
                    link.request(W.STREAM, W.encode_stream(decimation, 1), W.STREAM_ACK)
                    entries = -(-n // decimation)  # the same frames whatever ``periods``
                    for k in range(0, entries, 39):
                        m = min(39, entries - k)
                        link.request(W.TARGETS, W.encode_targets(k, np.full(m, 500.0), np.zeros(m),
                                                                 np.full(m, 10.0)), W.TARGETS_ACK)
                else:
                    link.exchange(500.0, 0.0, 0.0, 10.0)
                link.heartbeat()  # the marker (in stream mode the first TARGETS frame already was)
                last = None
                for _ in range(periods + 1):  # each runs one period after its reply
                    last = link.send(W.HEARTBEAT)
                while True:  # drain the replies (and telemetry) up to the last one; no fault allowed
                    ftype, seq, payload = link._next_frame(30.0)
                    if ftype == W.HEARTBEAT_ACK and seq == last:
                        hb = W.decode_heartbeat_ack(payload)
                        break
                assert hb["fault"] == 0, hb
                link.stop()
            finally:
                q.close()
            return int(dict(ln.split() for ln in out.read_text().splitlines())["control"])

        res = {}
        for mode in ("setpoint", "stream"):
            res[mode] = (count(mode, n) - count(mode, 0)) / n
    return {"setpoint_insn_per_period": res["setpoint"], "stream_insn_per_period": res["stream"],
            "stream_pct_of_480mhz": 100.0 * res["stream"] / (480e6 / 25e3)}


def virtual_board_run() -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with tempfile.TemporaryDirectory() as d:
        link, status, out = os.path.join(d, "board"), os.path.join(d, "board.json"), os.path.join(d, "r.mcap")
        vb = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "firmware", "virtual-board", "--link", link,
                               "--status", status, "--protocol", str(HOLD), "--seed", "4"],
                              stdout=subprocess.PIPE, text=True, env=env)
        try:
            assert cast(IO[str], vb.stdout).readline().startswith("ready")  # stdout=PIPE
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "artmouth.cli", "protocol", "run", str(HOLD), "--target",
                                f"serial:{link}", "-o", out, "--quiet"], capture_output=True, text=True, env=env)
            wall = time.perf_counter() - t0
        finally:
            vb.terminate()
            vb.wait(10)
        from artmouth.io import open_run

        run = open_run(out)
        ev = run.events()
        fs = ev[ev["kind"] == "fail_safe"].to_dict("records")[0]
        run_end = cast(dict, run.run_end)  # the run ended (fail-safe): its run_end record is in the file
        return {"status": run_end["status"], "cli_wall_s": wall, "board": json.load(open(status)),
                "link": fs["link"], "stream": run.metadata["rig"]["stream"], "stdout": r.stdout.strip(),
                "reason": run_end["reason"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-run", action="store_true", help="only the period cost")
    ap.add_argument("--quick", action="store_true", help="3 repeats, 500 counted periods (a smoke run)")
    a = ap.parse_args()
    repeats, counted = (3, 500) if a.quick else (15, 5000)
    c = period_cost(repeats=repeats)
    print(f"board-mode streaming period {c['stream_ns_per_period']:.1f} ns vs setpoint mode "
          f"{c['control_ns_per_period']:.1f} ns (x86-64 host library, median of {repeats}): ratio {c['ratio']:.2f}")
    q = qemu_period_count(counted)
    if q is None:
        print("QEMU or the cross compiler missing: no instruction count")
    else:
        print(f"Cortex-M7 (QEMU, TCG plugin): {q['stream_insn_per_period']:.0f} instructions per streaming period vs "
              f"{q['setpoint_insn_per_period']:.0f} in setpoint mode = {q['stream_pct_of_480mhz']:.2f} % of a 480 MHz "
              f"period (19 200 cycles), if one instruction is about one cycle")
    if a.no_run:
        return
    r = virtual_board_run()
    b, lk, st = r["board"], r["link"], r["stream"]
    print(f"virtual board: {b['periods']} periods in {b['wall_s']:.2f} s = {b['periods_per_s']:.0f} periods/s "
          f"(nominal {b['nominal_periods_per_s']:.0f}), max lag {b['max_lag_periods']} periods, clock paused "
          f"{b['clock_pauses']} times ({b['clock_paused_s']:.3f} s: the process was not scheduled)")
    print(f"run: {r['status']} {r['reason']}; {lk['telemetry_samples']} samples, {lk['entries_sent']} entries, frames "
          f"{lk['frames_sent']} sent / {lk['frames_received']} received, CRC errors {lk['crc_errors']}, resends "
          f"{lk['resends']}, underruns {lk['underruns']}, ack latency worst {lk['worst_latency_s'] * 1e3:.1f} ms "
          f"mean {lk['mean_latency_s'] * 1e3:.2f} ms")
    print(f"bytes per board period: board->host {st['board_to_host_bytes_per_period']:.2f} "
          f"({100 * st['board_to_host_load']:.0f} % of 921 600 baud), host->board "
          f"{st['host_to_board_bytes_per_period']:.2f} ({100 * st['host_to_board_load']:.0f} %)")


if __name__ == "__main__":
    main()
