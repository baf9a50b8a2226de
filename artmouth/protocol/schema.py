"""The protocol file: an experiment as validated data (pydantic).

A protocol is YAML with a ``version`` and the sections ``rig``, ``instrument``,
``controller``, ``trajectory``, ``recording``, ``safety``, ``environment``, ``metadata``
and ``seed``.
Pressures are in Pa, durations in s. Unknown keys are errors everywhere except in
``metadata`` (free-form, for the lab's own notes).

Bounds of what the machine can run: no number may be NaN or infinite; any one
duration, and the whole trajectory (``wait_until_settled`` counted at its timeout),
is at most :data:`MAX_DURATION_S` = 86 400 s (24 h) of simulated time, and at least
one control period (40 us at 25 kHz; checked when planning, see
:mod:`artmouth.protocol.plan`); ``wait_until_settled.timeout_s`` is at most
:data:`MAX_SETTLE_TIMEOUT_S` = 3600 s; a ``stall`` fault lasts at most
:data:`MAX_STALL_S` = 60 s (wall time). Seeds are integers in 0 .. 2^63 - 1
(:data:`artmouth.rng.SEED_MAX`).
"""

from __future__ import annotations

import math
import string
from typing import Annotated, Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
from artmouth.plant.sections import SUPPLY_BOUND_BAR, SafetyParameters
from artmouth.rng import SEED_MAX

PROTOCOL_VERSION = 1

MAX_DURATION_S = 86_400.0  #: longest segment, fault time and whole trajectory (s of simulated time): 24 h
MAX_SETTLE_TIMEOUT_S = 3600.0  #: longest wait_until_settled timeout (s)
MAX_STALL_S = 60.0  #: longest injected stall of the loop (wall s)
OUTPUT_FIELDS = ("name", "timestamp", "seed")  #: the fields recording.output may use

Pressure = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Duration = Annotated[float, Field(gt=0.0, le=MAX_DURATION_S, allow_inf_nan=False)]  #: s, 0 < d <= 24 h


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # no NaN/inf anywhere


class RigSection(_Strict):
    """Which rig, and what to change in its parameters."""

    preset: str = "default"  #: "default" or the name of a file data/rigs/<preset>.yaml
    overrides: dict[str, dict[str, Any]] = Field(default_factory=dict)  #: nested like RigParameters
    #: simulated rig: draw the plant around these parameters from the declared tolerances
    #: (artmouth.plant.variation), seeded by this integer; None: the declared parameters themselves
    plant_variation: Annotated[int, Field(ge=0, le=SEED_MAX, strict=True)] | None = None


class InstrumentSection(_Strict):
    """What the mouth blows into."""

    model: Literal["recorder", "leak"] = "recorder"
    fingering: str = DEFAULT_FINGERING  #: a file data/fingerings/<name>.yaml
    geometry: str = DEFAULT_GEOMETRY  #: a file data/geometries/<name>.yaml
    acoustic: bool = True  #: simulate the sound (jet-drive model); False: quasi-static flow only
    #: "dynamic": the windway's air (inertance, friction) couples the mouth cavity and the jet both ways
    #: (the window's acoustic pressure acts back, the mouth sensor sees it; docs/windway.md: the paper's
    #: adaptive PI is unstable with it below ~1 kPa in this model); "quasi-static": the jet velocity is
    #: Bernoulli's of the mouth pressure (the paper's eq. 14, one-way)
    windway: Literal["quasi-static", "dynamic"] = "quasi-static"
    leak_area_m2: Annotated[float, Field(gt=0.0, le=1e-3)] | None = None  #: for model "leak"


class ControllerSection(_Strict):
    """A controller preset and overrides of its settings (names as in ControllerSettings)."""

    type: str = "adaptive-dither"
    settings: dict[str, Any] = Field(default_factory=dict)
    #: a rig calibration file (artmouth identify all): the controller's V0, K(Pm) and tau/K come from it;
    #: None: from the nominal model of the declared rig. A relative path is relative to the working directory.
    calibration: str | None = None


class Hold(_Strict):
    type: Literal["hold"]
    pressure_pa: Pressure | None = None  #: None: hold the previous segment's end value
    duration_s: Duration


class Ramp(_Strict):
    type: Literal["ramp"]
    from_pa: Pressure | None = None  #: None: start from the previous segment's end value
    to_pa: Pressure
    duration_s: Duration


