"""ctypes wrappers of the generated C drivers (``NAME_sim.h``): whole runs, step loops, batches."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from nacgen.errors import BuildError
from nacgen.native.loader import CompiledFunction

_real_p = ctypes.POINTER(ctypes.c_double)
_ll = ctypes.c_longlong


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_real_p)


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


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
    """

    def __init__(self, step: CompiledFunction, design_name: str, n_plant: int):
        lib = step.lib
        self.library: Path = step.library
        self.nx, _, self.n_ybar, _, self.np_ = step.sizes_in
        self.n_diag = step.outputs[2].size
        self.n_plant = n_plant
        try:
            self._sim = getattr(lib, f"{design_name}_sim")
            self._loop = getattr(lib, f"{design_name}_step_loop")
            self._batch = getattr(lib, f"{design_name}_step_batch")
        except AttributeError as exc:
            raise BuildError(f"{self.library.name} lacks the drivers ({exc})") from None
        self._sim.argtypes = [_ll, _ll] + [_real_p] * 12
        self._loop.argtypes = [_ll, _real_p, ctypes.c_double, _real_p, ctypes.c_double, _real_p,
                               _real_p]
        self._batch.argtypes = [_ll] + [_real_p] * 8
        for fn in (self._sim, self._loop, self._batch):
            fn.restype = ctypes.c_int

    def _check(self, code: int, what: str) -> None:
        if code != 0:
            raise BuildError(f"{what} returned error code {code}")

    def sim(self, plant_x0, state0, params, y_c, actuator, noise=None) -> dict:
        """n independent closed-loop runs of ``y_c.shape[1]`` steps; arrays per run in rows.

        ``actuator`` rows: magnitude limit, rate limit, delay (RK4 steps), sample
        time, input disturbance.
        """
        y_c = _f64(np.atleast_2d(y_c))
        n_runs, n_steps = y_c.shape
        plant_x0, state0, params = (_f64(np.atleast_2d(a)) for a in (plant_x0, state0, params))
        actuator = _f64(np.atleast_2d(actuator))
        noise = None if noise is None else _f64(noise)
        shapes = {"plant_x0": (n_runs, self.n_plant), "state0": (n_runs, self.nx),
                  "params": (n_runs, self.np_), "actuator": (n_runs, 5)}
        for what, arr in (("plant_x0", plant_x0), ("state0", state0), ("params", params),
                          ("actuator", actuator)):
            if arr.shape != shapes[what]:
                raise ValueError(f"{what} has shape {arr.shape}, expected {shapes[what]}")
        if noise is not None and noise.shape != (n_runs, n_steps, 1 + self.n_ybar):
            raise ValueError(f"noise has shape {noise.shape}")
        out = {"y": np.zeros((n_runs, n_steps)), "delta_c": np.zeros((n_runs, n_steps)),
               "delta_applied": np.zeros((n_runs, n_steps)),
               "diag": np.zeros((n_runs, n_steps, self.n_diag)),
               "norms": np.zeros((n_runs, n_steps, 4)), "state": np.zeros((n_runs, self.nx))}
        code = self._sim(n_runs, n_steps, _ptr(plant_x0), _ptr(state0), _ptr(params), _ptr(y_c),
                         _ptr(noise), _ptr(actuator), _ptr(out["y"]), _ptr(out["delta_c"]),
                         _ptr(out["delta_applied"]), _ptr(out["diag"]), _ptr(out["norms"]),
                         _ptr(out["state"]))
        self._check(code, "closed-loop driver")
        return out

    def step_loop(self, n_steps: int, state, y: float, ybar, y_c: float, params):
        """``n_steps`` controller steps in C with fixed inputs; the final state and delta_c."""
        state = _f64(state).copy()
        ybar = _f64(np.resize(ybar, max(self.n_ybar, 1)))
        delta = np.zeros(1)
        self._check(self._loop(n_steps, _ptr(state), y, _ptr(ybar), y_c, _ptr(_f64(params)),
                               _ptr(delta)), "step loop")
        return state, float(delta[0])

    def step_batch(self, state, y, ybar, y_c, params, out=None):
        """One step of n controllers: arrays with one row per controller.

        ``out`` may pass ``(state_next, delta_c, diag)`` arrays of shapes
        (n, NX), (n,), (n, NDIAG) to be filled (a campaign reuses them instead of
        allocating about 1.3 kB per controller and call); they are returned.
        """
        state, params = _f64(np.atleast_2d(state)), _f64(np.atleast_2d(params))
        n = state.shape[0]
        y, y_c = _f64(y), _f64(y_c)
        ybar = _f64(np.reshape(ybar, (n, self.n_ybar))) if self.n_ybar else np.zeros((n, 1))
        if out is None:
            out = (np.zeros((n, self.nx)), np.zeros(n), np.zeros((n, self.n_diag)))
        shapes = ((n, self.nx), (n,), (n, self.n_diag))
        if any(o.shape != sh or o.dtype != np.float64 or not o.flags.c_contiguous
               for o, sh in zip(out, shapes, strict=True)):
            raise ValueError(f"out must be contiguous float64 arrays of shapes {shapes}")
        self._check(self._batch(n, _ptr(state), _ptr(y), _ptr(ybar), _ptr(y_c), _ptr(params),
                                *map(_ptr, out)), "step batch")
        return out
