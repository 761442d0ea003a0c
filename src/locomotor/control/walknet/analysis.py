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


def fit_to_reference(
    events: list[tuple[float, int, int]],
    times: np.ndarray,
    joint_pos: np.ndarray,
    reference: LegReference,
    t_start: float,
) -> dict[str, object]:
    """RMS error and correlation of the joint traces against the time-warped reference.

    Args:
        events: The controller's event log.
        times: (T,) sample times, s.
        joint_pos: (T, 18) joint angles, rad.
        reference: The reference the networks were tuned to.
        t_start: Samples before this time are skipped.

    Returns:
        ``rms_error_deg`` per joint (ThC, CTr, FTi, over all legs) and per leg and joint,
        and ``coxa_correlation`` per leg.
    """
    share = reference_cycle_share(events, times, reference.path.phase_starts())
    keep = (times >= t_start) & np.isfinite(share).all(axis=1)
    if keep.sum() < 10:
        return {"rms_error_deg": None, "coxa_correlation": None}
    angles = joint_pos[keep].reshape(-1, N_LEGS, N_JOINTS)
    expected = np.empty_like(angles)
    for leg in range(N_LEGS):
        expected[:, leg] = reference.at(share[keep, leg])[:, leg]
    error = np.degrees(angles - expected)
    per_leg = np.sqrt((error**2).mean(axis=0))  # (6, 3)
    per_joint = np.sqrt((error**2).mean(axis=(0, 1)))  # (3,)
    correlation = [
        float(np.corrcoef(angles[:, leg, 0], expected[:, leg, 0])[0, 1]) for leg in range(N_LEGS)
    ]
    return {
        "rms_error_deg": per_joint.tolist(),
        "rms_error_deg_per_leg": per_leg.tolist(),
        "coxa_correlation": correlation,
    }
