"""Experiment ``cat-obstacle-trials-v1``: randomised trials of the cat meeting a sudden obstacle.

Each of ``trials`` trials is a ``cat-obstacle-v1`` run (``trial``: its walk and its
perception, :func:`~locomotor.experiments.cat_obstacle.simulate`) with its own draws, from
``numpy.random.SeedSequence(seed, spawn_key=(k,))`` for trial ``k`` (so trial ``k`` is the
same bit for bit whether it runs alone, in a longer campaign or after a resume):

- the walk's seed (the spinal controller's start noise; the attention map's draws too);
- the obstacle's size: each of its length, width and height uniformly between the two
  flat obstacles of the paper (:data:`FLAT_SIZE_RANGE`: length 0.20-0.23 m along the
  path, width 0.30-0.70 m across it, height 0.04 m);
- its centre's lateral offset, uniformly within ``lateral_max_m`` (0.05 m) to either side:
  the obstacle is at least 0.30 m wide, so it still spans the cat's 0.1 m track by 0.1 m
  to each side;
- the distance from the trunk's centre to its near face at the drop, uniformly in
  ``distance_m`` (0.35-0.5 m: beyond the forefeet, within the head camera's view);
- the drop time, uniformly in ``drop_window_s`` (1.5-3 s: after the warm-up).

A trial lasts ``trial.walk.duration`` (14 s): the trunk's centre must cover the distance
and the obstacle's length, at most 0.73 m, in the 11 s or more left after the drop, which
the cat's usual 0.07-0.1 m/s does. Judged (:mod:`locomotor.analysis.cat_obstacle_trials_
metrics`): a **success** is a trunk whose centre passes the obstacle's far face within the
trial, with no fall (cat-walk's rule) and no torso contact with the obstacle before. Per
sample (every ``trial.walk.record_dt``) MuJoCo's contact list gives the cat's contacts
with the obstacle's geom: a torso geom's (the trunk, the scapulae, the neck and the head:
the cat's geoms outside the legs' jointed segments, as in cat-walk's fall rule) is a
touch; a **stumble** is a swing of a leg (a run of samples in which the spinal controller
has its ``swing`` flag set) during which one of the leg's geoms (its segments, digits or
foot) touches a **vertical face** of the obstacle, one whose contact normal lies within
45 degrees of the horizontal (the top's normal is vertical: a foot set on the top is no
stumble). A swing counts once however often its contact comes and goes; a leg in stance
pushing against a face is no stumble. Contacts are read at the samples only.

``terrain`` is ``flat`` (``slope_up`` and ``slope_down`` are refused: the affordance reads
normals against the vertical and cannot read a slope yet), ``commands`` is ``off`` (the
CPG and the reflexes only; ``on`` is refused: the CT / RT movement-command networks are
not built yet).

Every trial is logged to ``trials.jsonl`` as it ends: run again into the same folder with
the same config and seed, a killed campaign resumes after its last logged trial (a
different config is refused, naming the difference; ``trials`` may grow).

Outputs: ``config.json``, ``trials.jsonl``, ``metrics.json``
(:class:`~locomotor.analysis.cat_obstacle_trials_metrics.CatObstacleTrialsMetrics`) and
``trials.png`` (each trial's outcome, the trunk's travel past the obstacle's far face at
the trial's end, its stumbles and the perception latencies' histogram).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.analysis.cat_obstacle_trials_metrics import (
    OUTCOMES,
    CatObstacleTrialsMetrics,
    judge,
    passed_at,
    stumble_events,
    summarise,
)
from locomotor.analysis.gait import body_up_z
from locomotor.experiments import cat_obstacle, cat_walk, resume
from locomotor.experiments.cat_obstacle import CatObstacleConfig, PreparedCatObstacle
from locomotor.experiments.cat_walk import CatWalkConfig
from locomotor.experiments.checks import check_choice, check_seed, check_tree
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import ProgressBar, run_ending, stage, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import write_metrics
from locomotor.learn.trial_log import read_for_resume, run_logged_trials
from locomotor.parameters import param
from locomotor.sim.ground_contact import FALL
from locomotor.sim.loop import interrupted, keep_interrupted
from locomotor.worlds.obstacles import PAPER_OBSTACLES

EXPERIMENT_ID = "cat-obstacle-trials-v1"

TERRAINS = ("flat", "slope_up", "slope_down")
"""The campaign's grounds; only ``flat`` is built (:data:`BUILT_TERRAINS`)."""

BUILT_TERRAINS = ("flat",)
COMMANDS = ("on", "off")
BUILT_COMMANDS = ("off",)

