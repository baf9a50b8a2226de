"""The simulated rig: the embedded default behind the :class:`~artmouth.rig.interface.Rig` interface."""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from artmouth import rng as _rng
from artmouth.constants import PATM_PA
from artmouth.errors import ParameterError
from artmouth.kernels import loop as K
from artmouth.kernels import pil_plant as PK
from artmouth.kernels.valve import valve_flow_m3s
from artmouth.plant import static_model as sm
from artmouth.plant.armature import zoh_matrix
from artmouth.plant.flow_cap import pack_flow_cap, settle_governor
from artmouth.plant.parameters import RigParameters
from artmouth.regulate.calibration import NominalModel
from artmouth.regulate.law import S_U_PI, initial_controller_state, pack_controller
from artmouth.regulate.resolve import CLOSING_MARGIN_V, check_resolved
from artmouth.regulate.settings import ControllerSettings
from artmouth.rig.instrument import check_instrument_load
from artmouth.rig.interface import InjectsFaults, Presets, Rig
from artmouth.signals import CONTROL_SIGNALS, SignalBlock

_EMPTY = np.zeros(1)


_ROWS = {
    "target_pa": K.OUT_TARGET, "pm_measured_pa": K.OUT_MEASURED, "pm_true_pa": K.OUT_TRUE,
    "command_v": K.OUT_COMMAND, "current_ma": K.OUT_CURRENT, "opening": K.OUT_OPENING,
    "flow_m3s": K.OUT_FLOW, "k_hat_kpa_per_v": K.OUT_KHAT, "ki_v_per_kpa_s": K.OUT_KI,
    "p1_rel_bar": K.OUT_SUPPLY,
}
assert set(_ROWS) == set(CONTROL_SIGNALS)


