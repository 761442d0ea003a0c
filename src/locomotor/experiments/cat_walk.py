"""Experiment ``cat-walk-v1``: the muscle-driven cat walking under its spinal controller.

The cat (:func:`~locomotor.bodies.cat.cat`) stands on its standing excitation for the
rhythm's ``settle_s``, then walks under the spinal controller of the neuromusculoskeletal
quadruped paper (:mod:`locomotor.control.cat_spinal`: Matsuoka rhythm generators, PF
neurons, muscle reflex motor neurons) on flat ground, on grass (a soft height field of
bumps a few millimetres high) or on a slope (``slope_deg``, ``direction=up|down``, after a
flat run-up). The controller's parameters are the shipped ones
(:data:`~locomotor.control.cat_params.BUILTIN_PARAMS`) unless ``spinal_file`` names a
parameter file or ``--set spinal.<group>.<key>=...`` changes one.

Rates: the body's 1 ms physics step, the paper's 5 ms control step, a sample every 10 ms
(``record_dt``).

Outputs: ``config.json``, ``model.xml``, ``timeseries.npz``, ``metrics.json``
(:class:`~locomotor.analysis.cat_walk_metrics.CatWalkMetrics`), ``stepping_diagram.png``,
``cpg_signals.png`` (the RG, PF and MN signals of the paper's fig. 10 with each leg's swing),
``muscle_phases.png`` (each muscle's mean excitation in stance and swing) and, with
``--video``, ``video.mp4``. ``evaluate`` is what the optimisation engine calls (the
studies ``studies/cat-spinal-nsga2.toml`` and ``studies/cat-rg-ga.toml``).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.analysis.cat_walk_metrics import (
    STANCE_EXTENSORS,
    SWING_FLEXORS,
    CatWalkMetrics,
    cost_of_transport,
    distance_along,
    excitation_by_phase,
    footfall_sequence,
    phase_pattern,
    step_cycles,
)
from locomotor.analysis.gait import body_up_z, gait_summary, initial_heading, step_events
from locomotor.analysis.walk_metrics import AttitudeMetrics, GaitMetrics, RunMetrics, by_leg
from locomotor.bodies.cat import CAT_PRESETS, CatSpec, standing_excitation, standing_loads
from locomotor.control.cat_params import BUILTIN_PARAMS, CatSpinalParams, load_params
from locomotor.control.cat_reflexes import muscle_type
from locomotor.control.cat_spinal import CatSpinalController
from locomotor.experiments.checks import check_choice, check_seed, check_tree, checked_config
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import WalkResult, run_walk, simulate_walk, start_walk_report
from locomotor.parameters import param
from locomotor.sim.ground_contact import FALL, STUMBLE, GroundContactMonitor
from locomotor.sim.jit import compile_seconds
from locomotor.sim.loop import ClosedLoop, RunResult, legged_loop
from locomotor.sim.model import BodyModel, build_body_model
from locomotor.sim.rates import Rates

EXPERIMENT_ID = "cat-walk-v1"

CONTROL_DT = 0.005
"""Control step and recording interval, s (the paper's: 1000 steps in 5 s)."""

TERRAINS = ("flat", "grass", "slope")
"""The grounds the cat walks on."""

DIRECTIONS = ("up", "down")
"""Which way a slope goes along the walking direction."""

MAX_SPEED_M_S = 1.5
"""Speed the world's extent allows for over the whole run, m/s."""

FALL_HEIGHT = 0.6
"""A trunk lower than this share of its standing height above the ground has fallen."""

FALL_TILT_DEG = 45.0
"""So has a trunk tilted further than this from upright."""

FALL_UP_Z = float(np.cos(np.radians(FALL_TILT_DEG)))
"""The world z of the trunk's up axis at that tilt."""


def default_spinal() -> CatSpinalParams:
    """The shipped spinal parameters (:data:`~locomotor.control.cat_params.BUILTIN_PARAMS`)."""
    return load_params(BUILTIN_PARAMS)


@dataclass(frozen=True)
class CatWalkConfig:
    """Config of ``cat-walk-v1``.

    Attributes:
        body: Cat preset.
        terrain: ``flat``, ``grass`` or ``slope``.
        slope_deg: The slope's incline, degrees, in [-45, 45] (with ``terrain=slope``;
            a negative incline turns ``direction``).
        direction: ``up`` or ``down`` (with ``terrain=slope``).
        duration: Simulated time, s.
        warmup_s: Seconds left out of the gait metrics (the start).
        target_distance_m: The distance ``f1`` measures against (the paper's 3 m in 5 s).
        spinal_file: A parameter file (JSON, see :mod:`locomotor.control.cat_params`) that
            replaces every spinal parameter; empty: the shipped ones and ``spinal``.
        spinal: The spinal controller's parameters (set one with
            ``--set spinal.rhythm.tonic=1.2``).
        muscle_strength: Every muscle's peak isometric force, as a multiple of the
            preset's (measured) one.
        grass_seed: Seed of the grass's bumps.
        slope_start_m: Level ground ahead of the start before the slope begins, m (with
            ``terrain=slope``).
        contact_threshold_bw: Foot force counted as ground contact, share of body weight.
        record_dt: Recording interval, s: a whole multiple of the 5 ms control step (a
            study records every 20 ms: each sample costs the loop a stability check).
        stop_on_fall: End the walk at its first fall (a study's evaluations); its
            metrics are then those of the walk up to the fall.
        video_fps: Frame rate of ``--video``.
    """

    body: str = "cat"
    terrain: str = "flat"
    slope_deg: float = param(20.0, unit="deg", low=-45.0, high=45.0)
    direction: str = "up"
    duration: float = param(60.0, unit="s", low=0.0, high=3600.0, low_open=True)
    warmup_s: float = param(1.0, unit="s", low=0.0)
    target_distance_m: float = param(3.0, unit="m", low=0.0)
    spinal_file: str = ""
    spinal: CatSpinalParams = field(default_factory=default_spinal)
    muscle_strength: float = param(1.0, low=0.0, high=10.0, low_open=True)
    grass_seed: int = param(0, low=0, integer=True)
    slope_start_m: float = param(1.0, unit="m", low=0.0, high=100.0, low_open=True)
    contact_threshold_bw: float = param(0.02, low=0.0, high=1.0)
    record_dt: float = param(0.01, unit="s", low=CONTROL_DT, high=1.0)
    stop_on_fall: bool = False
    video_fps: float = param(30.0, unit="Hz", low=0.0, high=240.0, low_open=True)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field and how they fit together.

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_choice("body", self.body, CAT_PRESETS)
        check_choice("terrain", self.terrain, TERRAINS)
        check_choice("direction", self.direction, DIRECTIONS)
        check_tree(self, {})
        for group in ("rhythm", "pattern", "motor"):
            node = getattr(self.spinal, group, None)
            if node is None:
                raise ConfigError(f"spinal: expected a CatSpinalParams, got "
                                  f"{type(self.spinal).__name__}")
            try:
                dataclasses.replace(node)
            except ValueError as error:
                raise ConfigError(f"spinal.{group}.{error}") from None
        if not self.warmup_s + self.record_dt < self.duration:
            raise ConfigError(f"warmup_s = {self.warmup_s!r}: expected seconds in "
                              f"[0, duration - record_dt = {self.duration - self.record_dt!r})")
        try:
            world_of(self)
        except ValueError as error:
            message = str(error)
            if message.startswith("GrassWorld."):  # its size follows from the duration
                raise ConfigError(f"duration = {self.duration!r} with terrain = 'grass': "
                                  f"{message}; expected a shorter run") from None
            raise ConfigError(message.removeprefix("SlopeWorld.")) from None
        if self.spinal_file:
            if self.spinal != default_spinal():
                raise ConfigError(f"spinal_file = {self.spinal_file!r}: set together with "
                                  "spinal.* values; expected one or the other")
            self.params()

    def params(self) -> CatSpinalParams:
        """The spinal parameters the run uses: the file's, or ``spinal``.

        Raises:
            ConfigError: The file is missing, not JSON, or has a missing, unknown or bad key.
        """
        if not self.spinal_file:
            return self.spinal
        try:
            return load_params(self.spinal_file)
        except ValueError as error:
            raise ConfigError(f"spinal_file = {error}") from None

    @property
    def signed_slope_deg(self) -> float:
        """The incline along the walking direction, degrees: positive uphill, 0 off a slope."""
        if self.terrain != "slope":
            return 0.0
        return self.slope_deg if self.direction == "up" else -self.slope_deg


def world_of(config: CatWalkConfig) -> Any:
    """The world a config asks for, long enough for its duration."""
    from locomotor.worlds.natural import GrassWorld, SlopeWorld
    from locomotor.worlds.terrain import FlatWorld

    reach = max(10.0, MAX_SPEED_M_S * config.duration)
    if config.terrain == "flat":
        return FlatWorld(size=reach)
    if config.terrain == "grass":
        return GrassWorld(length=reach, seed=config.grass_seed)
    return SlopeWorld(slope_deg=config.slope_deg, direction=config.direction, length=reach,
                      flat_run=config.slope_start_m)


@functools.lru_cache(maxsize=8)
def _body_model(body: str, strength: float, world: Any) -> BodyModel:
    # A study evaluates thousands of configs on one body and world: compiled once per process.
    return build_body_model(cat_spec(body, strength), world)


def cat_spec(body: str, strength: float = 1.0) -> CatSpec:
    """The preset ``body`` with every muscle's peak force times ``strength``."""
    spec = CAT_PRESETS[body]()
    if strength == 1.0:
        return spec
    return dataclasses.replace(spec, muscle_types=tuple(
        dataclasses.replace(m, force=m.force * strength) for m in spec.muscle_types))


@functools.lru_cache(maxsize=8)
def _standing(spec: CatSpec) -> np.ndarray:
    excitation = standing_excitation(spec)
    excitation.flags.writeable = False
    return excitation


@functools.lru_cache(maxsize=8)
def _standing_loads(spec: CatSpec) -> np.ndarray:
    loads = standing_loads(spec)
    loads.flags.writeable = False
    return loads


@dataclass
class PreparedCatWalk:
    """A walk built and checked, ready to run.

    Attributes:
        config: The config.
        params: The spinal parameters it runs.
        world: The world.
        hexapod: The compiled body in its world (named as every walk's).
        loop: The closed loop.
        controller: The spinal controller.
        ground: Notes, per recorded sample, whether the cat touches the ground with its
            torso (a fall) or a leg's segment other than its foot and digits (a stumble).
    """

    config: CatWalkConfig
    params: CatSpinalParams
    world: Any
    hexapod: BodyModel
    loop: ClosedLoop
    controller: CatSpinalController
    ground: GroundContactMonitor


def build_controller(body_model: BodyModel, params: CatSpinalParams) -> CatSpinalController:
    """The spinal controller of a compiled cat."""
    spec = body_model.body
    assert isinstance(spec, CatSpec)
    muscles = body_model.index.muscles
    assert muscles is not None
    return CatSpinalController(
        params, spec.leg_names, spec.muscles,
        proximal_joint=np.array([spec.joint_names.index(leg.joints[0])
                                 for leg in spec.leg_specs]),
        protraction_sign=np.ones(spec.n_legs),
        standing=_standing(spec),
        rest_length=np.array([spec.muscle(name.split("_", 1)[1]).rest_length
                              for name in spec.muscles]),
        standing_load=_standing_loads(spec),
        optimal_length=muscles.optimal_length,
        gyro_index=_sensor_offset(body_model, f"{spec.root_body}_gyro"))


def _sensor_offset(body_model: BodyModel, name: str) -> int:
    """Where sensor ``name``'s values begin among the observation's sensor values."""
    model, offset = body_model.model, 0
    for sensor in body_model.body.sensor_names:
        if sensor == name:
            return offset
        offset += int(model.sensor_dim[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR,
                                                          sensor)])
    raise ValueError(f"sensor {name!r}: the body has none (its sensors: "
                     f"{', '.join(body_model.body.sensor_names)})")


