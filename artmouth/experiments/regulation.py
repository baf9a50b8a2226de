"""The paper's regulation experiments (section IV) as plans run by the engine.

Each function builds a protocol (:func:`artmouth.experiments.plans.protocol_for`),
runs it through :func:`artmouth.runner.run_plan` (the engine, on a fresh simulated
rig) and returns numbers; benches, tests and the paper reproduction share them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from artmouth.errors import ArtmouthError
from artmouth.experiments.plans import protocol_for
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.plan import make_plan
from artmouth.regulate import targets as tg
from artmouth.regulate.settings import ControllerSettings
from artmouth.regulate.step_metrics import StepMetrics, step_metrics

RATE_HZ = 25_000.0


def run_experiment(params: RigParameters, controller: ControllerSettings, target, *, signals, seed: int = 0,
                   what: str = "experiment", allow_abort: bool = False, **protocol_kw) -> dict[str, np.ndarray]:
    """Plan and run one experiment; its signals as arrays. A run that does not complete is an error."""
    from artmouth.runner import run_plan

    plan = make_plan(protocol_for(params, controller, target, seed=seed, description=what, **protocol_kw))
    result, keep = run_plan(plan, seed=seed, signals=signals)
    if result.status != "complete" and not allow_abort:
        raise ArtmouthError(f"{what} did not complete: {result.reason}")
    return keep.arrays()


def steady_error(params: RigParameters, controller: ControllerSettings, pressure_pa: float,
                 duration_s: float = 10.0, last_s: float = 5.0, seed: int = 0) -> dict[str, float]:
    """Hold a pressure; mean and rms error (measured and true Pm) over the last ``last_s`` (Pa)."""
    d = run_experiment(params, controller, tg.constant(pressure_pa, duration_s),
                       signals=["pm_measured_pa", "pm_true_pa"], seed=seed, what=f"steady error at {pressure_pa:g} Pa")
    k = int(round((duration_s - last_s) * RATE_HZ))
    meas = d["pm_measured_pa"][k:] - pressure_pa
    true = d["pm_true_pa"][k:] - pressure_pa
    return {"mean_error_pa": float(meas.mean()), "rms_error_pa": float(meas.std()),
            "true_mean_error_pa": float(true.mean()), "true_rms_error_pa": float(true.std())}


@dataclass(frozen=True)
class StepResponse:
    """Small closed-loop step around an operating point (figs. 12-13), measured on the true pressure.

    Its metrics (rise, settling in the 2 % band, overshoot, settled) come from
    :func:`artmouth.regulate.step_metrics.step_metrics`, the definition every consumer shares.
    """

    pm0_pa: float
    step_pa: float
    t_s: np.ndarray
    response: np.ndarray  #: (Pm_true - Pm0) / step
    metrics: StepMetrics
    rig_note: str = ""  #: how the measuring rig differs from the one given (e.g. its ADC)

    @property
    def rise_time_s(self) -> float:
        """10 % -> 90 % of the final value (s)."""
        return self.metrics.rise_time_s

    @property
    def settling_time_s(self) -> float:
        """Time after which the response stays in the 2 % band (s); inf when it never does."""
        return self.metrics.settling_time_s

    @property
    def overshoot(self) -> float:
        """Peak above the final value, fraction of the final value."""
        return self.metrics.overshoot

    @property
    def settled(self) -> bool:
        return self.metrics.settled

    def to_dict(self) -> dict:
        return {"pm0_pa": self.pm0_pa, "step_pa": self.step_pa, **self.metrics.to_dict(), "rig": self.rig_note}

    def summary(self) -> str:
        """One line: rise, settling and overshoot (ms, %)."""
        settle = (f"settles in {self.settling_time_s * 1e3:.1f} ms" if self.settled
                  else "does not settle in the 2 % band")
        return (f"{self.pm0_pa:g} Pa: rise {self.rise_time_s * 1e3:.2f} ms, {settle}, "
                f"overshoot {100 * self.overshoot:.1f} %")

    def to_pandas(self):
        """The normalised response against time after the step (s)."""
        import pandas as pd

        return pd.DataFrame({"t_s": self.t_s, "response": self.response}).set_index("t_s")

    def plot(self, ax=None, label: str | None = None, **style):
        """Draw the normalised response (time in ms) on ``ax`` (a new figure's axes by default); returns ``ax``."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(6, 4), layout="constrained").subplots()
        if label is None:
            label = self.summary()
        ax.plot(self.t_s * 1e3, self.response, label=label, **style)
        ax.set_xlabel("time after the step (ms)")
        ax.set_ylabel("(Pm - Pm0) / step")
        return ax


def step_response(params: RigParameters, controller: ControllerSettings, pm0_pa: float,
                  step_fraction: float = 0.1, settle_s: float = 0.5, after_s: float = 0.3,
                  seed: int = 0, rig_note: str = "") -> StepResponse:
    """Settle at Pm0, then step the target by ``step_fraction`` of Pm0; the response of the true pressure."""
    step = step_fraction * pm0_pa
    target = tg.PiecewiseLinear((0.0, settle_s, settle_s, settle_s + after_s),
                                (pm0_pa, pm0_pa, pm0_pa + step, pm0_pa + step))
    d = run_experiment(params, controller, target, signals=["pm_true_pa"], seed=seed, equilibrium_pa=pm0_pa,
                       what=f"step response at {pm0_pa:g} Pa")
    rate = RATE_HZ
    k0 = int(round(settle_s * rate))
    base = d["pm_true_pa"][k0 - int(0.05 * rate):k0].mean()
    y = (d["pm_true_pa"][k0:] - base) / step
    t = np.arange(y.size) / rate
    return StepResponse(pm0_pa, step, t, y, step_metrics(t, y), rig_note)


#: The paper's figs. 12-13 are simulations of the linear loop (eq. 23): no friction, no noise and no
#: quantisation. The measuring rig of :func:`paper_step` is the given rig with those switched off: valve
#: friction and sensor noise off, ADC and DAC at 24 bits (a 1 Pa step at 10 Pa is ~850 000 ADC counts
#: instead of 3.3; one DAC count moves 10 Pa by 0.6 mPa instead of 10 mPa), response on the true pressure.
PAPER_STEP = {"step_fraction": 0.1, "settle_s": 0.5, "after_s": 0.4, "adc_bits": 24, "dac_bits": 24}


def measuring_rig(params: RigParameters) -> RigParameters:
    """``params`` as :data:`PAPER_STEP` measures steps on: no friction, no noise, 24-bit ADC and DAC, and the
    safety limit at the sensor's full scale. The paper's rig has no flow-limit interlock: at that limit even the
    most adverse valve fully open is within it, so the interlock's armature governor does not shape the steps
    (at the default 6 kPa limit it would slow the 3 kPa step's rise from 1.40 to 1.71 ms); the trips stay."""
    return params.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False,
                                  "adc_bits": PAPER_STEP["adc_bits"]}, "dac": {"bits": PAPER_STEP["dac_bits"]},
                                  "safety": {"max_pressure_pa": params.sensor.full_scale_pa}})


