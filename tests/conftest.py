"""Shared fixtures: the committed designs, their backends built from the current sources,
and a private build folder.

The compiled steps and drivers come from a fresh generation (:class:`FreshProject`), not
from the committed ``generated/``: a behavioural test then fails for what a change does,
whether or not ``generated/`` was regenerated. That the committed files are current is
checked by their own tests (``test_codegen.py``) and by CI's first step (``.ci/run``).
"""

from __future__ import annotations

import os
import tempfile

import pytest

# Libraries built by the tests go to a private folder, never the user's cache.
os.environ.setdefault("NACGEN_BUILD_DIR", tempfile.mkdtemp(prefix="nacgen-test-build-"))

from nacgen import pipeline  # noqa: E402
from tests.helpers import DESIGNS, FreshProject, prepared  # noqa: E402

#: The slowest test files, slowest first (CI's ``--durations``, 2026-12-20: a file's
#: set-up plus its tests, 100-300 s each). Under ``--dist loadfile`` a file runs whole on
#: one worker: started last, a long one is the run's tail while the other worker idles, so
#: they are collected first and the short files fill in behind them.
SLOWEST_FIRST = ("test_target.py", "test_tune.py", "test_fmu.py", "test_precision.py",
                 "test_hardening.py", "test_cache.py", "test_crash_safety.py",
                 "test_montecarlo.py", "test_designs.py", "test_validation.py",
                 "test_report.py", "test_new_plants.py", "test_misra.py", "test_docs.py",
                 "test_installed.py", "test_preparation.py", "test_margins.py",
                 "test_lag.py", "test_starter.py", "test_oracle.py")


def pytest_collection_modifyitems(session, config, items):
    """The files of :data:`SLOWEST_FIRST` first, in that order; each file's tests keep
    their order, and the other files theirs."""
    rank = {name: i for i, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(scope="session")
def r50():
    """The prepared R-50 design of the committed design file."""
    return prepared("r50_pitch")


@pytest.fixture(scope="session")
def fresh(tmp_path_factory):
    """A project generated from the current sources (design/ copied, generated/ fresh)."""
    return FreshProject(tmp_path_factory.mktemp("fresh-project"))


@pytest.fixture(scope="session")
def compiled(r50, fresh):
    """The generated C of R-50 (a fresh generation), compiled and loaded."""
    return fresh.compiled(r50)


@pytest.fixture(scope="session")
def symbolic(r50):
    """The symbolic CasADi Function of R-50."""
    return pipeline.backend(r50, "symbolic")


@pytest.fixture(scope="session")
def r50_drivers(r50, fresh):
    """The compiled C drivers of R-50 (a fresh generation)."""
    return fresh.drivers(r50)


@pytest.fixture(scope="session")
def prepared_designs():
    """Every committed design, prepared once: name -> PreparedDesign."""
    return {name: prepared(name) for name in DESIGNS}


@pytest.fixture(params=sorted(DESIGNS))
def design(request):
    """Each committed design in turn (one that cannot be prepared fails only its own tests)."""
    return prepared(request.param)
