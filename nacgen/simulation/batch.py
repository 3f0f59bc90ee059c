"""Campaigns in compiled code: many closed-loop runs in one call of the C driver.

The whole loop of every run (controller step, RK4 plant, zero-order hold,
input delay, actuator limits, measurement noise) runs in ``NAME_sim`` of the
generated C; Python only prepares the inputs and reads the histories. Runs
of equal length go into one call.
"""

from __future__ import annotations

import time

import numpy as np

from nacgen.simulation.closed_loop import History, setup
from nacgen.simulation.scenarios import Scenario


def simulate_batch(prepared, drivers, scenarios: list[Scenario]) -> list[History]:
    """Run ``scenarios`` with the compiled drivers; one History per scenario, in order."""
    runs = [setup(prepared, s) for s in scenarios]
    histories: list[History | None] = [None] * len(runs)
    ts = prepared.spec.sample_time
    for n in sorted({r["n"] for r in runs}):
        idx = [i for i, r in enumerate(runs) if r["n"] == n]
        group = [runs[i] for i in idx]
        start = time.perf_counter()
        out = drivers.sim(
            plant_x0=[r["plant_x0"] for r in group], state0=[r["state0"] for r in group],
            params=[r["params"] for r in group], y_c=[r["y_c"] for r in group],
            actuator=[[*r["limits"], r["delay"], ts, r["disturbance"]] for r in group],
            noise=np.stack([r["noise"] for r in group]),
        )
        wall = (time.perf_counter() - start) / len(group)
        for j, i in enumerate(idx):
            norms = out["norms"][j]
            histories[i] = History(
                runs[i]["t"], out["y"][j], runs[i]["y_c"], out["delta_c"][j],
                out["delta_applied"][j], out["diag"][j], norms[:, 0], norms[:, 2],
                float(np.max(norms[:, 1])), float(np.max(norms[:, 3])), wall)
    return histories
