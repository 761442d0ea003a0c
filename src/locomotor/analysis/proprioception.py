"""The joint motion of the proprioception check (paper figs. 6 and 12) and what is measured.

A ramp-and-hold joint motion (:class:`JointRamps`, :func:`joint_protocol`), for each speed
in turn: extend from the neutral angle by ``amplitude_rad`` and back, then flex by the same
amplitude and back, with holds between. Returning from extension is flexion *speed* at an
*extension* angle, so the protocol separates the four quantities the proprioceptive
populations encode (extension angle, flexion angle, extension speed, flexion speed).
:func:`selectivity` checks that each population responds exactly where its own quantity is
present; :func:`walking_selectivity` measures, on recorded joints, how much of each
population's activity its own quantity explains and how much the other three add.
:class:`ProprioceptionMetrics` is what ``sns-proprioception-v1`` reports.

Sampling: each ramp or hold lasts a whole number of steps, ``round(duration / dt_s)``; a
ramp of ``n`` steps is sampled at its end points, so it reaches its target exactly at its
last sample, and its velocity is the backward difference of its angle.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from locomotor.analysis.sampling import whole_steps
from locomotor.metrics import Metrics, metric
from locomotor.neural.encoders import (
    ProprioceptionSettings,
    Proprioceptor,
    encode_proprioception,
)
from locomotor.parameters import check_fields, param

POPULATION_NAMES = {
    Proprioceptor.EXTENSION_ANGLE: "extension_angle",
    Proprioceptor.FLEXION_ANGLE: "flexion_angle",
    Proprioceptor.EXTENSION_SPEED: "extension_speed",
    Proprioceptor.FLEXION_SPEED: "flexion_speed",
}
"""Name of each population in the metrics, by its index on the encoder's last axis."""

ANGLE_POPULATIONS = ("extension_angle", "flexion_angle")
SPEED_POPULATIONS = ("extension_speed", "flexion_speed")


# --------------------------------------------------------------------------------------------
# The joint motion
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointRamps:
    """The ramp-and-hold joint motion.

    Attributes:
        dt_s: Sampling step, s.
        amplitude_rad: Excursion past neutral, each way, rad.
        speeds_rad_s: Ramp speeds, rad/s, run in this order; strictly increasing in the
            speeds actually sampled (every ramp at least one step).
        hold_s: Hold before each ramp (and at the end), s, at least one step.
    """

    dt_s: float = param(0.005, unit="s", low=0.0, low_open=True)
    amplitude_rad: float = param(0.4, unit="rad", low=0.0, low_open=True)
    speeds_rad_s: tuple[float, ...] = param((0.4, 1.6), unit="rad/s", low=0.0, low_open=True)
    hold_s: float = param(0.5, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.speeds_rad_s, tuple) or not self.speeds_rad_s:
            raise ValueError(f"speeds_rad_s = {self.speeds_rad_s!r}: expected one or more "
                             "numbers > 0 (rad/s)")
        steps = self.ramp_steps()
        if min(steps) < 1:
            raise ValueError(
                f"speeds_rad_s = {self.speeds_rad_s!r}: expected every ramp of amplitude_rad "
                f"= {self.amplitude_rad!r} to last at least one step of dt_s = {self.dt_s!r} s"
            )
        if any(later >= earlier for earlier, later in zip(steps, steps[1:], strict=False)):
            raise ValueError(
                f"speeds_rad_s = {self.speeds_rad_s!r}: expected strictly increasing speeds "
                f"(in whole ramp steps of dt_s), got ramps of {steps} steps"
            )
        if self.hold_steps() < 1:
            raise ValueError(f"hold_s = {self.hold_s!r}: expected at least one step of dt_s "
                             f"= {self.dt_s!r} s")

    def ramp_steps(self) -> list[int]:
        """Steps of the ramp at each speed, in run order."""
        return [whole_steps(self.amplitude_rad / speed, self.dt_s) for speed in self.speeds_rad_s]

    def hold_steps(self) -> int:
        """Steps of each hold."""
        return whole_steps(self.hold_s, self.dt_s)

    def n_samples(self) -> int:
        """Samples of the whole motion."""
        steps = self.ramp_steps()
        return self.hold_steps() * (4 * len(steps) + 1) + 4 * sum(steps)


