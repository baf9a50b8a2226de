"""Regenerate the tables and figures of docs/regime-ends.md: what ends each regime, and the static thresholds.

    python tools/regime_ends.py compute -o docs/regime-ends.json \\
        [--ramp G4_bore:jetdrive_chamfered=ramp_G4.json ...]          # `artmouth analyze --json` of a ramp
        [--staircase protocols/staircase_G4.yaml=staircase_G4.mcap ...] # a staircase run (protocol=MCAP)
        [--cases G4_bore:jetdrive_straight,...] [--quantities "vortex loss,Q2"] [--step 0.02]
    python tools/regime_ends.py render docs/regime-ends.json [--figures docs/figures]   # markdown on stdout

``compute`` finds, for every fingering x head, the end of regime 1 going up and of regime 2 going down
(:func:`artmouth.instruments.branches.diagnose.nominal_end`), and the sensitivity of each end's theta to
every model quantity (:data:`~artmouth.instruments.branches.diagnose.QUANTITIES`); it reads the ramps'
thresholds (1 -> 2 up, 2 -> 1 down, the paper's amplitude-crossing definition) and analyses the staircase
runs hold by hold (:mod:`artmouth.instruments.branches.staircase`). ``render`` prints the markdown
tables and draws the figures from that JSON. Every number is this repository's model's.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

CASES = ("G4_bore:jetdrive_chamfered", "G4_bore:jetdrive_straight", "Eb_bore:jetdrive_chamfered",
         "Eb_bore:jetdrive_straight")


def ramp_thresholds(path: str) -> dict:
    """The regime changes of a ramp's analysis JSON (the paper's amplitude-crossing definition)."""
    d = json.loads(Path(path).read_text())
    return {"file": Path(path).name, "theta_range": d.get("theta_range"),
            "transitions": [{k: tr.get(k) for k in ("direction", "from_regime", "to_regime", "theta")}
                            for tr in d.get("transitions", []) if tr.get("theta") is not None]}


def ramp_end(ramp: dict | None, regime: int, direction: str, theta: float, window: float = 1.5) -> dict | None:
    """The ramp's change out of ``regime`` in ``direction`` nearest ``theta`` (within ``window``), or None."""
    hits = [t for t in (ramp or {}).get("transitions", []) if t["direction"] == direction
            and t["from_regime"] == regime and abs(t["theta"] - theta) <= window]
    return min(hits, key=lambda t: abs(t["theta"] - theta)) if hits else None


def _static(data: dict, geometry: str, fingering: str, regime: int, direction: str, theta: float):
    for s in data["staircases"]:
        if s["geometry"] == geometry and s["fingering"] == fingering:
            hits = [t for t in s["thresholds"] if t["direction"] == direction and t["from_regime"] == regime]
            if hits:
                return min(hits, key=lambda t: abs(t["theta"] - theta))
    return None


def staircase(protocol_path: str, mcap: str) -> dict:
    """Hold-by-hold regimes and the static thresholds of one staircase run."""
    from artmouth.instruments.branches.staircase import hold_regimes, static_thresholds
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan, staircase_holds
    from artmouth.protocol.schema import Staircase
    from artmouth.report.loaded_run import load_run

    loaded = load_protocol(protocol_path)
    plan = make_plan(loaded.protocol)
    t0, holds = 0.0, []
    for seg, planned in zip(loaded.protocol.trajectory, plan.segments, strict=True):
        if isinstance(seg, Staircase):
            holds += [(t0 + a, t0 + b, lv) for a, b, lv in staircase_holds(seg)]
        t0 += planned.duration_s
    run = load_run(mcap)
    res = run.result
    t_rec0 = float(res.recording.meta.get("t0_s", 0.0))  # frame times are from the analysed start
    t = res.frames.t_s + t_rec0
    # the paper's regime (amplitude dominance: what the ramps' thresholds use) and the register (the
    # playing frequency's nearest mode: a period-doubled regime 2 plays at f0/2, register 1)
    hr = hold_regimes(t, res.frames.by_amplitude().regime, res.jet.theta, holds)
    reg = hold_regimes(t, res.frames.regime, res.jet.theta, holds)
    return {"protocol": Path(protocol_path).name, "geometry": run.geometry, "fingering": run.fingering,
            "definition": "amplitude_crossing", "holds": [h.to_dict() for h in hr],
            "thresholds": [t.to_dict() for t in static_thresholds(hr)],
            "register_holds": [h.to_dict() for h in reg],
            "register_thresholds": [t.to_dict() for t in static_thresholds(reg)]}


