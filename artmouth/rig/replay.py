"""A rig that plays a recorded run back: the second implementation of the
:class:`~artmouth.rig.interface.Rig` interface.

It proves the engine needs nothing but the interface, and re-runs what consumes a
run (statistics, a new log, an analysis) on a recording. Each :meth:`run_block`
returns the next recorded control samples (and acoustic samples, when recorded),
whatever target it is given; the fail-safe command is the rig's own recorded one.
It takes no injected faults (it declares no :class:`~artmouth.rig.interface.InjectsFaults`: the
engine refuses a plan with faults before the run starts): they happened, or not, when the run was recorded.
"""

from __future__ import annotations

import numpy as np

from artmouth.errors import ParameterError
from artmouth.rig.interface import Rig
from artmouth.signals import CONTROL_SIGNALS, SignalBlock


class ReplayRig(Rig):
    """Plays back the control (and acoustic) signals of an MCAP run, block by block."""

    def __init__(self, run):
        """``run``: a recorded run (:func:`artmouth.io.open_run`)."""
        path = getattr(run, "path", "<run>")
        self.path = str(path)
        self._control = run.control_arrays()
        if "p1_rel_bar" not in self._control and "t_s" in self._control:  # a run recorded before the supply was
            self._control["p1_rel_bar"] = np.full(self._control["t_s"].size, np.nan)  # logged: not known
        missing = sorted(set(CONTROL_SIGNALS) - set(self._control))
        if missing:
            raise ParameterError("replayed run", path, f"a run that recorded every control signal (missing {missing})")
        self._acoustic = run.acoustic_arrays().get("p_acoustic_pa")
        meta = run.metadata
        self._rate = float(meta["rig"]["parameters"]["loop"]["control_rate_hz"])
        self._max_pa = float(meta["rig"]["parameters"]["safety"]["max_pressure_pa"])
        self._per_control = 0 if self._acoustic is None or not self._acoustic.size else \
            int(round(self._acoustic.size / self._control["t_s"].size))
        self._index = 0
        self._safe = False

    @property
    def control_rate_hz(self) -> float:
        return self._rate

    @property
    def max_pressure_pa(self) -> float:
        return self._max_pa

    @property
    def samples(self) -> int:
        """Recorded control samples."""
        return int(self._control["t_s"].size)

    def configure(self, controller) -> None:
        self._safe = False

    def warm_up(self) -> None:
        pass

    def run_block(self, target_pa: np.ndarray, excitation_v: np.ndarray | None = None) -> SignalBlock:
        n = int(np.asarray(target_pa).shape[0])
        a, b = self._index, self._index + n
        if b > self.samples:
            raise ParameterError("replay", f"samples {a}..{b}", f"within the {self.samples} recorded samples")
        control = {k: np.asarray(self._control[k][a:b], dtype=np.float64) for k in CONTROL_SIGNALS}
        m = self._per_control
        acoustic = {"p_acoustic_pa": np.asarray(self._acoustic[a * m:b * m], dtype=np.float64)} if m else {}
        self._index = b
        return SignalBlock(a, self._rate, control, acoustic_start_index=a * m, acoustic_rate_hz=self._rate * m,
                           acoustic=acoustic)

    def finish(self) -> SignalBlock:
        """Nothing held back: the record is replayed as it is asked for (an empty block)."""
        return self.run_block(np.zeros(0))

    def close_valve(self) -> None:
        self._safe = True

    def valve_state(self) -> dict:
        k = max(self._index - 1, 0)
        return {"command_v": float(self._control["command_v"][k]), "current_ma": float(self._control["current_ma"][k]),
                "opening": float(self._control["opening"][k])}

    def safety_status(self) -> dict | None:
        return None

    def flow_limit_command_v(self) -> float | None:
        return None

    def describe(self) -> dict:
        return {"kind": "replay", "source": self.path}
