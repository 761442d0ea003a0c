"""Virtual sensors: the walking timing learned into a CPG that can stand in for the sensors.

The paper's idea: the timing of the sensor-driven step cycle, once walked, can be learned
into a central pattern generator whose phase crossings replace the sensor events (the
*virtual sensors*), usable when feedback is absent, or run beside the real sensors as an
internal estimator of when each leg's next event is due. This module has three parts:

* :func:`learn_timing` reads a real-sensor run's event log and returns the mean cycle
  period and, per leg and phase, the mean phase (cycles, relative to L1's stance onsets) at
  which the leg enters that phase (:class:`LearnedTiming`);
* :class:`VirtualSensors` is a network of six phase-locked Arena oscillators
  (:mod:`locomotor.neural.arena`), one per leg, coupled along the hexapod tree with the
  learned stance-onset phase differences and the learned period. Each cell's phase is the
  leg's position in its own cycle (0 = its learned stance onset); when it crosses the
  learned position of an event, the leg is told to enter that phase. Set it as
  ``WalknetController.virtual`` and the kernel switches phases on these events only;
* :class:`PhaseEstimator` runs beside the real sensors: at every real event it resets the
  leg's internal phase to the event's learned phase, predicts the time of the leg's next
  event and, when that event comes, records the prediction error.
  :class:`EstimatingController` wraps a controller so that the estimator is fed every
  control step of a closed-loop run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.gaits import hexapod_tree, tree_theta
from locomotor.control.walknet.controller import TRIPOD_A, WalknetController
from locomotor.control.walknet.reference import (
    EARLY_STANCE,
    EARLY_SWING,
    N_LEGS,
    N_PHASES,
    PHASE_NAMES,
)
from locomotor.neural.arena import ArenaNetworkParams, cell_phase, step_inplace
from locomotor.neural.integrators import Integrator
from locomotor.sim.observation import Observation

__all__ = [
    "EstimatingController",
    "LearnedTiming",
    "PhaseEstimator",
    "VirtualSensors",
    "learn_timing",
]

_TWO_PI = 2.0 * math.pi
REFERENCE_LEG = 0  # L1: the phases are relative to its stance onsets


def _wrap_cycles(values: np.ndarray) -> np.ndarray:
    """Values modulo 1 in [0, 1) (``x % 1.0`` may round a tiny negative ``x`` up to 1.0)."""
    wrapped = np.mod(values, 1.0)
    return np.where(wrapped >= 1.0, 0.0, wrapped)


def _circular_mean(shares: np.ndarray) -> tuple[float, float]:
    """Circular mean of phases in cycles, in [0, 1), and the circular standard deviation."""
    angles = _TWO_PI * shares
    c, s = float(np.mean(np.cos(angles))), float(np.mean(np.sin(angles)))
    mean = float(_wrap_cycles(np.array(math.atan2(s, c) / _TWO_PI)))
    resultant = min(1.0, math.hypot(c, s))
    spread = math.sqrt(-2.0 * math.log(resultant)) / _TWO_PI if resultant > 0 else math.inf
    return mean, spread


@dataclass(frozen=True, eq=False)
class LearnedTiming:
    """The step timing of a walk, learned from its sensor events.

    Attributes:
        period_s: Cycle period, s (median interval of successive stance onsets).
        phases: (6, 4) mean phase, cycles in [0, 1), at which each leg (L1..R3) enters each
            phase (early stance .. late swing), relative to L1's stance onsets
            (``phases[0, 0] == 0``).
        spread: (6, 4) circular standard deviation of those phases, cycles (0 when every
            cycle was alike).
        n_cycles: Number of L1 cycles the phases were measured over.
    """

    period_s: float
    phases: np.ndarray
    spread: np.ndarray = field(default_factory=lambda: np.zeros((N_LEGS, N_PHASES)))
    n_cycles: int = 0

    def __post_init__(self) -> None:
        period = self.period_s
        if not (isinstance(period, int | float) and math.isfinite(period) and period > 0):
            raise ValueError(f"period_s = {period!r}: expected a finite number > 0")
        for name in ("phases", "spread"):
            array = np.array(getattr(self, name), dtype=np.float64)
            if array.shape != (N_LEGS, N_PHASES):
                raise ValueError(
                    f"{name}: expected shape ({N_LEGS}, {N_PHASES}), got shape {array.shape}"
                )
            if name == "phases" and not (
                np.isfinite(array).all() and (array >= 0).all() and (array < 1).all()
            ):
                raise ValueError(f"phases: expected finite values in [0, 1), got {array.tolist()}")
            array.flags.writeable = False
            object.__setattr__(self, name, array)
        object.__setattr__(self, "period_s", float(period))
        object.__setattr__(self, "n_cycles", int(self.n_cycles))

    def offsets(self) -> np.ndarray:
        """(6, 4) position of each event in its leg's own cycle, cycles (0 = stance onset)."""
        return _wrap_cycles(self.phases - self.phases[:, :1])


