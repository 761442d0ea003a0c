"""The compiled per-control-step logic of the Walknet leg controllers.

One call per control step does, for all six legs: integrate the motor neurons' spikes of
the last step into joint commands, read the sensors (coxa thresholds, joint position
sensors, ground contact), apply the coordination rules, switch phases, and write the
current every motor neuron gets during the next step. Kept apart from the controller
class so that its arrays are plain and the hot path is one call.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from locomotor.control.walknet.reference import EARLY_STANCE, EARLY_SWING, LATE_STANCE, LATE_SWING
from locomotor.control.walknet.tuning import CTR, S1, S2, S11, S12, THC

# Event codes written to the event log (one per phase entry, and one per blocked start).
EVENT_NONE = -1
ENTER = (EARLY_STANCE, LATE_STANCE, EARLY_SWING, LATE_SWING)  # entering phase p logs p
BLOCKED_SWING = 4  # rule 1 held a leg at its PEP
BLOCKED_STANCE = 5  # rule 2 held a leg at its AEP

# Flags of the step.
RULES = 1
ATTITUDE = 2
VIRTUAL = 4  # phases switch on the virtual events given, not on the sensors


@numba.njit(cache=True)
def integrate_spikes(counts, trace, command, gain, low, high, decay, tau_s, dt):
    """Rate traces from the spike counts of the last step, then the joint commands.

    trace[m] (Hz) relaxes with time constant ``tau_s`` and jumps by 1 / tau per spike, so its
    integral over time counts the spikes; command[l, j] += gain[l, j] (r_agonist -
    r_antagonist) dt, clipped to [low, high].
    """
    n_legs, n_joints = command.shape
    for leg in range(n_legs):
        for joint in range(n_joints):
            agonist = leg * 2 * n_joints + 2 * joint
            for m in (agonist, agonist + 1):
                trace[m] = trace[m] * decay + counts[m] / tau_s
                counts[m] = 0.0
            value = command[leg, joint] + gain[leg, joint] * (
                trace[agonist] - trace[agonist + 1]
            ) * dt
            command[leg, joint] = min(max(value, low[leg, joint]), high[leg, joint])


@numba.njit(cache=True, inline="always")
def _in_swing(phase):  # pragma: no cover - compiled
    return phase == EARLY_SWING or phase == LATE_SWING


@numba.njit(cache=True)
def control_step(
    joint_pos,
    contact,
    roll,
    pitch,
    roll_rate,
    pitch_rate,
    virtual_events,
    flags,
    dt,
    phase,
    t_phase,
    frozen,
    held,
    touched,
    settled,
    contact_time,
    gc_hold_s,
    thresholds,
    targets,
    direction,
    rates,
    inverse_rates,
    inverse_currents,
    min_dwell,
    max_window,
    neighbours,
    attitude_weight,
    attitude_kp,
    attitude_kd,
    posture_gain,
    posture,
    command,
    trace,
    gain,
    tau_s,
    current_out,
    events_out,
):  # pragma: no cover - compiled
    """Sensors to phases to motor-neuron currents, for every leg.

    Args:
        joint_pos: (6, 3) joint angles, rad.
        contact: (6,) ground contact per foot.
        roll: Body roll, rad.
        pitch: Body pitch, rad (positive nose down).
        roll_rate: d roll / dt, rad/s.
        pitch_rate: d pitch / dt, rad/s.
        virtual_events: (6,) phase each leg must enter now (virtual sensors), or -1.
        flags: RULES | ATTITUDE | VIRTUAL.
        dt: Control step, s.
        phase: (6,) phase of each leg (updated).
        t_phase: (6,) time in it, s (updated).
        frozen: (6, 3) joints whose position sensor has ended their motion (updated).
        held: (6,) legs a coordination rule holds this step (written).
        touched: (6,) the foot has touched the ground since the leg's stance began
            (updated).
        settled: (6,) the foot has been on the ground for ``gc_hold_s`` without a break
            since the leg's stance began (updated): what rule 1 waits for.
        contact_time: (6,) how long each foot has been on the ground without a break, s
            (updated).
        gc_hold_s: Unbroken contact that counts as touched down, s (a bounce does not).
        thresholds: (6, 4) coxa thresholds S1, S1,1, S1,2, S2, rad.
        targets: (6, 4, 3) joint angle at the end of each phase, rad.
        direction: (6, 4, 3) sign of each joint's motion per phase.
        rates: (6, 4, 6) motor-neuron rates per phase, Hz.
        inverse_rates: Rate grid of the inverse f-I curve, Hz.
        inverse_currents: Currents at those rates.
        min_dwell: (6, 4) time before a sensor may end a phase, s.
        max_window: (6, 4) time after which early swing / early stance end anyway, s.
        neighbours: (6, k) neighbour legs, -1 padded.
        attitude_weight: (6, 2) fore-aft and lateral position of each leg (sign, scale).
        attitude_kp: CTr speed per radian of tilt, 1/s (integral action on the tilt).
        attitude_kd: CTr speed per tilt speed (proportional action).
        posture_gain: Speed at which a held CTr follows its posture offset, 1/s.
        posture: (6,) CTr posture offset of each leg, rad (read; set by the controller
            from the body's integrated tilt): added to every CTr target, so the
            correction outlasts the stance it was made in.
        command: (6, 3) joint commands (the efference copy the position sensors read).
        trace: (36,) spike-rate traces, Hz.
        gain: (6, 3) rad per spike.
        tau_s: Time constant of the traces, s.
        current_out: (6, 6) motor-neuron currents of the next step (written; the rates
            through the inverse f-I curve).
        events_out: (6,) event code logged this step per leg, or -1 (written).
    """
    n_legs = phase.shape[0]
    rules = (flags & RULES) != 0
    virtual = (flags & VIRTUAL) != 0
    # Whether each leg has reached its PEP (at it in late stance, or already swinging):
    # what rule 2 waits for, read before any leg moves on this step.
    at_pep = np.zeros(n_legs, dtype=np.bool_)
    for leg in range(n_legs):
        p = phase[leg]
        at_pep[leg] = _in_swing(p) or (
            p == LATE_STANCE and joint_pos[leg, THC] <= thresholds[leg, S12]
        )
    in_swing = np.zeros(n_legs, dtype=np.bool_)
    for leg in range(n_legs):
        in_swing[leg] = _in_swing(phase[leg])
    drive = np.zeros(6)  # rates of one leg's motor neurons, Hz

    for leg in range(n_legs):
        events_out[leg] = EVENT_NONE
        p = phase[leg]
        t_phase[leg] += dt
        coxa = joint_pos[leg, THC]
        dwell = t_phase[leg] >= min_dwell[leg, p]
        new = -1
        held[leg] = False
        if virtual:
            new = virtual_events[leg]
        elif p == EARLY_STANCE:
            at_mid = coxa <= thresholds[leg, S11]
            if dwell and at_mid and (contact[leg] or t_phase[leg] >= max_window[leg, p]):
                new = LATE_STANCE  # without ground contact, when the phase's window closes
        elif p == LATE_STANCE:
            if dwell and coxa <= thresholds[leg, S12]:
                blocked = False
                if rules:  # rule 1: no swing while a neighbour is not yet in stance
                    for k in range(neighbours.shape[1]):
                        other = neighbours[leg, k]
                        # Not in stance: swinging, or in early stance and not yet touched
                        # down (for at most the early stance's window: a foot on rough
                        # ground may never make unbroken contact).
                        landing = (
                            phase[other] == EARLY_STANCE
                            and not settled[other]
                            and t_phase[other] < max_window[other, EARLY_STANCE]
                        )
                        if other >= 0 and (in_swing[other] or landing):
                            blocked = True
                if blocked:
                    held[leg] = True
                    events_out[leg] = BLOCKED_SWING
                else:
                    new = EARLY_SWING
        elif p == EARLY_SWING:
            if (dwell and coxa <= thresholds[leg, S2]) or t_phase[leg] >= max_window[leg, p]:
                new = LATE_SWING
        else:  # LATE_SWING
            if dwell and coxa >= thresholds[leg, S1]:
                blocked = False
                if rules:  # rule 2: no stance while a neighbour in stance has not reached PEP
                    for k in range(neighbours.shape[1]):
                        other = neighbours[leg, k]
                        if other >= 0 and not in_swing[other] and not at_pep[other]:
                            blocked = True
                if blocked:
                    held[leg] = True
                    events_out[leg] = BLOCKED_STANCE
                else:
                    new = EARLY_STANCE
        if new >= 0 and new != p:
            # Seen at once by the legs after this one: two neighbours reaching their PEP in
            # the same step must not both lift off (rule 1).
            in_swing[leg] = _in_swing(new)
            phase[leg] = new
            p = new
            t_phase[leg] = 0.0
            events_out[leg] = new
            if new == EARLY_STANCE:  # both kept through late stance
                touched[leg] = False
                settled[leg] = False
            for joint in range(3):
                frozen[leg, joint] = direction[leg, p, joint] == 0
        contact_time[leg] = contact_time[leg] + dt if contact[leg] else 0.0
        if contact[leg]:
            touched[leg] = True
        if contact_time[leg] >= gc_hold_s:
            settled[leg] = True
        # Position sensors end each joint's motion at the phase's target angle (on the
        # tibia these are the paper's S3 / S4). They read the commanded angle plus what the
        # rate traces will still add (gain * trace * tau), so the joint stops on target.
        base = leg * 6
        for joint in range(3):
            d = direction[leg, p, joint]
            if not frozen[leg, joint] and d != 0:
                a = base + 2 * joint
                pending = gain[leg, joint] * (trace[a] - trace[a + 1]) * tau_s
                target = targets[leg, p, joint] + (posture[leg] if joint == CTR else 0.0)
                if (command[leg, joint] + pending - target) * d >= 0.0:
                    frozen[leg, joint] = True
        drive[:] = 0.0
        for joint in range(3):
            a = 2 * joint
            if not (frozen[leg, joint] or (joint == THC and held[leg])):
                # A frozen pair, and the coxa pair of a leg a rule holds, is silent: its net
                # rate, hence the joint's motion, is exactly zero.
                drive[a] = rates[leg, p, a]
                drive[a + 1] = rates[leg, p, a + 1]
        if p == EARLY_STANCE and not touched[leg]:
            # Until the foot touches down the depressor keeps the late swing's drive (the
            # paper: "femur depressor continues to be active" in early stance).
            drive[2 * CTR] = rates[leg, LATE_SWING, 2 * CTR]
            drive[2 * CTR + 1] = rates[leg, LATE_SWING, 2 * CTR + 1]
        if (flags & ATTITUDE) != 0 and not _in_swing(p):
            # Roll / pitch feedback onto depression: a stance leg on the low side of the
            # body is pushed down (depressor), one on the high side drawn up (levator), at a
            # CTr speed kp * tilt + kd * tilt rate (kd: CTr angle in proportion to the tilt).
            tilt = attitude_weight[leg, 0] * pitch - attitude_weight[leg, 1] * roll
            tilt_rate = attitude_weight[leg, 0] * pitch_rate - attitude_weight[leg, 1] * roll_rate
            # A CTr whose motion is done follows the leg's posture offset.
            speed = -(attitude_kp * tilt + attitude_kd * tilt_rate)  # CTr speed, rad/s
            if frozen[leg, CTR]:
                a = base + 2 * CTR
                pending = gain[leg, CTR] * (trace[a] - trace[a + 1]) * tau_s
                error = targets[leg, p, CTR] + posture[leg] - command[leg, CTR] - pending
                # Within one spike of its target the joint holds: the position sensor
                # stops it up to a spike past the target, and servoing that remainder
                # makes the pair chatter a spike each way, which shakes every stance leg.
                spike = gain[leg, CTR]
                if error > spike:
                    speed += posture_gain * (error - spike)
                elif error < -spike:
                    speed += posture_gain * (error + spike)
            extra = speed / gain[leg, CTR]
            if extra < 0.0:
                drive[2 * CTR + 1] -= extra  # depressor
            else:
                drive[2 * CTR] += extra  # levator
        top = inverse_rates[inverse_rates.shape[0] - 1]
        for m in range(6):
            rate = min(drive[m], top)
            current = np.interp(rate, inverse_rates, inverse_currents)
            current_out[leg, m] = current if rate > 0.0 else 0.0
    return 0


def neighbour_table(neighbours: dict[int, tuple[int, ...]], n_legs: int) -> np.ndarray:
    """(n_legs, k) neighbour indices padded with -1."""
    width = max(len(v) for v in neighbours.values())
    table = np.full((n_legs, width), -1, dtype=np.int64)
    for leg, others in neighbours.items():
        table[leg, : len(others)] = others
    return table


def decay_factor(tau_s: float, dt: float) -> float:
    """exp(-dt / tau)."""
    return math.exp(-dt / tau_s)
