"""The named choices of the design file and the command line (backends, precisions), in a
module of their own: ``nacgen --help`` lists them without importing numpy, CasADi or the
loaders. Each is declared here once; :mod:`nacgen.design.spec` and
:mod:`nacgen.native.backends` use them."""

from __future__ import annotations

from nacgen.errors import NacgenError

#: The kinds of controller backend: the generated C through ctypes, or CasADi's VM.
BACKENDS = ("compiled", "symbolic")
#: Scalar types of the generated C (``[codegen] precision``, ``--precision``); the first is
#: the default.
PRECISIONS = ("double", "float")


def one_of(name: str, table, what: str, error: type[NacgenError] = NacgenError,
           joiner: str = ", ") -> str:
    """``name`` when it is one of ``table`` (names, or a mapping by name).

    Raises
    ------
    NacgenError
        (``error``) An unknown name, with the known ones.
    """
    if name not in table:
        raise error(f"unknown {what} {name!r} ({joiner.join(table)})")
    return name


def check_kind(kind: str) -> str:
    """``kind`` when it is one of :data:`BACKENDS`.

    Raises
    ------
    NacgenError
        An unknown kind.
    """
    return one_of(kind, BACKENDS, "backend", joiner=" or ")
