"""Decentralized spiking Walknet: six sensor-driven leg networks of Izhikevich motor neurons.

Each leg has six motor neurons in three agonist-antagonist pairs (protractor / retractor on
ThC, levator / depressor on CTr, extensor / flexor on FTi) and no rhythm of its own: its
step cycle, early / late stance then early / late swing, advances on sensor events, each of
which switches the currents injected into the motor neurons until the next one (the
paper's time windows):

========  ======================================  ===================================
sensor    fires when                              starts
========  ======================================  ===================================
S1        coxa protracted to the AEP              early stance (if rule 2 allows)
S1,1+GC   coxa at mid-stance with ground contact  late stance
S1,2      coxa retracted to the PEP               early swing (if rule 1 allows)
S2        coxa at its most retracted angle        late swing
S3 / S4   tibia at the phase's extension /        (tibia pair frozen: both neurons
          flexion target                          fire alike); femur likewise
========  ======================================  ===================================

The joint commands are the integrated, normalised spike-rate differences of the pairs. The
thresholds and currents come from inverse kinematics of a stereotyped tip path
(:mod:`.reference`, :mod:`.tuning`). Two inhibitory coordination rules couple neighbouring
legs (ipsilateral neighbours and the contralateral partner): (1) a leg at its PEP does not
start swing while a neighbour is not in stance (swinging, or not yet touched down); (2) a
leg at its AEP does not start stance while a neighbour in stance has not reached its PEP.
The attitude controller feeds roll and pitch onto the stance legs' depressor / levator
neurons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from locomotor.bodies.contract import require_leg_count
from locomotor.bodies.legs import JOINT_NAMES
from locomotor.control.walknet import kernel
from locomotor.control.walknet.reference import (
    EARLY_STANCE,
    EARLY_SWING,
    LATE_STANCE,
    N_JOINTS,
    N_LEGS,
    N_PHASES,
    PHASE_NAMES,
    LegReference,
    TipPath,
    solve_reference,
)
from locomotor.control.walknet.tuning import MOTOR_NEURONS, N_MOTOR, LegTuning, tune
from locomotor.neural import izhikevich as iz
from locomotor.parameters import param
from locomotor.sim.model import HexapodModel
from locomotor.sim.observation import Observation
from locomotor.sim.rates import neural_substeps

# Ipsilateral neighbours and the contralateral partner of a hexapod's legs, L1..R3 order.
NEIGHBOURS = {0: (1, 3), 1: (0, 2, 4), 2: (1, 5), 3: (4, 0), 4: (3, 5, 1), 5: (4, 2)}
TRIPOD_A = (0, 2, 4)  # L1, L3, R2: start at the AEP; the other tripod starts at the PEP


@dataclass(frozen=True)
class WalknetParams:
    """Parameters of the Walknet controller.

    Attributes:
        period_s: Duration of the reference step cycle the networks are tuned to, s.
        path: The stereotyped tip path of the reference.
        preset: Izhikevich preset of the motor neurons (class 1: graded rates from ~0 Hz).
        neural_dt_ms: Neural step, ms (the control step is split into such steps).
        rate_tau_ms: Time constant of the spike-rate traces, ms.
        max_rate_hz: Rate of each joint's fastest motion.
        rules: Coordination rules on.
        attitude: Attitude controller on.
        attitude_kp: CTr speed per radian of roll / pitch of a stance leg, 1/s (integral
            action on the tilt).
        attitude_kd: CTr speed per tilt speed (proportional action; flies sense body
            rotation rates with their halteres).
        attitude_ki: Integral action: speed of the body's posture tilt per radian of body
            tilt, 1/s; every leg's CTr posture offset is that tilt at the leg's place, so
            the correction lasts from one step to the next.
        posture_gain: Speed at which a CTr whose phase motion is done follows its posture
            offset, 1/s.
        posture_limit_deg: Largest posture offset, degrees.
        attitude_deadband_deg: Roll and pitch within this of level are left alone; the
            controller acts on the tilt beyond it, degrees. On flat ground the tilt is
            the gait's own rocking (twice per step, about 1 degree, halved by the
            filter) about a mean tilt of 0.2 degrees; reacting to it, the attitude
            controller made level walking worse.
        tilt_tau_ms: Time constant of the low-pass filter on roll and pitch, ms (20 ms
            halves the tripod gait's rocking at 13.6 Hz; the terrain's tilt changes
            below 2 Hz).
        posture_tau_ms: Time constant of the slower low-pass on roll and pitch that the
            posture integral reads, ms: longer than a step, so the rocking averages out
            and only a tilt that lasts, beyond the deadband, moves the posture.
        gc_hold_ms: Unbroken ground contact that counts as a touch-down, ms (so a foot
            that bounces off is not yet in stance for rule 1).
        min_dwell: Share of a phase's reference duration before a sensor may end it.
        initial_noise_mv: Spread of the motor neurons' initial voltage (from the seed), mV.
    """

    period_s: float = param(0.2, unit="s", low=0.0, low_open=True)
    path: TipPath = field(default_factory=TipPath)
    preset: str = "arena_class_1"
    neural_dt_ms: float = param(0.25, unit="ms", low=0.0, low_open=True)
    rate_tau_ms: float = param(5.0, unit="ms", low=0.0, low_open=True)
    max_rate_hz: float = param(200.0, unit="Hz", low=0.0, low_open=True)
    rules: bool = True
    attitude: bool = False
    attitude_kp: float = param(10.0, unit="1/s", low=0.0)
    attitude_kd: float = param(1.0, low=0.0)
    attitude_ki: float = param(2.0, unit="1/s", low=0.0)
    posture_gain: float = param(50.0, unit="1/s", low=0.0)
    posture_limit_deg: float = param(20.0, unit="deg", low=0.0)
    attitude_deadband_deg: float = param(0.3, unit="deg", low=0.0)
    tilt_tau_ms: float = param(20.0, unit="ms", low=0.0, low_open=True)
    posture_tau_ms: float = param(200.0, unit="ms", low=0.0, low_open=True)
    gc_hold_ms: float = param(10.0, unit="ms", low=0.0)
    min_dwell: float = param(0.3, low=0.0, high=1.0, high_open=True)
    initial_noise_mv: float = param(2.0, unit="mV", low=0.0)

    def __post_init__(self) -> None:
        for name in ("period_s", "neural_dt_ms", "rate_tau_ms", "max_rate_hz", "tilt_tau_ms",
                     "posture_tau_ms"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: expected a finite number > 0")
        for name in ("attitude_kp", "attitude_kd", "attitude_ki", "posture_gain",
                     "posture_limit_deg", "attitude_deadband_deg", "initial_noise_mv",
                     "gc_hold_ms"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: expected a finite number >= 0")
        if not (isinstance(self.min_dwell, int | float) and 0 <= self.min_dwell < 1):
            raise ValueError(f"min_dwell = {self.min_dwell!r}: expected a share in [0, 1)")
        iz.preset(self.preset)  # raises on an unknown name


class WalknetController:
    """The six leg networks (implements :class:`locomotor.sim.Controller`).

    A hexapod's controller: its coordination rules link named neighbours of six legs, so a
    body with another number of legs is refused.

    Attributes:
        leg_names: The body's legs, L1..R3.
        params: Parameters.
        reference: Reference trajectories the networks were tuned to.
        tuning: Thresholds, currents and gains derived from it.
        phase: (6,) current phase of each leg (EARLY_STANCE..LATE_SWING).
        command: (18,) joint commands, rad (a view of ``joint_command``).
        current: (6, 6) motor-neuron currents of the step being run.
        posture: (6,) CTr posture offset of each leg, rad (attitude control).
        posture_tilt: (2,) integrated roll and pitch the offsets level, rad.
        events: The event log: list of (time s, leg, code), code a phase entered or
            ``kernel.BLOCKED_SWING`` / ``kernel.BLOCKED_STANCE``.
        virtual: Virtual sensors that replace the real ones when set (see
            :mod:`.virtual`), else None.
    """

    def __init__(
        self,
        hexapod: HexapodModel,
        params: WalknetParams | None = None,
        reference: LegReference | None = None,
    ) -> None:
        require_leg_count(hexapod.body.leg_names, N_LEGS, "WalknetController",
                          "its coordination rules link a hexapod's neighbouring legs")
        self.leg_names = hexapod.body.leg_names
        self.params = params if params is not None else WalknetParams()
        p = self.params
        self.reference = reference if reference is not None else solve_reference(hexapod, p.path)
        self.tuning: LegTuning = tune(
            self.reference, p.period_s, p.preset, p.neural_dt_ms, max_rate_hz=p.max_rate_hz
        )
        t = self.tuning
        # Commands stay within 15 degrees of the reference's range (and the servos' range).
        self._low = np.maximum(
            t.joint_low - math.radians(15.0), hexapod.index.ctrl_low.reshape(N_LEGS, N_JOINTS)
        )
        self._high = np.minimum(
            t.joint_high + math.radians(15.0), hexapod.index.ctrl_high.reshape(N_LEGS, N_JOINTS)
        )
        self._min_dwell = p.min_dwell * t.durations
        self._max_window = 1.5 * t.durations
        self._max_window[:, EARLY_SWING] = t.durations[:, EARLY_SWING]
        self._neighbours = kernel.neighbour_table(NEIGHBOURS, N_LEGS)
        spec = hexapod.spec
        weight = np.zeros((N_LEGS, 2))
        for leg, name in enumerate(self.leg_names):
            geometry = spec.legs[leg % 3]
            weight[leg, 0] = geometry.attach_x / (0.5 * spec.body_length)
            weight[leg, 1] = 1.0 if name.startswith("L") else -1.0
        self._attitude_weight = weight
        self.network = iz.IzhikevichNetwork(
            iz.IzhikevichParams.from_preset(p.preset, N_LEGS * N_MOTOR), ()
        )
        self.neurons = iz.initial_state(self.network)
        self._stepper = iz.IzhikevichStepper(self.network, self.neurons, p.neural_dt_ms)
        self._substeps_dt, self._n_sub = math.nan, 0
        self.phase = np.zeros(N_LEGS, dtype=np.int64)
        self.t_phase = np.zeros(N_LEGS)
        self.frozen = np.zeros((N_LEGS, N_JOINTS), dtype=np.bool_)
        self.held = np.zeros(N_LEGS, dtype=np.bool_)
        self.touched = np.zeros(N_LEGS, dtype=np.bool_)
        self.settled = np.zeros(N_LEGS, dtype=np.bool_)
        self.contact_time = np.zeros(N_LEGS)
        self.posture = np.zeros(N_LEGS)
        self.posture_tilt = np.zeros(2)
        self.joint_command = np.zeros((N_LEGS, N_JOINTS))
        self.command = self.joint_command.reshape(-1)
        self.current = np.zeros((N_LEGS, N_MOTOR))
        self._current_flat = self.current.reshape(-1)
        self._counts = np.zeros(N_LEGS * N_MOTOR)
        self._trace = np.zeros(N_LEGS * N_MOTOR)
        self._events_now = np.full(N_LEGS, kernel.EVENT_NONE, dtype=np.int64)
        self._no_virtual = np.full(N_LEGS, -1, dtype=np.int64)
        self.events: list[tuple[float, int, int]] = []
        self.virtual = None
        self.time = 0.0
        self._last_tilt: tuple[float, float] | None = None
        self._slow_tilt = np.zeros(2)
        self._signals = np.zeros(2 * N_LEGS)
        self.signal_names = tuple(f"{leg}_phase" for leg in self.leg_names) + tuple(
            f"{leg}_held" for leg in self.leg_names
        )

    @property
    def flags(self) -> int:
        """The kernel flags of the current settings."""
        flags = kernel.RULES if self.params.rules else 0
        flags |= kernel.ATTITUDE if self.params.attitude else 0
        return flags | (kernel.VIRTUAL if self.virtual is not None else 0)

    def reset(self, rng: np.random.Generator) -> None:
        """Tripod start: L1, L3, R2 at the AEP, the others at the PEP; noise from ``rng``."""
        p, t = self.params, self.tuning
        for leg in range(N_LEGS):
            start_phase = EARLY_STANCE if leg in TRIPOD_A else EARLY_SWING
            self.phase[leg] = start_phase
            # The joints where the reference starts that phase.
            self.joint_command[leg] = t.start[leg] if start_phase == EARLY_STANCE else (
                t.targets[leg, LATE_STANCE]
            )
            self.frozen[leg] = t.direction[leg, start_phase] == 0
        self.t_phase[:] = 0.0
        self.held[:] = False
        self.touched[:] = True
        self.settled[:] = True
        self.contact_time[:] = 0.0
        self.posture[:] = 0.0
        self.posture_tilt[:] = 0.0
        self.neurons.v[:] = -65.0 + p.initial_noise_mv * rng.standard_normal(N_LEGS * N_MOTOR)
        self.neurons.u[:] = self.network.neurons.b * self.neurons.v
        self.neurons.spiked[:] = False
        self._counts[:] = 0.0
        self._trace[:] = 0.0
        self.events = [(0.0, leg, int(self.phase[leg])) for leg in range(N_LEGS)]
        self.time = 0.0
        self._last_tilt = None
        self._slow_tilt[:] = 0.0
        if self.virtual is not None:
            self.virtual.reset(rng)

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Sensors to events to currents, then the motor neurons over ``dt``; the commands."""
        p, t = self.params, self.tuning
        kernel.integrate_spikes(
            self._counts,
            self._trace,
            self.joint_command,
            t.gain,
            self._low,
            self._high,
            math.exp(-dt * 1e3 / p.rate_tau_ms),
            1e-3 * p.rate_tau_ms,
            dt,
        )
        raw_roll, raw_pitch = _roll_pitch(observation.body_quat)
        if self._last_tilt is None:
            self._last_tilt = (raw_roll, raw_pitch)
            self._slow_tilt[:] = (raw_roll, raw_pitch)
        # Low-pass the attitude (time constant tilt_tau_ms): foot impacts shake the body at
        # frequencies no leg can follow, and every spike they caused would move a joint.
        last_roll, last_pitch = self._last_tilt
        alpha = min(1.0, dt * 1e3 / p.tilt_tau_ms)
        roll = last_roll + alpha * (raw_roll - last_roll)
        pitch = last_pitch + alpha * (raw_pitch - last_pitch)
        self._last_tilt = (roll, pitch)
        slow = self._slow_tilt
        slow += min(1.0, dt * 1e3 / p.posture_tau_ms) * (np.array((raw_roll, raw_pitch)) - slow)
        # The controller acts on the tilt beyond the deadband only.
        band = math.radians(p.attitude_deadband_deg)
        roll, pitch = _beyond(roll, band), _beyond(pitch, band)
        roll_rate = (roll - _beyond(last_roll, band)) / dt
        pitch_rate = (pitch - _beyond(last_pitch, band)) / dt
        if p.attitude:
            self._integrate_posture(_beyond(slow[0], band), _beyond(slow[1], band), dt)
        virtual_events = self._no_virtual
        if self.virtual is not None:
            virtual_events = self.virtual.step(self, observation, dt)
        kernel.control_step(
            observation.joint_pos.reshape(N_LEGS, N_JOINTS),
            observation.foot_contact,
            roll,
            pitch,
            roll_rate,
            pitch_rate,
            virtual_events,
            self.flags,
            dt,
            self.phase,
            self.t_phase,
            self.frozen,
            self.held,
            self.touched,
            self.settled,
            self.contact_time,
            1e-3 * p.gc_hold_ms,
            t.coxa_thresholds,
            t.targets,
            t.direction,
            t.rates,
            t.inverse_rates,
            t.inverse_currents,
            self._min_dwell,
            self._max_window,
            self._neighbours,
            self._attitude_weight,
            p.attitude_kp if p.attitude else 0.0,
            p.attitude_kd if p.attitude else 0.0,
            p.posture_gain,
            self.posture,
            self.joint_command,
            self._trace,
            t.gain,
            1e-3 * p.rate_tau_ms,
            self.current,
            self._events_now,
        )
        self.time += dt
        if self._events_now.max() >= 0:
            for leg in np.flatnonzero(self._events_now >= 0):
                self.events.append((self.time, int(leg), int(self._events_now[leg])))
        if dt != self._substeps_dt:  # checked once per control step length, not every step
            self._n_sub, self._substeps_dt = neural_substeps(dt, p.neural_dt_ms), dt
        n_sub = self._n_sub
        step, counts, spiked = self._stepper.step, self._counts, self.neurons.spiked
        for _ in range(n_sub):
            step(self._current_flat)
            counts += spiked
        return self.command

    def _integrate_posture(self, roll: float, pitch: float, dt: float) -> None:
        """Integral action of the attitude controller: one posture plane for the body.

        The body's roll and pitch (their slow low-pass, ``posture_tau_ms``, beyond the
        deadband) are integrated at every step into a posture tilt, and
        each leg's CTr offset is that tilt at the leg's place (``-(x_leg pitch - side_leg
        roll)``). The integral is of the body's tilt, not gated by each leg's stance: a
        per-leg integral over the leg's own stance picks up the part of the gait's tilt
        oscillation that coincides with that stance, which has a mean of its own even when
        the body is level on average, so the offsets drift into a tilted posture. This
        integral rests only when the body's lasting tilt is within the deadband: on flat
        ground it leaves the posture alone (levelling the walk's mean tilt of 0.2 degrees
        made its rocking larger).
        """
        p = self.params
        limit = math.radians(p.posture_limit_deg)
        tilt = self.posture_tilt
        tilt[0] = min(max(tilt[0] + p.attitude_ki * roll * dt, -limit), limit)
        tilt[1] = min(max(tilt[1] + p.attitude_ki * pitch * dt, -limit), limit)
        weight = self._attitude_weight
        offset = -(weight[:, 0] * tilt[1] - weight[:, 1] * tilt[0])
        np.clip(offset, -limit, limit, out=self.posture)

    def signals(self) -> np.ndarray:
        """Each leg's phase (0 early stance .. 3 late swing) and whether a rule holds it."""
        self._signals[:N_LEGS] = self.phase
        self._signals[N_LEGS:] = self.held
        return self._signals

    def event_table(self) -> dict[str, dict[str, list[str]]]:
        """Per leg and sensor, the motor neurons excited in the phase it starts."""
        names = {"S1": EARLY_STANCE, "S1,1": LATE_STANCE, "S1,2": EARLY_SWING, "S2": 3}
        table: dict[str, dict[str, list[str]]] = {}
        for leg, leg_name in enumerate(self.leg_names):
            table[leg_name] = {
                sensor: [
                    MOTOR_NEURONS[m]
                    for m in range(N_MOTOR)
                    if self.tuning.currents[leg, phase, m] > 0
                ]
                for sensor, phase in names.items()
            }
        return table


def _beyond(angle: float, band: float) -> float:
    """The part of ``angle`` beyond ``band`` on either side (0 inside it)."""
    if angle > band:
        return angle - band
    if angle < -band:
        return angle + band
    return 0.0


def _roll_pitch(quat: np.ndarray) -> tuple[float, float]:
    w, x, y, z = float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


__all__ = [
    "JOINT_NAMES",
    "N_PHASES",
    "NEIGHBOURS",
    "PHASE_NAMES",
    "WalknetController",
    "WalknetParams",
]
