"""The README and the code agree on every stated bound: each bound of nacgen.limits (the one
place they are declared) is stated in the README as limits.STATED renders it, and the
modules that enforce a bound take it from there."""

from __future__ import annotations

import re

import pytest

from nacgen import limits
from nacgen.controller import guard
from nacgen.design import spec
from nacgen.plant import discrete
from nacgen.simulation import setup
from tests.helpers import ROOT

#: Where the bounds are stated for users (pages README.md links): the step's guard and the
#: resource limits.
PAGES = ("controller-step.md", "reliability.md")
README = re.sub(r"\s+", " ", " ".join((ROOT / "docs" / page).read_text(encoding="utf-8")
                                      for page in PAGES))


@pytest.mark.parametrize("name", sorted(limits.STATED))
def test_the_readme_states_each_bound(name):
    phrase = re.sub(r"\s+", " ", limits.STATED[name])
    assert phrase in README, f"docs/{PAGES} do not state {name} as {phrase!r}"


def test_every_bound_is_stated():
    stated = " ".join(limits.STATED.values())
    for name, value in limits.DESIGN.items():
        assert limits.stated_number(value) in stated or f"{value:,}" in stated, name
    for name in ("MAX_RUN_STEPS", "MAX_DELAY_SUBSTEPS", "INPUT_BOUND", "PARAM_BOUND",
                 "STATE_BOUND", "COMMAND_BOUND", "MAX_RUNS", "MAX_CHUNK_SIZE",
                 "MAX_CHUNK_SAMPLES", "MAX_CHUNKS", "MAX_BUDGET", "MIN_RESOLUTION_SHARE",
                 "MAX_CALL_SAMPLES", "MAX_BATCH", "MAX_LOOP_STEPS"):
        value = getattr(limits, name)
        assert limits.stated_number(value) in stated or f"{value:,}" in stated, name


def test_the_enforcing_modules_take_the_bounds_from_one_place():
    assert spec.LIMITS is limits.DESIGN
    assert setup.MAX_RUN_STEPS == limits.MAX_RUN_STEPS
    assert discrete.MAX_DELAY_SUBSTEPS == limits.MAX_DELAY_SUBSTEPS
    for name in ("INPUT_BOUND", "PARAM_BOUND", "STATE_BOUND", "COMMAND_BOUND",
                 "INTEGRITY_SLACK"):
        assert getattr(guard, name) is getattr(limits, name), name
