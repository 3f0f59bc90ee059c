"""ctypes wrappers of the generated C drivers (``NAME_sim.h``): whole runs, step loops, batches.

Every array is checked against the layouts before its pointer reaches the C
(:mod:`nacgen.native.arrays`); the run settings are a ``ctypes.Structure``
built from the same field list as the C struct
(:data:`nacgen.codegen.interface.RUN_SETTINGS_FIELDS`), and a non-zero return
code is reported with its meaning (:data:`~nacgen.codegen.interface.DRIVER_ERRORS`).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacgen.codegen.interface import NORMS, RUN_SETTINGS_FIELDS, driver_error_message
from nacgen.errors import BuildError, NacgenError
from nacgen.native.arrays import as_count, as_input, as_output, as_rows, as_scalar
from nacgen.native.loader import CompiledFunction

_real_p = ctypes.POINTER(ctypes.c_double)
_ll = ctypes.c_longlong
_CTYPES = {"double": ctypes.c_double, "long long": ctypes.c_longlong}
#: Largest count of runs, steps or controllers in one call.
MAX_COUNT = 2 ** 40


class RunSettings(ctypes.Structure):
    """``NAME_run_settings`` of the generated header: one closed-loop run's settings.

    Keyword arguments only; ``input_gain`` defaults to 1, the delay fraction and the
    unmodelled actuator to 0 (none).
    """

    _fields_ = [(name, _CTYPES[ctype]) for name, ctype, _ in RUN_SETTINGS_FIELDS]
    _DEFAULTS = {"input_gain": 1.0, "delay_fraction": 0.0, "actuator_bandwidth": 0.0,
                 "actuator_damping": 0.0, "input_disturbance": 0.0}

    def __init__(self, **values):
        known = [name for name, _ in self._fields_]
        unknown = sorted(set(values) - set(known))
        missing = [n for n in known if n not in values and n not in self._DEFAULTS]
        if unknown or missing:
            raise NacgenError(f"RunSettings: unknown {unknown}, missing {missing}")
        super().__init__(**{**self._DEFAULTS, **values})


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


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_real_p)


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
        self._sim.argtypes = ([_ll, _ll] + [_real_p] * 6 + [ctypes.POINTER(RunSettings)]
                              + [_real_p] * 6)
        self._loop.argtypes = [_ll, _real_p, ctypes.c_double, _real_p, ctypes.c_double, _real_p,
                               _real_p]
        self._batch.argtypes = [_ll] + [_real_p] * 8
        for fn in (self._sim, self._loop, self._batch):
            fn.restype = ctypes.c_int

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
            One per run.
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
        y_c = as_rows("y_c", y_c)
        n_runs, n_steps = (as_count("runs", y_c.shape[0], MAX_COUNT),
                           as_count("steps", y_c.shape[1], MAX_COUNT))
        plant_x0 = as_input("plant_x0", plant_x0, (n_runs, self.n_plant))
        plant_params = as_input("plant_params", plant_params, (n_runs, self.n_plant_params))
        if self.n_plant_params == 0:
            plant_params = np.zeros((n_runs, 1))  # a valid pointer for the C
        state0 = as_input("state0", state0, (n_runs, self.nx))
        params = as_input("params", params, (n_runs, self.np_))
        if noise is not None:
            noise = as_input("noise", noise, (n_runs, n_steps, 1 + self.n_ybar))
        if not isinstance(settings, (list, tuple)) or len(settings) != n_runs \
                or not all(isinstance(s, RunSettings) for s in settings):
            raise NacgenError(f"settings: expected a list of {n_runs} RunSettings")
        table = (RunSettings * n_runs)(*settings)
        out = SimResult(np.zeros((n_runs, n_steps)), np.zeros((n_runs, n_steps)),
                        np.zeros((n_runs, n_steps)), np.zeros((n_runs, n_steps, self.n_diag)),
                        np.zeros((n_runs, n_steps, len(NORMS))), np.zeros((n_runs, self.nx)))
        code = self._sim(n_runs, n_steps, _ptr(plant_x0), _ptr(plant_params), _ptr(state0),
                         _ptr(params), _ptr(y_c),
                         _ptr(noise), table, _ptr(out.y), _ptr(out.delta_c),
                         _ptr(out.delta_applied), _ptr(out.diag), _ptr(out.norms),
                         _ptr(out.state))
        self._check(code, "closed-loop driver")
        return out

    def step_loop(self, n_steps: int, state, y: float, ybar, y_c: float, params):
        """``n_steps`` controller steps in C with fixed inputs; the final state and delta_c."""
        n_steps = as_count("n_steps", n_steps, MAX_COUNT)
        state = as_input("state", state, (self.nx,)).copy()
        ybar = as_input("ybar", ybar, (self.n_ybar,))
        ybar = ybar if self.n_ybar else np.zeros(1)
        params = as_input("params", params, (self.np_,))
        delta = np.zeros(1)
        self._check(self._loop(n_steps, _ptr(state), as_scalar("y", y), _ptr(ybar),
                               as_scalar("y_c", y_c), _ptr(params), _ptr(delta)), "step loop")
        return state, float(delta[0])

    def step_batch(self, state, y, ybar, y_c, params, out=None):
        """One step of n controllers: arrays with one row per controller.

        ``out`` may pass ``(state_next, delta_c, diag)`` arrays of shapes
        (n, NX), (n,), (n, NDIAG) to be filled (a campaign reuses them instead of
        allocating about 1.3 kB per controller and call); they are returned.
        """
        state = as_rows("state", state, self.nx)
        n = as_count("controllers", state.shape[0], MAX_COUNT)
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
        self._check(self._batch(n, _ptr(state), _ptr(y), _ptr(ybar), _ptr(y_c), _ptr(params),
                                *map(_ptr, out)), "step batch")
        return out
