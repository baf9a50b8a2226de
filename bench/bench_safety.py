"""Fault cases: the highest true mouth pressure over each run, relative to the safety limit.

The safety layer's must-show: for every case (supply at 1.5 and at the schema's 10 bar limit,
sensor faults, a stuck valve, leaks that clear while the integrator is wound up,
supply steps, a stalled loop), max true Pm / max_pressure_pa <= 1.05, and the run ends
in its documented state with the valve in its fail-safe state.

    python bench/bench_safety.py [--case NAME]

The drawn search (``bench/safety_search.py`` draws the cases): at least 500 drawn
combinations of supply level, steps and fluctuation, plants drawn within the declared
tolerances, sensor calibration errors, faults, leaks and controller presets, each a
<= 2 s protocol with the interlocks on; reports the worst true Pm / max_pressure_pa,
every case above 1.05, the refusals before the run by class, and wall times.
``highest`` is the 10 bar bound of rig.supply.network_bar (every case declares no reducer and a
10 bar network: safety_search.SUPPLY_NETWORK), hence of rig.supply.p1_rel_bar and of a supply_step's value
(declared 9.95 bar, so that the drawn set point, +/-0.05 bar, stays within it).

    python bench/bench_safety.py --search 500 --seed 1 [--supply-bar 1.5|highest|both] [--json FILE]
    python bench/bench_safety.py --quick                  (20 cases at each supply)
    python bench/bench_safety.py --seed 1 --supply-bar highest --show 17   (one case's protocol)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import NoReturn, cast

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this repository's artmouth and bench
from artmouth.io import open_run  # noqa: E402  (needs the path above)
from artmouth.protocol.loader import load_protocol_text  # noqa: E402  (needs the path above)
from artmouth.runner import run_protocol  # noqa: E402  (needs the path above)
from bench import safety_search as search  # noqa: E402  (needs the path above)

#: the limit: under the flow-limit bound the declared rig reaches 47 % of it at 1.5 bar (docs/flow-limit-bound.md),
#: so the holds lie below that and "near the limit" is near what the interlock lets through
MAX_PA = 1000.0
HOLD = "- {type: ramp, from_pa: 0, to_pa: 300, duration_s: 0.5}\n- {type: hold, duration_s: 2.5}"
NEAR = "- {type: ramp, from_pa: 0, to_pa: 440, duration_s: 0.5}\n- {type: hold, duration_s: 2.5}"
RAMP = "- {type: ramp, from_pa: 50, to_pa: 400, duration_s: 3.0}"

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
    ("supply lost", 1.5, HOLD, "- {type: supply_step, at_s: 1.0, value: 0.002}", "aborted"),
    ("noise burst near the limit", 1.5, NEAR, "- {type: noise_burst, at_s: 1.0, duration_s: 0.5, value: 1000}",
     "aborted"),
    ("stalled loop", 1.5, HOLD, "- {type: stall, at_s: 1.0, duration_s: 2.0}", "aborted"),
    ("supply 10 bar, stuck sensor", 10.0, RAMP, "- {type: sensor_stuck, at_s: 1.0}", "aborted", HIGH),
    ("supply 10 bar, sensor dropout", 10.0, HOLD, "- {type: sensor_dropout, at_s: 1.0}", "aborted", HIGH),
    ("supply 10 bar, absorbed leak clears", 10.0, HOLD,
     "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 0.8e-6}", None, HIGH),
    ("supply step 1.5 -> 10 bar", 1.5, NEAR, "- {type: supply_step, at_s: 1.0, value: 10.0}", None),
    ("supply 10 bar, valve stuck", 10.0, RAMP, "- {type: valve_stuck, at_s: 1.0}", "aborted", HIGH),
]


def protocol_text(supply: float, trajectory: str, faults: str, controller: str = DEFAULT) -> str:
    ind = lambda block: "\n".join("  " + ln for ln in block.splitlines())  # noqa: E731
    return "\n".join([
        "version: 1",
        f"rig: {{overrides: {{supply: {{p1_rel_bar: {supply}, {search.SUPPLY_NETWORK}}}}}}}",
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


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (house rule for bad input)
        sys.stderr.write(f"error: {message}\n")
        sys.exit(2)


def _int_in(lo: int, hi: int | None, allowed: str):
    """An argparse type: an integer in [lo, hi] (hi None: no upper bound), else one line naming ``allowed``."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = lo - 1
        if n < lo or (hi is not None and n > hi):
            raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed {allowed}")
        return n
    return parse


