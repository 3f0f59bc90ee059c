"""What one closed-loop run needs besides the controller: a frozen :class:`RunSetup`.

Both runners (the Python loop of :mod:`nacgen.simulation.closed_loop` and the
generated C drivers of :mod:`nacgen.simulation.batch`) start from the same
setup, so they simulate the same run.
"""

from __future__ import annotations

import math
from dataclasses import make_dataclass, replace

import numpy as np

from nacgen import limits
from nacgen.compat import scale_string
from nacgen.controller.step import ControllerStep
from nacgen.design import run_quantities
from nacgen.design.spec import DesignSpec
from nacgen.errors import NacgenError
from nacgen.plant.discrete import split_delay
from nacgen.plant.model import LEGACY_OUTPUT, Plant
from nacgen.simulation.scenarios import Scale, Scenario

#: Longest run, in controller samples (its histories are held in memory).
MAX_RUN_STEPS = limits.MAX_RUN_STEPS


_RUN_SETUP_DOC = """One run's inputs, in model units.

Attributes
----------
scenario : Scenario
    The scenario it was made from.
steps : int
    Controller samples.
t : ndarray
    Sample times, s.
y_c : ndarray
    The command at every sample (model units).
delay_substeps : int
    The true plant's input delay in whole RK4 substeps.
delay_fraction : float
    The rest of the delay, a fraction of one substep in [0, 1).
params : ndarray
    The step's runtime parameters.
noise : ndarray
    Measurement noise, one row ``[y, ybar...]`` per sample.
state0 : ndarray
    The controller's initial state.
plant_x0 : ndarray
    The plant's initial state.
plant_params : ndarray
    The true plant's physical parameters.
w_bound, v_bound : float
    The norm bounds of W and V among ``params``.

Run quantities (:mod:`nacgen.design.run_quantities`, each a field of the C run settings)
-----------------------------------------------------------------------------------------
"""

RunSetup = make_dataclass("RunSetup", [
    ("scenario", Scenario), ("steps", int), ("t", np.ndarray), ("y_c", np.ndarray),
    ("delay_substeps", int), ("delay_fraction", float), ("params", np.ndarray),
    ("noise", np.ndarray), ("state0", np.ndarray), ("plant_x0", np.ndarray),
    ("plant_params", np.ndarray), ("w_bound", float), ("v_bound", float),
    *((q.name, float) for q in run_quantities.direct())], frozen=True)
RunSetup.__module__ = __name__
RunSetup.__doc__ = _RUN_SETUP_DOC + run_quantities.describe(run_quantities.direct())


def override_value(name: str, value, default: float, where: str) -> float:
    """The runtime parameter ``name`` for an override ``value`` (a number or a Scale).

    Raises
    ------
    NacgenError
        ``value`` is neither a finite number nor a Scale (nor 0.1's ``"x<f>"``).
    """
    if isinstance(value, Scale):
        return default * value.factor
    if isinstance(value, str):
        return default * scale_string(value, f"{where}: params[{name!r}]")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise NacgenError(f"{where}: params[{name!r}] = {value!r} is neither a number nor "
                          f"Scale(factor)")
    return float(value)


def runtime_params(step: ControllerStep, scenario: Scenario) -> np.ndarray:
    """The step's runtime parameters for ``scenario``.

    Raises
    ------
    NacgenError
        An override names no runtime parameter of the step, or has a bad value.
    """
    where = f"scenario {scenario.name!r}"
    overrides = {"nn_enabled": float(scenario.nn), "hedging_enabled": float(scenario.hedging)}
    defaults = dict(zip(step.param_layout.names, step.default_params, strict=True))
    for name, value in scenario.params.items():
        if name not in defaults:
            raise NacgenError(f"{where}: params names {name!r}, which is not a runtime "
                              f"parameter ({', '.join(defaults)})")
        overrides[name] = override_value(name, value, defaults[name], where)
    if scenario.actuator is not None:
        overrides["magnitude_limit"], overrides["rate_limit"] = scenario.actuator
    return step.params(**overrides)


def plant_parameters(plant: Plant, scenario: Scenario) -> np.ndarray:
    """The true plant's parameters for ``scenario``: nominal, with its overrides.

    Raises
    ------
    NacgenError
        An override names no parameter of the plant, or has a bad value.
    """
    where = f"scenario {scenario.name!r}"
    values = dict(zip(plant.parameter_names, plant.nominal_parameters, strict=True))
    for name, value in scenario.plant_params.items():
        if name not in values:
            raise NacgenError(f"{where}: plant_params names {name!r}, which is not a parameter "
                              f"of plant {plant.name!r} ({', '.join(values) or 'none'})")
        values[name] = override_value(name, value, values[name], where)
    return np.array(list(values.values()), dtype=float)


def initial_plant_state(plant: Plant, scenario: Scenario) -> np.ndarray:
    """The true plant's state at t = 0 (zeros unless the scenario sets it).

    Raises
    ------
    NacgenError
        Not one finite number per state.
    """
    if scenario.initial_state is None:
        return np.zeros(plant.n)
    x0 = np.asarray(scenario.initial_state, dtype=float).ravel()
    if x0.shape != (plant.n,) or not np.all(np.isfinite(x0)):
        raise NacgenError(f"scenario {scenario.name!r}: initial_state needs {plant.n} finite "
                          f"numbers ({', '.join(plant.state_names)}), got "
                          f"{scenario.initial_state!r}")
    return x0


