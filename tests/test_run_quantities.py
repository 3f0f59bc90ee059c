"""The run quantities and runtime parameters: one declaration each, every list derived.

Each test walks the declaration (``nacgen.design.run_quantities``,
``nacgen.design.runtime_parameters``), so a quantity added there is tested here
without a new test: that it reaches a run from every place it may vary in, that its
domain is enforced there, and that the C settings carry it. The runtime parameters' run
on R-50 with every option on (``helpers.VARIANTS["r50_pitch-options"]``), which has every
declared parameter.
"""

import ast
import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from nacgen import pipeline
from nacgen.controller import checks
from nacgen.design import run_quantities as rq
from nacgen.design import runtime_parameters as rp
from nacgen.design.spec import structural_dict
from nacgen.design.uncertainty import Distribution, Quantity, UncertaintySpec
from nacgen.errors import DesignCheckError, DesignFileError, NacgenError
from nacgen.montecarlo.model import CampaignModel
from nacgen.native.drivers import RunSettings
from nacgen.simulation.batch import CRunner
from nacgen.simulation.setup import RunSetup, run_setup
from tests.helpers import variant

ROOT = Path(__file__).resolve().parents[1]


def inside(q: rq.RunQuantity, k: int = 0) -> float:
    """A value inside q's domain, different for each k and from q's default."""
    base = 0.0 if q.low == -math.inf else q.low
    return base + 0.0123 * (k + 1) + 0.0007 * rq.RUN_QUANTITIES.index(q)


def below(q: rq.RunQuantity) -> float:
    """A value just outside q's domain (its low itself when that is excluded)."""
    return q.low if q.strict else q.low - 0.01


def reached(run: RunSetup, q: rq.RunQuantity, spec) -> float:
    """The value of q a run set-up carries."""
    if q.direct:
        return getattr(run, q.name)
    if q.name == "input_delay":
        return (run.delay_substeps + run.delay_fraction) * spec.sample_time / spec.plant_substeps
    column = rq.grouped("noise").index(q.name)
    return float(np.std(run.noise[:, column])) if run.noise.shape[1] > column else math.nan


def settings_of(prepared, run: RunSetup) -> RunSettings:
    drivers = SimpleNamespace(settings_type=RunSettings)
    return CRunner(prepared.spec, prepared.plant, prepared.step, drivers).settings(run)


@pytest.mark.parametrize("q", rq.own_fields("scenario"), ids=lambda q: q.name)
def test_a_scenario_value_reaches_the_run_and_the_c_settings(r50, q):
    scenario = dataclasses.replace(r50.scenario("nominal"), **{q.name: inside(q)})
    run = run_setup(r50.spec, r50.plant, r50.step, scenario)
    assert reached(run, q, r50.spec) == pytest.approx(inside(q), rel=1e-12)
    settings = settings_of(r50, run)
    for field in q.c_fields:
        assert getattr(settings, field.name) == pytest.approx(getattr(run, field.name), abs=0)
    default = run_setup(r50.spec, r50.plant, r50.step, r50.scenario("nominal"))
    assert reached(default, q, r50.spec) == pytest.approx(
        rq.design_default(q, r50.spec, r50.plant), rel=1e-12)


@pytest.mark.parametrize("q", [q for q in rq.own_fields("scenario") if q.low > -math.inf],
                         ids=lambda q: q.name)
def test_a_scenario_value_outside_its_domain_is_one_line(r50, q):
    scenario = dataclasses.replace(r50.scenario("nominal"), **{q.name: below(q)})
    with pytest.raises(NacgenError, match=f"scenario 'nominal': {q.name} = .* must be "
                                          f"{q.domain()}"):
        run_setup(r50.spec, r50.plant, r50.step, scenario)


def campaign_of(prepared, quantities: tuple[Quantity, ...]) -> CampaignModel:
    unc = UncertaintySpec(scenario="nominal", duration=2.0, quantities=quantities)
    return CampaignModel(dataclasses.replace(
        prepared, spec=dataclasses.replace(prepared.spec, uncertainty=unc)))


@pytest.mark.parametrize("q", rq.varying("uncertainty"), ids=lambda q: q.name)
def test_a_sampled_value_reaches_the_run(r50, q):
    dist = Distribution("uniform", inside(q, 0), inside(q, 1))
    model = campaign_of(r50, (Quantity("run", q.name, dist),))
    draw = model.sample(seed=3, index=5)
    value = draw.values[q.name]
    assert dist.a <= value <= dist.b
    run = run_setup(r50.spec, r50.plant, r50.step, draw.scenario)
    got = reached(run, q, r50.spec)
    if q.field == "noise":  # a sampled standard deviation, estimated from 200 samples
        assert got == pytest.approx(value, rel=0.25)
    else:
        assert got == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("q", [q for q in rq.varying("uncertainty") if q.low > -math.inf],
                         ids=lambda q: q.name)
def test_a_distribution_outside_the_domain_is_refused(q):
    table = {q.name: {"uniform": [below(q) - 0.1, below(q)]}}
    with pytest.raises(DesignFileError, match=f"uncertainty.{q.name}: .* but {q.name} must be "):
        UncertaintySpec.from_table(table)


