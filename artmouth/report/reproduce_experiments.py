"""The paper's experiments on the simulated rig, each returning its claim rows (:mod:`.claims`).

Section IV from :mod:`artmouth.experiments.regulation`; the control-design row (eq. 19) uses
:mod:`artmouth.regulate.linear`, imported lazily (when it cannot be imported the row is ``pending``
and says why). Section V from protocol runs (:data:`RUNS`: ``ramp_G4``, ``ramp_G4_straight``,
``ramp_Eb``, the predictive recorder of :data:`~.claims.HEADS`) analysed by :mod:`artmouth.acoustics`
and compared by :mod:`.compare`. Every value is computed here and now. Figures go to the given
directory (PNG); pressures in Pa, times in s, θ dimensionless.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib.figure import Figure

from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
from artmouth.errors import ArtmouthError, InputFileError

from .claims import (
    FAIL,
    HEADS,
    NEEDS_DESIGN,
    PAPER_G4,
    PENDING,
    QUASI_PERIODIC_MAX,
    THRESHOLD_REL_TOL,
    WHISTLE_MODE,
    WHISTLE_THETA,
    WIDTH_REL_TOL,
    ClaimRow,
    _verdict,
    add_tried_notes,
)

RUNS = (("chamfered", "ramp_G4"), ("straight", "ramp_G4_straight"), ("Eb", "ramp_Eb"))


# --------------------------------------------------------------------------- section IV
def _rigs():
    from artmouth.rig import RigParameters

    full = RigParameters()
    clean = full.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}})
    return full, clean


def gain_difference_rows(fig_dir: Path | None = None, figures: list[Path] | None = None) -> list[ClaimRow]:
    """Eq. 19: low-frequency gain of H(s) at 3 kPa vs 10 Pa (paper: 25 dB), from
    :func:`artmouth.regulate.linear.low_frequency_gain_difference_db`; with its
    ``plant_tf``, the Bode diagram of fig. 10."""
    key, section = "eq19_gain_difference", "III-C"
    claim = "eq. 19: low-frequency gain difference of H(s), 3 kPa vs 10 Pa (fig. 10)"
    try:
        from artmouth.regulate import linear
        fn = linear.low_frequency_gain_difference_db
    except (ImportError, AttributeError) as e:
        return [ClaimRow(key, section, claim, "25 dB", NEEDS_DESIGN, "± 1 dB", PENDING,
                         f"artmouth.regulate.linear cannot be used ({type(e).__name__}: {e})")]
    from artmouth.rig import RigParameters

    rig = RigParameters()
    d = fn(rig, 10.0, 3000.0)
    db = float(d["dcgain_db"])
    note = f"python-control dcgain; eq. 17 formula gives {float(d['formula_db']):.2f} dB"
    if fig_dir is not None and figures is not None and callable(getattr(linear, "plant_tf", None)):
        figures.append(_save(_bode_figure(linear, rig), fig_dir / "fig10_bode_H.png"))
    return [ClaimRow(key, section, claim, "25 dB", f"{db:.2f} dB", "± 1 dB", _verdict(abs(db - 25.0) <= 1.0),
                     note)]


def _bode_figure(linear, rig) -> Figure:
    """Fig. 10: |H| and phase of eq. 19 at 10 Pa and 3 kPa (python-control objects)."""
    import control as ct

    w = 2 * math.pi * np.logspace(-1, 3.5, 400)
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for p, colour in ((10.0, "tab:blue"), (3000.0, "tab:green")):
        r = ct.frequency_response(linear.plant_tf(rig, p), w)
        mag, phase = np.squeeze(r.magnitude), np.unwrap(np.squeeze(r.phase))
        ax_m.semilogx(w / (2 * math.pi), 20 * np.log10(mag), color=colour, label=f"Pm0 = {p:g} Pa")
        ax_p.semilogx(w / (2 * math.pi), np.degrees(phase), color=colour)
    ax_m.set_ylabel("magnitude (dB)")
    ax_m.legend(fontsize=8)
    ax_m.set_title("fig. 10: H(s) of eq. 19 at two operating points", fontsize=9)
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    return fig


def step_rows(fig_dir: Path, figures: list[Path]) -> list[ClaimRow]:
    """Figs. 12-13: closed-loop +10 % steps at 10 Pa and 3 kPa, fixed vs adaptive PI, measured like the
    paper (:func:`artmouth.experiments.regulation.paper_step`: no friction, noise or quantisation, true
    pressure). Homogenisation needs both steps to settle in the 2 % band, not only similar rise times."""
    from artmouth.experiments import regulation as ex
    from artmouth.regulate import controller_preset
    from artmouth.rig import RigParameters

    rig = RigParameters()
    res = {name: [ex.paper_step(rig, controller_preset(name), p) for p in (10.0, 3000.0)]
           for name in ("fixed", "adaptive")}
    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (name, title) in zip(axes, (("fixed", "fig. 12: fixed PI"), ("adaptive", "fig. 13: adaptive ki")),
                                 strict=False):
        for s, colour in zip(res[name], ("tab:blue", "tab:green"), strict=False):
            s.plot(ax, color=colour)  # the step response draws itself (one plotting path)
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    axes[1].set_ylabel("")
    figures.append(_save(fig, fig_dir / "fig12_13_step_responses.png"))

    def row(key, section, claim, paper, pair, tolerance, ok, need_settled):
        a, b = (s.rise_time_s for s in pair)
        dead = [s.pm0_pa for s in pair if not (s.rise_time_s > 0 and np.isfinite(s.response).all()
                                                and abs(float(s.response[-1])) > 0.5)]
        if dead:
            return ClaimRow(key, section, claim, paper, "no step response at " + ", ".join(
                f"{p:g} Pa" for p in dead) + " (the rig did not follow the target)", tolerance, FAIL)
        r = max(a, b) / min(a, b)
        settled = all(s.settled for s in pair)
        verdict = ok(r) and (settled or not need_settled)
        detail = "; ".join(s.summary() for s in pair)
        unsettled = [f"{s.pm0_pa:g} Pa" for s in pair if not s.settled]
        brief = f"{r:.1f}x ({a * 1e3:.2f}/{b * 1e3:.2f} ms)" + (
            f", {', '.join(unsettled)} not settled" if unsettled else "")
        return ClaimRow(key, section, claim, paper, f"rise {a * 1e3:.2f} / {b * 1e3:.2f} ms = {r:.1f}x; {detail}",
                        tolerance, _verdict(verdict), f"measured on the true pressure, {pair[0].rig_note}; "
                        "settling: 2 % band", brief=brief)

    # the same adaptive step with the rig's own 16-bit ADC (friction and noise still off): the cause of the
    # limit cycle at 10 Pa (docs/step-measurement.md)
    adc16 = ex.step_response(rig.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}}),
                             controller_preset("adaptive"), 10.0, settle_s=ex.PAPER_STEP["settle_s"],
                             after_s=ex.PAPER_STEP["after_s"])
    late = adc16.response[adc16.t_s >= 0.1]
    try:
        from artmouth.regulate import linear
        m = linear.loop_margins(rig, 10.0, controller_preset("adaptive"))
        margins = f"{m.gain_margin_db:.1f} dB gain margin and {m.phase_margin_deg:.0f} deg phase margin"
    except (ImportError, AttributeError):
        margins = "small margins"
    rows = [
        row("step_disparity_fixed", "IV-A3", "step responses at 10 Pa and 3 kPa, one fixed PI: "
            "large disparity (fig. 12)", "large disparity", res["fixed"], ">= 10x (artmouth's reading)",
            lambda r: r >= 10, False),
        row("step_homogenised_adaptive", "IV-A4", "ki adapted by eq. 27 homogenises the step "
            "responses (fig. 13)", "homogenised", res["adaptive"],
            "rise-time ratio <= 2x and both steps settle in the 2 % band (artmouth's reading)",
            lambda r: r <= 2, True),
    ]
    rows[1].note += (f"; with the rig's 16-bit ADC (0.305 Pa counts, 3.3 per step) the 10 Pa step "
                     f"{'settles' if adc16.settled else 'does not settle'}: from 100 ms on it swings "
                     f"{late.min():.2f}..{late.max():.2f} of the step (a quantisation limit cycle of a loop with "
                     f"{margins} at 10 Pa, beta = 1)")
    return rows


def ramp_rows() -> list[ClaimRow]:
    """Fig. 14: ramp 0 -> 3 kPa in 10 s into the recorder, fixed vs adaptive PI."""
    from artmouth.experiments import regulation as ex
    from artmouth.regulate import controller_preset

    _, clean = _rigs()
    f = ex.ramp_tracking(clean, controller_preset("fixed"))
    a = ex.ramp_tracking(clean, controller_preset("adaptive"))
    r = f["max_abs_error_pa"] / a["max_abs_error_pa"]
    lf, la = f["late_mean_error_pa"], a["late_mean_error_pa"]
    same = abs(lf - la) <= 0.2 * max(abs(lf), abs(la), 1e-12)
    return [
        ClaimRow("ramp_max_error_ratio", "IV-A4", "ramp 0 -> 3 kPa in 10 s: max error five times smaller "
                 "with the adaptive PI (fig. 14)", "5x",
                 f"{f['max_abs_error_pa']:.2f} / {a['max_abs_error_pa']:.2f} Pa = {r:.1f}x", ">= 5x",
                 _verdict(r >= 5)),
        ClaimRow("ramp_late_error_same", "IV-A4", "ramp: the asymptotic error is the same with both "
                 "controllers (fig. 14)", "same (about 30 Pa on the real rig)",
                 f"{lf:+.3f} / {la:+.3f} Pa", "within 20 % of each other", _verdict(same),
                 "no friction or noise in this simulation, so only 'the same' is checked, not 30 Pa"),
    ]


def steady_rows() -> list[ClaimRow]:
    """Conclusion: constant targets regulated with a mean error around 1 Pa."""
    from artmouth.experiments import regulation as ex
    from artmouth.regulate import controller_preset

    full, _ = _rigs()
    rows = []
    for p in (500.0, 20.0):
        r = ex.steady_error(full, controller_preset("adaptive-dither"), p)
        rows.append(ClaimRow(f"steady_error_{p:g}Pa", "VI", f"constant target {p:g} Pa, friction and noise "
                             "on, adaptive PI + dither: mean error about 1 Pa", "about 1 Pa",
                             f"{r['mean_error_pa']:+.3f} Pa (rms ripple {r['rms_error_pa']:.2f} Pa)",
                             "|mean| <= 1 Pa", _verdict(abs(r["mean_error_pa"]) <= 1.0),
                             f"true pressure: mean error {r['true_mean_error_pa']:+.3f} Pa",
                             brief=f"{r['mean_error_pa']:+.3f} Pa, ripple {r['rms_error_pa']:.2f}"))
    return rows


WINDWAY_POINTS = (10.0, 300.0, 3000.0)


def windway_rows() -> list[ClaimRow]:
    """Fig. 17 with the two-way windway: the paper's adaptive PI + dither, loop stability with the recorder
    attached (the load's windway branch, :class:`artmouth.regulate.linear.Windway`; docs/windway.md)."""
    from artmouth.instruments import RecorderModel
    from artmouth.regulate import controller_preset, linear

    full, _ = _rigs()
    windway, rig = linear.with_windway(RecorderModel(DEFAULT_FINGERING, DEFAULT_GEOMETRY), full)
    table = linear.margins_table(rig, WINDWAY_POINTS, controller_preset("adaptive-dither"), 20e-6, windway)
    cells = [f"{m.pm0_pa:g} Pa {'stable' if m.closed_loop_stable else 'UNSTABLE'} (GM {m.gain_margin_db:.1f} dB, "
             f"PM {m.phase_margin_deg:.0f} deg)" for m in table]
    ok = all(m.closed_loop_stable for m in table)
    unstable = [f"{m.pm0_pa:g}" for m in table if not m.closed_loop_stable]
    return [ClaimRow("fig17_windway_regulation", "IV-B", "blowing into the recorder, the adaptive PI with dither "
                     "regulates from very low to extreme pressures (fig. 17); here with the two-way windway "
                     f"(inertance, friction; cavity-windway resonance {windway.helmholtz_hz(rig):.0f} Hz)",
                     "regulated 0 -> 3 kPa, mean error about 0", "; ".join(cells),
                     "closed loop stable at 10 Pa, 300 Pa and 3 kPa", _verdict(ok),
                     "linear loop of eq. 22 with the windway branch, 20 us delay; the coupled rig trips at 0.64 s "
                     "on ramp_G4 with it. Tried: adiabatic cavity, tapered or 30 mm channel, the channel's "
                     "laminar friction: still unstable at 10 Pa (docs/windway.md, bench/bench_windway.py); "
                     "protocols/ramp_G4_windway.yaml regulates with retuned gains (kp 1, beta 0.05)",
                     brief=("stable at all three" if ok else "unstable at " + ", ".join(unstable) + " Pa"))]


def dither_rows(fig_dir: Path, figures: list[Path]) -> list[ClaimRow]:
    """Fig. 15: quasi-static valve hysteresis without / with the tuned dither."""
    from artmouth.experiments import regulation as ex
    from artmouth.regulate import controller_preset

    full, _ = _rigs()
    plain = ex.valve_hysteresis(full, controller_preset("open-loop"))
    tuned = ex.valve_hysteresis(full, controller_preset("adaptive-dither"))
    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(plain["command_v"], plain["flow_m3s"] * 1e3, color="k", lw=0.8,
            label=f"without dither (width {plain['width_v']:.3f} V)")
    ax.plot(tuned["command_v"], tuned["flow_m3s"] * 1e3, color="tab:green", lw=0.8,
            label=f"with dither (width {tuned['width_v']:.4f} V)")
    ax.set_xlabel("command (V)")
    ax.set_ylabel("volume flow (L/s)")
    ax.set_title("fig. 15: quasi-static valve characteristic, open loop", fontsize=9)
    ax.legend(fontsize=8)
    figures.append(_save(fig, fig_dir / "fig15_dither_hysteresis.png"))
    r = plain["width_v"] / tuned["width_v"] if tuned["width_v"] > 0 else math.inf
    return [ClaimRow("dither_hysteresis_reduction", "IV-A5", "a tuned dither reduces the valve's "
                     "quasi-static hysteresis drastically (fig. 15)", "decreases drastically",
                     f"{plain['width_v']:.3f} -> {tuned['width_v']:.4f} V = {r:.0f}x",
                     ">= 10x (artmouth's reading)", _verdict(r >= 10),
                     brief=f"{r:.0f}x ({plain['width_v']:.3f}->{tuned['width_v']:.4f} V)")]


# --------------------------------------------------------------------------- section V
def run_protocols(run_dir: Path, log: Callable[[str], None],
                  protocols: dict[str, str | Path] | None = None,
                  force: bool = False) -> dict[str, Path]:
    """Run each protocol (name or file; default :data:`RUNS`) to ``run_dir``."""
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    out = {}
    for key, name in (protocols or dict(RUNS)).items():
        path = run_dir / f"{Path(str(name)).stem}.mcap"
        t0 = time.perf_counter()
        res = run_protocol(load_protocol(name), output=path, force=force)
        if res.status != "complete":
            raise ArtmouthError(f"{name}: the run ended {res.status} ({res.reason})")
        log(f"  ran {name}: {res.duration_s:.0f} s simulated in {time.perf_counter() - t0:.1f} s")
        out[key] = path
    return out


def _whistle_text(tones) -> str:
    if not tones:
        return "none"
    return ", ".join(f"m{w.mode} {w.direction} θ {w.theta_min:.2f}-{w.theta_max:.2f} "
                     f"({w.level_db_re_main:.0f} dB)" for w in tones)


def _quasi_periodic_fraction(result) -> tuple[float, float, float]:
    """Quasi-periodic (combination-tone) frames: fraction of sounding frames, total time
    and longest contiguous stretch (s)."""
    from artmouth.acoustics.label_runs import runs as contiguous
    from artmouth.acoustics.regimes import QUASI_PERIODIC, SILENT

    kind = result.frames.kind
    sounding = int(np.sum(kind != SILENT))
    qp = int(np.sum(kind == QUASI_PERIODIC))
    start, stop, val = contiguous(kind)
    longest = int(max((b - a for a, b, v in zip(start, stop, val, strict=False) if v == QUASI_PERIODIC), default=0))
    hop = result.spec.hop_s
    return (qp / sounding if sounding else 0.0), qp * hop, longest * hop


def _combined(budget: dict | None, statistical: float) -> str:
    """'combined (k = 1)' of a budget, or the statistical uncertainty alone when there is no budget."""
    if budget is None:
        return f"{statistical:.3f} (statistical only)"
    excl = f", excl. {budget['combined_excludes']}" if budget["combined_excludes"] else ""
    return f"{budget['combined_uncertainty']:.3f} (k = 1{excl})"


def _budget_note(budget: dict | None) -> str:
    """The budget's terms in one line (standard uncertainties in θ units)."""
    if budget is None:
        return ""
    terms = "; ".join(f"{t['name']} {t['u']:.3f}" if t["u"] is not None else f"{t['name']} not estimated"
                      for t in budget["terms"])
    return f"uncertainty budget: {terms}"


def section_v_rows(runs: dict, fig_dir: Path, figures: list[Path], out_dir: Path,
                   files: list[Path]) -> list[ClaimRow]:
    """Section V's rows from the three runs (``runs``: chamfered, straight, Eb)."""
    from . import figures as F
    from .compare import compare
    from .html import write_html

    rows: list[ClaimRow] = []
    names = {"chamfered": ("fig18", "fig. 18"), "straight": ("fig19", "fig. 19")}
    cmp = compare([runs["chamfered"], runs["straight"]])
    summaries = {"chamfered": cmp.runs[0], "straight": cmp.runs[1]}
    for geom, (stem, figname) in names.items():
        run = runs[geom]
        figures.append(_save(F.transition_figure([run]), fig_dir / f"{stem}_transition_G4_{geom}.png"))
        up_p, down_p, width_p = PAPER_G4[geom]
        rc = summaries[geom].regime_change
        for what, paper, tol in (("up", up_p, THRESHOLD_REL_TOL * up_p),
                                 ("down", down_p, THRESHOLD_REL_TOL * down_p)):
            th = getattr(rc, what) if rc is not None else None
            claim = (f"G4 {geom}: regime {'1 -> 2' if what == 'up' else '2 -> 1'} threshold, "
                     f"{'increasing' if what == 'up' else 'decreasing'} pressure ({figname})")
            if th is None:
                rows.append(ClaimRow(f"g4_{geom}_{what}", "V", claim, f"θ = {paper:g}", "not found",
                                     f"± {tol:.2f}", FAIL))
                continue
            rows.append(ClaimRow(f"g4_{geom}_{what}", "V", claim, f"θ = {paper:g}",
                                 f"θ = {th.theta:.3f} ± {_combined(th.budget, th.theta_uncertainty)} "
                                 f"({th.pressure_pa:.1f} Pa)",
                                 f"± {tol:.2f} (5 %)", _verdict(abs(th.theta - paper) <= tol),
                                 _budget_note(th.budget),
                                 brief=f"θ {th.theta:.3f} ± {_combined(th.budget, th.theta_uncertainty)}",
                                 uncertainty_budget=th.budget))
        tol = WIDTH_REL_TOL * width_p
        claim = f"G4 {geom}: hysteresis width of the regime change ({figname})"
        if rc is None or rc.width is None:
            rows.append(ClaimRow(f"g4_{geom}_width", "V", claim, f"{width_p:g}", "not found",
                                 f"± {tol:.3g}", FAIL))
        else:
            rows.append(ClaimRow(f"g4_{geom}_width", "V", claim, f"{width_p:g}",
                                 # rc.width_uncertainty is a float when rc.width is
                                 f"{rc.width:.3f} ± {_combined(rc.width_budget, cast(float, rc.width_uncertainty))}",
                                 f"± {tol:.3g} (25 %)", _verdict(abs(rc.width - width_p) <= tol),
                                 _budget_note(rc.width_budget), uncertainty_budget=rc.width_budget))
    # the paper's conclusion: chamfers -> higher threshold (louder), wider hysteresis (safer)
    diffs = {d.quantity: d for d in cmp.regime_change_differences()}  # straight - chamfered
    width_eff = PAPER_G4["chamfered"][2] - PAPER_G4["straight"][2]  # +1.5
    width_tol = f"± {WIDTH_REL_TOL * width_eff:.3g} (25 %)"
    for q, claim, paper_text in (("theta_up", "chamfers raise the 1 -> 2 threshold (plays louder)",
                                  "10.6 vs 8.9: +1.7"),
                                 ("width", "chamfers widen the hysteresis (safer transition)",
                                  "2.0 vs 0.5: +1.5")):
        d = diffs.get(q)
        if d is None:
            rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper_text, "not found",
                                 width_tol if q == "width" else "> 0 by >= 2 u", FAIL))
            continue
        eff = -d.difference  # chamfered - straight
        if q == "width":  # the width rows' tolerance, not its sign alone
            tolerance, ok = width_tol, abs(eff - width_eff) <= WIDTH_REL_TOL * width_eff
        else:
            tolerance, ok = "> 0 by >= 2 u", eff > 0 and eff >= 2 * d.uncertainty
        rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper_text,
                             f"{d.reference_value:.3f} vs {d.run_value:.3f}: {eff:+.3f} ± {d.uncertainty:.3f}",
                             tolerance, _verdict(ok), brief=f"{eff:+.3f} ± {d.uncertainty:.3f}"))
    # whistle tones
    for geom, (_stem, figname) in names.items():
        tones = runs[geom].result.whistle_tones
        mode = WHISTLE_MODE[geom]
        lo, hi = WHISTLE_THETA
        hits = [w for w in tones if w.mode == mode and w.theta_max >= lo and w.theta_min <= hi]
        brief = (f"m{hits[0].mode} θ {hits[0].theta_min:.2f}-{hits[0].theta_max:.2f} "
                 f"{hits[0].level_db_re_main:.0f} dB"
                 if hits else ("none" if not tones else f"no mode-{mode} island"))
        rows.append(ClaimRow(f"whistle_{geom}", "V", f"G4 {geom}: whistle tones at low jet velocity, on "
                             f"pipe mode {mode} ({figname})", f"θ ≈ 3-4, mode {mode}", _whistle_text(tones),
                             f"an island of mode {mode} within θ {lo:g}-{hi:g}", _verdict(bool(hits)),
                             brief=brief))
    # bi-periodic regimes
    for geom, label in (("chamfered", "G4 chamfered (fig. 18)"), ("straight", "G4 straight (fig. 19)"),
                        ("Eb", "Eb chamfered, inharmonic modes (fig. 20)")):
        res = runs[geom].result
        frac, qp_s, longest = _quasi_periodic_fraction(res)
        rows.append(ClaimRow(f"no_biperiodic_{geom}", "V", f"{label}: no bi-periodic (combination-tone) "
                             "regime", "none", f"{100 * frac:.2f} % of sounding frames ({qp_s:.2f} s, "
                             f"longest {longest:.2f} s); "
                             f"all non-periodic {100 * res.nonperiodic_fraction:.2f} %",
                             f"<= {100 * QUASI_PERIODIC_MAX:g} % quasi-periodic frames",
                             _verdict(frac <= QUASI_PERIODIC_MAX), brief=f"{100 * frac:.2f} % ({qp_s:.2f} s)"))
    figures.append(_save(F.spectrogram_figure([runs["Eb"]]), fig_dir / "fig20_spectrogram_Eb.png"))
    figures.append(_save(F.regulation_figure([runs["chamfered"], runs["straight"], runs["Eb"]]),
                         fig_dir / "fig17_regulation_runs.png"))
    files.append(write_html(cmp, out_dir / "compare_G4_chamfered_vs_straight.html",
                            title="G4: chamfered vs straight flue channel (figs. 18-19)"))
    cj = out_dir / "compare_G4_chamfered_vs_straight.json"
    _write(cj, json.dumps(cmp.to_dict(), indent=2, default=_json_default) + "\n")
    files.append(cj)
    return add_tried_notes(rows)


def straight_head_bore_uncertainty(n: int | None = None):
    """The bore's uncertainty of the straight head's branch ends (:func:`artmouth.instruments.bore_uncertainty.
    propagate`, the first ``n`` bore samples; None: all of them)."""
    from artmouth.instruments.bore_uncertainty import propagate

    return propagate(HEADS["straight"], n)


def spectral_line_summaries(paths: dict[str, Path]) -> list[dict]:
    """The physical non-harmonic lines of each section V run (predictions: :mod:`.spectral_lines`)."""
    from .spectral_lines import run_lines, summarise

    out = []
    for key, path in paths.items():
        res, info = run_lines(path)
        out.append({"run": key, "protocol": path.stem, **info, **summarise(res)})
    return out


# --------------------------------------------------------------------------- output
def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(type(x).__name__)


def _write(path: Path, text: str) -> Path:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as e:
        raise InputFileError(f"cannot write {path}: {e.strerror or e}") from None
    return path


def _save(fig: Figure, path: Path) -> Path:
    from .figures import save_figure

    return save_figure(fig, path)