class UpDownRamp(_Strict):
    type: Literal["up_down_ramp"]
    low_pa: Pressure
    high_pa: Pressure
    up_s: Duration
    down_s: Duration

    @model_validator(mode="after")
    def _order(self) -> Self:
        if self.high_pa <= self.low_pa:
            raise ValueError(f"high_pa ({self.high_pa}) must be > low_pa ({self.low_pa})")
        return self


class Steps(_Strict):
    type: Literal["steps"]
    levels_pa: list[Pressure] = Field(min_length=1)
    step_s: Duration


MAX_STAIRCASE_LEVELS = 2000  #: most levels one staircase may have (per direction)


class Staircase(_Strict):
    """Holds at evenly spaced levels, low to high (and back): static thresholds, hold by hold.

    Levels ``low_pa, low_pa + step_pa, ..., high_pa`` (``step_pa`` must divide ``high_pa - low_pa``);
    ``sweep`` "up", "down" or "up_down" (up, then back down without repeating the top level). The first
    level is reached by a jump from the previous segment's end (as ``steps``), each next one by a ramp of
    ``move_s``; each level is then held ``settle_s + hold_s``: the analysis of a staircase
    (:mod:`artmouth.instruments.branches.staircase`) reads the regime over the last ``hold_s`` of each hold.
    """

    type: Literal["staircase"]
    low_pa: Pressure
    high_pa: Pressure
    step_pa: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    settle_s: Duration
    hold_s: Duration
    move_s: Duration = 0.05
    sweep: Literal["up", "down", "up_down"] = "up_down"

    @model_validator(mode="after")
    def _levels(self) -> Self:
        if self.high_pa <= self.low_pa:
            raise ValueError(f"high_pa ({self.high_pa:g}) must be > low_pa ({self.low_pa:g})")
        span = self.high_pa - self.low_pa
        n = round(span / self.step_pa)
        if n < 1 or abs(n * self.step_pa - span) > 1e-6 * span:
            raise ValueError(f"step_pa ({self.step_pa:g}) must divide high_pa - low_pa ({span:g}) a whole "
                             f"number of times (>= 1)")
        if n + 1 > MAX_STAIRCASE_LEVELS:
            raise ValueError(f"step_pa ({self.step_pa:g}) gives {n + 1} levels, more than {MAX_STAIRCASE_LEVELS}")
        return self

    def levels(self) -> list[float]:
        """The levels in the order they are held (Pa)."""
        n = round((self.high_pa - self.low_pa) / self.step_pa)
        up = [self.low_pa + k * self.step_pa for k in range(n)] + [self.high_pa]
        if self.sweep == "up":
            return up
        if self.sweep == "down":
            return up[::-1]
        return up + up[-2::-1]


class WaitUntilSettled(_Strict):
    """Hold the previous target until |error| stays below the tolerance for ``window_s``."""

    type: Literal["wait_until_settled"]
    tolerance_pa: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 1.0
    window_s: Duration = 0.2  #: s, <= timeout_s
    timeout_s: Annotated[float, Field(gt=0.0, le=MAX_SETTLE_TIMEOUT_S, allow_inf_nan=False)] = 10.0  #: s, <= 1 h

    @model_validator(mode="after")
    def _window(self) -> Self:
        if self.window_s > self.timeout_s:
            raise ValueError(f"window_s ({self.window_s:g} s) must be <= timeout_s ({self.timeout_s:g} s)")
        return self


Segment = Annotated[Hold | Ramp | UpDownRamp | Steps | Staircase | WaitUntilSettled, Field(discriminator="type")]


Volts = Annotated[float, Field(ge=-10.0, le=10.0, allow_inf_nan=False)]


class CommandHold(_Strict):
    type: Literal["hold"]
    command_v: Volts
    duration_s: Duration


class CommandRamp(_Strict):
    type: Literal["ramp"]
    from_v: Volts
    to_v: Volts
    duration_s: Duration


class CommandChirp(_Strict):
    """Logarithmic sine sweep around a bias (armature identification)."""

    type: Literal["chirp"]
    bias_v: Volts
    amplitude_v: Annotated[float, Field(ge=0.0, le=10.0)]
    f0_hz: Annotated[float, Field(gt=0.0, le=10_000.0)]
    f1_hz: Annotated[float, Field(gt=0.0, le=10_000.0)]
    duration_s: Duration


CommandSegment = Annotated[CommandHold | CommandRamp | CommandChirp, Field(discriminator="type")]


