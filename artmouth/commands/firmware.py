"""``artmouth firmware``: build the controller firmware, and verify it processor-in-the-loop.

``verify`` runs the first seconds of a protocol twice through the one engine: on the simulated
rig (the numba control law and safety layer) and on :class:`artmouth.firmware.rig.PilRig` (the
Cortex-M7 firmware in QEMU, one frame per control period, against the same simulated plant on
the host, same seed), and compares them sample by sample.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import cast

import click
import numpy as np

from artmouth.commands.oneline import OneLineGroup
from artmouth.errors import ArtmouthError, ParameterError

CYCLES_480 = 480e6 / 25e3  #: cycles of a 480 MHz M7 per 40 us control period
BOARDS = {"pil": ("pil-sh", "pil"), "nucleo-h743": ("nucleo-h743",)}


@click.group(cls=OneLineGroup)
def firmware() -> None:
    """The 25 kHz controller as Cortex-M7 firmware: build, verify in QEMU (processor-in-the-loop)."""


@firmware.command("build")
@click.option("--board", type=click.Choice(sorted(BOARDS)), default="pil", show_default=True,
              help="pil: the QEMU mps2-an500 ELFs (semihosting and UART0); nucleo-h743: the lab board's ELF and .bin.")
def build_command(board: str) -> None:
    """Cross-compile the firmware with arm-none-eabi-gcc (make in firmware/)."""
    from artmouth.firmware import build as fwbuild

    for target in BOARDS[board]:
        path = fwbuild.build(target)
        size = path.stat().st_size if path else 0
        click.echo(f"{target}: {path} ({size} B), build id {fwbuild.build_id()}")
        if target == "nucleo-h743":
            elf = cast(Path, path)  # the nucleo-h743 target builds an ELF
            click.echo(f"  flash: st-flash write {elf.with_suffix('.bin')} 0x08000000")


# ---------------------------------------------------------------------------------- verify
def truncate_plan(plan, seconds: float):
    """The plan's first ``seconds``: later segments dropped, the crossing one cut. A wait_until_settled
    counts as its settling window (it may last longer, up to its timeout, which is shortened to what is
    left): the run lasts at least ``seconds`` unless it ends early (a trip)."""
    from artmouth.regulate.targets import PiecewiseLinear

    period = 1.0 / plan.rig.loop.control_rate_hz
    if not seconds >= period:
        raise ParameterError("--seconds", seconds, f"at least one control period, {period:g} s (a comparison "
                             "needs a sample of each run)")
    out, t = [], 0.0
    for seg in plan.segments:
        left = seconds - t
        if left <= 1e-12:
            break
        least = seg.duration_s if seg.target is not None else min(seg.settle.window_s, seg.duration_s)
        if least <= left and (seg.target is not None or seg.duration_s <= left):
            out.append(seg)
            t += least
            continue
        if seg.target is None and least <= left:
            out.append(dataclasses.replace(seg, settle=seg.settle.model_copy(update={"timeout_s": left})))
            t += least
            continue
        if seg.target is not None:
            times = [float(x) for x in seg.target.times_s if x < left]
            ps = [float(p) for x, p in zip(seg.target.times_s, seg.target.pressures_pa, strict=False) if x < left]
            end = float(seg.target.at(np.array([left]))[0])
            out.append(dataclasses.replace(seg, target=PiecewiseLinear(tuple(times + [left]), tuple(ps + [end]))))
        else:
            out.append(dataclasses.replace(seg, settle=seg.settle.model_copy(update={"timeout_s": left})))
        break
    return dataclasses.replace(plan, segments=out)


def _control_range(elf: Path) -> tuple[int, int] | None:
    try:
        syms = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    addr = {p[2]: int(p[0], 16) for p in (line.split() for line in syms.splitlines()) if len(p) == 3}
    if "__control_start" not in addr or "__control_end" not in addr:
        return None
    return addr["__control_start"], addr["__control_end"]


def _run(plan, rig, seed: int) -> dict:
    """One engine run into memory; a link loss still returns what was collected (and why it ended)."""
    from artmouth.engine import Collector, run
    from artmouth.engine.interrupts import StopFlag

    class Keep(Collector):
        closing_samples = 0

        def block(self, block, segment):
            if segment is None:
                self.closing_samples += block.n
            super().block(block, segment)

    keep = Keep(closing=True, acoustic=True)
    t0 = time.perf_counter()
    error = None
    try:
        result = run(plan, rig, [keep], metadata={"seed": seed}, stop=StopFlag())
        status, reason = result.status, result.reason
    except ArtmouthError as exc:  # e.g. the link lost: the engine ended the run safe, then re-raised
        error = str(exc)
        status = keep.stopped.status if keep.stopped else "aborted"
        reason = keep.stopped.reason if keep.stopped else error
    wall = time.perf_counter() - t0
    blocks = keep.blocks
    arrays = {k: np.concatenate([b.control[k] for b in blocks]) for k in blocks[0].control} if blocks else {}
    acoustic = np.concatenate([b.acoustic.get("p_acoustic_pa", np.zeros(0)) for b in blocks]) if blocks \
        else np.zeros(0)
    return {"arrays": arrays, "acoustic": acoustic, "status": status, "reason": reason, "error": error,
            "wall_s": wall, "trip": rig.safety_status(), "events": keep.events,
            "trajectory_samples": sum(b.n for b in blocks) - keep.closing_samples}


def verify(protocol: str, seconds: float = 2.0, *, transport: str = "semihosting", count_instructions: bool = True,
           seed: int | None = None) -> dict:
    """Run the protocol's first ``seconds`` on the simulated rig and on the PIL rig; compare them."""
    from artmouth.firmware import build as fwbuild
    from artmouth.firmware.rig import TRANSPORTS, PilRig
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan
    from artmouth.rig.factory import make_rig

    make_target = TRANSPORTS[transport][0]
    loaded = load_protocol(protocol)
    full = make_plan(loaded.protocol)
    plan = truncate_plan(full, seconds)  # the arguments are checked before the tools
    fwbuild.require_tools(make_target)  # one error line naming what to install
    seed = loaded.protocol.seed if seed is None else seed
    notes = []
    stalls = [f for f in loaded.protocol.faults if f.type == "stall" and f.at_s < seconds]
    if stalls:
        notes.append("the protocol stalls the host loop (fault 'stall'): the simulated rig has no link, the PIL "
                     "rig's link watchdog ends its run when the stall is longer than the link timeout")

    sim = make_rig(plan, seed, "sim")
    a = _run(plan, sim, seed)

    elf = fwbuild.build(make_target)
    qemu_args: tuple[str, ...] = ()
    counts_file = None
    tmp = None
    if count_instructions:
        rng = _control_range(cast(Path, elf))  # the PIL targets build an ELF
        try:
            plugin = fwbuild.build("plugin") if rng else None
        except ArtmouthError as exc:
            plugin = None
            notes.append(f"instruction counter not built: {exc}")
        if plugin is not None:
            tmp = tempfile.TemporaryDirectory(prefix="artmouth-verify-")
            counts_file = Path(tmp.name) / "counts"
            start, end = cast("tuple[int, int]", rng)  # the plugin is built only with a range
            qemu_args = ("-plugin", f"{plugin},arg=start={start:#x},arg=end={end:#x},arg=out={counts_file}")
    from artmouth.rig.instrument import seeded_copy

    inst = seeded_copy(plan.sounding_model, seed)  # the plan's recorder model, the rig's own copy
    pil = PilRig(plan.rig, seed=seed, instrument=inst, transport=transport, elf=elf, qemu_args=qemu_args,
                 model=plan.model, declared=plan.nominal_rig)
    try:
        pil.connect()
        b = _run(plan, pil, seed)
        identity, link = pil.firmware_identity(), pil.link_statistics()
    finally:
        pil.stop()  # STOP: the firmware exits, QEMU ends and the counter writes its file
    insn = None
    if counts_file is not None:
        for _ in range(50):
            if counts_file.exists() and counts_file.read_text().strip():
                break
            time.sleep(0.05)
        try:
            counts = dict(line.split() for line in counts_file.read_text().splitlines())
            periods = max(link["periods"], 1)
            insn = {"control": int(counts["control"]) / periods, "total": int(counts["total"]) / periods}
        except (OSError, KeyError, ValueError):
            notes.append("instruction counts not read (QEMU did not exit cleanly)")
        cast(tempfile.TemporaryDirectory, tmp).cleanup()  # made with counts_file

    lsb = 2.0 * plan.rig.dac.range_v / 2**plan.rig.dac.bits
    ca, cb = a["arrays"].get("command_v", np.zeros(0)), b["arrays"].get("command_v", np.zeros(0))
    n = min(ca.size, cb.size)
    diff = np.abs(ca[:n] - cb[:n]) / lsb
    ta, tb = a["trajectory_samples"], b["trajectory_samples"]
    m = min(ta, tb)

    def err(r):
        x = r["arrays"]
        return np.mean(x["pm_measured_pa"][:m] - x["target_pa"][:m]) if m else float("nan")

    same_bits = n > 0 and ca.size == cb.size and all(
        np.array_equal(a["arrays"][k], b["arrays"][k], equal_nan=True) for k in a["arrays"])
    trip = lambda t: None if t is None else {"reason": t["reason"], "t_s": t["t_s"],  # noqa: E731
                                              "period": int(round(t["t_s"] * plan.rig.loop.control_rate_hz)),
                                              "value": t["value"]}
    out = {
        "protocol": loaded.name, "seconds": seconds, "seed": seed, "transport": transport,
        "samples": int(n), "trajectory_samples": int(m),
        "max_command_diff_lsb": float(np.nanmax(diff)) if n else float("nan"),
        "mean_error_diff_pa": float(err(b) - err(a)) if m else float("nan"),
        "mean_error_sim_pa": float(err(a)), "mean_error_pil_pa": float(err(b)),
        "bit_identical": bool(same_bits),
        "acoustic": {"on": bool(a["acoustic"].size), "samples": int(b["acoustic"].size),
                     "bit_identical": bool(np.array_equal(a["acoustic"], b["acoustic"]))},
        "sim": {"status": a["status"], "reason": a["reason"], "samples": int(ca.size), "wall_s": a["wall_s"],
                "trip": trip(a["trip"])},
        "pil": {"status": b["status"], "reason": b["reason"], "samples": int(cb.size), "wall_s": b["wall_s"],
                "trip": trip(b["trip"]), "error": b["error"]},
        "same_trip": trip(a["trip"]) == trip(b["trip"]),
        "wall_s": b["wall_s"],
        "periods_per_s": cb.size / b["wall_s"] if b["wall_s"] > 0 else float("nan"),
        "firmware_instructions_per_step": insn["control"] if insn else None,
        "firmware_instructions_per_period_total": insn["total"] if insn else None,
        "percent_of_480mhz_period": 100.0 * insn["control"] / CYCLES_480 if insn else None,
        "instruction_counter": "TCG plugin firmware/tools/insn_count.c on [__control_start, __control_end) "
                               "(law + safety + period pipeline), averaged over the run" if insn else None,
        "firmware": identity, "link": link, "notes": notes,
    }
    return out


