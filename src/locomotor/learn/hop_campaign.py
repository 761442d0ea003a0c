"""A hopping campaign: trials that learn a frequency per leg step, logged line by line, resumable.

Trial ``i`` draws from child ``i`` of ``numpy.random.SeedSequence(seed)`` only, and the
Q-learner's table before it is the table after trials 0 .. i-1, which their logged records
rebuild exactly (:meth:`~locomotor.learn.qlearning.QTable.update` replayed on each). So
trial ``i`` is the same whether the campaign runs in one go or resumes after a kill, and a
campaign is the same bit for bit for one seed. The ``"random"`` learner draws every step's
frequency uniformly from the set and learns nothing: the random-search baseline, with the
same trials and the same draws per trial.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.learn.hop_trial import HopTrial, HopTrialResult
from locomotor.learn.qlearning import QTable
from locomotor.learn.trial_log import read_for_resume, run_logged_trials
from locomotor.sim.loop import keep_interrupted

LEARNERS = ("qlearning", "random")
"""How a campaign chooses each step's frequency."""


@dataclass(frozen=True)
class HopCampaignSummary:
    """What a campaign's log says.

    Attributes:
        trials: Every logged trial's record, in order.
        ran: Trials this call ran (the others were read from the log).
        best: Index of the best trial (most steps, then farthest, then earliest).
        first_goal: Index of the first trial that reached the goal, or None.
    """

    trials: list[dict[str, Any]]
    ran: int
    best: int
    first_goal: int | None


def hop_record(index: int, actions: list[int], result: HopTrialResult) -> dict[str, Any]:
    """The log line of one trial (plain JSON types)."""
    return {
        "trial": index,
        "actions": actions,
        "frequencies_hz": list(result.frequencies),
        "steps": result.steps,
        "failed_step": result.failed_step,
        "failure": result.failure,
        "distance_m": result.distance,
        "sim_seconds": result.sim_seconds,
    }


def best_trial(trials: list[dict[str, Any]]) -> int:
    """Index of the trial with the most steps, then the farthest, the earliest on a tie."""
    return max(range(len(trials)),
               key=lambda i: (trials[i]["steps"], trials[i]["distance_m"], -i))


def run_hop_campaign(trial: HopTrial, table: QTable, learner: str, n_trials: int, seed: int,
                     log_path: Path | None, on_trial: Callable[[], None] | None = None
                     ) -> HopCampaignSummary:
    """Run (or finish) a campaign of ``n_trials`` trials, logging each to ``log_path``.

    Args:
        trial: The hopper on its terrain.
        table: The Q table, as it is before trial 0 (zeros, or one loaded); it learns in
            place.
        learner: One of :data:`LEARNERS`.
        n_trials: Trials in the campaign (>= 1).
        seed: The campaign's seed.
        log_path: The log; the trials in it are not run again, their updates are replayed
            into ``table``. None runs the whole campaign in memory.
        on_trial: Called after each trial this call runs is logged (e.g. progress).

    Raises:
        ValueError: On an unknown learner, a log longer than ``n_trials``, out of order or
            with an unreadable line before its last, or a logged action outside the table.
    """
    if learner not in LEARNERS:
        raise ValueError(f"learner = {learner!r}: expected one of {', '.join(LEARNERS)}")
    trials = read_for_resume(log_path, n_trials)
    if learner == "qlearning":
        for record in trials:
            table.update(record["actions"], record["failed_step"], record["distance_m"])
    children = np.random.SeedSequence(seed).spawn(n_trials)
    n_choices = len(table.frequencies)

    def run_trial(index: int) -> dict[str, Any]:
        rng = np.random.default_rng(children[index])
        actions: list[int] = []

        def choose(step: int) -> float:
            action = (table.choose(step, rng) if learner == "qlearning"
                      else int(rng.integers(n_choices)))
            actions.append(action)
            return float(table.frequencies[action])

        result = trial.run(choose)
        if learner == "qlearning":
            table.update(actions, result.failed_step, result.distance)
        return hop_record(index, actions, result)

    ran = run_logged_trials(trials, n_trials, log_path, run_trial,
                            lambda: keep_interrupted(trial.loop.data.time), on_trial)
    goal = [r["trial"] for r in trials if r["failed_step"] is None]
    return HopCampaignSummary(trials, ran, best_trial(trials) if trials else -1,
                              goal[0] if goal else None)
