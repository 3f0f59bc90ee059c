"""The scenario library: named closed-loop runs, each a small data record.

Every scenario is a command profile plus what differs from the design: the
network or hedging switched off, mis-estimated model parameters, a longer
input delay, tighter actuator limits, measurement noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, make_dataclass, replace

import numpy as np

from nacgen.compat import SCENARIO_POSITIONAL, command_keyword
from nacgen.design import run_quantities
from nacgen.errors import NacgenError
from nacgen.plant.model import Signal


def _factor(unit: Signal | None) -> float:
    """Factor from the unit shown to model units (1 without a unit)."""
    return 1.0 if unit is None else 1.0 / unit.scale


@dataclass(frozen=True, init=False)
class StepCommand:
    """Piecewise-constant command: ``values[i]`` from ``times[i]`` on (0 before).

    Values are in the unit shown of the plant's output (degrees for an output
    declared with :meth:`Signal.degrees`).
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __init__(self, times, values=None, **old):
        kwargs = command_keyword({**old, **({} if values is None else {"values": values})},
                                 "values_deg", "values", "StepCommand")
        if set(kwargs) != {"values"}:
            raise TypeError(f"StepCommand() takes times and values, got {sorted(kwargs)}")
        object.__setattr__(self, "times", tuple(float(t) for t in times))
        object.__setattr__(self, "values", tuple(float(v) for v in kwargs["values"]))
        if len(self.times) != len(self.values):
            raise NacgenError(f"StepCommand: {len(self.times)} times but "
                              f"{len(self.values)} values")

    def sample(self, t: np.ndarray, unit: Signal | None = None) -> np.ndarray:
        """The command at the times ``t``: in model units of ``unit``, else as written."""
        idx = np.searchsorted(self.times, t, side="right") - 1
        values = np.concatenate([[0.0], self.values]) * _factor(unit)
        return values[idx + 1]


def _numbers(cls: str, **values) -> dict[str, float]:
    """``values`` as floats; a one-line error naming the first that is not a finite number."""
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise NacgenError(f"{cls}: {name} must be a finite number, got {value!r}")
    return {name: float(value) for name, value in values.items()}


def _from_start(t: np.ndarray, start: float, wave: np.ndarray) -> np.ndarray:
    """``wave`` from ``start`` on, 0 before."""
    return np.where(t < start, 0.0, wave)


@dataclass(frozen=True, init=False)
class SineCommand:
    """``offset + amplitude * sin(omega (t - start) + phase)`` from ``start`` on (0 before).

    ``amplitude`` and ``offset`` in the unit shown of the output, as :class:`StepCommand`;
    ``omega`` in rad/s, ``phase`` in rad (both optional: 0).
    """

    amplitude: float
    omega: float  # rad/s
    start: float
    offset: float = 0.0
    phase: float = 0.0  # rad

    def __init__(self, amplitude=None, omega=None, start=None, offset=0.0, phase=0.0, **old):
        kwargs = command_keyword({**old, **({} if amplitude is None else
                                            {"amplitude": amplitude})},
                                 "amplitude_deg", "amplitude", "SineCommand")
        if set(kwargs) != {"amplitude"} or omega is None or start is None:
            raise TypeError("SineCommand() takes amplitude, omega and start")
        values = _numbers("SineCommand", amplitude=kwargs["amplitude"], omega=omega,
                          start=start, offset=offset, phase=phase)
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def sample(self, t: np.ndarray, unit: Signal | None = None) -> np.ndarray:
        """The command at the times ``t``: in model units of ``unit``, else as written."""
        angle = self.omega * (t - self.start)
        if self.phase:
            angle = angle + self.phase
        wave = (self.amplitude * _factor(unit)) * np.sin(angle)
        if self.offset:
            wave = wave + self.offset * _factor(unit)
        return _from_start(t, self.start, wave)


