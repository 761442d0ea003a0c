"""A position servo engaged by its motor neurons: stiff while they fire, back-drivable when silent.

The actuator model of the Drosophibot FTi joint (paper sections 3.2.4 and 5.1). An MN pair
(extensor, flexor) drives the servo through the MN-pair decoder
(:mod:`locomotor.neural.decoders`): each control step the decoder's commanded angle and speed
limit move the servo's goal, the control of a MuJoCo position actuator. The servo's torque is
engaged in proportion to the MN activity::

    engagement = clip((U_ext + U_flex) / U_min, 0, 1),   U_min = R / n

(voltages clipped to ``[0, R]``; one MN at ``U_min`` commands ``theta_ROM``), so that the
actuator's stiffness and velocity gain are ``engagement * (kp, kv)``:

    torque = engagement * (kp (goal - q) - kv q_dot)

With both MNs silent the servo exerts no torque and is back-drivable, and its goal follows
the measured angle (a servo whose torque is re-enabled starts from its present position).

Linear dynamics it implies. On a hinge of inertia ``I`` (the moving body's plus the rotor's
reflected armature) with a parallel spring ``k`` and damper ``c`` about rest 0, a fully
engaged servo holding a goal ``g`` gives::

    I q'' + (c + kv) q' + (k + kp) q = kp g

a second-order system with poles the roots of ``I s^2 + (c + kv) s + (k + kp)``, settling at
``q = kp g / (k + kp)``; a silent servo leaves the passive system ``I s^2 + c s + k``, whose
slow pole ``~ -k / c`` sets the passive return. :func:`joint_inertia` gives ``I`` minus the
armature from a compiled model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from locomotor.bodies.mjcf import Units
from locomotor.neural.decoders import (
    ServoDecoderParams,
    mn_commands,
    servo_state,
    servo_step_inplace,
)
from locomotor.sim.observation import Observation

__all__ = ["EngagedServo", "engagement", "joint_inertia"]


def engagement(decoder: ServoDecoderParams, pair_mv: np.ndarray) -> float:
    """Share of the servo's gains an MN pair engages, in [0, 1].

    Args:
        decoder: The one-joint decoder (its ``R`` and ``U_min``).
        pair_mv: The pair's voltages above rest, (..., 2) mV; clipped to ``[0, R]``.
    """
    u_min = float(decoder.min_activation_mv[0])
    return float(np.clip(np.clip(pair_mv, 0.0, decoder.range_mv).sum() / u_min, 0.0, 1.0))


class EngagedServo:
    """A controller: one joint's MN pair drives its servo, engaged by the MN activity.

    Each step reads the next row of the given voltages, moves the goal through the decoder
    (or, with the MNs silent, sets it to the joint's measured angle, within the limits),
    writes the engaged gains into the model's actuator before the physics runs, and returns
    the goal. The joint is the loop's first (only) joint.

    Args:
        model: The compiled model; its actuator's gains are rewritten every step.
        decoder: The one-joint MN-pair decoder.
        voltage_mv: (n_steps, 2) MN voltages (extensor, flexor), one row per control step.
        actuator: Name of the joint's position actuator.
        servo_kp: Fully engaged stiffness, N m/rad.
        servo_kv: Fully engaged velocity gain, N m s/rad.
        units: Units the model was written in.
    """

    signal_names = ("commanded_rad", "goal_rad", "engagement")

    def __init__(self, model: mujoco.MjModel, decoder: ServoDecoderParams,
                 voltage_mv: np.ndarray, *, actuator: str, servo_kp: float, servo_kv: float,
                 units: Units) -> None:
        if decoder.n_joints != 1:
            raise ValueError(f"decoder.n_joints = {decoder.n_joints}: expected 1 (one servo)")
        self.model, self.decoder, self.voltage_mv = model, decoder, voltage_mv
        self._kp = units.torque(servo_kp)
        self._kv = units.torque(servo_kv)
        self._actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
        if self._actuator < 0:
            raise ValueError(f"actuator = {actuator!r}: the model has no such actuator")
        self._lower = float(decoder.lower_limit_rad[0])
        self._upper = float(decoder.upper_limit_rad[0])
        self.goal = servo_state(decoder)
        self._signals = np.zeros(len(self.signal_names))
        self._step = 0

    def reset(self, rng: np.random.Generator) -> None:
        """Back to the first row of voltages, the goal at rest (nothing is drawn)."""
        self.goal = servo_state(self.decoder)
        self._signals[:] = 0.0
        self._step = 0

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Decode this step's MN pair, engage the servo, return its goal (rad)."""
        pair = self.voltage_mv[self._step : self._step + 1]
        self._step += 1
        decoder, goal = self.decoder, self.goal
        target, _ = mn_commands(decoder, pair)
        active = engagement(decoder, pair)
        if active == 0.0:
            # Torque off: back-drivable; the goal follows the present position.
            goal[0] = min(max(float(observation.joint_pos[0]), self._lower), self._upper)
        else:
            servo_step_inplace(decoder, goal, pair, dt)
        model, actuator = self.model, self._actuator
        model.actuator_gainprm[actuator, 0] = active * self._kp
        model.actuator_biasprm[actuator, 1] = -active * self._kp
        model.actuator_biasprm[actuator, 2] = -active * self._kv
        self._signals[:] = target[0], goal[0], active
        return goal

    def signals(self) -> np.ndarray:
        """The decoder's commanded angle, the servo's goal and its engagement."""
        return self._signals


def joint_inertia(model: mujoco.MjModel, units: Units, dof: int = 0) -> float:
    """The moving body's own moment of inertia about a hinge, SI, armature excluded.

    Args:
        model: The compiled model, at its reference pose.
        units: Units the model was written in.
        dof: The hinge's degree of freedom.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    matrix = np.zeros((model.nv, model.nv))
    try:  # MuJoCo >= 3.4: (model, data, dst); before: (model, dst, data.qM)
        mujoco.mj_fullM(model, data, matrix)
    except TypeError:
        mujoco.mj_fullM(model, matrix, data.qM)
    return float(matrix[dof, dof] - model.dof_armature[dof]) * units.mass * units.length**2
