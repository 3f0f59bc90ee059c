"""Every committed design (r = 1, 2, 3): sizes, the network helps, short validation.

Includes the non-affine inversion of the pendulum (Newton iterations in the C step):
symbolic against compiled, convergence, and the hold fallback.
"""

import casadi as ca
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS
from nacgen.design import linear
from nacgen.design.spec import load_design
from nacgen.validation import all_finite, validate
from tests.helpers import DESIGNS, ROOT, design_path, random_inputs, write_design


@pytest.fixture(scope="module")
def pendulum(prepared_designs):
    return prepared_designs["pendulum"]


def test_relative_degree_and_sizes(design):
    r = DESIGNS[design.spec.name]
    assert design.spec.relative_degree == r
    lin = design.linear
    assert lin.abar.shape == (2 * r - 1, 2 * r - 1)
    assert lin.compensator.a_c.shape == (r - 1, r - 1)
    assert lin.k.shape == (2 * r - 1, r)
    assert np.max(np.linalg.eigvals(lin.abar).real) < 0
    assert design.spec.network.n1 >= design.plant.n


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_error_dynamics_have_the_requested_poles(name):
    """Abar (18) of the compensator (17) has the feedback and reduced-observer poles of the
    design file (the design stage itself, so a wrong sign shows here by name even though
    the Hurwitz check then refuses the design everywhere else)."""
    spec = load_design(design_path(name))
    a_g = np.asarray(spec.target.a, dtype=float)
    comp = linear.compensator(spec, a_g)
    abar, _ = linear.error_dynamics(spec.relative_degree, spec.target.b0, a_g, comp)
    wanted = np.sort_complex(np.array([*spec.compensator.feedback_poles,
                                       *spec.compensator.observer_poles]))
    got = np.sort_complex(np.linalg.eigvals(abar))
    np.testing.assert_allclose(got, wanted, rtol=1e-6,
                               err_msg=f"{name}: eigenvalues of Abar (18), the poles asked for")


def test_network_helps_in_nominal(design, fresh):
    c_drivers = fresh.drivers(design)
    runs = [design.scenario("nominal"), design.scenario("nominal", nn=False)]
    (_, with_nn), (_, without) = pipeline.simulate_many(design, runs, c_drivers)
    assert with_nn["finite"] and without["finite"]
    assert with_nn["rms_error"] < 0.8 * without["rms_error"]


def test_validate_short_horizon(design, fresh, tmp_path):
    rows = validate(design, tmp_path, duration=1.0, progress=False,
                    generated=fresh.generated(design.spec.name))
    assert all_finite(rows)
    assert {r["scenario"] for r in rows} == set(design.scenarios)
    assert (tmp_path / "summary.png").is_file()


def _g_hat(design):
    from nacgen.controller import inversion
    return inversion.pseudo_control_map(design.model, design.linear.b0, design.linear.a)


def test_pendulum_model_is_not_affine(pendulum, prepared_designs):
    from nacgen.controller import inversion
    assert not inversion.is_affine(pendulum.model)
    assert inversion.is_affine(prepared_designs["roll_rate"].model)


def test_newton_converges_in_the_step(pendulum, fresh):
    """The inversion's command (delta_c_unclipped, before the actuator's limits) satisfies
    g_r_hat(y, ybar, delta_c) = v (to the tolerance)."""
    step = pendulum.step
    states, y, ybar, y_c, params = random_inputs(step, 200, seed=9)
    g_hat = _g_hat(pendulum)
    estimates = slice(len(step.param_layout.names) - 2, None)
    compiled = fresh.compiled(pendulum)
    converged = 0
    for i in range(200):
        _, _, diag = compiled.step(states[:, i], y[i], ybar[:, i], y_c[i], params[:, i])
        delta_c = diag[DIAGNOSTICS.index("delta_c_unclipped")]
        status = int(diag[-1])
        if status & Status.INVERSION_FALLBACK:
            continue
        converged += 1
        v = diag[0]
        g = float(g_hat(y[i], ybar[:, i], delta_c, params[estimates, i]))
        assert abs(g - v) <= pendulum.spec.inversion.tolerance * (1 + abs(v))
    assert converged >= 190


def test_newton_fallback_holds_last_command(pendulum, fresh):
    """Zero control power: no root, Newton divides by zero; the step holds and says so."""
    step = pendulum.step
    compiled = fresh.compiled(pendulum)
    state = step.initial_state()
    sl = step.state_layout.slices()
    state[sl["delta_c_hat"]] = 0.25
    params = step.params(thrust_hat=0.0)
    state_next, delta_c, diag = compiled.step(state, 0.1, [0.0], 0.5, params)
    assert delta_c == 0.25
    assert int(diag[-1]) & Status.INVERSION_FALLBACK
    assert np.all(np.isfinite(state_next))
    sym = step.function(state, 0.1, 0.0, 0.5, params)
    assert float(sym[1]) == 0.25


def test_too_few_newton_iterations_fall_back(tmp_path):
    """One Newton iteration from the last command misses a large step in v: fallback."""
    path = write_design(tmp_path, {"newton_iterations": "1"},
                        source=ROOT / "design" / "pendulum.toml")
    design = pipeline.prepare(path)
    fn = design.step.function
    state = design.step.initial_state()
    out_1 = fn(state, 0.0, 0.0, 0.6, design.step.default_params)
    assert int(np.array(out_1[2])[-1, 0]) & Status.INVERSION_FALLBACK
    full = pipeline.prepare(ROOT / "design" / "pendulum.toml").step.function
    out_12 = full(state, 0.0, 0.0, 0.6, design.step.default_params)
    assert not int(np.array(out_12[2])[-1, 0]) & Status.INVERSION_FALLBACK
    assert abs(float(out_12[1])) > 0.1


def test_r1_design_has_no_compensator_state_and_no_ybar(prepared_designs):
    """r = 1: the compensator is a static gain and only y is measured (empty ybar)."""
    design = prepared_designs["roll_rate"]
    assert design.step.state_layout.slices()["eta"] == slice(1, 1)
    assert design.step.function.numel_in(2) == 0
    out = design.step.function(design.step.initial_state(), 0.0, ca.DM(0, 1), 0.1,
                               design.step.default_params)
    assert float(out[1]) > 0  # a positive roll-rate command gives positive aileron