def joint_protocol(ramps: JointRamps, neutral_angle_rad: float) -> dict[str, np.ndarray]:
    """The ramp-and-hold joint motion about ``neutral_angle_rad``.

    Per speed: hold at neutral, extend by the amplitude, hold, return to neutral, hold, flex
    by the amplitude, hold, return; a final hold at neutral. A ramp of ``n`` steps moves as
    ``A j / n``, ``j = 1 .. n``, at the sampled speed ``A / (n dt)``.

    Returns:
        Dict of (K,) arrays: ``time_s``, ``excursion_rad`` (angle minus neutral, exact),
        ``angle_rad``, ``velocity_rad_s``, ``speed_index`` (which speed each sample belongs
        to).
    """
    dt, amplitude, hold = ramps.dt_s, ramps.amplitude_rad, ramps.hold_steps()
    excursion, velocity, speed_index = [], [], []

    def add(values: np.ndarray, omega: float, index: int) -> None:
        excursion.append(values)
        velocity.append(np.full(values.size, omega))
        speed_index.append(np.full(values.size, index))

    for index, n in enumerate(ramps.ramp_steps()):
        fraction = np.arange(1, n + 1) / n
        omega = amplitude / (n * dt)
        for sign in (1.0, -1.0):  # extension, then flexion
            add(np.zeros(hold), 0.0, index)
            add(sign * amplitude * fraction, sign * omega, index)
            add(np.full(hold, sign * amplitude), 0.0, index)
            add(sign * amplitude * (1.0 - fraction), -sign * omega, index)
    add(np.zeros(hold), 0.0, len(ramps.speeds_rad_s) - 1)
    excursion_rad = np.concatenate(excursion)
    return {
        "time_s": np.arange(1, excursion_rad.size + 1) * dt,
        "excursion_rad": excursion_rad,
        "angle_rad": neutral_angle_rad + excursion_rad,
        "velocity_rad_s": np.concatenate(velocity),
        "speed_index": np.concatenate(speed_index),
    }


def present_quantities(excursion_rad: np.ndarray, velocity_rad_s: np.ndarray) -> np.ndarray:
    """(K, 4) bool, indexed by :class:`Proprioceptor`: where each quantity is present.

    The joint past neutral on the extension or the flexion side, or moving in the extension
    (positive) or the flexion direction.
    """
    present = np.empty((excursion_rad.size, 4), dtype=bool)
    present[:, Proprioceptor.EXTENSION_ANGLE] = excursion_rad > 0.0
    present[:, Proprioceptor.FLEXION_ANGLE] = excursion_rad < 0.0
    present[:, Proprioceptor.EXTENSION_SPEED] = velocity_rad_s > 0.0
    present[:, Proprioceptor.FLEXION_SPEED] = velocity_rad_s < 0.0
    return present


# --------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class PopulationSelectivity(Metrics):
    """One population on the analytic motion.

    Attributes:
        peak_present_mv: Largest activity where its quantity is present (None: never).
        min_present_mv: Smallest activity where its quantity is present (None: never).
        max_absent_mv: Largest ``|activity|`` where it is absent (None: never absent).
        present_samples: Samples where its quantity is present.
        absent_samples: Samples where it is absent.
        selective: Above the tolerance at every present sample, within it at every other.
    """

    peak_present_mv: float | None = metric(unit="mV")
    min_present_mv: float | None = metric(unit="mV", better="higher")
    max_absent_mv: float | None = metric(unit="mV", better="lower")
    present_samples: int = metric()
    absent_samples: int = metric()
    selective: bool = metric()


@dataclass(frozen=True, kw_only=True)
class SpeedPeaks(Metrics):
    """One ramp speed's part of the motion (an item of ``per_speed``).

    Attributes:
        speed_rad_s: The speed actually sampled.
        ramp_duration_s: ``amplitude_rad / speed_rad_s``.
        peak_mv: Peak activity of each population, by population name.
        expected_angle_peak_mv: ``min(k_angle amplitude, R)``.
        expected_speed_peak_mv: ``min(k_speed speed, R)``.
    """

    speed_rad_s: float = metric(unit="rad/s")
    ramp_duration_s: float = metric(unit="s")
    peak_mv: dict[str, float] = metric(unit="mV")
    expected_angle_peak_mv: float = metric(unit="mV")
    expected_speed_peak_mv: float = metric(unit="mV")


