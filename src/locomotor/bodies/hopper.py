"""A toy one-legged hopper: a trunk on a boom, a hip servo and a passive elastic knee.

The trunk slides fore-aft (``trunk_x``) and up-down (``trunk_z``) in the sagittal plane and
does not pitch, as a hopper held on a boom. Its one leg ``leg`` has a hip (``hip``, a
position servo; positive = foot forward) and a knee (``knee``) that only a torsion spring
and a damper hold: the knee's deflection is the leg's load signal. At rest the thigh leans
forward and the shank back, so that the foot lies straight below the hip.

Two presets: :func:`toy_hopper`, a stiff-kneed body that stands and bobs, and
:func:`paper_hopper`, the soft-kneed body of the hopping experiments, whose open-loop hip
oscillation P(t) = A sin(2 pi f t) + B hops forward, backward, with two-hop cycles and
chaotically as f moves through 2.3-3.2 Hz (docs/models.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.limbs import (
    ServoJoint,
    foot,
    hinge,
    integrating_servo,
    position_servo,
    robot_geom,
    segment,
    servo_hinge,
    zigzag_leg,
    zigzag_standing_height,
)
from locomotor.bodies.mjcf import SI, MjcfFragment, Units, element
from locomotor.parameters import check_fields, param

_ROOT = "trunk"
_LEG = "leg"

HIP_DRIVES = ("position", "integrating")
"""How the hip servo takes its command: a target angle (rad), or a target speed (rad/s)."""


@dataclass(frozen=True)
class HopperSpec(LeggedBody):
    """A one-legged body on a boom (SI values).

    Attributes:
        name: Preset name.
        body_length: Trunk length, m.
        trunk_radius: Trunk capsule radius, m.
        trunk_mass: Trunk mass, kg.
        thigh: Thigh length, m.
        shank: Shank length, m.
        segment_mass: Mass of the thigh and of the shank, kg.
        leg_radius: Segment capsule radius, m.
        foot_radius: Foot sphere radius, m.
        bend_deg: Thigh lean forward of the vertical at rest, degrees.
        hip: The hip servo.
        hip_drive: ``"position"``: the hip's command is its target angle, rad, held over a
            control step; ``"integrating"``: its command is the target's speed, rad/s, and
            the target (starting at rest, 0) moves at it within every physics step
            (:func:`~locomotor.bodies.limbs.integrating_servo`).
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
    trunk_radius: float = param(unit="m", low=0.0, low_open=True)
    trunk_mass: float = param(unit="kg", low=0.0, low_open=True)
    thigh: float = param(unit="m", low=0.0, low_open=True)
    shank: float = param(unit="m", low=0.0, low_open=True)
    segment_mass: float = param(unit="kg", low=0.0, low_open=True)
    leg_radius: float = param(unit="m", low=0.0, low_open=True)
    foot_radius: float = param(unit="m", low=0.0, low_open=True)
    bend_deg: float
    hip: ServoJoint
    knee_k: float = param(unit="N m/rad", low=0.0, low_open=True)
    knee_damping: float
    hip_drive: str = "position"
    knee_range_deg: float = 60.0
    friction: float = 1.0
    units: Units = SI
    physics_dt: float = param(5e-4, unit="s", low=0.0, low_open=True)
    contact_timeconst: float = param(4e-3, unit="s", low=0.0, low_open=True)
    contact_distance: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, "HopperSpec")
        if self.hip_drive not in HIP_DRIVES:
            raise ValueError(f"HopperSpec.hip_drive = {self.hip_drive!r}: expected one of "
                             f"{', '.join(HIP_DRIVES)}")
        zigzag_leg(self.thigh, self.shank, self.bend_deg)  # refuses a leg that cannot stand

    @property
    def standing_height(self) -> float:
        """Trunk centre (the hip) above the ground at rest, m."""
        return zigzag_standing_height(self.thigh, self.shank, self.bend_deg, self.foot_radius)

    @property
    def root_joints(self) -> tuple[str, ...]:
        """The boom's fore-aft and vertical slides."""
        return (f"{_ROOT}_x", f"{_ROOT}_z")

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        """The one leg: the hip actuated, the knee its load joint."""
        return (LegSpec(_LEG, ("hip",), f"{_LEG}_foot_geom", f"{_LEG}_foot",
                        f"{_LEG}_foot_touch", load_joint="knee"),)

    @property
    def model_name(self) -> str:
        """``hopper-{name}``."""
        return f"hopper-{self.name}"

    def build_mjcf(self) -> MjcfFragment:
        """The trunk on its slides at standing height, the leg, the hip servo, the foot sensor."""
        u, fragment = self.units, MjcfFragment()
        knee, ankle = zigzag_leg(self.thigh, self.shank, self.bend_deg)
        trunk = element("body", name=_ROOT, pos=(0.0, 0.0, u.len(self.standing_height)))
        for axis_name, axis in (("x", (1, 0, 0)), ("z", (0, 0, 1))):
            trunk.append(element("joint", name=f"{_ROOT}_{axis_name}", type="slide", axis=axis))
        half = self.body_length / 2 - self.trunk_radius
        trunk.append(robot_geom(
            f"{_ROOT}_geom", type="capsule", mass=u.kg(self.trunk_mass),
            fromto=u.lens((-half, 0, 0, half, 0, 0)), size=(u.len(self.trunk_radius),),
            rgba="0.35 0.4 0.5 1"))
        # A camera that follows the trunk from the side keeps the hopper in a video's view.
        trunk.append(element("camera", name="side", mode="trackcom",
                             pos=u.lens((0.0, -1.6, 0.05)), xyaxes=(1, 0, 0, 0, 0, 1)))
        thigh = element("body", name="thigh")
        thigh.append(servo_hinge(u, "hip", self.hip))
        thigh.append(segment(u, "thigh_geom", knee, self.leg_radius, self.segment_mass))
        shank = element("body", name="shank", pos=u.lens(knee))
        shank.append(hinge(u, "knee", self.knee_range_deg, self.knee_k, self.knee_damping))
        shank.append(segment(u, "shank_geom", ankle, self.leg_radius, self.segment_mass))
        geom, site, touch = foot(u, _LEG, ankle, self.foot_radius, self.friction)
        shank.extend((geom, site))
        thigh.append(shank)
        trunk.append(thigh)
        fragment.worldbody.append(trunk)
        servo = integrating_servo if self.hip_drive == "integrating" else position_servo
        fragment.actuators.append(servo(u, "hip", self.hip))
        fragment.sensors.append(touch)
        return fragment


