"""``artmouth reproduce``: the paper's experiments on the simulated rig, and a table of
its claims, each with the paper's value, artmouth's value, the tolerance and pass/fail.

Every value is computed here and now (the instrument model and the controllers may
move): section IV from :mod:`artmouth.experiments.regulation`, section V from protocol
runs (``ramp_G4``, ``ramp_G4_straight``, ``ramp_Eb``: the predictive recorder, :data:`HEADS`)
analysed by :mod:`artmouth.acoustics` and compared by :mod:`.compare`. The control-design row
(eq. 19) uses :mod:`artmouth.regulate.linear`, imported lazily (when it cannot be
imported the row is ``pending`` and says why). Tolerances are artmouth's reading of the
paper's words where the paper gives no number (e.g. "large disparity"); each row says which.

Every row also says what kind of agreement it is (:data:`KINDS`, ``kind`` in the JSON):

``identity``
    true by construction for any rig (the row's ``kind_reason`` says why), e.g. eq. 19's
    25 dB is 10 log10(3000/10) because ri is proportional to sqrt(Pm);
``fitted``
    a model parameter was tuned to this number: the chamfered G4 head's 1 <-> 2 thresholds
    and width (the parameters ``artmouth calibrate`` fitted, recorded in the head's file:
    :func:`fitted_parameters`), and what follows from them;
``predicted``
    everything else: what the simulated rig does with parameters not tuned to it.

Exit status (:func:`exit_status`): 1 when any row fails or errs, whatever its kind -
a failing prediction is a disagreement with the paper, a failing fitted row means the
model moved away from its fit, a failing identity means the code is broken; pending
rows (a part that cannot be imported) count only with ``strict``.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib.figure import Figure

from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY, STRAIGHT_GEOMETRY
from artmouth.errors import ArtmouthError, InputFileError

PASS, FAIL, PENDING, ERROR = "pass", "fail", "pending", "error"
IDENTITY, FITTED, PREDICTED = "identity", "fitted", "predicted"
KINDS = (IDENTITY, FITTED, PREDICTED)
EXIT_RULE = ("1 when any row fails or errs, whatever its kind (identity, fitted or predicted); "
             "pending rows count only with --strict")
NEEDS_DESIGN = "needs artmouth.regulate.linear (control design)"

#: (geometry, paper's up, down threshold, width) from section V, figs. 18-19.
PAPER_G4 = {"chamfered": (10.6, 8.6, 2.0), "straight": (8.9, 8.4, 0.5)}
THRESHOLD_REL_TOL = 0.05  #: thresholds within 5 % of the paper's theta
WIDTH_REL_TOL = 0.25  #: hysteresis widths within 25 %
#: Whistle tones: "Vndim ~ 3 ... 4", on pipe mode 1 (chamfered, fig. 18) and 2 (straight, fig. 19).
WHISTLE_THETA = (2.5, 4.5)
WHISTLE_MODE = {"chamfered": 1, "straight": 2}
QUASI_PERIODIC_MAX = 0.01  #: combination-tone (bi-periodic) frames, fraction of sounding frames
FITTED_GOAL = 3  #: at most 3 fitted parameters in the whole recorder model
RUNS = (("chamfered", "ramp_G4"), ("straight", "ramp_G4_straight"), ("Eb", "ramp_Eb"))
#: The recorder heads of the shipped section V protocols (:data:`RUNS`; Eb blows the chamfered one): the
#: predictive recorder (physical parameters, few fitted), a jet from the linear stability of its profile with Fletcher's
#: receptivity, resonators computed from the bore, the two heads differing only in their chamfers
#: (flue.chamfer_m); at most :data:`FITTED_GOAL` parameters fitted by ``artmouth calibrate`` on the chamfered
#: G4 ramp's thresholds (the calibration record of its chamfered head).
HEADS = {"chamfered": DEFAULT_GEOMETRY, "straight": STRAIGHT_GEOMETRY}


@dataclass
class ClaimRow:
    """One claim of the paper: its value, artmouth's, the tolerance and the verdict."""

    key: str
    section: str
    claim: str
    paper: str
    artmouth: str
    tolerance: str
    status: str  #: pass, fail, pending (needs a part that cannot be imported) or error
    note: str = ""
    kind: str = PREDICTED  #: identity, fitted or predicted (see the module docstring)
    kind_reason: str = ""  #: why the row is an identity or fitted (empty for a plain prediction)
    short: str = ""  #: abbreviated claim for the terminal table (the full claim is in the files)
    brief: str = ""  #: abbreviated artmouth value for the terminal table (empty: ``artmouth``)
    uncertainty_budget: dict | None = None  #: a threshold's budget (artmouth.acoustics.uncertainty), k = 1

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Reproduction:
    rows: list[ClaimRow]
    figures: list[Path]
    files: list[Path]
    wall_s: float
    timings: dict[str, float] = field(default_factory=dict)

    fitted: list[dict] = field(default_factory=list)  #: :func:`fitted_parameters`
    #: every recorder parameter of :data:`HEADS` (artmouth.instruments.parameter_table): value, range, fitted or not
    parameters: list[dict] = field(default_factory=list)

    def parameter_summary(self) -> dict:
        """Fitted recorder parameters (the goal: at most :data:`FITTED_GOAL`; a value counts once,
        whichever heads share it), those outside their range, the ad hoc ones."""
        from artmouth.instruments.parameter_table import summary

        return {**summary(self.parameters), "fitted": len(self.fitted), "fitted_goal": FITTED_GOAL}

    def counts(self) -> dict[str, int]:
        out = {PASS: 0, FAIL: 0, PENDING: 0, ERROR: 0}
        for r in self.rows:
            out[r.status] = out.get(r.status, 0) + 1
        return out

    def counts_by_kind(self) -> dict[str, dict[str, int]]:
        """``{kind: {status: n}}`` for the three kinds."""
        out = {k: {PASS: 0, FAIL: 0, PENDING: 0, ERROR: 0} for k in KINDS}
        for r in self.rows:
            out.setdefault(r.kind, {})[r.status] = out.get(r.kind, {}).get(r.status, 0) + 1
        return out

    def exit_status(self, strict: bool = False) -> int:
        return exit_status(self.rows, strict)

    def to_dict(self, out_dir: Path | None = None) -> dict:
        """What claims.json holds (figure paths relative to ``out_dir`` when given)."""
        figs = [str(p.relative_to(out_dir)) if out_dir is not None else str(p) for p in self.figures]
        return {"rows": [r.to_dict() for r in self.rows], "counts": self.counts(),
                "counts_by_kind": self.counts_by_kind(), "fitted_parameters": self.fitted,
                "fitted_parameter_count": len(self.fitted), "fitted_goal": FITTED_GOAL,
                "recorder_geometries": sorted(HEADS.values()), "recorder_parameters": self.parameters,
                "recorder_parameter_summary": self.parameter_summary(),
                "exit_status": self.exit_status(), "exit_rule": EXIT_RULE, "wall_s": self.wall_s,
                "timings_s": self.timings, "figures": figs}


