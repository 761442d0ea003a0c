"""Leg kinematics of a compiled hexapod with the thorax held still: forward and inverse.

Positions are in the thorax frame (the thorax at the origin, level), in metres. Only the
three actuated joints of each leg move; the passive tarsus stays at rest.
"""

from __future__ import annotations

import mujoco
import numpy as np

from locomotor.bodies.legs import JOINT_NAMES, LEG_NAMES
from locomotor.sim.model import HexapodModel

N_LEGS, N_JOINTS = len(LEG_NAMES), len(JOINT_NAMES)


class LegKinematics:
    """Forward and inverse kinematics of every leg's foot (the foot sphere's centre).

    Attributes:
        hexapod: The body.
        rest_feet: (6, 3) foot positions at the resting posture (all joints 0), m.
    """

    def __init__(self, hexapod: HexapodModel) -> None:
        """Hold the thorax at the origin, level, and record the resting feet."""
        self.hexapod = hexapod
        model, index = hexapod.model, hexapod.index
        self._unit = hexapod.spec.units.length
        self._data = mujoco.MjData(model)
        root = index.root_qpos
        self._data.qpos[:] = model.qpos0
        self._data.qpos[root : root + 3] = 0.0
        self._data.qpos[root + 3 : root + 7] = (1.0, 0.0, 0.0, 0.0)
        joints = np.arange(N_LEGS * N_JOINTS).reshape(N_LEGS, N_JOINTS)
        self._qpos = index.joint_qpos[joints]
        self._qvel = index.joint_qvel[joints]
        self._low = index.ctrl_low.reshape(N_LEGS, N_JOINTS)
        self._high = index.ctrl_high.reshape(N_LEGS, N_JOINTS)
        self._jacp = np.zeros((3, model.nv))
        self.rest_feet = self.feet(np.zeros((N_LEGS, N_JOINTS)))

    def feet(self, joints: np.ndarray) -> np.ndarray:
        """(6, 3) foot positions at joint angles ``joints`` (6, 3), rad; m."""
        data, index = self._data, self.hexapod.index
        data.qpos[self._qpos.reshape(-1)] = np.asarray(joints, dtype=float).reshape(-1)
        mujoco.mj_kinematics(self.hexapod.model, data)
        tips = data.geom_xpos[index.foot_geom] - data.xpos[index.root_body]
        return tips * self._unit

    def solve(
        self, leg: int, targets: np.ndarray, start: np.ndarray | None = None,
        iterations: int = 50, sweeps: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles that put one leg's foot on each target, by damped least squares.

        Each sample starts from the last one's solution, so a path is solved in order.

        Args:
            leg: Leg index (L1..R3 order).
            targets: (T, 3) foot positions, m.
            start: (3,) joint angles to start from; the resting posture when None.
            iterations: Most Gauss-Newton iterations per sample.
            sweeps: Passes over the path; a periodic path wants 2, so that its first
                sample starts from where the cycle ended.

        Returns:
            ``(joints, feet)``: (T, 3) angles, rad, and (T, 3) foot positions reached, m.
        """
        model, data, index = self.hexapod.model, self._data, self.hexapod.index
        spec = self.hexapod.spec
        targets_model = np.asarray(targets, dtype=float) / self._unit
        tolerance = 1e-6 * spec.body_length / self._unit
        damping = (1e-3 * spec.body_length / self._unit) ** 2
        geom = index.foot_geom[leg]
        qadr, vadr = self._qpos[leg], self._qvel[leg]
        data.qpos[self._qpos.reshape(-1)] = 0.0
        q = np.zeros(N_JOINTS) if start is None else np.array(start, dtype=float)
        joints = np.zeros((len(targets_model), N_JOINTS))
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
