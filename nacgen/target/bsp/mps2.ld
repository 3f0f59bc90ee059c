/* Linker script for QEMU mps2-an386 (Cortex-M4F) and mps2-an500 (Cortex-M7).
 * Both boards map ZBT SSRAM1 (4 MB) at 0x00000000 (code, vector table) and
 * ZBT SSRAM2/3 (4 MB) at 0x20000000 (data, heap, stack).  SSRAM1 stands in for
 * flash: .data is loaded there (LMA) and copied to RAM by the reset handler. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 0x10000;   /* 64 KB */

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH

  .text :
  {
    *(.text .text.*)
    KEEP(*(.init)) KEEP(*(.fini))
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
  } > FLASH

  .rodata : { *(.rodata .rodata.*) } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array*)); PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
  .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))); KEEP(*(.init_array*)); PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
  .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(SORT(.fini_array.*))); KEEP(*(.fini_array*)); PROVIDE_HIDDEN(__fini_array_end = .); } > FLASH

  _sidata = LOADADDR(.data);
  .data : ALIGN(8)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(8);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) : ALIGN(8)
  {
    _sbss = .; __bss_start__ = .;
    *(.bss .bss.*) *(COMMON)
    . = ALIGN(8);
    _ebss = .; __bss_end__ = .;
  } > RAM

  . = ALIGN(8);
  PROVIDE(end = .); PROVIDE(__end__ = .);        /* heap start for _sbrk */

  _estack = ORIGIN(RAM) + LENGTH(RAM);
  _sstack = _estack - STACK_SIZE;                /* lowest stack address */
  ASSERT(_sstack >= _ebss, "stack overlaps .bss")
}
