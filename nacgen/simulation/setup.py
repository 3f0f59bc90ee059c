"""What one closed-loop run needs besides the controller: a frozen :class:`RunSetup`.

Both runners (the Python loop of :mod:`nacgen.simulation.closed_loop` and the
generated C drivers of :mod:`nacgen.simulation.batch`) start from the same
setup, so they simulate the same run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nacgen import limits
from nacgen.compat import scale_string
from nacgen.controller.step import ControllerStep
from nacgen.design.spec import DesignSpec
from nacgen.errors import NacgenError
from nacgen.plant.discrete import split_delay
from nacgen.plant.model import LEGACY_OUTPUT, Plant
from nacgen.simulation.scenarios import Scale, Scenario

#: Longest run, in controller samples (its histories are held in memory).
MAX_RUN_STEPS = limits.MAX_RUN_STEPS


@dataclass(frozen=True)
class RunSetup:
    """One run's inputs, in model units.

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
    magnitude_limit, rate_limit : float
        The true actuator's limits (and the hedge's estimate of them).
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
    input_disturbance : float
        Added to the achieved actuator command before the delay.
    input_gain : float
        Factor on the plant's input.
    actuator_bandwidth, actuator_damping : float
        The unmodelled actuator in series (bandwidth 0: none).
    w_bound, v_bound : float
        The norm bounds of W and V among ``params``.
    """

    scenario: Scenario
    steps: int
    t: np.ndarray
    y_c: np.ndarray
    delay_substeps: int
    delay_fraction: float
    magnitude_limit: float
    rate_limit: float
    params: np.ndarray
    noise: np.ndarray
    state0: np.ndarray
    plant_x0: np.ndarray
    plant_params: np.ndarray
    input_disturbance: float
    input_gain: float
    actuator_bandwidth: float
    actuator_damping: float
    w_bound: float
    v_bound: float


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
    delay = plant.input_delay if scenario.input_delay is None else scenario.input_delay
    whole, fraction = split_delay(delay, ts, subs, f"scenario {scenario.name!r}: input delay")
    limits = scenario.actuator or (spec.actuator.magnitude_limit, spec.actuator.rate_limit)
    p_plant = plant_parameters(plant, scenario)
    x0 = initial_plant_state(plant, scenario)
    y0, _ = plant.outputs_at(x0, p_plant)
    t = np.arange(n) * ts
    output = plant.output if plant.output is not None else LEGACY_OUTPUT
    params = runtime_params(step, scenario)
    slices = step.param_layout.slices()
    return RunSetup(
        scenario=scenario, steps=n, t=t, y_c=scenario.command.sample(t, output),
        delay_substeps=whole, delay_fraction=fraction, magnitude_limit=float(limits[0]),
        rate_limit=float(limits[1]), params=params,
        noise=measurement_noise(scenario, n, plant.n_ybar),
        state0=step.initial_state(y0), plant_x0=x0, plant_params=p_plant,
        input_disturbance=float(scenario.input_disturbance),
        input_gain=float(scenario.input_gain),
        actuator_bandwidth=float(scenario.actuator_bandwidth),
        actuator_damping=float(scenario.actuator_damping),
        w_bound=float(params[slices["w_norm_bound"]][0]),
        v_bound=float(params[slices["v_norm_bound"]][0]),
    )
