"""Identification experiments (paper III) as plans, and their data sets.

Each experiment is a value: an open-loop **command profile** (segments of held,
ramped or chirped DAC command), the rig changes it needs (supply pressure, load)
and the measurement it assumes. :meth:`Experiment.to_protocol` is its validated
protocol (the shipped ``protocols/identify_*.yaml`` are written from it, and a
test checks they agree); :meth:`Experiment.run` runs that protocol through the
engine and returns an :class:`ExperimentRun` (arrays like ``run.control_arrays()``
plus metadata like ``run.metadata``), which :meth:`ExperimentRun.save` writes as
an artmouth MCAP run. ``artmouth protocol run identify_valve.yaml`` gives the same data.

Measurement model. A lab measures the valve flow with a flow meter and (for the
armature) a position sensor; the experiments declare their noise in the rig's
sensor section (``flow_meter_noise_m3s`` 0.1 L/min rms per sample, 0.35 % of the
29 L/min full scale; ``position_noise`` 0.002 of the stroke), so the simulated
rig's readings carry it in every run of the protocol. The pressure signal
carries the rig's own sensor and turbulence noise.

The ``*_data`` functions turn a run's arrays and metadata (from an
:class:`ExperimentRun` or an MCAP file) into the inputs of the fits of
:mod:`artmouth.regulate.identify`, and raise one clear error when a signal the
fit needs is missing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.plant import static_model as sm
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import parse_protocol
from artmouth.protocol.schema import Protocol
from artmouth.regulate import identify as idf
from artmouth.regulate.profiles import evaluate_command
from artmouth.regulate.profiles import segment_duration as _segment_duration
from artmouth.regulate.settings import ControllerSettings

FLOW_NOISE_M3S = 0.1 / 60_000.0  #: flow-meter noise, rms per sample (0.1 L/min)
OPENING_NOISE = 0.002  #: armature-position sensor noise, rms per sample (fraction of the stroke)
LEAK_AREA_M2 = 2e-5  #: flow-bench orifice for the valve experiments: Pm stays below ~350 Pa


@dataclass(frozen=True)
class Experiment:
    """An open-loop identification experiment: command profile + rig changes + measurement noise."""

    name: str
    description: str
    segments: tuple[dict, ...]
    rig_overrides: dict = field(default_factory=dict)
    flow_noise_m3s: float = FLOW_NOISE_M3S
    opening_noise: float = OPENING_NOISE

    @property
    def duration_s(self) -> float:
        return float(sum(_segment_duration(s) for s in self.segments))

    def command_v(self, t_s: np.ndarray) -> np.ndarray:
        return evaluate_command(self.segments, t_s)

    def to_protocol(self, seed: int = 1) -> Protocol:
        """This experiment as a validated protocol (open loop; the trajectory only sets the run's length)."""
        overrides = {k: dict(v) for k, v in self.rig_overrides.items() if k != "load"}
        overrides["sensor"] = {**overrides.get("sensor", {}), "flow_meter_noise_m3s": self.flow_noise_m3s,
                               "position_noise": self.opening_noise}
        load = self.rig_overrides.get("load", {})
        instrument = {"model": load.get("kind", "recorder"), "acoustic": False}
        if "leak_area_m2" in load:
            instrument["leak_area_m2"] = load["leak_area_m2"]
        return parse_protocol({
            "version": 1, "description": f"identification: {self.description} (open loop)",
            "rig": {"overrides": overrides}, "instrument": instrument, "controller": {"type": "open-loop"},
            "trajectory": [{"type": "hold", "pressure_pa": 0.0, "duration_s": round(self.duration_s, 6)}],
            "command": [dict(s) for s in self.segments],
            # open loop: no target is tracked. The limit is the sensor's full scale: the experiment drives the valve
            # over its range by design (the process up to 3 kPa), and at that limit even the most adverse valve
            # fully open is within it, so the flow-limit interlock's governor leaves the identified command
            # profile as written (docs/flow-limit-bound.md); every trip stays on
            "safety": {"max_pressure_pa": RigParameters().sensor.full_scale_pa, "track_error_pa": "off"},
            "metadata": {"experiment": self.name, "identify_with": f"artmouth identify {self.kind} RUN.mcap"},
            "seed": seed}, f"experiment {self.name}")

    @property
    def kind(self) -> str:
        """What it identifies: kv, valve, armature or process (the ``artmouth identify`` sub-command)."""
        return self.name.split("-")[0]

    def rig_parameters(self, params: RigParameters | None = None) -> RigParameters:
        return (params or RigParameters()).with_overrides(self.rig_overrides)

    def run(self, params: RigParameters | None = None, seed: int = 0) -> ExperimentRun:
        """Play the experiment through the engine on a simulated rig (``params`` plus this experiment's changes)."""
        from artmouth.experiments.plans import protocol_for
        from artmouth.protocol.plan import make_plan
        from artmouth.runner import run_plan

        proto = self.to_protocol(seed)  # on the default rig, exactly the shipped protocol
        if params is not None:
            base = params.with_overrides({**self.rig_overrides, "sensor": {
                "flow_meter_noise_m3s": self.flow_noise_m3s, "position_noise": self.opening_noise}})
            proto = protocol_for(base, ControllerSettings(open_loop=True), proto.model_dump()["trajectory"],
                                 command=[c.model_dump() for c in proto.command], seed=seed,
                                 description=f"experiment {self.name}")
        plan = make_plan(proto)
        result, keep = run_plan(plan, seed=seed)
        if result.status != "complete":
            raise ArtmouthError(f"experiment {self.name!r} did not complete: {result.reason}")
        meta = {"rig": {"kind": "simulated", "seed": seed, "parameters": plan.rig.to_dict()},
                "experiment": proto.model_dump(mode="json"), "seed": seed, "controller": {"type": "open-loop"}}
        return ExperimentRun(self, keep.arrays(), meta)


@dataclass
class ExperimentRun:
    """The data of one experiment: arrays (as ``Run.control_arrays()``) and metadata (as ``Run.metadata``)."""

    experiment: Experiment | None
    arrays: dict[str, np.ndarray]
    metadata: dict

    def save(self, path: str | Path, block_samples: int = 25_000) -> Path:
        """Write the run as an artmouth MCAP file (readable by :func:`artmouth.io.open_run`)."""
        from artmouth.io import RunWriter
        from artmouth.signals import CONTROL_SIGNALS, SignalBlock

        path = Path(path)
        n = self.arrays["t_s"].size
        rate = 1.0 / float(np.median(np.diff(self.arrays["t_s"])))
        with RunWriter(path, self.metadata) as w:
            for a in range(0, n, block_samples):
                b = min(a + block_samples, n)
                w.write_block(SignalBlock(a, rate, {k: np.asarray(self.arrays[k][a:b], dtype=float)
                                                    for k in CONTROL_SIGNALS}))
        return path


def load_run(path: str | Path) -> ExperimentRun:
    """An MCAP run (``open_run``) or an ``.npz`` of arrays (optional ``metadata`` JSON string) as data."""
    import json

    path = Path(path)
    if path.suffix == ".npz":
        from artmouth.errors import InputFileError

        if not path.exists():
            raise InputFileError(f"{path}: no such file")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: np.asarray(z[k]) for k in z.files if k != "metadata"}
                meta = json.loads(str(z["metadata"])) if "metadata" in z.files else {}
        except (OSError, ValueError) as e:
            raise InputFileError(f"{path}: not a readable .npz of arrays ({e})") from None
        return ExperimentRun(None, arrays, meta)
    from artmouth.io import open_run

    run = open_run(path)
    arrays = {k: np.asarray(v, dtype=float) for k, v in run.control_arrays().items()}
    events = run.events()
    ends = events[events["kind"] == "segment_end"]["t_s"] if len(events) else []
    if len(ends):  # the trajectory only: not the closing log (valve in its fail-safe state) after it
        keep = arrays["t_s"] < float(np.max(ends)) - 0.5 / float(
            run.metadata["rig"]["parameters"]["loop"]["control_rate_hz"])
        arrays = {k: v[keep] for k, v in arrays.items()}
    return ExperimentRun(None, arrays, dict(run.metadata))