def _event_array(events: Sequence[tuple[float, int, int]] | npt.ArrayLike) -> np.ndarray:
    """The event log as a float (N, 3) array of (time s, leg, code)."""
    array = np.asarray(events, dtype=np.float64)
    if array.size == 0:
        return array.reshape(0, 3)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(
            f"events: expected (time, leg, code) rows, an (N, 3) array, got shape {array.shape}"
        )
    if not np.isfinite(array).all():
        raise ValueError("events: expected finite values, got NaN or inf")
    return array


def learn_timing(
    events: Sequence[tuple[float, int, int]] | npt.ArrayLike,
    t_start: float,
    t_end: float,
) -> LearnedTiming:
    """Learn the cycle period and every leg's event phases from a real-sensor event log.

    Only phase entries (codes 0..3; blocked-start codes are ignored) with ``t_start <= time
    <= t_end`` count. The period is the median interval between successive stance onsets of
    the same leg, all legs pooled (robust to a blocked or skipped cycle). The phase of an
    entry is its time after the last L1 stance onset, as a share of that L1 cycle; the
    phases of each leg and phase are averaged on the circle over all L1 cycles of the
    window.

    Args:
        events: The event log, ``WalknetController.events``: (time s, leg, code) rows.
        t_start: Start of the window, s (skip the start-up transient).
        t_end: End of the window, s.

    Returns:
        The learned timing.

    Raises:
        ValueError: On a bad window or log shape, fewer than 3 L1 stance onsets (2 cycles)
            in the window, or a leg and phase with no entry within L1's cycles (named).
    """
    if not (math.isfinite(t_start) and math.isfinite(t_end) and t_end > t_start):
        raise ValueError(
            f"t_start, t_end = {t_start!r}, {t_end!r}: expected finite times, t_end > t_start"
        )
    array = _event_array(events)
    time, leg, code = array[:, 0], array[:, 1].astype(np.int64), array[:, 2].astype(np.int64)
    keep = (time >= t_start) & (time <= t_end) & (code >= 0) & (code < N_PHASES)
    keep &= (leg >= 0) & (leg < N_LEGS)
    time, leg, code = time[keep], leg[keep], code[keep]
    order = np.argsort(time, kind="stable")
    time, leg, code = time[order], leg[order], code[order]

    window = f"in [{t_start:g}, {t_end:g}] s"
    reference = time[(leg == REFERENCE_LEG) & (code == EARLY_STANCE)]
    if reference.size < 3:
        raise ValueError(
            f"events: expected at least 3 {LEG_NAMES[REFERENCE_LEG]} {PHASE_NAMES[EARLY_STANCE]}"
            f" entries (2 cycles) {window}, got {reference.size}"
        )
    intervals = np.concatenate(
        [np.diff(time[(leg == k) & (code == EARLY_STANCE)]) for k in range(N_LEGS)]
    )
    period = float(np.median(intervals))
    if not period > 0:
        raise ValueError(f"events: expected increasing stance onset times {window}")

    phases = np.zeros((N_LEGS, N_PHASES))
    spread = np.zeros((N_LEGS, N_PHASES))
    inside = (time >= reference[0]) & (time < reference[-1])
    cycle = np.searchsorted(reference, time, side="right") - 1
    for k in range(N_LEGS):
        for p in range(N_PHASES):
            rows = np.flatnonzero(inside & (leg == k) & (code == p))
            if rows.size == 0:
                raise ValueError(
                    f"events: expected {LEG_NAMES[k]} (leg {k}) to enter {PHASE_NAMES[p]} "
                    f"at least once between the first and last {LEG_NAMES[REFERENCE_LEG]} "
                    f"stance onsets {window}, got none"
                )
            c = cycle[rows]
            shares = (time[rows] - reference[c]) / (reference[c + 1] - reference[c])
            phases[k, p], spread[k, p] = _circular_mean(shares)
    return LearnedTiming(
        period_s=period, phases=phases, spread=spread, n_cycles=int(reference.size - 1)
    )


