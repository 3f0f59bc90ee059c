"""Scenario classes of operation (nacgen/simulation/operation.py) and the hold limits they are
sized from (nacgen/simulation/feasibility.py)."""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.design.spec import load_design
from nacgen.errors import DesignFileError, NacgenError
from nacgen.simulation import feasibility, operation
from nacgen.simulation.health import ideal_response
from nacgen.simulation.metrics import wrong_side_s
from nacgen.simulation.scenarios import Scenario, StepCommand
from tests.helpers import R50


def test_tracking_input_makes_the_linearised_plant_follow_the_reference(r50):
    """Driving the linearised plant with the computed input gives the reference response."""
    rm = r50.linear.reference_model
    t = np.arange(0.0, 60.0, 0.001)
    u = feasibility.tracking_input(r50.plant, rm, t)
    a, b, c = r50.plant.linearization()
    y = np.asarray(ct.forced_response(ct.ss(a, b, c, 0), t, u).outputs).ravel()
    y_ref = np.asarray(ct.forced_response(ct.ss(rm.a, rm.b[:, :1], np.eye(3)[:1], 0), t,
                                          np.ones_like(t)).outputs).ravel()
    assert np.max(np.abs(y - y_ref)) < 1e-3 * np.max(np.abs(y_ref))


def test_r50_holds_are_limited_by_its_right_half_plane_zero(r50):
    spec = r50.spec
    lim = feasibility.hold_limits(r50.plant, r50.linear.reference_model, 119.0,
                                  spec.actuator.magnitude_limit, spec.actuator.rate_limit,
                                  spec.sample_time)
    assert r50.output.shown(lim.dc) == pytest.approx(0.35 * 0.13332 * 180 / np.pi, rel=1e-3)
    # the exact-tracking input grows like exp(0.0139 t): far below the DC bound
    assert 0.5 < r50.output.shown(lim.tracked) < 0.8 < r50.output.shown(lim.dc) / 3


def test_library_has_every_class(design):
    names = set(design.scenarios)
    assert {"hold-tracked-50%", "hold-tracked-90%", "hold-infeasible", "noise-1", "noise-2",
            "random-long", "delay-near-margin"} <= names
    holds = [s for s in design.scenarios.values() if s.name.startswith("hold-")]
    assert all(s.window == design.spec.operation.hold_window for s in holds)
    noise = design.scenarios["noise-2"].noise.y_std, design.scenarios["noise-1"].noise.y_std
    assert noise[0] >= 2 * noise[1]


def test_hold_sizes_follow_the_limits(r50):
    lim = operation.limits(r50.spec, r50.plant, r50.linear.reference_model)
    lib = r50.scenarios
    assert lib["hold-tracked-90%"].command.values[-1] == pytest.approx(
        r50.output.shown(0.9 * lim.tracked))
    assert lib["hold-dc-60%"].command.values[-1] == pytest.approx(r50.output.shown(0.6 * lim.dc))
    assert lib["hold-infeasible"].command.values[-1] > r50.output.shown(lim.dc)


def test_random_steps_are_reproducible_and_bounded():
    op = load_design(R50).operation
    a, b = operation.random_steps(op), operation.random_steps(op)
    assert a == b and len(a.times) > 30
    assert max(abs(v) for v in a.values) <= op.random_amplitude
    other = operation.random_steps(dataclasses.replace(op, random_seed=op.random_seed + 1))
    assert other.values != a.values


def test_a_library_name_clashing_with_a_class_is_refused(r50):
    clash = {**r50.scenarios, "noise-1": r50.scenarios["nominal"]}
    clash = {k: v for k, v in clash.items()
             if not k.startswith(("hold-", "random", "delay-n", "recover-", "sine-"))}
    with pytest.raises(NacgenError, match="'noise-1' of the library has the name of a scenario "
                       "class"):
        pipeline.with_operation(r50.spec, r50.plant, r50.linear, clash)


@pytest.mark.parametrize("line, match", [
    ("hold_fractions = [1.5]", "hold_fractions: each must be in"),
    ("noise_ybar = [0.1]", "noise_ybar: need 2 levels"),
    ("random_dwell = [3.0, 1.0]", "random_dwell"),
    ("hold_window = 500.0", "hold_window <= hold_duration"),
])
def test_bad_operation_values_are_one_line_errors(tmp_path, line, match):
    key = line.split("=")[0].strip()
    lines = [ln for ln in R50.read_text().splitlines() if not ln.startswith(key + " ")]
    text = "\n".join(lines).replace("[operation]", f"[operation]\n{line}", 1)
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(DesignFileError, match=match):
        load_design(path)


def test_wrong_side_counts_only_beyond_a_tenth_of_the_command():
    y_c = np.array([0.0, 1.0, 1.0, 1.0, -2.0])
    y = np.array([-5.0, -0.05, -0.2, 0.5, 0.3])
    assert wrong_side_s(y, y_c, 0.5) == 1.0  # samples 2 and 4


def test_window_and_drift_metrics(r50, r50_drivers):
    hold = Scenario("h", "", 250.0, StepCommand((0.0, 1.0), (0.0, 0.3)), window=60.0)
    (h, m), = pipeline.simulate_many(r50, [hold], r50_drivers)
    e = ideal_response(r50.linear.reference_model, h.y_c, float(h.y[0])) - h.y
    n = int(round(60.0 / r50.spec.sample_time))
    assert m["rms_ideal_error_window"] == pytest.approx(
        r50.output.shown(np.sqrt(np.mean(e[-n:] ** 2))), rel=1e-12)
    span = int(round(100.0 / r50.spec.sample_time))
    assert m["late_early_ratio"] == pytest.approx(
        np.sqrt(np.mean(e[-span:] ** 2)) / np.sqrt(np.mean(e[:span] ** 2)), rel=1e-12)
    (_, short), = pipeline.simulate_many(r50, [r50.scenarios["nominal"]], r50_drivers)
    assert short["late_early_ratio"] is None and short["rms_ideal_error_window"] is None


def _escape_by_steps(plant, limit: float, duration: float, h: float) -> int | None:
    """The sample of the first escape with the input held at either limit (one RK4 step at
    a time, as saturated_escape's definition reads), None when there is none."""
    from nacgen.plant.discrete import rk4_step
    step = rk4_step(plant)
    for u in (limit, -limit):
        x = np.zeros(plant.n)
        for k in range(int(np.ceil(duration / h))):
            x = np.array(step(x, u, h, plant.nominal_parameters)).ravel()
            if not (np.all(np.isfinite(x)) and np.max(np.abs(x)) <= feasibility.ESCAPE_BOUND):
                return k
    return None


def test_saturated_escape_is_the_step_by_step_definition(r50):
    """One call over every sample (mapaccum) decides as the step-by-step loop: the softening
    spring of tests/designs/cubic_plant.py escapes within the hold (and not within a
    shorter one), the committed designs do not."""
    from tests.designs.cubic_plant import plant
    cubic = plant()
    k = _escape_by_steps(cubic, 8.0, 120.0, 0.01)
    assert k is not None and k > 10
    assert feasibility.saturated_escape(cubic, 8.0, 120.0, 0.01)
    before = (k - 0.5) * 0.01  # k samples: the last before the escape
    assert not feasibility.saturated_escape(cubic, 8.0, before, 0.01)
    assert _escape_by_steps(cubic, 8.0, before, 0.01) is None
    spec = r50.spec
    assert not feasibility.saturated_escape(r50.plant, spec.actuator.magnitude_limit, 120.0,
                                            spec.sample_time)
