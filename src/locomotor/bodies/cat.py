"""A muscle-driven cat: a generic 3.0 kg cat's segments, moved by MuJoCo muscles on fixed tendons.

The trunk (``trunk``, a box on a free joint, with its IMU: ``trunk_quat``, ``trunk_gyro``,
``trunk_accel``) carries a head on a passive neck roll hinge (``neck_roll``, about the
body's x axis; a torsion spring and a damper hold it at 0) and four legs, ``LF``, ``RF``,
``LH``, ``RH``. A forelimb is a scapula fixed to the trunk, then the hinges
``{leg}_shoulder``, ``{leg}_elbow`` and ``{leg}_wrist`` between the upper arm, the forearm
and the carpals (with the metacarpals); a hindlimb hangs from the hinges ``{leg}_hip``,
``{leg}_knee`` and ``{leg}_ankle`` of the thigh, the shank and the tarsals. The digits are
fixed to the last segment and end in the foot sphere ``{leg}_foot_geom`` with its touch
sensor. Lengths and masses are measured ones (:mod:`locomotor.bodies.cat_data`).

The head carries a forward depth camera, :data:`HEAD_DEPTH_CAMERA`, just ahead of its sphere
at eye height (0.31 m standing), looking along the trunk's +x and tilted
:data:`HEAD_DEPTH_TILT_DEG` down, with a vertical field of view of
:data:`HEAD_DEPTH_FOVY_DEG` (64 deg across at 4:3): standing on flat ground, it sees the
ground from 0.17 m to 1.4 m ahead of itself, 0.8 m to each side at the far end
(:class:`~locomotor.vision.depth.DepthCamera` renders it). A camera has no mass and no
contacts: it changes no dynamics.

Angles: every leg hinge turns about the lateral axis, and a positive angle swings the distal
segment's tip forward (:data:`~locomotor.bodies.limbs.PITCH_AXIS`). Each angle is the
deviation from the standing posture, which is the model's ``qpos0``: the bodies are laid out
standing (a cat's zig-zag: the hind knee forward, the heel back, the forelimb near columnar
with the elbow back), so 0 is standing. In these terms

- shoulder: + protracts the limb (the foot forward), - retracts it;
- elbow (it points back): + flexes, - extends;
- wrist: + dorsiflexes (the ground's load in stance pushes it so), - palmar flexes;
- hip: + flexes (the thigh forward), - extends;
- knee (it points forward): + extends, - flexes;
- ankle (the heel back): + dorsiflexes (flexion), - plantar flexes (extension).

Muscles (one MuJoCo ``<muscle>`` ``{leg}_{M}`` on one fixed tendon ``{leg}_{M}_tendon`` each,
the leg joints' only actuators; commands are excitations, 0 to 1) pull as follows:

- hindlimb: ``BFA`` hip - (extends), ``IP`` hip + (flexes), ``VA`` knee + (extends), ``BFP``
  hip - and knee - (extends the hip, flexes the knee), ``TA`` ankle + (dorsiflexes), ``SOL``
  ankle - (plantar flexes); TA and SOL are our addition (the paper's hindlimb has no ankle
  muscle);
- forelimb: ``SF`` shoulder + (protracts), ``SE`` shoulder - (retracts: stance propulsion),
  ``EE`` elbow - (extends), ``EF`` elbow + (flexes), ``WE`` wrist - (holds the wrist
  against the ground's load: the palmar muscles, which the data call the wrist extensors),
  ``WF`` wrist + (the dorsal muscles: lifts the paw's toes).

"Extensor" and "flexor" are meant as :data:`MUSCLE_ROLES` says, in the physiological sense:
an extensor is a stance (anti-gravity) muscle, a flexor a swing muscle. A fixed tendon's
length is ``sum(-r_j q_j)`` for the constant moment arms ``r_j`` (m) of
:data:`locomotor.bodies.cat_data.MOMENT_ARMS`, so a muscle's tension gives each spanned
joint the torque ``r_j F``; the tendon itself is rigid.

MuJoCo maps a tendon length ``l`` onto a normalised fibre length ``r0 + (l - a) / L0`` with
``L0 = (b - a) / (r1 - r0)`` (``lengthrange = a b``, ``range = r0 r1``). Here ``[a, b]`` is
the tendon's length over its joints' ranges and ``r0, r1`` are set so that ``L0`` is the
muscle's measured optimal fibre length and the normalised length standing is the muscle's
``rest_length`` (0.8, on the ascending limb of the force-length curve, so that a
co-contracted pair resists a deflection of its joint; BFP 1.0, as its excursion over both
joints' ranges is 1.6 optimal lengths). :func:`standing_excitation` gives the constant
excitations that hold the cat standing.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import lsq_linear

from locomotor.bodies import cat_data
from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.limbs import PITCH_AXIS, foot, robot_geom, segment
from locomotor.bodies.mjcf import SI, MjcfFragment, Units, element
from locomotor.bodies.quadruped import box_trunk
from locomotor.parameters import check_fields, param

CAT_LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg order: left front, right front, left hind, right hind."""

