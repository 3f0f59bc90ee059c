"""The C closed loop: many runs in one call of the generated driver ``NAME_sim``.

The whole loop of every run (controller step, RK4 plant, zero-order hold,
input delay, actuator limits, measurement noise) runs in the generated C;
Python only prepares the inputs and reads the histories. Runs of equal length
go into one call.
"""

from __future__ import annotations

import time

import numpy as np

from nacgen.codegen.interface import RUN_SETTINGS_FIELDS
from nacgen.controller.step import ControllerStep
from nacgen.design.spec import DesignSpec
from nacgen.native.drivers import CompiledDrivers, FloatRunSettings, RunSettings
from nacgen.plant.model import Plant
from nacgen.simulation.history import History
from nacgen.simulation.scenarios import Scenario
from nacgen.simulation.setup import RunSetup, output_disturbance, run_setup


class CRunner:
    """Runs scenarios in the generated C drivers (:class:`~nacgen.native.drivers.CompiledDrivers`).

    Parameters
    ----------
    spec, plant, step
        The design's spec, true plant and symbolic step.
    drivers : CompiledDrivers
        The loaded drivers of the design's library.
    """

    name = "compiled-c-loop"

    def __init__(self, spec: DesignSpec, plant: Plant, step: ControllerStep,
                 drivers: CompiledDrivers):
        self.spec, self.plant, self.step, self.drivers = spec, plant, step, drivers

    def run(self, scenarios: list[Scenario]) -> list[History]:
        """One History per scenario, in order."""
        return self.run_setups([run_setup(self.spec, self.plant, self.step, s)
                                for s in scenarios])

    def run_setups(self, runs: list[RunSetup]) -> list[History]:
        """The runs of prepared setups; runs of equal length share one C call."""
        histories: list[History | None] = [None] * len(runs)
        for n in sorted({r.steps for r in runs}):
            idx = [i for i, r in enumerate(runs) if r.steps == n]
            group = [runs[i] for i in idx]
            start = time.perf_counter()
            out = self.drivers.sim(
                plant_x0=np.stack([r.plant_x0 for r in group]),
                plant_params=np.stack([r.plant_params for r in group]),
                state0=np.stack([r.state0 for r in group]),
                params=np.stack([r.params for r in group]),
                y_c=np.stack([r.y_c for r in group]),
                settings=[self.settings(r) for r in group],
                noise=np.stack([r.noise for r in group]))
            wall = (time.perf_counter() - start) / len(group)
            for j, i in enumerate(idx):
                offsets = output_disturbance(runs[i])  # out.y is the true output
                disturbed = bool(np.any(offsets))
                histories[i] = History(
                    runs[i].t, out.y[j] + offsets if disturbed else out.y[j], runs[i].y_c,
                    out.delta_c[j], out.delta_applied[j],
                    out.diag[j], out.norm("W_NORM")[j], out.norm("V_NORM")[j],
                    float(np.max(out.norm("W_MAX_ABS")[j])),
                    float(np.max(out.norm("V_MAX_ABS")[j])), wall, runs[i].w_bound,
                    runs[i].v_bound, y_true=out.y[j] if disturbed else None,
                    magnitude_limit=runs[i].magnitude_limit)
        return histories

    def settings(self, run: RunSetup) -> RunSettings | FloatRunSettings:
        """The driver's run settings of a run: every field of ``NAME_run_settings`` is a
        field of the run set-up (:data:`nacgen.codegen.interface.RUN_SETTINGS_FIELDS`)."""
        return self.drivers.settings_type(**{name: getattr(run, name)
                                             for name, _, _ in RUN_SETTINGS_FIELDS})
