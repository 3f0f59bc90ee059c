"""The simulated plant's surroundings: zero-order hold, input delay, actuator limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nacgen.plant.discrete import output, rk4_actuated_step, rk4_sample, rk4_step
from nacgen.plant.model import Plant
from nacgen.simulation.setup import RunSetup


@dataclass
class Actuator:
    """Magnitude and rate limits of the real actuator, applied at the controller rate."""

    magnitude_limit: float
    rate_limit: float
    sample_time: float
    position: float = 0.0

    def apply(self, command: float) -> float:
        """The achieved command for ``command`` (rate limit, then magnitude limit)."""
        step = self.rate_limit * self.sample_time
        achieved = min(max(command, self.position - step), self.position + step)
        achieved = min(max(achieved, -self.magnitude_limit), self.magnitude_limit)
        if not np.isfinite(command):
            achieved = self.position
        self.position = achieved
        return achieved


class DelayLine:
    """The input delay: commands at substep resolution, shifted by a whole number of substeps.

    :attr:`before` is the input of the substep before the last one pushed out (what
    a fractional delay holds over the start of the first substep).
    """

    def __init__(self, delay: int, substeps: int, initial: float = 0.0):
        self.substeps = substeps
        self.buffer = np.full(delay + substeps, initial)
        self.before = initial

    def push(self, command: float) -> tuple[np.ndarray, float]:
        """Hold ``command`` for one sample: ``(inputs of this sample's substeps, before)``."""
        self.buffer[-self.substeps:] = command
        out = self.buffer[:self.substeps].copy()
        self.buffer = np.roll(self.buffer, -self.substeps)
        before, self.before = self.before, float(out[-1])
        return out, before


class SampledPlant:
    """The true plant over one controller sample, as the generated C driver advances it.

    The fast path (a whole-substep delay, no actuator model) is one call of the
    sample Function; otherwise substep by substep, a fractional delay splitting each
    substep at the instant the delayed input changes, an unmodelled actuator
    adding two states (see ``plant_sample`` in ``templates/sim.in.c``).
    """

    def __init__(self, plant: Plant, sample_time: float, substeps: int):
        self.plant, self.substeps, self.sample_time = plant, substeps, sample_time
        self._sample = rk4_sample(plant, sample_time, substeps)
        self._step = rk4_step(plant)
        self._actuated = rk4_actuated_step(plant)
        self._output = output(plant)

    def advance(self, x: np.ndarray, a: np.ndarray, inputs: np.ndarray, before: float,
                run: RunSetup) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """``(x_next, a_next, y, ybar)`` after one sample with substep ``inputs``."""
        p = run.plant_params
        if run.delay_fraction == 0.0 and run.actuator_bandwidth == 0.0:
            x_next, y, ybar = self._sample(x, inputs, p)
            return np.array(x_next).ravel(), a, float(y), np.array(ybar).ravel()
        h = self.sample_time / float(self.substeps)
        first = run.delay_fraction * h
        pieces = []
        for j in range(self.substeps):
            if run.delay_fraction > 0.0:
                pieces += [(before if j == 0 else inputs[j - 1], first), (inputs[j], h - first)]
            else:
                pieces.append((inputs[j], h))
        act = np.array([run.actuator_bandwidth, run.actuator_damping])
        for u, length in pieces:
            if run.actuator_bandwidth > 0.0:
                x, a = (np.array(v).ravel() for v in self._actuated(x, a, u, length, p, act))
            else:
                x = np.array(self._step(x, u, length, p)).ravel()
        y, ybar = self._output(x, p)
        return x, a, float(y), np.array(ybar).ravel()
