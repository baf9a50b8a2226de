"""Bench: alias level of the recorder's exported acoustic pressure, former vs band-limited source.

Runs the shipped protocols ``ramp_G4`` and ``ramp_Eb`` (120 s ramps, simulated
rig + recorder) twice in the same process: with the former scheme (loop at the
50 kHz output rate, plain first difference of the tanh: ``oversampling=1,
band_limited=False``) and with the shipped one (2x internal rate, centroid +
cubic B-spline source, 80 dB decimation FIR), reads the exported acoustic
pressure back from each MCAP file and measures, on the steady segments (0.2 s
every 1 s, :mod:`artmouth.instruments.aliasing`):

* on the periodic steady segments, the largest alias (``|k f0 - j fs|``) and
  "other" non-harmonic line, dB re the fundamental: the criterion (>= 60 dB
  below) counts both;
* the largest pipe-mode combination (``+-f_p + k f0``), which the physics allows:
  segments where one reaches -60 dB are quasi-periodic, reported apart;
* the wall time of each protocol run (the machine is shared: compare the two
  columns of the same run).

First, the choice of the scheme: on steady holds of both fingerings, the worst
alias/other line and the cost per sample (interleaved timings, median ratio to
the former scheme) for 1x/2x/3x/4x internal rates with and without the
band-limited source.

Usage: python bench/bench_aliasing.py [--protocols ramp_G4,ramp_Eb] [--keep DIR] [--steady-only]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import artmouth.instruments as instruments  # noqa: E402
from artmouth.defaults import DEFAULT_GEOMETRY  # noqa: E402
from artmouth.instruments.aliasing import run_purity, segment_purity  # noqa: E402
from artmouth.instruments.recorder import BAND_LIMITED, FORMER_SCHEME, RecorderModel  # noqa: E402

SCHEMES = {"former": FORMER_SCHEME, "band-limited": BAND_LIMITED}


def run(protocol: str, out: Path, scheme: dict) -> tuple[Path, float]:
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    # monkeypatch what the rig builds (cast: mypy refuses assigning to a class name)
    cast(Any, instruments).RecorderModel = functools.partial(RecorderModel, **scheme)
    try:
        t0 = time.perf_counter()
        res = run_protocol(load_protocol(protocol), output=out, force=True)
        wall = time.perf_counter() - t0
    finally:
        cast(Any, instruments).RecorderModel = RecorderModel
    if res.status != "complete":
        raise SystemExit(f"{protocol}: run ended {res.status} ({res.reason})")
    return out, wall


def purity(path: Path):
    from artmouth.instruments.recorder import load_fingering
    from artmouth.io import open_run

    r = open_run(path)
    try:
        ac = r.acoustic_arrays()
        meta = r.metadata or {}
    finally:
        close = getattr(r, "close", None)
        if callable(close):
            close()
    t, p = np.asarray(ac["t_s"]), np.asarray(ac["p_acoustic_pa"], dtype=np.float64)
    fs = 1.0 / float(np.median(np.diff(t[:2000])))
    fing = load_fingering(meta["instrument"]["fingering"])
    res = run_purity(p, fs, pipe_modes=[(m.f, m.Q) for m in fing.modes])
    return res, float(t[0])


def _worst(res, attr):
    return max(res, key=lambda r: getattr(r, attr)) if res else None


def summary(res, t0):
    per = [r for r in res if r.periodic]
    qp = [r for r in res if not r.periodic]
    worst = _worst(per, "worst_db")
    lines = []
    if worst is not None:
        w = worst.worst
        where = (f"{w.kind} {w.f_hz:.0f} Hz (k {w.k}) at t {worst.t_s + t0:.1f} s, f0 {worst.f0_hz:.1f} Hz"
                 if w else "none")
        n_fail = sum(1 for r in per if r.worst_db > -60.0)
        med = statistics.median([max(r.worst_db, -150.0) for r in per])
        lines.append(f"periodic steady segments {len(per)}: worst alias/other {worst.worst_db:6.1f} dB [{where}], "
                     f"worst alias {_worst(per, 'worst_alias_db').worst_alias_db:6.1f} dB, median {med:6.1f} dB, "
                     f"> -60 dB in {n_fail}")
    if qp:
        lines.append(f"quasi-periodic segments {len(qp)} (pipe combinations up to "
                     f"{_worst(qp, 'worst_pipe_db').worst_pipe_db:6.1f} dB): alias/other up to "
                     f"{_worst(qp, 'worst_db').worst_db:6.1f} dB (not counted: the alias test cannot tell)")
    return "\n      ".join(lines)


STEADY_SCHEMES = (("former (1x, difference)", dict(oversampling=1, band_limited=False)),
                  ("1x + band-limited", dict(oversampling=1, band_limited=True)),
                  ("2x + FIR, difference", dict(oversampling=2, band_limited=False)),
                  ("2x + band-limited + FIR", dict(oversampling=2, band_limited=True)),
                  ("3x + band-limited + FIR", dict(oversampling=3, band_limited=True)),
                  ("4x + band-limited + FIR", dict(oversampling=4, band_limited=True)))
STEADY_POINTS = (("Eb", 500.0), ("Eb", 650.0), ("Eb", 800.0), ("G4", 100.0), ("G4", 300.0))
#: the shipped head and the fingering files of the shipped ramps (artmouth.defaults; the bore's resonators)
HEAD = DEFAULT_GEOMETRY
FINGERING_FILE = {"G4": "G4_bore", "Eb": "Eb_bore"}


def steady_table(repeats=5):
    """Worst alias/other line on steady holds and the cost per sample, for each scheme."""
    fs = 50_000.0
    print(f"steady holds (1.6 s, last 0.4 s; {HEAD}, bore resonators; pm_max 1500 Pa): worst alias/other dB re f0; "
          "cost = median ratio of interleaved timings to the former scheme")
    print(f"{'scheme':26s} " + " ".join(f"{f + ' ' + str(int(p)):>9s}" for f, p in STEADY_POINTS) + "   cost")
    ramp = np.concatenate([np.linspace(20.0, 300.0, 100_000), np.linspace(300.0, 20.0, 100_000)])
    models = {name: RecorderModel(FINGERING_FILE["G4"], HEAD, seed=1, pm_max_pa=1500.0, **kw)
              for name, kw in STEADY_SCHEMES}
    times = {name: [] for name in models}
    for m in models.values():
        m.drive(ramp[:1000])
    for _ in range(repeats):
        for name, m in models.items():
            m.reset(1)
            t0 = time.perf_counter()
            m.drive(ramp)
            times[name].append(time.perf_counter() - t0)
    for name, kw in STEADY_SCHEMES:
        cells = []
        for fing, pm in STEADY_POINTS:
            m = RecorderModel(FINGERING_FILE[fing], HEAD, seed=1, pm_max_pa=1500.0, **kw)
            x = np.concatenate([np.linspace(0.0, pm, 5000), np.full(int(1.5 * fs), pm)])
            p, _ = m.drive(x)
            r = segment_purity(p[-int(0.4 * fs):], fs, pipe_modes=[(md.f, md.Q) for md in m.fingering.modes])
            cells.append(f"{max(r.worst_db, -150.0):9.1f}")
        cost = statistics.median(a / b for a, b in zip(times[name], times[STEADY_SCHEMES[0][0]], strict=False))
        print(f"{name:26s} " + " ".join(cells) + f"   x{cost:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protocols", default="ramp_G4,ramp_Eb")
    ap.add_argument("--keep", default=None, help="directory to keep the runs in (default: temporary)")
    ap.add_argument("--steady-only", action="store_true", help="only the table of schemes on steady holds")
    args = ap.parse_args(argv)
    steady_table()
    if args.steady_only:
        return
    tmp = None
    if args.keep:
        out_dir = Path(args.keep)
        out_dir.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="bench-aliasing-")
        out_dir = Path(tmp.name)
    try:
        print("largest non-harmonic line in steady segments, dB re the fundamental (criterion <= -60)")
        for proto in args.protocols.split(","):
            for name, scheme in SCHEMES.items():
                path, wall = run(proto, out_dir / f"{proto}_{name.replace('-', '_')}.mcap", scheme)
                res, t0 = purity(path)
                print(f"{proto:9s} {name:12s} run {wall:6.1f} s wall | {summary(res, t0)}")
    finally:
        if tmp is not None:
            tmp.cleanup()


if __name__ == "__main__":
    main()
