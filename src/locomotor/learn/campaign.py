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

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.learn.climb_trial import ClimbTrial, TrialResult
from locomotor.learn.climbing import ClimbPhase
from locomotor.learn.trial_log import (
    LogContents,
    read_for_resume,
    read_log,
    read_log_contents,
    run_logged_trials,
)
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
    if not (math.isfinite(start_spread) and start_spread >= 0):
        raise ValueError(f"start_spread = {start_spread!r}: expected a distance >= 0 m")
    trials = read_for_resume(log_path, n_trials)
    children = np.random.SeedSequence(seed).spawn(n_trials)

    def run_trial(index: int) -> dict[str, Any]:
        rng = np.random.default_rng(children[index])
        offset = float(rng.uniform(-start_spread, start_spread))
        return trial_record(index, offset, trial.run(rng, start_offset=offset,
                                                     on_step=on_step))

    ran = run_logged_trials(trials, n_trials, log_path, run_trial,
                            lambda: keep_interrupted(trial.loop.data.time), on_trial)
    return CampaignSummary(trials, ran, best_climb(trials))
