"""``artmouth reproduce``: the paper's experiments on the simulated rig, and a table of
its claims, each with the paper's value, artmouth's value, the tolerance and pass/fail.

Every value is computed here and now (the instrument model and the controllers may
move): section IV from :mod:`artmouth.experiments.regulation`, section V from protocol
runs (``ramp_G4``, ``ramp_G4_straight``, ``ramp_Eb``) analysed by
:mod:`artmouth.acoustics` and compared by :mod:`.compare`. The control-design rows
(eq. 19) need :mod:`artmouth.regulate.linear` (issue 7), imported lazily; while it
is missing they say so. Tolerances are artmouth's reading of the paper's words where
the paper gives no number (e.g. "large disparity"); each row says which.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from matplotlib.figure import Figure

from artmouth.errors import ArtmouthError, InputFileError

PASS, FAIL, PENDING, ERROR = "pass", "fail", "pending", "error"
NEEDS_DESIGN = "needs issue 7 (control design)"

#: (geometry, paper's up, down threshold, width) from section V, figs. 18-19.
PAPER_G4 = {"chamfered": (10.6, 8.6, 2.0), "straight": (8.9, 8.4, 0.5)}
THRESHOLD_REL_TOL = 0.05  #: thresholds within 5 % of the paper's theta
WIDTH_REL_TOL = 0.25  #: hysteresis widths within 25 %
#: Whistle tones: "Vndim ~ 3 ... 4", on pipe mode 1 (chamfered, fig. 18) and 2 (straight, fig. 19).
WHISTLE_THETA = (2.5, 4.5)
WHISTLE_MODE = {"chamfered": 1, "straight": 2}
QUASI_PERIODIC_MAX = 0.01  #: combination-tone (bi-periodic) frames, fraction of sounding frames
RUNS = (("chamfered", "ramp_G4"), ("straight", "ramp_G4_straight"), ("Eb", "ramp_Eb"))


@dataclass
class ClaimRow:
    """One claim of the paper: its value, artmouth's, the tolerance and the verdict."""

    key: str
    section: str
    claim: str
    paper: str
    artmouth: str
    tolerance: str
    status: str  #: pass, fail, pending (needs a part not built) or error
    note: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Reproduction:
    rows: list[ClaimRow]
    figures: list[Path]
    files: list[Path]
    wall_s: float
    timings: dict[str, float] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        out = {PASS: 0, FAIL: 0, PENDING: 0, ERROR: 0}
        for r in self.rows:
            out[r.status] = out.get(r.status, 0) + 1
        return out


def _verdict(ok: bool) -> str:
    return PASS if ok else FAIL


# --------------------------------------------------------------------------- section IV
def _rigs():
    from artmouth.rig import RigParameters

    full = RigParameters()
    clean = full.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}})
    return full, clean