@dataclass(frozen=True, kw_only=True)
class ProprioceptionRunParameters(Metrics):
    """The parameters the analytic motion used, the hold as whole steps make it.

    Attributes:
        dt_s: Sampling step.
        neutral_angle_rad: Neutral angle.
        amplitude_rad: Excursion past neutral.
        hold_s: Hold duration sampled.
        angle_gain_mv_per_rad: ``k_angle``.
        speed_gain_mv_per_rad_s: ``k_speed``.
        range_mv: Network range ``R``.
        angle_saturation_rad: Excursion at which the angle populations saturate, ``R /
            k_angle``.
        speed_saturation_rad_s: Speed at which the speed populations saturate, ``R /
            k_speed``.
    """

    dt_s: float = metric(unit="s")
    neutral_angle_rad: float = metric(unit="rad")
    amplitude_rad: float = metric(unit="rad")
    hold_s: float = metric(unit="s")
    angle_gain_mv_per_rad: float = metric(unit="mV/rad")
    speed_gain_mv_per_rad_s: float = metric(unit="mV s/rad")
    range_mv: float = metric(unit="mV")
    angle_saturation_rad: float = metric(unit="rad")
    speed_saturation_rad_s: float = metric(unit="rad/s")


@dataclass(frozen=True, kw_only=True)
class WalkingShares(Metrics):
    """One population over the joints of a walk.

    Attributes:
        own_share_min: Smallest share, over the joints, of its fed activity's variance that
            a linear fit on its own quantity explains.
        own_share_mean: Mean of that share over the joints.
        crosstalk_share_max: Largest further share, over the joints, that adding the other
            three quantities to the fit explains.
        crosstalk_share_mean: Mean of that further share.
        silent_joints: Joints where its fed activity never varied.
    """

    own_share_min: float = metric(better="higher")
    own_share_mean: float = metric(better="higher")
    crosstalk_share_max: float = metric(better="lower")
    crosstalk_share_mean: float = metric(better="lower")
    silent_joints: int = metric()


@dataclass(frozen=True, kw_only=True)
class WalkingSelectivity(Metrics):
    """:func:`walking_selectivity`: each population's shares and the extremes over all.

    Attributes:
        extension_angle: The extension-angle population.
        flexion_angle: The flexion-angle population.
        extension_speed: The extension-speed population.
        flexion_speed: The flexion-speed population.
        min_own_share: Smallest own share over every joint and population.
        max_crosstalk_share: Largest cross-talk share over every joint and population.
    """

    extension_angle: WalkingShares = metric()
    flexion_angle: WalkingShares = metric()
    extension_speed: WalkingShares = metric()
    flexion_speed: WalkingShares = metric()
    min_own_share: float = metric(better="higher")
    max_crosstalk_share: float = metric(better="lower")


@dataclass(frozen=True, kw_only=True)
class WalkingMetrics(WalkingSelectivity):
    """The selectivity measured on a walk, its verdict and what the sensors read.

    Attributes:
        selective: The walk ran to its end, every own share >= ``min_walk_own_share`` and
            every cross-talk share <= ``max_walk_crosstalk_share``.
        min_walk_own_share: The config's limit.
        max_walk_crosstalk_share: The config's limit.
        angle_lag_rms_rad: RMS of half the angle change over an interval (the sample-and-hold
            lag of the angle fed against the interval's mean).
        velocity_vs_interval_mean_rms_rad_s: RMS difference of the velocity read at an
            interval's start and the interval's mean velocity.
        velocity_rms_rad_s: RMS joint velocity (the motion is real).
        n_intervals: Control intervals compared (every joint).
        control_dt_s: The control step, one interval.
        walk_s: Seconds of walking measured.
        walk_warmup_s: Seconds walked before.
        unstable: Where and when the walk went unstable, or None.
    """

    selective: bool = metric()
    min_walk_own_share: float = metric()
    max_walk_crosstalk_share: float = metric()
    angle_lag_rms_rad: float = metric(unit="rad")
    velocity_vs_interval_mean_rms_rad_s: float = metric(unit="rad/s")
    velocity_rms_rad_s: float = metric(unit="rad/s")
    n_intervals: int = metric()
    control_dt_s: float = metric(unit="s")
    walk_s: float = metric(unit="s")
    walk_warmup_s: float = metric(unit="s")
    unstable: str | None = metric(None)


