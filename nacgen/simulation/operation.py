"""Scenario classes of realistic operation, added to every design's library.

From the design file's ``[operation]`` section (:class:`~nacgen.design.spec.OperationSpec`),
sized from the plant itself (:func:`sizing`: the linearised plant's exact-tracking limits
capped by the *true* plant's steady-state reach, :func:`~nacgen.simulation.feasibility.dc_reach`),
so a new plant gets them without writing them:

* ``hold-tracked-<p>%``: sustained steps of p % of the largest hold the plant can follow
  exactly for the whole hold within the actuator limits (:mod:`nacgen.simulation.feasibility`),
  capped by the true plant's DC reach, scored over their last ``hold_window`` s;
* ``hold-dc-<p>%``: a step of p % of the true plant's DC limit, beyond the trackable one when
  the plant has a right-half-plane zero: held only by giving up tracking for a while; it
  must stay healthy and on the command's side of zero;
* ``hold-infeasible``: beyond the DC limit (``infeasible_hold``, or four times the DC limit):
  the actuator saturates; it must stay healthy and never on the wrong side of zero;
* ``recover-0`` and ``recover-<p>%``: a command beyond reach (``recover_level``, or twice the
  DC limit) held ``recover_hold`` s, so that the actuator saturates for long, then returned
  within reach (to 0, and to p % of the trackable hold) for ``recover_after`` s, scored over
  the last ``recover_window`` s against y_ideal: a loop that lets go of a saturated phase
  recovers; one that latched up stays at its limit (:func:`~nacgen.simulation.health.latch_up`);
* ``sine-crossover`` and ``sine-actuator``: sines near the loop's critical gain crossover
  (where the linear loop with the network off has its smallest delay margin) and near
  ``sine_actuator_factor`` times the true actuator's bandwidth (when the plant has an
  unmodelled actuator), each with the output amplitude the actuator can drive there
  (:func:`sine_amplitude`), for ``sine_duration`` s: the frequencies where adaptation meets
  unmodelled dynamics and drifts;
* ``noise-<i>``: the nominal command with white noise on y (and ybar) at each level;
* ``random-long``: random steps within +-``random_amplitude``, each held for a random time;
* ``delay-near-margin``: the nominal command with a true input delay of ``delay`` s.

``exclude`` leaves classes out by name pattern; ``known_unhealthy`` keeps them, judged as
ever, but expected unhealthy (a limitation the design file states: validate reports the
runs and their reasons and does not fail on them). Every scenario's description says what
it is and what it was sized from.
"""

from __future__ import annotations

import fnmatch
import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from nacgen.design.linear import ReferenceModel
from nacgen.design.spec import DesignSpec, OperationSpec
from nacgen.errors import DesignFileError, NacgenWarning
from nacgen.plant.model import Plant, Signal
from nacgen.simulation.feasibility import (
    REACH_SPAN,
    HoldLimits,
    dc_reach,
    frequency_gain,
    hold_limits,
    saturated_escape,
)
from nacgen.simulation.scenarios import Noise, Scenario, SineCommand, StepCommand

#: The first command of every hold and random sequence comes at this time, s.
START = 1.0
#: The infeasible hold's default: this many times the DC limit.
INFEASIBLE_FACTOR = 4.0
#: The recover classes' default level beyond reach: this many times the DC limit.
RECOVER_FACTOR = 2.0
#: A tracked hold is at most this share of the true plant's DC reach.
HOLD_REACH = 0.9
#: A sine class's command amplitude is at most this many times the nominal command's peak.
SINE_COMMAND_CAP = 10.0
#: The sine classes (:func:`sines`), each when its frequency is known.
SINE_CLASSES = ("sine-crossover", "sine-actuator")
#: The sines start after this many seconds (the loop at rest first).
SINE_START = 1.0


