"""Cross builds for the Cortex-M targets: objects, images, and the binutils that read them.

Every compile and link goes through :func:`nacgen.native.toolchain.compile_c` (with
``cc = arm-none-eabi-gcc``), so a target build that prints a warning fails like an
error, exactly as the host builds do.

Flags of every target object (:data:`TARGET_FLAGS`): the host's strict set
(:data:`~nacgen.native.toolchain.HARDENED_FLAGS`: C99, ``-Wall -Wextra -pedantic
-Werror -Wshadow -Wdouble-promotion``), ``-O2``, the core's flags
(:data:`~nacgen.target.mcu.MCUS`), one section per function and object (the linker
drops what nothing calls), and ``-ffp-contract=off``: no fused multiply-add, so the
target computes ``a*b + c`` as the host does (GCC contracts in its GNU modes; with
``-std=c99`` it does not, the flag says so explicitly). Objects are compiled with
``-fstack-usage -fcallgraph-info=su`` for :mod:`nacgen.target.stack`.

Images (:func:`link`) use newlib-nano (``--specs=nano.specs``), the start-up and
linker script of ``bsp/`` (``-nostartfiles``), and ``--gc-sections``; the PIL
image adds the semihosting library (``--specs=rdimon.specs``), the firmware image
none (``--specs=nosys.specs``).
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from nacgen.native.toolchain import HARDENED_FLAGS, compile_c, run_checked
from nacgen.target.mcu import CROSS, Mcu

#: Flags of every target object (see the module docstring).
TARGET_FLAGS = (*HARDENED_FLAGS, "-O2", "-ffunction-sections", "-fdata-sections",
                "-ffp-contract=off")
#: The stack analysis outputs beside each object (``.su``, ``.ci``).
ANALYSIS_FLAGS = ("-fstack-usage", "-fcallgraph-info=su")
#: Link flags of both images.
LINK_FLAGS = ("--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections")
#: Stack reserved by the linker script (64 KB), bytes.
STACK_SIZE = 0x10000


def bsp_file(name: str) -> Path:
    """A file of the board support: ``startup.c`` or ``mps2.ld``."""
    return Path(str(resources.files("nacgen.target") / "bsp" / name))


def compile_object(source: Path, obj: Path, mcu: Mcu, includes: Sequence[Path] = (),
                   defines: Sequence[str] = ()) -> Path:
    """Compile ``source`` for ``mcu`` into ``obj`` (with ``.su`` and ``.ci`` beside it)."""
    flags = (*mcu.cflags, *TARGET_FLAGS, *ANALYSIS_FLAGS, *(f"-D{d}" for d in defines),
             *(f"-I{p}" for p in includes), "-c")
    return compile_c([source], obj, flags, f"{CROSS}gcc on {source.name} ({mcu.name})",
                     cc=f"{CROSS}gcc", libs=())


def link(objects: Sequence[Path], elf: Path, mcu: Mcu, semihosting: bool,
         extra: Sequence[str] = ()) -> Path:
    """Link ``objects`` with the start-up code into ``elf`` (and ``elf.map``).

    ``semihosting`` links newlib's semihosting library (the PIL image, run under QEMU);
    without it the image is what a firmware would hold (no I/O library).
    """
    defines = ("NACGEN_SEMIHOSTING",) if semihosting else ()
    startup = compile_object(bsp_file("startup.c"), elf.with_name(f"{elf.stem}_startup.o"),
                             mcu, defines=defines)
    specs = "--specs=rdimon.specs" if semihosting else "--specs=nosys.specs"
    flags = (*mcu.cflags, *LINK_FLAGS, specs, "-T", str(bsp_file("mps2.ld")),
             f"-Wl,--defsym=STACK_SIZE={STACK_SIZE}", f"-Wl,-Map={elf}.map", *extra)
    return compile_c([startup, *objects], elf, flags, f"{CROSS}gcc linking {elf.name}",
                     cc=f"{CROSS}gcc", libs=("-lm",))


def binutil(tool: str, *args: str | Path) -> str:
    """The output of ``arm-none-eabi-<tool> args``."""
    return run_checked([f"{CROSS}{tool}", *map(str, args)], f"{CROSS}{tool}").stdout