class VirtualSensors:
    """A CPG of six phase-locked leg cells whose phase crossings replace the sensor events.

    Each leg has one Arena cell; the cells are coupled bidirectionally along the hexapod
    tree (L1-R1, L1-L2, L2-L3, R1-R2, R2-R3) with phase differences from the learned
    stance-onset phases (leg ``i`` lags L1 by ``timing.phases[i, 0]`` cycles) and period
    ``timing.period_s``. A cell's phase ``atan2(x2, x1)`` in cycles is the leg's position in
    its own cycle, 0 at its learned stance onset; when it crosses the learned position of a
    phase entry (:meth:`LearnedTiming.offsets`), :meth:`step` tells the leg to enter that
    phase.

    Attributes:
        timing: The learned timing.
        network: The oscillator network (period in seconds).
        state: (6, 2) cell states.
        position: (6,) each leg's position in its cycle, cycles in [0, 1).
        event_positions: (6, 4) position of each phase entry in its leg's cycle.
        time: Time since the last reset, s.
    """

    def __init__(
        self,
        timing: LearnedTiming,
        coupling: float = 1.0,
        noise: float = 0.005,
        integrator: Integrator | str = Integrator.RK4,
    ) -> None:
        """Build the network.

        Args:
            timing: The learned timing (period and phases).
            coupling: Gain of the tree coupling (per unit of cell time).
            noise: Standard deviation of the initial phase of every cell around the tripod
                start, cycles.
            integrator: Integration strategy of the network.

        Raises:
            ValueError: On a bad ``timing``, ``coupling`` or ``noise``.
        """
        if not isinstance(timing, LearnedTiming):
            raise ValueError(f"timing: expected a LearnedTiming, got {timing!r}")
        if not (math.isfinite(coupling) and coupling > 0):
            raise ValueError(f"coupling = {coupling!r}: expected a finite number > 0")
        if not (math.isfinite(noise) and noise >= 0):
            raise ValueError(f"noise = {noise!r}: expected a finite number >= 0")
        self.timing = timing
        self.noise = float(noise)
        self.integrator = Integrator(integrator)
        edges, _ = hexapod_tree("tripod")  # the tree only; the angles are the learned ones
        self.network = ArenaNetworkParams(
            n_cells=N_LEGS,
            edges=edges,
            theta=tree_theta(edges, timing.phases[:, 0]),
            gain=float(coupling),
            bidirectional=True,
            period_s=timing.period_s,
        )
        self.event_positions = timing.offsets()
        self.state = np.zeros((N_LEGS, 2))
        self.position = np.zeros(N_LEGS)
        self.time = 0.0
        self._events = np.full(N_LEGS, -1, dtype=np.int64)

    def start_positions(self) -> np.ndarray:
        """(6,) positions of the controller's tripod start, cycles, without noise.

        L1, L3 and R2 at the start of early stance (0), the others at the start of their
        learned early swing.
        """
        start = self.event_positions[:, EARLY_SWING].copy()
        start[list(TRIPOD_A)] = 0.0
        return start

    def reset(self, rng: np.random.Generator) -> None:
        """Cells on the limit cycle at the tripod start, phase noise ``noise`` from ``rng``."""
        start = self.start_positions() + self.noise * rng.standard_normal(N_LEGS)
        radius = self.network.amplitude
        self.state[:, 0] = radius * np.cos(_TWO_PI * start)
        self.state[:, 1] = radius * np.sin(_TWO_PI * start)
        self.position[:] = self._positions()
        self.time = 0.0
        self._events[:] = -1

    def _positions(self) -> np.ndarray:
        return _wrap_cycles(cell_phase(self.state) / _TWO_PI)

    def step(
        self, controller: WalknetController | None, observation: Observation | None, dt: float
    ) -> np.ndarray:
        """Advance the cells by ``dt`` s; the phase each leg must enter now, or -1.

        Args:
            controller: The controller asking (unused: the virtual sensors read no sensor).
            observation: The step's observation (unused, likewise).
            dt: Control step, s.

        Returns:
            (6,) int64 array (reused between calls): per leg, the phase whose learned
            position its cell crossed during this step (the last one crossed), else -1.
        """
        del controller, observation
        previous = self.position.copy()
        step_inplace(self.network, self.state, dt, self.integrator)
        self.time += dt
        self.position[:] = self._positions()
        advance = _wrap_cycles(self.position - previous)
        ahead = _wrap_cycles(self.event_positions - previous[:, None])  # (6, 4)
        # Crossed: reached during the step (not at its start); a cell never moves back by
        # half a cycle in one step, so a larger jump is backward motion and crosses nothing.
        crossed = (ahead > 0.0) & (ahead <= advance[:, None]) & (advance[:, None] < 0.5)
        last = np.argmax(np.where(crossed, ahead, -1.0), axis=1)
        self._events[:] = np.where(crossed.any(axis=1), last, -1)
        return self._events


