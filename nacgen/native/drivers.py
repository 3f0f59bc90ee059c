"""ctypes wrappers of the generated C drivers (``NAME_sim.h``): whole runs, step loops, batches.

Every array is checked against the layouts before its pointer reaches the C
(:mod:`nacgen.native.arrays`); the run settings are a ``ctypes.Structure``
built from the same field list as the C struct
(:data:`nacgen.codegen.interface.RUN_SETTINGS_FIELDS`), and a non-zero return
code is reported with its meaning (:data:`~nacgen.codegen.interface.DRIVER_ERRORS`).

The arrays handed in and out are float64 in both precisions: a float library's
drivers get float32 copies of the inputs, and their float outputs come back as
float64 arrays.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacgen import limits
from nacgen.codegen.interface import (
    NORMS,
    RUN_SETTINGS_FIELDS,
    SETTINGS_NEUTRAL,
    driver_error_message,
)
from nacgen.errors import BuildError, NacgenError
from nacgen.native.arrays import as_count, as_input, as_output, as_rows, as_scalar
from nacgen.native.loader import REAL_CTYPES, CompiledFunction

_ll = ctypes.c_longlong


def _settings_fields(precision: str) -> list[tuple[str, type]]:
    types = {"real": REAL_CTYPES[precision], "long long": ctypes.c_longlong}
    return [(name, types[ctype]) for name, ctype, _ in RUN_SETTINGS_FIELDS]


class _Settings(ctypes.Structure):
    """Keyword construction with defaults: every field that has a neutral value
    (:data:`~nacgen.codegen.interface.SETTINGS_NEUTRAL`: ``input_gain`` 1, the
    disturbance, the delay fraction and the unmodelled actuator 0, none)."""

    _DEFAULTS = SETTINGS_NEUTRAL

    def __init__(self, **values):
        known = [name for name, _ in self._fields_]
        unknown = sorted(set(values) - set(known))
        missing = [n for n in known if n not in values and n not in self._DEFAULTS]
        if unknown or missing:
            raise NacgenError(f"{type(self).__name__}: unknown {unknown}, missing {missing}")
        super().__init__(**{**self._DEFAULTS, **values})


class RunSettings(_Settings):
    """``NAME_run_settings`` of the generated header: one closed-loop run's settings."""

    _fields_ = _settings_fields("double")


class FloatRunSettings(_Settings):
    """``NAME_run_settings`` of a float generation (its real fields are floats)."""

    _fields_ = _settings_fields("float")


#: The run-settings struct of each precision.
SETTINGS_TYPES = {"double": RunSettings, "float": FloatRunSettings}


_NORM_COLUMN = {name: i for i, (name, _) in enumerate(NORMS)}


@dataclass(frozen=True)
class SimResult:
    """Outputs of ``NAME_sim`` for n runs of m steps (row = run)."""

    y: np.ndarray  # (n, m)
    delta_c: np.ndarray  # (n, m)
    delta_applied: np.ndarray  # (n, m)
    diag: np.ndarray  # (n, m, NDIAG)
    norms: np.ndarray  # (n, m, NNORMS)
    state: np.ndarray  # (n, NX), the final controller states

    def norm(self, name: str) -> np.ndarray:
        """One column of the per-step norms by name: ``W_NORM``, ``W_MAX_ABS``, ``V_NORM``,
        ``V_MAX_ABS`` (:data:`nacgen.codegen.interface.NORMS`), shape (n, m)."""
        return self.norms[:, :, _NORM_COLUMN[name]]


