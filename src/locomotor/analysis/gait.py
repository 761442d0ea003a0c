"""Gait metrics computed post hoc from recorded time series.

Everything here is pure numpy and works on arrays recorded by the rest of the library:

* ``contacts``: bool array ``(T, n_legs)``, True while a foot is on the ground (stance),
  sampled every ``dt`` seconds.
* ``com``: float array ``(T, 3)``, body position in metres, world frame, z up.
* ``quat``: float array ``(T, 4)``, body orientation as MuJoCo quaternions ``(w, x, y, z)``.

Event convention: a *lift-off* index is the first swing sample after a stance sample and a
*touch-down* index is the first stance sample after a swing sample. Events at sample 0 are
never reported because the state before the recording is unknown. A *step cycle* runs from
one touch-down of a leg to its next touch-down (stance first, then swing).

Phases are measured in cycles in ``[0, 1)``; angles are returned in radians unless the name
says ``_deg``. The body's forward direction is taken to be its local +x axis.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.legs import TRIPODS

HEXAPOD_TRIPODS = TRIPODS
"""The two hexapod tripods {L1, R2, L3} and {R1, L2, R3} as leg indices (legs in the
hexapod's order L1, L2, L3, R1, R2, R3): the default TCS groups of a six-legged recording."""

__all__ = [
    "HEXAPOD_TRIPODS",
    "LegPhaseErrors",
    "attitude_summary",
    "body_up_z",
    "circular_mean_phase",
    "count_falls",
    "debounce_contacts",
    "duty_factor",
    "forward_speed",
    "gait_summary",
    "heading_drift_deg",
    "heading_series",
    "initial_heading",
    "leg_phase_errors",
    "leg_phase_series",
    "leg_phases",
    "max_legs_in_swing",
    "phase_distance",
    "rms_deg",
    "roll_pitch_yaw",
    "speed_body_lengths",
    "step_cycles",
    "step_events",
    "swing_intervals",
    "tcs_episode_records",
    "tcs_episodes",
    "tcs_summary",
    "tripod_coordination_strength",
    "validate_contacts",
    "validate_positive",
]


# --------------------------------------------------------------------------- validation


def validate_contacts(contacts: np.ndarray, name: str = "contacts") -> np.ndarray:
    """Return ``contacts`` as a 2-D bool array, or raise ValueError."""
    array = np.asarray(contacts)
    if array.ndim != 2 or array.shape[0] < 1 or array.shape[1] < 1:
        raise ValueError(
            f"{name} must be a 2-D array of shape (T, n_legs) with T >= 1 and n_legs >= 1, "
            f"got shape {array.shape}"
        )
    return _as_bool(array, name)


def _validate_contact_column(contact: np.ndarray, name: str = "contact") -> np.ndarray:
    """Return one leg's contact sequence as a 1-D bool array, or raise ValueError."""
    array = np.asarray(contact)
    if array.ndim != 1 or array.shape[0] < 1:
        raise ValueError(
            f"{name} must be a 1-D array of shape (T,) with T >= 1, got shape {array.shape}"
        )
    return _as_bool(array, name)


def _as_bool(array: np.ndarray, name: str) -> np.ndarray:
    """Convert a bool or 0/1 array to bool; anything else is a ValueError."""
    if array.dtype == bool:
        return array
    if not np.issubdtype(array.dtype, np.number):
        raise ValueError(f"{name} must be a bool array, got dtype {array.dtype}")
    values = np.unique(array)
    if not np.all(np.isin(values, (0, 1))):
        raise ValueError(
            f"{name} must be a bool array (or contain only 0 and 1), got values "
            f"{values[:5].tolist()}"
        )
    return array.astype(bool)


def validate_positive(value: float, name: str) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise ValueError."""
    try:
        number = float(value) if np.ndim(value) == 0 else float("nan")
    except (TypeError, ValueError):
        number = float("nan")
    if not np.isfinite(number) or number <= 0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return number


def _validate_leg_index(index: int, n_legs: int, name: str) -> int:
    """Return ``index`` if it names one of ``n_legs`` legs, else raise ValueError."""
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise ValueError(f"{name} must be an integer leg index, got {index!r}")
    if not 0 <= index < n_legs:
        raise ValueError(f"{name} must be in [0, {n_legs - 1}] for {n_legs} legs, got {index}")
    return int(index)


def _validate_groups(groups: Sequence[Sequence[int]] | None, n_legs: int) -> list[list[int]]:
    """Return leg groups as lists of valid, distinct indices, or raise ValueError.

    None stands for the hexapod tripods, which only a six-legged recording has.
    """
    if groups is None:
        if n_legs != sum(len(group) for group in TRIPODS):
            raise ValueError(f"groups = None: the default groups are a hexapod's tripods, "
                             f"expected 6 legs, got {n_legs}; pass this body's leg groups "
                             "(e.g. a trot's diagonal pairs)")
        groups = HEXAPOD_TRIPODS
    try:
        checked = [list(group) for group in groups]
    except TypeError as error:
        message = f"groups must be a sequence of leg-index sequences, got {groups!r}"
        raise ValueError(message) from error
    if not checked:
        raise ValueError(f"groups must contain at least one group, got {groups!r}")
    for group in checked:
        if len(group) < 2 or len(set(group)) != len(group):
            raise ValueError(
                f"groups must hold at least two distinct legs per group, got {groups!r}"
            )
        for leg in group:
            _validate_leg_index(leg, n_legs, "groups")
    return checked


def _validate_quat(quat: np.ndarray) -> np.ndarray:
    """Return ``quat`` as a float ``(T, 4)`` array of unit quaternions, or raise ValueError."""
    array = np.asarray(quat, dtype=float)
    if array.ndim != 2 or array.shape[1] != 4 or array.shape[0] < 1:
        raise ValueError(
            f"quat must have shape (T, 4) as (w, x, y, z) with T >= 1, got shape {array.shape}"
        )
    norms = np.linalg.norm(array, axis=1)
    if not np.all(np.isfinite(norms)) or np.any(norms < 1e-9):
        raise ValueError("quat must hold finite, non-zero quaternions in every row")
    return array / norms[:, None]


def _validate_com(com: np.ndarray) -> np.ndarray:
    """Return ``com`` as a float ``(T, 3)`` array with T >= 2, or raise ValueError."""
    array = np.asarray(com, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 2:
        raise ValueError(f"com must have shape (T, 3) with T >= 2, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("com must contain only finite values")
    return array


def _validate_series(values: np.ndarray, name: str) -> np.ndarray:
    """Return a finite, non-empty 1-D float array, or raise ValueError."""
    array = np.asarray(values, dtype=float)
    if array.ndim != 1 or array.shape[0] < 1:
        raise ValueError(f"{name} must be a 1-D array of shape (T,), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must contain only finite values")
    return array


def _duration(times_or_dt: float | np.ndarray, n_samples: int) -> float:
    """Return the recording duration from a sample interval or an array of sample times."""
    if np.ndim(times_or_dt) == 0:
        return (n_samples - 1) * validate_positive(times_or_dt, "times_or_dt")
    times = np.asarray(times_or_dt, dtype=float)
    if times.shape != (n_samples,):
        raise ValueError(
            f"times_or_dt must be a scalar dt or an array of shape ({n_samples},), "
            f"got shape {times.shape}"
        )
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ValueError("times_or_dt as an array must be finite and strictly increasing")
    return float(times[-1] - times[0])


# --------------------------------------------------------------------------- segmentation


def step_events(contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Find the lift-off and touch-down sample indices of one leg.

    Args:
        contact: Bool array ``(T,)``, True while the foot is in stance.

    Returns:
        ``(liftoffs, touchdowns)``: int arrays of sample indices. A lift-off is the first
        swing sample after stance, a touch-down the first stance sample after swing.

    Raises:
        ValueError: If ``contact`` is not a 1-D bool (or 0/1) array.
    """
    column = _validate_contact_column(contact)
    change = np.diff(column.astype(np.int8))
    liftoffs = np.flatnonzero(change == -1) + 1
    touchdowns = np.flatnonzero(change == 1) + 1
    return liftoffs, touchdowns


def step_cycles(contact: np.ndarray) -> np.ndarray:
    """Return the complete step cycles of one leg, touch-down to next touch-down.

    Args:
        contact: Bool array ``(T,)``, True while the foot is in stance.

    Returns:
        Int array ``(n_cycles, 2)`` of ``[start, end)`` sample indices; ``start`` and ``end``
        are consecutive touch-downs, so each cycle is one stance followed by one swing.
    """
    _, touchdowns = step_events(contact)
    return np.column_stack((touchdowns[:-1], touchdowns[1:])).reshape(-1, 2)


def swing_intervals(contact: np.ndarray) -> np.ndarray:
    """Return the complete swing phases of one leg, lift-off to touch-down.

    Swings cut off by the start or end of the recording are left out.

    Args:
        contact: Bool array ``(T,)``, True while the foot is in stance.

    Returns:
        Int array ``(n_swings, 2)`` of ``[liftoff, touchdown)`` sample indices.
    """
    liftoffs, touchdowns = step_events(contact)
    # Events alternate, so the touch-down ending a swing is the first one after its lift-off.
    following = np.searchsorted(touchdowns, liftoffs, side="right")
    complete = following < touchdowns.size
    return np.column_stack((liftoffs[complete], touchdowns[following[complete]])).reshape(-1, 2)


# --------------------------------------------------------------------------- duty factor


def duty_factor(contacts: np.ndarray) -> np.ndarray:
    """Return each leg's duty factor, the fraction of a step cycle spent in stance.

    For each leg the stance fraction of every complete cycle (touch-down to next
    touch-down) is computed and those fractions are averaged, so partial cycles at the
    ends of the recording do not bias the result. A leg with no complete cycle (it never
    stepped twice) falls back to the plain fraction of samples in stance, which is 1 for a
    leg that never lifts and 0 for one that never lands.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.

    Returns:
        Float array ``(n_legs,)`` in ``[0, 1]``.

    Raises:
        ValueError: If ``contacts`` is not a 2-D bool (or 0/1) array.
    """
    table = validate_contacts(contacts)
    return np.array([_leg_duty_factor(table[:, leg]) for leg in range(table.shape[1])])


def _leg_duty_factor(column: np.ndarray) -> float:
    """Mean stance fraction over one leg's complete cycles (plain fraction if none)."""
    cycles = step_cycles(column)
    if cycles.shape[0] == 0:
        return float(column.mean())
    return float(np.mean([column[start:end].mean() for start, end in cycles]))


# --------------------------------------------------------------------------- phases


def _wrap_phase(phase: np.ndarray | float) -> np.ndarray:
    """Wrap phases into ``[0, 1)``; guards the float case where ``-tiny % 1 == 1.0``."""
    wrapped = np.mod(phase, 1.0)
    return np.where(wrapped >= 1.0, 0.0, wrapped)


def phase_distance(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray | float:
    """Return the circular distance between phases, in cycles.

    Args:
        a: Phase(s) in cycles (any real value; only the fractional part matters).
        b: Phase(s) in cycles, broadcastable against ``a``.

    Returns:
        Distance(s) in ``[0, 0.5]``; a float when both inputs are scalars.
    """
    difference = np.mod(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), 1.0)
    distance = np.minimum(difference, 1.0 - difference)
    return float(distance) if distance.ndim == 0 else distance


def circular_mean_phase(phases: np.ndarray) -> float:
    """Return the circular mean of phases given in cycles.

    Args:
        phases: Phases in cycles; NaNs are ignored.

    Returns:
        Mean phase in ``[0, 1)``, or NaN when there are no finite phases. When the phases
        cancel out (resultant length ~0) the mean is ill-defined and the value is arbitrary.
    """
    values = np.asarray(phases, dtype=float).ravel()
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float("nan")
    resultant = np.mean(np.exp(2j * np.pi * values))
    return float(_wrap_phase(np.angle(resultant) / (2 * np.pi)))


def _phases_within_cycles(events: np.ndarray, cycles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Locate events inside ``[start, end)`` cycles.

    Returns:
        ``(cycle_index, phase)`` for each event that falls inside a cycle, in event order.
    """
    if cycles.shape[0] == 0 or events.size == 0:
        return np.zeros(0, dtype=int), np.zeros(0)
    starts, ends = cycles[:, 0], cycles[:, 1]
    index = np.searchsorted(starts, events, side="right") - 1
    inside = (index >= 0) & (events < ends[np.clip(index, 0, None)])
    index, inside_events = index[inside], events[inside]
    phase = (inside_events - starts[index]) / (ends[index] - starts[index])
    return index, phase


def leg_phases(contacts: np.ndarray, dt: float, reference: int = 0) -> np.ndarray:
    """Return each leg's mean touch-down phase relative to a reference leg.

    Each touch-down of a leg that falls inside one of the reference leg's complete cycles
    ``[touch-down_k, touch-down_k+1)`` gets the phase ``(t - t_k) / (t_k+1 - t_k)``; the
    leg's phase is the circular mean of those. The reference leg itself is 0.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds (phases are ratios of times, so it only has to be
            positive; it is taken for consistency with the other time-based metrics).
        reference: Index of the reference leg.

    Returns:
        Float array ``(n_legs,)`` in cycles in ``[0, 1)``; NaN for a leg with no touch-down
        inside a reference cycle (including every leg when the reference leg has no
        complete cycle).

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or an out-of-range
            ``reference``.
    """
    _, phases = _reference_phases(contacts, dt, reference)
    return np.array([circular_mean_phase(leg) for leg in phases])


def leg_phase_series(
    contacts: np.ndarray, dt: float, reference: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Return each leg's touch-down phase in every reference cycle, to track phase drift.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds.
        reference: Index of the reference leg.

    Returns:
        ``(cycle_start_times, phases)``: the start time in seconds of each complete
        reference cycle ``(n_cycles,)`` and the phase in ``[0, 1)`` of each leg's first
        touch-down in that cycle ``(n_cycles, n_legs)``, NaN where the leg did not touch
        down in that cycle. Unwrap with ``np.unwrap(phases * 2 * np.pi) / (2 * np.pi)`` to
        follow a drift across the 0/1 boundary.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or an out-of-range
            ``reference``.
    """
    table = validate_contacts(contacts)
    step = validate_positive(dt, "dt")
    reference = _validate_leg_index(reference, table.shape[1], "reference")
    cycles = step_cycles(table[:, reference])
    series = np.full((cycles.shape[0], table.shape[1]), np.nan)
    for leg in range(table.shape[1]):
        _, touchdowns = step_events(table[:, leg])
        index, phase = _phases_within_cycles(touchdowns, cycles)
        cycle_ids, first = np.unique(index, return_index=True)
        series[cycle_ids, leg] = phase[first]
    return cycles[:, 0] * step, series


def _reference_phases(
    contacts: np.ndarray, dt: float, reference: int
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Return the reference cycles and, per leg, the phases of all its touch-downs in them."""
    table = validate_contacts(contacts)
    validate_positive(dt, "dt")
    reference = _validate_leg_index(reference, table.shape[1], "reference")
    cycles = step_cycles(table[:, reference])
    phases = []
    for leg in range(table.shape[1]):
        _, touchdowns = step_events(table[:, leg])
        phases.append(_phases_within_cycles(touchdowns, cycles)[1])
    return cycles, phases


@dataclass(frozen=True)
class LegPhaseErrors:
    """Per-cycle deviation of each leg's touch-downs from the phases a gait prescribes.

    Attributes:
        per_cycle: ``(n_cycles, n_legs)`` error in cycles in ``[0, 0.5]`` for each complete
            reference cycle; 0.5 (the worst possible) where the leg had no touch-down
            within half a cycle of its expected time (a missed step), NaN where that
            half-cycle window reaches past either end of the recording (not measurable).
        worst: ``(n_legs,)`` largest per-cycle error of each leg; 0.5 for a leg without a
            measurable cycle or without touch-downs.
        resultant: ``(n_legs,)`` resultant length ``|mean exp(2 pi i phase)|`` of each leg's
            per-cycle touch-down phases, in ``[0, 1]``: 1 for a leg that lands at the same
            phase every cycle, near 0 for one whose phase scatters; 0 for a leg with no
            assigned touch-down.
        without_touchdowns: Indices of legs that never touch down in the recording
            (stuck in swing, or in stance from the start: neither steps).
        n_cycles: Number of complete reference cycles.
    """

    per_cycle: np.ndarray
    worst: np.ndarray
    resultant: np.ndarray
    without_touchdowns: list[int]
    n_cycles: int


def leg_phase_errors(
    contacts: np.ndarray, dt: float, expected_phases: Sequence[float], reference: int = 0
) -> LegPhaseErrors:
    """Measure each leg's touch-down phase error cycle by cycle, with its concentration.

    For every complete cycle ``[t_k, t_k+1)`` of the reference leg each leg is expected to
    touch down at ``t_k + phase * (t_k+1 - t_k)``. Its touch-down nearest that time gives
    the cycle's signed error in cycles; more than half a cycle away counts as a missed step
    with the worst error, 0.5. Searching around the expected time (instead of inside the
    reference cycle) keeps a leg whose phase jitters across 0 from losing a touch-down to
    the neighbouring cycle. A mean phase alone would hide scatter: a leg alternating 0.3
    and 0.7 averages to 0.5; here it scores 0.2 per cycle and a resultant length of 0.31.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds (the errors are ratios of times).
        expected_phases: Expected touch-down phase of each leg relative to the reference
            leg, in cycles, ``(n_legs,)``.
        reference: Index of the reference leg.

    Returns:
        A :class:`LegPhaseErrors`. Without a complete reference cycle (the reference leg
        stalls, or the recording is too short) no leg's phase can be confirmed and every
        ``worst`` is 0.5.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt``, an out-of-range
            ``reference`` or ``expected_phases`` not finite with one value per leg.
    """
    table = validate_contacts(contacts)
    validate_positive(dt, "dt")
    reference = _validate_leg_index(reference, table.shape[1], "reference")
    expected = np.asarray(expected_phases, dtype=float)
    if expected.shape != (table.shape[1],) or not np.all(np.isfinite(expected)):
        raise ValueError(
            f"expected_phases must hold {table.shape[1]} finite phases (one per leg), "
            f"got {expected_phases!r}"
        )
    cycles = step_cycles(table[:, reference]).astype(float)
    touchdowns = [step_events(table[:, leg])[1] for leg in range(table.shape[1])]
    signed = np.column_stack(
        [_signed_touchdown_errors(cycles, touchdowns[leg], expected[leg], table.shape[0])
         for leg in range(table.shape[1])]
    ).reshape(cycles.shape[0], table.shape[1])
    per_cycle = np.minimum(np.abs(signed), 0.5)
    assigned = np.abs(signed) <= 0.5
    phases = np.exp(2j * np.pi * (expected + np.where(assigned, signed, 0.0)))
    counts = assigned.sum(axis=0)
    resultant = np.abs(np.where(assigned, phases, 0.0).sum(axis=0)) / np.maximum(counts, 1)
    measurable = np.isfinite(per_cycle).any(axis=0)
    worst = np.full(table.shape[1], 0.5)
    if measurable.any():
        worst[measurable] = np.nanmax(per_cycle[:, measurable], axis=0)
    return LegPhaseErrors(
        per_cycle=per_cycle,
        worst=worst,
        resultant=resultant,
        without_touchdowns=[leg for leg in range(table.shape[1]) if touchdowns[leg].size == 0],
        n_cycles=int(cycles.shape[0]),
    )


def _signed_touchdown_errors(
    cycles: np.ndarray, touchdowns: np.ndarray, phase: float, n_samples: int
) -> np.ndarray:
    """Signed error in cycles of the touch-down nearest each cycle's expected time.

    Infinite where the leg has no touch-down at all; NaN where the half-cycle search
    window leaves the recording (sample 0 can hold no touch-down event).
    """
    starts, periods = cycles[:, 0], cycles[:, 1] - cycles[:, 0]
    expected_times = starts + _wrap_phase(phase) * periods
    if touchdowns.size == 0:
        errors = np.full(cycles.shape[0], np.inf)
    else:
        offsets = (touchdowns[None, :] - expected_times[:, None]) / periods[:, None]
        errors = offsets[np.arange(cycles.shape[0]), np.argmin(np.abs(offsets), axis=1)]
    outside = (expected_times - 0.5 * periods < 1) | (expected_times + 0.5 * periods > n_samples)
    return np.where(outside, np.nan, errors)


# --------------------------------------------------------------------------- coordination


def tcs_episodes(
    contacts: np.ndarray, dt: float, groups: Sequence[Sequence[int]] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Return the tripod coordination strength of every swing episode, in time order.

    The same episodes as :func:`tcs_episode_records`, without the flag that says which
    were scored 0 because a leg did not swing.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds (scales the episode times only).
        groups: Leg-index groups, at least two legs each; None: the hexapod tripods (six
            legs only).

    Returns:
        ``(times, values)``: episode start times in seconds and TCS values in ``[0, 1]``,
        both ``(n_episodes,)``, sorted by time.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or invalid ``groups``.
    """
    times, values, _ = tcs_episode_records(contacts, dt, groups)
    return times, values


def tcs_episode_records(
    contacts: np.ndarray, dt: float, groups: Sequence[Sequence[int]] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return every TCS episode: start time, value, and whether a leg failed to swing.

    Definition (Wosnitza et al. 2013, J Exp Biol 216:480, p. 483): for one swing episode of
    a leg group, ``t1`` is the time from the earliest lift-off to the latest touch-down of
    the group's legs and ``t2`` the time during which all of them are in swing together;
    ``TCS = t2 / t1``, 1 for a perfect tripod. When a leg of the group does not swing in
    the episode, no time has all legs in swing, so ``t2 = 0`` and the episode scores 0: a
    missed step is a coordination failure, never a reason to leave the episode out. (The
    definition as restated in the FlyDiscoAnalysis implementation
    ``locomotion/compute_TCS.m``; that code drops episodes with ``t2`` under one frame,
    which this one scores 0.)

    Episodes of a group are the complete step cycles ``[touch-down, next touch-down)`` of
    its *reference* leg: the group member with the most complete cycles (the first listed,
    i.e. the front leg for the default tripods, on a tie). Taking the most-stepping member
    means a leg that stalls or skips steps, the first-listed leg included, leaves cycles of
    another leg without its swing, and those score 0. Every other leg contributes its
    complete swing lifting off inside the cycle (if several, the one overlapping the
    reference's swing most). An episode is left out only when the recording ends during a
    swing that lifted off in it (the episode is incomplete, not failed).

    A group can also fall silent as a whole while the body keeps stepping. Every complete
    cycle of the body's most-stepping leg (the *pacemaker*) that overlaps no reference
    cycle of the group counts as one more episode of that group scored 0; the first and
    last pacemaker cycles are exempt when the group has cycles at all, since the ends of
    the recording can cut a group's cycle there.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds (scales the episode times only).
        groups: Leg-index groups, at least two legs each; None: the hexapod tripods (six
            legs only).
            For a quadruped trot use e.g. the diagonal pairs.

    Returns:
        ``(times, values, skipped)``: episode start times in seconds (earliest lift-off, or
        the cycle start for an episode with a missing swing), TCS values in ``[0, 1]`` and
        a bool array, True for episodes scored 0 because a leg did not swing; all
        ``(n_episodes,)``, sorted by time.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or invalid ``groups``.
    """
    table = validate_contacts(contacts)
    step = validate_positive(dt, "dt")
    checked = _validate_groups(groups, table.shape[1])
    swings = [swing_intervals(table[:, leg]) for leg in range(table.shape[1])]
    cycles = [step_cycles(table[:, leg]) for leg in range(table.shape[1])]
    pacemaker = max(range(table.shape[1]), key=lambda leg: (cycles[leg].shape[0], -leg))
    records: list[tuple[int, float, bool]] = []
    for group in checked:
        reference = max(group, key=lambda leg: (cycles[leg].shape[0], -group.index(leg)))
        records += _group_records(table, group, reference, cycles[reference], swings)
        records += _silent_group_records(cycles[reference], cycles[pacemaker])
    if not records:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)
    starts = np.array([start for start, _, _ in records]) * step
    values = np.array([value for _, value, _ in records])
    skipped = np.array([missed for _, _, missed in records], dtype=bool)
    order = np.argsort(starts, kind="stable")
    return starts[order], values[order], skipped[order]


def _group_records(
    table: np.ndarray,
    group: list[int],
    reference: int,
    reference_cycles: np.ndarray,
    swings: list[np.ndarray],
) -> list[tuple[int, float, bool]]:
    """Score each reference cycle: ``(start sample, TCS, scored 0 for a missing swing)``."""
    records = []
    for start, end in reference_cycles:
        chosen = [_swing_in_cycle(swings[leg], start, end, swings[reference]) for leg in group]
        missing = [leg for leg, swing in zip(group, chosen, strict=True) if swing is None]
        if any(_swing_cut_by_recording_end(table[:, leg], start, end) for leg in missing):
            continue
        if missing:
            records.append((int(start), 0.0, True))
            continue
        bounds = np.array(chosen)
        records.append((int(bounds[:, 0].min()), _episode_tcs(bounds[:, 0], bounds[:, 1]), False))
    return records


def _silent_group_records(
    reference_cycles: np.ndarray, pacemaker_cycles: np.ndarray
) -> list[tuple[int, float, bool]]:
    """Zero-scored episodes for the pacemaker's cycles in which the group did not cycle."""
    candidates = pacemaker_cycles
    if reference_cycles.shape[0] > 0:
        candidates = pacemaker_cycles[1:-1]
    records = []
    for start, end in candidates:
        overlaps = (reference_cycles[:, 0] < end) & (reference_cycles[:, 1] > start)
        if not np.any(overlaps):
            records.append((int(start), 0.0, True))
    return records


def _swing_cut_by_recording_end(column: np.ndarray, start: int, end: int) -> bool:
    """Whether the leg lifts off in ``[start, end)`` and is still in swing when recording ends."""
    liftoffs, touchdowns = step_events(column)
    in_cycle = liftoffs[(liftoffs >= start) & (liftoffs < end)]
    return in_cycle.size > 0 and (touchdowns.size == 0 or touchdowns[-1] < in_cycle[-1])


def _swing_in_cycle(
    leg_swings: np.ndarray, start: int, end: int, reference_swings: np.ndarray
) -> np.ndarray | None:
    """Pick the leg's swing lifting off in ``[start, end)``, preferring most reference overlap."""
    candidates = leg_swings[(leg_swings[:, 0] >= start) & (leg_swings[:, 0] < end)]
    if candidates.shape[0] == 0:
        return None
    if candidates.shape[0] == 1:
        return candidates[0]
    # The reference's own swing in this cycle is the one that ends at the cycle's end.
    own = reference_swings[reference_swings[:, 1] == end][0]
    overlap = np.minimum(candidates[:, 1], own[1]) - np.maximum(candidates[:, 0], own[0])
    return candidates[int(np.argmax(overlap))]


def _episode_tcs(onsets: np.ndarray, offsets: np.ndarray) -> float:
    """TCS of one episode: all-in-swing time over first lift-off to last touch-down."""
    together = max(0.0, float(offsets.min() - onsets.max()))
    envelope = float(offsets.max() - onsets.min())
    return together / envelope


def tripod_coordination_strength(
    contacts: np.ndarray, dt: float, groups: Sequence[Sequence[int]] | None = None
) -> float:
    """Return the mean tripod coordination strength (TCS) over all episodes of all groups.

    See :func:`tcs_episode_records` for the definition (Wosnitza et al. 2013) and how swing
    episodes are grouped. 1 means every group's legs swing exactly together; an episode in
    which a leg does not swing counts as 0.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds.
        groups: Leg-index groups; None: the hexapod tripods ``((0, 4, 2), (3, 1, 5))`` (six
            legs only).

    Returns:
        Mean TCS in ``[0, 1]``, or NaN when there is no episode at all (no grouped leg
        completed a step cycle, e.g. the recording is shorter than one step cycle or no
        leg steps); NaN is data-dependent, not an error.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or invalid ``groups``.
    """
    return tcs_summary(contacts, dt, groups)["tcs"]


def tcs_summary(
    contacts: np.ndarray, dt: float, groups: Sequence[Sequence[int]] | None = None
) -> dict[str, float | int]:
    """Return the mean TCS with the number of episodes behind it.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds.
        groups: Leg-index groups; None: the hexapod tripods (six legs only).

    Returns:
        ``{"tcs": mean TCS (NaN without episodes), "tcs_episodes": number of episodes,
        "tcs_skipped": number of those scored 0 because a leg did not swing}``.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or invalid ``groups``.
    """
    _, values, skipped = tcs_episode_records(contacts, dt, groups)
    return {
        "tcs": float(values.mean()) if values.size else float("nan"),
        "tcs_episodes": int(values.size),
        "tcs_skipped": int(np.count_nonzero(skipped)),
    }


def max_legs_in_swing(contacts: np.ndarray) -> int:
    """Return the largest number of legs simultaneously in swing at any sample.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.

    Returns:
        An integer in ``[0, n_legs]``.
    """
    table = validate_contacts(contacts)
    return int(np.max(np.count_nonzero(~table, axis=1)))


# --------------------------------------------------------------------------- body motion


def roll_pitch_yaw(quat: np.ndarray) -> np.ndarray:
    """Convert MuJoCo quaternions to roll, pitch, yaw angles.

    Uses the ZYX (aerospace, intrinsic yaw-pitch-roll) convention: the body orientation is
    ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``. Roll and yaw are in ``(-pi, pi]``, pitch in
    ``[-pi/2, pi/2]``. Quaternions are normalised first.

    Args:
        quat: Float array ``(T, 4)`` as ``(w, x, y, z)``.

    Returns:
        Float array ``(T, 3)`` of ``(roll, pitch, yaw)`` in radians (yaw not unwrapped).

    Raises:
        ValueError: If ``quat`` does not have shape ``(T, 4)`` or has a zero row.
    """
    w, x, y, z = _validate_quat(quat).T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    # Clip: rounding can push the sine just past +-1 at gimbal lock.
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack((roll, pitch, yaw))


def heading_series(quat: np.ndarray) -> np.ndarray:
    """Return the body's yaw over time, unwrapped so turns accumulate past +-pi.

    Unwrapping assumes the yaw changes by less than pi between samples.

    Args:
        quat: Float array ``(T, 4)`` as ``(w, x, y, z)``.

    Returns:
        Float array ``(T,)`` in radians.
    """
    return np.unwrap(roll_pitch_yaw(quat)[:, 2])


def heading_drift_deg(quat: np.ndarray) -> float:
    """Return the final minus the initial (unwrapped) yaw, in degrees; positive = left turn.

    Args:
        quat: Float array ``(T, 4)`` as ``(w, x, y, z)``.

    Returns:
        Heading change in degrees.
    """
    yaw = heading_series(quat)
    return float(np.degrees(yaw[-1] - yaw[0]))


def initial_heading(quat: np.ndarray) -> np.ndarray:
    """Return the body's initial forward direction (local +x) as a unit vector in world xy.

    Args:
        quat: Float array ``(T, 4)`` as ``(w, x, y, z)``; only the first row is used.

    Returns:
        Float array ``(2,)``.
    """
    yaw = roll_pitch_yaw(quat)[0, 2]
    return np.array([np.cos(yaw), np.sin(yaw)])


def forward_speed(
    com: np.ndarray, times_or_dt: float | np.ndarray, heading: np.ndarray | None = None
) -> float:
    """Return the mean speed along a heading, from net displacement over the duration.

    Using the net displacement (not the path length) means sideways sway and back-and-forth
    motion do not count as progress.

    Args:
        com: Float array ``(T, 3)``, body position in metres, T >= 2.
        times_or_dt: Sample interval in seconds, or the sample times ``(T,)``.
        heading: Unit vector in the xy-plane, shape ``(2,)`` or ``(3,)`` with zero z. Pass
            ``initial_heading(quat)`` for the body's initial heading. None measures along the
            net xy displacement itself (the straight-line xy speed).

    Returns:
        Speed in m/s; negative when moving backwards along ``heading``.

    Raises:
        ValueError: On malformed ``com``, ``times_or_dt`` or ``heading``.
    """
    positions = _validate_com(com)
    duration = _duration(times_or_dt, positions.shape[0])
    displacement = positions[-1, :2] - positions[0, :2]
    if heading is None:
        return float(np.linalg.norm(displacement) / duration)
    return float(displacement @ _validate_heading(heading) / duration)


def _validate_heading(heading: np.ndarray) -> np.ndarray:
    """Return a heading as a unit ``(2,)`` xy vector, or raise ValueError."""
    vector = np.asarray(heading, dtype=float)
    if vector.shape == (3,) and abs(vector[2]) < 1e-9:
        vector = vector[:2]
    if vector.shape != (2,) or not np.all(np.isfinite(vector)):
        raise ValueError(
            f"heading must be a unit vector of shape (2,) or (3,) with zero z, got {heading!r}"
        )
    if abs(np.linalg.norm(vector) - 1.0) > 1e-6:
        raise ValueError(f"heading must have unit length, got norm {np.linalg.norm(vector):.6g}")
    return vector


def speed_body_lengths(speed: float, body_length: float) -> float:
    """Convert a speed in m/s to body lengths per second.

    Args:
        speed: Speed in m/s.
        body_length: Body length in metres, > 0.

    Returns:
        Speed in body lengths per second.
    """
    return float(speed) / validate_positive(body_length, "body_length")


def rms_deg(angles: np.ndarray, about_mean: bool = False) -> float | np.ndarray:
    """Return the root-mean-square of angles over time, in degrees.

    Args:
        angles: Angles in radians, ``(T,)`` or ``(T, k)``; the RMS is taken over axis 0.
        about_mean: If True, subtract the mean first (the RMS deviation, i.e. the standard
            deviation); if False, the RMS about zero (e.g. about level for roll and pitch).

    Returns:
        A float for 1-D input, else an array ``(k,)``.

    Raises:
        ValueError: If ``angles`` is empty, not 1-D/2-D or not finite.
    """
    values = np.asarray(angles, dtype=float)
    if values.ndim not in (1, 2) or values.shape[0] < 1:
        raise ValueError(f"angles must have shape (T,) or (T, k) with T >= 1, got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError("angles must contain only finite values")
    if about_mean:
        values = values - values.mean(axis=0)
    rms = np.degrees(np.sqrt(np.mean(values**2, axis=0)))
    return float(rms) if rms.ndim == 0 else rms


def attitude_summary(roll: np.ndarray, pitch: np.ndarray) -> dict[str, float]:
    """Summarise body roll and pitch: RMS about level, RMS about the mean, and mean tilt.

    The RMS about level mixes a constant tilt with oscillation; the RMS about the mean
    (the standard deviation) is the oscillation alone and the mean is the tilt alone, so
    ``rms_about_level**2 == rms_about_mean**2 + mean**2``.

    Args:
        roll: Roll angles in radians, ``(T,)``.
        pitch: Pitch angles in radians, ``(T,)``.

    Returns:
        Dict with ``rms_roll_deg``, ``rms_pitch_deg`` (about level),
        ``rms_roll_about_mean_deg``, ``rms_pitch_about_mean_deg``, ``mean_roll_deg`` and
        ``mean_pitch_deg``, all in degrees.

    Raises:
        ValueError: If an input is empty, not 1-D or not finite.
    """
    angles = {"roll": _validate_series(roll, "roll"), "pitch": _validate_series(pitch, "pitch")}
    summary: dict[str, float] = {}
    for name, values in angles.items():
        summary[f"rms_{name}_deg"] = rms_deg(values)
    for name, values in angles.items():
        summary[f"rms_{name}_about_mean_deg"] = rms_deg(values, about_mean=True)
    for name, values in angles.items():
        summary[f"mean_{name}_deg"] = float(np.degrees(values.mean()))
    return summary


# --------------------------------------------------------------------------- falls


def body_up_z(quat: np.ndarray) -> np.ndarray:
    """Return the world z component of the body's local z axis, ``1 - 2 (x^2 + y^2)``.

    Args:
        quat: Float array ``(T, 4)`` as ``(w, x, y, z)``; normalised first.

    Returns:
        Float array ``(T,)`` in ``[-1, 1]``: 1 upright, 0 on its side, -1 upside down.
    """
    _, x, y, _ = _validate_quat(quat).T
    return 1.0 - 2.0 * (x * x + y * y)


def count_falls(
    com_z: np.ndarray, up_z: np.ndarray, min_height: float, max_tilt_deg: float = 60.0
) -> int:
    """Count fall events: rising edges of "too low or tilted too far".

    The body is fallen while ``com_z < min_height`` or its up axis is tilted more than
    ``max_tilt_deg`` from vertical (``up_z < cos(max_tilt_deg)``). Each transition into that
    state is one fall, so a body that stays down counts once and one that recovers and
    falls again counts twice. A recording that starts fallen counts that as one fall.

    Args:
        com_z: Body height in metres, ``(T,)``.
        up_z: World z of the body z axis, ``(T,)`` (see :func:`body_up_z`).
        min_height: Height threshold in metres (``-inf`` disables the height test).
        max_tilt_deg: Tilt threshold in degrees, in ``(0, 180]``.

    Returns:
        Number of falls.

    Raises:
        ValueError: If the series differ in length, are not finite, or a threshold is
            invalid.
    """
    heights = _validate_series(com_z, "com_z")
    ups = _validate_series(up_z, "up_z")
    if ups.shape != heights.shape:
        raise ValueError(f"up_z must have the same shape as com_z {heights.shape}, got {ups.shape}")
    if (
        not isinstance(min_height, int | float | np.number)
        or np.isnan(min_height)
        or (min_height == np.inf)
    ):
        raise ValueError(f"min_height must be a finite number or -inf, got {min_height!r}")
    if not 0 < max_tilt_deg <= 180:
        raise ValueError(f"max_tilt_deg must be in (0, 180], got {max_tilt_deg!r}")
    # The margin keeps a tilt of exactly max_tilt_deg upright: cos(60 deg) rounds above 0.5.
    tilted = ups < np.cos(np.radians(max_tilt_deg)) - 1e-12
    fallen = (heights < min_height) | tilted
    return int(fallen[0]) + int(np.count_nonzero(fallen[1:] & ~fallen[:-1]))


# --------------------------------------------------------------------------- summary


def gait_summary(
    contacts: np.ndarray,
    com: np.ndarray,
    quat: np.ndarray,
    dt: float,
    body_length: float,
    *,
    warmup_s: float = 0.0,
    min_height: float | None = None,
    max_tilt_deg: float = 60.0,
    groups: Sequence[Sequence[int]] | None = None,
    reference: int = 0,
    min_run_s: float = 0.0,
    expected_phases: Sequence[float] | None = None,
) -> dict[str, float | int | list[float] | list[int]]:
    """Summarise a run's gait and body motion as a plain dict.

    The first ``warmup_s`` seconds are discarded from every series before any metric is
    computed. Speed is measured along the body's heading at the end of the warm-up.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        com: Float array ``(T, 3)``, body position in metres.
        quat: Float array ``(T, 4)``, body orientation ``(w, x, y, z)``.
        dt: Sample interval in seconds.
        body_length: Body length in metres, for the speed in body lengths per second.
        warmup_s: Seconds to discard from the start.
        min_height: Fall height threshold in metres; None counts falls by tilt only.
        max_tilt_deg: Fall tilt threshold in degrees.
        groups: Leg groups for the TCS; None: the hexapod tripods (six legs only).
        reference: Reference leg for the phases.
        min_run_s: Stance and swing runs shorter than this are contact chatter
            and are removed before the gait metrics (see :func:`debounce_contacts`).
        expected_phases: The touch-down phase each leg should keep relative to
            ``reference``, ``(n_legs,)``; when given, the phase-error keys are added.

    Returns:
        Dict with keys ``duration_s``, ``tcs`` (NaN without an episode), ``tcs_episodes``
        and ``tcs_skipped`` (see :func:`tcs_summary`), ``duty_factor`` and ``leg_phases``
        (lists, one per leg), ``max_legs_in_swing``, ``speed_m_s``, ``speed_bl_s``,
        ``heading_drift_deg``, the attitude keys of :func:`attitude_summary`
        (``rms_roll_deg`` and ``rms_pitch_deg`` about level, ``rms_roll_about_mean_deg``,
        ``rms_pitch_about_mean_deg``, ``mean_roll_deg``, ``mean_pitch_deg``) and ``falls``.
        With ``expected_phases`` also (see :func:`leg_phase_errors`):
        ``max_leg_phase_error`` (worst per-cycle error of any leg), ``leg_phase_error``
        (each leg's worst per-cycle error), ``leg_phase_resultant`` (each leg's resultant
        length), ``legs_without_touchdowns`` (leg indices) and ``phase_cycles`` (reference
        cycles measured).

    Raises:
        ValueError: On malformed or mismatched inputs, or a warm-up that leaves fewer than
            two samples.
    """
    contacts, com, quat = _trim_warmup(contacts, com, quat, dt, warmup_s)
    if not np.isfinite(min_run_s) or min_run_s < 0:
        raise ValueError(f"min_run_s must be a finite number >= 0, got {min_run_s!r}")
    contacts = debounce_contacts(contacts, max(1, int(round(min_run_s / dt))))
    rpy = roll_pitch_yaw(quat)
    speed = forward_speed(com, dt, initial_heading(quat))
    height = -np.inf if min_height is None else min_height
    phase_keys = {} if expected_phases is None else _phase_error_keys(
        leg_phase_errors(contacts, dt, expected_phases, reference)
    )
    return phase_keys | {
        "duration_s": (contacts.shape[0] - 1) * dt,
        **tcs_summary(contacts, dt, groups),
        "duty_factor": duty_factor(contacts).tolist(),
        "leg_phases": leg_phases(contacts, dt, reference).tolist(),
        "max_legs_in_swing": max_legs_in_swing(contacts),
        "speed_m_s": speed,
        "speed_bl_s": speed_body_lengths(speed, body_length),
        "heading_drift_deg": heading_drift_deg(quat),
        **attitude_summary(rpy[:, 0], rpy[:, 1]),
        "falls": count_falls(com[:, 2], body_up_z(quat), height, max_tilt_deg),
    }


def _phase_error_keys(errors: LegPhaseErrors) -> dict[str, float | int | list[float] | list[int]]:
    """The gait-summary entries of a :class:`LegPhaseErrors`."""
    return {
        "max_leg_phase_error": float(errors.worst.max()),
        "leg_phase_error": errors.worst.tolist(),
        "leg_phase_resultant": errors.resultant.tolist(),
        "legs_without_touchdowns": errors.without_touchdowns,
        "phase_cycles": errors.n_cycles,
    }


def debounce_contacts(contacts: np.ndarray, min_samples: int) -> np.ndarray:
    """Remove stance and swing runs shorter than ``min_samples`` (contact chatter).

    A foot that touches down often bounces for a sample or two, and a foot that
    drags may lose contact for as long. Those runs would count as steps and
    distort cycles and phases. The shortest interior run below ``min_samples``
    is flipped (merging it with its neighbours), again and again until none is
    left, so a blip next to a short gap is resolved the way the longer runs
    around it say. Runs at the start or end of the recording are kept as they
    are (their true length is unknown).

    Args:
        contacts: Bool array ``(T, n_legs)``.
        min_samples: Shortest run kept, in samples (1 keeps everything).

    Returns:
        A new bool array ``(T, n_legs)``.

    Raises:
        ValueError: On malformed contacts or ``min_samples < 1``.
    """
    table = validate_contacts(contacts).copy()
    if isinstance(min_samples, bool) or not isinstance(min_samples, int | np.integer):
        raise ValueError(f"min_samples must be an integer >= 1, got {min_samples!r}")
    if min_samples < 1:
        raise ValueError(f"min_samples must be an integer >= 1, got {min_samples!r}")
    for leg in range(table.shape[1]):
        column = table[:, leg]
        while True:
            change = np.flatnonzero(np.diff(column.astype(np.int8))) + 1
            if change.size < 2:
                break
            # Interior runs only: run k spans change[k-1]..change[k].
            lengths = np.diff(change)
            # Ties go to stance blips: a lone short contact is the likelier artefact.
            is_swing = ~column[change[:-1]]
            shortest = int(np.lexsort((is_swing, lengths))[0])
            if lengths[shortest] >= min_samples:
                break
            start, end = change[shortest], change[shortest + 1]
            column[start:end] = ~column[start:end]
    return table


def _trim_warmup(
    contacts: np.ndarray, com: np.ndarray, quat: np.ndarray, dt: float, warmup_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check that the series share a length and drop the first ``warmup_s`` seconds."""
    table = validate_contacts(contacts)
    positions = _validate_com(com)
    orientations = _validate_quat(quat)
    step = validate_positive(dt, "dt")
    if not table.shape[0] == positions.shape[0] == orientations.shape[0]:
        raise ValueError(
            f"contacts, com and quat must have the same length T, got {table.shape[0]}, "
            f"{positions.shape[0]} and {orientations.shape[0]}"
        )
    if not np.isfinite(warmup_s) or warmup_s < 0:
        raise ValueError(f"warmup_s must be a finite number >= 0, got {warmup_s!r}")
    first = int(round(warmup_s / step))
    if table.shape[0] - first < 2:
        raise ValueError(
            f"warmup_s={warmup_s} leaves {table.shape[0] - first} samples of "
            f"{table.shape[0]}; at least 2 are needed"
        )
    return table[first:], positions[first:], orientations[first:]
