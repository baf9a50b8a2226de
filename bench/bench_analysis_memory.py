"""Benchmark: peak memory of `artmouth analyze` on long recordings.

Generates 10-minute and 60-minute 48 kHz two-channel 16-bit WAV recordings block by
block (channel 0: acoustic pressure, channel 1: mouth pressure, 2000 Pa full scale;
the paper's 120 s up/down ramp repeated: 1->2 at theta 10.6 going up, 2->1 at 8.6
going down, noise), runs `artmouth analyze FILE --json OUT` in a child process, and
prints the child's peak RSS (``resource.getrusage(RUSAGE_CHILDREN)`` read in a fresh
wrapper process per recording), its wall time per recorded minute, and whether the
thresholds were found in every cycle. The files are deleted afterwards.
Target: peak RSS <= 400 MB for both lengths.

    /work/venv/bin/python bench/bench_analysis_memory.py [--minutes 10,60] [--dir /tmp] [--quick]

``--quick``: one 2-minute recording (one cycle; a smoke run, not the bench's lengths).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import wave
from pathlib import Path

import numpy as np

FS, F1, W, RHO, CYCLE_S, FULL_SCALE = 48_000, 392.0, 4.5e-3, 1.2, 120.0, 2000.0
TARGET_MB = 400.0


def write_recording(path: Path, minutes: float, seed: int = 0, block_s: float = 10.0) -> None:
    rng = np.random.default_rng(seed)
    c = F1 * W
    p_max = 0.5 * RHO * (13 * c) ** 2
    n_total = int(minutes * 60 * FS)
    nb = int(block_s * FS)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(FS)
        for i in range(0, n_total, nb):
            t = (i + np.arange(min(nb, n_total - i))) / FS
            phase = (t / CYCLE_S) % 1.0
            up = phase < 0.5
            pm = 1.0 + (p_max - 1.0) * (1 - np.abs(2 * phase - 1))
            th = np.sqrt(2 * pm / RHO) / c
            reg = np.where(up, (th >= 5.0).astype(np.int8) + (th >= 10.6),
                           np.where(th >= 8.6, 2, (th >= 4.6).astype(np.int8)))
            p1, p2 = 2 * np.pi * F1 * t, 2 * np.pi * 2.02 * F1 * t + 1.0
            s1 = np.sin(p1) + 0.35 * np.sin(2 * p1 + 0.4) + 0.12 * np.sin(3 * p1 + 0.8)
            s2 = np.sin(p2) + 0.25 * np.sin(2 * p2 + 0.2)
            x = (0.5 + 0.01 * pm) * rng.standard_normal(len(t))
            x += 300 * (0.6 + 0.04 * th) * (reg == 1) * s1 + 250 * (0.6 + 0.03 * th) * (reg == 2) * s2
            pm_meas = pm + 0.5 * rng.standard_normal(len(t))
            data = np.stack([x, pm_meas], axis=1) / FULL_SCALE
            w.writeframes(np.clip(np.round(data * 32767), -32768, 32767).astype("<i2").tobytes())


_WRAPPER = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
            "r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
            "dt = time.perf_counter() - t; "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, dt, r.returncode); "
            "sys.stderr.write(r.stderr[-2000:])")


def measure(path: Path, out: Path) -> tuple[float, float, int, str]:
    cmd = [sys.executable, "-m", "artmouth.cli", "analyze", str(path), "--f1", str(F1), "--W", str(W),
           "--acoustic-scale", str(FULL_SCALE), "--mouth-scale", str(FULL_SCALE), "--json", str(out), "--force"]
    p = subprocess.run([sys.executable, "-c", _WRAPPER, *cmd], capture_output=True, text=True)
    kb, dt, rc = p.stdout.split()
    return int(kb) / 1024.0, float(dt), int(rc), p.stderr


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", default="10,60")
    ap.add_argument("--dir", default=None, help="where to write the recordings (default: a temp dir)")
    ap.add_argument("--quick", action="store_true", help="one 2-minute recording (a smoke run)")
    a = ap.parse_args()
    if a.quick:
        a.minutes = "2"
    ok = True
    with tempfile.TemporaryDirectory(dir=a.dir, prefix="bench-analysis-memory-") as d:
        print(f"{'recording':>12} {'file MB':>8} {'peak RSS MB':>12} {'target':>7} {'s/min':>7} "
              f"{'cycles ok':>10}")
        for minutes in (float(m) for m in a.minutes.split(",")):
            path = Path(d) / f"rec_{minutes:g}min.wav"
            t = time.perf_counter()
            write_recording(path, minutes)
            gen_s = time.perf_counter() - t
            size = path.stat().st_size / 1e6
            out = Path(d) / "out.json"
            mb, dt, rc, err = measure(path, out)
            path.unlink()
            if rc != 0:
                print(f"analyze failed (exit {rc}): {err}")
                ok = False
                continue
            res = json.loads(out.read_text())
            cycles = int(minutes * 60 // CYCLE_S)
            found = 0
            for h in res["hysteresis"]:
                if (h["from_regime"], h["to_regime"]) == (1, 2):
                    found = sum(abs(v - 10.6) < 0.15 for v in h["theta_up_all"])
                    found = min(found, sum(abs(v - 8.6) < 0.15 for v in h["theta_down_all"]))
            good = mb <= TARGET_MB
            ok &= good and found == cycles
            print(f"{minutes:>9g} min {size:>8.0f} {mb:>12.0f} {'ok' if good else 'OVER':>7} "
                  f"{dt / minutes:>7.2f} {found:>4}/{cycles:<5}   (generated in {gen_s:.0f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
