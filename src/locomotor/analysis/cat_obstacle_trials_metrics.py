"""What ``cat-obstacle-trials-v1`` measures: how often the walking cat gets past a sudden obstacle.

Each trial of the campaign is judged on its own samples (:func:`judge`):

- the trunk **passes** the obstacle at the first sample after the drop at which the
  trunk's centre lies beyond the obstacle's far face along the obstacle's heading (its
  coordinate along that heading, from the obstacle's centre, exceeds half its length);
- a **success** is a trial whose trunk passes within the trial time with no fall (cat-walk's
  rule: after the walk's warm-up, the trunk too low, tilted past 45 degrees or its torso on
  the ground) and no contact of the torso with the obstacle before it passes; a fall after
  the pass does not undo it (the cat also falls by itself on flat ground, given time);
- a failed trial's **outcome** is its first failing event: ``fell_before`` (a fall before
  any part of the cat touched the obstacle, a drop not yet made included), ``fell_at`` (a
  fall after that first contact), ``touched`` (the torso on the obstacle), or
  ``stopped_short`` (neither, but no pass by the trial's end).

:func:`stumble_events` counts the stumbles: leg by leg, the swings during which one of
the leg's geoms touched a vertical face of the obstacle.
:func:`summarise` reduces the trials' records (``trials.jsonl``'s lines) to the campaign's
figures in :class:`CatObstacleTrialsMetrics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from locomotor.analysis.run_end import RunEndMetrics
from locomotor.metrics import metric

OUTCOMES = ("passed", "fell_before", "fell_at", "touched", "stopped_short")
"""A trial's outcome: the success, or its first failing event (see the module's text)."""


@dataclass(frozen=True)
class Judgement:
    """How a trial went.

    Attributes:
        success: The trunk passed with no fall and no torso contact before.
        outcome: One of :data:`OUTCOMES`.
        passed_at_s: When the trunk's centre first lay beyond the far face, s (None: never).
    """

    success: bool
    outcome: str
    passed_at_s: float | None


def passed_at(time_s: np.ndarray, along_m: np.ndarray, half_length_m: float,
              dropped_at_s: float | None) -> float | None:
    """The first sample time at or after the drop with the trunk beyond the far face, s.

    Args:
        time_s: Each sample's time, s.
        along_m: The trunk centre's coordinate along the obstacle's heading from its
            centre at each sample, m (meaningless before the drop).
        half_length_m: Half the obstacle's length along its heading, m.
        dropped_at_s: When it dropped, s (None: never, so never passed).
    """
    if dropped_at_s is None:
        return None
    beyond = np.flatnonzero((time_s >= dropped_at_s - 1e-9) & (along_m > half_length_m))
    return float(time_s[beyond[0]]) if beyond.size else None


def judge(passed_at_s: float | None, fell_at_s: float | None, touched_at_s: float | None,
          first_contact_s: float | None) -> Judgement:
    """A trial's success and outcome from the times of its events (None: it never happened).

    Args:
        passed_at_s: When the trunk passed the far face (:func:`passed_at`), s.
        fell_at_s: The first fall after the warm-up, s.
        touched_at_s: The torso's first contact with the obstacle, s.
        first_contact_s: Any part of the cat's first contact with the obstacle, s.
    """
    end = np.inf if passed_at_s is None else passed_at_s
    fell = fell_at_s is not None and fell_at_s <= end
    touched = touched_at_s is not None and touched_at_s <= end
    if passed_at_s is not None and not fell and not touched:
        return Judgement(True, "passed", passed_at_s)
    if fell and not (touched and touched_at_s < fell_at_s):  # type: ignore[operator]
        before = first_contact_s is None or fell_at_s < first_contact_s  # type: ignore[operator]
        return Judgement(False, "fell_before" if before else "fell_at", passed_at_s)
    if touched:
        return Judgement(False, "touched", passed_at_s)
    return Judgement(False, "stopped_short", passed_at_s)


def stumble_events(face: np.ndarray, swing: np.ndarray) -> np.ndarray:
    """Stumbles per leg: the swings in which the leg touched a vertical face of the obstacle.

    A swing is a maximal run of consecutive samples with the leg's swing flag set; one
    with a face contact at any of its samples is one stumble, however often the contact
    comes and goes within it.

    Args:
        face: Bool ``(samples, legs)``: one of the leg's geoms touches a vertical face.
        swing: Bool ``(samples, legs)``: the controller has the leg in swing.
    """
    face, swing = np.asarray(face, dtype=bool), np.asarray(swing, dtype=bool)
    counts = np.zeros(swing.shape[1], dtype=int)
    for leg in range(swing.shape[1]):
        s = swing[:, leg]
        starts = np.concatenate([s[:1], s[1:] & ~s[:-1]])
        run = np.cumsum(starts)  # which swing each sample belongs to (while swinging)
        counts[leg] = len(np.unique(run[face[:, leg] & s]))
    return counts


@dataclass(frozen=True, kw_only=True)
class CatObstacleTrialsMetrics(RunEndMetrics):
    """Metrics of ``cat-obstacle-trials-v1``.

    Attributes:
        experiment: The experiment's id.
        seed: The campaign's seed.
        terrain: The ground.
        commands: Whether the movement commands were on.
        trials: Trials asked for.
        trials_done: Trials logged (fewer when Ctrl-C stopped the campaign).
        trial_s: Simulated time per trial, s.
        successes: Trials in which the trunk passed the obstacle with no fall and no torso
            contact.
        success_rate: ``successes`` over ``trials_done`` (None: none done).
        perceived: Trials in which the attention centre came onto the obstacle.
        median_perception_latency_s: Median latency over the trials that perceived it, s.
        perception_latency_s: Each trial's latency, s (None: not perceived).
        stumbles: Stumbles over all trials.
        stumbles_per_trial: Each trial's stumbles.
        trials_with_stumbles: Trials with at least one stumble.
        trunk_touches: Trials in which the torso touched the obstacle (at any time).
        falls_before_obstacle: Trials that fell before any part of the cat touched the
            obstacle (and before passing it).
        falls_at_obstacle: Trials that fell after touching it, before passing it.
        falls_after_pass: Successful trials that fell after the pass.
        stopped_short: Trials that neither passed, fell nor touched it with the torso.
        outcomes: Each trial's outcome (``passed``, ``fell_before``, ``fell_at``,
            ``touched``, ``stopped_short``).
        median_passed_at_s: Median time after the drop at which the trunk passed, over the
            trials that passed, s.
        median_distance_m: Median of the trials' walked distances, m.
        wall_seconds_this_call: Wall time of the trials this call ran, s.
    """

    experiment: str = metric()
    seed: int = metric()
    terrain: str = metric()
    commands: str = metric()
    trials: int = metric()
    trials_done: int = metric()
    trial_s: float = metric(unit="s")
    successes: int = metric(better="higher")
    success_rate: float | None = metric(None, better="higher")
    perceived: int = metric(better="higher")
    median_perception_latency_s: float | None = metric(None, unit="s", better="lower")
    perception_latency_s: list[float | None] = metric(unit="s")
    stumbles: int = metric(better="lower")
    stumbles_per_trial: list[int] = metric()
    trials_with_stumbles: int = metric(better="lower")
    trunk_touches: int = metric(better="lower")
    falls_before_obstacle: int = metric(better="lower")
    falls_at_obstacle: int = metric(better="lower")
    falls_after_pass: int = metric()
    stopped_short: int = metric(better="lower")
    outcomes: list[str] = metric()
    median_passed_at_s: float | None = metric(None, unit="s")
    median_distance_m: float | None = metric(None, unit="m", better="higher")
    wall_seconds_this_call: float = metric(0.0, unit="s")


def _median(values: Sequence[float]) -> float | None:
    return float(np.median(values)) if len(values) else None


def summarise(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The campaign's figures of :class:`CatObstacleTrialsMetrics` from its trials' records.

    Each record holds at least ``success``, ``outcome``, ``perceived``,
    ``perception_latency_s``, ``stumbles``, ``trunk_touched_obstacle``, ``fell_at_s``,
    ``passed_at_s``, ``dropped_at_s`` and ``distance_m`` (see ``cat-obstacle-trials-v1``'s records).
    """
    outcomes = [r["outcome"] for r in records]
    latencies = [r["perception_latency_s"] for r in records]
    stumbles = [int(r["stumbles"]) for r in records]
    successes = sum(bool(r["success"]) for r in records)
    return {
        "trials_done": len(records), "successes": successes,
        "success_rate": successes / len(records) if records else None,
        "perceived": sum(bool(r["perceived"]) for r in records),
        "median_perception_latency_s": _median([v for v in latencies if v is not None]),
        "perception_latency_s": latencies,
        "stumbles": sum(stumbles), "stumbles_per_trial": stumbles,
        "trials_with_stumbles": sum(s > 0 for s in stumbles),
        "trunk_touches": sum(bool(r["trunk_touched_obstacle"]) for r in records),
        "falls_before_obstacle": outcomes.count("fell_before"),
        "falls_at_obstacle": outcomes.count("fell_at"),
        "falls_after_pass": sum(r["success"] and r["fell_at_s"] is not None for r in records),
        "stopped_short": outcomes.count("stopped_short"),
        "outcomes": outcomes,
        "median_passed_at_s": _median([r["passed_at_s"] - r["dropped_at_s"] for r in records
                                       if r["success"]]),
        "median_distance_m": _median([r["distance_m"] for r in records]),
    }