def _verdict(ok: bool) -> str:
    return PASS if ok else FAIL


def exit_status(rows: list[ClaimRow], strict: bool = False) -> int:
    """1 when a row fails or errs (any kind: see the module docstring), or with ``strict``
    is pending; else 0."""
    bad = (FAIL, ERROR, PENDING) if strict else (FAIL, ERROR)
    return 1 if any(r.status in bad for r in rows) else 0


# --------------------------------------------------------------------------- kinds
_IDENTITY_REASONS = {
    "eq19": "ri = dPm/dQ = 2 sqrt(Pm)/alpha for the orifice flow Q = alpha sqrt(Pm), and the static gain of "
            "H(s) is proportional to ri: the ratio is sqrt(3000/10) and 20 log10 of it 10 log10(300) = "
            "24.77 dB for any rig parameters",
    "ramp_late": "the adaptive law is normalised at the ramp's end: ki = beta ki0 K0 / K_hat with beta = 1 "
                 "and K0 = K at reference_pressure_pa = 3 kPa, so near 3 kPa both PIs are the same "
                 "controller and so are their late ramp errors, on any rig",
    "steady": "integral action: over the window the PI's integral changes by ki times the error's integral, "
              "so the mean error is (that change) / (ki T), about 0 on any rig where the loop is stable "
              "and unsaturated; the ripple shown is the rig's prediction, not checked",
}
#: key -> (kind, why, short claim). Rows not listed are predicted (and count like every row).
KIND_OF: dict[str, tuple[str, str, str]] = {
    "eq19_gain_difference": (IDENTITY, _IDENTITY_REASONS["eq19"], "eq.19 gain 3 kPa/10 Pa"),
    "step_disparity_fixed": (PREDICTED, "", "fixed PI: step disparity"),
    "step_homogenised_adaptive": (PREDICTED, "", "adaptive ki: homogenised"),
    "ramp_max_error_ratio": (PREDICTED, "", "ramp: 5x smaller max err"),
    "ramp_late_error_same": (IDENTITY, _IDENTITY_REASONS["ramp_late"], "ramp: same late error"),
    "steady_error_500Pa": (IDENTITY, _IDENTITY_REASONS["steady"], "hold 500 Pa: mean error"),
    "steady_error_20Pa": (IDENTITY, _IDENTITY_REASONS["steady"], "hold 20 Pa: mean error"),
    "dither_hysteresis_reduction": (PREDICTED, "not fitted to a paper number; the dither amplitude (0.08 V) "
                                    "was chosen on the model's valve play (artmouth/regulate/settings.py)",
                                    "dither: valve hysteresis"),
    "chamfer_effect_theta_up": (PREDICTED, "", "chamfers raise θ up"),
    "chamfer_effect_width": (PREDICTED, "", "chamfers widen hyst."),
    "fig17_windway_regulation": (PREDICTED, "", "fig.17 with windway"),
}
_NOT_FITTED = ("no parameter of the recorder was fitted to it (data/geometries/jetdrive_*.yaml: dimensions, "
               "published values and the jet's linear stability; the two heads differ only in flue.chamfer_m)")
