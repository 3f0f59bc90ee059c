"""Closed-loop simulation: a controller backend driving the simulated plant."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from nacgen.controller.step import DIAGNOSTICS
from nacgen.plant.discrete import delay_substeps, rk4_sample
from nacgen.simulation.plant_sim import Actuator, DelayLine
from nacgen.simulation.scenarios import Scenario


@dataclass
class History:
    """Time histories of one run, one row per controller sample."""

    t: np.ndarray
    y: np.ndarray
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


def setup(prepared, scenario: Scenario) -> dict:
    """What one run needs besides the controller: sizes, command, delay, limits, parameters."""
    spec, step, plant = prepared.spec, prepared.step, prepared.plant
    ts, subs = spec.sample_time, spec.plant_substeps
    n = int(round(scenario.duration / ts))
    delay = plant.input_delay if scenario.input_delay is None else scenario.input_delay
    limits = scenario.actuator or (spec.actuator.magnitude_limit, spec.actuator.rate_limit)
    y0, _ = plant.output_function()(np.zeros(plant.n))
    t = np.arange(n) * ts
    return {
        "n": n, "t": t, "y_c": scenario.command.sample(t),
        "delay": delay_substeps(delay, ts, subs), "limits": limits,
        "params": runtime_params(step, scenario), "noise": _noise(scenario, n, plant.n_ybar),
        "state0": step.initial_state(float(y0)), "plant_x0": np.zeros(plant.n),
        "disturbance": scenario.input_disturbance,
    }


def simulate(prepared, backend, scenario: Scenario) -> History:
    """Run ``scenario`` on the design ``prepared``, one ``backend.step`` call per sample."""
    spec, step, plant = prepared.spec, prepared.step, prepared.plant
    run = setup(prepared, scenario)
    n, ts = run["n"], spec.sample_time
    plant_fn = rk4_sample(plant, ts, spec.plant_substeps)
    line = DelayLine(run["delay"], spec.plant_substeps)
    actuator = Actuator(run["limits"][0], run["limits"][1], ts)
    sl = step.state_layout.slices()
    x, state, params, noise = run["plant_x0"], run["state0"], run["params"], run["noise"]
    y, ybar = plant.output_function()(x)
    y, ybar = float(y), np.array(ybar).ravel()
    rows = {k: np.zeros(n) for k in ("y", "delta_c", "delta_applied", "w", "v", "w_max",
                                     "v_max")}
    diags = np.zeros((n, len(DIAGNOSTICS)))
    start = time.perf_counter()
    for k in range(n):
        state, delta_c, diag = backend.step(state, y + noise[k, 0], ybar + noise[k, 1:],
                                            run["y_c"][k], params)
        applied = actuator.apply(delta_c)
        rows["y"][k], rows["delta_c"][k], rows["delta_applied"][k] = y, delta_c, applied
        diags[k] = diag
        w, v = state[sl["W"]], state[sl["V"]]
        rows["w"][k], rows["v"][k] = np.linalg.norm(w), np.linalg.norm(v)
        rows["w_max"][k], rows["v_max"][k] = np.max(np.abs(w)), np.max(np.abs(v))
        x_next, y_next, ybar_next = plant_fn(x, line.push(applied + run["disturbance"]))
        x = np.array(x_next).ravel()
        y, ybar = float(y_next), np.array(ybar_next).ravel()
    wall = time.perf_counter() - start
    return History(run["t"], rows["y"], run["y_c"], rows["delta_c"], rows["delta_applied"],
                   diags, rows["w"], rows["v"], float(np.max(rows["w_max"])),
                   float(np.max(rows["v_max"])), wall)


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
