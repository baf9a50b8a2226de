"""The engine's side of run safety: fault schedules, regulation-lost monitor, watchdog.

The rig's own safety layer (:mod:`artmouth.kernels.loop`) trips within one control
period on a bad reading or an overpressure. The engine adds what needs the run's
context: the schedule of injected faults, a monitor that ends the run when the
regulation is lost (a stuck valve, a supply too low, a leak too large), and a
watchdog that commands the valve closed when the loop stalls.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from artmouth.kernels.monitor import trailing_bad_run
from artmouth.protocol.schema import Fault


@dataclass(frozen=True)
class FaultAction:
    index: int  #: control period at which it happens
    action: str  #: "inject" or "clear"
    fault: Fault


class FaultSchedule:
    """Injected faults as start/clear actions at control-period indices."""

    def __init__(self, faults: list[Fault], rate_hz: float):
        actions = []
        for f in faults:
            actions.append(FaultAction(int(round(f.at_s * rate_hz)), "inject", f))
            if f.duration_s is not None and f.type != "stall":
                actions.append(FaultAction(int(round((f.at_s + f.duration_s) * rate_hz)), "clear", f))
        self.actions = sorted(actions, key=lambda a: (a.index, a.action != "clear"))
        self._next = 0

    def due(self, index: int) -> list[FaultAction]:
        """Actions whose time has come at ``index`` (each returned once)."""
        out = []
        while self._next < len(self.actions) and self.actions[self._next].index <= index:
            out.append(self.actions[self._next])
            self._next += 1
        return out

    def next_index(self) -> int | None:
        """Index of the next pending action, or None."""
        return self.actions[self._next].index if self._next < len(self.actions) else None


class TrackingMonitor:
    """Regulation lost: |error| > max(tol, 10 % of target) for ``hold_s`` without a break, or in at least
    :attr:`OSCILLATION_FRACTION` of the last ``hold_s`` (an oscillation, whose error crosses zero: a limit
    cycle the flow-limit interlock keeps below the trips would otherwise run to its end unnoticed)."""

    OSCILLATION_FRACTION = 0.5

    def __init__(self, tolerance_pa: float, hold_s: float, rate_hz: float):
        self.tolerance_pa, self.hold_n = tolerance_pa, int(round(hold_s * rate_hz))
        self.run = 0
        self.worst = 0.0
        self.oscillating = False  #: lost by the window's fraction with the error out on both sides
        self.fraction = 0.0  #: the bad fraction of the last ``hold_s`` when it was lost that way (0: by the run)
        self._recent = np.zeros(0, dtype=bool)
        self._recent_worst = np.zeros(0)

    def update(self, error_pa: np.ndarray, target_pa: np.ndarray) -> bool:
        """One block's errors and targets (Pa); True once regulation is lost (either way)."""
        err = np.ascontiguousarray(error_pa, dtype=np.float64)
        target = np.ascontiguousarray(target_pa, dtype=np.float64)
        run, worst, whole = trailing_bad_run(err, target, float(self.tolerance_pa))
        self.run = self.run + run if whole else run
        if self.run:
            self.worst = float(worst)
        if self.run >= self.hold_n:
            return True
        bad = np.abs(err) > np.maximum(self.tolerance_pa, 0.1 * np.abs(target))
        self._recent = np.concatenate([self._recent, bad])[-self.hold_n:]
        self._recent_worst = np.concatenate([self._recent_worst, np.where(bad, err, 0.0)])[-self.hold_n:]
        if self._recent.size == self.hold_n and self.hold_n > 0:
            count = int(np.count_nonzero(self._recent))
            fraction = count / self.hold_n
            # an error that stays out is the run's to judge (after hold_s); one that comes back and leaves again is
            # an oscillation
            if fraction >= self.OSCILLATION_FRACTION and count > self.run:
                out = self._recent_worst
                # out on both sides: an oscillation; on one side only, an error that keeps coming back out
                self.oscillating = bool(np.any(out > 0.0) and np.any(out < 0.0))
                self.fraction = fraction
                self.worst = float(np.max(np.abs(out)))
                return True
        return False

    def describe(self, tolerance_pa: float, hold_s: float) -> str:
        """What was lost, for the run's reason."""
        if self.fraction:
            what = ", an oscillation" if self.oscillating else ""
            return (f"|error| above max({tolerance_pa:g} Pa, 10 % of target) in {100 * self.fraction:.0f} % of the "
                    f"last {hold_s:g} s{what} (worst {self.worst:.1f} Pa)")
        return f"|error| above max({tolerance_pa:g} Pa, 10 % of target) for {hold_s:g} s (worst {self.worst:.1f} Pa)"


class ValveFollowWatch:
    """Whether the valve follows its command: a measured opening that has not moved at all while the command
    moved more than ``moved_v`` (beyond the friction play) is a valve that does not follow (stuck). A rig that
    does not measure the opening (a board: NaN) is never judged."""

    def __init__(self, hold_s: float, rate_hz: float, moved_v: float):
        self.hold_n, self.moved_v = int(round(hold_s * rate_hz)), moved_v
        self._opening = np.zeros(0)
        self._command = np.zeros(0)

    def update(self, opening: np.ndarray, command_v: np.ndarray) -> None:
        self._opening = np.concatenate([self._opening, opening])[-self.hold_n:]
        self._command = np.concatenate([self._command, command_v])[-self.hold_n:]

    def stuck(self) -> float | None:
        """How far the command moved (V) since the opening last moved (within the last ``hold_s``, and for a
        fifth of it at least), or None when the valve followed."""
        o, c = self._opening, self._command
        if not o.size or not np.all(np.isfinite(o)) or not np.all(np.isfinite(c)):
            return None
        changed = np.flatnonzero(o != o[-1])
        still = c[changed[-1] + 1:] if changed.size else c
        if still.size < max(self.hold_n // 5, 2):
            return None
        moved = float(np.ptp(still))
        return moved if moved > self.moved_v else None


class Watchdog:
    """Calls ``on_stall`` once if no :meth:`kick` arrives for ``timeout_s`` (wall time)."""

    def __init__(self, timeout_s: float, on_stall: Callable[[float], None]):
        self.timeout_s, self.on_stall = timeout_s, on_stall
        self._last = time.monotonic()
        self._armed = True  # from t = 0: a loop that never delivers its first block is stalled too
        self._done = threading.Event()
        self.tripped_after_s: float | None = None
        self._thread = threading.Thread(target=self._watch, name="artmouth-watchdog", daemon=True)
        self._thread.start()

    def kick(self) -> None:
        """The loop completed a block."""
        self._last = time.monotonic()
        self._armed = True

    def _watch(self) -> None:
        while not self._done.wait(min(0.05, self.timeout_s / 4)):
            idle = time.monotonic() - self._last
            if self._armed and self.tripped_after_s is None and idle > self.timeout_s:
                self.tripped_after_s = idle
                self.on_stall(idle)

    def stop(self) -> None:
        self._done.set()
        self._thread.join(timeout=1.0)
