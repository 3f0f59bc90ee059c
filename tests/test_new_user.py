"""A new user, with README.md as the only manual: ``nacgen new``, a wing-rock plant of one's
own (r = 2, only the roll angle measured, output in radians), generation into a folder
outside the repository, simulate, validate, a gain overridden with ``--set``; the results,
the units in summary.md and the figures' labels are the plant's own."""

import dataclasses
import json
import re

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.simulation import plot
from tests.helpers import replace_keys, run_cli

#: Wing rock (a classic adaptive-control benchmark): roll angle phi, roll rate p,
#: p' = W.[phi, p, |phi| p, |p| p, phi^3] + L_d delta, open-loop unstable (a limit cycle).
WING_ROCK = '''
import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, StepCommand

W = (0.2314, 0.6918, -0.6245, 0.0095, 0.0214)
L_D = 1.0


def plant():
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("delta")
    phi, p = x[0], x[1]
    pdot = (W[0] * phi + W[1] * p + W[2] * ca.fabs(phi) * p + W[3] * ca.fabs(p) * p
            + W[4] * phi ** 3 + L_D * u)
    return Plant("wing_rock", x, u, ca.vertcat(p, pdot), phi, ca.SX(0, 1), ("phi", "p"),
                 0.02, output=Signal("phi", "rad"), input=Signal("delta", "rad"))


def model():
    # only phi is measured: y' is unknown, and unused because target.a = [0, 0]
    y, ybar, u = ca.SX.sym("y"), ca.SX(0, 1), ca.SX.sym("u")
    est = ca.SX.sym("est", 1)
    return ApproximateModel(y, ybar, u, est, ("L_d_hat",), (L_D,), ca.vertcat(0, est[0] * u))


def scenarios():
    steps = StepCommand((0.0, 1.0, 6.0, 11.0), (0.0, 0.5, -0.5, 0.0))  # radians
    return [Scenario("nominal", "+-0.5 rad roll steps", 15.0, steps,
                     initial_state=(0.2, 0.0)),
            Scenario("weak-aileron", "L_d_hat = 1.3 L_d", 15.0, steps,
                     params={"L_d_hat": Scale(1.3)})]
'''

DESIGN_CHANGES = {
    "relative_degree": "2", "plant_substeps": "2", "a": "[0.0, 0.0]", "b0": "1.0",
    "poles": "[[-1.6, 1.2]]", "feedback_poles": "[-3.0, -4.0]", "observer_poles": "[-15.0]",
    "q_diag": "[1.0, 1.0, 1.0]", "n1": "3", "n2": "8", "y_scale": "0.5", "v_scale": "2.0",
    "gamma_v": "0.3", "gamma_w": "0.2", "k": "0.01", "magnitude_limit": "3.0",
}


def _edit(text: str, changes: dict[str, str]) -> str:
    text = replace_keys(text, changes)
    return re.sub(r"\[observer\]\s*#?[^\n]*\npoles = \[[^\]]*\]",
                  "[observer]\npoles = [-10.0, -12.0, -14.0]", text)


@pytest.fixture(scope="module")
def user_project(tmp_path_factory):
    """The user's own folder (outside the repository) after nacgen new and editing."""
    folder = tmp_path_factory.mktemp("my-work")
    result = run_cli("new", "wing_rock", "--dir", folder)
    assert result.returncode == 0, result.stderr
    (folder / "wing_rock_plant.py").write_text(WING_ROCK)
    design = folder / "wing_rock.toml"
    design.write_text(_edit(design.read_text(), DESIGN_CHANGES))
    return folder, design


def test_generate_goes_beside_the_design_file(user_project):
    folder, design = user_project
    result = run_cli("generate", design)
    assert result.returncode == 0, result.stderr
    assert (folder / "generated" / "wing_rock" / "wing_rock_step.c").is_file()
    assert run_cli("check", design).returncode == 0


def test_simulate_in_the_outputs_own_unit(user_project):
    _, design = user_project
    run_cli("generate", design)
    result = run_cli("simulate", design, "--json")
    assert result.returncode == 0, result.stderr
    with_nn = json.loads(result.stdout)
    without = json.loads(run_cli("simulate", design, "--json", "--no-nn",
                                 "--allow-unhealthy").stdout)
    assert with_nn["unit"] == "rad" and with_nn["healthy"]
    assert with_nn["rms_error"] < without["rms_error"]  # the network helps
    assert with_nn["rms_error"] < 0.1  # radians: commands of 0.5 rad were typed as 0.5
    # 0.1's deprecated *_deg keys only for an output shown in degrees: not for one in rad
    assert not [key for key in with_nn if key.endswith("_deg")]


