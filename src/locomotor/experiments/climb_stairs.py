"""Experiment ``climb-stairs-v1``: the fly climbs a flight of steps with a learned memory.

The stairs of the paper's fig. 13: risers of 1.3, 1.1 and 0.9 mm (each added to the level
before), ``tread`` apart. For each stair in turn the memory (``memory=DIR``, from
``climb-learn-v1``) proposes the three phases' parameter values for that riser's height, one
attempt each (no RFG); the walker then walks on towards the next one. A trial climbs the
flight when the hind feet stand on the last stair. Each of ``trials`` trials starts from a
random position and CPG state (child ``i`` of ``numpy.random.SeedSequence(seed)``).

Outputs: ``config.json``, ``metrics.json`` (flights climbed out of trials, stairs climbed per
trial, per stair how often it was climbed) and ``trajectories.png`` (centre of mass and leg
tips of the first climbing trial, or of the first trial).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.bodies.hexapod import preset
from locomotor.bodies.legs import LEG_NAMES
from locomotor.experiments.checks import positive_fields
from locomotor.experiments.climb_learn import _count
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.hexapod_cpg import HexapodCpgConfig, build_walker
from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.learn.climb_trial import ClimbTrial, TrialConfig
from locomotor.learn.climbing import ClimbPhase, ClimbSensor, StepEdge
from locomotor.learn.memory import load_memory
from locomotor.sim.loop import hexapod_loop
from locomotor.sim.model import build_hexapod_model
from locomotor.worlds.terrain import StairsWorld


@dataclass(frozen=True)
class ClimbStairsConfig:
    """Config of ``climb-stairs-v1``.

    Attributes:
        memory: Folder of a learned memory (required).
        heights: Riser heights, first to last, m (the paper's 1.3, 1.1, 0.9 mm).
        tread: Distance from one edge to the next, m.
        step_distance: Nominal distance of the first edge ahead of the start, m.
        start_spread: Start positions vary uniformly within this of the nominal one, m.
        approach_distance: Front feet this near an edge end its approach, m.
        com_margin: The centre of mass this far past an edge ends its phase 2, m.
        attempt_cycles: Step cycles each phase has to reach its event.
        transition_cycles: Step cycles a parameter move takes.
        trials: Randomised trials.
    """

    memory: str = ""
    heights: tuple[float, ...] = (1.3e-3, 1.1e-3, 0.9e-3)
    tread: float = 12e-3
    step_distance: float = 11e-3
    start_spread: float = 1.6e-3
    approach_distance: float = 0.8e-3
    com_margin: float = 1e-4
    attempt_cycles: float = 8.0
    transition_cycles: float = 0.5
    trials: int = 20

    def __post_init__(self) -> None:
        positive_fields(self, ("tread", "step_distance", "approach_distance", "com_margin",
                               "attempt_cycles", "transition_cycles"))
        _count(self, "trials")
        if not self.heights or not all(isinstance(h, int | float) and math.isfinite(h) and h > 0
                                       for h in self.heights):
            raise ConfigError(f"heights = {self.heights!r}: expected riser heights > 0 m")
        if not (math.isfinite(self.start_spread)
                and 0 <= self.start_spread < self.step_distance - self.approach_distance):
            raise ConfigError(f"start_spread = {self.start_spread!r}: expected >= 0 and less "
                              f"than step_distance - approach_distance")
        if not self.memory:
            return  # checked by run(): the default config has no memory yet
        try:
            memory = load_memory(Path(self.memory))
            for height in self.heights:
                memory.values(height)
        except ValueError as error:
            raise ConfigError(f"memory: {error}") from None


def run(config: ClimbStairsConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``climb-stairs-v1``."""
    import matplotlib.pyplot as plt

    from locomotor.experiments.output import finish_run

    if not config.memory:
        raise ConfigError("memory = '': expected the memory folder of a climb-learn-v1 run "
                          "(its memory/ subfolder), e.g. --set memory=runs/learn/memory")
    memory = load_memory(Path(config.memory))
    walker_config = HexapodCpgConfig().resolved()
    spec = preset("fly")
    world = StairsWorld(heights=tuple(config.heights), distance=config.step_distance,
                        tread=config.tread, width=20 * spec.body_length,
                        size=40 * spec.body_length)
    hexapod = build_hexapod_model(spec, world, walker_config.physics_dt)
    loop = hexapod_loop(hexapod, walker_config.rates(), build_walker(walker_config),
                        contact_threshold_bw=walker_config.contact_threshold_bw)
    levels = np.cumsum(config.heights)
    sensors = [ClimbSensor(loop.model, loop.index, loop.units,
                           StepEdge(config.step_distance + k * config.tread, float(level),
                                    config.approach_distance, config.com_margin))
               for k, level in enumerate(levels)]
    settings = TrialConfig(period_s=walker_config.period_s,  # type: ignore[arg-type]
                           attempt_cycles=config.attempt_cycles,
                           transition_cycles=config.transition_cycles, max_events=3,
                           retest=False)
    trial = ClimbTrial(loop, sensors[0], settings)
    proposals = [memory.values(h) for h in config.heights]
    out_dir = start_run(options.out_dir, config, options.seed)
    started = time.perf_counter()
    stairs_climbed, traces = [], []
    for child in np.random.SeedSequence(options.seed).spawn(config.trials):
        rng = np.random.default_rng(child)
        offset = float(rng.uniform(-config.start_spread, config.start_spread))
        trace: list[np.ndarray] = []
        climbed = 0
        for k, sensor in enumerate(sensors):
            trial.sensor = sensor

            def on_step(data: mujoco.MjData, phase: ClimbPhase, k=k, trace=trace) -> None:
                feet = [sensors[0].foot_position(data, leg) for leg in LEG_NAMES]
                com = data.subtree_com[loop.index.root_body] * loop.units.length
                trace.append(np.concatenate([[data.time, 4 * k + phase], com, *feet]))

            result = trial.run(rng, lambda phase, rfg, k=k: proposals[k][phase], offset,
                               on_step, reset=(k == 0))
            if not result.climbed:
                break
            climbed += 1
        stairs_climbed.append(climbed)
        traces.append(np.array(trace))
    wall = time.perf_counter() - started
    n = len(config.heights)
    metrics = json_clean({
        "memory": config.memory,
        "heights_m": list(config.heights),
        "trials": config.trials,
        "flights_climbed": sum(c == n for c in stairs_climbed),
        "stairs_climbed_per_trial": stairs_climbed,
        "climbed_per_stair": [sum(c > k for c in stairs_climbed) for k in range(n)],
        "wall_seconds": wall,
    })
    shown = next((i for i, c in enumerate(stairs_climbed) if c == n), 0)
    data = traces[shown]
    figure, ax = plt.subplots(figsize=(10, 4))
    ax.plot(data[:, 2] * 1e3, data[:, 4] * 1e3, "k", lw=2, label="centre of mass")
    for leg, name in enumerate(LEG_NAMES):
        ax.plot(data[:, 5 + 3 * leg] * 1e3, data[:, 7 + 3 * leg] * 1e3, lw=0.8, label=name)
    edges = [config.step_distance + k * config.tread for k in range(n)]
    xs, zs = [edges[0] - 3e-3], [0.0]
    for edge, low, high in zip(edges, np.r_[0.0, levels[:-1]], levels, strict=True):
        xs += [edge, edge]
        zs += [low, high]
    xs.append(edges[-1] + config.tread)
    zs.append(levels[-1])
    ax.plot(np.array(xs) * 1e3, np.array(zs) * 1e3, color="0.5")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"trial {shown}: {stairs_climbed[shown]} of {n} stairs")
    ax.legend(fontsize=7, ncol=3)
    figure.tight_layout()
    figure.savefig(out_dir / "trajectories.png", dpi=90)
    plt.close(figure)
    return finish_run(out_dir, metrics, None, [])
