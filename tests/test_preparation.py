"""The preparation cache: a cached design is the design (its generated C byte for byte), an
entry of other inputs is never used, a tampered one is ignored and replaced, and a warm
command imports none of python-control, matplotlib, scipy or Dask."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from nacgen import codegen, pipeline, preparation
from nacgen.design.linear import Discrete
from nacgen.errors import DesignCheckError
from tests.helpers import DESIGN_DIR, DESIGNS, ROOT, design_path


@pytest.fixture
def build_dir(tmp_path, monkeypatch):
    """An empty build folder of this test's own."""
    folder = tmp_path / "build"
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(folder))
    return folder


@pytest.fixture
def counted(monkeypatch):
    """Calls of the slow stages the cache replaces."""
    calls = {"linear": 0, "sizing": 0}
    linear, sizing = pipeline.linear_design, pipeline.operation_sizing

    def linear_design(spec):
        calls["linear"] += 1
        return linear(spec)

    def operation_sizing(design):
        calls["sizing"] += 1
        return sizing(design)

    monkeypatch.setattr(pipeline, "linear_design", linear_design)
    monkeypatch.setattr(pipeline, "operation_sizing", operation_sizing)
    return calls


def _project(tmp_path, name: str = "roll_rate"):
    """A copy of a committed design and its plant module."""
    folder = tmp_path / "design"
    folder.mkdir()
    for f in (f"{name}.toml", f"{name}_plant.py"):
        shutil.copy(DESIGN_DIR / f, folder / f)
    return folder / f"{name}.toml"


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_a_cached_preparation_is_the_design(name, build_dir, counted):
    fresh = pipeline.prepare(design_path(name))
    cold = pipeline.prepare(design_path(name), cache=True)
    assert counted == {"linear": 2, "sizing": 2}
    entries = list((build_dir / "prepared").glob(f"{name}-*.json"))
    assert len(entries) == 1
    warm = pipeline.prepare(design_path(name), cache=True)
    assert counted == {"linear": 2, "sizing": 2}  # neither stage ran again
    for design in (cold, warm):
        assert preparation.digest(design.linear) == preparation.digest(fresh.linear)
        assert preparation.digest(design.scenarios) == preparation.digest(fresh.scenarios)
        assert design.input_map == fresh.input_map and design.reach == fresh.reach
        assert codegen.render(design.generation_inputs) == \
            codegen.render(fresh.generation_inputs)
    if name == "pendulum":  # the non-affine model's input map, from the entry
        assert warm.input_map is not None


def test_an_entry_of_other_inputs_is_not_used(tmp_path, build_dir, counted):
    path = _project(tmp_path)
    pipeline.prepare(path, cache=True)
    pipeline.prepare(path, cache=True)
    assert counted["linear"] == 1
    text = path.read_text()
    path.write_text(text.replace("poles = [-4.0]", "poles = [-4.5]", 1))  # the design file
    assert pipeline.prepare(path, cache=True).linear.reference_model.alpha[0] == 4.5
    assert counted["linear"] == 2
    path.write_text(text)
    module = path.with_name("roll_rate_plant.py")
    source = module.read_text()
    assert "L_PP = 0.8 " in source
    module.write_text(source.replace("L_PP = 0.8 ", "L_PP = 0.81 ", 1))  # the plant module
    changed = pipeline.prepare(path, cache=True)
    assert counted["linear"] == 3 and changed.plant.parameter_nominal[1] == 0.81


def test_the_key_covers_the_modules_loaded_from_the_design_folder(tmp_path, monkeypatch):
    """A module the plant module imports from its folder: its bytes are in the key."""
    path = _project(tmp_path)
    helper = path.with_name("roll_helper.py")
    helper.write_text("GAIN = 1.0\n")
    monkeypatch.syspath_prepend(str(path.parent))
    import roll_helper  # noqa: F401  (as a plant module importing its neighbour would)

    design = pipeline.prepare(path)
    functions = [pipeline.resolve(r, path.parent)
                 for r in (design.spec.plant, design.spec.model, design.spec.scenarios)]
    files = preparation.module_files(functions, path.parent)
    assert helper.resolve() in files and path.with_name("roll_rate_plant.py").resolve() in files

    def key():
        return preparation.key(design.spec, functions, path.parent, design.plant,
                               design.model, design.scenarios)

    before = key()
    helper.write_text("GAIN = 2.0\n")
    assert key() != before
    monkeypatch.delitem(sys.modules, "roll_helper")


