"""Metrics of a Walknet walk: the gait, the leg networks' phases, the fit to the reference.

:func:`walk_metrics` measures one walk of the Walknet controller after its warm-up (what
``walknet-v1`` reports, and each arm of ``walknet-compare-v1``): the gait and attitude of
:mod:`~locomotor.analysis.walk_metrics`, the legs' phases from the networks' own events,
the joint traces against the reference step cycle and, under sideways pushes, how hard
they hit. Leg and joint names come from the recording, in its leg order.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from locomotor.analysis.gait import gait_summary, heading_series
from locomotor.analysis.legs import leg_joint_names
from locomotor.analysis.run_end import RunEndMetrics
from locomotor.analysis.walk_metrics import AttitudeMetrics, GaitMetrics, RunMetrics, by_leg
from locomotor.control.walknet.analysis import (
    fit_to_reference,
    fit_to_uniform_reference,
    mean_step_period,
    phase_drift,
    phase_series,
    tripod_error,
)
from locomotor.metrics import Metrics, metric

if TYPE_CHECKING:  # annotations only
    from locomotor.bodies.hexapod import HexapodSpec
    from locomotor.control.walknet.controller import WalknetController
    from locomotor.control.walknet.virtual import LearnedTiming, PhaseEstimator
    from locomotor.sim.loop import RunResult
    from locomotor.sim.perturbation import LateralPushes
    from locomotor.sim.recorder import Recording

# What a walk too short to measure (fewer than 3 samples) reports: how it ran, its switches.
_HOW_IT_RAN = frozenset({"sim_seconds", "wall_seconds", "real_time_factor", "unstable",
                         "rules", "attitude", "perturb"})

# The four phases of a leg's cycle the virtual sensors learn, in the controller's order.
PHASE_NAMES = ("early_stance", "late_stance", "early_swing", "late_swing")


@dataclass(frozen=True, kw_only=True)
class WalknetWalkMetrics(AttitudeMetrics, GaitMetrics, RunMetrics):
    """One Walknet walk, measured after its warm-up.

    A walk too short to measure (fewer than 3 samples; ``measured_from_s`` None) writes
    only how it ran and its switches; every measured key is left out.

    Attributes:
        rules: Coordination rules, ``"on"`` or ``"off"``.
        attitude: Attitude controller, ``"on"`` or ``"off"``.
        perturb: Disturbance of the walk: ``"none"``, ``"pushes"`` or ``"terrain"``.
        path_speed_bl_per_s: Speed along the thorax's path sampled once a step cycle
            (at L1's stance onsets; None with fewer than 3 cycles).
        contact_leg_phases: Each leg's stance onset phase relative to the first leg, by
            leg name (from the foot contacts).
        cycles: Step cycles of the first leg after the warm-up (its stance onsets).
        step_period_s: Mean time between them (None with fewer than 2).
        max_tripod_phase_error: Largest departure of a leg's phase from a tripod.
        mean_tripod_phase_error: Mean departure of the legs' phases from a tripod.
        phase_drift_cycles: How far the legs' phases drift from a tripod over the walk.
        rule_holds: Times a coordination rule held a leg back (blocked swing or stance).
        uniform_reference_period_s: The walk's mean step period, onto which the uniform
            reference is stretched (None without a full step).
        joint_rms_error_deg_phase_aligned: RMS error of each joint from the reference,
            time-warped by the networks' own phase events (timing errors aligned away),
            by joint name.
        joint_rms_error_deg_uniform: The same against the reference stretched by one
            constant factor onto the mean step period, one phase offset per leg (timing
            errors count).
        coxa_correlation_phase_aligned: Correlation of each leg's ThC trace with the
            phase-aligned reference, by leg name.
        coxa_correlation_uniform: The same with the uniform reference.
        measured_from_s: Start of the measured window (the warm-up, shortened for a walk
            that ended early); None for a walk too short to measure.
        pushes: Sideways pushes in the walk (left out without pushes).
        push_peak_sideways_speed_bl_per_s: Mean peak sideways thorax speed during a push
            and 50 ms after it (NaN, written null, without a push; left out without
            pushes).
        quiet_sideways_speed_bl_per_s: 95th percentile of the sideways speed away from
            the pushes (NaN, written null, without such a sample; left out without
            pushes).
    """

    rules: str = metric()
    attitude: str = metric()
    perturb: str = metric()
    path_speed_bl_per_s: float | None = metric(None, unit="body lengths/s", better="higher")
    contact_leg_phases: dict[str, float] | None = metric(None, unit="cycles")
    cycles: int | None = metric(None)
    step_period_s: float | None = metric(None, unit="s")
    max_tripod_phase_error: float | None = metric(None, unit="cycles", better="lower")
    mean_tripod_phase_error: float | None = metric(None, unit="cycles", better="lower")
    phase_drift_cycles: float | None = metric(None, unit="cycles", better="lower")
    rule_holds: int | None = metric(None)
    uniform_reference_period_s: float | None = metric(None, unit="s")
    joint_rms_error_deg_phase_aligned: dict[str, float] | None = metric(
        None, unit="deg", better="lower")
    joint_rms_error_deg_uniform: dict[str, float] | None = metric(None, unit="deg",
                                                                  better="lower")
    coxa_correlation_phase_aligned: dict[str, float] | None = metric(None, better="higher")
    coxa_correlation_uniform: dict[str, float] | None = metric(None, better="higher")
    measured_from_s: float | None = metric(None, unit="s")
    pushes: int | None = metric(None, omit_none=True)
    push_peak_sideways_speed_bl_per_s: float | None = metric(
        None, unit="body lengths/s", better="lower", omit_none=True)
    quiet_sideways_speed_bl_per_s: float | None = metric(
        None, unit="body lengths/s", better="lower", omit_none=True)

    def as_dict(self) -> dict[str, Any]:
        """The metrics.json object; a walk too short to measure leaves its measured keys out."""
        out = super().as_dict()
        if self.measured_from_s is None:
            walk_keys = {field.name for field in dataclasses.fields(WalknetWalkMetrics)}
            out = {key: value for key, value in out.items()
                   if key not in walk_keys or key in _HOW_IT_RAN}
        return out


@dataclass(frozen=True, kw_only=True)
class VirtualSensorMetrics(Metrics):
    """What the virtual sensors learned from the real-sensor walk.

    Attributes:
        learn_s: Length of the real-sensor walk they learned from.
        real_sensor_speed_bl_per_s: Forward speed of that walk.
        real_sensor_path_speed_bl_per_s: Its speed along the path.
        real_sensor_falls: Its falls.
        real_sensor_tcs: Its tripod coordination strength.
        learned_period_s: The learned step period.
        learned_phases: Each leg's learned phase onsets (early stance, late stance, early
            swing, late swing), share of the period, by leg name.
        estimator: How well the internal estimator, learned from the first half, predicts
            each next event of the second half: counts and errors (ms and share of the
            period).
    """

    learn_s: float = metric(unit="s")
    real_sensor_speed_bl_per_s: float | None = metric(None, unit="body lengths/s",
                                                      better="higher")
    real_sensor_path_speed_bl_per_s: float | None = metric(None, unit="body lengths/s",
                                                           better="higher")
    real_sensor_falls: int | None = metric(None, better="lower")
    real_sensor_tcs: float | None = metric(None, better="higher")
    learned_period_s: float = metric(unit="s")
    learned_phases: dict[str, dict[str, float]] = metric()
    estimator: dict[str, Any] = metric()


@dataclass(frozen=True, kw_only=True)
class WalknetMetrics(RunEndMetrics, WalknetWalkMetrics):
    """What ``walknet-v1`` reports: its (last) walk, the sensors, what was learned.

    Attributes:
        sensors: ``"real"`` or ``"virtual"``.
        virtual_sensors: What the virtual sensors learned (left out with real sensors, or
            when the learning walk went unstable; null when Ctrl-C stopped it: nothing was
            learned).
        path_speed_ratio_virtual_to_real: Path speed on the virtual sensors over that on
            the real ones (left out where either is missing).
        unstable_in: ``"learning_walk"`` when the learning walk went unstable (left out
            otherwise).
        interrupted_in: ``"learning_walk"`` when Ctrl-C stopped the learning walk (left
            out otherwise).
    """

    sensors: str = metric()
    virtual_sensors: VirtualSensorMetrics | None = metric(None, omit_none=True)
    path_speed_ratio_virtual_to_real: float | None = metric(None, better="higher",
                                                            omit_none=True)
    unstable_in: str | None = metric(None, omit_none=True)
    interrupted_in: str | None = metric(None, omit_none=True)

    @classmethod
    def of_walk(cls, walk: WalknetWalkMetrics, **fields: Any) -> WalknetMetrics:
        """The metrics of the run's last walk ``walk``, with ``fields`` set (or replaced)."""
        measured = {field.name: getattr(walk, field.name)
                    for field in dataclasses.fields(WalknetWalkMetrics)}
        return cls(**{**measured, **fields})

    def as_dict(self) -> dict[str, Any]:
        """The metrics.json object: ``virtual_sensors`` null where the learning was stopped."""
        out = super().as_dict()
        if self.interrupted_in is not None:
            out["virtual_sensors"] = None
        return out


