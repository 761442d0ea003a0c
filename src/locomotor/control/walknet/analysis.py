"""Measures of a Walknet run from its event log: leg phases, drift, fit to the reference."""

from __future__ import annotations

import numpy as np

from locomotor.control.walknet.reference import EARLY_STANCE, N_JOINTS, N_LEGS, LegReference

TRIPOD_PHASES = np.array([0.0, 0.5, 0.0, 0.5, 0.0, 0.5])
"""Stance-onset phase of each leg relative to L1 in a tripod (L1, L3, R2 together)."""


def stance_onsets(events: list[tuple[float, int, int]]) -> list[np.ndarray]:
    """Times each leg entered early stance (its step-cycle starts), s."""
    log = np.array(events, dtype=float).reshape(-1, 3)
    return [log[(log[:, 1] == leg) & (log[:, 2] == EARLY_STANCE), 0] for leg in range(N_LEGS)]


def phase_series(
    events: list[tuple[float, int, int]], t_start: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Every leg's stance-onset phase within each cycle of L1, after ``t_start``.

    Returns:
        ``(times, phases)``: (K,) start of each L1 cycle, s; (K, 6) phase in cycles, NaN
        where a leg did not start stance within that cycle.
    """
    onsets = stance_onsets(events)
    ref = onsets[0][onsets[0] >= t_start]
    phases = np.full((max(len(ref) - 1, 0), N_LEGS), np.nan)
    for k in range(len(ref) - 1):
        start, end = ref[k], ref[k + 1]
        for leg in range(N_LEGS):
            inside = onsets[leg][(onsets[leg] >= start) & (onsets[leg] < end)]
            if inside.size:
                phases[k, leg] = (inside[0] - start) / (end - start)
    return ref[:-1], phases


def tripod_error(phases: np.ndarray) -> np.ndarray:
    """(K, 6) distance of each leg's phase from the tripod's, cycles in [0, 0.5]."""
    return np.abs((phases - TRIPOD_PHASES + 0.5) % 1.0 - 0.5)


def phase_drift(phases: np.ndarray, cycles: int = 3) -> float:
    """Largest change of a leg's phase (unwrapped) from the first to the last cycles, cycles."""
    drift = 0.0
    for leg in range(1, N_LEGS):
        series = phases[:, leg]
        series = series[np.isfinite(series)]
        if series.size < 2 * cycles:
            continue
        unwrapped = np.unwrap(2 * np.pi * series) / (2 * np.pi)
        drift = max(drift, abs(unwrapped[-cycles:].mean() - unwrapped[:cycles].mean()))
    return float(drift)


def reference_cycle_share(
    events: list[tuple[float, int, int]], times: np.ndarray, starts: np.ndarray
) -> np.ndarray:
    """(T, 6) where each leg is in the reference cycle at ``times``, by its phase events.

    Within a phase the share runs linearly from the phase's start to its end in the
    reference (``starts``, from :meth:`TipPath.phase_starts`); NaN before the first event
    and after the last.
    """
    log = np.array(events, dtype=float).reshape(-1, 3)
    out = np.full((times.size, N_LEGS), np.nan)
    for leg in range(N_LEGS):
        mine = log[(log[:, 1] == leg) & (log[:, 2] < 4)]
        for (t0, _, p), (t1, _, _) in zip(mine[:-1], mine[1:], strict=True):
            inside = (times >= t0) & (times < t1)
            p = int(p)
            out[inside, leg] = starts[p] + (times[inside] - t0) / (t1 - t0) * (
                starts[p + 1] - starts[p]
            )
    return out


def _fit_scores(angles: np.ndarray, expected: np.ndarray, suffix: str) -> dict[str, object]:
    """RMS errors (per joint over all legs, per leg and joint), deg, and coxa correlations."""
    error = np.degrees(angles - expected)
    per_leg = np.sqrt((error**2).mean(axis=0))  # (6, 3)
    per_joint = np.sqrt((error**2).mean(axis=(0, 1)))  # (3,)
    correlation = [
        float(np.corrcoef(angles[:, leg, 0], expected[:, leg, 0])[0, 1]) for leg in range(N_LEGS)
    ]
    return {
        f"rms_error_deg_{suffix}": per_joint.tolist(),
        f"rms_error_deg_per_leg_{suffix}": per_leg.tolist(),
        f"coxa_correlation_{suffix}": correlation,
    }


def fit_to_reference(
    events: list[tuple[float, int, int]],
    times: np.ndarray,
    joint_pos: np.ndarray,
    reference: LegReference,
    t_start: float,
) -> dict[str, object]:
    """RMS error and correlation of the joint traces against the phase-aligned reference.

    The reference is time-warped by the network's own phase events: each phase of each
    leg is stretched onto the time between the leg's events that start and end it. Timing
    errors (a phase too long, a cycle late) are aligned away; what is left is the shape
    of the joint motion within each phase. :func:`fit_to_uniform_reference` keeps them.

    Args:
        events: The controller's event log.
        times: (T,) sample times, s.
        joint_pos: (T, 18) joint angles, rad.
        reference: The reference the networks were tuned to.
        t_start: Samples before this time are skipped.

    Returns:
        ``rms_error_deg_phase_aligned`` per joint (ThC, CTr, FTi, over all legs),
        ``rms_error_deg_per_leg_phase_aligned`` per leg and joint, and
        ``coxa_correlation_phase_aligned`` per leg (None without 10 samples to compare).
    """
    share = reference_cycle_share(events, times, reference.path.phase_starts())
    keep = (times >= t_start) & np.isfinite(share).all(axis=1)
    if keep.sum() < 10:
        return {"rms_error_deg_phase_aligned": None, "coxa_correlation_phase_aligned": None}
    angles = joint_pos[keep].reshape(-1, N_LEGS, N_JOINTS)
    expected = np.empty_like(angles)
    for leg in range(N_LEGS):
        expected[:, leg] = reference.at(share[keep, leg])[:, leg]
    return _fit_scores(angles, expected, "phase_aligned")


def mean_step_period(events: list[tuple[float, int, int]], t_start: float) -> float | None:
    """Mean step period after ``t_start``, s: stance-onset cycles of all legs pooled.

    Each leg contributes the time from its first to its last stance onset after
    ``t_start`` and the number of cycles in between; the period is their total time over
    their total count (None with no complete cycle).
    """
    span, cycles = 0.0, 0
    for onsets in stance_onsets(events):
        mine = onsets[onsets >= t_start]
        if mine.size >= 2:
            span += float(mine[-1] - mine[0])
            cycles += mine.size - 1
    return span / cycles if cycles else None


def _best_offset(
    base: np.ndarray, angles: np.ndarray, reference: LegReference, leg: int
) -> tuple[float, np.ndarray]:
    """Constant cycle offset that best fits one leg's (T, 3) angles at shares ``base``.

    A grid of 100 offsets over the cycle, then two finer grids around the best one.
    """
    grid_tau = np.concatenate([reference.tau, [1.0]])
    values = np.concatenate([reference.joints[:, leg], reference.joints[:1, leg]], axis=0)

    def at(offset: float) -> np.ndarray:  # this leg's joints only (``reference.at``: all)
        tau = np.mod(base + offset, 1.0)
        return np.stack([np.interp(tau, grid_tau, values[:, j]) for j in range(N_JOINTS)], 1)

    grid, step = np.arange(100) / 100, 0.01
    for _ in range(3):
        errors = [float(((angles - at(offset)) ** 2).sum()) for offset in grid]
        best = float(grid[int(np.argmin(errors))])
        grid = best + step * np.linspace(-1.0, 1.0, 21)
        step *= 0.1
    return best % 1.0, at(best)


def fit_to_uniform_reference(
    times: np.ndarray,
    joint_pos: np.ndarray,
    reference: LegReference,
    period_s: float,
    t_start: float,
) -> dict[str, object]:
    """RMS error and correlation of the joint traces against a uniformly timed reference.

    The reference cycle is stretched by one constant factor onto ``period_s`` (the walk's
    mean step period, :func:`mean_step_period`) and shifted by one constant phase offset
    per leg, the one that fits that leg's three joints best; no cycle is warped on its
    own. A cycle that comes late, a phase that is too long and a drift of the rhythm all
    count as error here, unlike in :func:`fit_to_reference`.

    Args:
        times: (T,) sample times, s.
        joint_pos: (T, 18) joint angles, rad.
        reference: The reference the networks were tuned to.
        period_s: The constant step period to stretch the reference onto, s.
        t_start: Samples before this time are skipped.

    Returns:
        ``rms_error_deg_uniform`` per joint (ThC, CTr, FTi, over all legs),
        ``rms_error_deg_per_leg_uniform`` per leg and joint, ``coxa_correlation_uniform``
        per leg, and ``phase_offset_uniform``, each leg's best offset, cycles in [0, 1)
        (all None without 10 samples to compare).

    Raises:
        ValueError: If ``period_s`` is not a positive number.
    """
    if not (isinstance(period_s, int | float) and np.isfinite(period_s) and period_s > 0):
        raise ValueError(f"period_s = {period_s!r}: expected a step period in s > 0")
    keep = times >= t_start
    if keep.sum() < 10:
        return {"rms_error_deg_uniform": None, "coxa_correlation_uniform": None,
                "phase_offset_uniform": None}
    angles = joint_pos[keep].reshape(-1, N_LEGS, N_JOINTS)
    base = (times[keep] - times[keep][0]) / period_s
    expected = np.empty_like(angles)
    offsets = []
    for leg in range(N_LEGS):
        offset, expected[:, leg] = _best_offset(base, angles[:, leg], reference, leg)
        offsets.append(offset)
    return {**_fit_scores(angles, expected, "uniform"), "phase_offset_uniform": offsets}
