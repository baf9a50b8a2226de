"""What the controller knows of the plant: the nominal model, or a rig calibration file from identification.

The controller's plant-dependent numbers (:mod:`artmouth.regulate.resolve`) are the
opening command V0 (estimator offset, integrator start: the feed-forward), K(Pm) =
Pm / (Vdac - V0) at the reference and floor pressures (the ki schedule, eq. 27) and
tau/K (the pole-compensating schedule). They come from a :class:`PlantModel`:

- :class:`NominalModel`: the static model of the *declared* rig parameters (what
  the protocol says the rig is), never the drawn plant of a plant variation;
- :class:`Calibration`: a rig calibration file written by ``artmouth identify all``
  from the identification runs, with an uncertainty on every number.

The calibration's controller section is what the controller reads::

    K(Pm) = k_at_1pa_kpa_per_v * Pm^k_exponent      (Pm in Pa; K in kPa/V)
    tau/K = tau_per_k_s_v_per_kpa                     (s V/kPa)
    V0    = opening_command_v                         (V)

derived from the fits (ri = c Pm^n: K = 1e-3 Ksv c (1 - n) Pm^n, tau/K = 1e3 nu /
((1 - n) Ksv); V0 = (onset - amplifier offset) / amplifier gain). Its other sections
(kv, valve, armature, process, amplifier) record the fits they came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from artmouth.errors import InputFileError, ParameterError
from artmouth.plant import static_model as sm
from artmouth.plant.parameters import RigParameters

CALIBRATION_VERSION = 1
#: (key, unit, lowest, highest) of the controller section: the documented ranges of what the controller reads
CONTROLLER_KEYS = (
    ("opening_command_v", "V", -10.0, 10.0),
    ("k_at_1pa_kpa_per_v", "kPa/V/Pa^n", 1e-6, 1e3),
    ("k_exponent", "1", 0.05, 0.95),
    ("tau_per_k_s_v_per_kpa", "s V/kPa", 1e-7, 1.0),
)
#: (section, key, lowest, highest) of the fitted physical parameters recorded in the file (their documented ranges)
FIT_KEYS = (
    ("kv", "kv", 1e-4, 10.0),
    ("valve", "onset_ma", 0.0, 1000.0),
    ("valve", "hysteresis_ma", 0.0, 100.0),
    ("valve", "ksv_m3s_per_v", 1e-7, 1e-2),
    ("armature", "frequency_hz", 1.0, 12_500.0),
    ("armature", "damping", 0.0, 10.0),
    ("process", "exponent", 0.05, 0.95),
    ("process", "coefficient", 1e-3, 1e12),
    ("process", "nu_m3_per_pa", 1e-13, 1e-5),
    ("amplifier", "gain_ma_per_v", 0.1, 1000.0),
    ("amplifier", "offset_ma", -10_000.0, 10_000.0),
)
TOP_KEYS = {"artmouth_calibration", "description", "source", "controller", "kv", "valve", "armature", "process",
            "amplifier", "k_table"}


class PlantModel:
    """The controller's view of the plant (see the module docstring)."""

    source: str = "nominal"

    def opening_command_v(self) -> float:
        raise NotImplementedError

    def k_static_kpa_per_v(self, pm_pa: float) -> float:
        raise NotImplementedError

    def tau_per_k(self) -> float:
        raise NotImplementedError

    def describe(self) -> dict:
        """For the run's metadata: where the numbers come from, and the numbers."""
        return {"source": self.source, "opening_command_v": self.opening_command_v(),
                "k_at_10pa_kpa_per_v": self.k_static_kpa_per_v(10.0),
                "k_at_3000pa_kpa_per_v": self.k_static_kpa_per_v(3000.0),
                "tau_per_k_s_v_per_kpa": self.tau_per_k()}


@dataclass(frozen=True)
class NominalModel(PlantModel):
    """The static model (:mod:`artmouth.plant.static_model`) of declared rig parameters."""

    rig: RigParameters
    source: str = "nominal"

    def opening_command_v(self) -> float:
        return sm.opening_command_v(self.rig)

    def k_static_kpa_per_v(self, pm_pa: float) -> float:
        return sm.k_static_kpa_per_v(self.rig, pm_pa)

    def tau_per_k(self) -> float:
        return sm.tau_per_k_s_v_per_kpa(self.rig)

    def describe(self) -> dict:
        return {**super().describe(), "note": "nominal model: the declared rig parameters' static model, "
                "not an identification of the plant"}