@dataclass(frozen=True)
class Sizing:
    """What the classes are sized from, in the output's model unit.

    Attributes
    ----------
    limits : HoldLimits
        The linearised plant's exact-tracking limits (:func:`hold_limits`), with ``tracked``
        capped at :data:`HOLD_REACH` of the true DC limit and ``dc`` the true DC limit.
    linear_dc : float
        The linearised plant's DC limit, ``|G(0)| magnitude_limit``.
    capped : bool
        The true plant held every output the search tried (``dc`` is a lower bound: it has
        no DC limit within :data:`~nacgen.simulation.feasibility.REACH_SPAN` linear ones).
    crossover : float or None
        The loop's critical gain crossover, rad/s (None: not known).
    actuator_bandwidth : float or None
        The true plant's unmodelled actuator bandwidth, rad/s (None: none).
    actuator_damping : float
        Its damping ratio.
    escapes : bool
        The true plant escapes in finite time with its input held at a limit
        (:func:`~nacgen.simulation.feasibility.saturated_escape`): no class beyond reach.
    """

    limits: HoldLimits
    linear_dc: float
    capped: bool = False
    crossover: float | None = None
    actuator_bandwidth: float | None = None
    actuator_damping: float = 0.7
    escapes: bool = False


def limits(spec: DesignSpec, plant: Plant, rm: ReferenceModel) -> HoldLimits:
    """The hold limits of the linearised plant for the design's holds (model units)."""
    op = spec.operation
    return hold_limits(plant, rm, op.hold_duration - START, spec.actuator.magnitude_limit,
                       spec.actuator.rate_limit, spec.sample_time)


def sizing(spec: DesignSpec, plant: Plant, rm: ReferenceModel, crossover: float | None = None,
           actuator: tuple[float, float] | None = None) -> Sizing:
    """The :class:`Sizing` of the design's classes: the linear limits checked on the true
    plant; ``actuator`` is the unmodelled actuator's ``(bandwidth, damping)``, if any."""
    lin = limits(spec, plant, rm)
    true_dc = dc_reach(plant, spec.actuator.magnitude_limit)
    capped = replace(lin, tracked=min(lin.tracked, HOLD_REACH * true_dc), dc=true_dc)
    # (a plant that holds every output searched has no DC limit: the levels beyond it are
    # then sized on the search's span, see ``beyond``)
    bandwidth, damping = actuator if actuator else (None, 0.7)
    op = spec.operation
    escapes = saturated_escape(plant, spec.actuator.magnitude_limit,
                               max(op.hold_duration, op.recover_hold), spec.sample_time)
    return Sizing(capped, lin.dc, true_dc >= REACH_SPAN * lin.dc * (1 - 1e-9), crossover,
                  bandwidth, damping, escapes)


def _unit(output: Signal) -> str:
    return f" {output.unit}" if output.unit else ""


def _hold(name: str, amplitude: float, op: OperationSpec, output: Signal, what: str,
          healthy: bool = True) -> Scenario:
    shown = output.shown(amplitude)
    return Scenario(name, f"hold {shown:.3g}{_unit(output)} from {START:g} s for "
                    f"{op.hold_duration:g} s ({what})", op.hold_duration,
                    StepCommand((0.0, START), (0.0, shown)), window=op.hold_window,
                    expect_healthy=healthy)


def _dc_text(size: Sizing, output: Signal) -> str:
    """The true DC limit as text."""
    dc = f"{output.shown(size.limits.dc):.3g}{_unit(output)}"
    return f"the true plant holds at least {dc}" if size.capped else \
        f"the true plant's DC limit {dc}"


def beyond(size: Sizing, factor: float) -> tuple[float, str]:
    """A level ``factor`` times the DC limit, and what it does; for a plant with no DC limit
    found (:attr:`Sizing.capped`), the search's span itself, large enough to saturate the
    actuator in its transient."""
    if size.capped:
        return size.limits.dc, "saturates in the transient"
    return factor * size.limits.dc, "saturates"


def holds(op: OperationSpec, size: Sizing, output: Signal) -> list[Scenario]:
    """The hold classes: trackable fractions, a DC-only one and an infeasible one."""
    lim = size.limits
    out = [_hold(f"hold-tracked-{100 * f:g}%", f * lim.tracked, op, output,
                 f"{100 * f:g} % of the largest hold followed exactly within the actuator "
                 f"limits, {output.shown(lim.tracked):.3g}{_unit(output)}")
           for f in op.hold_fractions]
    if op.dc_hold_fraction > 0 and op.dc_hold_fraction * lim.dc > lim.tracked \
            and not size.capped:
        out.append(_hold(f"hold-dc-{100 * op.dc_hold_fraction:g}%", op.dc_hold_fraction * lim.dc,
                         op, output, f"{100 * op.dc_hold_fraction:g} % of {_dc_text(size, output)}"
                         ", beyond the trackable hold"))
    if size.escapes and not op.infeasible_hold:  # beyond reach is beyond recovery there
        return out
    if op.infeasible_hold:
        level = output.model(op.infeasible_hold)
        side = "beyond" if level > lim.dc else "within"
        what = f"[operation] infeasible_hold, {side} {_dc_text(size, output)}"
    else:
        level, does = beyond(size, INFEASIBLE_FACTOR)
        times = "" if size.capped else f"{INFEASIBLE_FACTOR:g}x "
        what = f"{times}{_dc_text(size, output)}: {does}"
    out.append(_hold("hold-infeasible", level, op, output, what))
    return out


