"""Protocol benchmarks: the main job's wall time and a 1 h run's memory.

Run: python bench/bench_protocol.py [--quick] [--skip-hour]

- `artmouth protocol run protocols/ramp_G4.yaml` as a new user runs it (a subprocess,
  imports included): cold (an empty cache directory: numba compiles, the jet's taps are fitted) once,
  then warm (median of 3); target <= 15 s warm. Prints the file size.
- A 1 h hold protocol (recorder sounding) in one process: resident memory sampled
  every simulated 5 minutes must stay flat.
- 100 short protocols in a row in one process: resident memory after each must not grow.

``--quick`` (a smoke run, under a minute with warm caches): no cold run, one warm run, 20 short
protocols, a 2 min hold sampled every 20 s; the same targets, on less evidence.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import artmouth

PACKAGE = Path(artmouth.__file__).resolve().parent


def _run_cli(out: Path, cache_home: Path | None = None) -> tuple[float, str]:
    """Wall time and output of one command; ``cache_home``: run with that (empty) cache directory."""
    env = dict(os.environ)
    if cache_home is not None:
        env.pop("NUMBA_CACHE_DIR", None)
        env["XDG_CACHE_HOME"] = str(cache_home)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "artmouth.cli", "protocol", "run", "protocols/ramp_G4.yaml",
                        "-o", str(out), "--quiet"], capture_output=True, text=True,
                       cwd=PACKAGE.parent, check=True, env=env)
    return time.perf_counter() - t0, p.stdout


def main_job(tmp: Path, quick: bool = False) -> None:
    print("artmouth protocol run protocols/ramp_G4.yaml (121 s of rig + recorder at 25/50 kHz, MCAP log)")
    if not quick:
        cold, _ = _run_cli(tmp / "cold.mcap", cache_home=tmp / "cold-cache")
        print(f"  cold (compiling)  {cold:6.2f} s")
    warm = []
    for k in range(1 if quick else 3):
        w, out = _run_cli(tmp / f"warm{k}.mcap")
        warm.append(w)
    med = statistics.median(warm)
    size = (tmp / "warm0.mcap").stat().st_size
    print(f"  warm (median {len(warm)})   {med:6.2f} s   target <= 15 s   {'PASS' if med <= 15 else 'FAIL'}"
          f"   ({121 / med:.0f}x real time, whole command)")
    print(f"  file size         {size / 1e6:6.1f} MB")
    print("  " + out.strip().splitlines()[0])


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def hour(tmp: Path, seconds: float = 3600.0, every_s: float = 300.0) -> None:
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol

    text = textwrap.dedent("""\
        version: 1
        description: hold at 150 Pa, recorder sounding
        instrument: {model: recorder, fingering: G4, geometry: chamfered}
        controller: {type: adaptive-dither}
        trajectory:
          - {type: ramp, from_pa: 0, to_pa: 150, duration_s: 2}
          - {type: hold, duration_s: HOLD}
        safety: {max_pressure_pa: 1000, max_rate_pa_s: 1000}
        """).replace("HOLD", repr(seconds - 2.0))
    samples: list[tuple[float, float]] = []

    def sample(t_s, total_s, stats):
        if not samples or t_s - samples[-1][0] >= every_s:
            samples.append((t_s, _rss_mb()))

    print(f"{seconds / 60:g} min hold protocol in one process (resident memory every {every_s:g} simulated s)")
    t0 = time.perf_counter()
    result = run_protocol(load_protocol_text(text, "hour"), output=tmp / "hour.mcap", on_progress=sample)
    wall = time.perf_counter() - t0
    rss = [r for _, r in samples]
    growth = max(rss[1:]) - rss[1]
    print("  " + "  ".join(f"{t:.0f} s: {r:.0f} MB" for t, r in samples))
    print(f"  growth after the first {every_s:g} s: {growth:+.1f} MB   target flat (< 20 MB)   "
          f"{'PASS' if growth < 20 else 'FAIL'}")
    print(f"  wall {wall:.0f} s for {result.duration_s:.0f} s ({result.duration_s / wall:.0f}x real time), "
          f"file {result.size_bytes / 1e9:.2f} GB")


def hundred(tmp: Path, n: int = 100) -> None:
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol

    text = textwrap.dedent("""\
        version: 1
        instrument: {model: recorder, fingering: G4, geometry: chamfered}
        controller: {type: adaptive-dither}
        trajectory:
          - {type: ramp, from_pa: 0, to_pa: 200, duration_s: 0.5}
          - {type: hold, duration_s: 0.5}
        safety: {max_pressure_pa: 1000, max_rate_pa_s: 1000}
        """)
    print(f"{n} short protocols (1 s each, recorder sounding) in a row in one process")
    rss = []
    t0 = time.perf_counter()
    for k in range(n):
        out = tmp / f"short{k % 2}.mcap"
        run_protocol(load_protocol_text(text, f"short{k}"), output=out, seed=k, force=True)
        rss.append(_rss_mb())
    wall = time.perf_counter() - t0
    growth = max(rss[10:]) - rss[9]
    marks = sorted({1, 10, n // 2, n})
    print(f"  RSS after run {' / '.join(map(str, marks))}: {' / '.join(f'{rss[m - 1]:.0f}' for m in marks)} MB")
    print(f"  growth after the 10th run: {growth:+.1f} MB   target flat (< 20 MB)   {'PASS' if growth < 20 else 'FAIL'}"
          f"   ({wall:.0f} s wall)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a smoke run: one warm run, 20 short protocols, 2 min hold")
    ap.add_argument("--skip-hour", action="store_true")
    ap.add_argument("--only-long", action="store_true", help="skip the main-job timing")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if not args.only_long:
            main_job(tmp, quick=args.quick)
        hundred(tmp, 20 if args.quick else 100)
        if args.quick and not args.skip_hour:
            hour(tmp, 120.0, 20.0)
        elif not args.skip_hour:
            hour(tmp)


if __name__ == "__main__":
    main()
