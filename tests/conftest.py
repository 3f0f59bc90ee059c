"""Shared fixtures: the committed R-50 design, its backends, and a private build folder."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# Libraries built by the tests go to a private folder, never the user's cache.
os.environ.setdefault("NACGEN_BUILD_DIR", tempfile.mkdtemp(prefix="nacgen-test-build-"))

from nacgen import pipeline  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
R50 = ROOT / "design" / "r50_pitch.toml"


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


def write_design(tmp_path: Path, replace: dict[str, str] | None = None, extra: str = "") -> Path:
    """A copy of the R-50 design file with lines ``key = ...`` replaced (first match)."""
    lines = R50.read_text().splitlines()
    for key, value in (replace or {}).items():
        for i, line in enumerate(lines):
            if line.split("=")[0].strip() == key:
                lines[i] = f"{key} = {value}"
                break
        else:
            raise KeyError(key)
    path = tmp_path / "design" / "d.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n" + extra)
    return path
