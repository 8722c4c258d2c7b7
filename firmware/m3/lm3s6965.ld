/*
 * The emulated Cortex-M3: QEMU's -M lm3s6965evb (TI Stellaris LM3S6965): 256 KB of flash at
 * 0x00000000, 64 KB of SRAM at 0x20000000 (LM3S6965 data sheet, "Memory Map"; QEMU's
 * hw/arm/stellaris.c). The vector table at the start of flash; .data loaded in flash and
 * copied to SRAM by the reset handler; .bss zeroed there; the stack at the top of SRAM.
 * No heap: nothing defines `end` or `_sbrk`, so a libc allocation could not even link.
 */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}

_estack = ORIGIN(SRAM) + LENGTH(SRAM);
_stack_bytes = 3K; /* checked below: .bss + .data leave at least this much (a sample needs
                      * at most 2 KB: tests/firmware/test_build.py; 3 KB since FEEDFORWARD's
                      * designs grew the four firmware objects of the bench and the replay) */

ENTRY(ixi_reset)

SECTIONS
{
    .text :
    {
        KEEP(*(.isr_vector))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > SRAM AT > FLASH

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > SRAM

    ASSERT(_ebss + _stack_bytes <= _estack, "no room for the stack")

    /DISCARD/ : { *(.ARM.attributes) *(.comment) *(.note*) }
}
