"""The guarded step: bad inputs never corrupt the state, a corrupt state is reset, and the
backends agree on both.

Documented behaviour (nacgen/controller/guard.py): when y, ybar, y_c or a runtime
parameter is non-finite or out of range, or the updated state is not finite and within
bounds, the state is returned unchanged (bit for bit), delta_c is held at the last
achievable command (the state's delta_c_hat), the update's diagnostics are 0 and status
carries bit 1 (input rejected) or 2 (update rejected). A state that is not intact is
re-initialised from y and the safe command is output (bit 16).
"""

import math
import struct

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nacgen import pipeline
from nacgen.bench import sample_inputs
from nacgen.controller.guard import (
    COMMAND_BOUND,
    INPUT_BOUND,
    INTEGRITY_SLACK,
    PARAM_BOUND,
    STATE_BOUND,
    norm_ok,
    update_ok,
)
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS
from tests.helpers import DESIGNS, prepared

BAD = [math.nan, math.inf, -math.inf, 1e308, -1e308]
SPECIAL = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324,
                           2.2250738585072014e-308, 0.0, -0.0, 1e12, -1e12])
NORMAL = st.floats(-0.5, 0.5, allow_nan=False)
UPDATE = slice(0, DIAGNOSTICS.index("e_hat"))  # the update's diagnostics, 0 when held


def _state(r50):
    state = r50.step.initial_state()
    sl = r50.step.state_layout.slices()
    state[sl["delta_c_hat"]] = 0.0123
    state[sl["W"]] = 0.05
    return state


def _assert_rejected(r50, out, state, bit):
    state_next, delta_c, diag = out
    sl = r50.step.state_layout.slices()
    np.testing.assert_array_equal(state_next, state)
    assert delta_c == 0.0123
    assert int(diag[-1]) & bit and not int(diag[-1]) & Status.STATE_RESET
    assert np.all(diag[UPDATE] == 0)
    assert diag[DIAGNOSTICS.index("y_rm")] == state[sl["x_rm"]][0]
    assert diag[DIAGNOSTICS.index("delta_c_hat")] == 0.0123


@pytest.mark.parametrize("where", ["y", "ybar", "y_c"])
@pytest.mark.parametrize("value", BAD)
def test_bad_measurement_or_command(r50, compiled, symbolic, where, value):
    state = _state(r50)
    args = {"y": 0.01, "ybar": [0.02], "y_c": 0.1}
    args[where] = [value] if where == "ybar" else value
    for backend in (compiled, symbolic):
        out = backend.step(state, args["y"], args["ybar"], args["y_c"], r50.step.params())
        _assert_rejected(r50, out, state, Status.INPUT_REJECTED)


# non-finite or huge anywhere; negative where a gain, bound or limit must be >= 0 or > 0
# (a negative M_delta_hat is a legal, sign-reversed estimate and is not in the list)
BAD_PARAMS = [(name, value) for name in ("nn_enabled", "gamma_w", "k", "magnitude_limit",
                                         "w_norm_bound", "M_delta_hat")
              for value in (math.nan, math.inf, 1e300, -1.0)
              if not (name == "M_delta_hat" and value == -1.0)]


@pytest.mark.parametrize("name,value", BAD_PARAMS)
def test_bad_runtime_parameter(r50, compiled, symbolic, name, value):
    state = _state(r50)
    params = r50.step.params(**{name: value})
    for backend in (compiled, symbolic):
        _assert_rejected(r50, backend.step(state, 0.01, [0.02], 0.1, params), state,
                         Status.INPUT_REJECTED)


def test_inputs_just_inside_the_bounds_are_accepted(r50, compiled):
    state = _state(r50)
    _, _, diag = compiled.step(state, 0.01, [0.02], 0.1, r50.step.params(gamma_w=PARAM_BOUND))
    assert not int(diag[-1]) & Status.INPUT_REJECTED
    _, _, diag = compiled.step(state, INPUT_BOUND, [0.02], 0.1, r50.step.params())
    assert not int(diag[-1]) & Status.INPUT_REJECTED


def test_zero_control_power_holds_the_command(r50, compiled, symbolic):
    """M_delta_hat = 0: (34) has no inverse; delta_c holds (status 8), the rest updates."""
    state = _state(r50)
    params = r50.step.params(M_delta_hat=0.0)
    outs = [backend.step(state, 0.01, [0.02], 0.1, params) for backend in (compiled, symbolic)]
    for a, b in zip(*outs, strict=True):
        np.testing.assert_array_equal(a, b)
    state_next, delta_c, diag = outs[0]
    assert delta_c == 0.0123
    assert int(diag[-1]) & Status.INVERSION_FALLBACK
    assert not int(diag[-1]) & (Status.INPUT_REJECTED | Status.UPDATE_REJECTED)
    assert np.all(np.isfinite(state_next)) and not np.array_equal(state_next, state)


