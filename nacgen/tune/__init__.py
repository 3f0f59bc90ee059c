"""``nacgen tune``: a derivative-free search over a design's gains and structure.

A staged pipeline, one module a stage:

* :mod:`~nacgen.tune.space` - the tuned design-file keys and their ranges (``[tune]``);
* :mod:`~nacgen.tune.objective` - the worst case over the design's library, with penalties;
* :mod:`~nacgen.tune.evaluate` - one candidate in the generated C (content-addressed builds);
* :mod:`~nacgen.tune.parallel` - candidates in this process or on a Dask cluster;
* :mod:`~nacgen.tune.search` - CMA-ES, reproducible from its seed;
* :mod:`~nacgen.tune.output` - the tuned design file (comments kept) and the before/after
  table.

:func:`tune` runs them; the CLI is a thin layer over it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from nacgen import limits, pipeline
from nacgen.design.spec import c_identifier, load_design
from nacgen.errors import NacgenError
from nacgen.outputs import claim_file
from nacgen.tune.evaluate import Candidate, evaluate
from nacgen.tune.objective import FAILED, Evaluation, matches, normalisers
from nacgen.tune.output import table, tuned_text, write_tuned
from nacgen.tune.parallel import check, evaluator
from nacgen.tune.search import search
from nacgen.tune.space import sized_changes, space_of

__all__ = ["TuneReport", "tune", "default_out", "tuned_name"]

REFERENCES = ("plant", "model", "scenarios")


@dataclass
class TuneReport:
    """What a search found: the written file, the evaluations before and after, the table."""

    out: Path
    before: Evaluation
    after: Evaluation
    evaluations: int
    repeats: int
    seed: int
    budget: int
    values_before: dict
    values_after: dict
    table: str

    def as_dict(self) -> dict:
        """The ``--json`` object."""
        def terms(ev):
            return {"objective": ev.objective, **ev.terms, "error": ev.error}
        from nacgen.tune.output import toml_value
        return {"out": str(self.out), "seed": self.seed, "budget": self.budget,
                "evaluations": self.evaluations, "repeats": self.repeats,
                "before": terms(self.before), "after": terms(self.after),
                "values_before": {k: toml_value(v) for k, v in self.values_before.items()},
                "values_after": {k: toml_value(v) for k, v in self.values_after.items()}}


def default_out(design: Path) -> Path:
    """``DESIGN.tuned.toml`` beside the design file."""
    return design.with_name(f"{design.stem}.tuned.toml")


def tuned_name(original: str, out: Path, name: str | None = None) -> str:
    """The ``name`` of the tuned design file ``out``: ``name`` when given, else the file's stem
    when it is a C identifier (``--out design/pitch_v2.toml``: ``pitch_v2``), else
    ``ORIGINAL_tuned`` (the default ``NAME.tuned.toml``), so that generating the tuned design
    does not overwrite the original's ``generated/NAME``.

    Raises
    ------
    NacgenError
        ``name`` is not a C identifier.
    """
    if name is not None:
        if not c_identifier(name):
            raise NacgenError(f"--name {name!r} must be a C identifier (ASCII letters, digits, "
                              f"_; not starting with a digit, no C keyword)")
        return name
    return out.stem if c_identifier(out.stem) else f"{original}_tuned"


def _relocated(values: dict, spec, design: Path, out: Path) -> dict:
    """The plant/model/scenarios references rewritten relative to ``out``'s folder."""
    if out.parent.resolve() == design.parent.resolve():
        return values
    moved = dict(values)
    for key in REFERENCES:
        ref = getattr(spec, key)
        file, _, func = ref.rpartition(":")
        if file and not Path(file).is_absolute():
            target = design.parent.resolve() / file
            moved[key] = f"{Path(os.path.relpath(target, out.parent.resolve())).as_posix()}:{func}"
    return moved