def measurement_noise(scenario: Scenario, steps: int, n_ybar: int) -> np.ndarray:
    """Measurement noise, one row ``[y, ybar...]`` per sample (zeros without noise)."""
    if scenario.noise is None:
        return np.zeros((steps, 1 + n_ybar))
    rng = np.random.default_rng(scenario.noise.seed)
    std = np.array([scenario.noise.y_std] + [scenario.noise.ybar_std] * n_ybar)
    return rng.standard_normal((steps, 1 + n_ybar)) * std


def run_values(spec: DesignSpec, plant: Plant, scenario: Scenario) -> dict[str, float]:
    """Every run quantity of ``scenario`` with a number: the scenario's, else the true
    plant's (``[true_plant]``), else the design's (:mod:`nacgen.design.run_quantities`).

    Raises
    ------
    NacgenError
        A value outside its quantity's domain (naming the scenario).
    """
    values = {}
    for q in run_quantities.RUN_QUANTITIES:
        value = None
        if q.own and "scenario" in q.varies:
            value = getattr(scenario, q.name)
        if value is None and q.own and "true_plant" in q.varies:
            value = getattr(spec.true_plant, q.name)
        if value is None and q.field == "actuator" and scenario.actuator is not None:
            value = scenario.actuator[run_quantities.grouped("actuator").index(q.name)]
        if value is None and q.field == "noise":
            continue  # a stream of its own: measurement_noise
        value = run_quantities.design_default(q, spec, plant) if value is None else value
        why = run_quantities.BY_NAME[q.name].violation(float(value))
        if why:
            raise NacgenError(f"scenario {scenario.name!r}: {q.name} = {why}")
        values[q.name] = float(value)
    return values


def output_disturbance(run: RunSetup) -> np.ndarray:
    """What the measurement adds to the true plant's output at every sample (the
    measurement noise aside): the output bias plus the sinusoidal output disturbance
    ``amplitude sin(frequency (t - start) + phase)`` from its start (0 before), through
    the first-order filter ``1 / (T s + 1)`` when its time constant T is > 0 (exact for
    the sample held over the sample: ``f[k+1] = f[k] + (1 - e^(-T_s/T)) (d[k] - f[k])``,
    ``f[0] = 0``). As ``output_disturbance`` of ``templates/sim.in.c``."""
    out = np.zeros(run.t.shape)
    if run.output_disturbance_amplitude != 0.0:
        since = run.t - run.output_disturbance_start
        wave = run.output_disturbance_amplitude * np.sin(
            run.output_disturbance_frequency * since + run.output_disturbance_phase)
        out = np.where(since < 0.0, 0.0, wave)
    if run.output_disturbance_time_constant > 0.0:
        from scipy.signal import lfilter

        gain = -math.expm1(-run.sample_time / run.output_disturbance_time_constant)
        out = lfilter([0.0, gain], [1.0, gain - 1.0], out)
    return out + run.output_bias


def run_setup(spec: DesignSpec, plant: Plant, step: ControllerStep, scenario: Scenario
              ) -> RunSetup:
    """The :class:`RunSetup` of ``scenario`` for this design."""
    ts, subs = spec.sample_time, spec.plant_substeps
    try:
        samples = float(scenario.duration) / ts
    except (OverflowError, TypeError, ValueError):  # a huge int of the Python API, or no number
        samples = math.nan
    if not (math.isfinite(samples) and 1 <= round(samples) <= MAX_RUN_STEPS):
        advice = ("give a finite duration" if not math.isfinite(samples) else
                  "lengthen it" if round(samples) < 1 else "shorten it")
        count = f"{round(samples)}" if math.isfinite(samples) else "no number of"
        duration = f"{samples * ts:g}" if not math.isnan(samples) else repr(scenario.duration)
        raise NacgenError(f"scenario {scenario.name!r}: {duration[:40]} s is {count} samples of "
                          f"{ts:g} s; a run holds 1..{MAX_RUN_STEPS}: {advice}")
    n = int(round(samples))
    values = run_values(spec, plant, scenario)
    whole, fraction = split_delay(values["input_delay"], ts, subs,
                                  f"scenario {scenario.name!r}: input delay")
    p_plant = plant_parameters(plant, scenario)
    x0 = initial_plant_state(plant, scenario)
    y0, _ = plant.outputs_at(x0, p_plant)
    t = np.arange(n) * ts
    output = plant.output if plant.output is not None else LEGACY_OUTPUT
    params = runtime_params(step, scenario)
    slices = step.param_layout.slices()
    run = RunSetup(
        scenario=scenario, steps=n, t=t, y_c=scenario.command.sample(t, output),
        delay_substeps=whole, delay_fraction=fraction, params=params,
        noise=measurement_noise(scenario, n, plant.n_ybar),
        state0=step.initial_state(y0), plant_x0=x0, plant_params=p_plant,
        w_bound=float(params[slices["w_norm_bound"]][0]),
        v_bound=float(params[slices["v_norm_bound"]][0]),
        **{q.name: values[q.name] for q in run_quantities.direct()},
    )
    first = float(output_disturbance(replace(run, t=t[:1]))[0])
    # the controller starts at rest at the output it measures
    return replace(run, state0=step.initial_state(y0 + first)) if first else run