def gain_difference_rows(fig_dir: Path | None = None, figures: list[Path] | None = None) -> list[ClaimRow]:
    """Eq. 19: low-frequency gain of H(s) at 3 kPa vs 10 Pa (paper: 25 dB), from issue 7's
    :func:`artmouth.regulate.linear.low_frequency_gain_difference_db`; with its
    ``plant_tf``, the Bode diagram of fig. 10."""
    key, section = "eq19_gain_difference", "III-C"
    claim = "eq. 19: low-frequency gain difference of H(s), 3 kPa vs 10 Pa (fig. 10)"
    try:
        from artmouth.regulate import linear  # issue 7, being written
        fn = linear.low_frequency_gain_difference_db
    except (ImportError, AttributeError) as e:
        return [ClaimRow(key, section, claim, "25 dB", NEEDS_DESIGN, "± 1 dB", PENDING,
                         f"artmouth.regulate.linear not usable yet ({type(e).__name__})")]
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
    """Figs. 12-13: closed-loop +10 % steps at 10 Pa and 3 kPa, fixed vs adaptive PI."""
    from artmouth.experiments import regulation as ex
    from artmouth.regulate import controller_preset

    _, clean = _rigs()
    res = {name: [ex.step_response(clean, controller_preset(name), p) for p in (10.0, 3000.0)]
           for name in ("fixed", "adaptive")}
    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (name, title) in zip(axes, (("fixed", "fig. 12: fixed PI"), ("adaptive", "fig. 13: adaptive ki"))):
        for s, colour in zip(res[name], ("tab:blue", "tab:green")):
            ax.plot(s.t_s * 1e3, s.response, color=colour, label=f"Pm0 = {s.pm0_pa:g} Pa "
                    f"(rise {s.rise_time_s * 1e3:.2f} ms)")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("time after the step (ms)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("(Pm - Pm0) / step")
    figures.append(_save(fig, fig_dir / "fig12_13_step_responses.png"))

    def row(key, section, claim, paper, pair, tolerance, ok):
        a, b = (s.rise_time_s for s in pair)
        dead = [s.pm0_pa for s in pair if not (s.rise_time_s > 0 and np.isfinite(s.response).all()
                                                and abs(float(s.response[-1])) > 0.5)]
        if dead:
            return ClaimRow(key, section, claim, paper, "no step response at " + ", ".join(
                f"{p:g} Pa" for p in dead) + " (the rig did not follow the target)", tolerance, FAIL)
        r = max(a, b) / min(a, b)
        return ClaimRow(key, section, claim, paper, f"rise {a * 1e3:.2f} / {b * 1e3:.2f} ms = {r:.1f}x",
                        tolerance, _verdict(ok(r)))

    return [
        row("step_disparity_fixed", "IV-A3", "step responses at 10 Pa and 3 kPa, one fixed PI: "
            "large disparity (fig. 12)", "large disparity", res["fixed"], ">= 10x (artmouth's reading)",
            lambda r: r >= 10),
        row("step_homogenised_adaptive", "IV-A4", "ki adapted by eq. 27 homogenises the step "
            "responses (fig. 13)", "homogenised", res["adaptive"], "<= 2x (artmouth's reading)",
            lambda r: r <= 2),
    ]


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
                             "|mean| <= 1 Pa", _verdict(abs(r["mean_error_pa"]) <= 1.0)))
    return rows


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
                     ">= 10x (artmouth's reading)", _verdict(r >= 10))]


# --------------------------------------------------------------------------- section V
def run_protocols(run_dir: Path, log: Callable[[str], None],
                  protocols: dict[str, str | Path] | None = None) -> dict[str, Path]:
    """Run each protocol (name or file; default :data:`RUNS`) to ``run_dir``."""
    from artmouth.runner import run_protocol
    from artmouth.protocol.loader import load_protocol

    out = {}
    for key, name in (protocols or dict(RUNS)).items():
        path = run_dir / f"{Path(str(name)).stem}.mcap"
        t0 = time.perf_counter()
        res = run_protocol(load_protocol(name), output=path)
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
    from artmouth.acoustics.regimes import QUASI_PERIODIC, SILENT
    from artmouth.acoustics.runs import runs as contiguous

    kind = result.frames.kind
    sounding = int(np.sum(kind != SILENT))
    qp = int(np.sum(kind == QUASI_PERIODIC))
    start, stop, val = contiguous(kind)
    longest = int(max((b - a for a, b, v in zip(start, stop, val) if v == QUASI_PERIODIC), default=0))
    hop = result.spec.hop_s
    return (qp / sounding if sounding else 0.0), qp * hop, longest * hop