FORE_SEGMENTS = ("scapula", "upper_arm", "forearm", "carpals", "fore_digits")
"""Forelimb segments, proximal to distal (the scapula fixed to the trunk)."""

HIND_SEGMENTS = ("thigh", "shank", "tarsals", "hind_digits")
"""Hindlimb segments, proximal to distal."""

FORE_JOINTS = ("shoulder", "elbow", "wrist")
"""Forelimb hinges, proximal to distal (each at the proximal end of the segment after the
scapula, the upper arm and the forearm)."""

HIND_JOINTS = ("hip", "knee", "ankle")
"""Hindlimb hinges, proximal to distal."""

HIND_MUSCLES = ("BFA", "IP", "VA", "BFP", "TA", "SOL")
"""A hindlimb's muscles in command order."""

FORE_MUSCLES = ("SF", "SE", "EE", "EF", "WE", "WF")
"""A forelimb's muscles in command order."""

HEAD_DEPTH_CAMERA = "head_depth"
"""Name of the head's forward depth camera."""

HEAD_DEPTH_FOVY_DEG = 50.0
"""Vertical field of view of the head's depth camera, degrees."""

HEAD_DEPTH_TILT_DEG = 37.0
"""How far the head's depth camera looks down from the trunk's +x, degrees."""


@dataclass(frozen=True)
class MuscleRole:
    """What a muscle type does.

    Attributes:
        extensor: True for a stance (anti-gravity) muscle, False for a swing muscle.
        joints: The joint types it spans (``"hip"``, ``"knee"``...).
    """

    extensor: bool
    joints: tuple[str, ...]


MUSCLE_ROLES: dict[str, MuscleRole] = {
    "BFA": MuscleRole(True, ("hip",)),
    "IP": MuscleRole(False, ("hip",)),
    "VA": MuscleRole(True, ("knee",)),
    "BFP": MuscleRole(True, ("hip", "knee")),
    "TA": MuscleRole(False, ("ankle",)),
    "SOL": MuscleRole(True, ("ankle",)),
    "SF": MuscleRole(False, ("shoulder",)),
    "SE": MuscleRole(True, ("shoulder",)),
    "EE": MuscleRole(True, ("elbow",)),
    "EF": MuscleRole(False, ("elbow",)),
    "WE": MuscleRole(True, ("wrist",)),
    "WF": MuscleRole(False, ("wrist",)),
}
"""Each muscle type's role (stance extensor or swing flexor) and the joints it spans."""

_ROOT = "trunk"


@dataclass(frozen=True)
class CatSegment:
    """One limb segment (both sides alike).

    Attributes:
        name: The segment (``"thigh"``...).
        length: Proximal joint to distal joint (or to the tip), m.
        mass: Mass, kg.
        radius: Capsule radius, m.
        tilt_deg: Standing tilt from the downward vertical, degrees, positive with the
            distal end ahead of the proximal one.
    """

    name: str
    length: float = param(unit="m", low=0.0, low_open=True)
    mass: float = param(unit="kg", low=0.0, low_open=True)
    radius: float = param(unit="m", low=0.0, low_open=True)
    tilt_deg: float = param(unit="deg", low=-180.0, high=180.0)

    def __post_init__(self) -> None:
        check_fields(self, f"CatSegment({self.name})")

    @property
    def vector(self) -> tuple[float, float, float]:
        """Proximal to distal end standing, m (x forward, z up)."""
        tilt = math.radians(self.tilt_deg)
        return (self.length * math.sin(tilt), 0.0, -self.length * math.cos(tilt))


