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
The servo is :class:`locomotor.sim.servo.EngagedServo`, the protocols
:mod:`locomotor.neural.mn_protocols`, the metrics :mod:`locomotor.analysis.joint_response`
and the figures :mod:`locomotor.analysis.joint_plots`.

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

Config: a tree of the library's own parameter classes, ``joint``
(:class:`~locomotor.bodies.single_joint.FtiJointParams`), ``decoder``
(:class:`~locomotor.neural.decoders.MnServoParams`), ``protocol``
(:class:`~locomotor.neural.mn_protocols.FlexProtocolParams`), ``criteria``
(:class:`~locomotor.analysis.joint_response.ResponseCriteria`) and ``rates``
(:class:`~locomotor.sim.rates.Rates`), each leaf with its unit and range
(``locomotor show sns-joint-response-v1``).

Deterministic: no random numbers are drawn (``options.seed`` is recorded only), MuJoCo runs
single-threaded, and one config gives one result bit for bit.

Outputs in ``options.out_dir``: ``config.json``, ``metrics.json``, ``traces.npz`` (time, MN
voltages, commanded angle, servo goal, engagement, joint angle and velocity of each protocol),
``joint_response.png`` (whole runs) and ``joint_response_commands.png`` (around the commands).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar

import mujoco
import numpy as np

from locomotor.analysis.joint_plots import write_joint_response_plots
from locomotor.analysis.joint_response import (
    DecoderMetrics,
    JointMetrics,
    JointTrace,
    ProtocolsMetrics,
    ResponseCriteria,
    SnsJointMetrics,
    protocol_metrics,
    verdicts,
)
from locomotor.bodies.hexapod import HexapodSpec, drosophibot
from locomotor.bodies.single_joint import (
    JOINT_NAME,
    FtiJointParams,
    SingleJointMechanics,
    build_fti_joint,
    fti_mechanics,
)
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.decoders import MnServoParams, ServoDecoderParams
from locomotor.neural.mn_protocols import PROTOCOLS, FlexProtocolParams
from locomotor.sim.loop import joint_loop
from locomotor.sim.model import compile_mjcf, compose_mjcf
from locomotor.sim.rates import Rates
from locomotor.sim.servo import EngagedServo, joint_inertia

__all__ = [
    "EXPERIMENT_ID",
    "PROTOCOLS",
    "PreparedRun",
    "SnsJointConfig",
    "SnsJointResult",
    "compute",
    "evaluate",
    "prepare",
    "report",
    "run",
    "simulate",
]

EXPERIMENT_ID = "sns-joint-response-v1"


def _default_decoder() -> MnServoParams:
    return MnServoParams(range_of_motion_rad=0.75, min_sweep_period_s=0.5, speed_ratio=4.0,
                         range_mv=20.0)


def _default_rates() -> Rates:
    return Rates(physics_dt=0.001, control_dt=0.005, record_dt=0.005)


