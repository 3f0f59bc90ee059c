"""Where chunks run: an engine-started ``LocalCluster``, an existing cluster, or in process.

:func:`open_executor` yields an executor whose :meth:`~DaskExecutor.run` yields
:class:`~nacgen.montecarlo.task.ChunkResult` objects as chunks complete.
"""

from __future__ import annotations

import contextlib
import sys
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, TextIO

from nacgen.montecarlo.connect import (
    TLSFiles,
    check_workers,
    connect,
    local_cluster,
    one_line,
    scheduler_address,
    usable_cores,
)
from nacgen.montecarlo.errors import CampaignError
from nacgen.montecarlo.spec import ChunkSpec, TaskSpec, sha256_text
from nacgen.montecarlo.task import ChunkResult, evaluate_chunk, get_task

__all__ = ["ClusterOptions", "DaskExecutor", "InlineExecutor", "open_executor", "usable_cores"]


@dataclass(frozen=True)
class ClusterOptions:
    """How to run the chunks.

    Attributes
    ----------
    workers : int or None
        Worker processes of the local cluster (one thread each), at most one per
        usable core (the default). Not for ``scheduler``.
    scheduler : str or None
        ``tcp://host:port`` or ``tls://host:port`` of a running Dask scheduler (its
        workers are used; it is left running).
    tls : TLSFiles or None
        The certificate options of a ``tls://`` scheduler.
    ship : {"path", "upload"}
        ``path``: workers read the task files at the client's paths (a shared file
        system); ``upload``: the files go to each worker through Dask's
        ``UploadFile`` plugin.
    inline : bool
        No Dask: the chunks run one after another in this process (debugging).
    retries : int
        Retries of a chunk whose task raised. A worker lost mid-chunk is counted
        apart, by the scheduler's ``distributed.scheduler.allowed-failures``
        (default 3): the chunk is rerun on another worker.
    dashboard : bool
        Serve the local cluster's dashboard (needs bokeh) and print its address.
    local_directory : str or None
        Scratch folder of the local workers (default Dask's temporary directory).
    """

    workers: int | None = None
    scheduler: str | None = None
    ship: Literal["path", "upload"] = "path"
    inline: bool = False
    retries: int = 2
    dashboard: bool = False
    local_directory: str | None = None
    tls: TLSFiles | None = None

    def __post_init__(self) -> None:
        if self.ship not in ("path", "upload"):
            raise CampaignError(f"ship must be 'path' or 'upload', got {self.ship!r}")
        if self.scheduler is not None:
            scheduler_address(self.scheduler, self.tls)
            if self.workers is not None:
                raise CampaignError("--workers sizes the local cluster; with --scheduler the "
                                    "cluster's own workers run the chunks")
        elif self.tls is not None:
            raise CampaignError("--tls-ca-file, --tls-cert and --tls-key are for a tls:// "
                                "--scheduler (the local cluster makes its own credentials)")
        check_workers(self.workers, self.scheduler)


@dataclass
class InlineExecutor:
    """Chunks one after another in this process (no Dask)."""

    workers: int = 1
    address: str = "inline"
    timing: dict[str, float] = field(default_factory=lambda: {
        "cluster_start_s": 0.0, "load_s": 0.0, "close_s": 0.0})

    def prepare(self, task: TaskSpec) -> None:
        """Build the task now, so that its load is timed apart."""
        self.timing["load_s"] = get_task(task)[1]

    def run(self, task: TaskSpec, chunks: Sequence[ChunkSpec]) -> Iterator[ChunkResult]:
        """Evaluate ``chunks`` in order."""
        for chunk in chunks:
            yield evaluate_chunk(task, chunk)


