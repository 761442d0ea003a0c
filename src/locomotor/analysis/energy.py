"""What walking costs: the actuators' torques, their mechanical work, the cost of transport.

The torque of each actuator at a recorded sample is computed from the model's own
actuator law (MuJoCo's fixed gain and affine bias, ``gain * ctrl + b0 + b1 * q + b2 *
qdot``, the position servo's ``kp * (ctrl - q) - kv * qdot``), the recorded joint state and
the command, clamped as MuJoCo clamps them. The work is the integral of ``|torque x joint
speed|`` over the samples, positive and negative work alike (an actuator pays for both),
and the cost of transport that work over the body's weight times the distance walked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from locomotor.bodies.mjcf import Units
from locomotor.metrics import Metrics, metric
from locomotor.sim.index import LeggedIndex

if TYPE_CHECKING:  # annotations only
    from locomotor.sim.model import BodyModel
    from locomotor.sim.recorder import Recording

def servo_torque(model: mujoco.MjModel, index: LeggedIndex, joint_pos: np.ndarray,
                 joint_vel: np.ndarray, command: np.ndarray) -> np.ndarray:
    """Each actuated joint's actuator torque, in model units, as MuJoCo computes it.

    Args:
        model: The compiled model.
        index: Its legged index (actuator per actuated joint).
        joint_pos: Joint angles, rad, ``(..., n_joints)``.
        joint_vel: Joint speeds, rad/s, ``(..., n_joints)``.
        command: The actuators' controls, ``(..., n_joints)``.

    Raises:
        ValueError: An actuator whose gain is not fixed or whose bias is not affine (no
            other law is modelled here), or that drives something other than a joint.
    """
    actuators = index.actuator
    fixed = model.actuator_gaintype[actuators] == mujoco.mjtGain.mjGAIN_FIXED
    affine = np.isin(model.actuator_biastype[actuators],
                     (mujoco.mjtBias.mjBIAS_AFFINE, mujoco.mjtBias.mjBIAS_NONE))
    joint = model.actuator_trntype[actuators] == mujoco.mjtTrn.mjTRN_JOINT
    if not (fixed.all() and affine.all() and joint.all()):
        bad = index.joint_names[int(np.flatnonzero(~(fixed & affine & joint))[0])]
        raise ValueError(f"actuator of {bad!r}: expected a joint actuator with a fixed gain "
                         "and an affine bias (a position or motor servo)")
    ctrl = np.asarray(command, dtype=float)
    limited = model.actuator_ctrllimited[actuators].astype(bool)
    ranges = model.actuator_ctrlrange[actuators]
    ctrl = np.where(limited, np.clip(ctrl, ranges[:, 0], ranges[:, 1]), ctrl)
    gain = model.actuator_gainprm[actuators, 0]
    bias = np.where((model.actuator_biastype[actuators] == mujoco.mjtBias.mjBIAS_AFFINE)[:, None],
                    model.actuator_biasprm[actuators, :3], 0.0)
    force = gain * ctrl + bias[:, 0] + bias[:, 1] * joint_pos + bias[:, 2] * joint_vel
    force_limited = model.actuator_forcelimited[actuators].astype(bool)
    force_range = model.actuator_forcerange[actuators]
    force = np.where(force_limited, np.clip(force, force_range[:, 0], force_range[:, 1]),
                     force)
    return force * model.actuator_gear[actuators, 0]


def actuator_work(torque_si: np.ndarray, joint_vel: np.ndarray, dt: float) -> float:
    """Work of the actuators, J: the sum of ``|torque x speed| x dt`` over samples and joints.

    Args:
        torque_si: Torques, N m, ``(T, n_joints)``.
        joint_vel: Joint speeds, rad/s, ``(T, n_joints)``.
        dt: Sample interval, s.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: expected a sample interval > 0 s")
    return float(np.abs(torque_si * joint_vel).sum() * dt)


def cost_of_transport(work_j: float, weight_n: float, distance_m: float) -> float:
    """Work per weight per distance (dimensionless); NaN for no distance walked forward."""
    if not distance_m > 0:
        return float("nan")
    return work_j / (weight_n * distance_m)


def torque_to_si(units: Units) -> float:
    """Newton metres per model torque unit (time is in seconds in every model)."""
    return units.mass * units.length**2


@dataclass(frozen=True, kw_only=True)
class EnergyMetrics(Metrics):
    """What a walk cost its actuators over the measured window (None where not measured).

    Attributes:
        actuator_work_j: Work of all actuators, positive and negative alike, sampled at
            the recording rate.
        actuator_power_w: That work per second of the window.
        cost_of_transport: The work over the body's weight times the distance walked
            forward (dimensionless); None where it walked no distance forward.
    """

    actuator_work_j: float | None = metric(None, unit="J", better="lower")
    actuator_power_w: float | None = metric(None, unit="W", better="lower")
    cost_of_transport: float | None = metric(None, better="lower")

    @staticmethod
    def of_walk(body: BodyModel, rec: Recording, start_s: float, record_dt: float,
                distance_m: float) -> dict[str, float]:
        """The fields of a recorded walk from ``start_s`` on, as keyword arguments.

        Args:
            body: The compiled body the walk was recorded on.
            rec: The recording.
            start_s: Start of the measured window, s.
            record_dt: Recording interval, s.
            distance_m: Distance walked forward in the window, m.
        """
        keep = rec.time >= start_s
        torque = servo_torque(body.model, body.index, rec.joint_pos[keep], rec.joint_vel[keep],
                              rec.joint_cmd[keep]) * torque_to_si(body.body.units)
        work = actuator_work(torque, rec.joint_vel[keep], record_dt)
        window = keep.sum() * record_dt
        return {"actuator_work_j": work, "actuator_power_w": work / window,
                "cost_of_transport": cost_of_transport(work, body.weight, distance_m)}
