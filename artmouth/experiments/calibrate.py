"""A rig calibration from the shipped identification runs (``artmouth identify all``).

Each run is recognised by the experiment its protocol names (``metadata.experiment``
of ``protocols/identify_*.yaml``: kv, valve, armature, process); one of each is
needed. The fits are :mod:`artmouth.experiments.identification`'s; from them:

- the amplifier's gain and offset: a least-squares line of the recorded coil
  current against the recorded command over the valve sweep (unclipped samples);
- V0 = (valve onset - amplifier offset) / amplifier gain (V): the command at which
  the valve opens, at the centre of the friction play;
- K(Pm) = 1e-3 Ksv c (1 - n) Pm^n (kPa/V) from ri = c Pm^n (process fit) and Ksv
  (valve fit): at equilibrium Ql = Ksv (Vdac - V0), and ri = dPm/dQl;
- tau/K = 1e3 nu / ((1 - n) Ksv) (s V/kPa), nu = tau / ri from the process fit.

Uncertainties are the fits' standard errors propagated to first order, taking
the fits as independent (the power law's own covariance is used for K(Pm)). They
are statistical: what the plant does beyond the fits' models (stiction, a
sensor's gain error) is not in them.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Sequence

import numpy as np

from artmouth.errors import ParameterError
from artmouth.experiments import identification as ex
from artmouth.regulate.calibration import CALIBRATION_VERSION, Calibration, validate_calibration

KINDS = ("kv", "valve", "armature", "process")
#: pressures of the K(Pm) table written for the reader (Pa)
TABLE_PA = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0)


def experiment_of(run: ex.ExperimentRun, name: str = "run") -> str:
    """Which identification a run is (kv, valve, armature, process), from its protocol's metadata."""
    meta = run.metadata or {}
    found = None
    for where in (meta.get("operator"), (meta.get("protocol") or {}).get("metadata"),
                  (meta.get("experiment") or {}).get("metadata")):
        if isinstance(where, dict) and where.get("experiment"):
            found = str(where["experiment"])
            break
    kind = (found or "").split("-")[0]
    if kind not in KINDS:
        raise ParameterError(f"{name}: metadata.experiment", found,
                             "a run of a shipped identification protocol (identify_kv, identify_valve, "
                             "identify_armature, identify_process)")
    return kind


def amplifier_fit(run: ex.ExperimentRun) -> tuple[ex.idf.Estimate, ex.idf.Estimate]:
    """Gain (mA/V) and offset (mA) of the amplifier from the recorded command and current (unclipped samples)."""
    a = run.arrays
    u, i = np.asarray(a["command_v"], float), np.asarray(a["current_ma"], float)
    rig = ex.rig_from_metadata(run.metadata)
    inside = (i > rig.amplifier.i_min_ma + 1.0) & (i < rig.amplifier.i_max_ma - 1.0)
    if np.count_nonzero(inside) < 10 or np.ptp(u[inside]) <= 0:
        raise ParameterError("valve run", "no unclipped current", "a sweep of the command within the amplifier's range")
    m = np.column_stack([u[inside], np.ones(np.count_nonzero(inside))])
    (g, o), cov, _ = ex.idf._lstsq_cov(m, i[inside])
    return (ex.idf.Estimate(float(g), float(math.sqrt(max(cov[0, 0], 0))), "mA/V"),
            ex.idf.Estimate(float(o), float(math.sqrt(max(cov[1, 1], 0))), "mA"))


def _e(value: float, stderr: float, unit: str = "") -> dict:
    return {"value": float(value), "stderr": float(stderr), "unit": unit}