@dataclass(frozen=True, init=False)
class SumOfSinesCommand:
    """``offset + sum_i amplitudes[i] sin(omegas[i] (t - start) + phases[i])`` from
    ``start`` on (0 before): a multisine, e.g. for a frequency response.

    Amplitudes and offset in the unit shown, as :class:`StepCommand`; omegas in rad/s,
    phases in rad (default all 0).
    """

    amplitudes: tuple[float, ...]
    omegas: tuple[float, ...]
    start: float
    phases: tuple[float, ...]
    offset: float

    def __init__(self, amplitudes, omegas, start, phases=None, offset=0.0):
        amplitudes, omegas = tuple(amplitudes), tuple(omegas)
        phases = (0.0,) * len(amplitudes) if phases is None else tuple(phases)
        if not amplitudes or not len(amplitudes) == len(omegas) == len(phases):
            raise NacgenError(f"SumOfSinesCommand: {len(amplitudes)} amplitudes, {len(omegas)} "
                              f"omegas and {len(phases)} phases (one or more, as many each)")
        for name, seq in (("amplitudes", amplitudes), ("omegas", omegas), ("phases", phases)):
            values = _numbers("SumOfSinesCommand", **{f"{name}[{i}]": v
                                                      for i, v in enumerate(seq)})
            object.__setattr__(self, name, tuple(values.values()))
        for name, value in _numbers("SumOfSinesCommand", start=start, offset=offset).items():
            object.__setattr__(self, name, value)

    def sample(self, t: np.ndarray, unit: Signal | None = None) -> np.ndarray:
        """The command at the times ``t``: in model units of ``unit``, else as written."""
        tau = np.asarray(t, dtype=float) - self.start
        wave = sum(a * np.sin(w * tau + p)
                   for a, w, p in zip(self.amplitudes, self.omegas, self.phases, strict=True))
        return _from_start(t, self.start, (wave + self.offset) * _factor(unit))


#: The frequency sweeps of :class:`ChirpCommand`.
SWEEPS = ("linear", "logarithmic")


@dataclass(frozen=True, init=False)
class ChirpCommand:
    """A swept sine: ``offset + amplitude * sin(phi(t - start))`` from ``start`` for
    ``duration`` s, its frequency going from ``omega_start`` to ``omega_end`` (rad/s),
    linearly in time or (``sweep="logarithmic"``) exponentially; 0 before, ``offset``
    after. Amplitude and offset in the unit shown, as :class:`StepCommand`.

    Linear: ``phi(tau) = w0 tau + (w1 - w0) tau^2 / (2 T)``; logarithmic:
    ``phi(tau) = w0 T / ln(w1 / w0) ((w1 / w0)^(tau / T) - 1)`` (T the duration).
    """

    amplitude: float
    omega_start: float
    omega_end: float
    start: float
    duration: float
    offset: float = 0.0
    sweep: str = "linear"

    def __init__(self, amplitude, omega_start, omega_end, start, duration, offset=0.0,
                 sweep="linear"):
        values = _numbers("ChirpCommand", amplitude=amplitude, omega_start=omega_start,
                          omega_end=omega_end, start=start, duration=duration, offset=offset)
        if not values["duration"] > 0:
            raise NacgenError(f"ChirpCommand: duration must be > 0, got {duration!r}")
        if sweep not in SWEEPS:
            raise NacgenError(f"ChirpCommand: sweep must be one of {', '.join(SWEEPS)}, got "
                              f"{sweep!r}")
        if sweep == "logarithmic" and not (values["omega_start"] > 0 and values["omega_end"] > 0):
            raise NacgenError("ChirpCommand: a logarithmic sweep needs omega_start and "
                              "omega_end > 0")
        for name, value in {**values, "sweep": sweep}.items():
            object.__setattr__(self, name, value)

    def phase(self, tau: np.ndarray) -> np.ndarray:
        """``phi(tau)``, rad, ``tau`` the time since the start (within the sweep)."""
        w0, w1, big_t = self.omega_start, self.omega_end, self.duration
        if self.sweep == "linear" or w0 == w1:
            return w0 * tau + (w1 - w0) * tau ** 2 / (2.0 * big_t)
        ratio = w1 / w0
        return w0 * big_t / math.log(ratio) * (ratio ** (tau / big_t) - 1.0)

    def sample(self, t: np.ndarray, unit: Signal | None = None) -> np.ndarray:
        """The command at the times ``t``: in model units of ``unit``, else as written."""
        tau = np.clip(np.asarray(t, dtype=float) - self.start, 0.0, self.duration)
        wave = np.where(tau < self.duration, self.amplitude * np.sin(self.phase(tau)), 0.0)
        return _from_start(t, self.start, (wave + self.offset) * _factor(unit))


