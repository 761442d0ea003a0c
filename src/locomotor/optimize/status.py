"""``locomotor optimize --status FOLDER``: where a study stands, read from its store."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from locomotor.optimize.engine import STUDY_FILE, metric_value
from locomotor.optimize.store import Store
from locomotor.optimize.study import StudyError, study_from_jsonable


def study_status(folder: Path, store_url: str | None = None) -> str:
    """A few lines: the study, evaluations done of all, by status, and the best so far.

    The SQLite store is in WAL mode, so this reads it while the study runs.

    Args:
        folder: The study's folder (its ``study.json`` names the study).
        store_url: The database URL, for a study whose store is not its SQLite file.

    Raises:
        StudyError: The folder holds no study, or its store cannot be read.
    """
    try:
        recorded = json.loads((folder / STUDY_FILE).read_text())
        study = study_from_jsonable(recorded["study"])
    except OSError:
        raise StudyError(f"--status {folder}: holds no study ({STUDY_FILE})") from None
    except (ValueError, KeyError, TypeError) as error:
        raise StudyError(f"--status {folder}: {STUDY_FILE} is not a study's ({error})") from None
    store = Store.open(folder, study, store_url, create=False)
    try:
        evaluations = list(store.evaluations())
        final = store.meta("final")
    finally:
        store.close()
    settings = study.algorithm
    per_generation = settings.pop_size * len(study.evaluation_seeds)
    statuses = Counter(evaluation.status for evaluation in evaluations)
    generations = Counter(evaluation.generation for evaluation in evaluations)
    complete = sum(1 for count in generations.values() if count >= per_generation)
    counts = ", ".join(f"{n} {status}" for status, n in sorted(statuses.items()))
    lines = [
        f"study {study.name}: {study.experiment}, {settings.name} {settings.pop_size} x "
        f"{settings.generations}, seed {study.seed}, store {recorded.get('store')}",
        f"evaluations: {len(evaluations)} of {settings.generations * per_generation} "
        f"({counts or 'none yet'})",
        f"generations complete: {complete} of {settings.generations}"
        + ("; finished" if final is not None else ""),
    ]
    for objective in study.objectives:
        values = [metric_value(e.metrics, objective.metric) for e in evaluations
                  if e.status == "ok"]
        values = [v for v in values if v is not None]
        pick = max if objective.direction == "max" else min
        best = f"{pick(values):.6g}" if values else "-"
        lines.append(f"best {objective.metric} ({objective.direction}, one evaluation): {best}")
    return "\n".join(lines)
