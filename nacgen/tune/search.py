"""The search of ``nacgen tune``: CMA-ES (the ``cma`` package) on the unit cube of the space.

Why CMA-ES: the objective is a worst case over scenarios (non-smooth), its parameters are
coupled (pole speeds against adaptation gains) and few (about ten), and every evaluation is
a batch of closed-loop runs, so a population evaluated in parallel suits it; ``cma`` is
Hansen's reference implementation, pure Python, with bounds and a seed. Optuna's TPE would
also do, but treats the coordinates as nearly independent and brings a database layer that
is not needed here.

Reproducibility: the population of each generation comes from ``cma`` seeded with
``seed``; every candidate is evaluated deterministically (fixed noise seeds in the
scenarios), and results are told back in the order asked, so the search does not depend on
how many workers evaluate it or in which order they finish. A candidate met again (the same
design values) is not evaluated again.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cma
import numpy as np

from nacgen.tune.objective import Evaluation
from nacgen.tune.space import Space

#: Initial step of CMA-ES on the unit cube.
SIGMA0 = 0.2


def candidate_key(space: Space, z) -> str:
    """A candidate's identity: the values of its tuned keys (equal values, one evaluation)."""
    values = space.values(space.decode(z))

    def plain(v):
        if isinstance(v, complex):
            return [v.real, v.imag]
        if isinstance(v, tuple):
            return [plain(i) for i in v]
        if isinstance(v, float):
            return float(f"{v:.12g}")
        return v
    return json.dumps({k: plain(v) for k, v in values.items()}, sort_keys=True)


@dataclass
class SearchResult:
    """The best candidate found, the start's evaluation and every evaluation in order."""

    best_z: np.ndarray
    best: Evaluation
    start: Evaluation
    history: list[tuple[str, Evaluation]] = field(default_factory=list)
    repeats: int = 0  # candidates met again (not evaluated again)


def search(space: Space, budget: int, seed: int,
           evaluate_many: Callable[[Sequence[np.ndarray]], list[Evaluation]],
           progress: Callable[[int, float], None] | None = None) -> SearchResult:
    """Minimise the objective over ``space`` with at most ``budget`` evaluations.

    ``evaluate_many`` evaluates a list of unit-cube points (in order; it may run them in
    parallel). The starting design is evaluated first and counts against the budget.
    """
    memo: dict[str, Evaluation] = {}
    history: list[tuple[str, Evaluation]] = []
    result = SearchResult(space.x0(), None, None, history)  # type: ignore[arg-type]

    def run(points: list[np.ndarray]) -> list[Evaluation]:
        keys = [candidate_key(space, z) for z in points]
        todo = {}
        for key, z in zip(keys, points, strict=True):
            if key not in memo and key not in todo:
                todo[key] = z
        result.repeats += len(points) - len(todo)
        for key, ev in zip(todo, evaluate_many(list(todo.values())), strict=True):
            memo[key] = ev
            history.append((key, ev))
        return [memo[k] for k in keys]

    (start,) = run([space.x0()])
    result.start = result.best = start
    if space.dimension == 0 or budget <= 1:
        return result
    n = space.dimension
    x0 = np.concatenate([space.x0(), [0.5]]) if n == 1 else space.x0()  # cma needs 2-D
    es = cma.CMAEvolutionStrategy(x0, SIGMA0, {
        "bounds": [0.0, 1.0], "seed": seed, "verbose": -9, "maxfevals": budget - 1,
        "tolfun": 0.0, "tolx": 1e-6})
    used = 1
    while used < budget and not es.stop():
        asked = es.ask()
        points = asked[:budget - used]
        evaluations = run([p[:n] for p in points])
        used += len(points)
        values = [ev.objective if math.isfinite(ev.objective) else 1e12 for ev in evaluations]
        if len(points) == len(asked):
            es.tell(points, values)
        for z, ev in zip(points, evaluations, strict=True):
            if ev.objective < result.best.objective:
                result.best, result.best_z = ev, np.asarray(z[:n])
        if progress:
            progress(used, result.best.objective)
    return result