@dataclass(frozen=True, init=False)
class PiecewiseCommand:
    """Piecewise-linear command through the points ``(times[i], values[i])`` (0 before the first).

    Between two points of different times the command is a ramp; two points at
    the same time make a step (the later one applies from that time on); after
    the last point its value is held. Values are in the unit shown, as
    :class:`StepCommand`. :func:`nacgen.montecarlo.command_signals.random_profile`
    draws such profiles (steps, holds and ramps) for Monte Carlo campaigns.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __init__(self, times, values):
        times, values = tuple(float(t) for t in times), tuple(float(v) for v in values)
        if not times or len(times) != len(values):
            raise NacgenError(f"PiecewiseCommand: {len(times)} times and {len(values)} values "
                              "(at least one point each)")
        if not all(map(math.isfinite, times + values)) \
                or any(b < a for a, b in zip(times, times[1:], strict=False)):
            raise NacgenError("PiecewiseCommand: times must be finite and non-decreasing, "
                              "values finite")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def sample(self, t: np.ndarray, unit: Signal | None = None) -> np.ndarray:
        """The command at the times ``t``: in model units of ``unit``, else as written."""
        times, values = np.array(self.times), np.array(self.values) * _factor(unit)
        t = np.asarray(t, dtype=float)
        i = np.searchsorted(times, t, side="right") - 1  # the last point at or before t
        nxt = np.minimum(i + 1, len(times) - 1)
        cur = np.maximum(i, 0)
        span = times[nxt] - times[cur]
        ramp = (i >= 0) & (nxt > cur) & (span > 0)
        frac = np.where(ramp, (t - times[cur]) / np.where(span > 0, span, 1.0), 0.0)
        out = values[cur] + frac * (values[nxt] - values[cur])
        return np.where(i < 0, 0.0, out)


@dataclass(frozen=True)
class Scale:
    """A runtime-parameter override as a factor on the design's default (``Scale(0.5)``)."""

    factor: float

    def __post_init__(self):
        if isinstance(self.factor, bool) or not isinstance(self.factor, (int, float)) \
                or not math.isfinite(self.factor):
            raise NacgenError(f"Scale({self.factor!r}): the factor must be a finite number")


@dataclass(frozen=True)
class Noise:
    """White measurement noise (standard deviations, in the outputs' units), seeded."""

    y_std: float
    ybar_std: float
    seed: int


#: The command types: what :attr:`Scenario.command` may be.
Command = StepCommand | SineCommand | SumOfSinesCommand | ChirpCommand | PiecewiseCommand

_SCENARIO_DOC = """One closed-loop run.

The numbers of the run (delay, input gain,
disturbances, unmodelled actuator...) are declared once, in
:mod:`nacgen.design.run_quantities`: None takes the true plant's value (the design file's
``[true_plant]``, else the declaration's default).

Attributes
----------
name, description : str
duration : float
    Simulated time, s.
command : StepCommand, SineCommand, SumOfSinesCommand, ChirpCommand or PiecewiseCommand
    The command y_c, in the unit shown of the plant's output.
nn, hedging : bool
    Network and hedging on or off (runtime parameters of the step).
params : dict
    Runtime-parameter overrides by name: a number, or :class:`Scale` for a
    factor on the design's default (``{"M_q_hat": Scale(0.5)}``; 0.1's
    ``"x0.5"`` strings still work, with a deprecation warning).
actuator : tuple or None
    ``(magnitude_limit, rate_limit)`` of the true actuator and of the
    hedge's estimate, if not the design's.
noise : Noise or None
    Measurement noise on y and ybar.
expect_healthy : bool
    False for a scenario that demonstrates a failure (the hedge switched off
    under tight limits): ``nacgen validate`` then does not fail when it is
    unhealthy.
plant_params : dict
    Overrides of the true plant's physical parameters by name (a number or a
    :class:`Scale` of the nominal value).
initial_state : tuple of float or None
    The true plant's state at t = 0 (model units, one entry per state; zeros by
    default). The controller starts at rest at the output this state gives.
window : float
    Score the last ``window`` s too (``rms_ideal_error_window``); 0 for none.

Run quantities (float or None: the true plant's; those after nacgen 0.2's are keywords)
---------------------------------------------------------------------------------------
"""


