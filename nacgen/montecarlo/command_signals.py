"""Random commands of a campaign: a seeded piecewise profile of steps, holds and ramps."""

from __future__ import annotations

import numpy as np

from nacgen.design.uncertainty import RandomCommandSpec
from nacgen.simulation.scenarios import PiecewiseCommand


def _between(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    """One uniform value in ``[low, high]`` from one number of ``rng``."""
    low, high = bounds
    return low + (high - low) * float(rng.random())


def random_profile(rng: np.random.Generator, spec: RandomCommandSpec, duration: float
                   ) -> PiecewiseCommand:
    """A :class:`~nacgen.simulation.scenarios.PiecewiseCommand` drawn from ``rng``.

    0 until ``spec.start``; then, until ``duration``, changes to a level drawn in
    ``spec.level``, each a ramp (duration drawn in ``spec.ramp``) with probability
    ``spec.ramp_probability`` or else a step, then a hold drawn in ``spec.hold``.
    Every change takes four numbers of ``rng`` (level, ramp or step, ramp
    duration, hold), drawn whether used or not.
    """
    times, values = [0.0, spec.start], [0.0, 0.0]
    t = spec.start
    while t < duration:
        level = _between(rng, spec.level)
        is_ramp = float(rng.random()) < spec.ramp_probability
        ramp = _between(rng, spec.ramp)
        hold = _between(rng, spec.hold)
        t += ramp if is_ramp else 0.0
        times.append(t)
        values.append(level)
        t += hold
        times.append(t)
        values.append(level)
    return PiecewiseCommand(times, values)