def section_v_rows(runs: dict, fig_dir: Path, figures: list[Path], out_dir: Path,
                   files: list[Path]) -> list[ClaimRow]:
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
                                 f"θ = {th.theta:.3f} ± {th.theta_uncertainty:.3f} ({th.pressure_pa:.1f} Pa)",
                                 f"± {tol:.2f} (5 %)", _verdict(abs(th.theta - paper) <= tol)))
        tol = WIDTH_REL_TOL * width_p
        claim = f"G4 {geom}: hysteresis width of the regime change ({figname})"
        if rc is None or rc.width is None:
            rows.append(ClaimRow(f"g4_{geom}_width", "V", claim, f"{width_p:g}", "not found",
                                 f"± {tol:.3g}", FAIL))
        else:
            rows.append(ClaimRow(f"g4_{geom}_width", "V", claim, f"{width_p:g}",
                                 f"{rc.width:.3f} ± {rc.width_uncertainty:.3f}", f"± {tol:.3g} (25 %)",
                                 _verdict(abs(rc.width - width_p) <= tol)))
    # the paper's conclusion: chamfers -> higher threshold (louder), wider hysteresis (safer)
    diffs = {d.quantity: d for d in cmp.regime_change_differences()}  # straight - chamfered
    for q, claim, paper in (("theta_up", "chamfers raise the 1 -> 2 threshold (plays louder)",
                             "10.6 vs 8.9: +1.7"),
                            ("width", "chamfers widen the hysteresis (safer transition)",
                             "2.0 vs 0.5: +1.5")):
        d = diffs.get(q)
        if d is None:
            rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper, "not found",
                                 "> 0 by >= 2 u", FAIL))
            continue
        eff = -d.difference  # chamfered - straight
        rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper,
                             f"{d.reference_value:.3f} vs {d.run_value:.3f}: {eff:+.3f} ± {d.uncertainty:.3f}",
                             "> 0 by >= 2 u", _verdict(eff > 0 and eff >= 2 * d.uncertainty)))
    # whistle tones
    for geom, (stem, figname) in names.items():
        tones = runs[geom].result.whistle_tones
        mode = WHISTLE_MODE[geom]
        lo, hi = WHISTLE_THETA
        ok = any(w.mode == mode and w.theta_max >= lo and w.theta_min <= hi for w in tones)
        rows.append(ClaimRow(f"whistle_{geom}", "V", f"G4 {geom}: whistle tones at low jet velocity, on "
                             f"pipe mode {mode} ({figname})", f"θ ≈ 3-4, mode {mode}", _whistle_text(tones),
                             f"an island of mode {mode} within θ {lo:g}-{hi:g}", _verdict(ok)))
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
                             _verdict(frac <= QUASI_PERIODIC_MAX)))
    figures.append(_save(F.spectrogram_figure([runs["Eb"]]), fig_dir / "fig20_spectrogram_Eb.png"))
    figures.append(_save(F.regulation_figure([runs["chamfered"], runs["straight"], runs["Eb"]]),
                         fig_dir / "fig17_regulation_runs.png"))
    files.append(write_html(cmp, out_dir / "compare_G4_chamfered_vs_straight.html",
                            title="G4: chamfered vs straight flue channel (figs. 18-19)"))
    cj = out_dir / "compare_G4_chamfered_vs_straight.json"
    _write(cj, json.dumps(cmp.to_dict(), indent=2, default=_json_default) + "\n")
    files.append(cj)
    return rows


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


def markdown_table(rows: list[ClaimRow]) -> str:
    head = "| claim | paper | artmouth | tolerance | result |\n|---|---|---|---|---|\n"
    body = []
    for r in rows:
        cells = [f"{r.claim} [{r.section}]", r.paper, r.artmouth, r.tolerance,
                 r.status.upper() if r.status in (PASS, FAIL) else r.status]
        body.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return head + "\n".join(body) + "\n"


def text_table(rows: list[ClaimRow]) -> str:
    """The table for a terminal."""
    w = [max(len(r.claim) for r in rows), 0, 0, 0]
    w = [min(w[0], 78), max(len(r.paper) for r in rows), max(len(r.artmouth) for r in rows),
         max(len(r.tolerance) for r in rows)]
    w[1], w[2], w[3] = min(w[1], 36), min(w[2], 60), min(w[3], 42)
    lines = [f"{'claim':<{w[0]}}  {'paper':<{w[1]}}  {'artmouth':<{w[2]}}  {'tolerance':<{w[3]}}  result"]
    for r in rows:
        lines.append(f"{r.claim[:w[0]]:<{w[0]}}  {r.paper[:w[1]]:<{w[1]}}  {r.artmouth[:w[2]]:<{w[2]}}  "
                     f"{r.tolerance[:w[3]]:<{w[3]}}  {r.status.upper() if r.status in (PASS, FAIL) else r.status}")
    return "\n".join(lines)


