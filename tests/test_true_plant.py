"""The true plant in one place: ``[true_plant]``, inherited by every run, overridable per
scenario, by ``--set``, by ``[uncertainty]``."""

import dataclasses
import json
import re

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.design import run_quantities as rq
from nacgen.design.spec import structural_dict
from nacgen.design.true_plant import TruePlantSpec
from nacgen.errors import DesignCheckError, DesignFileError, NacgenError
from nacgen.margins import loop
from nacgen.margins.search import probe_scenario
from nacgen.montecarlo.model import CampaignModel
from nacgen.simulation.setup import run_setup
from tests.helpers import R50, write_design

#: An unmodelled actuator, a weaker input and a longer delay than the plant module's.
TRUE_PLANT = {"actuator_bandwidth": 25.0, "actuator_damping": 0.6, "input_gain": 0.8,
              "input_delay": 0.05}
SECTION = "\n[true_plant]\n" + "".join(f"{k} = {v}\n" for k, v in TRUE_PLANT.items())


@pytest.fixture(scope="module")
def r50_true(tmp_path_factory):
    """R-50 with the [true_plant] section above, prepared from its design file."""
    return pipeline.prepare(write_design(tmp_path_factory.mktemp("tp"), extra=SECTION))


def values(design, scenario):
    run = run_setup(design.spec, design.plant, design.step, scenario)
    delay = (run.delay_substeps + run.delay_fraction) * design.spec.sample_time \
        / design.spec.plant_substeps
    return {"input_delay": delay, **{k: getattr(run, k) for k in TRUE_PLANT
                                     if k != "input_delay"}}


def test_every_run_of_the_library_inherits_the_true_plant(r50, r50_true):
    """The plant module's scenarios and every class of operation nacgen adds (holds,
    noise, random-long, delay-near-margin), unless the scenario sets a quantity itself."""
    assert {"hold-tracked-50%", "hold-infeasible", "random-long", "noise-1"} <= \
        set(r50_true.scenarios)
    for name, scenario in r50_true.scenarios.items():
        got = values(r50_true, scenario)
        for key, value in TRUE_PLANT.items():
            own = getattr(scenario, key)
            assert got[key] == pytest.approx(value if own is None else own, rel=1e-12), \
                (name, key)
        if name in r50.scenarios:  # (sine-actuator exists only with the true plant's actuator)
            assert values(r50, r50.scenarios[name])["input_gain"] == \
                (scenario.input_gain if scenario.input_gain is not None else 1.0)
    assert "sine-actuator" in r50_true.scenarios and "sine-actuator" not in r50.scenarios
    assert r50_true.scenarios["delay-near-margin"].input_delay == pytest.approx(0.12)


def test_a_scenario_overrides_the_true_plant(r50_true):
    scenario = dataclasses.replace(r50_true.scenario("nominal"), input_gain=1.1,
                                   actuator_bandwidth=0.0)
    got = values(r50_true, scenario)
    assert got["input_gain"] == 1.1 and got["actuator_bandwidth"] == 0.0
    assert got["actuator_damping"] == 0.6


def test_the_c_loop_simulates_the_true_plant(r50, r50_true, fresh):
    """The same run as the one that sets the values itself; not the plant module's."""
    drivers = fresh.drivers(r50)  # the section is no part of the generated code
    nominal = r50.scenario("nominal", duration=4.0)
    (inherited,) = pipeline.c_runner(r50_true, drivers).run([nominal])
    (explicit,) = pipeline.c_runner(r50, drivers).run(
        [dataclasses.replace(nominal, **TRUE_PLANT)])
    (plain,) = pipeline.c_runner(r50, drivers).run([nominal])
    np.testing.assert_array_equal(inherited.y, explicit.y)
    assert np.max(np.abs(inherited.y - plain.y)) > 1e-4
    assert structural_dict(r50_true.spec) == structural_dict(
        dataclasses.replace(r50_true.spec, true_plant=TruePlantSpec()))


def test_margins_and_campaigns_inherit_it(r50_true):
    probe = probe_scenario(r50_true, nn=False)
    run = run_setup(r50_true.spec, r50_true.plant, r50_true.step, probe)
    assert run.actuator_bandwidth == 25.0 and run.input_gain == 0.8
    plant = loop.plant_ss(r50_true, run)
    assert plant.nstates > loop.plant_ss(
        r50_true, dataclasses.replace(run, actuator_bandwidth=0.0)).nstates  # + the actuator
    model = CampaignModel(r50_true)
    draw = model.sample(seed=1, index=0)
    sampled = values(r50_true, draw.scenario)
    assert sampled["actuator_bandwidth"] == draw.values["actuator_bandwidth"]  # [uncertainty]
    assert sampled["input_gain"] == 0.8 and sampled["actuator_damping"] == 0.6
    other = dataclasses.replace(r50_true, spec=dataclasses.replace(
        r50_true.spec, true_plant=TruePlantSpec(input_gain=0.9)))
    assert CampaignModel(other).digest() != model.digest()


