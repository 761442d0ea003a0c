"""Evaluations per second of the optimisation engine with 1 and 2 workers, local and Dask.

The evaluations are the fly CPG walker's ``evaluate`` on 2 s walks (``hexapod-cpg-v1``,
``duration=2``), each at another ThC amplitude, as a study's would be. Each backend first
runs one warm-up batch (its workers start, import and load the compiled kernels), then
the timed batch; every outcome is stored in a study store as the engine stores it.

The ceiling: what two busy processes get on this machine. A plain CPU loop (no memory
traffic to speak of) is timed alone and in two processes at once; two busy processes
rarely get twice one's work on a shared machine, and that ratio bounds the efficiency any
pool can reach here.

Overhead per evaluation = (wall time x workers - the evaluations' own wall time) /
evaluations, against the mean evaluation: what dispatching, collecting and storing cost.

Usage: python benchmarks/optimize_scaling.py [--evaluations 48] [--duration 2]
Prints one JSON object: a row per backend with ``workers``, ``backend``, ``evals_per_s``,
``efficiency`` (against 2 x the one-worker rate), ``overhead_fraction``, and the ceiling.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import platform
import tempfile
import time
from pathlib import Path

from locomotor.experiments.registry import specs
from locomotor.optimize.backends import DaskBackend, LocalBackend
from locomotor.optimize.evaluation import Task
from locomotor.optimize.store import Evaluation, Store
from locomotor.optimize.study import AlgorithmSettings, Objective, Study, Variable

EXPERIMENT = "hexapod-cpg-v1"


def _spin(seconds: float) -> int:
    """Count loop iterations for ``seconds`` of wall time (pure CPU)."""
    end, count = time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        count += 1
    return count


def cpu_ceiling(seconds: float = 3.0) -> float:
    """Two processes' loop count over twice one process's: the efficiency ceiling."""
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        one = pool.apply(_spin, (seconds,))
    with context.Pool(2) as pool:
        two = sum(pool.map(_spin, [seconds, seconds]))
    return two / (2 * one)


def tasks(n: int, duration: float, offset: int) -> list[Task]:
    """``n`` evaluations of 2 s walks at ThC amplitudes spread over 6 to 16 degrees."""
    spec = specs()[EXPERIMENT]
    return [Task(spec, (f"duration={duration!r}", "warmup_s=0.5",
                        f"thc_amplitude_deg={6.0 + 10.0 * i / max(1, n - 1)!r}"),
                 0, (offset, i, 0)) for i in range(n)]


def measure(backend, n: int, duration: float, folder: Path) -> dict[str, float]:
    """Warm the backend up with one batch, then time ``n`` evaluations stored as they end."""
    study = Study(EXPERIMENT, (Variable("thc_amplitude_deg", 6.0, 16.0),),
                  (Objective("speed_m_per_s", "max"),), AlgorithmSettings(pop_size=n))
    store = Store.open(folder, study)
    try:
        list(backend.run(tasks(backend.workers, duration, 0)))  # warm-up: not timed
        start = time.perf_counter()
        evaluation_s = store_s = 0.0
        failed = 0
        memory: dict[str, list[float]] = {}
        for outcome in backend.run(tasks(n, duration, 1)):
            failed += outcome.status == "failed"
            if outcome.max_rss_mb is not None:
                memory.setdefault(outcome.worker, []).append(outcome.max_rss_mb)
            evaluation_s += outcome.wall_s
            before = time.perf_counter()
            g, i, s = outcome.key
            store.add(Evaluation(g, i, s, (0.0,), outcome.status, outcome.reason,
                                 outcome.metrics, outcome.wall_s, outcome.worker))
            store_s += time.perf_counter() - before
        wall = time.perf_counter() - start
    finally:
        store.close()
        backend.close()
    overhead = (wall * backend.workers - evaluation_s) / n
    return {"evals_per_s": n / wall, "wall_s": wall, "mean_evaluation_s": evaluation_s / n,
            "overhead_per_evaluation_s": overhead,
            "overhead_fraction": overhead / (evaluation_s / n),
            "store_per_evaluation_s": store_s / n, "failed": failed,
            # Each worker's peak memory after its first and its last timed evaluation.
            "worker_peak_rss_mb": {worker: [round(v[0], 1), round(v[-1], 1)]
                                   for worker, v in memory.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=48)
    parser.add_argument("--duration", type=float, default=2.0)
    args = parser.parse_args()
    ceiling = cpu_ceiling()
    rows = []
    with tempfile.TemporaryDirectory(prefix="optimize-scaling-") as work:
        for name, workers, make in (
                ("local", 1, lambda: LocalBackend(1)),
                ("local", 2, lambda: LocalBackend(2)),
                ("dask", 2, lambda: DaskBackend(None, 2))):
            folder = Path(work) / f"{name}-{workers}"
            rows.append({"backend": name, "workers": workers,
                         **measure(make(), args.evaluations, args.duration, folder)})
    one = rows[0]["evals_per_s"]
    for row in rows:
        row["efficiency"] = row["evals_per_s"] / (row["workers"] * one)
    print(json.dumps({
        "experiment": EXPERIMENT, "evaluation_duration_s": args.duration,
        "evaluations": args.evaluations, "machine": platform.node(),
        "cpu_ceiling_two_processes": ceiling,
        "goals": {"local_efficiency": 0.9, "dask_efficiency": 0.85,
                  "overhead_fraction": 0.02},
        "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
