"""The simulated plant's surroundings: zero-order hold, input delay, actuator limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
    """The input delay: commands at substep resolution, shifted by a whole number of substeps."""

    def __init__(self, delay: int, substeps: int, initial: float = 0.0):
        self.substeps = substeps
        self.buffer = np.full(delay + substeps, initial)

    def push(self, command: float) -> np.ndarray:
        """Hold ``command`` for one sample; return the delayed inputs of this sample's substeps."""
        self.buffer[-self.substeps:] = command
        out = self.buffer[:self.substeps].copy()
        self.buffer = np.roll(self.buffer, -self.substeps)
        return out