def test_diverging_update_is_rejected(r50, compiled):
    """An intact state whose update leaves the bounds (huge gains): held, status 2."""
    state = _state(r50)
    state[r50.step.state_layout.slices()["E_hat"]] = 1e10
    params = r50.step.params(gamma_w=1e12, gamma_v=1e12, w_norm_bound=1e12, v_norm_bound=1e12)
    _assert_rejected(r50, compiled.step(state, 0.01, [0.02], 0.1, params), state,
                     Status.UPDATE_REJECTED)


@pytest.mark.parametrize("segment,value", [("E_hat", math.nan), ("x_rm", math.inf),
                                           ("V", 1e13), ("W", "beyond"),
                                           ("delta_c_hat", math.nan),
                                           ("delta_c_hat", 0.71), ("y_hist", 2e7)])
def test_corrupt_state_is_reset_from_y(r50, compiled, symbolic, segment, value):
    """A non-finite or out-of-range state entry: the state at rest at y, the safe command."""
    state = _state(r50)
    if value == "beyond":  # one weight beyond the guard's integrity slack on the design's bound
        value = 1.1 * INTEGRITY_SLACK * r50.spec.adaptation.w_norm_bound
    state[r50.step.state_layout.slices()[segment].start] = value
    for backend in (compiled, symbolic):
        state_next, delta_c, diag = backend.step(state, 0.04, [0.02], 0.1, r50.step.params())
        np.testing.assert_array_equal(state_next, r50.step.initial_state(0.04))
        assert delta_c == r50.step.safe_command == 0.0
        assert int(diag[-1]) == Status.STATE_RESET
        assert diag[DIAGNOSTICS.index("y_rm")] == 0.04
    # the next step from the reset state is an ordinary one
    _, delta_c, diag = compiled.step(state_next, 0.04, [0.02], 0.1, r50.step.params())
    assert int(diag[-1]) & (Status.STATE_RESET | Status.INPUT_REJECTED) == 0
    assert math.isfinite(delta_c)


def test_a_state_inside_the_slack_is_not_reset(r50, compiled):
    """W at 1.9 times its norm bound (a bound lowered at run time): used, then projected."""
    state = _state(r50)
    sl = r50.step.state_layout.slices()
    bound = r50.spec.adaptation.w_norm_bound
    state[sl["W"]] = 1.9 * bound / math.sqrt(sl["W"].stop - sl["W"].start)
    state_next, _, diag = compiled.step(state, 0.01, [0.02], 0.1, r50.step.params())
    assert not int(diag[-1]) & Status.STATE_RESET
    assert np.linalg.norm(state_next[sl["W"]]) == pytest.approx(bound, rel=1e-12)


def _bits(x: np.ndarray) -> list[int]:
    return [struct.unpack("<Q", struct.pack("<d", v))[0] for v in np.ravel(x)]


def test_a_held_state_is_bit_exact(r50, compiled, symbolic):
    """-0.0 stays -0.0 and a NaN payload survives where the state is held (a rejected input)."""
    state = _state(r50)
    sl = r50.step.state_layout.slices()
    state[sl["eta"]] = -0.0
    state[sl["v_hist"].start] = -0.0
    for backend in (compiled, symbolic):
        state_next, _, diag = backend.step(state, math.nan, [0.02], 0.1, r50.step.params())
        assert int(diag[-1]) & Status.INPUT_REJECTED
        assert _bits(state_next) == _bits(state)


@pytest.mark.parametrize("y", [0.3, math.nan])
def test_initialise_equals_initial_state(r50, compiled, y):
    """NAME_controller_init (C) = ControllerStep.initial_state (numpy)."""
    if math.isnan(y):
        assert np.isnan(compiled.initialise(y)[r50.step.state_layout.slices()["x_rm"]][0])
    else:
        np.testing.assert_array_equal(compiled.initialise(y), r50.step.initial_state(y))


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(y=st.one_of(SPECIAL, NORMAL), q=st.one_of(SPECIAL, NORMAL), y_c=st.one_of(SPECIAL, NORMAL),
       p_value=st.one_of(SPECIAL, st.floats(0.0, 10.0)), s_value=st.one_of(SPECIAL, NORMAL),
       data=st.data())