class CompiledDrivers:
    """The drivers of one design's library, after the step itself was checked by the loader.

    Parameters
    ----------
    step : CompiledFunction
        The loaded step; its library holds the drivers too.
    design_name : str
        Prefix of the driver symbols.
    n_plant : int
        Plant order (the plant state of every run).
    n_plant_params : int
        Number of the plant's physical parameters.
    """

    def __init__(self, step: CompiledFunction, design_name: str, n_plant: int,
                 n_plant_params: int):
        lib = step.lib
        self.library: Path = step.library
        self.dtype, self._real_p = step.dtype, step.real_p
        #: The ``ctypes.Structure`` of this library's ``NAME_run_settings``.
        self.settings_type = SETTINGS_TYPES[step.precision]
        real_p, real = step.real_p, step.real
        self.nx, _, self.n_ybar, _, self.np_ = step.sizes_in
        self.n_diag = step.outputs[2].size
        self.n_plant = n_plant
        self.n_plant_params = n_plant_params
        try:
            self._sim = getattr(lib, f"{design_name}_sim")
            self._loop = getattr(lib, f"{design_name}_step_loop")
            self._batch = getattr(lib, f"{design_name}_step_batch")
        except AttributeError as exc:
            raise BuildError(f"{self.library.name} lacks the drivers ({exc})") from None
        self._sim.argtypes = ([_ll, _ll] + [real_p] * 6 + [ctypes.POINTER(self.settings_type)]
                              + [real_p] * 6)
        self._loop.argtypes = [_ll, real_p, real, real_p, real, real_p, real_p]
        self._batch.argtypes = [_ll] + [real_p] * 8
        for fn in (self._sim, self._loop, self._batch):
            fn.restype = ctypes.c_int

    def _ptr(self, a: np.ndarray | None):
        """A pointer to ``a``, an array of the library's reals (:meth:`_real`), or NULL."""
        return None if a is None else a.ctypes.data_as(self._real_p)

    def _real(self, a: np.ndarray | None) -> np.ndarray | None:
        """``a`` (a checked float64 array) in the library's precision."""
        if a is None:
            return None
        with np.errstate(over="ignore"):  # beyond float's range: inf, as a float target sees it
            return np.ascontiguousarray(a, dtype=self.dtype)

    def _zeros(self, *shape: int) -> np.ndarray:
        return np.zeros(shape, self.dtype)

    @staticmethod
    def _check(code: int, what: str) -> None:
        if code != 0:
            raise BuildError(f"{what} returned error code {code} ({driver_error_message(code)})")

    def sim(self, plant_x0, plant_params, state0, params, y_c, settings: list[RunSettings],
            noise=None) -> SimResult:
        """n independent closed-loop runs of ``y_c.shape[1]`` steps; arrays per run in rows.

        Parameters
        ----------
        plant_x0, plant_params, state0, params : array (n, NX_PLANT), (n, NP_PLANT), (n, NX),
            (n, NP)
        y_c : array (n, m)
            The command of every run at every sample.
        settings : list of RunSettings
            One per run (:attr:`settings_type`: ``FloatRunSettings`` for a float library).
        noise : array (n, m, 1 + NYBAR), optional
            Measurement noise added to y and ybar.

        Raises
        ------
        NacgenError
            An array of the wrong shape, dtype or layout, or a settings list of
            the wrong length.
        BuildError
            The driver returns an error (its meaning in the message).
        """
        shape = np.shape(y_c) if y_c is not None else ()
        if len(shape) == 2:  # the sizes first: the histories are allocated from them
            runs, steps = (as_count("runs", shape[0], limits.MAX_CALL_SAMPLES),
                           as_count("steps", shape[1], limits.MAX_RUN_STEPS))
            if runs * steps > limits.MAX_CALL_SAMPLES:
                raise NacgenError(f"y_c: {runs} runs of {steps} steps are more than "
                                  f"{limits.MAX_CALL_SAMPLES:,} samples a call of the closed "
                                  "loop (their histories are held in memory): fewer a call")
        y_c = as_rows("y_c", y_c)
        n_runs, n_steps = (as_count("runs", y_c.shape[0], limits.MAX_CALL_SAMPLES),
                           as_count("steps", y_c.shape[1], limits.MAX_RUN_STEPS))
        plant_x0 = as_input("plant_x0", plant_x0, (n_runs, self.n_plant))
        plant_params = as_input("plant_params", plant_params, (n_runs, self.n_plant_params))
        if self.n_plant_params == 0:
            plant_params = np.zeros((n_runs, 1))  # a valid pointer for the C
        state0 = as_input("state0", state0, (n_runs, self.nx))
        params = as_input("params", params, (n_runs, self.np_))
        if noise is not None:
            noise = as_input("noise", noise, (n_runs, n_steps, 1 + self.n_ybar))
        kind = self.settings_type
        if not isinstance(settings, (list, tuple)) or len(settings) != n_runs \
                or not all(isinstance(s, kind) for s in settings):
            raise NacgenError(f"settings: expected a list of {n_runs} {kind.__name__}")
        table = (kind * n_runs)(*settings)
        inputs = [self._real(a) for a in (plant_x0, plant_params, state0, params, y_c, noise)]
        outputs = [self._zeros(n_runs, n_steps), self._zeros(n_runs, n_steps),
                   self._zeros(n_runs, n_steps), self._zeros(n_runs, n_steps, self.n_diag),
                   self._zeros(n_runs, n_steps, len(NORMS)), self._zeros(n_runs, self.nx)]
        code = self._sim(n_runs, n_steps, *map(self._ptr, inputs), table,
                         *map(self._ptr, outputs))
        self._check(code, "closed-loop driver")
        return SimResult(*(a.astype(np.float64, copy=False) for a in outputs))

    def step_loop(self, n_steps: int, state, y: float, ybar, y_c: float, params):
        """``n_steps`` controller steps in C with fixed inputs; the final state and delta_c.

        At most :data:`nacgen.limits.MAX_LOOP_STEPS`, run in C calls of
        :data:`~nacgen.limits.LOOP_CHUNK` steps, so that a Ctrl-C stops it.
        """
        n_steps = as_count("n_steps", n_steps, limits.MAX_LOOP_STEPS)
        state = np.array(as_input("state", state, (self.nx,)), dtype=self.dtype)
        ybar = as_input("ybar", ybar, (self.n_ybar,))
        ybar = self._real(ybar if self.n_ybar else np.zeros(1))
        params = self._real(as_input("params", params, (self.np_,)))
        y, y_c = as_scalar("y", y), as_scalar("y_c", y_c)
        delta = self._zeros(1)
        for start in range(0, n_steps, limits.LOOP_CHUNK):
            count = min(limits.LOOP_CHUNK, n_steps - start)
            self._check(self._loop(count, self._ptr(state), y, self._ptr(ybar), y_c,
                                   self._ptr(params), self._ptr(delta)), "step loop")
        return state.astype(np.float64, copy=False), float(delta[0])

    def step_batch(self, state, y, ybar, y_c, params, out=None):
        """One step of n controllers: arrays with one row per controller.

        ``out`` may pass ``(state_next, delta_c, diag)`` arrays of shapes
        (n, NX), (n,), (n, NDIAG) to be filled (a campaign reuses them instead of
        allocating about 1.3 kB per controller and call); they are returned.
        """
        state = as_rows("state", state, self.nx)
        n = as_count("controllers", state.shape[0], limits.MAX_BATCH)
        y, y_c = as_input("y", y, (n,)), as_input("y_c", y_c, (n,))
        ybar = as_input("ybar", ybar, (n, self.n_ybar))
        ybar = ybar if self.n_ybar else np.zeros((n, 1))
        params = as_input("params", params, (n, self.np_))
        if out is None:
            out = (np.zeros((n, self.nx)), np.zeros(n), np.zeros((n, self.n_diag)))
        if not isinstance(out, (list, tuple)) or len(out) != 3:
            raise NacgenError("out: expected (state_next, delta_c, diag)")
        out = tuple(as_output(name, o, shape) for name, o, shape in zip(
            ("state_next", "delta_c", "diag"), out, ((n, self.nx), (n,), (n, self.n_diag)),
            strict=True))
        inputs = [self._real(a) for a in (state, y, ybar, y_c, params)]
        work = out if self.dtype == np.float64 else tuple(self._zeros(*o.shape) for o in out)
        self._check(self._batch(n, *map(self._ptr, inputs), *map(self._ptr, work)),
                    "step batch")
        for target, result in zip(out, work, strict=True):
            if target is not result:
                target[...] = result
        return out
