"""Long and hostile runs (compiled closed loop): weights inside their bounds, nothing diverges."""

import numpy as np
import pytest

from nacgen import pipeline


@pytest.fixture(scope="module")
def runs(r50, r50_drivers):
    names = ["nominal-long-600s", "limits-disturbed"]
    scenarios = [r50.scenario(n) for n in names]
    return dict(zip(names, pipeline.simulate_many(r50, scenarios, r50_drivers),
                    strict=True))


pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["nominal-long-600s", "limits-disturbed"])
def test_weights_stay_inside_their_bounds(r50, runs, name):
    history, summary = runs[name]
    assert summary["finite"]
    assert np.max(history.w_norm) <= r50.spec.adaptation.w_norm_bound * (1 + 1e-12)
    assert np.max(history.v_norm) <= r50.spec.adaptation.v_norm_bound * (1 + 1e-12)


def test_600s_run_does_not_drift(runs):
    """The last 100 s track as well as the first 100 s, within a factor of three."""
    history, summary = runs["nominal-long-600s"]
    assert summary["steps"] == 60_000
    e = np.degrees(history.diagnostic("y_rm") - history.y)
    first, last = (float(np.sqrt(np.mean(part ** 2))) for part in (e[:10_000], e[-10_000:]))
    assert last <= 3 * first
    assert summary["max_error"] < 5.0


def test_disturbed_saturated_run_recovers(runs):
    history, summary = runs["limits-disturbed"]
    assert summary["rms_error"] < 1.0
    assert np.all(np.abs(history.delta_applied) <= 0.05 + 1e-15)
    e = np.degrees(history.diagnostic("y_rm") - history.y)
    assert float(np.sqrt(np.mean(e[-2000:] ** 2))) < 1.0  # the last 20 s track
