"""Climbing a step: the phases, their success events and the parameters each phase adapts.

The mushroom-body paper (Arena et al. 2017, section 4; SPEC C3) splits climbing into an
approach and three phases, each with its own success event and its own motor-layer
parameters for the random function generator (:mod:`.rfg`):

1. front legs find a foothold on the step: front coxa bias, femur gain, tibia bias and gain;
   success when both front feet stand on the step's top;
2. the hind legs push the body up so the middle legs can climb: hind femur and tibia bias;
   success when the centre of mass is past the edge by ``com_margin``;
3. the hind legs climb: middle coxa gain and femur bias, hind coxa and femur gain; success
   when both hind feet stand on top.

The approach ends (phase 1 starts) when the front feet are within ``approach_distance`` of
the edge. Positions come from the simulation's geometry (the world's step is known), which
stands in for the paper's visual estimate of the step's distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import mujoco
import numpy as np

from locomotor.bodies.mjcf import Units
from locomotor.learn.rfg import MotorParameter
from locomotor.parameters import check_fields, param
from locomotor.sim.index import LeggedIndex

__all__ = ["ALL_LEGS", "CLIMB_PARAMETERS", "PARAMETER_NAMES", "ClimbPhase", "ClimbSensor",
           "StepEdge"]

FRONT, MIDDLE, HIND = ("L1", "R1"), ("L2", "R2"), ("L3", "R3")
ALL_LEGS = (*FRONT, *MIDDLE, *HIND)


class ClimbPhase(IntEnum):
    """Where a climb is: approaching, in phase 1, 2 or 3, or done."""

    APPROACH = 0
    FRONT_LEGS = 1
    BODY = 2
    HIND_LEGS = 3
    DONE = 4


def _bias(name: str, legs: tuple[str, ...], joint: str, limit: float) -> MotorParameter:
    return MotorParameter(name, legs, joint, "bias", -limit, limit)


def _gain(name: str, legs: tuple[str, ...], joint: str, high: float) -> MotorParameter:
    # The walker moves the CTr and FTi only in swing (lift, fold): their gains act there.
    phases = (0, 1) if joint == "ThC" else (1,)
    return MotorParameter(name, legs, joint, "gain", 0.0, high, phases)


# Bounds: biases within +-0.6 rad of the walking posture, gains up to 0.8 rad (the joints'
# range is +-80 deg; the walking amplitudes are 0.17-0.44 rad).
CLIMB_PARAMETERS: dict[ClimbPhase, tuple[MotorParameter, ...]] = {
    ClimbPhase.FRONT_LEGS: (
        _bias("front_coxa_bias", FRONT, "ThC", 0.6),
        _gain("front_femur_gain", FRONT, "CTr", 0.8),
        _bias("front_tibia_bias", FRONT, "FTi", 0.6),
        _gain("front_tibia_gain", FRONT, "FTi", 0.8),
    ),
    ClimbPhase.BODY: (
        _bias("hind_femur_bias", HIND, "CTr", 0.6),
        _bias("hind_tibia_bias", HIND, "FTi", 0.6),
    ),
    ClimbPhase.HIND_LEGS: (
        _gain("middle_coxa_gain", MIDDLE, "ThC", 0.8),
        _bias("middle_femur_bias", MIDDLE, "CTr", 0.6),
        _gain("hind_coxa_gain", HIND, "ThC", 0.8),
        _gain("hind_femur_gain", HIND, "CTr", 0.8),
    ),
}

PARAMETER_NAMES: dict[int, tuple[str, ...]] = {
    int(phase): tuple(p.name for p in params) for phase, params in CLIMB_PARAMETERS.items()}
"""The climbing parameters' names per phase number, in the order of their values."""


@dataclass(frozen=True)
class StepEdge:
    """The step a climb faces.

    Attributes:
        x: Position of its edge along the walking direction (+x), m.
        height: Its height, m.
        approach_distance: Front feet this close to the edge start phase 1, m.
        com_margin: The centre of mass this far past the edge ends phase 2, m.
    """

    x: float = param(unit="m")
    height: float = param(unit="m", low=0.0, low_open=True)
    approach_distance: float = param(unit="m", low=0.0, low_open=True)
    com_margin: float = param(unit="m", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


class ClimbSensor:
    """Reads a climb's progress from the simulation: feet on the step, COM past its edge."""

    def __init__(self, model: mujoco.MjModel, index: LeggedIndex, units: Units,
                 edge: StepEdge) -> None:
        self.edge = edge
        self._length = units.length
        self._foot = {leg: int(g) for leg, g in zip(index.leg_names, index.foot_geom,
                                                     strict=True)}
        self._radius = {leg: float(r) * units.length
                        for leg, r in zip(index.leg_names, index.foot_radius, strict=True)}
        self._root = int(index.root_body)
        del model

    def foot_position(self, data: mujoco.MjData, leg: str) -> np.ndarray:
        """(3,) position of a foot's centre, m."""
        return data.geom_xpos[self._foot[leg]] * self._length

    def on_step(self, data: mujoco.MjData, legs: tuple[str, ...]) -> bool:
        """Whether every foot of ``legs`` is above the step's top and past its edge."""
        for leg in legs:
            x, _, z = self.foot_position(data, leg)
            if not (x > self.edge.x + self._radius[leg]
                    and z > self.edge.height + 0.5 * self._radius[leg]):
                return False
        return True

    def com_x(self, data: mujoco.MjData) -> float:
        """Centre of mass of the whole body along the walking direction, m."""
        return float(data.subtree_com[self._root, 0] * self._length)

    def tilt_deg(self, data: mujoco.MjData) -> float:
        """Angle between the body's up axis and the vertical, deg (0 upright, 180 on its back)."""
        cos_tilt = float(data.xmat[self._root, 8])  # z component of the body's z axis
        return math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt))))

    def front_distance(self, data: mujoco.MjData) -> float:
        """Distance from the foremost front foot to the edge, m (negative once past it)."""
        return self.edge.x - max(self.foot_position(data, leg)[0] for leg in FRONT)

    def phase(self, data: mujoco.MjData, current: ClimbPhase) -> ClimbPhase:
        """The phase after ``current`` has been checked for its success event (or itself)."""
        near = self.front_distance(data) < self.edge.approach_distance
        if current == ClimbPhase.APPROACH and near:
            return ClimbPhase.FRONT_LEGS
        if current == ClimbPhase.FRONT_LEGS and self.on_step(data, FRONT):
            return ClimbPhase.BODY
        if current == ClimbPhase.BODY and self.com_x(data) > self.edge.x + self.edge.com_margin:
            return ClimbPhase.HIND_LEGS
        if current == ClimbPhase.HIND_LEGS and self.on_step(data, HIND):
            return ClimbPhase.DONE
        return current
