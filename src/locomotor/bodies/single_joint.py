"""One isolated femur-tibia (FTi) joint of a hexapod preset, for joint-level experiments.

The femur is fixed to the world; the tibia hangs on the FTi hinge with the preset's parallel
torsion spring and damper (rest at joint angle 0), the reflected rotor inertia as armature, the
preset's joint range, and a position servo with the preset's stiffness, velocity gain and torque
limit (the same values :func:`locomotor.bodies.hexapod.build_hexapod` gives every actuated
joint). The hinge axis is vertical, so gravity exerts no torque on it: the joint moves only
under the servo, the spring and the damper, as a leg lifted off the ground with its femur held.

Sign convention as in the hexapod: positive joint angle is extension, negative is flexion. At
rest the tibia is at a right angle to the femur, in the horizontal plane.

Names: the fixed body ``femur``, the moving body ``tibia``, joint and actuator ``FTi``, the
tibia tip site ``tibia_tip``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from locomotor.bodies.hexapod import HexapodSpec
from locomotor.bodies.mjcf import ROBOT_GROUP, MjcfFragment, element

__all__ = ["JOINT_NAME", "LEG_TYPES", "SingleJointMechanics", "build_fti_joint", "fti_mechanics"]

JOINT_NAME = "FTi"
"""Name of the hinge and of its actuator."""
LEG_TYPES = ("front", "middle", "hind")
"""Leg pairs whose femur and tibia lengths can be used."""


@dataclass(frozen=True)
class SingleJointMechanics:
    """SI mechanics of the isolated joint (after any overrides).

    Attributes:
        servo_kp: Servo stiffness, N m/rad.
        servo_kv: Servo velocity gain, N m s/rad.
        max_torque: Servo torque limit, N m.
        spring_k: Parallel torsion-spring stiffness, N m/rad.
        damping: Parallel damper, N m s/rad.
        armature: Reflected rotor inertia, kg m^2.
        limit_rad: Symmetric joint range about rest, radians.
        femur: Femur length, m.
        tibia: Tibia length, m.
    """

    servo_kp: float
    servo_kv: float
    max_torque: float
    spring_k: float
    damping: float
    armature: float
    limit_rad: float
    femur: float
    tibia: float


def fti_mechanics(
    spec: HexapodSpec,
    leg_type: str = "front",
    spring_k: float | None = None,
    damping: float | None = None,
) -> SingleJointMechanics:
    """The FTi mechanics of one leg pair of ``spec``, with optional spring and damper overrides.

    Args:
        spec: Hexapod preset.
        leg_type: ``front``, ``middle`` or ``hind`` (segment lengths).
        spring_k: Spring stiffness (N m/rad, >= 0) instead of the preset's.
        damping: Damper (N m s/rad, >= 0) instead of the preset's.

    Returns:
        The mechanics.

    Raises:
        ValueError: On an unknown leg type or a negative or non-finite override.
    """
    if leg_type not in LEG_TYPES:
        raise ValueError(f"leg = {leg_type!r}: expected one of {list(LEG_TYPES)}")
    for name, value in (("spring_k", spring_k), ("damping", damping)):
        if value is not None and not (
            isinstance(value, int | float) and math.isfinite(value) and value >= 0.0
        ):
            raise ValueError(f"{name} = {value!r}: expected a finite value >= 0 or None")
    joints = spec.joints
    leg = spec.legs[LEG_TYPES.index(leg_type)]
    return SingleJointMechanics(
        servo_kp=joints.servo_kp,
        servo_kv=joints.servo_kv,
        max_torque=joints.max_torque,
        spring_k=joints.spring_k if spring_k is None else float(spring_k),
        damping=joints.damping if damping is None else float(damping),
        armature=joints.armature,
        limit_rad=math.radians(joints.range_deg),
        femur=leg.femur,
        tibia=leg.tibia,
    )


def build_fti_joint(spec: HexapodSpec, mechanics: SingleJointMechanics) -> MjcfFragment:
    """MJCF of a fixed femur and a tibia on the servo-driven, spring-loaded FTi hinge.

    Args:
        spec: Hexapod preset (units, segment radius, density).
        mechanics: From :func:`fti_mechanics`.

    Returns:
        The fragment (worldbody and actuator).
    """
    u = spec.units
    fragment = MjcfFragment()
    femur = element("body", name="femur", pos=(0.0, 0.0, u.len(0.5)))
    femur.append(
        element(
            "geom",
            name="femur_geom",
            type="capsule",
            fromto=u.lens((-mechanics.femur, 0.0, 0.0, 0.0, 0.0, 0.0)),
            size=(u.len(spec.leg_radius),),
            density=u.density(spec.density),
            contype="0",
            conaffinity="0",
            group=str(ROBOT_GROUP),
            rgba="0.45 0.35 0.25 1",
        )
    )
    tibia = element("body", name="tibia")
    tibia.append(
        element(
            "joint",
            name=JOINT_NAME,
            type="hinge",
            axis=(0.0, 0.0, 1.0),  # tibia along -y at rest; +z turns it toward +x: extension
            stiffness=u.torque(mechanics.spring_k),
            damping=u.torque(mechanics.damping),
            armature=u.torque(mechanics.armature),
            range=(-mechanics.limit_rad, mechanics.limit_rad),
            limited="true",
        )
    )
    tip = u.lens((0.0, -mechanics.tibia, 0.0))
    tibia.append(
        element(
            "geom",
            name="tibia_geom",
            type="capsule",
            fromto=(0.0, 0.0, 0.0, *tip),
            size=(u.len(spec.leg_radius),),
            density=u.density(spec.density),
            contype="0",
            conaffinity="0",
            group=str(ROBOT_GROUP),
            rgba="0.55 0.45 0.3 1",
        )
    )
    tibia.append(element("site", name="tibia_tip", pos=tip, size=(u.len(spec.leg_radius),)))
    femur.append(tibia)
    fragment.worldbody.append(femur)
    fragment.actuators.append(
        element(
            "position",
            name=JOINT_NAME,
            joint=JOINT_NAME,
            kp=u.torque(mechanics.servo_kp),
            kv=u.torque(mechanics.servo_kv),
            ctrlrange=(-mechanics.limit_rad, mechanics.limit_rad),
            forcerange=(-u.torque(mechanics.max_torque), u.torque(mechanics.max_torque)),
        )
    )
    return fragment
