"""MuJoCo names resolved to index arrays once, at build time."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from locomotor.bodies.contract import LeggedBody


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise ValueError(f"the model has no {kind.name[6:].lower()} named {name!r}")
    return index


@dataclass(frozen=True)
class LeggedIndex:
    """Where a legged body's state lives in MuJoCo's arrays.

    Attributes:
        joint_names: The legs' joints (actuated, or moved by muscles), legs in order.
        leg_names: Legs in contact order.
        actuator: Actuator index per command: per actuated joint, or per muscle of a
            muscle-driven body.
        joint_qpos: qpos address per actuated joint.
        joint_qvel: qvel address per actuated joint.
        foot_touch: sensordata address of each foot's touch sensor.
        foot_geom: Geom id of each foot sphere.
        foot_radius: Radius of each foot sphere, model units.
        root_qpos: qpos address of the root's first joint (a free joint's 3 position +
            4 quaternion).
        root_qvel: qvel address of the free root joint (3 linear + 3 angular); None for a
            root on slides and hinges, whose speed is not checked.
        root_body: Body id of the root.
        ctrl_low: Lower control limit per command (rad; a muscle's excitation: 0).
        ctrl_high: Upper control limit per command (rad; a muscle's excitation: 1).
        tarsus_qpos: qpos address of each leg's passive load joint (a hexapod's
            tibia-tarsus joint; empty for a body without one).
        free_root: Whether the root hangs on a free joint (its pose is then read from
            qpos; otherwise from the root body's frame).
        ground_contact_geom: Geom ids of the body's ground-contact geoms.
        sensor_names: The body's other named sensors.
        sensor_adr: sensordata addresses of those sensors' values, concatenated in order.
        adhesion: Actuator index of each leg's adhesion actuator, in leg order; empty for
            a body without adhesion.
        command_names: Names of the commands' columns: the joints, or the muscles of a
            muscle-driven body (empty: the joints).
        muscles: The muscles' geometry, or None for a body without muscles.
    """

    joint_names: tuple[str, ...]
    leg_names: tuple[str, ...]
    actuator: np.ndarray
    joint_qpos: np.ndarray
    joint_qvel: np.ndarray
    foot_touch: np.ndarray
    foot_geom: np.ndarray
    foot_radius: np.ndarray
    root_qpos: int
    root_qvel: int | None
    root_body: int
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    tarsus_qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    free_root: bool = True
    ground_contact_geom: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    sensor_names: tuple[str, ...] = ()
    sensor_adr: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    adhesion: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    command_names: tuple[str, ...] = ()
    muscles: MuscleIndex | None = None

    @property
    def commands(self) -> tuple[str, ...]:
        """Names of the commands, in order: the muscles, or the actuated joints."""
        return self.command_names or self.joint_names

    @classmethod
    def resolve(cls, model: mujoco.MjModel, body: LeggedBody) -> LeggedIndex:
        """Resolve the names ``body`` declares in ``model``, a compiled model of it.

        Raises:
            ValueError: A declared name is missing from the model, or breaks a convention
                of :mod:`locomotor.bodies.contract` (an actuated joint that is not a
                hinge, a foot that is not a sphere, a root neither free nor on slides
                and hinges, load joints on some legs only).
        """
        obj = mujoco.mjtObj
        joints = body.joint_names
        commands = body.actuator_names
        actuator = np.array([_id(model, obj.mjOBJ_ACTUATOR, n) for n in commands],
                            dtype=np.intp)
        joint_ids = [_hinge(model, n, "actuated joint") for n in joints]
        legs = body.leg_specs
        touch = [_id(model, obj.mjOBJ_SENSOR, leg.foot_touch) for leg in legs]
        feet = np.array([_sphere(model, leg.foot_geom) for leg in legs], dtype=np.intp)
        root_body = _id(model, obj.mjOBJ_BODY, body.root_body)
        root_joint, free = _root(model, body.root_joints, root_body)
        sensors = [_id(model, obj.mjOBJ_SENSOR, n) for n in body.sensor_names]
        return cls(
            joint_names=joints,
            leg_names=body.leg_names,
            actuator=actuator,
            joint_qpos=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp),
            joint_qvel=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=np.intp),
            foot_touch=np.array([model.sensor_adr[s] for s in touch], dtype=np.intp),
            foot_geom=feet,
            foot_radius=model.geom_size[feet, 0].copy(),
            root_qpos=int(model.jnt_qposadr[root_joint]),
            root_qvel=int(model.jnt_dofadr[root_joint]) if free else None,
            root_body=root_body,
            ctrl_low=model.actuator_ctrlrange[actuator, 0].copy(),
            ctrl_high=model.actuator_ctrlrange[actuator, 1].copy(),
            tarsus_qpos=_load_qpos(model, body),
            free_root=free,
            ground_contact_geom=np.array(
                [_id(model, obj.mjOBJ_GEOM, n) for n in body.ground_contact_geoms],
                dtype=np.intp),
            sensor_names=body.sensor_names,
            sensor_adr=np.array([model.sensor_adr[s] + i for s in sensors
                                 for i in range(model.sensor_dim[s])], dtype=np.intp),
            adhesion=_adhesion_actuators(model, body),
            command_names=commands if body.muscles else (),
            muscles=MuscleIndex.resolve(model, body.muscles) if body.muscles else None,
        )


@dataclass(frozen=True)
class MuscleIndex:
    """A muscle-driven body's muscles as MuJoCo compiled them.

    MuJoCo maps a muscle's actuator length ``l`` linearly onto its normalised fibre length
    ``range0 + (l - lengthrange0) / L0``, with ``L0 = (lengthrange1 - lengthrange0) /
    (range1 - range0)``, the optimal fibre length; its force is ``-F0 (FL FV act + FP)``.

    Attributes:
        names: The muscles, in command order.
        actuator: Actuator index of each.
        optimal_length: Optimal fibre length L0 of each, m.
        length_offset: Actuator length at normalised length 0, m (``lengthrange0 -
            range0 L0``): the normalised length is ``(l - length_offset) / L0``.
        peak_force: Peak isometric force F0 of each, N.
    """

    names: tuple[str, ...]
    actuator: np.ndarray
    optimal_length: np.ndarray
    length_offset: np.ndarray
    peak_force: np.ndarray

    @classmethod
    def resolve(cls, model: mujoco.MjModel, names: tuple[str, ...]) -> MuscleIndex:
        """Resolve the named muscles in ``model`` (SI units).

        Raises:
            ValueError: A name is missing, or names an actuator that is not a muscle.
        """
        ids = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names],
                       dtype=np.intp)
        for name, actuator in zip(names, ids, strict=True):
            if int(model.actuator_gaintype[actuator]) != mujoco.mjtGain.mjGAIN_MUSCLE:
                raise ValueError(f"muscle {name!r}: expected a MuJoCo muscle actuator")
        span = model.actuator_lengthrange[ids]
        ranges = model.actuator_gainprm[ids, :2]
        optimal = (span[:, 1] - span[:, 0]) / (ranges[:, 1] - ranges[:, 0])
        return cls(names=tuple(names), actuator=ids, optimal_length=optimal,
                   length_offset=span[:, 0] - ranges[:, 0] * optimal,
                   peak_force=model.actuator_gainprm[ids, 2].copy())


def _hinge(model: mujoco.MjModel, name: str, what: str) -> int:
    joint = _id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if int(model.jnt_type[joint]) != mujoco.mjtJoint.mjJNT_HINGE:
        raise ValueError(f"{what} {name!r}: expected a hinge (angles in rad)")
    return joint


def _sphere(model: mujoco.MjModel, name: str) -> int:
    geom = _id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    # A capsule (a paw across the body, level) has its lowest point a radius below its axis,
    # as a sphere does: its first size is the foot's radius too.
    if int(model.geom_type[geom]) not in (mujoco.mjtGeom.mjGEOM_SPHERE,
                                          mujoco.mjtGeom.mjGEOM_CAPSULE):
        raise ValueError(f"foot geom {name!r}: expected a sphere or a capsule (its radius "
                         "is the foot's)")
    return geom


def _root(model: mujoco.MjModel, names: tuple[str, ...], root_body: int) -> tuple[int, bool]:
    """The root's first joint and whether it is a free joint."""
    kinds = mujoco.mjtJoint
    ids = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    types = [int(model.jnt_type[j]) for j in ids]
    free = types == [kinds.mjJNT_FREE]
    planar = bool(ids) and all(t in (kinds.mjJNT_SLIDE, kinds.mjJNT_HINGE) for t in types)
    if not (free or planar) or any(int(model.jnt_bodyid[j]) != root_body for j in ids):
        raise ValueError(f"root_joints = {names!r}: expected one free joint, or slide and "
                         "hinge joints, of the root body")
    return ids[0], free


def _every_leg_or_none(body: LeggedBody, what: str) -> list[str] | None:
    """Each leg's name for ``what`` (a :class:`LegSpec` field), or None where no leg has one."""
    names = [getattr(leg, what) for leg in body.leg_specs]
    if all(name is None for name in names):
        return None
    if any(name is None for name in names):
        raise ValueError(f"{what} of legs {[leg.name for leg in body.leg_specs]}: "
                         f"{names}: expected one on every leg or on none")
    return names


def _adhesion_actuators(model: mujoco.MjModel, body: LeggedBody) -> np.ndarray:
    """The legs' adhesion actuators; empty for a body without them."""
    names = _every_leg_or_none(body, "adhesion")
    if names is None:
        return np.zeros(0, dtype=np.intp)
    ids = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names]
    for name, actuator in zip(names, ids, strict=True):
        if int(model.actuator_trntype[actuator]) != mujoco.mjtTrn.mjTRN_BODY:
            raise ValueError(f"adhesion actuator {name!r}: expected an adhesion actuator "
                             "(a body transmission)")
    return np.array(ids, dtype=np.intp)


def _load_qpos(model: mujoco.MjModel, body: LeggedBody) -> np.ndarray:
    """The qpos addresses of the legs' load joints; empty for a body without them."""
    names = _every_leg_or_none(body, "load_joint")
    if names is None:
        return np.zeros(0, dtype=np.intp)
    return np.array([model.jnt_qposadr[_hinge(model, n, "load joint")] for n in names],
                    dtype=np.intp)
