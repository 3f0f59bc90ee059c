"""Sizes of objects and images (``arm-none-eabi-size -A``) and the double-precision symbols
they hold (``arm-none-eabi-nm``)."""

from __future__ import annotations

import re
from pathlib import Path

from nacgen.codegen.precision import DOUBLE_MATH
from nacgen.target.cross import binutil

#: The reported groups and the sections they sum (``-ffunction-sections`` makes one
#: ``.text.<name>`` per function; the vector table counts as text).
GROUPS = {"text": (".text", ".isr_vector"), "rodata": (".rodata",), "data": (".data",),
          "bss": (".bss", "COMMON")}
#: Names of double-precision routines: the AEABI soft double (``__aeabi_dadd``,
#: ``__aeabi_f2d``), libgcc's (``__adddf3``, ``__extendsfdf2``), fdlibm's double
#: internals (``__ieee754_exp``), the double ``<math.h>`` functions, and the tables
#: of the optimized-routines double functions (``__exp_data``).
DOUBLE_PATTERNS = (
    re.compile(r"^__aeabi_(c?d[a-z0-9]+|[a-z0-9]+2d)$"),
    re.compile(r"^__[a-z]*df[a-z]*[0-9]$"),
    re.compile(r"^__(ieee754|kernel)_[a-z0-9_]*[^f]$"),
    re.compile(r"^(" + "|".join(sorted(DOUBLE_MATH)) + r")$"),
    re.compile(r"^__(exp|log|pow|exp2|log2)_data$"),
)


def parse_sizes(text: str) -> dict[str, int]:
    """``size -A`` output: section name -> bytes (empty sections left out)."""
    sizes: dict[str, int] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit() \
                and int(parts[1]):
            sizes[parts[0]] = sizes.get(parts[0], 0) + int(parts[1])
    return sizes


def footprint(sections: dict[str, int]) -> dict[str, int]:
    """Bytes of text, rodata, data and bss (:data:`GROUPS`) of a section table."""
    total = dict.fromkeys(GROUPS, 0)
    for name, size in sections.items():
        for key, prefixes in GROUPS.items():
            if any(name == p or name.startswith(p + ".") for p in prefixes):
                total[key] += size
    return total


def sizes(*paths: Path) -> dict[str, int]:
    """The summed :func:`footprint` of objects or images."""
    total = dict.fromkeys(GROUPS, 0)
    for path in paths:
        for key, value in footprint(parse_sizes(binutil("size", "-A", path))).items():
            total[key] += value
    return total


def symbol_names(path: Path) -> set[str]:
    """Every symbol name of ``path``, defined or not (``nm``)."""
    return {line.split()[-1] for line in binutil("nm", path).splitlines() if line.strip()}


def double_symbols(names: set[str]) -> list[str]:
    """The double-precision routines among ``names`` (:data:`DOUBLE_PATTERNS`)."""
    return sorted(n for n in names if any(p.match(n) for p in DOUBLE_PATTERNS))


def maths_symbols(names: set[str]) -> list[str]:
    """The ``<math.h>`` functions among ``names``, either precision."""
    return sorted(n for n in names if n in DOUBLE_MATH or n.removesuffix("f") in DOUBLE_MATH)