NOT_IN_TRIALS = ("trials",)
"""Config keys no trial depends on: a log resumes under another value of them."""

OBSTACLE_KEYS = ("obstacle", "size_m", "distance_m", "lateral_m", "drop_time_s")
"""The keys of ``trial`` that each trial draws: they must stay at their defaults."""

FACE_MAX_NORMAL_Z = math.cos(math.radians(45.0))
"""A contact on a vertical face: its normal's component along the obstacle's up axis is
below this (the normal within 45 degrees of the horizontal)."""


def _flat_size_range() -> tuple[tuple[float, ...], tuple[float, ...]]:
    sizes = np.array([o.size for o in PAPER_OBSTACLES.values() if o.ground == "flat"])
    return tuple(float(v) for v in sizes.min(axis=0)), tuple(float(v) for v in sizes.max(axis=0))


FLAT_SIZE_RANGE = _flat_size_range()
"""Smallest and largest (length, width, height) of the paper's flat obstacles, m."""


def _trial() -> CatObstacleConfig:
    return CatObstacleConfig(walk=CatWalkConfig(duration=14.0))


@dataclass(frozen=True)
class CatObstacleTrialsConfig:
    """Config of ``cat-obstacle-trials-v1``.

    Attributes:
        terrain: ``flat`` (``slope_up``, ``slope_down``: not built yet).
        commands: ``off``, the CPG and reflexes only (``on``: not built yet).
        trials: Randomised trials (50 on flat ground; the slopes, once built, 25 each).
        trial: The walk and the perception of every trial (a ``cat-obstacle-v1``
            config: ``--set trial.walk.duration=14`` is the trial time); its obstacle keys
            (:data:`OBSTACLE_KEYS`) are drawn per trial and must stay at their defaults,
            so a trial lasts longer than their 2 s drop time.
        distance_m: Range of the distance from the trunk's centre to the obstacle's near
            face at the drop, m.
        lateral_max_m: Largest offset of the obstacle's centre to either side, m.
        drop_window_s: Range of the drop time, s (within the trial).
    """

    terrain: str = "flat"
    commands: str = "off"
    trials: int = param(50, low=1, high=100000, integer=True)
    trial: CatObstacleConfig = field(default_factory=_trial)
    distance_m: tuple[float, float] = param((0.35, 0.5), unit="m", low=0.0, high=5.0,
                                            low_open=True)
    lateral_max_m: float = param(0.05, unit="m", low=0.0, high=2.0)
    drop_window_s: tuple[float, float] = param((1.5, 3.0), unit="s", low=0.0, high=3600.0,
                                               low_open=True)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field and how they fit together.

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_choice("terrain", self.terrain, TERRAINS)
        if self.terrain not in BUILT_TERRAINS:
            raise ConfigError(f"terrain = {self.terrain!r}: not built yet (the affordance "
                              "reads normals against the vertical and cannot read a slope); "
                              f"expected {', '.join(BUILT_TERRAINS)}")
        check_choice("commands", self.commands, COMMANDS)
        if self.commands not in BUILT_COMMANDS:
            raise ConfigError(f"commands = {self.commands!r}: the CT / RT movement-command "
                              "networks are not built yet; expected off (CPG and reflexes "
                              "only)")
        for name in ("distance_m", "drop_window_s"):
            value = getattr(self, name)
            if not (isinstance(value, tuple) and len(value) == 2):
                raise ConfigError(f"{name} = {value!r}: expected a pair (low, high)")
        check_tree(self, {"trial": CatObstacleConfig})
        if self.trial.walk.terrain != self.terrain:
            raise ConfigError(f"trial.walk.terrain = {self.trial.walk.terrain!r}: expected "
                              f"{self.terrain!r}, the campaign's terrain (set terrain instead)")
        defaults = CatObstacleConfig()
        for key in OBSTACLE_KEYS:
            if getattr(self.trial, key) != getattr(defaults, key):
                raise ConfigError(f"trial.{key} = {getattr(self.trial, key)!r}: drawn per "
                                  f"trial; expected it unset (its default, "
                                  f"{getattr(defaults, key)!r})")
        for name in ("distance_m", "drop_window_s"):
            low, high = getattr(self, name)
            if not low <= high:
                raise ConfigError(f"{name} = {(low, high)!r}: expected low <= high")
        duration = self.trial.walk.duration
        if not self.drop_window_s[1] < duration:
            raise ConfigError(f"drop_window_s = {self.drop_window_s!r}: expected drop times "
                              f"within the trial, before trial.walk.duration = {duration!r} s")
        # The largest draw must fit the world and the trial: checked once here.
        try:
            dataclasses.replace(self.trial, size_m=FLAT_SIZE_RANGE[1],
                                distance_m=self.distance_m[1], lateral_m=self.lateral_max_m,
                                drop_time_s=self.drop_window_s[1])
        except ConfigError as error:
            raise ConfigError(f"the largest draw of distance_m, lateral_max_m and "
                              f"drop_window_s: {error}") from None


