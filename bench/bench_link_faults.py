"""Link faults at every moment of a run on the emulated firmware: fault kind x frame -> how the run ends.

    python bench/bench_link_faults.py [--quick] [--seconds S] [--transport semihosting|uart] [--json FILE]

``--quick`` (the slow tier runs it): 4 drawn run frames instead of 20, over semihosting unless ``--transport``
is given (~10^4 periods/s: a few minutes in all, where UART0's ~10^3 periods/s take most of an hour on a loaded
machine), so without ``stall`` and ``reset`` and without the board's own output (``n/a``; the host plant's
valve closed is still required). The full sweep runs over UART.

One PIL run of ``tests/firmware/protocols/link_hold.yaml`` cut to ``--seconds``
(default 0.4 s: its ramp and the start of its hold, two segments) without a fault first: its census,
the type of every frame the host sends, splits them into phases:

- handshake: every frame before the first EXCHANGE (HELLO, SETTINGS, ...);
- run: the EXCHANGE frames of the trajectory, of which the first and the last of every segment plus
  20 drawn with a fixed seed (``--quick``: 4);
- clean-up: the frames from the one that carries the CLOSE on (the closing log's EXCHANGEs: its
  first and last; every other frame: all);
- after the record: the STOP that ``rig.stop()`` sends once the run's file is finished (its status
  already written: the row passes when the fail-safe state and the closing log were in the record).

Then one run per fault kind of :mod:`artmouth.firmware.linkfaults` (``stall`` and ``reset`` only
over UART, where the firmware's watchdog runs and QMP can reset the board) at each chosen frame.
A row holds the end status, whether the fail-safe state was observed at the end (the board's own
output, its emulated DAC register read through QEMU's monitor, :mod:`artmouth.firmware.board_output`,
and the host plant's measured opening 0: both in the ``fail_safe`` event), whether the closing log
is there (0.1 s of blocks after the close) or its absence is stated, and the reason. A row passes
when the run ends fail-safe, is not ``complete`` unless the fault was recovered without a lost
period (none is, in lockstep: no period can be replayed), and a run that ends aborted names the
link. One exception is stated: a host that stalls (or a board reset) before the HELLO or the
SETTINGS leaves the board unconfigured at its fail-safe output, with nothing running, and the run
then completes normally.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: artmouth, tests
from artmouth.commands.firmware import truncate_plan  # noqa: E402  (needs the path above)
from artmouth.engine import Collector, run  # noqa: E402  (needs the path above)
from artmouth.engine.interrupts import StopFlag  # noqa: E402  (needs the path above)
from artmouth.firmware import wire as W  # noqa: E402  (needs the path above)
from artmouth.firmware.linkfaults import KINDS, FaultyTransport, qmp_args  # noqa: E402  (needs the path above)
from artmouth.firmware.rig import LinkLost, PilRig  # noqa: E402  (needs the path above)
from artmouth.protocol.loader import load_protocol  # noqa: E402  (needs the path above)
from artmouth.protocol.plan import make_plan  # noqa: E402  (needs the path above)

PROTOCOL = Path(__file__).resolve().parents[1] / "tests" / "firmware" / "protocols" / "link_hold.yaml"
LINK_WORDS = ("link", "firmware", "CRC", "frame")  #: a reason naming the link fault names one of these
UART_ONLY = ("stall", "reset")


class Census:
    """A transport wrapper that records the type of every frame the host sends."""

    def __init__(self, transport):
        self.t, self.types = transport, []

    def write(self, data: bytes) -> None:
        self.types.append(W.cobs_decode(data.rstrip(b"\x00"))[0])
        self.t.write(data)

    def read(self, timeout_s: float) -> bytes:
        return self.t.read(timeout_s)

    def close(self) -> None:
        self.t.close()

    def __getattr__(self, name):
        return getattr(self.t, name)


def _plan(seconds: float):
    return truncate_plan(make_plan(load_protocol(str(PROTOCOL)).protocol), seconds)


def census(seconds: float, transport: str) -> tuple[list[int], list[int]]:
    """The host frames' types of a run without a fault, and the periods at which its segments start."""
    plan = _plan(seconds)
    box: dict[str, Census] = {}

    def wrap(t):
        box["c"] = Census(t)
        return box["c"]

    rig = PilRig(plan.rig, seed=1, transport=transport, reply_timeout_s=3.0, link_timeout_s=10.0, wrap_transport=wrap)
    keep = Collector(closing=True)
    try:
        rig.connect()
        run(plan, rig, [keep], stop=StopFlag())
    finally:
        rig.stop()
    starts = [int(e["t_s"] * rig.control_rate_hz + 0.5) for e in keep.events if e["kind"] == "segment_start"]
    return box["c"].types, starts


