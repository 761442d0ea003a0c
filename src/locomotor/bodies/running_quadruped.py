"""The running quadruped: a box trunk on a free joint, four identical one-servo legs.

Legs ``LF``, ``RF``, ``LH``, ``RH`` (left/right, front/hind) hang from the trunk's corners.
Each has one hip servo (``{leg}_hip``, positive = foot forward) that swings a thigh; the
shank hangs from the thigh at a knee (``{leg}_knee``) that only a torsion spring and a
damper hold, as the hopper's (:mod:`locomotor.bodies.hopper`): the knee is passive and its
deflection is the leg's load signal. The hip servo integrates its command, a target speed
(:func:`~locomotor.bodies.limbs.integrating_servo`), so that a 10 ms control step gives an
oscillation interpolated at every physics step.

The trunk carries an IMU (``trunk_gyro``, ``trunk_accel``), a forward-looking camera
``front`` at its nose (the robot's eye: the paper's images are 32 x 24 pixels, see
:data:`FRONT_IMAGE`) and a ``side`` camera that tracks the body for videos. The chosen
masses, lengths and stiffnesses are documented in docs/quadruped.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.limbs import (
    ServoJoint,
    foot,
    hinge,
    integrating_servo,
    segment,
    servo_hinge,
    zigzag_leg,
    zigzag_standing_height,
)
from locomotor.bodies.mjcf import SI, MjcfFragment, Units, element
from locomotor.bodies.quadruped import box_trunk
from locomotor.parameters import check_fields, param

RUNNING_LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg order: left front, right front, left hind, right hind."""

FRONT_CAMERA = "front"
"""The trunk's forward-looking camera."""

FRONT_IMAGE = (32, 24)
"""Width and height of the front camera's image in the paper, pixels."""

_ROOT = "trunk"


@dataclass(frozen=True)
class RunningQuadrupedSpec(LeggedBody):
    """A four-legged runner with one hip servo and one passive elastic knee per leg (SI).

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
        bend_deg: Thigh lean forward of the vertical at rest, degrees (negative: the
            thigh leans back and the knee points backward, as a dog's hind leg).
        hip: Every hip's servo.
        knee_k: Knee torsion spring, N m/rad (rest at the standing posture).
        knee_damping: Knee damper, N m s/rad.
        knee_range_deg: Symmetric knee range about rest, degrees.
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
    hip: ServoJoint
    knee_k: float = param(unit="N m/rad", low=0.0, low_open=True)
    knee_damping: float = param(unit="N m s/rad", low=0.0)
    knee_range_deg: float = param(60.0, unit="deg", low=0.0, low_open=True)
    friction: float = 1.0
    units: Units = SI
    physics_dt: float = param(5e-4, unit="s", low=0.0, low_open=True)
    contact_timeconst: float = param(4e-3, unit="s", low=0.0, low_open=True)
    contact_distance: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, "RunningQuadrupedSpec")
        zigzag_leg(self.thigh, self.shank, self.bend_deg)  # refuses a leg that cannot stand

    @property
    def hip_drive(self) -> str:
        """How the hips take their command: ``"integrating"`` (a target speed, rad/s)."""
        return "integrating"

    @property
    def standing_height(self) -> float:
        """Trunk centre above the ground at rest, m: the hips' height."""
        return zigzag_standing_height(self.thigh, self.shank, self.bend_deg, self.foot_radius)

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        """The four legs: the hip actuated, the knee its load joint."""
        return tuple(LegSpec(leg, (f"{leg}_hip",), f"{leg}_foot_geom", f"{leg}_foot",
                             f"{leg}_foot_touch", load_joint=f"{leg}_knee")
                     for leg in RUNNING_LEGS)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The IMU's gyro and accelerometer."""
        return (f"{_ROOT}_gyro", f"{_ROOT}_accel")

    @property
    def model_name(self) -> str:
        """``running-quadruped-{name}``."""
        return f"running-quadruped-{self.name}"

    def build_mjcf(self) -> MjcfFragment:
        """The trunk standing at the origin, its legs, servos, sensors and cameras."""
        u, fragment = self.units, MjcfFragment()
        trunk = box_trunk(self, fragment, _ROOT)
        # The eye at the trunk's nose looks along +x (MuJoCo cameras look down their -z):
        # image x to the robot's right (-y), image y up (+z).
        nose = (self.body_length / 2 + 0.01, 0.0, self.trunk_height / 2)
        trunk.append(element("camera", name=FRONT_CAMERA, pos=u.lens(nose),
                             xyaxes=(0, -1, 0, 0, 0, 1), fovy=60))
        # A camera that follows the trunk from its right keeps the runner in a video's view.
        trunk.append(element("camera", name="side", mode="trackcom",
                             pos=u.lens((0.0, -1.5, 0.15)), xyaxes=(1, 0, 0, 0, 0, 1)))
        for leg in RUNNING_LEGS:
            x = self.body_length / 2 * (1.0 if leg[1] == "F" else -1.0)
            y = self.body_width / 2 * (1.0 if leg[0] == "L" else -1.0)
            trunk.append(self._leg(leg, (x, y, 0.0), fragment))
        fragment.worldbody.append(trunk)
        return fragment

    def _leg(self, leg: str, hip: tuple[float, float, float], fragment: MjcfFragment):
        u = self.units
        knee, ankle = zigzag_leg(self.thigh, self.shank, self.bend_deg)
        thigh = element("body", name=f"{leg}_thigh", pos=u.lens(hip))
        thigh.append(servo_hinge(u, f"{leg}_hip", self.hip))
        thigh.append(segment(u, f"{leg}_thigh_geom", knee, self.leg_radius, self.segment_mass))
        shank = element("body", name=f"{leg}_shank", pos=u.lens(knee))
        shank.append(hinge(u, f"{leg}_knee", self.knee_range_deg, self.knee_k,
                           self.knee_damping))
        shank.append(segment(u, f"{leg}_shank_geom", ankle, self.leg_radius, self.segment_mass))
        geom, site, touch = foot(u, leg, ankle, self.foot_radius, self.friction)
        shank.extend((geom, site))
        thigh.append(shank)
        fragment.actuators.append(integrating_servo(u, f"{leg}_hip", self.hip))
        fragment.sensors.append(touch)
        return thigh


def running_quadruped() -> RunningQuadrupedSpec:
    """The runner of the turning experiments: 2 kg, 30 cm long, soft knees (docs/quadruped.md)."""
    return RunningQuadrupedSpec(
        name="paper",
        body_length=0.30,
        body_width=0.24,
        trunk_height=0.05,
        trunk_mass=1.6,
        thigh=0.10,
        shank=0.10,
        segment_mass=0.05,
        leg_radius=0.01,
        foot_radius=0.015,
        # Knees pointing backward: with them the bound runs forward (towards the front
        # camera); a forward knee makes the same gait run backward (docs/quadruped.md).
        bend_deg=-30.0,
        hip=ServoJoint(kp=40.0, kv=0.4, max_torque=8.0, damping=0.05, armature=0.001,
                       range_deg=60.0),
        knee_k=4.0,
        knee_damping=0.05,
    )


RUNNING_QUADRUPED_PRESETS = {"paper": running_quadruped}
"""The running quadruped's presets by name."""
