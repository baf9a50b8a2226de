"""The emulated board's own output: its DAC register, read through QEMU's monitor, not through the link.

The PIL firmware keeps the command it outputs in ``am_dac_output_v`` (firmware/hal/pil_mps2.c), a
float64 written after every frame and every SysTick. After a link fault the host cannot ask the
firmware anything; it can still read that word out of the emulated RAM with QMP's
``human-monitor-command`` ``xp``, the way a probe reads a real board. That is how a run observes
that the board itself reached its fail-safe state (its link watchdog), or did not.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

from artmouth.firmware.linkfaults import qmp_command

SYMBOL = "am_dac_output_v"


def symbol_address(elf: str | Path, name: str = SYMBOL) -> int | None:
    """Address of a symbol in a 32-bit little-endian ELF (its .symtab), or None when absent."""
    data = Path(elf).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        return None
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x2E)
    sections = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    for sh in sections:
        if sh[1] != 2:  # SHT_SYMTAB
            continue
        strtab = sections[sh[6]]  # sh_link: its string table
        for off in range(sh[4], sh[4] + sh[5], 16):
            st_name, st_value = struct.unpack_from("<II", data, off)
            start = strtab[4] + st_name
            end = data.index(b"\x00", start)
            if data[start:end].decode("ascii", "replace") == name:
                return int(st_value)
    return None


def read_double(qmp_path: str, address: int, timeout_s: float = 2.0) -> float:
    """The float64 at ``address`` of the emulated machine's physical memory, through QMP."""
    answer = qmp_command(qmp_path, "human-monitor-command", timeout_s=timeout_s,
                         arguments={"command-line": f"xp /2wx 0x{address:x}"})
    text = str(answer.get("return", ""))
    words = re.findall(r"0x([0-9a-fA-F]{8})", text.split(":", 1)[1] if ":" in text else text)
    if len(words) < 2:
        raise OSError(f"QEMU's monitor did not show the word at 0x{address:x}: {text!r}")
    lo, hi = int(words[0], 16), int(words[1], 16)
    return float(struct.unpack("<d", struct.pack("<II", lo, hi))[0])
