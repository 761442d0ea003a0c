"""Where evaluations run: a local process pool, or a Dask distributed cluster.

Both take a batch of :class:`~locomotor.optimize.evaluation.Task` and yield their
:class:`~locomotor.optimize.evaluation.Outcome` as each one ends, in whatever order; the
engine stores each as it comes, so the order never reaches the results. A worker process
that dies is replaced: the evaluations the pool held run again, one by one, and one that
kills its worker a second time is recorded as failed.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Protocol

from locomotor.optimize.evaluation import Outcome, Task, run_task

_DIED = "its worker process died (killed, or out of memory), twice"


class Backend(Protocol):
    """Runs evaluations and yields their outcomes as they end."""

    workers: int

    def run(self, tasks: Sequence[Task]) -> Iterator[Outcome]:
        """Every task's outcome, in the order they end."""

    def close(self) -> None:
        """Stop the workers."""


def default_workers() -> int:
    """All the cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)


class LocalBackend:
    """A pool of ``workers`` local processes (started fresh, not forked)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers = {workers!r}: expected an integer >= 1")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            # "spawn": a fresh interpreter per worker, so no lock or thread of the
            # coordinator is copied into it mid-use.
            context = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(self.workers, mp_context=context)
        return self._pool

    def run(self, tasks: Sequence[Task]) -> Iterator[Outcome]:
        """Every task's outcome as it ends; a dead worker's tasks are run again once."""
        pending = self._submit(tasks)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            pool_broken = False
            for future in done:
                if isinstance(future.exception(), BrokenProcessPool):
                    pool_broken = True
                    continue
                pending.pop(future)
                yield future.result()
            if not pool_broken:
                continue
            # A dead worker breaks the whole pool: every task still in it is lost with it.
            # They run again one by one, each in a fresh process, so that a task that kills
            # its worker again is the one recorded as failed, and no other.
            lost = list(pending.values())
            self._restart()
            pending = {}
            for task in lost:
                yield self._alone(task)

    def _alone(self, task: Task) -> Outcome:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(1, mp_context=context) as alone:
            try:
                return alone.submit(run_task, task).result()
            except BrokenProcessPool:
                return Outcome(task.key, "failed", _DIED, None, 0.0, "lost")

    def _submit(self, tasks: Sequence[Task]) -> dict[Future[Outcome], Task]:
        return {self._executor().submit(run_task, task): task for task in tasks}

    def _restart(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        """Stop the worker processes."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskBackend:
    """Evaluations on a Dask distributed cluster (``tcp://HOST:PORT``, or a local one).

    Args:
        scheduler: The scheduler's address; None starts a :class:`LocalCluster` of
            ``workers`` processes with one thread each.
        workers: Workers of the local cluster (ignored with a scheduler).
    """

    def __init__(self, scheduler: str | None = None, workers: int = 2) -> None:
        from distributed import Client, LocalCluster

        self._cluster = None
        if scheduler is None:
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=True, dashboard_address=None)
            self._client = Client(self._cluster)
        else:
            self._client = Client(scheduler)
        self.workers = len(self._client.scheduler_info().get("workers", {})) or workers

    def run(self, tasks: Sequence[Task]) -> Iterator[Outcome]:
        """Every task's outcome as it ends; a task whose worker died is recorded failed."""
        from distributed import as_completed

        futures = {self._client.submit(run_task, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            task = futures[future]
            try:
                yield future.result()
            except Exception as error:  # KilledWorker and the like: the study goes on
                yield Outcome(task.key, "failed", f"{type(error).__name__}: {error}", None,
                              0.0, "lost")

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this backend started one."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
