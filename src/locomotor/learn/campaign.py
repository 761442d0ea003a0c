"""A learning campaign: climbing trials with the RFG, logged line by line, resumable.

Trial ``i`` draws everything from child ``i`` of ``numpy.random.SeedSequence(seed)``: its
start position (uniform within ``start_spread`` of the nominal one), then the CPG's initial
state and every RFG draw. So trial ``i`` is the same whether it runs in one go or after a
restart, and a campaign is the same bit for bit for one seed.

The log (``trials.jsonl``) holds one JSON object per finished trial, written and flushed
when the trial ends. On start the campaign reads it back and runs only the trials not yet
logged. Only the last line may be unreadable (a line cut short by a kill): it is dropped
and its trial runs again. An unreadable line before others is refused, since dropping it
would drop every trial logged after it. The best climb is the climbing trial with the
highest cumulative reward (the earliest on a tie): the paper learns a climb into the
memory only when it beats the best so far.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.learn.climb_trial import ClimbTrial, TrialResult
from locomotor.learn.climbing import ClimbPhase
from locomotor.sim.loop import keep_interrupted

__all__ = ["CampaignSummary", "LogContents", "best_climb", "read_log", "read_log_contents",
           "run_campaign"]

# What a trial calls after every control step (see ClimbTrial.run).
OnStep = Callable[[mujoco.MjData, ClimbPhase], None]


@dataclass(frozen=True)
class CampaignSummary:
    """What a campaign's log says.

    Attributes:
        trials: Every logged trial, in order (the records of :func:`trial_record`).
        ran: Trials this call ran (the others were read from the log).
        best: Index of the best climb, or None if no trial climbed.
    """

    trials: list[dict[str, Any]]
    ran: int
    best: int | None


def trial_record(index: int, start_offset: float, result: TrialResult) -> dict[str, Any]:
    """The log line of one trial (plain JSON types)."""
    return {
        "trial": index,
        "start_offset_m": start_offset,
        "climbed": result.climbed,
        "reached_phase": result.reached,
        "cumulative_reward": result.cumulative_reward,
        "accepted": {str(k): list(v) for k, v in result.accepted.items()},
        "sim_seconds": result.sim_seconds,
        "unstable": result.unstable,
        "events": [asdict(e) for e in result.events],
    }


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


def best_climb(trials: list[dict[str, Any]]) -> int | None:
    """Index of the climbing trial with the highest cumulative reward (earliest on a tie)."""
    best, reward = None, -math.inf
    for record in trials:
        if record["climbed"] and record["cumulative_reward"] > reward:
            best, reward = record["trial"], record["cumulative_reward"]
    return best


def run_campaign(trial: ClimbTrial, n_trials: int, seed: int, log_path: Path | None,
                 start_spread: float, on_trial: Callable[[], None] | None = None,
                 on_step: OnStep | None = None) -> CampaignSummary:
    """Run (or finish) a campaign of ``n_trials`` trials, logging each to ``log_path``.

    Args:
        trial: The trial runner (body, step, sensor, settings).
        n_trials: Trials in the campaign (>= 1).
        seed: The campaign's seed.
        log_path: The log; trials already in it are not run again. None runs the whole
            campaign in memory (nothing is written, nothing resumes).
        start_spread: Half-width of the start positions' range, m (>= 0).
        on_trial: Called after each trial this call runs is logged (e.g. progress).
        on_step: Passed on to :meth:`ClimbTrial.run`: called after every control step.

    Returns:
        The summary of the whole log.

    Raises:
        ValueError: On bad arguments, or a log longer than ``n_trials``, out of order or
            with an unreadable line before its last.
    """
    if not (isinstance(n_trials, int) and n_trials >= 1):
        raise ValueError(f"n_trials = {n_trials!r}: expected an integer >= 1")
    if not (math.isfinite(start_spread) and start_spread >= 0):
        raise ValueError(f"start_spread = {start_spread!r}: expected a distance >= 0 m")
    trials = read_log(log_path) if log_path is not None else []
    if len(trials) > n_trials:
        raise ValueError(f"{log_path}: holds {len(trials)} trials, more than n_trials = "
                         f"{n_trials}")
    if log_path is not None:
        _drop_partial_line(log_path, len(trials))
    children = np.random.SeedSequence(seed).spawn(n_trials)
    ran = 0
    with log_path.open("a") if log_path is not None else contextlib.nullcontext() as log:
        for index in range(len(trials), n_trials):
            rng = np.random.default_rng(children[index])
            offset = float(rng.uniform(-start_spread, start_spread))
            try:
                result = trial.run(rng, start_offset=offset, on_step=on_step)
            except KeyboardInterrupt:
                # Inside keep_on_interrupt the trials done so far stay the campaign's (and
                # its log's, which resumes with the one stopped); outside it, stop at once.
                if not keep_interrupted(trial.loop.data.time):
                    raise
                break
            record = trial_record(index, offset, result)
            if log is not None:  # each trial on disk as it ends: a kill loses none
                log.write(json.dumps(record) + "\n")
                log.flush()
                os.fsync(log.fileno())
            trials.append(record)
            ran += 1
            if on_trial is not None:
                on_trial()
    return CampaignSummary(trials, ran, best_climb(trials))


def _drop_partial_line(path: Path, complete: int) -> None:
    """Cut a log back to its first ``complete`` lines (drops a line a kill cut short)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if len(lines) > complete or (lines and not lines[-1].endswith("\n")):
        path.write_text("".join(line if line.endswith("\n") else line + "\n"
                                for line in lines[:complete]))
