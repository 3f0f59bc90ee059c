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

import numpy as np

from nacgen import pipeline
from nacgen.design.spec import DesignSpec
from nacgen.errors import NacgenError
from nacgen.tune.objective import FAILED, Evaluation, plan, score


@dataclass(frozen=True)
class Candidate:
    """A design to evaluate: its spec and the design file it came from (for the plant)."""

    spec: DesignSpec
    source: str


def command_peaks(prepared) -> dict[str, float]:
    """The largest ``|y_c|`` of each scenario's command, in the unit shown."""
    ts = prepared.spec.sample_time
    out = {}
    for name, s in prepared.scenarios.items():
        t = np.arange(0.0, s.duration, ts)
        out[name] = float(np.max(np.abs(s.command.sample(t)))) if t.size else 0.0
    return out


def evaluate(candidate: Candidate) -> Evaluation:
    """The objective of ``candidate`` (:mod:`nacgen.tune.objective`); FAILED with the reason
    when the design cannot be built."""
    try:
        prepared = pipeline.prepare_spec(candidate.spec, Path(candidate.source))
        drivers = pipeline.fresh_drivers(prepared)
        tune = prepared.spec.tune
        runs = plan(prepared.scenarios, tune.delay_floor)
        rows = [summary for _, summary in pipeline.simulate_many(prepared, runs, drivers)]
    except NacgenError as exc:
        return Evaluation(FAILED, {}, (), str(exc).splitlines()[0])
    return score(prepared.scenarios, rows, tune.exclude, tune.delay_floor,
                 command_peaks(prepared))