def tune(design: str | Path, budget: int, *, workers: int = 1, scheduler: str | None = None,
         out: str | Path | None = None, seed: int = 1,
         progress: Callable[[int, float], None] | None = None,
         name: str | None = None, tls=None, force: bool = False,
         overrides: dict[str, float] | None = None) -> TuneReport:
    """Search the design's ``[tune]`` space with ``budget`` evaluations and write the best.

    The tuned file is the design file's text with the tuned values (6 significant digits)
    and its own ``name`` (:func:`tuned_name`), everything else kept; it is evaluated once
    more as written ("after"; under the original's name, which changes no number, so the
    search's build of it is reused). ``out`` is claimed before any work: an existing file
    is refused unless ``force``. ``overrides`` (``--set``) apply to every run of every
    candidate (:func:`nacgen.pipeline.with_overrides`); they are not written into the tuned
    file, and a tuned key cannot be overridden.

    Raises
    ------
    NacgenError
        A bad budget, worker count or scheduler address, an ``out`` that exists, a design
        that does not prepare, a bad or tuned ``overrides`` name, a target matching no
        scenario, an unreachable scheduler, or a starting design that cannot be evaluated.
    """
    if isinstance(budget, bool) or not isinstance(budget, int) \
            or not 1 <= budget <= limits.MAX_BUDGET:
        raise NacgenError(f"--budget must be an integer in 1..{limits.MAX_BUDGET:,}, got "
                          f"{budget!r}")
    check(workers, scheduler, tls)
    design = Path(design)
    out = Path(out) if out is not None else default_out(design)
    with claim_file(out, force):
        return _tune(design, budget, workers, scheduler, out, seed, progress, tls, name,
                     tuple(sorted((overrides or {}).items())))


def _tune(design: Path, budget: int, workers: int, scheduler: str | None, out: Path,
          seed: int, progress, tls, name: str | None, overrides: tuple) -> TuneReport:
    prepared = pipeline.prepare(design, cache=True)
    if overrides:
        pipeline.with_overrides(prepared, dict(overrides))  # bad names: before any work
    source = str(design.resolve())
    unmatched = [p for p in prepared.spec.tune.targets
                 if not any(matches(name, (p,)) for name in prepared.scenarios)]
    if unmatched:
        raise NacgenError(f"{design}: tune.targets {', '.join(map(repr, unmatched))} match no "
                          f"scenario (the library: {', '.join(prepared.scenarios)})")
    space = space_of(prepared.spec)
    keys = {p.key.rpartition(".")[2] for p in space.parameters}
    tuned = [n for n, _ in overrides if n in keys]
    if tuned:
        raise NacgenError(f"--set {tuned[0]}: tuned by [tune] parameters (the search sets it)")
    new_name = tuned_name(prepared.spec.name, out, name)
    norms: dict = {}  # after the start: each scenario's scale (its target, or the start's)

    def candidate(spec, file: str = source) -> Candidate:  # the start's sizing where it holds
        size = prepared.sizing if pipeline.same_sizing(spec, prepared.spec) else None
        return Candidate(spec, file, norms or None, size, overrides)

    def evaluate_many(run, zs):
        evaluations = run([candidate(space.decode(z)) for z in zs])
        if not norms and evaluations[0].objective < FAILED:
            norms.update(normalisers(prepared.scenarios, evaluations[0].errors,
                                     prepared.spec.tune.targets))
        return evaluations

    with evaluator(workers, scheduler, tls) as run:
        result = search(space, budget, seed, lambda zs: evaluate_many(run, zs), progress)
    if result.start.objective >= FAILED:
        raise NacgenError(f"the starting design cannot be evaluated: {result.start.error}")
    values_before = space.values(prepared.spec)
    best = space.decode(result.best_z)
    values_after = space.values(best)
    original = design.read_text(encoding="utf-8")
    changed = {k: v for k, v in values_after.items() if v != values_before[k]}
    changed.update({k: v for k, v in sized_changes(prepared.spec, best).items()
                    if k not in changed})  # what the tuned options need (with_sizes)
    text_values = _relocated(changed, prepared.spec, design, out)
    if new_name != prepared.spec.name:
        text_values["name"] = new_name
    tuned_text(original, text_values)  # a value TOML cannot hold fails before writing
    written = write_tuned(out, original, text_values)
    as_written = dataclasses.replace(load_design(written), name=prepared.spec.name)
    after = evaluate(candidate(as_written, str(written.resolve())))
    return TuneReport(written, result.start, after, len(result.history), result.repeats, seed,
                      budget, values_before, values_after,
                      table(result.start, after, values_before, values_after,
                            prepared.output.unit))
