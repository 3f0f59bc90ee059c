"""Exceptions raised by nacgen.

Every error that a user can cause (a bad design file, a design that fails a
check, a compiler failure, a stale library) is a :class:`NacgenError` whose
message is one line; the CLI prints it without a traceback.
"""

from __future__ import annotations

import difflib


def closest(name: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known``, or empty: for one-line errors."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def refuse_unknown_keys(table, known, where: str) -> None:
    """Raise :class:`DesignFileError` when ``table`` is not a table, or naming the first of
    its keys (sorted) that is not ``known``, with the closest known one and the list."""
    if not isinstance(table, dict):
        raise DesignFileError(f"{where}: expected a table")
    known = list(known)
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise DesignFileError(f"{where}: unknown key {unknown[0]!r}"
                              f"{closest(unknown[0], known)}; known: {', '.join(known)}")


class NacgenError(Exception):
    """Base class of all errors a user can cause."""


class DesignFileError(NacgenError):
    """The design file is unreadable, malformed, or has unknown/missing/invalid keys."""


class DesignCheckError(NacgenError):
    """The design violates a check of the method (Hurwitz, P > 0, relative degree...)."""


class BuildError(NacgenError):
    """Building, running or loading native code failed.

    Attributes
    ----------
    output : str
        The whole output of the failing program (empty when there was none).
    """

    def __init__(self, message: str, output: str = ""):
        super().__init__(message)
        self.output = output


class CompileError(BuildError):
    """The C compiler failed or was not silent; ``output`` holds what it printed."""


class GenerationError(NacgenError):
    """Writing or checking the generated files failed."""


class NacgenWarning(UserWarning):
    """Something the user should know about a design that does not stop the command."""


class NacgenDeprecationWarning(DeprecationWarning):
    """A name of an older nacgen that still works (removed in the release named)."""
