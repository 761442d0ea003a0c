"""Metrics of ``walknet-compare-v1``: four Walknet walks and how each pair compares.

The rules pair (off, on) walks under the same sideways pushes and is compared by how the
legs keep a tripod; the attitude pair (off, on) walks on the same uneven terrain and is
compared by how much the controller reduces the body's roll and pitch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from locomotor.analysis.gait import tripod_coordination_strength
from locomotor.analysis.run_end import RunEndMetrics
from locomotor.analysis.walknet_metrics import WalknetWalkMetrics, finite_or_none
from locomotor.metrics import metric

# The attitude keys of each attitude arm that the comparison repeats beside its reductions.
ATTITUDE_KEYS = ("rms_roll_deg", "rms_pitch_deg", "rms_roll_about_mean_deg",
                 "rms_pitch_about_mean_deg", "mean_roll_deg", "mean_pitch_deg")


def _deg(better: str | None = None) -> Any:
    return metric(None, unit="deg", better=better)


@dataclass(frozen=True, kw_only=True)
class WalknetCompareMetrics(RunEndMetrics):
    """Every arm's metrics and the comparisons (None where an arm they need did not walk).

    Attributes:
        arms: Each arm's walk metrics, by arm name (``rules_off``, ``rules_on``,
            ``attitude_off``, ``attitude_on``); None for an arm that did not walk.
        phase_drift_cycles_rules_off: Phase drift from a tripod without the rules.
        phase_drift_cycles_rules_on: The same with the rules.
        max_tripod_phase_error_rules_off: Largest phase error from a tripod without the
            rules.
        max_tripod_phase_error_rules_on: The same with the rules.
        tcs_rules_off: Tripod coordination strength without the rules.
        tcs_rules_on: The same with the rules.
        rms_roll_reduction: 1 - RMS roll about level with attitude control over that
            without it.
        rms_pitch_reduction: The same for the pitch.
        rms_roll_about_mean_reduction: The same for the roll about its mean (a constant
            tilt removed does not count as levelling).
        rms_pitch_about_mean_reduction: The same for the pitch about its mean.
        rms_roll_deg_attitude_off: RMS roll about level, attitude control off.
        rms_pitch_deg_attitude_off: RMS pitch about level, attitude control off.
        rms_roll_about_mean_deg_attitude_off: RMS roll about its mean, attitude control off.
        rms_pitch_about_mean_deg_attitude_off: RMS pitch about its mean, attitude control
            off.
        mean_roll_deg_attitude_off: Mean roll, attitude control off.
        mean_pitch_deg_attitude_off: Mean pitch, attitude control off.
        rms_roll_deg_attitude_on: RMS roll about level, attitude control on.
        rms_pitch_deg_attitude_on: RMS pitch about level, attitude control on.
        rms_roll_about_mean_deg_attitude_on: RMS roll about its mean, attitude control on.
        rms_pitch_about_mean_deg_attitude_on: RMS pitch about its mean, attitude control on.
        mean_roll_deg_attitude_on: Mean roll, attitude control on.
        mean_pitch_deg_attitude_on: Mean pitch, attitude control on.
        seed: The seed every arm walked with.
    """

    arms: dict[str, WalknetWalkMetrics | None] = metric()
    phase_drift_cycles_rules_off: float | None = metric(None, unit="cycles")
    phase_drift_cycles_rules_on: float | None = metric(None, unit="cycles", better="lower")
    max_tripod_phase_error_rules_off: float | None = metric(None, unit="cycles")
    max_tripod_phase_error_rules_on: float | None = metric(None, unit="cycles",
                                                           better="lower")
    tcs_rules_off: float | None = metric(None)
    tcs_rules_on: float | None = metric(None, better="higher")
    rms_roll_reduction: float | None = metric(None, better="higher")
    rms_pitch_reduction: float | None = metric(None, better="higher")
    rms_roll_about_mean_reduction: float | None = metric(None, better="higher")
    rms_pitch_about_mean_reduction: float | None = metric(None, better="higher")
    rms_roll_deg_attitude_off: float | None = _deg()
    rms_pitch_deg_attitude_off: float | None = _deg()
    rms_roll_about_mean_deg_attitude_off: float | None = _deg()
    rms_pitch_about_mean_deg_attitude_off: float | None = _deg()
    mean_roll_deg_attitude_off: float | None = _deg()
    mean_pitch_deg_attitude_off: float | None = _deg()
    rms_roll_deg_attitude_on: float | None = _deg("lower")
    rms_pitch_deg_attitude_on: float | None = _deg("lower")
    rms_roll_about_mean_deg_attitude_on: float | None = _deg("lower")
    rms_pitch_about_mean_deg_attitude_on: float | None = _deg("lower")
    mean_roll_deg_attitude_on: float | None = _deg()
    mean_pitch_deg_attitude_on: float | None = _deg()
    seed: int = metric()


def comparison_metrics(
    arms: Mapping[str, WalknetWalkMetrics | None], seed: int,
) -> WalknetCompareMetrics:
    """Every arm's metrics and the comparisons of the two pairs.

    Args:
        arms: Each arm's metrics by name, None for an arm that did not walk.
        seed: The seed the arms walked with.
    """
    def value(arm: str, key: str) -> Any:  # a value not measured (NaN) counts as missing
        measured = arms.get(arm)
        return None if measured is None else finite_or_none(getattr(measured, key))

    return WalknetCompareMetrics(
        arms=dict(arms),
        phase_drift_cycles_rules_off=value("rules_off", "phase_drift_cycles"),
        phase_drift_cycles_rules_on=value("rules_on", "phase_drift_cycles"),
        max_tripod_phase_error_rules_off=value("rules_off", "max_tripod_phase_error"),
        max_tripod_phase_error_rules_on=value("rules_on", "max_tripod_phase_error"),
        tcs_rules_off=value("rules_off", "tcs"),
        tcs_rules_on=value("rules_on", "tcs"),
        rms_roll_reduction=reduction(value("attitude_off", "rms_roll_deg"),
                                     value("attitude_on", "rms_roll_deg")),
        rms_pitch_reduction=reduction(value("attitude_off", "rms_pitch_deg"),
                                      value("attitude_on", "rms_pitch_deg")),
        # About level, a constant tilt removed counts as levelling; about the mean it does
        # not, so both are reported, and the mean tilt of each arm beside them.
        rms_roll_about_mean_reduction=reduction(
            value("attitude_off", "rms_roll_about_mean_deg"),
            value("attitude_on", "rms_roll_about_mean_deg")),
        rms_pitch_about_mean_reduction=reduction(
            value("attitude_off", "rms_pitch_about_mean_deg"),
            value("attitude_on", "rms_pitch_about_mean_deg")),
        **{f"{key}_{arm}": value(arm, key)
           for arm in ("attitude_off", "attitude_on") for key in ATTITUDE_KEYS},
        seed=seed,
    )


def reduction(off: float | None, on: float | None) -> float | None:
    """``1 - on / off``: the share of ``off`` that ``on`` removes (None without both)."""
    if off is None or on is None or off <= 0:
        return None
    return 1.0 - on / off


def tcs_over_time(contacts: np.ndarray, dt: float, window_s: float) -> tuple[np.ndarray, ...]:
    """TCS in consecutive windows: ``(window centres s, tcs)`` (NaN without an episode)."""
    size = max(2, round(window_s / dt))
    centres, values = [], []
    for start in range(0, contacts.shape[0] - size + 1, size):
        centres.append((start + 0.5 * size) * dt)
        values.append(tripod_coordination_strength(contacts[start : start + size], dt))
    return np.array(centres), np.array(values)
