"""The scalar precision of the generated C: ``double`` (the default) or ``float``.

nacgen's own templates take the precision as placeholders (:func:`template_values`):
``${real}`` is the scalar type, ``${f}`` the suffix of literals and of the ``<math.h>``
functions (``0.0${f}``, ``fabs${f}(x)``), ``${to_double}`` the explicit conversion of a
``printf`` argument; numbers written from Python go through :func:`c_literal`.

CasADi's CodeGenerator cannot do that: its ``casadi_real = "float"`` changes only the
type, and the code keeps double constants (``1.``, ``9.9999490744099995e-01``) and
double calls (``exp``, ``sqrt``, ``fabs``). Under ``-Wdouble-promotion -Werror`` the
first ``1./a`` fails, and the calls would link the double library (on a Cortex-M4F,
soft double). :func:`to_single_precision` rewrites its output:

* an unsuffixed decimal floating constant becomes the float nearest to its double
  value, with an ``f`` suffix (the text is kept when the value is a float already:
  ``1.`` -> ``1.f``; otherwise numpy's shortest round-trip text,
  ``9.9999490744099995e-01`` -> ``0.9999949f``); one beyond ``FLT_MAX`` or a
  nonzero one that underflows to 0 is an error;
* a call of a C99 ``<math.h>`` double function becomes the ``f`` variant
  (``exp(`` -> ``expf(``); other identifiers (``casadi_fabs``) are left alone;
* comments, strings and character constants are left alone; hex floating constants,
  ``L`` constants and the type ``double`` are refused (CasADi writes none for SX).

:func:`double_residue` scans a text with the same tokenizer for anything of double
precision left; generation refuses a float file where it finds something.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from nacgen.design.spec import PRECISIONS
from nacgen.errors import GenerationError

Precision = Literal["double", "float"]
__all__ = ["PRECISIONS", "Precision", "c_literal", "double_residue", "require_single",
           "template_values", "to_single_precision"]
#: The largest finite float.
FLT_MAX = float(np.finfo(np.float32).max)

#: C99 <math.h> functions of double that have a float variant named ``<name>f``.
_MATH_NAMES = """
acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp ilogb
ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma
tgamma ceil floor nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo
copysign nan nextafter nexttoward fdim fmax fmin fma
"""
DOUBLE_MATH = frozenset(_MATH_NAMES.split())

# One alternative per token kind; the scanner walks the text with it.
_TOKEN = re.compile(r"""
    (?P<comment>/\*.*?\*/|//[^\n]*)
  | (?P<string>"(?:\\.|[^"\\\n])*")
  | (?P<char>'(?:\\.|[^'\\\n])+')
  | (?P<hexfloat>\b0[xX](?:[0-9a-fA-F]*\.[0-9a-fA-F]*|[0-9a-fA-F]+)[pP][+-]?\d+[fFlL]?)
  | (?P<hexint>\b0[xX][0-9a-fA-F]+[uUlL]*)
  | (?P<float>(?<![\w.])(?:\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)
               (?P<suffix>[fFlL]?)(?![\w.]))
  | (?P<ident>[A-Za-z_]\w*)
