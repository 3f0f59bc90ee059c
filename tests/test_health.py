"""Health: a run that did nothing cannot read as perfect; y_ideal is the unhedged reference."""

import json
from dataclasses import replace

import control as ct
import numpy as np
import pytest

from nacgen import pipeline
from nacgen.simulation import plot
from nacgen.simulation.health import ideal_response
from nacgen.simulation.metrics import lost_reference
from nacgen.simulation.scenarios import Scale
from tests.helpers import run_cli, run_cli_process, write_design


def test_y_ideal_is_the_reference_model_simulated_by_python_control(r50):
    rm = r50.linear.reference_model
    t = np.arange(2000) * r50.spec.sample_time
    y_c = r50.scenario("nominal").command.sample(t, r50.output)
    cont = ct.ss(rm.a, rm.b[:, :1], np.eye(1, rm.a.shape[0]), 0)
    sampled = ct.c2d(cont, r50.spec.sample_time, method="zoh")
    response = ct.forced_response(sampled, T=t, U=y_c)
    np.testing.assert_allclose(ideal_response(rm, y_c, 0.0), np.ravel(response.outputs),
                               rtol=0, atol=1e-10)
    assert np.max(np.abs(response.outputs)) > 0.15  # it followed the 10 deg steps


def test_a_dead_controller_is_not_healthy(r50, r50_drivers):
    """Every step rejected (a negative gain at run time): delta_c stays 0, the plant never
    moves, the hedged y_rm error is 0 -- and the run is flagged, with the ideal error large."""
    scenario = replace(r50.scenario("nominal"), params={"gamma_w": -1.0})
    (history, summary), = pipeline.simulate_many(r50, [scenario], r50_drivers)
    assert np.all(history.delta_c == 0) and summary["rms_error"] == 0.0
    assert summary["healthy"] is False
    assert summary["count_input_rejected"] == summary["steps"] == 2000
    assert summary["reasons"] == ["2000 steps input rejected"]
    assert summary["rms_ideal_error"] > 5.0  # degrees: the command went to +-10 deg


def test_pinned_weights_are_not_healthy(r50, r50_drivers):
    scenario = replace(r50.scenario("limits-unhedged"),
                       params={"gamma_w": 15.0, "gamma_v": 30.0})
    (_, summary), = pipeline.simulate_many(r50, [scenario], r50_drivers)
    assert not summary["healthy"]
    assert summary["time_at_weight_bound_s"] > 1.0
    assert any(r.startswith("weights at their norm bound for") for r in summary["reasons"])


def test_a_healthy_run_says_so(r50, r50_drivers):
    (_, summary), = pipeline.simulate_many(r50, [r50.scenario("nominal")], r50_drivers)
    assert summary["healthy"] and summary["reasons"] == []
    assert summary["rms_ideal_error"] == pytest.approx(summary["rms_error"], rel=1e-12)
    assert all(summary[f"count_{k}"] == 0 for k in ("input_rejected", "update_rejected",
                                                    "state_reset"))


def test_simulate_exits_1_for_an_unhealthy_run_unless_allowed(tmp_path):
    # the paper's weight law (the committed anti-windup keeps the weights off their bound)
    design = write_design(tmp_path, {"hold_time": "0.0"})
    assert run_cli("generate", design).returncode == 0
    faster = ("--set", "gamma_w=1", "--set", "gamma_v=1", "--set", "k=1")  # less leakage
    result = run_cli("simulate", design, "--scenario", "limits-unhedged", "--json", *faster)
    assert result.returncode == 1
    assert "unhealthy run (limits-unhedged): weights at their norm bound" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert run_cli("simulate", design, "--scenario", "limits-unhedged", "--json", *faster,
                   "--allow-unhealthy").returncode == 0


def test_a_run_that_overflows_is_strict_json_and_one_line(fresh):
    """An absurd true plant (M_q 1000x): exit 1, null for the non-finite numbers, and one
    line on stderr (no numpy overflow warning above it)."""
    result = run_cli_process("simulate", fresh.design_file("r50_pitch"), "--set", "M_q=1e3",
                             "--json")  # a process: numpy's warnings reach its stderr
    assert result.returncode == 1
    summary = json.loads(result.stdout, parse_constant=lambda c: pytest.fail(c))
    assert summary["rms_error"] is None and summary["finite"] is False
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_lost_reference_flags_a_run_far_from_its_reference():
    y_c = np.array([0.0, 1.0, 1.0, 1.0])
    assert not lost_reference(np.array([0.0, 1.0, 2.0, -1.0]), y_c)  # at most 2x the peak
    assert lost_reference(np.array([0.0, 1.0, 2.5, 0.0]), y_c)
    assert not lost_reference(np.array([0.0, 5.0, 5.0, 5.0]), np.zeros(4))  # no command
    assert not lost_reference(np.array([0.0, np.nan, 5.0, 5.0]), y_c)  # `finite` says it


def test_the_saturated_oscillation_of_a_healthy_run_is_flagged(r50, r50_drivers):
    """R-50 with a true M_q at 0.72x and M_delta at 1.18x, 0.058 s of delay, a slow servo:
    the Monte Carlo run 5618 kind, healthy by the verdict, +-30 deg through the actuator."""
    scenario = replace(r50.scenario("nominal"), plant_params={"M_q": Scale(0.7228),
                                                              "M_delta": Scale(1.178)},
                       input_delay=0.05767, actuator_bandwidth=44.82)
    (_, summary), (_, nominal) = pipeline.simulate_many(
        r50, [scenario, r50.scenario("nominal")], r50_drivers)
    assert summary["lost_reference"] and not nominal["lost_reference"]


def test_the_summary_figure_shows_the_ideal_error_and_marks_unhealthy_runs(r50):
    """A dead run whose hedged error is 0 shows its ideal error, hatched as unhealthy."""
    rows = [{"scenario": "nominal", "nn": True, "rms_error": 0.0, "rms_ideal_error": 6.7,
             "healthy": False},
            {"scenario": "nominal", "nn": False, "rms_error": 4.0, "rms_ideal_error": 4.0,
             "healthy": True}]
    figure = plot.summary_figure(rows, r50.output)
    ax = figure.axes[0]
    heights = sorted(p.get_height() for p in ax.patches if np.isfinite(p.get_height()))
    assert heights == [4.0, 6.7]
    hatched = [p.get_height() for p in ax.patches if p.get_hatch() == "//"]
    assert hatched[0] == 6.7
    texts = plot.figure_texts(figure)
    assert "rms(y_ideal - theta), deg" in texts and "unhealthy" in texts
    plot.close(figure)