@dataclass(frozen=True, kw_only=True)
class ProprioceptionMetrics(Metrics):
    """What ``sns-proprioception-v1`` measures (``metrics.json``).

    Attributes:
        experiment: The experiment's id.
        seed: The seed (the walk's generator; the analytic part draws nothing).
        passed: Selective on the analytic motion and, where walked, on the walk.
        selective: Every population selective on the analytic motion.
        walking: The selectivity measured on the walk; None when ``walk_s`` is 0.
        max_crosstalk_mv: Largest ``|activity|`` of a population whose quantity is absent.
        tolerance_mv: The config's tolerance.
        speed_peaks_increase_with_speed: Each speed population's peak above the one of
            the slower speed before.
        peak_vs_expected_max_error_mv: Largest difference of a peak from ``min(k x, R)``.
        velocity_vs_angle_difference_max_rad_s: Largest difference of the velocity from
            the backward difference of the angle (the motion's own consistency).
        populations: Each population's selectivity on the analytic motion, by population
            name.
        per_speed: Each ramp speed's peaks, in run order.
        parameters: The parameters used.
        n_samples: Samples of the analytic motion.
        duration_s: Time of its last sample.
    """

    experiment: str = metric()
    seed: int = metric()
    passed: bool = metric()
    selective: bool = metric()
    walking: WalkingMetrics | None = metric(None)
    max_crosstalk_mv: float = metric(unit="mV", better="lower")
    tolerance_mv: float = metric(unit="mV")
    speed_peaks_increase_with_speed: bool = metric()
    peak_vs_expected_max_error_mv: float = metric(unit="mV", better="lower")
    velocity_vs_angle_difference_max_rad_s: float = metric(unit="rad/s")
    populations: dict[str, PopulationSelectivity] = metric()
    per_speed: list[SpeedPeaks] = metric()
    parameters: ProprioceptionRunParameters = metric()
    n_samples: int = metric()
    duration_s: float = metric(unit="s")


# --------------------------------------------------------------------------------------------
# Measures
# --------------------------------------------------------------------------------------------


def selectivity(
    populations_mv: np.ndarray, present: np.ndarray, tolerance_mv: float
) -> dict[str, PopulationSelectivity]:
    """Whether each population responds exactly when its own quantity is present.

    Args:
        populations_mv: (K, 4) activities, indexed by :class:`Proprioceptor`.
        present: (K, 4) bool, True where that population's quantity is present.
        tolerance_mv: Largest response allowed where it is absent; a present quantity must
            give more.

    Returns:
        Per population name, in :class:`Proprioceptor` order.
    """
    report: dict[str, PopulationSelectivity] = {}
    for population, name in POPULATION_NAMES.items():
        trace, mask = populations_mv[:, population], present[:, population]
        on, off = trace[mask], trace[~mask]
        low = float(on.min()) if on.size else None
        crosstalk = float(np.abs(off).max()) if off.size else None
        report[name] = PopulationSelectivity(
            peak_present_mv=float(on.max()) if on.size else None,
            min_present_mv=low,
            max_absent_mv=crosstalk,
            present_samples=int(on.size),
            absent_samples=int(off.size),
            selective=bool(on.size > 0 and low is not None and low > tolerance_mv
                           and (crosstalk is None or crosstalk <= tolerance_mv)),
        )
    return report


def explained_share(target: np.ndarray, regressors: np.ndarray) -> float:
    """Share of ``target``'s variance explained by a least-squares fit on ``regressors``.

    The fit has a constant term besides the regressors' columns; a target that never varies
    has nothing left unexplained (share 1).
    """
    centred = target - target.mean()
    total = float(centred @ centred)
    if total == 0.0:
        return 1.0
    design = np.column_stack([regressors, np.ones(target.size)])
    coefficients, *_ = np.linalg.lstsq(design, target, rcond=None)
    residual = target - design @ coefficients
    return max(0.0, 1.0 - float(residual @ residual) / total)


