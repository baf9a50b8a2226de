"""``artmouth reproduce``: the paper's experiments on the simulated rig, and a table of
its claims, each with the paper's value, artmouth's value, the tolerance and pass/fail.

:func:`reproduce` runs the experiments (:mod:`.reproduce_experiments`: section IV, and section V
from protocol runs), labels the rows (:mod:`.claims`: identity / fitted / predicted, the exit
status) and renders them here: claims.md, claims.json, claims.html and the terminal table.
The names of the two other modules are re-exported (``from artmouth.report.reproduce import
fitted_parameters`` keeps working).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from artmouth.errors import ArtmouthError, InputFileError

from .claims import (  # noqa: F401
    BORE_ROWS,
    CALIBRATED,
    CHAMFER_FIELDS,
    CONDITIONS,
    ERROR,
    EXIT_RULE,
    FAIL,
    FITTED,
    FITTED_GOAL,
    HALF_CALIBRATED,
    HEADS,
    IDENTITY,
    KIND_OF,
    KINDS,
    NEEDS_DESIGN,
    PAPER_G4,
    PASS,
    PENDING,
    PREDICTED,
    QUASI_PERIODIC_MAX,
    SPECTRAL_CRITERION,
    THRESHOLD_REL_TOL,
    TRIED_IF_FAILED,
    WHISTLE_MODE,
    WHISTLE_THETA,
    WIDTH_REL_TOL,
    ClaimRow,
    Reproduction,
    add_tried_notes,
    apply_bore_uncertainty,
    chosen_on_targets,
    exit_status,
    fitted_parameters,
    label,
    label_calibrated,
)

# the experiments (re-exported; reproduce() looks them up here, so a test can replace one)
from .reproduce_experiments import (  # noqa: F401
    RUNS,
    WINDWAY_POINTS,
    _write,
    dither_rows,
    gain_difference_rows,
    ramp_rows,
    run_protocols,
    section_v_rows,
    spectral_line_summaries,
    steady_rows,
    step_rows,
    straight_head_bore_uncertainty,
    windway_rows,
)


def _result(r: ClaimRow) -> str:
    return r.status.upper() if r.status in (PASS, FAIL) else r.status


def markdown_table(rows: list[ClaimRow]) -> str:
    head = "| claim | kind | paper | artmouth | tolerance | result |\n|---|---|---|---|---|---|\n"
    body = []
    for r in rows:
        cells = [f"{r.claim} [{r.section}]", r.kind, r.paper, r.artmouth, r.tolerance, _result(r)]
        body.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return head + "\n".join(body) + "\n"


def markdown_notes(rows: list[ClaimRow]) -> str:
    """The notes of the rows that did not pass (what was tried) and of the rows measured in stated conditions."""
    lines = [f"- `{r.key}` ({r.kind}, {r.status.upper()}): {r.note}" for r in rows
             if r.note and (r.status != PASS or r.key in CONDITIONS)]
    return "\n".join(["## Notes: what was tried, measuring conditions", "", *lines, "", ""]) if lines else ""


def markdown_kinds(rows: list[ClaimRow], fitted: list[dict]) -> str:
    """Why each identity and fitted row is one, and the fitted parameters."""
    out = ["## Kinds", "", "identity: true by construction for any rig; fitted: a model parameter was tuned "
           "to it; predicted: everything else.", ""]
    out += [f"- `{r.key}` ({r.kind}): {r.kind_reason}" for r in rows if r.kind_reason]
    if fitted:
        out += ["", "## Fitted parameters", "", "| parameter | value | fitted to |", "|---|---|---|"]
        out += [f"| {f['name']} | {f['value']:g} | {f['target']} |" for f in fitted]
    return "\n".join(out) + "\n"


def markdown_chosen(res: Reproduction) -> str:
    """The choices made on targets besides the fitted parameters, the bore's uncertainty, the spectral criterion
    and the physical non-harmonic lines (predictions)."""
    out = []
    if res.chosen:
        out += ["", "## Chosen on targets (besides the fitted parameters)", "",
                "| choice | value | chosen on | affects |", "|---|---|---|---|"]
        out += [f"| {c['name']} | {c['value']} | {c['chosen_on']} | {c['affects']} |" for c in res.chosen]
    b = res.bore_uncertainty
    if b:
        u = ", ".join(f"{e} {v:.3f}" for e, v in b["u"].items())
        out += ["", "## The bore's uncertainty (straight head)", "",
                f"{b['n_samples']} bores within the bore file's stated uncertainty ({b['method']}): standard "
                f"uncertainty of the branch ends {u}; added in quadrature to each row's ramp uncertainty "
                f"({', '.join(f'`{k}`' for k in BORE_ROWS)})."]
    out += ["", "## Spectral criterion", "", SPECTRAL_CRITERION + "."]
    if res.spectral_lines:
        from .spectral_lines import markdown_table as lines_table

        out += ["", "Physical non-harmonic lines of the section V runs (predictions, dB re the fundamental: "
                "largest / median of the per-segment largest (segments with one)):", "",
                lines_table({f"{s['protocol']} ({s['run']})": s for s in res.spectral_lines}).rstrip()]
    return "\n".join(out) + "\n"


def markdown_parameters(res: Reproduction) -> str:
    """Every recorder parameter: value, physical range, fitted, in range."""
    if not res.parameters:
        return ""
    table, sm = res.parameters, res.parameter_summary()
    out = ["", f"## Recorder parameters ({', '.join(sorted(HEADS.values()))})", "",
           f"{sm['fitted']} fitted (goal: at most {sm['fitted_goal']}); outside their physical range: "
           f"{', '.join(sm['outside_range']) or 'none'}; ad hoc (no physical meaning): "
           f"{', '.join(sm['ad_hoc']) or 'none'}.",
           "", "| head | parameter | value | range | in range | fitted | kind | source |",
           "|---|---|---|---|---|---|---|---|"]
    for r in table:
        rng = "-" if r["range"] is None else f"{r['range'][0]:g}-{r['range'][1]:g} {r['unit']}"
        ok = {True: "yes", False: "**no**", None: "-"}[r["in_range"]]
        out.append(f"| {r['geometry']} | {r['parameter']} | {r['value']:g} | {rng} | {ok} | "
                   f"{'yes' if r['fitted'] else 'no'} | {r['kind']} | {r['source']} |")
    return "\n".join(out) + "\n"


def parameter_line(res: Reproduction) -> str:
    """One line for the terminal: the fitted count against the goal, the parameters outside their range."""
    if not res.parameters:
        return "recorder parameters: table unavailable"
    sm = res.parameter_summary()
    names = ", ".join(f"{f['parameter']} = {f['value']:g}" for f in res.fitted)
    outside = f" ({', '.join(sm['outside_range'])})" if sm["outside_range"] else ""
    return (f"recorder model ({', '.join(sorted(HEADS.values()))}): {sm['fitted']} fitted parameters"
            + (f" ({names})" if names else "") + f" (goal <= {sm['fitted_goal']}), "
            f"{len(sm['outside_range'])} outside their physical range{outside}, {len(sm['ad_hoc'])} ad hoc")


#: Terminal table column widths: result, short claim, kind, paper, artmouth, tolerance; with
#: five 2-space gaps the table is :data:`TEXT_TABLE_WIDTH` columns wide.
TEXT_WIDTHS = (7, 25, 9, 15, 22, 12)
TEXT_TABLE_WIDTH = 100


def _cut(text: str, width: int) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[:width - 1] + "…"


def _short_paper(t: str) -> str:
    import re

    t = re.sub(r"\s*\(.*\)", "", t)  # "same (about 30 Pa on the real rig)" -> "same"
    return t.split(": ")[-1]  # "10.6 vs 8.9: +1.7" -> "+1.7"


def _short_tolerance(t: str) -> str:
    import re

    t = re.sub(r"\s*\((?:artmouth's reading|\d+ %)\)", "", t)
    t = re.sub(r"an island of mode (\d+) within θ (\S+)", r"m\1 θ \2", t)
    t = t.replace(">= ", "≥").replace("<= ", "≤").replace(" of each other", "")
    return t.replace(" quasi-periodic frames", " q-p")


def text_table(rows: list[ClaimRow]) -> str:
    """The table for a terminal (at most :data:`TEXT_TABLE_WIDTH` columns): abbreviated
    claims and values; the full text is in claims.md, claims.json and claims.html."""
    head = ("result", "claim", "kind", "paper", "artmouth", "tolerance")
    lines = ["  ".join(f"{c:<{w}}" for c, w in zip(head, TEXT_WIDTHS, strict=False)).rstrip()]
    for r in rows:
        cells = (_result(r), r.short or r.claim, r.kind, _short_paper(r.paper), r.brief or r.artmouth,
                 _short_tolerance(r.tolerance))
        line = "  ".join(f"{_cut(c, w):<{w}}" for c, w in zip(cells, TEXT_WIDTHS, strict=False)).rstrip()
        lines.append(line[:TEXT_TABLE_WIDTH])
    return "\n".join(lines)


def summary_line(res: Reproduction) -> str:
    """``N pass, N fail ...`` with the failures by kind."""
    c = res.counts()
    bad = [f"{n} {k}" for k, by in res.counts_by_kind().items() if (n := by.get(FAIL, 0) + by.get(ERROR, 0))]
    return (f"{c[PASS]} pass, {c[FAIL]} fail, {c[PENDING]} pending, {c[ERROR]} error"
            + (f" (failed or erred: {', '.join(bad)})" if bad else ""))


def html_table(rows: list[ClaimRow], figures: list[Path], out_dir: Path, wall_s: float,
               fitted: Sequence[dict] = ()) -> str:
    import html as H

    from .html import CSS

    tr = []
    for r in rows:
        cls = {PASS: "pass", FAIL: "fail"}.get(r.status, "pending")
        note = "; ".join(x for x in (r.note, r.kind_reason) if x)
        tr.append("<tr class=\"{}\">{}</tr>".format(cls, "".join(
            f"<td class=\"text\">{H.escape(c)}</td>" for c in
            (f"{r.claim} [{r.section}]", r.kind, r.paper, r.artmouth, r.tolerance, r.status, note))))
    figs = "".join(f'<figure><img alt="{H.escape(p.name)}" src="{H.escape(str(p.relative_to(out_dir)))}">'
                   f"<figcaption>{H.escape(p.name)}</figcaption></figure>" for p in figures)
    fit = "".join(f"<tr><td class=\"text\">{H.escape(f['name'])}</td><td>{f['value']:g}</td>"
                  f"<td class=\"text\">{H.escape(f['target'])}</td></tr>" for f in fitted)
    if fit:
        fit = ("<h2>Fitted parameters</h2><table id=\"fitted\"><thead><tr><th class=\"text\">parameter</th>"
               "<th>value</th><th class=\"text\">fitted to</th></tr></thead><tbody>" + fit + "</tbody></table>")
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>artmouth reproduce"
            f"</title><style>{CSS} tr.pass td:nth-child(6) {{ color: #0a5; }} "
            "tr.fail td:nth-child(6) { color: #c00; font-weight: 600; } tr.pending td { color: #777; }"
            "</style></head><body><h1>Reproduction of Ferrand et al. on the simulated rig</h1>"
            f"<p class=\"meta\">computed in {wall_s:.0f} s</p>"
            "<p>kind: <b>identity</b> true by construction for any rig; <b>fitted</b> a model parameter was "
            "tuned to it; <b>predicted</b> everything else (the note says why a row is an identity or fitted)."
            "</p><table id=\"claims\"><thead><tr><th class=\"text\">claim</th><th class=\"text\">kind</th>"
            "<th class=\"text\">paper</th>"
            "<th class=\"text\">artmouth</th><th class=\"text\">tolerance</th><th class=\"text\">result</th>"
            f"<th class=\"text\">note</th></tr></thead><tbody>{''.join(tr)}</tbody></table>{fit}{figs}</body></html>\n")


def reproduce(out_dir: str | Path = "reproduce", *, keep_runs: bool = False, force: bool = False,
              log: Callable[[str], None] = print,
              protocols: dict[str, str | Path] | None = None, bore_samples: int | None = None) -> Reproduction:
    """Run everything, write figures and the claims table to ``out_dir``.

    protocols: the section V runs by key (chamfered, straight, Eb), protocol names or
    files; default :data:`RUNS` (the shipped 120 s ramps). bore_samples: how many bore samples the
    straight head's bore uncertainty uses (None: all of the file's; 0: not computed, the rows say so)."""
    from .loaded_run import load_run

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

    def stage(name: str, fn, kind: str = PREDICTED):
        """Run one stage; a failure becomes an error row of ``kind`` (the table still comes out)."""
        t0 = time.perf_counter()
        log(f"{name} ...")
        try:
            got = fn()
        except (ArtmouthError, ArithmeticError, ValueError, RuntimeError) as e:
            msg = " ".join(str(e).split())
            log(f"  {name} failed: {type(e).__name__}: {msg}")
            got = [ClaimRow(f"error_{len(rows)}", "-", f"{name}: the experiment failed", "-",
                            f"{type(e).__name__}: {msg}"[:300], "-", ERROR, kind=kind, short=f"{name}: error")]
        timings[name] = time.perf_counter() - t0
        return got

    rows += stage("eq. 19 gain difference", lambda: gain_difference_rows(fig_dir, figures), IDENTITY)
    rows += stage("step responses (figs. 12-13)", lambda: step_rows(fig_dir, figures))
    rows += stage("ramp tracking (fig. 14)", ramp_rows)
    rows += stage("steady error", steady_rows, IDENTITY)
    rows += stage("dither hysteresis (fig. 15)", lambda: dither_rows(fig_dir, figures))
    rows += stage("recorder with the two-way windway (fig. 17)", windway_rows)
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
            paths = run_protocols(run_dir, log, protocols, force=force)
            timings["protocol runs"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            runs = {k: load_run(p, label=p.stem) for k, p in paths.items()}
            timings["analysis"] = time.perf_counter() - t0
            got = section_v_rows(runs, fig_dir, figures, out, files)
            t0 = time.perf_counter()
            spectral.extend(spectral_line_summaries(paths))
            timings["spectral lines"] = time.perf_counter() - t0
            return got

        spectral: list[dict] = []

        rows += stage("section V: protocol runs, analysis, claims and figures (figs. 17-20)", section_v)
    finally:
        if tmp is not None:
            tmp.cleanup()
    bore = None
    if bore_samples != 0:
        t0 = time.perf_counter()
        log("the bore's uncertainty (straight head, continuation) ...")
        try:
            bore = straight_head_bore_uncertainty(bore_samples)
            apply_bore_uncertainty(rows, bore)
        except (ArtmouthError, ArithmeticError, ValueError, RuntimeError, OSError) as e:  # the table still comes out
            log(f"  the bore's uncertainty failed: {type(e).__name__}: {' '.join(str(e).split())}")
        timings["bore uncertainty"] = time.perf_counter() - t0
    label(rows)
    try:
        from artmouth.instruments.parameter_table import parameter_table

        fitted = fitted_parameters()
        parameters = parameter_table(sorted(HEADS.values()), fitted=[{"geometry": h, "parameter": f["parameter"]}
                                                                     for f in fitted for h in f["heads"]])
    except (ArtmouthError, OSError, ValueError, KeyError) as e:  # the table still comes out
        log(f"  recorder parameters unavailable: {type(e).__name__}: {e}")
        fitted, parameters = [], []
    label_calibrated(rows, fitted)
    wall = time.perf_counter() - t_start
    result = Reproduction(rows, figures, files, wall, timings, fitted, parameters, chosen_on_targets(),
                          bore.to_dict() if bore is not None else None, spectral)
    files.append(_write(out / "claims.md", "# artmouth reproduce: the paper's claims\n\n"
                        + markdown_table(rows) + f"\ncomputed in {wall:.0f} s\n\n" + markdown_notes(rows)
                        + markdown_kinds(rows, fitted) + markdown_chosen(result) + markdown_parameters(result)))
    files.append(_write(out / "claims.json", json.dumps(result.to_dict(out), indent=2) + "\n"))
    files.append(_write(out / "claims.html", html_table(rows, figures, out, wall, fitted)))
    return result

