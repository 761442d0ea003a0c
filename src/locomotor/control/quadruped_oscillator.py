"""The running quadruped's open-loop oscillator, P_i(t) = A_i sin(2 pi f t + phi_i) + B_i.

Eight motor variables set the four legs' amplitudes, offsets and phase offsets (the
paper's eqs. 2.5-2.8, and "the other motor parameters defined accordingly"): for X in A,
B and phi,

    X_fore,left  = X0 - dX_lat / 2 - dX_long / 2
    X_fore,right = X0 + dX_lat / 2 - dX_long / 2
    X_hind,left  = X0 - dX_lat / 2 + dX_long / 2
    X_hind,right = X0 + dX_lat / 2 + dX_long / 2

The mean phase phi0 only shifts every leg's clock alike, so it is no motor variable (0
here); the gait is the phase pattern dphi_lat, dphi_long. The default
(:data:`DEFAULT_MOTOR`) is a bound: left and right in phase (dphi_lat = 0), fore and hind
half a cycle apart (dphi_long = pi). The frequency f is the same for every leg and fixed.

The motor vector may be set at any control step (:meth:`QuadrupedOscillator.set_motor`, a
learner writing it): each leg's A_i, B_i and phi_i follow the new values through a
first-order lag of ``smoothing_s``, so that the hip targets stay continuous, and the clock
2 pi f t runs on unchanged (phase-continuous). A run starts from rest: the amplitudes and
offsets rise from 0 through the same lag while the phases start at their values.

The hips' servos integrate their command (:func:`~locomotor.bodies.limbs.integrating_servo`):
the command of a control step is the chord speed of each target between the step's ends,
as the hopper's :class:`~locomotor.control.hip_oscillator.HipOscillator`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from locomotor.bodies.running_quadruped import RUNNING_LEGS
from locomotor.sim.observation import Observation

MOTOR_VARIABLES: tuple[str, ...] = ("A0", "dA_lat", "dA_long", "B0", "dB_lat", "dB_long",
                                    "dphi_lat", "dphi_long")
"""The eight motor variables, in the motor vector's order (rad)."""

DEFAULT_MOTOR: dict[str, float] = {"A0": 0.25, "dA_lat": 0.0, "dA_long": 0.0, "B0": 0.2,
                                   "dB_lat": 0.0, "dB_long": 0.0, "dphi_lat": 0.0,
                                   "dphi_long": math.pi}
"""The default gait, a bound (docs/quadruped.md)."""

LEG_SIGNS: np.ndarray = np.array([(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)])
"""Per leg, in :data:`~locomotor.bodies.running_quadruped.RUNNING_LEGS` order (LF, RF, LH,
RH): the sign of dX_lat / 2 and of dX_long / 2 in eqs. 2.5-2.8."""


