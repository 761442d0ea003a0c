"""A toy quadruped: a box trunk on a free joint, four legs of two servo-driven pitch hinges.

Legs ``LF``, ``RF``, ``LH``, ``RH`` (left/right, front/hind) hang from the trunk's corners;
each has a hip (``{leg}_hip``) and a knee (``{leg}_knee``) about the lateral axis, both
position servos (positive = the segment's tip forward). At rest the thigh leans forward and
the shank back, so that the foot lies straight below the hip and the trunk stands level
at ``standing_height``. An IMU site at the trunk's centre carries a gyro (``trunk_gyro``)
and an accelerometer (``trunk_accel``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.limbs import (
    ServoJoint,
    foot,
    position_servo,
    robot_geom,
    segment,
    servo_hinge,
    zigzag_leg,
    zigzag_standing_height,
)
from locomotor.bodies.mjcf import SI, MjcfFragment, Units, element
from locomotor.parameters import check_fields, param

QUADRUPED_LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg order: left front, right front, left hind, right hind."""
_ROOT = "trunk"


def box_trunk(body: Any, fragment: MjcfFragment, root: str = _ROOT) -> ET.Element:
    """A box trunk on a free joint at standing height, with an IMU (gyro, accelerometer).

    Args:
        body: A quadruped spec: its ``units``, ``standing_height``, ``body_length``,
            ``body_width``, ``trunk_height``, ``trunk_mass`` and ``leg_radius``.
        fragment: Receives the IMU's sensors ``{root}_gyro`` and ``{root}_accel``.
        root: The trunk's name.
    """
    u = body.units
    trunk = element("body", name=root, pos=(0.0, 0.0, u.len(body.standing_height)))
    trunk.append(element("freejoint", name=f"{root}_root"))
    trunk.append(robot_geom(
        f"{root}_geom", type="box", mass=u.kg(body.trunk_mass),
        size=u.lens((body.body_length / 2, body.body_width / 2, body.trunk_height / 2)),
        rgba="0.35 0.4 0.5 1"))
    trunk.append(element("site", name=f"{root}_imu", size=(u.len(body.leg_radius),)))
    fragment.sensors += [element("gyro", name=f"{root}_gyro", site=f"{root}_imu"),
                         element("accelerometer", name=f"{root}_accel", site=f"{root}_imu")]
    return trunk


@dataclass(frozen=True)
class QuadrupedSpec(LeggedBody):
    """A four-legged body (SI values).

    Attributes:
        name: Preset name.
        body_length: Trunk length, m (hips at its ends).
        body_width: Trunk width, m (hips at its sides).
        trunk_height: Trunk thickness, m.
        trunk_mass: Trunk mass, kg.
        thigh: Thigh length, m.
        shank: Shank length, m.
        segment_mass: Mass of each thigh and shank, kg.
        leg_radius: Segment capsule radius, m.
        foot_radius: Foot sphere radius, m.
        bend_deg: Thigh lean forward of the vertical at rest, degrees.
        joints: Servo of every hip and knee.
        friction: Foot sliding friction.
        units: Model units.
        physics_dt: Recommended physics step, s.
        contact_timeconst: Contact solref time constant, s.
        contact_distance: Foot clearance that counts as ground contact, m.
    """

    ROOT = _ROOT

    name: str
    body_length: float = param(unit="m", low=0.0, low_open=True)
    body_width: float = param(unit="m", low=0.0, low_open=True)
    trunk_height: float = param(unit="m", low=0.0, low_open=True)
    trunk_mass: float = param(unit="kg", low=0.0, low_open=True)
    thigh: float = param(unit="m", low=0.0, low_open=True)
    shank: float = param(unit="m", low=0.0, low_open=True)
    segment_mass: float = param(unit="kg", low=0.0, low_open=True)
    leg_radius: float = param(unit="m", low=0.0, low_open=True)
    foot_radius: float = param(unit="m", low=0.0, low_open=True)
    bend_deg: float
    joints: ServoJoint
    friction: float = 1.0
    units: Units = SI
    physics_dt: float = param(5e-4, unit="s", low=0.0, low_open=True)
    contact_timeconst: float = param(4e-3, unit="s", low=0.0, low_open=True)
    contact_distance: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, "QuadrupedSpec")
        zigzag_leg(self.thigh, self.shank, self.bend_deg)  # refuses a leg that cannot stand

    @property
    def standing_height(self) -> float:
        """Trunk centre above the ground at rest, m: the hips' height."""
        return zigzag_standing_height(self.thigh, self.shank, self.bend_deg, self.foot_radius)

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        """The four legs, hip then knee."""
        return tuple(LegSpec(leg, (f"{leg}_hip", f"{leg}_knee"), f"{leg}_foot_geom",
                             f"{leg}_foot", f"{leg}_foot_touch") for leg in QUADRUPED_LEGS)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The IMU's gyro and accelerometer."""
        return (f"{_ROOT}_gyro", f"{_ROOT}_accel")

    @property
    def model_name(self) -> str:
        """``quadruped-{name}``."""
        return f"quadruped-{self.name}"

    def build_mjcf(self) -> MjcfFragment:
        """The trunk standing at the origin, its four legs, servos, touch sensors and IMU."""
        fragment = MjcfFragment()
        trunk = box_trunk(self, fragment)
        for leg in QUADRUPED_LEGS:
            x = self.body_length / 2 * (1.0 if leg[1] == "F" else -1.0)
            y = self.body_width / 2 * (1.0 if leg[0] == "L" else -1.0)
            trunk.append(self._leg(leg, (x, y, 0.0), fragment))
        fragment.worldbody.append(trunk)
        return fragment

    def _leg(self, leg: str, hip: tuple[float, float, float], fragment: MjcfFragment):
        u = self.units
        knee, ankle = zigzag_leg(self.thigh, self.shank, self.bend_deg)
        thigh = element("body", name=f"{leg}_thigh", pos=u.lens(hip))
        thigh.append(servo_hinge(u, f"{leg}_hip", self.joints))
        thigh.append(segment(u, f"{leg}_thigh_geom", knee, self.leg_radius, self.segment_mass))
        shank = element("body", name=f"{leg}_shank", pos=u.lens(knee))
        shank.append(servo_hinge(u, f"{leg}_knee", self.joints))
        shank.append(segment(u, f"{leg}_shank_geom", ankle, self.leg_radius, self.segment_mass))
        geom, site, touch = foot(u, leg, ankle, self.foot_radius, self.friction)
        shank.extend((geom, site))
        thigh.append(shank)
        fragment.actuators += [position_servo(u, f"{leg}_hip", self.joints),
                               position_servo(u, f"{leg}_knee", self.joints)]
        fragment.sensors.append(touch)
        return thigh


def toy_quadruped() -> QuadrupedSpec:
    """A 4.8 kg, 40 cm quadruped standing 26 cm high on servos of 40 N m/rad."""
    return QuadrupedSpec(
        name="toy",
        body_length=0.40,
        body_width=0.20,
        trunk_height=0.06,
        trunk_mass=4.0,
        thigh=0.14,
        shank=0.14,
        segment_mass=0.1,
        leg_radius=0.015,
        foot_radius=0.02,
        bend_deg=30.0,
        joints=ServoJoint(kp=40.0, kv=0.5, max_torque=20.0, damping=0.2, armature=0.005,
                          range_deg=90.0),
    )
