"""The firmware's cost: instructions per control step in QEMU, and lockstep speed.

- instructions per control step, counted by a TCG plugin (firmware/tools/insn_count.c) on the
  Cortex-M7 code the linker groups between __control_start and __control_end (law, safety layer,
  period pipeline), and for the whole lockstep period (frame in, COBS, CRC, step, frame out,
  UART interrupts; the 1 ms SysTick's idle share subtracted), with the share of a 480 MHz M7's
  19 200 cycles per 40 us period. Instructions are not cycles: the M7 dual-issues simple
  instructions, a double-precision divide takes ~30 cycles (one per step in the adaptive and
  pole-compensating schedules), flash wait states and cache misses add; treat the count as a
  rough estimate of cycles, within about a factor of two;
- lockstep steps/s and round trips over UART0 (QEMU -serial stdio) and over Arm semihosting,
  QEMU and the host pinned to one core (taskset), median of three runs;
- the host library's step time (the same C on x86-64).

    python bench/bench_firmware.py [--steps 5000] [--no-speed] [--quick]

``--quick``: one case and 500 periods per count, the PilRig's first 0.2 s, one lockstep run per
transport (a smoke run of every part: its figures are noisier). Needs QEMU and the cross compiler.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import cast

import numpy as np

from artmouth.firmware import build as fwbuild
from artmouth.firmware.hostlib import HostLaw
from artmouth.firmware.pil import FirmwareLink, PilController
from artmouth.firmware.qemu import QemuSemihosting, QemuUart
from artmouth.firmware.rig import safety_params
from artmouth.kernels import loop as K
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg
from artmouth.regulate.resolve import resolve_settings
from artmouth.rig import RigParameters, SimulatedRig

CYCLES_480 = 480e6 / 25e3  # 19 200 cycles per control period

CASES = {
    "fixed, 3 kPa step": ("fixed", tg.constant(3000.0, 0.4)),
    "adaptive, 3 kPa step": ("adaptive", tg.constant(3000.0, 0.4)),
    "adaptive-dither (notch), ramp": ("adaptive-dither", tg.ramp(0.0, 3000.0, 0.4)),
    "pole-compensating, ramp": ("pole-compensating", tg.ramp(0.0, 3000.0, 0.4)),
}


def record(preset: str, target) -> dict:
    rig = SimulatedRig(RigParameters(), seed=0)
    rig.configure(resolve_settings(controller_preset(preset), rig.model))
    cp, cs = rig._cp.copy(), rig._cs.copy()
    t = np.concatenate(list(target.blocks(rig.control_rate_hz, 1 << 20)))
    blk = rig.run_block(t)
    q = rig._q
    sp = safety_params(q)
    return {"cp": cp, "cs": cs, "sp": sp, "target": t, "measured": blk.control["pm_measured_pa"],
            "ceiling": float(rig._x[K.X_CMD_CEIL]), "command": blk.control["command_v"]}


def control_range(elf: Path) -> tuple[int, int]:
    syms = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    addr = {line.split()[2]: int(line.split()[0], 16) for line in syms.splitlines() if len(line.split()) == 3}
    return addr["__control_start"], addr["__control_end"]


def counted_run(elf: Path, plugin: Path, r: dict, n: int, transport=QemuUart) -> tuple[int, int, float]:
    """(total, control) instructions and the wall time of a run of n lockstep periods."""
    lo, hi = control_range(elf)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "counts"
        q = transport(elf, cpu=0, plugin=f"{plugin},start={lo:#x},end={hi:#x},out={out}")
        t0 = time.perf_counter()
        try:
            pil = PilController(FirmwareLink(q, timeout_s=60.0), r["cp"], r["sp"], law_state=r["cs"])
            if n:
                res = pil.run_block(r["target"][:n], r["measured"][:n], ceiling_v=r["ceiling"])
                assert np.array_equal(res["command_v"], r["command"][:n]), "PIL commands differ from the rig's"
            pil.stop()
            wall = time.perf_counter() - t0
        finally:
            q.close()
        counts = dict(line.split() for line in out.read_text().splitlines())
    return int(counts["total"]), int(counts["control"]), wall


def idle_rate(elf: Path, plugin: Path, seconds: float = 1.0) -> float:
    """Instructions per second the firmware runs while waiting (SysTick wake-ups)."""
    lo, hi = control_range(elf)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "counts"
        q = QemuUart(elf, cpu=0, plugin=f"{plugin},start={lo:#x},end={hi:#x},out={out}")
        FirmwareLink(q).wait_banner()
        time.sleep(seconds)
        q.close()
        a = int(dict(line.split() for line in out.read_text().splitlines())["total"])
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "counts"
        q = QemuUart(elf, cpu=0, plugin=f"{plugin},start={lo:#x},end={hi:#x},out={out}")
        FirmwareLink(q).wait_banner()
        time.sleep(2 * seconds)
        q.close()
        b = int(dict(line.split() for line in out.read_text().splitlines())["total"])
    return max(b - a, 0) / seconds


def speed(make_transport, r: dict, n: int, runs: int = 3) -> tuple[float, float]:
    """Median lockstep steps/s and round trip (us) of ``runs`` runs of ``n`` periods."""
    rates, rtts = [], []
    for _ in range(runs):
        with make_transport() as t:
            link = FirmwareLink(t, timeout_s=60.0)
            pil = PilController(link, r["cp"], r["sp"], law_state=r["cs"])
            t0 = time.perf_counter()
            pil.run_block(r["target"][:n], r["measured"][:n], ceiling_v=r["ceiling"])
            rates.append(n / (time.perf_counter() - t0))
            pil.stop()
            rtts.append(1e6 / rates[-1])
    return statistics.median(rates), statistics.median(rtts)


def whole_ramp() -> None:
    """The paper's 120 s sweep 0 -> 3 kPa -> 0 with adaptive-dither: firmware in QEMU vs the rig, every period."""
    r = record("adaptive-dither", tg.up_down_ramp(0.0, 3000.0, 60.0, 60.0))
    n = len(r["target"])
    sh = cast(Path, fwbuild.build("pil-sh"))  # pil-sh has an artifact
    t0 = time.perf_counter()
    with QemuSemihosting(sh, cpu=0) as t:
        pil = PilController(FirmwareLink(t, timeout_s=60.0), r["cp"], r["sp"], law_state=r["cs"])
        out = {"command_v": np.empty(n)}
        block = 250_000
        for a in range(0, n, block):
            out["command_v"][a:a + block] = pil.run_block(r["target"][a:a + block], r["measured"][a:a + block],
                                                          ceiling_v=r["ceiling"])["command_v"]
        pil.stop()
    wall = time.perf_counter() - t0
    diff = np.abs(out["command_v"] - r["command"]) / (20.0 / 2**16)
    same = np.array_equal(out["command_v"].view(np.uint64), r["command"].view(np.uint64))
    print(f"\nwhole 120 s ramp over semihosting: {n} periods in {wall:.0f} s ({n / wall:.0f} steps/s), "
          f"max |command - rig| = {diff.max():.3g} LSB, bit-identical: {same}")


