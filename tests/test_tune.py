"""nacgen tune: the search improves a deliberately detuned design, reproducibly from its seed;
a repeated candidate is never re-evaluated nor rebuilt; the tuned file keeps its comments and
has its own name."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.design.spec import TuneSpec, load_design
from nacgen.errors import NacgenError
from nacgen.native.library import build_dir
from nacgen.tune import tune, tuned_name
from nacgen.tune.evaluate import Candidate, evaluate
from nacgen.tune.objective import normalisers, score
from nacgen.tune.output import tuned_text
from nacgen.tune.search import search
from nacgen.tune.space import Parameter, Space, sized_changes, space_of, with_sizes
from tests.helpers import assert_one_line_error, design_path, run_cli, write_design

ROLL = design_path("roll_rate")
#: Detuned: a network that hardly learns; only its two gains are searched.
DETUNED = {"gamma_w": "0.03", "gamma_v": "0.01"}
#: Evaluations: two CMA-ES generations of the two gains are not enough from this start.
BUDGET = 16
#: Appended to the design's own ``[tune]`` section, its last.
TUNE = """
parameters = ["adaptation.gamma_w", "adaptation.gamma_v"]
[tune.ranges]
"adaptation.gamma_w" = [0.01, 10.0]
"adaptation.gamma_v" = [0.01, 3.0]
"""


@pytest.fixture(scope="module")
def detuned(tmp_path_factory):
    return write_design(tmp_path_factory.mktemp("tune"), DETUNED, TUNE, source=ROLL)


@pytest.fixture(scope="module")
def tuned(detuned, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "tuned.toml"
    return tune(detuned, budget=BUDGET, seed=3, out=out), out


def test_tune_improves_a_detuned_design(tuned):
    report, out = tuned
    assert report.after.objective < 0.8 * report.before.objective
    spec = load_design(out)
    assert spec.adaptation.gamma_w != 0.03 and spec.adaptation.gamma_w == \
        report.values_after["adaptation.gamma_w"]
    assert "| objective |" in report.table and "adaptation.gamma_w" in report.table


def test_tuned_file_keeps_comments_and_every_other_key(tuned, detuned):
    _, out = tuned
    before, after = detuned.read_text().splitlines(), out.read_text().splitlines()
    assert len(before) == len(after)
    changed = [(a, b) for a, b in zip(before, after, strict=True) if a != b]
    assert len(changed) == 3 and all(b.split("=")[0] in ("name ", "gamma_v ", "gamma_w ")
                                     for _, b in changed)
    assert load_design(out).name == "tuned"  # its own name (the file's stem), its own C
    assert any("# k = 0.1 pins W near W0" in line for line in after)


def test_the_search_is_reproducible_from_its_seed():
    """CMA-ES over a deterministic objective visits the same points from the same seed
    (and others from another): with evaluations that are deterministic (below), a tune
    is reproducible from its seed without running a second one."""
    space = space_of(load_design(ROLL))

    def runs(seed: int):
        from nacgen.tune.objective import Evaluation

        def evaluate_many(points):
            return [Evaluation(float(np.sum((np.asarray(z) - 0.3) ** 2))) for z in points]
        result = search(space, budget=BUDGET, seed=seed, evaluate_many=evaluate_many)
        return [key for key, _ in result.history], result.best_z.tolist()

    assert runs(3) == runs(3)
    assert runs(3)[0] != runs(4)[0]


def test_an_evaluation_is_deterministic(tuned, detuned):
    """The starting design evaluated again scores what the tune scored it, to the bit."""
    report, _ = tuned
    again = evaluate(Candidate(load_design(detuned), str(detuned.resolve())))
    assert again.objective == report.before.objective
    assert again.errors == report.before.errors


def test_a_repeated_candidate_is_not_evaluated_again():
    """Points that decode to the same design (a choice's bin) are evaluated once."""
    spec = load_design(ROLL)
    space = Space(spec, (Parameter("actuator.hedge", "choice", choices=("full", "magnitude")),))
    seen = []

    def evaluate_many(points):
        seen.extend(points)
        return [score_stub(p) for p in points]

    def score_stub(z):
        from nacgen.tune.objective import Evaluation
        return Evaluation(float(z[0] < 0.5))
    result = search(space, budget=12, seed=1, evaluate_many=evaluate_many)
    assert len(seen) <= 2 and result.repeats >= 10 - len(seen)


def test_a_repeated_structure_is_not_rebuilt(prepared_designs):
    """Two candidates that differ in runtime gains only share one compiled library."""
    spec = load_design(ROLL)
    source = str(ROLL.resolve())
    size = prepared_designs["roll_rate"].sizing  # what the tune gives them (test below)
    evaluate(Candidate(spec, source, sizing=size))
    libraries = {p: p.stat().st_mtime_ns for p in build_dir().glob("libroll_rate_*.so")}
    other = dataclasses.replace(spec, adaptation=dataclasses.replace(spec.adaptation,
                                                                     gamma_w=1.5))
    ev = evaluate(Candidate(other, source, sizing=size))
    assert ev.error is None
    assert {p: p.stat().st_mtime_ns for p in build_dir().glob("libroll_rate_*.so")} == libraries


def test_a_candidate_of_other_weight_laws_is_sized_as_the_start(prepared_designs):
    """The tune's candidates reuse the start's sizing of the classes when they differ only in
    the sections the sizing does not read (pipeline.SIZING_FREE): computed afresh, it is
    the same; a candidate of other limits or poles is sized again."""
    start = prepared_designs["roll_rate"]
    spec = start.spec
    other = dataclasses.replace(spec, name="other", adaptation=dataclasses.replace(
        spec.adaptation, gamma_w=3 * spec.adaptation.gamma_w, k=0.5, hold_time=2.0))
    assert pipeline.same_sizing(other, spec)
    assert pipeline.prepare_spec(other, ROLL).sizing == start.sizing
    limits = dataclasses.replace(spec, actuator=dataclasses.replace(
        spec.actuator, magnitude_limit=0.5 * spec.actuator.magnitude_limit))
    poles = dataclasses.replace(spec, compensator=dataclasses.replace(
        spec.compensator, feedback_poles=tuple(2 * p for p in spec.compensator.feedback_poles)))
    assert not pipeline.same_sizing(limits, spec) and not pipeline.same_sizing(poles, spec)


def test_a_candidate_that_cannot_be_built_scores_failed():
    spec = load_design(ROLL)
    space = Space(spec, (Parameter("compensator.feedback_poles", "scale", 0.5, 2.0),))
    bad = space.decode(np.array([1.0]))
    bad = dataclasses.replace(bad, compensator=dataclasses.replace(bad.compensator,
                                                                   feedback_poles=(0.5 + 0j,)))
    ev = evaluate(Candidate(bad, str(ROLL.resolve())))
    assert ev.objective >= 1e6 and "left half plane" in ev.error


def test_objective_counts_each_penalty(prepared_designs):
    r50 = prepared_designs["r50_pitch"]
    scen = {n: r50.scenarios[n] for n in ("nominal", "noise-2", "hold-tracked-50%")}

    def row(name, nn, **kw):
        base = {"scenario": name, "nn": nn, "rms_ideal_error": 1.0, "rms_error": 1.0,
                "rms_ideal_error_window": None, "healthy": True, "wrong_side_s": 0.0,
                "count_actuator_limited": 0, "steps": 100, "late_early_ratio": None}
        return {**base, **kw}
    rows = [row("nominal", True, rms_ideal_error=0.5), row("nominal", False),
            row("noise-2", True, count_actuator_limited=15), row("noise-2", False),
            row("hold-tracked-50%", True, rms_ideal_error_window=2.0, wrong_side_s=12.0,
                healthy=False), row("hold-tracked-50%", False, rms_ideal_error_window=1.0)]
    tune = TuneSpec(exclude=(), network_factor=3.0)
    ev = score(scen, rows, tune, {"nominal": 0.5, "noise-2": 10.0, "hold-tracked-50%": 1.0})
    assert ev.terms["tracking"] == 2.0 and ev.terms["worst"] == "hold-tracked-50%"
    assert ev.terms["network_benefit"] == pytest.approx(0.5)  # 3 x 0.5 / 1.0 - 1
    assert ev.terms["unhealthy"] == 1.0
    assert ev.terms["wrong_side"] == pytest.approx(12.0 / 120.0)
    assert ev.terms["rate_limited"] == pytest.approx(0.10)
    assert ev.terms["network_worse"] == pytest.approx(1.0)  # hold: 2.0 against 1.0
    assert ev.objective == pytest.approx(sum(v for k, v in ev.terms.items() if k != "worst"))
    # targets scale the start's errors; the others are its own (a ratio of 1)
    norms = normalisers(scen, ev.errors, {"hold-*": 0.5})
    assert norms == {"nominal": 0.5, "noise-2": 1.0, "hold-tracked-50%": 0.5}


def test_default_space_of_every_design(design):
    """A design's space when its ``[tune]`` names no parameters; it starts at the design."""
    spec = dataclasses.replace(design.spec, tune=dataclasses.replace(design.spec.tune,
                                                                    parameters=()))
    space = space_of(spec)
    assert space.decode(space.x0()) == spec
    keys = {p.key for p in space.parameters}
    assert {"adaptation.gamma_w", "compensator.feedback_poles", "actuator.hedge"} <= keys


def test_tuned_text_writes_poles_as_the_design_file_does():
    text = "[compensator]\nfeedback_poles = [-6.0, [-2.0, 1.5]]  # kept\n"
    out = tuned_text(text, {"compensator.feedback_poles": (-7.0 + 0j, -3 + 2j, -3 - 2j)})
    assert out == "[compensator]\nfeedback_poles = [-7.0, [-3.0, 2.0]]  # kept\n"


@pytest.mark.parametrize("out, name, expected", [
    ("design/roll_rate.tuned.toml", None, "roll_rate_tuned"),
    ("design/roll_v2.toml", None, "roll_v2"), ("elsewhere/roll_rate.toml", None, "roll_rate"),
    ("design/2nd.toml", None, "roll_rate_tuned"), ("design/int.toml", None, "roll_rate_tuned"),
    ("design/roll_rate.tuned.toml", "roll_fast", "roll_fast")])
def test_the_tuned_design_has_its_own_name(out, name, expected):
    assert tuned_name("roll_rate", Path(out), name) == expected


def test_a_bad_tuned_name_is_refused_before_the_search(detuned, tmp_path):
    result = run_cli("tune", str(detuned), "--budget", "1", "--out", tmp_path / "t.toml",
                     "--name", "9lives")
    assert_one_line_error(result, "--name '9lives' must be a C identifier")
    assert not (tmp_path / "t.toml").exists()


def test_generating_the_default_tuned_file_keeps_the_originals_generated_code(tmp_path):
    """``tune`` without --out, then ``generate`` of its file: generated/NAME_tuned beside
    the original's generated/NAME, which is left as it was."""
    design = write_design(tmp_path, DETUNED, TUNE, source=ROLL)
    assert run_cli("generate", design).returncode == 0
    original = design.parent / "generated" / "roll_rate"
    before = {f.name: f.read_bytes() for f in original.iterdir()}
    result = run_cli("tune", design, "--budget", "1")
    assert result.returncode == 0, result.stderr
    tuned = design.with_name("d.tuned.toml")
    assert load_design(tuned).name == "roll_rate_tuned"
    assert run_cli("generate", tuned).returncode == 0
    assert (design.parent / "generated" / "roll_rate_tuned" / "roll_rate_tuned_step.c").is_file()
    assert {f.name: f.read_bytes() for f in original.iterdir()} == before


def test_cli_tune_json_and_bad_budget(detuned, tmp_path):
    result = run_cli("tune", str(detuned), "--budget", "2", "--out", str(tmp_path / "t.toml"),
                     "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["evaluations"] == 2 and report["before"]["objective"] > 0
    bad = run_cli("tune", str(detuned), "--budget", "0")
    assert bad.returncode == 2 and "must be >= 1" in bad.stderr
    with pytest.raises(NacgenError, match="--workers must be >= 1"):
        tune(detuned, 1, workers=0)


def test_a_target_matching_no_scenario_is_refused(tmp_path):
    path = write_design(tmp_path, {}, TUNE + '[tune.targets]\n"nomnal" = 0.5\n', source=ROLL)
    with pytest.raises(NacgenError, match="tune.targets 'nomnal' match no scenario"):
        tune(path, 1, out=tmp_path / "t.toml")
    assert not (tmp_path / "t.toml").exists()


def test_tune_space_offers_the_options_and_keeps_a_candidate_consistent():
    spec = load_design(design_path("roll_rate"))
    keys = {p.key for p in space_of(spec).parameters}
    assert {"adaptation.limited", "adaptation.hold_time", "adaptation.damping",
            "adaptation.q_window", "adaptation.cl_points", "adaptation.gamma_q",
            "adaptation.gamma_cl", "adaptation.limited_leak",
            "compensator.integral_freeze"} <= keys
    cl_alone = with_sizes(dataclasses.replace(spec, adaptation=dataclasses.replace(
        spec.adaptation, cl_points=5)))
    assert cl_alone.adaptation.q_window == pytest.approx(10 * spec.sample_time)
    freeze_alone = with_sizes(dataclasses.replace(spec, compensator=dataclasses.replace(
        spec.compensator, integral_freeze=True, integral_bound=1.0)))
    assert not freeze_alone.compensator.integral_freeze
    assert freeze_alone.compensator.integral_bound == 0.0
    ranged = dataclasses.replace(spec, tune=dataclasses.replace(
        spec.tune, parameters=("compensator.integral_bound",),
        ranges={"compensator.integral_bound": [0.0, 2.0]}))
    (param,) = space_of(ranged).parameters
    assert (param.kind, param.low, param.high) == ("linear", 0.0, 2.0)


def test_a_tuned_file_carries_what_the_tuned_options_need(tmp_path):
    """Integral action and concurrent learning switched on by the tuner, with no pole, Q
    entry or window among the tuned keys: the file written gets those with_sizes set, and
    loads."""
    source = design_path("roll_rate")
    spec = load_design(source)
    tuned = {"compensator.integral": True, "compensator.integral_freeze": True,
             "adaptation.cl_points": 5}
    candidate = spec
    for key, value in tuned.items():
        candidate = dataclasses.replace(candidate, **{key.split(".")[0]: dataclasses.replace(
            getattr(candidate, key.split(".")[0]), **{key.split(".")[1]: value})})
    candidate = with_sizes(candidate)
    sized = sized_changes(spec, candidate)
    assert set(sized) - set(tuned) == {"compensator.feedback_poles", "observer.poles",
                                       "lyapunov.q_diag", "adaptation.q_window"}
    text = tuned_text(source.read_text(), {**tuned, **sized})
    path = tmp_path / "tuned.toml"
    path.write_text(text.replace('"roll_rate_plant.py', f'"{source.parent.as_posix()}/'
                                 'roll_rate_plant.py'))
    loaded = load_design(path)
    assert loaded.compensator.integral_freeze and loaded.adaptation.cl_points == 5
    assert len(loaded.compensator.feedback_poles) == 2


def test_set_overrides_every_run_of_the_search_not_the_tuned_file(tuned, detuned, tmp_path):
    """--set as on simulate: the runs see the other default (here half the true control
    power), the tuned file does not hold it; a tuned key or an unknown name is refused."""
    out = tmp_path / "weak.toml"
    result = run_cli("tune", str(detuned), "--budget", "1", "--out", out, "--json",
                     "--set", "L_d=2.0")
    assert result.returncode == 0, result.stderr
    before = json.loads(result.stdout)["before"]
    assert before["objective"] != tuned[0].before.objective
    added = set(out.read_text().splitlines()) - set(detuned.read_text().splitlines())
    assert added and all(line.startswith(("gamma_w", "gamma_v", "name")) for line in added)
    assert load_design(out).name == "weak"
    for name, match in (("gamma_w", "--set gamma_w: tuned by"),
                        ("L_dd", "--set L_dd: no runtime parameter")):
        target = tmp_path / f"{name}.toml"
        assert_one_line_error(run_cli("tune", str(detuned), "--budget", "1", "--out", target,
                                      "--set", f"{name}=1"), match)
        assert not target.exists()
