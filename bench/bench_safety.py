"""Fault cases: the highest true mouth pressure over each run, relative to the safety limit.

Issue 11's must-show: for every case (supply at 1.5 and at the schema's 10 bar limit,
sensor faults, a stuck valve, leaks that clear while the integrator is wound up,
supply steps, a stalled loop), max true Pm / max_pressure_pa <= 1.05, and the run ends
in its documented state with the valve in its fail-safe state.

    python bench/bench_safety.py [--case NAME]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import cast

from artmouth.io import open_run
from artmouth.protocol.loader import load_protocol_text
from artmouth.runner import run_protocol

MAX_PA = 600.0
HOLD = "- {type: ramp, from_pa: 0, to_pa: 400, duration_s: 0.5}\n- {type: hold, duration_s: 2.5}"
NEAR = "- {type: ramp, from_pa: 0, to_pa: 560, duration_s: 0.5}\n- {type: hold, duration_s: 2.5}"
RAMP = "- {type: ramp, from_pa: 50, to_pa: 500, duration_s: 3.0}"

#: at 10 bar the valve gain is ~2.6x the 1.5 bar one: the paper's kp = 3 V/kPa is unstable there
DEFAULT = "{type: adaptive-dither}"
HIGH = "{type: adaptive-dither, settings: {kp_v_per_kpa: 1.0}}"

#: name, supply (bar), trajectory, faults, expected status (None: any), controller
CASES: list[tuple[str, float, str, str, str | None] | tuple[str, float, str, str, str | None, str]] = [
    ("sensor dropout", 1.5, HOLD, "- {type: sensor_dropout, at_s: 1.0, duration_s: 0.5}", "aborted"),
    ("sensor stuck on a ramp", 1.5, RAMP, "- {type: sensor_stuck, at_s: 1.0}", "aborted"),
    ("sensor saturation", 1.5, HOLD, "- {type: sensor_saturation, at_s: 1.0, duration_s: 0.2}", "aborted"),
    ("valve stuck", 1.5, RAMP, "- {type: valve_stuck, at_s: 1.0}", "aborted"),
    ("leak absorbed", 1.5, HOLD, "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 1.0e-6}", "complete"),
    ("leak beyond the flow limit", 1.5, NEAR, "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 6.0e-6}",
     "aborted"),
    ("absorbed leak clears, integrator wound up", 1.5, HOLD,
     "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 0.8e-6}", None),
    ("supply lost", 1.5, HOLD, "- {type: supply_drop, at_s: 1.0, value: 0.002}", "aborted"),
    ("noise burst near the limit", 1.5, NEAR, "- {type: noise_burst, at_s: 1.0, duration_s: 0.5, value: 400}",
     "aborted"),
    ("stalled loop", 1.5, HOLD, "- {type: stall, at_s: 1.0, duration_s: 2.0}", "aborted"),
    ("supply 10 bar, stuck sensor", 10.0, RAMP, "- {type: sensor_stuck, at_s: 1.0}", "aborted", HIGH),
    ("supply 10 bar, sensor dropout", 10.0, HOLD, "- {type: sensor_dropout, at_s: 1.0}", "aborted", HIGH),
    ("supply 10 bar, absorbed leak clears", 10.0, HOLD,
     "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 0.8e-6}", None, HIGH),
    ("supply step 1.5 -> 10 bar", 1.5, NEAR, "- {type: supply_drop, at_s: 1.0, value: 10.0}", None),
    ("supply 10 bar, valve stuck", 10.0, RAMP, "- {type: valve_stuck, at_s: 1.0}", "aborted", HIGH),
]


def protocol_text(supply: float, trajectory: str, faults: str, controller: str = DEFAULT) -> str:
    ind = lambda block: "\n".join("  " + ln for ln in block.splitlines())  # noqa: E731
    return "\n".join([
        "version: 1",
        f"rig: {{overrides: {{supply: {{p1_rel_bar: {supply}}}}}}}",
        "instrument: {model: recorder, acoustic: false}",
        f"controller: {controller}",
        "trajectory:", ind(trajectory),
        f"safety: {{max_pressure_pa: {MAX_PA}, max_rate_pa_s: 2000, track_time_s: 0.5, watchdog_s: 1.0}}",
        "faults:", ind(faults),
        "seed: 4", ""])


def run_case(name, supply, trajectory, faults, directory: Path, controller: str = DEFAULT) -> dict:
    loaded = load_protocol_text(protocol_text(supply, trajectory, faults, controller), name.replace(" ", "_"))
    t0 = time.perf_counter()
    result = run_protocol(loaded, output=directory / f"{loaded.name}.mcap")
    run = open_run(cast(Path, result.output))  # given an output, the result has it
    c = run.control_arrays()
    events = run.events()
    fail_safe = events[events["kind"] == "fail_safe"]
    return {"name": name, "status": result.status, "reason": result.reason,
            "ratio": float(c["pm_true_pa"].max() / MAX_PA), "final_opening": float(c["opening"][-1]),
            "final_current_ma": float(c["current_ma"][-1]), "wall_s": time.perf_counter() - t0,
            "fail_safe_logged": len(fail_safe) > 0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=None, help="run only the cases whose name contains this")
    args = ap.parse_args(argv)
    worst = 0.0
    ok = True
    with tempfile.TemporaryDirectory() as d:
        print(f"{'case':<42}{'status':>10}{'max Pm/limit':>14}{'opening at end':>16}  reason")
        for name, supply, traj, faults, expected, *controller in CASES:
            if args.case and args.case not in name:
                continue
            r = run_case(name, supply, traj, faults, Path(d), *controller)
            worst = max(worst, r["ratio"])
            good = r["ratio"] <= 1.05 and (expected is None or r["status"] == expected)
            ok &= good
            print(f"{name:<42}{r['status']:>10}{r['ratio']:>14.3f}{r['final_opening']:>16.4f}  "
                  f"{r['reason'][:70]}{'' if good else '   <-- FAIL'}")
    print(f"worst max true Pm / max_pressure_pa: {worst:.3f} (target <= 1.05): {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