def prepare(config: CatWalkConfig, world: Any = None) -> PreparedCatWalk:
    """Check the config and build the world, body, controller and loop (raises on bad input).

    Args:
        config: The walk.
        world: The world to walk in instead of the config's (:func:`world_of`), e.g. one
            with a sudden obstacle in it; its ground must be the config's.
    """
    checked_config(config, CatWalkConfig)
    params = config.params()
    world = world_of(config) if world is None else world
    body_model = _body_model(config.body, config.muscle_strength, world)
    controller = build_controller(body_model, params)
    try:
        rates = Rates(body_model.body.physics_dt, CONTROL_DT, config.record_dt)
    except ValueError as error:
        raise ConfigError(f"record_dt = {config.record_dt!r}: {error}") from None
    loop = legged_loop(body_model, rates, controller, config.contact_threshold_bw)
    try:
        loop.check_run(config.duration)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    return PreparedCatWalk(config, params, world, body_model, loop, controller,
                           GroundContactMonitor(body_model.model, body_model.index))


def ground_height(world: Any, x: np.ndarray) -> np.ndarray:
    """The ground's height below each ``x`` along the walking direction, m."""
    height_at = getattr(world, "height_at", None)
    if height_at is None:
        return np.zeros_like(x)
    return np.array([height_at(float(v)) for v in x])