def paper_step(params: RigParameters, controller: ControllerSettings, pm0_pa: float, seed: int = 0) -> StepResponse:
    """The +10 % step of figs. 12-13 at Pm0, measured like the paper (:data:`PAPER_STEP`).

    The one step measurement behind ``reproduce``, ``design step --simulate``,
    ``design figure 12/13`` and ``bench/bench_regulation.py``: their numbers agree.
    """
    return step_response(measuring_rig(params), controller, pm0_pa, step_fraction=PAPER_STEP["step_fraction"],
                         settle_s=PAPER_STEP["settle_s"], after_s=PAPER_STEP["after_s"], seed=seed,
                         rig_note="friction and noise off, 24-bit ADC and DAC")


def ramp_tracking(params: RigParameters, controller: ControllerSettings, end_pa: float = 3000.0,
                  duration_s: float = 10.0, seed: int = 0) -> dict[str, float]:
    """Ramp 0 -> end_pa in duration_s (fig. 14): max and late tracking error of the true Pm (Pa)."""
    d = run_experiment(params, controller, tg.ramp(0.0, end_pa, duration_s), signals=["pm_true_pa", "target_pa"],
                       seed=seed, what=f"ramp 0 -> {end_pa:g} Pa")
    err = d["pm_true_pa"] - d["target_pa"]
    late = err[int(0.9 * err.size):]
    return {"max_abs_error_pa": float(np.abs(err).max()), "late_mean_error_pa": float(late.mean()),
            "late_rms_error_pa": float(np.sqrt(np.mean(late ** 2)))}


