"""Random function generator (RFG): smooth random changes of chosen motor-layer parameters.

The mushroom-body motor-learning model (Arena et al. 2017; SPEC C3) searches for a motor
adaptation by perturbing a few parameters of the CPG walker's motor layer: at each attempt
the RFG draws a new value for every parameter, uniformly within the parameter's bounds, and
moves it there from its current value along a half cosine, reaching it within a set
transition time (a fraction of a step cycle)::

    p(t) = p0 + (p1 - p0) (1 - cos(pi s)) / 2,   s = clip((t - t0) / T, 0, 1)

so the change starts and ends with zero slope. :class:`MotorParameter` names what a
parameter is (a pair of legs, a joint, bias or gain) and :func:`apply_parameters` writes the
values into a :class:`~locomotor.control.cpg_walker.CpgWalker`'s live ``bias`` / ``gain``
arrays, both step phases alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from locomotor.bodies.legs import JOINT_NAMES, LEG_NAMES

__all__ = ["MotorParameter", "RandomFunctionGenerator", "apply_parameters", "parameter_values"]

KINDS = ("bias", "gain")


@dataclass(frozen=True)
class MotorParameter:
    """One motor-layer parameter the RFG may change.

    Attributes:
        name: What it is, e.g. ``"front_coxa_bias"``.
        legs: Legs it applies to (names, e.g. ``("L1", "R1")``), all set alike.
        joint: Joint name (``"ThC"`` coxa, ``"CTr"`` femur, ``"FTi"`` tibia).
        kind: ``"bias"`` (command offset) or ``"gain"`` (command amplitude), rad.
        low: Lowest value the RFG may draw, rad.
        high: Highest value, rad (> low).
        step_phases: Step phases it sets (0 stance, 1 swing): both for a joint that moves
            in both, swing only for one the walker moves only in swing (the CTr's lift and
            the FTi's fold).
        body_legs: The walked body's legs, in the order of the walker's ``bias`` / ``gain``
            rows (the CPG walker's hexapod by default).
    """

    name: str
    legs: tuple[str, ...]
    joint: str
    kind: str
    low: float
    high: float
    step_phases: tuple[int, ...] = (0, 1)
    body_legs: tuple[str, ...] = LEG_NAMES
    _legs: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _joint: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        unknown = [leg for leg in self.legs if leg not in self.body_legs]
        if not self.legs or unknown:
            raise ValueError(f"legs = {self.legs!r}: expected names among {self.body_legs}")
        if self.joint not in JOINT_NAMES:
            raise ValueError(f"joint = {self.joint!r}: expected one of {JOINT_NAMES}")
        if self.kind not in KINDS:
            raise ValueError(f"kind = {self.kind!r}: expected one of {KINDS}")
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(
                f"{self.name}: low, high = {self.low!r}, {self.high!r}: expected finite low < high"
            )
        if not self.step_phases or not set(self.step_phases) <= {0, 1}:
            raise ValueError(f"{self.name}: step_phases = {self.step_phases!r}: expected "
                             f"phases among 0 (stance) and 1 (swing)")
        if self.kind == "gain" and self.low < 0:
            raise ValueError(f"{self.name}: low = {self.low!r}: expected a gain >= 0")
        object.__setattr__(self, "_legs", tuple(self.body_legs.index(leg) for leg in self.legs))
        object.__setattr__(self, "_joint", JOINT_NAMES.index(self.joint))


def parameter_values(parameters: tuple[MotorParameter, ...], bias: np.ndarray,
                     gain: np.ndarray) -> np.ndarray:
    """(n,) current value of each parameter in (legs, joints, 2) ``bias`` / ``gain`` arrays.

    A parameter's value is read from its first leg and step phase (they are set alike).
    """
    source = {"bias": bias, "gain": gain}
    return np.array([source[p.kind][p._legs[0], p._joint, p.step_phases[0]]
                     for p in parameters])


def apply_parameters(parameters: tuple[MotorParameter, ...], values: np.ndarray,
                     bias: np.ndarray, gain: np.ndarray) -> None:
    """Write ``values`` (n,) into ``bias`` / ``gain`` (legs, joints, 2) in place.

    Each value goes to its parameter's legs and step phases.
    """
    target = {"bias": bias, "gain": gain}
    for p, value in zip(parameters, values, strict=True):
        for step_phase in p.step_phases:
            target[p.kind][list(p._legs), p._joint, step_phase] = value


class RandomFunctionGenerator:
    """Half-cosine moves of a set of parameters to random values within their bounds.

    Attributes:
        parameters: The parameters it changes.
        transition_s: Time each move takes, s.
        start_time: When the current move started, s.
        start: (n,) values at the start of the current move.
        target: (n,) values it moves to.
    """

    def __init__(self, parameters: tuple[MotorParameter, ...], transition_s: float,
                 rng: np.random.Generator) -> None:
        """Set up the generator.

        Args:
            parameters: The parameters (at least one).
            transition_s: Duration of each move, s (> 0).
            rng: Source of the random values (pass one seeded generator for repeatability).

        Raises:
            ValueError: On no parameters or a bad ``transition_s``.
        """
        if not parameters or not all(isinstance(p, MotorParameter) for p in parameters):
            raise ValueError(f"parameters = {parameters!r}: expected MotorParameters")
        if not (math.isfinite(transition_s) and transition_s > 0):
            raise ValueError(f"transition_s = {transition_s!r}: expected a time > 0 s")
        self.parameters = tuple(parameters)
        self.transition_s = float(transition_s)
        self._rng = rng
        self._low = np.array([p.low for p in parameters])
        self._high = np.array([p.high for p in parameters])
        self.start_time = 0.0
        self.start = np.zeros(len(parameters))
        self.target = np.zeros(len(parameters))

    def draw(self, time: float, current: np.ndarray) -> np.ndarray:
        """Start a move at ``time`` from ``current`` (n,) to new random values; returns them."""
        self.move(time, current, self._rng.uniform(self._low, self._high))
        return self.target.copy()

    def move(self, time: float, current: np.ndarray, target: np.ndarray) -> None:
        """Start a move at ``time`` from ``current`` to a given ``target`` (a replay, a return)."""
        self.start_time = float(time)
        self.start = np.array(current, dtype=float)
        self.target = np.array(target, dtype=float)

    def value(self, time: float) -> np.ndarray:
        """(n,) parameter values at ``time`` along the current move."""
        s = min(max((time - self.start_time) / self.transition_s, 0.0), 1.0)
        return self.start + (self.target - self.start) * 0.5 * (1.0 - math.cos(math.pi * s))
