"""A fixed-base body: actuated joints on a mount, with no legs and no free root (a test rig).

The closed loop runs such a body as it runs a legged one (:func:`locomotor.sim.loop.joint_loop`):
its observation holds the joint angles and velocities, and no feet; the root pose stays at
the origin, since the body is mounted there.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from locomotor.sim.observation import Observation


@dataclass(frozen=True)
class JointIndex:
    """Where a fixed-base body's actuated joints live in MuJoCo's arrays.

    Attributes:
        joint_names: Actuated joints in command order (each actuator is named as its joint).
        actuator: Actuator index per actuated joint.
        joint_qpos: qpos address per actuated joint.
        joint_qvel: qvel address per actuated joint.
        leg_names: Always empty: the body has no feet.
        root_qvel: Always None: the body has no free joint whose speed could be checked.
    """

    joint_names: tuple[str, ...]
    actuator: np.ndarray
    joint_qpos: np.ndarray
    joint_qvel: np.ndarray
    leg_names: tuple[str, ...] = ()
    root_qvel: None = None

    @classmethod
    def resolve(cls, model: mujoco.MjModel, joints: tuple[str, ...]) -> JointIndex:
        """Resolve the named hinge joints and their actuators.

        Raises:
            ValueError: A joint or its actuator is missing from the model, a joint is not a
                hinge, or none is named.
        """
        if not joints:
            raise ValueError("joints = (): expected the names of one or more actuated joints")
        ids = []
        for name in joints:
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if joint < 0 or actuator < 0:
                raise ValueError(f"joints: {name!r}: expected a joint with an actuator of "
                                 "that name in the model")
            if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"joints: {name!r}: expected a hinge (angles in rad)")
            ids.append((joint, actuator))
        return cls(
            joint_names=tuple(joints),
            actuator=np.array([a for _, a in ids], dtype=np.intp),
            joint_qpos=np.array([model.jnt_qposadr[j] for j, _ in ids], dtype=np.intp),
            joint_qvel=np.array([model.jnt_dofadr[j] for j, _ in ids], dtype=np.intp),
        )


class JointReader:
    """Fills an :class:`~locomotor.sim.observation.Observation` of a fixed-base body.

    Only the time and the joint angles (rad) and velocities (rad/s) change: hinge readings
    need no unit conversion.

    Args:
        index: The resolved joints.
    """

    def __init__(self, index: JointIndex) -> None:
        self.index = index
        self.observation = Observation(len(index.joint_names), 0)

    def read(self, data: mujoco.MjData) -> Observation:
        """Update and return the observation for the current state of ``data``."""
        obs = self.observation
        obs.time = data.time
        np.take(data.qpos, self.index.joint_qpos, out=obs.joint_pos)
        np.take(data.qvel, self.index.joint_qvel, out=obs.joint_vel)
        return obs
