"""The command the step sends to the actuator is within the actuator's limits, whatever the
state: 100,000 random states inside the documented integrity ranges and hostile states and
parameters, in the generated C (double and float) and the symbolic step.

``delta_c`` lies within +-magnitude_limit (the design's when the runtime parameter is not a
valid limit); an accepted step moves it at most rate_limit * T_s from the last command; a
held step sends the last command; the inversion's command before the limits stays available
as the diagnostic ``delta_c_unclipped``.
"""

from __future__ import annotations

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller.guard import INPUT_BOUND, INTEGRITY_SLACK, MEASURED, PARAM_BOUND
from nacgen.controller.status import HELD, Status
from nacgen.controller.step import DIAGNOSTICS, STATUS_INDEX
from tests.helpers import DESIGNS, float_capable, prepared

#: Random in-range states per design and backend.
N_STATES = 100_000
#: Hostile states and parameters per design and backend.
N_HOSTILE = 3000
EPS = {"double": float(np.finfo(np.float64).eps), "float": float(np.finfo(np.float32).eps)}


def _signed(rng: np.random.Generator, shape, top: float) -> np.ndarray:
    """Random signs times magnitudes log-uniform in [1e-3, 10**top)."""
    return rng.choice([-1.0, 1.0], shape) * 10.0 ** rng.uniform(-3.0, top, shape)


def _ball(rng: np.random.Generator, n: int, size: int, radius: np.ndarray) -> np.ndarray:
    """n random vectors of ``size`` entries, of norm uniform in [0, radius]."""
    direction = rng.standard_normal((n, size))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return direction * (radius * rng.uniform(0.0, 1.0, n))[:, None]


def in_range_inputs(design, n: int, seed: int = 24):
    """n rows ``(states, y, ybar, y_c, params)``: every state inside its integrity ranges
    (README, "The controller step"), inputs within +-1e6, half of the rows with random
    magnitude and rate limits."""
    step, rng = design.step, np.random.default_rng(seed)
    sl, pl = step.state_layout.slices(), step.param_layout.slices()
    params = np.tile(step.default_params, (n, 1))
    for name in ("magnitude_limit", "rate_limit"):
        params[::2, pl[name]] *= 10.0 ** rng.uniform(-1.0, 1.0, (params[::2].shape[0], 1))
    states = np.zeros((n, step.state_layout.size))
    for name, s in sl.items():
        size = s.stop - s.start
        if name in ("V", "W"):
            bound = params[:, pl[f"{name.lower()}_norm_bound"]][:, 0]
            states[:, s] = _ball(rng, n, size, INTEGRITY_SLACK * bound)
        elif name in MEASURED:  # the y (ybar) history and the hold pause's last command
            states[:, s] = np.clip(_signed(rng, (n, size), 6.0), -INPUT_BOUND, INPUT_BOUND)
        elif name == "delta_c_hat":
            limit = params[:, pl["magnitude_limit"]][:, 0]
            states[:, s] = (INTEGRITY_SLACK * limit * rng.uniform(-1.0, 1.0, n))[:, None]
        else:  # linear parts and the v history: 1-norm far below 1e12
            states[:, s] = _signed(rng, (n, size), 10.0)
    n_ybar = step.function.numel_in(2)
    y, y_c = (np.clip(_signed(rng, n, 6.0), -INPUT_BOUND, INPUT_BOUND) for _ in range(2))
    ybar = np.clip(_signed(rng, (n, n_ybar), 6.0), -INPUT_BOUND, INPUT_BOUND)
    return states, y, ybar, y_c, params