def compute(args) -> dict:
    from artmouth.instruments.branches import ContinuationError
    from artmouth.instruments.branches import diagnose as D

    if args.redo:
        args.resume = True
    ramps = {k: ramp_thresholds(v) for k, v in (r.split("=", 1) for r in args.ramp or [])}
    stairs = [staircase(*s.split("=", 1)) for s in args.staircase or []]
    for s in stairs:
        for key in ("thresholds", "register_thresholds"):
            print(s["protocol"], key, [(t["direction"], t["from_regime"], t["to_regime"], round(t["theta_before"], 3),
                                        round(t["theta_after"], 3)) for t in s[key]], file=sys.stderr)
    if args.keep_cases:  # the branches' part of an earlier run, reused as it is
        old = json.loads(args.keep_cases.read_text())
        return {**old, "ramps": ramps, "staircases": stairs}
    quantities = list(D.QUANTITIES) if not args.quantities else [q.strip() for q in args.quantities.split(",")]
    done = json.loads(args.output.read_text()).get("cases", []) if args.resume and args.output.exists() else []
    cases = []
    for case in (args.cases.split(",") if args.cases else CASES):
        fingering, geometry = case.split(":")
        for regime in (1, 2):
            key = f"{fingering}:{geometry}:{regime}"
            old = [c for c in done if (c["fingering"], c["geometry"], c["end"]["regime"]) == (fingering, geometry,
                                                                                             regime)]
            if old and key not in (args.redo or []):  # --resume: a case the output already holds
                cases += old
                continue
            t0 = time.perf_counter()
            nominal = D.nominal_end(fingering, geometry, regime)
            rows = []
            for q in quantities:
                try:
                    rows.append(D.sensitivity(fingering, geometry, nominal, q, args.step).to_dict())
                except ContinuationError as e:  # reported as it is: the row's end was not found
                    rows.append({"quantity": q, "error": str(e)})
            cases.append({"fingering": fingering, "geometry": geometry, "end": nominal[1].to_dict(),
                          "sensitivities": rows, "wall_s": time.perf_counter() - t0})
            args.output.write_text(json.dumps({"cases": cases}, indent=1, default=float))  # a checkpoint
            print(f"{fingering} {geometry} regime {regime}: {nominal[1].kind} at theta {nominal[1].theta:.4f} "
                  f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return {"cases": cases, "ramps": ramps, "staircases": stairs,
            "quantities": {q: {"moves": D.QUANTITIES[q].moves, "physical_range": D.QUANTITIES[q].physical_range,
                               "relative": D.QUANTITIES[q].relative} for q in quantities}}


def _f(v, fmt=".3f") -> str:
    return "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def render(data: dict, figures: Path | None) -> str:
    """The markdown tables of docs/regime-ends.md (and the figures, into ``figures``)."""
    lines = ["| fingering | head | end | kind | theta (end) | critical multiplier | grows | ramp threshold | "
             "gap (ramp - end) | staircase (static) | gap (static - end) |", "|" + "---|" * 11]
    for c in data["cases"]:
        e = c["end"]
        key = f"{c['fingering']}:{c['geometry']}"
        tr = ramp_end(data["ramps"].get(key), e["regime"], e["direction"], e["theta"])
        ramp = None if tr is None else tr["theta"]
        st = _static(data, c["geometry"], c["fingering"], e["regime"], e["direction"], e["theta"])
        mult = f"arg {e['multiplier_angle_rad']:+.2f} rad, Re s {e['exponent_re_per_s']:+.2f}/s"
        grows = "–" if e["to_mode"] is None else f"mode {e['to_mode']} ({e['perturbation_hz']:.1f} Hz)"
        stair = "–" if st is None else f"{st['theta_before']:.3f}–{st['theta_after']:.3f}"
        gap_s = "–" if st is None else f"{st['theta'] - e['theta']:+.3f} ± {st['resolution'] / 2:.3f}"
        lines.append(f"| {c['fingering']} | {c['geometry']} | regime {e['regime']} {e['direction']} | {e['kind']} | "
                     f"{e['theta']:.4f} | {mult} | {grows} | {_ramp_cell(tr)} | "
                     f"{'–' if ramp is None else format(ramp - e['theta'], '+.3f')} | {stair} | {gap_s} |")
    lines += ["", "| fingering | head | end | quantity | step | theta (q -) | theta (q +) | d theta / d ln q | "
              "elasticity | curvature | kinds |", "|" + "---|" * 11]
    for c in data["cases"]:
        e = c["end"]
        for r in c["sensitivities"]:
            if "error" in r:
                lines.append(f"| {c['fingering']} | {c['geometry']} | regime {e['regime']} {e['direction']} | "
                             f"{r['quantity']} | – | not found: {r['error']} |||||| ")
                continue
            rel = data["quantities"][r["quantity"]]["relative"]
            step = f"±{100 * r['step']:g} %" if rel else f"±{r['step']:g} rad"
            d = f"{r['d_theta']:+.3f}" + ("" if rel else " per rad")
            kinds = r["kind_minus"] if r["kind_minus"] == r["kind_plus"] else f"{r['kind_minus']} / {r['kind_plus']}"
            lines.append(f"| {c['fingering']} | {c['geometry']} | regime {e['regime']} {e['direction']} | "
                         f"{r['quantity']} | {step} | {r['theta_minus']:.4f} | {r['theta_plus']:.4f} | {d} | "
                         f"{_f(r['elasticity'], '+.4f')} | {r['curvature']:+.2f} | {kinds} |")
    for s in data["staircases"]:
        lines += ["", f"Staircase `{s['protocol']}` ({s['geometry']}, {s['fingering']}): "
                  + "; ".join(f"{t['direction']} {t['from_regime']}→{t['to_regime']} between θ {t['theta_before']:.3f} "
                              f"({t['level_before_pa']:g} Pa) and {t['theta_after']:.3f} ({t['level_after_pa']:g} Pa)"
                              for t in s["thresholds"])
                  + f"; {sum(not h['steady'] for h in s['holds'])} of {len(s['holds'])} holds mixed."]
    if figures is not None:
        _figures(data, figures)
    return "\n".join(lines) + "\n"


def _ramp_cell(tr: dict | None) -> str:
    return "– (none within 1.5)" if tr is None else f"{tr['theta']:.3f} ({tr['from_regime']}→{tr['to_regime']})"


def _canvas(w: float, h: float, n: int = 1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(1, n, k + 1) for k in range(n)]


def _figures(data: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    qs = list(data["quantities"])
    fig, (ax,) = _canvas(8.0, 4.0)
    width = 0.8 / max(1, len(data["cases"]))
    for j, c in enumerate(data["cases"]):
        e = c["end"]
        vals = [np.nan if "error" in r else r["elasticity"] if r["elasticity"] is not None
                else r["d_theta"] / e["theta"] * 0.1 for r in c["sensitivities"]]
        ax.bar(np.arange(len(qs)) + (j - len(data["cases"]) / 2 + 0.5) * width, vals, width,
               label=f"{c['fingering'][:2]} {c['geometry'].removeprefix('jetdrive_')} r{e['regime']} {e['direction']}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xticks(np.arange(len(qs)), [q.replace(" ", "\n") for q in qs], fontsize=7)
    ax.set_ylabel("elasticity d ln θ / d ln q\n(phase: d ln θ per 0.1 rad)", fontsize=8)
    ax.set_title("sensitivity of each regime's end (model, harmonic balance)", fontsize=9, loc="left")
    ax.legend(fontsize=6, ncols=4, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    fig.subplots_adjust(bottom=0.33)
    fig.savefig(out / "regime_ends_sensitivity.png")
    if data["staircases"]:
        fig, axes = _canvas(8.0, 3.2, len(data["staircases"]))
        for ax, s in zip(axes, data["staircases"], strict=True):
            h = s["holds"]
            th = np.array([x["theta"] for x in h])
            rg = np.array([x["regime"] for x in h])
            k = np.arange(len(h))
            for r, col in ((1, "tab:blue"), (2, "tab:red")):
                ax.plot(k[rg == r], th[rg == r], ".", color=col, ms=3, label=f"regime {r}")
            other = ~np.isin(rg, (1, 2))
            if other.any():
                ax.plot(k[other], th[other], "x", color="0.4", ms=3, label="other")
            mixed = np.array([not x["steady"] for x in h])
            if mixed.any():
                ax.plot(k[mixed], th[mixed], "o", mfc="none", color="k", ms=5, label="mixed hold")
            ax.set_xlabel("hold (playing order)", fontsize=8)
            ax.set_ylabel("θ", fontsize=8)
            ax.set_title(f"{s['protocol']}", fontsize=8, loc="left")
            ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(out / "staircase_G4.png")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compute")
    c.add_argument("-o", "--output", type=Path, required=True)
    c.add_argument("--ramp", action="append", help="FINGERING:GEOMETRY=ANALYSIS.json")
    c.add_argument("--staircase", action="append", help="PROTOCOL.yaml=RUN.mcap")
    c.add_argument("--cases", help="comma-separated FINGERING:GEOMETRY (default: all four)")
    c.add_argument("--quantities", help="comma-separated quantities (default: all)")
    c.add_argument("--resume", action="store_true", help="keep the cases the output JSON already holds")
    c.add_argument("--redo", action="append", help="with the other cases resumed, recompute FINGERING:GEOMETRY:REGIME")
    c.add_argument("--keep-cases", type=Path, help="reuse the cases (ends, sensitivities) of this earlier JSON")
    c.add_argument("--step", type=float, default=None, help="relative step (default: the module's)")
    r = sub.add_parser("render")
    r.add_argument("json", type=Path)
    r.add_argument("--figures", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.cmd == "compute":
        data = compute(args)
        args.output.write_text(json.dumps(data, indent=1, default=float))
        print(render(data, None))
    else:
        print(render(json.loads(args.json.read_text()), args.figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