def walking_selectivity(fed_mv: np.ndarray, reference_mv: np.ndarray) -> WalkingSelectivity:
    """How much of each population's activity its own quantity explains, and the others.

    Args:
        fed_mv: (K, n_joints, 4) activities the populations had, indexed by
            :class:`Proprioceptor`.
        reference_mv: Same shape: the encoder applied to the quantities they should encode.

    Raises:
        ValueError: On shapes that differ or are not (K, n_joints, 4).
    """
    if fed_mv.shape != reference_mv.shape or fed_mv.ndim != 3 or fed_mv.shape[2] != 4:
        raise ValueError(
            f"fed_mv: expected (K, n_joints, 4) like reference_mv {reference_mv.shape}, got "
            f"{fed_mv.shape}"
        )
    report: dict[str, WalkingShares] = {}
    own_all, crosstalk_all = [], []
    for population, name in POPULATION_NAMES.items():
        own, crosstalk, silent = [], [], 0
        for joint in range(fed_mv.shape[1]):
            target = fed_mv[:, joint, population]
            silent += int(np.ptp(target) == 0.0)
            alone = explained_share(target, reference_mv[:, joint, population: population + 1])
            together = explained_share(target, reference_mv[:, joint, :])
            own.append(alone)
            crosstalk.append(max(0.0, together - alone))
        report[name] = WalkingShares(
            own_share_min=float(min(own)), own_share_mean=float(np.mean(own)),
            crosstalk_share_max=float(max(crosstalk)),
            crosstalk_share_mean=float(np.mean(crosstalk)), silent_joints=silent,
        )
        own_all += own
        crosstalk_all += crosstalk
    return WalkingSelectivity(**report, min_own_share=float(min(own_all)),
                              max_crosstalk_share=float(max(crosstalk_all)))


@dataclass(frozen=True, eq=False)
class JointWalk:
    """The joints of a walk, as the sensors read them at every control step.

    Attributes:
        angle_rad: (K, n_joints) joint angles.
        velocity_rad_s: (K, n_joints) joint angular velocities.
        dt_s: The control step, s.
        unstable: Where and when the walk went unstable, or None.
        encoder: The walker's proprioceptive encoder settings.
    """

    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    dt_s: float
    unstable: str | None
    encoder: ProprioceptionSettings


def walking_metrics(walk: JointWalk, min_own_share: float, max_crosstalk_share: float,
                    walk_s: float, walk_warmup_s: float) -> WalkingMetrics:
    """:func:`walking_selectivity` of a walk and its verdict.

    What the populations were fed during each control interval is the encoding of the
    angle and velocity read at its start; what the joint did is its mean angle and mean
    velocity over the interval (from the angles at both ends).

    Args:
        walk: The recorded joints.
        min_own_share: Smallest own share that passes.
        max_crosstalk_share: Largest cross-talk share that passes.
        walk_s: Seconds measured, recorded.
        walk_warmup_s: Seconds walked before, recorded.
    """
    angle, velocity, dt = walk.angle_rad, walk.velocity_rad_s, walk.dt_s
    params = walk.encoder.for_joints(angle.shape[1])
    fed = encode_proprioception(params, angle[:-1], velocity[:-1])
    reference = encode_proprioception(
        params, 0.5 * (angle[:-1] + angle[1:]), (angle[1:] - angle[:-1]) / dt
    )
    shares = walking_selectivity(fed, reference)
    lag = np.abs(0.5 * (angle[1:] - angle[:-1]))
    noise = np.abs(velocity[:-1] - (angle[1:] - angle[:-1]) / dt)
    return WalkingMetrics(
        **{f.name: getattr(shares, f.name) for f in fields(shares)},
        selective=bool(walk.unstable is None and shares.min_own_share >= min_own_share
                       and shares.max_crosstalk_share <= max_crosstalk_share),
        min_walk_own_share=min_own_share,
        max_walk_crosstalk_share=max_crosstalk_share,
        angle_lag_rms_rad=float(np.sqrt(np.mean(lag**2))),
        velocity_vs_interval_mean_rms_rad_s=float(np.sqrt(np.mean(noise**2))),
        velocity_rms_rad_s=float(np.sqrt(np.mean(velocity**2))),
        n_intervals=int(fed.shape[0]),
        control_dt_s=dt,
        walk_s=walk_s,
        walk_warmup_s=walk_warmup_s,
        unstable=walk.unstable,
    )


