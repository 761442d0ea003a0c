"""Experiment ``cat-grounds-v1``: one spinal controller walks the cat on every ground.

The same parameters, body and seed walk ``cat-walk-v1`` on flat ground, grass, a slope up
and a slope down (``grounds``), one after the other; the metrics keep each ground's walk
and sum them up (:mod:`locomotor.analysis.cat_grounds_metrics`), including a robustness
score that a study can maximise, so that a search cannot trade one ground for another.
``locomotor run cat-grounds-v1`` writes every ground's ``cat-walk-v1`` report in a folder
of its own (``flat/``, ``grass/``, ...) beside the summed-up ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from locomotor.analysis.cat_grounds_metrics import CatGroundsMetrics, grounds_metrics
from locomotor.control.cat_params import CatSpinalParams
from locomotor.experiments import cat_walk
from locomotor.experiments.cat_walk import CatWalkConfig, PreparedCatWalk
from locomotor.experiments.checks import check_seed
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import interrupted

EXPERIMENT_ID = "cat-grounds-v1"

GROUNDS = ("flat", "grass", "slope_up", "slope_down")
"""The grounds a controller can be walked on."""

_TERRAIN = {"flat": {"terrain": "flat"}, "grass": {"terrain": "grass"},
            "slope_up": {"terrain": "slope", "direction": "up"},
            "slope_down": {"terrain": "slope", "direction": "down"}}


@dataclass(frozen=True)
class CatGroundsConfig:
    """Config of ``cat-grounds-v1`` (each ground's walk is a ``cat-walk-v1`` config).

    Attributes:
        body: Cat preset.
        grounds: The grounds to walk, of :data:`GROUNDS`, each once.
        slope_deg: Incline of the slopes, degrees, in (0, 45].
        duration: Simulated time of each walk, s.
        warmup_s: Seconds left out of each walk's gait metrics.
        target_speed_m_s: The speed the robustness score counts distance against, m/s
            (the paper's robot: 3 m in 5 s; the score's full distance is this times the
            duration).
        spinal_file: A parameter file replacing every spinal parameter; empty: ``spinal``.
        spinal: The spinal controller's parameters.
        muscle_strength: Every muscle's peak force, as a multiple of the preset's.
        grass_seed: Seed of the grass's bumps.
        slope_start_m: Level ground ahead of the start before each slope begins, m.
        record_dt: Recording interval, s.
        stop_on_fall: End each walk at its first fall (a study's evaluations).
    """

    body: str = "cat"
    grounds: tuple[str, ...] = GROUNDS
    slope_deg: float = param(20.0, unit="deg", low=0.0, high=45.0, low_open=True)
    duration: float = param(60.0, unit="s", low=0.0, high=3600.0, low_open=True)
    warmup_s: float = param(1.0, unit="s", low=0.0)
    target_speed_m_s: float = param(0.5, unit="m/s", low=0.0, low_open=True)
    spinal_file: str = ""
    spinal: CatSpinalParams = field(default_factory=cat_walk.default_spinal)
    muscle_strength: float = param(1.0, low=0.0, high=10.0, low_open=True)
    grass_seed: int = param(0, low=0, integer=True)
    slope_start_m: float = param(1.0, unit="m", low=0.0, high=100.0, low_open=True)
    record_dt: float = param(0.01, unit="s", low=cat_walk.CONTROL_DT, high=1.0)
    stop_on_fall: bool = False

    def __post_init__(self) -> None:
        try:
            check_fields(self)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        if not self.grounds:
            raise ConfigError(f"grounds = {self.grounds!r}: expected one or more of "
                              f"{', '.join(GROUNDS)}")
        for ground in self.grounds:
            if ground not in GROUNDS:
                raise ConfigError(f"grounds = {self.grounds!r}: {ground!r} is not a ground; "
                                  f"expected some of {', '.join(GROUNDS)}")
        if len(set(self.grounds)) != len(self.grounds):
            raise ConfigError(f"grounds = {self.grounds!r}: expected each ground once")
        for ground in self.grounds:  # every walk's checks, before anything runs
            self.walk(ground)

    def walk(self, ground: str) -> CatWalkConfig:
        """The ``cat-walk-v1`` config of the walk on ``ground``."""
        return CatWalkConfig(
            body=self.body, slope_deg=self.slope_deg, duration=self.duration,
            warmup_s=self.warmup_s, target_distance_m=self.target_speed_m_s * self.duration,
            spinal_file=self.spinal_file, spinal=self.spinal,
            muscle_strength=self.muscle_strength, grass_seed=self.grass_seed,
            slope_start_m=self.slope_start_m,
            record_dt=self.record_dt, stop_on_fall=self.stop_on_fall, **_TERRAIN[ground])


@dataclass
class GroundsResult:
    """What :func:`evaluate` gives: each ground's walk, and the summed-up metrics.

    Attributes:
        config: The config.
        seed: The seed every walk used.
        walks: Each ground's ``cat-walk-v1`` result, in the config's order (those walked
            before a Ctrl-C, and the one it stopped).
        metrics: The metrics.
    """

    config: CatGroundsConfig
    seed: int
    walks: dict[str, cat_walk.WalkResult]
    metrics: CatGroundsMetrics


def prepare(config: CatGroundsConfig) -> dict[str, PreparedCatWalk]:
    """Build and check every ground's walk (raises ConfigError on bad input)."""
    return {ground: cat_walk.prepare(config.walk(ground)) for ground in config.grounds}


def simulate(config: CatGroundsConfig, prepared: dict[str, PreparedCatWalk], seed: int,
             progress: Callable[[int], None] | None = None) -> GroundsResult:
    """Walk every prepared ground in turn.

    A Ctrl-C ends the walk under way, and no later one starts.
    """
    walks: dict[str, cat_walk.WalkResult] = {}
    for ground, walk in prepared.items():
        if interrupted():
            break
        walks[ground] = cat_walk.simulate(walk, seed, progress=progress)
    metrics = grounds_metrics({g: w.metrics.as_dict() for g, w in walks.items()}, seed,
                              config.duration, config.target_speed_m_s * config.duration)
    return GroundsResult(config, seed, walks,
                         dataclasses.replace(metrics, interrupted=interrupted()))


def evaluate(config: CatGroundsConfig, seed: int = 0) -> GroundsResult:
    """Walk every ground in memory: config and seed in, walks and metrics out.

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    seed = check_seed(seed)
    return simulate(config, prepare(config), seed)


def report(result: GroundsResult, out_dir: Path | str) -> dict[str, Any]:
    """Write each ground's report and the summed-up metrics; the metrics.

    Each ground's ``cat-walk-v1`` report goes into ``out_dir/{ground}``, the metrics of
    them all into ``out_dir/metrics.json``.
    """
    from locomotor.experiments.output import run_ending, start_run
    from locomotor.experiments.shape import write_metrics

    folder = start_run(out_dir, result.config, result.seed)
    for ground, walk in result.walks.items():
        cat_walk.report(walk, folder / ground)
    return write_metrics(folder, result.metrics.ended(**run_ending([])))


def run(config: CatGroundsConfig, options: RunOptions) -> dict[str, Any]:
    """Walk every ground and write the outputs: everything is checked before a walk starts."""
    from locomotor.experiments.output import ProgressBar

    check_seed(options.seed)
    prepared = prepare(config)
    rates = next(iter(prepared.values())).loop.rates
    steps = rates.control_steps(config.duration) * len(prepared)
    with ProgressBar(steps, enabled=options.progress, step_s=rates.control_dt) as bar:
        result = simulate(config, prepared, options.seed, progress=bar.update)
    return report(result, options.out_dir)