def test_set_changes_the_true_plant_of_every_run(r50):
    design = pipeline.with_overrides(r50, {"input_gain": 0.7, "actuator_bandwidth": 40.0,
                                           "gamma_w": 0.5})
    for scenario in list(design.scenarios.values())[:6]:
        got = values(design, scenario)
        assert got["input_gain"] == 0.7 and got["actuator_bandwidth"] == 40.0
    with pytest.raises(NacgenError, match="--set input_gain = 0, but it must be > 0"):
        pipeline.with_overrides(r50, {"input_gain": 0.0})
    with pytest.raises(NacgenError, match="--set input_gian: .*did you mean 'input_gain'"):
        pipeline.with_overrides(r50, {"input_gian": 1.0})


@pytest.mark.parametrize("text,match", [
    ("actuator_bandwith = 3.0", "true_plant: unknown key 'actuator_bandwith' (did you mean "
     "'actuator_bandwidth'?)"),
    ("input_gain = -1.0", "true_plant.input_gain = -1, but it must be > 0"),
    ("input_delay = 'long'", "true_plant.input_delay: expected a number"),
    ("magnitude_limit = 0.1", "unknown key 'magnitude_limit'"),  # the design's, in [actuator]
])
def test_bad_true_plant_keys_are_one_line(tmp_path, text, match):
    with pytest.raises(DesignFileError, match=re.escape(match)):
        pipeline.prepare(write_design(tmp_path, extra=f"\n[true_plant]\n{text}\n"))


def test_the_section_holds_what_the_declaration_says():
    names = [f.name for f in dataclasses.fields(TruePlantSpec)]
    assert names == [q.name for q in rq.own_fields("true_plant")]
    assert TruePlantSpec().input_delay is None  # the plant module's
    assert TruePlantSpec().input_gain == 1.0 and TruePlantSpec().actuator_bandwidth == 0.0


def test_a_plant_with_an_actuator_inside_is_told_about_the_true_plant(tmp_path):
    """The relative-degree refusal names [true_plant], where an unmodelled actuator goes."""
    module = tmp_path / "design" / "with_actuator.py"
    module.parent.mkdir(parents=True)
    source = (R50.parent / "r50_pitch_plant.py").read_text()
    module.write_text(source + '''

def plant_with_actuator():
    """R-50 behind a first-order actuator written into the plant (r = 4)."""
    import dataclasses
    base = plant()
    a = ca.SX.sym("a")
    xdot = ca.vertcat(ca.substitute(base.xdot, base.u, a), 20.0 * (base.u - a))
    return dataclasses.replace(base, x=ca.vertcat(base.x, a), xdot=xdot,
                               state_names=(*base.state_names, "a"))
''')
    path = write_design(tmp_path, {"plant": f'"{module.as_posix()}:plant_with_actuator"'})
    with pytest.raises(DesignCheckError, match=r"relative degree 4.*\[true_plant\] section "
                                               r"\(actuator_bandwidth"):
        pipeline.prepare(path)


def test_the_starter_shows_the_section(tmp_path):
    from nacgen.design.spec import load_design
    from nacgen.starter import write_starter

    toml, _ = write_starter("mine", tmp_path)
    text = toml.read_text()
    assert "# [true_plant]" in text and load_design(toml).true_plant == TruePlantSpec()
    toml.write_text(text.replace("# [true_plant]", "[true_plant]")
                    .replace("# actuator_", "actuator_"))
    assert load_design(toml).true_plant == TruePlantSpec(actuator_bandwidth=30.0,
                                                         actuator_damping=0.7)


def test_the_cli_sets_a_true_plant_quantity(fresh):
    from tests.helpers import assert_one_line_error, run_cli

    path = fresh.design_file("r50_pitch")
    base = ("simulate", path, "--duration", "4", "--json")
    plain, weak = run_cli(*base), run_cli(*base, "--set", "input_gain=0.5")
    assert plain.returncode == weak.returncode == 0, weak.stderr
    assert json.loads(weak.stdout)["rms_error"] != json.loads(plain.stdout)["rms_error"]
    assert_one_line_error(run_cli(*base, "--set", "actuator_dampng=0.5"),
                          "did you mean 'actuator_damping'")
