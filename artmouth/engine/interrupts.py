"""SIGINT/SIGTERM for programs that drive a valve: a flag, never an exception mid-clean-up.

Two modes, one set of handlers, installed by the command line before anything heavy:

* **immediate** (the default, for commands that drive nothing): SIGINT raises
  KeyboardInterrupt as usual, SIGTERM raises ``SystemExit(143)``.
* **guarded** (from the first line of a command that drives a rig until the
  process ends): a signal only records itself. The run loop checks the flag once
  per block; start-up checks it between its stages (:meth:`StopFlag.check`); the
  clean-up (fail-safe valve state, closing log, finished file) runs whole, whatever
  arrives meanwhile, a second Ctrl-C included. An exception raised by a handler
  inside compiled code or a ``__del__`` is printed as "Exception ignored" and lost,
  which is why guarded mode never raises from the handler.

The exit code of an interrupted run is 128 + the signal number (130, 143).
"""

from __future__ import annotations

import signal
import threading
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Callable
    from types import FrameType
    from typing import TypeAlias

    #: what signal.signal takes and returns (a function, SIG_DFL/SIG_IGN, or None for a handler not set from Python)
    _Handler: TypeAlias = Callable[[int, FrameType | None], Any] | int | signal.Handlers | None

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_code(signum: int) -> int:
    """The shell's exit code of a program ended by ``signum`` (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


class Interrupted(Exception):
    """A signal arrived while a guarded command was starting (before any file or valve was touched)."""

    def __init__(self, signum: int, where: str):
        self.signum, self.where = signum, where
        self.exit_code = exit_code(signum)
        super().__init__(f"{signal.Signals(signum).name} received {where}: stopped, nothing was run or written")


class StopFlag:
    """What SIGINT/SIGTERM asked for: the first signal, when it came, and how many came."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0
        self.first_at: float | None = None  #: time.monotonic() of the first signal
        self.guarded = False
        self._previous: dict[int, _Handler] = {}

    # ------------------------------------------------------------ installation
    def install(self) -> bool:
        """Install the handlers (main thread only); returns False where that is impossible."""
        if threading.current_thread() is not threading.main_thread():
            return False
        for sig in SIGNALS:
            if sig not in self._previous:
                self._previous[sig] = signal.signal(sig, self._handle)
        return True

    def uninstall(self) -> None:
        """Restore the handlers that were there before :meth:`install`."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
        self.guarded = False

    def ignore(self) -> None:
        """Ignore both signals from now on (a guarded program about to exit with its decided code)."""
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    @property
    def installed(self) -> bool:
        return bool(self._previous)

    def guard(self) -> None:
        """From now on signals only set the flag (installs the handlers if needed)."""
        self.install()
        self.guarded = True

    def reset(self) -> None:
        self.signum, self.count, self.first_at = None, 0, None

    # ------------------------------------------------------------ use
    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.signum is None:
            self.signum, self.first_at = signum, time.monotonic()
        if not self.guarded:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise SystemExit(exit_code(signum))

    @property
    def set(self) -> bool:
        return self.signum is not None

    def check(self, where: str) -> None:
        """Raise :class:`Interrupted` if a signal has arrived (start-up checkpoints)."""
        if self.signum is not None:
            raise Interrupted(self.signum, where)


#: The process's flag: the command line installs it, the engine reads it.
STOP = StopFlag()