def _json_ready(x):
    """``x`` as strict JSON values: numpy scalars as numbers, a NaN or infinity (not measured) as null."""
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


@firmware.command("virtual-board")
@click.option("--link", type=click.Path(dir_okay=False), default=None,
              help="Create a symlink to the board's pseudo-terminal here (then --target serial:LINK).")
@click.option("--protocol", default=None, help="Take the plant's parameters (and instrument) from this protocol.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the plant's noise.")
@click.option("--speed", type=click.FloatRange(min=1e-3, max=100.0), default=1.0, show_default=True,
              help="The board's clock: periods per second / 25 000 (1 = real time).")
@click.option("--lib", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Another build of the host library (e.g. a firmware of another protocol version, for tests).")
@click.option("--fault", multiple=True, help="Link fault for tests: corrupt-rx:N, drop-rx:N, corrupt-telemetry:N, "
              "settings-bit.")
@click.option("--status", type=click.Path(dir_okay=False), default=None,
              help="Write the board's final state as JSON here when it ends (SIGTERM, Ctrl-C).")
def virtual_board_command(link, protocol, seed, speed, lib, fault, status):
    """A virtual board on a pseudo-terminal: the firmware's board-mode engine on its own clock against the
    simulated plant, for --target serial:PORT without hardware. Runs until Ctrl-C."""
    from artmouth.firmware import build as fwbuild
    from artmouth.firmware.virtual_board import VirtualBoard, serve

    params = instrument = None
    if protocol:
        from artmouth.commands.protocol import protocol_file
        from artmouth.protocol.loader import load_protocol
        from artmouth.protocol.plan import make_plan
        from artmouth.rig.factory import make_rig

        plan = make_plan(load_protocol(protocol_file(protocol)).protocol)
        params, instrument = plan.rig, make_rig(plan, seed, "sim").instrument
    if lib is None:
        fwbuild.build("host-lib")
    try:
        board = VirtualBoard(params, seed, instrument, speed=speed, lib=lib, faults=tuple(fault))
    except ValueError as exc:
        raise ArtmouthError(str(exc)) from None
    serve(board, link, status)


@firmware.command("verify")
@click.argument("protocol")
@click.option("--seconds", type=float, default=2.0, show_default=True,
              help="Run the protocol's first S seconds: at least one control period (40 us at 25 kHz), so that "
                   "both runs have a sample to compare; at most the protocol's length is run.")
@click.option("--transport", type=click.Choice(["semihosting", "uart"]), default="semihosting", show_default=True)
@click.option("--no-count", is_flag=True, help="Do not count the firmware's instructions (TCG plugin).")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def verify_command(protocol, seconds, transport, no_count, as_json):
    """Run PROTOCOL's first seconds on the simulated rig and on the firmware in QEMU; compare sample by sample.

    Exit 0 when the commands agree within 1 LSB and the mean errors within 0.05 Pa, 1 otherwise.
    PROTOCOL as for `artmouth protocol run`: a bare name is ./protocols/NAME.yaml where one is.
    """
    from artmouth.commands.protocol import protocol_file

    r = verify(str(protocol_file(protocol)), seconds, transport=transport, count_instructions=not no_count)
    ok = r["max_command_diff_lsb"] <= 1.0 and abs(r["mean_error_diff_pa"]) <= 0.05 and r["same_trip"]
    if as_json:
        click.echo(json.dumps(_json_ready(r), indent=2, allow_nan=False))
    else:
        click.echo(f"{r['protocol']}: first {seconds:g} s, {r['samples']} samples; "
                   f"firmware {r['firmware'].get('board')} "
                   f"build {r['firmware'].get('build_id')} over {transport}")
        click.echo(f"  max |command diff|   {r['max_command_diff_lsb']:.3g} LSB"
                   + ("  (bit-identical run)" if r["bit_identical"] else ""))
        click.echo(f"  mean error diff      {r['mean_error_diff_pa']:.3g} Pa")
        for k in ("sim", "pil"):
            t = r[k]["trip"]
            click.echo(f"  {k:<4} {r[k]['status']:<9} {r[k]['samples']:>8} samples {r[k]['wall_s']:8.2f} s"
                       + (f"  trip: {t['reason']} at period {t['period']}" if t else ""))
        if r["firmware_instructions_per_step"] is not None:
            click.echo(f"  firmware             {r['firmware_instructions_per_step']:.0f} "
                       "instructions per control step "
                       f"({r['percent_of_480mhz_period']:.2f} % of a 480 MHz M7 period)")
        lk = r["link"]
        click.echo(f"  link                 {lk.get('frames_sent', 0)} frames out, {lk.get('crc_errors', 0)} CRC "
                   f"errors, worst latency {1e3 * lk.get('worst_latency_s', 0.0):.2f} ms")
        if r["pil"]["error"]:
            click.echo(f"  pil run ended by: {r['pil']['error']}")
        for note in r["notes"]:
            click.echo(f"  note: {note}")
        click.echo("agree" if ok else "DIFFER")
    if not ok:
        raise SystemExit(1)
