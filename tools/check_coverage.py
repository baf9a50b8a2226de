"""Fail unless every module of artmouth/ has at least the given line coverage.

Reads the JSON report of coverage.py (``pytest --cov=artmouth --cov-report=json:FILE``)
and prints one line per module below the bar, then a summary. pytest-cov's own
``--cov-fail-under`` checks only the total; this checks each module.

    python tools/check_coverage.py coverage.json --min 80
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def module_coverage(report: dict) -> dict[str, tuple[float, int, int]]:
    """Module path -> (percent covered, statements, missing lines) of a coverage.py JSON report."""
    out = {}
    for path, data in report["files"].items():
        s = data["summary"]
        out[path] = (float(s["percent_covered"]), int(s["num_statements"]), int(s["missing_lines"]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", type=Path, help="coverage.py JSON report")
    ap.add_argument("--min", type=float, default=80.0, help="least line coverage of every module (%%)")
    ap.add_argument("--all", action="store_true", help="print every module, not only those below the bar")
    args = ap.parse_args(argv)
    try:
        report = json.loads(args.report.read_text())
    except (OSError, ValueError) as err:
        print(f"error: cannot read the coverage report {args.report}: {err}", file=sys.stderr)
        return 2
    modules = module_coverage(report)
    if not modules:
        print(f"error: the coverage report {args.report} lists no module", file=sys.stderr)
        return 2
    low = {p: v for p, v in modules.items() if v[0] < args.min}
    for path, (pct, n, miss) in sorted(modules.items(), key=lambda kv: kv[1][0]):
        if args.all or path in low:
            flag = "BELOW" if path in low else "ok"
            print(f"{flag:5s} {pct:6.1f} %  {n - miss:5d}/{n:<5d} {path}")
    total = report["totals"]["percent_covered"]
    print(f"{len(modules)} modules, total {total:.1f} %, lowest {min(v[0] for v in modules.values()):.1f} %; "
          f"{len(low)} below {args.min:g} %")
    return 1 if low else 0


if __name__ == "__main__":
    sys.exit(main())