def measure(prepared: PreparedCatWalk, result: RunResult,
            fell_at: float | None = None) -> CatWalkMetrics:
    """The metrics of a recorded walk.

    Args:
        prepared: The walk.
        result: Its run.
        fell_at: When a walk stopped at its first fall fell (between two samples), s.
    """
    config, rec = prepared.config, result.recording
    body_model = prepared.hexapod
    spec = body_model.body
    dt = prepared.loop.rates.record_dt
    com = rec.body_pos.copy()
    com[:, 2] -= ground_height(prepared.world, com[:, 0])  # height above the ground below
    measured = rec.time[-1] - rec.time[0] > config.warmup_s + 2 * dt
    start = int(round(config.warmup_s / dt))  # the first sample after the warm-up
    gait: dict[str, Any] = {}
    phases = None
    if measured:
        summary = gait_summary(
            rec.foot_contact, com, rec.body_quat, dt, spec.body_length,
            warmup_s=config.warmup_s, min_height=FALL_HEIGHT * spec.standing_height,
            groups=[[0, 3], [1, 2]], reference=0, min_run_s=0.02, max_tilt_deg=FALL_TILT_DEG)
        gait = GaitMetrics.of_summary(summary, spec.leg_names) | AttitudeMetrics.of_summary(
            summary)
        phases = summary["leg_phases"]
    heading = initial_heading(rec.body_quat)
    distance = distance_along(rec.body_pos, heading) if len(rec) > 1 else 0.0
    swing = rec.signal("swing")
    controller = prepared.controller
    cycles = None
    if measured:
        protraction = (rec.joint_pos[start:, controller.proximal_joint]
                       * controller.protraction_sign)
        cycles = step_cycles(swing[start:], protraction, rec.body_pos[start:, :2] @ heading,
                             dt, spec.leg_names)
    legs = [muscle_type(name, spec.leg_names)[0] for name in spec.muscles]
    by_phase = excitation_by_phase(rec.joint_cmd[start:], swing[start:], legs, spec.muscles)
    work = float(rec.signal("muscle_work_j")[-1])
    states = _ground_states(prepared.ground.samples, len(rec))
    fallen = _fallen(com[:, 2], body_up_z(rec.body_quat), FALL_HEIGHT * spec.standing_height,
                     states)
    if measured:
        gait["falls"] = _events(fallen[start:])
    if fell_at is not None:
        gait["falls"] = max(1, gait.get("falls") or 0)
    return CatWalkMetrics(
        experiment=EXPERIMENT_ID, seed=-1, terrain=config.terrain,
        slope_deg=config.signed_slope_deg, distance_m=distance,
        f1_distance_error_m=abs(config.target_distance_m - distance),
        mn_activation=float(rec.signal("mn_activation")[-1]),
        leg_phases=None if phases is None else by_leg(spec.leg_names, phases),
        footfall_sequence=None if phases is None
        else footfall_sequence(spec.leg_names, phases),
        stride_frequency_hz=_stride_frequency(rec.foot_contact[:, 0], dt, config.warmup_s),
        **({} if cycles is None else dataclasses.asdict(cycles)),
        muscle_excitation=by_phase,
        extensors_in_stance=phase_pattern(by_phase, spec.leg_names, STANCE_EXTENSORS,
                                          "stance"),
        flexors_in_swing=phase_pattern(by_phase, spec.leg_names, SWING_FLEXORS, "swing"),
        stumbles=_events(states[start:] == STUMBLE),
        time_to_fall_s=fell_at if fell_at is not None else _time_to_fall(rec.time, fallen),
        muscle_work_j=work,
        cost_of_transport=cost_of_transport(work, body_model.weight, distance),
        **RunMetrics.of_run(result), **gait)