def toy_hopper() -> HopperSpec:
    """A 2.2 kg hopper standing 32 cm high on a 60 N m/rad knee spring."""
    return HopperSpec(
        name="toy",
        body_length=0.30,
        trunk_radius=0.05,
        trunk_mass=2.0,
        thigh=0.16,
        shank=0.16,
        segment_mass=0.1,
        leg_radius=0.015,
        foot_radius=0.02,
        bend_deg=20.0,
        hip=ServoJoint(kp=30.0, kv=0.3, max_torque=15.0, damping=0.1, armature=0.002,
                       range_deg=60.0),
        knee_k=60.0,
        knee_damping=0.5,
    )


def paper_hopper() -> HopperSpec:
    """The hopper of the hopping experiments: 1.2 kg on a soft 5 N m/rad knee spring.

    Tuned (docs/models.md) so that the open-loop hip oscillation with A = 0.52 rad and
    B = -0.05 rad hops backward near 2.3-2.4 Hz, chaotically near 2.7-2.8 Hz (where the
    paper's behaviours lie), with two-hop cycles near 2.9-3.0 Hz and forward at one
    stride near 3.05-3.2 Hz. The hip servo integrates its command (a target speed), so
    that a 10 ms control step gives the sine interpolated at every physics step.
    """
    return HopperSpec(
        name="paper",
        body_length=0.30,
        trunk_radius=0.05,
        trunk_mass=1.0,
        thigh=0.16,
        shank=0.16,
        segment_mass=0.1,
        leg_radius=0.015,
        foot_radius=0.02,
        bend_deg=30.0,
        hip=ServoJoint(kp=100.0, kv=1.0, max_torque=15.0, damping=0.1, armature=0.002,
                       range_deg=60.0),
        hip_drive="integrating",
        knee_k=5.0,
        knee_damping=0.05,
        contact_distance=1e-3,  # the foot's clearance is measured (its touchdowns placed)
        # 0.25 ms: the stride return map at 2.40 Hz is still changing between 0.5 ms
        # (period 2) and 0.25 ms (period 1); the other regimes are the same at both.
        physics_dt=2.5e-4,
    )


HOPPER_PRESETS = {"toy": toy_hopper, "paper": paper_hopper}
"""The hopper presets by name."""