def choose_frames(types: list[int], segment_starts: list[int], n_random: int, seed: int = 1) -> list[tuple[str, int]]:
    """(phase, frame index) to fault, from the census."""
    ex = [i for i, t in enumerate(types) if t == W.EXCHANGE]
    close = next(i for i, t in enumerate(types) if t == W.CLOSE)
    run_ex = [i for i in ex if i < close]
    chosen = [("handshake", i) for i in range(ex[0])]
    bounds = sorted({*segment_starts, len(run_ex)})
    for a, b in zip(bounds[:-1], bounds[1:], strict=False):
        if a < b:
            chosen += [("run", run_ex[a]), ("run", run_ex[b - 1])]
    rng = np.random.default_rng(seed)
    chosen += [("run", int(i)) for i in rng.choice(run_ex, size=min(n_random, len(run_ex)), replace=False)]
    after = [i for i in range(close, len(types))]
    closing_ex = [i for i in after if types[i] == W.EXCHANGE]
    chosen += [("after the record" if types[i] == W.STOP else "clean-up", i) for i in after if types[i] != W.EXCHANGE]
    if closing_ex:
        chosen += [("clean-up", closing_ex[0]), ("clean-up", closing_ex[-1])]
    return sorted(set(chosen), key=lambda c: c[1])


@dataclass
class Row:
    kind: str
    phase: str
    frame: int
    frame_type: str
    status: str
    fail_safe_observed: bool
    board: str  #: the board's own output: "fail-safe" (its DAC register read), "NOT" or "n/a" (semihosting)
    closing_log: str  #: "present", or the absence stated ("absent, stated in the reason")
    names_link: bool
    reason: str
    wall_s: float
    ok: bool


def fault_run(kind: str, frame: int, seconds: float, transport: str) -> tuple[str, str, bool, str, bool, dict]:
    """One run with ``kind`` at host frame ``frame``: status, reason, fail-safe observed, closing log, whether the
    reason names the link, and the board's own output as observed (``fail_safe`` event's ``board``)."""
    plan = _plan(seconds)
    d = tempfile.mkdtemp(prefix="artmouth-qmp-")
    qmp = os.path.join(d, "qmp")
    link_timeout = 0.3 if kind == "stall" else 1.0  # the board's watchdog, waited for at the end
    rig = PilRig(plan.rig, seed=1, transport=transport, reply_timeout_s=2.0, link_timeout_s=link_timeout,
                 wrap_transport=lambda t: FaultyTransport(t, kind, frame, stall_s=1.0, qmp=qmp),
                 qemu_args=qmp_args(qmp) if kind == "reset" else ())
    keep = Collector(closing=True)
    try:
        try:
            rig.connect()
            run(plan, rig, [keep], stop=StopFlag())
        except LinkLost:
            pass
        except Exception as exc:  # noqa: BLE001  (a handshake fault: the rig refuses to start; recorded as such)
            if keep.stopped is None:
                rig.stop()  # QEMU stopped: the board's output observed on the way
                board = dict(rig._board or {})
                return "refused", f"{type(exc).__name__}: {exc}", board.get("observed") is not False, "no run", True, \
                    board
    finally:
        rig.stop()
        if os.path.isdir(d) and not os.listdir(d):
            os.rmdir(d)
    stopped = keep.stopped
    status, reason = (stopped.status, stopped.reason) if stopped is not None else ("none", "no end")
    fs = [e for e in keep.events if e["kind"] == "fail_safe"]
    board = (fs[-1].get("board") or {}) if fs else {}
    # the board's own output where it can be read (UART0), and the host plant's valve closed either way
    observed = bool(fs) and bool(fs[-1].get("closed")) and board.get("observed") is not False
    closing_s = (stopped.end_s - stopped.duration_s) if stopped is not None else 0.0
    log = "present" if closing_s >= 0.1 - 1.5 / rig.control_rate_hz else (
        "absent, stated" if "closing log" in reason else f"short ({closing_s * 1e3:.1f} ms), not stated")
    names = any(w in reason for w in LINK_WORDS)
    return status, reason, observed, log, names, board