@dataclass(frozen=True)
class Calibration(PlantModel):
    """A rig calibration (see the module docstring); ``data`` is the file's content."""

    data: dict = field(repr=False)
    path: str | None = None
    source: str = "calibration"
    #: what the tuning rules chose from it for a run (:meth:`artmouth.regulate.tuning.IdentificationTuning.to_dict`)
    tuning: dict | None = field(default=None, repr=False, compare=False)

    def _c(self, key: str) -> float:
        return float(self.data["controller"][key]["value"])

    def opening_command_v(self) -> float:
        return self._c("opening_command_v")

    def k_static_kpa_per_v(self, pm_pa: float) -> float:
        return self._c("k_at_1pa_kpa_per_v") * max(pm_pa, 0.0) ** self._c("k_exponent")

    def tau_per_k(self) -> float:
        return self._c("tau_per_k_s_v_per_kpa")

    def describe(self) -> dict:
        out = {**super().describe(), "file": self.path,
               "controller": {k: dict(v) for k, v in self.data["controller"].items()}}
        if self.tuning is not None:
            out["tuning"] = self.tuning
        return out

    # ---------------------------------------------------------------- file
    def to_yaml(self) -> str:
        import yaml

        head = ("# artmouth rig calibration: what the controller knows of this rig, from its identification runs\n"
                "# (artmouth identify all). The controller reads the `controller` section; the others record the\n"
                "# fits it came from. Every value has its standard error (fit statistics, propagated to first "
                "order).\n")
        return head + yaml.safe_dump(self.data, sort_keys=False, width=110)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.to_yaml())
        return path


def _estimate(where: str, value: Any, lo: float, hi: float) -> dict:
    if not isinstance(value, dict) or "value" not in value:
        raise ParameterError(where, value, "a mapping with value, stderr and unit")
    extra = set(value) - {"value", "stderr", "unit"}
    if extra:
        raise ParameterError(f"{where}.{sorted(extra)[0]}", value[sorted(extra)[0]], "value, stderr or unit")
    # value: present (checked above), and checked to be a finite number below
    v, se = cast(float, value.get("value")), value.get("stderr", 0.0)
    for name, x in (("value", v), ("stderr", se)):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not -math.inf < x < math.inf:
            raise ParameterError(f"{where}.{name}", x, "a finite number")
    if not lo <= v <= hi:
        raise ParameterError(f"{where}.value", v, f"{lo:g} <= value <= {hi:g}")
    if se < 0:
        raise ParameterError(f"{where}.stderr", se, ">= 0")
    return value


def validate_calibration(data: Any, where: str = "calibration") -> dict:
    """Check a calibration's content: known keys, every required value present, finite and in range."""
    if not isinstance(data, dict):
        raise ParameterError(where, type(data).__name__, "a mapping (a rig calibration file)")
    unknown = set(data) - TOP_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise ParameterError(f"{where}.{k}", data[k], "one of " + ", ".join(sorted(TOP_KEYS)))
    if data.get("artmouth_calibration") != CALIBRATION_VERSION:
        raise ParameterError(f"{where}.artmouth_calibration", data.get("artmouth_calibration"),
                             f"{CALIBRATION_VERSION} (the calibration file's version)")
    ctrl = data.get("controller")
    if not isinstance(ctrl, dict):
        raise ParameterError(f"{where}.controller", ctrl, "a mapping of " + ", ".join(k for k, *_ in CONTROLLER_KEYS))
    names = {k for k, *_ in CONTROLLER_KEYS}
    for k in ctrl:
        if k not in names:
            raise ParameterError(f"{where}.controller.{k}", ctrl[k], "one of " + ", ".join(sorted(names)))
    for key, _unit, lo, hi in CONTROLLER_KEYS:
        if key not in ctrl:
            raise ParameterError(f"{where}.controller.{key}", "missing", "a value with its stderr")
        _estimate(f"{where}.controller.{key}", ctrl[key], lo, hi)
    for section, key, lo, hi in FIT_KEYS:
        sec = data.get(section)
        if sec is None:
            continue
        if not isinstance(sec, dict):
            raise ParameterError(f"{where}.{section}", sec, "a mapping")
        if key in sec:
            _estimate(f"{where}.{section}.{key}", sec[key], lo, hi)
    return data


def load_calibration(path: str | Path) -> Calibration:
    """Read and check a rig calibration file; one clear error for a missing, malformed or out-of-range file."""
    from artmouth.yamlio import load_yaml

    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{path}: no such calibration file")
    data = load_yaml(p)
    try:
        validate_calibration(data)
    except ParameterError as exc:
        raise InputFileError(f"{path}: {exc}") from None
    return Calibration(data, str(p))


def model_for(rig: RigParameters, calibration: Calibration | None) -> PlantModel:
    """The calibration when given, else the declared rig's nominal model."""
    return calibration if calibration is not None else NominalModel(rig)


__all__ = ["PlantModel", "NominalModel", "Calibration", "load_calibration", "validate_calibration", "model_for",
           "CALIBRATION_VERSION", "CONTROLLER_KEYS"]