def start_from_rest(params: RigParameters, controller: ControllerSettings, target_pa: float,
                    duration_s: float = 0.3, seed: int = 0) -> dict[str, float]:
    """A constant target from rest (``regulate --target``): the start-up's overshoot (docs/startup.md).

    ``peak_pa``: the largest true Pm; ``mean_peak_pa``: the largest mean of the true Pm over one dither
    period (the peak without the dither's own ripple, which a dithered controller makes at equilibrium
    too; equal to ``peak_pa`` without dither); ``reach_s``: when the true Pm first reaches the target
    (NaN if it does not); ``reading_noise_pa``: rms of the reading minus the true Pm (white, turbulent and
    ADC noise of the sensor at this operating point).
    """
    d = run_experiment(params, controller, tg.constant(target_pa, duration_s),
                       signals=["pm_true_pa", "pm_measured_pa"], seed=seed, what=f"start from rest to {target_pa:g} Pa")
    pm = d["pm_true_pa"]
    n_avg = max(int(round(RATE_HZ / controller.dither_frequency_hz)), 1) if (
        controller.dither_shape != "none" and controller.dither_amplitude_v > 0.0) else 1
    mean = np.convolve(pm, np.ones(n_avg) / n_avg, mode="valid")
    up = pm >= target_pa
    return {"peak_pa": float(pm.max()), "mean_peak_pa": float(mean.max()),
            "reach_s": float(np.argmax(up) / RATE_HZ) if up.any() else math.nan,
            "reading_noise_pa": float(np.std(d["pm_measured_pa"] - pm))}


def valve_hysteresis(params: RigParameters, controller: ControllerSettings, low_v: float = 2.0,
                     high_v: float = 10.0, sweep_s: float = 20.0, seed: int = 0) -> dict[str, np.ndarray | float]:
    """Quasi-static flow vs command (fig. 5, fig. 15), open loop, into a leak.

    The command sweeps up then down as a triangle; flow and command are averaged
    over a dither period (when dither is on). The hysteresis width is the median
    horizontal distance (V) between the rising and falling branches between 20 %
    and 80 % of the maximum flow.
    """
    # a wide leak keeps the mouth near atmospheric pressure even at full opening
    # (the valve is supercritical: its flow does not depend on it)
    rig_params = params.with_overrides({"load": {"kind": "leak", "leak_area_m2": 1.5e-5}})
    ol = ControllerSettings(**{**controller.to_dict(), "open_loop": True, "dither_notch": False})
    triangle = [{"type": "ramp", "from_v": low_v, "to_v": high_v, "duration_s": sweep_s / 2},
                {"type": "ramp", "from_v": high_v, "to_v": low_v, "duration_s": sweep_s / 2}]
    d = run_experiment(rig_params, ol, tg.constant(0.0, sweep_s), signals=["flow_m3s", "command_v"], seed=seed,
                       command=triangle, what="valve hysteresis sweep")
    rate = RATE_HZ
    n_avg = max(int(round(rate / ol.dither_frequency_hz)), 1) if ol.dither_amplitude_v > 0 else 1
    kernel = np.ones(n_avg) / n_avg
    flow = np.convolve(d["flow_m3s"], kernel, mode="same")
    command = np.convolve(d["command_v"], kernel, mode="same")
    half = flow.size // 2
    up_q, up_v = flow[:half], command[:half]
    down_q, down_v = flow[half:][::-1], command[half:][::-1]
    top = flow.max()
    widths = []
    for level in np.linspace(0.2, 0.8, 31) * top:
        widths.append(up_v[np.argmax(up_q >= level)] - down_v[np.argmax(down_q >= level)])
    return {"width_v": float(np.median(widths)), "command_v": command, "flow_m3s": flow}


