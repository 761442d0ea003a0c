"""What ``cat-grounds-v1`` measures: one controller's walks on every ground, and a score.

Each ground's walk is a ``cat-walk-v1`` walk (:class:`~locomotor.analysis.cat_walk_metrics.
CatWalkMetrics`); this keeps the figures a robustness check needs from each (distance,
time to the first fall, falls, speed, duty factors, footfall order, stride frequency, the
extensor and flexor checks) and sums them up over the grounds: the falls, the shortest time
to a fall, the shortest distance, the share of the per-leg muscle checks passed, and the
search objective :func:`robustness_score`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from locomotor.analysis.run_end import RunEndMetrics
from locomotor.metrics import metric

GROUND_KEYS = ("distance_m", "time_to_fall_s", "falls", "speed_m_per_s", "duty_factor",
               "footfall_sequence", "stride_frequency_hz", "extensors_in_stance",
               "flexors_in_swing", "stumbles", "rms_roll_deg", "rms_pitch_deg")
"""The ``cat-walk-v1`` metrics kept of each ground's walk."""

MOVING_SHARE = 0.25
"""Share of the target distance below which a walk counts as barely moving: its time on
its feet then counts for that much less (standing still is not walking)."""

WALKED_SHARE = 0.2
"""Share of the target distance a walk must cover for its lack of falls to count."""


@dataclass(frozen=True, kw_only=True)
class CatGroundsMetrics(RunEndMetrics):
    """Metrics of ``cat-grounds-v1``.

    Attributes:
        experiment: The experiment's id.
        seed: The seed every ground's walk used.
        grounds: The grounds walked, in order.
        duration_s: Each walk's simulated time, s.
        per_ground: Per ground, the kept ``cat-walk-v1`` metrics (:data:`GROUND_KEYS`).
        falls: Falls over all grounds.
        grounds_without_falls: How many grounds were walked without a fall.
        min_time_to_fall_s: The soonest fall over the grounds, s (the duration if none).
        min_distance_m: The shortest distance any ground's walk covered, m.
        checks_passed: Share of the per-leg checks passed over the grounds: each leg's
            extensors more excited in stance, its flexors in swing.
        robustness_score: :func:`robustness_score` (higher is better).
    """

    experiment: str = metric()
    seed: int = metric()
    grounds: tuple[str, ...] = metric()
    duration_s: float = metric(unit="s")
    per_ground: dict[str, dict[str, Any]] = metric()
    falls: int = metric(better="lower")
    grounds_without_falls: int = metric(better="higher")
    min_time_to_fall_s: float = metric(unit="s", better="higher")
    min_distance_m: float = metric(unit="m", better="higher")
    checks_passed: float = metric(better="higher")
    robustness_score: float = metric(better="higher")


def checks_share(walk: Mapping[str, Any]) -> float:
    """Share of one walk's per-leg checks passed (extensors in stance, flexors in swing)."""
    checks = [passed for key in ("extensors_in_stance", "flexors_in_swing")
              for passed in (walk.get(key) or {}).values()]
    return sum(1 for passed in checks if passed) / len(checks) if checks else 0.0


def robustness_score(walks: Mapping[str, Mapping[str, Any]], duration_s: float,
                     target_distance_m: float) -> float:
    """How far, how long and how well a controller walked on every ground: higher is better.

    Per ground, with ``p`` the distance walked up to the first fall as a share of
    ``target_distance_m`` (at most 1) and ``s`` the time on its feet as a share of the
    duration: ``3 p + s min(1, p / MOVING_SHARE) + 0.5 [no fall and p > WALKED_SHARE] +
    0.5 c`` with ``c`` the share of its per-leg muscle checks passed (:func:`checks_share`);
    summed over the grounds. Distance counts most; time on its feet counts only for a walk
    that moves, so that standing still scores nothing; a walk that never fell earns a
    bonus, and so does a leg whose muscles work in their phases. Each ground scores at
    most 5.
    """
    score = 0.0
    for walk in walks.values():
        walked = min(max(float(walk["distance_m"] or 0.0), 0.0) / target_distance_m, 1.0)
        standing = min(float(walk["time_to_fall_s"]) / duration_s, 1.0)
        score += 3.0 * walked + standing * min(1.0, walked / MOVING_SHARE)
        if int(walk["falls"]) == 0 and walked > WALKED_SHARE:
            score += 0.5
        score += 0.5 * checks_share(walk)
    return float(score)


def grounds_metrics(walks: Mapping[str, Mapping[str, Any]], seed: int, duration_s: float,
                    target_distance_m: float) -> CatGroundsMetrics:
    """The metrics of the walks (each a ``cat-walk-v1`` ``metrics.json`` dict), by ground."""
    kept = {ground: {key: walk.get(key) for key in GROUND_KEYS}
            for ground, walk in walks.items()}
    shares = [checks_share(walk) for walk in walks.values()]
    return CatGroundsMetrics(
        experiment="cat-grounds-v1",
        seed=seed,
        grounds=tuple(walks),
        duration_s=duration_s,
        per_ground=kept,
        falls=sum(int(walk["falls"]) for walk in walks.values()),
        grounds_without_falls=sum(1 for walk in walks.values() if int(walk["falls"]) == 0),
        min_time_to_fall_s=min(float(walk["time_to_fall_s"]) for walk in walks.values()),
        min_distance_m=min(float(walk["distance_m"] or 0.0) for walk in walks.values()),
        checks_passed=sum(shares) / len(shares),
        robustness_score=robustness_score(walks, duration_s, target_distance_m),
    )
