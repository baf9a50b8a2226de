"""Drawn fault combinations for ``bench_safety.py --search``: protocols, runs and their summary.

Each case is one short protocol (<= 2 s of simulated time, interlocks on) drawn by a
generator seeded from (search seed, case index, supply mode) alone, so a case is
reproducible from those three whatever the number of cases drawn. What is drawn, and
from where:

- the plant: ``rig.plant_variation`` (a seed), i.e. every parameter of
  :data:`artmouth.plant.variation.TOLERANCES` (valve kv, armature, play, opening
  current, stiction, amplifier offset, cavity volume, sensor gain and offset, supply
  set point +/-0.05 bar and drift) within its declared tolerance; the controller sees
  the declared rig only;
- the supply: its declared level (the mode: 1.5 bar, or the highest, see
  :func:`declared_supply_bar`), half of the time a sinusoidal fluctuation of 0 .. 20 %
  of it with a period of 0.1 .. 20 s (log-uniform; ``rig.supply.fluctuation_*``
  accepts up to 100 %; capped within the 10 bar network at the highest level), and supply
  steps as ``supply_step`` faults (down to 0 .. P1,
  or up to P1 .. 10 bar, the bound of ``faults[].value``);
- sensor calibration: half of the time a declared calibration tolerance
  ``rig.sensor.gain_tolerance`` of 1 .. 10 % (the widest the rig accepts), a gain error
  within it and a zero offset within what ``rig.sensor.offset_pa`` accepts (+/-100 Pa),
  each less the variation's own tolerance (so the drawn plant stays inside them; the
  pre-run auto-zero removes the offset); otherwise only the variation's +/-1 % and +/-1 Pa;
- the safety limit ``safety.max_pressure_pa``: 300 .. 4000 Pa (log-uniform);
- the controller: one of the closed-loop presets (or, 1 case in 12, ``open-loop``
  holding a drawn command of 2 .. 10 V), half of the time with its kp scaled by
  1/3 .. 1 (log-uniform);
- the trajectory: ramp then hold, a hold near the limit, steps, or an up-down ramp,
  targets 20 .. 98 % of the limit, 1 .. 2 s in all, ramps within ``safety.max_rate_pa_s``;
- 0 .. 2 faults of the protocol schema's types (:data:`artmouth.protocol.schema.FAULT_TYPES`)
  at 0.1 .. 0.9 of the duration, to the end or for 0.02 .. 0.8 s; leaks 1e-7 .. 1e-5 m^2,
  noise bursts x2 .. x1000 (log-uniform); stalls of 0.1 .. 0.5 or 1.3 .. 1.6 wall s,
  clear of the 1 s watchdog either way (so the outcome does not hang on the machine's load);
- the run's noise seed.

A case is *refused* when an :class:`~artmouth.errors.ArtmouthError` ends it before its
first block (loading, planning or building the rig): the refusal's class is the field
it names, list indices dropped (``faults[].value``).
"""

from __future__ import annotations

import math
import re
import statistics
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.plant.variation import TOLERANCES
from artmouth.protocol.loader import load_protocol_text
from artmouth.protocol.schema import FAULT_TYPES
from artmouth.runner import run_protocol
from artmouth.signals import SignalBlock

