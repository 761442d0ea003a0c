"""The study's store: one SQLite row per evaluation, committed as each one ends.

Only the coordinating process writes (workers return their results to it), so parallel
workers never wait on a lock; the file is in WAL mode so that ``locomotor optimize
--status`` can read it while the study runs. A study started again on the same folder
finds its evaluations here and does not run them again.

Sharing one store between machines (``--store postgresql://...``) is not built in: the
store is one class, and a server-backed one would keep the same four methods.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from locomotor.optimize.study import Study, StudyError

STORE_NAME = "study.sqlite"
"""The store's file name in a study's folder."""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS study (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    generation INTEGER NOT NULL,
    individual INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    variables TEXT NOT NULL,
    status TEXT NOT NULL,
    reason TEXT,
    metrics TEXT,
    wall_s REAL NOT NULL,
    worker TEXT NOT NULL,
    finished_at REAL NOT NULL,
    PRIMARY KEY (generation, individual, seed)
);
"""

STATUSES = ("ok", "unstable", "failed")
"""An evaluation's status: measured; the simulation went unstable (measured until then);
or it failed (an error, or its worker died) and has no metrics."""


@dataclass(frozen=True)
class Evaluation:
    """One stored evaluation.

    Attributes:
        generation: Generation, from 0.
        individual: Index in its generation's population.
        seed: The evaluation seed.
        variables: The individual's variable values, as the algorithm gave them.
        status: One of :data:`STATUSES`.
        reason: Why it failed or went unstable; None when ok.
        metrics: Its metrics as ``metrics.json`` holds them; None when it failed.
        wall_s: Wall time of the evaluation in its worker.
        worker: Which worker ran it (host and process).
    """

    generation: int
    individual: int
    seed: int
    variables: tuple[float, ...]
    status: str
    reason: str | None
    metrics: dict[str, Any] | None
    wall_s: float
    worker: str

    @property
    def key(self) -> tuple[int, int, int]:
        """``(generation, individual, seed)``."""
        return self.generation, self.individual, self.seed


class Store:
    """A study's SQLite store (open with :meth:`open`)."""

    def __init__(self, connection: sqlite3.Connection, path: Path) -> None:
        self._db = connection
        self.path = path

    @classmethod
    def open(cls, folder: Path, study: Study, create: bool = True) -> Store:
        """Open the store in ``folder`` for ``study``, creating it if asked.

        Raises:
            StudyError: The folder holds another study's store (another fingerprint), or a
                file that is not a store, or no store where ``create`` is False.
        """
        path = folder / STORE_NAME
        if not create and not path.exists():
            raise StudyError(f"--out {folder}: holds no study store ({STORE_NAME})")
        folder.mkdir(parents=True, exist_ok=True)
        connection = _connect(path, folder)
        store = cls(connection, path)
        stored = store.meta("fingerprint")
        if stored is None:
            with connection:
                connection.execute("INSERT INTO study VALUES ('fingerprint', ?)",
                                   (study.fingerprint(),))
                connection.execute("INSERT INTO study VALUES ('study', ?)",
                                   (json.dumps(study.to_jsonable()),))
        elif stored != study.fingerprint():
            connection.close()
            raise StudyError(
                f"--out {folder}: holds the store of another study ({store_study_name(path)}); "
                "choose another folder, or remove it to start again")
        return store

    def meta(self, key: str) -> str | None:
        """A value of the study table (``fingerprint``, ``study``, ``final``), or None."""
        row = self._db.execute("SELECT value FROM study WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def set_meta(self, key: str, value: str) -> None:
        """Set a value of the study table (committed at once)."""
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO study VALUES (?, ?)", (key, value))

    def add(self, evaluation: Evaluation) -> None:
        """Store one evaluation, committed at once (so that a kill loses none that ended)."""
        with self._db:
            self._db.execute(
                "INSERT INTO evaluations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (evaluation.generation, evaluation.individual, evaluation.seed,
                 json.dumps(list(evaluation.variables)), evaluation.status, evaluation.reason,
                 None if evaluation.metrics is None else json.dumps(evaluation.metrics),
                 evaluation.wall_s, evaluation.worker, time.time()),
            )

    def get(self, generation: int, individual: int, seed: int) -> Evaluation | None:
        """The stored evaluation of that key, or None."""
        row = self._db.execute(
            f"SELECT {_COLUMNS} FROM evaluations WHERE generation = ? AND individual = ? "
            "AND seed = ?", (generation, individual, seed)).fetchone()
        return None if row is None else _evaluation(row)

    def evaluations(self) -> Iterator[Evaluation]:
        """Every stored evaluation, by generation, individual and seed."""
        rows = self._db.execute(
            f"SELECT {_COLUMNS} FROM evaluations ORDER BY generation, individual, seed")
        for row in rows:
            yield _evaluation(row)

    def count(self) -> int:
        """How many evaluations are stored."""
        return int(self._db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0])

    def close(self) -> None:
        """Close the connection."""
        self._db.close()


_COLUMNS = "generation, individual, seed, variables, status, reason, metrics, wall_s, worker"


def _evaluation(row: tuple[Any, ...]) -> Evaluation:
    generation, individual, seed, variables, status, reason, metrics, wall_s, worker = row
    return Evaluation(generation, individual, seed, tuple(json.loads(variables)), status,
                      reason, None if metrics is None else json.loads(metrics), wall_s, worker)


def _connect(path: Path, folder: Path) -> sqlite3.Connection:
    try:
        connection = sqlite3.connect(path, timeout=30.0)
        connection.execute("PRAGMA journal_mode=WAL")
        connection.executescript(_SCHEMA)
    except sqlite3.DatabaseError as error:
        raise StudyError(f"--out {folder}: {path.name} is not a study store ({error})") from None
    return connection


def store_study_name(path: Path) -> str:
    """The name of the study a store file holds, for messages ("unknown" if unreadable)."""
    try:
        connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        row = connection.execute("SELECT value FROM study WHERE key = 'study'").fetchone()
        connection.close()
        return str(json.loads(row[0]).get("name", "unknown")) if row else "unknown"
    except (sqlite3.Error, ValueError):
        return "unknown"
