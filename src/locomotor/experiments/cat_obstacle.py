"""Experiment ``cat-obstacle-v1``: the walking cat perceives an obstacle dropped in its way.

The cat walks ``cat-walk-v1`` (``walk``, its config) under its spinal controller. At
``drop_time_s`` one of the paper's obstacles (:data:`~locomotor.worlds.obstacles.
PAPER_OBSTACLES`) drops onto the ground ``distance_m`` ahead of the trunk
(:class:`~locomotor.worlds.obstacles.ObstacleWorld`). Every ``perception_dt`` the head's
depth camera (:data:`~locomotor.bodies.cat.HEAD_DEPTH_CAMERA`, :class:`~locomotor.vision.
depth.DepthCamera`) gives a point cloud in the world frame, the dynamic-density growing
neural gas (:mod:`locomotor.perception.gng`) takes one frame of it, and the affordance
(:mod:`locomotor.perception.affordance`) finds the non-homogeneous nodes, the attention
centre and radius that the next frame attends, the obstacle's box and the safe footholds.

What is measured (:class:`~locomotor.analysis.cat_obstacle_metrics.CatObstacleMetrics`):
the perception latency (the drop to the first frame whose attention centre lies on the
obstacle), the estimated box against the true one, the attention's wall time per update
and the walk's distance and falls. The cat's own body is hidden from the depth camera
(the robot knows where its legs are: a real sensor's self-filter), so that only the
world's geoms make points.

Not built yet (issue 21): the movement commands (CT / RT networks) that change the swing
when an obstacle is perceived, and the neck roll that follows the attention: here the
cat walks on as its spinal controller makes it, and the neck stays passive. The
affordance measures the normals against the vertical, so the ground must be level:
``walk.terrain`` is ``flat`` or ``grass``.

Outputs: ``config.json``, ``metrics.json``, ``perception.npz`` (per frame: time, attention
centre and radius, non-homogeneous nodes, nodes, estimated box), ``affordance.png`` (the
map at the perceiving frame, top and side views, as the paper's fig. 13), ``attention.png``
(the attention centre's distance from the obstacle and the non-homogeneous nodes over
time) and the walk's ``cat-walk-v1`` report in ``walk/`` (with ``--video``, its video).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.cat_obstacle_metrics import CatObstacleMetrics, first_on_obstacle
from locomotor.bodies.cat import HEAD_DEPTH_CAMERA
from locomotor.bodies.mjcf import ROBOT_GROUP
from locomotor.experiments import cat_walk
from locomotor.experiments.cat_walk import CatWalkConfig, PreparedCatWalk
from locomotor.experiments.checks import check_choice, check_node, check_seed, check_tree
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.parameters import param
from locomotor.perception.affordance import Affordance, AffordanceParams, detect
from locomotor.perception.gng import NO_ATTENTION, GngParams, GngState, update
from locomotor.worlds.obstacles import (
    PAPER_OBSTACLES,
    ObstacleDrop,
    ObstacleWorld,
    SuddenObstacle,
)

EXPERIMENT_ID = "cat-obstacle-v1"

LEVEL_TERRAINS = ("flat", "grass")
"""Grounds the affordance can read: level, so that a non-homogeneous normal is an obstacle."""


def _walk() -> CatWalkConfig:
    return CatWalkConfig(duration=6.0)


@dataclass(frozen=True)
class CatObstacleConfig:
    """Config of ``cat-obstacle-v1``.

    Attributes:
        walk: The walk (``cat-walk-v1``'s config; ``--set walk.duration=8``).
        obstacle: The obstacle, a name of the paper's (``flat_300x200x40``...).
        size_m: Its length along the heading, width across it and height, m, in place of
            the named one's (None: the named one's).
        distance_m: From the trunk's centre to the obstacle's near face at the drop, m.
        lateral_m: The obstacle's centre to the left of the heading, m.
        drop_time_s: When the obstacle drops, s (before the walk ends).
        perception_dt: Time between two perception frames, s: a whole multiple of the
            walk's ``record_dt`` (the paper's model perceives at its 5 ms control step).
        depth_width: Depth frame width, pixels.
        depth_height: Depth frame height, pixels.
        max_range_m: Longest depth ray kept, m.
        on_obstacle_margin_m: How far outside the obstacle's footprint (and above its top)
            the attention centre may lie and still count as on it, m.
        gng: The growing neural gas.
        affordance: The affordance's thresholds.
    """

    walk: CatWalkConfig = field(default_factory=_walk)
    obstacle: str = "flat_300x200x40"
    size_m: tuple[float, float, float] | None = param(None, unit="m", low=0.0, low_open=True)
    distance_m: float = param(0.45, unit="m", low=0.0, high=5.0, low_open=True)
    lateral_m: float = param(0.0, unit="m", low=-2.0, high=2.0)
    drop_time_s: float = param(2.0, unit="s", low=0.0, high=3600.0, low_open=True)
    perception_dt: float = param(0.01, unit="s", low=cat_walk.CONTROL_DT, high=1.0)
    depth_width: int = param(64, low=1, high=640, integer=True)
    depth_height: int = param(48, low=1, high=480, integer=True)
    max_range_m: float = param(3.0, unit="m", low=0.1, high=20.0)
    on_obstacle_margin_m: float = param(0.02, unit="m", low=0.0, high=1.0)
    gng: GngParams = field(default_factory=GngParams)
    affordance: AffordanceParams = field(default_factory=AffordanceParams)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field and how they fit together.

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_tree(self, {"walk": CatWalkConfig, "gng": GngParams,
                          "affordance": AffordanceParams})
        check_choice("obstacle", self.obstacle, PAPER_OBSTACLES)
        check_node(self, "walk", CatWalkConfig)
        if self.walk.terrain not in LEVEL_TERRAINS:
            raise ConfigError(f"walk.terrain = {self.walk.terrain!r}: expected one of "
                              f"{', '.join(LEVEL_TERRAINS)} (the affordance reads normals "
                              "against the vertical)")
        ratio = self.perception_dt / self.walk.record_dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f"perception_dt = {self.perception_dt!r}: expected a whole "
                              f"multiple of walk.record_dt = {self.walk.record_dt!r} s")
        self.world()

    def sudden_obstacle(self) -> SuddenObstacle:
        """The obstacle this config drops."""
        try:
            return SuddenObstacle.paper(self.obstacle, distance=self.distance_m,
                                        lateral=self.lateral_m, drop_time=self.drop_time_s)
        except ValueError as error:
            raise ConfigError(str(error).removeprefix("SuddenObstacle.")) from None

    def world(self) -> ObstacleWorld:
        """The walk's world with the obstacle parked in it.

        Raises:
            ConfigError: A drop after the walk ends, or an obstacle that does not fit.
        """
        obstacle = self.sudden_obstacle()
        try:
            if self.size_m is not None:
                obstacle = dataclasses.replace(obstacle, size=tuple(self.size_m))
            obstacle.check_run(self.walk.duration)
            return ObstacleWorld(cat_walk.world_of(self.walk), obstacle)
        except ValueError as error:
            message = str(error).removeprefix("SuddenObstacle.")
            for name, key in (("drop_time", "drop_time_s"), ("size", "size_m"),
                              ("lateral", "lateral_m"), ("distance", "distance_m")):
                if message.startswith(f"{name} "):
                    message = key + message[len(name):]
                    break
            raise ConfigError(message) from None


@dataclass
class PreparedCatObstacle:
    """A run built and checked.

    Attributes:
        config: The config.
        walk: The walk, in the world with the obstacle.
        world: That world.
    """

    config: CatObstacleConfig
    walk: PreparedCatWalk
    world: ObstacleWorld


def prepare(config: CatObstacleConfig) -> PreparedCatObstacle:
    """Check the config and build the world, body, controller and loop (raises on bad input)."""
    if not isinstance(config, CatObstacleConfig):
        raise ConfigError(f"config: expected a CatObstacleConfig, got {type(config).__name__}")
    config.validate()
    world = config.world()
    return PreparedCatObstacle(config, cat_walk.prepare(config.walk, world=world), world)


@dataclass
class PerceptionRecord:
    """Every perception frame of a run.

    Attributes:
        time: Each frame's time, s.
        centre: The attention centre ``C_a`` (NaN rows: none), m.
        radius: ``R_a``, m.
        count: Non-homogeneous nodes.
        nodes: Nodes in the map.
        box_centre: The estimated box's centre (NaN rows: none), m.
        box_size: Its extents (NaN rows: none), m.
        update_ms: Wall time of the frame's attention update, ms.
        render_ms: Wall time of its depth capture, ms.
        perceived: The affordance and map of the perceiving frame (the last frame if
            none perceived it), for the plots.
        map_position: The map's node positions at that frame, m.
        map_edges: Its edges, (E, 2) indices into ``map_position``.
    """

    time: list[float] = field(default_factory=list)
    centre: list[np.ndarray] = field(default_factory=list)
    radius: list[float] = field(default_factory=list)
    count: list[int] = field(default_factory=list)
    nodes: list[int] = field(default_factory=list)
    box_centre: list[np.ndarray] = field(default_factory=list)
    box_size: list[np.ndarray] = field(default_factory=list)
    update_ms: list[float] = field(default_factory=list)
    render_ms: list[float] = field(default_factory=list)
    perceived: Affordance | None = None
    map_position: np.ndarray | None = None
    map_edges: np.ndarray | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """The frames as arrays (``perception.npz``)."""
        n = len(self.time)
        empty3 = np.zeros((0, 3))
        return {"time": np.asarray(self.time), "count": np.asarray(self.count, dtype=int),
                "centre": np.asarray(self.centre) if n else empty3,
                "radius": np.asarray(self.radius), "nodes": np.asarray(self.nodes, dtype=int),
                "box_centre": np.asarray(self.box_centre) if n else empty3,
                "box_size": np.asarray(self.box_size) if n else empty3,
                "update_ms": np.asarray(self.update_ms),
                "render_ms": np.asarray(self.render_ms)}


class Perceiver:
    """The obstacle's drop and the attention, called at every recorded sample.

    Args:
        prepared: The run.
        seed: Seed of the map's random draws.
    """

    def __init__(self, prepared: PreparedCatObstacle, seed: int) -> None:
        from locomotor.vision.depth import DepthCamera

        config, walk = prepared.config, prepared.walk
        model = walk.hexapod.model
        self.config = config
        # The cat's own geoms are hidden from its camera: the robot's self-filter.
        self.camera = DepthCamera(model, HEAD_DEPTH_CAMERA, config.depth_width,
                                  config.depth_height, max_range=config.max_range_m,
                                  hidden_groups=(ROBOT_GROUP,))
        self.obstacle = prepared.world.obstacle
        self.drop = ObstacleDrop(self.obstacle, model, ground=prepared.world.world)
        self.obstacle_yaw = 0.0
        self.state = GngState.empty(config.gng)
        self.rng = np.random.default_rng(seed)
        self.attention = NO_ATTENTION
        self.every = int(round(config.perception_dt / config.walk.record_dt))
        self.root = walk.loop.index.root_qpos
        self.samples = 0
        self.perceiving_frame: int | None = None
        self.record = PerceptionRecord()

    def __call__(self, data: Any) -> None:
        """Drop the obstacle when its time comes; every ``every`` samples, perceive."""
        qpos = data.qpos
        heading = _yaw(qpos[self.root + 3:self.root + 7])
        if self.drop.step(data, qpos[self.root:self.root + 2].copy(), heading):
            self.obstacle_yaw = heading
        self.samples += 1
        if (self.samples - 1) % self.every:
            return
        started = time.perf_counter()
        points = self.camera.capture(data).world_points()
        rendered = time.perf_counter()
        if points.shape[0] < 2:
            return
        update(self.state, self.config.gng, points, self.rng, self.attention)
        affordance = detect(self.state, self.config.affordance)
        done = time.perf_counter()
        self.attention = affordance.attention
        seen = affordance.count >= self.config.affordance.min_non_homogeneous
        centre = affordance.centre.copy() if seen else np.full(3, np.nan)
        record = self.record
        record.time.append(float(data.time))
        record.centre.append(centre)
        record.radius.append(affordance.radius_m)
        record.count.append(affordance.count)
        record.nodes.append(self.state.n_nodes)
        nan3 = np.full(3, np.nan)
        record.box_centre.append(nan3 if affordance.box_centre is None
                                 else affordance.box_centre.copy())
        record.box_size.append(nan3 if affordance.box_size is None
                               else affordance.box_size.copy())
        record.update_ms.append(1e3 * (done - rendered))
        record.render_ms.append(1e3 * (rendered - started))
        if self.perceiving_frame is None:
            # Keep the map of the first frame whose centre lies on the obstacle, or else
            # the latest.
            if first_on_obstacle(np.array([data.time]), centre[np.newaxis],
                                 self.drop.dropped_at, self.drop.centre, self.obstacle_yaw,
                                 self.obstacle.size,
                                 self.config.on_obstacle_margin_m) is not None:
                self.perceiving_frame = len(record.time) - 1
            record.perceived = affordance
            record.map_position = self.state.position.copy()
            record.map_edges = self.state.edges()

    def close(self) -> None:
        """Release the camera."""
        self.camera.close()


def _yaw(quat: np.ndarray) -> float:
    """Heading of a unit quaternion (w, x, y, z) about the vertical, rad."""
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass
class ObstacleResult:
    """What :func:`evaluate` gives.

    Attributes:
        prepared: The run.
        seed: The seed.
        walk: The walk's result.
        perception: Every perception frame.
        obstacle_centre: The obstacle's centre after its drop, m (None: no drop).
        obstacle_yaw: Its heading, rad.
        perceiving_frame: The first frame whose attention centre lay on it (None: none).
        metrics: The metrics.
    """

    prepared: PreparedCatObstacle
    seed: int
    walk: cat_walk.WalkResult
    perception: PerceptionRecord
    obstacle_centre: np.ndarray | None
    obstacle_yaw: float
    perceiving_frame: int | None
    metrics: CatObstacleMetrics


def simulate(prepared: PreparedCatObstacle, seed: int,
             progress: Callable[[int], None] | None = None,
             on_sample: Callable[[Any], None] | None = None) -> ObstacleResult:
    """Walk, drop the obstacle and perceive; measure (``on_sample``: e.g. a video's frames)."""
    perceiver = Perceiver(prepared, seed)

    def sample(data: Any) -> None:
        perceiver(data)
        if on_sample is not None:
            on_sample(data)

    try:
        walk = cat_walk.simulate(prepared.walk, seed, progress=progress, on_sample=sample)
    finally:
        perceiver.close()
    return ObstacleResult(prepared, seed, walk, perceiver.record, perceiver.drop.centre,
                          perceiver.obstacle_yaw, perceiver.perceiving_frame,
                          measure(prepared, seed, walk, perceiver))


def measure(prepared: PreparedCatObstacle, seed: int, walk: cat_walk.WalkResult,
            perceiver: Perceiver) -> CatObstacleMetrics:
    """The metrics of a run."""
    config, record, drop = prepared.config, perceiver.record, perceiver.drop
    frames = record.arrays()
    k = perceiver.perceiving_frame
    latency = None if k is None or drop.dropped_at is None \
        else float(frames["time"][k] - drop.dropped_at)
    box_error = box_size = None
    count = None
    if k is not None:
        count = int(frames["count"][k])
        if np.isfinite(frames["box_centre"][k]).all() and drop.centre is not None:
            box_error = float(np.linalg.norm(frames["box_centre"][k] - drop.centre))
            box_size = tuple(float(v) for v in frames["box_size"][k])
    before = frames["count"][frames["time"] < (drop.time if drop.dropped_at is None
                                               else drop.dropped_at)]
    gait = walk.metrics
    return CatObstacleMetrics(
        experiment=EXPERIMENT_ID, seed=seed, obstacle=config.obstacle,
        obstacle_size_m=tuple(float(v) for v in prepared.world.obstacle.size),
        drop_time_s=drop.dropped_at, perceived=k is not None, perception_latency_s=latency,
        perception_frames=len(record.time), perception_dt_s=config.perception_dt,
        estimated_box_centre_error_m=box_error, estimated_box_size_m=box_size,
        non_homogeneous_nodes=count,
        max_false_nodes_before_drop=int(before.max()) if len(before) else 0,
        update_ms=_median(frames["update_ms"]), render_ms=_median(frames["render_ms"]),
        distance_m=gait.distance_m, falls=gait.falls, time_to_fall_s=gait.time_to_fall_s)


def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if len(values) else math.nan


def evaluate(config: CatObstacleConfig, seed: int = 0) -> ObstacleResult:
    """Run in memory: config and seed in, the walk, the perception and metrics out.

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    seed = check_seed(seed)
    return simulate(prepare(config), seed)


def report(result: ObstacleResult, out_dir: Path | str, video: Any = None,
           notes: list[str] | None = None) -> dict[str, Any]:
    """Write the walk's report into ``walk/``, the perception's beside it; the metrics."""
    from locomotor.analysis.cat_obstacle_plots import write_obstacle_plots
    from locomotor.experiments.output import run_ending, stage, start_run
    from locomotor.experiments.shape import write_metrics

    folder = start_run(out_dir, result.prepared.config, result.seed)
    cat_walk.report(result.walk, folder / "walk", video, notes)
    np.savez(folder / "perception.npz", **result.perception.arrays())
    with stage("writing the perception plots"):
        write_obstacle_plots(result, folder)
    return write_metrics(folder, result.metrics.ended(**run_ending(list(notes or []))))


def run(config: CatObstacleConfig, options: RunOptions) -> dict[str, Any]:
    """Walk, perceive and write the outputs: everything is checked before the walk starts."""
    from locomotor.experiments.output import ProgressBar, attach_video

    check_seed(options.seed)
    prepared = prepare(config)
    video, on_sample, notes = attach_video(prepared.walk.hexapod.model,
                                           config.walk.video_fps, options.video,
                                           full=options.video_full)
    rates = prepared.walk.loop.rates
    with ProgressBar(rates.control_steps(config.walk.duration), enabled=options.progress,
                     step_s=rates.control_dt) as bar:
        result = simulate(prepared, options.seed, progress=bar.update, on_sample=on_sample)
    return report(result, options.out_dir, video, notes)