def switch(on: bool) -> str:
    """``"on"`` or ``"off"``, as the metrics and titles name a rule or controller."""
    return "on" if on else "off"


def walk_metrics(
    result: RunResult,
    controller: WalknetController,
    spec: HexapodSpec,
    *,
    perturb: str,
    warmup_s: float,
    record_dt: float,
    pushes: LateralPushes | None = None,
) -> WalknetWalkMetrics:
    """Gait, attitude, leg phases (from the networks' events) and fit to the reference.

    Args:
        result: The walk.
        controller: The controller that walked it (its parameters and event log).
        spec: The body (its length and standing height).
        perturb: The walk's disturbance, as its metric names it.
        warmup_s: Seconds the metrics skip (fewer for a walk that ended early).
        record_dt: Recording interval, s.
        pushes: The sideways pushes, if any.
    """
    rec, params = result.recording, controller.params
    ran = dict(RunMetrics.of_run(result), rules=switch(params.rules),
               attitude=switch(params.attitude), perturb=perturb)
    if len(rec) < 3:
        return WalknetWalkMetrics(**ran)
    warmup = min(warmup_s, max(0.0, rec.time[-1] - 2 * record_dt))
    summary = gait_summary(
        rec.foot_contact, rec.body_pos, rec.body_quat, record_dt, spec.body_length,
        warmup_s=warmup, min_height=0.5 * spec.standing_height,
        min_run_s=0.06 * params.period_s,
    )
    times, phases = phase_series(controller.events, warmup)
    errors = tripod_error(phases)
    measured = np.isfinite(errors).any()
    path = path_speed(rec.time, rec.body_pos, times)
    push_keys = {} if pushes is None else push_response(
        pushes, rec.time, rec.body_pos, rec.body_quat, spec.body_length)
    return WalknetWalkMetrics(
        **ran,
        **GaitMetrics.of_summary(summary, rec.leg_names),
        **AttitudeMetrics.of_summary(summary),
        path_speed_bl_per_s=None if path is None else path / spec.body_length,
        contact_leg_phases=by_leg(rec.leg_names, summary["leg_phases"]),
        cycles=int(len(times)),
        step_period_s=float(np.diff(times).mean()) if len(times) > 1 else None,
        max_tripod_phase_error=float(np.nanmax(errors)) if measured else None,
        mean_tripod_phase_error=float(np.nanmean(errors)) if measured else None,
        phase_drift_cycles=phase_drift(phases),
        rule_holds=sum(1 for _, _, code in controller.events if code >= 4),
        **joint_fit(controller, rec, warmup),
        measured_from_s=warmup,
        **push_keys,
    )