class DaskExecutor:
    """Chunks as ``client.submit`` tasks on a local cluster it starts, or on a running one.

    Parameters
    ----------
    options : ClusterOptions
        What to start or connect to.
    stream : file
        Where the cluster's and dashboard's addresses are printed.
    """

    def __init__(self, options: ClusterOptions, stream: TextIO):
        from nacgen.montecarlo.worker import THREAD_ENV

        self.options, self.plugins, self.cluster = options, [], None
        self.timing = {"cluster_start_s": 0.0, "load_s": 0.0, "close_s": 0.0}
        t0 = time.perf_counter()
        if options.scheduler is None:
            self.cluster, self.client = local_cluster(
                options.workers or usable_cores(), THREAD_ENV, dashboard=options.dashboard,
                local_directory=options.local_directory)
        else:
            self.client = connect(options.scheduler, options.tls)
        self.timing["cluster_start_s"] = time.perf_counter() - t0
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.address = self.client.scheduler.address
        if options.scheduler is not None or options.dashboard:
            print(f"nacgen: dask cluster {self.address}, {self.workers} worker threads, "
                  f"dashboard {self._dashboard_link()}", file=stream, flush=True)

    def _dashboard_link(self) -> str:
        try:
            return str(self.client.dashboard_link)
        except Exception:  # noqa: BLE001 - no dashboard service (bokeh not installed)
            return "(none: the scheduler serves no dashboard)"

    def _register(self, plugin, name: str) -> None:
        self.plugins.append(name)  # first: a failed set-up leaves it registered
        try:
            self.client.register_plugin(plugin, name=name)
        except Exception as exc:  # noqa: BLE001 - a worker's failure, as one line
            raise CampaignError(f"workers could not load the campaign: {one_line(exc)}"
                                ) from None

    def prepare(self, task: TaskSpec) -> None:
        """Upload the task files if asked, then build the task on every worker."""
        from distributed.diagnostics.plugin import UploadFile

        from nacgen.montecarlo.worker import CampaignPlugin

        t0 = time.perf_counter()
        # Stable names: a rerun replaces its plugins instead of piling them up on a
        # long-lived cluster (every registered plugin runs again on each new worker).
        if self.options.ship == "upload":
            for path, _ in task.files:
                self._register(UploadFile(path, load=False),
                               f"nacgen-upload-{Path(path).name}")
        self._register(CampaignPlugin(task), f"nacgen-task-{sha256_text(repr(task))[:12]}")
        self.timing["load_s"] = time.perf_counter() - t0

    def run(self, task: TaskSpec, chunks: Sequence[ChunkSpec]) -> Iterator[ChunkResult]:
        """Submit every chunk; yield the results as they complete (closing cancels the rest)."""
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        futures = [self.client.submit(evaluate_chunk, task, chunk, key=f"nacgen-mc-{tag}-"
                                      f"{chunk.index}", retries=self.options.retries,
                                      pure=False) for chunk in chunks]
        try:
            for future in as_completed(futures, loop=self.client.loop):
                try:
                    yield future.result()
                except CampaignError:
                    raise
                except Exception as exc:  # noqa: BLE001 - KilledWorker, a task's error
                    raise CampaignError(f"a chunk failed: {one_line(exc)} (the chunks done "
                                        "are kept: --resume goes on)") from None
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        """Close the client, and the cluster if this executor started it."""
        t0 = time.perf_counter()
        client = getattr(self, "client", None)
        if client is not None:
            if self.cluster is None:  # a cluster we only visit: leave no plugins behind
                for name in reversed(self.plugins):
                    with contextlib.suppress(Exception):
                        client.unregister_worker_plugin(name)
            with contextlib.suppress(Exception):
                client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()
        self.timing["close_s"] = time.perf_counter() - t0


@contextlib.contextmanager
def open_executor(options: ClusterOptions, stream: TextIO | None = None
                  ) -> Iterator[InlineExecutor | DaskExecutor]:
    """The executor of ``options``, closed (with its cluster, if started) on exit."""
    stream = stream or sys.stderr
    if options.inline:
        yield InlineExecutor()
        return
    executor = DaskExecutor(options, stream)
    try:
        yield executor
    finally:
        executor.close()