def calibrate(runs: Sequence[ex.ExperimentRun], names: Sequence[str] | None = None) -> Calibration:
    """Fit every identification run and derive the controller's numbers; one run of each kind."""
    names = list(names) if names is not None else [f"run {k}" for k in range(len(runs))]
    by_kind: dict[str, tuple[str, ex.ExperimentRun]] = {}
    for name, run in zip(names, runs, strict=False):
        kind = experiment_of(run, name)
        if kind in by_kind:
            raise ParameterError("runs", f"{by_kind[kind][0]} and {name}", f"one {kind} identification run")
        by_kind[kind] = (name, run)
    missing = [k for k in KINDS if k not in by_kind]
    if missing:
        raise ParameterError("runs", "no " + ", ".join(missing) + " run",
                             "one run of each identification protocol: "
                             + ", ".join(f"identify_{k}.yaml" for k in KINDS))
    kv = ex.identify_kv(by_kind["kv"][1])
    valve_run = by_kind["valve"][1]
    valve = ex.identify_valve(valve_run)
    gain, offset = amplifier_fit(valve_run)
    arm = ex.identify_armature(by_kind["armature"][1])
    proc = ex.identify_process(by_kind["process"][1])

    ksv_ma = valve.slope_m3s_per_ma  # m^3/s per mA; per V through the identified amplifier gain
    ksv = ksv_ma.value * gain.value
    ksv_rel = math.hypot(ksv_ma.rel(), gain.rel())
    v0 = (valve.onset_ma.value - offset.value) / gain.value
    v0_se = math.sqrt(valve.onset_ma.stderr ** 2 + offset.stderr ** 2 + (v0 * gain.stderr) ** 2) / gain.value
    n, c = proc.exponent, proc.coefficient
    m = 1.0 - n.value
    k1 = 1e-3 * ksv * c.value * m
    k1_rel = math.sqrt(ksv_rel ** 2 + c.rel() ** 2 + (n.stderr / m) ** 2)
    tpk = 1e3 * proc.nu.value / (m * ksv)
    tpk_rel = math.sqrt(proc.nu.rel() ** 2 + ksv_rel ** 2 + (n.stderr / m) ** 2)
    table = {}
    for p in TABLE_PA:
        ri = proc.ri_at(p)
        k = 1e-3 * ksv * m * ri.value
        table[f"{p:g}"] = _e(k, k * math.sqrt(ksv_rel ** 2 + ri.rel() ** 2 + (n.stderr / m) ** 2), "kPa/V")
    data = {
        "artmouth_calibration": CALIBRATION_VERSION,
        "description": "rig calibration from identification runs (artmouth identify all)",
        "source": {"runs": {k: by_kind[k][0] for k in KINDS},
                   "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")},
        "controller": {
            "opening_command_v": _e(v0, v0_se, "V"),
            "k_at_1pa_kpa_per_v": _e(k1, k1 * k1_rel, "kPa/V/Pa^n"),
            "k_exponent": _e(n.value, n.stderr),
            "tau_per_k_s_v_per_kpa": _e(tpk, tpk * tpk_rel, "s V/kPa"),
        },
        "k_table": {"note": "K(Pm) = Pm / (Vdac - V0) at these pressures (Pa), from the controller section",
                    **table},
        "kv": {"kv": kv.kv.to_dict()},
        "valve": {"p1_rel_bar": valve.p1_rel_bar, "onset_ma": valve.onset_ma.to_dict(),
                  "hysteresis_ma": valve.hysteresis_ma.to_dict(), "ksv_m3s_per_v": _e(ksv, ksv * ksv_rel, "m^3/s/V")},
        "armature": {"frequency_hz": arm.frequency_hz.to_dict(), "damping": arm.damping.to_dict()},
        "process": {"exponent": n.to_dict(), "coefficient": c.to_dict(),
                    "nu_m3_per_pa": _e(proc.nu.value, proc.nu.stderr, "m^3/Pa"), "steps": len(proc.steps)},
        "amplifier": {"gain_ma_per_v": gain.to_dict(), "offset_ma": offset.to_dict()},
    }
    validate_calibration(data)
    return Calibration(data)