def recover(op: OperationSpec, size: Sizing, output: Signal) -> list[Scenario]:
    """The recover classes: beyond reach for ``recover_hold`` s, then back within reach."""
    lim = size.limits
    if size.escapes and not op.recover_level:  # beyond reach is beyond recovery there
        return []
    level, does = beyond(size, RECOVER_FACTOR)
    high = op.recover_level if op.recover_level else output.shown(level)
    back = START + op.recover_hold
    duration = back + op.recover_after
    unit = _unit(output)
    levels = [("recover-0", 0.0, "to 0")]
    if op.recover_fraction > 0:
        level = output.shown(op.recover_fraction * lim.tracked)
        levels.append((f"recover-{100 * op.recover_fraction:g}%", level,
                       f"to {level:.3g}{unit}, {100 * op.recover_fraction:g} % of the "
                       "trackable hold"))
    return [Scenario(name, f"{high:.3g}{unit} from {START:g} s for {op.recover_hold:g} s "
                     f"({_dc_text(size, output)}: {does}), then {what} for "
                     f"{op.recover_after:g} s", duration,
                     StepCommand((0.0, START, back), (0.0, high, low)),
                     window=op.recover_window) for name, low, what in levels]


def sine_amplitude(plant: Plant, rm: ReferenceModel, omega: float, magnitude_limit: float,
                   rate_limit: float, fraction: float, cap: float, bandwidth: float = 0.0,
                   damping: float = 0.7) -> float:
    """The command amplitude of a sine at ``omega`` (model units of y).

    The reference model passes ``|T(j omega)|`` of it; the linearised true plant's output
    amplitude per unit input there is ``|G(j omega)|`` (with the unmodelled actuator of
    ``bandwidth`` and ``damping`` in series, if any); the actuator drives at most
    ``min(magnitude_limit, rate_limit / omega)`` of input amplitude. The reference's
    amplitude is ``fraction`` of what the actuator can drive, the command's amplitude that
    over ``|T|``, at most ``cap``.
    """
    gain = frequency_gain(plant, omega, bandwidth, damping)
    b = rm.b[:, :1]
    c = np.zeros((1, rm.a.shape[0]))
    c[0, 0] = 1.0
    t = abs(complex((c @ np.linalg.solve(1j * omega * np.eye(rm.a.shape[0]) - rm.a, b))[0, 0]))
    drive = fraction * min(magnitude_limit, rate_limit / omega) * gain
    return float(min(drive / t, cap)) if t > 0 else 0.0


def sines(spec: DesignSpec, plant: Plant, rm: ReferenceModel, size: Sizing, peak: float
          ) -> list[Scenario]:
    """The sine classes at the crossover and near the actuator bandwidth (each when known)."""
    op, output = spec.operation, plant.output_signal
    if op.sine_duration <= 0:
        return []
    nyquist = math.pi / spec.sample_time
    wanted = [("sine-crossover", size.crossover, "at the loop's critical crossover")]
    if size.actuator_bandwidth:
        wanted.append(("sine-actuator", op.sine_actuator_factor * size.actuator_bandwidth,
                       f"at {op.sine_actuator_factor:g}x the actuator bandwidth "
                       f"{size.actuator_bandwidth:.3g} rad/s"))
    out = []
    for name, omega, where in wanted:
        if not omega or not 0 < omega < 0.5 * nyquist:
            continue
        amplitude = sine_amplitude(plant, rm, omega, spec.actuator.magnitude_limit,
                                   spec.actuator.rate_limit, op.sine_fraction,
                                   SINE_COMMAND_CAP * peak, size.actuator_bandwidth or 0.0,
                                   size.actuator_damping)
        shown = output.shown(amplitude)
        out.append(Scenario(name, f"{shown:.3g}{_unit(output)} sine at {omega:.3g} rad/s "
                            f"({where}; {100 * op.sine_fraction:g} % of the output the "
                            f"actuator drives there) from {SINE_START:g} s", op.sine_duration,
                            SineCommand(shown, omega, SINE_START)))
    return out