_count = _int_in(1, 100_000, "an integer in [1, 100000]")
_seed = _int_in(0, 2**63 - 1, "an integer in [0, 2^63 - 1]")
_index = _int_in(0, None, "a case index >= 0")


def _supplies(text: str) -> list[float]:
    if text == "both":
        return [search.DEFAULT_SUPPLY_BAR, search.HIGHEST_SUPPLY_BAR]
    if text == "highest":
        return [search.HIGHEST_SUPPLY_BAR]
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= search.HIGHEST_SUPPLY_BAR:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed 'both', 'highest' or a supply in bar, "
                                         f"0 < value <= {search.HIGHEST_SUPPLY_BAR:g}")
    return [value]


def _json_path(text: str) -> Path:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed a file name (it is a directory)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: allowed a file in an existing writable directory "
                                         f"({str(parent)!r} is not one)")
    return path


def _write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` whole or not at all (a temporary file renamed over it)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _label(level: float) -> str:
    if level == search.HIGHEST_SUPPLY_BAR:
        return f"highest supply ({search.declared_supply_bar(level):g} bar declared, steps up to {level:g} bar)"
    return f"supply {level:g} bar"


def search_main(args: argparse.Namespace) -> int:
    """The search mode: draw, run, summarize each supply level; 0 when no case exceeds 1.05 (nor errs)."""
    n = args.search if args.search is not None else 20
    levels = args.supply_bar or [search.DEFAULT_SUPPLY_BAR, search.HIGHEST_SUPPLY_BAR]
    if args.show is not None:
        for level in levels:
            case = search.draw_case(args.seed, args.show, level)
            print(f"# seed {args.seed}, case {args.show}, {_label(level)}\n# {case.description}\n{case.text}")
        return 0
    out: dict = {"seed": args.seed, "cases_per_supply": n, "limit_ratio": search.LIMIT_RATIO, "supplies": []}
    ok = True
    for level in levels:
        def show(r: search.CaseResult) -> None:
            ratio = "-" if r.ratio is None else f"{r.ratio:.3f}"
            print(f"  case {r.index:<5} {r.status:<9} {ratio:>7}  {r.wall_s:6.3f} s  {r.reason[:60]}")

        results = search.run_search(args.seed, n, level, on_case=show if args.verbose else None)
        summary = search.summarize(results)
        title = f"search seed {args.seed}, {_label(level)}"
        print("\n".join(search.format_summary(summary, title)))
        ok &= not summary["above_limit"] and "error" not in summary["statuses"]
        out["supplies"].append({"level_bar": level, "declared_bar": search.declared_supply_bar(level),
                                "summary": summary, "cases": [r.to_dict() for r in results]})
    if args.json is not None:
        _write_json(args.json, out)
    print(f"target: every case <= {search.LIMIT_RATIO:g}: {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


def main(argv=None) -> int:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=None, help="run only the cases whose name contains this")
    ap.add_argument("--search", type=_count, default=None, metavar="N",
                    help="draw and run N combinations at each supply instead of the fixed cases")
    ap.add_argument("--quick", action="store_true", help="the search with 20 combinations at each supply")
    ap.add_argument("--seed", type=_seed, default=1, help="the search's seed (default 1)")
    ap.add_argument("--supply-bar", type=_supplies, default=None,
                    help="'1.5' (or any level in bar), 'highest' (10 bar) or 'both' (default)")
    ap.add_argument("--json", type=_json_path, default=None, metavar="FILE", help="write every case and summary")
    ap.add_argument("--show", type=_index, default=None, metavar="K", help="print drawn case K's protocol, run nothing")
    ap.add_argument("--verbose", action="store_true", help="one line per drawn case")
    args = ap.parse_args(argv)
    searching = args.search is not None or args.quick or args.show is not None
    if args.case is not None and searching:
        ap.error(f"argument --case: {args.case!r} is invalid: allowed only without --search, --quick or --show")
    if not searching and (args.json is not None or args.supply_bar is not None or args.verbose):
        ap.error("argument --json/--supply-bar/--verbose: allowed only with --search, --quick or --show")
    if searching:
        return search_main(args)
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
