"""Experiment ``walknet-compare-v1``: what the coordination rules and the attitude controller do.

Four walks of ``walknet-v1`` from the same tripod start and seed:

* rules off and on, under the same sideways pushes: stepping diagrams side by side, the
  legs' phase error from a tripod and the TCS over time (the paper's fig. 4);
* attitude control off and on, on the same uneven terrain: roll, pitch and yaw side by
  side (the paper's fig. 5).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.walknet_compare_metrics import WalknetCompareMetrics, comparison_metrics
from locomotor.analysis.walknet_plots import plot_attitude_comparison, plot_rules
from locomotor.control.walknet.controller import WalknetParams
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import write_metrics
from locomotor.experiments.walknet import (
    Perturb,
    PreparedWalknet,
    WalknetConfig,
    measure_walk,
    prepare,
)
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import RunResult, interrupted

ARMS = ("rules_off", "rules_on", "attitude_off", "attitude_on")


@dataclass(frozen=True)
class WalknetCompareConfig:
    """Config of ``walknet-compare-v1`` (each arm is a ``walknet-v1`` config).

    Attributes:
        duration: Simulated time of each arm, s.
        period_s: Reference step cycle, s.
        push_force_bw: Push force of the rules arms, share of the body weight.
        push_interval_s: Mean time between pushes, s.
        terrain_amplitude_bl: Bump height of the attitude arms' terrain, body lengths.
        terrain_cell_bl: Grid spacing of the terrain, body lengths.
        terrain_seed: Seed of the terrain.
        attitude_kp: Attitude controller: CTr speed per radian of tilt, 1/s.
        attitude_kd: Attitude controller: CTr speed per tilt speed.
        attitude_ki: Attitude controller: speed of the body's posture tilt per radian of
            tilt, 1/s.
        attitude_deadband_deg: Attitude controller: tilt left alone, degrees.
        window_s: Window of the TCS-over-time curve, s.
        warmup_s: Seconds skipped by the metrics.
    """

    duration: float = param(20.0, unit="s", low=0.0, low_open=True)
    period_s: float = param(0.2, unit="s", low=0.0, low_open=True)
    push_force_bw: float = param(0.05, low=0.0, low_open=True)
    push_interval_s: float = param(1.0, unit="s", low=0.0, low_open=True)
    terrain_amplitude_bl: float = param(0.1, low=0.0, high=0.3, low_open=True, high_open=True)
    terrain_cell_bl: float = param(0.25, low=0.0, high=2.0, low_open=True)
    terrain_seed: int = param(3, low=0, integer=True)
    attitude_kp: float = param(10.0, unit="1/s", low=0.0)
    attitude_kd: float = param(1.0, low=0.0)
    attitude_ki: float = param(2.0, unit="1/s", low=0.0)
    attitude_deadband_deg: float = param(0.3, unit="deg", low=0.0)
    window_s: float = param(2.0, unit="s", low=0.0, low_open=True)
    warmup_s: float = param(1.0, unit="s", low=0.0)

    def __post_init__(self) -> None:
        try:
            check_fields(self)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        if self.window_s > self.duration:
            raise ConfigError(
                f"window_s = {self.window_s!r}: expected seconds in (0, duration = "
                f"{self.duration!r}]"
            )
        for arm in ARMS:  # every arm's checks, before anything runs
            self.arm(arm)

    def arm(self, name: str) -> WalknetConfig:
        """The ``walknet-v1`` config of one arm."""
        settings = {
            "rules_off": (False, False, Perturb.PUSHES),
            "rules_on": (True, False, Perturb.PUSHES),
            "attitude_off": (True, False, Perturb.TERRAIN),
            "attitude_on": (True, True, Perturb.TERRAIN),
        }
        rules, attitude, perturb = settings[name]
        return WalknetConfig(
            duration=self.duration,
            perturb=perturb,
            push_force_bw=self.push_force_bw,
            push_interval_s=self.push_interval_s,
            terrain_amplitude_bl=self.terrain_amplitude_bl,
            terrain_cell_bl=self.terrain_cell_bl,
            terrain_seed=self.terrain_seed,
            warmup_s=self.warmup_s,
            controller=WalknetParams(
                period_s=self.period_s,
                rules=rules,
                attitude=attitude,
                attitude_kp=self.attitude_kp,
                attitude_kd=self.attitude_kd,
                attitude_ki=self.attitude_ki,
                attitude_deadband_deg=self.attitude_deadband_deg,
            ),
        )


@dataclass
class CompareResult:
    """What :func:`evaluate` gives: the arms that walked, measured; nothing written.

    Attributes:
        config: The config.
        seed: The seed every arm walked with.
        prepared: Every arm's prepared walk.
        runs: The run of each arm that walked (all four, unless Ctrl-C stopped the job: then
            the arms before it, and the one it stopped, with what that one recorded).
        metrics: Every arm's metrics (None for an arm that did not walk) and the
            comparisons (None where an arm they need is missing).
    """

    config: WalknetCompareConfig
    seed: int
    prepared: dict[str, PreparedWalknet]
    runs: dict[str, RunResult]
    metrics: WalknetCompareMetrics


def prepare_arms(config: WalknetCompareConfig) -> dict[str, PreparedWalknet]:
    """Build and check the four arms (raises ConfigError on bad input)."""
    from locomotor.experiments.output import stage

    # Four models to build (seconds): a slow start is seen to go on, yet bad input found
    # here stays the one line that names it.
    with stage("building the four arms", quiet_first=True):
        return {arm: prepare(config.arm(arm)) for arm in ARMS}


def evaluate(config: WalknetCompareConfig, seed: int = 0) -> CompareResult:
    """Walk the four arms in memory and compare them."""
    return simulate(config, prepare_arms(config), seed)


def simulate(
    config: WalknetCompareConfig, prepared: dict[str, PreparedWalknet], seed: int,
    progress: Callable[[int], None] | None = None,
) -> CompareResult:
    """:func:`evaluate` of prepared arms, with a progress hook (control steps of all arms).

    A Ctrl-C (inside :func:`~locomotor.sim.loop.keep_on_interrupt`) ends the arm that is
    walking with what it recorded, and no later arm starts.
    """
    from locomotor.experiments.output import stage

    runs: dict[str, RunResult] = {}
    for arm in ARMS:
        if interrupted():
            break
        runs[arm] = prepared[arm].loop.run(config.duration, np.random.default_rng(seed),
                                           progress=progress)
    with stage(f"measuring the {'four walks' if len(runs) == len(ARMS) else 'walks'}"):
        arms = {arm: measure_walk(prepared[arm], runs[arm]) if arm in runs else None
                for arm in ARMS}
    metrics = dataclasses.replace(comparison_metrics(arms, seed), interrupted=interrupted())
    return CompareResult(config, seed, prepared, runs, metrics)


def report(result: CompareResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the comparison's files into ``out_dir``; its metrics.

    Writes ``metrics.json`` (every arm's metrics and the comparisons), each arm's event
    log, ``rules_comparison.png`` and ``attitude_comparison.png`` (each once both of its
    arms walked).
    """
    from locomotor.experiments.output import run_ending, stage

    folder = start_run(out_dir, result.config, result.seed)
    for arm in result.runs:
        (folder / f"{arm}_events.json").write_text(json.dumps(
            [[round(t, 9), leg, code] for t, leg, code in result.prepared[arm].controller.events]))
    walked = {arm: (run.recording, result.prepared[arm].controller.events)
              for arm, run in result.runs.items()}
    config = result.config
    with stage("writing the plots"):
        if {"rules_off", "rules_on"} <= set(walked):
            plot_rules({"off": walked["rules_off"], "on": walked["rules_on"]},
                       folder / "rules_comparison.png",
                       record_dt=result.prepared["rules_off"].config.rates.record_dt,
                       period_s=config.period_s, window_s=config.window_s)
        if {"attitude_off", "attitude_on"} <= set(walked):
            plot_attitude_comparison({"off": walked["attitude_off"][0],
                                      "on": walked["attitude_on"][0]},
                                     folder / "attitude_comparison.png")
    return write_metrics(folder, result.metrics.ended(**run_ending([])))


def run(config: WalknetCompareConfig, options: RunOptions) -> dict[str, Any]:
    """Run the four arms and write their outputs: :func:`evaluate`, then :func:`report`.

    Returns:
        The metrics without the arms' own (``metrics.json`` holds them all).
    """
    from locomotor.experiments.output import ProgressBar

    prepared = prepare_arms(config)
    rates = prepared[ARMS[0]].config.rates
    steps = rates.control_steps(config.duration)
    # Simulated seconds of the four arms together, one after the other.
    with ProgressBar(len(ARMS) * steps, enabled=options.progress,
                     step_s=rates.control_dt) as bar:
        result = simulate(config, prepared, options.seed, progress=bar.update)
    metrics = report(result, options.out_dir)
    return {k: v for k, v in metrics.items() if k != "arms"}