def true_calibration_values(params) -> dict[str, float]:
    """The simulated plant's own values of what the calibration identifies (for tests and the robustness bench)."""
    from artmouth.plant import static_model as sm

    p1 = params.supply.p1_rel_bar
    v, a = params.valve, params.amplifier
    return {"kv": v.kv, "onset_ma": v.opening_current_ma(p1), "hysteresis_ma": v.hysteresis_width_ma(p1),
            "ksv_m3s_per_v": sm.valve_gain_m3s_per_v(params), "frequency_hz": v.armature_frequency_hz,
            "damping": v.armature_damping, "exponent": 0.5, "nu_m3_per_pa": params.nu_m3_per_pa,
            "gain_ma_per_v": a.gain_ma_per_v, "offset_ma": a.offset_ma,
            "opening_command_v": sm.opening_command_v(params),
            "k_3000pa_kpa_per_v": sm.k_static_kpa_per_v(params, 3000.0),
            "k_10pa_kpa_per_v": sm.k_static_kpa_per_v(params, 10.0),
            "tau_per_k_s_v_per_kpa": sm.tau_per_k_s_v_per_kpa(params)}


def exact_calibration(params) -> Calibration:
    """The calibration a perfect identification of ``params`` would write (no fit error, stderr 0): the
    known answer of tests and the oracle of benches. The process law is eq. 17's, ri = (2 / alpha) Pm^0.5."""
    from artmouth.plant import static_model as sm

    t = true_calibration_values(params)
    ksv, c, n = t["ksv_m3s_per_v"], 2.0 / params.load_alpha, 0.5
    exact = lambda v, unit="": _e(v, 0.0, unit)  # noqa: E731
    data = {
        "artmouth_calibration": CALIBRATION_VERSION,
        "description": "exact calibration of simulated rig parameters (artmouth.experiments.calibrate)",
        "controller": {"opening_command_v": exact(t["opening_command_v"], "V"),
                       "k_at_1pa_kpa_per_v": exact(1e-3 * ksv * c * (1 - n), "kPa/V/Pa^n"),
                       "k_exponent": exact(n), "tau_per_k_s_v_per_kpa": exact(sm.tau_per_k_s_v_per_kpa(params))},
        "kv": {"kv": exact(t["kv"], "m^3/h")},
        "valve": {"p1_rel_bar": params.supply.p1_rel_bar, "onset_ma": exact(t["onset_ma"], "mA"),
                  "hysteresis_ma": exact(t["hysteresis_ma"], "mA"), "ksv_m3s_per_v": exact(ksv, "m^3/s/V")},
        "armature": {"frequency_hz": exact(t["frequency_hz"], "Hz"), "damping": exact(t["damping"])},
        "process": {"exponent": exact(n), "coefficient": exact(c), "nu_m3_per_pa": exact(t["nu_m3_per_pa"], "m^3/Pa")},
        "amplifier": {"gain_ma_per_v": exact(t["gain_ma_per_v"], "mA/V"), "offset_ma": exact(t["offset_ma"], "mA")},
    }
    validate_calibration(data)
    return Calibration(data)


def calibration_values(cal: Calibration) -> dict[str, tuple[float, float]]:
    """The same quantities from a calibration: name -> (value, stderr)."""
    d = cal.data
    get = lambda sec, k: (float(d[sec][k]["value"]), float(d[sec][k]["stderr"]))  # noqa: E731
    out = {"kv": get("kv", "kv"), "onset_ma": get("valve", "onset_ma"), "hysteresis_ma": get("valve", "hysteresis_ma"),
           "ksv_m3s_per_v": get("valve", "ksv_m3s_per_v"), "frequency_hz": get("armature", "frequency_hz"),
           "damping": get("armature", "damping"), "exponent": get("process", "exponent"),
           "nu_m3_per_pa": get("process", "nu_m3_per_pa"), "gain_ma_per_v": get("amplifier", "gain_ma_per_v"),
           "offset_ma": get("amplifier", "offset_ma"), "opening_command_v": get("controller", "opening_command_v"),
           "k_3000pa_kpa_per_v": get("k_table", "3000"), "k_10pa_kpa_per_v": get("k_table", "10"),
           "tau_per_k_s_v_per_kpa": get("controller", "tau_per_k_s_v_per_kpa")}
    return out


__all__ = ["KINDS", "experiment_of", "amplifier_fit", "calibrate", "true_calibration_values", "exact_calibration",
           "calibration_values"]
