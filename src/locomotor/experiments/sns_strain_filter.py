"""Experiment ``sns-strain-filter-v1``: Drosophibot's campaniform-sensilla filter.

A check of the synthetic-nervous-system strain encoder of the Drosophibot paper (SPEC A6,
:mod:`locomotor.neural.encoders`, paper figure 7): a short open-loop signal run through it,
no body and no randomness. A series of trapezoidal loads, all of one plateau
height, each loading (and unloading) faster than the one before, goes through the
campaniform-sensilla filter of eq. 6 (``x_i = x_{i-1} + dt/tau (-x_{i-1} + u_i)``,
``y_i = u_i - x_i``). The afferent is active while the load rises; its peak must grow
strictly with the loading rate (``peaks_strictly_increasing``), and a constant load must
adapt away: the response at the end of every plateau must be below ``max_plateau_share``
(default 5%) of that trapezoid's peak (``plateau_adapted``). A constant sensor bias is added
to the whole load (the filter starts unadapted, at zero); it adapts away during the rest
before the first trapezoid (``bias_residual_share``) and does not change the peaks, as the
filter is linear. ``peak_vs_continuous_max_relative_error`` compares each peak with the
continuous first-order high-pass response to a ramp of rate ``r`` and duration ``T``,
``gain r tau (1 - exp(-T / tau))``.

Units: drosophibot scale, angles in rad, angular velocities in rad/s, times in s, neural
activities in mV (network range ``R``, default 20 mV), loads in arbitrary load units (the
strain gauge's reading; ``gain_mv`` maps them to mV).

Sampling: each ramp, plateau, hold or rest lasts a whole number of steps,
``round(duration / dt_s)``; the metrics report the durations and rates actually used.
Ramps are sampled at their end points, so a ramp of ``n`` steps reaches its target exactly
at its last sample, and the velocity of a joint ramp is the backward difference of its
angle.

Outputs: ``config.json``, ``metrics.json``, ``traces.npz`` (the time series) and the plots
``strain_responses.png`` and ``peak_vs_loading_rate.png``. The run is deterministic: the
seed is recorded but draws nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.experiments.checks import (
    boolean,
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
    StrainFilterMethod,
    StrainFilterParams,
    filter_strain,
    strain_state,
)

EXPERIMENT_ID = "sns-strain-filter-v1"



@dataclass(frozen=True)
class SnsStrainFilterConfig:
    """Config of ``sns-strain-filter-v1`` (paper figure 7).

    Attributes:
        dt_s: Sampling step, s, > 0 (and <= ``tau_s`` with the euler method).
        tau_s: Adaptation time constant ``tau`` of eq. 6, s, > 0.
        method: Discretisation of the low-pass stage (euler: eq. 6 as written).
        gain_mv: mV per load unit, > 0.
        rectify: Clip the response to ``[0, range_mv]`` (only loading excites the afferent).
        range_mv: Network range ``R``, mV, > 0.
        load_height: Plateau height of every trapezoid, load units, > 0.
        load_bias: Constant sensor bias added to the whole load, load units (any finite).
        ramp_durations_s: Rise (and fall) time of each trapezoid, s, in run order; at least
            two, each at least one step, strictly decreasing in whole steps (so the loading
            rates ``load_height / duration`` strictly increase).
        plateau_s: Plateau duration, s, at least one step (long against ``tau_s`` so that
            the constant load adapts away).
        rest_s: Unloaded rest before each trapezoid (and after the last), s, at least one
            step.
        max_plateau_share: Largest end-of-plateau response allowed, as a share of the peak,
            in (0, 1).
    """

    dt_s: float = 0.001
    tau_s: float = 0.1
    method: StrainFilterMethod = StrainFilterMethod.EULER
    gain_mv: float = 20.0
    rectify: bool = True
    range_mv: float = DEFAULT_RANGE_MV
    load_height: float = 1.0
    load_bias: float = 0.2
    ramp_durations_s: tuple[float, ...] = (0.8, 0.4, 0.2, 0.1, 0.05)
    plateau_s: float = 1.0
    rest_s: float = 1.0
    max_plateau_share: float = 0.05

    def __post_init__(self) -> None:
        if isinstance(self.method, str) and not isinstance(self.method, StrainFilterMethod):
            try:  # accept the method's name, as the command line writes it
                object.__setattr__(self, "method", StrainFilterMethod(self.method))
            except ValueError:
                pass  # refused, naming the field, by validate()
        self.validate()

    def validate(self) -> None:
        """Check every field (called on construction and again by the run).

        Raises:
            ConfigError: Naming the first bad field, its value and what was expected.
        """
        dt = positive("dt_s", self.dt_s, "s")
        tau = positive("tau_s", self.tau_s, "s")
        if not isinstance(self.method, StrainFilterMethod):
            choices = [member.value for member in StrainFilterMethod]
            raise ConfigError(f"method = {self.method!r}: expected one of {choices}")
        if self.method is StrainFilterMethod.EULER and dt > tau:
            raise ConfigError(
                f"dt_s = {self.dt_s!r}: expected <= tau_s = {self.tau_s!r} s with the euler "
                "method (eq. 6 overshoots beyond)"
            )
        positive("gain_mv", self.gain_mv, "mV per load unit")
        boolean("rectify", self.rectify)
        positive("range_mv", self.range_mv, "mV")
        positive("load_height", self.load_height, "load units")
        finite("load_bias", self.load_bias)
        ramps = positive_tuple("ramp_durations_s", self.ramp_durations_s, "s")
        if len(ramps) < 2:
            raise ConfigError(
                f"ramp_durations_s = {self.ramp_durations_s!r}: expected at least two ramps"
            )
        steps = [whole_steps(duration, dt) for duration in ramps]
        if min(steps) < 1:
            raise ConfigError(
                f"ramp_durations_s = {self.ramp_durations_s!r}: expected every ramp to last at "
                f"least one step of dt_s = {self.dt_s!r} s"
            )
        if any(later >= earlier for earlier, later in zip(steps, steps[1:], strict=False)):
            raise ConfigError(
                f"ramp_durations_s = {self.ramp_durations_s!r}: expected strictly decreasing "
                f"durations in whole steps of dt_s (increasing loading rates), got {steps} steps"
            )
        for name in ("plateau_s", "rest_s"):
            duration = positive(name, getattr(self, name), "s")
            if whole_steps(duration, dt) < 1:
                raise ConfigError(
                    f"{name} = {getattr(self, name)!r}: expected at least one step of "
                    f"dt_s = {self.dt_s!r} s"
                )
        share = finite("max_plateau_share", self.max_plateau_share)
        if not 0.0 < share < 1.0:
            raise ConfigError(
                f"max_plateau_share = {self.max_plateau_share!r}: expected a share in (0, 1)"
            )
        plateau, rest = whole_steps(self.plateau_s, dt), whole_steps(self.rest_s, dt)
        total = rest + sum(2 * n + plateau + rest for n in steps)
        check_samples(total, self.dt_s)

    def filter_params(self) -> StrainFilterParams:
        """The campaniform-sensilla filter this config describes (one channel).

        Raises:
            ConfigError: On a value the encoder refuses.
        """
        try:
            return StrainFilterParams(
                n_channels=1,
                tau_s=self.tau_s,
                gain_mv=self.gain_mv,
                rectify=self.rectify,
                range_mv=self.range_mv,
                method=self.method,
            )
        except ValueError as error:
            raise ConfigError(str(error)) from None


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


def trapezoid_series(config: SnsStrainFilterConfig) -> TrapezoidSeries:
    """The load of ``sns-strain-filter-v1``: rest, then per ramp a trapezoid and a rest.

    A ramp of ``n`` steps rises as ``h j / n``, ``j = 1 .. n`` (the plateau height at its last
    sample) and falls as ``h (1 - j / n)``; ``load_bias`` is added everywhere.

    Args:
        config: A valid config.

    Returns:
        The series.
    """
    dt, height = config.dt_s, config.load_height
    plateau, rest = whole_steps(config.plateau_s, dt), whole_steps(config.rest_s, dt)
    ramp_steps = np.array([whole_steps(d, dt) for d in config.ramp_durations_s])
    parts = [np.zeros(rest)]
    onset = []
    position = rest
    for n in ramp_steps:
        fraction = np.arange(1, n + 1) / n
        onset.append(position)
        parts += [height * fraction, np.full(plateau, height), height * (1.0 - fraction)]
        parts.append(np.zeros(rest))
        position += 2 * n + plateau + rest
    load = np.concatenate(parts) + config.load_bias
    time_s = np.arange(1, load.size + 1) * dt
    return TrapezoidSeries(
        time_s=time_s,
        load=load,
        onset=np.array(onset),
        ramp_steps=ramp_steps,
        plateau_steps=plateau,
        rest_steps=rest,
    )


@dataclass(frozen=True, eq=False)
class StrainFilterResult:
    """What :func:`evaluate` produced.

    Attributes:
        metrics: JSON-ready metrics (``metrics.json``).
        series: The load series.
        response_mv: (K,) afferent response, mV.
        config: The config it ran.
        seed: The seed it ran with (recorded; it draws nothing).
    """

    metrics: dict[str, Any]
    series: TrapezoidSeries
    response_mv: np.ndarray
    config: SnsStrainFilterConfig
    seed: int


def evaluate(config: SnsStrainFilterConfig, seed: int = 0) -> StrainFilterResult:
    """Filter the trapezoid series and measure peaks and adaptation (writes nothing).

    Args:
        config: The config (validated again here).
        seed: Recorded only.

    Returns:
        The result.

    Raises:
        ConfigError: On a bad config or seed.
    """
    checked_config(config, SnsStrainFilterConfig)
    seed = check_seed(seed)
    params = config.filter_params()
    series = trapezoid_series(config)
    initial = strain_state(params, 0.0)  # switched on unloaded: the bias is not yet adapted
    responses, _ = filter_strain(params, series.load[:, None], config.dt_s, state=initial)
    response = responses[:, 0]

    dt, tau, gain = config.dt_s, config.tau_s, config.gain_mv
    durations = series.ramp_steps * dt
    rates = config.load_height / durations
    peaks, peak_times, plateau_ends, shares, continuous = [], [], [], [], []
    for k in range(series.onset.size):
        start = int(series.onset[k])
        window = response[start : series.stop(k)]
        peak_index = int(np.argmax(window))
        peak = float(window[peak_index])
        end = float(response[series.plateau_end(k)])
        peaks.append(peak)
        peak_times.append(float((peak_index + 1) * dt))
        plateau_ends.append(end)
        shares.append(abs(end) / peak if peak > 0.0 else None)
        continuous.append(float(gain * rates[k] * tau * -math.expm1(-durations[k] / tau)))
    increasing = all(b > a for a, b in zip(peaks, peaks[1:], strict=False))
    adapted = all(s is not None and s < config.max_plateau_share for s in shares)
    finite_shares = [s for s in shares if s is not None]
    errors = [
        abs(p - c) / c
        for p, c in zip(peaks, continuous, strict=True)
        if not config.rectify or c <= config.range_mv
    ]
    first_rest = response[: series.rest_steps]
    bias_start = float(first_rest[0])
    bias_end = float(first_rest[-1])
    metrics: dict[str, Any] = {
        "experiment": EXPERIMENT_ID,
        "seed": seed,
        "passed": bool(increasing and adapted),
        "peaks_strictly_increasing": bool(increasing),
        "plateau_adapted": bool(adapted),
        "max_plateau_residual_share": max(finite_shares) if len(finite_shares) == len(shares)
        else None,
        "max_plateau_share_allowed": config.max_plateau_share,
        "peak_min_mv": min(peaks),
        "peak_max_mv": max(peaks),
        "peak_vs_continuous_max_relative_error": max(errors) if errors else None,
        "bias_residual_share": abs(bias_end) / abs(bias_start) if bias_start != 0.0 else None,
        "n_trapezoids": int(series.onset.size),
        "trapezoids": {
            "loading_rate_per_s": rates.tolist(),
            "ramp_duration_s": durations.tolist(),
            "peak_response_mv": peaks,
            "peak_time_after_onset_s": peak_times,
            "plateau_end_response_mv": plateau_ends,
            "plateau_residual_share": shares,
            "continuous_peak_mv": continuous,
        },
        "bias": {
            "load_bias": config.load_bias,
            "response_at_switch_on_mv": bias_start,
            "response_before_first_ramp_mv": bias_end,
        },
        "parameters": {
            "dt_s": dt,
            "tau_s": tau,
            "method": config.method.value,
            "update_fraction": float(params.update_fraction(dt)[0]),
            "gain_mv": gain,
            "rectify": config.rectify,
            "range_mv": config.range_mv,
            "load_height": config.load_height,
            "plateau_s": series.plateau_steps * dt,
            "rest_s": series.rest_steps * dt,
        },
        "n_samples": int(series.load.size),
        "duration_s": float(series.time_s[-1]),
    }
    return StrainFilterResult(metrics=metrics, series=series, response_mv=response,
                              config=config, seed=seed)


def write_strain_plots(result: StrainFilterResult, out_dir: Path) -> list[str]:
    """Loads and responses over time, and peak response against loading rate.

    Args:
        result: From :func:`evaluate`.
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    series, trapezoids = result.series, result.metrics["trapezoids"]
    figure = Figure(figsize=(11, 5.5), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    top.plot(series.time_s, series.load, color="black")
    top.set_ylabel("load (load units)")
    top.set_title("(a) trapezoidal loads of increasing loading rate")
    bottom.plot(series.time_s, result.response_mv, color="tab:green")
    for k in range(series.onset.size):
        bottom.plot(series.time_s[series.plateau_end(k)], result.response_mv[series.plateau_end(k)],
                    "kx", markersize=5)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("afferent response (mV)")
    bottom.set_title("(b) campaniform-sensilla filter (x: end of plateau)")
    figure.savefig(out_dir / "strain_responses.png", dpi=120)

    figure = Figure(figsize=(6, 4.5), layout="constrained")
    ax = figure.subplots()
    rates = np.array(trapezoids["loading_rate_per_s"])
    ax.plot(rates, trapezoids["peak_response_mv"], "o-", label="filter (eq. 6)")
    ax.plot(rates, trapezoids["continuous_peak_mv"], "k--", linewidth=0.8,
            label="continuous high-pass")
    ax.set_xscale("log")
    ax.set_xticks(rates, [f"{rate:g}" for rate in rates])
    ax.minorticks_off()
    ax.set_xlabel("loading rate (load units / s)")
    ax.set_ylabel("peak response (mV)")
    verdict = "increasing" if result.metrics["peaks_strictly_increasing"] else "NOT increasing"
    ax.set_title(f"(c) peak response vs loading rate ({verdict})")
    ax.legend(fontsize=8)
    figure.savefig(out_dir / "peak_vs_loading_rate.png", dpi=120)
    return ["strain_responses.png", "peak_vs_loading_rate.png"]


def report(result: StrainFilterResult, out_dir: Path | str) -> dict[str, Any]:
    """Write a run's files into ``out_dir``: config.json, traces.npz, the plots, metrics.json.

    Returns:
        The metrics.
    """
    out_dir = start_run(out_dir, result.config, result.seed)
    np.savez_compressed(
        out_dir / "traces.npz",
        time_s=result.series.time_s,
        load=result.series.load,
        response_mv=result.response_mv,
        onset=result.series.onset,
        ramp_steps=result.series.ramp_steps,
    )
    write_strain_plots(result, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
