"""The worker side: a design's task, built once per worker process, and the chunk entry point.

:func:`evaluate_chunk` is what the client submits (an importable function: workers
never run code from ``__main__``). It gets the process's task (built on first
use, or by the worker plugin before any chunk: the design prepared once, the
library loaded once through ctypes), samples the chunk's runs, runs them all in
ONE call of the generated C driver (:meth:`~nacgen.simulation.batch.CRunner.run_setups`)
and returns one row per run: ``index``, the sampled values, the metrics of
:func:`nacgen.pipeline.summarise`, ``healthy`` and ``reasons``.
"""

from __future__ import annotations

import importlib
import os
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from nacgen import pipeline
from nacgen.compat import DEPRECATED_METRICS
from nacgen.montecarlo.errors import CampaignError
from nacgen.montecarlo.model import CampaignModel, RunDraw
from nacgen.montecarlo.spec import ChunkSpec, TaskSpec, file_sha256
from nacgen.native.drivers import CompiledDrivers
from nacgen.native.library import check_identity
from nacgen.native.loader import CompiledFunction
from nacgen.simulation.batch import CRunner
from nacgen.simulation.health import ideal_responses
from nacgen.simulation.setup import run_setup

Scalar = bool | int | float | str
#: Keys of a run's summary that are not columns of the table: labels, timings,
#: and the deprecated ``*_deg`` aliases.
NOT_COLUMNS = frozenset({"scenario", "backend", "nn", "hedging", "unit", "steps", "wall_s",
                         "healthy", "reasons", *DEPRECATED_METRICS})


def metric_columns(summary: dict[str, Any]) -> dict[str, Scalar]:
    """The metrics of a run's summary that go into its row, in the summary's order.

    A metric the run does not have (None: a scoring window, the drift ratio of a run
    shorter than two spans) is left out; within one campaign every run has the same.
    """
    return {k: v for k, v in summary.items() if k not in NOT_COLUMNS and v is not None}


def run_row(draw: RunDraw, summary: dict[str, Any]) -> dict[str, Scalar]:
    """One run's row: index, sampled values, metrics, healthy and its reasons (joined
    by ``"; "``)."""
    return {"index": draw.index, **draw.values, **metric_columns(summary),
            "healthy": bool(summary["healthy"]), "reasons": "; ".join(summary["reasons"])}


_LOCK = threading.Lock()
_DESIGNS: dict[tuple[str, int], Any] = {}
_DRIVERS: dict[str, CompiledDrivers] = {}


def load_design(design: str | Path):
    """``pipeline.prepare(design)`` (through the preparation cache), once per file version
    in this process."""
    path = Path(design).resolve()
    key = (str(path), path.stat().st_mtime_ns)
    with _LOCK:
        if key not in _DESIGNS:
            _DESIGNS[key] = pipeline.prepare(path, cache=True)
        return _DESIGNS[key]


def load_drivers(library: str | Path, prepared, fingerprint: str) -> CompiledDrivers:
    """The C drivers of ``library``, loaded once per path and checked to be this design's.

    The client checked the generated C is current and built the library; here it
    is only loaded (a worker may hold an uploaded copy and no generated files),
    its CasADi version and signature checked by the loader, and its identity
    (design name and record fingerprint) by :func:`~nacgen.native.library.check_identity`.
    """
    key = str(Path(library).resolve())
    with _LOCK:
        if key not in _DRIVERS:
            fn = prepared.step.function
            compiled = CompiledFunction(key, fn.name(),
                                        [fn.numel_in(i) for i in range(fn.n_in())],
                                        [fn.numel_out(i) for i in range(fn.n_out())])
            check_identity(compiled.lib, Path(key), prepared.spec.name, fingerprint)
            _DRIVERS[key] = CompiledDrivers(compiled, prepared.spec.name, prepared.plant.n,
                                            prepared.plant.n_parameters)
        return _DRIVERS[key]


class DesignTask:
    """Evaluates chunks of a design's campaign (one C call per chunk).

    Parameters
    ----------
    design, library : str
        Local paths of the design file and of its compiled library.
    fingerprint : str
        The design record's fingerprint the library must carry.
    model_sha256 : str
        The client's model digest; a worker whose design differs refuses.
    overrides : tuple of (str, float)
        ``--set`` overrides of the campaign (:func:`nacgen.pipeline.with_overrides`).
    """

    def __init__(self, design: str, library: str, fingerprint: str, model_sha256: str,
                 overrides: tuple[tuple[str, float], ...] = ()):
        self.prepared = load_design(design)
        if overrides:
            self.prepared = pipeline.with_overrides(self.prepared, dict(overrides))
        self.model = CampaignModel(self.prepared)
        if self.model.digest() != model_sha256:
            raise CampaignError(f"the design {Path(design).name} on this worker samples other "
                                "runs than the client's (another version of the design or of "
                                "its scenarios): install the same files on every worker")
        p = self.prepared
        self.runner = CRunner(p.spec, p.plant, p.step, load_drivers(library, p, fingerprint))

    def rows(self, chunk: ChunkSpec, timing: dict[str, float]) -> list[dict[str, Scalar]]:
        """The rows of ``chunk``'s runs; ``timing`` gets ``sample_s``, ``sim_s``, ``metrics_s``."""
        p = self.prepared
        t0 = time.perf_counter()
        draws = [self.model.sample(chunk.seed, i) for i in chunk.indices]
        setups = [run_setup(p.spec, p.plant, p.step, d.scenario) for d in draws]
        t1 = time.perf_counter()
        histories = self.runner.run_setups(setups)
        t2 = time.perf_counter()
        ideal = ideal_responses(p.linear.reference_model, np.stack([h.y_c for h in histories]),
                                np.array([h.y[0] for h in histories]))
        rows = [run_row(d, pipeline.summarise(p, d.scenario, self.runner.name, h, ideal[j]))
                for j, (d, h) in enumerate(zip(draws, histories, strict=True))]
        timing.update(sample_s=t1 - t0, sim_s=t2 - t1, metrics_s=time.perf_counter() - t2)
        return rows


