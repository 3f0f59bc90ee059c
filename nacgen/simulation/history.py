"""The result of one closed-loop run, and the interface every runner implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from nacgen.controller.step import DIAGNOSTICS
from nacgen.simulation.scenarios import Scenario


@dataclass
class History:
    """Time histories of one run, one row per controller sample (model units).

    Attributes
    ----------
    t, y, y_c : ndarray
        Sample times, the measured output before each step (the true output plus the
        output disturbance; the measurement noise aside), the command.
    delta_c, delta_applied : ndarray
        The controller's command and what the actuator achieved.
    diag : ndarray
        Diagnostics of the step, samples x ``len(DIAGNOSTICS)``.
    w_norm, v_norm : ndarray
        ``||W||_F``, ``||V||_F`` after each step.
    max_abs_w, max_abs_v : float
        Largest weight entry over the run.
    wall_s : float
        Wall time of the loop (or of the C call, per run).
    w_bound, v_bound : float
        The run's norm bounds of W and V (runtime parameters), for the health check.
    magnitude_limit : float
        The true actuator's magnitude limit of the run (the latch-up check; inf: unknown).
    y_true : ndarray or None
        The true plant's output (None: the same as ``y``, no output disturbance).
    """

    t: np.ndarray
    y: np.ndarray
    y_c: np.ndarray
    delta_c: np.ndarray
    delta_applied: np.ndarray
    diag: np.ndarray
    w_norm: np.ndarray
    v_norm: np.ndarray
    max_abs_w: float
    max_abs_v: float
    wall_s: float
    w_bound: float = float("inf")
    v_bound: float = float("inf")
    magnitude_limit: float = float("inf")
    y_true: np.ndarray | None = None

    @property
    def true_output(self) -> np.ndarray:
        """The true plant's output (:attr:`y` when the run has no output disturbance)."""
        return self.y if self.y_true is None else self.y_true

    def diagnostic(self, name: str) -> np.ndarray:
        """The history of one diagnostic output by name."""
        return self.diag[:, DIAGNOSTICS.index(name)]


class Runner(Protocol):
    """Runs scenarios in closed loop: the Python loop over a backend, or the generated C."""

    name: str

    def run(self, scenarios: list[Scenario]) -> list[History]:
        """One History per scenario, in order."""
        ...
