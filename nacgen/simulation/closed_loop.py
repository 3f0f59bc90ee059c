"""Closed-loop simulation: a controller backend driving the simulated plant."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from nacgen.controller.step import DIAGNOSTICS
from nacgen.simulation.plant_sim import Actuator, DelayLine, delay_substeps, rk4_sample
from nacgen.simulation.scenarios import Scenario


@dataclass
class History:
    """Time histories of one run, one row per controller sample."""

    t: np.ndarray
    y: np.ndarray
    ybar: np.ndarray
    y_c: np.ndarray
    delta_c: np.ndarray
    delta_applied: np.ndarray
    diag: np.ndarray  # samples x len(DIAGNOSTICS)
    w_norm: np.ndarray
    v_norm: np.ndarray
    max_abs_w: float
    max_abs_v: float
    wall_s: float

    def diagnostic(self, name: str) -> np.ndarray:
        """The history of one diagnostic output by name."""
        return self.diag[:, DIAGNOSTICS.index(name)]


def runtime_params(step, scenario: Scenario) -> np.ndarray:
    """The step's runtime parameters for ``scenario``."""
    overrides = {"nn_enabled": float(scenario.nn), "hedging_enabled": float(scenario.hedging)}
    defaults = dict(zip(step.param_layout.names, step.default_params, strict=True))
    for name, value in scenario.params.items():
        if isinstance(value, str) and value.startswith("x"):
            value = defaults[name] * float(value[1:])
        overrides[name] = float(value)
    if scenario.actuator is not None:
        overrides["magnitude_limit"], overrides["rate_limit"] = scenario.actuator
    return step.params(**overrides)


def _noise(scenario: Scenario, n: int, n_ybar: int) -> np.ndarray:
    """Measurement noise, one row ``[y, ybar...]`` per sample (zeros without noise)."""
    if scenario.noise is None:
        return np.zeros((n, 1 + n_ybar))
    rng = np.random.default_rng(scenario.noise.seed)
    std = np.array([scenario.noise.y_std] + [scenario.noise.ybar_std] * n_ybar)
    return rng.standard_normal((n, 1 + n_ybar)) * std


def simulate(prepared, backend, scenario: Scenario) -> History:
    """Run ``scenario`` on the design ``prepared`` with the controller ``backend``."""
    spec, step, plant = prepared.spec, prepared.step, prepared.plant
    ts, subs = spec.sample_time, spec.plant_substeps
    n = int(round(scenario.duration / ts))
    plant_fn = rk4_sample(plant, ts, subs)
    delay = plant.input_delay if scenario.input_delay is None else scenario.input_delay
    line = DelayLine(delay_substeps(delay, ts, subs), subs)
    limits = scenario.actuator or (spec.actuator.magnitude_limit, spec.actuator.rate_limit)
    actuator = Actuator(limits[0], limits[1], ts)
    params = runtime_params(step, scenario)
    sl = step.state_layout.slices()
    x = np.zeros(plant.n)
    y, ybar = plant.output_function()(x)
    y, ybar = float(y), np.array(ybar).ravel()
    state = step.initial_state(y)
    rows = {k: np.zeros(n) for k in ("t", "y", "y_c", "delta_c", "delta_applied", "w", "v")}
    ybars = np.zeros((n, ybar.size))
    diags = np.zeros((n, len(DIAGNOSTICS)))
    max_w = max_v = 0.0
    noise = _noise(scenario, n, ybar.size)
    start = time.perf_counter()
    for k in range(n):
        t = k * ts
        y_c = scenario.command(t)
        state, delta_c, diag = backend.step(state, y + noise[k, 0], ybar + noise[k, 1:], y_c,
                                            params)
        applied = actuator.apply(delta_c)
        rows["t"][k], rows["y"][k], rows["y_c"][k] = t, y, y_c
        rows["delta_c"][k], rows["delta_applied"][k] = delta_c, applied
        ybars[k], diags[k] = ybar, diag
        w, v = state[sl["W"]], state[sl["V"]]
        rows["w"][k], rows["v"][k] = np.linalg.norm(w), np.linalg.norm(v)
        max_w, max_v = max(max_w, float(np.max(np.abs(w)))), max(max_v, float(np.max(np.abs(v))))
        x_next, y_next, ybar_next = plant_fn(x, line.push(applied))
        x = np.array(x_next).ravel()
        y, ybar = float(y_next), np.array(ybar_next).ravel()
    wall = time.perf_counter() - start
    return History(rows["t"], rows["y"], ybars, rows["y_c"], rows["delta_c"],
                   rows["delta_applied"], diags, rows["w"], rows["v"], max_w, max_v, wall)


def metrics(history: History) -> dict:
    """Summary numbers of a run (error = y_rm - y; command error = y_c - y), in degrees."""
    e = history.diagnostic("y_rm") - history.y
    ec = history.y_c - history.y
    arrays = (history.y, history.delta_c, history.diag, history.w_norm, history.v_norm)
    finite = bool(all(np.all(np.isfinite(a)) for a in arrays))
    return {
        "rms_error_deg": math.degrees(float(np.sqrt(np.mean(e ** 2)))),
        "max_error_deg": math.degrees(float(np.max(np.abs(e)))),
        "rms_command_error_deg": math.degrees(float(np.sqrt(np.mean(ec ** 2)))),
        "max_abs_delta_c": float(np.max(np.abs(history.delta_c))),
        "max_abs_W": history.max_abs_w,
        "max_abs_V": history.max_abs_v,
        "finite": finite,
        "steps": int(history.t.size),
        "wall_s": history.wall_s,
    }
