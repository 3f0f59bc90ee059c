"""The generated C drivers: whole closed-loop runs, step loops and batches against Python."""

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.simulation.scenarios import SCENARIOS, get_scenario
from tests.test_codegen import random_inputs


@pytest.fixture(scope="module")
def drivers(r50):
    return pipeline.drivers(r50)


@pytest.mark.parametrize("name", ["nominal", "limits-unhedged", "noise", "delay-0.06"])
def test_c_closed_loop_equals_python_loop(r50, compiled, drivers, name):
    scenario = get_scenario(name, duration=8.0)
    (h_c, m_c), = pipeline.simulate_many(r50, [scenario], drivers)
    h_p, m_p = pipeline.simulate(r50, scenario, compiled)
    np.testing.assert_allclose(h_c.y, h_p.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_c, h_p.delta_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_applied, h_p.delta_applied, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.diag, h_p.diag, rtol=0, atol=1e-10)
    np.testing.assert_allclose(h_c.w_norm, h_p.w_norm, rtol=1e-12, atol=1e-14)
    for key in ("rms_error_deg", "max_abs_W", "max_abs_V", "max_abs_delta_c"):
        assert m_c[key] == pytest.approx(m_p[key], rel=1e-10, abs=1e-14)


def test_many_runs_in_one_call_are_independent(r50, drivers):
    scenarios = [get_scenario(n, duration=3.0) for n in SCENARIOS]
    together = pipeline.simulate_many(r50, scenarios, drivers)
    alone = [pipeline.simulate_many(r50, [s], drivers)[0] for s in scenarios]
    for (h_t, _), (h_a, _) in zip(together, alone, strict=True):
        np.testing.assert_array_equal(h_t.y, h_a.y)
        np.testing.assert_array_equal(h_t.delta_c, h_a.delta_c)


def test_step_batch_equals_single_steps(r50, compiled, drivers):
    states, y, ybar, y_c, params = random_inputs(r50.step, 50, seed=11)
    s_next, delta, diag = drivers.step_batch(states.T, y, ybar.T, y_c, params.T)
    for i in range(50):
        ref = compiled.step(states[:, i], y[i], ybar[:, i], y_c[i], params[:, i])
        np.testing.assert_array_equal(s_next[i], ref[0])
        assert delta[i] == ref[1]
        np.testing.assert_array_equal(diag[i], ref[2])


def test_step_loop_equals_repeated_steps(r50, compiled, drivers):
    state = r50.step.initial_state()
    params = r50.step.params()
    final, delta = drivers.step_loop(25, state, 0.01, [0.02], 0.1, params)
    ref = state
    for _ in range(25):
        ref, ref_delta, _ = compiled.step(ref, 0.01, [0.02], 0.1, params)
    np.testing.assert_array_equal(final, ref)
    assert delta == ref_delta
    assert not np.array_equal(final, state)


def test_driver_rejects_excessive_delay(r50, drivers):
    from nacgen.errors import BuildError
    x0 = r50.step.initial_state()
    with pytest.raises(BuildError, match="error code 1"):
        drivers.sim(np.zeros((1, 6)), x0[None], r50.step.default_params[None], np.zeros((1, 5)),
                    [[0.3, 3.0, 5000, 0.01, 0.0]])


def test_advance_equals_pure_steps(r50):
    """CompiledStep.advance (state kept in the C buffers) = a sequence of pure step() calls."""
    fast, pure = pipeline.backend(r50, "compiled"), pipeline.backend(r50, "compiled")
    params = r50.step.params(gamma_w=0.5)
    state = r50.step.initial_state()
    fast.reset(state)
    fast.set_params(params)
    for k in range(60):
        y, y_c = 0.003 * k, 0.1 if k > 5 else 0.0
        delta_fast, diag_fast = fast.advance(y, [0.01], y_c)
        state, delta_pure, diag_pure = pure.step(state, y, [0.01], y_c, params)
        assert delta_fast == delta_pure
        np.testing.assert_array_equal(diag_fast, diag_pure)
    np.testing.assert_array_equal(fast.state, state)
    assert not np.array_equal(state, r50.step.initial_state())