# ------------------------------------------------------------------ metadata helpers
def rig_from_metadata(meta: dict) -> RigParameters:
    """The rig parameters a run declared (``metadata["rig"]["declared_parameters"]`` when a plant variation drew
    the simulated plant: the lab knows its declared rig, not the drawn one; else ``["parameters"]``); defaults
    when absent."""
    rig = meta.get("rig") or {}
    params = rig.get("declared_parameters") or rig.get("parameters")
    if not params:
        return RigParameters()
    return RigParameters().with_overrides({k: v for k, v in params.items() if isinstance(v, dict)})


def supply_pressure_bar(meta: dict, t_s: np.ndarray) -> np.ndarray:
    """P1 (relative, bar) at each time: the rig's supply with its sinusoidal fluctuation; a random drift is refused."""
    supply = ((meta.get("rig") or {}).get("parameters") or {}).get("supply")
    if not supply:
        raise ParameterError("run metadata", "no rig.parameters.supply", "the supply pressure of the run")
    if supply.get("drift_rms_bar", 0.0) > 0:
        raise ParameterError("rig.supply.drift_rms_bar", supply["drift_rms_bar"],
                             "0 (a random supply drift is not recorded, so P1(t) is unknown)")
    p1 = float(supply["p1_rel_bar"]) * np.ones_like(np.asarray(t_s, dtype=float))
    amp = float(supply.get("fluctuation_amplitude_bar", 0.0))
    if amp > 0:
        p1 = p1 + amp * np.sin(2 * math.pi * np.asarray(t_s) / float(supply["fluctuation_period_s"]))
    return p1


