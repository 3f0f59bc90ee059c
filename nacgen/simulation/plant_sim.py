"""The simulated plant: RK4 at a fixed step, zero-order hold, input delay, actuator limits."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nacgen.errors import NacgenError
from nacgen.plant.model import Plant


def rk4_sample(plant: Plant, sample_time: float, substeps: int) -> ca.Function:
    """``(x, u_seq) -> (x_next, y, ybar)``: one controller sample of the plant.

    ``u_seq[j]`` is the actuator input held over RK4 substep j (of ``substeps``,
    each ``sample_time / substeps`` long); y and ybar are read at ``x_next``.
    """
    f = plant.dynamics_function()
    g = plant.output_function()
    h = sample_time / substeps
    x0 = ca.SX.sym("x", plant.n)
    u_seq = ca.SX.sym("u_seq", substeps)
    x = x0
    for j in range(substeps):
        u = u_seq[j]
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    y, ybar = g(x)
    return ca.Function("plant_sample", [x0, u_seq], [x, y, ybar], ["x", "u_seq"],
                       ["x_next", "y", "ybar"])


def delay_substeps(input_delay: float, sample_time: float, substeps: int) -> int:
    """The input delay in RK4 substeps; it must be a whole number of them."""
    h = sample_time / substeps
    ratio = input_delay / h
    if input_delay < 0 or abs(ratio - round(ratio)) > 1e-6:
        raise NacgenError(f"input delay {input_delay} s is not a multiple of the plant step "
                          f"{h:g} s")
    return int(round(ratio))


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