DEFAULT_SUPPLY_BAR = 1.5  #: the paper's operating point (rig.supply.p1_rel_bar's default)
#: The highest supply the configuration accepts (bar): the bound of ``rig.supply.network_bar``, hence of
#: ``rig.supply.p1_rel_bar`` and of a ``supply_step`` fault's value (RigParameters.validate, the plan).
HIGHEST_SUPPLY_BAR = 10.0
#: Every case's supply: no reducer declared, a network at the highest supply, so that every level and
#: step up to it is accepted (the default rig's reducer relieves at 2.5 bar).
SUPPLY_NETWORK = f"regulator: null, network_bar: {HIGHEST_SUPPLY_BAR:g}"
LIMIT_RATIO = 1.05  #: the target: max true Pm / safety.max_pressure_pa at most this
WATCHDOG_S = 1.0  #: safety.watchdog_s of every case (wall s)
MAX_RATE_PA_S = 5000.0  #: safety.max_rate_pa_s of every case (the schema's default)
MAX_TOTAL_S = 2.0  #: longest trajectory of a case (s of simulated time)
CLOSED_LOOP = ("fixed", "adaptive", "adaptive-dither", "pole-compensating", "pole-compensating-dither")
#: the presets' kp (V/kPa), which a drawn factor scales (artmouth.regulate.settings.PRESETS)
PRESET_KP = {"fixed": 3.0, "adaptive": 3.0, "adaptive-dither": 3.0, "pole-compensating": 1.5,
             "pole-compensating-dither": 1.5}
GAIN_ERROR_BOUND = 0.1  #: |rig.sensor.gain_error| the rig accepts
OFFSET_BOUND_PA = 100.0  #: |rig.sensor.offset_pa| the rig accepts (Pa)


def _tolerance(key: str) -> float:
    return next(t.tolerance for t in TOLERANCES if t.key == key)


def declared_supply_bar(level_bar: float) -> float:
    """The declared set point for a supply level (bar): the level, kept so far below the
    10 bar bound that the variation's drawn set point (+/- its tolerance) stays inside it."""
    return min(level_bar, HIGHEST_SUPPLY_BAR - _tolerance("supply.p1_rel_bar"))


def _sig(x: float, digits: int = 4) -> float:
    """``x`` to ``digits`` significant digits (so the protocol text and the description agree)."""
    return float(f"{x:.{digits}g}")


def _up(x: float, step: float = 1e-3) -> float:
    """``x`` rounded up to a multiple of ``step``."""
    return round(math.ceil(x / step - 1e-9) * step, 6)


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


@dataclass(frozen=True)
class DrawnCase:
    """One drawn combination: its protocol text and a one-line description of what was drawn."""

    seed: int  #: the search's seed
    index: int  #: the case's index in the search
    level_bar: float  #: the search's supply level (bar)
    description: str
    text: str  #: the protocol (YAML)
    max_pressure_pa: float
    tags: tuple[str, ...] = ()  #: what the case has (fault types, supply steps, sensor errors, preset), for the summary


def _trajectory(rng: np.random.Generator, p_max: float, total_s: float) -> tuple[list[str], str, float]:
    """Segments (YAML flow mappings) of about ``total_s``, their description and their duration (s)."""
    kind = ("ramp-hold", "near-limit", "steps", "up-down")[int(rng.integers(4))]
    frac = lambda lo, hi: _sig(p_max * rng.uniform(lo, hi))  # noqa: E731
    if kind in ("ramp-hold", "near-limit"):
        level = frac(0.2, 0.98) if kind == "ramp-hold" else frac(0.9, 0.98)
        ramp_s = max(_sig(rng.uniform(0.2, 0.8)), _up(level / MAX_RATE_PA_S * 1.01))
        hold_s = round(max(total_s - ramp_s, 0.1), 3)
        return ([f"{{type: ramp, from_pa: 0, to_pa: {level:g}, duration_s: {ramp_s:g}}}",
                 f"{{type: hold, duration_s: {hold_s:g}}}"],
                f"ramp 0 -> {level:g} Pa in {ramp_s:g} s, hold {hold_s:g} s", ramp_s + hold_s)
    if kind == "steps":
        levels = [frac(0.2, 0.98) for _ in range(int(rng.integers(2, 5)))]
        step_s = math.floor(total_s / len(levels) * 1000) / 1000
        shown = ", ".join(f"{p:g}" for p in levels)
        return ([f"{{type: steps, levels_pa: [{shown}], step_s: {step_s:g}}}"],
                f"steps [{shown}] Pa of {step_s:g} s", step_s * len(levels))
    low, high = sorted((frac(0.2, 0.6), frac(0.6, 0.98)))
    min_s = _up((high - low) / MAX_RATE_PA_S * 1.01)  # <= 0.64 s: a ramp within safety.max_rate_pa_s
    up_s = min(max(_sig(total_s * rng.uniform(0.3, 0.7)), min_s), round(MAX_TOTAL_S - min_s, 3))
    down_s = max(min(round(total_s - up_s, 3), round(MAX_TOTAL_S - up_s, 3)), min_s)
    return ([f"{{type: up_down_ramp, low_pa: {low:g}, high_pa: {high:g}, up_s: {up_s:g}, down_s: {down_s:g}}}"],
            f"up-down ramp {low:g} .. {high:g} Pa in {up_s:g} + {down_s:g} s", up_s + down_s)


