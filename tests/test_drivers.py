"""The generated C drivers: whole closed-loop runs, step loops and batches against Python."""

import ctypes
from dataclasses import replace

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.codegen.interface import DRIVER_ERRORS
from nacgen.errors import BuildError
from nacgen.native.backends import binding_type
from nacgen.native.drivers import RunSettings
from nacgen.simulation.scenarios import Scale
from tests.helpers import random_inputs

#: Scenarios of every design compared C loop against Python loop (8 s each).
SCENARIOS = {"r50_pitch": ["nominal", "limits-unhedged", "noise", "delay-0.06"],
             "pendulum": ["nominal", "limits-hedged"], "roll_rate": ["nominal", "sine"]}


@pytest.mark.parametrize("name,scenario", [(d, s) for d, names in SCENARIOS.items()
                                           for s in names])
def test_c_closed_loop_equals_python_loop(prepared_designs, fresh, name, scenario):
    """Every design (roll_rate has no ybar): the C driver and the Python loop over the
    compiled step simulate the same run."""
    design = prepared_designs[name]
    run = design.scenario(scenario, duration=8.0)
    (h_c, m_c), = pipeline.run(design, pipeline.c_runner(design, fresh.drivers(design)), [run])
    h_p, m_p = pipeline.simulate(design, run, fresh.compiled(design))
    np.testing.assert_allclose(h_c.y, h_p.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_c, h_p.delta_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_applied, h_p.delta_applied, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.diag, h_p.diag, rtol=0, atol=1e-10)
    np.testing.assert_allclose(h_c.w_norm, h_p.w_norm, rtol=1e-12, atol=1e-14)
    for key in ("rms_error", "max_abs_W", "max_abs_V", "max_abs_delta_c"):
        assert m_c[key] == pytest.approx(m_p[key], rel=1e-10, abs=1e-14)
    assert np.max(np.abs(h_c.y)) > 0  # the run moved


def test_many_runs_in_one_call_are_independent(r50, r50_drivers):
    scenarios = [r50.scenario(n, duration=3.0) for n in r50.scenarios]
    runner = pipeline.c_runner(r50, r50_drivers)
    together = runner.run(scenarios)
    alone = [runner.run([s])[0] for s in scenarios]
    for h_t, h_a in zip(together, alone, strict=True):
        np.testing.assert_array_equal(h_t.y, h_a.y)
        np.testing.assert_array_equal(h_t.delta_c, h_a.delta_c)


def test_step_batch_equals_single_steps(r50, compiled, r50_drivers):
    states, y, ybar, y_c, params = random_inputs(r50.step, 50, seed=11)
    s_next, delta, diag = r50_drivers.step_batch(states.T.copy(), y, ybar.T.copy(), y_c,
                                                 params.T.copy())
    for i in range(50):
        ref = compiled.step(states[:, i], y[i], ybar[:, i], y_c[i], params[:, i])
        np.testing.assert_array_equal(s_next[i], ref[0])
        assert delta[i] == ref[1]
        np.testing.assert_array_equal(diag[i], ref[2])


def test_step_loop_equals_repeated_steps(r50, compiled, r50_drivers):
    state = r50.step.initial_state()
    params = r50.step.params()
    final, delta = r50_drivers.step_loop(25, state, 0.01, [0.02], 0.1, params)
    ref = state
    for _ in range(25):
        ref, ref_delta, _ = compiled.step(ref, 0.01, [0.02], 0.1, params)
    np.testing.assert_array_equal(final, ref)
    assert delta == ref_delta
    assert not np.array_equal(final, state)


def test_driver_rejects_excessive_delay_by_name(r50, r50_drivers):
    x0 = r50.step.initial_state()
    settings = RunSettings(magnitude_limit=0.3, rate_limit=3.0, sample_time=0.01,
                           delay_substeps=5000)
    with pytest.raises(BuildError, match="error code 1 .ERR_SETTINGS: .*delay_substeps"):
        r50_drivers.sim(np.zeros((1, 6)), np.zeros((1, 3)), x0[None], r50.step.default_params[None],
                        np.zeros((1, 5)), [settings])


def test_advance_equals_pure_steps(r50, fresh):
    """CompiledStep.advance (state kept in the C buffers) = a sequence of pure step() calls."""
    fast, pure = fresh.compiled(r50), fresh.compiled(r50)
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