#: The scenario's fields besides its run quantities: name -> (type, field).
_FIELDS = {
    "name": (str, field()), "description": (str, field()), "duration": (float, field()),
    "command": (Command, field()), "nn": (bool, field(default=True)),
    "hedging": (bool, field(default=True)),
    "params": (dict[str, float | Scale], field(default_factory=dict)),
    "actuator": (tuple[float, float] | None, field(default=None)),
    "noise": (Noise | None, field(default=None)),
    "expect_healthy": (bool, field(default=True)),
    "plant_params": (dict[str, float | Scale], field(default_factory=dict)),
    "initial_state": (tuple[float, ...] | None, field(default=None)),
    "window": (float, field(default=0.0)),
}


def _scenario_fields() -> list[tuple]:
    """The fields of nacgen 0.2 in their positional order, then the later run quantities
    as keywords."""
    quantities = [q.name for q in run_quantities.own_fields("scenario")]
    order = [n for n in SCENARIO_POSITIONAL if n in _FIELDS or n in quantities]
    out = [(n, *_FIELDS[n]) if n in _FIELDS else (n, float | None, field(default=None))
           for n in order]
    return out + [(n, float | None, field(default=None, kw_only=True)) for n in quantities
                  if n not in order]


Scenario = make_dataclass("Scenario", _scenario_fields(), frozen=True)
Scenario.__module__ = __name__
Scenario.__doc__ = _SCENARIO_DOC + run_quantities.describe(run_quantities.own_fields("scenario"))


def repeat(command: StepCommand, period: float, count: int) -> StepCommand:
    """``command`` repeated ``count`` times, one period after another."""
    times = tuple(t + i * period for i in range(count) for t in command.times)
    return StepCommand(times, command.values * count)


def library(scenarios: list[Scenario]) -> dict[str, Scenario]:
    """Scenarios by name; a library must hold one called ``nominal``.

    Raises
    ------
    NacgenError
        An entry is not a Scenario, names repeat, or none is called ``nominal``.
    """
    for i, s in enumerate(scenarios):
        if not isinstance(s, Scenario):
            raise NacgenError(f"scenario library: entry {i} is {type(s).__name__}, not a "
                              "Scenario")
        if not (math.isfinite(s.duration) and s.duration > 0):
            raise NacgenError(f"scenario {s.name!r}: duration must be finite and > 0, got "
                              f"{s.duration!r}")
    out = {s.name: s for s in scenarios}
    if len(out) != len(scenarios) or "nominal" not in out:
        raise NacgenError("a scenario library needs unique names and one called 'nominal'")
    return out


def get_scenario(scenarios: dict[str, Scenario], name: str, nn: bool = True,
                 duration: float | None = None) -> Scenario:
    """The scenario called ``name`` of the library ``scenarios``.

    With ``nn`` False the network is switched off; ``duration`` replaces the
    scenario's length.
    """
    if name not in scenarios:
        raise NacgenError(f"unknown scenario {name!r} (known: {', '.join(scenarios)})")
    scenario = scenarios[name]
    if not nn:
        scenario = replace(scenario, nn=False)
    if duration is not None:
        scenario = replace(scenario, duration=duration)
    return scenario
