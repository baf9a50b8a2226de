"""Readable names for a campaign's axes and quantities, and how an axis is drawn.

A campaign table names its columns by protocol field path (``trajectory[1].up_s``) and
its quantities by analysis key (``theta_up[1<->2]``); figures and tables show a person's
label with its unit instead (``trajectory[1].up_s`` -> "segment 1 up leg (s)"). A path
with no rule here is shown as it is. An axis is *replicate* (``seed``: drawn as error
bars, never as an axis), *numeric* (every value a number: drawn at its value, sorted as
a number) or *categorical* (geometry and instrument names: evenly spaced, in the
campaign's order, never joined by lines).
"""

from __future__ import annotations

import numbers
import re

#: axis paths whose values are noise realisations of the same condition (their scatter, not an axis)
REPLICATE_AXES = ("seed",)

#: exact field paths -> label (unit in parentheses)
AXIS_LABELS = {
    "seed": "noise seed",
    "instrument.geometry": "flue geometry",
    "instrument.fingering": "fingering",
    "instrument.model": "instrument",
    "controller.type": "controller",
    "rig.plant_variation": "drawn plant (index)",
    "rig.preset": "rig",
}

#: field path patterns -> label (group 1 of the match is put in with ``{0}``)
AXIS_PATTERNS = (
    (re.compile(r"^trajectory\[(\d+)\]\.up_s$"), "segment {0} up leg (s)"),
    (re.compile(r"^trajectory\[(\d+)\]\.down_s$"), "segment {0} down leg (s)"),
    (re.compile(r"^trajectory\[(\d+)\]\.duration_s$"), "segment {0} duration (s)"),
    (re.compile(r"^trajectory\[(\d+)\]\.(?:pressure|to|high|low)_pa$"), "segment {0} pressure (Pa)"),
    (re.compile(r"^controller\.settings\.(\w+)$"), "controller {0}"),
    (re.compile(r"^rig\.overrides\.(\S+)$"), "rig {0}"),
)

#: quantity base name -> (label, unit); the regime pair or sweep direction in brackets follows the label
QUANTITY_LABELS = {
    "theta_up": ("θ up threshold", ""),
    "theta_down": ("θ down threshold", ""),
    "width": ("hysteresis width Δθ", ""),
    "pressure_up_pa": ("up threshold pressure", "Pa"),
    "pressure_down_pa": ("down threshold pressure", "Pa"),
    "whistle_tones": ("whistle tones", "count"),
    "whistle_theta_min": ("loudest whistle from θ", ""),
    "whistle_theta_max": ("loudest whistle to θ", ""),
    "whistle_level_db": ("loudest whistle level", "dB re main"),
    "whistle_mode": ("loudest whistle mode", ""),
    "rms_error_pa": ("rms regulation error", "Pa"),
    "mean_error_pa": ("mean regulation error", "Pa"),
    "max_abs_error_pa": ("max |regulation error|", "Pa"),
    "true_rms_error_pa": ("rms error to the true pressure", "Pa"),
    "max_theta_jitter": ("max θ jitter", ""),
}


def axis_label(path: str) -> str:
    """A person's label of an axis field path, with its unit (the path itself when no rule knows it)."""
    if path in AXIS_LABELS:
        return AXIS_LABELS[path]
    for pattern, label in AXIS_PATTERNS:
        m = pattern.match(path)
        if m:
            return label.format(*m.groups()).replace("_", " ")
    return path


def entry_label(entry: list[str]) -> str:
    """The label of an axis entry: one path, or the members of a zip (``up leg = down leg``)."""
    labels = [axis_label(p) for p in entry]
    legs = {re.sub(r" (up|down) leg", " legs", s) for s in labels}
    if len(labels) == 2 and len(legs) == 1 and " legs (s)" in next(iter(legs)):
        return next(iter(legs)).replace(" legs (s)", " legs, up = down (s)")
    return " = ".join(labels)


def split_quantity(q: str) -> tuple[str, str]:
    """``theta_up[1<->2]`` -> (``theta_up``, ``1<->2``); no key -> (name, "")."""
    base, _, key = q.partition("[")
    return base, key.rstrip("]")


def quantity_label(q: str, with_unit: bool = True) -> str:
    """``theta_up[1<->2]`` -> "θ up threshold, regimes 1↔2"; ``rms_error_pa`` -> "rms regulation error (Pa)"."""
    base, key = split_quantity(q)
    label, unit = QUANTITY_LABELS.get(base, (base, ""))
    if key:
        label += f", regimes {key.replace('<->', '↔')}" if "<->" in key else f" ({key})"
    return label + (f" ({unit})" if with_unit and unit else "")


def is_replicate(path: str) -> bool:
    return path in REPLICATE_AXES


def is_number(v) -> bool:
    """A number (numpy's too), not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def is_numeric(values) -> bool:
    """Every (non-missing) value a number: the axis is drawn at its values, sorted as numbers."""
    vals = [v for v in values if v is not None]
    return bool(vals) and all(is_number(v) for v in vals)


def is_integer_axis(values) -> bool:
    """Every (non-missing) value an integer by type (``1``, not ``1.0``): an index such as a drawn plant,
    whose neighbours are not a continuum (a leg of 120.0 s is a measured parameter)."""
    vals = [v for v in values if v is not None]
    return bool(vals) and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in vals)


def ordered(values) -> list:
    """Distinct values: numbers sorted as numbers (1 2 10, never 1 10 2), the rest in first-seen order."""
    seen = list(dict.fromkeys(v for v in values if v is not None))
    return sorted(seen, key=float) if is_numeric(seen) else seen


def value_text(v) -> str:
    """An axis value as a tick label: integers without a decimal point, floats with %g."""
    if is_number(v):
        return str(int(v)) if float(v).is_integer() else f"{float(v):g}"
    return str(v)
