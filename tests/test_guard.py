"""The guarded step: bad inputs never corrupt the state; both backends agree on them.

Documented behaviour (nacgen/controller/guard.py): when y, ybar, y_c or a runtime
parameter is non-finite or out of range, or the updated state is not finite and
within bounds, the state is returned unchanged, delta_c is held at the last
achievable command (the state's delta_c_hat), the other diagnostics are 0 and
status carries bit 1 (input rejected) or 2 (update rejected).
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nacgen.controller.guard import INPUT_BOUND, PARAM_BOUND
from nacgen.controller.status import Status

STATUS_INPUT_REJECTED = Status.INPUT_REJECTED
STATUS_UPDATE_REJECTED = Status.UPDATE_REJECTED
STATUS_INVERSION_FALLBACK = Status.INVERSION_FALLBACK

BAD = [math.nan, math.inf, -math.inf, 1e308, -1e308]
SPECIAL = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324,
                           2.2250738585072014e-308, 0.0, -0.0, 1e12, -1e12])
NORMAL = st.floats(-0.5, 0.5, allow_nan=False)


def _state(r50):
    state = r50.step.initial_state()
    sl = r50.step.state_layout.slices()
    state[sl["delta_c_hat"]] = 0.0123
    state[sl["W"]] = 0.05
    return state


def _assert_rejected(out, state, bit):
    state_next, delta_c, diag = out
    np.testing.assert_array_equal(state_next, state)
    assert delta_c == 0.0123
    assert int(diag[-1]) & bit
    assert np.all(diag[:-1] == 0)


@pytest.mark.parametrize("where", ["y", "ybar", "y_c"])
@pytest.mark.parametrize("value", BAD)
def test_bad_measurement_or_command(r50, compiled, symbolic, where, value):
    state = _state(r50)
    args = {"y": 0.01, "ybar": [0.02], "y_c": 0.1}
    args[where] = [value] if where == "ybar" else value
    for backend in (compiled, symbolic):
        out = backend.step(state, args["y"], args["ybar"], args["y_c"], r50.step.params())
        _assert_rejected(out, state, STATUS_INPUT_REJECTED)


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
        _assert_rejected(backend.step(state, 0.01, [0.02], 0.1, params), state,
                         STATUS_INPUT_REJECTED)


def test_inputs_just_inside_the_bounds_are_accepted(r50, compiled):
    state = _state(r50)
    _, _, diag = compiled.step(state, 0.01, [0.02], 0.1, r50.step.params(gamma_w=PARAM_BOUND))
    assert not int(diag[-1]) & STATUS_INPUT_REJECTED
    _, _, diag = compiled.step(state, INPUT_BOUND, [0.02], 0.1, r50.step.params())
    assert not int(diag[-1]) & STATUS_INPUT_REJECTED


def test_zero_control_power_holds_the_command(r50, compiled, symbolic):
    """M_delta_hat = 0: (34) has no inverse; delta_c holds (status 8), the rest updates."""
    state = _state(r50)
    params = r50.step.params(M_delta_hat=0.0)
    outs = [backend.step(state, 0.01, [0.02], 0.1, params) for backend in (compiled, symbolic)]
    for a, b in zip(*outs, strict=True):
        np.testing.assert_array_equal(a, b)
    state_next, delta_c, diag = outs[0]
    assert delta_c == 0.0123
    assert int(diag[-1]) & STATUS_INVERSION_FALLBACK
    assert not int(diag[-1]) & (STATUS_INPUT_REJECTED | STATUS_UPDATE_REJECTED)
    assert np.all(np.isfinite(state_next)) and not np.array_equal(state_next, state)


def test_diverged_state_is_an_update_rejection(r50, compiled):
    state = _state(r50)
    state[r50.step.state_layout.slices()["E_hat"]] = 1e13
    _assert_rejected(compiled.step(state, 0.01, [0.02], 0.1, r50.step.params()), state,
                     STATUS_UPDATE_REJECTED)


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
    inputs_ok = all(math.isfinite(v) and abs(v) <= INPUT_BOUND for v in (y, q, y_c))
    if not inputs_ok:
        assert int(diag[-1]) & STATUS_INPUT_REJECTED
        np.testing.assert_array_equal(state_next, state)
    if int(diag[-1]) & (STATUS_INPUT_REJECTED | STATUS_UPDATE_REJECTED):
        np.testing.assert_array_equal(state_next, state)
        assert delta_c == state[r50.step.state_layout.slices()["delta_c_hat"]][0] or (
            math.isnan(delta_c) and math.isnan(s_value))
    elif np.all(np.isfinite(state)):
        assert np.all(np.isfinite(state_next)) and math.isfinite(delta_c)
