"""Where candidates are evaluated: in this process, or on a Dask cluster.

A local cluster is one single-threaded worker process per requested worker (at most one
per usable core; the numeric libraries' thread pools set to 1; TLS with temporary
credentials, as for ``nacgen montecarlo``: :mod:`nacgen.montecarlo.connect`);
``scheduler`` uses the workers of a running cluster. A worker loads each candidate's
library itself, by its content-addressed path, through the importable
:func:`nacgen.tune.evaluate.evaluate` (ctypes handles do not pickle). Results come back
in the order the candidates were given.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence

from nacgen.errors import NacgenError
from nacgen.tune.evaluate import Candidate, evaluate
from nacgen.tune.objective import Evaluation

Evaluator = Callable[[Sequence[Candidate]], list[Evaluation]]


def inline(candidates: Sequence[Candidate]) -> list[Evaluation]:
    """Evaluate one after another in this process."""
    return [evaluate(c) for c in candidates]


def check(workers: int = 1, scheduler: str | None = None, tls=None) -> None:
    """The options of :func:`evaluator`, before any work: workers 1..the usable cores
    (any number with a scheduler), a scheduler address nacgen can use.

    Raises
    ------
    NacgenError
        One line naming the option.
    """
    from nacgen.montecarlo.connect import check_workers, scheduler_address

    if scheduler is not None:
        scheduler_address(scheduler, tls)
    elif tls is not None:
        raise NacgenError("--tls-ca-file, --tls-cert and --tls-key are for a tls:// --scheduler")
    check_workers(workers, scheduler)


@contextlib.contextmanager
def evaluator(workers: int = 1, scheduler: str | None = None, tls=None
              ) -> Iterator[Evaluator]:
    """An evaluator of candidate lists: inline for one local worker, else Dask (a private
    TLS cluster, or the scheduler at ``scheduler`` with the certificates ``tls``).

    Raises
    ------
    NacgenError
        Bad options (:func:`check`), or the scheduler cannot be reached.
    """
    check(workers, scheduler, tls)
    if scheduler is None and workers == 1:
        yield inline
        return
    from nacgen.montecarlo.connect import connect, local_cluster
    from nacgen.montecarlo.worker import THREAD_ENV

    env = {**THREAD_ENV, **({"NACGEN_BUILD_DIR": os.environ["NACGEN_BUILD_DIR"]}
                            if "NACGEN_BUILD_DIR" in os.environ else {})}
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster, client = local_cluster(workers, env, silence_logs=40)
            stack.callback(cluster.close)
        else:
            client = connect(scheduler, tls)
        stack.callback(client.close)

        def run(candidates: Sequence[Candidate]) -> list[Evaluation]:
            futures = client.map(evaluate, list(candidates), pure=False)
            return client.gather(futures)
        yield run
