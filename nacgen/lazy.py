"""Public names of a package imported from their modules on first use (PEP 562), so that
importing one light module of a package (``nacgen.design.spec``, ``nacgen.native.kinds``,
``nacgen.montecarlo.model``) does not import the heavy others."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def exports(package: str, names: dict[str, str]) -> Callable[[str], object]:
    """The ``__getattr__`` of ``package``: ``names`` maps each public name to its module."""

    def __getattr__(name: str):
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{names[name]}"), name)

    return __getattr__
