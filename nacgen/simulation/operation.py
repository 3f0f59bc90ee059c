"""Scenario classes of realistic operation, added to every design's library.

From the design file's ``[operation]`` section (:class:`~nacgen.design.spec.OperationSpec`),
sized from the plant itself, so a new plant gets them without writing them:

* ``hold-tracked-<p>%``: sustained steps of p % of the largest hold the plant can follow
  exactly for the whole hold within the actuator limits (:mod:`nacgen.simulation.feasibility`),
  scored over their last ``hold_window`` s;
* ``hold-dc-<p>%``: a step of p % of the DC limit (``magnitude_limit * |G(0)|``), beyond the
  trackable one when the plant has a right-half-plane zero: held only by giving up tracking
  for a while; it must stay healthy and on the command's side of zero;
* ``hold-infeasible``: beyond the DC limit (``infeasible_hold``, or four times the DC limit):
  the actuator saturates; it must stay healthy and never on the wrong side of zero;
* ``noise-<i>``: the nominal command with white noise on y (and ybar) at each level;
* ``random-long``: random steps within +-``random_amplitude``, each held for a random time;
* ``delay-near-margin``: the nominal command with a true input delay of ``delay`` s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from nacgen.design.linear import ReferenceModel
from nacgen.design.spec import DesignSpec, OperationSpec
from nacgen.plant.model import Plant, Signal
from nacgen.simulation.feasibility import HoldLimits, hold_limits
from nacgen.simulation.scenarios import Noise, Scenario, StepCommand

#: The first command of every hold and random sequence comes at this time, s.
START = 1.0
#: The infeasible hold's default: this many times the DC limit.
INFEASIBLE_FACTOR = 4.0


def limits(spec: DesignSpec, plant: Plant, rm: ReferenceModel) -> HoldLimits:
    """The hold limits of the design's plant for its holds (model units)."""
    op = spec.operation
    return hold_limits(plant, rm, op.hold_duration - START, spec.actuator.magnitude_limit,
                       spec.actuator.rate_limit, spec.sample_time)


def _hold(name: str, amplitude: float, op: OperationSpec, output: Signal, what: str,
          healthy: bool = True) -> Scenario:
    shown = output.shown(amplitude)
    unit = f" {output.unit}" if output.unit else ""
    return Scenario(name, f"hold {shown:.3g}{unit} from {START:g} s for {op.hold_duration:g} s "
                    f"({what})", op.hold_duration, StepCommand((0.0, START), (0.0, shown)),
                    window=op.hold_window, expect_healthy=healthy)


def holds(op: OperationSpec, lim: HoldLimits, output: Signal) -> list[Scenario]:
    """The hold classes: trackable fractions, a DC-only one and an infeasible one."""
    out = [_hold(f"hold-tracked-{100 * f:g}%", f * lim.tracked, op, output,
                 f"{100 * f:g} % of the largest exactly trackable hold") for f in op.hold_fractions]
    if op.dc_hold_fraction > 0 and op.dc_hold_fraction * lim.dc > lim.tracked:
        out.append(_hold(f"hold-dc-{100 * op.dc_hold_fraction:g}%", op.dc_hold_fraction * lim.dc,
                         op, output, f"{100 * op.dc_hold_fraction:g} % of the DC limit, beyond "
                         "the trackable hold"))
    infeasible = output.model(op.infeasible_hold) if op.infeasible_hold else \
        INFEASIBLE_FACTOR * lim.dc
    out.append(_hold("hold-infeasible", infeasible, op, output,
                     f"beyond the DC limit {output.shown(lim.dc):.3g}: saturates"))
    return out


def noise(op: OperationSpec, nominal: Scenario, output: Signal) -> list[Scenario]:
    """The nominal command with white measurement noise at each level of ``op.noise_y``."""
    out = []
    for i, level in enumerate(op.noise_y, start=1):
        ybar = op.noise_ybar[i - 1] if op.noise_ybar else 0.0
        unit = f" {output.unit}" if output.unit else ""
        out.append(replace(nominal, name=f"noise-{i}",
                           noise=Noise(output.model(level), ybar, op.noise_seed + i),
                           description=f"nominal with white noise: {level:g}{unit} on y, "
                           f"{ybar:g} on ybar (seed {op.noise_seed + i})"))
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


def operating_scenarios(spec: DesignSpec, plant: Plant, rm: ReferenceModel,
                        nominal: Scenario) -> list[Scenario]:
    """Every class of the module docstring that ``spec.operation`` asks for."""
    op, output = spec.operation, plant.output_signal
    out = holds(op, limits(spec, plant, rm), output) + noise(op, nominal, output)
    if op.random_amplitude > 0:
        unit = f" {output.unit}" if output.unit else ""
        out.append(Scenario("random-long", f"random steps within +-{op.random_amplitude:g}{unit}"
                            f", each held {op.random_dwell[0]:g}-{op.random_dwell[1]:g} s "
                            f"(seed {op.random_seed})", op.random_duration, random_steps(op)))
    if op.delay > 0:
        out.append(replace(nominal, name="delay-near-margin", input_delay=op.delay,
                           description=f"nominal with a true input delay of {op.delay:g} s"))
    return out
