"""Experiment ``climb-learn-v1``: the fly's CPG walker searches for a way up a step with the RFG.

A campaign of ``trials`` climbing trials (:mod:`locomotor.learn.climb_trial`) on one step,
each from a random start, logged to ``trials.jsonl`` one trial at a time; a killed run
started again with the same ``--out`` folder, config and seed resumes from its log
(:mod:`locomotor.learn.campaign`) and says from which trial; a folder whose log does not go
with the config and seed (another one, or no ``config.json`` to tell) is refused, naming
what differs. Progress counts trials (a bar on a terminal, a line every few seconds
otherwise, also while a trial runs). Outputs: ``config.json``, ``trials.jsonl``,
``metrics.json`` (trials, climbs, the best climb and its parameters, rewards, times) and the
plots ``reward_distribution.png`` (the paper's fig. 9b: per trial the range and mean of its
events' rewards and its cumulative reward) and ``best_profiles.png`` (the best climb's
parameter moves, fig. 10). The best climb is learned into the mushroom-body memory
``memory/`` (:mod:`locomotor.learn.memory`), which ``climb-test-v1`` and
``climb-stairs-v1`` climb with.

Every success is re-tested from a perturbed start (``retest_offset``, ``retest_phase``,
``retest_joint_noise``) and a climb counts only if the walker then stays on the step,
upright, for ``hold_cycles`` step cycles (:mod:`locomotor.learn.climb_trial`).
"""

from __future__ import annotations

import itertools
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from locomotor.analysis.climb_metrics import (
    ClimbLearnMetrics,
    MemoryMetrics,
    campaign_metrics,
    named_values,
)
from locomotor.analysis.climb_plots import plot_best_profiles, plot_reward_distribution
from locomotor.experiments import resume
from locomotor.experiments.config import ConfigError
from locomotor.experiments.hexapod_cpg import BodyName, HexapodCpgStepConfig, prepare
from locomotor.experiments.output import ProgressBar, run_ending, stage, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import write_metrics
from locomotor.learn.campaign import LogContents, OnStep, run_campaign
from locomotor.learn.climb_trial import ClimbTrial, TrialConfig, TrialParams
from locomotor.learn.climbing import (
    CLIMB_PARAMETERS,
    PARAMETER_NAMES,
    ClimbPhase,
    ClimbSensor,
    StepEdge,
)
from locomotor.learn.memory import ClimbExample, ClimbMemory, load_memory, train_memory
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import interrupted

FLY_BODIES = (BodyName.FLY, BodyName.FLY_NMF)
"""The bodies the climbing experiments take: the paper's step heights are a fly's."""


@dataclass(frozen=True)
class ClimbApproach:
    """Where the walker starts and how each attempt runs, for every climbing experiment.

    Attributes:
        body: The walker's body preset (``fly``, or ``fly-nmf``, NeuroMechFly's proportions).
        step_distance: Nominal distance of the (first) step's edge ahead of the start.
        start_spread: Start positions vary uniformly within this of the nominal one (less
            than ``step_distance - approach_distance``).
        approach_distance: Front feet this near an edge end its approach.
        com_margin: The centre of mass this far past an edge ends its phase 2.
        trial: How each attempt runs, how a success is re-tested and how a climb is held
            (:class:`~locomotor.learn.climb_trial.TrialParams`).
    """

    body: BodyName = BodyName.FLY
    step_distance: float = param(11e-3, unit="m", low=0.0, low_open=True)
    start_spread: float = param(1.6e-3, unit="m", low=0.0)
    approach_distance: float = param(0.8e-3, unit="m", low=0.0, low_open=True)
    com_margin: float = param(1e-4, unit="m", low=0.0, low_open=True)
    trial: TrialParams = field(default_factory=TrialParams)

    def __post_init__(self) -> None:
        check_fields(self)
        if BodyName(self.body) not in FLY_BODIES:
            raise ConfigError(
                f"body = {BodyName(self.body).value!r}: expected a fly body "
                f"({', '.join(b.value for b in FLY_BODIES)}); the steps, the approach and "
                "the memory are sized for the fly")
        room = self.step_distance - self.approach_distance
        if not self.start_spread < room:
            raise ConfigError(f"start_spread = {self.start_spread!r}: expected less than "
                              f"step_distance - approach_distance = {room!r} m")

    def trial_config(self, period_s: float, max_events: int, retest: bool) -> TrialConfig:
        """The trial settings of this config for a walker of ``period_s``."""
        return TrialConfig(period_s=period_s, params=self.trial, max_events=max_events,
                           retest=retest)


@dataclass(frozen=True)
class ClimbSetup(ClimbApproach):
    """One step to climb (the starts and attempts: :class:`ClimbApproach`).

    Attributes:
        step_height: Step height (the paper's 0.9 mm; 1.4 mm is its second height).
    """

    step_height: float = param(0.9e-3, unit="m", low=0.0, low_open=True)