# ------------------------------------------------------------------ limit cycles in the time domain
@dataclass(frozen=True)
class LimitCycleRun:
    """A closed-loop hold on the simulated rig after a kick, and the oscillation that remains."""

    pm0_pa: float
    pressure: Any  #: :class:`artmouth.regulate.describing.Oscillation` of the true mouth pressure (Pa)
    current: Any  #: the same for the coil current (mA)
    t_s: np.ndarray = field(repr=False)
    pm_pa: np.ndarray = field(repr=False)

    def oscillates(self, threshold_pa: float = 1.0) -> bool:
        """A sustained oscillation: first harmonic above ``threshold_pa`` (about 3 ADC counts)."""
        return bool(self.pressure.amplitude > threshold_pa)

    def to_dict(self) -> dict:
        return {"pm0_pa": self.pm0_pa, "pressure": self.pressure.to_dict(), "current": self.current.to_dict(),
                "oscillates": self.oscillates()}

    def to_pandas(self):
        """The measured true mouth pressure (Pa) against time (s)."""
        import pandas as pd

        return pd.DataFrame({"t_s": self.t_s, "pm_pa": self.pm_pa}).set_index("t_s")

    def plot(self, ax=None, **style):
        """Draw the pressure around Pm0 with the measured oscillation's amplitude in the label; returns ``ax``."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(6, 4), layout="constrained").subplots()
        ax.plot(self.t_s, self.pm_pa - self.pm0_pa, label=f"{self.pm0_pa:g} Pa: first harmonic "
                f"{self.pressure.amplitude:.3g} Pa at {self.pressure.frequency_hz:.0f} Hz", **style)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("Pm - Pm0 (Pa)")
        return ax


def limit_cycle_run(params: RigParameters, pm0_pa: float, settings: ControllerSettings, kick: float = 0.05,
                    kick_s: float = 0.1, settle_s: float = 1.5, measure_s: float = 1.5, seed: int = 0) -> LimitCycleRun:
    """Start at equilibrium at Pm0, kick the target by ``kick`` x Pm0 for ``kick_s``, hold, and measure.

    The kick exceeds the small unstable cycles a play can create, so the loop ends
    on its stable limit cycle if it has one, or at rest. Run with the rig as given
    (use ``sensor.noise = False`` for a clean measurement).
    """
    from artmouth.regulate.describing import measure_oscillation

    # an analysis run: the oscillation is what is measured, so the safety layer (rate and overpressure
    # trips) is off, lest it close the valve on a large cycle instead of letting it be observed, and so
    # is the regulation-lost monitor; the engine still ends it aborted if it exceeds max_pressure_pa
    total = kick_s + settle_s + measure_s
    target = tg.PiecewiseLinear((0.0, kick_s, kick_s, total),
                                (pm0_pa * (1 + kick), pm0_pa * (1 + kick), pm0_pa, pm0_pa))
    d = run_experiment(params.with_overrides({"safety": {"interlocks": False}}), settings, target,
                       signals=["pm_true_pa", "current_ma"], seed=seed, equilibrium_pa=pm0_pa, track_error_pa="off",
                       what=f"limit-cycle run at {pm0_pa:g} Pa", allow_abort=True)
    k = int(round((kick_s + settle_s) * RATE_HZ))
    t = d["t_s"][k:]
    return LimitCycleRun(float(pm0_pa), measure_oscillation(t, d["pm_true_pa"][k:]),
                         measure_oscillation(t, d["current_ma"][k:]), t, d["pm_true_pa"][k:])
