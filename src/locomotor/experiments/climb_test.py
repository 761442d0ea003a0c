"""Experiment ``climb-test-v1``: the fly climbs a step with a learned memory, or without one.

``memory=DIR`` (the ``memory/`` folder of a ``climb-learn-v1`` run) proposes each phase's
parameter values for the step's height and they replace the RFG: every phase gets one
attempt with them (no search, no re-test). ``memory=none`` is the baseline: the walker
keeps its walking parameters in every phase. Each of ``trials`` trials starts from a random
position and a random CPG state (child ``i`` of ``numpy.random.SeedSequence(seed)``).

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
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.bodies.legs import LEG_NAMES
from locomotor.experiments.climb_learn import ClimbSetup, _count, build_trial
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.learn.campaign import trial_record
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase
from locomotor.learn.memory import ClimbMemory, load_memory


@dataclass(frozen=True)
class ClimbTestConfig(ClimbSetup):
    """Config of ``climb-test-v1`` (the step and attempts: :class:`ClimbSetup`).

    Attributes:
        memory: Folder of a learned memory, or ``"none"`` for the unadapted walker.
        trials: Randomised test trials.
    """

    memory: str = "none"
    trials: int = 20

    def __post_init__(self) -> None:
        super().__post_init__()
        _count(self, "trials")
        if self.memory != "none":
            try:
                memory = load_memory(Path(self.memory))
                memory.values(self.step_height)  # the height must be one it can take
            except ValueError as error:
                raise ConfigError(f"memory: {error}") from None

    def load(self) -> ClimbMemory | None:
        """The memory, or None for the baseline."""
        return None if self.memory == "none" else load_memory(Path(self.memory))


def run(config: ClimbTestConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``climb-test-v1``."""
    import matplotlib.pyplot as plt

    from locomotor.experiments.output import finish_run

    memory = config.load()
    proposals = memory.values(config.step_height) if memory is not None else None
    trial = build_trial(config, max_events=3, retest=False)
    out_dir = start_run(options.out_dir, config, options.seed)

    def choose(phase: ClimbPhase, rfg: Any) -> np.ndarray:
        # The memory's values; without one, the walking values (no change at all).
        return proposals[phase] if proposals is not None else rfg.start

    sensor, records, traces = trial.sensor, [], []
    started = time.perf_counter()
    children = np.random.SeedSequence(options.seed).spawn(config.trials)
    for index, child in enumerate(children):
        rng = np.random.default_rng(child)
        offset = float(rng.uniform(-config.start_spread, config.start_spread))
        trace: list[np.ndarray] = []

        def on_step(data: mujoco.MjData, phase: ClimbPhase, trace=trace) -> None:
            feet = [sensor.foot_position(data, leg) for leg in LEG_NAMES]
            com = data.subtree_com[trial.loop.index.root_body] * trial.loop.units.length
            joints = data.qpos[trial.loop.index.joint_qpos]
            trace.append(np.concatenate([[data.time, phase], com, *feet, joints]))

        result = trial.run(rng, choose, offset, on_step)
        records.append(trial_record(index, offset, result))
        traces.append(np.array(trace))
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
    data = traces[shown]
    figure, ax = plt.subplots(figsize=(9, 4))
    ax.plot(data[:, 2] * 1e3, data[:, 4] * 1e3, "k", lw=2, label="centre of mass")
    for leg, name in enumerate(LEG_NAMES):
        ax.plot(data[:, 5 + 3 * leg] * 1e3, data[:, 7 + 3 * leg] * 1e3, lw=0.8, label=name)
    ends = np.flatnonzero(np.diff(data[:, 1]) > 0) + 1
    ax.plot(data[ends, 2] * 1e3, data[ends, 4] * 1e3, "r*", ms=12, label="phase done")
    edge = config.step_distance
    ax.plot([edge * 1e3 - 3, edge * 1e3, edge * 1e3, edge * 1e3 + 5],
            [0, 0, config.step_height * 1e3, config.step_height * 1e3], color="0.5")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"trial {shown}: {'climbed' if records[shown]['climbed'] else 'did not climb'}")
    ax.legend(fontsize=7, ncol=3)
    figure.tight_layout()
    figure.savefig(out_dir / "trajectories.png", dpi=90)
    plt.close(figure)
    _plot_joint_traces(data, shown, out_dir / "joint_traces.png")
    return finish_run(out_dir, metrics, None, [])


def _plot_joint_traces(data: np.ndarray, shown: int, path: Path) -> None:
    """Left legs' joint angles through the climb, each phase shaded (the paper's fig. 8)."""
    import matplotlib.pyplot as plt

    first_joint = 5 + 3 * len(LEG_NAMES)
    t, phase = data[:, 0] - data[0, 0], data[:, 1]
    figure, axes = plt.subplots(3, 3, figsize=(12, 7), sharex=True)
    colours = {1: "tab:blue", 2: "tab:orange", 3: "tab:green"}
    for column, leg in enumerate(("L1", "L2", "L3")):
        for row, joint in enumerate(("ThC", "CTr", "FTi")):
            ax = axes[row, column]
            ax.plot(t, np.degrees(data[:, first_joint + 3 * LEG_NAMES.index(leg) + row]), "k",
                    lw=0.8)
            for number, colour in colours.items():
                inside = phase == number
                if inside.any():
                    ax.axvspan(t[inside][0], t[inside][-1], color=colour, alpha=0.15,
                               label=f"phase {number}" if (row, column) == (0, 0) else None)
            ax.set_title(f"{leg} {joint}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f"trial {shown}: joint angles (deg)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