def _ground_states(samples: list[int], n_samples: int) -> np.ndarray:
    """The monitor's state per recorded sample.

    The last sample, taken after the run, may have none: it counts as nothing on the ground.
    """
    states = np.zeros(n_samples, dtype=np.int8)
    seen = min(len(samples), n_samples)
    states[:seen] = samples[:seen]
    return states


def _fallen(height: np.ndarray, up_z: np.ndarray, floor: float,
            states: np.ndarray) -> np.ndarray:
    """Per sample, whether the cat is down: too low, tilted, or its torso on the ground."""
    return (height < floor) | (up_z < FALL_UP_Z) | (states == FALL)


def _events(flags: np.ndarray) -> int:
    """Rising edges of ``flags`` (a first sample that is set counts as one)."""
    if flags.size == 0:
        return 0
    return int(flags[0]) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))


def _time_to_fall(time_s: np.ndarray, fallen: np.ndarray) -> float:
    """When the cat first fell, s; the last sample's time if it never did."""
    down = np.flatnonzero(fallen)
    return float(time_s[down[0]] if down.size else time_s[-1])


def _stride_frequency(contact: np.ndarray, dt: float, warmup_s: float) -> float | None:
    """Touch-downs per second of one foot after the warm-up; None with fewer than two."""
    first = int(round(warmup_s / dt))
    if len(contact) - first < 2:
        return None
    touchdowns, _ = step_events(contact[first:])
    if len(touchdowns) < 2:
        return None
    return float((len(touchdowns) - 1) / ((touchdowns[-1] - touchdowns[0]) * dt))


