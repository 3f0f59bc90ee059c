"""Worker-side set-up, importable on every worker: the campaign's ``WorkerPlugin``.

Registered by the client; Dask runs its ``setup`` on every current worker and on
every worker that joins later (one restarted after a crash included), after the
``UploadFile`` plugins registered before it.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from nacgen.montecarlo.spec import TaskSpec
from nacgen.montecarlo.task import get_task, set_worker_dir

#: Thread pools of the numerical libraries: 1 (one single-threaded process per core).
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "NUMEXPR_NUM_THREADS": "1", "VECLIB_MAXIMUM_THREADS": "1"}


def limit_threads() -> None:
    """Thread pools to 1: the environment (for children) and threadpoolctl where installed.

    A worker's environment is best set before it starts (the local cluster's
    nannies pass :data:`THREAD_ENV`); this covers workers of other clusters.
    """
    os.environ.update(THREAD_ENV)
    with contextlib.suppress(ImportError):
        import threadpoolctl

        threadpoolctl.threadpool_limits(1)


class CampaignPlugin(WorkerPlugin):
    """Per worker: thread pools to 1, uploads located, the task built once, before any chunk.

    Building in ``setup`` (off the event loop) times the design load and the
    ``dlopen`` apart from the runs, and a task that cannot be built fails the
    registration with its one-line error instead of failing every chunk.
    """

    def __init__(self, task: TaskSpec):
        self.task = task

    async def setup(self, worker: Any) -> None:
        """Run on each worker when registered and when a worker (re)starts."""
        limit_threads()
        set_worker_dir(worker.local_directory)
        await asyncio.get_running_loop().run_in_executor(None, get_task, self.task)
