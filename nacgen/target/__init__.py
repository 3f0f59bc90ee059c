"""The controller on a Cortex-M target: ``nacgen target``.

* :mod:`nacgen.target.mcu` - the cores (Cortex-M4F, Cortex-M7), their flags, QEMU boards
  and the tools they need;
* :mod:`nacgen.target.cross` - cross compile and link (through the one compile routine,
  :func:`nacgen.native.toolchain.compile_c`), the binutils;
* :mod:`nacgen.target.size` - section sizes, maths and double-precision symbols;
* :mod:`nacgen.target.stack` - worst-case stack over the whole call graph;
* :mod:`nacgen.target.pil` - processor in the loop: recording, replay program, QEMU
  output, comparison with the host, instructions per step;
* :mod:`nacgen.target.report` - all of it for one design, core and precision.

``bsp/`` holds the start-up code and linker script of the images, ``templates/`` the
replay program, the firmware-like main and the portable exp of the bit-exact mode.
"""
