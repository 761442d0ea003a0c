"""Experiment ``hopper-qlearn-v1``: the hopper learns a hip frequency per leg step over blocks.

The paper's section 2.2.2 (eqs. 2.2-2.3, figs. 2.3-2.4). The hopper
(:func:`~locomotor.bodies.hopper.paper_hopper`) starts standing before a row of blocks of
random heights and lengths (:class:`~locomotor.worlds.blocks.BlockTerrain`, from
``terrain.seed``). Each trial hops until ``goal_steps`` leg steps have succeeded or one
fails (:mod:`locomotor.learn.hop_trial`); the frequency of every step is chosen from the
discrete set ``frequencies`` by a Q table over (step, frequency)
(:mod:`locomotor.learn.qlearning`), which learns from the trial's delayed reward: -5 at
the failed step, the final distance at every other. ``learner=random`` draws every
frequency at random instead and learns nothing (the random-search baseline). The best
single frequency of the set, held for the whole trial, is measured too (one trial each).

Every trial is logged to ``trials.jsonl`` as it ends: started again into the same folder
with the same config and seed, a killed campaign resumes where it stopped, its table
rebuilt from the log (:mod:`locomotor.learn.hop_campaign`). ``q_table=PATH`` starts from a
saved table (``q_table.npz`` of an earlier run) instead of zeros.

Outputs: ``config.json``, ``metrics.json`` (steps per trial, the first trial that reached
the goal, the best trial and its sequence, the fixed-frequency baseline),
``trials.jsonl``, ``q_table.npz``, ``best_sequence.json`` (what ``hopper-replay-v1``
replays), ``learning_curve.png`` (steps per trial, fig. 2.4's count) and
``policy_tiles.png`` (each trial's frequency per leg step, fig. 2.4's tiles).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from locomotor.bodies.hopper import HOPPER_PRESETS
from locomotor.control.hip_oscillator import check_frequencies
from locomotor.experiments import resume
from locomotor.experiments.checks import check_seed, check_tree, checked_config
from locomotor.experiments.config import ConfigError, to_jsonable
from locomotor.experiments.hopper_sweep import check_hopper_body
from locomotor.experiments.output import ProgressBar, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import write_metrics
from locomotor.learn.hop_campaign import LEARNERS, HopCampaignSummary, run_hop_campaign
from locomotor.learn.hop_trial import (
    DEFAULT_AMPLITUDE,
    DEFAULT_FREQUENCIES,
    DEFAULT_OFFSET,
    HopTrial,
)
from locomotor.learn.qlearning import QLearningParams, QTable
from locomotor.metrics import Metrics, metric
from locomotor.parameters import param
from locomotor.worlds.blocks import BlockTerrain

EXPERIMENT_ID = "hopper-qlearn-v1"

NOT_IN_TRIALS = ("trials",)
"""Config keys no trial depends on: a log resumes under another value of them."""


@dataclass(frozen=True)
class HopSetup:
    """The hopper, its hip drive and its terrain: what a trial and a replay share.

    Attributes:
        body: Hopper preset (``paper``; a preset must measure its foot's clearance).
        amplitude: Hip oscillation amplitude A, rad.
        offset: Hip oscillation offset B, rad (positive: foot forward).
        goal_steps: Successful leg steps that end a trial as a success.
        min_stride: Least forward travel of a successful leg step, m.
        max_step_s: Longest a leg step may last before it fails, s.
        terrain: The blocks (``terrain.seed`` picks them).
    """

    body: str = "paper"
    amplitude: float = param(DEFAULT_AMPLITUDE, unit="rad", low=0.0, high=1.0, low_open=True)
    offset: float = param(DEFAULT_OFFSET, unit="rad", low=-0.5, high=0.5)
    goal_steps: int = param(12, low=1, high=1000, integer=True)
    min_stride: float = param(0.02, unit="m", low=0.0)
    max_step_s: float = param(1.0, unit="s", low=0.0, low_open=True)
    terrain: BlockTerrain = field(default_factory=BlockTerrain)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field (on construction and by the run).

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_hopper_body(self.body)
        check_tree(self, {"terrain": BlockTerrain})

    def build_trial(self) -> HopTrial:
        """The hopper on its terrain, ready to run trials."""
        return HopTrial(HOPPER_PRESETS[self.body](), self.terrain, self.amplitude, self.offset,
                        goal_steps=self.goal_steps, min_stride=self.min_stride,
                        max_step_s=self.max_step_s)


def setup_of(config: HopSetup) -> dict[str, Any]:
    """The hopper and terrain keys of a config, as JSON (what a sequence file records)."""
    return json.loads(json.dumps({f.name: to_jsonable(getattr(config, f.name))
                                  for f in fields(HopSetup)}))


@dataclass(frozen=True)
class HopperQLearnConfig(HopSetup):
    """Config of ``hopper-qlearn-v1`` (the hopper and terrain: :class:`HopSetup`).

    Attributes:
        frequencies: The discrete frequency set, Hz.
        learner: ``qlearning``, or ``random`` (the random-search baseline).
        trials: Trials in the campaign.
        alpha: Learning rate.
        gamma: Discount of the next step's value.
        epsilon: Chance of a random frequency at a step.
        failure_reward: Reward of the failed step (the paper's -5).
        q_table: A saved table (``q_table.npz``) to start from, or ``"none"`` for zeros.
    """

    frequencies: tuple[float, ...] = param(DEFAULT_FREQUENCIES, unit="Hz", low=0.0,
                                           low_open=True)
    learner: str = "qlearning"
    trials: int = param(500, low=1, high=1_000_000, integer=True)
    alpha: float = param(0.5, low=0.0, high=1.0, low_open=True)
    gamma: float = param(0.9, low=0.0, high=1.0)
    epsilon: float = param(0.1, low=0.0, high=1.0)
    failure_reward: float = param(-5.0, low=-1e6, high=1e6)
    q_table: str = "none"

    def validate(self) -> None:
        """Check every field, the frequency set and a table to start from."""
        super().validate()
        try:
            check_frequencies("frequencies", self.frequencies)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        if len(set(self.frequencies)) != len(self.frequencies):
            raise ConfigError(f"frequencies = {self.frequencies!r}: expected each frequency "
                              "once")
        if self.learner not in LEARNERS:
            raise ConfigError(f"learner = {self.learner!r}: expected one of "
                              f"{', '.join(LEARNERS)}")
        try:
            self.params()
        except ValueError as error:
            raise ConfigError(str(error)) from None
        if self.q_table != "none":
            self.table()  # a table of another shape is refused before anything runs

    def params(self) -> QLearningParams:
        """The learning rate, discount, exploration and failure reward."""
        return QLearningParams(self.alpha, self.gamma, self.epsilon, self.failure_reward)

    def table(self) -> QTable:
        """The table a campaign starts from: zeros, or the saved one.

        Raises:
            ConfigError: The saved table cannot be read, or has another shape or frequency
                set than this config's.
        """
        table = QTable(self.goal_steps, self.frequencies, self.params())
        if self.q_table != "none":
            try:
                table.load(self.q_table)
            except (OSError, KeyError, ValueError) as error:
                raise ConfigError(f"q_table = {self.q_table!r}: {error}") from None
        return table


@dataclass(frozen=True, kw_only=True)
class HopperQLearnMetrics(Metrics):
    """What ``hopper-qlearn-v1`` measures (``metrics.json``).

    Attributes:
        experiment: The experiment's id.
        learner: ``qlearning`` or ``random``.
        terrain_seed: The terrain's seed.
        seed: The campaign's seed.
        trials: Trials in the campaign.
        goal_steps: Leg steps a trial needs to succeed.
        steps_per_trial: Successful leg steps of each trial (the learning curve).
        first_goal_trial: First trial (from 0) that reached the goal; None if none did.
        trials_to_goal: Trials run until the goal was first reached (first_goal_trial + 1);
            None if it never was.
        best_trial: The trial with the most steps (then the farthest, the earliest).
        best_steps: Its successful steps.
        best_distance_m: Its final distance.
        best_sequence_hz: Its frequency per leg step.
        best_failure: Why it stopped (None: it reached the goal).
        greedy_steps: Steps of the table's greedy policy after the last trial (no
            exploration): what the table alone has learned.
        greedy_sequence_hz: That policy's frequency per leg step, for the steps it began.
        fixed_best_steps: Most steps any single frequency of the set reaches held alone.
        fixed_best_hz: That frequency (the lowest of ties).
        fixed_steps: Steps of each single frequency, keyed by it in Hz.
        sim_seconds: Simulated time of all the campaign's trials, s.
        wall_seconds: Wall-clock time of this call, s.
    """

    experiment: str = metric()
    learner: str = metric()
    terrain_seed: int = metric()
    seed: int = metric()
    trials: int = metric()
    goal_steps: int = metric()
    steps_per_trial: list[int] = metric(unit="steps")
    first_goal_trial: int | None = metric()
    trials_to_goal: int | None = metric(better="lower")
    best_trial: int = metric()
    best_steps: int = metric(unit="steps", better="higher")
    best_distance_m: float = metric(unit="m", better="higher")
    best_sequence_hz: list[float] = metric(unit="Hz")
    best_failure: str | None = metric()
    greedy_steps: int = metric(unit="steps", better="higher")
    greedy_sequence_hz: list[float] = metric(unit="Hz")
    fixed_best_steps: int = metric(unit="steps")
    fixed_best_hz: float = metric(unit="Hz")
    fixed_steps: dict[str, int] = metric(unit="steps")
    sim_seconds: float = metric(unit="s")
    wall_seconds: float = metric(unit="s")


@dataclass(frozen=True, eq=False)
class HopperQLearnResult:
    """What :func:`evaluate` produced (nothing of it on disk but the log it was given).

    Attributes:
        config: The config.
        seed: The campaign's seed.
        summary: The campaign's trials.
        table: The Q table after the last trial.
        metrics: The metrics.
    """

    config: HopperQLearnConfig
    seed: int
    summary: HopCampaignSummary
    table: QTable
    metrics: HopperQLearnMetrics


def fixed_frequency_steps(trial: HopTrial, frequencies: tuple[float, ...]) -> dict[str, int]:
    """Steps each single frequency reaches, held for the whole trial, keyed in Hz."""
    return {f"{f:.3f}": trial.run([f]).steps for f in frequencies}


def evaluate(config: HopperQLearnConfig, seed: int = 0, bar: ProgressBar | None = None,
             log: Path | None = None) -> HopperQLearnResult:
    """Run the campaign (in memory, or resuming and appending to ``log``) and measure it.

    Raises:
        ConfigError: On a bad config or seed, before any trial runs.
    """
    checked_config(config, HopperQLearnConfig)
    check_seed(seed)
    table = config.table()
    trial = config.build_trial()
    started = time.perf_counter()
    bar = bar if bar is not None else ProgressBar(config.trials, False, unit="trial")
    summary = run_hop_campaign(trial, table, config.learner, config.trials, seed, log,
                               on_trial=lambda: bar.update(1))
    sim_seconds = sum(r["sim_seconds"] for r in summary.trials)
    greedy = trial.run(lambda step: float(table.frequencies[table.greedy()[step]]))
    fixed = fixed_frequency_steps(trial, config.frequencies)
    fixed_best = max(fixed, key=lambda key: (fixed[key], -float(key)))
    best = summary.trials[summary.best]
    metrics = HopperQLearnMetrics(
        experiment=EXPERIMENT_ID, learner=config.learner, terrain_seed=config.terrain.seed,
        seed=seed, trials=len(summary.trials), goal_steps=config.goal_steps,
        steps_per_trial=[r["steps"] for r in summary.trials],
        first_goal_trial=summary.first_goal,
        trials_to_goal=None if summary.first_goal is None else summary.first_goal + 1,
        best_trial=summary.best, best_steps=best["steps"], best_distance_m=best["distance_m"],
        best_sequence_hz=best["frequencies_hz"], best_failure=best["failure"],
        greedy_steps=greedy.steps, greedy_sequence_hz=list(greedy.frequencies),
        fixed_best_steps=fixed[fixed_best], fixed_best_hz=float(fixed_best),
        fixed_steps=fixed, sim_seconds=sim_seconds,
        wall_seconds=time.perf_counter() - started)
    return HopperQLearnResult(config, seed, summary, table, metrics)


def best_sequence_record(result: HopperQLearnResult) -> dict[str, Any]:
    """``best_sequence.json``: the best trial's frequencies and what they reached."""
    best = result.summary.trials[result.summary.best]
    return {"experiment": EXPERIMENT_ID, "trial": best["trial"],
            "frequencies_hz": best["frequencies_hz"], "steps": best["steps"],
            "distance_m": best["distance_m"], "failure": best["failure"],
            "setup": setup_of(result.config)}


def report(result: HopperQLearnResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the table, the best sequence, the plots and ``metrics.json``; the metrics."""
    from locomotor.analysis.hop_learning_plots import plot_learning_curve, plot_policy_tiles

    folder = Path(out_dir)
    if not (folder / "config.json").exists():
        folder = start_run(folder, result.config, result.seed)
    log = folder / "trials.jsonl"
    if not log.exists():  # an in-memory campaign: its log is written now, whole
        log.write_text("".join(json.dumps(r) + "\n" for r in result.summary.trials))
    result.table.save(folder / "q_table.npz")
    (folder / "best_sequence.json").write_text(
        json.dumps(best_sequence_record(result), indent=2) + "\n")
    plot_learning_curve(result.metrics.steps_per_trial, result.config.goal_steps,
                        folder / "learning_curve.png")
    plot_policy_tiles(result.summary.trials, result.config.frequencies,
                      folder / "policy_tiles.png")
    return write_metrics(folder, result.metrics)


def run(config: HopperQLearnConfig, options: RunOptions) -> dict[str, Any]:
    """Run (or resume) ``hopper-qlearn-v1``; every trial is logged as it ends."""
    return resume.run_campaign(config, options, EXPERIMENT_ID, NOT_IN_TRIALS,
                               lambda: checked_config(config, HopperQLearnConfig),
                               evaluate, report)
