"""Experiment ``hopper-replay-v1``: replay a learned frequency sequence over its terrain.

``sequence=PATH`` names the ``best_sequence.json`` of a ``hopper-qlearn-v1`` run (or
``builtin:terrain-0``, the sequence shipped with the package, learned on terrain seed 0):
its frequencies are replayed, one per leg step, on the hopper and terrain that file records
(the replay's own hopper and terrain keys must equal them, or the replay is refused, naming
each difference). Nothing in a trial is random, so the replay reaches the logged distance
bit for bit; ``metrics.json`` says whether it did.

Outputs: ``config.json``, ``metrics.json``, ``trace.npz`` (trunk and foot paths, hip target,
every control step), ``replay.png`` (the paths over the blocks) and, with ``--video``,
``video.mp4``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.experiments import resume
from locomotor.experiments.checks import check_seed, checked_config
from locomotor.experiments.config import ConfigError
from locomotor.experiments.hopper_qlearn import HopSetup, setup_of
from locomotor.experiments.output import attach_video, finish_run, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.learn.hop_trial import HopTrialResult
from locomotor.metrics import Metrics, metric

EXPERIMENT_ID = "hopper-replay-v1"

BUILTIN = {"builtin:terrain-0": "terrain0_best_sequence.json"}
"""Sequences shipped in ``locomotor/data/hopper_sequences/``."""

VIDEO_FPS = 50.0
"""Frames per simulated second of the replay's video."""


def sequence_path(name: str) -> Path:
    """The file a ``sequence`` value names (a shipped one, or a path)."""
    if name in BUILTIN:
        return Path(str(resources.files("locomotor.data") / "hopper_sequences" / BUILTIN[name]))
    return Path(name)


def read_sequence(name: str) -> dict[str, Any]:
    """A ``best_sequence.json`` read and checked.

    Raises:
        ConfigError: Naming the file and what was expected.
    """
    path = sequence_path(name)
    expected = ("expected the best_sequence.json of a hopper-qlearn-v1 run (frequencies_hz, "
                f"setup, distance_m, steps), or one of {', '.join(BUILTIN)}")
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(f"sequence = {name!r}: cannot be read ({error}); {expected}"
                          ) from None
    if not (isinstance(saved, dict) and isinstance(saved.get("frequencies_hz"), list)
            and saved["frequencies_hz"] and isinstance(saved.get("setup"), dict)
            and "distance_m" in saved and "steps" in saved):
        raise ConfigError(f"sequence = {name!r}: {path} holds no sequence; {expected}")
    return saved


@dataclass(frozen=True)
class HopperReplayConfig(HopSetup):
    """Config of ``hopper-replay-v1`` (the hopper and terrain: :class:`HopSetup`).

    Attributes:
        sequence: A ``best_sequence.json``, or ``builtin:terrain-0``.
    """

    sequence: str = "builtin:terrain-0"

    def validate(self) -> None:
        """Check every field, and that the sequence was learned on this hopper and terrain."""
        super().validate()
        saved = read_sequence(self.sequence)
        now = json.loads(json.dumps(setup_of(self)))
        differences = resume.config_differences({"config": saved["setup"], "seed": 0},
                                                {"config": now, "seed": 0}, ())
        if differences:
            raise ConfigError(
                f"sequence = {self.sequence!r}: learned on another hopper or terrain "
                f"({'; '.join(differences)}); expected the replay's keys to equal the "
                "sequence's")

    def frequencies(self) -> tuple[float, ...]:
        """The sequence's frequency per leg step, Hz."""
        return tuple(float(f) for f in read_sequence(self.sequence)["frequencies_hz"])


@dataclass(frozen=True, kw_only=True)
class HopperReplayMetrics(Metrics):
    """What ``hopper-replay-v1`` measures (``metrics.json``).

    Attributes:
        experiment: The experiment's id.
        sequence: The sequence replayed.
        frequencies_hz: Its frequency per leg step.
        steps: Successful leg steps of the replay.
        failure: Why it stopped (None: it reached the goal).
        distance_m: Its final distance.
        logged_steps: The steps the sequence's file records.
        logged_distance_m: The distance it records.
        same_as_logged: Whether steps and distance equal the logged ones exactly.
        sim_seconds: Simulated time, s.
    """

    experiment: str = metric()
    sequence: str = metric()
    frequencies_hz: list[float] = metric(unit="Hz")
    steps: int = metric(unit="steps", better="higher")
    failure: str | None = metric()
    distance_m: float = metric(unit="m", better="higher")
    logged_steps: int = metric(unit="steps")
    logged_distance_m: float = metric(unit="m")
    same_as_logged: bool = metric()
    sim_seconds: float = metric(unit="s")