@dataclass(frozen=True)
class SnsJointConfig:
    """Config of ``sns-joint-response-v1``: the joint, its decoder, the commands, the rates.

    Every leaf is a ``--set`` key by its dotted path or by its own name
    (``spring_k=0``); ``control_dt_s`` and ``physics_dt_s`` are kept as keys of the control
    step (with the recording, which samples every control step) and the physics step.

    Attributes:
        joint: The FTi joint of the ``drosophibot`` preset: leg pair, spring and damper.
        decoder: The MN-pair-to-servo decoder's settings (defaults in the module docstring).
        protocol: The flexor MN commands of the three protocols.
        criteria: When the joint counts as returned and the tonic flexion as smooth.
        rates: Physics step, decoder / servo update period and recording interval, s; the
            recording samples every control step (``record_dt = control_dt``).
    """

    KEY_ALIASES: ClassVar[Mapping[str, tuple[str, ...]]] = MappingProxyType({
        "control_dt_s": ("rates.control_dt", "rates.record_dt"),
        "physics_dt_s": ("rates.physics_dt",),
    })

    joint: FtiJointParams = field(default_factory=FtiJointParams)
    decoder: MnServoParams = field(default_factory=_default_decoder)
    protocol: FlexProtocolParams = field(default_factory=FlexProtocolParams)
    criteria: ResponseCriteria = field(default_factory=ResponseCriteria)
    rates: Rates = field(default_factory=_default_rates)

    def __post_init__(self) -> None:
        for name in ("joint", "decoder", "protocol", "criteria", "rates"):
            try:  # again: a subtree changed after it was built is checked too
                getattr(self, name).__post_init__()
            except ValueError as error:
                raise ConfigError(f"{name}.{error}") from None
        rates = self.rates
        if rates.record_dt != rates.control_dt:
            raise ConfigError(f"rates.record_dt = {rates.record_dt!r}: expected rates.control_dt "
                              f"= {rates.control_dt!r} s (the traces sample every control step)")
        try:
            self.protocol.check_steps(rates.control_dt)
        except ValueError as error:
            raise ConfigError(f"protocol.{error}") from None
        if self.protocol.command_mv > self.decoder.range_mv:
            raise ConfigError(
                f"protocol.command_mv = {self.protocol.command_mv!r}: expected a voltage in "
                f"(0, decoder.range_mv = {self.decoder.range_mv!r}] mV")
        self.decoder_params()  # the decoder's own checks

    def decoder_params(self) -> ServoDecoderParams:
        """The MN-pair-to-servo decoder of the FTi joint (rest 0, the preset's limits).

        Raises:
            ConfigError: On a value the decoder refuses (the message names the field).
        """
        limit = math.radians(drosophibot().joints.range_deg)
        try:
            return self.decoder.for_joints(1, 0.0, -limit, limit)
        except ValueError as error:
            raise ConfigError(f"decoder.{error}") from None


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
    mechanics = fti_mechanics(spec, config.joint)
    physics_dt = config.rates.physics_dt
    xml = compose_mjcf(
        [build_fti_joint(spec, mechanics)],
        physics_dt=physics_dt,
        contact_timeconst=max(spec.contact_timeconst, 2.0 * physics_dt),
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


def servo_of(prepared: PreparedRun, voltage_mv: np.ndarray) -> EngagedServo:
    """The joint's engaged servo, driven by ``voltage_mv`` (its model's gains are rewritten)."""
    mech = prepared.mechanics
    return EngagedServo(prepared.model, prepared.decoder, voltage_mv, actuator=JOINT_NAME,
                        servo_kp=mech.servo_kp, servo_kv=mech.servo_kv, units=prepared.spec.units)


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
    dt = config.rates.control_dt
    voltage, windows = config.protocol.voltages(protocol, dt)
    n_steps = voltage.shape[0]
    loop = joint_loop(prepared.model, config.rates, (JOINT_NAME,), prepared.spec.units,
                      servo_of(prepared, voltage))
    result = loop.run(n_steps * dt, np.random.default_rng(prepared.seed))  # nothing is drawn
    if result.unstable is not None:
        raise result.unstable
    if result.interrupted:
        raise KeyboardInterrupt
    rec = result.recording
    joint = rec.joint_names.index(JOINT_NAME)
    # Sample k is the state at the start of step k: the state after step k is sample k + 1.
    commanded, goal, engagement = (rec.signal(name)[:-1] for name in EngagedServo.signal_names)
    return JointTrace(
        protocol=protocol,
        time_s=np.arange(1, n_steps + 1) * dt,
        voltage_mv=voltage,
        commanded_rad=commanded.copy(),
        goal_rad=goal.copy(),
        engagement=engagement.copy(),
        angle_rad=rec.joint_pos[1:, joint].copy(),
        velocity_rad_s=rec.joint_vel[1:, joint].copy(),
        windows=windows,
    )


@dataclass(frozen=True, eq=False)
class SnsJointResult:
    """Traces and metrics of a run.

    Attributes:
        metrics: The metrics (``metrics.json``).
        traces: The trace of each protocol.
        prepared: The run it came from (its config and seed).
    """

    metrics: SnsJointMetrics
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
    config = prepared.config
    dt = config.rates.control_dt
    traces = {protocol: simulate(prepared, protocol) for protocol in PROTOCOLS}
    protocols = ProtocolsMetrics(**{
        name: protocol_metrics(trace, dt, config.protocol, config.criteria)
        for name, trace in traces.items()
    })
    joint = JointMetrics.of_mechanics(
        prepared.spec.name, config.joint.leg, prepared.mechanics,
        joint_inertia(prepared.model, prepared.spec.units))
    metrics = SnsJointMetrics(
        experiment=EXPERIMENT_ID,
        seed=prepared.seed,
        **verdicts(protocols, config.criteria, config.protocol.sparse_interval_s),
        protocols=protocols,
        joint=joint,
        decoder=DecoderMetrics.of_decoder(prepared.decoder),
        control_dt_s=dt,
        physics_dt_s=config.rates.physics_dt,
        wall_seconds=time.perf_counter() - start,
    )
    return SnsJointResult(metrics=metrics, traces=traces, prepared=prepared)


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
    write_joint_response_plots(result.traces, result.metrics.protocols, folder)
    return write_metrics(folder, result.metrics)


run = run_of(evaluate, report)
