"""Safe output files: never onto an input, never silently over a file, never half-written.

Every command that writes a file goes through :func:`check_output` (before any
work) and :func:`atomic_output` (around the writing):

* an output that is one of the command's inputs (same resolved path or same
  inode) is refused, ``--force`` or not;
* an existing output is refused unless ``force``; a directory, a device node
  (``/dev/null``, ``/dev/full``), a pipe or a socket is always refused; a
  symbolic link is refused unless ``force``, and then the *link* is replaced by
  the new file, its target is left alone;
* the data goes to ``OUT.partial`` in the same directory, created exclusively
  (``O_EXCL``): a second writer of the same path fails at once instead of both
  reporting success.  On success it is synced and renamed onto ``OUT`` (without
  ``force`` by a no-clobber hard link, so a file that appeared meanwhile is not
  replaced either); on any failure it is removed, so ``OUT`` is either the old
  file or the complete new one.

Every refusal and every ``OSError`` becomes one :class:`OutputFileError` line
naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path

from artmouth.errors import ArtmouthError, OutputFileError

PARTIAL = ".partial"


class OutputIsInputError(OutputFileError):
    """The output path names one of the command's input files."""


class OutputExistsError(OutputFileError):
    """The output exists and ``--force`` was not given."""


class OutputBusyError(OutputFileError):
    """Another writer holds the output's temporary file (or a crashed one left it)."""


def _label(path: Path, what: str) -> str:
    return f"{what} {str(path)!r}" if what else repr(str(path))


def _reason(e: OSError) -> str:
    return e.strerror or type(e).__name__


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when ``a`` and ``b`` are the same file: same inode, or the same resolved path."""
    try:
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, RuntimeError):
        return False


def partial_path(path: str | os.PathLike, keep_suffix: bool = False) -> Path:
    """``OUT.partial`` (or ``OUT.partial.png`` with ``keep_suffix``, for writers that read the suffix)."""
    p = Path(path)
    return p.with_name(p.name + PARTIAL + (p.suffix if keep_suffix else ""))


def check_output(path: str | os.PathLike, *, inputs=(), force: bool = False, what: str = "-o",
                 missing_parent_ok: bool = False) -> Path:
    """Refuse an output path that must not be written; returns it as a :class:`Path`.

    ``inputs``: the command's input files (refused as outputs, even with ``force``);
    ``what``: how the path is named in messages (the option, e.g. ``"--json"``);
    ``missing_parent_ok``: the caller creates a missing directory itself.
    """
    p = Path(path)
    label = _label(p, what)
    for i in inputs:
        if i is not None and same_file(p, i):
            raise OutputIsInputError(f"cannot write {label}: it is an input of this command")
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputFileError(f"cannot write {label}: {_reason(e)}") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            if not force:
                raise OutputExistsError(f"cannot write {label}: it is a symbolic link (to {os.readlink(p)!r}); "
                                        "--force replaces the link itself, not its target")
        elif stat.S_ISDIR(st.st_mode):
            raise OutputFileError(f"cannot write {label}: it is a directory")
        elif not stat.S_ISREG(st.st_mode):
            raise OutputFileError(f"cannot write {label}: not a regular file (a device, pipe or socket)")
        elif not force:
            raise OutputExistsError(f"cannot write {label}: the file exists (--force replaces it)")
    parent = p.parent
    if missing_parent_ok and not os.path.lexists(parent):
        return p
    if not parent.is_dir():
        why = "is not a directory" if parent.exists() else "does not exist"
        raise OutputFileError(f"cannot write {label}: directory {str(parent)!r} {why}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFileError(f"cannot write {label}: permission denied in {str(parent)!r}")
    return p


def create_partial(path: Path, label: str, busy: str | None = None, keep_suffix: bool = False,
                   tmp: Path | None = None) -> tuple[Path, int]:
    """Create ``OUT.partial`` (or ``tmp``) exclusively; returns ``(temporary path, open descriptor)``."""
    tmp = partial_path(path, keep_suffix) if tmp is None else tmp
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    except FileExistsError:
        raise OutputBusyError(busy or f"cannot write {label}: {str(tmp)!r} exists: another command is writing "
                                      "it, or a crashed one left it (delete it)") from None
    except OSError as e:
        raise OutputFileError(f"cannot write {label}: {_reason(e)}") from None
    return tmp, fd


def commit(tmp: Path, path: Path, *, force: bool, label: str) -> None:
    """Sync ``tmp`` and rename it onto ``path``; without ``force`` never replace a file."""
    try:
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        if force:
            os.replace(tmp, path)
            return
        try:
            os.link(tmp, path, follow_symlinks=False)
        except FileExistsError:
            raise OutputExistsError(f"cannot write {label}: the file appeared while writing it "
                                    "(--force replaces it)") from None
        except OSError as e:
            if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
            if os.path.lexists(path):  # no hard links here: check, then rename
                raise OutputExistsError(f"cannot write {label}: the file appeared while writing it "
                                        "(--force replaces it)") from None
            os.replace(tmp, path)
            return
        os.unlink(tmp)
    except OSError as e:
        raise OutputFileError(f"cannot write {label}: {_reason(e)}") from None


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, inputs=(), force: bool = False, what: str = "-o",
                  keep_suffix: bool = False):
    """Check ``path`` (as :func:`check_output`), yield a temporary path to write, then commit it.

    The temporary file exists (empty) when yielded; write it by name or open it.
    An ``OSError`` inside the block, or an :class:`ArtmouthError` naming the
    temporary file, is re-raised as one :class:`OutputFileError` naming ``path``.
    """
    p = check_output(path, inputs=inputs, force=force, what=what)
    label = _label(p, what)
    tmp = partial_path(p, keep_suffix)
    if any(i is not None and same_file(tmp, i) for i in inputs):  # recover OUT.partial OUT
        tmp = p.with_name(p.name + ".new" + PARTIAL + (p.suffix if keep_suffix else ""))
    tmp, fd = create_partial(p, label, keep_suffix=keep_suffix, tmp=tmp)
    os.close(fd)
    try:
        try:
            yield tmp
        except OSError as e:
            raise OutputFileError(f"cannot write {label}: {_reason(e)}") from None
        except ArtmouthError as e:
            if str(tmp) in str(e):
                raise OutputFileError(str(e).replace(str(tmp), str(p))) from None
            raise
        commit(tmp, p, force=force, label=label)
    except BaseException:
        with contextlib.suppress(OSError):  # ours until committed; afterwards the name may be another's
            os.unlink(tmp)
        raise


def check_directory_output(path: str | os.PathLike, *, force: bool = False, what: str = "-o") -> Path:
    """Refuse an output *directory* that is a file, or that holds files, unless ``force``."""
    p = Path(path)
    label = _label(p, what)
    if p.is_symlink() and not force:
        raise OutputExistsError(f"cannot write {label}: it is a symbolic link (--force writes into its target)")
    if p.exists():
        if not p.is_dir():
            raise OutputFileError(f"cannot write {label}: not a directory")
        if not force and any(p.iterdir()):
            raise OutputExistsError(f"cannot write {label}: the directory is not empty (--force writes over "
                                    "its files)")
    return p
