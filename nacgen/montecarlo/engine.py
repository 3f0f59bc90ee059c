"""The campaign driver: chunks to workers, chunk files as they finish, merge, summary, figures
(on request).

::

    from nacgen import pipeline
    from nacgen.montecarlo import ClusterOptions, campaign_spec, run_campaign

    prepared = pipeline.prepare("design/my_plant.toml")
    spec = campaign_spec(prepared, n_runs=10_000, seed=1)
    result = run_campaign(spec, prepared, "montecarlo-out", cluster=ClusterOptions(workers=2))
    result.summary["healthy_fraction"], result.record()["runs_per_s"]
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from nacgen import pipeline
from nacgen.fileio import json_text, output_lock, remove_file, write_file, write_folder
from nacgen.montecarlo.cluster import ClusterOptions, open_executor
from nacgen.montecarlo.errors import CampaignError, ChunkError
from nacgen.montecarlo.model import CampaignModel
from nacgen.montecarlo.progress import ProgressBar
from nacgen.montecarlo.spec import (
    CHUNK_SIZE,
    CampaignSpec,
    TaskSpec,
    check_sizes,
    file_sha256,
)
from nacgen.montecarlo.store import (
    check_folder,
    csv_text,
    merge,
    read_manifest,
    write_chunk,
    write_manifest,
)
from nacgen.montecarlo.summary import Table, markdown, summarise
from nacgen.montecarlo.task import ChunkResult
from nacgen.native.library import record_fingerprint
from nacgen.outputs import FIGURES


def design_files(prepared) -> list[Path]:
    """The design file and the plant modules it names by file (``"x.py:attr"``)."""
    base = prepared.source.resolve().parent
    files = [prepared.source.resolve()]
    for ref in (prepared.spec.plant, prepared.spec.model, prepared.spec.scenarios):
        module = ref.partition(":")[0]
        path = (base / module).resolve()
        if module.endswith(".py") and path.is_file() and path not in files:
            files.append(path)
    return files


def task_spec(prepared, generated: str | Path | None = None,
              overrides: dict[str, float] | None = None) -> TaskSpec:
    """The task of a design's campaign, from the client: the library of the generated folder
    ``generated`` (default: the design's) checked current and built. ``overrides`` (``--set``:
    :func:`nacgen.pipeline.with_overrides`, already applied to ``prepared``) are applied
    again by every worker to its own load of the design; they are part of the task's digest.

    Raises
    ------
    GenerationError
        The generated files are missing or stale.
    DesignFileError
        No or a bad ``[uncertainty]`` section.
    """
    model = CampaignModel(prepared)
    folder = Path(generated) if generated is not None else pipeline.generated_dir(prepared)
    library = pipeline.drivers(prepared, folder).library.resolve()
    files = [*design_files(prepared), library]
    return TaskSpec(design=str(files[0]), library=str(library),
                    files=tuple((str(p), file_sha256(p)) for p in files),
                    fingerprint=record_fingerprint(folder),
                    model_sha256=model.digest(),
                    options=(("overrides", tuple(sorted(overrides.items()))),)
                    if overrides else ())


def campaign_spec(prepared, n_runs: int, seed: int, chunk_size: int = CHUNK_SIZE,
                  generated: str | Path | None = None,
                  overrides: dict[str, float] | None = None) -> CampaignSpec:
    """The campaign of ``n_runs`` runs of seed ``seed`` of a prepared design (its generated
    C in ``generated``, default the design's generated folder; ``overrides``: see
    :func:`task_spec`); its sizes are checked before the library is built
    (:func:`~nacgen.montecarlo.spec.check_sizes`)."""
    check_sizes(n_runs, seed, chunk_size, CampaignModel(prepared).steps)
    return CampaignSpec(task_spec(prepared, generated, overrides), n_runs, seed, chunk_size)


#: What the workers' timings add up to: seconds sampling and setting up the runs, in the C
#: driver, computing the metrics, the whole chunk; the chunk's CPU seconds in its thread
#: and in the worker's other threads (Dask's own) meanwhile.
WORKER_PARTS = ("sample_s", "sim_s", "metrics_s", "evaluate_s", "evaluate_cpu_s",
                "other_threads_cpu_s")


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    out_dir : Path
    spec : CampaignSpec
    complete : bool
        Every chunk is done (runs.csv, the summary and the figures are written).
    chunks_computed : int
        Chunks computed by this call.
    workers : int
        Worker threads used (0 when nothing was left to compute).
    summary : dict or None
        The ``summary.json`` record, when complete.
    timing : dict
        Seconds of ``cluster_start_s``, ``load_s`` (the task built on every
        worker), ``compute_s``, ``write_s``, ``merge_s``, ``summary_s``,
        ``figures_s``, ``close_s``, ``wall_s``; ``per_worker``: runs, task
        seconds and runs/s of each worker process.
    """

    out_dir: Path
    spec: CampaignSpec
    complete: bool
    chunks_computed: int
    workers: int
    summary: dict[str, Any] | None
    timing: dict[str, Any] = field(default_factory=dict)

    def record(self) -> dict[str, Any]:
        """The ``--json`` object: runs, wall, runs/s, workers, healthy fraction, overheads."""
        t, s = self.timing, self.summary or {}
        computed = sum(w["runs"] for w in t.get("per_worker", {}).values())
        errors = {m: {k: s["metrics"][m][k] for k in ("p50", "p95", "p99", "max")}
                  for m in s.get("error_metrics", ())}
        return {
            "runs": self.spec.n_runs, "seed": self.spec.seed, "complete": self.complete,
            "out": str(self.out_dir), "wall_s": t["wall_s"],
            "runs_per_s": computed / t["wall_s"] if t["wall_s"] else None,
            "runs_computed": computed, "workers": self.workers,
            "healthy_fraction": s.get("healthy_fraction"),
            "healthy_interval": s.get("healthy_interval"), "unit": s.get("unit"),
            "errors": errors,
            "compute_runs_per_s": computed / t["compute_s"] if t.get("compute_s") else None,
            "overhead_s": {k: t.get(k, 0.0) for k in (
                "cluster_start_s", "load_s", "compute_s", "write_s", "merge_s", "summary_s",
                "figures_s", "close_s")},
            "worker_s": {k: t.get(k, 0.0) for k in WORKER_PARTS},
            "per_worker": t.get("per_worker", {}),
        }


