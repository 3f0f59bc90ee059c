"""An installed nacgen needs nothing from the checkout (``pip install .``, then run elsewhere).

The package is installed from a copy of the sources into a prefix of its own (its
dependencies are those of this environment), and run from an empty folder with that
prefix first on the path: the designs folder, 0.1's moved references, the bench's numpy
baseline and ``nacgen demo`` must all come from the installation.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.helpers import ROOT

pytestmark = pytest.mark.slow

#: What a copy of the sources leaves out: the environment, git and caches.
IGNORED = shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.egg-info", "build",
                                 ".pytest_cache", ".ruff_cache", "demo-out")

#: Run inside the installation: where everything the checkout used to provide comes from.
PROBE = """
import json, sys
import nacgen, nacgen.compat as compat
from nacgen import pipeline
from nacgen.bench import project_baselines
from nacgen.cli import default_design
path, bundled = default_design()
design = pipeline.prepare(path)
moved = compat.moved_reference("nacgen.plant.r50:pitch_channel")
print(json.dumps({"package": nacgen.__file__, "designs": str(compat.designs_folder()),
                  "bundled": bundled, "design": str(path), "moved": str(moved[0]),
                  "baselines": sorted(project_baselines(design))}))
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """``(prefix site-packages, prefix bin, empty working folder)`` of a fresh install."""
    base = tmp_path_factory.mktemp("installed")
    source, prefix = base / "source", base / "prefix"
    shutil.copytree(ROOT, source, ignore=IGNORED)
    # --ignore-installed: without it pip would first uninstall this environment's nacgen
    result = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                             "--ignore-installed",
                             "--prefix", str(prefix), str(source)],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    site = Path(sysconfig.get_path("purelib", vars={"base": str(prefix),
                                                     "platbase": str(prefix)}))
    work = base / "work"
    work.mkdir()
    return site, prefix / "bin", work


def _run(installed, *args: str) -> subprocess.CompletedProcess:
    site, _, work = installed
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, *args], cwd=work, env=env, capture_output=True,
                          text=True, check=False)


def test_designs_references_and_baselines_come_from_the_installation(installed):
    site, prefix_bin, _ = installed
    result = _run(installed, "-c", PROBE)
    assert result.returncode == 0, result.stderr
    probe = json.loads(result.stdout.strip().splitlines()[-1])
    prefix = prefix_bin.parent
    assert Path(probe["package"]).is_relative_to(site)
    assert Path(probe["designs"]).is_relative_to(prefix)
    assert probe["bundled"] and Path(probe["design"]).is_relative_to(prefix)
    assert Path(probe["moved"]).is_relative_to(prefix)
    assert probe["baselines"] == ["numpy"]
    assert not (ROOT / "build").exists()
    # this environment's own nacgen is still installed, and not the copy in the prefix
    here = Path(importlib.metadata.distribution("nacgen").locate_file(""))
    assert not here.resolve().is_relative_to(prefix.resolve())


def test_demo_runs_from_an_empty_folder(installed):
    _, _, work = installed
    result = _run(installed, "-m", "nacgen.cli", "demo", "--out", "demo-out")
    assert result.returncode == 0, result.stderr
    assert "nominal | True" in result.stdout and "nominal | False" in result.stdout
    assert (work / "demo-out" / "nominal.png").stat().st_size > 0
    assert (work / "generated" / "r50_pitch" / "r50_pitch_step.c").is_file()
