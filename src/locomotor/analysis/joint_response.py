"""Metrics of a joint's response to MN commands: flexion, passive return, accumulation, smoothness.

What ``sns-joint-response-v1`` measures of each protocol's trace
(:mod:`locomotor.neural.mn_protocols`) and of the joint's linear dynamics, as typed metrics
(:class:`SnsJointMetrics`, the object of its ``metrics.json``).

Flexion is ``rest - angle`` (rest 0), positive when flexed. Times are from the first
command's onset (``time_to_peak_s``) or from the end of the last command
(``return_time_s``); the end of a command is the end of its last control step. The joint has
returned once its flexion stays within ``return_tolerance`` of the peak flexion for the rest
of the trace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from locomotor.metrics import Metrics, metric
from locomotor.parameters import check_fields, param

if TYPE_CHECKING:  # annotations only: metrics import no physics
    from locomotor.bodies.single_joint import SingleJointMechanics
    from locomotor.neural.decoders import ServoDecoderParams
    from locomotor.neural.mn_protocols import FlexProtocolParams, Window

__all__ = [
    "DecoderMetrics",
    "JointMetrics",
    "JointTrace",
    "PoleMetrics",
    "ProtocolMetrics",
    "ProtocolsMetrics",
    "ResponseCriteria",
    "SnsJointMetrics",
    "SparseProtocolMetrics",
    "TonicProtocolMetrics",
    "direction_reversals",
    "protocol_metrics",
    "return_index",
    "verdicts",
]


@dataclass(frozen=True)
class ResponseCriteria:
    """When a response counts as returned and as smooth.

    Attributes:
        return_tolerance: Returned when the flexion stays within this share of the peak
            flexion.
        smooth_tolerance_rad: Largest move against the flexion direction during the tonic
            command that still counts as smooth, radians.
    """

    return_tolerance: float = param(0.05, low=0.0, high=1.0, low_open=True, high_open=True)
    smooth_tolerance_rad: float = param(1e-4, unit="rad", low=0.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True, eq=False)
class JointTrace:
    """One protocol's time course, sampled at the end of every control step.

    Attributes:
        protocol: Protocol name.
        time_s: (T,) time, s.
        voltage_mv: (T, 2) MN voltages applied over the step ending at ``time_s``.
        commanded_rad: (T,) summed commanded angle of the decoder.
        goal_rad: (T,) the servo's goal (the position actuator's control).
        engagement: (T,) share of the servo's gains engaged, in [0, 1].
        angle_rad: (T,) joint angle (negative: flexion).
        velocity_rad_s: (T,) joint angular velocity.
        windows: Command windows as ``(first_step, end_step)`` pairs.
    """

    protocol: str
    time_s: np.ndarray
    voltage_mv: np.ndarray
    commanded_rad: np.ndarray
    goal_rad: np.ndarray
    engagement: np.ndarray
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    windows: list[Window]


@dataclass(frozen=True, kw_only=True)
class ProtocolMetrics(Metrics):
    """The response to one protocol.

    Attributes:
        command_onset_s: Onset of the first command.
        command_end_s: End of the last command.
        command_mv: Flexor MN voltage during a command.
        peak_flexion_rad: Largest flexion of the trace.
        peak_flexion_deg: The same in degrees.
        peak_time_s: When it was reached.
        time_to_peak_s: From the first command's onset to the peak.
        peak_commanded_flexion_rad: Largest flexion the decoder commanded.
        peak_goal_flexion_rad: Largest flexion of the servo's goal.
        return_tolerance_rad: Flexion within which the joint counts as returned.
        returned: Whether the flexion came back within the tolerance and stayed there.
        return_time_s: From the end of the last command to the return (None: never).
        return_time_from_peak_s: From the peak to the return (None: never).
        final_angle_rad: Joint angle at the end of the trace.
        final_flexion_fraction_of_peak: Flexion at the end as a share of the peak (None
            without a flexion).
        max_backslide_during_command_rad: Largest move against the flexion during the
            command(s).
        direction_reversals_during_command: Times the flexion turned during the command(s).
        max_reflexion_after_peak_rad: Largest renewed flexion once the joint has peaked and
            been released (0 for a monotone return).
        duration_s: Length of the trace.
    """

    command_onset_s: float = metric(unit="s")
    command_end_s: float = metric(unit="s")
    command_mv: float = metric(unit="mV")
    peak_flexion_rad: float = metric(unit="rad")
    peak_flexion_deg: float = metric(unit="deg")
    peak_time_s: float = metric(unit="s")
    time_to_peak_s: float = metric(unit="s")
    peak_commanded_flexion_rad: float = metric(unit="rad")
    peak_goal_flexion_rad: float = metric(unit="rad")
    return_tolerance_rad: float = metric(unit="rad")
    returned: bool = metric(better="higher")
    return_time_s: float | None = metric(unit="s")
    return_time_from_peak_s: float | None = metric(unit="s")
    final_angle_rad: float = metric(unit="rad")
    final_flexion_fraction_of_peak: float | None = metric(better="lower")
    max_backslide_during_command_rad: float = metric(unit="rad", better="lower")
    direction_reversals_during_command: int = metric(better="lower")
    max_reflexion_after_peak_rad: float = metric(unit="rad", better="lower")
    duration_s: float = metric(unit="s")


@dataclass(frozen=True, kw_only=True)
class SparseProtocolMetrics(ProtocolMetrics):
    """The response to the sparse commands: does the flexion accumulate?

    Attributes:
        flexion_peak_after_each_pulse_rad: Largest flexion from each command's onset to the
            next one's (the last: to the end).
        flexion_at_each_pulse_end_rad: Flexion at the end of each command.
        flexion_increments_rad: Growth of the peak flexion from one command to the next.
        accumulates: Whether every command flexes the joint further than the one before.
        pulse_interval_s: Onset-to-onset interval of the commands.
    """

    flexion_peak_after_each_pulse_rad: list[float] = metric(unit="rad")
    flexion_at_each_pulse_end_rad: list[float] = metric(unit="rad")
    flexion_increments_rad: list[float] = metric(unit="rad")
    accumulates: bool = metric(better="higher")
    pulse_interval_s: float = metric(unit="s")


@dataclass(frozen=True, kw_only=True)
class TonicProtocolMetrics(ProtocolMetrics):
    """The response to the tonic command: a smooth flexion?

    Attributes:
        smooth: Whether the largest backslide during the command is within the smoothness
            tolerance.
        flexion_at_release_rad: Flexion at the end of the command.
    """

    smooth: bool = metric(better="higher")
    flexion_at_release_rad: float = metric(unit="rad")


@dataclass(frozen=True, kw_only=True)
class ProtocolsMetrics(Metrics):
    """The response to each protocol.

    Attributes:
        brief: One brief command (figure 5(a)).
        sparse: Sparse brief commands (figure 5(b)).
        tonic: One tonic command (figure 5(c)).
    """

    brief: ProtocolMetrics
    sparse: SparseProtocolMetrics
    tonic: TonicProtocolMetrics


@dataclass(frozen=True, kw_only=True)
class PoleMetrics(Metrics):
    """A second-order system ``inertia s^2 + damping s + stiffness`` and what it implies.

    Attributes:
        stiffness_n_m_per_rad: Stiffness.
        damping_n_m_s_per_rad: Damping.
        inertia_kg_m2: Inertia.
        poles_per_s: Real parts of the two poles, ascending.
        damping_ratio: ``damping / (2 sqrt(stiffness inertia))`` (None without stiffness).
        slowest_time_constant_s: ``1 / |slowest pole|`` (None where it does not decay).
    """

    stiffness_n_m_per_rad: float = metric(unit="N m/rad")
    damping_n_m_s_per_rad: float = metric(unit="N m s/rad")
    inertia_kg_m2: float = metric(unit="kg m^2")
    poles_per_s: list[float] = metric(unit="1/s")
    damping_ratio: float = metric()
    slowest_time_constant_s: float | None = metric(unit="s")

    @classmethod
    def of(cls, stiffness: float, damping: float, inertia: float) -> PoleMetrics:
        """The poles of ``inertia s^2 + damping s + stiffness`` (SI)."""
        roots = np.roots([inertia, damping, stiffness])
        ratio = damping / (2.0 * math.sqrt(stiffness * inertia)) if stiffness > 0 else math.inf
        slow = float(-np.max(roots.real))
        return cls(
            stiffness_n_m_per_rad=stiffness,
            damping_n_m_s_per_rad=damping,
            inertia_kg_m2=inertia,
            poles_per_s=sorted(float(r.real) for r in roots),
            damping_ratio=ratio,
            slowest_time_constant_s=1.0 / slow if slow > 0 else None,
        )


@dataclass(frozen=True, kw_only=True)
class JointMetrics(Metrics):
    """The joint's mechanics and the linear dynamics of its silent and engaged servo.

    Attributes:
        body: Body preset.
        leg: Leg pair of the joint.
        servo_kp_n_m_per_rad: Servo stiffness, fully engaged.
        servo_kv_n_m_s_per_rad: Servo velocity gain, fully engaged.
        max_torque_n_m: Servo torque limit.
        spring_k_n_m_per_rad: Parallel spring.
        damping_n_m_s_per_rad: Parallel damper.
        armature_kg_m2: Reflected rotor inertia.
        tibia_inertia_kg_m2: The tibia's own inertia about the hinge.
        limit_rad: Joint range either side of rest.
        passive: Spring, damper and inertia (the servo silent).
        engaged: With the fully engaged servo's stiffness and velocity gain added.
    """

    body: str = metric()
    leg: str = metric()
    servo_kp_n_m_per_rad: float = metric(unit="N m/rad")
    servo_kv_n_m_s_per_rad: float = metric(unit="N m s/rad")
    max_torque_n_m: float = metric(unit="N m")
    spring_k_n_m_per_rad: float = metric(unit="N m/rad")
    damping_n_m_s_per_rad: float = metric(unit="N m s/rad")
    armature_kg_m2: float = metric(unit="kg m^2")
    tibia_inertia_kg_m2: float = metric(unit="kg m^2")
    limit_rad: float = metric(unit="rad")
    passive: PoleMetrics
    engaged: PoleMetrics

    @classmethod
    def of_mechanics(cls, body: str, leg: str, mechanics: SingleJointMechanics,
                     tibia_inertia: float) -> JointMetrics:
        """The metrics of a joint's mechanics and its tibia's inertia about the hinge (SI)."""
        mech = mechanics
        inertia = mech.armature + tibia_inertia
        return cls(
            body=body,
            leg=leg,
            servo_kp_n_m_per_rad=mech.servo_kp,
            servo_kv_n_m_s_per_rad=mech.servo_kv,
            max_torque_n_m=mech.max_torque,
            spring_k_n_m_per_rad=mech.spring_k,
            damping_n_m_s_per_rad=mech.damping,
            armature_kg_m2=mech.armature,
            tibia_inertia_kg_m2=inertia - mech.armature,
            limit_rad=mech.limit_rad,
            passive=PoleMetrics.of(mech.spring_k, mech.damping, inertia),
            engaged=PoleMetrics.of(mech.spring_k + mech.servo_kp, mech.damping + mech.servo_kv,
                                   inertia),
        )


@dataclass(frozen=True, kw_only=True)
class DecoderMetrics(Metrics):
    """What the MN-pair decoder's settings imply (paper eqs. 4-5).

    Attributes:
        max_speed_rad_s: ``theta_dot_max = theta_ROM / T_min``.
        min_speed_rad_s: ``theta_dot_min = theta_dot_max / n``.
        min_activation_mv: ``U_min = R / n``.
        angle_gain_rad_per_mv: Commanded angle per mV of one MN, ``n theta_ROM / R``.
        speed_encoding: The speed encoding.
    """

    max_speed_rad_s: float = metric(unit="rad/s")
    min_speed_rad_s: float = metric(unit="rad/s")
    min_activation_mv: float = metric(unit="mV")
    angle_gain_rad_per_mv: float = metric(unit="rad/mV")
    speed_encoding: str = metric()

    @classmethod
    def of_decoder(cls, decoder: ServoDecoderParams) -> DecoderMetrics:
        """The metrics of a one-joint decoder."""
        return cls(
            max_speed_rad_s=float(decoder.max_speed_rad_s[0]),
            min_speed_rad_s=float(decoder.min_speed_rad_s[0]),
            min_activation_mv=float(decoder.min_activation_mv[0]),
            angle_gain_rad_per_mv=float(decoder.angle_gain_rad_per_mv[0]),
            speed_encoding=decoder.speed_encoding.value,
        )


@dataclass(frozen=True, kw_only=True)
class SnsJointMetrics(Metrics):
    """Metrics of ``sns-joint-response-v1`` (its ``metrics.json``).

    Attributes:
        experiment: Experiment id.
        seed: Seed of the run (nothing random is drawn).
        passed: Whether all three responses are as in figure 5.
        brief_passed: The brief command: a flexion, a return slower than the flexion, and
            the joint back within the tolerance at the end.
        sparse_accumulates: The sparse commands: the flexion accumulates, then returns.
        tonic_smooth_and_returns: The tonic command: a smooth flexion, then back within the
            tolerance.
        sparse_interval_shorter_than_brief_return: Whether the sparse commands come sooner
            than the joint returns from a brief one.
        protocols: The response to each protocol.
        joint: The joint's mechanics and linear dynamics.
        decoder: What the decoder's settings imply.
        control_dt_s: Decoder / servo update period.
        physics_dt_s: MuJoCo time step.
        wall_seconds: Wall-clock time of the run's simulation and measurement.
    """

    experiment: str = metric()
    seed: int = metric()
    passed: bool = metric(better="higher")
    brief_passed: bool = metric(better="higher")
    sparse_accumulates: bool = metric(better="higher")
    tonic_smooth_and_returns: bool = metric(better="higher")
    sparse_interval_shorter_than_brief_return: bool = metric()
    protocols: ProtocolsMetrics
    joint: JointMetrics
    decoder: DecoderMetrics
    control_dt_s: float = metric(unit="s")
    physics_dt_s: float = metric(unit="s")
    wall_seconds: float = metric(unit="s")


def return_index(flexion: np.ndarray, start: int, tolerance: float) -> int | None:
    """First index >= ``start`` after which ``flexion`` stays <= ``tolerance`` (None: never).

    Never also where the flexion is still above the tolerance at the last sample.
    """
    above = np.flatnonzero(flexion[start:] > tolerance)
    if above.size == 0:
        return start
    last = start + int(above[-1])
    return None if last + 1 >= flexion.size else last + 1


def direction_reversals(values: np.ndarray) -> int:
    """How often the direction of change of ``values`` flips (steps without change skipped)."""
    signs = np.sign(np.diff(values))
    signs = signs[signs != 0.0]
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def protocol_metrics(trace: JointTrace, control_dt: float, protocol: FlexProtocolParams,
                     criteria: ResponseCriteria) -> ProtocolMetrics:
    """Metrics of one protocol's trace (see the module docstring).

    Args:
        trace: The trace, sampled every control step.
        control_dt: Control step, s.
        protocol: The commands' settings (their voltage, the sparse interval).
        criteria: When the joint counts as returned and the flexion as smooth.

    Returns:
        :class:`SparseProtocolMetrics` for the ``sparse`` protocol,
        :class:`TonicProtocolMetrics` for ``tonic``, else :class:`ProtocolMetrics`.
    """
    flexion = -trace.angle_rad
    first, _ = trace.windows[0]
    _, end = trace.windows[-1]
    onset_s, end_s = first * control_dt, end * control_dt
    peak_index = int(np.argmax(flexion))
    peak = float(flexion[peak_index])
    tolerance = criteria.return_tolerance * peak
    returned = return_index(flexion, max(peak_index, end - 1), tolerance) if peak > 0 else None
    during = slice(first, end)
    running_max = np.maximum.accumulate(flexion[during])
    tail = flexion[max(peak_index, end - 1) :]
    common = {
        "command_onset_s": onset_s,
        "command_end_s": end_s,
        "command_mv": float(protocol.command_mv),
        "peak_flexion_rad": peak,
        "peak_flexion_deg": math.degrees(peak),
        "peak_time_s": float(trace.time_s[peak_index]),
        "time_to_peak_s": float(trace.time_s[peak_index] - onset_s),
        "peak_commanded_flexion_rad": float(-trace.commanded_rad.min()),
        "peak_goal_flexion_rad": float(-trace.goal_rad.min()),
        "return_tolerance_rad": tolerance,
        "returned": returned is not None,
        "return_time_s": None if returned is None else float(trace.time_s[returned] - end_s),
        "return_time_from_peak_s": None
        if returned is None
        else float(trace.time_s[returned] - trace.time_s[peak_index]),
        "final_angle_rad": float(trace.angle_rad[-1]),
        "final_flexion_fraction_of_peak": float(flexion[-1] / peak) if peak > 0 else None,
        "max_backslide_during_command_rad": float(np.max(running_max - flexion[during])),
        "direction_reversals_during_command": direction_reversals(
            flexion[first - 1 if first else 0 : end]),
        "max_reflexion_after_peak_rad": float(np.max(tail - np.minimum.accumulate(tail))),
        "duration_s": float(trace.time_s[-1]),
    }
    if trace.protocol == "sparse":
        bounds = [w[0] for w in trace.windows] + [flexion.size]
        peaks = [float(flexion[a:b].max()) for a, b in zip(bounds, bounds[1:], strict=False)]
        return SparseProtocolMetrics(
            **common,
            flexion_peak_after_each_pulse_rad=peaks,
            flexion_at_each_pulse_end_rad=[float(flexion[w[1] - 1]) for w in trace.windows],
            flexion_increments_rad=np.diff(peaks).tolist(),
            accumulates=bool(np.all(np.diff(peaks) > 0.0)),
            pulse_interval_s=float(protocol.sparse_interval_s),
        )
    if trace.protocol == "tonic":
        return TonicProtocolMetrics(
            **common,
            smooth=bool(common["max_backslide_during_command_rad"]
                        <= criteria.smooth_tolerance_rad),
            flexion_at_release_rad=float(flexion[end - 1]),
        )
    return ProtocolMetrics(**common)


def verdicts(protocols: ProtocolsMetrics, criteria: ResponseCriteria,
             sparse_interval_s: float) -> dict[str, bool]:
    """The pass/fail fields of :class:`SnsJointMetrics`, as keyword arguments.

    Args:
        protocols: The response to each protocol.
        criteria: The return tolerance the final angles are held to.
        sparse_interval_s: Onset-to-onset interval of the sparse commands, s.
    """
    brief, sparse, tonic = protocols.brief, protocols.sparse, protocols.tonic
    tolerance = criteria.return_tolerance
    brief_ok = bool(
        brief.peak_flexion_rad > 0.0
        and brief.returned
        and brief.return_time_from_peak_s > brief.time_to_peak_s
        and abs(brief.final_angle_rad) <= tolerance * brief.peak_flexion_rad
    )
    sparse_ok = bool(sparse.accumulates and sparse.returned)
    tonic_ok = bool(
        tonic.smooth
        and tonic.returned
        and abs(tonic.final_angle_rad) <= tolerance * tonic.peak_flexion_rad
    )
    return {
        "passed": brief_ok and sparse_ok and tonic_ok,
        "brief_passed": brief_ok,
        "sparse_accumulates": sparse_ok,
        "tonic_smooth_and_returns": tonic_ok,
        "sparse_interval_shorter_than_brief_return": bool(
            brief.return_time_s is not None and sparse_interval_s < brief.return_time_s
        ),
    }
