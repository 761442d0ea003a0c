"""What a study leaves in its folder: the Pareto front, its figures and runnable configs.

- ``pareto.csv``: the feasible individuals no other feasible one dominates, over every
  generation, with their variables, objectives (as measured, seeds averaged) and
  constraint metrics.
- ``pareto.png``: every feasible individual in objective space, coloured by generation,
  the front ringed (the first two objectives; a single objective is drawn against the
  generation).
- ``convergence.png``: the hypervolume of the front found up to each generation (pymoo's
  indicator, the objectives normalised by their range over the whole study), or the best
  objective per generation for a single objective.
- ``best/*.json``: the config and first evaluation seed of each front member and of the
  best individual per objective, which ``locomotor run ID --config FILE`` runs as they are.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from locomotor.optimize.binding import BoundStudy
from locomotor.optimize.engine import metric_value, score
from locomotor.optimize.store import Evaluation, Store


@dataclass(frozen=True)
class Individuals:
    """Every individual of a study, its seeds' evaluations combined.

    Attributes:
        generation: Generation of each ``(n,)``.
        individual: Index in its generation ``(n,)``.
        variables: Variable values ``(n, n_var)``.
        objectives: Objectives as measured (not negated) ``(n, n_obj)``, seeds averaged.
        minimised: Objectives as minimised ``(n, n_obj)``.
        feasible: Whether measured and meeting every constraint ``(n,)``.
    """

    generation: np.ndarray
    individual: np.ndarray
    variables: np.ndarray
    objectives: np.ndarray
    minimised: np.ndarray
    feasible: np.ndarray

    def front(self) -> np.ndarray:
        """Indices of the feasible individuals no feasible one dominates."""
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        feasible = np.flatnonzero(self.feasible)
        if feasible.size == 0:
            return feasible
        first = NonDominatedSorting().do(self.minimised[feasible],
                                         only_non_dominated_front=True)
        return feasible[np.sort(first)]


def individuals(bound: BoundStudy, store: Store) -> Individuals:
    """The individuals of the stored evaluations (only those with every seed stored)."""
    seeds = bound.study.evaluation_seeds
    grouped: dict[tuple[int, int], list[Evaluation]] = defaultdict(list)
    for evaluation in store.evaluations():
        grouped[(evaluation.generation, evaluation.individual)].append(evaluation)
    rows = [(key, group) for key, group in sorted(grouped.items()) if len(group) == len(seeds)]
    n_obj = len(bound.study.objectives)
    minimised = np.empty((len(rows), n_obj))
    feasible = np.empty(len(rows), dtype=bool)
    for row, (_, group) in enumerate(rows):
        objectives, violations = score(bound, group)
        minimised[row], feasible[row] = objectives, bool((violations <= 0).all())
    signs = np.array([-1.0 if o.direction == "max" else 1.0 for o in bound.study.objectives])
    return Individuals(
        generation=np.array([key[0] for key, _ in rows], dtype=int),
        individual=np.array([key[1] for key, _ in rows], dtype=int),
        variables=np.array([group[0].variables for _, group in rows], dtype=float).reshape(
            len(rows), len(bound.study.variables)),
        objectives=minimised * signs, minimised=minimised, feasible=feasible)


def hypervolume_per_generation(found: Individuals) -> np.ndarray:
    """Hypervolume of the feasible front found up to each generation (normalised).

    The objectives are scaled to [0, 1] by their range over every feasible individual of
    the study and the reference point is 1.1 in each, so that the curve of one study is
    comparable between its generations; NaN before any feasible individual.
    """
    from pymoo.indicators.hv import HV

    generations = int(found.generation.max()) + 1 if found.generation.size else 0
    volumes = np.full(generations, np.nan)
    points = found.minimised[found.feasible]
    if points.size == 0:
        return volumes
    low, high = points.min(axis=0), points.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    indicator = HV(ref_point=np.full(points.shape[1], 1.1))
    for generation in range(generations):
        upto = found.feasible & (found.generation <= generation)
        if upto.any():
            volumes[generation] = float(indicator((found.minimised[upto] - low) / span))
    return volumes


def write_outputs(bound: BoundStudy, folder: Path, store_url: str | None = None
                  ) -> dict[str, object]:
    """Write ``pareto.csv``, ``pareto.png``, ``convergence.png`` and ``best/``; a summary."""
    store = Store.open(folder, bound.study, store_url, create=False)
    try:
        found = individuals(bound, store)
        constraint_values = _constraint_metrics(bound, store, found)
    finally:
        store.close()
    front = found.front()
    _write_csv(bound, found, front, constraint_values, folder / "pareto.csv")
    volumes = hypervolume_per_generation(found)
    _plot_front(bound, found, front, folder / "pareto.png")
    _plot_convergence(bound, found, volumes, folder / "convergence.png")
    best = _write_best(bound, found, front, folder / "best")
    return {"individuals": int(found.generation.size), "feasible": int(found.feasible.sum()),
            "front": int(front.size), "best": best,
            "hypervolume": [None if np.isnan(v) else float(v) for v in volumes]}


def _constraint_metrics(bound: BoundStudy, store: Store, found: Individuals) -> np.ndarray:
    values = np.full((found.generation.size, len(bound.study.constraints)), np.nan)
    stored = {evaluation.key: evaluation for evaluation in store.evaluations()}
    for row, (generation, individual) in enumerate(zip(found.generation, found.individual,
                                                       strict=True)):
        for column, constraint in enumerate(bound.study.constraints):
            measured = [metric_value(stored[(int(generation), int(individual), seed)].metrics,
                                     constraint.metric)
                        for seed in bound.study.evaluation_seeds]
            if all(value is not None for value in measured):
                values[row, column] = float(np.mean(measured))
    return values


def _write_csv(bound: BoundStudy, found: Individuals, front: np.ndarray,
               constraint_values: np.ndarray, path: Path) -> None:
    study = bound.study
    header = (["generation", "individual"] + [v.key for v in study.variables]
              + [o.metric for o in study.objectives] + [c.metric for c in study.constraints])
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(header)
        for row in front:
            values = [_variable_text(v, x) for v, x in zip(study.variables,
                                                            found.variables[row], strict=True)]
            writer.writerow([int(found.generation[row]), int(found.individual[row]), *values,
                             *(repr(float(v)) for v in found.objectives[row]),
                             *(repr(float(v)) for v in constraint_values[row])])


def _variable_text(variable, value: float) -> str:
    return variable.override(value).partition("=")[2]


def _write_best(bound: BoundStudy, found: Individuals, front: np.ndarray,
                folder: Path) -> dict[str, str]:
    from locomotor.experiments.config import to_jsonable

    folder.mkdir(exist_ok=True)
    chosen: dict[str, int] = {}
    for row in front:
        chosen[f"pareto-g{found.generation[row]:03d}-i{found.individual[row]:03d}"] = int(row)
    for column, objective in enumerate(bound.study.objectives):
        if front.size:
            best = front[int(np.argmin(found.minimised[front, column]))]
            chosen[f"best-{objective.direction}-{objective.metric.replace('.', '-')}"] = int(best)
    seed = bound.study.evaluation_seeds[0]
    written = {}
    for name, row in chosen.items():
        config = bound.config_of(found.variables[row])
        path = folder / f"{name}.json"
        path.write_text(json.dumps({"config": to_jsonable(config), "seed": seed}, indent=2)
                        + "\n")
        written[name] = str(path)
    return written


def _plot_front(bound: BoundStudy, found: Individuals, front: np.ndarray, path: Path) -> None:
    from matplotlib.figure import Figure

    study = bound.study
    figure = Figure(figsize=(6.0, 4.5))
    ax = figure.add_subplot()
    feasible = found.feasible
    if len(study.objectives) == 1:
        x, y = found.generation[feasible] + 1, found.objectives[feasible, 0]
        ax.set_xlabel("generation")
        ax.set_ylabel(f"{study.objectives[0].metric} ({study.objectives[0].direction})")
        ring = (found.generation[front] + 1, found.objectives[front, 0])
    else:
        x, y = found.objectives[feasible, 0], found.objectives[feasible, 1]
        ax.set_xlabel(f"{study.objectives[0].metric} ({study.objectives[0].direction})")
        ax.set_ylabel(f"{study.objectives[1].metric} ({study.objectives[1].direction})")
        ring = (found.objectives[front, 0], found.objectives[front, 1])
    # Generations counted from 1, as on the convergence plot and the progress bar.
    points = ax.scatter(x, y, c=found.generation[feasible] + 1, cmap="viridis", s=14)
    ax.scatter(*ring, facecolors="none", edgecolors="crimson", s=60, label="Pareto front")
    if feasible.any():
        figure.colorbar(points, ax=ax, label="generation")
        ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{study.name}: {int(feasible.sum())} feasible of {found.generation.size}")
    figure.savefig(path, dpi=120, bbox_inches="tight")


def _plot_convergence(bound: BoundStudy, found: Individuals, volumes: np.ndarray,
                      path: Path) -> None:
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    figure = Figure(figsize=(6.0, 3.5))
    ax = figure.add_subplot()
    generations = np.arange(volumes.size) + 1
    if len(bound.study.objectives) == 1:
        objective = bound.study.objectives[0]
        best = [np.nan if not (found.feasible & (found.generation <= g)).any() else
                float(found.minimised[found.feasible & (found.generation <= g), 0].min())
                for g in range(volumes.size)]
        shown = -np.array(best) if objective.direction == "max" else np.array(best)
        ax.plot(generations, shown, marker="o")
        ax.set_ylabel(f"best {objective.metric}")
    else:
        ax.plot(generations, volumes, marker="o")
        ax.set_ylabel("hypervolume (normalised)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.grid(alpha=0.3)
    figure.savefig(path, dpi=120, bbox_inches="tight")
