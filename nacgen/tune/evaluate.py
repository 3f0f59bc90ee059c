"""One candidate design evaluated in the generated C (in any process: a Dask worker too).

The candidate's C is generated into a temporary folder and compiled through the library
cache (:mod:`nacgen.native.library`), which is content-addressed: a candidate whose
generated C was built before - by this search, an earlier one or another worker - is
loaded, never rebuilt. Runtime gains do not enter the generated C, so candidates that
differ only in them share one library.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from nacgen import pipeline
from nacgen.design.spec import DesignSpec
from nacgen.errors import NacgenError
from nacgen.simulation.operation import Sizing
from nacgen.tune.objective import FAILED, Evaluation, plan, score


@dataclass(frozen=True)
class Candidate:
    """A design to evaluate: its spec and the design file it came from (for the plant)."""

    spec: DesignSpec
    source: str
    norms: dict | None = None  # the scale of each scenario's error (None: the start's own)
    sizing: Sizing | None = None  # the classes' sizing, when the start's holds (same_sizing)
    #: ``--set`` overrides of every run (:func:`nacgen.pipeline.with_overrides`).
    overrides: tuple[tuple[str, float], ...] = ()


def evaluate(candidate: Candidate) -> Evaluation:
    """The objective of ``candidate`` (:mod:`nacgen.tune.objective`); FAILED with the reason
    when the design cannot be built."""
    try:
        prepared = pipeline.prepare_spec(candidate.spec, Path(candidate.source),
                                         sizing=candidate.sizing)
        if candidate.overrides:
            prepared = pipeline.with_overrides(prepared, dict(candidate.overrides))
        drivers = pipeline.fresh_drivers(prepared)
        tune = prepared.spec.tune
        runs = plan(prepared.scenarios, tune.delay_floor)
        rows = [summary for _, summary in pipeline.simulate_many(prepared, runs, drivers)]
    except NacgenError as exc:
        return Evaluation(FAILED, {}, (), str(exc).splitlines()[0])
    return score(prepared.scenarios, rows, tune, candidate.norms)
