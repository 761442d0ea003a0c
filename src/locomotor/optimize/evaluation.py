"""One evaluation, as a worker runs it: an experiment's pure ``evaluate`` at one config.

A task carries the experiment's registration record, so that a worker in a fresh process
(a process pool's, or a Dask cluster's on another machine) can load the experiment without
the coordinator's registry; the experiment's module is imported once per worker process,
and its compiled kernels load from the disk cache. Nothing of one evaluation is kept for
the next, so a worker's memory stays that of one evaluation.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass
from typing import Any

from locomotor.experiments.spec import ExperimentSpec


@dataclass(frozen=True)
class Task:
    """What a worker evaluates.

    Attributes:
        spec: The experiment's registration record.
        overrides: The ``--set`` strings of the config (fixed values, then variables).
        seed: The evaluation seed.
        key: ``(generation, individual, seed)`` in the study.
    """

    spec: ExperimentSpec
    overrides: tuple[str, ...]
    seed: int
    key: tuple[int, int, int]


@dataclass(frozen=True)
class Outcome:
    """What a worker returns.

    Attributes:
        key: The task's key.
        status: ``ok``, ``unstable`` (measured until the instability) or ``failed``.
        reason: Why it failed or went unstable; None when ok.
        metrics: The metrics as ``metrics.json`` holds them; None when it failed.
        wall_s: Wall time of the evaluation.
        worker: Host and process id of the worker.
        max_rss_mb: The worker's peak resident memory after the evaluation, MiB; None
            where the system does not say.
    """

    key: tuple[int, int, int]
    status: str
    reason: str | None
    metrics: dict[str, Any] | None
    wall_s: float
    worker: str
    max_rss_mb: float | None = None


def worker_name() -> str:
    """This process's host and process id, e.g. ``node3:4711``."""
    return f"{socket.gethostname()}:{os.getpid()}"


def peak_memory_mb() -> float | None:
    """This process's peak resident memory, MiB (None where ``resource`` is missing)."""
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    return kib / 1024.0


def run_task(task: Task) -> Outcome:
    """Evaluate one task; any error becomes a ``failed`` outcome, never an exception."""
    start = time.perf_counter()
    try:
        metrics = evaluate_overrides(task.spec, task.overrides, task.seed)
    except Exception as error:  # the study goes on: the evaluation is recorded as failed
        reason = f"{type(error).__name__}: {' '.join(str(error).split())}"
        if os.environ.get("LOCOMOTOR_DEBUG"):
            reason += "\n" + traceback.format_exc()
        return Outcome(task.key, "failed", reason, None, time.perf_counter() - start,
                       worker_name(), peak_memory_mb())
    unstable = metrics.get("unstable")
    status, reason = ("unstable", str(unstable)) if unstable else ("ok", None)
    return Outcome(task.key, status, reason, metrics, time.perf_counter() - start,
                   worker_name(), peak_memory_mb())


def evaluate_overrides(spec: ExperimentSpec, overrides: tuple[str, ...], seed: int
                       ) -> dict[str, Any]:
    """The metrics of ``spec``'s experiment at its default config with ``overrides``."""
    from locomotor.experiments.config import apply_overrides
    from locomotor.experiments.registry import get, register, specs

    if spec.id not in specs():  # a fresh worker process of a study of an added experiment
        register(spec)
    experiment = get(spec.id)
    if experiment.evaluate is None:
        raise ValueError(f"experiment {spec.id!r} registers no evaluate")
    config = apply_overrides(experiment.default_config, overrides, spec.id)
    metrics = experiment.evaluate(config, seed).metrics
    return metrics.as_dict() if hasattr(metrics, "as_dict") else dict(metrics)