def test_every_place_lists_what_the_declaration_says():
    """Scenario, run set-up, [uncertainty] and the C settings hold exactly the declared
    quantities of each place (a list written by hand again would fail here)."""
    from nacgen.codegen.interface import RUN_SETTINGS_FIELDS
    from nacgen.design.uncertainty import RUN_QUANTITIES
    from nacgen.simulation.scenarios import Scenario

    scenario = {f.name for f in dataclasses.fields(Scenario)}
    assert {q.name for q in rq.own_fields("scenario")} <= scenario
    assert {q.name for q in rq.RUN_QUANTITIES if q.own and "scenario" not in q.varies} \
        .isdisjoint(scenario)
    assert {q.field for q in rq.RUN_QUANTITIES if not q.own} <= scenario
    assert list(RUN_QUANTITIES) == [q.name for q in rq.varying("uncertainty")]
    run = {f.name for f in dataclasses.fields(RunSetup)}
    assert {name for name, _, _ in RUN_SETTINGS_FIELDS} <= run
    names = [name for name, _, _ in RUN_SETTINGS_FIELDS]
    assert names == [f.name for f in rq.c_fields()]
    assert [name for name, _ in RunSettings._fields_] == names
    types = [t for _, t, _ in RUN_SETTINGS_FIELDS]
    assert types == sorted(types, key=rq.C_TYPES.index)  # the reals first: no padding


def test_the_main_program_sets_every_field(r50, fresh):
    main = (fresh.generated("r50_pitch") / "r50_pitch_main.c").read_text()
    for field in rq.c_fields():
        assert f"settings.{field.name} = " in main


#: A design with every declared runtime parameter.
EVERY = "r50_pitch-options"


@pytest.fixture(scope="module")
def every():
    """R-50 with every option on."""
    return variant(EVERY)


@pytest.fixture(scope="module")
def plain(r50):
    """R-50 with every option off (the committed design has the weight laws' anti-windup
    and hold pause)."""
    ad = dataclasses.replace(r50.spec.adaptation, limited="none", hold_time=0.0)
    return pipeline.prepare_spec(dataclasses.replace(r50.spec, adaptation=ad), r50.source)


def test_the_design_has_every_parameter_in_declared_order(every, r50):
    names = every.step.param_layout.names
    assert names[:len(rp.NAMES)] == rp.NAMES
    assert r50.step.param_layout.names[:len(rp.names(r50.spec))] == rp.names(r50.spec)
    assert len(rp.names(r50.spec)) < len(rp.NAMES)  # the committed design has no option's


@pytest.mark.parametrize("param", [p for p in rp.RUNTIME_PARAMETERS if p.design_key],
                         ids=lambda p: p.name)
def test_a_refused_default_names_its_design_key(every, param):
    bad = -1.0 if param.rule != "flag" else 2.0
    params = every.step.default_params.copy()
    params[every.step.param_layout.slices()[param.name]] = bad
    with pytest.raises(DesignCheckError, match=rf"^{param.design_key} = -1 is"):
        checks.check_defaults(dataclasses.replace(every.step, default_params=params))


@pytest.mark.parametrize("param", rp.RUNTIME_PARAMETERS, ids=lambda p: p.name)
def test_a_default_comes_from_its_key_and_leaves_the_code_alone(every, param):
    spec = every.spec
    assert every.step.params()[every.step.param_layout.slices()[param.name]][0] == \
        param.default(spec)
    if param.design_key is None:
        assert param.default(spec) == 1.0
        return
    section, key = param.design_key.split(".")
    changed = dataclasses.replace(spec, **{section: dataclasses.replace(
        getattr(spec, section), **{key: 2 * getattr(getattr(spec, section), key)})})
    assert param.default(changed) == 2 * param.default(spec)
    assert structural_dict(changed) == structural_dict(spec)


@pytest.mark.parametrize("param", [p for p in rp.RUNTIME_PARAMETERS if p.when],
                         ids=lambda p: p.name)
def test_an_options_parameter_exists_only_with_its_option(every, plain, param):
    assert param.present(every.spec) and not param.present(plain.spec)
    assert param.name in every.step.param_layout.names
    assert param.name not in plain.step.param_layout.names


@pytest.mark.parametrize("param", rp.switches(), ids=lambda p: p.name)
def test_a_switch_is_recorded_as_on_not_by_its_value(every, plain, param):
    section, key = param.design_key.split(".")
    assert structural_dict(every.spec)[section][key] is True
    assert key not in structural_dict(plain.spec).get(section, {})


def _imports(path: Path, modules: set[str]) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            subs = {f"{node.module}.{a.name}" for a in node.names} & modules
            out |= subs | ({node.module} if len(subs) < len(node.names) else set())
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return out & modules


def test_no_two_modules_import_each_other():
    """Data flows one way: no module of nacgen imports one that imports it (imports inside
    functions included; ``from package import module`` counts as importing the module)."""
    files = {".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): p
             for p in (ROOT / "nacgen").rglob("*.py")}
    graph = {name: _imports(path, set(files)) - {name} for name, path in files.items()}
    pairs = sorted((a, b) for a in graph for b in graph[a] if a < b and a in graph[b])
    assert pairs == []
    assert "nacgen.design.spec" in graph["nacgen.design.uncertainty"] or \
        "nacgen.design.uncertainty" in graph["nacgen.design.spec"]  # the graph sees imports