for _g, _a in (("chamfered", "ch."), ("straight", "str.")):
    for _w, _short in (("up", "θ up 1->2"), ("down", "θ down 2->1"), ("width", "hyst. width")):
        KIND_OF[f"g4_{_g}_{_w}"] = (PREDICTED, _NOT_FITTED, f"G4 {_a}: {_short}")
    KIND_OF[f"whistle_{_g}"] = (PREDICTED, _NOT_FITTED, f"G4 {_a}: whistle tones")
    KIND_OF[f"no_biperiodic_{_g}"] = (PREDICTED, _NOT_FITTED, f"G4 {_a}: no bi-periodic")
KIND_OF["no_biperiodic_Eb"] = (PREDICTED, _NOT_FITTED + "; the Eb fingering was never a fit target",
                               "Eb: no bi-periodic")
del _g, _a, _w, _short
_TRIED_STRAIGHT = ("tried (docs/recorder-parameters.md, 'Open'): every jet, labium and source field within its "
                   "range (b 0.3-0.5 h, y0 0-0.45 h, vena contracta 0.4-1, F_d 0.7-1.3: θ down 7.2-7.5), the "
                   "resonators (A x 0.7-1.4, Q x 0.6-1.5, f2 +-1 %: 7.2-7.6), the head's dimensions (W 3.5-5.5 mm, "
                   "h 0.8-1.2 mm: 7.23-7.37), ramp legs of 30-240 s (7.33-7.38), "
                   "the published jet-drive model with Fletcher's receptivity (7.50); θ down follows the jet's "
                   "convective phase at pipe mode 2, which no field in range moves")
