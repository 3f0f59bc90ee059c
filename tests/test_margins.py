"""nacgen margin: the searches, the failure criterion, the linear loop, and their agreement."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from nacgen import pipeline
from nacgen.controller.status import Status
from nacgen.controller.step import DIAGNOSTICS
from nacgen.margins import Criterion, criterion, loop, margins
from nacgen.margins.search import MarginRuns, probe_scenario, run_searches, scan_then_bisect
from nacgen.simulation.history import History
from nacgen.simulation.setup import run_setup
from tests.helpers import R50, ROOT, assert_one_line_error, run_cli, write_design

LTI = ROOT / "tests" / "designs" / "lti.toml"


# ----------------------------------------------------------------- the searches


def drive(search, healthy) -> tuple[tuple, int]:
    """Run one search against a predicate; its result and the number of rounds."""
    rounds = 0

    def evaluate(pairs):
        nonlocal rounds
        rounds += 1
        return [healthy(v) for _, v in pairs]

    return run_searches({"s": search}, evaluate)["s"], rounds


def test_scan_then_bisect_brackets_a_threshold():
    (good, bad), _ = drive(scan_then_bisect(np.arange(0, 1.01, 0.01), 1e-4), lambda d: d < 0.4321)
    assert good < 0.4321 <= bad and bad - good <= 1e-4


def test_scan_finds_the_first_failure_pocket_not_the_largest():
    grid = np.arange(0, 1.01, 0.05)
    (good, _), _ = drive(scan_then_bisect(grid, 1e-3, chunk=4),
                         lambda d: not (0.21 < d < 0.27 or d > 0.6))
    assert abs(good - 0.21) <= 1e-3


def test_scan_without_failure_returns_none():
    (good, bad), rounds = drive(scan_then_bisect(np.arange(0, 1.01, 0.1), 1e-3, chunk=4),
                                lambda d: True)
    assert bad is None and good == pytest.approx(1.0) and rounds == 3   # 10 points, 4 a round


def test_relative_bisection_of_gains():
    (good, bad), _ = drive(scan_then_bisect(2.0 ** (np.arange(0, 40) / 12), 1e-3,
                                            relative=True), lambda g: g < 2.517)
    assert good < 2.517 <= bad and bad / good - 1 <= 1e-3


def test_searches_share_each_c_call():
    """Two searches in lock-step: one evaluate call per round, holding both searches' asks;
    the scan in one round (chunk 20 > 10 points), then 7 and 9 bisection steps."""
    calls = []

    def evaluate(pairs):
        calls.append(sorted({name for name, _ in pairs}))
        return [v < 0.55 if name == "a" else v < 3.1 for name, v in pairs]

    found = run_searches({"a": scan_then_bisect(np.linspace(0, 1, 11), 1e-3, chunk=20),
                          "b": scan_then_bisect(np.linspace(1, 5, 11), 1e-3, chunk=20)},
                         evaluate)
    assert calls[:8] == [["a", "b"]] * 8 and calls[8:] == [["b"]] * 2
    assert found["a"][0] < 0.55 <= found["a"][1] and found["b"][0] < 3.1 <= found["b"][1]


# ----------------------------------------------------------------- the criterion


def hand_made(y: np.ndarray, status: np.ndarray | None = None) -> History:
    """A run whose output is ``y`` (command 0, so e = -y), healthy statuses by default."""
    n = y.size
    diag = np.zeros((n, len(DIAGNOSTICS)))
    if status is not None:
        diag[:, DIAGNOSTICS.index("status")] = status
    zeros = np.zeros(n)
    return History(np.arange(n) * 0.01, y, zeros, zeros, zeros, diag, zeros, zeros, 0.0, 0.0,
                   0.0, 1.0, 1.0)


T = np.arange(6000) * 0.01
REFERENCE = criterion.Reference(max_ideal_error=0.01, max_increment=1e-3)


DEFAULT = Criterion()


def judge(y, status=None, rule=DEFAULT):
    return criterion.judge(hand_made(y, status), np.zeros(y.size), 0, REFERENCE, rule)


def test_criterion_flags_a_slowly_diverging_run_the_error_rule_misses():
    """An oscillation growing by 2 % a second, still well inside 3x the reference error."""
    y = 1e-3 * np.exp(0.02 * T) * np.sin(5 * T)
    verdict = judge(y)
    assert verdict.failed and "growing oscillation" in verdict.reasons[0]
    assert verdict.max_ideal_error < 3 * REFERENCE.max_ideal_error
    assert not judge(y, rule=Criterion(growth=False)).failed      # the 3x rule alone passes it


def test_criterion_passes_a_decaying_run_with_an_offset():
    """A stable loop settling with a constant offset (R-50 with the network off): |e|
    stays large, its increments decay."""
    y = 0.02 * (1 - np.exp(-T)) + 1e-3 * np.exp(-0.05 * T) * np.sin(5 * T)
    verdict = judge(y, rule=Criterion(factor=math.inf))
    assert not verdict.failed and verdict.growth_ratio < 1


def test_criterion_flags_error_limit_saturation_and_divergence():
    y = 0.05 * (1 - np.exp(-T))                                   # 5x the reference error
    assert judge(y).reasons == ["error 5x the reference run's (limit 3x)"]
    assert not judge(y, rule=Criterion(factor=6.0)).failed
    status = np.zeros(T.size)
    status[-10:] = Status.ACTUATOR_LIMITED                       # a bounded limit cycle
    assert judge(np.zeros(T.size), status).reasons == [
        "actuator saturated in the last quarter of the hold"]
    assert not judge(np.zeros(T.size), status, Criterion(saturation=False)).failed
    diverged = np.concatenate([np.zeros(T.size - 5), [1e3, 1e9, np.inf, np.nan, np.nan]])
    verdict = judge(diverged)
    assert verdict.reasons[0] == "not healthy: non-finite values"
    assert math.isinf(verdict.max_ideal_error)


def test_increments_at_round_off_are_not_growth():
    y = np.concatenate([np.zeros(3000), 1e-20 * np.arange(3000)])
    assert not judge(y).failed


# ----------------------------------------------------------------- the linear loop


@pytest.fixture(scope="module")
def r50_run(r50):
    return run_setup(r50.spec, r50.plant, r50.step, r50.scenario("nominal", nn=False))


def fine_samples(a, b, c, u, delay, ts):
    """``y(k T)`` of ``x' = A x + B u(t - delay)`` with u held per sample, by DOP853 between
    the input's switching instants (so the integrator never steps over one)."""
    n = len(u)
    switches = np.arange(n) * ts + delay
    breaks = np.unique(np.concatenate([np.arange(n + 1) * ts, switches[switches < n * ts]]))

    def held(t):
        k = int(np.floor((t - delay) / ts + 1e-9))
        return float(u[k]) if 0 <= k < n else 0.0

    x, out = np.zeros(a.shape[0]), {0: 0.0}
    for t0, t1 in zip(breaks[:-1], breaks[1:], strict=True):
        force = b[:, 0] * held(0.5 * (t0 + t1))
        x = scipy.integrate.solve_ivp(lambda t, s, f=force: a @ s + f, (t0, t1), x,
                                      method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        if abs(t1 / ts - round(t1 / ts)) < 1e-9:
            out[int(round(t1 / ts))] = float(c[0] @ x)
    return np.array([out[k] for k in range(n)])


def discrete_samples(sys, u):
    a, b, c = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    x, y = np.zeros(a.shape[0]), np.zeros(len(u))
    for k, uk in enumerate(u):
        y[k] = c[0] @ x
        x = a @ x + b[:, 0] * uk
    return y


@pytest.mark.parametrize("delay", [0.0, 0.0025, 0.01, 0.03, 0.0345, 0.0512, 0.0999])
def test_fractional_delay_discretisation_matches_fine_simulation(r50, r50_run, delay):
    a, b, c = loop.plant_matrices(r50.plant, r50_run.plant_params)
    u = np.random.default_rng(7).standard_normal(80) * 0.01
    exact = fine_samples(a, b, c, u, delay, 0.01)
    disc = discrete_samples(loop.delayed_zoh(a, b, c, 0.01, delay), u)
    assert np.max(np.abs(disc - exact)) <= 1e-9 * np.max(np.abs(exact))


def test_delay_states_and_whole_samples(r50, r50_run):
    a, b, c = loop.plant_matrices(r50.plant, r50_run.plant_params)
    assert loop.delayed_zoh(a, b, c, 0.01, 0.03).nstates == 6 + 3   # 0.03 / 0.01: 3 samples
    assert loop.delayed_zoh(a, b, c, 0.01, 0.0345).nstates == 6 + 4


def test_expm_equals_scipy():
    rng = np.random.default_rng(0)
    for scale in (0.0, 0.01, 1.0, 30.0):
        m = rng.standard_normal((7, 7)) * scale
        ref = scipy.linalg.expm(m)
        assert np.max(np.abs(loop.expm(m) - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_controller_from_the_jacobians_is_the_step(r50, r50_run):
    """Network off, inside the limits: the reduced LTI controller reproduces the step."""
    sys = loop.controller_ss(r50, r50_run)
    assert sys.nstates == 5 and sys.input_labels == ["y", "ybar0", "y_c"]
    assert loop.feedback_part(sys, 2).nstates == 2      # y does not drive the reference model
    params = r50.step.params(nn_enabled=0.0, magnitude_limit=1e3, rate_limit=1e6)
    inputs = np.random.default_rng(0).standard_normal((300, 3)) * 0.05
    state, xk = r50.step.initial_state(), np.zeros(sys.nstates)
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    worst = scale = 0.0
    for row in inputs:
        nxt, delta_c, diag = r50.step.function(state, row[0], row[1], row[2], params)
        lin = float((c @ xk + d @ row)[0])
        worst, scale = max(worst, abs(lin - float(delta_c))), max(scale, abs(float(delta_c)))
        state, xk = np.array(nxt).ravel(), a @ xk + b @ row
    assert worst <= 1e-10 * scale


@pytest.fixture(scope="module")
def r50_linear(r50, r50_run):
    return loop.linear_margins(r50, r50_run)


def test_r50_linear_margins_by_phase_gain_and_eigenvalues(r50, r50_run, r50_linear):
    m = r50_linear
    assert m.exact and m.controller_order == 2 and m.plant_order == 9
    k_y = loop.feedback_part(m.controller, 2)
    assert loop.is_stable(k_y, m.plant, m.gain_margin_high * (1 - 1e-4))
    assert not loop.is_stable(k_y, m.plant, m.gain_margin_high * (1 + 1e-4))
    assert m.gain_margin_low is None and all(loop.is_stable(k_y, m.plant, g)
                                             for g in (1e-3, 0.1, 0.5))
    assert abs(m.delay_margin_eig_s - m.delay_margin_s) < 1e-5    # relative degree 3
    assert loop.is_stable(k_y, loop.plant_ss(r50, r50_run, m.delay_margin_eig_s - 1e-5))
    assert not loop.is_stable(k_y, loop.plant_ss(r50, r50_run, m.delay_margin_eig_s + 1e-5))


def test_python_control_agrees_and_the_negative_pm_crossover_does_not_bind(r50_linear):
    m = r50_linear
    pc = m.python_control
    assert np.allclose(pc["gain_crossovers_rad_s"], m.crossings.wgc, rtol=1e-6)
    assert np.allclose(pc["phase_margins_deg"], m.crossings.pm_deg, rtol=1e-6)
    assert min(abs(g / m.gain_margin_high - 1) for g in pc["gain_margins"]) < 1e-6
    # |L| crosses 1 twice; python-control's "smallest |PM|" would be -85.7 deg
    assert len(m.crossings.wgc) == 2 and min(m.crossings.pm_deg) < 0 < m.phase_margin_deg


def test_c_loop_at_a_fractional_delay_is_the_exact_linear_loop(r50, r50_drivers, r50_run):
    """The C driver's split substeps against the exact discretisation: extra 13.7 ms (not a
    multiple of the 2.5 ms RK4 step) and gain 1.3, limits out of reach."""
    scenario = replace(probe_scenario(r50, nn=False), duration=8.0, actuator=(1e3, 1e6))
    runs = MarginRuns(r50, scenario, 1.0, Criterion(), pipeline.c_runner(r50, r50_drivers))
    (h,) = runs.runner.run_setups([replace(runs.setup("delay", 0.0137), input_gain=1.3)])
    controller = loop.controller_ss(r50, runs.base)
    plant = loop.plant_ss(r50, replace(runs.base, input_gain=1.3), 0.0137)
    ak, bk, ck, dk = (np.asarray(m) for m in (controller.A, controller.B, controller.C,
                                              controller.D))
    ap, bp, cp = (np.asarray(m) for m in (plant.A, plant.B, plant.C))
    xc, xp, y = np.zeros(ak.shape[0]), np.zeros(ap.shape[0]), np.zeros(h.y.size)
    for k, command in enumerate(h.y_c):
        inputs = np.concatenate([cp @ xp, [command]])
        y[k] = inputs[0]
        u = float((ck @ xc + dk @ inputs)[0])
        xc, xp = ak @ xc + bk @ inputs, ap @ xp + bp[:, 0] * u
    assert np.max(np.abs(h.y - y)) < 1e-6 * np.max(np.abs(y))
    assert np.max(np.abs(y)) > 0.005


# ----------------------------------------------------------------- search against linear loop


@pytest.fixture(scope="module")
def lti_design(tmp_path_factory):
    """The test design whose plant is a control.StateSpace, with its C built."""
    design = pipeline.prepare(LTI)
    out = pipeline.generate(design, tmp_path_factory.mktemp("lti") / "generated")
    return design, pipeline.c_runner(design, pipeline.drivers(design, out))


@pytest.fixture(scope="module")
def linear_plant_margins(r50, r50_drivers, lti_design):
    """Every design whose plant is linear, network off, default criterion."""
    design, runner = lti_design
    return {"r50_pitch": margins(r50, nn=False, runner=pipeline.c_runner(r50, r50_drivers)),
            "lti": margins(design, nn=False, runner=runner)}


@pytest.mark.parametrize("name", ["r50_pitch", "lti"])
def test_search_margins_equal_the_linear_loop_within_resolution(linear_plant_margins, name):
    result = linear_plant_margins[name]
    lin = result.linear
    assert lin.exact
    good, bad = result.delay
    assert bad - good <= result.resolution_s
    for linear_dm in (lin.delay_margin_s, lin.delay_margin_eig_s):
        assert abs(good - linear_dm) <= result.resolution_s
    good, bad = result.gain_high
    assert bad / good - 1 <= result.gain_resolution
    assert abs(good / lin.gain_margin_high - 1) <= result.gain_resolution
    assert result.gain_low[1] is None and lin.gain_margin_low is None   # none at all


def test_the_error_rule_alone_overshoots_the_stability_margin(r50, r50_drivers,
                                                              linear_plant_margins):
    """10 ms beyond the loop's instability a 60 s run still passes the 3x rule."""
    lin = linear_plant_margins["r50_pitch"].linear
    runner = pipeline.c_runner(r50, r50_drivers)
    probe = probe_scenario(r50, nn=False)
    beyond = lin.delay_margin_eig_s + 0.01
    only_error = MarginRuns(r50, probe, 60.0, Criterion(growth=False, saturation=False), runner)
    assert not only_error.evaluate([("delay", beyond)])[0].failed
    default = MarginRuns(r50, probe, 60.0, Criterion(), runner)
    assert "growing oscillation" in default.evaluate([("delay", beyond)])[0].reasons[0]


# ----------------------------------------------------------------- the command


@pytest.fixture(scope="module")
def r50_nn_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("margin")
    result = run_cli("margin", R50, "--json", "--out", out)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout), out


def test_margin_json_with_the_network(r50_nn_json):
    s, out = r50_nn_json
    assert s["nn"] is True and "linear_delay_margin_s" not in s
    for key in ("delay_margin_s", "total_delay_s", "gain_margin_low", "gain_margin_high",
                "resolution_s", "delay_range_s", "gain_range"):
        assert key in s
    assert s["resolution_s"] == pytest.approx(0.001)
    assert s["total_delay_s"] == pytest.approx(s["delay_margin_s"] + 0.03)
    assert 0 < s["delay_margin_s"] < s["delay_range_s"][1]
    # null: stable down to the smallest factor scanned
    assert (s["gain_margin_low"] is None or s["gain_margin_low"] < 1) and \
        s["gain_margin_high"] > 1
    assert s["failures"]["delay"]["at"] - s["delay_margin_s"] <= s["resolution_s"]
    curve = s["delay_curve"]
    assert curve[0][0] == pytest.approx(0.01) and not curve[-1][2]
    assert (out / "r50_pitch_nn.png").stat().st_size > 10_000


def test_margin_json_without_the_network_reports_both(tmp_path):
    result = run_cli("margin", R50, "--no-nn", "--json", "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    s = json.loads(result.stdout)
    assert s["nn"] is False and s["linear_exact"] is True
    assert s["gain_margin_low"] is None and s["linear_gain_margin_low"] is None
    assert abs(s["delay_margin_s"] - s["linear_delay_margin_s"]) <= s["resolution_s"]
    assert all(s["linear_agrees"].values())
    assert (tmp_path / "r50_pitch_no-nn.png").exists()


def test_margin_text_and_user_errors(tmp_path):
    paper = write_design(tmp_path, {"hold_time": "0.0"})  # no pause
    assert run_cli("generate", paper).returncode == 0
    result = run_cli("margin", paper, "--hold", "150", "--out", tmp_path)
    assert_one_line_error(result, "fails at the design's own delay and gain")
    assert_one_line_error(run_cli("margin", R50, "--scenario", "nope"), "unknown scenario")
    assert run_cli("margin", R50, "--factor", "0.5").returncode == 2
    result = run_cli("margin", R50, "--scenario", "doublet", "--no-nn", "--hold", "30",
                     "--factor", "inf", "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    assert "delay margin:" in result.stdout and "linear loop:" in result.stdout
    assert (tmp_path / "r50_pitch_doublet_no-nn.png").exists()


def test_a_loop_with_an_integrator_and_an_unstable_one_are_reported(r50, r50_run):
    """A pole at z = 1 (integral action) gives an infinite response, not an error; a loop
    unstable at the design point says so."""
    integrator = ct.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.01)
    assert np.isinf(loop.frequency_response(integrator, [0.0, 1.0])[0])
    m = loop.linear_margins(r50, replace(r50_run, input_gain=3.0))   # beyond its 2.52
    assert not m.stable and m.spectral_radius > 1
