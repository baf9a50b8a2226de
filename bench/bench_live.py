"""Benchmark: the live view's cost on a run.

Runs `artmouth protocol run PROTOCOL` (default: ramp_G4.yaml, the paper's 121 s ramp)
as a subprocess without and with `--live`; with `--live`, a WebSocket client in this
process connects with the Foxglove protocol, subscribes to every channel and counts
what it receives. Prints the median wall time of each (``--runs`` each) and their ratio (target <= 1.2),
for the whole command and for the run loop alone (the time the command prints, without
the start-up), the messages received per topic and the file sizes (the file must not
change with the viewer). The simulated rig runs some 30-60x faster than real time, so
the live worker has 30-60x less time per run second than on a real rig.

    /work/venv/bin/python bench/bench_live.py [--protocol ramp_G4.yaml] [--runs 3] [--quick]

``--quick``: one run each, a smoke run: the ratio is printed, not judged (one pair on a loaded machine is noise).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import cast

TARGET = 1.2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _client(url: str, counts: dict, stop: threading.Event) -> None:
    import websockets
    from websockets.typing import Subprotocol

    while not stop.is_set():
        try:
            ws = await websockets.connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")], max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.02)
    else:
        return
    subs: dict[int, str] = {}
    async with ws:
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return
            if isinstance(raw, str):
                msg = json.loads(raw)
                if msg.get("op") == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        sid = len(subs) + 1
                        subs[sid] = ch["topic"]
                        new.append({"id": sid, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif raw[0] == 1:
                topic = subs.get(int.from_bytes(raw[1:5], "little"), "?")
                counts[topic] = counts.get(topic, 0) + 1


def run_once(protocol: str, out: Path, live: bool) -> tuple[float, float, dict, int]:
    cmd = [sys.executable, "-m", "artmouth.cli", "protocol", "run", protocol, "-o", str(out), "--quiet", "--force"]
    counts: dict[str, int] = {}
    stop = threading.Event()
    t = None
    if live:
        port = _free_port()
        cmd += ["--live", "--port", str(port)]
        t = threading.Thread(target=lambda: asyncio.run(_client(f"ws://127.0.0.1:{port}", counts, stop)),
                             daemon=True)
        t.start()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    stop.set()
    if t is not None:
        t.join(5)
    if p.returncode != 0:
        raise SystemExit(f"run failed ({p.returncode}): {p.stderr[-2000:]}")
    # the run loop alone (the command always prints it)
    loop = float(cast(re.Match[str], re.search(r"simulated in ([0-9.]+) s", p.stdout)).group(1))
    return wall, loop, counts, out.stat().st_size


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protocol", default="ramp_G4.yaml")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one run each; the ratio printed, not judged")
    a = ap.parse_args()
    if a.quick:
        a.runs = 1
    with tempfile.TemporaryDirectory(prefix="bench-live-") as d:
        run_once(a.protocol, Path(d) / "warm.mcap", False)  # compile cache warm
        sizes: dict[str, int]
        counts: dict[str, int]
        plain, live, plain_loop, live_loop, sizes, counts = [], [], [], [], {}, {}
        for _i in range(a.runs):  # interleaved, so that drifts hit both alike
            w, lp, _, sizes["plain"] = run_once(a.protocol, Path(d) / "plain.mcap", False)
            plain.append(w)
            plain_loop.append(lp)
            w, lp, counts, sizes["live"] = run_once(a.protocol, Path(d) / "live.mcap", True)
            live.append(w)
            live_loop.append(lp)
        p, q = statistics.median(plain), statistics.median(live)
        pl, ql = statistics.median(plain_loop), statistics.median(live_loop)
        print(f"{a.protocol} (median of {a.runs}), without / with --live and a connected client:")
        print(f"  command wall time  {p:6.2f} / {q:6.2f} s   ratio {q / p:.2f} (target <= {TARGET}) "
              f"{'ok' if q / p <= TARGET else 'OVER'}  (includes --live's fixed start-up: the analysis "
              f"imports, the server)")
        print(f"  run loop wall time {pl:6.2f} / {ql:6.2f} s   ratio {ql / pl:.2f}  ('N s simulated in X s')")
        print("  received: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        print(f"  file size without / with --live: {sizes['plain'] / 1e6:.1f} / {sizes['live'] / 1e6:.1f} MB")
        return 0 if q / p <= TARGET or a.quick else 1

if __name__ == "__main__":
    raise SystemExit(main())
