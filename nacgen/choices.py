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


def check_kind(kind: str) -> str:
    """``kind`` when it is one of :data:`BACKENDS`.

    Raises
    ------
    NacgenError
        An unknown kind.
    """
    if kind not in BACKENDS:
        raise NacgenError(f"unknown backend {kind!r} ({' or '.join(BACKENDS)})")
    return kind
