"""Q-learning of a frequency per leg step from a delayed reward (eqs. 2.2-2.3).

The table Q(i, f) holds, for leg step i and each frequency f of a discrete set, the value
of choosing f at step i. A trial chooses each step's frequency epsilon-greedily (the best
one, ties broken at random, or with probability ``epsilon`` any one) and is scored once
it ends: every step it took before the failed one gets the trial's final distance as
reward, the failed step gets ``failure_reward`` (-5). Then each step's entry moves toward
its reward plus the discounted best value of the next step:

    Q(i, f_i) <- (1 - alpha) Q(i, f_i) + alpha (R(i) + gamma max_f Q(i + 1, f)),

all from the table as it was before the trial (the paper's Q^n on the right), with
Q(n, .) = 0 past the last step. A table is saved as ``.npz`` with its frequencies and
loaded only into a learner of the same shape and frequencies.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class QLearningParams:
    """How the table learns (the paper gives no values; these are documented choices).

    Attributes:
        alpha: Learning rate.
        gamma: Discount of the next step's value.
        epsilon: Chance of a random frequency at a step.
        failure_reward: Reward of the failed step.
    """

    alpha: float = 0.5
    gamma: float = 0.9
    epsilon: float = 0.1
    failure_reward: float = -5.0

    def __post_init__(self) -> None:
        for name, low, high in (("alpha", 0.0, 1.0), ("gamma", 0.0, 1.0),
                                ("epsilon", 0.0, 1.0)):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)
                    and low <= value <= high) or (name == "alpha" and value == 0):
                lower = "(0" if name == "alpha" else "[0"
                raise ValueError(f"{name} = {value!r}: expected a number in {lower}, 1]")
        if not (isinstance(self.failure_reward, int | float)
                and math.isfinite(self.failure_reward)):
            raise ValueError(f"failure_reward = {self.failure_reward!r}: expected a finite "
                             "number")


class QTable:
    """Q(i, f) over ``n_steps`` leg steps and the frequencies ``frequencies``.

    Args:
        n_steps: Leg steps the table covers.
        frequencies: The discrete frequency set, Hz.
        params: Learning rate, discount, exploration, failure reward.
    """

    def __init__(self, n_steps: int, frequencies: Sequence[float],
                 params: QLearningParams | None = None) -> None:
        self.frequencies = np.asarray(frequencies, dtype=float)
        self.params = params if params is not None else QLearningParams()
        self.values = np.zeros((n_steps, len(self.frequencies)))

    @property
    def n_steps(self) -> int:
        """Leg steps the table covers."""
        return self.values.shape[0]

    def choose(self, step: int, rng: np.random.Generator, explore: bool = True) -> int:
        """Index of the frequency for ``step``: epsilon-greedy, ties broken by ``rng``."""
        row = self.values[step]
        if explore and rng.random() < self.params.epsilon:
            return int(rng.integers(len(row)))
        best = np.flatnonzero(row == row.max())
        return int(best[0] if len(best) == 1 else best[rng.integers(len(best))])

    def greedy(self) -> np.ndarray:
        """The best frequency index of every step (the first of ties)."""
        return np.argmax(self.values, axis=1)

    def update(self, actions: Sequence[int], failed_step: int | None, distance: float) -> None:
        """Learn from one trial (eqs. 2.2-2.3).

        Args:
            actions: The frequency index chosen at each step the trial began.
            failed_step: Index of the step that failed, or None.
            distance: The trial's final distance, m.
        """
        old, p = self.values.copy(), self.params
        next_best = np.append(old.max(axis=1)[1:], 0.0)
        for step, action in enumerate(actions):
            reward = p.failure_reward if step == failed_step else distance
            self.values[step, action] = ((1.0 - p.alpha) * old[step, action]
                                         + p.alpha * (reward + p.gamma * next_best[step]))

    def save(self, path: Path | str) -> None:
        """Write the table and its frequencies to ``path`` (``.npz``)."""
        np.savez(path, values=self.values, frequencies=self.frequencies)

    def load(self, path: Path | str) -> None:
        """Read a table saved by :meth:`save` into this one.

        Raises:
            ValueError: The file's table has another shape or other frequencies, naming both.
        """
        with np.load(path) as saved:
            values, frequencies = saved["values"], saved["frequencies"]
        if values.shape != self.values.shape:
            raise ValueError(f"Q table {path}: shape {values.shape}, expected "
                             f"{self.values.shape} (steps, frequencies)")
        if not np.array_equal(frequencies, self.frequencies):
            raise ValueError(f"Q table {path}: frequencies {frequencies.tolist()}, expected "
                             f"{self.frequencies.tolist()}")
        self.values[:] = values
