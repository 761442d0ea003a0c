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
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.experiments.checks import at_least, count_fields, positive_fields
from locomotor.experiments.config import ConfigError, json_clean, to_jsonable
from locomotor.experiments.hexapod_cpg import HexapodCpgStepConfig, prepare
from locomotor.experiments.output import ProgressBar, stage, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.learn.campaign import LogContents, OnStep, read_log_contents, run_campaign
from locomotor.learn.climb_trial import ClimbTrial, TrialConfig
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase, ClimbSensor, StepEdge
from locomotor.learn.memory import ClimbExample, ClimbMemory, load_memory, train_memory
from locomotor.sim.loop import interrupted


@dataclass(frozen=True)
class ClimbApproach:
    """Where the walker starts and how long each attempt lasts, for every climbing experiment.

    Attributes:
        step_distance: Nominal distance of the (first) step's edge ahead of the start, m.
        start_spread: Start positions vary uniformly within this of the nominal one, m.
        approach_distance: Front feet this near an edge end its approach, m.
        com_margin: The centre of mass this far past an edge ends its phase 2, m.
        attempt_cycles: Step cycles each attempt has to reach its phase's event.
        transition_cycles: Step cycles a parameter move takes.
        retest_offset: A success's re-test starts shifted along the walking direction by a
            uniform draw within this, m.
        retest_phase: ... and with the CPG's phase shifted by a uniform draw within this,
            cycles.
        retest_joint_noise: ... and Gaussian noise of this std on every joint angle, rad.
        hold_cycles: After phase 3's event the walker must stay on the step, upright, for
            this many step cycles for the climb to count.
        max_tilt: Largest tilt from upright in that hold, deg.
    """

    step_distance: float = 11e-3
    start_spread: float = 1.6e-3
    approach_distance: float = 0.8e-3
    com_margin: float = 1e-4
    attempt_cycles: float = 8.0
    transition_cycles: float = 0.5
    retest_offset: float = 1e-4
    retest_phase: float = 0.05
    retest_joint_noise: float = 0.01
    hold_cycles: float = 2.0
    max_tilt: float = 45.0

    def __post_init__(self) -> None:
        positive_fields(self, ("step_distance", "approach_distance", "com_margin",
                               "attempt_cycles", "transition_cycles", "hold_cycles",
                               "max_tilt"))
        for name in ("retest_offset", "retest_phase", "retest_joint_noise"):
            at_least(name, getattr(self, name), 0.0)
        if not (math.isfinite(self.start_spread) and 0 <= self.start_spread
                < self.step_distance - self.approach_distance):
            raise ConfigError(
                f"start_spread = {self.start_spread!r}: expected >= 0 and less than "
                f"step_distance - approach_distance = "
                f"{self.step_distance - self.approach_distance!r} m"
            )

    def trial_config(self, period_s: float, max_events: int, retest: bool) -> TrialConfig:
        """The trial settings of this config for a walker of ``period_s``."""
        return TrialConfig(period_s=period_s, attempt_cycles=self.attempt_cycles,
                           transition_cycles=self.transition_cycles, max_events=max_events,
                           retest=retest, retest_offset_m=self.retest_offset,
                           retest_phase_cycles=self.retest_phase,
                           retest_joint_noise_rad=self.retest_joint_noise,
                           hold_cycles=self.hold_cycles, max_tilt_deg=self.max_tilt)


@dataclass(frozen=True)
class ClimbSetup(ClimbApproach):
    """One step to climb (the starts and attempts: :class:`ClimbApproach`).

    Attributes:
        step_height: Step height, m (the paper's 0.9 mm; 1.4 mm is its second height).
    """

    step_height: float = 0.9e-3

    def __post_init__(self) -> None:
        super().__post_init__()
        positive_fields(self, ("step_height",))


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

    trials: int = 20
    max_events: int = 15
    extend_memory: str = ""
    memory_epochs: int = 400

    def __post_init__(self) -> None:
        super().__post_init__()
        count_fields(self, ("trials", "max_events", "memory_epochs"))
        if self.extend_memory:
            try:
                load_memory(self.extend_memory)
            except ValueError as error:
                raise ConfigError(f"extend_memory: {error}") from None


