"""Shared fixtures: the committed designs, their backends, and a private build folder."""

from __future__ import annotations

import os
import tempfile

import pytest

# Libraries built by the tests go to a private folder, never the user's cache.
os.environ.setdefault("NACGEN_BUILD_DIR", tempfile.mkdtemp(prefix="nacgen-test-build-"))

from nacgen import pipeline  # noqa: E402
from tests.helpers import DESIGNS, R50, design_path  # noqa: E402


@pytest.fixture(scope="session")
def r50():
    """The prepared R-50 design of the committed design file."""
    return pipeline.prepare(R50)


@pytest.fixture(scope="session")
def compiled(r50):
    """The committed generated C of R-50, compiled and loaded."""
    return pipeline.backend(r50, "compiled")


@pytest.fixture(scope="session")
def symbolic(r50):
    """The symbolic CasADi Function of R-50."""
    return pipeline.backend(r50, "symbolic")


@pytest.fixture(scope="session")
def r50_drivers(r50):
    """The compiled C drivers of R-50."""
    return pipeline.drivers(r50)


@pytest.fixture(scope="session")
def prepared_designs():
    """Every committed design, prepared once: name -> PreparedDesign."""
    return {name: pipeline.prepare(design_path(name)) for name in DESIGNS}


@pytest.fixture(params=sorted(DESIGNS))
def design(request, prepared_designs):
    """Each committed design in turn."""
    return prepared_designs[request.param]
