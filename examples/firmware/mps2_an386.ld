/* Memory map of the Arm MPS2 board with the AN386 image (Cortex-M4F), as qemu-system-arm -M mps2-an386 models
 * it: code in ZBT SSRAM1 at 0 (the vector table at 0: VTOR resets to 0), data in ZBT SSRAM2/3 at 0x20000000.
 * .data is loaded into the code memory and copied to RAM by Reset_Handler (startup.c), which also zeroes .bss. */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* the main stack at the top of RAM: the step needs well under 1 KiB (make m4 prints its frames) */
__stack_top__ = ORIGIN(RAM) + LENGTH(RAM);
__stack_size__ = 0x4000;

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))               /* first: the initial stack pointer and the reset vector */
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
    } > CODE

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > CODE

    .data : ALIGN(4)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM AT > CODE
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        __bss_start__ = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM

    /* the C library's sbrk (unused by the firmware) grows from here; the linker checks the stack fits */
    end = .;
    ASSERT(end + __stack_size__ <= __stack_top__, "RAM: no room for the stack")
}