_TRIED_WHISTLE = ("tried (docs/recorder-parameters.md, 'Open'): the stability jet with Verge's receptivity (plays "
                  "pipe modes 3-5 where a recorder plays mode 1), the published jet-drive model with Fletcher's "
                  "receptivity (no chamfered whistle tone); "
                  "where the model's low-velocity sounds lie follows the count of hydrodynamic wavelengths, "
                  "theta ~ n (L/W) / (1.3-1.6 kappa)")
_DITHER_CONDITION = ("measured on the shipped ramp: the adaptive PI without the paper's dither. With the paper's "
                     "adaptive PI and dither the shipped ramps had 9.1 % (G4 chamfered), 10.2 % (straight) and "
                     "4.8 % (Eb) quasi-periodic frames, 89-98 % of them at k f0 +- 240 Hz, the dither's forcing, "
                     "whose sidebands stand 22-47 dB below f0 in the exported sound (item 1 asks >= 60; "
                     "protocols/ramp_G4.yaml, docs/windway.md, bench/bench_windway.py)")
#: key -> what was tried, added to the row's note when it fails (the issue's "with what was tried")
TRIED_IF_FAILED: dict[str, str] = {
    "g4_straight_down": _TRIED_STRAIGHT,
    "g4_straight_width": _TRIED_STRAIGHT,
    "whistle_chamfered": _TRIED_WHISTLE,
    "whistle_straight": _TRIED_WHISTLE + ("; this head's mode-2 sound at θ 2.6-4.0 is 5-8 dB below the main "
                                          "regime and runs into it, so it is not an island"),
    "no_biperiodic_chamfered": ("its quasi-periodic frames are short stretches at its regime changes "
                                "(docs/recorder-parameters.md, 'Open')"),
}
#: key -> the conditions a row was measured in, always in its note
CONDITIONS: dict[str, str] = {f"no_biperiodic_{g}": _DITHER_CONDITION for g in ("chamfered", "straight", "Eb")}


def add_tried_notes(rows: list[ClaimRow]) -> list[ClaimRow]:
    """Append the measuring conditions, and for a failed row what was tried, to the rows' notes (in place)."""
    for r in rows:
        extra = [CONDITIONS.get(r.key, ""), TRIED_IF_FAILED.get(r.key, "") if r.status == FAIL else ""]
        r.note = "; ".join(t for t in [r.note, *extra] if t)
    return rows


#: rows that become ``fitted`` when the chamfered head carries a calibration (its fit targets)
CALIBRATED = ("g4_chamfered_up", "g4_chamfered_down", "g4_chamfered_width")
#: rows that compare the calibrated chamfered head with the straight one: half fitted, so ``fitted`` too
HALF_CALIBRATED = ("chamfer_effect_theta_up", "chamfer_effect_width")
#: the fields in which the two heads differ: a fitted one belongs to the chamfered head only
CHAMFER_FIELDS = ("chamfer_m", "chamfer_angle_deg")


def label_calibrated(rows: list[ClaimRow], fitted: list[dict]) -> list[ClaimRow]:
    """Mark the chamfered head's calibration targets ``fitted`` when it has fitted parameters (in place)."""
    if not fitted:
        return rows
    names = ", ".join(f"{f['parameter']} = {f['value']:g}" for f in fitted)
    why = (f"{names} fitted by artmouth calibrate to the paper's chamfered G4 thresholds (the calibration "
           "record of data/geometries/jetdrive_chamfered.yaml)")
    for r in rows:
        if r.key in CALIBRATED:
            r.kind, r.kind_reason = FITTED, why
        elif r.key in HALF_CALIBRATED:
            r.kind = FITTED
            r.kind_reason = f"the chamfered head's thresholds in it are fitted ({why}); the straight head's are not"
    return rows