def html_table(rows: list[ClaimRow], figures: list[Path], out_dir: Path, wall_s: float) -> str:
    import html as H

    from .html import CSS

    tr = []
    for r in rows:
        cls = {PASS: "pass", FAIL: "fail"}.get(r.status, "pending")
        tr.append("<tr class=\"{}\">{}</tr>".format(cls, "".join(
            f"<td class=\"text\">{H.escape(c)}</td>" for c in
            (f"{r.claim} [{r.section}]", r.paper, r.artmouth, r.tolerance, r.status, r.note))))
    figs = "".join(f'<figure><img alt="{H.escape(p.name)}" src="{H.escape(str(p.relative_to(out_dir)))}">'
                   f"<figcaption>{H.escape(p.name)}</figcaption></figure>" for p in figures)
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>artmouth reproduce"
            f"</title><style>{CSS} tr.pass td:nth-child(5) {{ color: #0a5; }} "
            "tr.fail td:nth-child(5) { color: #c00; font-weight: 600; } tr.pending td { color: #777; }"
            "</style></head><body><h1>Reproduction of Ferrand et al. on the simulated rig</h1>"
            f"<p class=\"meta\">computed in {wall_s:.0f} s</p>"
            "<table id=\"claims\"><thead><tr><th class=\"text\">claim</th><th class=\"text\">paper</th>"
            "<th class=\"text\">artmouth</th><th class=\"text\">tolerance</th><th class=\"text\">result</th>"
            f"<th class=\"text\">note</th></tr></thead><tbody>{''.join(tr)}</tbody></table>{figs}</body></html>\n")


def reproduce(out_dir: str | Path = "reproduce", *, keep_runs: bool = False,
              log: Callable[[str], None] = print,
              protocols: dict[str, str | Path] | None = None) -> Reproduction:
    """Run everything, write figures and the claims table to ``out_dir``.

    protocols: the section V runs by key (chamfered, straight, Eb), protocol names or
    files; default :data:`RUNS` (the shipped 120 s ramps)."""
    from .runs import load_run

    t_start = time.perf_counter()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".artmouth-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise InputFileError(f"cannot write to {out}: {e.strerror or e}") from None
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    rows: list[ClaimRow] = []
    figures: list[Path] = []
    files: list[Path] = []
    timings: dict[str, float] = {}

    def stage(name: str, fn):
        """Run one stage; a failure becomes an error row (the table still comes out)."""
        t0 = time.perf_counter()
        log(f"{name} ...")
        try:
            got = fn()
        except (ArtmouthError, ArithmeticError, ValueError, RuntimeError) as e:
            msg = " ".join(str(e).split())
            log(f"  {name} failed: {type(e).__name__}: {msg}")
            got = [ClaimRow(f"error_{len(rows)}", "-", f"{name}: the experiment failed", "-",
                            f"{type(e).__name__}: {msg}"[:300], "-", ERROR)]
        timings[name] = time.perf_counter() - t0
        return got

    rows += stage("eq. 19 gain difference", lambda: gain_difference_rows(fig_dir, figures))
    rows += stage("step responses (figs. 12-13)", lambda: step_rows(fig_dir, figures))
    rows += stage("ramp tracking (fig. 14)", ramp_rows)
    rows += stage("steady error", steady_rows)
    rows += stage("dither hysteresis (fig. 15)", lambda: dither_rows(fig_dir, figures))
    tmp = None
    if keep_runs:
        run_dir = out / "runs"
        run_dir.mkdir(exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="artmouth-reproduce-")
        run_dir = Path(tmp.name)
    try:
        def section_v():
            t0 = time.perf_counter()
            paths = run_protocols(run_dir, log, protocols)
            timings["protocol runs"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            runs = {k: load_run(p, label=p.stem) for k, p in paths.items()}
            timings["analysis"] = time.perf_counter() - t0
            return section_v_rows(runs, fig_dir, figures, out, files)

        rows += stage("section V: protocol runs, analysis, claims and figures (figs. 17-20)", section_v)
    finally:
        if tmp is not None:
            tmp.cleanup()
    wall = time.perf_counter() - t_start
    result = Reproduction(rows, figures, files, wall, timings)
    files.append(_write(out / "claims.md", "# artmouth reproduce: the paper's claims\n\n"
                        + markdown_table(rows) + f"\ncomputed in {wall:.0f} s\n"))
    files.append(_write(out / "claims.json", json.dumps(
        {"rows": [r.to_dict() for r in rows], "counts": result.counts(), "wall_s": wall, "timings_s": timings,
         "figures": [str(p.relative_to(out)) for p in figures]}, indent=2) + "\n"))
    files.append(_write(out / "claims.html", html_table(rows, figures, out, wall)))
    return result

