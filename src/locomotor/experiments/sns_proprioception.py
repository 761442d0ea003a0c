"""Experiment ``sns-proprioception-v1``: Drosophibot's four-population joint proprioception.

A check of the synthetic-nervous-system proprioceptive encoder of the Drosophibot paper
(SPEC A6, :mod:`locomotor.neural.encoders`, paper figures 6 and 12), on an analytic joint
motion and on the joints of the walking robot. A ramp-and-hold joint motion, for each
speed in turn: extend from the neutral angle by ``amplitude_rad`` and back, then flex by
the same amplitude and back, with holds between, goes through the four-population encoder
(extension angle past neutral, flexion angle past neutral, extension speed, flexion speed;
each rectified and scaled to ``[0, R]``). Every population must respond at every sample
where its own quantity is present (the joint past neutral on its side, or moving in its
direction) and stay at 0, within ``tolerance_mv``, at every other sample
(``selective``). Note that returning from extension is flexion *speed* at an
*extension* angle, so the protocol separates the four quantities. On this analytic
motion the absence of cross-talk is a design property (each population is a rectifier of
its own quantity), not a measurement. The measured part (``walking``) records
``walk_s`` seconds of the Drosophibot walker (``sns-walk-v1``'s, after ``walk_warmup_s``)
at its 10 ms control step and compares what the 18 joints' populations were fed during
each control interval, the encoding of the angle and velocity read at its start, with
the encoding of what the joint did over the interval, its mean angle and mean velocity
(from the angles at both ends). The readings are MuJoCo's joint state, with no modelled
sensor noise or latency: the differences are the sample-and-hold lag of the angle (half
a control step on average) and the instantaneous velocity against the interval's mean
(servo tracking and contact jolts). Per joint and population, ``own_share`` is the share
of the fed activity's variance explained by a linear fit on its own quantity over the
interval, ``crosstalk_share`` the further share explained when the other three
quantities are added to the fit; the run passes when every
``own_share >= min_walk_own_share`` and every ``crosstalk_share <=
max_walk_crosstalk_share``. A population whose fed activity never varies (its quantity
never occurs) explains all of nothing: own share 1, cross-talk 0, counted as silent. The
protocol and the measures are :mod:`locomotor.analysis.proprioception`'s.

Units: drosophibot scale, angles in rad, angular velocities in rad/s, times in s, neural
activities in mV (network range ``R``, default 20 mV).

Sampling: each ramp or hold lasts a whole number of steps, ``round(duration / dt_s)``;
the metrics report the durations and rates actually used.

Outputs: ``config.json``, ``metrics.json``, ``traces.npz`` (the time series) and the plot
``proprioception.png``. The analytic part draws nothing; the seed is the walk's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.proprioception import (
    POPULATION_NAMES,
    JointRamps,
    JointWalk,
    ProprioceptionMetrics,
    joint_protocol,
    present_quantities,
    proprioception_metrics,
    walking_metrics,
)
from locomotor.analysis.proprioception_plots import write_proprioception_plot
from locomotor.experiments.checks import check_samples, check_seed, check_tree, checked_config
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.encoders import ProprioceptionSettings, encode_proprioception
from locomotor.parameters import check_fields, param
from locomotor.sim.rates import Rates

EXPERIMENT_ID = "sns-proprioception-v1"


def _default_encoder() -> ProprioceptionSettings:
    return ProprioceptionSettings(neutral_angle_rad=0.25)


def _walk_rates() -> Rates:
    return Rates(physics_dt=1e-3, control_dt=1e-2, record_dt=1e-2)


@dataclass(frozen=True)
class WalkingCheck:
    """The measured part: the Drosophibot walker (``sns-walk-v1``'s defaults) walking.

    Attributes:
        walk_s: Seconds of walking measured (0 skips the walk).
        walk_warmup_s: Seconds walked before the measured ones.
        min_walk_own_share: Smallest share of each population's variance its own quantity
            must explain on the walk.
        max_walk_crosstalk_share: Largest further share the other quantities may explain.
        rates: The walk's physics step, control step and recording interval, s; the
            recording interval is the control step (each control interval is compared).
    """

    walk_s: float = param(15.0, unit="s", low=0.0)
    walk_warmup_s: float = param(5.0, unit="s", low=0.0)
    min_walk_own_share: float = param(0.99, low=0.0, high=1.0)
    max_walk_crosstalk_share: float = param(0.005, low=0.0, high=1.0)
    rates: Rates = field(default_factory=_walk_rates)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.rates.record_dt != self.rates.control_dt:
            raise ValueError(
                f"rates.record_dt = {self.rates.record_dt!r}: expected the control step, "
                f"rates.control_dt = {self.rates.control_dt!r} s (each control interval is "
                "compared)")


@dataclass(frozen=True)
class SnsProprioceptionConfig:
    """Config of ``sns-proprioception-v1`` (paper figures 6 and 12).

    Attributes:
        encoder: The proprioceptive encoder of the analytic motion's joint.
        motion: The ramp-and-hold joint motion about ``encoder.neutral_angle_rad``.
        tolerance_mv: Largest response allowed from a population whose quantity is absent,
            mV (below the smallest response expected when it is present).
        walk: The walk the selectivity is measured on.
    """

    encoder: ProprioceptionSettings = field(default_factory=_default_encoder)
    motion: JointRamps = field(default_factory=JointRamps)
    tolerance_mv: float = param(1e-9, unit="mV", low=0.0)
    walk: WalkingCheck = field(default_factory=WalkingCheck)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field, the subtrees' again (on construction and again by the run).

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_tree(self, {"encoder": ProprioceptionSettings, "motion": JointRamps,
                          "walk": WalkingCheck})
        motion, encoder = self.motion, self.encoder
        longest = max(motion.ramp_steps())
        smallest = min(
            encoder.angle_gain_mv_per_rad * motion.amplitude_rad / longest,
            encoder.speed_gain_mv_per_rad_s * motion.amplitude_rad / (longest * motion.dt_s),
            encoder.range_mv,
        )
        if self.tolerance_mv >= smallest:
            raise ConfigError(
                f"tolerance_mv = {self.tolerance_mv!r}: expected below the smallest response "
                f"of a present quantity, {smallest!r} mV"
            )
        check_samples(motion.n_samples(), motion.dt_s, "motion.dt_s")


def record_walk(check: WalkingCheck, seed: int) -> JointWalk:
    """Walk the Drosophibot walker and record its joints at every control step.

    Args:
        check: The walk, with ``walk_s > 0``.
        seed: The walk's generator seed.

    Returns:
        The joints as the sensors read them at each control step after the warm-up, and
        the walker's proprioceptive gains.

    Raises:
        ConfigError: If the walk goes unstable before it has recorded a single interval.
    """
    # Imported here: the body and the physics are needed only for this part of the run.
    from locomotor.experiments.sns_walk import SnsWalkConfig, prepare

    walk = SnsWalkConfig(duration=check.walk_warmup_s + check.walk_s,
                         warmup_s=check.walk_warmup_s, rates=check.rates)
    prepared = prepare(walk)
    result = prepared.loop.run(walk.duration, np.random.default_rng(seed))
    recording = result.recording
    keep = recording.time >= check.walk_warmup_s - 1e-9
    if int(keep.sum()) < 3:
        raise ConfigError(f"walk.walk_s = {check.walk_s!r}: the walk recorded too few samples "
                          f"({result.unstable})")
    gains = prepared.walker.interface.params
    return JointWalk(
        angle_rad=recording.joint_pos[keep],
        velocity_rad_s=recording.joint_vel[keep],
        dt_s=walk.rates.record_dt,
        unstable=None if result.unstable is None else str(result.unstable),
        encoder=ProprioceptionSettings(angle_gain_mv_per_rad=gains.angle_gain_mv_per_rad,
                                       speed_gain_mv_per_rad_s=gains.speed_gain_mv_per_rad_s,
                                       range_mv=gains.range_mv),
    )


@dataclass(frozen=True, eq=False)
class ProprioceptionResult:
    """What :func:`evaluate` produced.

    Attributes:
        metrics: The metrics (``metrics.json``).
        protocol: The joint motion (:func:`joint_protocol`).
        populations_mv: (K, 4) activities, indexed by :class:`Proprioceptor`.
        present: (K, 4) bool, where each population's quantity is present.
        walk: :func:`record_walk`'s recording, or None when ``walk.walk_s`` is 0.
        config: The config it ran.
        seed: The seed it ran with.
    """

    metrics: ProprioceptionMetrics
    protocol: dict[str, np.ndarray]
    populations_mv: np.ndarray
    present: np.ndarray
    walk: JointWalk | None
    config: SnsProprioceptionConfig
    seed: int


def evaluate(config: SnsProprioceptionConfig, seed: int = 0) -> ProprioceptionResult:
    """Encode the joint motion, walk, and measure each population's selectivity (no files).

    Args:
        config: The config (validated again here).
        seed: The walk's seed.

    Returns:
        The result.

    Raises:
        ConfigError: On a bad config or seed.
    """
    checked_config(config, SnsProprioceptionConfig)
    seed = check_seed(seed)
    params = config.encoder.for_joints(1)
    protocol = joint_protocol(config.motion, config.encoder.neutral_angle_rad)
    angle, velocity = protocol["angle_rad"], protocol["velocity_rad_s"]
    populations = encode_proprioception(params, angle[:, None], velocity[:, None])[:, 0, :]
    present = present_quantities(protocol["excursion_rad"], velocity)
    check = config.walk
    walk = record_walk(check, seed) if check.walk_s > 0 else None
    walking = None if walk is None else walking_metrics(
        walk, check.min_walk_own_share, check.max_walk_crosstalk_share, check.walk_s,
        check.walk_warmup_s)
    metrics = proprioception_metrics(protocol, populations, present, config.motion,
                                     config.encoder, config.tolerance_mv, walking,
                                     experiment=EXPERIMENT_ID, seed=seed)
    return ProprioceptionResult(metrics=metrics, protocol=protocol, populations_mv=populations,
                                present=present, walk=walk, config=config, seed=seed)


def report(result: ProprioceptionResult, out_dir: Path | str) -> dict[str, Any]:
    """Write a run's files into ``out_dir``: config.json, traces.npz, the plot, metrics.json.

    Returns:
        The metrics, as ``metrics.json`` holds them.
    """
    out_dir = start_run(out_dir, result.config, result.seed)
    walk = {} if result.walk is None else {"walk_angle_rad": result.walk.angle_rad,
                                           "walk_velocity_rad_s": result.walk.velocity_rad_s}
    np.savez_compressed(
        out_dir / "traces.npz",
        time_s=result.protocol["time_s"],
        angle_rad=result.protocol["angle_rad"],
        velocity_rad_s=result.protocol["velocity_rad_s"],
        populations_mv=result.populations_mv,
        present=result.present,
        population_names=np.array(list(POPULATION_NAMES.values())),
        **walk,
    )
    write_proprioception_plot(result.protocol, result.populations_mv, result.metrics, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
