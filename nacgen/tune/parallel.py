"""Where candidates are evaluated: in this process, or on a Dask cluster.

A local cluster is one single-threaded worker process per requested worker (the numeric
libraries' thread pools set to 1, as for ``nacgen montecarlo``); ``scheduler`` uses the
workers of a running cluster. A worker loads each candidate's library itself, by its
content-addressed path, through the importable :func:`nacgen.tune.evaluate.evaluate`
(ctypes handles do not pickle). Results come back in the order the candidates were given.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence

from nacgen.errors import NacgenError
from nacgen.tune.evaluate import Candidate, evaluate
from nacgen.tune.objective import Evaluation

#: Thread pools of the numerical libraries in each worker process.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "NUMEXPR_NUM_THREADS": "1", "VECLIB_MAXIMUM_THREADS": "1"}

Evaluator = Callable[[Sequence[Candidate]], list[Evaluation]]


def inline(candidates: Sequence[Candidate]) -> list[Evaluation]:
    """Evaluate one after another in this process."""
    return [evaluate(c) for c in candidates]


@contextlib.contextmanager
def evaluator(workers: int = 1, scheduler: str | None = None) -> Iterator[Evaluator]:
    """An evaluator of candidate lists: inline for one local worker, else Dask.

    Raises
    ------
    NacgenError
        ``workers`` below 1, or the scheduler cannot be reached.
    """
    if workers < 1:
        raise NacgenError(f"--workers must be >= 1, got {workers}")
    if scheduler is None and workers == 1:
        yield inline
        return
    from distributed import Client, LocalCluster

    env = {**THREAD_ENV, **({"NACGEN_BUILD_DIR": os.environ["NACGEN_BUILD_DIR"]}
                            if "NACGEN_BUILD_DIR" in os.environ else {})}
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=":0", env=env, silence_logs=40))
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as exc:
                raise NacgenError(f"--scheduler {scheduler}: cannot connect ({exc})") from None

        def run(candidates: Sequence[Candidate]) -> list[Evaluation]:
            futures = client.map(evaluate, list(candidates), pure=False)
            return client.gather(futures)
        yield run