def pack_plant(rig: RigParameters, instrument=None, declared: RigParameters | None = None) -> np.ndarray:
    """Plant parameter array for :func:`artmouth.kernels.loop.run_block`: the simulated plant ``rig``, and the
    safety layer's view of it, ``declared`` (default ``rig``): the interlock knows only declared values."""
    lo, v, s, a, se = rig.loop, rig.valve, rig.supply, rig.amplifier, rig.sensor
    dt = 1.0 / lo.control_rate_hz
    h = dt / lo.plant_substeps
    M = zoh_matrix(v.armature_frequency_hz, v.armature_damping, h)  # the armature, eq. 5
    q = np.zeros(K.N_PLANT_PARAMS)
    q[K.Q_DT] = dt
    q[K.Q_RATE_HZ] = 1.0 / dt
    q[K.Q_NSUB] = lo.plant_substeps
    q[K.Q_DAC_LSB] = 2.0 * rig.dac.range_v / 2**rig.dac.bits
    q[K.Q_DAC_RANGE] = rig.dac.range_v
    q[K.Q_AMP_GAIN] = a.gain_ma_per_v
    q[K.Q_AMP_OFFSET] = a.offset_ma
    q[K.Q_IMIN] = a.i_min_ma
    q[K.Q_IMAX] = a.i_max_ma
    q[K.Q_PHI00], q[K.Q_PHI01], q[K.Q_PHI10], q[K.Q_PHI11] = M[0, 0], M[0, 1], M[1, 0], M[1, 1]
    q[K.Q_GAM0], q[K.Q_GAM1] = M[0, 2], M[1, 2]
    q[K.Q_I_FULL] = v.i_full_ma
    q[K.Q_I_OPEN_REF] = v.i_open_ma
    q[K.Q_I_OPEN_SLOPE] = v.i_open_slope_ma_per_bar
    q[K.Q_HYST_REF] = v.hysteresis_ma
    q[K.Q_HYST_SLOPE] = v.hysteresis_slope_ma_per_bar
    q[K.Q_P1_REF] = v.p1_ref_rel_bar
    q[K.Q_FRICTION] = 1.0 if v.friction else 0.0
    q[K.Q_KV] = v.kv
    q[K.Q_TEMP] = s.temperature_k
    q[K.Q_RHO] = rig.rho
    q[K.Q_P1] = s.p1_rel_bar
    q[K.Q_FLUCT_AMP] = s.fluctuation_amplitude_bar
    q[K.Q_FLUCT_PERIOD] = s.fluctuation_period_s
    q[K.Q_DRIFT_RMS] = s.drift_rms_bar
    q[K.Q_DRIFT_A] = math.exp(-dt / s.drift_time_s)
    q[K.Q_INV_NU] = 1.0 / rig.nu_m3_per_pa
    q[K.Q_ALPHA] = rig.load_alpha
    q[K.Q_SENS_LSB] = se.lsb_pa
    q[K.Q_SENS_FS] = se.full_scale_pa
    q[K.Q_WHITE] = se.white_noise_pa
    q[K.Q_TURB] = se.turbulence_pa
    q[K.Q_TURB_QREF] = se.turbulence_ref_flow_m3s
    q[K.Q_TURB_A] = math.exp(-2.0 * math.pi * se.turbulence_cutoff_hz * dt)
    q[K.Q_NOISE] = 1.0 if se.noise else 0.0
    q[K.Q_SUPER_PER_PA] = valve_flow_m3s(v.kv, 1.0, 1e6, PATM_PA, s.temperature_k, rig.rho) / 1e6
    sa = rig.safety
    q[K.Q_SAFE_ON] = 1.0 if sa.interlocks else 0.0
    q[K.Q_SAFE_PMAX] = (rig if declared is None else declared).trip_pressure_pa
    q[K.Q_SAFE_RATE] = sa.trip_rate_pa_s
    q[K.Q_SAFE_A_P] = 1.0 - math.exp(-dt / 0.2e-3)
    q[K.Q_SAFE_A_R] = 1.0 - math.exp(-dt / 0.5e-3)
    q[K.Q_SAFE_LEAD] = sa.trip_lead_s
    q[K.Q_SAFE_A_RS] = 1.0 - math.exp(-dt / 10e-3)
    q[K.Q_SUPPLY_A] = 1.0 - math.exp(-dt / s.line_time_s)
    q[K.Q_STUCK_N] = max(round(sa.stuck_sensor_s / dt), 2)
    q[K.Q_STUCK_V] = sa.stuck_command_v
    q[K.Q_NOISE_GAIN] = 1.0
    q[K.Q_SAFE_CMD] = rig.fail_safe_command_v
    pack_flow_cap(q, rig if declared is None else declared)
    q[K.Q_CTRL_UMAX] = rig.dac.range_v
    q[K.Q_STICTION] = v.stiction_ma if v.friction else 0.0
    q[K.Q_STICTION_SPOT] = v.stiction_spot_ma
    q[K.Q_SENS_GAIN] = 1.0 + se.gain_error
    q[K.Q_SENS_OFFSET] = se.offset_pa
    if instrument is not None:
        per_control = instrument.acoustic_rate_hz / lo.control_rate_hz
        m = int(round(per_control))
        if abs(per_control - m) > 1e-9 or m < 1 or lo.plant_substeps % m:
            raise ParameterError("instrument.acoustic_rate_hz", instrument.acoustic_rate_hz,
                                 f"an integer multiple m of the control rate {lo.control_rate_hz:g} Hz "
                                 f"with plant_substeps ({lo.plant_substeps}) a multiple of m")
        q[K.Q_INST_ON] = 1.0
        q[K.Q_INST_EVERY] = lo.plant_substeps // m
        q[K.Q_ALPHA_INST] = instrument.alpha
    else:
        q[K.Q_INST_EVERY] = 1.0
    return q


def initial_plant_state(rig: RigParameters) -> np.ndarray:
    """Rig at rest: valve in its fail-safe state (minimum current), mouth at atmospheric pressure."""
    x = np.zeros(K.N_PLANT_STATE)
    x[K.X_Y] = x[K.X_Z] = rig.fail_safe_current_ma
    x[K.X_STUCK_LAST] = np.nan
    x[K.X_STUCK_CMD] = np.nan
    x[K.X_P1] = x[K.X_P1_LAST] = rig.supply.p1_rel_bar
    x[K.X_PF] = np.nan
    return x


