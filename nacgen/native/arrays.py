"""Checks of every array handed to C: shape, dtype, contiguity, writability; no None.

A pointer that ctypes passes to the generated C must point at a C-contiguous
``float64`` buffer of exactly the size the C reads or writes; anything else is
refused with a :class:`~nacgen.errors.NacgenError` naming the argument, the
expected and the actual shape. Nothing is broadcast or converted silently: a
``float32`` or integer array is refused, a Python list or number is converted
(it has no dtype of its own).
"""

from __future__ import annotations

import numbers

import numpy as np

from nacgen.errors import NacgenError


def _shape_text(shape: tuple[int, ...]) -> str:
    dims = ["n" if n < 0 else str(n) for n in shape]
    return "(" + ", ".join(dims) + ("," if len(shape) == 1 else "") + ")"


def as_input(name: str, value, shape: tuple[int, ...], contiguous: bool = True) -> np.ndarray:
    """``value`` as a float64 array of exactly ``shape``: C-contiguous when C reads it in place.

    ``contiguous=False`` accepts a strided view where the caller copies the
    values into its own buffer before the C call.

    Raises
    ------
    NacgenError
        ``value`` is None, not numeric, of another dtype, shape or layout.
    """
    if value is None:
        raise NacgenError(f"{name}: expected an array of shape {_shape_text(shape)}, got None")
    if isinstance(value, np.ndarray):
        if value.dtype != np.float64:
            raise NacgenError(f"{name}: expected float64, got {value.dtype} "
                              f"(shape {_shape_text(value.shape)})")
        if contiguous and not value.flags.c_contiguous:
            raise NacgenError(f"{name}: expected a C-contiguous array, got a strided view "
                              f"(use numpy.ascontiguousarray)")
        arr = value
    else:
        try:
            arr = np.asarray(value, dtype=np.float64)
        except OverflowError:
            raise NacgenError(f"{name}: a number beyond the range of a double (about "
                              "1.8e308)") from None
        except (TypeError, ValueError):
            raise NacgenError(f"{name}: expected numbers of shape {_shape_text(shape)}, "
                              f"got {type(value).__name__}") from None
        arr = np.ascontiguousarray(arr)
    if arr.shape != tuple(shape):
        raise NacgenError(f"{name}: expected shape {_shape_text(shape)}, got "
                          f"{_shape_text(arr.shape)}")
    return arr


def as_rows(name: str, value, columns: int | None = None) -> np.ndarray:
    """``value`` as a C-contiguous float64 matrix (rows: runs or controllers).

    Raises
    ------
    NacgenError
        Not a 2-D array (of ``columns`` columns when given), or not float64/contiguous.
    """
    ndim = np.ndim(value) if value is not None else 0
    shape = tuple(np.shape(value)) if ndim == 2 else (-1, columns if columns else -1)
    if columns is not None and ndim == 2:
        shape = (shape[0], columns)
    return as_input(name, value, shape)


def as_output(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` checked as an output buffer: float64, C-contiguous, writable, ``shape``.

    Raises
    ------
    NacgenError
        It is not a numpy array of that kind.
    """
    if not isinstance(value, np.ndarray):
        raise NacgenError(f"{name}: expected a float64 numpy array of shape "
                          f"{_shape_text(shape)}, got {type(value).__name__}")
    arr = as_input(name, value, shape)
    if not arr.flags.writeable:
        raise NacgenError(f"{name}: the array is read-only")
    return arr


def as_scalar(name: str, value) -> float:
    """``value`` as a float (a real number; not None, not an array, not a bool).

    Raises
    ------
    NacgenError
        It is not a real number.
    """
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise NacgenError(f"{name}: expected a number, got {type(value).__name__}")
    try:
        return float(value)
    except OverflowError:  # an int of more than 308 digits
        raise NacgenError(f"{name}: {str(value)[:12]}... is beyond the range of a double "
                          "(about 1.8e308)") from None


def as_count(name: str, value, limit: int) -> int:
    """``value`` as an int in ``1..limit``.

    Raises
    ------
    NacgenError
        It is not an integer in range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or not 1 <= value <= limit:
        raise NacgenError(f"{name}: expected an integer in 1..{limit}, got {value!r}")
    return int(value)