def simulate(prepared: PreparedCatWalk, seed: int,
             progress: Callable[[int], None] | None = None,
             on_sample: Callable[[Any], None] | None = None) -> WalkResult:
    """Walk a prepared run and measure it (the seed is recorded in the metrics).

    With ``stop_on_fall`` the walk ends at its first fall (a study's evaluations: a walk
    that fell is infeasible however it goes on).
    """
    prepared.ground.samples.clear()
    if prepared.config.stop_on_fall and progress is None and on_sample is None:
        run, fell_at = _walk_until_fall(prepared, seed)
        result = WalkResult(prepared, run, measure(prepared, run, fell_at), seed)
    else:
        ground, video = prepared.ground, on_sample

        def sample(data: Any) -> None:
            ground(data)
            if video is not None:
                video(data)

        result = simulate_walk(prepared, seed, measure, progress, sample)
    result.metrics = dataclasses.replace(result.metrics, seed=seed)
    return result


FALL_CHECK_STEPS = 10
"""Control steps between two checks of a walk that stops at its first fall."""


def _walk_until_fall(prepared: PreparedCatWalk, seed: int) -> tuple[RunResult, float | None]:
    """The loop's run, stopped after the control steps in which the trunk fell; when, s."""
    loop, config = prepared.loop, prepared.config
    spec = prepared.hexapod.body
    floor = FALL_HEIGHT * spec.standing_height
    root = loop.index.root_qpos
    compiled = compile_seconds()
    started = time.perf_counter()
    loop.reset(np.random.default_rng(seed), config.duration)
    qpos, xquat = loop.data.qpos, loop.data.qpos[root + 3:root + 7]
    while not loop.done:
        for _ in range(FALL_CHECK_STEPS):
            if loop.done or loop.step() is not None:
                break
        height = qpos[root + 2] - float(ground_height(prepared.world, qpos[root:root + 1])[0])
        up_z = 1.0 - 2.0 * (xquat[1] ** 2 + xquat[2] ** 2)
        if height < floor or up_z < FALL_UP_Z or prepared.ground.touching(loop.data):
            fell_at = float(loop.data.time)
            break
    else:
        fell_at = None
    wall = time.perf_counter() - started - (compile_seconds() - compiled)
    return RunResult(loop.recording(), float(loop.data.time), max(0.0, wall), loop.unstable,
                     compile_seconds=compile_seconds() - compiled), fell_at


def evaluate(config: CatWalkConfig, seed: int = 0) -> WalkResult:
    """Run a walk in memory: config and seed in, recording and metrics out.

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    seed = check_seed(seed)
    return simulate(prepare(config), seed)


def report(result: WalkResult, out_dir: Path | str, video: Any = None,
           notes: list[str] | None = None) -> dict[str, Any]:
    """Write the run's files into ``out_dir``; its metrics."""
    from locomotor.analysis.cat_plots import write_cat_plots
    from locomotor.experiments.output import finish_run, stage

    folder = start_walk_report(result, out_dir)
    with stage("writing the plots"):
        write_cat_plots(result.run.recording, result.prepared.hexapod.body, folder,
                        result.metrics.muscle_excitation)
    plain = result.metrics.as_dict()
    return finish_run(folder, plain, video, list(notes or []))


def run(config: CatWalkConfig, options: RunOptions) -> dict[str, Any]:
    """Walk and write the outputs: everything is checked before the walk starts."""
    check_seed(options.seed)
    prepared = prepare(config)
    return run_walk(prepared, options, config.video_fps, simulate, report)
