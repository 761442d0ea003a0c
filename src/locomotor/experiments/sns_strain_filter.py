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
``gain r tau (1 - exp(-T / tau))``. The protocol and the measures are
:mod:`locomotor.analysis.strain_filter`'s.

Units: drosophibot scale, times in s, neural activities in mV (network range ``R``, default
20 mV), loads in arbitrary load units (the strain gauge's reading; ``gain_mv`` maps them to
mV).

Sampling: each ramp, plateau or rest lasts a whole number of steps,
``round(duration / dt_s)``; the metrics report the durations and rates actually used.

Outputs: ``config.json``, ``metrics.json``, ``traces.npz`` (the time series) and the plots
``strain_responses.png`` and ``peak_vs_loading_rate.png``. The run is deterministic: the
seed is recorded but draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.strain_filter import (
    StrainFilterMetrics,
    TrapezoidLoads,
    TrapezoidSeries,
    strain_filter_metrics,
    trapezoid_series,
)
from locomotor.analysis.strain_filter_plots import write_strain_plots
from locomotor.experiments.checks import check_samples, check_seed, check_tree, checked_config
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.encoders import (
    StrainFilterMethod,
    StrainFilterSettings,
    filter_strain,
    strain_state,
)
from locomotor.parameters import param

EXPERIMENT_ID = "sns-strain-filter-v1"


def _default_sensilla() -> StrainFilterSettings:
    return StrainFilterSettings(tau_s=0.1, gain_mv=20.0, rectify=True)


@dataclass(frozen=True)
class SnsStrainFilterConfig:
    """Config of ``sns-strain-filter-v1`` (paper figure 7).

    Attributes:
        sensilla: The campaniform-sensilla filter, one channel (``sensilla.tau_s``,
            ``sensilla.gain_mv``, ...); with the euler method ``loads.dt_s`` may not
            exceed ``sensilla.tau_s``.
        loads: The trapezoid load series (``loads.dt_s``, ``loads.ramp_durations_s``, ...).
        max_plateau_share: Largest end-of-plateau response allowed, as a share of the peak.
    """

    sensilla: StrainFilterSettings = field(default_factory=_default_sensilla)
    loads: TrapezoidLoads = field(default_factory=TrapezoidLoads)
    max_plateau_share: float = param(0.05, low=0.0, high=1.0, low_open=True, high_open=True)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field, the subtrees' again (on construction and again by the run).

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_tree(self, {"sensilla": StrainFilterSettings, "loads": TrapezoidLoads})
        dt, tau = self.loads.dt_s, self.sensilla.tau_s
        if self.sensilla.method is StrainFilterMethod.EULER and dt > tau:
            raise ConfigError(
                f"loads.dt_s = {dt!r}: expected <= sensilla.tau_s = {tau!r} s with the euler "
                "method (eq. 6 overshoots beyond)"
            )
        check_samples(self.loads.n_samples(), dt, "loads.dt_s")


@dataclass(frozen=True, eq=False)
class StrainFilterResult:
    """What :func:`evaluate` produced.

    Attributes:
        metrics: The metrics (``metrics.json``).
        series: The load series.
        response_mv: (K,) afferent response, mV.
        config: The config it ran.
        seed: The seed it ran with (recorded; it draws nothing).
    """

    metrics: StrainFilterMetrics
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
    params = config.sensilla.for_channels(1)
    series = trapezoid_series(config.loads)
    initial = strain_state(params, 0.0)  # switched on unloaded: the bias is not yet adapted
    responses, _ = filter_strain(params, series.load[:, None], config.loads.dt_s, state=initial)
    response = responses[:, 0]
    metrics = strain_filter_metrics(series, response, config.loads, config.sensilla,
                                    config.max_plateau_share, experiment=EXPERIMENT_ID,
                                    seed=seed)
    return StrainFilterResult(metrics=metrics, series=series, response_mv=response,
                              config=config, seed=seed)


def report(result: StrainFilterResult, out_dir: Path | str) -> dict[str, Any]:
    """Write a run's files into ``out_dir``: config.json, traces.npz, the plots, metrics.json.

    Returns:
        The metrics, as ``metrics.json`` holds them.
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
    write_strain_plots(result.series, result.response_mv, result.metrics, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