@dataclass(frozen=True)
class CatJoint:
    """One leg hinge type (all four legs' of that type alike).

    Attributes:
        name: The joint type (``"hip"``...).
        low_deg: Lower limit, degrees from standing (<= 0).
        high_deg: Upper limit, degrees from standing (>= 0).
        damping: Passive damper, N m s/rad.
        armature: Added rotor-like inertia, kg m^2.
    """

    name: str
    low_deg: float = param(unit="deg", low=-180.0, high=0.0)
    high_deg: float = param(unit="deg", low=0.0, high=180.0)
    damping: float = param(unit="N m s/rad", low=0.0)
    armature: float = param(unit="kg m^2", low=0.0)

    def __post_init__(self) -> None:
        check_fields(self, f"CatJoint({self.name})")
        if self.high_deg - self.low_deg <= 0:
            raise ValueError(f"CatJoint({self.name}).high_deg = {self.high_deg!r}: expected "
                             f"a range wider than 0 above low_deg = {self.low_deg!r}")

    @property
    def range_rad(self) -> tuple[float, float]:
        """The limits, rad from standing."""
        return math.radians(self.low_deg), math.radians(self.high_deg)


@dataclass(frozen=True)
class CatMuscle:
    """One muscle type (the same in each leg of its kind).

    Attributes:
        name: The muscle type (``"BFA"``...); the actuator is ``{leg}_{name}``.
        force: Maximal isometric force F0, N.
        optimal_length: Optimal fibre length L0, m.
        joints: The joint types it spans.
        moment_arms: Its constant moment arm at each of ``joints``, m; positive: it pulls
            the joint towards positive angles.
        vmax: Maximal shortening speed, optimal lengths per second.
        rest_length: Normalised fibre length standing (qpos0), in optimal lengths.
        tau_activation: Activation time constant, s.
        tau_deactivation: Deactivation time constant, s.
    """

    name: str
    force: float = param(unit="N", low=0.0, low_open=True)
    optimal_length: float = param(unit="m", low=0.0, low_open=True)
    joints: tuple[str, ...] = ()
    moment_arms: tuple[float, ...] = param((), unit="m", low=-0.1, high=0.1)
    vmax: float = param(10.0, unit="L0/s", low=0.0, low_open=True)
    rest_length: float = param(0.8, unit="L0", low=0.5, high=1.5, low_open=True)
    tau_activation: float = param(0.01, unit="s", low=0.0, low_open=True)
    tau_deactivation: float = param(0.04, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        what = f"CatMuscle({self.name})"
        check_fields(self, what)
        if not self.joints or len(self.joints) != len(self.moment_arms):
            raise ValueError(f"{what}.moment_arms = {self.moment_arms!r}: expected one moment "
                             f"arm per joint of joints = {self.joints!r}")
        if any(arm == 0 for arm in self.moment_arms):
            raise ValueError(f"{what}.moment_arms = {self.moment_arms!r}: expected non-zero "
                             "moment arms")
        if self.tau_deactivation < self.tau_activation:
            raise ValueError(f"{what}.tau_deactivation = {self.tau_deactivation!r}: expected "
                             f">= tau_activation = {self.tau_activation!r} s")


@dataclass(frozen=True)
class CatSpec(LeggedBody):
    """A muscle-driven cat (SI values).

    Attributes:
        name: Preset name.
        body_length: Hip-to-shoulder distance along the trunk, m (the limbs' attachments).
        body_width: Distance between the left and right limbs, m.
        trunk_height: Trunk box thickness, m.
        trunk_mass: Trunk mass, kg (the scapulae's masses are added to it).
        head_mass: Head and neck mass, kg.
        head_radius: Head sphere radius, m.
        neck_length: Neck, from the trunk's front to the head's centre, m.
        neck_k: Neck roll torsion spring, N m/rad (rest at 0).
        neck_damping: Neck roll damper, N m s/rad.
        neck_range_deg: Symmetric neck roll range, degrees.
        fore: The forelimb's segments, :data:`FORE_SEGMENTS` in order.
        hind: The hindlimb's segments, :data:`HIND_SEGMENTS` in order.
        joints: The leg hinges, :data:`FORE_JOINTS` then :data:`HIND_JOINTS`.
        muscle_types: The muscles, :data:`HIND_MUSCLES` and :data:`FORE_MUSCLES`, any order.
        foot_radius: Foot sphere radius, m.
        paw_width: The paw's width across the body, m: the foot is a capsule of this
            length between its caps' centres (0: a sphere). The legs have no ab- or
            adduction, so a paw's width is what lets one foot bear a roll moment.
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
    head_mass: float = param(unit="kg", low=0.0, low_open=True)
    head_radius: float = param(unit="m", low=0.0, low_open=True)
    neck_length: float = param(unit="m", low=0.0, low_open=True)
    neck_k: float = param(unit="N m/rad", low=0.0, low_open=True)
    neck_damping: float = param(unit="N m s/rad", low=0.0)
    neck_range_deg: float = param(unit="deg", low=0.0, high=90.0, low_open=True)
    fore: tuple[CatSegment, ...]
    hind: tuple[CatSegment, ...]
    joints: tuple[CatJoint, ...]
    muscle_types: tuple[CatMuscle, ...]
    foot_radius: float = param(unit="m", low=0.0, low_open=True)
    paw_width: float = param(0.0, unit="m", low=0.0, high=0.1)
    friction: float = param(1.0, low=0.0, low_open=True)
    units: Units = SI
    physics_dt: float = param(1e-3, unit="s", low=0.0, low_open=True)
    contact_timeconst: float = param(4e-3, unit="s", low=0.0, low_open=True)
    contact_distance: float = param(0.0, unit="m", low=0.0)

    def __post_init__(self) -> None:
        check_fields(self, "CatSpec")
        for field, names in (("fore", FORE_SEGMENTS), ("hind", HIND_SEGMENTS),
                             ("joints", FORE_JOINTS + HIND_JOINTS)):
            got = tuple(item.name for item in getattr(self, field))
            if got != names:
                raise ValueError(f"CatSpec.{field}: names {got!r}: expected {names!r}")
        got = sorted(m.name for m in self.muscle_types)
        if got != sorted(HIND_MUSCLES + FORE_MUSCLES):
            raise ValueError(f"CatSpec.muscle_types: names {got!r}: expected "
                             f"{sorted(HIND_MUSCLES + FORE_MUSCLES)!r}")
        for muscle in self.muscle_types:
            if tuple(muscle.joints) != MUSCLE_ROLES[muscle.name].joints:
                raise ValueError(f"CatSpec.muscle_types: {muscle.name}.joints = "
                                 f"{muscle.joints!r}: expected "
                                 f"{MUSCLE_ROLES[muscle.name].joints!r}")
        if self.contact_timeconst < 2 * self.physics_dt:
            raise ValueError(f"CatSpec.contact_timeconst = {self.contact_timeconst!r}: "
                             f"expected >= 2 x physics_dt = {2 * self.physics_dt!r} s")

    # --- Geometry. --------------------------------------------------------------------------
    def segment(self, name: str) -> CatSegment:
        """The segment named ``name``."""
        return {s.name: s for s in self.fore + self.hind}[name]

    def joint(self, name: str) -> CatJoint:
        """The joint type named ``name``."""
        return {j.name: j for j in self.joints}[name]

    def muscle(self, name: str) -> CatMuscle:
        """The muscle type named ``name``."""
        return {m.name: m for m in self.muscle_types}[name]

    @property
    def leg_radius(self) -> float:
        """The thinnest segment's radius, m (the IMU site's size)."""
        return min(s.radius for s in self.fore + self.hind)

    def _reach(self, segments: tuple[CatSegment, ...]) -> float:
        """Height of a limb's attachment above the ground, standing, m."""
        return -sum(s.vector[2] for s in segments) + self.foot_radius

    @property
    def standing_height(self) -> float:
        """Trunk centre above the ground standing, m: the hips' height."""
        return self._reach(self.hind)

    @property
    def shoulder_height(self) -> float:
        """Top of the scapula (the withers) above the ground standing, m."""
        return self._reach(self.fore)

    # --- Names. -----------------------------------------------------------------------------
    @staticmethod
    def leg_muscle_types(leg: str) -> tuple[str, ...]:
        """The muscle types of ``leg``, in command order."""
        return FORE_MUSCLES if leg[1] == "F" else HIND_MUSCLES

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        """The four legs and their three hinges, proximal to distal."""
        return tuple(
            LegSpec(leg, tuple(f"{leg}_{j}" for j in (FORE_JOINTS if leg[1] == "F"
                                                       else HIND_JOINTS)),
                    f"{leg}_foot_geom", f"{leg}_foot", f"{leg}_foot_touch")
            for leg in CAT_LEGS)

    @property
    def muscles(self) -> tuple[str, ...]:
        """The muscle actuators in command order: each leg's muscles, legs in order."""
        return tuple(f"{leg}_{m}" for leg in CAT_LEGS for m in self.leg_muscle_types(leg))

    @property
    def actuator_names(self) -> tuple[str, ...]:
        """The muscles: the commands are their excitations."""
        return self.muscles

    @property
    def ground_contact_geoms(self) -> tuple[str, ...]:
        """The feet and the digits: a cat walks on its toes (any other geom down is a fall)."""
        digits = tuple(f"{leg}_{'fore' if leg[1] == 'F' else 'hind'}_digits_geom"
                       for leg in self.leg_names)
        return self.end_effectors + digits

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The trunk IMU: orientation, gyro and accelerometer."""
        return (f"{_ROOT}_quat", f"{_ROOT}_gyro", f"{_ROOT}_accel")

    @property
    def model_name(self) -> str:
        """``cat-{name}``."""
        return f"cat-{self.name}"

    # --- Muscle mapping. --------------------------------------------------------------------
    def tendon_coefficients(self, muscle: CatMuscle) -> tuple[float, ...]:
        """The fixed tendon's coefficient per spanned joint: minus the moment arms."""
        return tuple(-arm for arm in muscle.moment_arms)

    def length_range(self, muscle: CatMuscle) -> tuple[float, float]:
        """The tendon's shortest and longest length over its joints' ranges, m."""
        low = high = 0.0
        for joint, coef in zip(muscle.joints, self.tendon_coefficients(muscle), strict=True):
            ends = [coef * q for q in self.joint(joint).range_rad]
            low, high = low + min(ends), high + max(ends)
        return low, high

    def muscle_range(self, muscle: CatMuscle) -> tuple[float, float]:
        """MuJoCo's ``range``: normalised lengths at the ends of :meth:`length_range`.

        Chosen so that L0 = (b - a) / (r1 - r0) is the optimal fibre length and the tendon
        length standing (0) maps onto ``rest_length``.
        """
        low, high = self.length_range(muscle)
        r0 = muscle.rest_length + low / muscle.optimal_length
        if r0 <= 0:
            raise ValueError(f"CatMuscle({muscle.name}).rest_length = {muscle.rest_length!r}: "
                             f"its joints' ranges shorten it by {-low / muscle.optimal_length:.3g}"
                             " optimal lengths; expected a rest length above that")
        return r0, r0 + (high - low) / muscle.optimal_length

    # --- MJCF. ------------------------------------------------------------------------------
    def build_mjcf(self) -> MjcfFragment:
        """The cat standing at the origin: trunk, head, legs, tendons, muscles, sensors."""
        fragment = MjcfFragment()
        trunk = box_trunk(self, fragment, _ROOT)
        fragment.sensors.append(element("framequat", name=f"{_ROOT}_quat", objtype="site",
                                        objname=f"{_ROOT}_imu"))
        trunk.append(self._head())
        # A camera that follows the trunk from its right keeps the cat in a video's view.
        trunk.append(element("camera", name="side", mode="trackcom",
                             pos=self.units.lens((0.0, -1.0, 0.05)), xyaxes=(1, 0, 0, 0, 0, 1)))
        for leg in CAT_LEGS:
            front = leg[1] == "F"
            x = self.body_length / 2 * (1.0 if front else -1.0)
            y = self.body_width / 2 * (1.0 if leg[0] == "L" else -1.0)
            if front:
                # The scapula's top sits so much higher than the hip that all feet touch.
                z = self.shoulder_height - self.standing_height
                trunk.extend(self._forelimb(leg, (x, y, z), fragment))
            else:
                trunk.append(self._chain(leg, (x, y, 0.0), self.hind, HIND_JOINTS, fragment))
            for name in self.leg_muscle_types(leg):
                self._muscle(leg, self.muscle(name), fragment)
        fragment.worldbody.append(trunk)
        return fragment

    def _head(self) -> ET.Element:
        u = self.units
        base = (self.body_length / 2 + 0.02, 0.0, self.trunk_height / 2)
        neck = element("body", name="neck", pos=u.lens(base))
        limit = math.radians(self.neck_range_deg)
        neck.append(element("joint", name="neck_roll", type="hinge", axis=(1.0, 0.0, 0.0),
                            stiffness=u.torque(self.neck_k), damping=u.torque(self.neck_damping),
                            range=(-limit, limit), limited="true"))
        tip = (self.neck_length * math.cos(math.radians(30)), 0.0,
               self.neck_length * math.sin(math.radians(30)))
        neck.append(robot_geom("neck_geom", type="capsule", fromto=(0, 0, 0, *u.lens(tip)),
                               size=(u.len(0.6 * self.head_radius),), mass=u.kg(0.0),
                               rgba="0.5 0.5 0.55 1"))
        neck.append(robot_geom("head_geom", type="sphere", pos=u.lens(tip),
                               size=(u.len(self.head_radius),), mass=u.kg(self.head_mass),
                               rgba="0.35 0.4 0.5 1"))
        # Just ahead of the head's sphere, so that the sphere is behind the camera; the
        # camera looks along -z: -z is the view (+x tilted down), y is its up.
        tilt = math.radians(HEAD_DEPTH_TILT_DEG)
        eye = (tip[0] + self.head_radius + 0.005, 0.0, tip[2])
        neck.append(element("camera", name=HEAD_DEPTH_CAMERA, pos=u.lens(eye),
                            xyaxes=(0.0, -1.0, 0.0, math.sin(tilt), 0.0, math.cos(tilt)),
                            fovy=HEAD_DEPTH_FOVY_DEG))
        return neck

    def _hinge(self, name: str, joint: CatJoint) -> ET.Element:
        u = self.units
        return element("joint", name=name, type="hinge", axis=PITCH_AXIS,
                       damping=u.torque(joint.damping), armature=u.torque(joint.armature),
                       range=joint.range_rad, limited="true")

    def _chain(self, leg: str, start: tuple[float, float, float],
               segments: tuple[CatSegment, ...], joints: tuple[str, ...],
               fragment: MjcfFragment) -> ET.Element:
        """Hinged segments from ``start``, the last carrying the digits and the foot.

        Returns:
            The first segment's body, the others nested in it.
        """
        u, pos = self.units, start
        *hinged, digits = segments
        first = parent = None
        for seg, joint in zip(hinged, joints, strict=True):
            body = element("body", name=f"{leg}_{seg.name}", pos=u.lens(pos))
            body.append(self._hinge(f"{leg}_{joint}", self.joint(joint)))
            body.append(segment(u, f"{leg}_{seg.name}_geom", seg.vector, seg.radius, seg.mass))
            if parent is None:
                first = body
            else:
                parent.append(body)
            parent, pos = body, seg.vector
        assert first is not None and parent is not None  # the spec has hinged segments
        # The digits are fixed to the last hinged segment: no joint at the toes.
        toe = tuple(a + b for a, b in zip(pos, digits.vector, strict=True))
        parent.append(robot_geom(f"{leg}_{digits.name}_geom", type="capsule",
                                 fromto=(*u.lens(pos), *u.lens(toe)),
                                 size=(u.len(digits.radius),), mass=u.kg(digits.mass),
                                 rgba="0.5 0.5 0.55 1"))
        geom, site, touch = foot(u, leg, toe, self.foot_radius, self.friction,
                                   self.paw_width)
        parent.extend((geom, site))
        fragment.sensors.append(touch)
        return first

    def _forelimb(self, leg: str, top: tuple[float, float, float],
                  fragment: MjcfFragment) -> tuple[ET.Element, ET.Element]:
        """The scapula (a geom of the trunk: it does not move) and the limb below it."""
        u = self.units
        scapula, *rest = self.fore
        shoulder = tuple(a + b for a, b in zip(top, scapula.vector, strict=True))
        blade = robot_geom(f"{leg}_scapula_geom", type="capsule",
                           fromto=(*u.lens(top), *u.lens(shoulder)),
                           size=(u.len(scapula.radius),), mass=u.kg(scapula.mass),
                           rgba="0.5 0.5 0.55 1")
        return blade, self._chain(leg, shoulder, tuple(rest), FORE_JOINTS, fragment)

    def _muscle(self, leg: str, muscle: CatMuscle, fragment: MjcfFragment) -> None:
        u = self.units
        tendon = element("fixed", name=f"{leg}_{muscle.name}_tendon")
        for joint, coef in zip(muscle.joints, self.tendon_coefficients(muscle), strict=True):
            tendon.append(element("joint", joint=f"{leg}_{joint}", coef=u.len(coef)))
        fragment.tendons.append(tendon)
        fragment.actuators.append(element(
            "muscle", name=f"{leg}_{muscle.name}", tendon=f"{leg}_{muscle.name}_tendon",
            force=u.force(muscle.force), lengthrange=u.lens(self.length_range(muscle)),
            range=self.muscle_range(muscle), vmax=muscle.vmax, ctrlrange=(0.0, 1.0),
            timeconst=(muscle.tau_activation, muscle.tau_deactivation)))


