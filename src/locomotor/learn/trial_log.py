"""A trial log: one JSON record per finished trial, appended as it ends, read back to resume.

Record ``i`` is trial ``i`` (its ``"trial"`` key). Each record is written, flushed and
synced to disk when its trial ends, so a kill loses no finished trial. Read back, only the
last line may be unreadable (a line cut short by a kill): it is dropped and its trial runs
again. An unreadable line before others is refused, since dropping it would drop every
trial logged after it.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

__all__ = ["LogContents", "append_record", "drop_partial_line", "read_log",
           "read_log_contents", "read_for_resume", "run_logged_trials"]


@dataclass(frozen=True)
class LogContents:
    """What a campaign's log holds.

    Attributes:
        records: The complete trial records, in order.
        cut_line: Number (from 1) of the last line when it was not JSON, a line cut short
            by a kill, which is dropped so that its trial runs again; None if none was.
    """

    records: list[dict[str, Any]]
    cut_line: int | None = None


def read_log_contents(path: Path) -> LogContents:
    """The trial records of a log and whether its last line was cut short (missing file: none).

    Raises:
        ValueError: Naming the file and the line, on a file that cannot be read as text, a
            line before the last that is not JSON, or a line that is JSON but not a
            trial's record (not an object, or another trial's number).
    """
    if not path.exists():
        return LogContents([])
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: cannot be read as text ({error}); expected the campaign's "
                         f"log, one trial's JSON record per line") from None
    records = []
    for number, line in enumerate(lines):
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            if number == len(lines) - 1:
                return LogContents(records, number + 1)  # cut short by a kill: it reruns
            raise ValueError(
                f"{path}: line {number + 1} is not JSON (column {error.colno}) and "
                f"{len(lines) - number - 1} line(s) follow it; expected one trial's JSON record "
                f"per line (only the last line, cut short by a kill, is dropped): repair or "
                f"remove line {number + 1}, or resume from a new folder") from None
        if not isinstance(record, dict):
            raise ValueError(f"{path}: line {number + 1} holds {type(record).__name__} "
                             f"{_shorten(line)}, expected a JSON object (one trial's record)")
        if record.get("trial") != number:
            raise ValueError(f"{path}: line {number + 1} holds trial {record.get('trial')!r}, "
                             f"expected trial {number}")
        records.append(record)
    return LogContents(records)


def read_log(path: Path) -> list[dict[str, Any]]:
    """The complete trial records of a log, in order (see :func:`read_log_contents`)."""
    return read_log_contents(path).records


def _shorten(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


def append_record(log: IO[str], record: dict[str, Any]) -> None:
    """Write one trial's record as a line of ``log`` and make sure it is on disk."""
    log.write(json.dumps(record) + "\n")
    log.flush()
    os.fsync(log.fileno())


def drop_partial_line(path: Path, complete: int) -> None:
    """Cut a log back to its first ``complete`` lines (drops a line a kill cut short)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if len(lines) > complete or (lines and not lines[-1].endswith("\n")):
        path.write_text("".join(line if line.endswith("\n") else line + "\n"
                                for line in lines[:complete]))


def read_for_resume(log_path: Path | None, n_trials: int) -> list[dict[str, Any]]:
    """The trials a campaign of ``n_trials`` resumes with; the log cut back to them.

    Raises:
        ValueError: ``n_trials`` is no integer >= 1, or the log is unreadable (see
            :func:`read_log_contents`) or holds more trials than ``n_trials``.
    """
    if isinstance(n_trials, bool) or not isinstance(n_trials, int) or n_trials < 1:
        raise ValueError(f"n_trials = {n_trials!r}: expected an integer >= 1")
    trials = read_log(log_path) if log_path is not None else []
    if len(trials) > n_trials:
        raise ValueError(f"{log_path}: holds {len(trials)} trials, more than n_trials = "
                         f"{n_trials}")
    if log_path is not None:
        drop_partial_line(log_path, len(trials))
    return trials


def run_logged_trials(trials: list[dict[str, Any]], n_trials: int, log_path: Path | None,
                      run_trial: Callable[[int], dict[str, Any]],
                      keep_interrupted: Callable[[], bool],
                      on_trial: Callable[[], None] | None = None) -> int:
    """Run trials ``len(trials) .. n_trials - 1``, appending each record to ``trials`` and the log.

    Args:
        trials: The trials logged so far (from :func:`read_for_resume`); extended in place.
        n_trials: Trials in the campaign.
        log_path: The log each record is appended to as its trial ends; None: none.
        run_trial: Runs trial ``i`` and gives its record.
        keep_interrupted: Called on Ctrl-C: True keeps the trials done so far and stops
            (inside :func:`~locomotor.sim.loop.keep_on_interrupt`), False re-raises.
        on_trial: Called after each trial is logged (e.g. progress).

    Returns:
        The number of trials run.
    """
    ran = 0
    with log_path.open("a") if log_path is not None else contextlib.nullcontext() as log:
        for index in range(len(trials), n_trials):
            try:
                record = run_trial(index)
            except KeyboardInterrupt:
                # Inside keep_on_interrupt the trials done so far stay the campaign's (and
                # its log's, which resumes with the one stopped); outside it, stop at once.
                if not keep_interrupted():
                    raise
                break
            if log is not None:  # each trial on disk as it ends: a kill loses none
                append_record(log, record)
            trials.append(record)
            ran += 1
            if on_trial is not None:
                on_trial()
    return ran