def build_trial(config: ClimbSetup, max_events: int, retest: bool = True) -> ClimbTrial:
    """The fly's CPG walker facing the config's step, with the climbing sensor."""
    prepared = prepare(HexapodCpgStepConfig(duration=2.0, step_height=config.step_height,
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


MISSING = object()  # a key one of two configs lacks


def _json_value(value: object) -> str:
    return "missing" if value is MISSING else json.dumps(value)


def _read_saved_run(path: Path) -> dict[str, Any]:
    """A campaign's ``config.json`` read and checked: {"config": {...}, "seed": N}.

    Raises:
        ConfigError: Naming the file and what was expected.
    """
    expected = ('expected the JSON object {"config": {...}, "seed": N} that climb-learn-v1 '
                'writes; restore it, or resume in a new folder')
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot be read ({error}); {expected}") from None
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path}: is not JSON (line {error.lineno}, column {error.colno}); "
                          f"{expected}") from None
    if not (isinstance(saved, dict) and isinstance(saved.get("config"), dict)
            and "seed" in saved):
        raise ConfigError(f"{path}: holds {type(saved).__name__} "
                          f"{json.dumps(saved)[:60]}; {expected}")
    return saved


def config_differences(before: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """What differs between a saved ``{"config", "seed"}`` and the run's, one entry each.

    An entry reads ``key = OLD there, NEW now``, for every config key but ``trials`` (a
    campaign may be extended) and for the seed.
    """
    old, new = dict(before["config"]), dict(now["config"])
    old.pop("trials", None)
    new.pop("trials", None)
    differences = [f"{key} = {_json_value(old.get(key, MISSING))} there, "
                   f"{_json_value(new.get(key, MISSING))} now"
                   for key in sorted(old.keys() | new.keys())
                   if old.get(key, MISSING) != new.get(key, MISSING)]
    if before["seed"] != now["seed"]:
        differences.append(f"seed = {_json_value(before['seed'])} there, {now['seed']} now")
    return differences


def _check_resume(out_dir: Path, config: ClimbLearnConfig, seed: int) -> LogContents:
    """The log a campaign resumes from; refuses one written under another config or seed.

    Only ``trials`` may differ: trial ``i`` does not depend on how many there are, so a
    campaign can be extended by more trials. A log whose ``config.json`` is gone is refused
    too: what config and seed its trials ran with can no longer be told.

    Raises:
        ConfigError: Naming the file and what was expected, before anything is written.
    """
    saved, log = out_dir / "config.json", out_dir / "trials.jsonl"
    try:
        contents = read_log_contents(log)  # a malformed log is bad input, refused before a write
    except ValueError as error:
        raise ConfigError(str(error)) from None
    if not log.exists():
        return contents
    logged = len(contents.records)
    if not saved.exists():
        if logged:
            raise ConfigError(
                f"{log}: holds {logged} trial(s) but {saved.name} is not beside it, so the "
                f"config and seed they ran with are unknown; expected the campaign's "
                f"{saved.name} back to resume it, or a new --out folder (or remove "
                f"{log.name} to start over)")
        return contents
    before = _read_saved_run(saved)
    now = json.loads(json.dumps({"config": to_jsonable(config), "seed": seed}))
    if logged > config.trials:
        raise ConfigError(f"trials = {config.trials!r}: the log in {str(out_dir)!r} holds "
                          f"{logged} trials already; expected trials >= {logged}")
    differences = config_differences(before, now)
    if differences:
        raise ConfigError(
            f"--out {out_dir}: holds a campaign of another config or seed "
            f"({'; '.join(differences)}); expected the same config and seed to resume it, "
            f"--overwrite to replace it, or a new folder")
    return contents


def say_resume(log: Path, contents: LogContents, n_trials: int) -> None:
    """Say on stderr, in a line each, that a campaign resumes and that a cut line was dropped."""
    if contents.cut_line is not None:
        print(f"climb-learn-v1: {log}: line {contents.cut_line} is not JSON, a line cut short "
              f"(e.g. by a kill), and is dropped; trial {contents.cut_line} runs again",
              file=sys.stderr)
    logged = len(contents.records)
    if logged >= n_trials:
        print(f"climb-learn-v1: all {n_trials} trials are logged in {log} already; none to run",
              file=sys.stderr)
    elif logged:
        print(f"climb-learn-v1: resuming at trial {logged + 1} of {n_trials} ({logged} logged "
              f"in {log})", file=sys.stderr)


def campaign_metrics(config: ClimbLearnConfig, trials: list[dict[str, Any]], best: int | None,
                     ran: int, wall_s: float) -> dict[str, Any]:
    """The campaign's figures."""
    events = [e for t in trials for e in t["events"]]
    per_phase = {str(int(p)): {"attempts": sum(e["phase"] == p for e in events),
                               "successes": sum(e["phase"] == p and e["success"]
                                                for e in events),
                               "rejected_by_retest": sum(e["phase"] == p and
                                                         e.get("rejected_by_retest", False)
                                                         for e in events)}
                 for p in (ClimbPhase.FRONT_LEGS, ClimbPhase.BODY, ClimbPhase.HIND_LEGS)}
    best_record = trials[best] if best is not None else None
    return json_clean({
        "step_height_m": config.step_height,
        "trials": len(trials),
        "climbs": sum(t["climbed"] for t in trials),
        "trials_run_this_call": ran,
        "wall_seconds_this_call": wall_s,
        "sim_seconds_total": sum(t["sim_seconds"] for t in trials),
        "events_total": len(events),
        "phase_outcomes": per_phase,
        "furthest_phase_per_trial": [t["reached_phase"] for t in trials],
        "cumulative_reward_per_trial": [t["cumulative_reward"] for t in trials],
        "best_trial": best,
        "best_cumulative_reward": None if best_record is None else best_record["cumulative_reward"],
        "best_parameters": None if best_record is None else {
            p.name: best_record["accepted"][str(int(phase))][i]
            for phase, params in CLIMB_PARAMETERS.items() for i, p in enumerate(params)},
        "unstable_trials": sum(t["unstable"] is not None for t in trials),
    })


def write_plots(config: ClimbLearnConfig, trials: list[dict[str, Any]], best: int | None,
                out_dir: Path, memory: ClimbMemory | None = None) -> list[str]:
    """Reward distribution per trial (fig. 9b); the best climb's moves vs the memory's (fig. 10)."""
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots(figsize=(8, 4))
    for t in trials:
        rewards = [e["reward"] for e in t["events"]] or [0.0]
        ax.errorbar(t["trial"], np.mean(rewards), yerr=[[np.mean(rewards) - min(rewards)],
                                                         [max(rewards) - np.mean(rewards)]],
                    fmt="o", color="tab:blue", capsize=3)
        if t["climbed"]:
            ax.plot(t["trial"], t["cumulative_reward"], "*", color="tab:red", ms=12)
    ax.set_xlabel("trial")
    ax.set_ylabel("event reward (mean, range); * cumulative reward of a climb")
    ax.set_title(f"climb-learn-v1, step {config.step_height * 1e3:.2g} mm")
    figure.tight_layout()
    figure.savefig(out_dir / "reward_distribution.png", dpi=90)
    plt.close(figure)
    names = ["reward_distribution.png"]
    if best is None:
        return names
    figure, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    s = np.linspace(0.0, 1.0, 100)
    moves = memory.moves(config.step_height) if memory is not None else None
    column = 0
    for ax, (phase, params) in zip(axes, CLIMB_PARAMETERS.items(), strict=True):
        for i, p in enumerate(params):
            value = trials[best]["accepted"][str(int(phase))][i]
            line, = ax.plot(s, value * 0.5 * (1 - np.cos(np.pi * s)), label=p.name)
            if moves is not None:
                ax.plot(s, moves[:, column], ":", color=line.get_color())
            column += 1
        ax.set_title(f"phase {int(phase)}")
        ax.set_xlabel("share of the move (RFG: solid; memory: dotted)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("parameter value (rad)")
    figure.tight_layout()
    figure.savefig(out_dir / "best_profiles.png", dpi=90)
    plt.close(figure)
    return [*names, "best_profiles.png"]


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
    metrics: dict[str, Any]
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
    metrics = campaign_metrics(config, summary.trials, summary.best, summary.ran, wall)
    # A campaign stopped by Ctrl-C keeps its trials (its log resumes them) but learns
    # nothing yet: the best climb of the whole campaign is not known.
    memory = None if interrupted() else learn_memory(config, summary.trials, summary.best,
                                                     seed)
    metrics["memory"] = None
    if memory is not None:
        metrics["memory"] = json_clean({
            "folder": "memory",
            "heights_m": [e.height for e in memory.examples],
            "mse_first_epoch": float(memory.mse[0]),
            "mse_last_epoch": float(memory.mse[-1]),
            "values_at_this_height": {
                p.name: float(v) for params, values in
                zip(CLIMB_PARAMETERS.values(), memory.values(config.step_height).values(),
                    strict=True) for p, v in zip(params, values, strict=True)},
        })
    return ClimbLearnResult(config, seed, summary.trials, summary.best, memory, metrics, log)


def report(result: ClimbLearnResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the campaign's log (unless it was logged as it ran), memory, plots and metrics."""
    from locomotor.experiments.output import finish_run

    folder = start_run(out_dir, result.config, result.seed)
    log = folder / "trials.jsonl"
    if result.log is None or result.log.resolve() != log.resolve():
        log.write_text("".join(json.dumps(record) + "\n" for record in result.trials))
    if result.memory is not None:
        result.memory.save(folder / "memory")
    with stage("writing the plots"):
        write_plots(result.config, result.trials, result.best, folder, result.memory)
    return finish_run(folder, dict(result.metrics), None, [])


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