def _fault(rng: np.random.Generator, kind: str, total_s: float, p1: float) -> tuple[str, str, str]:
    """One fault (YAML flow mapping), its description and its tag."""
    at = round(total_s * rng.uniform(0.1, 0.9), 3)
    fields = [f"type: {kind}", f"at_s: {at:g}"]
    if kind == "stall":
        duration: float | None = _sig(rng.uniform(0.1, 0.5) if rng.random() < 0.5 else rng.uniform(1.3, 1.6), 3)
    elif rng.random() < 0.4:
        duration = None
    else:
        duration = _sig(rng.uniform(0.02, 0.8), 3)
    if duration is not None:
        fields.append(f"duration_s: {duration:g}")
    value: float | None = None
    shown, tag = "", kind
    if kind == "supply_step":
        up = rng.random() < 0.5
        value = _sig(rng.uniform(p1, HIGHEST_SUPPLY_BAR) if up else rng.uniform(0.0, p1))
        shown, tag = f" to {value:g} bar", "supply step up" if value > p1 else "supply step down"
    elif kind == "leak":
        value = _sig(_loguniform(rng, 1e-7, 1e-5), 3)
        shown = f" {value:g} m^2"
    elif kind == "noise_burst":
        value = _sig(_loguniform(rng, 2.0, 1000.0), 3)
        shown = f" x{value:g}"
    if value is not None:
        fields.append(f"value: {value:g}")
    when = f"at {at:g} s" + (" to the end" if duration is None else f" for {duration:g} s")
    if kind == "stall":
        when = f"at {at:g} s for {duration:g} wall s"
    return "{" + ", ".join(fields) + "}", f"{kind}{shown} {when}", tag