class SimulatedRig(Rig, Presets, InjectsFaults):
    """A physically faithful simulated rig (see :mod:`artmouth.kernels.loop`): it starts from an equilibrium
    and takes the plant's injected faults.

    >>> rig = SimulatedRig(seed=1)
    >>> rig.configure(resolve_settings(controller_preset("adaptive"), rig.model))
    >>> block = rig.run_block(np.full(25_000, 500.0))   # 1 s at 500 Pa
    """

    def __init__(self, params: RigParameters | None = None, seed: int = 0, instrument=None, model=None,
                 declared: RigParameters | None = None):
        """``model``: what the controller knows of the plant (:mod:`artmouth.regulate.calibration`), for which
        the settings given to :meth:`configure` must have been resolved; None: the nominal model of
        ``params`` (this simulated plant is then also the declared one). ``declared``: the declared rig,
        from which the safety layer's interlock is computed (default ``params``: a plant drawn by a
        variation is simulated, the interlock sees only its declared parameters and tolerances).
        ``instrument``: the recorder model this rig advances (its state is the rig's: give each rig its
        own, :func:`artmouth.rig.instrument.seeded_copy`); ``params`` and ``declared`` must carry its
        flue as their load (:func:`artmouth.rig.instrument.with_instrument_load`, which the plan applies)."""
        params = (params or RigParameters()).validate()
        declared = params if declared is None else declared.validate()
        if instrument is not None:
            check_instrument_load(params, instrument, "rig.load")
            check_instrument_load(declared, instrument, "declared rig.load")
        self.params = params
        self.declared = declared
        self.model = model if model is not None else NominalModel(params)
        self.instrument = instrument
        self._q = pack_plant(self.params, instrument, declared)
        self._x = initial_plant_state(self.params)
        settle_governor(self._x, self._q, self.params.fail_safe_command_v)
        self.sensor_zero_pa = self._auto_zero(seed)
        self._rng = _rng.new_state(seed)
        if instrument is not None:
            self._ip, self._ist, self._irng = instrument.params, instrument.state, instrument.rng
            self._acoustic_per_control = self.params.loop.plant_substeps // int(self._q[K.Q_INST_EVERY])
        else:
            self._ip, self._ist, self._irng = _EMPTY, _EMPTY.copy(), _rng.new_state(0)
            self._acoustic_per_control = 0
        self.seed = seed
        self._meter_rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
        self._index = 0
        self._last_command_v = self.params.fail_safe_command_v
        self._last_current_ma = self.params.fail_safe_current_ma
        self.controller: ControllerSettings | None = None  #: set by :meth:`configure`
        self._rest()

    def _auto_zero(self, seed: int) -> float:
        """The pre-run auto-zero: the mean reading with the valve closed and the mouth at rest (Pa), from the
        sensor's own noise (a stream of its own: the run's noise does not change), set as ``Q_SENS_ZERO``."""
        se = self.params.sensor
        if not se.auto_zero:
            return 0.0
        x = self._x.copy()
        x[K.X_PM] = x[K.X_QI] = 0.0
        rng = _rng.new_state(int(np.random.SeedSequence([seed, 11]).generate_state(1)[0]) % 2**31)
        zero = float(PK.mean_reading(self._q, x, rng, se.auto_zero_samples(self.control_rate_hz)))
        self._q[K.Q_SENS_ZERO] = zero
        return zero

    # ------------------------------------------------------------------ Rig
    @property
    def control_rate_hz(self) -> float:
        return self.params.loop.control_rate_hz

    @property
    def max_pressure_pa(self) -> float:
        return self.params.safety.max_pressure_pa

    def _ceiling(self) -> float | None:
        """The flow-limit interlock's command ceiling at the present supply (V); None without interlocks."""
        p1 = float(self._x[K.X_P1])
        return float(K.flow_cap_command_v(self._q, p1, p1)) if self.params.safety.interlocks else None

    def _arm(self, command_max_v: float, ceiling: float | None) -> None:
        """The controller's command ceiling in the plant, the interlock's ceiling, the safety latch released."""
        self._q[K.Q_CTRL_UMAX] = command_max_v
        self._x[K.X_CMD_CEIL] = self.params.dac.range_v if ceiling is None else ceiling
        self._x[K.X_SAFE] = 0.0

    def _hold(self, command_v: float) -> None:
        """The armature settled at ``command_v`` (V), held long enough before the run (the valve still closed)."""
        amp = self.params.amplifier
        current = amp.offset_ma + amp.gain_ma_per_v * command_v
        current = min(max(current, amp.i_min_ma), amp.i_max_ma)
        self._x[K.X_Y] = self._x[K.X_Z] = current
        self._x[K.X_YDOT] = 0.0
        settle_governor(self._x, self._q, command_v)

    def _rest(self) -> None:
        """The rig before any :meth:`configure`: the amplifier holds the controller model's opening command V0
        (where the valve just closes), within the default settings' command range and the interlock's ceiling,
        as a controller of default settings starts (:func:`artmouth.regulate.law.initial_controller_state`)."""
        idle = ControllerSettings()
        ceiling = self._ceiling()
        self._arm(idle.command_max_v, ceiling)
        v0 = self.model.opening_command_v()
        low = min(idle.command_min_v, v0 - CLOSING_MARGIN_V)
        high = idle.command_max_v if ceiling is None else min(idle.command_max_v, ceiling)
        self._hold(min(max(v0, low), high))

    def configure(self, controller: ControllerSettings) -> None:
        """Load controller settings resolved for this rig's plant model (a plan's controller,
        :func:`artmouth.regulate.resolve.resolve_settings`; others raise
        :class:`~artmouth.regulate.resolve.UnresolvedSettings`); the controller's memory restarts from rest."""
        controller = check_resolved(controller, self.model)
        ceiling = self._ceiling()
        self._arm(controller.command_max_v, ceiling)
        self._cp = pack_controller(
            controller, 1.0 / self.control_rate_hz,
            u_max=controller.command_max_v if ceiling is None else min(controller.command_max_v, ceiling))
        self._cs = initial_controller_state(self._cp)
        self.controller = controller
        if self._index == 0 and not controller.open_loop:
            # before the run the controller's initial command has been held long enough for
            # the armature to settle there (the valve is still closed at V0)
            self._hold(self._cs[S_U_PI])

    def _configured(self, what: str) -> None:
        if self.controller is None:
            raise RuntimeError(f"{what} before configure(): load the controller settings first")

    def run_block(self, target_pa: np.ndarray, excitation_v: np.ndarray | None = None) -> SignalBlock:
        self._configured("run_block")
        target = np.ascontiguousarray(target_pa, dtype=np.float64)
        if excitation_v is None:
            excitation = np.zeros_like(target)
        else:
            excitation = np.ascontiguousarray(excitation_v, dtype=np.float64)
            if excitation.shape != target.shape:
                raise ValueError("excitation_v must have the shape of target_pa")
        n = target.shape[0]
        out = np.empty((K.N_OUT, n))
        acoustic = np.empty(n * self._acoustic_per_control)
        K.run_block(self._q, self._x, self._cp, self._cs, self._rng, target, excitation, out,
                    self._ip, self._ist, self._irng, acoustic)
        m = self._acoustic_per_control
        block = SignalBlock(self._index, self.control_rate_hz, {name: out[row] for name, row in _ROWS.items()},
                            acoustic_start_index=self._index * m, acoustic_rate_hz=self.control_rate_hz * m,
                            acoustic={"p_acoustic_pa": acoustic} if m else {})
        se = self.params.sensor
        if se.flow_meter_noise_m3s > 0.0:  # the flow meter's and the position sensor's readings
            block.control["flow_m3s"] += se.flow_meter_noise_m3s * self._meter_rng.standard_normal(n)
        if se.position_noise > 0.0:
            block.control["opening"] += se.position_noise * self._meter_rng.standard_normal(n)
        self._index += n
        if n:
            self._last_command_v = out[K.OUT_COMMAND, n - 1]
            self._last_current_ma = out[K.OUT_CURRENT, n - 1]
        return block

    def finish(self) -> SignalBlock:
        """Nothing held back: each block runs as it comes (an empty block)."""
        return self.run_block(np.zeros(0))

    def close_valve(self) -> None:
        """Command the fail-safe state from the next control period on (latched like a trip).

        The command is the DAC's most negative code, i.e. the amplifier's minimum
        current, at which the valve is closed whatever the supply pressure (the
        configuration was refused otherwise). :meth:`configure` re-arms the rig.
        """
        self._x[K.X_SAFE] = 1.0

    def valve_state(self) -> dict:
        """Measured state of the valve at the last control period: command (V), current (mA), opening."""
        return {"command_v": float(self._last_command_v), "current_ma": float(self._last_current_ma),
                "opening": float(self._x[K.X_OPENING])}

    def describe(self) -> dict:
        d = {"kind": "simulated", "seed": self.seed, "parameters": self.params.to_dict(),
             "sensor_zero_pa": self.sensor_zero_pa, "trip_pressure_pa": float(self._q[K.Q_SAFE_PMAX]),
             "controller_model": self.model.describe()}
        if self.instrument is not None:
            d["instrument"] = self.instrument.metadata()
        return d

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the loop, advancing nothing."""
        self.run_block(np.zeros(0))

    def flow_limit_command_v(self) -> float | None:
        """The flow-limit interlock's command ceiling at the present supply (V); None when interlocks are off."""
        if not self.params.safety.interlocks:
            return None
        return float(self._x[K.X_CMD_CEIL])

    # -------------------------------------------------------- safety, faults
    def safety_status(self) -> dict | None:
        """The safety layer's trip, if any: code, reason, time (s) and the offending value."""
        return self.fault

    @property
    def fault(self) -> dict | None:
        """The safety layer's trip, if any: code, reason, time (s) and the offending value."""
        code = int(self._x[K.X_FAULT])
        if code == K.FAULT_NONE:
            return None
        return {"code": code, "reason": K.FAULT_NAMES[code],
                "t_s": float(self._x[K.X_FAULT_INDEX] / self.control_rate_hz), "value": float(self._x[K.X_FAULT_VALUE])}

    #: Faults the simulated rig can inject, and what ``value`` means for each.
    FAULTS = {
        "supply_step": "new supply pressure (bar, relative), up or down; below 2 P2 the valve is subcritical",
        "sensor_dropout": "(none) the sensor returns no valid reading (NaN)",
        "sensor_stuck": "(none) the reading freezes at its last value",
        "sensor_saturation": "(none) the reading goes to the ADC's full scale",
        "valve_stuck": "(none) the armature freezes where it is",
        "leak": "added leak area (m^2)",
        "noise_burst": "multiplier of the sensor noise",
    }

    def inject(self, kind: str, value: float | None = None) -> None:
        """Start an injected fault (see :data:`FAULTS`)."""
        q, p = self._q, self.params
        if kind == "supply_step":
            q[K.Q_P1] = float(cast(float, value))  # these faults have a value (schema); float(None) raises
        elif kind in ("sensor_dropout", "sensor_stuck", "sensor_saturation"):
            q[K.Q_SENS_FAULT] = ("sensor_dropout", "sensor_stuck", "sensor_saturation").index(kind) + 1
        elif kind == "valve_stuck":
            q[K.Q_VALVE_STUCK] = 1.0
        elif kind == "leak":
            q[K.Q_ALPHA] = p.load_alpha + float(cast(float, value)) * math.sqrt(2.0 / p.rho)
        elif kind == "noise_burst":
            q[K.Q_NOISE_GAIN] = float(cast(float, value))
        else:
            raise ParameterError("fault.type", kind, "one of " + ", ".join(self.FAULTS))

    def clear(self, kind: str) -> None:
        """End an injected fault: the rig returns to its parameters."""
        base = pack_plant(self.params, self.instrument, self.declared)
        index = {"supply_step": [K.Q_P1], "sensor_dropout": [K.Q_SENS_FAULT], "sensor_stuck": [K.Q_SENS_FAULT],
                 "sensor_saturation": [K.Q_SENS_FAULT], "valve_stuck": [K.Q_VALVE_STUCK], "leak": [K.Q_ALPHA],
                 "noise_burst": [K.Q_NOISE_GAIN]}
        if kind not in index:
            raise ParameterError("fault.type", kind, "one of " + ", ".join(self.FAULTS))
        for i in index[kind]:
            self._q[i] = base[i]

    # -------------------------------------------------------------- helpers
    @property
    def true_pressure_pa(self) -> float:
        """Current true mouth pressure (Pa)."""
        return float(self._x[K.X_PM])

    def set_pressure(self, pm_pa: float) -> None:
        """Start from an equilibrium at Pm (cavity pressure, valve and integrator set to match)."""
        self._configured("set_pressure")
        rig = self.params
        i = rig.amplifier.offset_ma + rig.amplifier.gain_ma_per_v * sm.command_for_pressure(rig, pm_pa)
        self._x[K.X_PM] = pm_pa
        self._x[K.X_PF] = np.nan  # the safety layer's filters restart from the next reading
        self._x[K.X_RATE] = self._x[K.X_RATE_SLOW] = 0.0
        self._x[K.X_Y] = self._x[K.X_Z] = i
        self._x[K.X_YDOT] = 0.0
        self._x[K.X_QI] = sm.load_flow_m3s(rig, pm_pa)
        from artmouth.regulate import law as L

        # the controller starts where its model of the plant (nominal or calibration) puts the equilibrium, not
        # where the simulated plant's truth does: on a drawn plant the two differ, and the start shows it
        k = self.model.k_static_kpa_per_v(max(pm_pa, 1e-6))
        u = self.model.opening_command_v() + pm_pa * 1e-3 / k
        self._cs[L.S_INTEGRAL] = u
        self._cs[L.S_U_PI] = u
        settle_governor(self._x, self._q, u)  # as the firmware does on the controller state it is sent
        self._cs[L.S_K_RAW] = self._cs[L.S_K_HAT] = max(k, self._cp[L.P_KFLOOR])