def label(rows: list[ClaimRow]) -> list[ClaimRow]:
    """Set each row's kind, its reason and short claim from :data:`KIND_OF` (in place)."""
    for r in rows:
        kind, why, short = KIND_OF.get(r.key, (r.kind, r.kind_reason, r.short))
        r.kind, r.kind_reason, r.short = kind, why or r.kind_reason, short or r.short
    return rows


def fitted_parameters() -> list[dict]:
    """The parameters of the recorder (:data:`HEADS`) fitted by ``artmouth calibrate``,
    read from the calibration record of its chamfered head: ``[{name, geometry, heads, parameter, value, target,
    standard_error, bounds}]``. Every other field of the two heads is a dimension or a published value."""
    from artmouth.design.recorder_calibration import YAML_PATH
    from artmouth.instruments.datafiles import find
    from artmouth.yamlio import load_yaml

    data = load_yaml(find("geometries", HEADS["chamfered"], "geometry"))
    cal = data.get("calibration") or {}
    targets = cal.get("targets", {})
    target = ", ".join(f"{k.replace('theta_', 'θ ')} {v:g}" for k, v in targets.items()) + " (paper, fig. 18)"
    out = []
    for name in cal.get("free", []):
        path = YAML_PATH[name]
        value = data
        for key in path:
            value = value[key]
        heads = [HEADS["chamfered"]] if name in CHAMFER_FIELDS else [HEADS["chamfered"], HEADS["straight"]]
        out.append({"name": f"{HEADS['chamfered']}.{'.'.join(path)}", "geometry": ", ".join(heads),
                    "heads": heads,
                    "parameter": ".".join(path), "value": float(value), "target": target,
                    "standard_error": (cal.get("standard_error") or {}).get(name),
                    "bounds": (cal.get("bounds") or {}).get(name)})
    return out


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
    for q, claim, paper_text in (("theta_up", "chamfers raise the 1 -> 2 threshold (plays louder)",
                                  "10.6 vs 8.9: +1.7"),
                                 ("width", "chamfers widen the hysteresis (safer transition)",
                                  "2.0 vs 0.5: +1.5")):
        d = diffs.get(q)
        if d is None:
            rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper_text, "not found",
                                 "> 0 by >= 2 u", FAIL))
            continue
        eff = -d.difference  # chamfered - straight
        rows.append(ClaimRow(f"chamfer_effect_{q}", "V", claim, paper_text,
                             f"{d.reference_value:.3f} vs {d.run_value:.3f}: {eff:+.3f} ± {d.uncertainty:.3f}",
                             "> 0 by >= 2 u", _verdict(eff > 0 and eff >= 2 * d.uncertainty),
                             brief=f"{eff:+.3f} ± {d.uncertainty:.3f}"))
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
              protocols: dict[str, str | Path] | None = None) -> Reproduction:
    """Run everything, write figures and the claims table to ``out_dir``.

    protocols: the section V runs by key (chamfered, straight, Eb), protocol names or
    files; default :data:`RUNS` (the shipped 120 s ramps)."""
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
            return section_v_rows(runs, fig_dir, figures, out, files)

        rows += stage("section V: protocol runs, analysis, claims and figures (figs. 17-20)", section_v)
    finally:
        if tmp is not None:
            tmp.cleanup()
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
    result = Reproduction(rows, figures, files, wall, timings, fitted, parameters)
    files.append(_write(out / "claims.md", "# artmouth reproduce: the paper's claims\n\n"
                        + markdown_table(rows) + f"\ncomputed in {wall:.0f} s\n\n" + markdown_notes(rows)
                        + markdown_kinds(rows, fitted) + markdown_parameters(result)))
    files.append(_write(out / "claims.json", json.dumps(result.to_dict(out), indent=2) + "\n"))
    files.append(_write(out / "claims.html", html_table(rows, figures, out, wall, fitted)))
    return result

