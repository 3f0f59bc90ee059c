"""The two backends of the controller step, behind one call signature.

``backend.step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``

* :class:`SymbolicStep` evaluates the CasADi Function;
* :class:`CompiledStep` calls the generated C, compiled by
  :func:`~nacgen.native.library.compile_library`, through ctypes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from nacgen.errors import BuildError, NacgenError
from nacgen.native.arrays import as_input, as_scalar
from nacgen.native.library import build
from nacgen.native.loader import CompiledFunction


def _sizes(fn: ca.Function) -> tuple[list[int], list[int]]:
    return ([fn.numel_in(i) for i in range(fn.n_in())],
            [fn.numel_out(i) for i in range(fn.n_out())])


class SymbolicStep:
    """The step evaluated by CasADi's virtual machine."""

    name = "symbolic"

    def __init__(self, function: ca.Function):
        self.function = function

    def step(self, state, y, ybar, y_c, params):
        """One sample: ``(state_next, delta_c, diag)``."""
        out = self.function.call([state, y, ybar, y_c, params])
        return np.array(out[0]).ravel(), float(out[1]), np.array(out[2]).ravel()


class CompiledStep:
    """The generated C step called through ctypes, with preallocated buffers.

    Two ways to call it:

    * :meth:`step` is pure, like :class:`SymbolicStep`: copies in, copies out;
    * :meth:`advance` keeps the controller state in the C-side buffers (two of
      them, alternating as input and output, so nothing is copied): set it with
      :meth:`reset`, set the parameters with :meth:`set_params`, then call
      ``advance(y, ybar, y_c)`` once per sample, as an embedded caller would.
    """

    name = "compiled"

    def __init__(self, compiled: CompiledFunction):
        self.compiled = compiled
        self._state, self._y, self._ybar, self._yc, self._params = compiled.inputs
        self._state_next, self._delta, self._diag = compiled.outputs
        self._n_ybar = compiled.sizes_in[2]
        # advance(): state alternates between the two buffers, tables prebuilt for both
        inputs, outputs = compiled.inputs, compiled.outputs
        tables = (compiled.pointer_table(inputs, outputs),
                  compiled.pointer_table([outputs[0], *inputs[1:]], [inputs[0], *outputs[1:]]))
        self._calls = tuple((*t, compiled.iw, compiled.w, 0) for t in tables)
        self._fn = compiled.c_function
        self._parity = 0

    def step(self, state, y, ybar, y_c, params):
        """One sample: ``(state_next, delta_c, diag)``; every argument checked first."""
        self._state[:] = as_input("state", state, self._state.shape, contiguous=False)
        self._y[0] = as_scalar("y", y)
        self._ybar[:self._n_ybar] = as_input("ybar", ybar, (self._n_ybar,), contiguous=False)
        self._yc[0] = as_scalar("y_c", y_c)
        self._params[:] = as_input("params", params, self._params.shape, contiguous=False)
        self.compiled.call()
        return self._state_next.copy(), float(self._delta[0]), self._diag.copy()

    def reset(self, state) -> None:
        """Load the controller state for :meth:`advance`."""
        self._state[:] = as_input("state", state, self._state.shape, contiguous=False)
        self._parity = 0

    def set_params(self, params) -> None:
        """Runtime parameters for :meth:`advance`."""
        self._params[:] = as_input("params", params, self._params.shape, contiguous=False)

    @property
    def state(self) -> np.ndarray:
        """A copy of the controller state after the last :meth:`advance`."""
        return (self._state if self._parity == 0 else self._state_next).copy()

    def advance(self, y: float, ybar, y_c: float) -> tuple[float, np.ndarray]:
        """One sample on the state held in C; ``(delta_c, diag)`` (diag valid until next call)."""
        self._y[0] = as_scalar("y", y)
        if self._n_ybar:
            self._ybar[:self._n_ybar] = as_input("ybar", ybar, (self._n_ybar,), contiguous=False)
        self._yc[0] = as_scalar("y_c", y_c)
        if self._fn(*self._calls[self._parity]):
            raise BuildError(f"{self.compiled.name} returned an error code")
        self._parity ^= 1
        return float(self._delta[0]), self._diag


def load_compiled(function: ca.Function, generated_dir: str | Path) -> CompiledStep:
    """Compile the generated C beside ``function`` and load its step."""
    name = function.name()
    library = build(name.removesuffix("_step"), generated_dir)
    sizes_in, sizes_out = _sizes(function)
    return CompiledStep(CompiledFunction(library, name, sizes_in, sizes_out))


def make_backend(kind: Literal["compiled", "symbolic"], function: ca.Function,
                 generated_dir: str | Path):
    """``"compiled"`` or ``"symbolic"`` backend of ``function``.

    Raises
    ------
    NacgenError
        An unknown kind.
    """
    if kind == "symbolic":
        return SymbolicStep(function)
    if kind == "compiled":
        return load_compiled(function, generated_dir)
    raise NacgenError(f"unknown backend {kind!r} (compiled or symbolic)")