class PhaseEstimator:
    """Internal estimator: predicts each leg's next sensor event from the learned timing.

    It runs beside the real sensors. At every real phase entry of a leg, the leg's internal
    oscillator is reset to the learned position of that entry; the leg's next entry (the
    next phase of the cycle) is then predicted at the learned phase difference to it times
    the period. When the real entry comes, the error ``actual - predicted`` (s) is recorded.

    Attributes:
        timing: The learned timing.
        t_start: Real events before this time, s, are used to predict but not scored.
        time: Time of the last update, s.
        last_time: (6,) time of each leg's last real entry, s (NaN before the first).
        last_phase: (6,) phase of that entry, -1 before the first.
        predicted_time: (6,) predicted time of each leg's next entry, s (NaN: none yet).
        predicted_phase: (6,) phase of that entry, -1: none yet.
        mismatches: Number of real entries of a phase other than the predicted one.
    """

    def __init__(self, timing: LearnedTiming, t_start: float = 0.0) -> None:
        """Set up the estimator.

        Args:
            timing: The learned timing.
            t_start: Time before which real events are not scored, s.

        Raises:
            ValueError: On a bad ``timing`` or ``t_start``.
        """
        if not isinstance(timing, LearnedTiming):
            raise ValueError(f"timing: expected a LearnedTiming, got {timing!r}")
        if not math.isfinite(t_start):
            raise ValueError(f"t_start = {t_start!r}: expected a finite time")
        self.timing = timing
        self.t_start = float(t_start)
        self._positions = timing.offsets()
        # Cycles from entering phase p to entering the next one, per leg.
        following = np.roll(self._positions, -1, axis=1)
        self._gaps = _wrap_cycles(following - self._positions)
        self.reset()

    def reset(self) -> None:
        """Forget every event and error."""
        self.time = 0.0
        self.last_time = np.full(N_LEGS, np.nan)
        self.last_phase = np.full(N_LEGS, -1, dtype=np.int64)
        self.predicted_time = np.full(N_LEGS, np.nan)
        self.predicted_phase = np.full(N_LEGS, -1, dtype=np.int64)
        self.mismatches = 0
        self._errors: list[float] = []
        self._error_legs: list[int] = []

    def update(self, events: Sequence[tuple[float, int, int]] | npt.ArrayLike, time: float) -> None:
        """Take the real events since the last update, in time order, and the time now.

        Args:
            events: (time s, leg, code) rows; blocked-start codes (4, 5) are ignored.
            time: The current time, s.
        """
        for t, leg_value, code_value in _event_array(events):
            leg, code = int(leg_value), int(code_value)
            if not (0 <= code < N_PHASES and 0 <= leg < N_LEGS):
                continue
            if self.predicted_phase[leg] >= 0 and t >= self.t_start:
                if code == self.predicted_phase[leg]:
                    self._errors.append(float(t - self.predicted_time[leg]))
                    self._error_legs.append(leg)
                else:
                    self.mismatches += 1
            self.last_time[leg] = t
            self.last_phase[leg] = code
            self.predicted_phase[leg] = (code + 1) % N_PHASES
            self.predicted_time[leg] = t + self._gaps[leg, code] * self.timing.period_s
        self.time = float(time)

    def estimate(self, time: float | None = None) -> np.ndarray:
        """(6,) each leg's estimated position in its cycle at ``time`` (default: now).

        The position of its last real entry plus the time since then over the period,
        cycles in [0, 1); NaN for a leg with no entry yet.
        """
        now = self.time if time is None else float(time)
        known = self.last_phase >= 0
        position = np.full(N_LEGS, np.nan)
        base = self._positions[np.arange(N_LEGS)[known], self.last_phase[known]]
        position[known] = _wrap_cycles(base + (now - self.last_time[known]) / self.timing.period_s)
        return position

    def errors(self, leg: int | None = None) -> np.ndarray:
        """Prediction errors ``actual - predicted`` of the scored entries, s, in order.

        Args:
            leg: Only this leg's errors; None: all legs.
        """
        errors = np.array(self._errors, dtype=np.float64)
        if leg is None:
            return errors
        return errors[np.array(self._error_legs, dtype=np.int64) == leg]

    def summary(self) -> dict[str, Any]:
        """Mean absolute error (ms and share of the period), bias, worst case and counts."""
        errors = self.errors()
        if errors.size == 0:
            mean_abs = bias = worst = math.nan
        else:
            mean_abs = float(np.mean(np.abs(errors)))
            bias = float(np.mean(errors))
            worst = float(np.max(np.abs(errors)))
        return {
            "count": int(errors.size),
            "mean_abs_error_ms": 1e3 * mean_abs,
            "mean_abs_error_share": mean_abs / self.timing.period_s,
            "mean_error_ms": 1e3 * bias,
            "max_abs_error_ms": 1e3 * worst,
            "mismatches": int(self.mismatches),
        }


class EstimatingController:
    """A Walknet controller with a :class:`PhaseEstimator` fed after every control step.

    Implements :class:`locomotor.sim.Controller` by forwarding to ``controller``; the
    controller still runs on its own (real or virtual) sensors.

    Attributes:
        controller: The wrapped controller.
        estimator: The estimator fed with its new events.
        signal_names: Those of the controller.
    """

    def __init__(self, controller: WalknetController, estimator: PhaseEstimator) -> None:
        self.controller = controller
        self.estimator = estimator
        self.signal_names = controller.signal_names
        self._seen = 0

    def reset(self, rng: np.random.Generator) -> None:
        """Reset the controller from ``rng`` and the estimator, then feed the start entries."""
        self.controller.reset(rng)
        self.estimator.reset()
        self._feed()

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """The controller's step, then its new events to the estimator; the commands."""
        command = self.controller.step(observation, dt)
        self._feed()
        return command

    def _feed(self) -> None:
        events = self.controller.events
        self.estimator.update(events[self._seen :], self.controller.time)
        self._seen = len(events)

    def signals(self) -> np.ndarray:
        """The controller's signals."""
        return self.controller.signals()
