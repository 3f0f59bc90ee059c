"""Named closed-loop scenarios: a command profile and what differs from the design."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nacgen.errors import NacgenError


@dataclass(frozen=True)
class StepCommand:
    """Piecewise-constant command: ``values[i]`` (deg) from ``times[i]`` on."""

    times: tuple[float, ...]
    values_deg: tuple[float, ...]

    def __call__(self, t: float) -> float:
        """The command at time t, in radians."""
        idx = int(np.searchsorted(self.times, t, side="right")) - 1
        return math.radians(self.values_deg[idx]) if idx >= 0 else 0.0


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run.

    Attributes
    ----------
    name, description : str
    duration : float
        Simulated time, s.
    command : callable
        ``t -> y_c`` in radians.
    nn, hedging : bool
        Network and hedging on or off (runtime parameters of the step).
    params : dict
        Further runtime-parameter overrides, by name (e.g. ``M_q_hat``);
        values given as ``"x0.5"`` scale the design's default.
    input_delay : float or None
        The true plant's input delay, if not the plant's own.
    actuator : tuple or None
        ``(magnitude_limit, rate_limit)`` of the true actuator, if not the design's.
    """

    name: str
    description: str
    duration: float
    command: StepCommand
    nn: bool = True
    hedging: bool = True
    params: dict = field(default_factory=dict)
    input_delay: float | None = None
    actuator: tuple[float, float] | None = None


NOMINAL = Scenario(
    name="nominal",
    description="+-10 deg pitch steps at 1, 6, 11, 16 s; exact M_hat; no saturation reached",
    duration=20.0,
    command=StepCommand((0.0, 1.0, 6.0, 11.0, 16.0), (0.0, 10.0, 0.0, -10.0, 0.0)),
)

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (NOMINAL,)}


def get_scenario(name: str, nn: bool = True, duration: float | None = None) -> Scenario:
    """The scenario called ``name``, with the network switched off if ``nn`` is False."""
    if name not in SCENARIOS:
        raise NacgenError(f"unknown scenario {name!r} (known: {', '.join(SCENARIOS)})")
    scenario = SCENARIOS[name]
    if not nn:
        scenario = replace(scenario, nn=False)
    if duration is not None:
        scenario = replace(scenario, duration=duration)
    return scenario
