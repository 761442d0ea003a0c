"""Leg kinematics of a compiled legged body with its root held still: forward and inverse.

Positions are in the root's frame (the root at its resting place, level), in metres. Only
the actuated joints of each leg move; passive joints (a hexapod's tarsus) stay at rest.
Any body of the contract works whose legs all have the same number of actuated joints;
the leg count and order are the body's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from locomotor.sim.model import BodyModel


class LegKinematics:
    """Forward and inverse kinematics of every leg's foot (the foot sphere's centre).

    Attributes:
        body_model: The compiled body.
        n_legs: Number of legs, the body's.
        n_joints: Actuated joints per leg.
        rest_feet: (n_legs, 3) foot positions at the resting posture (all joints 0), m.
    """

    def __init__(self, body_model: BodyModel) -> None:
        """Hold the root at its resting place, level, and record the resting feet.

        Raises:
            ValueError: The body's legs have different numbers of actuated joints.
        """
        self.body_model = body_model
        model, index, body = body_model.model, body_model.index, body_model.body
        counts = sorted({len(leg.joints) for leg in body.leg_specs})
        if len(counts) != 1:
            raise ValueError(f"LegKinematics: legs of {body.name!r} with {counts} actuated "
                             "joints: expected the same number on every leg")
        self.n_legs, self.n_joints = body.n_legs, counts[0]
        self._unit = body_model.units.length
        self._data = mujoco.MjData(model)
        self._data.qpos[:] = model.qpos0
        if index.free_root:  # a root on slides and hinges rests at qpos0 already
            root = index.root_qpos
            self._data.qpos[root : root + 3] = 0.0
            self._data.qpos[root + 3 : root + 7] = (1.0, 0.0, 0.0, 0.0)
        shape = (self.n_legs, self.n_joints)
        joints = np.arange(self.n_legs * self.n_joints).reshape(shape)
        self._qpos = index.joint_qpos[joints]
        self._qvel = index.joint_qvel[joints]
        self._low = index.ctrl_low.reshape(shape)
        self._high = index.ctrl_high.reshape(shape)
        self._jacp = np.zeros((3, model.nv))
        self.rest_feet = self.feet(np.zeros(shape))

    def feet(self, joints: np.ndarray) -> np.ndarray:
        """(n_legs, 3) foot positions at joint angles ``joints`` (n_legs, n_joints), rad; m."""
        data, index = self._data, self.body_model.index
        data.qpos[self._qpos.reshape(-1)] = np.asarray(joints, dtype=float).reshape(-1)
        mujoco.mj_kinematics(self.body_model.model, data)
        tips = data.geom_xpos[index.foot_geom] - data.xpos[index.root_body]
        return tips * self._unit

    def solve(
        self, leg: int, targets: np.ndarray, start: np.ndarray | None = None,
        iterations: int = 50, sweeps: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles that put one leg's foot on each target, by damped least squares.

        Each sample starts from the last one's solution, so a path is solved in order.

        Args:
            leg: Leg index, in the body's leg order.
            targets: (T, 3) foot positions, m.
            start: (n_joints,) joint angles to start from; the resting posture when None.
            iterations: Most Gauss-Newton iterations per sample.
            sweeps: Passes over the path; a periodic path wants 2, so that its first
                sample starts from where the cycle ended.

        Returns:
            ``(joints, feet)``: (T, n_joints) angles, rad, and (T, 3) foot positions
            reached, m.
        """
        model, data, index = self.body_model.model, self._data, self.body_model.index
        spec = self.body_model.body
        targets_model = np.asarray(targets, dtype=float) / self._unit
        tolerance = 1e-6 * spec.body_length / self._unit
        damping = (1e-3 * spec.body_length / self._unit) ** 2
        geom = index.foot_geom[leg]
        qadr, vadr = self._qpos[leg], self._qvel[leg]
        data.qpos[self._qpos.reshape(-1)] = 0.0
        q = np.zeros(self.n_joints) if start is None else np.array(start, dtype=float)
        joints = np.zeros((len(targets_model), self.n_joints))
        feet = np.zeros((len(targets_model), 3))
        root = data.xpos[index.root_body]
        for _ in range(sweeps):
            for k, target in enumerate(targets_model):
                for _ in range(iterations):
                    data.qpos[qadr] = q
                    mujoco.mj_kinematics(model, data)
                    mujoco.mj_comPos(model, data)
                    error = target - (data.geom_xpos[geom] - root)
                    if np.linalg.norm(error) < tolerance:
                        break
                    mujoco.mj_jacGeom(model, data, self._jacp, None, geom)
                    jac = self._jacp[:, vadr]
                    step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(3), error)
                    q = np.clip(q + step, self._low[leg], self._high[leg])
                joints[k] = q
                feet[k] = (data.geom_xpos[geom] - root) * self._unit
        return joints, feet