@dataclass(frozen=True)
class TrialDraw:
    """What trial ``index`` of a campaign draws.

    Attributes:
        index: The trial's index.
        walk_seed: Seed of its walk (the controller's start noise) and attention map.
        size_m: The obstacle's length, width and height, m.
        lateral_m: Its centre's offset to the left of the heading, m.
        distance_m: From the trunk's centre to its near face at the drop, m.
        drop_time_s: When it drops, s.
    """

    index: int
    walk_seed: int
    size_m: tuple[float, float, float]
    lateral_m: float
    distance_m: float
    drop_time_s: float


def draw_trial(config: CatObstacleTrialsConfig, seed: int, index: int) -> TrialDraw:
    """Trial ``index``'s draws, from the campaign's seed and the index alone."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    walk_seed = int(rng.integers(0, 2**31 - 1))
    low, high = FLAT_SIZE_RANGE
    size = tuple(float(a + (b - a) * u) for a, b, u in zip(low, high, rng.random(3),
                                                            strict=True))
    lateral = float(rng.uniform(-config.lateral_max_m, config.lateral_max_m))
    distance = float(rng.uniform(*config.distance_m))
    drop = float(rng.uniform(*config.drop_window_s))
    return TrialDraw(index, walk_seed, size, lateral, distance, drop)  # type: ignore[arg-type]


def _in_subtree(model: mujoco.MjModel, body: int, top: int) -> bool:
    while body != 0:
        if body == top:
            return True
        body = int(model.body_parentid[body])
    return False


class ObstacleContacts:
    """Per recorded sample: the trunk's position and the cat's contacts with the obstacle.

    Args:
        prepared: The trial's run (its obstacle, body and controller).

    Attributes:
        time: Each sample's time, s.
        trunk: The trunk's centre, m.
        face: Per sample and leg: one of the leg's geoms touches a vertical face.
        swing_flags: Per sample and leg: the controller has the leg in swing.
        torso: Per sample: a torso geom touches the obstacle.
        any_contact: Per sample: any geom of the cat touches the obstacle.
    """

    def __init__(self, prepared: PreparedCatObstacle) -> None:
        walk = prepared.walk
        model, index = walk.hexapod.model, walk.loop.index
        self.geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM,
                                      prepared.world.obstacle.geom)
        self.body = int(model.geom_bodyid[self.geom])
        self.root = index.root_qpos
        self.swing = walk.controller.swing  # the controller's live flags, leg order
        # Each leg is the subtree of the topmost body that carries one of its joints
        # (found from its foot upwards); the torso, the cat's other geoms.
        qpos_joint = {int(model.jnt_qposadr[j]): j for j in range(model.njnt)}
        joint_bodies = {int(model.jnt_bodyid[qpos_joint[int(q)]]) for q in index.joint_qpos}
        tops = []
        for foot in index.foot_geom:
            body, top = int(model.geom_bodyid[foot]), -1
            while body != 0:
                if body in joint_bodies:
                    top = body
                body = int(model.body_parentid[body])
            tops.append(top)
        bodies = model.geom_bodyid
        self.leg_of = np.full(model.ngeom, -1, dtype=int)
        for k, top in enumerate(tops):
            for g in range(model.ngeom):
                if _in_subtree(model, int(bodies[g]), top):
                    self.leg_of[g] = k
        in_cat = np.array([_in_subtree(model, int(b), index.root_body) for b in bodies])
        self.torso_geom = in_cat & (self.leg_of < 0)
        self.n_legs = len(tops)
        self.time: list[float] = []
        self.trunk: list[np.ndarray] = []
        self.face: list[np.ndarray] = []
        self.swing_flags: list[np.ndarray] = []
        self.torso: list[bool] = []
        self.any_contact: list[bool] = []

    def __call__(self, data: Any) -> None:
        """Note the sample (a per-sample hook)."""
        self.time.append(float(data.time))
        self.trunk.append(data.qpos[self.root:self.root + 3].copy())
        flags = np.zeros(self.n_legs, dtype=bool)
        torso = touching = False
        n = data.ncon
        if n:
            pairs = data.contact.geom[:n]
            hit = (pairs == self.geom).any(axis=1)
            if hit.any():
                other = np.where(pairs[hit, 0] == self.geom, pairs[hit, 1], pairs[hit, 0])
                up = data.xmat[self.body].reshape(3, 3)[:, 2]
                face = np.abs(data.contact.frame[:n, :3][hit] @ up) < FACE_MAX_NORMAL_Z
                legs = self.leg_of[other]
                touching = True
                torso = bool(self.torso_geom[other].any())
                flags[legs[face & (legs >= 0)]] = True
        self.face.append(flags)
        self.swing_flags.append(self.swing.astype(bool))
        self.torso.append(torso)
        self.any_contact.append(touching)


def first_fall(prepared: PreparedCatObstacle, walk: cat_walk.WalkResult) -> float | None:
    """The first sample after the walk's warm-up at which the cat is down (cat-walk's rule), s."""
    rec, config = walk.run.recording, prepared.config.walk
    spec = prepared.walk.hexapod.body
    height = rec.body_pos[:, 2] - cat_walk.ground_height(prepared.world, rec.body_pos[:, 0])
    samples = prepared.walk.ground.samples
    states = np.zeros(len(rec), dtype=np.int8)
    states[:min(len(samples), len(rec))] = samples[:len(rec)]
    fallen = ((height < cat_walk.FALL_HEIGHT * spec.standing_height)
              | (body_up_z(rec.body_quat) < cat_walk.FALL_UP_Z) | (states == FALL))
    start = int(round(config.warmup_s / config.record_dt))
    down = np.flatnonzero(fallen[start:])
    return float(rec.time[start + down[0]]) if down.size else None


def _first(times: np.ndarray, flags: np.ndarray) -> float | None:
    hits = np.flatnonzero(flags)
    return float(times[hits[0]]) if hits.size else None


def run_trial(config: CatObstacleTrialsConfig, seed: int, index: int) -> dict[str, Any]:
    """Run trial ``index`` of the campaign and give its record (a ``trials.jsonl`` line).

    Raises:
        KeyboardInterrupt: Ctrl-C stopped it (a trial cut short is not recorded).
    """
    draw = draw_trial(config, seed, index)
    scene = dataclasses.replace(config.trial, size_m=draw.size_m, distance_m=draw.distance_m,
                                lateral_m=draw.lateral_m, drop_time_s=draw.drop_time_s)
    prepared = cat_obstacle.prepare(scene)
    contacts = ObstacleContacts(prepared)
    result = cat_obstacle.simulate(prepared, draw.walk_seed, on_sample=contacts)
    if interrupted():
        raise KeyboardInterrupt  # the trial was cut short: it runs again on a resume
    m = result.metrics
    times = np.asarray(contacts.time)
    dropped = m.drop_time_s
    half_length = 0.5 * draw.size_m[0]
    along = np.full(len(times), -np.inf)
    if result.obstacle_centre is not None:
        heading = np.array([math.cos(result.obstacle_yaw), math.sin(result.obstacle_yaw)])
        along = (np.asarray(contacts.trunk)[:, :2] - result.obstacle_centre[:2]) @ heading
    passed = passed_at(times, along, half_length, dropped)
    fell_at = first_fall(prepared, result.walk)
    touched_at = _first(times, np.asarray(contacts.torso))
    contact_at = _first(times, np.asarray(contacts.any_contact))
    verdict = judge(passed, fell_at, touched_at, contact_at)
    n_legs = contacts.n_legs
    per_leg = stumble_events(np.asarray(contacts.face).reshape(len(times), n_legs),
                             np.asarray(contacts.swing_flags).reshape(len(times), n_legs))
    legs = prepared.walk.hexapod.body.leg_names
    return {
        "trial": index, "walk_seed": draw.walk_seed, "size_m": list(draw.size_m),
        "lateral_m": draw.lateral_m, "distance_m_ahead": draw.distance_m,
        "drop_time_s": draw.drop_time_s, "dropped_at_s": dropped,
        "obstacle_centre_m": None if result.obstacle_centre is None
        else [float(v) for v in result.obstacle_centre],
        "success": verdict.success, "outcome": verdict.outcome,
        "passed_at_s": verdict.passed_at_s,
        "beyond_far_face_m": float(along[-1] - half_length)
        if result.obstacle_centre is not None and len(along) else None,
        "perceived": m.perceived, "perception_latency_s": m.perception_latency_s,
        "stumbles": int(per_leg.sum()),
        "stumbles_by_leg": {leg: int(n) for leg, n in zip(legs, per_leg, strict=True)},
        "fell": fell_at is not None, "fell_at_s": fell_at, "falls": m.falls,
        "first_contact_s": contact_at, "trunk_touched_obstacle": touched_at is not None,
        "trunk_touched_at_s": touched_at, "distance_m": m.distance_m,
    }


@dataclass
class TrialsResult:
    """What :func:`evaluate` gives.

    Attributes:
        config: The config.
        seed: The campaign's seed.
        records: Every trial's record, in order (``trials.jsonl``'s lines).
        metrics: The campaign's metrics.
        log: The log the trials were appended to as they ended (None: in memory).
    """

    config: CatObstacleTrialsConfig
    seed: int
    records: list[dict[str, Any]]
    metrics: CatObstacleTrialsMetrics
    log: Path | None = None


def evaluate(config: CatObstacleTrialsConfig, seed: int = 0, bar: ProgressBar | None = None,
             log: Path | None = None) -> TrialsResult:
    """Run the campaign (in memory, or resuming and appending to ``log``) and measure it.

    Raises:
        ConfigError: On a bad config or seed, before any trial runs.
    """
    if not isinstance(config, CatObstacleTrialsConfig):
        raise ConfigError(f"config: expected a CatObstacleTrialsConfig, got "
                          f"{type(config).__name__}")
    config.validate()
    seed = check_seed(seed)
    try:
        records = read_for_resume(log, config.trials)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    bar = bar if bar is not None else ProgressBar(config.trials, False, unit="trial")
    started = time.perf_counter()
    run_logged_trials(records, config.trials, log, lambda k: run_trial(config, seed, k),
                      lambda: keep_interrupted(0.0), lambda: bar.update(1))
    metrics = CatObstacleTrialsMetrics(
        experiment=EXPERIMENT_ID, seed=seed, terrain=config.terrain, commands=config.commands,
        trials=config.trials, trial_s=config.trial.walk.duration, **summarise(records),
        wall_seconds_this_call=time.perf_counter() - started, interrupted=interrupted())
    return TrialsResult(config, seed, records, metrics, log)


def plot_trials(records: list[dict[str, Any]], path: Path) -> None:
    """Each trial's outcome, travel past the far face and stumbles; the latencies' histogram."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 4))
    outcome_ax, latency_ax = figure.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    colours = dict(zip(OUTCOMES, ("tab:green", "tab:red", "tab:orange", "tab:purple",
                                  "tab:grey"), strict=True))
    for outcome in OUTCOMES:
        shown = [r for r in records if r["outcome"] == outcome]
        if shown:
            outcome_ax.bar([r["trial"] for r in shown],
                           [r["beyond_far_face_m"] or 0.0 for r in shown],
                           color=colours[outcome], label=f"{outcome} ({len(shown)})")
    outcome_ax.axhline(0.0, color="k", lw=0.8)
    outcome_ax.set_xlabel("trial")
    outcome_ax.set_ylabel("trunk beyond the far face at the end, m (bars)")
    outcome_ax.legend(fontsize=8, loc="lower left")
    stumble_ax = outcome_ax.twinx()
    stumble_ax.plot([r["trial"] for r in records], [r["stumbles"] for r in records], "k.")
    stumble_ax.set_ylabel("stumbles (dots)")
    stumble_ax.set_ylim(bottom=0)
    latencies = [1e3 * r["perception_latency_s"] for r in records
                 if r["perception_latency_s"] is not None]
    latency_ax.hist(latencies, bins=max(1, min(20, len(set(latencies)))), color="tab:blue")
    latency_ax.set_xlabel("perception latency, ms")
    latency_ax.set_ylabel("trials")
    latency_ax.set_title(f"perceived {len(latencies)} of {len(records)}")
    figure.tight_layout()
    figure.savefig(path, dpi=90)


def report(result: TrialsResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the log (unless it was written as the trials ran), the plot and the metrics."""
    folder = start_run(out_dir, result.config, result.seed)
    log = folder / "trials.jsonl"
    if result.log is None or result.log.resolve() != log.resolve():
        log.write_text("".join(json.dumps(r) + "\n" for r in result.records))
    metrics = result.metrics.ended(**run_ending([]))
    if result.records:
        with stage("writing the plot"):
            plot_trials(result.records, folder / "trials.png")
    return write_metrics(folder, metrics)


def run(config: CatObstacleTrialsConfig, options: RunOptions) -> dict[str, Any]:
    """Run (or resume) ``cat-obstacle-trials-v1``; every trial is logged as it ends."""
    check_seed(options.seed)
    return resume.run_campaign(config, options, EXPERIMENT_ID, NOT_IN_TRIALS, config.validate,
                               evaluate, report)

