"""Run a study: ask the algorithm, evaluate what is not stored yet, store, tell, repeat.

The algorithm is replayed from its seed every time the study starts; each generation's
evaluations are read from the store where they are there and run otherwise, so a study
stopped at any moment (Ctrl-C, SIGKILL, a lost machine) and started again with the same
command loses nothing that finished, runs nothing twice, and ends where an uninterrupted
run ends, bit for bit: the algorithm only ever sees the stored answers, and an
evaluation's metrics depend on its config and seed alone.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.optimize.algorithms import FAILED_OBJECTIVE, make_optimizer
from locomotor.optimize.backends import Backend
from locomotor.optimize.binding import BoundStudy
from locomotor.optimize.evaluation import Outcome, Task
from locomotor.optimize.store import Evaluation, Store
from locomotor.optimize.study import Study, StudyError


@dataclass(frozen=True)
class Progress:
    """Where a running study is, for a progress display.

    Attributes:
        generation: The generation being evaluated, from 0.
        generations: Generations in all.
        done: Evaluations done (stored), in all generations.
        total: Evaluations the study has in all.
        evals_per_s: Evaluations run (not read from the store) per wall second so far.
        best: The best value of each objective among feasible individuals so far.
    """

    generation: int
    generations: int
    done: int
    total: int
    evals_per_s: float
    best: tuple[float | None, ...]


@dataclass(frozen=True)
class StudyResult:
    """What a finished study gives.

    Attributes:
        variables: The final population's variables ``(pop, n_var)``.
        objectives: Their objectives as the algorithm minimised them ``(pop, n_obj)``.
        evaluated: Evaluations run in this call (not read from the store).
        reused: Evaluations read from the store.
        wall_s: Wall time of this call.
    """

    variables: np.ndarray
    objectives: np.ndarray
    evaluated: int
    reused: int
    wall_s: float


def metric_value(metrics: dict[str, Any] | None, key: str) -> float | None:
    """The number at a dotted metric key of a ``metrics.json`` object, or None."""
    node: Any = metrics
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    if isinstance(node, bool):
        return float(node)
    if isinstance(node, int | float) and math.isfinite(node):
        return float(node)
    return None


def score(bound: BoundStudy, evaluations: Sequence[Evaluation]
          ) -> tuple[np.ndarray, np.ndarray]:
    """One individual's minimised objectives and violations, its seeds averaged.

    The last violation says whether it was measured at all: 0 when every seed's
    evaluation is ok and has every objective and constraint metric, 1 otherwise (its
    objectives are then :data:`FAILED_OBJECTIVE`).
    """
    study = bound.study
    keys = [o.metric for o in study.objectives] + [c.metric for c in study.constraints]
    values = np.full((len(evaluations), len(keys)), np.nan)
    for row, evaluation in enumerate(evaluations):
        if evaluation.status != "ok":
            continue
        for column, key in enumerate(keys):
            value = metric_value(evaluation.metrics, key)
            values[row, column] = np.nan if value is None else value
    if np.isnan(values).any():
        return (np.full(len(study.objectives), FAILED_OBJECTIVE),
                np.ones(len(study.constraints) + 1))
    mean = values.mean(axis=0)
    n_obj = len(study.objectives)
    objectives = np.array([o.minimised(v) for o, v in zip(study.objectives, mean[:n_obj],
                                                          strict=True)])
    violations = [c.violation(v) for c, v in zip(study.constraints, mean[n_obj:], strict=True)]
    return objectives, np.array([*violations, 0.0])


def run_study(
    bound: BoundStudy,
    folder: Path,
    backend: Callable[[], Backend],
    on_progress: Callable[[Progress], None] | None = None,
    store_url: str | None = None,
) -> StudyResult:
    """Run (or resume) ``bound``, its store in ``folder`` or at ``store_url``.

    Args:
        bound: The checked study.
        folder: The study's folder (its SQLite store is made there if new, and
            ``study.json``, the study as it runs, is written there).
        backend: Makes the backend, called only if something is left to evaluate.
        on_progress: Called after every evaluation stored or read.
        store_url: A database URL for the store (``postgresql://...``); None for the
            SQLite file in ``folder``.

    Raises:
        StudyError: The folder holds another study's store, or its stored variables differ
            from what the algorithm asks (the code or the study changed since).
    """
    study = bound.study
    folder.mkdir(parents=True, exist_ok=True)
    store = Store.open(folder, study, store_url)
    write_study_file(folder, study, store_url)
    optimizer = make_optimizer(study, len(study.constraints) + 1)
    settings = study.algorithm
    total = settings.generations * settings.pop_size * len(study.evaluation_seeds)
    start, evaluated, reused = time.perf_counter(), 0, 0
    workers: Backend | None = None
    best: list[float | None] = [None] * len(study.objectives)
    try:
        generation = 0
        while (asked := optimizer.ask()) is not None:
            found, tasks = _stored_or_tasks(bound, store, generation, asked)
            reused += len(found)
            if tasks and workers is None:
                workers = backend()
            outcomes = workers.run(tasks) if tasks else iter(())
            for outcome in outcomes:
                evaluation = _evaluation(outcome, asked, study)
                store.add(evaluation)
                found[evaluation.key] = evaluation
                evaluated += 1
                if on_progress is not None:
                    rate = evaluated / max(time.perf_counter() - start, 1e-9)
                    on_progress(Progress(generation, settings.generations, store.count(), total,
                                         rate, tuple(best)))
            objectives, violations = _generation_scores(bound, found, generation, len(asked))
            _update_best(best, study, objectives, violations)
            optimizer.tell(objectives, violations)
            generation += 1
        variables, objectives = optimizer.population()
        result = StudyResult(variables, objectives, evaluated, reused,
                             time.perf_counter() - start)
        store.set_meta("final", json.dumps({"variables": variables.tolist(),
                                            "objectives": objectives.tolist()}))
    finally:
        if workers is not None:
            workers.close()
        store.close()
    return result


STUDY_FILE = "study.json"
"""The study as it runs, in its folder: what ``--status`` reads."""


def write_study_file(folder: Path, study: Study, store_url: str | None) -> None:
    """Write ``study.json``: the study, its fingerprint and where its store is."""
    from locomotor.optimize.store import STORE_NAME, describe_url

    text = json.dumps({"study": study.to_jsonable(), "fingerprint": study.fingerprint(),
                       "store": describe_url(store_url) if store_url else STORE_NAME},
                      indent=2)
    (folder / STUDY_FILE).write_text(text + "\n")


def _stored_or_tasks(bound: BoundStudy, store: Store, generation: int, asked: np.ndarray
                     ) -> tuple[dict[tuple[int, int, int], Evaluation], list[Task]]:
    found: dict[tuple[int, int, int], Evaluation] = {}
    tasks: list[Task] = []
    stored_now = store.generation(generation)
    for individual, row in enumerate(asked):
        values = tuple(float(v) for v in row)
        overrides = bound.overrides(values)
        for seed in bound.study.evaluation_seeds:
            stored = stored_now.get((generation, individual, seed))
            if stored is None:
                tasks.append(Task(bound.spec, overrides, seed, (generation, individual, seed)))
                continue
            if stored.variables != values:
                raise StudyError(
                    f"{store.where}: the stored evaluation of generation "
                    f"{generation}, individual {individual} has other variables than the "
                    "algorithm asks now (did the code or the study change?); start again "
                    "in another folder")
            found[stored.key] = stored
    return found, tasks


def _evaluation(outcome: Outcome, asked: np.ndarray, study: Study) -> Evaluation:
    generation, individual, seed = outcome.key
    # Stored as the JSON it is read back as, so a resumed study sees the same numbers.
    metrics = None if outcome.metrics is None else json.loads(json.dumps(outcome.metrics))
    objectives = {o.metric: metric_value(metrics, o.metric) for o in study.objectives}
    return Evaluation(generation, individual, seed,
                      tuple(float(v) for v in asked[individual]), outcome.status,
                      outcome.reason, metrics, outcome.wall_s, outcome.worker, objectives,
                      outcome.max_rss_mb)


def _generation_scores(bound: BoundStudy, found: dict[tuple[int, int, int], Evaluation],
                       generation: int, pop: int) -> tuple[np.ndarray, np.ndarray]:
    seeds = bound.study.evaluation_seeds
    scored = [score(bound, [found[(generation, i, s)] for s in seeds]) for i in range(pop)]
    return np.array([s[0] for s in scored]), np.array([s[1] for s in scored])


def _update_best(best: list[float | None], study: Study, objectives: np.ndarray,
                 violations: np.ndarray) -> None:
    feasible = (violations <= 0).all(axis=1)
    for column, objective in enumerate(study.objectives):
        if not feasible.any():
            continue
        value = float(objectives[feasible, column].min())
        shown = -value if objective.direction == "max" else value
        current = best[column]
        better = current is None or (shown > current if objective.direction == "max"
                                     else shown < current)
        if better:
            best[column] = shown
