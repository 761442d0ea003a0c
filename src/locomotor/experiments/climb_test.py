"""Experiment ``climb-test-v1``: the fly climbs a step with a learned memory, or without one.

``memory=DIR`` (the ``memory/`` folder of a ``climb-learn-v1`` run, or
``builtin:0.9mm``, the memory shipped with the package) proposes each phase's parameter
values for the step's height and they replace the RFG: every phase gets one attempt with
them (no search, no re-test). A climb counts only if the walker then stays on the step,
upright, for ``hold_cycles`` step cycles. ``memory=none`` is the baseline: the walker
keeps its walking parameters in every phase. A memory that cannot be read (a malformed
``memory.json``) is refused by the config's check, before anything is written. Each of
``trials`` trials starts from a random position and a random CPG state (child ``i`` of
``numpy.random.SeedSequence(seed)``). Progress counts trials.

Outputs: ``config.json``, ``metrics.json`` (climbs out of trials, per trial how far it got,
the values used), ``trials.jsonl``, ``trajectories.png`` (the centre of mass and the leg
tips of the first climbing trial, or of the first trial, the paper's fig. 11, with a marker
where each phase ends) and ``joint_traces.png`` (its left legs' joints, each phase shaded,
fig. 8).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from locomotor.experiments.checks import count_fields
from locomotor.experiments.climb_learn import ClimbSetup, build_trial, trial_heartbeat
from locomotor.experiments.climb_plots import plot_joint_traces, plot_trajectories, trace_recorder
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.output import ProgressBar, stage, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.learn.campaign import trial_record
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase
from locomotor.learn.memory import ClimbMemory, load_memory


@dataclass(frozen=True)
class ClimbTestConfig(ClimbSetup):
    """Config of ``climb-test-v1`` (the step and attempts: :class:`ClimbSetup`).

    Attributes:
        memory: Folder of a learned memory, ``"builtin:0.9mm"`` for the shipped one, or
            ``"none"`` for the unadapted walker.
        trials: Randomised test trials.
    """

    memory: str = "none"
    trials: int = 20

    def __post_init__(self) -> None:
        super().__post_init__()
        count_fields(self, ("trials",))
        if self.memory != "none":
            try:
                memory = load_memory(self.memory)
                memory.values(self.step_height)  # the height must be one it can take
            except ValueError as error:
                raise ConfigError(f"memory: {error}") from None

    def load(self) -> ClimbMemory | None:
        """The memory, or None for the baseline."""
        return None if self.memory == "none" else load_memory(self.memory)


def run(config: ClimbTestConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``climb-test-v1``."""
    from locomotor.experiments.output import finish_run

    memory = config.load()
    proposals = memory.values(config.step_height) if memory is not None else None
    trial = build_trial(config, max_events=3, retest=False)
    out_dir = start_run(options.out_dir, config, options.seed)

    def choose(phase: ClimbPhase, rfg: Any) -> np.ndarray:
        # The memory's values; without one, the walking values (no change at all).
        return proposals[phase] if proposals is not None else rfg.start

    records, traces = [], []
    started = time.perf_counter()
    children = np.random.SeedSequence(options.seed).spawn(config.trials)
    with ProgressBar(config.trials, options.progress, unit="trial") as bar:
        for index, child in enumerate(children):
            rng = np.random.default_rng(child)
            offset = float(rng.uniform(-config.start_spread, config.start_spread))
            rows: list[np.ndarray] = []
            result = trial.run(rng, choose, offset,
                               trial_heartbeat(bar, trace_recorder(trial, rows)))
            records.append(trial_record(index, offset, result))
            traces.append(np.array(rows))
            bar.update(1)
    wall = time.perf_counter() - started
    (out_dir / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    climbs = sum(r["climbed"] for r in records)
    metrics = json_clean({
        "memory": config.memory,
        "step_height_m": config.step_height,
        "trials": config.trials,
        "climbs": climbs,
        "success_rate": climbs / config.trials,
        "furthest_phase_per_trial": [r["reached_phase"] for r in records],
        "values_used": None if proposals is None else {
            p.name: float(v) for phase, params in CLIMB_PARAMETERS.items()
            for p, v in zip(params, proposals[phase], strict=True)},
        "wall_seconds": wall,
        "sim_seconds_total": sum(r["sim_seconds"] for r in records),
    })
    shown = next((i for i, r in enumerate(records) if r["climbed"]), 0)
    edge, height = config.step_distance, config.step_height
    title = f"trial {shown}: {'climbed' if records[shown]['climbed'] else 'did not climb'}"
    with stage("writing the plots"):
        plot_trajectories(traces[shown], [edge - 3e-3, edge, edge, edge + 5e-3],
                          [0.0, 0.0, height, height], title, out_dir / "trajectories.png")
        plot_joint_traces(traces[shown], title, out_dir / "joint_traces.png")
    return finish_run(out_dir, metrics, None, [])
