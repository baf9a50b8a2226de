"""One campaign run at a time per directory: ``DIR/campaign.lock``, naming its owner's host and pid.

The lock file appears complete (written under a temporary name, then hard-linked in
place: never clobbered) and its owner holds an ``flock`` on it while it runs. A lock
left by a dead process on this host (no ``flock`` held on it) is taken over; a live
one on this host, and any lock from another host (whose process this host cannot
see), refuse the run in one line naming host and pid; ``--break-lock`` takes it
anyway.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
import uuid
from pathlib import Path

from artmouth.errors import OutputFileError

LOCK = "campaign.lock"


class CampaignLocked(OutputFileError):
    """Another run holds the campaign directory."""


class CampaignLock:
    """The held lock of one campaign directory; :meth:`release` (or leaving the ``with``) frees it."""

    def __init__(self, path: Path, fd: int, took_over: dict | None):
        self.path, self.fd = path, fd
        self.took_over = took_over  #: the stale or broken lock's owner {"host", "pid"}, when one was replaced

    def release(self) -> None:
        if self.fd < 0:
            return
        with contextlib.suppress(OSError):
            if os.stat(self.path).st_ino == os.fstat(self.fd).st_ino:  # still ours: a --break-lock may have replaced it
                os.unlink(self.path)
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> CampaignLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def owner(path: Path) -> dict:
    """The owner recorded in a lock file ({"host", "pid", ...}; {} when unreadable or half-written)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _try_flock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _describe(who: dict) -> str:
    return f"host {who.get('host', '?')}, pid {who.get('pid', '?')}"


def acquire(out_dir: Path, *, break_lock: bool = False, campaign: str = "") -> CampaignLock:
    """Take ``out_dir``'s lock (the directory must exist); raise :class:`CampaignLocked` when another run
    holds it."""
    path = Path(out_dir) / LOCK
    me = {"host": socket.gethostname(), "pid": os.getpid(), "campaign": campaign,
          "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "nonce": uuid.uuid4().hex}
    try:
        return _acquire(path, me, break_lock)
    except OSError as exc:  # no hard links or no flock on this file system, no permission, ...
        raise OutputFileError(f"{path}: cannot take the campaign lock ({exc.strerror or exc})") from None


def _acquire(path: Path, me: dict, break_lock: bool) -> CampaignLock:
    tmp = path.with_name(f"{LOCK}.{me['nonce']}.tmp")
    fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        os.write(fd, json.dumps(me).encode())
        os.fsync(fd)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a fresh inode: nobody else holds it
        for _ in range(3):  # a lock that vanishes or changes while looked at: look again
            try:
                os.link(tmp, path)
                return CampaignLock(path, fd, None)
            except FileExistsError:
                pass
            taken = _take_over(path, fd, tmp, break_lock)
            if taken is not None:
                return CampaignLock(path, fd, taken)
        raise CampaignLocked(f"{path.parent}: cannot take {LOCK}: it keeps changing (another run starting?)")
    except BaseException:
        os.close(fd)
        raise
    finally:
        tmp.unlink(missing_ok=True)


def _take_over(path: Path, fd: int, tmp: Path, break_lock: bool) -> dict | None:
    """Replace an existing lock that is stale (or broken on request); its owner, or None when it vanished."""
    try:
        old_fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None
    try:
        who = owner(path)
        here = who.get("host") == socket.gethostname()
        free = _try_flock(old_fd)  # no live process on this host holds it
        if not break_lock:
            if not here and who:
                raise CampaignLocked(f"{path.parent}: another campaign run holds {LOCK} ({_describe(who)}); this "
                                     "host cannot tell whether it still runs: wait for it, or --break-lock when it "
                                     "is gone")
            if not free:
                raise CampaignLocked(f"{path.parent}: another campaign run is using it ({_describe(who)}, running): "
                                     "wait for it to end, or choose another -o")
        if os.fstat(old_fd).st_ino != os.stat(path).st_ino:
            return None  # replaced meanwhile: look again
        os.replace(tmp, path)  # ours now (the inode we hold flocked); a loser of a race sees it held
        return who or {"host": "?", "pid": "?"}
    finally:
        os.close(old_fd)
