"""The hopper's open-loop hip oscillator, P(t) = A sin(2 pi f t) + B, with f set per leg step.

The oscillator's phase advances by 2 pi f dt each control step, so a change of frequency
changes how fast the hip swings, never where it is (the target is continuous). A *leg
step* begins at a touchdown: the foot reaching the ground after at least ``min_flight_s``
in the air (shorter gaps are the foot's contact chattering, not a hop); the hopper starts
standing, so its first touchdown follows its first lift-off. Leg step 0 is everything
before the first touchdown; leg step i uses ``frequencies[i]`` (the last one
held once the list runs out), or the frequency :meth:`HipOscillator.set_frequency` gave
it (a learner choosing the next step's frequency at each touchdown).

For an integrating hip servo (``drive="integrating"``) the command of a control step is
the chord speed of the target between the step's ends, so that the servo's own target
follows P(t) through the step and equals it at every control step's end; for a position
servo it is P at the step's start, held.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from locomotor.bodies.hopper import HIP_DRIVES
from locomotor.sim.observation import Observation


def check_frequencies(name: str, frequencies: Sequence[float]) -> tuple[float, ...]:
    """``frequencies`` as a tuple, if it is a non-empty sequence of finite numbers > 0 Hz.

    Raises:
        ValueError: Naming ``name``, the value and what was expected.
    """
    values = tuple(frequencies) if isinstance(frequencies, Sequence | np.ndarray) else None
    if not values:
        raise ValueError(f"{name} = {frequencies!r}: expected a non-empty list of "
                         "frequencies > 0 Hz")
    for value in values:
        if (isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer)
                or not math.isfinite(value) or value <= 0):
            raise ValueError(f"{name} = {frequencies!r}: {value!r} is not a finite "
                             "frequency > 0 Hz")
    return tuple(float(value) for value in values)


class HipOscillator:
    """One hip driven by P(t) = A sin(phase) + B, the phase advancing at 2 pi f.

    Args:
        amplitude: A, rad (> 0).
        offset: B, rad.
        frequencies: Frequency of each leg step, Hz (step 0 starts the run).
        drive: The hip servo's drive, as :attr:`~locomotor.bodies.hopper.HopperSpec.hip_drive`.
        min_flight_s: Least time in the air before a ground contact counts as a touchdown.

    Raises:
        ValueError: On an amplitude or frequency that is not a finite number > 0, or an
            unknown drive, naming it.
    """

    signal_names = ("hip_target", "frequency", "leg_step", "phase")

    def __init__(self, amplitude: float, offset: float, frequencies: Sequence[float],
                 drive: str = "integrating", min_flight_s: float = 0.05) -> None:
        if (isinstance(amplitude, bool) or not isinstance(amplitude, int | float)
                or not math.isfinite(amplitude) or amplitude <= 0):
            raise ValueError(f"amplitude = {amplitude!r}: expected a finite number > 0 rad")
        if not (isinstance(offset, int | float) and math.isfinite(offset)):
            raise ValueError(f"offset = {offset!r}: expected a finite number of rad")
        if not (isinstance(min_flight_s, int | float) and math.isfinite(min_flight_s)
                and min_flight_s >= 0):
            raise ValueError(f"min_flight_s = {min_flight_s!r}: expected a finite time >= 0 s")
        if drive not in HIP_DRIVES:
            raise ValueError(f"drive = {drive!r}: expected one of {', '.join(HIP_DRIVES)}")
        self.amplitude, self.offset = float(amplitude), float(offset)
        self.frequencies = check_frequencies("frequencies", frequencies)
        self.drive = drive
        self.min_flight_s = float(min_flight_s)
        self._command = np.zeros(1)
        self._signals = np.zeros(len(self.signal_names))
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        """Phase 0, leg step 0, target at rest (the servo's own start); nothing is drawn."""
        self.phase = 0.0
        self.leg_step = 0
        self.frequency = self.frequencies[0]
        self.target = 0.0  # an integrating servo's target starts at rest
        self.touchdown_times: list[float] = []
        self._in_contact = True  # the hopper starts standing: a touchdown needs a lift-off
        self._lift_off = -math.inf

    def set_frequency(self, frequency: float) -> None:
        """Use ``frequency`` (Hz) from now on, until the next touchdown picks the next one."""
        self.frequency = check_frequencies("frequency", [frequency])[0]

    def touched_down(self, observation: Observation) -> bool:
        """Whether the foot has just touched down (after ``min_flight_s`` in the air)."""
        contact = bool(observation.foot_contact[0])
        touchdown = (contact and not self._in_contact
                     and observation.time - self._lift_off >= self.min_flight_s)
        if self._in_contact and not contact:
            self._lift_off = observation.time
        self._in_contact = contact
        return touchdown

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Count a touchdown, advance the phase by one control step, command the hip."""
        if self.touched_down(observation):
            self.leg_step += 1
            self.touchdown_times.append(observation.time)
            if self.leg_step < len(self.frequencies):
                self.frequency = self.frequencies[self.leg_step]
        start = self.amplitude * math.sin(self.phase) + self.offset
        self.phase += 2.0 * math.pi * self.frequency * dt
        end = self.amplitude * math.sin(self.phase) + self.offset
        if self.drive == "integrating":
            # The chord from the servo's target now to P at the step's end (at the first
            # step, from rest to P(dt)).
            self._command[0] = (end - self.target) / dt
            self.target = end
        else:
            self._command[0] = self.target = start
        return self._command

    def signals(self) -> np.ndarray:
        """The hip target (rad), the frequency (Hz), the leg step and the phase (rad)."""
        self._signals[:] = (self.target, self.frequency, self.leg_step, self.phase)
        return self._signals
