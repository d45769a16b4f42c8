"""
Studies on Dask distributed: the batches of a study as tasks of a cluster (optional extra).

Dask is not a dependency of the packages or the nodes: ``pip install -c constraints.txt -r
requirements/dask.txt`` adds it; without it ``--scheduler``/``--workers`` say so in one line.
Each batch (:func:`~quad_control.study.evaluation.fly_chunk`, a list of cases) is one task;
results are gathered in submission order, so the costs, the optimiser's path and the result
are those of the single-process run with the same seed (on workers with the same numpy
build and CPU features as the client: numpy's SIMD loops may round transcendentals
differently elsewhere, docs/BATCHED.md). A worker that dies loses its running task, which
the scheduler reruns on another worker (``retries``); the cases are data, so a rerun gives
the same numbers. Only the batch in flight on that worker is lost.
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

#: Times a task is rerun after its worker died (or it raised) before the study fails.
RETRIES = 3


class DaskUnavailable(RuntimeError):
    """Dask distributed is not installed; the message says how to add it."""


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise DaskUnavailable('dask distributed is not installed: pip install -c '
                              'constraints.txt -r requirements/dask.txt') from None
    return distributed


class DaskChunkRunner:
    """``runner(chunks, record)``: fly the chunks as tasks on a Dask cluster, in order."""

    def __init__(self, scheduler: Optional[str] = None, workers: Optional[int] = None,
                 threads_per_worker: int = 1) -> None:
        distributed = _distributed()
        self.cluster = None
        if scheduler is None:
            self.cluster = distributed.LocalCluster(
                n_workers=workers or 2, threads_per_worker=threads_per_worker,
                processes=True, dashboard_address=None)
            self.client = distributed.Client(self.cluster)
        else:
            self.client = distributed.Client(scheduler)

    def __call__(self, chunks: Sequence[Sequence[Any]], record: Sequence[str]
                 ) -> list[list[dict[str, Any]]]:
        """Submit one task per chunk; return their results in the chunks' order."""
        from quad_control.study.evaluation import fly_chunk
        futures = [self.client.submit(fly_chunk, list(chunk), tuple(record), pure=False,
                                      retries=RETRIES) for chunk in chunks]
        return self.client.gather(futures)

    def close(self) -> None:
        """Close the client (and the local cluster this runner started)."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def chunk_runner(scheduler: Optional[str], workers: Optional[int]
                 ) -> Optional[Callable[..., Any]]:
    """Return a Dask runner for ``--scheduler``/``--workers``, or None for in-process."""
    if scheduler is None and workers is None:
        return None
    return DaskChunkRunner(scheduler, workers)
