"""MuJoCo names resolved to index arrays once, at build time."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from locomotor.bodies.legs import LEG_NAMES, joint_names


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise ValueError(f"the model has no {kind.name[5:].lower()} named {name!r}")
    return index


def _tarsus_qpos(model: mujoco.MjModel, leg_names: tuple[str, ...]) -> np.ndarray:
    """The qpos addresses of the ``{leg}_TiTar`` joints, or empty when a leg lacks one."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_TiTar")
           for leg in leg_names]
    if min(ids) < 0:
        return np.zeros(0, dtype=np.intp)
    return np.array([model.jnt_qposadr[j] for j in ids], dtype=np.intp)


@dataclass(frozen=True)
class LeggedIndex:
    """Where a legged body's state lives in MuJoCo's arrays.

    Attributes:
        joint_names: Actuated joints in command order.
        leg_names: Legs in contact order.
        actuator: Actuator index per actuated joint.
        joint_qpos: qpos address per actuated joint.
        joint_qvel: qvel address per actuated joint.
        foot_touch: sensordata address of each foot's touch sensor.
        foot_geom: Geom id of each foot sphere.
        foot_radius: Radius of each foot sphere, model units.
        root_qpos: qpos address of the free joint (3 position + 4 quaternion).
        root_qvel: qvel address of the free joint (3 linear + 3 angular).
        root_body: Body id of the root.
        ctrl_low: Lower control limit per actuated joint, rad.
        ctrl_high: Upper control limit per actuated joint, rad.
        tarsus_qpos: qpos address of each leg's passive tibia-tarsus joint (empty for a
            body without one).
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
    root_qvel: int
    root_body: int
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    tarsus_qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    @classmethod
    def resolve(
        cls,
        model: mujoco.MjModel,
        root: str = "thorax",
        leg_names: tuple[str, ...] = LEG_NAMES,
        joints: tuple[str, ...] | None = None,
    ) -> LeggedIndex:
        """Resolve names of a body built by :mod:`locomotor.bodies`."""
        joints = joints if joints is not None else joint_names(leg_names)
        obj = mujoco.mjtObj
        actuator = np.array([_id(model, obj.mjOBJ_ACTUATOR, n) for n in joints], dtype=np.intp)
        joint_ids = [_id(model, obj.mjOBJ_JOINT, n) for n in joints]
        touch = [_id(model, obj.mjOBJ_SENSOR, f"{leg}_foot_touch") for leg in leg_names]
        feet = np.array(
            [_id(model, obj.mjOBJ_GEOM, f"{leg}_foot_geom") for leg in leg_names], dtype=np.intp
        )
        root_joint = _id(model, obj.mjOBJ_JOINT, f"{root}_root")
        return cls(
            joint_names=tuple(joints),
            leg_names=tuple(leg_names),
            actuator=actuator,
            joint_qpos=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp),
            joint_qvel=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=np.intp),
            foot_touch=np.array([model.sensor_adr[s] for s in touch], dtype=np.intp),
            foot_geom=feet,
            foot_radius=model.geom_size[feet, 0].copy(),
            root_qpos=int(model.jnt_qposadr[root_joint]),
            root_qvel=int(model.jnt_dofadr[root_joint]),
            root_body=_id(model, obj.mjOBJ_BODY, root),
            ctrl_low=model.actuator_ctrlrange[actuator, 0].copy(),
            ctrl_high=model.actuator_ctrlrange[actuator, 1].copy(),
            tarsus_qpos=_tarsus_qpos(model, leg_names),
        )
