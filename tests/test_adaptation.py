"""The options of the weight laws (27) and of integral action (docs/extensions.md): their
maths by hand and by finite differences, their design-file checks, and closed-loop runs
that show each doing what it claims.

The per-step agreement of the step, the C and the oracle with the options on is
test_oracle.py's (helpers.VARIANTS); the guard's ranges of their parameters are
test_guard_ranges.py's.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller import adaptation, linear_parts
from nacgen.design.linear import model_error_estimator
from nacgen.design.spec import load_design, structural_dict
from nacgen.errors import DesignFileError
from nacgen.simulation.closed_loop import PythonRunner
from nacgen.simulation.scenarios import Scenario, StepCommand
from tests.helpers import R50, design_path, variant, with_options


def _fn(inputs: list, outputs: list) -> ca.Function:
    return ca.Function("f", inputs, outputs)


def _value(fn: ca.Function, *args) -> np.ndarray:
    return np.array(fn(*args), dtype=float).ravel()


# -- anti-windup, the hold pause, the e-modification ----------------------------------

def test_weights_are_limited_only_when_the_limit_acts_and_the_network_is_on():
    d, h, nn = ca.SX.sym("d"), ca.SX.sym("h"), ca.SX.sym("nn")
    fn = _fn([d, h, nn], [adaptation.weights_limited(d, h, nn)])
    assert _value(fn, 0.5, 0.35, 1.0)[0] == 1.0
    assert _value(fn, 0.5, 0.35, 0.3)[0] == 1.0  # a fractional flag: the network acts
    assert _value(fn, 0.5, 0.35, 0.0)[0] == 0.0  # the network off: nothing to limit
    assert _value(fn, 0.2, 0.2, 1.0)[0] == 0.0


def test_hold_timer_counts_an_exactly_held_command_and_saturates():
    timer, prev, y_c = ca.SX.sym("t"), ca.SX.sym("p"), ca.SX.sym("c")
    hold_time, ramp, ts = 0.05, 0.02, 0.01
    fn = _fn([timer, prev, y_c], [adaptation.hold_timer(timer, prev, y_c, hold_time, ramp, ts)])
    t, previous, seen = 0.0, 0.0, []
    for command in [0.0] * 9 + [1.0, 1.0, 1.0 + 1e-15]:
        t = _value(fn, t, previous, command)[0]
        previous = command
        seen.append(t)
    assert seen[:5] == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05], abs=1e-15)
    assert seen[6:9] == [hold_time + ramp] * 3  # saturated at hold_time + ramp
    assert seen[9:] == [0.0, 0.01, 0.0]  # any change, however small, resets it


def test_hold_gate_is_one_then_a_ramp_then_zero():
    timer = ca.SX.sym("t")
    fn = _fn([timer], [adaptation.hold_gate(timer, 5.0, 2.0)])
    gates = [_value(fn, t)[0] for t in (0.0, 5.0, 5.5, 6.0, 7.0, 9.0)]
    assert gates == pytest.approx([1.0, 1.0, 0.75, 0.5, 0.0, 0.0], abs=1e-15)
    ramp = ca.SX.sym("r")
    zero_ramp = _fn([timer, ramp], [adaptation.hold_gate(timer, 5.0, ramp)])
    assert np.isfinite(_value(zero_ramp, 1.0, 0.0)[0])  # no division by 0 (the guard rejects)


def test_damping_sigma_e_and_leak_by_hand():
    k, xi, lim = ca.SX.sym("k"), ca.SX.sym("xi"), ca.SX.sym("l")
    sigma = _fn([k, xi], [adaptation.damping(k, xi, "sigma")])
    e_mod = _fn([k, xi], [adaptation.damping(k, xi, "e")])
    leak = _fn([k, xi, lim], [adaptation.damping(k, xi, "e", lim, 10.0)])
    assert _value(sigma, 2.0, -3.0)[0] == 2.0
    assert _value(e_mod, 2.0, -3.0)[0] == 6.0
    assert _value(leak, 2.0, -3.0, 1.0)[0] == 66.0 and _value(leak, 2.0, -3.0, 0.0)[0] == 6.0
    assert np.isnan(_value(e_mod, 2.0, np.nan)[0])  # NaN reaches the guard


# -- the Q-modification -------------------------------------------------------------

def test_q_fit_is_the_gradient_of_half_the_squared_residual():
    rng = np.random.default_rng(1)
    n = 4
    w, s, d = ca.SX.sym("w", n), ca.SX.sym("s", n), ca.SX.sym("d")
    rate = _fn([w, s, d], [adaptation.q_fit_rate(w, s, d)])
    w0, s0, d0 = rng.normal(size=n), rng.uniform(0, 1, n), 0.7

    def half_r2(wv):
        return 0.5 * (wv @ s0 - d0) ** 2
    numeric = [(half_r2(w0 + 1e-6 * e) - half_r2(w0 - 1e-6 * e)) / 2e-6 for e in np.eye(n)]
    np.testing.assert_allclose(_value(rate, w0, s0, d0), numeric, rtol=1e-7, atol=1e-9)


def test_window_sums_are_the_rectangle_rule():
    n_sigma, n_q, ts = 3, 4, 0.01
    sigma, delta = ca.SX.sym("s", n_sigma * n_q), ca.SX.sym("d", n_q)
    s, d = adaptation.window_sums(sigma, delta, n_sigma, ts)
    fn = _fn([sigma, delta], [s, d, adaptation.window_full(sigma, n_sigma)])
    lines = np.arange(1.0, 13.0)
    out = [np.array(o).ravel() for o in fn(lines, np.array([1.0, 2.0, 3.0, 4.0]))]
    np.testing.assert_allclose(out[0], ts * lines.reshape(n_q, n_sigma).sum(axis=0))
    assert out[1][0] == pytest.approx(ts * 10.0)
    full = [np.array(fn(np.tile([b, 0.5, 0.5], n_q), np.zeros(n_q))[2]).item()
            for b in (1.0, 0.0)]
    assert full == [1.0, 0.0]
    filling = np.tile([1.0, 0.5, 0.5], n_q)
    filling[-n_sigma] = 0.0  # the oldest sample not yet filled
    assert np.array(fn(filling, np.zeros(n_q))[2]).item() == 0.0


@pytest.mark.parametrize("name", ["r50_pitch", "pendulum", "roll_rate"])
def test_model_error_estimate_is_exact_at_dc(name):
    """The observer's error under a constant model error u settles at -(Abar - K Cbar)^-1
    bbar u; its innovation then gives back exactly u, while the projection of K times it
    on bbar (E_hat in place of E in the window identity) does not."""
    lin = variant(name).linear
    h = model_error_estimator(lin)
    u = 0.37
    eps = -np.linalg.solve(lin.abar - lin.k @ lin.cbar, lin.bbar) * u
    nu = lin.cbar @ eps
    assert (h @ nu).item() == pytest.approx(u, rel=1e-9)
    naive = (lin.bbar.T @ lin.k @ nu).item() / (lin.bbar.T @ lin.bbar).item()
    assert abs(naive - u) > 0.1 * u  # biased by the observer's error
    if name == "r50_pitch":
        assert naive * u < 0  # on R-50 even of the wrong sign


def test_model_error_sample_is_v_ad_minus_the_estimate(r50):
    lin = r50.linear
    h = model_error_estimator(lin)
    n_e, n_eta = lin.abar.shape[0], lin.compensator.a_c.shape[0]
    e, eta, e_hat, v_ad = (ca.SX.sym("e"), ca.SX.sym("eta", n_eta), ca.SX.sym("E", n_e),
                           ca.SX.sym("v"))
    fn = _fn([e, eta, e_hat, v_ad],
             [adaptation.model_error_sample(h, e, eta, e_hat, lin.cbar, v_ad)])
    rng = np.random.default_rng(2)
    args = (0.1, rng.normal(size=n_eta), rng.normal(size=n_e), 0.3)
    nu = np.concatenate(([args[0]], args[1])) - lin.cbar @ args[2]
    assert _value(fn, *args)[0] == pytest.approx(0.3 - (h @ nu).item(), rel=1e-12)


# -- concurrent learning ------------------------------------------------------------

def _cl_parts(n_mu=3, n2=2, p=3):
    v = ca.SX.sym("V", n_mu, n2)
    w = ca.SX.sym("W", n2 + 1)
    mu, delta = ca.SX.sym("mu", p * n_mu), ca.SX.sym("d", p)
    return v, w, mu, delta


def test_cl_rate_is_the_gradient_of_the_stack_fit():
    n_mu, n2, p, a = 3, 2, 3, 1.5
    v, w, mu, delta = _cl_parts(n_mu, n2, p)
    fn = _fn([v, w, mu, delta], [adaptation.cl_rate(v, w, mu, delta, a)])
    rng = np.random.default_rng(3)
    v0, w0 = rng.normal(size=(n_mu, n2)), rng.normal(size=n2 + 1)
    stack = rng.normal(size=(p, n_mu))
    stack[:, 0] = [1.0, 1.0, 0.0]  # two recorded points, one empty slot
    d0 = rng.normal(size=p)

    def cost(wv):
        total = 0.0
        for m, d in zip(stack, d0, strict=True):
            sb = np.concatenate(([1.0], 1.0 / (1.0 + np.exp(-a * (v0.T @ m)))))
            total += 0.5 * m[0] * (wv @ sb - d) ** 2
        return total
    numeric = [(cost(w0 + 1e-6 * e) - cost(w0 - 1e-6 * e)) / 2e-6 for e in np.eye(n2 + 1)]
    got = _value(fn, v0, w0, stack.ravel(), d0)
    np.testing.assert_allclose(got, numeric, rtol=1e-7, atol=1e-9)


def test_cl_records_every_spacing_samples_when_the_window_is_full():
    n_mu, p, spacing = 2, 2, 3
    stack, delta = ca.SX.sym("s", p * n_mu), ca.SX.sym("d", p)
    count, mu, mean, full = ca.SX.sym("c"), ca.SX.sym("mu", n_mu), ca.SX.sym("m"), ca.SX.sym("f")
    fn = _fn([stack, delta, count, mu, mean, full],
             list(adaptation.cl_record(stack, delta, count, mu, mean, spacing, full)))
    s, d, c = np.zeros(p * n_mu), np.zeros(p), 0.0
    for k in range(9):
        full_now = 0.0 if k < 3 else 1.0  # the window fills at the fourth sample
        out = [np.array(o, dtype=float).ravel() for o in fn(s, d, c, [1.0, k], k, full_now)]
        s, d, c = out[0], out[1], out[2][0]
    # due at k = 2 (window not full: skipped), 5 and 8: the two newest recorded, newest first
    np.testing.assert_array_equal(s, [1.0, 8.0, 1.0, 5.0])
    np.testing.assert_array_equal(d, [8.0, 5.0])
    assert c == 0.0


# -- integral action with the network -----------------------------------------------

def test_integrator_frozen_and_clamped_by_hand():
    nxt, eta, frozen, bound = ca.SX.sym("n", 3), ca.SX.sym("e", 3), ca.SX.sym("f"), ca.SX.sym("b")
    fn = _fn([nxt, eta, frozen, bound],
             [linear_parts.integrator_update(nxt, eta, frozen, bound)])
    assert list(_value(fn, [0.3, 1.0, 2.0], [0.2, 0.0, 0.0], 0.0, 1.0)) == [0.3, 1.0, 2.0]
    assert list(_value(fn, [0.3, 1.0, 2.0], [0.2, 0.0, 0.0], 1.0, 1.0)) == [0.2, 1.0, 2.0]
    assert list(_value(fn, [-3.0, 1.0, 2.0], [0.2, 0.0, 0.0], 0.0, 1.0)) == [-1.0, 1.0, 2.0]
    assert np.isnan(_value(fn, [np.nan, 1.0, 2.0], [0.2, 0.0, 0.0], 0.0, 1.0)[0])
    one = _fn([nxt[:1], eta[:1]], [linear_parts.integrator_update(nxt[:1], eta[:1], None, 0.5)])
    assert list(_value(one, [0.7], [0.0])) == [0.5]  # r = 1: the integrator is all of eta


# -- the design file ----------------------------------------------------------------

def _r50(tmp_path, adaptation_lines: str = "", compensator_lines: str = ""):
    text = R50.read_text().replace('"r50_pitch_plant.py', f'"{R50.parent.as_posix()}/'
                                   'r50_pitch_plant.py')
    for key in ("limited", "limited_leak", "hold_time", "hold_ramp",  # the paper's law: the
                *re.findall(r"^(\w+) =", adaptation_lines, flags=re.M)):  # committed options
        text = re.sub(rf"^{key} = .*\n", "", text, flags=re.M)  # off, the test's own in
    text = text.replace("[adaptation]", f"[adaptation]\n{adaptation_lines}", 1)
    text = text.replace("[compensator]", f"[compensator]\n{compensator_lines}", 1)
    path = tmp_path / "d.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("adaptation_lines, compensator_lines, match", [
    ('limited = "clamp"', "", "adaptation.limited must be one of 'none', 'freeze', 'leak'"),
    ('damping = "mu"', "", "adaptation.damping must be one of 'sigma', 'e'"),
    ("limited_leak = -1.0", "", "adaptation.limited_leak must be >= 0"),
    ("hold_time = -1.0", "", "adaptation.hold_time must be >= 0"),
    ("hold_ramp = 0.0", "", "adaptation.hold_ramp must be > 0"),
    ("q_window = 0.015", "", "adaptation.q_window must be 0 (off) or a positive multiple"),
    ("q_window = 20.0", "", "is 2000 samples, above the limit 1000"),
    ("gamma_q = -1.0", "", "gamma_q and gamma_cl must be >= 0"),
    ("cl_points = 5", "", "cl_points > 0 needs q_window > 0"),
    ("cl_points = 51\nq_window = 0.1", "", "adaptation.cl_points must be 0..50"),
    ("cl_points = 5\nq_window = 0.1\ncl_spacing = 0.005", "", "cl_spacing must be 0"),
    ("", "integral_freeze = true", "integral_freeze and integral_bound need integral = true"),
    ("", "integral_bound = -1.0", "compensator.integral_bound must be >= 0"),
])
def test_bad_option_values_are_one_line_errors(tmp_path, adaptation_lines, compensator_lines,
                                               match):
    with pytest.raises(DesignFileError, match=re.escape(match)):
        load_design(_r50(tmp_path, adaptation_lines, compensator_lines))


def test_options_in_the_design_file_reach_the_step(tmp_path):
    spec = load_design(_r50(tmp_path, 'limited = "leak"\nlimited_leak = 4.0\nhold_time = 8.0\n'
                            'q_window = 0.1\ngamma_q = 3.0\ncl_points = 4\ngamma_cl = 0.5'))
    prepared = pipeline.prepare_spec(spec, R50.resolve())
    params = dict(zip(prepared.step.param_layout.names, prepared.step.default_params,
                      strict=True))
    assert (params["limited_leak"], params["hold_time"], params["hold_ramp"],
            params["gamma_q"], params["gamma_cl"]) == (4.0, 8.0, 1.0, 3.0, 0.5)
    sizes = dict(prepared.step.state_layout.entries)
    n2, n_mu = spec.network.n2, prepared.step.v0.shape[0]
    assert (sizes["q_sigma"], sizes["q_delta"]) == (10 * (n2 + 1), 10)
    assert (sizes["cl_mu"], sizes["cl_delta"], sizes["cl_count"]) == (4 * n_mu, 4, 1)
    record = structural_dict(spec)["adaptation"]
    assert record["limited"] == "leak" and record["hold_time"] is True
    assert "limited_leak" not in record and "gamma_q" not in record  # runtime defaults


# -- closed-loop runs ---------------------------------------------------------------

class Recorder:
    """A backend that records every state it returns (and the step's inputs)."""

    def __init__(self, backend):
        self.backend, self.name = backend, backend.name
        self.states, self.params = [], None

    def step(self, state, y, ybar, y_c, params):
        out = self.backend.step(state, y, ybar, y_c, params)
        self.states.append(np.array(out[0]))
        self.params = params
        return out


#: The paper's weight law (27), the options of the committed design off.
PAPER_LAW = with_options(limited="none", hold_time=0.0, hold_ramp=1.0)


def _run(spec_change, command: StepCommand, duration: float, name: str = "r50_pitch"):
    """A closed loop of the design with ``spec_change`` on the symbolic step (None: the
    paper's law, :data:`PAPER_LAW`): its history and every state."""
    base = variant(name)
    spec = (spec_change or PAPER_LAW)(base.spec)
    design = pipeline.prepare_spec(spec, design_path(name).resolve())
    recorder = Recorder(pipeline.backend(design, "symbolic"))
    runner = PythonRunner(design.spec, design.plant, design.step, recorder)
    history = runner.run([Scenario("run", "", duration, command)])[0]
    return design, history, np.array(recorder.states)


@pytest.mark.slow
def test_hold_pause_lets_the_weights_relax_to_w0_on_a_sustained_command():
    """R-50, 1 deg held 40 s: with hold_time = 5 s the training stops after 6 s of the hold
    and the damping takes W back to W0 (= 0); without the pause the weights stay learned."""
    command = StepCommand([1.0], [1.0])
    _, plain, _ = _run(None, command, 40.0)
    design, paused, states = _run(with_options(limited="none", hold_time=5.0, hold_ramp=1.0),
                                  command, 40.0)
    t, ts = paused.t, design.spec.sample_time
    peak = np.max(paused.w_norm[(t > 1.0) & (t < 7.0)])
    assert peak > 0.01
    assert paused.w_norm[-1] < 1e-6 * peak  # relaxed to W0 = 0
    assert plain.w_norm[-1] > 0.1 * np.max(plain.w_norm)  # the paper's law keeps learning
    sl = design.step.state_layout.slices()
    timer = states[:, sl["hold_timer"]][:, 0]
    assert timer[-1] == pytest.approx(5.0 + 1.0)  # saturated at hold_time + hold_ramp
    assert np.all(np.diff(timer[int(1.5 / ts):]) >= 0)  # never reset while held


@pytest.mark.slow
def test_freeze_keeps_the_weights_from_learning_while_saturated():
    """R-50 with a command beyond its reach: on every limited sample the weights move only
    by the damping, W(k+1) - W0 = (1 - T_s gamma_w k)(W(k) - W0); without anti-windup they
    learn there."""
    command = StepCommand([1.0], [12.0])  # deg: beyond the DC limit (2.67 deg)
    for change, frozen in ((with_options(limited="freeze", hold_time=0.0), True), (None, False)):
        design, history, states = _run(change, command, 20.0)
        sl, pl = design.step.state_layout.slices(), design.step.param_layout.slices()
        # the magnitude hedge: the weights are limited when the magnitude clamp acts
        limited = np.abs(history.diagnostic("delta_c_unclipped")) \
            > design.spec.actuator.magnitude_limit  # the inversion's command, before the clip
        w = states[:, sl["W"]]
        params = design.step.params()
        decay = 1.0 - design.spec.sample_time * params[pl["gamma_w"]][0] * params[pl["k"]][0]
        rows = np.flatnonzero(limited[1:]) + 1
        assert rows.size > 100
        deviation = np.abs(w[rows] - decay * w[rows - 1])
        if frozen:
            assert np.max(deviation) <= 1e-12 * max(1.0, np.max(np.abs(w)))
        else:
            assert np.max(deviation) > 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("level", [3.0, 6.0])
def test_hold_pause_recovers_r50_after_a_saturating_hold(level):
    """R-50, a command beyond its reach held 60 s, then 0 for 120 s (issue 18's latch-up:
    the paper's law ends at the actuator's limit, theta at -2.7 deg): with
    hold_time = 5 s the actuator is off its limit from 10 s after the return and theta back
    at 0 over the last 30 s."""
    base = variant("r50_pitch")
    design = pipeline.prepare_spec(with_options(hold_time=5.0, hold_ramp=1.0)(base.spec),
                                   design_path("r50_pitch").resolve())
    runner = pipeline.c_runner(design, pipeline.fresh_drivers(design))
    history = runner.run([Scenario("latch", "", 180.0, StepCommand([1.0, 61.0], [level, 0.0]))])[0]
    t, limit = history.t, design.spec.actuator.magnitude_limit
    saturated = np.abs(history.delta_applied) >= 0.999 * limit
    assert not np.any(saturated[t > 71.0])  # off the limit within 10 s of the return
    assert np.degrees(np.sqrt(np.mean(history.y[t >= 150.0] ** 2))) <= 0.3