def test_set_overrides_a_gain_by_name(user_project):
    _, design = user_project
    run_cli("generate", design)
    base = json.loads(run_cli("simulate", design, "--json").stdout)
    other = json.loads(run_cli("simulate", design, "--json", "--set", "gamma_w=0.5",
                               "--allow-unhealthy").stdout)
    assert other["rms_error"] != base["rms_error"]
    result = run_cli("simulate", design, "--set", "gama_w=0.5")
    assert result.returncode == 2 and "did you mean 'gamma_w'" in result.stderr
    assert run_cli("check", design).returncode == 0  # a runtime default is not code


def test_changing_a_default_in_the_design_file_keeps_the_code_current(user_project, tmp_path):
    _, design = user_project
    run_cli("generate", design)
    copy = design.with_name("wing_rock_gain.toml")
    copy.write_text(design.read_text().replace("gamma_w = 0.2", "gamma_w = 0.15"))
    try:
        assert run_cli("check", copy).returncode == 0
    finally:
        copy.unlink()


def test_validate_reports_in_radians_with_the_plants_labels(user_project):
    folder, design = user_project
    run_cli("generate", design)
    out = folder / "results"
    result = run_cli("validate", design, "--out", out, "--allow-unhealthy")
    assert result.returncode == 0, result.stderr
    summary = (out / "summary.md").read_text()
    assert "rms_error (rad)" in summary and "count_input_rejected" in summary
    rows = json.loads((out / "summary.json").read_text())
    names = {r["scenario"] for r in rows}
    # the user's two, and the hold and crossover-sine classes (nacgen/simulation/
    # operation.py); wing rock's softening phi^3 escapes in finite time with the aileron at
    # its limit, so no class beyond reach (hold-infeasible, recover-*)
    assert {"nominal", "weak-aileron"} <= names
    assert {n for n in names - {"nominal", "weak-aileron"}} == {
        "hold-tracked-50%", "hold-tracked-90%", "hold-dc-60%", "sine-crossover"}
    assert all(r["finite"] for r in rows)


def test_figures_carry_the_plants_names_and_no_r50_label(user_project):
    _, design_path = user_project
    run_cli("generate", design_path)
    design = pipeline.prepare(design_path)
    history, = pipeline.c_runner(design).run([design.scenario("nominal")])
    figure = plot.runs_figure({"NN on": history}, design.output, design.plant.input_signal,
                              "wing_rock: nominal")
    texts = plot.figure_texts(figure)
    joined = " ".join(texts)
    assert "phi, rad" in texts and "delta, rad" in texts
    assert not re.search(r"theta|pitch|R-50|deg\b", joined), joined
    plot.close(figure)


def test_the_run_starts_from_the_scenarios_plant_state(user_project):
    _, design_path = user_project
    run_cli("generate", design_path)
    design = pipeline.prepare(design_path)
    history, = pipeline.c_runner(design).run([design.scenario("nominal")])
    assert history.y[0] == 0.2  # phi(0) = 0.2 rad
    assert history.diagnostic("y_rm")[0] == 0.2  # the controller starts at rest there


def test_a_run_that_blows_up_keeps_its_axes_readable(user_project):
    """A diverging run (y to 1e300) is drawn on +-100x the command's span, and says so."""
    _, design_path = user_project
    run_cli("generate", design_path)
    design = pipeline.prepare(design_path)
    history, = pipeline.c_runner(design).run([design.scenario("nominal")])
    blown = dataclasses.replace(history, y=history.y * np.geomspace(1.0, 1e300, history.y.size))
    figure = plot.runs_figure({"NN on": blown}, design.output, design.plant.input_signal)
    top = figure.axes[0].get_ylim()[1]
    span = np.max(np.abs(design.output.shown(history.y_c)))
    assert top == pytest.approx(plot.READABLE * span)
    assert any(t.startswith("clipped: |y| reaches") for t in plot.figure_texts(figure))
    plot.close(figure)
    calm = plot.runs_figure({"NN on": history}, design.output, design.plant.input_signal)
    assert not any("clipped" in t for t in plot.figure_texts(calm))
    plot.close(calm)