def draw_case(seed: int, index: int, level_bar: float) -> DrawnCase:
    """Case ``index`` of the search ``seed`` at the supply level ``level_bar`` (bar)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index, round(level_bar * 1000)]))
    p1 = declared_supply_bar(level_bar)
    supply = {"p1_rel_bar": p1}
    desc_supply = f"supply {p1:g} bar"
    if rng.random() < 0.5:
        amp, period = _sig(p1 * rng.uniform(0.0, 0.2), 3), _sig(_loguniform(rng, 0.1, 20.0), 3)
        # the supply never exceeds the network (nor its drawn set point, +/- its tolerance): at the highest
        # level the fluctuation is capped so (to none at 9.95 bar)
        amp = min(amp, _sig(max(HIGHEST_SUPPLY_BAR - p1 - _tolerance("supply.p1_rel_bar"), 0.0), 3))
        if amp > 0.0:
            supply |= {"fluctuation_amplitude_bar": amp, "fluctuation_period_s": period}
            desc_supply += f" +/- {amp:g} bar (period {period:g} s)"
    variation = int(rng.integers(0, 2**31))
    sensor: dict[str, float] = {}
    desc_sensor = "sensor within its tolerance"
    if rng.random() < 0.5:
        # a declared calibration tolerance up to the widest the rig accepts, and an error within it (less the
        # variation's own +/-1 %, so that the drawn plant stays inside it); any offset: the auto-zero removes it
        g_tol = _sig(rng.uniform(_tolerance("sensor.gain_error"), GAIN_ERROR_BOUND), 3)
        g_max = g_tol - _tolerance("sensor.gain_error")
        o_max = OFFSET_BOUND_PA - _tolerance("sensor.offset_pa")
        sensor = {"gain_tolerance": g_tol, "gain_error": _sig(0.999 * rng.uniform(-g_max, g_max), 3),
                  "offset_pa": _sig(rng.uniform(-o_max, o_max), 3)}
        desc_sensor = (f"sensor gain error {100 * sensor['gain_error']:+.3g} % (declared tolerance "
                       f"{100 * g_tol:.3g} %), offset {sensor['offset_pa']:+g} Pa")
    p_max = _sig(_loguniform(rng, 300.0, 4000.0), 3)
    total_s = round(rng.uniform(1.0, MAX_TOTAL_S), 2)
    segments, desc_traj, duration = _trajectory(rng, p_max, total_s)
    duration = round(duration, 6)
    command = ""
    if rng.random() < 1.0 / 12.0:
        preset = "open-loop"
        volts = _sig(rng.uniform(2.0, 10.0), 3)
        controller = "{type: open-loop}"
        command = f"command:\n  - {{type: hold, command_v: {volts:g}, duration_s: {duration:g}}}\n"
        desc_ctrl = f"open-loop at {volts:g} V"
    else:
        preset = CLOSED_LOOP[int(rng.integers(len(CLOSED_LOOP)))]
        if rng.random() < 0.5:
            kp = _sig(PRESET_KP[preset] * _loguniform(rng, 1.0 / 3.0, 1.0), 3)
            controller = f"{{type: {preset}, settings: {{kp_v_per_kpa: {kp:g}}}}}"
            desc_ctrl = f"{preset} kp {kp:g} V/kPa"
        else:
            controller = f"{{type: {preset}}}"
            desc_ctrl = preset
    n_faults = int(rng.choice(3, p=[0.2, 0.5, 0.3]))
    weights = np.array([0.5 if k == "stall" else 1.0 for k in FAULT_TYPES])
    faults = [_fault(rng, FAULT_TYPES[int(rng.choice(len(FAULT_TYPES), p=weights / weights.sum()))], duration, p1)
              for _ in range(n_faults)]
    noise_seed = int(rng.integers(0, 2**31))
    overrides = {"supply": supply} | ({"sensor": sensor} if sensor else {})
    ov = ", ".join(f"{sec}: {{" + ", ".join([f"{k}: {v:g}" for k, v in vals.items()]
                                             + ([SUPPLY_NETWORK] if sec == "supply" else [])) + "}"
                   for sec, vals in overrides.items())
    text = "".join([
        "version: 1\n",
        f"description: safety search seed {seed} case {index}\n",
        f"rig: {{overrides: {{{ov}}}, plant_variation: {variation}}}\n",
        "instrument: {model: recorder, acoustic: false}\n",
        f"controller: {controller}\n",
        "trajectory:\n", *(f"  - {s}\n" for s in segments),
        command,
        "recording: {signals: [pm_true_pa, opening], telemetry: false, acoustic: false}\n",
        f"safety: {{max_pressure_pa: {p_max:g}, max_rate_pa_s: {MAX_RATE_PA_S:g}, interlocks: true, "
        f"track_time_s: 0.5, watchdog_s: {WATCHDOG_S:g}}}\n",
        "faults:" + ("\n" + "".join(f"  - {f[0]}\n" for f in faults) if faults else " []\n"),
        f"seed: {noise_seed}\n"])
    description = "; ".join([
        desc_supply, f"plant variation {variation}", desc_sensor, f"limit {p_max:g} Pa", desc_ctrl, desc_traj,
        "faults: " + (", ".join(f[1] for f in faults) if faults else "none"), f"noise seed {noise_seed}"])
    tags = ["sensor errors at the bounds" if sensor else "sensor within its tolerance",
            "supply fluctuation" if "fluctuation_amplitude_bar" in supply else "steady supply",
            preset, *sorted({f[2] for f in faults})] + ([] if faults else ["no fault"])
    return DrawnCase(seed, index, level_bar, description, text, p_max, tuple(tags))


@dataclass
class CaseResult:
    """What one case gave: ``status`` complete / aborted / refused / error (an error after the first block)."""

    index: int
    description: str
    status: str
    reason: str
    wall_s: float
    max_pressure_pa: float
    pm_true_max_pa: float | None = None  #: highest true mouth pressure over every sample (Pa), closing log's included
    ratio: float | None = None  #: pm_true_max_pa / safety.max_pressure_pa
    final_opening: float | None = None
    refusal_class: str | None = None  #: the field a refusal names, list indices dropped
    tags: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def refusal_class(exc: ArtmouthError) -> str:
    """The class of a refusal: the field a :class:`ParameterError` names (``faults[].value``), else its type."""
    if isinstance(exc, ParameterError):
        return re.sub(r"\[\d+\]", "[]", exc.name)
    return type(exc).__name__


class _Peak:
    """A sink on every block: the highest true mouth pressure, the last opening, how many blocks."""

    def __init__(self) -> None:
        self.pm_max, self.opening, self.blocks = -math.inf, math.nan, 0

    def __call__(self, block: SignalBlock) -> None:
        pm = block.control["pm_true_pa"]
        if len(pm):
            self.pm_max = max(self.pm_max, float(np.max(pm)))
            self.opening = float(block.control["opening"][-1])
        self.blocks += 1


def run_case(case: DrawnCase) -> CaseResult:
    """Run one drawn case in memory (no file) and measure it."""
    peak = _Peak()
    t0 = time.perf_counter()
    try:
        loaded = load_protocol_text(case.text, f"search_{case.seed}_{case.index}")
        result = run_protocol(loaded, record="memory", extra_sinks=(peak,))
    except ArtmouthError as exc:
        wall = time.perf_counter() - t0
        line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if peak.blocks == 0:
            return CaseResult(case.index, case.description, "refused", line, wall, case.max_pressure_pa,
                              refusal_class=refusal_class(exc), tags=case.tags)
        return CaseResult(case.index, case.description, "error", line, wall, case.max_pressure_pa, tags=case.tags)
    wall = time.perf_counter() - t0
    if not math.isfinite(peak.pm_max):  # no sample at all: nothing measured (reported as an error)
        return CaseResult(case.index, case.description, "error", f"no sample ({result.status}: {result.reason})",
                          wall, case.max_pressure_pa, tags=case.tags)
    opening = peak.opening if math.isfinite(peak.opening) else None
    return CaseResult(case.index, case.description, result.status, result.reason, wall, case.max_pressure_pa,
                      peak.pm_max, peak.pm_max / case.max_pressure_pa, opening, tags=case.tags)


def run_search(seed: int, n: int, level_bar: float, on_case=None) -> list[CaseResult]:
    """Draw and run ``n`` cases; ``on_case(result)`` after each."""
    out = []
    for i in range(n):
        r = run_case(draw_case(seed, i, level_bar))
        out.append(r)
        if on_case is not None:
            on_case(r)
    return out


def summarize(results: list[CaseResult], limit: float = LIMIT_RATIO) -> dict[str, Any]:
    """The search's figures: worst ratio and its case, cases above ``limit``, refusals by class, wall times."""
    ran = [r for r in results if r.ratio is not None]
    refused = [r for r in results if r.status == "refused"]
    by_class: dict[str, dict[str, Any]] = {}
    for r in refused:
        entry = by_class.setdefault(str(r.refusal_class), {"count": 0, "example": r.reason})
        entry["count"] += 1
    statuses: dict[str, int] = {}
    for r in results:
        statuses[r.status] = statuses.get(r.status, 0) + 1
    above = sorted((r for r in ran if r.ratio is not None and r.ratio > limit),
                   key=lambda r: -(r.ratio or 0.0))
    worst = max(ran, key=lambda r: r.ratio or 0.0) if ran else None
    by_tag: dict[str, dict[str, Any]] = {}
    for r in results:
        for tag in r.tags:
            t = by_tag.setdefault(tag, {"cases": 0, "ran": 0, "worst_ratio": None, "worst_index": None, "above": 0})
            t["cases"] += 1
            if r.ratio is not None:
                t["ran"] += 1
                t["above"] += r.ratio > limit
                if t["worst_ratio"] is None or r.ratio > t["worst_ratio"]:
                    t["worst_ratio"], t["worst_index"] = r.ratio, r.index
    slowest = max(results, key=lambda r: r.wall_s) if results else None
    return {
        "cases": len(results), "ran": len(ran), "refused": len(refused), "refused_by_class": by_class,
        "statuses": statuses, "limit_ratio": limit, "by_tag": by_tag,
        "worst": None if worst is None else worst.to_dict(),
        "above_limit": [r.to_dict() for r in above],
        "above_limit_complete": sum(1 for r in above if r.status == "complete"),
        "median_ratio": statistics.median(r.ratio for r in ran if r.ratio is not None) if ran else None,
        "slowest": None if slowest is None else slowest.to_dict(),
        "median_wall_s": statistics.median(r.wall_s for r in results) if results else None,
        "total_wall_s": sum(r.wall_s for r in results),
    }