def _segments(names: tuple[str, ...], radii: dict[str, float]) -> tuple[CatSegment, ...]:
    return tuple(CatSegment(n, cat_data.SEGMENT_LENGTH[n], cat_data.SEGMENT_MASS[n], radii[n],
                            cat_data.STANDING_TILT_DEG[n]) for n in names)


REST_LENGTH = {"BFP": 1.0}
"""Normalised fibre lengths standing other than 0.8: the two-joint BFP's excursion over both
its joints' ranges is 1.6 optimal lengths, so it rests at the force-length curve's peak."""


def _muscles() -> tuple[CatMuscle, ...]:
    muscles = []
    for name in HIND_MUSCLES + FORE_MUSCLES:
        force, length, vmax, _ = cat_data.MUSCLE_DATA[name]
        arms = cat_data.MOMENT_ARMS[name]
        muscles.append(CatMuscle(name, force, length, tuple(arms), tuple(arms.values()),
                                 vmax=vmax, rest_length=REST_LENGTH.get(name, 0.8)))
    return tuple(muscles)


def cat() -> CatSpec:
    """The generic cat of Rahmati et al. 2025: 3.04 kg of segments, 0.26 m high at the withers."""
    radii = {"scapula": 0.008, "upper_arm": 0.009, "forearm": 0.007, "carpals": 0.006,
             "fore_digits": 0.005, "thigh": 0.011, "shank": 0.008, "tarsals": 0.006,
             "hind_digits": 0.005}
    return CatSpec(
        name="cat",
        body_length=cat_data.TRUNK_LENGTH,
        body_width=cat_data.TRUNK_WIDTH,
        trunk_height=cat_data.TRUNK_THICKNESS,
        trunk_mass=cat_data.SEGMENT_MASS["trunk"],
        head_mass=cat_data.SEGMENT_MASS["head_neck"],
        head_radius=0.035,
        neck_length=0.07,
        neck_k=0.5,
        neck_damping=0.01,
        neck_range_deg=45.0,
        fore=_segments(FORE_SEGMENTS, radii),
        hind=_segments(HIND_SEGMENTS, radii),
        joints=(
            CatJoint("shoulder", -40.0, 40.0, 0.005, 1e-5),
            CatJoint("elbow", -40.0, 60.0, 0.005, 1e-5),
            CatJoint("wrist", -70.0, 30.0, 0.002, 5e-6),
            CatJoint("hip", -35.0, 35.0, 0.005, 1e-5),
            CatJoint("knee", -60.0, 30.0, 0.005, 1e-5),
            CatJoint("ankle", -30.0, 40.0, 0.002, 5e-6),
        ),
        muscle_types=_muscles(),
        foot_radius=cat_data.FOOT_RADIUS,
        paw_width=PAW_WIDTH,
    )