@pytest.mark.parametrize("tamper", ["garbage", "other key", "other format", "foreign class",
                                    "missing field", "array of strings"])
def test_a_tampered_entry_is_ignored_and_replaced(tamper, tmp_path, build_dir, counted):
    path = _project(tmp_path)
    pipeline.prepare(path, cache=True)
    (entry,) = (build_dir / "prepared").glob("*.json")
    record = json.loads(entry.read_text())
    if tamper == "garbage":
        entry.write_text("{not json")
    else:
        if tamper == "other key":
            record["key"] = "0" * 64
        elif tamper == "other format":
            record["format"] = preparation.FORMAT + 1
        elif tamper == "foreign class":  # a class the decoder does not know: never built
            record["derived"]["fields"]["sizing"]["dataclass"] = "Popen"
        elif tamper == "missing field":
            del record["derived"]["fields"]["reach"]["fields"]["settling_time"]
        else:
            record["derived"]["fields"]["linear"]["fields"]["p"]["data"][0] = "1; rm -rf /"
        entry.write_text(json.dumps(record))
    again = pipeline.prepare(path, cache=True)
    assert counted["linear"] == 2  # recomputed
    assert json.loads(entry.read_text())["key"] != "0" * 64  # replaced by a valid entry
    assert preparation.load(again.spec.name, json.loads(entry.read_text())["key"]) is not None


def test_the_codec_round_trips_exactly_and_builds_only_its_classes():
    classes = preparation._classes(preparation.Derived)
    assert {"LinearDesign", "Discrete", "Sizing", "HoldLimits", "Reach", "InputMap"} <= \
        set(classes)
    value = {"x": (0.1, -math.inf, 1e-310, 2 + 3j), 0.35: [np.array([[1 / 3, math.pi]])],
             "d": Discrete(np.arange(6.0).reshape(2, 3), np.zeros((2, 0)))}
    back = preparation.decode(json.loads(json.dumps(preparation.encode(value),
                                                    allow_nan=False)), classes)
    assert back["x"] == value["x"] and back[0.35][0].tobytes() == value[0.35][0].tobytes()
    assert back["d"].phi.shape == (2, 3) and back["d"].gamma.shape == (2, 0)
    with pytest.raises(ValueError, match="not a class of the preparation cache"):
        preparation.decode({"dataclass": "Discrete", "fields": {"phi": 1}}, {})
    with pytest.raises(TypeError):
        preparation.encode(object())


def test_a_design_the_checks_refuse_is_refused_with_a_warm_cache(tmp_path, build_dir):
    path = _project(tmp_path)
    pipeline.prepare(path, cache=True)
    path.write_text(path.read_text().replace("poles = [-4.0]", "poles = [4.0]", 1))
    with pytest.raises(DesignCheckError, match="not in the open left half plane"):
        pipeline.prepare(path, cache=True)


def test_a_warm_command_imports_no_analysis_library(tmp_path, fresh, build_dir):
    """``nacgen simulate`` with its preparation cached: python-control (and its scipy.signal
    and matplotlib), scipy and Dask are never imported."""
    design = fresh.design_file("r50_pitch")
    pipeline.prepare(design, cache=True)
    script = ("import sys; from nacgen import cli; code = cli.main(sys.argv[1:]); "
              "print([m for m in ('control', 'matplotlib', 'scipy', 'dask', 'distributed') "
              "if m in sys.modules]); sys.exit(code)")
    proc = subprocess.run([sys.executable, "-c", script, "simulate", str(design), "--duration",
                           "0.5", "--json"], capture_output=True, text=True, cwd=ROOT,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.splitlines()[0])["steps"] == 50
    assert proc.stdout.splitlines()[-1] == "[]"


def test_an_unwritable_cache_costs_only_time(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NACGEN_BUILD_DIR", str(blocker))
    design = pipeline.prepare(_project(tmp_path), cache=True)
    assert design.spec.name == "roll_rate"
    assert dataclasses.is_dataclass(design.linear)