def hostile_inputs(design, n: int, seed: int = 5):
    """n rows of in-range inputs with NaN, +-inf, +-1e300 or 1e13 put into random state
    entries, and invalid magnitude and rate limits in a third of the rows."""
    states, y, ybar, y_c, params = in_range_inputs(design, n, seed)
    rng = np.random.default_rng(seed + 1)
    bad = np.array([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e13, 0.0, -1.0])
    rows = rng.integers(0, n, 4 * n)
    states[rows, rng.integers(0, states.shape[1], rows.size)] = rng.choice(bad, rows.size)
    pl = design.step.param_layout.slices()
    for name in ("magnitude_limit", "rate_limit"):
        chosen = rng.integers(0, n, n // 3)
        params[chosen, pl[name]] = rng.choice(bad, (chosen.size, 1))
    return states, y, ybar, y_c, params


def enforced_limit(design, params: np.ndarray) -> np.ndarray:
    """The documented bound of |delta_c|: the runtime limit when valid, else the design's."""
    limit = params[:, design.step.param_layout.slices()["magnitude_limit"]][:, 0]
    valid = (limit > 0) & (limit <= PARAM_BOUND)
    return np.where(valid, limit, design.spec.actuator.magnitude_limit)


def _symbolic(design, inputs):
    states, y, ybar, y_c, params = inputs
    fn = design.step.function.map(states.shape[0])
    out = fn(states.T, y[None, :], ybar.T, y_c[None, :], params.T)
    return np.array(out[1]).ravel(), np.array(out[2]).T


def _compiled(drivers, inputs):
    _, delta_c, diag = drivers.step_batch(*inputs)
    return delta_c, diag


@pytest.fixture(scope="module")
def c_drivers():
    """Name, precision -> the drivers of a fresh generation (built on first use)."""
    built = {}

    def get(name: str, precision: str):
        if (name, precision) not in built:
            design = prepared(name) if precision == "double" else float_capable(prepared(name))
            built[name, precision] = (design, pipeline.fresh_drivers(design, precision))
        return built[name, precision]
    return get


#: The backends: the symbolic step (CasADi's virtual machine, 35 s for 100,000 R-50 steps:
#: slow) and the generated C in both precisions.
BACKENDS = [pytest.param("symbolic", marks=pytest.mark.slow), "double", "float"]


def backend(c_drivers, name: str, kind: str):
    """``(label, design, run, precision)`` of the symbolic step or the C of a precision."""
    if kind == "symbolic":
        design = prepared(name)
        return "symbolic", design, lambda inputs: _symbolic(design, inputs), "double"
    design, drivers = c_drivers(name, kind)
    return f"C {kind}", design, lambda inputs: _compiled(drivers, inputs), kind


def _as(precision: str, x: np.ndarray) -> np.ndarray:
    """``x`` as the C of ``precision`` holds it (float inputs are rounded at the call)."""
    return x.astype(np.float32).astype(np.float64) if precision == "float" else x


@pytest.mark.parametrize("kind", BACKENDS)
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_no_command_beyond_the_actuator_limits_in_100000_in_range_states(c_drivers, name, kind):
    label, design, run, precision = backend(c_drivers, name, kind)
    inputs = in_range_inputs(design, N_STATES)
    delta_c, diag = run(inputs)
    states, params = inputs[0], inputs[4]
    status = diag[:, STATUS_INDEX].astype(np.int64)
    what = f"{name}, {label}"
    assert not np.any(status & Status.STATE_RESET), f"{what}: an in-range state was reset"
    limit = _as(precision, enforced_limit(design, params))
    assert np.all(np.isfinite(delta_c)), what
    beyond = np.abs(delta_c) > limit
    assert not beyond.any(), f"{what}: {beyond.sum()} commands beyond the magnitude " \
                             f"limit, the largest {np.max(np.abs(delta_c)):.3g}"
    sl, pl = design.step.state_layout.slices(), design.step.param_layout.slices()
    prev = _as(precision, states[:, sl["delta_c_hat"]][:, 0])
    accepted = (status & int(HELD)) == 0
    step_max = _as(precision, params[:, pl["rate_limit"]][:, 0]) * design.spec.sample_time
    tolerance = 4 * EPS[precision] * (step_max + np.abs(prev))
    # the last command a controller sent lies within its limit
    followed = accepted & (np.abs(prev) <= limit)
    too_fast = np.abs(delta_c - prev) > step_max + tolerance
    assert not np.any(followed & too_fast), f"{what}: {np.sum(followed & too_fast)} " \
                                            "commands beyond the rate limit"
    np.testing.assert_array_equal(delta_c[~accepted],
                                  np.clip(prev, -limit, limit)[~accepted], err_msg=what)
    assert np.any(accepted), f"{what}: no step accepted"
    unclipped = diag[:, DIAGNOSTICS.index("delta_c_unclipped")]
    assert np.any(np.abs(unclipped[accepted]) > limit[accepted]), \
        f"{what}: the inversion's command is never beyond the limit (a weak test)"


@pytest.mark.parametrize("kind", ["symbolic", "double", "float"])
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_no_command_beyond_the_limit_whatever_the_state_and_parameters(c_drivers, name, kind):
    label, design, run, precision = backend(c_drivers, name, kind)
    inputs = hostile_inputs(design, N_HOSTILE)
    delta_c, diag = run(inputs)
    status = diag[:, STATUS_INDEX].astype(np.int64)
    limit = _as(precision, enforced_limit(design, inputs[4]))
    assert np.all(np.abs(delta_c) <= limit), f"{name}, {label}"  # False for NaN
    assert np.any(status & Status.STATE_RESET) and np.any(status & Status.INPUT_REJECTED)


def test_the_header_names_the_actuator_command(fresh):
    header = (fresh.generated("r50_pitch") / "r50_pitch_controller.h").read_text()
    assert "send delta_c to the actuator" in header
    assert "delta_c is the command for the actuator" in header
    assert "#define R50_PITCH_DIAG_DELTA_C_UNCLIPPED" in header