class RecordingSection(_Strict):
    """Where and what to log."""

    output: str = "runs/{name}_{timestamp}.mcap"  #: template using only {name} {timestamp} {seed}, no format spec
    signals: list[str] | Literal["all"] = "all"  #: control signals to keep
    acoustic: bool = True  #: log the acoustic pressure (when the instrument sounds)
    telemetry: bool = True  #: ~1 kHz scalar telemetry for Foxglove's Plot panel
    block_ms: Annotated[float, Field(ge=5.0, le=200.0)] = 40.0  #: block length (ms)

    @field_validator("signals")
    @classmethod
    def _known_signals(cls, v: list[str] | Literal["all"]) -> list[str] | Literal["all"]:
        from artmouth.signals import CONTROL_SIGNALS

        if v != "all":
            for name in v:
                if name not in CONTROL_SIGNALS:
                    raise ValueError(f"unknown signal {name!r}; known: {', '.join(CONTROL_SIGNALS)}")
        return v

    @field_validator("output")
    @classmethod
    def _template(cls, v: str) -> str:
        allowed = "a file name template using only " + ", ".join(f"{{{f}}}" for f in OUTPUT_FIELDS) + \
            " (no format spec, conversion, index or attribute)"
        if not v.strip():
            raise ValueError(f"empty; allowed {allowed}")
        try:
            parts = list(string.Formatter().parse(v))
        except ValueError as exc:
            raise ValueError(f"{exc}; allowed {allowed}") from None
        for _, field, spec, conversion in parts:
            if field is None:
                continue
            if field not in OUTPUT_FIELDS or spec or conversion:
                shown = field + (f"!{conversion}" if conversion else "") + (f":{spec}" if spec else "")
                raise ValueError(f"field {{{shown}}} is not allowed; allowed {allowed}")
        return v


TRACKING_OFF = "off"  #: safety.track_error_pa: the regulation-lost monitor does not judge tracking


class SafetySection(_Strict):
    """Limits checked before the run and enforced during it.

    ``max_pressure_pa`` bounds the targets and trips the rig's safety layer;
    ``max_rate_pa_s`` bounds the ramps of the trajectory; the other fields set the
    run-time interlocks (see :class:`artmouth.plant.sections.SafetyParameters`) and
    the engine's checks: regulation lost when |error| > max(track_error_pa, 10 % of
    the target) for track_time_s, and a watchdog on a stalled loop.

    ``track_error_pa: off`` switches the regulation-lost monitor off (open-loop and
    analysis runs); YAML 1.1 reads a bare ``off`` (also ``no``, ``false``) as the boolean
    false, so the string ``"off"`` and false both mean it; true is refused (it is no
    tolerance). Values that defeat a trip are warned about and recorded
    (:mod:`artmouth.protocol.safety_notes`).
    """

    max_pressure_pa: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = SafetyParameters().max_pressure_pa
    max_rate_pa_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 5000.0
    interlocks: bool = True
    trip_rate_pa_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 500_000.0
    stuck_sensor_s: Annotated[float, Field(gt=0.0, le=60.0)] = 0.1
    track_error_pa: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] | Literal["off"] = 20.0  #: Pa, or "off"
    track_time_s: Annotated[float, Field(gt=0.0, le=60.0)] = 0.5
    watchdog_s: Annotated[float, Field(gt=0.0, le=600.0)] = 2.0

    @field_validator("track_error_pa", mode="before")
    @classmethod
    def _tracking_off(cls, value: Any) -> Any:
        if value is False or (isinstance(value, str) and value.strip().lower() == TRACKING_OFF):
            return TRACKING_OFF
        number = value
        if isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                number = None
        if isinstance(number, bool) or not isinstance(number, (int, float)) or not 0.0 < number < math.inf:
            why = "true is not a tolerance; " if value is True else ""
            raise ValueError(f"{why}allowed a finite tolerance > 0 Pa, or {TRACKING_OFF} (the regulation-lost "
                             "monitor off)")
        return float(number)


FAULT_TYPES = ("supply_step", "sensor_dropout", "sensor_stuck", "sensor_saturation", "valve_stuck", "leak",
               "noise_burst", "stall")


