/* QEMU mps2-an500 (Cortex-M7): code at 0x0 (4 MB), data RAM at 0x20000000 (4 MB). */
ENTRY(Reset_Handler)
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
_stack_top = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        . = ALIGN(4);
        /* the control step (law, safety, period pipeline) in one address range, so that
           bench/bench_firmware.py counts its instructions with a TCG plugin */
        *safety.o(.text.am_safety_link_elapsed)  /* the watchdog's clock ticks, not the step: outside the range */
        __control_start = .;
        *law.o(.text .text.*)
        *safety.o(.text .text.*)
        *control.o(.text .text.*)
        __control_end = .;
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > CODE
    .ARM.exidx : { *(.ARM.exidx*) } > CODE
    _sidata = LOADADDR(.data);
    .data :
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > CODE
    .bss (NOLOAD) :
    {
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    end = .;
}