def pil_rig(protocol: str = "ramp_G4.yaml", seconds: float = 2.0) -> None:
    """The PilRig through the engine (``artmouth firmware verify``): the firmware closes the loop on the
    simulated plant (recorder sounding), compared with the simulated rig; instructions counted on the way."""
    from artmouth.commands.firmware import verify

    r = verify(protocol, seconds)
    ins = r["firmware_instructions_per_step"]
    print(f"\nPilRig, {protocol} first {seconds:g} s over semihosting: {r['samples']} periods in {r['wall_s']:.2f} s "
          f"({r['periods_per_s']:.0f} periods/s, engine + plant + link), max |command diff| "
          f"{r['max_command_diff_lsb']:g} LSB, mean error diff {r['mean_error_diff_pa']:g} Pa, "
          f"bit-identical: {r['bit_identical']}")
    if ins is not None:
        print(f"  control step {ins:.0f} instructions = {r['percent_of_480mhz_period']:.2f} % of 19 200 cycles; "
              f"whole period (link included) {r['firmware_instructions_per_period_total']:.0f} = "
              f"{100 * r['firmware_instructions_per_period_total'] / CYCLES_480:.1f} %")
    print(f"  link: worst round trip {1e3 * r['link']['worst_latency_s']:.2f} ms, "
          f"mean {1e6 * r['link']['mean_latency_s']:.0f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--no-speed", action="store_true", help="skip the lockstep speed runs")
    ap.add_argument("--no-pil-rig", action="store_true", help="skip the PilRig verify run")
    ap.add_argument("--whole", action="store_true",
                    help="also the paper's whole 120 s up/down ramp (3 M periods) in lockstep over semihosting")
    ap.add_argument("--quick", action="store_true",
                    help="one case, 500 periods, the PilRig's first 0.2 s, one lockstep run each (a smoke run)")
    args = ap.parse_args()
    n = 500 if args.quick else args.steps
    cases = dict(list(CASES.items())[2:3]) if args.quick else CASES
    runs = 1 if args.quick else 3
    elf, plugin = cast(Path, fwbuild.build("pil")), cast(Path, fwbuild.build("plugin"))  # both have an artifact
    print(f"firmware {elf.name}, build {fwbuild.build_id()}; {n} lockstep periods per run")
    idle = idle_rate(elf, plugin)
    print(f"idle (SysTick) {idle:.0f} instructions/s, subtracted from the whole-period counts\n")
    print(f"{'case':34s} {'control insn/step':>17s} {'% of 19200':>10s} {'whole period':>13s} {'% of 19200':>10s}")
    recs = {}
    for name, (preset, target) in cases.items():
        r = recs[name] = record(preset, target)
        tot0, ctl0, w0 = counted_run(elf, plugin, r, 0)
        tot1, ctl1, w1 = counted_run(elf, plugin, r, n)
        ctl = (ctl1 - ctl0) / n
        whole = (tot1 - tot0 - idle * (w1 - w0)) / n
        print(f"{name:34s} {ctl:17.1f} {100 * ctl / CYCLES_480:9.2f}% {whole:13.0f} {100 * whole / CYCLES_480:9.1f}%")

    r = recs["adaptive-dither (notch), ramp"]
    sh = cast(Path, fwbuild.build("pil-sh"))
    tot0, ctl0, _ = counted_run(sh, plugin, r, 0, QemuSemihosting)
    tot1, ctl1, _ = counted_run(sh, plugin, r, n, QemuSemihosting)
    print(f"{'  same, over semihosting':34s} {(ctl1 - ctl0) / n:17.1f} {'':10s} {(tot1 - tot0) / n:13.0f} "
          f"{100 * (tot1 - tot0) / n / CYCLES_480:9.1f}%  (no byte interrupts; SysTick share not subtracted)")
    law = HostLaw(r["cp"], r["cs"])
    t, m = np.tile(r["target"], 10), np.tile(r["measured"], 10)
    t0 = time.perf_counter()
    law.run(t, m)
    print(f"\nhost library (x86-64): {1e9 * (time.perf_counter() - t0) / len(t):.0f} ns per law step")

    if not args.no_pil_rig:
        pil_rig(seconds=0.2 if args.quick else 2.0)
    if args.no_speed:
        return
    me = os.sched_getaffinity(0)
    core = min(me)
    os.sched_setaffinity(0, {core})  # QEMU and the host on one core (the design note's finding)
    try:
        print(f"\nlockstep, QEMU and host pinned to core {core} (median of {runs}):")
        rate, rtt = speed(lambda: QemuUart(elf, cpu=core), r, n, runs)
        print(f"  UART0 -serial stdio : {rate:8.0f} steps/s  ({rtt:.0f} us per period)")
        sh = cast(Path, fwbuild.build("pil-sh"))
        rate, rtt = speed(lambda: QemuSemihosting(sh, cpu=core), r, 5 * n, runs)
        print(f"  semihosting FIFOs   : {rate:8.0f} steps/s  ({rtt:.0f} us per period)")
    finally:
        os.sched_setaffinity(0, me)
    if args.whole:
        whole_ramp()
    print(f"\nload average now: {os.getloadavg()[0]:.1f} (other work on this machine slows the lockstep figures)")


if __name__ == "__main__":
    main()