@dataclass(frozen=True)
class ChunkResult:
    """What a worker sends back for one chunk: columns, rows (plain scalars), timings."""

    index: int
    columns: tuple[str, ...]
    rows: tuple[tuple[Scalar, ...], ...]
    timing: dict[str, Any]


_TASKS: dict[TaskSpec, Any] = {}
_FILES: dict[TaskSpec, dict[str, str]] = {}
_WORKER_DIRS: list[Path] = []


def set_worker_dir(path: str | Path) -> None:
    """Record the worker's local folder, where ``ship="upload"`` puts the task files."""
    _WORKER_DIRS[:] = [Path(path)]


def local_copy(path: str, digest: str) -> Path:
    """The file to read for task file ``path``: an uploaded copy, else ``path`` itself.

    Raises
    ------
    CampaignError
        Neither exists, or its content is not the client's.
    """
    candidates = [d / Path(path).name for d in _WORKER_DIRS] + [Path(path)]
    for candidate in candidates:
        if candidate.is_file() and file_sha256(candidate) == digest:
            return candidate
    found = [str(c) for c in candidates if c.is_file()]
    if found:
        raise CampaignError(f"task file {found[0]} on worker {os.uname().nodename} differs from "
                            "the client's: ship it (--ship upload) or install the same file")
    raise CampaignError(f"task file {path} is not on worker {os.uname().nodename} (no shared "
                        "file system? use --ship upload)")


def _factory(reference: str):
    module, _, attr = reference.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise CampaignError(f"task factory {reference!r} cannot be imported on worker "
                            f"{os.uname().nodename} ({exc}): install nacgen there") from None


def build_task(spec: TaskSpec):
    """A new task of ``spec``: every file checked (uploaded copies preferred), factory called."""
    local = {path: str(local_copy(path, digest)) for path, digest in spec.files}
    _FILES[spec] = {Path(path).name: copy for path, copy in local.items()}
    return _factory(spec.factory)(design=local[spec.design], library=local[spec.library],
                                  fingerprint=spec.fingerprint, model_sha256=spec.model_sha256,
                                  **dict(spec.options))


def get_task(spec: TaskSpec) -> tuple[Any, float]:
    """The task of ``spec`` in this process, built on first use; (task, seconds building)."""
    with _LOCK:
        task = _TASKS.get(spec)
    if task is not None:
        return task, 0.0
    start = time.perf_counter()
    task = build_task(spec)
    with _LOCK:
        task = _TASKS.setdefault(spec, task)
    return task, time.perf_counter() - start


def _plain(value: Any) -> Scalar:
    if isinstance(value, np.generic):
        value = value.item()
    if not isinstance(value, (bool, int, float, str)):
        raise CampaignError(f"a row value is a {type(value).__name__}, not a scalar")
    return value


def evaluate_chunk(spec: TaskSpec, chunk: ChunkSpec) -> ChunkResult:
    """Worker entry point: the rows of ``chunk`` with its timings."""
    task, load_s = get_task(spec)
    t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
    timing: dict[str, Any] = {"load_s": load_s}
    rows = task.rows(chunk, timing)
    cpu, process = time.thread_time() - c0, time.process_time() - p0
    columns = tuple(rows[0]) if rows else ()
    if any(tuple(r) != columns for r in rows):
        raise CampaignError(f"chunk {chunk.index}: runs with different columns")
    timing.update(evaluate_s=time.perf_counter() - t0, evaluate_cpu_s=cpu,
                  other_threads_cpu_s=process - cpu,
                  worker=f"{os.uname().nodename}:{os.getpid()}", numpy=np.__version__,
                  files=_FILES.get(spec, {}))
    return ChunkResult(chunk.index, columns,
                       tuple(tuple(_plain(v) for v in r.values()) for r in rows), timing)


def with_options(spec: TaskSpec, factory: str, **options: Any) -> TaskSpec:
    """``spec`` with another factory and options (tests wrap the design task this way)."""
    return replace(spec, factory=factory, options=tuple(sorted(options.items())))