def noise(op: OperationSpec, nominal: Scenario, output: Signal) -> list[Scenario]:
    """The nominal command with white measurement noise at each level of ``op.noise_y``."""
    out = []
    for i, level in enumerate(op.noise_y, start=1):
        ybar = op.noise_ybar[i - 1] if op.noise_ybar else 0.0
        out.append(replace(nominal, name=f"noise-{i}",
                           noise=Noise(output.model(level), ybar, op.noise_seed + i),
                           description=f"nominal with white noise: {level:g}{_unit(output)} "
                           f"on y, {ybar:g} on ybar (seed {op.noise_seed + i})"))
    return out


def random_steps(op: OperationSpec) -> StepCommand:
    """Random steps within +-``random_amplitude``, each held U(dwell) s, from START on."""
    rng = np.random.default_rng(op.random_seed)
    times, values, t = [0.0], [0.0], START
    while t < op.random_duration:
        times.append(t)
        values.append(float(rng.uniform(-op.random_amplitude, op.random_amplitude)))
        t += float(rng.uniform(*op.random_dwell))
    return StepCommand(times, values)


def command_peak(scenario: Scenario, sample_time: float, output: Signal) -> float:
    """``max |y_c|`` of a scenario's command (model units)."""
    t = np.arange(int(round(scenario.duration / sample_time))) * sample_time
    return float(np.max(np.abs(scenario.command.sample(t, output)), initial=0.0))


def operating_scenarios(spec: DesignSpec, plant: Plant, rm: ReferenceModel,
                        nominal: Scenario, size: Sizing | None = None) -> list[Scenario]:
    """Every class of the module docstring that ``spec.operation`` asks for, sized by
    ``size`` (:func:`sizing` of the design when None, without crossover or actuator)."""
    op, output = spec.operation, plant.output_signal
    size = size if size is not None else sizing(spec, plant, rm)
    if size.escapes and not (op.infeasible_hold and op.recover_level):
        warnings.warn(f"{spec.name}: the true plant escapes in finite time with its input held "
                      "at the magnitude limit: the classes beyond reach (hold-infeasible, "
                      "recover-*) are left out ([operation] infeasible_hold and recover_level "
                      "put them back at a level you choose)", NacgenWarning, stacklevel=2)
    peak = command_peak(nominal, spec.sample_time, output)
    out = holds(op, size, output) + recover(op, size, output) \
        + sines(spec, plant, rm, size, peak) + noise(op, nominal, output)
    if op.random_amplitude > 0:
        out.append(Scenario("random-long", f"random steps within +-{op.random_amplitude:g}"
                            f"{_unit(output)}, each held {op.random_dwell[0]:g}-"
                            f"{op.random_dwell[1]:g} s (seed {op.random_seed})",
                            op.random_duration, random_steps(op)))
    if op.delay > 0:
        out.append(replace(nominal, name="delay-near-margin", input_delay=op.delay,
                           description=f"nominal with a true input delay of {op.delay:g} s"))
    names = [s.name for s in out] + [n for n in SINE_CLASSES if n not in {s.name for s in out}]
    unmatched = [p for p in op.known_unhealthy  # (the sines may be unsized here: no margins)
                 if not any(fnmatch.fnmatchcase(n, p) for n in names)]
    if unmatched:
        raise DesignFileError(f"operation.known_unhealthy: {', '.join(map(repr, unmatched))} "
                              f"match no class (the classes: {', '.join(names)})")
    return [_known(s, op.known_unhealthy) for s in out
            if not any(fnmatch.fnmatchcase(s.name, p) for p in op.exclude)]


def known_by(name: str, patterns: tuple[str, ...]) -> list[str]:
    """The ``[operation] known_unhealthy`` patterns that name scenario ``name``."""
    return [p for p in patterns if fnmatch.fnmatchcase(name, p)]


def _known(scenario: Scenario, patterns: tuple[str, ...]) -> Scenario:
    """``scenario`` expected unhealthy when a ``known_unhealthy`` pattern names it."""
    if not known_by(scenario.name, patterns):
        return scenario
    return replace(scenario, expect_healthy=False,
                   description=f"{scenario.description} [known unhealthy: the design file's "
                   "[operation] known_unhealthy]")
