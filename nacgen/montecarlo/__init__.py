"""Monte Carlo campaigns of a design over its ``[uncertainty]`` model, on ``dask.distributed``.

``nacgen montecarlo DESIGN --runs N`` samples N runs (run i from
``SeedSequence(S, spawn_key=(i,))``), runs them in chunks through the generated C
batch driver on a local or an existing Dask cluster, writes each chunk as it
finishes (``--resume`` completes an interrupted campaign with the same table),
and merges ``runs.csv``, ``summary.json``, ``summary.md`` and figures.
``nacgen simulate DESIGN --case DIR:INDEX`` replays one run exactly.

Modules: :mod:`~nacgen.montecarlo.model` (sampling), :mod:`~nacgen.montecarlo.command_signals`
(random commands), :mod:`~nacgen.montecarlo.task` (the worker side),
:mod:`~nacgen.montecarlo.cluster` and :mod:`~nacgen.montecarlo.worker` (Dask),
:mod:`~nacgen.montecarlo.store` (files), :mod:`~nacgen.montecarlo.summary`,
:mod:`~nacgen.montecarlo.stats`, :mod:`~nacgen.montecarlo.figures`,
:mod:`~nacgen.montecarlo.engine` (the driver), :mod:`~nacgen.montecarlo.replay`.
"""

from nacgen import lazy

#: The public names and their modules (imported on first use: ``nacgen.montecarlo.model``
#: stays light for :func:`nacgen.pipeline.prepare`, Dask is imported only to run).
_EXPORTS = {
    "ClusterOptions": "cluster", "usable_cores": "cluster", "CampaignResult": "engine",
    "campaign_spec": "engine", "run_campaign": "engine", "task_spec": "engine",
    "CampaignError": "errors", "CampaignMismatchError": "errors", "ChunkError": "errors",
    "CampaignModel": "model", "check_model": "model", "run_rng": "model",
    "run_seed_sequence": "model", "parse_case": "replay", "replay": "replay",
    "CampaignSpec": "spec", "ChunkSpec": "spec", "TaskSpec": "spec",
    "clopper_pearson": "stats",
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy.exports(__name__, _EXPORTS)
