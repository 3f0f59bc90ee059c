"""The scenario library: named closed-loop runs, each a small data record.

Every scenario is a command profile plus what differs from the design: the
network or hedging switched off, mis-estimated model parameters, a longer
input delay, tighter actuator limits, measurement noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nacgen.errors import NacgenError


@dataclass(frozen=True)
class StepCommand:
    """Piecewise-constant command: ``values_deg[i]`` from ``times[i]`` on (0 before)."""

    times: tuple[float, ...]
    values_deg: tuple[float, ...]

    def __call__(self, t: float) -> float:
        """The command at time t, in radians."""
        return float(self.sample(np.array([t]))[0])

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The command at the times ``t``, in radians."""
        idx = np.searchsorted(self.times, t, side="right") - 1
        values = np.radians(np.concatenate([[0.0], self.values_deg]))
        return values[idx + 1]


@dataclass(frozen=True)
class SineCommand:
    """``amplitude_deg * sin(omega (t - start))`` from ``start`` on (0 before)."""

    amplitude_deg: float
    omega: float  # rad/s
    start: float

    def __call__(self, t: float) -> float:
        """The command at time t, in radians."""
        return float(self.sample(np.array([t]))[0])

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The command at the times ``t``, in radians."""
        wave = math.radians(self.amplitude_deg) * np.sin(self.omega * (t - self.start))
        return np.where(t < self.start, 0.0, wave)


@dataclass(frozen=True)
class Noise:
    """White measurement noise (standard deviations, in the outputs' units), seeded."""

    y_std: float
    ybar_std: float
    seed: int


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
        Runtime-parameter overrides by name; a string ``"x0.5"`` scales the
        design's default (e.g. ``{"M_q_hat": "x0.5"}``).
    input_delay : float or None
        The true plant's input delay, if not the plant's own.
    actuator : tuple or None
        ``(magnitude_limit, rate_limit)`` of the true actuator and of the
        hedge's estimate, if not the design's.
    noise : Noise or None
        Measurement noise on y and ybar.
    input_disturbance : float
        A constant added to the achieved actuator command before the delay
        (a persistent input disturbance, in input units).
    """

    name: str
    description: str
    duration: float
    command: StepCommand | SineCommand
    nn: bool = True
    hedging: bool = True
    params: dict = field(default_factory=dict)
    input_delay: float | None = None
    actuator: tuple[float, float] | None = None
    noise: Noise | None = None
    input_disturbance: float = 0.0


#: +-10 deg pitch steps of the core issue.
STEPS = StepCommand((0.0, 1.0, 6.0, 11.0, 16.0), (0.0, 10.0, 0.0, -10.0, 0.0))
#: Actuator limits of the ``limits`` scenarios: 0.05 rad and 0.5 rad/s.
TIGHT_ACTUATOR = (0.05, 0.5)


def r50_pitch() -> list[Scenario]:
    """The R-50 validation library (nominal, uncertainty corners, delay, limits, ...)."""
    nominal = Scenario("nominal", "+-10 deg steps at 1, 6, 11, 16 s; exact M_hat; "
                       "no saturation reached", 20.0, STEPS)
    out = [nominal]
    for q in (0.5, 1.5):
        for d in (0.5, 1.5):
            out.append(replace(nominal, name=f"uncertain-q{q:g}-d{d:g}",
                               description=f"M_q_hat = {q:g} M_q, M_delta_hat = {d:g} M_delta",
                               params={"M_q_hat": f"x{q:g}", "M_delta_hat": f"x{d:g}"}))
    out.append(replace(nominal, name="delay-0.06", input_delay=0.06,
                       description="input delay 0.06 s instead of the designed-for 0.03 s"))
    for hedged in (True, False):
        out.append(replace(nominal, name=f"limits-{'hedged' if hedged else 'unhedged'}",
                           hedging=hedged, actuator=TIGHT_ACTUATOR,
                           description=f"|delta_c| <= {TIGHT_ACTUATOR[0]} rad, rate <= "
                           f"{TIGHT_ACTUATOR[1]} rad/s; hedging {'on' if hedged else 'off'}"))
    out.append(Scenario("doublet", "+5 deg for 2 s then -5 deg for 2 s, from 1 s", 12.0,
                        StepCommand((0.0, 1.0, 3.0, 5.0), (0.0, 5.0, -5.0, 0.0))))
    out.append(Scenario("sine", "5 deg sine at 1 rad/s from 1 s", 20.0,
                        SineCommand(5.0, 1.0, 1.0)))
    out.append(replace(nominal, name="noise", noise=Noise(math.radians(0.1), math.radians(0.5), 3),
                       description="nominal with white noise: 0.1 deg on theta, "
                       "0.5 deg/s on q (seed 3)"))
    out.append(replace(nominal, name="nominal-long-600s", duration=600.0,
                       command=repeat(STEPS, 20.0, 30),
                       description="the nominal steps repeated for 600 s"))
    out.append(replace(nominal, name="limits-disturbed", duration=60.0, actuator=TIGHT_ACTUATOR,
                       input_disturbance=0.02,
                       noise=Noise(math.radians(0.1), math.radians(0.5), 5),
                       description=f"tight limits {TIGHT_ACTUATOR}, a persistent 0.02 rad input "
                       "disturbance and noise, 60 s"))
    return out


def repeat(command: StepCommand, period: float, count: int) -> StepCommand:
    """``command`` repeated ``count`` times, one period after another."""
    times = tuple(t + i * period for i in range(count) for t in command.times)
    return StepCommand(times, command.values_deg * count)


def library(scenarios: list[Scenario]) -> dict[str, Scenario]:
    """Scenarios by name; a library must hold one called ``nominal``."""
    out = {s.name: s for s in scenarios}
    if len(out) != len(scenarios) or "nominal" not in out:
        raise NacgenError("a scenario library needs unique names and one called 'nominal'")
    return out


#: The R-50 library, the default of :func:`get_scenario`.
SCENARIOS: dict[str, Scenario] = library(r50_pitch())


def get_scenario(name: str, nn: bool = True, duration: float | None = None,
                 scenarios: dict[str, Scenario] | None = None) -> Scenario:
    """The scenario called ``name`` (of ``scenarios``, default the R-50 library).

    With ``nn`` False the network is switched off; ``duration`` replaces the
    scenario's length.
    """
    scenarios = SCENARIOS if scenarios is None else scenarios
    if name not in scenarios:
        raise NacgenError(f"unknown scenario {name!r} (known: {', '.join(scenarios)})")
    scenario = scenarios[name]
    if not nn:
        scenario = replace(scenario, nn=False)
    if duration is not None:
        scenario = replace(scenario, duration=duration)
    return scenario
