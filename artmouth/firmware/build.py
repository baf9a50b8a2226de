"""Build the firmware with ``make`` (firmware/Makefile) and find the tools it needs.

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
    """The firmware sources: $ARTMOUTH_FIRMWARE_DIR, else the repository's ``firmware/``."""
    candidates = []
    if os.environ.get("ARTMOUTH_FIRMWARE_DIR"):
        candidates.append(Path(os.environ["ARTMOUTH_FIRMWARE_DIR"]))
    candidates += [Path(__file__).resolve().parents[2] / "firmware", Path.cwd() / "firmware"]
    for c in candidates:
        if (c / "Makefile").is_file() and (c / "src" / "law.c").is_file():
            return c
    raise ArtmouthError("firmware sources not found (looked in " + ", ".join(map(str, candidates))
                        + "): set ARTMOUTH_FIRMWARE_DIR to the repository's firmware/ directory")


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
    d = fw_dir or firmware_dir()
    (d / "build").mkdir(exist_ok=True)
    with open(d / "build" / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        r = subprocess.run(["make", "-s", "-C", str(d), target], capture_output=True, text=True)
    if r.returncode != 0:
        raise BuildError(f"make {target} failed in {d}:\n{r.stdout[-4000:]}{r.stderr[-4000:]}")
    artifact = TARGETS[target]
    return d / artifact if artifact else None