def speed_peaks(
    protocol: dict[str, np.ndarray], populations_mv: np.ndarray, ramps: JointRamps,
    encoder: ProprioceptionSettings,
) -> list[SpeedPeaks]:
    """Each speed's peak activities against ``min(k x, R)``, in run order."""
    velocity, k_angle = protocol["velocity_rad_s"], encoder.angle_gain_mv_per_rad
    out = []
    for index, _ in enumerate(ramps.speeds_rad_s):
        rows = protocol["speed_index"] == index
        speed = float(np.abs(velocity[rows]).max())
        peaks = {name: float(populations_mv[rows, population].max())
                 for population, name in POPULATION_NAMES.items()}
        out.append(SpeedPeaks(
            speed_rad_s=speed, ramp_duration_s=ramps.amplitude_rad / speed,
            peak_mv=peaks,
            expected_angle_peak_mv=min(k_angle * ramps.amplitude_rad, encoder.range_mv),
            expected_speed_peak_mv=min(encoder.speed_gain_mv_per_rad_s * speed,
                                       encoder.range_mv),
        ))
    return out


def _peak_error(per_speed: list[SpeedPeaks]) -> float:
    """Largest difference of a peak from the one expected, angle and speed populations."""
    angle = max(abs(entry.peak_mv[name] - entry.expected_angle_peak_mv)
                for entry in per_speed for name in ANGLE_POPULATIONS)
    speed = max(abs(entry.peak_mv[name] - entry.expected_speed_peak_mv)
                for entry in per_speed for name in SPEED_POPULATIONS)
    return float(max(angle, speed))


def proprioception_metrics(
    protocol: dict[str, np.ndarray], populations_mv: np.ndarray, present: np.ndarray,
    ramps: JointRamps, encoder: ProprioceptionSettings, tolerance_mv: float,
    walking: WalkingMetrics | None, *, experiment: str, seed: int,
) -> ProprioceptionMetrics:
    """The proprioception check's metrics.

    Args:
        protocol: The joint motion (:func:`joint_protocol`).
        populations_mv: (K, 4) the one-joint encoder's activities on it.
        present: (K, 4) where each quantity is present (:func:`present_quantities`).
        ramps: The motion's protocol.
        encoder: The encoder's settings.
        tolerance_mv: Largest activity allowed where a quantity is absent.
        walking: The walk's measures, or None.
        experiment: The experiment's id, recorded.
        seed: The seed, recorded.
    """
    report = selectivity(populations_mv, present, tolerance_mv)
    selective = all(entry.selective for entry in report.values())
    per_speed = speed_peaks(protocol, populations_mv, ramps, encoder)
    increasing = all(later.peak_mv[name] > earlier.peak_mv[name]
                     for name in SPEED_POPULATIONS
                     for earlier, later in zip(per_speed, per_speed[1:], strict=False))
    angle, velocity = protocol["angle_rad"], protocol["velocity_rad_s"]
    consistency = float(np.abs(np.diff(angle) / ramps.dt_s - velocity[1:]).max())
    crosstalk = [entry.max_absent_mv for entry in report.values()]
    k_angle, k_speed = encoder.angle_gain_mv_per_rad, encoder.speed_gain_mv_per_rad_s
    return ProprioceptionMetrics(
        experiment=experiment, seed=seed,
        passed=bool(selective and (walking is None or walking.selective)),
        selective=bool(selective), walking=walking,
        max_crosstalk_mv=max(c for c in crosstalk if c is not None),
        tolerance_mv=tolerance_mv,
        speed_peaks_increase_with_speed=bool(increasing),
        peak_vs_expected_max_error_mv=_peak_error(per_speed),
        velocity_vs_angle_difference_max_rad_s=consistency,
        populations=report, per_speed=per_speed,
        parameters=ProprioceptionRunParameters(
            dt_s=ramps.dt_s, neutral_angle_rad=encoder.neutral_angle_rad,
            amplitude_rad=ramps.amplitude_rad, hold_s=ramps.hold_steps() * ramps.dt_s,
            angle_gain_mv_per_rad=k_angle, speed_gain_mv_per_rad_s=k_speed,
            range_mv=encoder.range_mv, angle_saturation_rad=encoder.range_mv / k_angle,
            speed_saturation_rad_s=encoder.range_mv / k_speed,
        ),
        n_samples=int(angle.size),
        duration_s=float(protocol["time_s"][-1]),
    )