""", re.VERBOSE | re.DOTALL)
_CALL_AFTER = re.compile(r"\s*\(")
_CAST = re.compile(r"\(\s*double\s*\)")


class FloatConversionError(GenerationError):
    """Generated C holds something that cannot be written in single precision."""


@dataclass(frozen=True)
class Residue:
    """One double-precision construct left in a C text."""

    line: int
    kind: str  # "literal", "call", "keyword"
    text: str


def check_precision(precision: str) -> str:
    """``precision`` if it is one of :data:`PRECISIONS`.

    Raises
    ------
    GenerationError
        Another value.
    """
    if precision not in PRECISIONS:
        raise GenerationError(f"precision must be one of {', '.join(PRECISIONS)}, "
                              f"got {precision!r}")
    return precision


def float_literal(text: str) -> str:
    """The float nearest to the double constant ``text``, as a C float constant.

    Raises
    ------
    FloatConversionError
        The value is beyond ``FLT_MAX``, or nonzero and underflows to 0.
    """
    value = float(text)
    if abs(value) > FLT_MAX:
        raise FloatConversionError(f"constant {text} overflows single precision")
    single = np.float32(value)
    if value != 0.0 and single == 0.0:
        raise FloatConversionError(f"constant {text} underflows to zero in single precision")
    if float(single) == value:  # a float already: its text parses to it directly
        return text + "f"
    out = str(single)  # numpy's shortest text that reads back as this float
    if np.float32(out) != single or not re.search(r"[.eE]", out):  # pragma: no cover
        raise FloatConversionError(f"constant {text}: {out} does not round-trip")
    return out + "f"


def c_literal(value: float, precision: str) -> str:
    """A C constant of ``value`` in ``precision``: ``repr`` for double, nearest float + f."""
    text = repr(float(value))
    return text if precision == "double" else float_literal(text)


def template_values(precision: str) -> dict[str, str]:
    """The precision placeholders of nacgen's templates: ``real``, ``f``, ``to_double``."""
    single = check_precision(precision) == "float"
    return {"real": precision, "f": "f" if single else "",
            "to_double": "(double) " if single else ""}


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _is_call(text: str, end: int) -> bool:
    return _CALL_AFTER.match(text, end) is not None


def to_single_precision(c_text: str) -> str:
    """CasADi-generated C (``casadi_real`` = float) rewritten to single precision.

    Raises
    ------
    FloatConversionError
        A constant does not fit a float, or the text holds a hex floating constant,
        a long double constant or the type ``double``.
    """
    out: list[str] = []
    last = 0
    for m in _TOKEN.finditer(c_text):
        kind, token = m.lastgroup, m.group(0)
        where = f"line {_line_of(c_text, m.start())}"
        if kind == "suffix":
            kind = "float"
        if kind == "hexfloat":
            raise FloatConversionError(f"{where}: hex floating constant {token} not handled")
        if kind == "float":
            suffix = m.group("suffix")
            if suffix in ("l", "L"):
                raise FloatConversionError(f"{where}: long double constant {token}")
            if not suffix:
                token = float_literal(token)
        elif kind == "ident":
            if token == "double":
                raise FloatConversionError(f"{where}: the type 'double' appears in the code")
            if token in DOUBLE_MATH and _is_call(c_text, m.end()):
                token += "f"
        out += [c_text[last:m.start()], token]
        last = m.end()
    out.append(c_text[last:])
    return "".join(out)


def double_residue(c_text: str, casts: bool = False) -> list[Residue]:
    """Double-precision constructs in ``c_text`` (outside comments and strings).

    ``casts`` accepts the explicit conversion ``(double)`` (of a ``printf`` argument).
    """
    allowed = {m.start() + m.group(0).index("double") for m in _CAST.finditer(c_text)} \
        if casts else set()
    found = []
    for m in _TOKEN.finditer(c_text):
        kind, token = m.lastgroup, m.group(0)
        line = _line_of(c_text, m.start())
        if kind in ("float", "suffix") and m.group("suffix") not in ("f", "F") \
                or kind == "hexfloat" and token[-1] not in "fF":
            found.append(Residue(line, "literal", token))
        elif kind == "ident" and token == "double" and m.start() not in allowed:
            found.append(Residue(line, "keyword", token))
        elif kind == "ident" and token in DOUBLE_MATH and _is_call(c_text, m.end()):
            found.append(Residue(line, "call", token))
    return found


def require_single(name: str, c_text: str, casts: bool = False) -> None:
    """Refuse a float file ``name`` that holds a double construct.

    Raises
    ------
    FloatConversionError
        :func:`double_residue` finds something; the first is named.
    """
    residue = double_residue(c_text, casts)
    if residue:
        first = residue[0]
        raise FloatConversionError(f"{name} line {first.line}: double {first.kind} "
                                   f"{first.text!r} left in single-precision code")
