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

What a config may change is :class:`FtiJointParams` (the leg pair, the spring and the
damper); :func:`fti_mechanics` gives the SI mechanics of a preset with those changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from locomotor.bodies.hexapod import HexapodSpec
from locomotor.bodies.mjcf import ROBOT_GROUP, MjcfFragment, element
from locomotor.parameters import check_fields, param

__all__ = [
    "JOINT_NAME",
    "LEG_TYPES",
    "FtiJointParams",
    "SingleJointMechanics",
    "build_fti_joint",
    "fti_mechanics",
]

JOINT_NAME = "FTi"
"""Name of the hinge and of its actuator."""
LEG_TYPES = ("front", "middle", "hind")
"""Leg pairs whose femur and tibia lengths can be used."""


@dataclass(frozen=True)
class FtiJointParams:
    """Which FTi joint of a preset, and the passive elements that replace the preset's.

    Attributes:
        leg: Leg pair whose femur and tibia lengths are used: ``front``, ``middle`` or
            ``hind`` (the Drosophibot paper's joint: the left front leg).
        spring_k: Parallel torsion-spring stiffness, N m/rad (None: the preset's).
        damping: Parallel damper, N m s/rad (None: the preset's).
    """

    leg: str = "front"
    spring_k: float | None = param(None, unit="N m/rad", low=0.0)
    damping: float | None = param(None, unit="N m s/rad", low=0.0)

    def __post_init__(self) -> None:
        if self.leg not in LEG_TYPES:
            raise ValueError(f"leg = {self.leg!r}: expected one of {list(LEG_TYPES)}")
        check_fields(self)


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


def fti_mechanics(spec: HexapodSpec, params: FtiJointParams | None = None) -> SingleJointMechanics:
    """The FTi mechanics of one leg pair of ``spec``, with its spring and damper overrides.

    Args:
        spec: Hexapod preset.
        params: The leg pair and the overrides (checked where built); None: the front leg
            with the preset's spring and damper.

    Returns:
        The mechanics.
    """
    params = FtiJointParams() if params is None else params
    spring_k, damping = params.spring_k, params.damping
    joints = spec.joints
    leg = spec.legs[LEG_TYPES.index(params.leg)]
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
