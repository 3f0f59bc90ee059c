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
from nacgen.codegen.interface import BINDING_FIELDS
from nacgen.controller.status import holds
from nacgen.controller.step import STATUS_INDEX
from nacgen.errors import BuildError
from nacgen.native.arrays import as_input, as_scalar
from nacgen.native.library import build, check_identity, record_fingerprint
from nacgen.native.loader import CompiledFunction

_FLOAT64 = np.dtype(np.float64)


def _load(buffer: np.ndarray, view: memoryview | None, name: str, value) -> None:
    """Copy ``value`` into ``buffer`` (``view``: a memoryview of it when it is float64).

    The hot path: through ``view``, whose assignment takes only a buffer of doubles of
    exactly its shape (a float64 array, strided or not) and refuses anything else before
    it writes; for a float buffer, a float64 array of its shape. Anything else goes
    through :func:`~nacgen.native.arrays.as_input` (its one-line refusals).
    """
    if view is not None:
        try:
            view[:] = value
            return
        except (TypeError, ValueError):
            pass
    elif type(value) is np.ndarray and value.dtype is _FLOAT64 \
            and value.shape == buffer.shape:
        buffer[...] = value
        return
    buffer[...] = as_input(name, value, buffer.shape, contiguous=False)


def _as_float64(a: np.ndarray) -> np.ndarray:
    return a.astype(np.float64)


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


def binding_type(real) -> type[ctypes.Structure]:
    """The ``ctypes.Structure`` of ``NAME_binding`` for the library's ``real``
    (:data:`~nacgen.codegen.interface.BINDING_FIELDS`; the pointers as ``c_void_p``)."""
    return type("Binding", (ctypes.Structure,), {"_fields_": [
        (name, ctypes.c_void_p if kind.endswith("*") else real)
        for name, kind, _ in BINDING_FIELDS]})


class _Bound:
    """One controller's buffers (numpy arrays of the library's reals), the ``NAME_binding``
    that points at them and the pointer to it that ``NAME_bound_step`` is called with."""

    def __init__(self, binding: type[ctypes.Structure], dtype, nx: int, n_ybar: int,
                 n_params: int, n_diag: int):
        self.state, self.state_next = np.zeros(nx, dtype), np.zeros(nx, dtype)
        ybar, self.params = np.zeros(max(n_ybar, 1), dtype), np.zeros(n_params, dtype)
        self.ybar = ybar[:n_ybar]
        self.delta_c, self.diag = np.zeros(1, dtype), np.zeros(n_diag, dtype)
        buffers = {"state": self.state, "ybar": ybar, "params": self.params,
                   "state_next": self.state_next, "delta_c": self.delta_c, "diag": self.diag}
        self.binding = binding(**{k: a.ctypes.data for k, a in buffers.items()})
        self.pointer = ctypes.c_void_p(ctypes.addressof(self.binding))
        #: ``delta_c`` read as a Python float: a ctypes array over the same memory.
        self.delta_value = np.ctypeslib.as_ctypes(self.delta_c)
        # the inputs' memoryviews for :func:`_load` (float64 buffers only)
        double = dtype == _FLOAT64
        self.state_view, self.ybar_view, self.params_view = (
            memoryview(a) if double else None for a in (self.state, self.ybar, self.params))


class CompiledStep:
    """The generated ``NAME_controller_step`` called through ctypes, with preallocated buffers.

    Two ways to call it:

    * :meth:`step` is pure, like :class:`SymbolicStep`: copies in, copies out;
    * :meth:`advance` keeps the controller state in the C-side buffers (only ybar
      is copied in): set it with :meth:`reset` (or
      :meth:`initialise`), set the parameters with :meth:`set_params`, then call
      ``advance(y, ybar, y_c)`` once per sample, as an embedded caller would.

    Each way has its own buffers, bound once to a ``NAME_binding`` of the drivers
    (``NAME_sim.h``): a call passes one pointer to ``NAME_bound_step`` (a ctypes call of
    eight arguments costs several times one of one). A :meth:`step` leaves the state and
    parameters of :meth:`advance` alone.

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
            self._bound_step = getattr(compiled.lib, f"{design_name}_bound_step")
            self._init = getattr(compiled.lib, f"{design_name}_controller_init")
        except AttributeError as exc:
            raise BuildError(f"{compiled.library.name} lacks the controller API ({exc})") from None
        self._bound_step.argtypes = [ctypes.c_void_p]
        self._bound_step.restype = self._init.restype = ctypes.c_int
        self._init.argtypes = [real, real_p]
        binding = binding_type(real)
        self._pure, self._held = (_Bound(binding, dtype, nx, n_ybar, n_params,
                                         compiled.outputs[2].size) for _ in range(2))
        # float64 copies of the outputs (a float library's floats converted)
        self._out = np.ndarray.copy if dtype == _FLOAT64 else _as_float64

    def _run(self, bound: _Bound, y, y_c) -> None:
        """``NAME_bound_step`` on ``bound`` at ``y``, ``y_c`` (a Python float is taken as it is,
        anything else through :func:`~nacgen.native.arrays.as_scalar`)."""
        b = bound.binding
        b.y = y if type(y) is float else as_scalar("y", y)
        b.y_c = y_c if type(y_c) is float else as_scalar("y_c", y_c)
        if self._bound_step(bound.pointer) != 0:
            raise BuildError(f"{self.compiled.name} returned an error code")

    def step(self, state, y, ybar, y_c, params):
        """One sample: ``(state_next, delta_c, diag)``; every argument checked first."""
        pure = self._pure
        _load(pure.state, pure.state_view, "state", state)
        if self._n_ybar:
            _load(pure.ybar, pure.ybar_view, "ybar", ybar)
        else:
            as_input("ybar", ybar, (0,), contiguous=False)
        _load(pure.params, pure.params_view, "params", params)
        self._run(pure, y, y_c)
        out = self._out
        return out(pure.state), pure.delta_value[0], out(pure.diag)

    def reset(self, state) -> None:
        """Load the controller state for :meth:`advance`."""
        _load(self._held.state, self._held.state_view, "state", state)

    def initialise(self, y: float) -> np.ndarray:
        """``NAME_controller_init``: the state at rest at output y, loaded for :meth:`advance`."""
        state = self._held.state
        if self._init(as_scalar("y", y), state.ctypes.data_as(self.compiled.real_p)) != 0:
            raise BuildError(f"{self.compiled.name}: the initialisation returned an error code")
        return state.astype(np.float64)

    def set_params(self, params) -> None:
        """Runtime parameters for :meth:`advance`."""
        _load(self._held.params, self._held.params_view, "params", params)

    @property
    def state(self) -> np.ndarray:
        """A copy of the controller state after the last :meth:`advance` (float64)."""
        return self._held.state.astype(np.float64)

    def advance(self, y: float, ybar, y_c: float) -> tuple[float, np.ndarray]:
        """One sample on the state held in C; ``(delta_c, diag)`` (diag valid until next call)."""
        held = self._held
        if self._n_ybar:
            _load(held.ybar, held.ybar_view, "ybar", ybar)
        self._run(held, y, y_c)
        return held.delta_value[0], held.diag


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