def sweep(seconds: float, transport: str, n_random: int, kinds: tuple[str, ...]) -> list[Row]:
    types, starts = census(seconds, transport)
    frames = choose_frames(types, starts, n_random)
    print(f"census: {len(types)} host frames ({types.count(W.EXCHANGE)} EXCHANGE), {len(frames)} chosen")
    rows = []
    for kind in kinds:
        if kind in UART_ONLY and transport != "uart":
            continue
        for phase, frame in frames:
            t0 = time.perf_counter()
            status, reason, observed, log, names, board = fault_run(kind, frame, seconds, transport)
            ok = observed and status != "complete" and (status != "aborted" or names) and "not stated" not in log
            if status == "refused":
                ok = True  # the handshake failed: nothing ran, nothing opened
            if phase == "after the record":  # the STOP that rig.stop() sends once the run's file is finished
                ok = observed and log == "present"
            if kind in ("stall", "reset") and types[frame] in (W.HELLO, W.SETTINGS) and status == "complete":
                # a host late with (or a board reset before) its HELLO or SETTINGS: the board, not configured yet,
                # stays at its fail-safe output; nothing runs, nothing is lost, the handshake then goes through
                ok = observed
            seen = {True: "fail-safe", False: "NOT", None: "n/a"}[board.get("observed")]
            rows.append(Row(kind, phase, frame, W.TYPE_NAMES.get(types[frame], hex(types[frame])), status, observed,
                            seen, log, names, reason[:160], time.perf_counter() - t0, ok))
            r = rows[-1]
            print(f"{kind:<14}{phase:<17}{frame:>6} {r.frame_type:<10}{status:<11}{r.board:<10}"
                  f"{log:<28}{reason[:70]}{'' if ok else '   <-- FAIL'}", flush=True)
    return rows


# ------------------------------------------------------------------ the serial target (virtual board)
SERIAL_PROTOCOL = Path(__file__).resolve().parents[1] / "tests" / "firmware" / "protocols" / "serial_hold.yaml"
#: the fault kinds on a board, as the virtual board injects them (artmouth.firmware.virtual_board --fault)
SERIAL_KINDS = {"corrupt": "corrupt-rx", "drop": "drop-rx", "corrupt_reply": "corrupt-tx", "drop_reply": "drop-tx"}


def _serial_run(tmp: Path, fault: str | None) -> tuple[dict, dict]:
    """One run of SERIAL_PROTOCOL on a virtual board (with ``fault``): the run's end and fail_safe event, and the
    board's status (its received frames' types included)."""
    import select
    import signal
    import subprocess

    from artmouth.io import open_run
    from artmouth.runner import run_protocol

    link, status = str(tmp / "board"), tmp / "board.json"
    args = [sys.executable, "-m", "artmouth.cli", "firmware", "virtual-board", "--link", link, "--status", str(status),
            "--protocol", str(SERIAL_PROTOCOL), "--seed", "4"] + (["--fault", fault] if fault else [])
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        assert proc.stdout is not None
        if not select.select([proc.stdout], [], [], 180.0)[0] or not proc.stdout.readline().startswith("ready"):
            raise RuntimeError("the virtual board did not start")
        out = tmp / "run.mcap"
        end: dict = {"status": "refused", "reason": ""}
        fs: dict = {}
        try:
            run_protocol(load_protocol(str(SERIAL_PROTOCOL)), output=out, target=f"serial:{link}")
        except Exception as exc:  # noqa: BLE001  (refused before the run: nothing written)
            end["reason"] = f"{type(exc).__name__}: {exc}"
        if out.exists():
            run_ = open_run(out)
            end = dict(run_.run_end or {"status": "unfinished", "reason": "no run end"})
            ev = run_.events()
            rows = ev[ev["kind"] == "fail_safe"].to_dict("records")
            fs = rows[-1] if rows else {}
            end["closing_s"] = float(end.get("duration_s", 0.0)) - float(
                ev[ev["kind"] == "segment_end"]["t_s"].max() if (ev["kind"] == "segment_end").any() else 0.0)
            end["link_events"] = int((ev["kind"] == "link").sum() + (ev["kind"] == "resend").sum())
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(60)
    board = json.loads(status.read_text()) if status.exists() else {}
    return {**end, "fail_safe": fs}, board


def _serial_frames(types: list[int], first_run: int, close: int, n_random: int) -> list[tuple[str, int]]:
    """(phase, index): every frame before ``first_run`` and from ``close`` on, the run's first and last frame and
    ``n_random`` drawn between."""
    chosen = [("handshake", i) for i in range(first_run)]
    run_frames = list(range(first_run, close))
    rng = np.random.default_rng(1)
    chosen += [("run", run_frames[0]), ("run", run_frames[-1])]
    chosen += [("run", int(i)) for i in rng.choice(run_frames, size=min(n_random, len(run_frames)), replace=False)]
    chosen += [("after the record" if types[i] in (W.STOP, W.STOP_ACK) else "clean-up", i)
               for i in range(close, len(types))]
    return sorted(set(chosen), key=lambda c: c[1])