class Fault(_Strict):
    """A fault injected into the simulated rig at ``at_s`` (for ``duration_s``, or to the end).

    ``at_s`` and ``duration_s`` are at most 86 400 s of simulated time; a ``stall``'s
    ``duration_s`` is wall time and at most 60 s.
    """

    type: Literal["supply_step", "sensor_dropout", "sensor_stuck", "sensor_saturation", "valve_stuck", "leak",
                  "noise_burst", "stall"]
    at_s: Annotated[float, Field(ge=0.0, le=MAX_DURATION_S, allow_inf_nan=False)]
    duration_s: Duration | None = None
    value: Annotated[float, Field(allow_inf_nan=False)] | None = None  #: see SimulatedRig.FAULTS

    @field_validator("type", mode="before")
    @classmethod
    def _renamed(cls, value: Any) -> Any:
        if value == "supply_drop":  # renamed supply_step: a step may go either way; no silent alias
            raise ValueError("supply_drop is now supply_step (a step of the supply to value bar, up or down, "
                             "within [0, the rig's highest supply])")
        return value

    @model_validator(mode="after")
    def _value(self) -> Self:
        # supply_step: the bound here is the rig's calibrated range; the plan checks it against the rig's own
        # highest supply (rig.supply.regulator.relief_bar, else rig.supply.network_bar)
        need = {"supply_step": (0.0, SUPPLY_BOUND_BAR, "bar"), "leak": (1e-9, 1e-3, "m^2"),
                "noise_burst": (1.0, 1e4, "x")}
        if self.type in need:
            lo, hi, unit = need[self.type]
            if self.value is None or not lo <= self.value <= hi:
                raise ValueError(f"{self.type} needs a value in [{lo:g}, {hi:g}] {unit}, got {self.value}")
        if self.type == "stall" and self.duration_s is None:
            raise ValueError("stall needs a duration_s (wall seconds the loop stalls)")
        # (a stall's duration_s is not None here: checked just above)
        if self.type == "stall" and self.duration_s is not None and self.duration_s > MAX_STALL_S:
            raise ValueError(f"a stall's duration_s must be <= {MAX_STALL_S:g} wall s, got {self.duration_s:g}")
        return self


class StartSection(_Strict):
    """How the run starts: by default from rest (atmospheric pressure, valve closed).

    ``equilibrium_pa``: start at equilibrium at this pressure (the simulated rig's
    cavity, valve, integrator and K estimate set to match; a hardware rig refuses it:
    use a hold instead). The paper's step responses (figs. 12-13) start so.
    """

    equilibrium_pa: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class EnvironmentSection(_Strict):
    """The laboratory's air (:mod:`artmouth.environment`): readings and their standard uncertainties.

    The simulated rig's recorder blows air of this density (CIPM-2007 moist air) and its
    plant this temperature; the run logs the section in its metadata and the analysis takes
    its air density (theta = Uj / (f1 W)) from it. Without the section: 20 degC, dry air,
    101 325 Pa, logged as not measured.
    """

    temperature_c: Annotated[float, Field(ge=0.0, le=40.0, allow_inf_nan=False)] = 20.0
    relative_humidity_percent: Annotated[float, Field(ge=0.0, le=100.0, allow_inf_nan=False)] = 0.0
    pressure_pa: Annotated[float, Field(ge=60_000.0, le=110_000.0, allow_inf_nan=False)] = 101_325.0
    u_temperature_c: Annotated[float, Field(ge=0.0, le=10.0, allow_inf_nan=False)] = 0.5  #: thermometer (degC)
    u_relative_humidity_percent: Annotated[float, Field(ge=0.0, le=50.0, allow_inf_nan=False)] = 3.0  #: hygrometer
    u_pressure_pa: Annotated[float, Field(ge=0.0, le=10_000.0, allow_inf_nan=False)] = 100.0  #: barometer (Pa)


class Protocol(_Strict):
    """A whole experiment."""

    version: Literal[1]
    description: str = ""
    rig: RigSection = Field(default_factory=RigSection)
    instrument: InstrumentSection = Field(default_factory=InstrumentSection)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    trajectory: list[Segment] = Field(min_length=1)
    recording: RecordingSection = Field(default_factory=RecordingSection)
    safety: SafetySection = Field(default_factory=SafetySection)
    faults: list[Fault] = Field(default_factory=list)  #: injected faults (simulated rig)
    #: DAC command profile (V): the whole command with the open-loop controller (identification
    #: experiments), an additive excitation otherwise; held at its last value after its end
    command: list[CommandSegment] = Field(default_factory=list)
    start: StartSection | None = None  #: None: from rest
    environment: EnvironmentSection | None = None  #: None: the nominal air (20 degC, dry, 1 atm), not measured
    metadata: dict[str, Any] = Field(default_factory=dict)
    seed: Annotated[int, Field(ge=0, le=SEED_MAX, strict=True)] = 0  #: an integer in 0 .. 2^63 - 1