@dataclass(frozen=True)
class ClimbLearnConfig(ClimbSetup):
    """Config of ``climb-learn-v1`` (the step and attempts: :class:`ClimbSetup`).

    Attributes:
        trials: Trials in the campaign.
        max_events: Events after which a trial times out (the paper's 15).
        extend_memory: Folder of an earlier memory (``memory/`` of another campaign) whose
            climbs are learned together with this campaign's best; empty: none.
        memory_epochs: Training epochs of the memory.
    """

    trials: int = param(20, low=1, integer=True)
    max_events: int = param(15, low=1, integer=True)
    extend_memory: str = ""
    memory_epochs: int = param(400, low=1, integer=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.extend_memory:
            try:
                load_memory(self.extend_memory)
            except ValueError as error:
                raise ConfigError(f"extend_memory: {error}") from None


def build_trial(config: ClimbSetup, max_events: int, retest: bool = True) -> ClimbTrial:
    """The config's body walking with the CPG walker towards its step, with the climbing sensor."""
    prepared = prepare(HexapodCpgStepConfig(body=config.body, duration=2.0,
                                            step_height=config.step_height,
                                            step_distance=config.step_distance))
    loop = prepared.loop
    edge = StepEdge(config.step_distance, config.step_height, config.approach_distance,
                    config.com_margin)
    sensor = ClimbSensor(loop.model, loop.index, loop.units, edge)
    settings = config.trial_config(prepared.resolved.walker.period_s, max_events, retest)
    return ClimbTrial(loop, sensor, settings)


HEARTBEAT_STEPS = 100
"""Control steps (0.1 s simulated for the fly) between two looks at the progress bar in a
trial: a trial takes several seconds of wall time, and a log must see a line within 10 s."""


def trial_heartbeat(bar: ProgressBar, then: OnStep | None = None) -> OnStep:
    """An ``on_step`` that lets ``bar`` show its progress while a trial runs; calls ``then``.

    Off a terminal the bar prints its line only when it is updated, and it is updated by a
    whole trial at the end of each: without these updates of zero trials a log would stay
    silent for the whole of a long trial.
    """
    steps = itertools.count(1)

    def on_step(data: Any, phase: ClimbPhase) -> None:
        if then is not None:
            then(data, phase)
        if next(steps) % HEARTBEAT_STEPS == 0:
            bar.update(0)

    return on_step


ID = "climb-learn-v1"

NOT_IN_TRIALS = ("trials", "extend_memory", "memory_epochs")
"""Config keys no trial depends on: a log resumes under another value of them."""


def config_differences(before: dict[str, Any], now: dict[str, Any],
                       defaults: dict[str, Any] | None = None) -> list[str]:
    """What differs between a saved ``{"config", "seed"}`` and the run's, one entry each.

    As :func:`locomotor.experiments.resume.config_differences`, leaving out the keys of
    :data:`NOT_IN_TRIALS` (a campaign may be extended, and its memory learned again with
    another ``extend_memory`` or epoch count).
    """
    return resume.config_differences(before, now, NOT_IN_TRIALS, defaults)


def _check_resume(out_dir: Path, config: ClimbLearnConfig, seed: int) -> LogContents:
    """The log a campaign resumes from; refuses one written under another config or seed.

    Only the keys of :data:`NOT_IN_TRIALS` may differ: trial ``i`` depends neither on how
    many there are, so a campaign can be extended by more trials, nor on the memory learned
    after them, so a finished campaign's best climb can be learned again together with
    another memory (``extend_memory``).

    Raises:
        ConfigError: Naming the file and what was expected, before anything is written.
    """
    return resume.check_resume(out_dir, config, seed, ID, NOT_IN_TRIALS)


def say_resume(log: Path, contents: LogContents, n_trials: int) -> None:
    """Say on stderr, in a line each, that a campaign resumes and that a cut line was dropped."""
    resume.say_resume(ID, log, contents, n_trials)


def memory_examples(config: ClimbLearnConfig, trials: list[dict[str, Any]],
                    best: int | None) -> list[ClimbExample]:
    """The climbs a memory learns: the best one and the extended memory's, by height."""
    examples = list(load_memory(config.extend_memory).examples) if config.extend_memory \
        else []
    if best is not None:
        accepted = trials[best]["accepted"]
        values = tuple(v for phase in CLIMB_PARAMETERS for v in accepted[str(int(phase))])
        examples = [e for e in examples if e.height != config.step_height]
        examples.append(ClimbExample(config.step_height, values))
    return sorted(examples, key=lambda e: e.height)


def learn_memory(config: ClimbLearnConfig, trials: list[dict[str, Any]], best: int | None,
                 seed: int) -> ClimbMemory | None:
    """Train a memory on the best climb (and the extended memory's climbs); None if none."""
    examples = memory_examples(config, trials, best)
    if not examples:
        return None
    climbs = f"{len(examples)} climb{'s' if len(examples) > 1 else ''}"
    with stage(f"training the memory on {climbs} ({config.memory_epochs} epochs)"):
        return train_memory(examples, seed, config.memory_epochs)


@dataclass
class ClimbLearnResult:
    """What :func:`evaluate` gives: the campaign's trials and the memory learned from them.

    Attributes:
        config: The config.
        seed: The campaign's seed.
        trials: Every trial's record, in order (``trials.jsonl``'s lines).
        best: Index of the best climb, or None without one.
        memory: The memory trained on the best climb, or None without one.
        metrics: The campaign's metrics and the memory's.
        log: The log the trials were written to as they ended, or None (in memory).
    """

    config: ClimbLearnConfig
    seed: int
    trials: list[dict[str, Any]]
    best: int | None
    memory: ClimbMemory | None
    metrics: ClimbLearnMetrics
    log: Path | None = None


def evaluate(config: ClimbLearnConfig, seed: int = 0, bar: ProgressBar | None = None,
             log: Path | None = None, trial: ClimbTrial | None = None) -> ClimbLearnResult:
    """Run the campaign and learn its best climb into a memory.

    Args:
        config: The config.
        seed: The campaign's seed.
        bar: Counts the trials, and keeps its lines coming during a long one.
        log: A campaign log to resume from and append every trial to as it ends; None
            runs the campaign in memory and writes nothing.
        trial: The trial runner :func:`build_trial` made for ``config``; built here when
            None.

    Raises:
        ConfigError: On a bad config, before any trial runs.
    """
    trial = trial if trial is not None else build_trial(config, config.max_events)
    bar = bar if bar is not None else ProgressBar(config.trials, False, unit="trial")
    started = time.perf_counter()
    summary = run_campaign(trial, config.trials, seed, log, config.start_spread,
                           on_trial=lambda: bar.update(1), on_step=trial_heartbeat(bar))
    wall = time.perf_counter() - started
    # A campaign stopped by Ctrl-C keeps its trials (its log resumes them) but learns
    # nothing yet: the best climb of the whole campaign is not known.
    memory = None if interrupted() else learn_memory(config, summary.trials, summary.best,
                                                     seed)
    metrics = ClimbLearnMetrics(
        **campaign_metrics(summary.trials, summary.best, PARAMETER_NAMES,
                           step_height_m=config.step_height, trials_run_this_call=summary.ran,
                           wall_seconds_this_call=wall),
        memory=None if memory is None else memory_metrics(memory, config.step_height),
        interrupted=interrupted())
    return ClimbLearnResult(config, seed, summary.trials, summary.best, memory, metrics, log)


def memory_metrics(memory: ClimbMemory, step_height: float) -> MemoryMetrics:
    """What the memory learned: its climbs' heights, its errors, its values for the step."""
    return MemoryMetrics(
        folder="memory", heights_m=[e.height for e in memory.examples],
        mse_first_epoch=float(memory.mse[0]), mse_last_epoch=float(memory.mse[-1]),
        values_at_this_height=named_values(PARAMETER_NAMES, memory.values(step_height)))


def report(result: ClimbLearnResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the campaign's log (unless it was logged as it ran), memory, plots and metrics."""
    folder = start_run(out_dir, result.config, result.seed)
    log = folder / "trials.jsonl"
    if result.log is None or result.log.resolve() != log.resolve():
        log.write_text("".join(json.dumps(record) + "\n" for record in result.trials))
    if result.memory is not None:
        result.memory.save(folder / "memory")
    with stage("writing the plots"):
        write_plots(result, folder)
    return write_metrics(folder, result.metrics.ended(**run_ending([])))


def write_plots(result: ClimbLearnResult, folder: Path) -> None:
    """Reward distribution per trial (fig. 9b); the best climb's moves vs the memory's (fig. 10)."""
    config, best, memory = result.config, result.best, result.memory
    plot_reward_distribution(result.trials, config.step_height,
                             folder / "reward_distribution.png")
    if best is not None:
        moves = memory.moves(config.step_height) if memory is not None else None
        plot_best_profiles(result.trials[best]["accepted"], PARAMETER_NAMES, moves,
                           folder / "best_profiles.png")


def run(config: ClimbLearnConfig, options: RunOptions) -> dict[str, Any]:
    """Run (or resume) ``climb-learn-v1``; learns the best climb into ``memory/``.

    Every trial is logged to ``trials.jsonl`` as it ends, so a killed campaign resumes
    where it stopped when run again into the same folder.
    """
    out_dir = Path(options.out_dir)
    logged = _check_resume(out_dir, config, options.seed)
    trial = build_trial(config, config.max_events)  # checked before the folder is made
    out_dir = start_run(out_dir, config, options.seed)
    log = out_dir / "trials.jsonl"
    say_resume(log, logged, config.trials)
    with ProgressBar(config.trials, options.progress, unit="trial") as bar:
        bar.update(len(logged.records))
        result = evaluate(config, options.seed, bar, log, trial)
    return report(result, out_dir)
