"""The numpy reference step against the symbolic CasADi step, and its guard."""


import numpy as np
import pytest

from nacgen.errors import DesignCheckError
from nacgen.verify.numpy_step import ReferenceStep
from tests.helpers import assert_matches_symbolic


@pytest.fixture(scope="module")
def reference(r50):
    return ReferenceStep(r50)


def test_matches_symbolic_step_on_random_inputs(r50, reference):
    statuses = assert_matches_symbolic(r50.step, reference, 1000)
    assert {0, 4} <= statuses  # saturated and unsaturated samples


def _nominal_inputs(r50):
    return r50.step.initial_state(0.01), 0.02, np.array([0.05]), 0.1, r50.step.params()


@pytest.mark.parametrize("where", ["y", "ybar", "y_c", "gamma_v", "M_q_hat"])
def test_nan_input_leaves_state_unchanged(r50, reference, symbolic, where):
    state, y, ybar, y_c, params = _nominal_inputs(r50)
    if where == "y":
        y = np.nan
    elif where == "ybar":
        ybar = np.array([np.nan])
    elif where == "y_c":
        y_c = np.nan
    else:
        params = r50.step.params(**{where: np.nan})
    state_next, delta_c, diag = reference.step(state, y, ybar, y_c, params)
    np.testing.assert_array_equal(state_next, state)
    assert delta_c == state[r50.step.state_layout.slices()["delta_c_hat"]][0]
    assert diag[-1] == 1 and not diag[:6].any()  # the update's diagnostics are 0
    sym = symbolic.step(state, y, ybar, y_c, params)
    np.testing.assert_array_equal(state_next, sym[0])
    assert delta_c == sym[1]
    np.testing.assert_array_equal(diag, sym[2])


@pytest.mark.parametrize("overrides", [{"nn_enabled": 2.0}, {"rate_limit": 0.0},
                                       {"gamma_w": -1.0}, {"k": 1e13}])
def test_out_of_range_parameter_rejected(r50, reference, symbolic, overrides):
    state, y, ybar, y_c, _ = _nominal_inputs(r50)
    params = r50.step.params(**overrides)
    ref = reference.step(state, y, ybar, y_c, params)
    sym = symbolic.step(state, y, ybar, y_c, params)
    assert ref[2][-1] == sym[2][-1] == 1
    np.testing.assert_array_equal(ref[0], state)


def test_diverged_update_rejected(r50, reference, symbolic):
    state, y, ybar, y_c, _ = _nominal_inputs(r50)
    state = state.copy()
    state[r50.step.state_layout.slices()["E_hat"]] = 1e10  # intact, but the update diverges
    params = r50.step.params(gamma_w=1e12, gamma_v=1e12, w_norm_bound=1e12, v_norm_bound=1e12)
    ref = reference.step(state, y, ybar, y_c, params)
    sym = symbolic.step(state, y, ybar, y_c, params)
    assert ref[2][-1] == sym[2][-1] == 2
    np.testing.assert_array_equal(ref[0], state)
    assert ref[1] == sym[1]


def test_corrupt_state_reset(r50, reference, symbolic):
    state, y, ybar, y_c, params = _nominal_inputs(r50)
    state = state.copy()
    state[r50.step.state_layout.slices()["W"].start] = np.nan
    ref = reference.step(state, y, ybar, y_c, params)
    sym = symbolic.step(state, y, ybar, y_c, params)
    for a, b in zip(ref, sym, strict=True):
        np.testing.assert_array_equal(a, b)
    assert ref[2][-1] == 16


def test_model_without_numpy_twin_is_refused(prepared_designs):
    """The roll-rate module defines no ``model_numpy``: refused, the message names it."""
    with pytest.raises(DesignCheckError, match="no numpy twin .define model_numpy"):
        ReferenceStep(prepared_designs["roll_rate"])


def test_bench_says_why_the_numpy_baseline_is_absent(prepared_designs):
    from nacgen.bench import project_baselines

    assert set(project_baselines(prepared_designs["r50_pitch"])) == {"numpy"}
    absent = project_baselines(prepared_designs["pendulum"])
    assert list(absent) == ["numpy_absent"] and "not affine in u" in absent["numpy_absent"]


def test_wrong_numpy_model_is_refused(r50):
    def wrong(y, ybar, theta):
        return np.array([ybar[0], theta[0] * ybar[0], 0.0]), theta[1]

    with pytest.raises(DesignCheckError, match="differs from the design's model"):
        ReferenceStep(r50, derivatives=wrong)


def test_the_old_module_path_still_works_with_a_warning():
    import importlib
    import sys

    from nacgen.errors import NacgenDeprecationWarning
    from nacgen.verify import numpy_step

    sys.modules.pop("benchmarks.numpy_step", None)
    with pytest.warns(NacgenDeprecationWarning, match="nacgen.verify.numpy_step"):
        old = importlib.import_module("benchmarks.numpy_step")
    assert old.ReferenceStep is numpy_step.ReferenceStep
