"""Model checks at generation, the Newton fallback, ybar samples in the network input,
the hedging-off check and the messages a new user meets first."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller import inversion
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS
from nacgen.errors import DesignCheckError, NacgenError
from nacgen.plant import checks
from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.validation import hedging_check
from tests.helpers import (
    R50,
    assert_matches_symbolic,
    assert_one_line_error,
    design_path,
    fresh_compiled,
    run_cli,
    variant,
    write_design,
)

MODULE = '''
import math
import casadi as ca
from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scenario, StepCommand

def plant():
    x = ca.SX.sym("x", 2); u = ca.SX.sym("u")
    return Plant("m", x, u, ca.vertcat(x[1], -x[1] + 3.0 * u), x[0], x[1], ("a", "b"), 0.02,
                 output=Signal.degrees("a"))

def model():
    y, ybar, u = ca.SX.sym("y"), ca.SX.sym("ybar"), ca.SX.sym("u")
    est = ca.SX.sym("est", 1)
    return ApproximateModel(y, ybar, u, est, ("k_hat",), (3.0,), ca.vertcat(ybar, {g}))

def scenarios():
    return [Scenario("nominal", "steps", 5.0, StepCommand((0.0, 1.0), (0.0, 20.0)))]
'''


def _design(tmp_path, g: str, **replace_keys):
    folder = tmp_path / "design"
    folder.mkdir(exist_ok=True)
    (folder / "m_plant.py").write_text(MODULE.replace("{g}", g))
    refs = {k: f'"m_plant.py:{k}"' for k in ("plant", "model", "scenarios")}
    return write_design(tmp_path, {**refs, "name": '"m"', **replace_keys},
                        source=design_path("pendulum"))


@pytest.mark.parametrize("g,match", [
    ("est[0] * math.sin(u)", "y^(2) is NaN or inf wherever it was evaluated"),
    ("est[0] * ca.sign(u) * ca.sqrt(ca.fabs(u))", "d y^(r)/du is not finite"),
    ("est[0] * ca.fabs(u)", "d y^(r)/du changes sign or vanishes"),
    ("est[0] * (u - 0.5) ** 2", "d y^(r)/du changes sign or vanishes"),
])
def test_a_model_the_inversion_cannot_use_is_refused(tmp_path, g, match):
    path = _design(tmp_path, g)
    assert_one_line_error(run_cli("generate", path, "--out", tmp_path / "gen"), match)
    assert not (tmp_path / "gen").exists()


def test_a_bounded_model_is_reported(tmp_path):
    path = _design(tmp_path, "est[0] * 2.0 * ca.tanh(1.5 * u)")
    result = run_cli("generate", path)
    assert result.returncode == 0, result.stderr
    assert "delivers pseudo-control [-" in result.stdout
    design = pipeline.prepare(path)
    low, high = design.input_map.v_range
    assert high == pytest.approx(3.0 * 2.0 * np.tanh(1.5 * 2.0), rel=1e-12)  # b0 = 1
    assert low == -high


def test_a_math_function_in_the_plant_is_refused():
    x, u = ca.SX.sym("x", 1), ca.SX.sym("u")
    import math
    plant = Plant("p", x, u, ca.vertcat(math.cos(x[0]) + u), x[0], ca.SX(0, 1), ("x",), 0.0,
                  output=Signal("x"))
    y, v = ca.SX.sym("y"), ca.SX.sym("v")
    model = ApproximateModel(y, ca.SX(0, 1), v, ca.SX.sym("k"), ("k",), (1.0,), v)
    with pytest.raises(DesignCheckError, match=r"xdot\[0\] is NaN or inf"):
        checks.check_finite(plant, model)


def test_the_newton_fallback_takes_the_achievable_extreme(tmp_path):
    """A saturating model asked beyond what it can deliver: the input range's end in the
    right direction, not the last command (which the old fallback held, often 0)."""
    path = _design(tmp_path, "est[0] * 2.0 * ca.tanh(1.5 * u)")
    design = pipeline.prepare(path)
    step = design.step
    state = step.initial_state()
    params = step.params()
    limit = design.spec.actuator.magnitude_limit
    unclipped = DIAGNOSTICS.index("delta_c_unclipped")  # the inversion's, before the limits

    def inverted(step_fn, y_c):
        out = step_fn(state, 0.0, 0.0, y_c, params)
        return float(np.array(out[2])[unclipped, 0]), int(np.array(out[2])[-1, 0])
    # at rest v is v_rm; a large command makes it far beyond g's range of +-6
    delta_c, status = inverted(step.function, 30.0)
    assert status & Status.INVERSION_FALLBACK
    assert delta_c == limit
    assert inverted(step.function, -30.0)[0] == -limit
    held = replace(design.spec, inversion=replace(design.spec.inversion, fallback="hold"))
    old = pipeline.prepare_spec(held, path)
    assert inverted(old.step.function, 30.0)[0] == 0.0  # the behaviour of nacgen 0.1


def test_best_candidate_never_picks_nan():
    u, v = ca.SX.sym("u"), 0.4
    g = ca.Function("g", [ca.SX.sym("y"), ca.SX(0, 1), u, ca.SX(0, 1)], [u])
    best = inversion.best_candidate(g, 0.0, ca.SX(0, 1), v, ca.SX(0, 1), [0.0, np.nan, 0.5])
    assert float(ca.evalf(best)) == 0.5


def test_ybar_samples_in_the_network_input(r50):
    """network.ybar_samples = 2: q(k) and q(k - d) join mu; compiled = symbolic
    (the variant of helpers.VARIANTS, which test_oracle.py compares with the oracle)."""
    design = variant("r50_pitch-ybar2")
    assert (design.spec.network.ybar_samples, design.spec.network.ybar_scale) == (2, 0.5)
    assert design.step.v0.shape[0] == r50.step.v0.shape[0] + 2
    assert "ybar_hist" in design.step.state_layout.names
    controller = fresh_compiled("r50_pitch-ybar2")
    assert_matches_symbolic(design.step, controller, 100)
    _, summary = pipeline.simulate(design, design.scenario("nominal", duration=5.0), controller)
    assert summary["healthy"]


def test_hedging_check_warns_for_a_design_that_relies_on_the_hedge(r50, r50_drivers):
    runner = pipeline.c_runner(r50, r50_drivers)
    assert hedging_check(r50, runner) is None
    # the paper's law (the committed anti-windup keeps even this one off the hedge)
    paper = pipeline.prepare_spec(replace(r50.spec, adaptation=replace(
        r50.spec.adaptation, limited="none", hold_time=0.0)), r50.source)
    tight = replace(paper, scenarios={**paper.scenarios, "nominal": replace(
        paper.scenario("nominal"), actuator=(0.05, 0.5),
        params={"gamma_w": 1.0, "gamma_v": 1.0, "k": 1.0})})  # faster, less leakage
    note = hedging_check(tight, pipeline.c_runner(paper, pipeline.fresh_drivers(paper)))
    assert note is not None and "relies on the hedge" in note


def test_a_bad_initial_state_is_a_clear_error(r50, r50_drivers):
    bad = replace(r50.scenario("nominal"), initial_state=(0.1, 0.2))
    with pytest.raises(NacgenError, match="initial_state needs 6 finite numbers"):
        pipeline.c_runner(r50, r50_drivers).run([bad])


def test_check_of_a_never_generated_design(tmp_path):
    path = write_design(tmp_path, source=R50)
    path.write_text(path.read_text().replace('name = "r50_pitch"', 'name = "fresh"'))
    result = run_cli("check", path)
    assert result.returncode == 1
    assert "holds no generated design (never generated?)" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
