/* STM32H743ZI: 2 MB flash at 0x08000000; DTCM (128 kB, zero wait state) at 0x20000000 for data and stack. */
ENTRY(Reset_Handler)
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 2048K
    DTCM (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
_stack_top = ORIGIN(DTCM) + LENGTH(DTCM);

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        . = ALIGN(4);
        *safety.o(.text.am_safety_link_elapsed)  /* the watchdog's clock ticks, not the step: outside the range */
        __control_start = .;
        *law.o(.text .text.*)
        *safety.o(.text .text.*)
        *control.o(.text .text.*)
        __control_end = .;
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _sidata = LOADADDR(.data);
    .data :
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > DTCM AT > FLASH
    .bss (NOLOAD) :
    {
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > DTCM
    end = .;
}