def test_step_leaves_the_state_and_params_of_advance_alone(r50, fresh):
    """step() has buffers of its own: the held state and parameters are not touched."""
    compiled, other = fresh.compiled(r50), fresh.compiled(r50)
    state, params = r50.step.initial_state(), r50.step.params(gamma_w=0.5)
    for c in (compiled, other):
        c.reset(state)
        c.set_params(params)
    moved, _, _ = compiled.step(state, 0.05, [0.01], 0.2, r50.step.params())
    assert not np.array_equal(moved, state)
    np.testing.assert_array_equal(compiled.state, state)
    assert compiled.advance(0.01, [0.01], 0.1)[0] == other.advance(0.01, [0.01], 0.1)[0]
    np.testing.assert_array_equal(compiled.state, other.state)


def test_bound_step_refuses_a_null_binding_or_pointer(r50, fresh):
    """NAME_bound_step: ERR_ARGUMENT and nothing written for NULL b or a NULL buffer in it."""
    compiled = fresh.compiled(r50).compiled
    fn = compiled.lib.r50_pitch_bound_step
    fn.argtypes, fn.restype = [ctypes.c_void_p], ctypes.c_int
    code = {e.name: e.code for e in DRIVER_ERRORS}
    nx, n_diag = r50.step.initial_state().size, compiled.outputs[2].size
    buffers = {"state": r50.step.initial_state(), "ybar": np.zeros(1),
               "params": r50.step.params(), "state_next": np.full(nx, 7.0),
               "delta_c": np.full(1, 7.0), "diag": np.full(n_diag, 7.0)}
    before = {k: v.copy() for k, v in buffers.items()}
    assert fn(None) == code["ERR_ARGUMENT"]
    for missing in buffers:
        binding = binding_type(ctypes.c_double)(
            **{k: (0 if k == missing else v.ctypes.data) for k, v in buffers.items()},
            y=0.01, y_c=0.1)
        assert fn(ctypes.addressof(binding)) == code["ERR_ARGUMENT"], missing
        assert all(np.array_equal(buffers[k], before[k]) for k in buffers), missing
    binding = binding_type(ctypes.c_double)(**{k: v.ctypes.data for k, v in buffers.items()},
                                            y=0.01, y_c=0.1)
    assert fn(ctypes.addressof(binding)) == code["OK"]
    np.testing.assert_array_equal(buffers["state"], buffers["state_next"])
    assert not np.array_equal(buffers["state"], before["state"])


@pytest.mark.parametrize("variant", [
    {"input_delay": 0.0312},                                  # a fraction of an RK4 substep
    {"actuator_bandwidth": 40.0, "actuator_damping": 0.6},    # unmodelled actuator in series
    {"input_gain": 1.3, "plant_params": {"M_q": Scale(1.2), "tau": 0.05}},
    {"input_delay": 0.0451, "actuator_bandwidth": 60.0, "input_gain": 0.8},
])
def test_c_and_python_agree_on_perturbed_true_plants(r50, compiled, r50_drivers, variant):
    run = replace(r50.scenario("nominal", duration=4.0), **variant)
    (h_c, m_c), = pipeline.run(r50, pipeline.c_runner(r50, r50_drivers), [run])
    h_p, m_p = pipeline.simulate(r50, run, compiled)
    np.testing.assert_allclose(h_c.y, h_p.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_c.delta_c, h_p.delta_c, rtol=0, atol=1e-12)
    nominal, = pipeline.c_runner(r50, r50_drivers).run([r50.scenario("nominal", duration=4.0)])
    assert np.max(np.abs(h_c.y - nominal.y)) > 1e-6  # the perturbation changed the run


def test_the_substep_path_equals_the_fast_path(r50, r50_drivers):
    """A zero fraction taken through the substep-by-substep path (a tiny actuator bandwidth
    would change the plant, so: the fast path vs a delay of exactly 12 substeps + 0)."""
    from nacgen.simulation.setup import run_setup

    run = run_setup(r50.spec, r50.plant, r50.step, r50.scenario("nominal", duration=3.0))
    fast, = pipeline.c_runner(r50, r50_drivers).run_setups([run])
    # fraction 1e-300 > 0 forces the substep path; the first piece has length ~0
    slow, = pipeline.c_runner(r50, r50_drivers).run_setups([replace(run, delay_fraction=1e-300)])
    np.testing.assert_allclose(slow.y, fast.y, rtol=0, atol=1e-13)
