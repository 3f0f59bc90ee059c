"""Closed-loop behaviour of the committed R-50 design (the core issue's bars)."""

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller.status import Status
from tests.helpers import ROOT, write_design


@pytest.fixture(scope="module")
def nominal_runs(r50, compiled):
    return {nn: pipeline.simulate(r50, r50.scenario("nominal", nn=nn), compiled) for nn in
            (True, False)}


def test_nominal_with_nn_tracks(nominal_runs):
    _, summary = nominal_runs[True]
    assert summary["finite"]
    assert summary["rms_error"] <= 1.0


def test_network_clearly_helps(nominal_runs):
    assert nominal_runs[False][1]["rms_error"] > 3 * nominal_runs[True][1]["rms_error"]


def test_nominal_reaches_no_limit(r50, nominal_runs):
    history, summary = nominal_runs[True]
    assert summary["max_abs_delta_c"] < r50.spec.actuator.magnitude_limit
    status = history.diagnostic("status").astype(int)
    assert not np.any(status & Status.ACTUATOR_LIMITED)
    np.testing.assert_array_equal(history.delta_c, history.delta_applied)


def test_pseudo_control_is_the_sum_11(nominal_runs):
    history, _ = nominal_runs[True]
    v = history.diagnostic("v")
    parts = history.diagnostic("v_rm") + history.diagnostic("v_dc") - history.diagnostic("v_ad")
    np.testing.assert_allclose(v, parts, atol=1e-12)


def test_exact_model_tracks_without_network(tmp_path):
    """Delta = 0 (exact model, no delay): (11)-(20) alone give y = y_rm up to discretisation."""
    plant = (ROOT / "tests" / "designs" / "chain_plant.py").as_posix()
    path = write_design(tmp_path, {"plant": f"'{plant}:plant'", "model": f"'{plant}:model'",
                                   "n1": "3"})
    design = pipeline.prepare(path)
    history, summary = pipeline.simulate(design, design.scenario("nominal", nn=False),
                                         pipeline.backend(design, "symbolic"))
    assert summary["rms_command_error"] > 1.0  # the command really moved
    assert summary["rms_error"] < 0.02
    assert summary["max_abs_delta_c"] < design.spec.actuator.magnitude_limit
