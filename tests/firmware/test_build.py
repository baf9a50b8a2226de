"""The firmware builds for every target; a missing toolchain gives one clear error naming what to install."""

from __future__ import annotations

import shutil
import struct
import subprocess

import pytest
from fw_helpers import skip_unless

from artmouth.errors import ArtmouthError
from artmouth.firmware import build as fwbuild


def test_missing_cross_compiler_names_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # nothing on the PATH
    with pytest.raises(fwbuild.ToolMissing) as e:
        fwbuild.build("pil")
    msg = str(e.value)
    assert isinstance(e.value, ArtmouthError)
    assert "arm-none-eabi-gcc" in msg and "qemu-system-arm" in msg
    assert "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm" in msg


def test_missing_qemu_for_pil(monkeypatch, tmp_path):
    from artmouth.firmware import qemu

    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(fwbuild.ToolMissing, match="qemu-system-arm"):
        qemu.QemuUart(tmp_path / "fw.elf")


def test_unknown_target():
    with pytest.raises(ArtmouthError, match="unknown firmware target"):
        fwbuild.build("arduino")


@pytest.mark.host_cc
def test_host_build_id_is_the_makefiles():
    skip_unless("host-lib")
    out = subprocess.run(["make", "-s", "-C", str(fwbuild.firmware_dir()), "build-id"], capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == fwbuild.build_id()


def _vectors(elf, base):
    out = subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "-j", ".text", str(elf), "/dev/stdout"],
                         capture_output=True, check=True).stdout
    sp, reset = struct.unpack("<II", out[:8])
    return sp, reset


@pytest.mark.qemu
@pytest.mark.parametrize("target,base,stack", [("pil", 0x0, 0x20400000), ("nucleo-h743", 0x08000000, 0x20020000)])
def test_cross_targets_build(target, base, stack):
    skip_unless("nucleo-h743")
    elf = fwbuild.build(target)
    assert elf.is_file()
    sp, reset = _vectors(elf, base)
    assert sp == stack
    assert reset & 1 and base <= reset < base + 0x200000  # a Thumb address in code memory
    size = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True).stdout
    text = int(size.splitlines()[1].split()[0])
    assert text < 64 * 1024


@pytest.mark.qemu
def test_no_fused_multiply_add_in_the_control_code():
    """-ffp-contract=off holds on the target: no vfma/vfms/vfnm in law, safety or the period pipeline."""
    skip_unless("pil")
    fwbuild.build("pil")
    d = fwbuild.firmware_dir() / "build" / "pil"
    for obj in ("law.o", "safety.o", "control.o"):
        dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(d / obj)], capture_output=True, text=True,
                             check=True).stdout
        assert "vmul.f64" in dis or obj != "law.o"  # double precision in hardware
        for fused in ("vfma", "vfms", "vfnma", "vfnms"):
            assert fused not in dis, f"{obj} uses {fused}"
        assert "__aeabi_d" not in dis  # no soft-float calls


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc: apt-get install gcc make")
def test_host_lib_has_no_fused_multiply_add():
    lib = fwbuild.build("host-lib")
    if shutil.which("objdump") is None:
        pytest.skip("needs objdump (binutils)")
    dis = subprocess.run(["objdump", "-d", str(lib)], capture_output=True, text=True, check=True).stdout
    assert "vfmadd" not in dis and "vfmsub" not in dis


def _symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    return {p[2]: int(p[0], 16) for p in (line.split() for line in out.splitlines()) if len(p) == 3}


@pytest.mark.qemu
@pytest.mark.parametrize("target,entries", [
    ("pil", {15: "SysTick_Handler", 16 + 0: "UART0RX_Handler"}),
    ("nucleo-h743", {16 + 39: "USART3_IRQHandler", 16 + 54: "TIM6_DAC_IRQHandler", 1: "Reset_Handler"}),
])
def test_interrupt_vectors_point_at_their_handlers(target, entries):
    """The vector table routes the UART/timer interrupts (IRQ numbers from the QEMU model / RM0433)."""
    skip_unless("nucleo-h743")
    elf = fwbuild.build(target)
    text = subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "-j", ".text", str(elf), "/dev/stdout"],
                          capture_output=True, check=True).stdout
    sym = _symbols(elf)
    for index, name in entries.items():
        (addr,) = struct.unpack_from("<I", text, 4 * index)
        assert addr == sym[name] | 1, f"vector {index} is {addr:#x}, {name} is at {sym[name]:#x}"
