"""The targets: Cortex-M cores, their compiler flags, the QEMU boards that run them, the tools.

Both boards (QEMU's ``mps2-an386`` for the Cortex-M4F, ``mps2-an500`` for the Cortex-M7)
map 4 MB of SSRAM at 0x00000000 (the image, standing in for flash) and 4 MB at
0x20000000 (data and stack): ``bsp/mps2.ld``. The tools come from Debian/Ubuntu's
``gcc-arm-none-eabi`` (compiler and binutils), ``libnewlib-arm-none-eabi`` (the C and
maths library, newlib-nano and the semihosting ``librdimon``) and ``qemu-system-arm``.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from nacgen.choices import one_of
from nacgen.errors import BuildError

#: Prefix of the cross tools.
CROSS = "arm-none-eabi-"
#: The apt packages of every tool of ``nacgen target``.
PACKAGES = "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
#: The tools: name -> the package that installs it.
TOOLS = {f"{CROSS}gcc": "gcc-arm-none-eabi", f"{CROSS}size": "gcc-arm-none-eabi",
         f"{CROSS}nm": "gcc-arm-none-eabi", f"{CROSS}objdump": "gcc-arm-none-eabi",
         "qemu-system-arm": "qemu-system-arm"}
#: The libraries the images link (newlib-nano, its semihosting and maths).
LIBRARIES = ("libc_nano.a", "librdimon.a", "libm.a")


@dataclass(frozen=True)
class Mcu:
    """A target core: its compiler flags and the QEMU board that runs it."""

    name: str
    cflags: tuple[str, ...]
    machine: str
    description: str


MCUS = {
    "cortex-m4f": Mcu("cortex-m4f", ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                                     "-mfpu=fpv4-sp-d16"), "mps2-an386",
                      "Cortex-M4F: FPv4-SP, single-precision FPU (double is soft-float)"),
    "cortex-m7": Mcu("cortex-m7", ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard",
                                   "-mfpu=fpv5-d16"), "mps2-an500",
                     "Cortex-M7: FPv5-D16, double-precision FPU"),
}


def missing_tools() -> list[str]:
    """The tools (and newlib) of ``nacgen target`` that this machine lacks."""
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    gcc = shutil.which(f"{CROSS}gcc")
    if gcc is not None:
        for library in LIBRARIES:
            cmd = [gcc, *MCUS["cortex-m4f"].cflags, f"-print-file-name={library}"]
            found = subprocess.run(cmd, capture_output=True, text=True, check=False).stdout
            if not Path(found.strip()).is_absolute():
                missing.append(f"{library} (newlib)")
    return missing


def require_tools() -> None:
    """Refuse to start without the cross tools, newlib and QEMU.

    Raises
    ------
    BuildError
        One line naming what is missing and the packages that install it.
    """
    missing = missing_tools()
    if missing:
        raise BuildError(f"nacgen target needs {', '.join(missing)}: install them with "
                         f"'apt-get install -y {PACKAGES}'")


def mcu(name: str) -> Mcu:
    """The target core ``name``.

    Raises
    ------
    BuildError
        An unknown name.
    """
    return MCUS[one_of(name, MCUS, "MCU", BuildError)]
