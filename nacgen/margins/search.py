"""Margins by search: scans and bisections of runs of the generated C closed loop.

* **Delay margin**: the largest *extra* input delay (beyond the design's own) with a
  run that passes :mod:`nacgen.margins.criterion`. Extra delays ``0, T_s, 2 T_s, ...``
  are scanned up to the longest delay the C driver holds, then the interval before
  the first failure is bisected down to the resolution (default T_s / 10: the C
  driver splits RK4 substeps, so a delay need not be a whole number of them).
* **Gain margins**: the smallest and largest factor on the true plant's input (its
  control effectiveness, ``input_gain``) with a passing run, scanned geometrically
  from 1 to :data:`GAIN_RANGE` and bisected to :data:`GAIN_RESOLUTION` (relative).

A scan finds the *first* failure along its grid, so a failure region that is not
monotonic is met at its first grid point, not wherever a bisection would land; a
pocket narrower than the grid step can be missed. The three searches advance in
lock-step: each round gathers the runs every search asks for (a chunk of
:data:`CHUNK` scan points each, or one bisection point each) into one call of the
C driver.

Every margin run is the scenario's run, its command then held (noise-free, without
the sinusoidal output disturbance) for ``hold`` seconds after its last change, so that
the growth and saturation tests see a settled loop. The default scenario ``margin`` is a
step to a tenth of the nominal command's peak at 0.5 s, unless the design's library
defines one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from nacgen import limits
from nacgen.errors import NacgenError
from nacgen.margins.criterion import Criterion, Reference, Verdict, judge, reference
from nacgen.margins.loop import LinearMargins, linear_margins, run_delay
from nacgen.plant.discrete import MAX_DELAY_SUBSTEPS, split_delay
from nacgen.simulation.health import ideal_response
from nacgen.simulation.scenarios import Scenario, StepCommand
from nacgen.simulation.setup import MAX_RUN_STEPS, RunSetup, run_setup

#: Name of the margin probe scenario.
PROBE = "margin"
#: The probe's step: this share of the nominal command's peak, at this time (s).
PROBE_SHARE, PROBE_START = 0.1, 0.5
#: Default time the command is held after its last change, s.
HOLD = 60.0
#: Scanned factors on the plant's input, and the scan's ratio between neighbours.
GAIN_RANGE = (0.01, 100.0)
GAIN_STEP = 2.0 ** (1 / 12)
#: Relative width to which a gain margin is bisected.
GAIN_RESOLUTION = 0.002
#: Delay resolution as a share of the sample time.
DELAY_RESOLUTION_SHARE = 0.1
#: Scan points each search contributes to one C call.
CHUNK = 32

#: A search: yields the values it wants run, receives whether each passed, returns
#: ``(last passing value, first failing value or None)``.
Search = Generator[list[float], list[bool], tuple[float, float | None]]


def scan_then_bisect(grid: Sequence[float], resolution: float, relative: bool = False,
                     chunk: int = CHUNK) -> Search:
    """The first failure along ``grid`` (``grid[0]``, the design point, passed), bisected.

    Bisection is geometric when ``relative`` (then ``resolution`` bounds
    ``max/min - 1``), else arithmetic (``|bad - good| <= resolution``).
    """
    good = float(grid[0])
    for start in range(1, len(grid), chunk):
        values = [float(v) for v in grid[start:start + chunk]]
        passed = yield values
        for value, ok in zip(values, passed, strict=True):
            if not ok:
                bad = value
                while (max(good, bad) / min(good, bad) - 1 if relative
                       else abs(bad - good)) > resolution:
                    mid = math.sqrt(good * bad) if relative else 0.5 * (good + bad)
                    if mid in (good, bad):  # as fine as doubles go
                        break
                    (ok_mid,) = yield [mid]
                    good, bad = (mid, bad) if ok_mid else (good, mid)
                return good, bad
            good = value
    return good, None


def run_searches(searches: dict[str, Search],
                 evaluate: Callable[[list[tuple[str, float]]], list[bool]]
                 ) -> dict[str, tuple[float, float | None]]:
    """Advance every search in lock-step, one ``evaluate`` call per round.

    ``evaluate`` gets the ``(search name, value)`` pairs of a round and returns
    whether each passed.
    """
    results: dict[str, tuple[float, float | None]] = {}
    asks: dict[str, list[float]] = {}

    def advance(name: str, answer) -> None:
        try:
            asks[name] = searches[name].send(answer)
        except StopIteration as stop:
            results[name] = stop.value
            asks.pop(name, None)

    for name in searches:
        advance(name, None)
    while asks:
        pairs = [(name, v) for name, values in asks.items() for v in values]
        passed = evaluate(pairs)
        answers: dict[str, list[bool]] = {}
        for (name, _), ok in zip(pairs, passed, strict=True):
            answers.setdefault(name, []).append(bool(ok))
        for name in list(asks):
            advance(name, answers[name])
    return results


def probe_scenario(prepared, nn: bool) -> Scenario:
    """The default margin scenario: the design's ``margin`` scenario if it has one, else
    the nominal one's settings with a step to :data:`PROBE_SHARE` of its command's peak
    at :data:`PROBE_START` s, no noise (small, for nonlinear plants: their margins
    depend on the amplitude)."""
    if PROBE in prepared.scenarios:
        return prepared.scenario(PROBE, nn=nn)
    nominal = prepared.scenario("nominal", nn=nn)
    ts = prepared.spec.sample_time
    t = np.arange(max(1, int(round(nominal.duration / ts)))) * ts
    peak = float(np.max(np.abs(nominal.command.sample(t))))
    step = float(f"{PROBE_SHARE * peak:.3g}") if peak > 0 else 1.0
    unit = prepared.output.unit
    return replace(nominal, name=PROBE, duration=PROBE_START + ts, noise=None,
                   command=StepCommand((0.0, PROBE_START), (0.0, step)),
                   description=f"a {step:g}{' ' + unit if unit else ''} step at "
                   f"{PROBE_START:g} s ({PROBE_SHARE:g} of the nominal peak)")


def held(run: RunSetup, hold: float, sample_time: float) -> tuple[RunSetup, int]:
    """``run`` with its last command held, noise-free, for ``hold`` s after its last change,
    without its sinusoidal output disturbance (like the noise, a signal from outside the
    loop, whose steady oscillation the growth rule would misread); the rest of the true
    plant (actuator, delay, gain, bias) stays.

    Returns the run and the sample of the last change (the hold's start).

    Raises
    ------
    NacgenError
        The run would exceed :data:`~nacgen.simulation.setup.MAX_RUN_STEPS`.
    """
    changes = np.flatnonzero(np.diff(run.y_c) != 0)
    start = int(changes[-1]) + 1 if changes.size else 0
    steps = max(run.steps, start + int(round(hold / sample_time)))
    if steps > MAX_RUN_STEPS:
        raise NacgenError(f"a margin run of {steps} samples exceeds {MAX_RUN_STEPS}: "
                          "shorten the hold or the scenario")
    extra = steps - run.steps
    return replace(run, steps=steps, t=np.arange(steps) * sample_time,
                   y_c=np.concatenate([run.y_c, np.full(extra, run.y_c[-1])]),
                   noise=np.concatenate([run.noise, np.zeros((extra, run.noise.shape[1]))]),
                   output_disturbance_amplitude=0.0), start


@dataclass(frozen=True)
class Point:
    """One margin run: ``kind`` ``delay`` (extra delay, s) or ``gain`` (factor)."""

    kind: str
    value: float
    verdict: Verdict


class MarginRuns:
    """Runs of one scenario at other delays and gains, judged against the reference run.

    Parameters
    ----------
    prepared : PreparedDesign
    scenario : Scenario
    hold : float
        Seconds the command is held after its last change.
    criterion : Criterion
    runner : CRunner
        The generated C closed loop.

    Raises
    ------
    NacgenError
        The reference run (the design's own delay and gain) fails the criterion.
    """

    def __init__(self, prepared, scenario: Scenario, hold: float, criterion: Criterion,
                 runner):
        self.prepared, self.scenario, self.criterion, self.runner = (prepared, scenario,
                                                                     criterion, runner)
        spec = prepared.spec
        self.base, self.hold_start = held(run_setup(spec, prepared.plant, prepared.step,
                                                    scenario), hold, spec.sample_time)
        self.own_delay = run_delay(prepared, self.base)
        self.points: list[Point] = []
        (history,) = runner.run_setups([self.base])
        self.y_ideal = ideal_response(prepared.linear.reference_model, self.base.y_c,
                                      float(history.y[0]))
        own = judge(history, self.y_ideal, self.hold_start, None, criterion)
        if own.failed:
            raise NacgenError(f"scenario {scenario.name!r} fails at the design's own delay "
                              f"and gain ({'; '.join(own.reasons)}): margins need a "
                              "reference run that passes; choose another scenario")
        self.reference: Reference = reference(history, self.y_ideal)
        self.runs = 1

    @property
    def longest_extra_delay(self) -> float:
        """The longest extra delay the C driver holds, s."""
        h = self.prepared.spec.sample_time / self.prepared.spec.plant_substeps
        return MAX_DELAY_SUBSTEPS * h - self.own_delay

    def setup(self, kind: str, value: float) -> RunSetup:
        """The base run with ``value`` s of extra delay (``delay``) or ``value`` times
        its input gain (``gain``)."""
        if kind == "gain":
            return replace(self.base, input_gain=self.base.input_gain * value)
        spec = self.prepared.spec
        whole, fraction = split_delay(self.own_delay + value, spec.sample_time,
                                      spec.plant_substeps, "margin run: input delay")
        return replace(self.base, delay_substeps=whole, delay_fraction=fraction)

    def evaluate(self, points: list[tuple[str, float]]) -> list[Verdict]:
        """Run ``(kind, value)`` points in one C call and judge them."""
        histories = self.runner.run_setups([self.setup(k, v) for k, v in points])
        verdicts = [judge(h, self.y_ideal, self.hold_start, self.reference, self.criterion)
                    for h in histories]
        self.points += [Point(k, v, verdict) for (k, v), verdict
                        in zip(points, verdicts, strict=True)]
        self.runs += len(points)
        return verdicts


@dataclass(frozen=True)
class MarginResult:
    """The margins of one design and scenario.

    Brackets are ``(last passing value, first failing value)``; a failing value of
    None means none failed within the scanned range.

    Attributes
    ----------
    design : str
    scenario : Scenario
    criterion : Criterion
    hold_s, run_s : float
        The hold after the command's last change, and the length of every run.
    own_delay_s : float
        The design's own input delay (the scenario's).
    delay : tuple
        Extra delay, s.
    delay_range : tuple of float
        Extra delays scanned, s.
    resolution_s : float
    gain_low, gain_high : tuple
        Factors on the plant's input, below and above 1.
    gain_range : tuple of float
    gain_resolution : float
        Relative.
    reference : Reference
        Of the run at the design's own delay and gain (model units).
    points : list of Point
        Every run, in the order run.
    linear : LinearMargins or None
        The linear loop's margins (network off only).
    runs : int
    wall_s : float
        Of the search: the C runs and their verdicts (and building or loading the C
        when no runner was given).
    """

    design: str
    scenario: Scenario
    criterion: Criterion
    hold_s: float
    run_s: float
    own_delay_s: float
    delay: tuple[float, float | None]
    delay_range: tuple[float, float]
    resolution_s: float
    gain_low: tuple[float, float | None]
    gain_high: tuple[float, float | None]
    gain_range: tuple[float, float]
    gain_resolution: float
    reference: Reference
    points: list[Point]
    linear: LinearMargins | None
    runs: int
    wall_s: float


def delay_resolution(resolution: float | None, sample_time: float) -> float:
    """The delay resolution to bisect to: ``resolution``, by default a tenth of the sample
    time.

    Raises
    ------
    NacgenError
        Not a finite number of at least :data:`nacgen.limits.MIN_RESOLUTION_SHARE` times
        the sample time (a finer bisection only repeats the same runs: it would not end).
    """
    if resolution is None:
        return DELAY_RESOLUTION_SHARE * sample_time
    finest = limits.MIN_RESOLUTION_SHARE * sample_time
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float)) \
            or not (math.isfinite(resolution) and resolution >= finest):
        raise NacgenError(f"--resolution {resolution!r}: give at least {finest:g} s "
                          f"({limits.MIN_RESOLUTION_SHARE:g} of the sample time {sample_time:g} "
                          "s; finer only repeats the same runs)")
    return float(resolution)


def margins(prepared, scenario: str = PROBE, nn: bool = True, factor: float = 3.0,
            hold: float = HOLD, resolution: float | None = None, runner=None,
            criterion: Criterion | None = None) -> MarginResult:
    """Delay and gain margins of ``prepared`` for ``scenario`` (network on or off).

    Parameters
    ----------
    prepared : PreparedDesign
    scenario : str
        A scenario of the design's library, or ``margin`` (:func:`probe_scenario`).
    nn : bool
        Network on; off also computes the linear loop's margins.
    factor : float
        The error limit of the criterion (multiple of the reference run's).
    hold : float
        Seconds the command is held after its last change.
    resolution : float, optional
        Of the delay margin, s (default a tenth of the sample time).
    runner : CRunner, optional
        Default: the design's generated C (compiled when needed).
    criterion : Criterion, optional
        Replaces the default criterion with ``factor``.
    """
    from nacgen import pipeline

    start = time.perf_counter()
    ts = prepared.spec.sample_time
    resolution = delay_resolution(resolution, ts)
    chosen = probe_scenario(prepared, nn) if scenario == PROBE else \
        prepared.scenario(scenario, nn=nn)
    criterion = criterion or Criterion(factor=factor)
    runs = MarginRuns(prepared, chosen, hold, criterion, runner or pipeline.c_runner(prepared))
    longest = runs.longest_extra_delay
    delays = np.append(ts * np.arange(int(math.ceil(longest / ts - 1e-9))), longest)
    n_up = int(math.ceil(math.log(GAIN_RANGE[1]) / math.log(GAIN_STEP)))
    n_down = int(math.ceil(-math.log(GAIN_RANGE[0]) / math.log(GAIN_STEP)))
    ups = np.minimum(GAIN_STEP ** np.arange(n_up + 1), GAIN_RANGE[1])
    downs = np.maximum(GAIN_STEP ** -np.arange(n_down + 1), GAIN_RANGE[0])
    kinds = {"delay": "delay", "gain_low": "gain", "gain_high": "gain"}
    found = run_searches(
        {"delay": scan_then_bisect(delays, resolution),
         "gain_low": scan_then_bisect(downs, GAIN_RESOLUTION, relative=True),
         "gain_high": scan_then_bisect(ups, GAIN_RESOLUTION, relative=True)},
        lambda pairs: [not v.failed for v in runs.evaluate([(kinds[n], x) for n, x in pairs])])
    search_s = time.perf_counter() - start
    linear = None if chosen.nn else linear_margins(prepared, runs.base)
    return MarginResult(
        design=prepared.spec.name, scenario=chosen, criterion=criterion, hold_s=hold,
        run_s=runs.base.steps * ts, own_delay_s=runs.own_delay, delay=found["delay"],
        delay_range=(0.0, float(longest)), resolution_s=resolution,
        gain_low=found["gain_low"], gain_high=found["gain_high"], gain_range=GAIN_RANGE,
        gain_resolution=GAIN_RESOLUTION, reference=runs.reference, points=runs.points,
        linear=linear, runs=runs.runs, wall_s=search_s)
