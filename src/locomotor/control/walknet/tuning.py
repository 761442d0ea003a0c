"""Tuning of the Walknet leg networks from the reference trajectories.

Every number of a leg network is derived here from its leg's reference (see
:mod:`locomotor.control.walknet.reference`) and the motor neurons' measured f-I curve:

* the coxa (ThC) thresholds of the stretch sensors, at the coxa angles where the reference
  changes phase;
* per phase and joint, the mean joint velocity of the reference, which sets the firing rate
  the pair's agonist must reach (``rate = velocity / gain``), hence its injected current
  (the inverse f-I curve), and the angle where the joint's position sensor ends the motion;
* the gain of each joint, rad per spike, so that the fastest motion of the cycle needs
  ``max_rate_hz``.

Motor neurons of a leg, in this order: protractor, retractor (ThC), levator, depressor
(CTr), extensor, flexor (FTi). The first of each pair moves its joint in the positive
direction (protraction, levation, extension).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from locomotor.control.walknet.reference import (
    EARLY_STANCE,
    EARLY_SWING,
    LATE_STANCE,
    LATE_SWING,
    N_JOINTS,
    N_LEGS,
    N_PHASES,
    LegReference,
)
from locomotor.neural import izhikevich as iz

MOTOR_NEURONS = ("protractor", "retractor", "levator", "depressor", "extensor", "flexor")
N_MOTOR = len(MOTOR_NEURONS)
THC, CTR, FTI = range(3)

# Coxa thresholds, one per stretch sensor that ends a phase (the paper's table II names).
S1, S11, S12, S2 = range(4)
COXA_SENSORS = ("S1", "S1,1", "S1,2", "S2")


@functools.lru_cache(maxsize=8)
def f_i_curve(preset: str, dt_ms: float, max_current: float = 150.0) -> tuple[np.ndarray, ...]:
    """Steady firing rate against constant current of one Izhikevich preset, measured.

    Runs a bank of neurons, one per current, for 1.5 s with the engine at ``dt_ms`` and
    counts the spikes of the last second.

    Returns:
        ``(currents, rates_hz)``, rates non-decreasing.
    """
    currents = np.linspace(0.0, max_current, 301)
    network = iz.IzhikevichNetwork(iz.IzhikevichParams.from_preset(preset, currents.size), ())
    state = iz.initial_state(network)
    stepper = iz.IzhikevichStepper(network, state, dt_ms)
    n_steps = int(round(1500.0 / dt_ms))
    counted = np.zeros(currents.size)
    for k in range(n_steps):
        stepper.step(currents)
        if k >= n_steps // 3:
            counted += state.spiked
    rates = np.maximum.accumulate(counted / 1.0)
    return currents, rates


def inverse_curve(curve: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``(rates, currents)`` grid of the inverse f-I curve, rates strictly increasing from 0.

    Between 0 Hz and the first measured rate the curve is taken as linear from rheobase.
    """
    currents, rates = curve
    first = int(np.argmax(rates > 0))
    grid_rates = np.concatenate([[0.0], rates[first:]])
    grid_currents = np.concatenate([[currents[max(first - 1, 0)]], currents[first:]])
    unique, where = np.unique(grid_rates, return_index=True)
    return unique, grid_currents[where]