def _need(arrays: dict, names: Sequence[str], what: str) -> None:
    missing = [n for n in names if n not in arrays]
    if missing:
        raise ParameterError(f"run for the {what} identification", "missing signal " + ", ".join(missing),
                             "a run with " + ", ".join(names))


# ------------------------------------------------------------------ kv (fig. 4)
def kv_experiment(p1_center_bar: float = 0.8, p1_amplitude_bar: float = 0.7, period_s: float = 8.0) -> Experiment:
    """Full opening while the supply pressure swings slowly from 0.1 to 1.5 bar (one period).

    The command steps from 0 V to full scale (10 V = 400 mA). The valve's full
    opening current equals the amplifier's maximum, so the play leaves it up to
    w/2 short of x = 1 (x about 0.99 after the armature's ringing): the recorded
    armature position is used by the fit.
    """
    return Experiment(
        "kv", "kv identification (fig. 4): full opening, supply swept 0.1-1.5 bar, flow-meter reading",
        ({"type": "hold", "command_v": 0.0, "duration_s": 0.05},
         {"type": "hold", "command_v": 10.0, "duration_s": period_s}),
        {"supply": {"p1_rel_bar": p1_center_bar, "fluctuation_amplitude_bar": p1_amplitude_bar,
                    "fluctuation_period_s": period_s}, "load": {"kind": "leak", "leak_area_m2": LEAK_AREA_M2}})


@dataclass(frozen=True)
class KvData:
    p1_rel_bar: np.ndarray
    flow_m3s: np.ndarray
    p2_rel_pa: np.ndarray
    temperature_k: float
    opening: np.ndarray | None = None  #: mean measured opening per bin (None: not recorded)


def kv_data(run: ExperimentRun, bin_s: float = 0.1, settle_s: float = 0.1) -> KvData:
    """Bin the full-opening part of a kv run (command at full scale) against P1(t)."""
    a = run.arrays
    _need(a, ("t_s", "command_v", "flow_m3s", "pm_measured_pa"), "kv")
    t, u = a["t_s"], a["command_v"]
    full = u >= 0.999 * np.max(u)
    if np.max(u) < 9.9 or full.sum() < 10:
        raise ParameterError("command_v", f"max {np.max(u):.3g} V", "a run holding the command at full scale (10 V)")
    t_full = t[np.argmax(full)] + settle_s
    sel = full & (t >= t_full)
    recorded = "p1_rel_bar" in a and np.isfinite(a["p1_rel_bar"]).all()
    p1 = a["p1_rel_bar"] if recorded else supply_pressure_bar(run.metadata, t)  # measured, if recorded
    edges = np.arange(t[sel][0], t[sel][-1] + bin_s, bin_s)
    idx = np.digitize(t[sel], edges)
    P1, Q, P2, X = [], [], [], []
    has_x = "opening" in a
    for k in np.unique(idx):
        m = idx == k
        if m.sum() < 10:
            continue
        P1.append(p1[sel][m].mean())
        Q.append(a["flow_m3s"][sel][m].mean())
        P2.append(a["pm_measured_pa"][sel][m].mean())
        if has_x:
            X.append(a["opening"][sel][m].mean())
    temp = ((run.metadata.get("rig") or {}).get("parameters") or {}).get("supply", {}).get("temperature_k", 293.15)
    return KvData(np.array(P1), np.array(Q), np.array(P2), float(temp), np.array(X) if has_x else None)


