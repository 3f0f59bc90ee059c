"""The Python closed loop: a controller backend driving the simulated plant, one sample a call."""

from __future__ import annotations

import time

import numpy as np

from nacgen.controller.step import DIAGNOSTICS, ControllerStep
from nacgen.design.spec import DesignSpec
from nacgen.plant.model import Plant
from nacgen.simulation.history import History
from nacgen.simulation.plant_sim import Actuator, DelayLine, SampledPlant
from nacgen.simulation.scenarios import Scenario
from nacgen.simulation.setup import RunSetup, output_disturbance, run_setup


class PythonRunner:
    """Runs scenarios with one ``backend.step(state, y, ybar, y_c, params)`` call per sample.

    Parameters
    ----------
    spec, plant, step
        The design's spec, true plant and symbolic step (for the layouts).
    backend
        Any backend with ``name`` and ``step`` (compiled, symbolic, a reference).
    """

    def __init__(self, spec: DesignSpec, plant: Plant, step: ControllerStep, backend):
        self.spec, self.plant, self.step, self.backend = spec, plant, step, backend
        self.name = backend.name
        self._plant = SampledPlant(plant, spec.sample_time, spec.plant_substeps)

    def run(self, scenarios: list[Scenario]) -> list[History]:
        """One History per scenario, in order."""
        return [self.run_setup(run_setup(self.spec, self.plant, self.step, s))
                for s in scenarios]

    def run_setup(self, run: RunSetup) -> History:
        """The run of a prepared :class:`RunSetup`."""
        spec, plant, backend = self.spec, self.plant, self.backend
        n, ts = run.steps, spec.sample_time
        line = DelayLine(run.delay_substeps, spec.plant_substeps)
        actuator = Actuator(run.magnitude_limit, run.rate_limit, ts)
        sl = self.step.state_layout.slices()
        x, state, params, noise = run.plant_x0, run.state0, run.params, run.noise
        a = np.zeros(2)  # the unmodelled actuator's position and rate
        y, ybar = plant.outputs_at(x, run.plant_params)
        offsets = output_disturbance(run)
        rows = {k: np.zeros(n) for k in ("y", "y_true", "delta_c", "delta_applied", "w", "v",
                                         "w_max", "v_max")}
        diags = np.zeros((n, len(DIAGNOSTICS)))
        start = time.perf_counter()
        for k in range(n):
            measured = y + offsets[k]
            state, delta_c, diag = backend.step(state, measured + noise[k, 0],
                                                ybar + noise[k, 1:], run.y_c[k], params)
            applied = actuator.apply(delta_c)
            rows["y"][k], rows["y_true"][k] = measured, y
            rows["delta_c"][k], rows["delta_applied"][k] = delta_c, applied
            diags[k] = diag
            w, v = state[sl["W"]], state[sl["V"]]
            rows["w"][k], rows["v"][k] = np.linalg.norm(w), np.linalg.norm(v)
            rows["w_max"][k], rows["v_max"][k] = np.max(np.abs(w)), np.max(np.abs(v))
            inputs, before = line.push(run.input_gain * (applied + run.input_disturbance))
            x, a, y, ybar = self._plant.advance(x, a, inputs, before, run)
        wall = time.perf_counter() - start
        return History(run.t, rows["y"], run.y_c, rows["delta_c"], rows["delta_applied"],
                       diags, rows["w"], rows["v"], float(np.max(rows["w_max"])),
                       float(np.max(rows["v_max"])), wall, run.w_bound, run.v_bound,
                       y_true=rows["y_true"] if np.any(offsets) else None,
                       magnitude_limit=run.magnitude_limit)