def joint_fit(controller: WalknetController, rec: Recording, t_start: float) -> dict[str, Any]:
    """Joint traces against the reference, phase-aligned and uniformly timed.

    ``joint_rms_error_deg_phase_aligned`` and ``coxa_correlation_phase_aligned``: the
    reference time-warped by the networks' own phase events (timing errors aligned away);
    ``..._uniform``: the reference stretched by one constant factor onto the walk's mean
    step period (``uniform_reference_period_s``), one constant phase offset per leg
    (timing errors count).
    """
    reference, joints = controller.reference, leg_joint_names(rec)
    aligned = fit_to_reference(controller.events, rec.time, rec.joint_pos, reference, t_start)
    period = mean_step_period(controller.events, t_start)
    uniform: dict[str, Any] = {}
    if period is not None:
        uniform = fit_to_uniform_reference(rec.time, rec.joint_pos, reference, period, t_start)
    out: dict[str, Any] = {"uniform_reference_period_s": period}
    for kind, fit in (("phase_aligned", aligned), ("uniform", uniform)):
        out[f"joint_rms_error_deg_{kind}"] = dict(
            zip(joints, fit.get(f"rms_error_deg_{kind}") or [], strict=False))
        out[f"coxa_correlation_{kind}"] = dict(
            zip(rec.leg_names, fit.get(f"coxa_correlation_{kind}") or [], strict=False))
    return out