def leg_parameters(motor: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each leg's amplitude, offset and phase offset (rad, legs LF RF LH RH) by eqs. 2.5-2.8.

    Args:
        motor: The eight motor variables in :data:`MOTOR_VARIABLES` order.
    """
    lat, long = LEG_SIGNS[:, 0] / 2.0, LEG_SIGNS[:, 1] / 2.0
    amplitude = motor[0] + lat * motor[1] + long * motor[2]
    offset = motor[3] + lat * motor[4] + long * motor[5]
    phase = lat * motor[6] + long * motor[7]
    return amplitude, offset, phase


def motor_vector(values: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
    """The eight motor variables as an array, checked.

    Args:
        values: Eight numbers in :data:`MOTOR_VARIABLES` order, or a mapping of some of the
            names to values (the rest from :data:`DEFAULT_MOTOR`).

    Raises:
        ValueError: Naming the bad value: an unknown name, a count other than eight, a
            non-finite value, or a leg amplitude A_i <= 0.
    """
    if isinstance(values, Mapping):
        unknown = sorted(set(values) - set(MOTOR_VARIABLES))
        if unknown:
            raise ValueError(f"motor variables {unknown}: expected names among "
                             f"{', '.join(MOTOR_VARIABLES)}")
        merged = {**DEFAULT_MOTOR, **values}
        raw = [merged[name] for name in MOTOR_VARIABLES]
    else:
        raw = list(values)
    if len(raw) != len(MOTOR_VARIABLES):
        raise ValueError(f"motor vector of {len(raw)} values: expected "
                         f"{len(MOTOR_VARIABLES)} ({', '.join(MOTOR_VARIABLES)})")
    for name, value in zip(MOTOR_VARIABLES, raw, strict=True):
        if (isinstance(value, bool) or not isinstance(value, int | float | np.number)
                or not math.isfinite(value)):
            raise ValueError(f"{name} = {value!r}: expected a finite number of rad")
    vector = np.array(raw, dtype=float)
    amplitude = leg_parameters(vector)[0]
    if not np.all(amplitude > 0):
        leg = int(np.argmin(amplitude))
        a0, lat, long = (float(v) for v in vector[:3])
        raise ValueError(f"A0 = {a0!r}, dA_lat = {lat!r}, dA_long = {long!r}: the "
                         f"{RUNNING_LEGS[leg]} leg's amplitude is {float(amplitude[leg]):.6g} "
                         "rad; expected every leg's amplitude > 0 rad")
    return vector


class QuadrupedOscillator:
    """Four hips driven by P_i = A_i sin(2 pi f t + phi_i) + B_i from eight motor variables.

    Args:
        frequency: f, Hz (> 0), the same for every leg.
        motor: The motor variables (see :func:`motor_vector`); default :data:`DEFAULT_MOTOR`.
        smoothing_s: Time constant of the lag through which A_i, B_i and phi_i follow the
            motor vector, s (>= 0; 0: at once).

    Raises:
        ValueError: On a frequency that is not a finite number > 0, a bad motor vector or
            a negative or non-finite smoothing time, naming it.
    """

    signal_names = ("LF_target", "RF_target", "LH_target", "RH_target", "clock_phase")

    def __init__(self, frequency: float,
                 motor: Sequence[float] | Mapping[str, float] | np.ndarray | None = None,
                 smoothing_s: float = 0.1) -> None:
        if (isinstance(frequency, bool) or not isinstance(frequency, int | float)
                or not math.isfinite(frequency) or frequency <= 0):
            raise ValueError(f"frequency = {frequency!r}: expected a finite number > 0 Hz")
        if (isinstance(smoothing_s, bool) or not isinstance(smoothing_s, int | float)
                or not math.isfinite(smoothing_s) or smoothing_s < 0):
            raise ValueError(f"smoothing_s = {smoothing_s!r}: expected a finite time >= 0 s")
        self.frequency = float(frequency)
        self.smoothing_s = float(smoothing_s)
        self._motor = motor_vector(DEFAULT_MOTOR if motor is None else motor)
        self._initial = self._motor.copy()
        self._command = np.zeros(len(LEG_SIGNS))
        self._signals = np.zeros(len(self.signal_names))
        self.reset(np.random.default_rng(0))

    @property
    def motor(self) -> np.ndarray:
        """The motor vector now in force (a copy), :data:`MOTOR_VARIABLES` order."""
        return self._motor.copy()

    def set_motor(self, motor: Sequence[float] | Mapping[str, float] | np.ndarray) -> None:
        """Follow ``motor`` from now on (the legs' parameters move to it through the lag).

        Raises:
            ValueError: On a bad motor vector (:func:`motor_vector`); nothing changes then.
        """
        self._motor = motor_vector(motor)
        self._goal = leg_parameters(self._motor)

    def reset(self, rng: np.random.Generator) -> None:
        """Clock 0, the initial motor vector, hips at rest (the servos' start); nothing drawn."""
        self._motor = self._initial.copy()
        self._goal = leg_parameters(self._motor)
        self.clock = 0.0
        self.amplitude = np.zeros(len(LEG_SIGNS))
        self.offset = np.zeros(len(LEG_SIGNS))
        self.phase = self._goal[2].copy()
        self.target = np.zeros(len(LEG_SIGNS))  # an integrating servo's target starts at rest

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Advance the clock and the lag by one control step; the hips' chord speeds."""
        gain = 1.0 if self.smoothing_s == 0 else -math.expm1(-dt / self.smoothing_s)
        amplitude, offset, phase = self._goal
        self.amplitude += gain * (amplitude - self.amplitude)
        self.offset += gain * (offset - self.offset)
        self.phase += gain * (phase - self.phase)
        self.clock += 2.0 * math.pi * self.frequency * dt
        end = self.amplitude * np.sin(self.clock + self.phase) + self.offset
        self._command[:] = (end - self.target) / dt
        self.target[:] = end
        return self._command

    def signals(self) -> np.ndarray:
        """The four hip targets (rad) and the clock phase 2 pi f t (rad)."""
        self._signals[:4] = self.target
        self._signals[4] = self.clock
        return self._signals