def serial_sweep(n_random: int) -> list[Row]:
    """The sweep on the serial target: host frames (corrupt, drop) and board frames (corrupt_reply, drop_reply),
    each at every handshake and clean-up frame of its direction, the run's first and last plus ``n_random`` drawn."""
    with tempfile.TemporaryDirectory() as d:
        _, board = _serial_run(Path(d), None)
    rx, tx = board["rx_types"], board["tx_types"]
    host = _serial_frames(rx, rx.index(W.TARGETS), rx.index(W.CLOSE), n_random)
    from_board = _serial_frames(tx, tx.index(W.TELEMETRY), tx.index(W.CLOSE_ACK), n_random)
    print(f"serial census: {len(rx)} host frames, {len(tx)} board frames; {len(host)} and {len(from_board)} chosen")
    rows = []
    for kind, fault in SERIAL_KINDS.items():
        types, chosen = (tx, from_board) if fault.endswith("tx") else (rx, host)
        for phase, frame in chosen:
            t0 = time.perf_counter()
            with tempfile.TemporaryDirectory() as d:
                end, _ = _serial_run(Path(d), f"{fault}:{frame}")
            status, reason, fs = end["status"], end["reason"], end["fail_safe"]
            observed = bool(fs.get("closed")) if status != "refused" else True
            log = "no run" if status == "refused" else (
                "present" if end.get("closing_s", 0.0) >= 0.09 else  # (decimated, the board's clock)
                ("absent, stated" if "closing log" in reason else "short, not stated"))
            names = any(w in reason for w in LINK_WORDS + ("board",))
            recovered = status == "complete" and end.get("link_events", 0) > 0
            # a closing-log TARGETS frame lost after the CLOSE: the board is closed and its telemetry goes on (its
            # periods held, the closing log recorded, the fail-safe confirmed): there is nothing to recover
            closing_targets = phase == "clean-up" and types[frame] == W.TARGETS and log == "present"
            ok = observed and "not stated" not in log and (status != "aborted" or names) and (
                status != "complete" or recovered or phase == "after the record" or closing_targets)
            seen = "n/a" if status == "refused" else ("confirmed" if fs.get("closed") else "NOT")
            rows.append(Row(kind, phase, frame, W.TYPE_NAMES.get(types[frame], hex(types[frame])), status, observed,
                            seen, log, names, reason[:160],
                            time.perf_counter() - t0, ok))
            r = rows[-1]
            print(f"{kind:<14}{phase:<17}{frame:>6} {r.frame_type:<10}{status:<11}{r.board:<10}{log:<20}"
                  f"{reason[:70]}{'' if ok else '   <-- FAIL'}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.4)
    ap.add_argument("--transport", choices=("semihosting", "uart"), default=None,
                    help="uart (default): the board's DAC register is read through QEMU's monitor; semihosting "
                         "(--quick's default): faster, the board's own output not observable")
    ap.add_argument("--quick", action="store_true", help="4 drawn run frames instead of 20, over semihosting")
    ap.add_argument("--target", choices=("emulated", "serial"), default="emulated",
                    help="emulated (default): the PIL firmware in QEMU; serial: a virtual board over a pseudo-terminal")
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    kinds = tuple(k for k in a.kinds.split(",") if k)
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        print(f"error: --kinds {','.join(unknown)}: allowed {', '.join(KINDS)}", file=sys.stderr)
        return 2
    n = 4 if a.quick else 20
    transport = a.transport or ("semihosting" if a.quick else "uart")
    rows = serial_sweep(n) if a.target == "serial" else sweep(a.seconds, transport, n, kinds)
    table: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        table.setdefault((r.kind, r.phase), []).append(r)
    print(f"\n{'kind':<14}{'phase':<17}{'runs':>5} {'statuses':<26}{'board fail-safe':>16}{'closing log':>12}"
          f"{'pass':>6}")
    for (kind, phase), rs in table.items():
        statuses = ", ".join(f"{s} {sum(r.status == s for r in rs)}" for s in sorted({r.status for r in rs}))
        board = sum(r.board in ("fail-safe", "confirmed") for r in rs)
        shown = "n/a" if all(r.board == "n/a" for r in rs) else f"{board}/{len(rs)}"
        logs = sum(r.closing_log == "present" for r in rs)
        passed = sum(r.ok for r in rs)
        print(f"{kind:<14}{phase:<17}{len(rs):>5} {statuses:<26}{shown:>16}{logs:>8}/{len(rs):<3}{passed:>6}")
    bad = [r for r in rows if not r.ok]
    walls = sorted(r.wall_s for r in rows)
    print(f"{len(rows)} runs, {len(bad)} failing; wall per run median {walls[len(walls) // 2]:.2f} s")
    if a.json:
        Path(a.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
