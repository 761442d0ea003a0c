"""The study's store: one row per evaluation, committed as each one ends.

By default the store is an SQLite file, ``study.sqlite`` in the study's folder, in WAL
mode, so that ``locomotor optimize --status`` can read it while the study runs. Only the
coordinating process writes (workers return their results to it), so parallel workers
never wait on a lock. ``--store postgresql://USER@HOST/DB`` keeps the rows in a PostgreSQL
database instead (SQLAlchemy with the psycopg driver), which machines can share: rows are
keyed by the study's fingerprint, so one database holds many studies. A study started
again finds its evaluations in its store and does not run them again.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from locomotor.optimize.study import Study, StudyError

STORE_NAME = "study.sqlite"
"""The default store's file name in a study's folder."""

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
        objectives: The objectives' metric values of this evaluation (one seed, not
            negated), None where a value is missing.
        max_rss_mb: The worker process's peak resident memory after it, MiB (None where
            unknown): flat over a study when nothing of one evaluation stays for the next.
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
    objectives: dict[str, float | None] | None = None
    max_rss_mb: float | None = None

    @property
    def key(self) -> tuple[int, int, int]:
        """``(generation, individual, seed)``."""
        return self.generation, self.individual, self.seed


def _tables():
    from sqlalchemy import Column, Float, Integer, MetaData, String, Table, Text

    metadata = MetaData()
    studies = Table("studies", metadata,
                    Column("study", String(32), primary_key=True),
                    Column("key", String(32), primary_key=True),
                    Column("value", Text, nullable=False))
    evaluations = Table("evaluations", metadata,
                        Column("study", String(32), primary_key=True),
                        Column("generation", Integer, primary_key=True),
                        Column("individual", Integer, primary_key=True),
                        Column("seed", Integer, primary_key=True),
                        Column("variables", Text, nullable=False),
                        Column("status", String(16), nullable=False),
                        Column("reason", Text),
                        Column("metrics", Text),
                        Column("wall_s", Float, nullable=False),
                        Column("worker", String(255), nullable=False),
                        Column("objectives", Text),
                        Column("max_rss_mb", Float),
                        Column("finished_at", Float, nullable=False))
    return metadata, studies, evaluations


def store_url(folder: Path, url: str | None) -> str:
    """The store's SQLAlchemy URL: ``url``, or the SQLite file in ``folder``."""
    return url if url else f"sqlite:///{(folder / STORE_NAME).resolve()}"


def describe_url(url: str) -> str:
    """The URL without its password, for messages and ``study.json``."""
    from sqlalchemy.engine import make_url

    return make_url(url).render_as_string(hide_password=True)


