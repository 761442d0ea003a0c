"""Disturbances applied to the body while it walks (the environment's pushes)."""

from __future__ import annotations

import math
from typing import Protocol

import mujoco
import numpy as np


class Perturbation(Protocol):
    """Something done to the simulation before each control step's physics."""

    def reset(self, rng: np.random.Generator) -> None:
        """Draw this run's disturbances from ``rng``."""

    def apply(self, data: mujoco.MjData, time: float) -> None:
        """Set the disturbance acting from ``time`` until the next call."""


class LateralPushes:
    """Random sideways pushes on the root body: Poisson-timed, random side.

    Attributes:
        body: Body id pushed.
        force: Push force, model units.
        duration_s: How long each push lasts, s.
        interval_s: Mean time between pushes, s.
        times: Start times of this run's pushes, s (drawn at reset).
        sides: +1 (push towards +y) or -1 per push.
    """

    def __init__(self, body: int, force: float, duration_s: float, interval_s: float) -> None:
        """Configure the pushes.

        Args:
            body: Body id pushed (the root).
            force: Push force, in the model's force units, > 0.
            duration_s: Duration of each push, s, > 0.
            interval_s: Mean interval between pushes, s, > duration_s.

        Raises:
            ValueError: On a non-positive value or an interval not longer than a push.
        """
        for name, value in (("force", force), ("duration_s", duration_s),
                            ("interval_s", interval_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: expected a finite number > 0")
        if interval_s <= duration_s:
            raise ValueError(
                f"interval_s = {interval_s!r}: expected more than duration_s = {duration_s!r}"
            )
        self.body = body
        self.force = float(force)
        self.duration_s = float(duration_s)
        self.interval_s = float(interval_s)
        self.times = np.zeros(0)
        self.sides = np.zeros(0)
        self._next = 0

    def reset(self, rng: np.random.Generator, horizon_s: float = 3600.0) -> None:
        """Draw push times (exponential gaps after a quiet first interval) and sides."""
        gaps = rng.exponential(self.interval_s, int(2 * horizon_s / self.interval_s) + 8)
        self.times = self.interval_s + np.cumsum(gaps + self.duration_s)
        self.times = self.times[self.times < horizon_s]
        self.sides = rng.choice([-1.0, 1.0], self.times.size)
        self._next = 0

    def apply(self, data: mujoco.MjData, time: float) -> None:
        """Push while ``time`` is inside a push window, else nothing."""
        k = int(np.searchsorted(self.times, time, side="right")) - 1
        active = k >= 0 and time < self.times[k] + self.duration_s
        data.xfrc_applied[self.body, 1] = self.sides[k] * self.force if active else 0.0
