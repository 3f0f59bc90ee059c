"""The validation campaign: files and finiteness on a short horizon, regressions, weight bound."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.validation import all_finite, validate
from tests.helpers import ROOT, run_cli

COMMITTED = ROOT / "docs" / "validation" / "r50_pitch" / "summary.json"
#: A headline run fails when its rms error exceeds the committed value by more than this.
MARGIN = 0.10
HEADLINE = ["nominal", "uncertain-q0.5-d0.5", "uncertain-q0.5-d1.5", "uncertain-q1.5-d0.5",
            "uncertain-q1.5-d1.5", "delay-0.06", "limits-hedged", "doublet", "sine", "noise",
            "nominal-long-600s", "limits-disturbed"]
PREFIXES = ("nominal", "uncertain", "delay", "limits", "doublet", "sine", "noise", "hold", "random",
            "recover")


def test_validate_short_horizon_writes_every_file(r50, fresh, tmp_path):
    rows = validate(r50, tmp_path, duration=1.5, progress=False,
                    generated=fresh.generated(r50.spec.name))
    names = {r["scenario"] for r in rows}
    assert names == set(r50.scenarios)
    assert all(n.startswith(PREFIXES) for n in names)
    for name in names:
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    for f in ("summary.png", "summary.json", "summary.md"):
        assert (tmp_path / f).stat().st_size > 0
    assert json.loads((tmp_path / "summary.json").read_text()) == rows
    assert all(r["description"] == r50.scenarios[r["scenario"]].description for r in rows)
    table = (tmp_path / "summary.md").read_text().splitlines()
    assert table[0].startswith("| scenario | description | nn |")
    hedged = next(ln for ln in table if ln.startswith("| limits-hedged |"))
    # the description's own |...| escaped, so the row keeps its columns
    assert hedged.split(" | ")[1] == r50.scenarios["limits-hedged"].description.replace(
        "|", "\\|")
    assert all_finite(rows)
    assert {(r["nn"], r["hedging"]) for r in rows} == {(True, True), (False, True),
                                                      (True, False), (False, False)}
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == [
        ".nacgen-manifest.json"]


@pytest.fixture(scope="module")
def committed():
    rows = json.loads(COMMITTED.read_text())
    return {(r["scenario"], r["nn"]): r for r in rows}


@pytest.fixture(scope="module")
def headline_runs(r50, r50_drivers):
    """The headline scenarios in compiled code (equal to the Python loop: test_drivers.py)."""
    scenarios = [r50.scenario(name) for name in HEADLINE]
    runs = pipeline.simulate_many(r50, scenarios, r50_drivers)
    return {name: summary for name, (_, summary) in zip(HEADLINE, runs, strict=True)}


@pytest.mark.parametrize("name", HEADLINE)
def test_headline_scenario_does_not_regress(headline_runs, committed, name):
    summary = headline_runs[name]
    reference = committed[(name, True)]["rms_error"]
    assert summary["finite"]
    assert summary["rms_error"] <= reference * (1 + MARGIN), (
        f"{name}: rms error {summary['rms_error']:.4f} deg, committed {reference:.4f}")


def test_committed_summary_meets_the_bars(committed):
    """R-50's design-quality statements of the README (issue 12's targets it meets; the
    nominal 0.3 deg it does not: k buys the long runs, and the hold pause that lets go
    after saturation costs 0.764 -> 0.817 deg, design/README.md)."""
    nominal = committed[("nominal", True)]
    assert nominal["rms_error"] <= 0.85
    assert committed[("nominal", False)]["rms_error"] >= 4.8 * nominal["rms_error"]
    for name in HEADLINE[1:6]:
        assert committed[(name, True)]["rms_error"] <= 1.1, name
    for name in ("noise-1", "noise-2"):  # at most 1.5x the noiseless nominal, unhedged ref.
        assert (committed[(name, True)]["rms_ideal_error"]
                <= 1.5 * nominal["rms_ideal_error"]), name
    assert committed[("nominal-long-600s", True)]["late_early_ratio"] <= 1.2
    assert all(r["healthy"] for (name, nn), r in committed.items()
               if nn and name not in ("limits-unhedged", "sine-crossover"))  # the design states
    assert not committed[("sine-crossover", True)]["healthy"]  # ... this one, known unhealthy
    assert committed[("limits-hedged", True)]["rms_error"] <= 1.0
    assert (committed[("limits-unhedged", True)]["rms_error"]
            > 3 * committed[("limits-hedged", True)]["rms_error"])
    assert all(r["finite"] for r in committed.values())


def test_weight_bound_holds_whatever_the_gains(r50, compiled):
    """With gains 100x the design's the weights would diverge; the norm bound holds them."""
    bound_v = bound_w = 5.0  # below what these gains reach, whatever the design's own bounds
    scenario = replace(r50.scenario("limits-unhedged"), params={
        "gamma_w": 15.0, "gamma_v": 30.0, "k": 2.0, "w_norm_bound": bound_w,
        "v_norm_bound": bound_v})
    history, summary = pipeline.simulate(r50, scenario, compiled)
    assert summary["finite"]
    assert np.max(history.w_norm) <= bound_w * (1 + 1e-12)
    assert np.max(history.v_norm) <= bound_v * (1 + 1e-12)
    assert np.max(history.w_norm) > 0.99 * bound_w  # the bound was really active
    unbounded = replace(scenario, params={**scenario.params, "w_norm_bound": 1e9,
                                          "v_norm_bound": 1e9})
    h_free, _ = pipeline.simulate(r50, unbounded, compiled)
    # without the bound they run away
    assert np.max(h_free.w_norm) > 4 * bound_w and np.max(h_free.v_norm) > 4 * bound_v


def test_weight_bound_one_step(r50, compiled):
    step = r50.step
    sl = step.state_layout.slices()
    state = step.initial_state()
    bound = step.params()[step.param_layout.slices()["w_norm_bound"]][0]
    n_w = sl["W"].stop - sl["W"].start
    state[sl["W"]] = 2.0 * bound / np.sqrt(n_w)  # ||W|| = twice the bound
    state_next, _, _ = compiled.step(state, 0.0, [0.0], 0.0, step.params())
    assert np.linalg.norm(state_next[sl["W"]]) == pytest.approx(bound, rel=1e-14)


def test_cli_validate_names_each_unhealthy_run_on_its_own_line(fresh, tmp_path):
    """Weights held at a tiny norm bound: every run with the network is unhealthy; stderr
    counts them, then one line per run with its reasons."""
    result = run_cli("validate", fresh.design_file("roll_rate"), "--out", tmp_path / "v",
                     "--duration", "2", "--set", "w_norm_bound=1e-6")
    assert result.returncode == 1
    lines = [ln.lstrip("\r") for ln in result.stderr.split("\n")]
    lines = [ln for ln in lines if ln and not ln.startswith("nacgen: warning")
             and not re.match(r"\s*\d+%\|", ln)]  # the progress bar's lines (tqdm)
    head, runs = lines[0], lines[1:]
    assert head.startswith(f"nacgen: {len(runs)} unhealthy run(s) of scenarios expected healthy")
    assert len(runs) >= 5
    for line in runs:
        assert re.fullmatch(r"  [\w%.-]+ \(NN (on|off)\): .*weights at their norm bound.*",
                            line), line
