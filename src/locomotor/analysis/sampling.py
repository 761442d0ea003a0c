"""Sampling of open-loop signal protocols: how many whole steps a duration lasts."""

from __future__ import annotations


def whole_steps(duration_s: float, dt_s: float) -> int:
    """Whole steps a duration lasts at ``dt_s``: ``round(duration / dt)``, >= 0 for a duration >= 0.

    Args:
        duration_s: Duration, s.
        dt_s: Step, s, > 0.
    """
    return int(round(duration_s / dt_s))
