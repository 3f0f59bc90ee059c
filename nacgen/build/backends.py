"""The two backends of the controller step, behind one call signature.

``backend.step(state, y, ybar, y_c, params) -> (state_next, delta_c, diag)``

* :class:`SymbolicStep` evaluates the CasADi Function;
* :class:`CompiledStep` calls the generated C, compiled by
  :func:`~nacgen.build.compile.compile_library`, through ctypes.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from nacgen.build.compile import compile_library
from nacgen.build.loader import CompiledFunction
from nacgen.codegen.generate import c_sources
from nacgen.errors import BuildError


def _sizes(fn: ca.Function) -> tuple[list[int], list[int]]:
    return ([fn.numel_in(i) for i in range(fn.n_in())],
            [fn.numel_out(i) for i in range(fn.n_out())])


class SymbolicStep:
    """The step evaluated by CasADi's virtual machine."""

    name = "symbolic"

    def __init__(self, function: ca.Function):
        self.function = function

    def step(self, state, y, ybar, y_c, params):
        out = self.function.call([state, y, ybar, y_c, params])
        return np.array(out[0]).ravel(), float(out[1]), np.array(out[2]).ravel()


class CompiledStep:
    """The generated C step called through ctypes, with preallocated buffers."""

    name = "compiled"

    def __init__(self, compiled: CompiledFunction):
        self.compiled = compiled
        self._state, self._y, self._ybar, self._yc, self._params = compiled.inputs
        self._state_next, self._delta, self._diag = compiled.outputs
        self._n_ybar = compiled._sizes_in[2]

    def step(self, state, y, ybar, y_c, params):
        self._state[:] = state
        self._y[0] = y
        self._ybar[:self._n_ybar] = ybar
        self._yc[0] = y_c
        self._params[:] = params
        self.compiled.call()
        return self._state_next.copy(), float(self._delta[0]), self._diag.copy()


def build(design_name: str, generated_dir: str | Path) -> Path:
    """Compile the generated C of a design (cached by content hash); the library's path."""
    sources = [Path(generated_dir) / f for f in c_sources(design_name)]
    for source in sources:
        if not source.is_file():
            raise BuildError(f"{source} not found: run 'nacgen generate' first")
    return compile_library(sources, design_name)


def load_compiled(function: ca.Function, generated_dir: str | Path) -> CompiledStep:
    """Compile the generated C beside ``function`` and load its step."""
    name = function.name()
    library = build(name.removesuffix("_step"), generated_dir)
    sizes_in, sizes_out = _sizes(function)
    return CompiledStep(CompiledFunction(library, name, sizes_in, sizes_out))


def make_backend(kind: str, function: ca.Function, generated_dir: str | Path):
    """``"compiled"`` or ``"symbolic"`` backend of ``function``."""
    if kind == "symbolic":
        return SymbolicStep(function)
    if kind == "compiled":
        return load_compiled(function, generated_dir)
    raise ValueError(f"unknown backend {kind!r} (compiled or symbolic)")