PAW_WIDTH = 0.02
"""The cat's paw: 20 mm between its capsule's caps' centres, 32 mm across with the 6 mm
radius (our choice: about a cat's paw, which we found no measurement of to cite)."""


CAT_PRESETS = {"cat": cat}
"""The cat's presets by name."""


STANDING_COCONTRACTION = 0.6
"""The excitation each muscle is kept near, standing: co-contracted pairs on the force-length
curve's ascending limb resist a deflection of their joints. With none (0: the statics alone)
the whole body's sway, all legs leaning together, grows and tips the cat by 20 degrees; from
0.2 up it stands, and the more co-contraction the less it drifts."""

_CLOSENESS = 1e-3
"""Weight of the closeness to the co-contraction level against the torque balance (the
torques normalised by the leg's largest muscle torque)."""


def standing_excitation(spec: CatSpec, cocontraction: float = STANDING_COCONTRACTION,
                        ) -> np.ndarray:
    """A constant excitation per muscle (command order, 0 to 1) that holds the cat standing.

    The weight is shared between the fore and hind feet as the whole body's centre of mass
    lies between them (left and right alike, vertical forces only). Standing (qpos0), each
    leg joint then needs the torque that balances gravity and its foot's share, and each
    leg's excitations are the bounded least-squares solution that gives these torques and
    stays closest to ``cocontraction``.

    Args:
        spec: The cat.
        cocontraction: The excitation the muscles are kept near, 0 to 1.

    Raises:
        ValueError: ``cocontraction`` lies outside [0, 1].
    """
    if not 0.0 <= cocontraction <= 1.0:
        raise ValueError(f"cocontraction = {cocontraction!r}: expected a value in [0, 1]")
    from locomotor.sim.model import build_body_model  # sim imports bodies: import late

    built = build_body_model(spec)
    model, data = built.model, mujoco.MjData(built.model)
    needed = _standing_torques(spec, built.model, data, spec.units.force(built.weight))
    pulls = _muscle_torques(model, data, built.index.actuator)
    excitation = np.zeros(len(spec.muscles))
    for leg in spec.leg_specs:
        dofs = [int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)])
                for j in leg.joints]
        mine = [i for i, name in enumerate(spec.muscles) if name.startswith(f"{leg.name}_")]
        torque = pulls[np.ix_(dofs, mine)]
        scale = np.abs(torque).max()
        weight = math.sqrt(_CLOSENESS)
        lhs = np.vstack([torque / scale, weight * np.eye(len(mine))])
        rhs = np.concatenate([needed[dofs] / scale, np.full(len(mine), weight * cocontraction)])
        excitation[mine] = lsq_linear(lhs, rhs, bounds=(0.0, 1.0)).x
    return excitation