def current_for_rate(rate_hz: np.ndarray, curve: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Injected current that makes a neuron fire at ``rate_hz`` (0 for a rate of 0).

    Raises:
        ValueError: If a rate is above the curve's largest.
    """
    currents, rates = curve
    rate_hz = np.asarray(rate_hz, dtype=float)
    if (rate_hz > rates[-1]).any():
        raise ValueError(
            f"max_rate_hz: expected at most {rates[-1]:.0f} Hz, the preset's rate at "
            f"{currents[-1]:.0f}, got {rate_hz.max():.0f} Hz"
        )
    grid_rates, grid_currents = inverse_curve(curve)
    return np.where(rate_hz > 0, np.interp(rate_hz, grid_rates, grid_currents), 0.0)


@dataclass(frozen=True)
class LegTuning:
    """Everything the leg networks need, derived from the reference.

    Attributes:
        coxa_thresholds: (6, 4) coxa angle of sensors S1, S1,1, S1,2, S2, rad.
        targets: (6, 4, 3) angle each joint reaches at the end of each phase, rad.
        direction: (6, 4, 3) sign of each joint's motion in each phase (0: held still).
        rates: (6, 4, 6) firing rate every motor neuron is driven to in each phase, Hz.
        currents: (6, 4, 6) the injected currents that give those rates.
        inverse_rates: Rate grid of the inverse f-I curve, Hz (from 0, increasing).
        inverse_currents: The currents at those rates.
        gain: (6, 3) rad per spike of each joint (K of the rate integration).
        freeze_current: Current into both neurons of a pair that holds its joint.
        durations: (6, 4) reference duration of each phase, s.
        start: (6, 3) joint angles at the start of the cycle (the AEP), rad.
        joint_low: (6, 3) smallest reference angle of each joint, rad.
        joint_high: (6, 3) largest reference angle of each joint, rad.
    """

    coxa_thresholds: np.ndarray
    targets: np.ndarray
    direction: np.ndarray
    rates: np.ndarray
    currents: np.ndarray
    inverse_rates: np.ndarray
    inverse_currents: np.ndarray
    gain: np.ndarray
    freeze_current: float
    durations: np.ndarray
    start: np.ndarray
    joint_low: np.ndarray
    joint_high: np.ndarray


def tune(
    reference: LegReference,
    period_s: float,
    preset: str,
    dt_ms: float,
    max_rate_hz: float = 200.0,
    freeze_rate_hz: float = 40.0,
    overdrive: float = 1.3,
    threshold_margin: float = 0.08,
) -> LegTuning:
    """Derive the leg networks' thresholds, currents and gains from the reference.

    Args:
        reference: Reference joint trajectories.
        period_s: Duration of one reference cycle, s.
        preset: Izhikevich preset of the motor neurons.
        dt_ms: Neural step, ms.
        max_rate_hz: Rate of the fastest motion of each joint.
        freeze_rate_hz: Rate of both neurons of a held joint.
        overdrive: Factor on the CTr and FTi rates, > 1, so that they reach their position
            sensors within the phase even after the neurons' latency; the coxa is driven at
            the reference rate (its thresholds end the phases), and so is the late swing,
            so that the foot comes down at the AEP, not before.
        threshold_margin: Share of the coxa's excursion by which a sensor fires before the
            reference's extreme, so that it fires even when the joint falls a little short.

    Returns:
        The tuning.
    """
    if not (math.isfinite(period_s) and period_s > 0):
        raise ValueError(f"period_s = {period_s!r}: expected a duration in s > 0")
    starts = reference.path.phase_starts()
    sample_at = np.concatenate([starts[:4], [starts[4] - 1e-9]])
    angles = reference.at(sample_at)  # (5, 6, 3): phase boundaries
    durations = np.diff(starts) * period_s  # (4,)
    delta = angles[1:] - angles[:-1]  # (4, 6, 3)
    velocity = delta / durations[:, None, None]
    gain = np.abs(velocity).max(axis=0) / max_rate_hz  # (6, 3) rad per spike
    rates = np.abs(velocity) / gain[None]
    rates[:LATE_SWING, :, CTR:] *= overdrive  # late swing comes down at the reference pace
    curve = f_i_curve(preset, dt_ms)
    small = rates < 0.05 * max_rate_hz  # too slow to be worth a pair's motion: held
    direction = np.where(small, 0, np.sign(delta)).astype(np.int64)
    agonist_current = current_for_rate(np.where(small, 0.0, rates), curve)
    motor_rates = np.zeros((N_LEGS, N_PHASES, N_MOTOR))
    currents = np.zeros((N_LEGS, N_PHASES, N_MOTOR))
    for phase in range(N_PHASES):
        for joint in range(N_JOINTS):
            for sign, neuron in ((1, 2 * joint), (-1, 2 * joint + 1)):
                mine = direction[phase, :, joint] == sign
                motor_rates[mine, phase, neuron] = rates[phase, mine, joint]
                currents[mine, phase, neuron] = agonist_current[phase, mine, joint]
    inverse_rates, inverse_currents = inverse_curve(curve)
    coxa = reference.joints[:, :, THC]
    coxa_at = angles[:, :, THC]  # (5, 6)
    excursion = coxa.max(axis=0) - coxa.min(axis=0)
    margin = threshold_margin * excursion
    thresholds = np.stack(
        [
            coxa_at[EARLY_STANCE] - margin,  # S1: AEP reached (end of late swing)
            coxa_at[LATE_STANCE] + margin,  # S1,1: mid-stance (with ground contact)
            coxa_at[EARLY_SWING] + margin,  # S1,2: PEP reached
            coxa_at[LATE_SWING] + 0.5 * margin,  # S2: most retracted (end of early swing)
        ],
        axis=1,
    )
    return LegTuning(
        coxa_thresholds=thresholds,
        targets=np.transpose(angles[1:], (1, 0, 2)).copy(),
        direction=np.transpose(direction, (1, 0, 2)).copy(),
        rates=motor_rates,
        currents=currents,
        inverse_rates=inverse_rates,
        inverse_currents=inverse_currents,
        gain=gain,
        freeze_current=float(current_for_rate(np.array(freeze_rate_hz), curve)),
        durations=np.repeat(durations[None], N_LEGS, axis=0),
        start=angles[0].copy(),
        joint_low=reference.joints.min(axis=0),
        joint_high=reference.joints.max(axis=0),
    )