def test_fuzz_backends_agree_and_guard_holds(r50, compiled, symbolic, y, q, y_c, p_value,
                                             s_value, data):
    # which parameter and state entry to spoil: any index of the step's layouts
    p_index = data.draw(st.integers(0, r50.step.param_layout.size - 1), label="p_index")
    s_index = data.draw(st.integers(0, r50.step.state_layout.size - 1), label="s_index")
    state = _state(r50)
    state[s_index] = s_value
    params = r50.step.params()
    params[p_index] = p_value
    out_c = compiled.step(state, y, [q], y_c, params)
    out_s = symbolic.step(state, y, [q], y_c, params)
    for a, b in zip(out_c, out_s, strict=True):
        np.testing.assert_array_equal(a, b)  # equal, NaN where NaN
    state_next, delta_c, diag = out_c
    status = int(diag[-1])
    inputs_ok = all(math.isfinite(v) and abs(v) <= INPUT_BOUND for v in (y, q, y_c))
    if not inputs_ok:
        assert status & Status.INPUT_REJECTED
    assert math.isfinite(delta_c)  # held, reset or accepted: always a finite command
    if status & Status.STATE_RESET:
        y0 = y if math.isfinite(y) and abs(y) <= INPUT_BOUND else 0.0
        np.testing.assert_array_equal(state_next, r50.step.initial_state(y0))
    elif status & (Status.INPUT_REJECTED | Status.UPDATE_REJECTED):
        assert _bits(state_next) == _bits(state)
    else:
        assert np.all(np.isfinite(state_next)) and abs(delta_c) <= COMMAND_BOUND


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_garbage_states_give_finite_bounded_outputs(r50, compiled, data):
    """Any state at all: every call is accepted with bounded outputs, held, or reset."""
    n = r50.step.state_layout.size
    garbage = st.one_of(SPECIAL, st.floats(-1e15, 1e15, allow_nan=False), NORMAL)
    state = np.array(data.draw(st.lists(garbage, min_size=n, max_size=n)), dtype=float)
    state_next, delta_c, diag = compiled.step(state, 0.01, [0.02], 0.1, r50.step.params())
    status = int(diag[-1])
    assert math.isfinite(delta_c) and np.all(np.isfinite(diag))
    if status & Status.STATE_RESET:
        np.testing.assert_array_equal(state_next, r50.step.initial_state(0.01))
        assert delta_c == r50.step.safe_command
    elif status & Status.UPDATE_REJECTED:
        assert _bits(state_next) == _bits(state)
    else:
        assert np.all(np.isfinite(state_next)) and abs(delta_c) <= COMMAND_BOUND


def test_the_update_bounds_hold_at_their_edge():
    """update_ok: a next state of 1-norm exactly STATE_BOUND and a command of exactly
    COMMAND_BOUND pass; one ulp beyond, NaN or inf does not (``<=``, not ``<``)."""
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u")
    ok = ca.Function("update_ok", [x, u], [update_ok(norm_ok(x), u)])
    beyond_state, beyond_command = (np.nextafter(b, np.inf) for b in (STATE_BOUND, COMMAND_BOUND))
    half = STATE_BOUND / 2
    assert float(ok([half, -half, 0.0], COMMAND_BOUND)) == 1.0
    assert float(ok([half, -half, 0.0], -COMMAND_BOUND)) == 1.0
    assert float(ok([beyond_state, 0.0, 0.0], 0.0)) == 0.0
    assert float(ok([0.0, 0.0, 0.0], beyond_command)) == 0.0
    for bad in (math.nan, math.inf):
        assert float(ok([bad, 0.0, 0.0], 0.0)) == 0.0
        assert float(ok([0.0, 0.0, 0.0], bad)) == 0.0


def _spoiled_cases(step, n: int, seed: int):
    """n (state, y, ybar, y_c, params) around realistic ones, with entries of the state (and
    now and then an input or a parameter) replaced by special values, -0.0 among them."""
    rng = np.random.default_rng(seed)
    states, ys, ybars, y_cs, params = sample_inputs(step, step.initial_state(0.01), n, seed)
    specials = np.array([math.nan, math.inf, -math.inf, -0.0, 0.0, 1e308, 5e-324, 1e7, 1e13])
    for i in range(n):
        for k in rng.choice(states.shape[1], rng.integers(0, 4), replace=False):
            states[i, k] = rng.choice(specials[:5] if rng.random() < 0.6 else specials)
        if rng.random() < 0.15:
            params[i, rng.integers(params.shape[1])] = rng.choice(specials)
        if rng.random() < 0.1:
            ys[i] = rng.choice([-0.0, math.nan, 2e6])
        yield states[i], float(ys[i]), ybars[i], float(y_cs[i]), params[i]


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_the_guard_in_c_is_the_symbolic_guard_bit_for_bit(fresh, name):
    """NAME_controller_step (the step split around the guard in C) returns what the whole
    symbolic step does, bit for bit (-0.0, NaN and all) on accepted, held and reset steps."""
    design = prepared(name)
    compiled, symbolic = fresh.compiled(design), pipeline.backend(design, "symbolic")
    seen = set()
    for case in _spoiled_cases(design.step, 400, seed=len(name)):
        out_c, out_s = compiled.step(*case), symbolic.step(*case)
        for a, b in zip(out_c, out_s, strict=True):
            assert _bits(a) == _bits(b), case
        seen.add(int(out_c[2][-1]) & (Status.STATE_RESET | Status.INPUT_REJECTED
                                      | Status.UPDATE_REJECTED))
    assert {0, int(Status.STATE_RESET), int(Status.INPUT_REJECTED)} <= seen  # every path ran