def identify_kv(run: ExperimentRun) -> idf.KvFit:
    d = kv_data(run)
    return idf.fit_kv(d.p1_rel_bar, d.flow_m3s, d.p2_rel_pa, d.temperature_k, d.opening)


# ------------------------------------------------------------------ valve (fig. 5)
def valve_experiment(p1_rel_bar: float = 1.5, low_v: float = 2.0, high_v: float = 10.0,
                     sweep_s: float = 8.0) -> Experiment:
    """Slow triangle sweep of the command at one supply pressure (quasi-static: 40 mA/s)."""
    return Experiment(
        f"valve-{p1_rel_bar:g}bar", f"static valve characteristic at P1 = {p1_rel_bar:g} bar (fig. 5): "
        f"command {low_v:g} -> {high_v:g} -> {low_v:g} V in {sweep_s:g} s",
        ({"type": "hold", "command_v": low_v, "duration_s": 0.2},
         {"type": "ramp", "from_v": low_v, "to_v": high_v, "duration_s": sweep_s / 2},
         {"type": "ramp", "from_v": high_v, "to_v": low_v, "duration_s": sweep_s / 2}),
        {"supply": {"p1_rel_bar": p1_rel_bar}, "load": {"kind": "leak", "leak_area_m2": LEAK_AREA_M2}})


def valve_experiments(supplies_bar: Sequence[float] = (0.5, 0.75, 1.0, 1.25, 1.5), **kw) -> list[Experiment]:
    """One sweep per supply pressure (the five of fig. 5)."""
    return [valve_experiment(p, **kw) for p in supplies_bar]


def identify_valve(run: ExperimentRun) -> idf.ValveFit:
    a = run.arrays
    _need(a, ("current_ma", "flow_m3s"), "valve")
    rig = rig_from_metadata(run.metadata)
    skip = a["current_ma"].size // 40  # the start-up hold
    p1 = rig.supply.p1_rel_bar  # the set value; the supply sensor's mean reading when it was recorded
    if "p1_rel_bar" in a and np.isfinite(a["p1_rel_bar"][skip:]).all():
        p1 = float(np.mean(a["p1_rel_bar"][skip:]))
    return idf.fit_valve_characteristic(a["current_ma"][skip:], a["flow_m3s"][skip:], rig.amplifier.gain_ma_per_v, p1)


# ------------------------------------------------------------------ armature (eq. 5)
def armature_experiment(bias_v: float = 6.6, amplitude_v: float = 1.2, f0_hz: float = 20.0, f1_hz: float = 800.0,
                        duration_s: float = 2.0) -> Experiment:
    """Logarithmic chirp of the command around mid-opening (the armature's position is recorded)."""
    return Experiment(
        "armature", f"armature resonance and damping: chirp {f0_hz:g}-{f1_hz:g} Hz, ±{amplitude_v:g} V "
        f"around {bias_v:g} V",
        ({"type": "hold", "command_v": bias_v, "duration_s": 0.1},
         {"type": "chirp", "bias_v": bias_v, "amplitude_v": amplitude_v, "f0_hz": f0_hz, "f1_hz": f1_hz,
          "duration_s": duration_s}),
        {"load": {"kind": "leak", "leak_area_m2": LEAK_AREA_M2}})


def identify_armature(run: ExperimentRun) -> idf.ArmatureFit:
    a = run.arrays
    _need(a, ("t_s", "current_ma", "opening"), "armature")
    start = int(np.argmax(np.abs(np.diff(a["current_ma"])) > 0)) if np.ptp(a["current_ma"]) > 0 else 0
    k = max(start - 100, 0)
    return idf.fit_armature(a["t_s"][k:], a["current_ma"][k:], a["opening"][k:])


