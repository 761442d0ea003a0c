"""MJCF pieces that the simple legged bodies share: segments, hinges, servos, feet.

Every value is given in SI and written through the body's :class:`~locomotor.bodies.mjcf.Units`.
Robot geoms collide with the world only (:mod:`locomotor.bodies.mjcf`'s collision bits).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from locomotor.bodies.mjcf import (
    HIDDEN_SITE_GROUP,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    ROBOT_GROUP,
    Units,
    element,
)
from locomotor.parameters import check_fields, param

PITCH_AXIS = (0.0, -1.0, 0.0)
"""Hinge axis about -y: a positive angle swings a hanging segment's tip forward (+x)."""


@dataclass(frozen=True)
class ServoJoint:
    """A hinge under a position servo, with a parallel damper.

    Attributes:
        kp: Servo stiffness, N m/rad.
        kv: Servo velocity gain, N m s/rad.
        max_torque: Servo torque limit, N m.
        damping: Parallel damper, N m s/rad.
        armature: Reflected rotor inertia, kg m^2.
        range_deg: Symmetric joint range about rest, degrees.
    """

    kp: float = param(unit="N m/rad", low=0.0)
    kv: float = param(unit="N m s/rad", low=0.0)
    max_torque: float = param(unit="N m", low=0.0)
    damping: float = param(unit="N m s/rad", low=0.0)
    armature: float = param(unit="kg m^2", low=0.0)
    range_deg: float = param(unit="deg", low=0.0)

    def __post_init__(self) -> None:
        check_fields(self, "ServoJoint")


def hinge(units: Units, name: str, range_deg: float, stiffness: float = 0.0,
          damping: float = 0.0, armature: float = 0.0) -> ET.Element:
    """A limited pitch hinge (SI stiffness N m/rad, damping N m s/rad, armature kg m^2)."""
    limit = math.radians(range_deg)
    return element("joint", name=name, type="hinge", axis=PITCH_AXIS,
                   stiffness=units.torque(stiffness), damping=units.torque(damping),
                   armature=units.torque(armature), range=(-limit, limit), limited="true")


def servo_hinge(units: Units, name: str, joint: ServoJoint) -> ET.Element:
    """The hinge of a servo joint (no spring: the servo holds the rest posture)."""
    return hinge(units, name, joint.range_deg, 0.0, joint.damping, joint.armature)


def position_servo(units: Units, name: str, joint: ServoJoint) -> ET.Element:
    """A position actuator named as the joint it drives, over the joint's range."""
    limit = math.radians(joint.range_deg)
    torque = units.torque(joint.max_torque)
    return element("position", name=name, joint=name, kp=units.torque(joint.kp),
                   kv=units.torque(joint.kv), ctrlrange=(-limit, limit),
                   forcerange=(-torque, torque))


MAX_TARGET_SPEED = 100.0
"""Largest target speed an integrating servo takes, rad/s (far above any gait's)."""


def integrating_servo(units: Units, name: str, joint: ServoJoint) -> ET.Element:
    """A position servo whose target integrates its command, a target speed in rad/s.

    MuJoCo's ``intvelocity`` actuator: the target is an actuator state that starts at 0
    (the rest posture) and moves at the commanded speed within the joint's range. A
    controller that commands, over each control step, the chord of its target curve
    between the step's ends gives the servo that curve interpolated at every physics
    step, not held for a whole control step.
    """
    limit = math.radians(joint.range_deg)
    torque = units.torque(joint.max_torque)
    return element("intvelocity", name=name, joint=name, kp=units.torque(joint.kp),
                   kv=units.torque(joint.kv), actrange=(-limit, limit),
                   ctrlrange=(-MAX_TARGET_SPEED, MAX_TARGET_SPEED),
                   forcerange=(-torque, torque))


def robot_geom(name: str, **attributes: object) -> ET.Element:
    """A geom of the body: it collides with the world only, and is drawn in the robot's group."""
    return element("geom", name=name, contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY,
                   group=str(ROBOT_GROUP), **attributes)


def segment(units: Units, name: str, end: tuple[float, float, float], radius: float,
            mass: float) -> ET.Element:
    """A capsule from a body's origin to ``end`` (m), of ``mass`` kg."""
    return robot_geom(name, type="capsule", fromto=(0.0, 0.0, 0.0, *units.lens(end)),
                      size=(units.len(radius),), mass=units.kg(mass), rgba="0.5 0.5 0.55 1")


def foot(units: Units, leg: str, pos: tuple[float, float, float], radius: float,
         friction: float, width: float = 0.0) -> tuple[ET.Element, ET.Element, ET.Element]:
    """A leg's foot: a massless sphere, a site around it and the site's touch sensor.

    With ``width`` > 0 the foot is a paw: a capsule of that length (m, between its
    caps' centres) across the body (along y), so that a single foot in stance can bear a
    roll moment, and the site a box around it.

    Names: ``{leg}_foot_geom``, ``{leg}_foot``, ``{leg}_foot_touch``.
    """
    look = {"size": (units.len(radius),), "mass": units.kg(0.0),
            "friction": (friction, 0.005, 1e-4), "rgba": "0.15 0.15 0.15 1"}
    if width > 0.0:
        x, y, z = pos
        geom = robot_geom(f"{leg}_foot_geom", type="capsule",
                          fromto=(*units.lens((x, y - width / 2, z)),
                                  *units.lens((x, y + width / 2, z))), **look)
        margin = 1.5 * radius
        site = element("site", name=f"{leg}_foot", type="box", pos=units.lens(pos),
                       size=units.lens((margin, width / 2 + margin, margin)),
                       group=str(HIDDEN_SITE_GROUP))
    else:
        geom = robot_geom(f"{leg}_foot_geom", type="sphere", pos=units.lens(pos), **look)
        site = element("site", name=f"{leg}_foot", type="sphere", pos=units.lens(pos),
                       size=(units.len(1.5 * radius),), group=str(HIDDEN_SITE_GROUP))
    touch = element("touch", name=f"{leg}_foot_touch", site=f"{leg}_foot")
    return geom, site, touch


def zigzag_leg(thigh: float, shank: float, bend_deg: float) -> tuple[
        tuple[float, float, float], tuple[float, float, float]]:
    """Knee and foot offsets (m) of a two-segment leg whose foot lies straight below its hip.

    The thigh leans forward by ``bend_deg`` from the vertical; the shank leans back so far
    that the foot ends below the hip.

    Returns:
        The knee relative to the hip, and the foot relative to the knee.
    """
    lean = math.radians(bend_deg)
    knee = (thigh * math.sin(lean), 0.0, -thigh * math.cos(lean))
    drop = shank**2 - knee[0] ** 2
    if drop <= 0:
        raise ValueError(f"bend_deg = {bend_deg!r}: the shank ({shank!r} m) cannot reach below "
                         "the hip; expected a smaller bend")
    return knee, (-knee[0], 0.0, -math.sqrt(drop))


def zigzag_standing_height(thigh: float, shank: float, bend_deg: float,
                           foot_radius: float) -> float:
    """Height of the hip above the ground of a :func:`zigzag_leg` standing on its foot, m."""
    knee, ankle = zigzag_leg(thigh, shank, bend_deg)
    return -(knee[2] + ankle[2]) + foot_radius
