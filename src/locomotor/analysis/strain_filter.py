"""The trapezoidal loads of the strain-filter check (paper fig. 7) and what is measured on them.

A series of trapezoidal loads, all of one plateau height, each loading (and unloading) faster
than the one before (:class:`TrapezoidLoads`, :func:`trapezoid_series`), goes through the
campaniform-sensilla filter; :func:`measure_trapezoids` finds each trapezoid's peak
response, the response left at the end of its plateau, and the continuous first-order
high-pass response to the same ramp, ``gain r tau (1 - exp(-T / tau))`` for a ramp of rate
``r`` and duration ``T``. :class:`StrainFilterMetrics` is what ``sns-strain-filter-v1``
reports.

Sampling: each ramp, plateau or rest lasts a whole number of steps, ``round(duration /
dt_s)``; a ramp of ``n`` steps is sampled at its end points, so it reaches the plateau
exactly at its last sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.analysis.sampling import whole_steps
from locomotor.metrics import Metrics, metric
from locomotor.neural.encoders import StrainFilterSettings
from locomotor.parameters import check_fields, param


@dataclass(frozen=True)
class TrapezoidLoads:
    """The load protocol: a rest, then per ramp duration a trapezoid and a rest.

    Attributes:
        dt_s: Sampling step, s.
        load_height: Plateau height of every trapezoid, load units.
        load_bias: Constant sensor bias added to the whole load, load units.
        ramp_durations_s: Rise (and fall) time of each trapezoid, s, in run order; at least
            two, each at least one step, strictly decreasing in whole steps (so the loading
            rates ``load_height / duration`` strictly increase).
        plateau_s: Plateau duration, s, at least one step (long against the filter's
            ``tau_s``, so that the constant load adapts away).
        rest_s: Unloaded rest before each trapezoid (and after the last), s, at least one
            step.
    """

    dt_s: float = param(0.001, unit="s", low=0.0, low_open=True)
    load_height: float = param(1.0, unit="load units", low=0.0, low_open=True)
    load_bias: float = param(0.2, unit="load units")
    ramp_durations_s: tuple[float, ...] = param((0.8, 0.4, 0.2, 0.1, 0.05), unit="s",
                                                low=0.0, low_open=True)
    plateau_s: float = param(1.0, unit="s", low=0.0, low_open=True)
    rest_s: float = param(1.0, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.ramp_durations_s, tuple) or len(self.ramp_durations_s) < 2:
            raise ValueError(f"ramp_durations_s = {self.ramp_durations_s!r}: expected at "
                             "least two ramps")
        steps = self.ramp_steps()
        if min(steps) < 1:
            raise ValueError(f"ramp_durations_s = {self.ramp_durations_s!r}: expected every "
                             f"ramp to last at least one step of dt_s = {self.dt_s!r} s")
        if any(later >= earlier for earlier, later in zip(steps, steps[1:], strict=False)):
            raise ValueError(
                f"ramp_durations_s = {self.ramp_durations_s!r}: expected strictly decreasing "
                f"durations in whole steps of dt_s (increasing loading rates), got {steps} "
                "steps")
        for name in ("plateau_s", "rest_s"):
            if whole_steps(getattr(self, name), self.dt_s) < 1:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected at least one "
                                 f"step of dt_s = {self.dt_s!r} s")

    def ramp_steps(self) -> list[int]:
        """Steps of each ramp, in run order."""
        return [whole_steps(duration, self.dt_s) for duration in self.ramp_durations_s]

    def n_samples(self) -> int:
        """Samples of the whole series."""
        plateau, rest = whole_steps(self.plateau_s, self.dt_s), whole_steps(self.rest_s, self.dt_s)
        return rest + sum(2 * n + plateau + rest for n in self.ramp_steps())


@dataclass(frozen=True, eq=False)
class TrapezoidSeries:
    """A load series of trapezoids and where each part of each trapezoid lies.

    Attributes:
        time_s: (K,) sample times, s (the first sample at ``dt_s``).
        load: (K,) load, load units (bias included).
        onset: (n,) index of each trapezoid's first rising sample.
        ramp_steps: (n,) rise (= fall) steps of each trapezoid.
        plateau_steps: Plateau steps (all trapezoids).
        rest_steps: Rest steps before each trapezoid and after the last.
    """

    time_s: np.ndarray
    load: np.ndarray
    onset: np.ndarray
    ramp_steps: np.ndarray
    plateau_steps: int
    rest_steps: int

    def rise_end(self, k: int) -> int:
        """Index of the last rising sample of trapezoid ``k`` (the load reaches the plateau)."""
        return int(self.onset[k] + self.ramp_steps[k] - 1)

    def plateau_end(self, k: int) -> int:
        """Index of the last plateau sample of trapezoid ``k``."""
        return self.rise_end(k) + self.plateau_steps

    def stop(self, k: int) -> int:
        """Index one past the last falling sample of trapezoid ``k``."""
        return self.plateau_end(k) + int(self.ramp_steps[k]) + 1


def trapezoid_series(loads: TrapezoidLoads) -> TrapezoidSeries:
    """The load: rest, then per ramp a trapezoid and a rest.

    A ramp of ``n`` steps rises as ``h j / n``, ``j = 1 .. n`` (the plateau height at its last
    sample) and falls as ``h (1 - j / n)``; ``load_bias`` is added everywhere.
    """
    dt, height = loads.dt_s, loads.load_height
    plateau, rest = whole_steps(loads.plateau_s, dt), whole_steps(loads.rest_s, dt)
    ramp_steps = np.array(loads.ramp_steps())
    parts = [np.zeros(rest)]
    onset = []
    position = rest
    for n in ramp_steps:
        fraction = np.arange(1, n + 1) / n
        onset.append(position)
        parts += [height * fraction, np.full(plateau, height), height * (1.0 - fraction)]
        parts.append(np.zeros(rest))
        position += 2 * n + plateau + rest
    load = np.concatenate(parts) + loads.load_bias
    time_s = np.arange(1, load.size + 1) * dt
    return TrapezoidSeries(time_s=time_s, load=load, onset=np.array(onset),
                           ramp_steps=ramp_steps, plateau_steps=plateau, rest_steps=rest)


@dataclass(frozen=True, kw_only=True)
class TrapezoidMetrics(Metrics):
    """Per trapezoid, in run order (one list item each).

    Attributes:
        loading_rate_per_s: Loading rate ``load_height / ramp_duration_s``.
        ramp_duration_s: Rise time actually sampled (whole steps).
        peak_response_mv: Largest response from the trapezoid's onset to the end of its fall.
        peak_time_after_onset_s: Time of that peak after the onset (the end of the rise for
            an afferent that fires while the load rises).
        plateau_end_response_mv: Response at the last plateau sample.
        plateau_residual_share: ``|plateau end| / peak``; None where the peak is not > 0.
        continuous_peak_mv: The continuous first-order high-pass response at the end of
            the same ramp.
    """

    loading_rate_per_s: list[float] = metric(unit="load units/s")
    ramp_duration_s: list[float] = metric(unit="s")
    peak_response_mv: list[float] = metric(unit="mV")
    peak_time_after_onset_s: list[float] = metric(unit="s")
    plateau_end_response_mv: list[float] = metric(unit="mV")
    plateau_residual_share: list[float | None] = metric()
    continuous_peak_mv: list[float] = metric(unit="mV")


@dataclass(frozen=True, kw_only=True)
class BiasMetrics(Metrics):
    """The constant sensor bias, which the filter (switched on unloaded) adapts away.

    Attributes:
        load_bias: The bias, load units.
        response_at_switch_on_mv: Response at the first sample.
        response_before_first_ramp_mv: Response at the last sample of the first rest.
    """

    load_bias: float = metric(unit="load units")
    response_at_switch_on_mv: float = metric(unit="mV")
    response_before_first_ramp_mv: float = metric(unit="mV", better="lower")


@dataclass(frozen=True, kw_only=True)
class StrainRunParameters(Metrics):
    """The parameters the run used, the sampled durations as whole steps make them.

    Attributes:
        dt_s: Sampling step.
        tau_s: Adaptation time constant.
        method: Discretisation of the low-pass stage (``euler`` or ``exact``).
        update_fraction: Share of the way the low-pass state moves to a new sample per step.
        gain_mv: mV per load unit.
        rectify: Whether the response is clipped to ``[0, range_mv]``.
        range_mv: Network range ``R``.
        load_height: Plateau height.
        plateau_s: Plateau duration sampled.
        rest_s: Rest duration sampled.
    """

    dt_s: float = metric(unit="s")
    tau_s: float = metric(unit="s")
    method: str = metric()
    update_fraction: float = metric()
    gain_mv: float = metric(unit="mV per load unit")
    rectify: bool = metric()
    range_mv: float = metric(unit="mV")
    load_height: float = metric(unit="load units")
    plateau_s: float = metric(unit="s")
    rest_s: float = metric(unit="s")


@dataclass(frozen=True, kw_only=True)
class StrainFilterMetrics(Metrics):
    """What ``sns-strain-filter-v1`` measures (``metrics.json``).

    Attributes:
        experiment: The experiment's id.
        seed: The seed (recorded; the run draws nothing).
        passed: Peaks strictly increasing and every plateau adapted.
        peaks_strictly_increasing: Each trapezoid's peak above the one before (the filter
            encodes the loading rate).
        plateau_adapted: Every plateau's residual share below ``max_plateau_share_allowed``.
        max_plateau_residual_share: Largest ``|plateau end| / peak`` over the trapezoids;
            None where a peak is not > 0.
        max_plateau_share_allowed: The config's ``max_plateau_share``.
        peak_min_mv: Smallest peak response.
        peak_max_mv: Largest peak response.
        peak_vs_continuous_max_relative_error: Largest ``|peak - continuous| / continuous``
            over the trapezoids the range does not clip; None where it clips them all.
        bias_residual_share: Response before the first ramp over the response at switch-on
            (the bias adapted away); None without a response at switch-on.
        n_trapezoids: Trapezoids in the series.
        trapezoids: Per trapezoid measures.
        bias: The sensor bias and its adaptation.
        parameters: The parameters used.
        n_samples: Samples of the series.
        duration_s: Time of the last sample.
    """

    experiment: str = metric()
    seed: int = metric()
    passed: bool = metric()
    peaks_strictly_increasing: bool = metric()
    plateau_adapted: bool = metric()
    max_plateau_residual_share: float | None = metric(better="lower")
    max_plateau_share_allowed: float = metric()
    peak_min_mv: float = metric(unit="mV")
    peak_max_mv: float = metric(unit="mV")
    peak_vs_continuous_max_relative_error: float | None = metric(better="lower")
    bias_residual_share: float | None = metric(better="lower")
    n_trapezoids: int = metric()
    trapezoids: TrapezoidMetrics = metric()
    bias: BiasMetrics = metric()
    parameters: StrainRunParameters = metric()
    n_samples: int = metric()
    duration_s: float = metric(unit="s")


def measure_trapezoids(
    series: TrapezoidSeries, response_mv: np.ndarray, settings: StrainFilterSettings,
    dt_s: float, load_height: float,
) -> TrapezoidMetrics:
    """Peak, plateau-end response and continuous peak of every trapezoid.

    Args:
        series: The load series.
        response_mv: (K,) the filter's response to it.
        settings: The filter that gave it (its ``tau_s`` and ``gain_mv``).
        dt_s: Sampling step, s.
        load_height: Plateau height, load units.
    """
    tau, gain = settings.tau_s, settings.gain_mv
    durations = series.ramp_steps * dt_s
    rates = load_height / durations
    peaks, peak_times, plateau_ends, shares, continuous = [], [], [], [], []
    for k in range(series.onset.size):
        window = response_mv[int(series.onset[k]): series.stop(k)]
        peak_index = int(np.argmax(window))
        peak = float(window[peak_index])
        end = float(response_mv[series.plateau_end(k)])
        peaks.append(peak)
        peak_times.append(float((peak_index + 1) * dt_s))
        plateau_ends.append(end)
        shares.append(abs(end) / peak if peak > 0.0 else None)
        continuous.append(float(gain * rates[k] * tau * -math.expm1(-durations[k] / tau)))
    return TrapezoidMetrics(
        loading_rate_per_s=rates.tolist(), ramp_duration_s=durations.tolist(),
        peak_response_mv=peaks, peak_time_after_onset_s=peak_times,
        plateau_end_response_mv=plateau_ends, plateau_residual_share=shares,
        continuous_peak_mv=continuous,
    )


def strain_filter_metrics(
    series: TrapezoidSeries, response_mv: np.ndarray, loads: TrapezoidLoads,
    settings: StrainFilterSettings, max_plateau_share: float, *, experiment: str, seed: int,
) -> StrainFilterMetrics:
    """The strain-filter check's metrics: peaks against loading rate, adaptation, bias.

    Args:
        series: The load series (:func:`trapezoid_series` of ``loads``).
        response_mv: (K,) the one-channel filter's response to it, the filter switched on
            unloaded.
        loads: The load protocol.
        settings: The filter's settings.
        max_plateau_share: Largest plateau residual share that counts as adapted.
        experiment: The experiment's id, recorded.
        seed: The seed, recorded.
    """
    params = settings.for_channels(1)
    dt = loads.dt_s
    trapezoids = measure_trapezoids(series, response_mv, settings, dt, loads.load_height)
    peaks, shares = trapezoids.peak_response_mv, trapezoids.plateau_residual_share
    increasing = all(b > a for a, b in zip(peaks, peaks[1:], strict=False))
    adapted = all(s is not None and s < max_plateau_share for s in shares)
    finite_shares = [s for s in shares if s is not None]
    errors = [abs(p - c) / c
              for p, c in zip(peaks, trapezoids.continuous_peak_mv, strict=True)
              if not settings.rectify or c <= settings.range_mv]
    first_rest = response_mv[: series.rest_steps]
    bias_start, bias_end = float(first_rest[0]), float(first_rest[-1])
    return StrainFilterMetrics(
        experiment=experiment, seed=seed, passed=bool(increasing and adapted),
        peaks_strictly_increasing=bool(increasing), plateau_adapted=bool(adapted),
        max_plateau_residual_share=max(finite_shares) if len(finite_shares) == len(shares)
        else None,
        max_plateau_share_allowed=max_plateau_share,
        peak_min_mv=min(peaks), peak_max_mv=max(peaks),
        peak_vs_continuous_max_relative_error=max(errors) if errors else None,
        bias_residual_share=abs(bias_end) / abs(bias_start) if bias_start != 0.0 else None,
        n_trapezoids=int(series.onset.size),
        trapezoids=trapezoids,
        bias=BiasMetrics(load_bias=loads.load_bias, response_at_switch_on_mv=bias_start,
                         response_before_first_ramp_mv=bias_end),
        parameters=StrainRunParameters(
            dt_s=dt, tau_s=settings.tau_s, method=settings.method.value,
            update_fraction=float(params.update_fraction(dt)[0]), gain_mv=settings.gain_mv,
            rectify=settings.rectify, range_mv=settings.range_mv,
            load_height=loads.load_height, plateau_s=series.plateau_steps * dt,
            rest_s=series.rest_steps * dt,
        ),
        n_samples=int(series.load.size),
        duration_s=float(series.time_s[-1]),
    )