# ------------------------------------------------------------------ process (figs. 6-8)
def process_experiment(params: RigParameters | None = None, low_pa: float = 10.0, high_pa: float = 3000.0,
                       levels: int = 12, step_v: float = 0.1, hold_s: float = 0.08) -> Experiment:
    """Staircase of operating points with one small command step at each (paper fig. 6).

    Levels are placed from the static model at pressures log-spaced between
    ``low_pa`` and ``high_pa`` (approached from below, so the play is engaged
    upwards and every step passes it); the moves between levels are 20 ms ramps,
    so that only the steps are detected as steps.
    """
    rig = params or RigParameters()
    w = rig.valve.hysteresis_width_ma(rig.supply.p1_rel_bar) / rig.amplifier.gain_ma_per_v
    segs: list[dict] = [{"type": "hold", "command_v": sm.opening_command_v(rig) - 0.2, "duration_s": 0.05}]
    prev = segs[0]["command_v"]
    for p in np.geomspace(low_pa, high_pa, levels):
        v = round(sm.command_for_pressure(rig, float(p)) + 0.5 * w, 4)
        segs += [{"type": "ramp", "from_v": prev, "to_v": v, "duration_s": 0.02},
                 {"type": "hold", "command_v": v, "duration_s": hold_s},
                 {"type": "hold", "command_v": round(v + step_v, 4), "duration_s": hold_s}]
        prev = round(v + step_v, 4)
    return Experiment("process", f"process gain and time constant (figs. 6-8): {levels} operating points "
                      f"{low_pa:g}-{high_pa:g} Pa, command steps of {step_v:g} V", tuple(segs), {})


def identify_process(run: ExperimentRun) -> idf.ProcessFit:
    a = run.arrays
    _need(a, ("t_s", "pm_measured_pa", "flow_m3s", "command_v"), "process")
    steps = idf.fit_process_steps(a["t_s"], a["pm_measured_pa"], a["flow_m3s"], a["command_v"])
    return idf.fit_process(steps)


# ------------------------------------------------------------------ the shipped protocol files
def protocol_yaml(experiment: Experiment, seed: int = 1) -> str:
    """The experiment's protocol as the text of a protocol file (what ``protocols/identify_*.yaml`` hold)."""
    import yaml

    data = experiment.to_protocol(seed).model_dump(mode="json", exclude_defaults=True)
    data = {"version": 1, **data}
    head = (f"# Identification experiment {experiment.name!r} (artmouth.experiments.identification), as a protocol;\n"
            f"# written by `artmouth design experiment {experiment.kind} --profile`. Run and fit it with\n"
            f"#   artmouth protocol run identify_{experiment.kind}.yaml -o {experiment.kind}.mcap && "
            f"artmouth identify {experiment.kind} {experiment.kind}.mcap\n"
            "# The valve is driven open loop by the `command` profile (V); the trajectory only sets the length.\n")
    return head + yaml.safe_dump(data, sort_keys=False, width=110, default_flow_style=None)


def shipped_experiments() -> dict[str, Experiment]:
    """File name -> experiment of the shipped identification protocols."""
    return {"identify_kv.yaml": kv_experiment(), "identify_valve.yaml": valve_experiment(1.5),
            "identify_armature.yaml": armature_experiment(), "identify_process.yaml": process_experiment()}


# ------------------------------------------------------------------ registry
EXPERIMENTS = {
    "kv": lambda params=None: [kv_experiment()],
    "valve": lambda params=None: valve_experiments(),
    "armature": lambda params=None: [armature_experiment()],
    "process": lambda params=None: [process_experiment(params)],
}

IDENTIFY = {"kv": identify_kv, "valve": identify_valve, "armature": identify_armature, "process": identify_process}


def true_values(kind: str, params: RigParameters) -> dict[str, float]:
    """The simulated rig's own values of what ``kind`` identifies (for checks and benches)."""
    if kind == "kv":
        return {"kv": params.valve.kv}
    if kind == "valve":
        p1 = params.supply.p1_rel_bar
        return {"onset_ma": params.valve.opening_current_ma(p1), "hysteresis_ma": params.valve.hysteresis_width_ma(p1),
                "ksv": sm.valve_gain_m3s_per_v(params)}
    if kind == "armature":
        return {"frequency_hz": params.valve.armature_frequency_hz, "damping": params.valve.armature_damping}
    if kind == "process":
        return {"exponent": 0.5, "alpha": params.load_alpha, "nu": params.nu_m3_per_pa}
    raise ParameterError("identification", kind, "kv, valve, armature or process")


__all__ = [
    "FLOW_NOISE_M3S", "OPENING_NOISE", "evaluate_command", "Experiment", "ExperimentRun", "load_run",
    "rig_from_metadata", "supply_pressure_bar", "kv_experiment", "KvData", "kv_data", "identify_kv",
    "valve_experiment", "valve_experiments", "identify_valve", "armature_experiment", "identify_armature",
    "process_experiment", "identify_process", "EXPERIMENTS", "IDENTIFY", "true_values",
]


