"""Closed-loop regressions near rounding: every run of every committed design's validation
campaign (each scenario, network on and off), in the C closed loop of a fresh generation,
against tests/baselines/<name>.json at 1e-9 relative: the metrics, and nine sampled points
of y, delta_c, delta_applied, ||W||, ||V|| and every diagnostic. The committed validation
(docs/validation/<name>/summary.json) must hold the same numbers.

The runs are deterministic, so any change of behaviour shows here. When a change is
intended, ``python -m tests.rebaseline`` rewrites the baselines (and docs/validation/)
from the current sources and prints the numbers that moved, for the commit message. The
loose statements of design quality ("the network helps", "within 10 % of the committed
rms") stay in test_validation.py, test_designs.py and test_closed_loop.py.
"""

from __future__ import annotations

import json

import pytest

from tests import rebaseline
from tests.helpers import DESIGNS, prepared
from tests.rebaseline import RTOL, differences, run_key

HINT = ("if the change is intended, run 'python -m tests.rebaseline' and put the "
        "numbers it prints into the commit message")


def run_ids(name: str) -> list[str]:
    """The runs of design ``name`` as pinned by its baseline (or, without one, by its
    campaign): ``nominal NN on``..."""
    baseline = rebaseline.load(name)
    if baseline is not None:
        return [run_key(r["scenario"], r["nn"]) for r in baseline["runs"]]
    return [run_key(s.name, s.nn) for s in rebaseline.campaign_runs(prepared(name).scenarios)]


@pytest.fixture(scope="module")
def fresh_baselines(fresh):
    """Per committed design (by name, run on first use): the baseline the current sources
    give, in the C closed loop of a fresh generation."""
    done = {}

    def baseline(name: str) -> dict:
        if name not in done:
            design = prepared(name)
            done[name] = rebaseline.record(design, rebaseline.campaign(design,
                                                                       fresh.drivers(design)))
        return done[name]
    return baseline


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_the_baseline_holds_every_run_of_the_campaign(fresh_baselines, name):
    baseline = rebaseline.load(name)
    assert baseline is not None, f"tests/baselines/{name}.json is missing: {HINT}"
    runs = [run_key(r["scenario"], r["nn"]) for r in fresh_baselines(name)["runs"]]
    assert [run_key(r["scenario"], r["nn"]) for r in baseline["runs"]] == runs, \
        f"{name}: the campaign's runs are not the baseline's: {HINT}"


@pytest.mark.parametrize("name,run", [
    pytest.param(n, r, id=f"{n}-{r.replace(' NN ', '-nn_')}") for n in sorted(DESIGNS)
    for r in run_ids(n)])
def test_closed_loop_run_matches_its_baseline(fresh_baselines, name, run):
    """Metrics and sampled histories of one run within 1e-9 of the baseline."""
    baseline = rebaseline.load(name)
    assert baseline is not None, f"tests/baselines/{name}.json is missing: {HINT}"
    new = fresh_baselines(name)
    pick = [r for r in new["runs"] if run_key(r["scenario"], r["nn"]) == run]
    old = [r for r in baseline["runs"] if run_key(r["scenario"], r["nn"]) == run]
    assert pick and old, f"{name} {run}: not in both the campaign and the baseline: {HINT}"
    lines = differences({**baseline, "runs": old}, {**new, "runs": pick})
    assert not lines, (f"{name} {run} moved beyond {RTOL:g} relative:\n" + "\n".join(lines)
                       + f"\n{HINT}")


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_committed_validation_matches_the_baseline(name):
    """docs/validation/<name>/summary.json holds the baseline's metrics (it is what
    ``nacgen validate`` writes for the current sources)."""
    baseline = rebaseline.load(name)
    assert baseline is not None, f"tests/baselines/{name}.json is missing: {HINT}"
    rows = json.loads((rebaseline.VALIDATION / name / "summary.json").read_text())
    committed = {run_key(r["scenario"], r["nn"]): rebaseline.run_verdict(r) for r in rows}
    problems = []
    for run in baseline["runs"]:
        key = run_key(run["scenario"], run["nn"])
        if key not in committed:
            problems.append(f"{key}: not in summary.json")
            continue
        row = {k: committed[key].get(k) for k in run["metrics"]}
        problems += [f"{key}: {c}" for c in rebaseline.metric_changes(run["metrics"], row)]
    assert not problems, (f"docs/validation/{name}/summary.json is not the validation of the "
                          "baseline (run 'python -m tests.rebaseline'):\n" + "\n".join(problems))
