"""Hopping regimes from a stride sequence, and the largest Lyapunov exponent of twin runs.

**Period.** A stride sequence ``s`` (the trunk's travel from each landing to the next, m;
:mod:`locomotor.analysis.hops`) has period ``p`` when ``p`` is the smallest lag, 1 to
:data:`MAX_PERIOD`, with ``|s[k + p] - s[k]| <= tol`` for every ``k`` (the return map
closes after ``p`` hops). The tolerance is :func:`stride_tolerance`: the larger of
:data:`ABSOLUTE_TOL_M` (2 mm) and :data:`RELATIVE_TOL` (3%) of the mean ``|s|``, so that a
long stride may wander by a few per cent and a short one by a couple of millimetres.

**Regime** (:func:`classify_strides`):

- ``too-few-hops``: fewer strides than ``min_strides`` (the hopper stopped, or fell);
- ``forward-1`` / ``backward-1`` / ``in-place-1``: period 1, named by the sign of the mean
  stride (``in-place`` while ``|mean| <= ABSOLUTE_TOL_M``); likewise ``forward-2`` ...;
- ``period-3``: period 3, whatever the direction;
- ``higher-period``: a period from 4 to :data:`MAX_PERIOD`;
- ``chaotic``: no period, and a largest Lyapunov exponent above ``chaos_threshold``
  (:data:`CHAOS_THRESHOLD`, 0.05 per hip cycle): nearby states part exponentially;
- ``aperiodic``: no period, and no such exponent (not measured, or at or below the
  threshold: a long transient, a quasi-periodic or a period beyond ``MAX_PERIOD``).

**Lyapunov exponent** (:func:`benettin`, Benettin's method): a reference system and its
twin, the twin ``d0`` away in a state metric, advance in lockstep; after every interval the
separation ``d`` is measured, ``log(d / d0)`` added up, and the twin put back at distance
``d0`` from the reference along their separation (:func:`renormalised`). The mean growth
per interval, over the time units an interval lasts, is the largest exponent: positive
where nearby states part. The systems are reached only through :class:`TwinPair`, so the
arithmetic runs on any map (a test's logistic map) as it does on two MuJoCo loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

MAX_PERIOD = 8
"""Longest period looked for, hops."""

ABSOLUTE_TOL_M = 2e-3
"""Least stride tolerance, m (also the mean stride below which a hop is in place)."""

RELATIVE_TOL = 0.03
"""Stride tolerance as a share of the mean stride length."""

CHAOS_THRESHOLD = 0.05
"""Largest Lyapunov exponent, per hip cycle, above which an aperiodic sequence is chaotic."""

MIN_STRIDES = 3 * MAX_PERIOD
"""Default least number of strides to classify: the longest period seen three times."""

TOO_FEW_HOPS = "too-few-hops"
PERIOD_3 = "period-3"
HIGHER_PERIOD = "higher-period"
CHAOTIC = "chaotic"
APERIODIC = "aperiodic"

REGIMES = (
    "backward-1", "backward-2", "in-place-1", "in-place-2", "forward-2", "forward-1",
    PERIOD_3, HIGHER_PERIOD, APERIODIC, CHAOTIC, TOO_FEW_HOPS,
)
"""Every regime name :func:`classify_strides` gives, in the order figures list them."""


def stride_tolerance(strides: np.ndarray) -> float:
    """Tolerance of the period test: ``max(ABSOLUTE_TOL_M, RELATIVE_TOL * mean |s|)``, m."""
    values = np.asarray(strides, dtype=float)
    mean_length = float(np.mean(np.abs(values))) if values.size else 0.0
    return max(ABSOLUTE_TOL_M, RELATIVE_TOL * mean_length)


def stride_period(strides: np.ndarray, tol: float, max_period: int = MAX_PERIOD) -> int | None:
    """Smallest ``p <= max_period`` with ``|s[k + p] - s[k]| <= tol`` for every ``k``.

    Args:
        strides: The stride sequence, m.
        tol: Tolerance, m.
        max_period: Longest period looked for.

    Returns:
        The period, or None where none fits (or the sequence is too short to hold one
        stride beyond the lag).
    """
    values = np.asarray(strides, dtype=float)
    for p in range(1, max_period + 1):
        if values.size <= p:
            return None
        if np.all(np.abs(values[p:] - values[:-p]) <= tol):
            return p
    return None


@dataclass(frozen=True)
class StrideRegime:
    """What a stride sequence's return map says.

    Attributes:
        regime: The regime's name (see the module docstring).
        period: Hops per cycle of the return map; None without one.
        mean_stride_m: Mean stride, m (negative: backward); NaN without strides.
        tolerance_m: Tolerance the period test used, m.
        n_strides: Strides classified.
    """

    regime: str
    period: int | None
    mean_stride_m: float
    tolerance_m: float
    n_strides: int


def _direction(mean_stride: float) -> str:
    if abs(mean_stride) <= ABSOLUTE_TOL_M:
        return "in-place"
    return "forward" if mean_stride > 0 else "backward"


def classify_strides(
    strides: np.ndarray,
    lyapunov: float | None = None,
    *,
    min_strides: int = MIN_STRIDES,
    chaos_threshold: float = CHAOS_THRESHOLD,
) -> StrideRegime:
    """The regime of a stride sequence (the module docstring gives the rules).

    Args:
        strides: The strides after the transient, m, in hop order.
        lyapunov: Largest Lyapunov exponent of the run, per hip cycle; None if not measured
            (an aperiodic sequence is then ``aperiodic``, never ``chaotic``).
        min_strides: Least number of strides to classify (>= 2).
        chaos_threshold: Exponent above which an aperiodic sequence is chaotic.

    Raises:
        ValueError: ``min_strides`` below 2, or a non-finite stride.
    """
    if isinstance(min_strides, bool) or not isinstance(min_strides, int) or min_strides < 2:
        raise ValueError(f"min_strides = {min_strides!r}: expected an integer >= 2")
    values = np.asarray(strides, dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError("strides: expected finite stride lengths, m")
    tol = stride_tolerance(values)
    mean = float(values.mean()) if values.size else math.nan
    if values.size < min_strides:
        return StrideRegime(TOO_FEW_HOPS, None, mean, tol, int(values.size))
    period = stride_period(values, tol)
    if period is None:
        chaotic = lyapunov is not None and math.isfinite(lyapunov) and lyapunov > chaos_threshold
        name = CHAOTIC if chaotic else APERIODIC
    elif period <= 2:
        name = f"{_direction(mean)}-{period}"
    elif period == 3:
        name = PERIOD_3
    else:
        name = HIGHER_PERIOD
    return StrideRegime(name, period, mean, tol, int(values.size))


class TwinPair(Protocol):
    """A reference system and its twin, advanced in lockstep, states in a state metric."""

    def advance(self) -> bool:
        """Advance both by one interval; False where either could not (it diverged)."""

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference's and the twin's state, in metric coordinates (Euclidean norm)."""

    def set_twin(self, state: np.ndarray) -> None:
        """Put the twin at ``state`` (metric coordinates)."""