class _Tally:
    """Runs and seconds per worker process, summed as chunks complete."""

    def __init__(self) -> None:
        self.runs: dict[str, int] = defaultdict(int)
        self.seconds: dict[str, float] = defaultdict(float)
        self.parts: dict[str, float] = defaultdict(float)

    def add(self, result: ChunkResult) -> None:
        worker = str(result.timing["worker"])
        self.runs[worker] += len(result.rows)
        self.seconds[worker] += result.timing["evaluate_s"]
        for key in WORKER_PARTS:
            self.parts[key] += result.timing[key]

    def record(self) -> dict[str, Any]:
        per = {w: {"runs": self.runs[w], "task_s": self.seconds[w],
                   "runs_per_s": self.runs[w] / self.seconds[w] if self.seconds[w] else None}
               for w in sorted(self.runs)}
        return {**self.parts, "per_worker": per}


def _compute(spec: CampaignSpec, out: Path, todo: list[int], cluster: ClusterOptions,
             max_chunks: int | None, bar: ProgressBar, stream: TextIO,
             manifest: dict[str, Any] | None) -> tuple[int, int, dict[str, Any]]:
    """Run the chunks ``todo``, writing each as it completes; (written, workers, timing).

    A new campaign's ``manifest`` is written once the workers are ready: a cluster
    that cannot be reached leaves no campaign behind.
    """
    write_s, written, tally = 0.0, 0, _Tally()
    with open_executor(cluster, stream) as executor:
        try:
            executor.prepare(spec.task)
            if manifest is not None:
                write_manifest(out, spec, manifest)
            bar.restart()
            t0 = time.perf_counter()
            results = executor.run(spec.task, [spec.chunk(i) for i in todo])
            try:
                for result in results:
                    tw = time.perf_counter()
                    write_chunk(out, spec, result)
                    write_s += time.perf_counter() - tw
                    tally.add(result)
                    written += 1
                    bar.update(len(result.rows))
                    if max_chunks is not None and written >= max_chunks:
                        break
            finally:
                results.close()  # cancels what is still pending
            compute_s = time.perf_counter() - t0 - write_s
        finally:
            bar.close()
    timing = {**executor.timing, "compute_s": compute_s, "write_s": write_s, **tally.record()}
    return written, executor.workers, timing


def finish(spec: CampaignSpec, prepared, out: Path, figures: bool = True) -> tuple[dict, dict]:
    """Merge into runs.csv, write summary.json, summary.md and (``figures``) figures/;
    (summary, timing).

    Everything is computed before anything is written, and the old summary is removed
    before runs.csv is replaced: a failure leaves the old files or, past that point, a
    runs.csv without a summary, never a summary of another table. summary.json, written
    last, holds the SHA-256 of the runs.csv it summarises.
    """
    timing = {}
    t = time.perf_counter()
    columns, rows = merge(out, spec)
    table_text = csv_text(columns, rows)
    timing["merge_s"] = time.perf_counter() - t
    t = time.perf_counter()
    model = CampaignModel(prepared)
    table = Table(columns, rows, model.columns)
    try:
        summary = summarise(table, model.describe(), prepared.output.unit)
        timing["summary_s"] = time.perf_counter() - t
        t = time.perf_counter()
        rendered = {}
        if figures:  # matplotlib, only for them
            from nacgen.montecarlo.figures import render

            rendered = render(table, tuple(summary["error_metrics"]), prepared.output.unit)
    except (TypeError, ValueError) as exc:  # values a chunk should not hold
        raise ChunkError(f"the chunks in {out / 'chunks'} do not summarise ({exc}): "
                         "remove the chunks at fault and --resume") from None
    names = [f"figures/{name}" for name in rendered]
    markdown_text = markdown(summary, str(prepared.source), str(out), names)
    summary = {**summary, "runs_csv_sha256": hashlib.sha256(table_text.encode()).hexdigest()}
    for stale in ("summary.json", "summary.md"):
        remove_file(out / stale)
    write_file(out / "runs.csv", table_text)
    if figures:
        write_folder(out / "figures", rendered, FIGURES)
    timing["figures_s"] = time.perf_counter() - t
    write_file(out / "summary.md", markdown_text)
    write_file(out / "summary.json", json_text({**summary, "figures": names}, indent=2) + "\n")
    return summary, timing