def standing_loads(spec: CatSpec) -> np.ndarray:
    """Each foot's share of the weight standing, N, leg order.

    As :func:`standing_excitation` shares it: the fore and hind pairs by the centre of mass
    between them.
    """
    from locomotor.sim.model import build_body_model  # sim imports bodies: import late

    built = build_body_model(spec)
    data = mujoco.MjData(built.model)
    shares = _foot_shares(spec, built.model, data)
    return shares * built.weight


def _foot_shares(spec: CatSpec, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Each foot's share of the weight standing (qpos0), leg order; the shares sum to 1."""
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in spec.end_effectors]
    x = data.geom_xpos[feet, 0]
    fore = np.array([leg[1] == "F" for leg in spec.leg_names])
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
    # Moments about the centre of mass: the fore feet's share of the weight.
    fore_share = (data.subtree_com[root, 0] - x[~fore].mean()) / (x[fore].mean()
                                                                  - x[~fore].mean())
    return np.where(fore, fore_share, 1.0 - fore_share) / 2  # two feet of a pair share it


def _standing_torques(spec: CatSpec, model: mujoco.MjModel, data: mujoco.MjData,
                      weight: float) -> np.ndarray:
    """The generalised forces the muscles must give standing: gravity less the feet's loads.

    ``weight`` in model units; the result is per degree of freedom, model units.
    """
    shares = _foot_shares(spec, model, data)
    needed = data.qfrc_bias.copy()  # at rest: gravity alone
    feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in spec.end_effectors]
    jac = np.zeros((3, model.nv))
    for geom, share in zip(feet, shares, strict=True):
        sole = data.geom_xpos[geom] - np.array([0.0, 0.0, model.geom_size[geom, 0]])
        mujoco.mj_jac(model, data, jac, None, sole, model.geom_bodyid[geom])
        needed -= jac[2] * (share * weight)
    return needed


def _muscle_torques(model: mujoco.MjModel, data: mujoco.MjData,
                    actuators: np.ndarray) -> np.ndarray:
    """Each muscle's generalised force at full activation standing (dof x muscle)."""
    pulls = np.zeros((model.nv, len(actuators)))
    for column, actuator in enumerate(actuators):
        mujoco.mj_resetData(model, data)
        data.act[model.actuator_actadr[actuator]] = 1.0
        mujoco.mj_forward(model, data)
        pulls[:, column] = data.qfrc_actuator
    mujoco.mj_resetData(model, data)
    return pulls
