"""Metrics of a walk of the SNS walker: speed, heading, period, coordination, leg patterns.

:func:`walk_metrics` measures one walk after its warm-up: the gait of
:mod:`~locomotor.analysis.walk_metrics`, the turning rate and step period of the leg
networks, each leg's FTi motion in swing and stance and where in stance its load peaks
(Goldsmith et al.'s fig. 8), beside the kinematic check of the CTr reflex (fig. 3c). The
walker's signals are read by name (``stance``, ``load``), its legs and joints from the
recording.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from locomotor.analysis.gait import debounce_contacts, gait_summary, heading_series
from locomotor.analysis.legs import joint_column
from locomotor.analysis.run_end import RunEndMetrics
from locomotor.analysis.walk_metrics import GaitMetrics, RunMetrics, by_leg
from locomotor.metrics import metric

if TYPE_CHECKING:  # annotations only
    from locomotor.bodies.hexapod import HexapodSpec
    from locomotor.control.sns.ctr_reflex import CtrReflex
    from locomotor.control.sns.walker import SnsWalker
    from locomotor.sim.loop import RunResult
    from locomotor.sim.recorder import Recording


@dataclass(frozen=True, kw_only=True)
class SnsWalkMetrics(RunEndMetrics, GaitMetrics, RunMetrics):
    """What ``sns-walk-v1`` reports.

    The gait keys and the ones below up to the load peaks are measured after the warm-up,
    and are None for a run that stopped before two samples of it were recorded.

    Attributes:
        translation: The descending translation command, -1 to 1 (+ forward).
        rotation: The descending rotation command, -1 to 1 (+ turns left).
        ctr_reflex_r_squared: Coefficient of determination of each leg's CTr reflex fit,
            by leg name.
        ground_penetration_without_reflex_femur: Deepest each foot goes below the ground
            with the CTr held at rest, by leg name.
        ground_penetration_with_reflex_femur: The same with the CTr following the reflex.
        measured_from_s: Start of the measured window (the warm-up).
        n_neurons: Neurons of the walker's network.
        n_synapses: Synapses of the walker's network.
        turn_rate_deg_per_s: Change of heading over the measured window per second
            (+ left).
        step_period_s: Median time between a leg network's stance onsets, all legs.
        fti_change_in_stance_deg: Mean FTi angle change over a network stance (end minus
            start), by leg name.
        fti_change_in_swing_deg: The same over a network swing.
        load_peak_share_of_contact: Mean place of the load's peak within each ground
            contact, share of the contact (0 its start, 1 its end), by leg name.
        load_peak_share_of_network_stance: The same within each network stance.
    """

    translation: float = metric()
    rotation: float = metric()
    ctr_reflex_r_squared: dict[str, float] = metric(better="higher")
    ground_penetration_without_reflex_femur: dict[str, float] = metric(unit="femur lengths")
    ground_penetration_with_reflex_femur: dict[str, float] = metric(unit="femur lengths",
                                                                    better="lower")
    measured_from_s: float = metric(unit="s")
    n_neurons: int = metric()
    n_synapses: int = metric()
    turn_rate_deg_per_s: float | None = metric(None, unit="deg/s")
    step_period_s: float | None = metric(None, unit="s")
    fti_change_in_stance_deg: dict[str, float | None] | None = metric(None, unit="deg")
    fti_change_in_swing_deg: dict[str, float | None] | None = metric(None, unit="deg")
    load_peak_share_of_contact: dict[str, float | None] | None = metric(None)
    load_peak_share_of_network_stance: dict[str, float | None] | None = metric(None)


# The keys measured after the warm-up (None when the run stopped before it ended).
MEASURED_KEYS = (
    "speed_m_per_s", "speed_bl_per_s", "heading_drift_deg", "turn_rate_deg_per_s",
    "step_period_s", "tcs", "tcs_episodes", "tcs_skipped", "duty_factor",
    "max_legs_in_swing", "falls", "fti_change_in_stance_deg", "fti_change_in_swing_deg",
    "load_peak_share_of_contact", "load_peak_share_of_network_stance",
)


def walk_metrics(
    result: RunResult, walker: SnsWalker, reflex: CtrReflex, spec: HexapodSpec, *,
    translation: float, rotation: float, warmup_s: float, record_dt: float,
    interrupted: bool = False,
) -> SnsWalkMetrics:
    """Speed, heading, period, coordination, per-leg patterns and the reflex check.

    Everything but the reflex check and the network's size is measured after the warm-up;
    a run that stopped (went unstable) before two samples of it were recorded has nothing
    to measure there, and those metrics are None.

    Args:
        result: The walk.
        walker: The walker that walked it (its network's size).
        reflex: The CTr reflex fit of the body.
        spec: The body (its length and standing height).
        translation: The walk's descending translation command.
        rotation: The walk's descending rotation command.
        warmup_s: Seconds the metrics skip.
        record_dt: Recording interval, s.
        interrupted: Whether Ctrl-C stopped the walk.
    """
    rec = result.recording
    legs = rec.leg_names
    measured: dict[str, Any] = {}
    if len(rec) - round(warmup_s / record_dt) >= 2:
        measured = {**gait_metrics(rec, spec, warmup_s, record_dt),
                    **leg_patterns(rec, warmup_s, record_dt)}
    return SnsWalkMetrics(
        **RunMetrics.of_run(result),
        translation=translation,
        rotation=rotation,
        ctr_reflex_r_squared=by_leg(legs, reflex.r_squared.tolist()),
        ground_penetration_without_reflex_femur=by_leg(legs, reflex.penetration_rest.tolist()),
        ground_penetration_with_reflex_femur=by_leg(legs, reflex.penetration_reflex.tolist()),
        measured_from_s=warmup_s,
        n_neurons=walker.network.n_neurons,
        n_synapses=walker.network.n_synapses,
        interrupted=interrupted,
        **measured,
    )


def gait_metrics(
    rec: Recording, spec: HexapodSpec, warmup_s: float, record_dt: float,
) -> dict[str, Any]:
    """Speed, heading, turning rate, step period and coordination after the warm-up."""
    summary = gait_summary(
        rec.foot_contact, rec.body_pos, rec.body_quat, record_dt, spec.body_length,
        warmup_s=warmup_s, min_height=0.5 * spec.standing_height, min_run_s=0.1,
    )
    keep = rec.time >= warmup_s
    heading = heading_series(rec.body_quat[keep])
    span = float(rec.time[keep][-1] - rec.time[keep][0])
    stance = rec.signal("stance")[keep] > 0.5
    periods = []
    for leg in range(len(rec.leg_names)):
        onsets = np.flatnonzero(np.diff(stance[:, leg].astype(np.int8)) == 1)
        periods.extend(np.diff(rec.time[keep][onsets]).tolist())
    return {
        **GaitMetrics.of_summary(summary, rec.leg_names),
        "turn_rate_deg_per_s": float(np.degrees(heading[-1] - heading[0]) / span)
        if span > 0 else None,
        "step_period_s": float(np.median(periods)) if periods else None,
    }


def leg_patterns(rec: Recording, warmup_s: float, record_dt: float) -> dict[str, Any]:
    """FTi motion in swing and stance, and the load peak's place in stance, per leg.

    The FTi phases come from the leg networks' CTr half-centres; the FTi change is the mean
    over complete phases of the joint's angle at the phase's end minus at its start. The load
    peak's place is measured twice: within each ground contact (the foot's stance, from the
    contacts debounced over 0.1 s; the load exists only then) and within each network stance,
    which starts while the CTr is still lowering the foot.
    """
    keep = rec.time >= warmup_s
    stance = rec.signal("stance")[keep] > 0.5
    load = rec.signal("load")[keep]
    fti = rec.joint_pos[keep][:, [joint_column(rec, leg, "FTi") for leg in rec.leg_names]]
    window = max(1, round(0.1 / record_dt))
    contact = debounce_contacts(rec.foot_contact, window)[keep]
    out: dict[str, Any] = {"fti_change_in_stance_deg": {}, "fti_change_in_swing_deg": {},
                           "load_peak_share_of_contact": {},
                           "load_peak_share_of_network_stance": {}}
    for leg, name in enumerate(rec.leg_names):
        stances = stance_intervals(stance[:, leg])
        swings = stance_intervals(~stance[:, leg])
        out["fti_change_in_stance_deg"][name] = _mean_change_deg(fti[:, leg], stances)
        out["fti_change_in_swing_deg"][name] = _mean_change_deg(fti[:, leg], swings)
        out["load_peak_share_of_contact"][name] = peak_shares(
            load[:, leg], stance_intervals(contact[:, leg]))
        out["load_peak_share_of_network_stance"][name] = peak_shares(load[:, leg], stances)
    return out


def _mean_change_deg(angle: np.ndarray, intervals: list[tuple[int, int]]) -> float | None:
    """Mean of the angle at each interval's last sample minus at its first, degrees."""
    if not intervals:
        return None
    return float(np.degrees(np.mean([angle[e - 1] - angle[s] for s, e in intervals])))


def stance_intervals(stance: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) sample indices of each complete stance of one leg."""
    edges = np.diff(stance.astype(np.int8))
    starts = np.flatnonzero(edges == 1) + 1
    ends = np.flatnonzero(edges == -1) + 1
    return [(s, int(ends[ends > s][0])) for s in starts if (ends > s).any()]


def peak_shares(load: np.ndarray, intervals: list[tuple[int, int]]) -> float | None:
    """Mean place of the load's peak within each interval, as a share of the interval."""
    shares = [np.argmax(load[s:e]) / (e - s - 1) for s, e in intervals if e - s > 2]
    return float(np.mean(shares)) if shares else None
