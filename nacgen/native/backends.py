"""The two backends of the controller step, behind one call signature.

``backend.step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``

* :class:`SymbolicStep` evaluates the CasADi Function;
* :class:`CompiledStep` calls the generated C, compiled by
  :func:`~nacgen.native.library.compile_library`, through ctypes; a float
  generation through float32 buffers (the float64 inputs are rounded to float at
  the call, as a float target sees its measurements; the outputs come back as
  float64 arrays of the float values).
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from nacgen.choices import BACKENDS as BACKENDS  # noqa: F401  (re-exported)
from nacgen.choices import check_kind
from nacgen.controller.status import holds
from nacgen.controller.step import STATUS_INDEX
from nacgen.errors import BuildError
from nacgen.native.arrays import as_input, as_scalar
from nacgen.native.library import build, check_identity, record_fingerprint
from nacgen.native.loader import CompiledFunction

_FLOAT64 = np.dtype(np.float64)


def _scalar(name: str, value) -> float:
    """``value`` if it is a Python float (the common case, no further check), else
    :func:`~nacgen.native.arrays.as_scalar`."""
    return value if type(value) is float else as_scalar(name, value)


def _load(buffer: np.ndarray, name: str, value) -> None:
    """Copy ``value`` into ``buffer``: a float64 array of the buffer's shape at once (the
    cheap guard of the hot path), anything else through
    :func:`~nacgen.native.arrays.as_input` (its one-line refusals)."""
    if not (type(value) is np.ndarray and value.dtype is _FLOAT64
            and value.shape == buffer.shape):
        value = as_input(name, value, buffer.shape, contiguous=False)
    buffer[...] = value


def _sizes(fn: ca.Function) -> tuple[list[int], list[int]]:
    return ([fn.numel_in(i) for i in range(fn.n_in())],
            [fn.numel_out(i) for i in range(fn.n_out())])


class SymbolicStep:
    """The step evaluated by CasADi's virtual machine, holding a rejected state bit for bit
    (as the generated ``NAME_controller_step`` does)."""

    name = "symbolic"

    def __init__(self, function: ca.Function):
        self.function = function

    def step(self, state, y, ybar, y_c, params):
        """One sample: ``(state_next, delta_c, diag)``.

        Raises
        ------
        NacgenError
            An argument of another shape, or not a number a double can hold.
        """
        fn = self.function
        state, ybar, params = (as_input(name, value, (fn.numel_in(i),), contiguous=False)
                               for name, value, i in (("state", state, 0), ("ybar", ybar, 2),
                                                      ("params", params, 4)))
        out = fn.call([state, as_scalar("y", y), ybar, as_scalar("y_c", y_c), params])
        diag = np.array(out[2]).ravel()
        state_next = (np.array(state, dtype=float).ravel().copy() if holds(diag[STATUS_INDEX])
                      else np.array(out[0]).ravel())
        return state_next, float(out[1]), diag


class CompiledStep:
    """The generated ``NAME_controller_step`` called through ctypes, with preallocated buffers.

    Two ways to call it:

    * :meth:`step` is pure, like :class:`SymbolicStep`: copies in, copies out;
    * :meth:`advance` keeps the controller state in the C-side buffers (two of
      them, alternating as input and output, so nothing is copied): set it with
      :meth:`reset` (or :meth:`initialise`), set the parameters with
      :meth:`set_params`, then call ``advance(y, ybar, y_c)`` once per sample, as
      an embedded caller would.

    A float library (``compiled.precision``) is called with float32 buffers; the
    backend's name is then ``compiled-float``.
    """

    def __init__(self, compiled: CompiledFunction, design_name: str):
        self.compiled = compiled
        self.name = "compiled" if compiled.precision == "double" else \
            f"compiled-{compiled.precision}"
        real, real_p, dtype = compiled.real, compiled.real_p, compiled.dtype
        nx, _, n_ybar, _, n_params = compiled.sizes_in
        self._n_ybar = n_ybar
        try:
            # the step without argtypes: called with arguments bound once (below)
            self._fn = compiled.lib[f"{design_name}_controller_step"]
            self._init = getattr(compiled.lib, f"{design_name}_controller_init")
        except AttributeError as exc:
            raise BuildError(f"{compiled.library.name} lacks the controller API ({exc})") from None
        self._fn.restype = self._init.restype = ctypes.c_int
        self._init.argtypes = [real, real_p]
        self._states = (np.zeros(nx, dtype), np.zeros(nx, dtype))
        self._ybar, self._params = np.zeros(max(n_ybar, 1), dtype), np.zeros(n_params, dtype)
        self._delta = np.zeros(1, dtype)
        self._diag = np.zeros(compiled.outputs[2].size, dtype)
        self._ybar_in = self._ybar[:n_ybar]
        self._state_p = self._states[0].ctypes.data_as(real_p)
        # The hot path: the arguments bound once (the buffers' addresses, two scalars set
        # in place, of the library's real type), the two parities prebuilt.
        self._y, self._y_c = real(0.0), real(0.0)
        addr = [ctypes.c_void_p(a.ctypes.data) for a in (*self._states, self._ybar,
                                                         self._params, self._delta, self._diag)]
        self._argv = tuple((addr[s], self._y, addr[2], self._y_c, addr[3], addr[t], addr[4],
                            addr[5]) for s, t in ((0, 1), (1, 0)))
        self._parity = 0

    def _call(self, y, y_c) -> None:
        self._y.value = _scalar("y", y)
        self._y_c.value = _scalar("y_c", y_c)
        if self._fn(*self._argv[self._parity]) != 0:
            raise BuildError(f"{self.compiled.name} returned an error code")

    def step(self, state, y, ybar, y_c, params):
        """One sample: ``(state_next, delta_c, diag)``; every argument checked first."""
        _load(self._states[0], "state", state)
        if self._n_ybar:
            _load(self._ybar_in, "ybar", ybar)
        else:
            as_input("ybar", ybar, (0,), contiguous=False)
        _load(self._params, "params", params)
        self._parity = 0
        self._call(y, y_c)
        return (self._states[1].astype(np.float64), float(self._delta[0]),
                self._diag.astype(np.float64))

    def reset(self, state) -> None:
        """Load the controller state for :meth:`advance`."""
        _load(self._states[0], "state", state)
        self._parity = 0

    def initialise(self, y: float) -> np.ndarray:
        """``NAME_controller_init``: the state at rest at output y, loaded for :meth:`advance`."""
        self._parity = 0
        if self._init(as_scalar("y", y), self._state_p) != 0:
            raise BuildError(f"{self.compiled.name}: the initialisation returned an error code")
        return self._states[0].astype(np.float64)

    def set_params(self, params) -> None:
        """Runtime parameters for :meth:`advance`."""
        _load(self._params, "params", params)

    @property
    def state(self) -> np.ndarray:
        """A copy of the controller state after the last :meth:`advance` (float64)."""
        return self._states[self._parity].astype(np.float64)

    def advance(self, y: float, ybar, y_c: float) -> tuple[float, np.ndarray]:
        """One sample on the state held in C; ``(delta_c, diag)`` (diag valid until next call)."""
        if self._n_ybar:
            _load(self._ybar_in, "ybar", ybar)
        self._call(y, y_c)
        self._parity ^= 1
        return float(self._delta[0]), self._diag


def load_step(function: ca.Function, library: str | Path, precision: str = "double",
              fingerprint: str | None = None) -> CompiledStep:
    """The step of ``function`` in a compiled ``library`` of the generated C (``precision``).

    With ``fingerprint`` (of the design record), the library's compiled-in identity is
    checked after loading (:func:`~nacgen.native.library.check_identity`).
    """
    name = function.name()
    design = name.removesuffix("_step")
    sizes_in, sizes_out = _sizes(function)
    compiled = CompiledFunction(library, name, sizes_in, sizes_out, precision)
    if fingerprint is not None:
        check_identity(compiled.lib, Path(library), design, fingerprint)
    return CompiledStep(compiled, design)


def load_compiled(function: ca.Function, generated_dir: str | Path,
                  precision: str = "double") -> CompiledStep:
    """Compile the generated C (of ``precision``) beside ``function`` and load its step."""
    design = function.name().removesuffix("_step")
    return load_step(function, build(design, generated_dir), precision,
                     record_fingerprint(generated_dir))


def make_backend(kind: Literal["compiled", "symbolic"], function: ca.Function,
                 generated_dir: str | Path, precision: str = "double"):
    """``"compiled"`` (of the generated C's ``precision``) or ``"symbolic"`` backend.

    Raises
    ------
    NacgenError
        An unknown kind.
    """
    if check_kind(kind) == "symbolic":
        return SymbolicStep(function)
    return load_compiled(function, generated_dir, precision)
