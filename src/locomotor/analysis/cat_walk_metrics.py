"""What a walk of the muscle-driven cat measures (``cat-walk-v1``'s ``metrics.json``).

Beside the walk metrics every closed loop shares (:mod:`locomotor.analysis.walk_metrics`):
the distance walked and the NSGA-II objectives of the neuromusculoskeletal quadruped paper
(eqs. 20-21: ``f1 = |d_l - l_total|`` with ``d_l`` = 3 m, ``f2`` the motor neurons'
total activation), the footfall order, the muscles' mean excitation in each leg's stance
and swing, whether the extensors work in stance and the flexors in swing, and the cost of
transport of the muscles' mechanical work. A fall is the trunk below 60 % of its standing
height above the ground under it, tilted more than 45 degrees, or the torso (trunk, neck,
head) on the ground; a leg's segment other than its foot and digits on the ground is a
stumble, counted apart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from locomotor.analysis.walk_metrics import AttitudeMetrics, GaitMetrics, RunMetrics
from locomotor.metrics import metric

STANCE_EXTENSORS = ("BFA", "VA", "SE", "EE")
"""Extensors that must work harder in stance than in swing."""

SWING_FLEXORS = ("IP", "SF", "EF")
"""Flexors that must work harder in swing than in stance."""


@dataclass(frozen=True, kw_only=True)
class CatWalkMetrics(RunMetrics, GaitMetrics, AttitudeMetrics):
    """Metrics of ``cat-walk-v1``.

    Attributes:
        experiment: The experiment's id.
        seed: The seed.
        terrain: ``flat``, ``grass`` or ``slope``.
        slope_deg: The slope's incline, degrees (positive uphill; 0 off a slope).
        distance_m: The trunk's travel along its initial heading over the whole run.
        f1_distance_error_m: ``|target_distance_m - distance_m|`` (eq. 20).
        mn_activation: Sum over the paper's 5 ms steps of every motor neuron's
            excitation (eq. 21's ``f2``): the integral of the summed excitations over
            time, divided by 5 ms.
        leg_phases: Each leg's touch-down phase relative to the first leg, cycles.
        footfall_sequence: The legs in the order of their touch-down phases.
        stride_frequency_hz: Touch-downs per second of the first leg after the warm-up
            (every contact that begins counts: a foot that rocks on and off the ground in
            one stance counts more than once; ``steps_per_s`` counts its steps).
        steps_per_s: Per leg, the steps (swings its controller started) per second after
            the warm-up.
        stride_length_m: Per leg, the trunk's travel per step of that leg after the
            warm-up (None with fewer than two steps).
        stance_sweep_rad: Per leg, the hip's (shoulder's) mean retraction from touch-down
            to lift-off after the warm-up.
        swing_sweep_rad: Per leg, its mean protraction from lift-off to touch-down.
        muscle_excitation: Per muscle, its mean excitation in its leg's stance and swing
            after the warm-up (None for a phase not seen).
        extensors_in_stance: Per leg, whether each of its extensors among BFA, VA, SE, EE
            is more excited in stance than in swing.
        flexors_in_swing: Per leg, whether each of its flexors among IP, SF, EF is more
            excited in swing than in stance.
        stumbles: After the warm-up, times a leg's segment other than its foot and digits
            (a wrist, a hock, a knee) touched the ground.
        time_to_fall_s: When the trunk first fell (too low above the ground below it, or
            tilted too far), s; the run's end for a walk that never fell.
        muscle_work_j: The muscles' mechanical work, positive and negative alike.
        cost_of_transport: That work over body weight times distance (NaN: no distance).
    """

    experiment: str = metric()
    seed: int = metric()
    terrain: str = metric()
    slope_deg: float = metric(unit="deg")
    distance_m: float = metric(unit="m", better="higher")
    f1_distance_error_m: float = metric(unit="m", better="lower")
    mn_activation: float = metric(better="lower")
    leg_phases: dict[str, float] | None = metric(None, unit="cycles")
    footfall_sequence: list[str] | None = metric(None)
    stride_frequency_hz: float | None = metric(None, unit="Hz")
    steps_per_s: dict[str, float | None] | None = metric(None, unit="1/s")
    stride_length_m: dict[str, float | None] | None = metric(None, unit="m")
    stance_sweep_rad: dict[str, float | None] | None = metric(None, unit="rad")
    swing_sweep_rad: dict[str, float | None] | None = metric(None, unit="rad")
    muscle_excitation: dict[str, dict[str, float | None]] = metric()
    extensors_in_stance: dict[str, bool] = metric(better="higher")
    flexors_in_swing: dict[str, bool] = metric(better="higher")
    stumbles: int = metric(better="lower")
    time_to_fall_s: float = metric(unit="s", better="higher")
    muscle_work_j: float = metric(unit="J")
    cost_of_transport: float = metric(better="lower")


def footfall_sequence(leg_names: Sequence[str], phases: Sequence[float]) -> list[str]:
    """The legs in the order of their touch-down phases (the first leg first).

    A leg without a phase (NaN: it never touched down twice) is left out.
    """
    known = [(phase % 1.0, leg) for leg, phase in zip(leg_names, phases, strict=True)
             if math.isfinite(phase)]
    return [leg for _, leg in sorted(known)]


def excitation_by_phase(excitation: np.ndarray, swing: np.ndarray,
                        muscle_leg: Sequence[int], muscles: Sequence[str]
                        ) -> dict[str, dict[str, float | None]]:
    """Each muscle's mean excitation while its leg is in stance and in swing.

    Args:
        excitation: Excitations, ``(T, n_muscles)``.
        swing: Whether each leg swings, ``(T, n_legs)``.
        muscle_leg: Each muscle's leg.
        muscles: The muscles' names.

    Returns:
        Per muscle ``{"stance": mean, "swing": mean}``, None for a phase never seen.
    """
    out: dict[str, dict[str, float | None]] = {}
    for m, name in enumerate(muscles):
        in_swing = swing[:, muscle_leg[m]].astype(bool)
        out[name] = {
            "stance": float(excitation[~in_swing, m].mean()) if (~in_swing).any() else None,
            "swing": float(excitation[in_swing, m].mean()) if in_swing.any() else None,
        }
    return out


def phase_pattern(by_phase: dict[str, dict[str, float | None]], leg_names: Sequence[str],
                  kinds: Sequence[str], stronger: str) -> dict[str, bool]:
    """Per leg, whether every muscle of ``kinds`` it has is more excited in ``stronger``.

    A leg with none of them is left out; a phase never seen counts as False.
    """
    weaker = "swing" if stronger == "stance" else "stance"
    out: dict[str, bool] = {}
    for leg in leg_names:
        checks = []
        for kind in kinds:
            means = by_phase.get(f"{leg}_{kind}")
            if means is None:
                continue
            high, low = means[stronger], means[weaker]
            checks.append(high is not None and low is not None and high > low)
        if checks:
            out[leg] = all(checks)
    return out


def cost_of_transport(work_j: float, weight_n: float, distance_m: float) -> float:
    """Work per weight per distance; NaN for no distance forward."""
    return work_j / (weight_n * distance_m) if distance_m > 0 else math.nan


def distance_along(com: np.ndarray, heading: np.ndarray) -> float:
    """Travel of ``com`` (T, 3) from first to last sample along the unit ``heading`` (x, y)."""
    return float(np.dot(com[-1, :2] - com[0, :2], heading))


@dataclass(frozen=True)
class StepCycles:
    """Each leg's steps as its controller took them (its swing flag), after the warm-up.

    Attributes:
        steps_per_s: Steps per second: swing starts from the first to the last one
            (None with fewer than two).
        stride_length_m: The trunk's travel along its heading per step of the leg, from
            its first to its last swing start (None with fewer than two).
        stance_sweep_rad: Mean retraction of the hip (shoulder) from touch-down to
            lift-off: how far the leg swept back while it stood.
        swing_sweep_rad: Mean protraction of the hip (shoulder) from lift-off to
            touch-down: how far the leg swung forward.
    """

    steps_per_s: dict[str, float | None]
    stride_length_m: dict[str, float | None]
    stance_sweep_rad: dict[str, float | None]
    swing_sweep_rad: dict[str, float | None]


def step_cycles(swing: np.ndarray, protraction: np.ndarray, travel: np.ndarray, dt: float,
                leg_names: Sequence[str]) -> StepCycles:
    """The legs' step cycles from a recording's samples after the warm-up.

    Args:
        swing: Whether each leg swings, ``(T, n_legs)``.
        protraction: Each leg's hip (shoulder) angle, forward positive, ``(T, n_legs)``.
        travel: The trunk's position along its heading, ``(T,)``, m.
        dt: Sampling interval, s.
        leg_names: The legs' names.

    A swing or stance cut by the recording's start or end is left out of the sweeps.
    """
    flags = np.asarray(swing) > 0.5
    rate: dict[str, float | None] = {}
    stride: dict[str, float | None] = {}
    stance: dict[str, float | None] = {}
    swung: dict[str, float | None] = {}
    for k, leg in enumerate(leg_names):
        edges = np.diff(flags[:, k].astype(np.int8))
        lifts = np.flatnonzero(edges == 1) + 1
        lands = np.flatnonzero(edges == -1) + 1
        if len(lifts) >= 2:
            rate[leg] = float((len(lifts) - 1) / ((lifts[-1] - lifts[0]) * dt))
            stride[leg] = float((travel[lifts[-1]] - travel[lifts[0]]) / (len(lifts) - 1))
        else:
            rate[leg] = stride[leg] = None
        angle = protraction[:, k]
        # Lift-off to the next touch-down, and touch-down to the next lift-off.
        swings = [angle[b] - angle[a] for a in lifts for b in lands[lands > a][:1]]
        stances = [angle[a] - angle[b] for a in lands for b in lifts[lifts > a][:1]]
        swung[leg] = float(np.mean(swings)) if swings else None
        stance[leg] = float(np.mean(stances)) if stances else None
    return StepCycles(rate, stride, stance, swung)
