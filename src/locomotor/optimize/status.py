"""``locomotor optimize --status FOLDER``: where a study stands, read from its store alone."""

from __future__ import annotations

import json
import sqlite3
from collections import Counter
from pathlib import Path

from locomotor.optimize.engine import metric_value
from locomotor.optimize.store import STORE_NAME
from locomotor.optimize.study import StudyError


def study_status(folder: Path) -> str:
    """A few lines: the study, evaluations done of all, by status, and the best so far.

    It reads the store without locking it (WAL), so it may run while the study does.

    Raises:
        StudyError: The folder holds no readable study store.
    """
    path = folder / STORE_NAME
    if not path.exists():
        raise StudyError(f"--status {folder}: holds no study store ({STORE_NAME})")
    try:
        connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        study = json.loads(connection.execute(
            "SELECT value FROM study WHERE key = 'study'").fetchone()[0])
        rows = connection.execute(
            "SELECT generation, status, metrics FROM evaluations").fetchall()
        final = connection.execute("SELECT value FROM study WHERE key = 'final'").fetchone()
        connection.close()
    except (sqlite3.Error, TypeError, ValueError) as error:
        raise StudyError(f"--status {folder}: {STORE_NAME} is not a study store "
                         f"({error})") from None
    settings = study["algorithm"]
    per_generation = settings["pop_size"] * len(study["evaluation_seeds"])
    total = settings["generations"] * per_generation
    statuses = Counter(status for _, status, _ in rows)
    generations = Counter(generation for generation, _, _ in rows)
    complete = sum(1 for count in generations.values() if count >= per_generation)
    lines = [
        f"study {study['name']}: {study['experiment']}, {settings['name']} "
        f"{settings['pop_size']} x {settings['generations']}, seed {study['seed']}",
        f"evaluations: {len(rows)} of {total} ({', '.join(f'{n} {s}' for s, n in sorted(statuses.items()))})",  # noqa: E501
        f"generations complete: {complete} of {settings['generations']}"
        + ("; finished" if final is not None else ""),
    ]
    for objective in study["objectives"]:
        values = [metric_value(json.loads(m), objective["metric"]) for _, status, m in rows
                  if status == "ok" and m is not None]
        values = [v for v in values if v is not None]
        pick = max if objective["direction"] == "max" else min
        best = f"{pick(values):.6g}" if values else "-"
        lines.append(f"best {objective['metric']} ({objective['direction']}, one evaluation): "
                     f"{best}")
    return "\n".join(lines)
