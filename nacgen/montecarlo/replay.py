"""One run of a campaign again, exactly: ``nacgen simulate DESIGN --case DIR:INDEX``."""

from __future__ import annotations

from pathlib import Path

from nacgen import pipeline
from nacgen.montecarlo.engine import stored_spec
from nacgen.montecarlo.errors import CampaignError
from nacgen.montecarlo.model import CampaignModel, RunDraw
from nacgen.montecarlo.task import run_row
from nacgen.simulation.history import History


def parse_case(text: str) -> tuple[Path, int]:
    """``DIR:INDEX`` -> (folder, run index).

    Raises
    ------
    CampaignError
        Not of that form.
    """
    folder, sep, index = text.rpartition(":")
    if not sep or not folder or not index.isdigit():
        raise CampaignError(f"--case takes DIR:INDEX (a campaign folder and a run index), got "
                            f"{text!r}")
    return Path(folder), int(index)


def replay(prepared, out_dir: str | Path, index: int, c_drivers=None
           ) -> tuple[RunDraw, History, dict]:
    """Run ``index`` of the campaign in ``out_dir`` again, in the generated C loop.

    Returns the draw, the history and the ``simulate --json`` summary, with
    ``case`` holding the run's row as in ``runs.csv`` (the same numbers: the C
    runs of a chunk are independent, so one run alone gives the same bits).

    Raises
    ------
    CampaignError
        No campaign there, an index out of range, or a design that samples
        other runs than the campaign's (changed since).
    """
    manifest = stored_spec(out_dir)
    n_runs = manifest.get("n_runs", 0)
    if not 0 <= index < n_runs:
        raise CampaignError(f"--case: run {index} is not in the campaign in {out_dir} "
                            f"(runs 0..{n_runs - 1})")
    if manifest.get("overrides"):  # the campaign's --set
        prepared = pipeline.with_overrides(prepared, manifest["overrides"])
    model = CampaignModel(prepared)
    if manifest.get("model_sha256") != model.digest():
        raise CampaignError(f"--case: {prepared.source.name} samples other runs than the "
                            f"campaign in {out_dir} (the design, its scenarios or its "
                            "[uncertainty] changed since)")
    draw = model.sample(int(manifest["seed"]), index)
    runner = pipeline.c_runner(prepared, c_drivers)
    history = runner.run([draw.scenario])[0]
    summary = pipeline.summarise(prepared, draw.scenario, runner.name, history)
    return draw, history, {**summary, "case": run_row(draw, summary)}