def run_campaign(spec: CampaignSpec, prepared, out_dir: str | Path, *,
                 cluster: ClusterOptions | None = None, resume: bool = False,
                 max_chunks: int | None = None, progress: bool = True,
                 stream: TextIO | None = None, force: bool = False,
                 figures: bool = True) -> CampaignResult:
    """Run (or finish) a Monte Carlo campaign, holding the lock of ``out_dir`` throughout
    (a second campaign on the same folder is refused).

    Parameters
    ----------
    spec : CampaignSpec
        Task, N, seed, chunk size (:func:`campaign_spec`).
    prepared : PreparedDesign
        The design (the client's: the summary's model description and units).
    out_dir : path
        The campaign folder.
    cluster : ClusterOptions, optional
        Where to compute; default a LocalCluster of one process per usable core.
    resume : bool
        Finish the campaign in ``out_dir`` (its identity must match).
    max_chunks : int, optional
        Stop after writing this many new chunks (an interruption on purpose).
    progress : bool
        The progress bar on ``stream``.
    stream : file, optional
        Progress and messages; default ``sys.stderr``.
    force : bool
        Write a new campaign beside files that are no campaign's.
    figures : bool
        Render ``figures/`` (histograms, scatter matrix) when the campaign completes
        (``nacgen montecarlo --figures``; the command's default is none).

    Raises
    ------
    CampaignMismatchError
        ``out_dir`` is a file, holds another campaign, one and ``resume`` is False, a
        file that does not check (digest, values), or files that are no campaign's.
    GenerationError
        Another process is writing ``out_dir``.
    CampaignError
        The workers cannot build the task, or a chunk failed beyond its retries
        (the chunks written stay: a resume goes on from them).
    """
    t_start = time.perf_counter()
    cluster, stream, out = cluster or ClusterOptions(), stream or sys.stderr, Path(out_dir)
    if max_chunks is not None and max_chunks < 1:
        raise CampaignError(f"max_chunks must be >= 1, got {max_chunks}")
    with output_lock(out):
        return _run(spec, prepared, out, cluster, resume, max_chunks, progress, stream, force,
                    figures, t_start)


def _run(spec: CampaignSpec, prepared, out: Path, cluster: ClusterOptions, resume: bool,
         max_chunks: int | None, progress: bool, stream: TextIO, force: bool,
         figures: bool, t_start: float) -> CampaignResult:
    model = CampaignModel(prepared)
    record = {"design": prepared.spec.name, "design_file": prepared.source.name,
              "model_sha256": model.digest(), "columns": list(model.columns)}
    overrides = dict(spec.task.options).get("overrides")
    if overrides:  # --set: what --case applies again
        record["overrides"] = dict(overrides)
    done = check_folder(out, spec, resume, force)
    new, done = done is None, done or set()
    todo = [i for i in range(spec.n_chunks) if i not in done]
    timing: dict[str, Any] = {}
    written, workers = 0, 0
    if todo:
        bar = ProgressBar(spec.n_runs, sum(spec.chunk(i).count for i in done), stream,
                          enabled=progress)
        written, workers, more = _compute(spec, out, todo, cluster, max_chunks, bar, stream,
                                          record if new else None)
        timing.update(more)
    complete = len(done) + written == spec.n_chunks
    summary = None
    if complete:
        summary, more = finish(spec, prepared, out, figures)
        timing.update(more)
    timing["wall_s"] = time.perf_counter() - t_start
    return CampaignResult(out, spec, complete, written, workers, summary, timing)


def stored_spec(out_dir: str | Path) -> dict[str, Any]:
    """The manifest of the campaign in ``out_dir``.

    Raises
    ------
    CampaignError
        There is none.
    """
    found = read_manifest(Path(out_dir))
    if found is None:
        raise CampaignError(f"{out_dir} holds no campaign (no manifest.json)")
    return found
