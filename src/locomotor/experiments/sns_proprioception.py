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
quantities are added to the fit (:func:`walking_selectivity`); the run passes when every
``own_share >= min_walk_own_share`` and every ``crosstalk_share <=
max_walk_crosstalk_share``. A population whose fed activity never varies (its quantity
never occurs) explains all of nothing: own share 1, cross-talk 0, counted as silent.

Units: drosophibot scale, angles in rad, angular velocities in rad/s, times in s, neural
activities in mV (network range ``R``, default 20 mV), loads in arbitrary load units (the
strain gauge's reading; ``gain_mv`` maps them to mV).

Sampling: each ramp, plateau, hold or rest lasts a whole number of steps,
``round(duration / dt_s)``; the metrics report the durations and rates actually used.
Ramps are sampled at their end points, so a ramp of ``n`` steps reaches its target exactly
at its last sample, and the velocity of a joint ramp is the backward difference of its
angle.

Outputs: ``config.json``, ``metrics.json``, ``traces.npz`` (the time series) and the plot
``proprioception.png``. The run is deterministic: the seed is recorded but draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.experiments.checks import (
    at_least,
    check_samples,
    check_seed,
    checked_config,
    finite,
    positive,
    positive_tuple,
    whole_steps,
)
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.encoders import (
    DEFAULT_RANGE_MV,
    ProprioceptionParams,
    Proprioceptor,
    encode_proprioception,
)

EXPERIMENT_ID = "sns-proprioception-v1"

POPULATION_NAMES = {
    Proprioceptor.EXTENSION_ANGLE: "extension_angle",
    Proprioceptor.FLEXION_ANGLE: "flexion_angle",
    Proprioceptor.EXTENSION_SPEED: "extension_speed",
    Proprioceptor.FLEXION_SPEED: "flexion_speed",
}

# Paper figure 6 colours: extension angle blue, flexion angle red, extension speed purple,
# flexion speed orange.
POPULATION_COLOURS = {
    Proprioceptor.EXTENSION_ANGLE: "tab:blue",
    Proprioceptor.FLEXION_ANGLE: "tab:red",
    Proprioceptor.EXTENSION_SPEED: "tab:purple",
    Proprioceptor.FLEXION_SPEED: "tab:orange",
}



@dataclass(frozen=True)
class SnsProprioceptionConfig:
    """Config of ``sns-proprioception-v1`` (paper figures 6 and 12).

    Attributes:
        dt_s: Sampling step, s, > 0.
        neutral_angle_rad: Neutral (spring equilibrium) angle of the joint, rad.
        amplitude_rad: Excursion past neutral, each way, rad, > 0.
        speeds_rad_s: Ramp speeds, rad/s, run in this order; strictly increasing in the
            speeds actually sampled (every ramp at least one step).
        hold_s: Hold before each ramp (and at the end), s, at least one step.
        angle_gain_mv_per_rad: ``k_angle`` of the angle populations, mV/rad, > 0.
        speed_gain_mv_per_rad_s: ``k_speed`` of the speed populations, mV/(rad/s), > 0.
        range_mv: Network range ``R``, mV, > 0.
        tolerance_mv: Largest response allowed from a population whose quantity is absent,
            mV, >= 0 (and below the smallest response expected when it is present).
        walk_s: Seconds of Drosophibot walking measured, >= 0 (0 skips the walk).
        walk_warmup_s: Seconds walked before the measured ones, >= 0.
        min_walk_own_share: Smallest share of each population's variance its own quantity
            must explain on the walk, in [0, 1].
        max_walk_crosstalk_share: Largest further share the other quantities may explain,
            in [0, 1].
    """

    dt_s: float = 0.005
    neutral_angle_rad: float = 0.25
    amplitude_rad: float = 0.4
    speeds_rad_s: tuple[float, ...] = (0.4, 1.6)
    hold_s: float = 0.5
    angle_gain_mv_per_rad: float = 40.0
    speed_gain_mv_per_rad_s: float = 10.0
    range_mv: float = DEFAULT_RANGE_MV
    tolerance_mv: float = 1e-9
    walk_s: float = 15.0
    walk_warmup_s: float = 5.0
    min_walk_own_share: float = 0.99
    max_walk_crosstalk_share: float = 0.005

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field (called on construction and again by the run).

        Raises:
            ConfigError: Naming the first bad field, its value and what was expected.
        """
        dt = positive("dt_s", self.dt_s, "s")
        finite("neutral_angle_rad", self.neutral_angle_rad)
        amplitude = positive("amplitude_rad", self.amplitude_rad, "rad")
        speeds = positive_tuple("speeds_rad_s", self.speeds_rad_s, "rad/s")
        steps = [whole_steps(amplitude / speed, dt) for speed in speeds]
        if min(steps) < 1:
            raise ConfigError(
                f"speeds_rad_s = {self.speeds_rad_s!r}: expected every ramp of amplitude_rad = "
                f"{self.amplitude_rad!r} to last at least one step of dt_s = {self.dt_s!r} s"
            )
        if any(later >= earlier for earlier, later in zip(steps, steps[1:], strict=False)):
            raise ConfigError(
                f"speeds_rad_s = {self.speeds_rad_s!r}: expected strictly increasing speeds "
                f"(in whole ramp steps of dt_s), got ramps of {steps} steps"
            )
        hold = positive("hold_s", self.hold_s, "s")
        if whole_steps(hold, dt) < 1:
            raise ConfigError(
                f"hold_s = {self.hold_s!r}: expected at least one step of dt_s = {self.dt_s!r} s"
            )
        positive("angle_gain_mv_per_rad", self.angle_gain_mv_per_rad, "mV/rad")
        positive("speed_gain_mv_per_rad_s", self.speed_gain_mv_per_rad_s, "mV/(rad/s)")
        positive("range_mv", self.range_mv, "mV")
        tolerance = at_least("tolerance_mv", self.tolerance_mv, 0.0, "mV")
        smallest = min(
            self.angle_gain_mv_per_rad * amplitude / max(steps),
            self.speed_gain_mv_per_rad_s * amplitude / (max(steps) * dt),
            self.range_mv,
        )
        if tolerance >= smallest:
            raise ConfigError(
                f"tolerance_mv = {self.tolerance_mv!r}: expected below the smallest response "
                f"of a present quantity, {smallest!r} mV"
            )
        total = whole_steps(hold, dt) * (4 * len(steps) + 1) + 4 * sum(steps)
        check_samples(total, self.dt_s)
        at_least("walk_s", self.walk_s, 0.0, "s")
        at_least("walk_warmup_s", self.walk_warmup_s, 0.0, "s")
        for name in ("min_walk_own_share", "max_walk_crosstalk_share"):
            share = at_least(name, getattr(self, name), 0.0, "")
            if share > 1.0:
                raise ConfigError(f"{name} = {share!r}: expected a share in [0, 1]")

    def encoder_params(self) -> ProprioceptionParams:
        """The four-population encoder this config describes (one joint).

        Raises:
            ConfigError: On a value the encoder refuses.
        """
        try:
            return ProprioceptionParams(
                n_joints=1,
                neutral_angle_rad=self.neutral_angle_rad,
                angle_gain_mv_per_rad=self.angle_gain_mv_per_rad,
                speed_gain_mv_per_rad_s=self.speed_gain_mv_per_rad_s,
                range_mv=self.range_mv,
            )
        except ValueError as error:
            raise ConfigError(str(error)) from None


def joint_protocol(config: SnsProprioceptionConfig) -> dict[str, np.ndarray]:
    """The ramp-and-hold joint motion of ``sns-proprioception-v1``.

    Per speed: hold at neutral, extend by the amplitude, hold, return to neutral, hold, flex
    by the amplitude, hold, return; a final hold at neutral. A ramp of ``n`` steps moves as
    ``A j / n``, ``j = 1 .. n``, at the sampled speed ``A / (n dt)``.

    Args:
        config: A valid config.

    Returns:
        Dict of (K,) arrays: ``time_s``, ``excursion_rad`` (angle minus neutral, exact),
        ``angle_rad``, ``velocity_rad_s``, ``speed_index`` (which speed each sample belongs
        to).
    """
    dt, amplitude = config.dt_s, config.amplitude_rad
    hold = whole_steps(config.hold_s, dt)
    excursion, velocity, speed_index = [], [], []

    def add(values: np.ndarray, omega: float, index: int) -> None:
        excursion.append(values)
        velocity.append(np.full(values.size, omega))
        speed_index.append(np.full(values.size, index))

    for index, speed in enumerate(config.speeds_rad_s):
        n = whole_steps(amplitude / speed, dt)
        fraction = np.arange(1, n + 1) / n
        omega = amplitude / (n * dt)
        for sign in (1.0, -1.0):  # extension, then flexion
            add(np.zeros(hold), 0.0, index)
            add(sign * amplitude * fraction, sign * omega, index)
            add(np.full(hold, sign * amplitude), 0.0, index)
            add(sign * amplitude * (1.0 - fraction), -sign * omega, index)
    add(np.zeros(hold), 0.0, len(config.speeds_rad_s) - 1)
    excursion_rad = np.concatenate(excursion)
    return {
        "time_s": np.arange(1, excursion_rad.size + 1) * dt,
        "excursion_rad": excursion_rad,
        "angle_rad": config.neutral_angle_rad + excursion_rad,
        "velocity_rad_s": np.concatenate(velocity),
        "speed_index": np.concatenate(speed_index),
    }


def selectivity(
    populations_mv: np.ndarray, present: np.ndarray, tolerance_mv: float
) -> dict[str, dict[str, Any]]:
    """Whether each population responds exactly when its own quantity is present.

    Args:
        populations_mv: (K, 4) activities, indexed by :class:`Proprioceptor`.
        present: (K, 4) bool, True where that population's quantity is present.
        tolerance_mv: Largest response allowed where it is absent; a present quantity must
            give more.

    Returns:
        Per population name: ``peak_present_mv``, ``min_present_mv``, ``max_absent_mv``
        (None where there is no such sample), sample counts and ``selective`` (responds at
        every present sample above the tolerance, at most the tolerance everywhere else).
    """
    report: dict[str, dict[str, Any]] = {}
    for population, name in POPULATION_NAMES.items():
        trace, mask = populations_mv[:, population], present[:, population]
        on, off = trace[mask], trace[~mask]
        peak = float(on.max()) if on.size else None
        low = float(on.min()) if on.size else None
        crosstalk = float(np.abs(off).max()) if off.size else None
        report[name] = {
            "peak_present_mv": peak,
            "min_present_mv": low,
            "max_absent_mv": crosstalk,
            "present_samples": int(on.size),
            "absent_samples": int(off.size),
            "selective": bool(
                on.size > 0
                and low is not None
                and low > tolerance_mv
                and (crosstalk is None or crosstalk <= tolerance_mv)
            ),
        }
    return report


def _explained_share(target: np.ndarray, regressors: np.ndarray) -> float:
    """Share of ``target``'s variance explained by a least-squares fit on ``regressors``.

    The fit has a constant term besides the regressors' columns.
    """
    centred = target - target.mean()
    total = float(centred @ centred)
    if total == 0.0:
        return 1.0  # nothing varies: nothing is left unexplained
    design = np.column_stack([regressors, np.ones(target.size)])
    coefficients, *_ = np.linalg.lstsq(design, target, rcond=None)
    residual = target - design @ coefficients
    return max(0.0, 1.0 - float(residual @ residual) / total)


def walking_selectivity(fed_mv: np.ndarray, reference_mv: np.ndarray) -> dict[str, Any]:
    """How much of each population's activity its own quantity explains, and the others.

    Args:
        fed_mv: (K, n_joints, 4) activities the populations had, indexed by
            :class:`Proprioceptor`.
        reference_mv: Same shape: the encoder applied to the quantities they should encode.

    Returns:
        Per population name: ``own_share`` (variance share explained by a linear fit on its
        own reference quantity; min and mean over joints), ``crosstalk_share`` (the further
        share explained by adding the other three; max and mean), and ``silent_joints``
        (joints where it never varied); then ``min_own_share`` and ``max_crosstalk_share``
        over all of them.
    """
    if fed_mv.shape != reference_mv.shape or fed_mv.ndim != 3 or fed_mv.shape[2] != 4:
        raise ValueError(
            f"fed_mv: expected (K, n_joints, 4) like reference_mv {reference_mv.shape}, got "
            f"{fed_mv.shape}"
        )
    report: dict[str, Any] = {}
    own_all, crosstalk_all = [], []
    for population, name in POPULATION_NAMES.items():
        own, crosstalk, silent = [], [], 0
        for joint in range(fed_mv.shape[1]):
            target = fed_mv[:, joint, population]
            silent += int(np.ptp(target) == 0.0)
            alone = _explained_share(target, reference_mv[:, joint, population : population + 1])
            together = _explained_share(target, reference_mv[:, joint, :])
            own.append(alone)
            crosstalk.append(max(0.0, together - alone))
        report[name] = {
            "own_share_min": float(min(own)),
            "own_share_mean": float(np.mean(own)),
            "crosstalk_share_max": float(max(crosstalk)),
            "crosstalk_share_mean": float(np.mean(crosstalk)),
            "silent_joints": silent,
        }
        own_all += own
        crosstalk_all += crosstalk
    report["min_own_share"] = float(min(own_all))
    report["max_crosstalk_share"] = float(max(crosstalk_all))
    return report


def record_walk(config: SnsProprioceptionConfig, seed: int) -> dict[str, Any]:
    """Walk the Drosophibot walker and record its joints at every control step.

    Args:
        config: A valid config with ``walk_s > 0``.
        seed: The walk's generator seed.

    Returns:
        ``angle_rad`` and ``velocity_rad_s`` (K, 18) as the sensors read them at each control
        step after the warm-up, ``dt_s`` the control step, ``unstable`` (None or a message),
        and the interface's proprioceptive gains.

    Raises:
        ConfigError: If the walk goes unstable before it has recorded a single interval.
    """
    # Imported here: the body and the physics are needed only for this part of the run.
    from locomotor.experiments.sns_walk import SnsWalkConfig, prepare
    from locomotor.sim.rates import Rates

    duration = config.walk_warmup_s + config.walk_s
    walk = SnsWalkConfig(duration=duration, warmup_s=config.walk_warmup_s,
                         rates=Rates(physics_dt=1e-3, control_dt=1e-2, record_dt=1e-2))
    prepared = prepare(walk)
    result = prepared.loop.run(walk.duration, np.random.default_rng(seed))
    recording = result.recording
    keep = recording.time >= config.walk_warmup_s - 1e-9
    if int(keep.sum()) < 3:
        raise ConfigError(f"walk_s = {config.walk_s!r}: the walk recorded too few samples "
                          f"({result.unstable})")
    gains = prepared.walker.interface.params
    return {
        "angle_rad": recording.joint_pos[keep],
        "velocity_rad_s": recording.joint_vel[keep],
        "dt_s": walk.rates.record_dt,
        "unstable": None if result.unstable is None else str(result.unstable),
        "angle_gain_mv_per_rad": gains.angle_gain_mv_per_rad,
        "speed_gain_mv_per_rad_s": gains.speed_gain_mv_per_rad_s,
        "range_mv": gains.range_mv,
    }


def walking_metrics(config: SnsProprioceptionConfig, walk: dict[str, Any]) -> dict[str, Any]:
    """:func:`walking_selectivity` of a recorded walk (see the module docstring)."""
    angle, velocity, dt = walk["angle_rad"], walk["velocity_rad_s"], walk["dt_s"]
    params = ProprioceptionParams(
        n_joints=angle.shape[1], angle_gain_mv_per_rad=walk["angle_gain_mv_per_rad"],
        speed_gain_mv_per_rad_s=walk["speed_gain_mv_per_rad_s"], range_mv=walk["range_mv"],
    )
    # Fed during each interval: the reading at its start; what the joint did: its mean.
    fed = encode_proprioception(params, angle[:-1], velocity[:-1])
    reference = encode_proprioception(
        params, 0.5 * (angle[:-1] + angle[1:]), (angle[1:] - angle[:-1]) / dt
    )
    report = walking_selectivity(fed, reference)
    lag = np.abs(0.5 * (angle[1:] - angle[:-1]))
    noise = np.abs(velocity[:-1] - (angle[1:] - angle[:-1]) / dt)
    return {
        "selective": bool(
            walk["unstable"] is None
            and report["min_own_share"] >= config.min_walk_own_share
            and report["max_crosstalk_share"] <= config.max_walk_crosstalk_share
        ),
        **report,
        "min_walk_own_share": config.min_walk_own_share,
        "max_walk_crosstalk_share": config.max_walk_crosstalk_share,
        "angle_lag_rms_rad": float(np.sqrt(np.mean(lag**2))),
        "velocity_vs_interval_mean_rms_rad_s": float(np.sqrt(np.mean(noise**2))),
        "velocity_rms_rad_s": float(np.sqrt(np.mean(velocity**2))),
        "n_intervals": int(fed.shape[0]),
        "control_dt_s": dt,
        "walk_s": config.walk_s,
        "walk_warmup_s": config.walk_warmup_s,
        "unstable": walk["unstable"],
    }


@dataclass(frozen=True, eq=False)
class ProprioceptionResult:
    """What :func:`evaluate` produced.

    Attributes:
        metrics: JSON-ready metrics (``metrics.json``).
        protocol: The joint motion (:func:`joint_protocol`).
        populations_mv: (K, 4) activities, indexed by :class:`Proprioceptor`.
        present: (K, 4) bool, where each population's quantity is present.
        walk: :func:`record_walk`'s recording, or None when ``walk_s`` is 0.
        config: The config it ran.
        seed: The seed it ran with (recorded; it draws nothing).
    """

    metrics: dict[str, Any]
    protocol: dict[str, np.ndarray]
    populations_mv: np.ndarray
    present: np.ndarray
    walk: dict[str, Any] | None
    config: SnsProprioceptionConfig
    seed: int


def evaluate(config: SnsProprioceptionConfig, seed: int = 0) -> ProprioceptionResult:
    """Encode the joint motion and check each population's selectivity (writes nothing).

    Args:
        config: The config (validated again here).
        seed: Recorded only.

    Returns:
        The result.

    Raises:
        ConfigError: On a bad config or seed.
    """
    checked_config(config, SnsProprioceptionConfig)
    seed = check_seed(seed)
    params = config.encoder_params()
    protocol = joint_protocol(config)
    angle, velocity = protocol["angle_rad"], protocol["velocity_rad_s"]
    populations = encode_proprioception(params, angle[:, None], velocity[:, None])[:, 0, :]

    excursion = protocol["excursion_rad"]
    present = np.empty(populations.shape, dtype=bool)
    present[:, Proprioceptor.EXTENSION_ANGLE] = excursion > 0.0
    present[:, Proprioceptor.FLEXION_ANGLE] = excursion < 0.0
    present[:, Proprioceptor.EXTENSION_SPEED] = velocity > 0.0
    present[:, Proprioceptor.FLEXION_SPEED] = velocity < 0.0
    report = selectivity(populations, present, config.tolerance_mv)
    selective = all(entry["selective"] for entry in report.values())

    range_mv, k_angle = config.range_mv, config.angle_gain_mv_per_rad
    k_speed = config.speed_gain_mv_per_rad_s
    per_speed = []
    for index, _ in enumerate(config.speeds_rad_s):
        rows = protocol["speed_index"] == index
        speed = float(np.abs(velocity[rows]).max())
        per_speed.append(
            {
                "speed_rad_s": speed,
                "ramp_duration_s": config.amplitude_rad / speed,
                "peak_mv": {
                    name: float(populations[rows, population].max())
                    for population, name in POPULATION_NAMES.items()
                },
                "expected_angle_peak_mv": min(k_angle * config.amplitude_rad, range_mv),
                "expected_speed_peak_mv": min(k_speed * speed, range_mv),
            }
        )
    speed_names = ("extension_speed", "flexion_speed")
    speed_increasing = all(
        later["peak_mv"][name] > earlier["peak_mv"][name]
        for name in speed_names
        for earlier, later in zip(per_speed, per_speed[1:], strict=False)
    )
    expected_error = max(
        max(
            abs(entry["peak_mv"][name] - entry["expected_angle_peak_mv"])
            for name in ("extension_angle", "flexion_angle")
        )
        for entry in per_speed
    )
    expected_error = max(
        expected_error,
        max(
            abs(entry["peak_mv"][name] - entry["expected_speed_peak_mv"])
            for name in speed_names
            for entry in per_speed
        ),
    )
    consistency = float(np.abs(np.diff(angle) / config.dt_s - velocity[1:]).max())
    crosstalk = [entry["max_absent_mv"] for entry in report.values()]
    walk = record_walk(config, seed) if config.walk_s > 0 else None
    walking = walking_metrics(config, walk) if walk is not None else None
    metrics: dict[str, Any] = {
        "experiment": EXPERIMENT_ID,
        "seed": seed,
        "passed": bool(selective and (walking is None or walking["selective"])),
        "selective": bool(selective),
        "walking": walking,
        "max_crosstalk_mv": max(c for c in crosstalk if c is not None),
        "tolerance_mv": config.tolerance_mv,
        "speed_peaks_increase_with_speed": bool(speed_increasing),
        "peak_vs_expected_max_error_mv": float(expected_error),
        "velocity_vs_angle_difference_max_rad_s": consistency,
        "populations": report,
        "per_speed": per_speed,
        "parameters": {
            "dt_s": config.dt_s,
            "neutral_angle_rad": config.neutral_angle_rad,
            "amplitude_rad": config.amplitude_rad,
            "hold_s": whole_steps(config.hold_s, config.dt_s) * config.dt_s,
            "angle_gain_mv_per_rad": k_angle,
            "speed_gain_mv_per_rad_s": k_speed,
            "range_mv": range_mv,
            "angle_saturation_rad": range_mv / k_angle,
            "speed_saturation_rad_s": range_mv / k_speed,
        },
        "n_samples": int(angle.size),
        "duration_s": float(protocol["time_s"][-1]),
    }
    return ProprioceptionResult(
        metrics=metrics, protocol=protocol, populations_mv=populations, present=present,
        walk=walk, config=config, seed=seed,
    )


def write_proprioception_plot(
    result: ProprioceptionResult, config: SnsProprioceptionConfig, out_dir: Path
) -> list[str]:
    """Joint angle, velocity and the four population traces.

    Args:
        result: From :func:`evaluate`.
        config: Its config (for the neutral angle).
        out_dir: Folder to write the PNG to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    time_s, protocol = result.protocol["time_s"], result.protocol
    figure = Figure(figsize=(11, 8), layout="constrained")
    axes = figure.subplots(4, 1, sharex=True)
    axes[0].plot(time_s, protocol["angle_rad"], color="black")
    axes[0].axhline(config.neutral_angle_rad, color="0.6", linestyle="--", linewidth=0.8,
                    label="neutral")
    axes[0].set_ylabel("joint angle (rad)")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].plot(time_s, protocol["velocity_rad_s"], color="black")
    axes[1].axhline(0.0, color="0.6", linestyle="--", linewidth=0.8)
    axes[1].set_ylabel("velocity (rad/s)")
    for ax, group in ((axes[2], (Proprioceptor.EXTENSION_ANGLE, Proprioceptor.FLEXION_ANGLE)),
                      (axes[3], (Proprioceptor.EXTENSION_SPEED, Proprioceptor.FLEXION_SPEED))):
        for population in group:
            ax.plot(time_s, result.populations_mv[:, population],
                    color=POPULATION_COLOURS[population],
                    label=POPULATION_NAMES[population].replace("_", " "))
        ax.set_ylim(-0.05 * config.range_mv, 1.05 * config.range_mv)
        ax.set_ylabel("activity (mV)")
        ax.legend(fontsize=8, loc="upper right")
    axes[3].set_xlabel("time (s)")
    verdict = "selective" if result.metrics["selective"] else "NOT selective"
    axes[0].set_title(f"four proprioceptive populations ({verdict}; max cross-talk "
                      f"{result.metrics['max_crosstalk_mv']:.3g} mV)")
    figure.savefig(out_dir / "proprioception.png", dpi=120)
    return ["proprioception.png"]


def report(result: ProprioceptionResult, out_dir: Path | str) -> dict[str, Any]:
    """Write a run's files into ``out_dir``: config.json, traces.npz, the plots, metrics.json.

    Returns:
        The metrics.
    """
    out_dir = start_run(out_dir, result.config, result.seed)
    np.savez_compressed(
        out_dir / "traces.npz",
        time_s=result.protocol["time_s"],
        angle_rad=result.protocol["angle_rad"],
        velocity_rad_s=result.protocol["velocity_rad_s"],
        populations_mv=result.populations_mv,
        present=result.present,
        population_names=np.array(list(POPULATION_NAMES.values())),
        **(
            {}
            if result.walk is None
            else {
                "walk_angle_rad": result.walk["angle_rad"],
                "walk_velocity_rad_s": result.walk["velocity_rad_s"],
            }
        ),
    )
    write_proprioception_plot(result, result.config, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