def push_response(
    pushes: LateralPushes, times: np.ndarray, body_pos: np.ndarray, quat: np.ndarray,
    body_length: float,
) -> dict[str, Any]:
    """How hard the pushes hit: the thorax's sideways speed during them and between them.

    Returns:
        ``pushes``, ``push_peak_sideways_speed_bl_per_s`` and
        ``quiet_sideways_speed_bl_per_s`` (NaN where there is nothing to measure).
    """
    dt = float(times[1] - times[0])
    velocity = np.gradient(body_pos[:, :2], dt, axis=0)
    heading = heading_series(quat)
    sideways = np.abs(-np.sin(heading) * velocity[:, 0] + np.cos(heading) * velocity[:, 1])
    starts = pushes.times[pushes.times < times[-1] - pushes.duration_s]
    peaks = []
    pushed = np.zeros(times.size, dtype=bool)
    for start in starts:
        inside = (times >= start) & (times < start + pushes.duration_s + 0.05)
        pushed |= inside
        if inside.any():
            peaks.append(float(sideways[inside].max()))
    quiet = sideways[~pushed]
    return {
        "pushes": len(peaks),
        "push_peak_sideways_speed_bl_per_s": float(np.mean(peaks)) / body_length if peaks
        else math.nan,
        "quiet_sideways_speed_bl_per_s": float(np.percentile(quiet, 95)) / body_length
        if quiet.size else math.nan,
    }


def path_speed(
    times: np.ndarray, body_pos: np.ndarray, cycle_starts: np.ndarray
) -> float | None:
    """Walking speed along the path, m/s (None with fewer than 3 cycles).

    The thorax is sampled once per step cycle (at L1's stance onsets, which removes the
    sway within a step); the speed is the length of that path over its time. Unlike the net
    forward speed this does not shrink when the walk curves.
    """
    if len(cycle_starts) < 3:
        return None
    rows = np.searchsorted(times, cycle_starts).clip(0, len(times) - 1)
    xy = body_pos[rows, :2]
    length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    return length / float(times[rows[-1]] - times[rows[0]])


def virtual_sensor_metrics(
    real: WalknetWalkMetrics, timing: LearnedTiming, estimator: PhaseEstimator,
    learn_s: float, leg_names: tuple[str, ...],
) -> VirtualSensorMetrics:
    """What the virtual sensors learned from the real-sensor walk ``real``.

    Args:
        real: The metrics of the walk they learned from.
        timing: The event timing they learned.
        estimator: The internal estimator, after predicting the walk's second half.
        learn_s: Length of that walk, s.
        leg_names: The body's legs, in the timing's leg order.
    """
    return VirtualSensorMetrics(
        learn_s=learn_s,
        real_sensor_speed_bl_per_s=finite_or_none(real.speed_bl_per_s),
        real_sensor_path_speed_bl_per_s=finite_or_none(real.path_speed_bl_per_s),
        real_sensor_falls=real.falls,
        real_sensor_tcs=finite_or_none(real.tcs),
        learned_period_s=timing.period_s,
        learned_phases=by_leg(leg_names, [dict(zip(PHASE_NAMES, row.tolist(), strict=True))
                                          for row in timing.phases]),
        estimator=estimator.summary(),
    )


def finite_or_none(value: float | None) -> float | None:
    """None for a value measured as NaN (no episode) or not at all, as metrics.json has it."""
    return None if value is None or not math.isfinite(value) else value