class Store:
    """A study's store (open with :meth:`open`)."""

    def __init__(self, engine: Any, study_key: str, where: str) -> None:
        self._engine = engine
        self._study = study_key
        self.where = where
        _, self._studies, self._evaluations = _tables()

    @classmethod
    def open(cls, folder: Path, study: Study, url: str | None = None,
             create: bool = True) -> Store:
        """Open the store of ``study`` (in ``folder``, or at ``url``), creating it if asked.

        Raises:
            StudyError: The SQLite file holds another study, or is no store; there is no
                store where ``create`` is False; the database cannot be reached.
        """
        from sqlalchemy.exc import SQLAlchemyError

        where = f"--store {describe_url(url)}" if url else f"--out {folder}"
        if not url:
            if not create and not (folder / STORE_NAME).exists():
                raise StudyError(f"{where}: holds no study store ({STORE_NAME})")
            folder.mkdir(parents=True, exist_ok=True)
        try:
            engine = _engine(store_url(folder, url))
            metadata, _, _ = _tables()
            metadata.create_all(engine)
            store = cls(engine, study.fingerprint(), where)
            store._claim(study, shared=bool(url))
        except SQLAlchemyError as error:
            raise StudyError(f"{where}: cannot be used as a study store "
                             f"({type(error).__name__}: {' '.join(str(error).split())[:200]})"
                             ) from None
        return store

    def _claim(self, study: Study, shared: bool) -> None:
        """Record the study in a new store; refuse a file store of another study."""
        from sqlalchemy import select

        with self._engine.begin() as db:
            others = db.execute(select(self._studies.c.value).where(
                self._studies.c.key == "study", self._studies.c.study != self._study)).first()
            if others is not None and not shared:
                self._engine.dispose()
                name = json.loads(others[0]).get("name", "unknown")
                raise StudyError(f"{self.where}: holds the store of another study ({name}); "
                                 "choose another folder, or remove it to start again")
        if self.meta("study") is None:
            self.set_meta("study", json.dumps(study.to_jsonable()))

    def meta(self, key: str) -> str | None:
        """A value the store keeps of its study (``study``, ``final``), or None."""
        from sqlalchemy import select

        table = self._studies
        with self._engine.connect() as db:
            row = db.execute(select(table.c.value).where(table.c.study == self._study,
                                                         table.c.key == key)).first()
        return None if row is None else row[0]

    def set_meta(self, key: str, value: str) -> None:
        """Set a value of the study's (committed at once)."""
        table = self._studies
        with self._engine.begin() as db:
            db.execute(table.delete().where(table.c.study == self._study, table.c.key == key))
            db.execute(table.insert().values(study=self._study, key=key, value=value))

    def add(self, evaluation: Evaluation) -> None:
        """Store one evaluation, committed at once (so that a kill loses none that ended)."""
        with self._engine.begin() as db:
            db.execute(self._evaluations.insert().values(
                study=self._study, generation=evaluation.generation,
                individual=evaluation.individual, seed=evaluation.seed,
                variables=json.dumps(list(evaluation.variables)), status=evaluation.status,
                reason=evaluation.reason,
                metrics=None if evaluation.metrics is None else json.dumps(evaluation.metrics),
                wall_s=evaluation.wall_s, worker=evaluation.worker,
                objectives=None if evaluation.objectives is None
                else json.dumps(evaluation.objectives),
                max_rss_mb=evaluation.max_rss_mb, finished_at=time.time()))

    def get(self, generation: int, individual: int, seed: int) -> Evaluation | None:
        """The stored evaluation of that key, or None."""
        table = self._evaluations
        with self._engine.connect() as db:
            row = db.execute(self._select().where(
                table.c.generation == generation, table.c.individual == individual,
                table.c.seed == seed)).first()
        return None if row is None else _evaluation(row)

    def evaluations(self) -> Iterator[Evaluation]:
        """Every stored evaluation, by generation, individual and seed."""
        table = self._evaluations
        with self._engine.connect() as db:
            rows = db.execute(self._select().order_by(
                table.c.generation, table.c.individual, table.c.seed)).all()
        for row in rows:
            yield _evaluation(row)

    def generation(self, generation: int) -> dict[tuple[int, int, int], Evaluation]:
        """The stored evaluations of one generation, by key (one query)."""
        table = self._evaluations
        with self._engine.connect() as db:
            rows = db.execute(self._select().where(table.c.generation == generation)).all()
        return {(row[0], row[1], row[2]): _evaluation(row) for row in rows}

    def count(self) -> int:
        """How many evaluations of the study are stored."""
        from sqlalchemy import func, select

        table = self._evaluations
        with self._engine.connect() as db:
            return int(db.execute(select(func.count()).select_from(table).where(
                table.c.study == self._study)).scalar_one())

    def close(self) -> None:
        """Release the connections."""
        self._engine.dispose()

    def _select(self):
        from sqlalchemy import select

        table = self._evaluations
        return select(table.c.generation, table.c.individual, table.c.seed,
                      table.c.variables, table.c.status, table.c.reason, table.c.metrics,
                      table.c.wall_s, table.c.worker, table.c.objectives,
                      table.c.max_rss_mb).where(table.c.study == self._study)


def _evaluation(row: Any) -> Evaluation:
    (generation, individual, seed, variables, status, reason, metrics, wall_s, worker,
     objectives, max_rss_mb) = row
    return Evaluation(int(generation), int(individual), int(seed), tuple(json.loads(variables)),
                      status, reason, None if metrics is None else json.loads(metrics),
                      float(wall_s), worker,
                      None if objectives is None else json.loads(objectives),
                      None if max_rss_mb is None else float(max_rss_mb))


def _engine(url: str) -> Any:
    from sqlalchemy import create_engine, event

    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"timeout": 30.0})

        @event.listens_for(engine, "connect")
        def _wal(connection: Any, _record: Any) -> None:
            # WAL: readers (--status) never block the one writer, nor it them.
            connection.execute("PRAGMA journal_mode=WAL")

        return engine
    return create_engine(url, pool_pre_ping=True)