@dataclass(frozen=True, eq=False)
class HopperReplayResult:
    """What :func:`evaluate` produced (nothing on disk).

    Attributes:
        config: The config.
        seed: The seed (recorded; nothing is drawn).
        result: The replayed trial.
        trace: Per control step: time, trunk x and z, foot x and z, hip target.
        edges: The blocks' edges, m.
        heights: The blocks' heights, m.
        metrics: The metrics.
    """

    config: HopperReplayConfig
    seed: int
    result: HopTrialResult
    trace: dict[str, np.ndarray]
    edges: np.ndarray
    heights: np.ndarray
    metrics: HopperReplayMetrics


def evaluate(config: HopperReplayConfig, seed: int = 0, on_step: Any = None
             ) -> HopperReplayResult:
    """Replay the sequence and trace it, in memory.

    Args:
        config: The config.
        seed: Recorded; the replay draws nothing.
        on_step: Also called with the data after every control step (a video's frames).

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    checked_config(config, HopperReplayConfig)
    check_seed(seed)
    saved = read_sequence(config.sequence)
    trial = config.build_trial()
    foot = int(trial.model.index.foot_geom[0])
    trunk = trial.model.index.root_body
    hip = trial.oscillator
    rows: list[tuple[float, ...]] = []

    def trace(data: mujoco.MjData) -> None:
        rows.append((data.time, data.xpos[trunk][0], data.xpos[trunk][2],
                     data.geom_xpos[foot][0], data.geom_xpos[foot][2], hip.target))
        if on_step is not None:
            on_step(data)

    result = trial.run(config.frequencies(), trace)
    table = np.asarray(rows)
    columns = ("time_s", "trunk_x_m", "trunk_z_m", "foot_x_m", "foot_z_m", "hip_target_rad")
    metrics = HopperReplayMetrics(
        experiment=EXPERIMENT_ID, sequence=config.sequence,
        frequencies_hz=list(result.frequencies), steps=result.steps, failure=result.failure,
        distance_m=result.distance, logged_steps=int(saved["steps"]),
        logged_distance_m=float(saved["distance_m"]),
        same_as_logged=(result.steps == saved["steps"]
                        and result.distance == saved["distance_m"]),
        sim_seconds=result.sim_seconds)
    return HopperReplayResult(config, seed, result,
                              {name: table[:, k] for k, name in enumerate(columns)},
                              config.terrain.edges, config.terrain.heights, metrics)


def report(result: HopperReplayResult, out_dir: Path | str, video: Any = None,
           notes: list[str] | None = None) -> dict[str, Any]:
    """Write ``trace.npz``, ``replay.png``, the video and ``metrics.json``; the metrics."""
    from locomotor.analysis.hop_learning_plots import plot_replay

    folder = start_run(out_dir, result.config, result.seed)
    np.savez(folder / "trace.npz", **result.trace)
    t = result.trace
    plot_replay(t["time_s"], t["trunk_x_m"], t["trunk_z_m"], t["foot_x_m"], t["foot_z_m"],
                result.result.touchdown_x, result.edges, result.heights,
                folder / "replay.png")
    return finish_run(folder, result.metrics.as_dict(), video, notes or [])


def run(config: HopperReplayConfig, options: RunOptions) -> dict[str, Any]:
    """Replay, with a video when asked for."""
    checked_config(config, HopperReplayConfig)
    model = config.build_trial().model.model if options.video else None
    video, on_sample, notes = (attach_video(model, VIDEO_FPS, True, full=options.video_full)
                               if model is not None else (None, None, []))
    return report(evaluate(config, options.seed, on_sample), options.out_dir, video, notes)
