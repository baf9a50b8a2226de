"""Self-contained HTML comparison report: figures embedded as base64 PNG, inline CSS
(with print rules), no script, no external resource: readable offline and printable."""

from __future__ import annotations

import datetime as _dt
import html
import math
from pathlib import Path

import artmouth
from artmouth.errors import InputFileError

from . import figures as F
from .compare import BUDGET_HEAD, Comparison, budget_notes, budget_rows, statistics_windows

CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 1.5em auto;
       max-width: 1250px; color: #222; line-height: 1.35; padding: 0 1em; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.15em; margin-top: 1.6em;
     border-bottom: 1px solid #bbb; }
p.meta { color: #555; font-size: 0.9em; margin-top: 0; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.55em; text-align: right; }
th { background: #eee; } td.text, th.text { text-align: left; }
tr.regime-change td { font-weight: 600; }
figure { margin: 0.8em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; }
.warning { background: #fff3cd; border: 1px solid #e0c060; padding: 0.4em 0.7em; }
.significant { color: #0a5; } .not-significant { color: #a50; }
@media print {
  body { max-width: none; margin: 0; font-size: 10pt; }
  h2 { page-break-after: avoid; } table, figure { page-break-inside: avoid; }
  figure img { border: none; }
}
"""


def _e(x) -> str:
    return html.escape("" if x is None else str(x))


def _num(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "&ndash;"
    return f"{x:.{digits}f}"


def _pm(x, u, digits: int = 3) -> str:
    if x is None:
        return "&ndash;"
    if u is None or not math.isfinite(u):
        return _num(x, digits)
    return f"{x:.{digits}f} &plusmn; {u:.{digits}f}"


def _table(table_id: str, head: list[str], rows: list[tuple[list[str], str]], text_cols: int = 1) -> str:
    th = "".join(f'<th class="text">{h}</th>' if i < text_cols else f"<th>{h}</th>"
                 for i, h in enumerate(head))
    body = []
    for cells, cls in rows:
        tds = "".join(f'<td class="text">{c}</td>' if i < text_cols else f"<td>{c}</td>"
                      for i, c in enumerate(cells))
        body.append(f'<tr class="{cls}">{tds}</tr>' if cls else f"<tr>{tds}</tr>")
    return (f'<table id="{table_id}"><thead><tr>{th}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table>")


def _figure(fig_id: str, fig, caption: str, dpi: int) -> str:
    data = F.png_base64(fig, dpi=dpi)
    return (f'<figure id="{fig_id}"><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def threshold_rows(cmp: Comparison) -> list[tuple[list[str], str]]:
    rows = []
    for s in cmp.runs:
        if not s.pairs:
            rows.append(([_e(s.label), "none found"] + ["&ndash;"] * 6, ""))
        rc = s.regime_change
        for p in s.pairs:
            up, dn = p.up, p.down
            rows.append(([
                _e(s.label), _e(p.key) + (" (regime change)" if p is rc else ""),
                _pm(up.theta, up.theta_uncertainty) if up else "&ndash;",
                _pm(up.pressure_pa, up.pressure_uncertainty_pa, 1) if up else "&ndash;",
                _pm(dn.theta, dn.theta_uncertainty) if dn else "&ndash;",
                _pm(dn.pressure_pa, dn.pressure_uncertainty_pa, 1) if dn else "&ndash;",
                _pm(p.width, p.width_uncertainty),
                f"{up.n if up else 0}/{dn.n if dn else 0}",
            ], "regime-change" if p is rc else ""))
    return rows


def build_html(cmp: Comparison, title: str = "artmouth comparison report", dpi: int = 100) -> str:
    """The report as one HTML string."""
    runs = [s.run for s in cmp.runs]
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_e(title)}</title>"
             f"<style>{CSS}</style></head><body>",
             f"<h1>{_e(title)}</h1>",
             f'<p class="meta">{len(runs)} run(s); reference: {_e(cmp.reference.label)}; '
             f"generated {now} by artmouth {_e(artmouth.__version__)}. "
             "Uncertainties are one standard uncertainty; differences are run &minus; reference.</p>"]
    if cmp.mixed:
        mixed = "; ".join(f"{k}: {', '.join(map(str, v))}" for k, v in cmp.mixed.items())
        parts.append(f'<p class="warning">Mixed instruments compared on request: {_e(mixed)}</p>')
    for w in cmp.warnings:
        parts.append(f'<p class="warning">{_e(w)}</p>')

    parts.append("<h2>Regime thresholds and hysteresis</h2>")
    parts.append(_table("thresholds", ["run", "regimes", "&theta; up", "Pm up (Pa)", "&theta; down",
                                       "Pm down (Pa)", "width (&theta;)", "sweeps up/down"],
                        threshold_rows(cmp), text_cols=2))
    single = [s.label for s in cmp.runs if any(t is not None and t.n == 1 for p in s.pairs for t in (p.up, p.down))]
    parts.append("<p>Up (down) thresholds are the mean &theta; of the up-going (down-going) transitions "
                 "over the sweeps; the uncertainty combines each transition's own uncertainty with the "
                 "sweep-to-sweep scatter; Pm uncertainty = 2&middot;Pm&middot;u(&theta;)/&theta;."
                 + (f" Runs with a single sweep ({_e(', '.join(single))}): the uncertainty is the analysis' "
                    "resolution only; repeatability is not measured (record several up/down cycles for it)."
                    if single else "") + "</p>")
    parts.append("<p>Windows: " + "; ".join(_e(statistics_windows(s.run)) for s in cmp.runs) + ".</p>")
    budget = budget_rows(cmp)
    if budget:
        parts.append("<h2>Uncertainty budgets of the regime change</h2>")
        parts.append(_table("budgets", BUDGET_HEAD, [([_e(c) for c in r], "") for r in budget], text_cols=3))
        parts.append("<p>Standard uncertainties (k = 1) in &theta; units, combined in quadrature "
                     "(artmouth.acoustics.uncertainty). For the reference run: "
                     + "; ".join(_e(n) for n in budget_notes(cmp)) + ".</p>")
    if len(cmp.runs) > 1:
        parts.append("<h2>Differences to the reference</h2>")
        rows = []
        rc_diffs = set(map(id, cmp.regime_change_differences()))
        for d in cmp.differences:
            digits = 1 if d.quantity.startswith("pressure") else 3
            sig = d.sigma
            cls = "significant" if sig >= 2 else "not-significant"
            rows.append(([_e(f"{d.run} − {d.reference}"), _e(d.pair), _e(d.quantity),
                          _num(d.run_value, digits), _num(d.reference_value, digits),
                          _pm(d.difference, d.uncertainty, digits),
                          f'<span class="{cls}">{"&infin;" if math.isinf(sig) else f"{sig:.1f}"}</span>'],
                         "regime-change" if id(d) in rc_diffs else ""))
        parts.append(_table("differences", ["runs", "regimes", "quantity", "run", "reference",
                                            "difference", "|diff|/u"], rows, text_cols=3))

    parts.append("<h2>Transition diagrams</h2>")
    parts.append(_figure("fig-transitions", F.transition_figure(runs),
                         F.transition_figure_caption(len(runs), F.diagram_modes(runs)), dpi))

    parts.append("<h2>Whistle tones</h2>")
    rows = []
    for s in cmp.runs:
        for tone in s.run.result.whistle_tones:
            rows.append(([_e(s.label), _e(tone.direction), str(tone.mode),
                          f"{tone.theta_min:.2f} &ndash; {tone.theta_max:.2f}",
                          f"{tone.pressure_min_pa:.1f} &ndash; {tone.pressure_max_pa:.1f}",
                          _num(tone.frequency_hz, 1), _num(tone.level_db_re_main, 1)], ""))
        if not s.run.result.whistle_tones:
            rows.append(([_e(s.label), "none found", "", "", "", "", ""], ""))
    parts.append(_table("whistle-tones", ["run", "sweep", "pipe mode", "&theta; range", "Pm range (Pa)",
                                          "frequency (Hz)", "level (dB re main)"], rows, text_cols=2))

    parts.append("<h2>Spectrograms</h2>")
    parts.append(_figure("fig-spectrograms", F.spectrogram_figure(runs), F.SPECTROGRAM_CAPTION, dpi))

    parts.append("<h2>Regulation quality</h2>")
    parts.append("<p>Tracking error measured &minus; target over each run's window: after the first "
                 "0.5 s, up to the run's end (the fail-safe tail after it, target 0 Pa, left out): "
                 + "; ".join(f"{_e(s.label)} {s.run.regulation.window_s[0]:.2f}&ndash;"
                             f"{s.run.regulation.window_s[1]:.2f} s" for s in cmp.runs)
                 + ". &theta; scatter at a transition = &theta;&middot;rms/(2&middot;Pm) from the "
                 "rms error within &plusmn;0.5 s of it. A regulation scatter comparable with a "
                 "threshold difference would make that difference untrustworthy.</p>")
    rows = []
    for s in cmp.runs:
        q = s.run.regulation
        rows.append(([_e(s.label), _num(q.mean_error_pa, 3), _num(q.rms_error_pa, 3),
                      _num(q.p95_abs_error_pa, 2), _num(q.max_abs_error_pa, 2),
                      _num(q.true_mean_error_pa, 3), _num(q.true_rms_error_pa, 3),
                      _num(100 * q.relative_rms_error, 2), _num(q.max_theta_jitter, 4),
                      _num(100 * s.run.result.nonperiodic_fraction, 2)], ""))
    parts.append(_table("regulation", ["run", "mean error (Pa)", "rms error (Pa)", "95 % |error| (Pa)",
                                       "max |error| (Pa)", "true mean error (Pa)", "true rms error (Pa)",
                                       "rms / target (%)", "max &theta; scatter at transitions",
                                       "non-periodic frames (%)"], rows))
    parts.append(_figure("fig-regulation", F.regulation_figure(runs),
                         "Mouth pressure and target (top); tracking error (bottom: its min-max envelope, so no "
                         "extreme is decimated away) over the statistics' window in dark grey, the left-out start "
                         "and fail-safe tail light grey, the largest |error| of the window marked, the transitions "
                         "dashed.", dpi))

    parts.append("<h2>Runs</h2>")
    rows = []
    for s in cmp.runs:
        desc = s.run.describe()
        rows.append(([_e(desc["run"]), _e(desc["geometry"]), _e(desc["fingering"]), _num(desc["f1_hz"], 1),
                      _num(desc["W_m"] * 1e3 if desc["W_m"] else None, 2), _e(desc["controller"]),
                      _e(desc["seed"]), _e(desc["date"]), _e(desc["status"]), _num(desc["duration_s"], 1),
                      _e(desc["protocol"]), _e(desc["artmouth"]), _e(desc["file"])], ""))
    parts.append(_table("metadata", ["run", "geometry", "fingering", "f1 (Hz)", "W (mm)", "controller",
                                     "seed", "date (UTC)", "status", "duration (s)", "protocol",
                                     "artmouth", "file"], rows, text_cols=3))
    parts.append("</body></html>\n")
    return "".join(parts)


def write_html(cmp: Comparison, path: Path, **kw) -> Path:
    """Write the report; an unwritable path is one error naming it."""
    p = Path(path)
    text = build_html(cmp, **kw)
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as e:
        raise InputFileError(f"cannot write {p}: {e.strerror or e}") from None
    return p
