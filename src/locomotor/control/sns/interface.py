"""What the Drosophibot walker's network reads from the body and writes to it.

* **Proprioception** (SPEC A6, paper fig. 6): every actuated joint feeds four populations,
  angle past its neutral (rest) angle in extension and in flexion, and speed of extension
  and of flexion, each rectified and scaled to the network range ``R``.
* **Strain** (SPEC A6, paper eq. 6 and section 3.2.5): the load a leg carries deflects its
  spring-loaded, pretensioned tarsus; the deflection times the tarsus spring is the load
  ``u`` (N m), and the campaniform filter turns it into the afferent response ``y``
  (adapting: rate-sensitive, blind to a constant load).
* **Motor output** (SPEC A7, paper eqs. 4-5): each joint's motor-neuron pair commands an
  angle and a maximum speed; the servo, an ideal speed-limited position tracker, moves the
  body's position actuator towards the summed angle at the summed speed.

Joint sign conventions of the bodies: ThC + protraction, CTr + levation, FTi + extension;
each encoder's "extension" is the joint's positive direction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.hexapod import HexapodSpec
from locomotor.neural.decoders import (
    ServoDecoderParams,
    decoder_arrays,
    servo_core,
    servo_state,
)
from locomotor.neural.encoders import (
    ProprioceptionParams,
    StrainFilterParams,
    proprioception_core,
    strain_core,
    strain_state,
)
from locomotor.parameters import check_fields, param
from locomotor.sim.observation import Observation


@dataclass(frozen=True)
class InterfaceParams:
    """Gains of the body interface.

    Attributes:
        angle_gain_mv_per_rad: Proprioceptive mV per radian past the neutral angle.
        speed_gain_mv_per_rad_s: Proprioceptive mV per rad/s.
        strain_tau_s: Adaptation time constant of the campaniform filter, s.
        strain_gain_mv_per_nm: Afferent mV per N m of load change.
        range_of_motion_deg: Angle each joint sweeps in a step, degrees (theta_ROM).
        min_sweep_period_s: Time to sweep it at the fastest walking speed, s (T_min).
        ctr_sweep_period_s: T_min of the CTr servos, s (None: ``min_sweep_period_s``). The
            CTr lifts and lowers the foot in a fraction of each phase, so its servos sweep
            their range faster than the ThC and FTi sweep theirs over a whole phase.
        speed_ratio: Fastest over slowest sweep speed (n).
        range_mv: Network range R, mV.
    """

    angle_gain_mv_per_rad: float = param(40.0, unit="mV/rad", low=0.0, low_open=True)
    speed_gain_mv_per_rad_s: float = param(10.0, unit="mV s/rad", low=0.0, low_open=True)
    strain_tau_s: float = param(0.5, unit="s", low=0.0, low_open=True)
    strain_gain_mv_per_nm: float = param(20.0, unit="mV/(N m)", low=0.0, low_open=True)
    range_of_motion_deg: float = param(30.0, unit="deg", low=0.0, low_open=True)
    min_sweep_period_s: float = param(0.5, unit="s", low=0.0, low_open=True)
    speed_ratio: float = param(4.0, low=1.0)
    range_mv: float = param(20.0, unit="mV", low=0.0, low_open=True)
    ctr_sweep_period_s: float | None = param(None, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    def sweep_periods(self, joint_names: Sequence[str]) -> np.ndarray:
        """T_min per servo of the joints ``joint_names`` (a body's, in command order), s.

        The CTr joints (named ``{leg}_CTr``) take ``ctr_sweep_period_s`` when it is set.
        """
        periods = np.full(len(joint_names), float(self.min_sweep_period_s))
        if self.ctr_sweep_period_s is not None:
            ctr = [i for i, name in enumerate(joint_names) if name.endswith("_CTr")]
            periods[ctr] = self.ctr_sweep_period_s
        return periods


class BodyInterface:
    """Sensors in, servo commands out, for a hexapod's actuated joints and tarsi.

    The joint and leg counts are the body's (a hexapod: 18 joints, 6 tarsi).

    Attributes:
        params: Gains.
        proprioception: (n_joints, 4) population activities of the last read, mV.
        load: (n_legs,) tarsus load of the last read, N m.
        strain: (n_legs,) campaniform afferent response of the last read, mV.
        servo: (n_joints,) servo angles, rad: the position commands.
    """

    def __init__(self, spec: HexapodSpec, ctrl_low: np.ndarray, ctrl_high: np.ndarray,
                 params: InterfaceParams | None = None) -> None:
        """Build the encoders and the decoder for a body.

        Args:
            spec: The body (its tarsus spring converts deflection to load).
            ctrl_low: (n_joints,) lower servo limits, rad.
            ctrl_high: (n_joints,) upper servo limits, rad.
            params: Gains; the defaults when None.
        """
        self.params = p = params if params is not None else InterfaceParams()
        n, n_legs = len(spec.joint_names), spec.n_legs
        self._n_joints, self._n_legs = n, n_legs
        self._proprio = ProprioceptionParams(
            n_joints=n, angle_gain_mv_per_rad=p.angle_gain_mv_per_rad,
            speed_gain_mv_per_rad_s=p.speed_gain_mv_per_rad_s, range_mv=p.range_mv,
        )
        self._strain = StrainFilterParams(
            n_channels=n_legs, tau_s=p.strain_tau_s, gain_mv=p.strain_gain_mv_per_nm,
            rectify=True, range_mv=p.range_mv,
        )
        self._decoder = ServoDecoderParams(
            n_joints=n, range_of_motion_rad=math.radians(p.range_of_motion_deg),
            min_sweep_period_s=p.sweep_periods(spec.joint_names), speed_ratio=p.speed_ratio,
            lower_limit_rad=np.asarray(ctrl_low, dtype=float),
            upper_limit_rad=np.asarray(ctrl_high, dtype=float), range_mv=p.range_mv,
        )
        self._tarsus_k = spec.joints.tarsus_k
        self._filter = strain_state(self._strain)
        self.proprioception = np.zeros((n, 4))
        self.load = np.zeros(n_legs)
        self.strain = np.zeros(n_legs)
        self.servo = servo_state(self._decoder)
        self._decoder_arrays = decoder_arrays(self._decoder)
        self._fraction, self._fraction_dt = np.zeros(n_legs), -1.0

    def reset(self, joint_angles: np.ndarray | None = None) -> None:
        """Servos at ``joint_angles`` (rest when None), filters unadapted at zero load."""
        self._filter[...] = strain_state(self._strain)
        self.servo[:] = servo_state(self._decoder, joint_angles)
        self.proprioception[:] = 0.0
        self.load[:] = 0.0
        self.strain[:] = 0.0

    def read(self, observation: Observation, dt: float) -> None:
        """Encode the observation: proprioception, tarsus load and its strain response.

        Runs the encoders' compiled cores on this interface's own buffers (their public
        functions validate the same shapes once, here, at construction).

        Raises:
            ValueError: If a joint angle, velocity or tarsus angle is not finite.
        """
        n, n_legs = self._n_joints, self._n_legs
        p = self._proprio
        bad = proprioception_core(
            observation.joint_pos.reshape(1, n), observation.joint_vel.reshape(1, n),
            p.neutral_angle_rad, p.angle_gain_mv_per_rad, p.speed_gain_mv_per_rad_s,
            p.range_mv, self.proprioception.reshape(1, n, 4),
        )
        if bad >= 0:
            raise ValueError(
                f"observation: expected finite joint angles and velocities, got "
                f"{observation.joint_pos[bad]!r}, {observation.joint_vel[bad]!r} at joint {bad}"
            )
        # Loading the foot bends the tarsus up (a positive angle about the pitch axis,
        # which raises a segment's tip) against its spring; a foot cannot be pulled.
        np.multiply(observation.tarsus_angle, self._tarsus_k, out=self.load)
        np.maximum(self.load, 0.0, out=self.load)
        if dt != self._fraction_dt:
            self._fraction, self._fraction_dt = self._strain.update_fraction(dt), dt
        s = self._strain
        bad = strain_core(self._filter.reshape(1, n_legs), self.load.reshape(1, n_legs),
                          self._fraction, s.gain_mv, s.rectify, s.range_mv,
                          self.strain.reshape(1, n_legs))
        if bad >= 0:
            raise ValueError(
                f"observation: expected finite tarsus angles, got {observation.tarsus_angle!r}"
            )

    def command(self, motor_mv: np.ndarray, dt: float) -> np.ndarray:
        """Servo commands (n_joints,) after ``dt`` under MN voltages (n_joints, 2) [ext, flex].

        Raises:
            ValueError: If a voltage is not finite (the servos then stay where they were).
        """
        n = self._n_joints
        motor = np.ascontiguousarray(motor_mv, dtype=np.float64).reshape(1, n, 2)
        if servo_core(self.servo.reshape(1, n), motor, *self._decoder_arrays, dt) >= 0:
            raise ValueError(f"motor_mv: expected finite MN voltages, got {motor_mv!r}")
        return self.servo
