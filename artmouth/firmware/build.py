"""Build the firmware with ``make`` (firmware/Makefile) and find the tools it needs.

The sources ship with the package (``artmouth/shipped_firmware``), so a build works from any
directory; where the installed copy cannot be written, it is built in a copy under the user's
cache directory (:func:`build_tree`).

A missing tool raises one :class:`ToolMissing` (an :class:`~artmouth.errors.ArtmouthError`)
naming what to install.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

from artmouth.errors import ArtmouthError

INSTALL_HINT = "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
HOST_HINT = "apt-get install gcc make"

#: make target -> artifact, relative to the firmware directory
TARGETS = {
    "host-lib": "build/host/libartmouth_fw.so",
    "pil": "build/pil/artmouth-pil.elf",
    "pil-sh": "build/pil-sh/artmouth-pil-sh.elf",
    "pil-poll": "build/pil-poll/artmouth-pil-poll.elf",
    "nucleo-h743": "build/nucleo/artmouth-nucleo-h743.elf",
    "host-tests": None,
    "codec-test": "build/host/test_codec",
    "fuzz": None,
    "plugin": "build/host/libinsn_count.so",
}
#: targets built with the host compiler (no cross toolchain, no emulator)
HOST_TARGETS = ("host-lib", "host-tests", "codec-test", "fuzz", "plugin")


class ToolMissing(ArtmouthError):
    """A compiler, library or emulator the firmware needs is not installed."""


class BuildError(ArtmouthError):
    """``make`` failed."""


def firmware_dir() -> Path:
    """The firmware sources: $ARTMOUTH_FIRMWARE_DIR, else the checkout's ``firmware/``, else the copy the
    installed package ships (``artmouth/shipped_firmware``, :func:`artmouth.paths.firmware_sources_dir`):
    wherever the command runs from."""
    from artmouth.paths import firmware_sources_dir

    candidates = []
    if os.environ.get("ARTMOUTH_FIRMWARE_DIR"):
        candidates.append(Path(os.environ["ARTMOUTH_FIRMWARE_DIR"]))
    candidates.append(firmware_sources_dir())
    for c in candidates:
        if (c / "Makefile").is_file() and (c / "src" / "law.c").is_file():
            return c
    raise ArtmouthError("firmware sources not found (looked in " + ", ".join(map(str, candidates))
                        + "): set ARTMOUTH_FIRMWARE_DIR to the repository's firmware/ directory")


#: what of the firmware directory a build needs (the Makefile's inputs); copied for a read-only install
SOURCE_PATTERNS = ("Makefile", "src/*.c", "src/*.h", "hal/*.c", "hal/*.h", "hal/*.ld", "tests/*.c", "tools/*.c")


def build_tree(d: Path) -> Path:
    """Where ``make`` runs for the sources in ``d``: ``d`` itself when its ``build/`` can be written, else
    (an installed package in a read-only site-packages) a copy of the sources under the user's cache
    directory, keyed by their build id (same sources, same copy; nothing is deleted)."""
    out = d / "build"
    if os.access(out if out.is_dir() else d, os.W_OK):
        return d
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    tree = base / "artmouth" / f"firmware-{build_id(d)}"
    if not (tree / "Makefile").is_file():
        tmp = tree.with_name(tree.name + f".tmp{os.getpid()}")
        for pattern in SOURCE_PATTERNS:
            for src in d.glob(pattern):
                dst = tmp / src.relative_to(d)
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, dst)
        try:
            tmp.rename(tree)
        except OSError:  # another process made it meanwhile: theirs is the same
            shutil.rmtree(tmp, ignore_errors=True)
    return tree


def _have(tool: str) -> str | None:
    return shutil.which(tool)


def missing_tools(target: str) -> list[str]:
    """Tools the target needs that are not installed (empty: all there)."""
    missing = [t for t in ("make",) if not _have(t)]
    if target in HOST_TARGETS:
        if not _have(os.environ.get("HOSTCC", "gcc")):
            missing.append("gcc")
        return missing
    if not _have("arm-none-eabi-gcc"):
        missing.append("arm-none-eabi-gcc")
    else:
        out = subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16",
                              "-mfloat-abi=hard", "--specs=nano.specs", "-print-file-name=libc_nano.a"],
                             capture_output=True, text=True).stdout.strip()
        if not out or not Path(out).is_file():
            missing.append("newlib for arm-none-eabi")
    if target in ("pil", "pil-sh", "pil-poll", "qemu") and not _have("qemu-system-arm"):
        missing.append("qemu-system-arm")
    return missing


def require_tools(target: str) -> None:
    missing = missing_tools(target)
    if missing:
        hint = HOST_HINT if target in HOST_TARGETS else INSTALL_HINT
        raise ToolMissing(f"the firmware target {target!r} needs {', '.join(missing)}, not found: {hint}")


def build_id(fw_dir: Path | None = None) -> str:
    """The build id the Makefile compiles in: sha256 over the sorted sources (path, NUL, content)."""
    d = fw_dir or firmware_dir()
    files = [p for pattern in ("src/*.c", "src/*.h", "hal/*.c", "hal/*.h", "hal/*.ld") for p in d.glob(pattern)]
    names = sorted([p.relative_to(d).as_posix() for p in files] + ["Makefile"])
    h = hashlib.sha256()
    for name in names:
        h.update(name.encode() + b"\0" + (d / name).read_bytes())
    return h.hexdigest()[:16]


def build(target: str, fw_dir: Path | None = None) -> Path | None:
    """Run ``make TARGET`` (serialised by a lock file); return the artifact's path."""
    if target not in TARGETS:
        raise ArtmouthError(f"unknown firmware target {target!r}: one of {', '.join(TARGETS)}")
    require_tools(target)
    d = build_tree(fw_dir or firmware_dir())
    (d / "build").mkdir(exist_ok=True)
    with open(d / "build" / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        r = subprocess.run(["make", "-s", "-C", str(d), target], capture_output=True, text=True)
    if r.returncode != 0:
        raise BuildError(f"make {target} failed in {d}:\n{r.stdout[-4000:]}{r.stderr[-4000:]}")
    artifact = TARGETS[target]
    return d / artifact if artifact else None
