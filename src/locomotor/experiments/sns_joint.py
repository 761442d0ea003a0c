"""Experiment ``sns-joint-response-v1``: the Drosophibot FTi joint's response to MN commands.

Reproduces figure 5 of the Drosophibot paper (sections 3.2.4 and 5.1, figure 11; SPEC A7, C2):
one isolated FTi joint of the ``drosophibot`` preset (:mod:`locomotor.bodies.single_joint`: a
fixed femur, the tibia on the hinge with the preset's parallel torsion spring and damper, the
rotor's reflected inertia, a position servo with the preset's gains), simulated in MuJoCo, its
flexor motor neuron (MN) driven by three protocols while the extensor MN stays silent:

* (a) brief: one short command (flexor ``U = command_mv``, default ``R``, for
  ``brief_pulse_s``): a rapid flexion, then a slower passive return to within
  ``return_tolerance`` (5%) of the peak flexion from rest;
* (b) sparse: ``sparse_pulses`` such commands, onsets ``sparse_interval_s`` apart (shorter than
  the return time): the flexion accumulates from pulse to pulse;
* (c) tonic: one long command (``tonic_s``): smooth flexion (the angle never turns back during
  the command), then the passive return after release.

MN pair to servo: the existing decoder (:mod:`locomotor.neural.decoders`, SPEC A7, paper eqs.
4-5). Each control step, :func:`~locomotor.neural.decoders.mn_commands` maps the MN voltages to
the summed commanded angle and the summed speed limit, and
:func:`~locomotor.neural.decoders.servo_step_inplace` moves the servo's goal towards the
commanded angle at most at that speed; the goal is the MuJoCo position actuator's control.

How the passive return arises (the design choice). The paper states that "by adding in
parallel elastic elements and rewriting the low level control of the servomotors" the limb
"attempts to passively return to the equilibrium position defined by the elastic elements when
the stimulus ends", and that a single spike gives "a quick kick of the limb with a much smaller
magnitude than the commanded motion" (section 5.1, figure 11). We read this as a servo that is
*compliant when its MNs are silent*: the servo's torque is engaged in proportion to the MN
activity, ``engagement = clip((U_ext + U_flex) / U_min, 0, 1)`` with ``U_min = R / n`` the lowest
activation of the walking range (one MN at ``U_min`` commands ``theta_ROM``), so its stiffness
and velocity gain are ``engagement * (servo_kp, servo_kv)``. With both MNs silent the servo
exerts no torque and is back-drivable: the parallel spring (against the damper and the rotor
inertia) returns the joint to its rest, and the servo's goal follows the measured angle (as a
servo whose torque is re-enabled starts from its present position), so that a new command
starts from where the limb is. This also settles what the decoder alone leaves open: with the
paper's speed encoding (zero speed at ``U = 0``) an always-stiff servo would freeze wherever
the command ended and never return. Consequences, all emergent, none imposed:

* flexion is driven by the stiff servo (34.2 N m/rad against 0.4 kg m^2, about 9 rad/s) at
  the commanded speed, so it is rapid; the return is driven by the much weaker spring (1 N m/rad)
  against the damper (4 N m s/rad), an overdamped system whose slow pole ``~k/c`` sets a return
  time constant of about 4 s, so the return is slow and monotone;
* a brief command moves the goal only ``speed * duration`` from the present angle and the
  limb lags the goal, so the kick is much smaller than the commanded angle, as in the paper;
* between sparse pulses the limb relaxes only a little, and each pulse starts from the
  residual flexion, so the flexion accumulates;
* a tonic command ramps the goal at the commanded speed to the commanded angle (clipped to the
  joint limit), which the about critically damped servo follows without turning back.

The passive poles (spring, damper, inertia), the engaged poles and the damping ratios are
reported in ``metrics.json``. Return time: from the end of the (last) command to the first
moment after which the flexion stays within ``return_tolerance * peak flexion``.

Decoder defaults: ``theta_ROM = 0.75 rad`` (the robot's FTi range of motion, section 5.1),
``T_min = 0.5 s`` (half of a 1 s step cycle, the order of the dynamically similar period of
appendix A), ``n = 4``, ``R = 20 mV``; the paper does not print its values.

Deterministic: no random numbers are drawn (``options.seed`` is recorded only), MuJoCo runs
single-threaded, and one config gives one result bit for bit.

Outputs in ``options.out_dir``: ``config.json``, ``metrics.json``, ``traces.npz`` (time, MN
voltages, commanded angle, servo goal, engagement, joint angle and velocity of each protocol),
``joint_response.png`` (whole runs) and ``joint_response_commands.png`` (around the commands).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.bodies.hexapod import HexapodSpec, drosophibot
from locomotor.bodies.single_joint import (
    JOINT_NAME,
    LEG_TYPES,
    SingleJointMechanics,
    build_fti_joint,
    fti_mechanics,
)
from locomotor.experiments.checks import count, finite, positive
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.decoders import (
    ServoDecoderParams,
    SpeedEncoding,
    mn_commands,
    servo_state,
    servo_step_inplace,
)
from locomotor.sim.loop import joint_loop
from locomotor.sim.model import compile_mjcf, compose_mjcf
from locomotor.sim.observation import Observation
from locomotor.sim.rates import Rates

__all__ = [
    "EXPERIMENT_ID",
    "PROTOCOLS",
    "EngagedServo",
    "JointTrace",
    "PreparedRun",
    "SnsJointConfig",
    "SnsJointResult",
    "analyse",
    "compute",
    "prepare",
    "protocol_voltages",
    "run",
    "simulate",
    "write_plots",
]

EXPERIMENT_ID = "sns-joint-response-v1"
PROTOCOLS = ("brief", "sparse", "tonic")
"""The three stimulus protocols of figure 5, in order."""


@dataclass(frozen=True)
class SnsJointConfig:
    """Config of ``sns-joint-response-v1`` (defaults documented in the module docstring).

    Attributes:
        leg: Leg pair whose femur and tibia lengths are used (paper: the left front leg).
        range_of_motion_rad: Decoder ``theta_ROM``, radians, > 0.
        min_sweep_period_s: Decoder ``T_min``, seconds, > 0.
        speed_ratio: Decoder ``n`` >= 1.
        speed_encoding: Decoder speed encoding.
        range_mv: MN voltage range ``R``, mV, > 0.
        command_mv: Flexor MN voltage during a command, mV, in (0, range_mv].
        onset_s: Quiet time before the first command, s, >= 0.
        brief_pulse_s: Duration of the brief command (a), s, >= control_dt_s.
        sparse_pulse_s: Duration of each sparse command (b), s, >= control_dt_s.
        sparse_pulses: Number of sparse commands, >= 2.
        sparse_interval_s: Onset-to-onset interval of the sparse commands, s, > sparse_pulse_s.
        tonic_s: Duration of the tonic command (c), s, >= control_dt_s.
        settle_s: Time recorded after the last command of each protocol, s, > 0.
        control_dt_s: Decoder / servo update period, s; a whole multiple of physics_dt_s.
        physics_dt_s: MuJoCo time step, s, > 0.
        spring_k: Torsion-spring stiffness, N m/rad, >= 0 (None: the preset's).
        damping: Parallel damper, N m s/rad, >= 0 (None: the preset's).
        return_tolerance: Returned when the flexion stays within this share of the peak
            flexion, in (0, 1).
        smooth_tolerance_rad: Largest move against the flexion direction during the tonic
            command that still counts as smooth, radians, >= 0.
    """

    leg: str = "front"
    range_of_motion_rad: float = 0.75
    min_sweep_period_s: float = 0.5
    speed_ratio: float = 4.0
    speed_encoding: SpeedEncoding = SpeedEncoding.PROPORTIONAL
    range_mv: float = 20.0
    command_mv: float = 20.0
    onset_s: float = 0.5
    brief_pulse_s: float = 0.075
    sparse_pulse_s: float = 0.075
    sparse_pulses: int = 4
    sparse_interval_s: float = 0.4
    tonic_s: float = 1.5
    settle_s: float = 20.0
    control_dt_s: float = 0.005
    physics_dt_s: float = 0.001
    spring_k: float | None = None
    damping: float | None = None
    return_tolerance: float = 0.05
    smooth_tolerance_rad: float = 1e-4

    def __post_init__(self) -> None:
        if self.leg not in LEG_TYPES:
            raise ConfigError(f"leg = {self.leg!r}: expected one of {list(LEG_TYPES)}")
        physics_dt = positive("physics_dt_s", self.physics_dt_s, "s")
        control_dt = positive("control_dt_s", self.control_dt_s, "s")
        ratio = control_dt / physics_dt
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ConfigError(
                f"control_dt_s = {self.control_dt_s!r}: expected a whole multiple of "
                f"physics_dt_s = {self.physics_dt_s!r}"
            )
        range_mv = positive("range_mv", self.range_mv, "mV")
        command = positive("command_mv", self.command_mv, "mV")
        if command > range_mv:
            raise ConfigError(
                f"command_mv = {self.command_mv!r}: expected a voltage in (0, range_mv = "
                f"{self.range_mv!r}] mV"
            )
        onset = finite("onset_s", self.onset_s)
        if onset < 0.0:
            raise ConfigError(f"onset_s = {self.onset_s!r}: expected a time >= 0 s")
        for name in ("brief_pulse_s", "sparse_pulse_s", "tonic_s"):
            value = positive(name, getattr(self, name), "s")
            if value < control_dt * (1.0 - 1e-9):
                raise ConfigError(
                    f"{name} = {value!r}: expected at least one control step, >= control_dt_s "
                    f"= {self.control_dt_s!r} s"
                )
        count("sparse_pulses", self.sparse_pulses, 2)
        interval = positive("sparse_interval_s", self.sparse_interval_s, "s")
        if not interval > self.sparse_pulse_s + 0.5 * control_dt:
            raise ConfigError(
                f"sparse_interval_s = {self.sparse_interval_s!r}: expected an onset-to-onset "
                f"interval > sparse_pulse_s = {self.sparse_pulse_s!r} s (a gap between pulses)"
            )
        positive("settle_s", self.settle_s, "s")
        for name in ("spring_k", "damping"):
            value = getattr(self, name)
            if value is not None and finite(name, value) < 0.0:
                raise ConfigError(f"{name} = {value!r}: expected a value >= 0 or none")
        tolerance = finite("return_tolerance", self.return_tolerance)
        if not 0.0 < tolerance < 1.0:
            raise ConfigError(
                f"return_tolerance = {self.return_tolerance!r}: expected a share of the peak "
                "flexion in (0, 1)"
            )
        if finite("smooth_tolerance_rad", self.smooth_tolerance_rad) < 0.0:
            raise ConfigError(
                f"smooth_tolerance_rad = {self.smooth_tolerance_rad!r}: expected an angle >= 0"
            )
        self.decoder_params()  # the decoder's own checks

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.control_dt_s / self.physics_dt_s)

    def decoder_params(self) -> ServoDecoderParams:
        """The MN-pair-to-servo decoder of the FTi joint (rest 0, the preset's limits).

        Raises:
            ConfigError: On a value the decoder refuses (the message names the field).
        """
        limit = math.radians(drosophibot().joints.range_deg)
        try:
            return ServoDecoderParams(
                n_joints=1,
                range_of_motion_rad=self.range_of_motion_rad,
                min_sweep_period_s=self.min_sweep_period_s,
                speed_ratio=self.speed_ratio,
                rest_angle_rad=0.0,
                lower_limit_rad=-limit,
                upper_limit_rad=limit,
                range_mv=self.range_mv,
                speed_encoding=self.speed_encoding,
            )
        except ValueError as error:
            raise ConfigError(str(error)) from None


def _steps(seconds: float, dt: float) -> int:
    return max(1, round(seconds / dt))


def protocol_voltages(config: SnsJointConfig, protocol: str) -> tuple[np.ndarray, list]:
    """MN voltages of one protocol, one row per control step, and its command windows.

    Args:
        config: The config.
        protocol: One of :data:`PROTOCOLS`.

    Returns:
        ``(voltage_mv, windows)``: (n_steps, 2) voltages (column 0 extensor, always 0;
        column 1 flexor), and the commands as ``(first_step, end_step)`` pairs (end exclusive).

    Raises:
        ValueError: On an unknown protocol.
    """
    dt = config.control_dt_s
    onset = round(config.onset_s / dt)
    if protocol == "brief":
        windows = [(onset, onset + _steps(config.brief_pulse_s, dt))]
    elif protocol == "sparse":
        interval = round(config.sparse_interval_s / dt)
        length = _steps(config.sparse_pulse_s, dt)
        windows = [
            (onset + i * interval, onset + i * interval + length)
            for i in range(config.sparse_pulses)
        ]
    elif protocol == "tonic":
        windows = [(onset, onset + _steps(config.tonic_s, dt))]
    else:
        raise ValueError(f"protocol = {protocol!r}: expected one of {list(PROTOCOLS)}")
    n_steps = windows[-1][1] + _steps(config.settle_s, dt)
    voltage = np.zeros((n_steps, 2))
    for first, end in windows:
        voltage[first:end, 1] = config.command_mv
    return voltage, windows


@dataclass(frozen=True, eq=False)
class PreparedRun:
    """Everything a run needs, built and checked before any file is written.

    Attributes:
        config: The config.
        seed: Recorded only (nothing random is drawn).
        spec: The body preset.
        mechanics: The joint's mechanics.
        decoder: The MN-pair-to-servo decoder.
        model: The compiled MuJoCo model.
    """

    config: SnsJointConfig
    seed: int
    spec: HexapodSpec
    mechanics: SingleJointMechanics
    decoder: ServoDecoderParams
    model: mujoco.MjModel


def prepare(config: SnsJointConfig, seed: int = 0) -> PreparedRun:
    """Check the config and build the joint model (raises on bad input, writes nothing).

    Args:
        config: The config.
        seed: Recorded in the outputs.

    Returns:
        The prepared run.

    Raises:
        ConfigError: On a bad config or seed.
    """
    if not isinstance(config, SnsJointConfig):
        raise ConfigError(f"config: expected an SnsJointConfig, got {type(config).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: expected an integer >= 0")
    config.__post_init__()  # again: a config changed after construction is checked too
    spec = drosophibot()
    try:
        mechanics = fti_mechanics(spec, config.leg, config.spring_k, config.damping)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    xml = compose_mjcf(
        [build_fti_joint(spec, mechanics)],
        physics_dt=config.physics_dt_s,
        contact_timeconst=max(spec.contact_timeconst, 2.0 * config.physics_dt_s),
        units=spec.units,
        model_name="fti_joint",
    )
    return PreparedRun(
        config=config,
        seed=seed,
        spec=spec,
        mechanics=mechanics,
        decoder=config.decoder_params(),
        model=compile_mjcf(xml),
    )


@dataclass(frozen=True, eq=False)
class JointTrace:
    """One protocol's time course, sampled at the end of every control step.

    Attributes:
        protocol: Protocol name.
        time_s: (T,) time, s.
        voltage_mv: (T, 2) MN voltages applied over the step ending at ``time_s``.
        commanded_rad: (T,) summed commanded angle of the decoder.
        goal_rad: (T,) the servo's goal (the position actuator's control).
        engagement: (T,) share of the servo's gains engaged, in [0, 1].
        angle_rad: (T,) joint angle (negative: flexion).
        velocity_rad_s: (T,) joint angular velocity.
        windows: Command windows as ``(first_step, end_step)`` pairs.
    """

    protocol: str
    time_s: np.ndarray
    voltage_mv: np.ndarray
    commanded_rad: np.ndarray
    goal_rad: np.ndarray
    engagement: np.ndarray
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    windows: list


class EngagedServo:
    """The FTi joint's controller: its MN pair drives a servo engaged by the MN activity.

    The decoder turns the pair into the servo's goal, the command; the servo's gains are
    engaged in proportion to the MN activity (see the module docstring), written into the
    model before the physics runs. Each step reads the next row of the protocol's voltages.

    Args:
        prepared: From :func:`prepare` (its model's servo gains are rewritten every step).
        voltage_mv: (n_steps, 2) MN voltages (extensor, flexor), one row per control step.
    """

    signal_names = ("commanded_rad", "goal_rad", "engagement")

    def __init__(self, prepared: PreparedRun, voltage_mv: np.ndarray) -> None:
        model, decoder = prepared.model, prepared.decoder
        self.model, self.decoder, self.voltage_mv = model, decoder, voltage_mv
        u = prepared.spec.units
        self._kp = u.torque(prepared.mechanics.servo_kp)
        self._kv = u.torque(prepared.mechanics.servo_kv)
        self._actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, JOINT_NAME)
        self._lower = float(decoder.lower_limit_rad[0])
        self._upper = float(decoder.upper_limit_rad[0])
        self._u_min = float(decoder.min_activation_mv[0])
        self.goal = servo_state(decoder)
        self._signals = np.zeros(len(self.signal_names))
        self._step = 0

    def reset(self, rng: np.random.Generator) -> None:
        """Back to the protocol's first row, the goal at rest (nothing is drawn)."""
        self.goal = servo_state(self.decoder)
        self._signals[:] = 0.0
        self._step = 0

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Decode this step's MN pair, engage the servo, return its goal (rad)."""
        pair = self.voltage_mv[self._step : self._step + 1]
        self._step += 1
        decoder, goal = self.decoder, self.goal
        target, _ = mn_commands(decoder, pair)
        active = float(np.clip(np.clip(pair, 0.0, decoder.range_mv).sum() / self._u_min,
                               0.0, 1.0))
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


def simulate(prepared: PreparedRun, protocol: str) -> JointTrace:
    """Run one protocol from rest in the closed loop (the model's servo gains are rewritten).

    Args:
        prepared: From :func:`prepare`.
        protocol: One of :data:`PROTOCOLS`.

    Returns:
        The trace.

    Raises:
        SimulationUnstable: The joint's simulation went unstable.
        KeyboardInterrupt: Ctrl-C stopped it (inside :func:`~locomotor.sim.loop.keep_on_interrupt`
            too: a trace cut short is not measured).
    """
    config = prepared.config
    voltage, windows = protocol_voltages(config, protocol)
    n_steps = voltage.shape[0]
    dt = config.control_dt_s
    rates = Rates(physics_dt=config.physics_dt_s, control_dt=dt, record_dt=dt)
    loop = joint_loop(prepared.model, rates, (JOINT_NAME,), prepared.spec.units,
                      EngagedServo(prepared, voltage))
    result = loop.run(n_steps * dt, np.random.default_rng(prepared.seed))  # nothing is drawn
    if result.unstable is not None:
        raise result.unstable
    if result.interrupted:
        raise KeyboardInterrupt
    rec = result.recording
    # Sample k is the state at the start of step k: the state after step k is sample k + 1.
    commanded, goal, engagement = (rec.signal(name)[:-1] for name in EngagedServo.signal_names)
    return JointTrace(
        protocol=protocol,
        time_s=np.arange(1, n_steps + 1) * dt,
        voltage_mv=voltage,
        commanded_rad=commanded.copy(),
        goal_rad=goal.copy(),
        engagement=engagement.copy(),
        angle_rad=rec.joint_pos[1:, 0].copy(),
        velocity_rad_s=rec.joint_vel[1:, 0].copy(),
        windows=windows,
    )


def _return_after(flexion: np.ndarray, start: int, tolerance: float) -> int | None:
    """First index >= ``start`` after which ``flexion`` stays <= ``tolerance`` (None: never)."""
    above = np.flatnonzero(flexion[start:] > tolerance)
    if above.size == 0:
        return start
    last = start + int(above[-1])
    return None if last + 1 >= flexion.size else last + 1


def _reversals(values: np.ndarray) -> int:
    """How often the direction of change of ``values`` flips (steps without change skipped)."""
    signs = np.sign(np.diff(values))
    signs = signs[signs != 0.0]
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def analyse(trace: JointTrace, config: SnsJointConfig) -> dict[str, Any]:
    """Metrics of one protocol's trace.

    Flexion is ``rest - angle`` (rest 0), positive when flexed. Times are from the first
    command's onset (``time_to_peak_s``) or from the end of the last command
    (``return_time_s``); the end of a command is the end of its last control step.
    ``max_backslide_during_command_rad`` is the largest move against flexion during the
    command(s), ``max_reflexion_after_peak_rad`` the largest renewed flexion once the joint
    has peaked and been released (0 for a monotone return).

    Args:
        trace: From :func:`simulate`.
        config: The config.

    Returns:
        A JSON-ready dict.
    """
    dt = config.control_dt_s
    flexion = -trace.angle_rad
    first, _ = trace.windows[0]
    _, end = trace.windows[-1]
    onset_s, end_s = first * dt, end * dt
    peak_index = int(np.argmax(flexion))
    peak = float(flexion[peak_index])
    tolerance = config.return_tolerance * peak
    returned = _return_after(flexion, max(peak_index, end - 1), tolerance) if peak > 0 else None
    return_time = None if returned is None else float(trace.time_s[returned] - end_s)
    during = slice(first, end)
    running_max = np.maximum.accumulate(flexion[during])
    tail = flexion[max(peak_index, end - 1) :]
    metrics: dict[str, Any] = {
        "command_onset_s": onset_s,
        "command_end_s": end_s,
        "command_mv": float(config.command_mv),
        "peak_flexion_rad": peak,
        "peak_flexion_deg": math.degrees(peak),
        "peak_time_s": float(trace.time_s[peak_index]),
        "time_to_peak_s": float(trace.time_s[peak_index] - onset_s),
        "peak_commanded_flexion_rad": float(-trace.commanded_rad.min()),
        "peak_goal_flexion_rad": float(-trace.goal_rad.min()),
        "return_tolerance_rad": tolerance,
        "returned": returned is not None,
        "return_time_s": return_time,
        "return_time_from_peak_s": None
        if returned is None
        else float(trace.time_s[returned] - trace.time_s[peak_index]),
        "final_angle_rad": float(trace.angle_rad[-1]),
        "final_flexion_fraction_of_peak": float(flexion[-1] / peak) if peak > 0 else None,
        "max_backslide_during_command_rad": float(np.max(running_max - flexion[during])),
        "direction_reversals_during_command": _reversals(flexion[first - 1 if first else 0 : end]),
        "max_reflexion_after_peak_rad": float(np.max(tail - np.minimum.accumulate(tail))),
        "duration_s": float(trace.time_s[-1]),
    }
    if trace.protocol == "sparse":
        bounds = [w[0] for w in trace.windows] + [flexion.size]
        peaks = [float(flexion[a:b].max()) for a, b in zip(bounds, bounds[1:], strict=False)]
        at_end = [float(flexion[w[1] - 1]) for w in trace.windows]
        metrics["flexion_peak_after_each_pulse_rad"] = peaks
        metrics["flexion_at_each_pulse_end_rad"] = at_end
        metrics["flexion_increments_rad"] = np.diff(peaks).tolist()
        metrics["accumulates"] = bool(np.all(np.diff(peaks) > 0.0))
        metrics["pulse_interval_s"] = float(config.sparse_interval_s)
    if trace.protocol == "tonic":
        metrics["smooth"] = bool(
            metrics["max_backslide_during_command_rad"] <= config.smooth_tolerance_rad
        )
        metrics["flexion_at_release_rad"] = float(flexion[end - 1])
    return metrics


def _poles(stiffness: float, damping: float, inertia: float) -> dict[str, Any]:
    """Poles of ``inertia s^2 + damping s + stiffness`` and what they imply."""
    roots = np.roots([inertia, damping, stiffness])
    ratio = damping / (2.0 * math.sqrt(stiffness * inertia)) if stiffness > 0 else math.inf
    slow = float(-np.max(roots.real))
    return {
        "stiffness_n_m_per_rad": stiffness,
        "damping_n_m_s_per_rad": damping,
        "inertia_kg_m2": inertia,
        "poles_per_s": sorted(float(r.real) for r in roots),
        "damping_ratio": ratio,
        "slowest_time_constant_s": 1.0 / slow if slow > 0 else None,
    }


@dataclass(frozen=True, eq=False)
class SnsJointResult:
    """Traces and metrics of a run.

    Attributes:
        metrics: JSON-ready metrics (``metrics.json``).
        traces: The trace of each protocol.
        prepared: The run it came from (its config and seed).
    """

    metrics: dict[str, Any]
    traces: dict[str, JointTrace]
    prepared: PreparedRun


def compute(prepared: PreparedRun) -> SnsJointResult:
    """Simulate the three protocols and gather the metrics (writes nothing).

    Args:
        prepared: From :func:`prepare`.

    Returns:
        The result.
    """
    start = time.perf_counter()
    config, decoder, mech = prepared.config, prepared.decoder, prepared.mechanics
    traces = {protocol: simulate(prepared, protocol) for protocol in PROTOCOLS}
    results = {protocol: analyse(trace, config) for protocol, trace in traces.items()}
    brief, sparse, tonic = (results[p] for p in PROTOCOLS)
    tolerance = config.return_tolerance
    brief_ok = bool(
        brief["peak_flexion_rad"] > 0.0
        and brief["returned"]
        and brief["return_time_from_peak_s"] > brief["time_to_peak_s"]
        and abs(brief["final_angle_rad"]) <= tolerance * brief["peak_flexion_rad"]
    )
    sparse_ok = bool(sparse["accumulates"] and sparse["returned"])
    tonic_ok = bool(
        tonic["smooth"]
        and tonic["returned"]
        and abs(tonic["final_angle_rad"]) <= tolerance * tonic["peak_flexion_rad"]
    )
    inertia = mech.armature + _tibia_inertia(prepared)
    metrics: dict[str, Any] = {
        "experiment": EXPERIMENT_ID,
        "seed": prepared.seed,
        "passed": brief_ok and sparse_ok and tonic_ok,
        "brief_passed": brief_ok,
        "sparse_accumulates": sparse_ok,
        "tonic_smooth_and_returns": tonic_ok,
        "sparse_interval_shorter_than_brief_return": bool(
            brief["return_time_s"] is not None and config.sparse_interval_s < brief["return_time_s"]
        ),
        "protocols": results,
        "joint": {
            "body": prepared.spec.name,
            "leg": config.leg,
            "servo_kp_n_m_per_rad": mech.servo_kp,
            "servo_kv_n_m_s_per_rad": mech.servo_kv,
            "max_torque_n_m": mech.max_torque,
            "spring_k_n_m_per_rad": mech.spring_k,
            "damping_n_m_s_per_rad": mech.damping,
            "armature_kg_m2": mech.armature,
            "tibia_inertia_kg_m2": inertia - mech.armature,
            "limit_rad": mech.limit_rad,
            "passive": _poles(mech.spring_k, mech.damping, inertia),
            "engaged": _poles(mech.spring_k + mech.servo_kp, mech.damping + mech.servo_kv, inertia),
        },
        "decoder": {
            "max_speed_rad_s": float(decoder.max_speed_rad_s[0]),
            "min_speed_rad_s": float(decoder.min_speed_rad_s[0]),
            "min_activation_mv": float(decoder.min_activation_mv[0]),
            "angle_gain_rad_per_mv": float(decoder.angle_gain_rad_per_mv[0]),
            "speed_encoding": decoder.speed_encoding.value,
        },
        "control_dt_s": config.control_dt_s,
        "physics_dt_s": config.physics_dt_s,
        "wall_seconds": time.perf_counter() - start,
    }
    return SnsJointResult(metrics=json_clean(metrics), traces=traces, prepared=prepared)


def _tibia_inertia(prepared: PreparedRun) -> float:
    """The tibia's own moment of inertia about the hinge, SI (from the compiled model)."""
    model = prepared.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    matrix = np.zeros((model.nv, model.nv))
    try:  # MuJoCo >= 3.4: (model, data, dst); before: (model, dst, data.qM)
        mujoco.mj_fullM(model, data, matrix)
    except TypeError:
        mujoco.mj_fullM(model, matrix, data.qM)
    u = prepared.spec.units
    return float(matrix[0, 0] - model.dof_armature[0]) * u.mass * u.length**2


def write_plots(result: SnsJointResult, out_dir: Path) -> list[str]:
    """Joint angle, commanded angle, servo goal and MN voltages of the three protocols.

    Args:
        result: From :func:`compute`.
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    titles = {
        "brief": "(a) brief command",
        "sparse": "(b) sparse brief commands",
        "tonic": "(c) tonic command",
    }
    names = []
    for name, zoom in (("joint_response.png", False), ("joint_response_commands.png", True)):
        figure = Figure(figsize=(13, 5.5), layout="constrained")
        axes = figure.subplots(2, 3, sharex="col", height_ratios=(3, 1))
        for column, protocol in enumerate(PROTOCOLS):
            trace = result.traces[protocol]
            info = result.metrics["protocols"][protocol]
            top, bottom = axes[0, column], axes[1, column]
            t = trace.time_s
            top.plot(
                t,
                np.degrees(trace.commanded_rad),
                color="0.6",
                linestyle="--",
                label="commanded angle (decoder)",
            )
            top.plot(
                t, np.degrees(trace.goal_rad), color="tab:orange", linewidth=1.0, label="servo goal"
            )
            top.plot(t, np.degrees(trace.angle_rad), color="k", linewidth=1.6, label="joint angle")
            tol = math.degrees(info["return_tolerance_rad"])
            top.axhspan(-tol, tol, color="tab:green", alpha=0.15, label="5% of peak")
            if info["return_time_s"] is not None:
                top.axvline(
                    info["command_end_s"] + info["return_time_s"], color="tab:green", linewidth=0.8
                )
            top.set_title(titles[protocol])
            top.set_ylabel("FTi angle (deg, flexion < 0)")
            bottom.plot(t, trace.voltage_mv[:, 1], color="tab:red", label="flexor MN U")
            bottom.plot(t, trace.voltage_mv[:, 0], color="tab:blue", label="extensor MN U")
            bottom.set_ylabel("U (mV)")
            bottom.set_xlabel("time (s)")
            # The decoder's command (one MN at R: the joint limit) may leave the view.
            span = math.degrees(max(info["peak_flexion_rad"], info["peak_goal_flexion_rad"]))
            top.set_ylim(-1.15 * span - 0.5, 0.25 * span + 0.5)
            if zoom:
                top.set_xlim(0.0, info["command_end_s"] + 1.0)
            if column == 0:
                top.legend(fontsize=7, loc="lower right")
                bottom.legend(fontsize=7)
        suffix = " (around the commands)" if zoom else ""
        figure.suptitle(f"Drosophibot FTi joint: response to flexor MN commands{suffix}")
        figure.savefig(out_dir / name, dpi=110)
        names.append(name)
    return names


def evaluate(config: SnsJointConfig, seed: int = 0) -> SnsJointResult:
    """Drive the joint through the three protocols in memory and measure its responses.

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    return compute(prepare(config, seed))


def report(result: SnsJointResult, out_dir: Path | str) -> dict[str, Any]:
    """Write config.json, traces.npz, the plots and metrics.json into ``out_dir``."""
    folder = start_run(out_dir, result.prepared.config, result.prepared.seed)
    arrays: dict[str, np.ndarray] = {}
    for protocol, trace in result.traces.items():
        arrays[f"{protocol}_time_s"] = trace.time_s
        arrays[f"{protocol}_voltage_mv"] = trace.voltage_mv
        arrays[f"{protocol}_commanded_rad"] = trace.commanded_rad
        arrays[f"{protocol}_goal_rad"] = trace.goal_rad
        arrays[f"{protocol}_engagement"] = trace.engagement
        arrays[f"{protocol}_angle_rad"] = trace.angle_rad
        arrays[f"{protocol}_velocity_rad_s"] = trace.velocity_rad_s
        arrays[f"{protocol}_windows"] = np.array(trace.windows, dtype=np.int64)
    np.savez_compressed(folder / "traces.npz", **arrays)
    write_plots(result, folder)
    return write_metrics(folder, result.metrics)


run = run_of(evaluate, report)