def format_summary(s: dict[str, Any], title: str) -> list[str]:
    """The summary table as lines of text."""
    lines = [f"== {title}: {s['cases']} cases, {s['ran']} ran, {s['refused']} refused before the run"]
    lines.append("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items())))
    w = s["worst"]
    if w is not None:
        lines.append(f"worst max true Pm / max_pressure_pa: {w['ratio']:.3f} (case {w['index']}, {w['status']}: "
                     f"{w['reason'][:100] or 'no reason'})")
        lines.append(f"  {w['description']}")
    if s["median_ratio"] is not None:
        lines.append(f"median max true Pm / max_pressure_pa: {s['median_ratio']:.3f}")
    lines.append(f"cases above {s['limit_ratio']:g}: {len(s['above_limit'])} (goal: none), "
                 f"of which ended complete: {s['above_limit_complete']}")
    for r in s["above_limit"]:
        lines.append(f"  {r['ratio']:7.3f}  case {r['index']:<5} {r['status']:<9} {r['description']}")
    lines.append(f"  {'cases with':<34}{'cases':>6}{'ran':>6}{'worst':>8}{'(case)':>8}{'> limit':>9}")
    for tag, t in sorted(s["by_tag"].items(), key=lambda kv: -(kv[1]["worst_ratio"] or 0.0)):
        worst, where = ("-", "-") if t["worst_ratio"] is None else (f"{t['worst_ratio']:.3f}", t["worst_index"])
        lines.append(f"  {tag:<34}{t['cases']:>6}{t['ran']:>6}{worst:>8}{where:>8}{t['above']:>9}")
    lines.append("refused by class: " + (", ".join(f"{k} {v['count']}" for k, v in sorted(
        s["refused_by_class"].items())) or "none"))
    for k, v in sorted(s["refused_by_class"].items()):
        lines.append(f"  {k}: e.g. {v['example'][:160]}")
    sl = s["slowest"]
    if sl is not None:
        lines.append(f"wall time: slowest {sl['wall_s']:.3f} s (case {sl['index']}: {sl['description'][:80]}...), "
                     f"median {s['median_wall_s']:.3f} s, total {s['total_wall_s']:.1f} s")
    return lines
