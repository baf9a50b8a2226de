"""Bench: 120 s up/down ramp of the recorder model, per flue geometry.

Prints, for each geometry, the wall time of the recorder alone (120 s at
50 kHz, median of 3 runs after compilation), its ratio to real time and to
openwind's recorder, and the regime-change thresholds found by the plain STFT
of the tests; then the wall time of the coupled rig + recorder (25 kHz control,
50 kHz acoustic, adaptive PI following the same theta ramp; median of 3).

openwind (GPL) is an optional, bench-only dependency: it is imported here only,
never by the package. Its jet-drive recorder (time domain) is run on the same
machine in the same run for ``--openwind-seconds`` of simulated time (default
1 s; ``--openwind-seconds 120`` runs the full ramp duration, ~5 min) and its
wall time is scaled linearly to 120 s, as stated in the output (the cost of a
time-domain scheme is proportional to the simulated duration).

Then the wall time of the whole shipped ``ramp_G4`` protocol (run_protocol:
rig + recorder + MCAP recording, 121 s simulated; median of 3 after a warm-up),
and for each measurement the same with the former source scheme (loop at the
output rate, no band limitation: ``oversampling=1, band_limited=False``), so the
cost of the band-limited sound is a ratio measured in the same run.

The heads: the shipped predictive ones (``jetdrive_chamfered`` / ``jetdrive_straight`` with the bore's
resonators ``G4_bore``: the jet from its linear stability, as convective-time taps; what ``ramp_G4`` blows),
then the first wave's fitted filter-chain heads (``chamfered`` / ``straight`` with ``G4``) for comparison.

Budgets: recorder alone <= 1.2 s, coupled rig + recorder <= 2 s;
the whole ramp_G4 protocol <= 5 s wall and >= 100x faster than openwind per
simulated second.

``--quick`` (a smoke run, under a minute with warm caches): the shipped head only (``jetdrive_chamfered`` /
``G4_bore``, its own scheme), a 20 s ramp with the budgets scaled to it, one timed run of each part after
the warm-up, and 0.1 s of openwind.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from artmouth.instruments import RecorderModel  # noqa: E402
from artmouth.instruments.recorder import FORMER_SCHEME  # noqa: E402
from tests.instruments.conftest import ramp_pm, regime_thresholds, stft_modes  # noqa: E402

RAMP_S = 120.0
PAPER = {"chamfered": (10.6, 8.6), "straight": (8.9, 8.4)}
PAPER.update(jetdrive_chamfered=PAPER["chamfered"], jetdrive_straight=PAPER["straight"])
#: (geometry, fingering): the shipped predictive heads with the bore's resonators, then the first wave's fitted ones
HEADS = (("jetdrive_chamfered", "G4_bore"), ("jetdrive_straight", "G4_bore"), ("chamfered", "G4"), ("straight", "G4"))


FORMER = FORMER_SCHEME


def bench_protocol(name="ramp_G4", repeats=3, one_core=False, **scheme):
    """Median wall time (s) of the whole protocol run (recording to a temporary file); ``name``: a shipped
    protocol or a file. ``one_core``: the process (the loop and the MCAP writer's thread) pinned to one
    CPU; otherwise the writer compresses on the other core while the compiled loop runs without the GIL."""
    import functools
    import os
    import tempfile

    import artmouth.instruments as instruments
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    times, dur = [], None
    cpus = os.sched_getaffinity(0)
    instruments.RecorderModel = functools.partial(RecorderModel, **scheme)
    try:
        if one_core:
            os.sched_setaffinity(0, {min(cpus)})  # the writer's thread, started later, inherits it
        with tempfile.TemporaryDirectory(prefix="bench-recorder-") as d:
            for i in range(repeats + 1):
                t0 = time.perf_counter()
                res = run_protocol(load_protocol(name), output=Path(d) / f"{Path(str(name)).stem}_{i}.mcap", force=True)
                times.append(time.perf_counter() - t0)
                dur = res.duration_s
    finally:
        instruments.RecorderModel = RecorderModel
        os.sched_setaffinity(0, cpus)
    return statistics.median(times[1:]), dur


def bench_model(geo, repeats=3, fingering="G4", ramp_s=RAMP_S, **scheme):
    m = RecorderModel(fingering, geo, seed=1, pm_max_pa=1000.0, **scheme)
    pm = ramp_pm(m, ramp_s)
    m.drive(pm[:100])  # compile / load cache
    times = []
    for _ in range(repeats):
        m.reset(1)
        t0 = time.perf_counter()
        p, _ = m.drive(pm)
        times.append(time.perf_counter() - t0)
    up, down = regime_thresholds(*stft_modes(m, pm, p))
    return statistics.median(times), up, down


def bench_coupled(geo, repeats=3, fingering="G4", ramp_s=RAMP_S, **scheme):
    """``ramp_s`` (120 s) of the simulated rig regulating the theta ramp into the recorder."""
    try:
        from artmouth.plant.parameters import RigParameters
        from artmouth.regulate.resolve import resolve_settings
        from artmouth.regulate.settings import controller_preset
        from artmouth.rig.instrument import with_instrument_load
        from artmouth.rig.simulated import SimulatedRig
    except Exception as exc:
        return None, f"rig not available ({type(exc).__name__}: {exc})"
    times = []
    try:
        for _ in range(repeats + 1):
            m = RecorderModel(fingering, geo, seed=1, pm_max_pa=1000.0, **scheme)
            rig = SimulatedRig(with_instrument_load(RigParameters(), m), seed=1, instrument=m)
            rig.configure(resolve_settings(controller_preset("adaptive"), rig.model))
            n = int(ramp_s * rig.control_rate_hz / 2)
            up = np.linspace(m.pm_for_theta(1.5), m.pm_for_theta(14.0), n)
            target = np.concatenate([up, up[::-1]])
            t0 = time.perf_counter()
            rig.run_block(target)
            times.append(time.perf_counter() - t0)
    except Exception as exc:
        return None, f"coupled run failed ({type(exc).__name__}: {exc})"
    return statistics.median(times[1:]), "first run (compilation) discarded"


def bench_openwind(window_s):
    try:
        import openwind
        from openwind import simulate
        from openwind.technical.default_excitator_parameters import SOPRANO_RECORDER
    except Exception as exc:  # absent or broken
        return None, f"openwind not available ({type(exc).__name__}: {exc})"
    # a straight alto-sized bore (0.43 m, 19.5 mm) with openwind's recorder jet
    shape = [[0.0, 0.43, 0.00975, 0.00975, "linear"]]
    player = dict(SOPRANO_RECORDER)
    import contextlib
    import io
    import re

    log = io.StringIO()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(log):
            simulate(window_s, shape, player=openwind.Player(player), losses="diffrepr",
                     temperature=20, l_ele=0.01, order=4, verbosity=0)
    except Exception as exc:
        return None, f"openwind {openwind.__version__} simulation failed ({type(exc).__name__}: {exc})"
    wall = time.perf_counter() - t0
    steps = re.search(r"n_steps\s*=\s*(\d+)", log.getvalue())
    rate = f", {int(steps.group(1)) / window_s / 1e3:.0f} kHz time step" if steps else ""
    return wall / window_s * RAMP_S, (f"openwind {openwind.__version__} (l_ele 0.01 m, order 4{rate}): "
                                      f"{wall:.2f} s wall for {window_s:g} s simulated -> "
                                      f"{wall / window_s * RAMP_S:.0f} s for {RAMP_S:.0f} s (scaled linearly)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--openwind-seconds", type=float, default=1.0,
                    help="simulated duration of the openwind run (scaled to 120 s)")
    ap.add_argument("--quick", action="store_true", help="a smoke run: the shipped head, a 20 s ramp, one run each")
    args = ap.parse_args(argv)
    ramp_s, reps = (20.0, 1) if args.quick else (RAMP_S, 3)
    scale = ramp_s / RAMP_S  # the budgets are for 120 s
    heads = HEADS[:1] if args.quick else HEADS
    ow, ow_note = bench_openwind(0.1 if args.quick else args.openwind_seconds)
    print(ow_note)
    ow = ow * scale if ow else ow  # openwind's time for ramp_s
    schemes = (("", {}), (" former", FORMER))
    print(f"recorder alone, {ramp_s:g} s ramp at 50 kHz (median of {reps}; budget {1.2 * scale:.2g} s)")
    print(f"{'geometry':17s} {'wall s':>8s} {'x real time':>12s} {'x openwind':>11s}  theta_up theta_down")
    for geo, fg in heads:
        for tag, sch in (schemes if fg == "G4_bore" and not args.quick else schemes[:1]):
            wall, up, down = bench_model(geo, repeats=reps, fingering=fg, ramp_s=ramp_s, **sch)
            ratio_ow = f"{ow / wall:11.0f}" if ow else f"{'n/a':>11s}"
            ref = PAPER[geo]
            print(f"{geo + tag:17s} {wall:8.3f} {wall / ramp_s:12.4f} {ratio_ow}  {up:8.2f} {down:10.2f}"
                  f"   (paper {ref[0]} / {ref[1]})")
    print(f"coupled rig + recorder, {ramp_s:g} s (25 kHz control, 50 kHz acoustic; median of {reps}; "
          f"budget {2 * scale:.2g} s)")
    for geo, fg in heads:
        for tag, sch in (schemes if fg == "G4_bore" and not args.quick else schemes[:1]):
            wall, note = bench_coupled(geo, repeats=reps, fingering=fg, ramp_s=ramp_s, **sch)
            if wall is None:
                print(f"{geo + tag:17s} n/a ({note})")
            else:
                ratio_ow = f"{ow / wall:11.0f}" if ow else f"{'n/a':>11s}"
                print(f"{geo + tag:17s} {wall:8.3f} {wall / ramp_s:12.4f} {ratio_ow}  ({note})")
    print(f"whole ramp_G4 protocol (run_protocol with recording; median of {reps} after a warm-up; budget 5 s, "
          ">= 100x openwind per simulated second)")
    ow = ow / scale if ow else ow  # back to 120 s: the protocol's ratio is per simulated second
    for tag, sch in (schemes[:1] if args.quick else schemes):
        for one_core in ((False,) if args.quick else (False, True)):
            wall, dur = bench_protocol("ramp_G4", repeats=reps, one_core=one_core, **sch)
            per_s = ow / RAMP_S if ow else None
            ratio_ow = f"{per_s * dur / wall:11.0f}" if per_s else f"{'n/a':>11s}"
            cores = "one core" if one_core else "writer on the 2nd core"
            print(f"{'ramp_G4' + tag:17s} {wall:8.3f} {wall / dur:12.4f} {ratio_ow}  ({dur:.0f} s simulated, {cores})")


if __name__ == "__main__":
    main()