def renormalised(reference: np.ndarray, twin: np.ndarray,
                 d0: float) -> tuple[float, np.ndarray]:
    """The twins' separation ``d``, and the twin moved back to ``d0`` along it.

    Returns:
        ``(d, reference + (twin - reference) d0 / d)``.

    Raises:
        ValueError: The twins coincide (``d = 0``): the separation has no direction.
    """
    separation = np.asarray(twin, dtype=float) - np.asarray(reference, dtype=float)
    d = float(np.linalg.norm(separation))
    if not d > 0.0:
        raise ValueError("renormalised: the twins coincide (separation 0); expected d > 0")
    return d, reference + separation * (d0 / d)


@dataclass(frozen=True)
class LyapunovEstimate:
    """The log growths of a Benettin run.

    Attributes:
        log_growth: ``log(d / d0)`` of each interval, in order.
        units_per_interval: Time units (hip cycles, map iterations) of one interval.
        completed: Whether every interval asked for was advanced (no divergence).
    """

    log_growth: np.ndarray
    units_per_interval: float
    completed: bool

    @property
    def exponent(self) -> float:
        """Mean log growth per time unit; NaN without an interval."""
        if self.log_growth.size == 0:
            return math.nan
        return float(self.log_growth.mean() / self.units_per_interval)


def benettin(pair: TwinPair, d0: float, n_intervals: int, direction: np.ndarray,
             units_per_interval: float = 1.0) -> LyapunovEstimate:
    """Largest Lyapunov exponent of ``pair`` by Benettin's renormalised twin.

    The twin is put ``d0`` from the reference along ``direction``; then, ``n_intervals``
    times, both advance one interval, ``log(d / d0)`` is kept and the twin renormalised
    (:func:`renormalised`). The separation turns into the most unstable direction within a
    few intervals; ``d0`` must be small enough that it grows linearly within one.

    Args:
        pair: The two systems, at the state where the estimate starts (both the same).
        d0: Separation kept, in the state metric (> 0).
        n_intervals: Intervals measured (>= 1).
        direction: First separation's direction (any non-zero vector, metric coordinates).
        units_per_interval: Time units of one interval (the exponent is per unit).

    Raises:
        ValueError: On a bad ``d0``, ``n_intervals``, ``direction`` or
            ``units_per_interval``, or twins that come to coincide.
    """
    if not (math.isfinite(d0) and d0 > 0):
        raise ValueError(f"d0 = {d0!r}: expected a finite separation > 0")
    if isinstance(n_intervals, bool) or not isinstance(n_intervals, int) or n_intervals < 1:
        raise ValueError(f"n_intervals = {n_intervals!r}: expected an integer >= 1")
    if not (math.isfinite(units_per_interval) and units_per_interval > 0):
        raise ValueError(f"units_per_interval = {units_per_interval!r}: expected a number > 0")
    unit = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(unit))
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError("direction: expected a finite, non-zero vector")
    reference, _ = pair.states()
    pair.set_twin(reference + unit * (d0 / norm))
    growth = np.empty(n_intervals)
    for k in range(n_intervals):
        if not pair.advance():
            return LyapunovEstimate(growth[:k].copy(), units_per_interval, completed=False)
        reference, twin = pair.states()
        d, back = renormalised(reference, twin, d0)
        growth[k] = math.log(d / d0)
        pair.set_twin(back)
    return LyapunovEstimate(growth, units_per_interval, completed=True)
