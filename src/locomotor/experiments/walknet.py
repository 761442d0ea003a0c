"""Experiment ``walknet-v1``: the decentralized spiking Walknet on the fly.

The six leg networks start from a tripod (L1, L3, R2 at the AEP, the others at the PEP)
and walk on their sensors; ``rules``, ``attitude`` and ``perturb`` switch the coordination
rules, the attitude controller and the environment's disturbances.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.walknet_metrics import (
    VirtualSensorMetrics,
    WalknetMetrics,
    WalknetWalkMetrics,
    finite_or_none,
    switch,
    virtual_sensor_metrics,
    walk_metrics,
)
from locomotor.analysis.walknet_plots import write_walk_plots
from locomotor.bodies.hexapod import fly
from locomotor.control.walknet.controller import WalknetController, WalknetParams
from locomotor.control.walknet.virtual import PhaseEstimator, VirtualSensors, learn_timing
from locomotor.experiments.checks import warmup
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import WalkResult, start_walk_report, write_metrics
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import (
    ClosedLoop,
    RunResult,
    SimulationUnstable,
    hexapod_loop,
    interrupted,
)
from locomotor.sim.model import HexapodModel, build_hexapod_model
from locomotor.sim.perturbation import LateralPushes
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import FlatWorld, UnevenWorld, World


class Sensors(StrEnum):
    """Which sensors drive the leg networks."""

    REAL = "real"
    VIRTUAL = "virtual"  # a CPG learned from a real-sensor walk generates the events


class Perturb(StrEnum):
    """Disturbance of the walk."""

    NONE = "none"
    PUSHES = "pushes"  # random sideways pushes on the thorax
    TERRAIN = "terrain"  # uneven ground


def _default_rates() -> Rates:
    return Rates(physics_dt=1e-4, control_dt=1e-3, record_dt=2e-3)


@dataclass(frozen=True)
class WalknetConfig:
    """Config of ``walknet-v1``: the controller's own parameters, the run's rates, the world.

    Attributes:
        duration: Simulated time, s.
        perturb: Disturbance: none, sideways pushes, or uneven terrain.
        sensors: ``real``, or ``virtual``: first walk ``learn_s`` with the real sensors,
            learn the event timing into a CPG, then walk ``duration`` on the CPG's events
            with the real sensors disconnected.
        learn_s: Length of the real-sensor walk the virtual sensors learn from, s.
        push_force_bw: Push force, share of the body weight.
        push_duration_s: Duration of a push, s.
        push_interval_s: Mean time between pushes, s.
        terrain_amplitude_bl: Height of the uneven terrain's bumps, body lengths.
        terrain_cell_bl: Grid spacing of the terrain, body lengths (its bumps are a few
            cells wide).
        terrain_seed: Seed of the terrain's heights.
        warmup_s: Seconds skipped by the metrics.
        contact_threshold_bw: Foot force counted as contact, share of the body weight.
        controller: The Walknet controller: the coordination rules
            (``controller.rules``), the attitude controller (``controller.attitude`` and
            its gains), the reference step cycle the leg networks are tuned to, the motor
            neurons and their neural step.
        rates: Physics step, control step and recording interval, s; the controller's
            neural step must divide the control step.
    """

    duration: float = param(10.0, unit="s", low=0.0, low_open=True)
    perturb: Perturb = Perturb.NONE
    sensors: Sensors = Sensors.REAL
    learn_s: float = param(10.0, unit="s", low=0.0, low_open=True)
    push_force_bw: float = param(0.05, low=0.0, low_open=True)
    push_duration_s: float = param(0.05, unit="s", low=0.0, low_open=True)
    push_interval_s: float = param(1.0, unit="s", low=0.0, low_open=True)
    terrain_amplitude_bl: float = param(0.1, low=0.0, high=0.3, low_open=True, high_open=True)
    terrain_cell_bl: float = param(0.25, low=0.0, high=2.0, low_open=True)
    terrain_seed: int = param(3, low=0, integer=True)
    warmup_s: float = param(1.0, unit="s", low=0.0)
    contact_threshold_bw: float = param(5e-4, low=0.0, low_open=True)
    controller: WalknetParams = field(default_factory=WalknetParams)
    rates: Rates = field(default_factory=_default_rates)

    def __post_init__(self) -> None:
        try:
            check_fields(self)
            self.rates.neural_substeps(self.controller.neural_dt_ms, "controller.neural_dt_ms")
        except ValueError as error:
            raise ConfigError(str(error)) from None
        warmup(self)
        period = self.controller.period_s
        if not (math.isfinite(self.learn_s) and self.learn_s > self.warmup_s + 4 * period):
            raise ConfigError(
                f"learn_s = {self.learn_s!r}: expected more than warmup_s + 4 periods "
                f"({self.warmup_s + 4 * period:g} s), enough cycles to learn from"
            )
        if self.push_interval_s <= self.push_duration_s:
            raise ConfigError(
                f"push_interval_s = {self.push_interval_s!r}: expected more than "
                f"push_duration_s = {self.push_duration_s!r}"
            )


@dataclass
class PreparedWalknet:
    """Everything a run needs, built and checked before any file is written."""

    config: WalknetConfig
    hexapod: HexapodModel
    controller: WalknetController
    loop: ClosedLoop


def _world(config: WalknetConfig, body_length: float) -> World:
    if config.perturb is not Perturb.TERRAIN:
        return FlatWorld()
    return UnevenWorld(
        amplitude=config.terrain_amplitude_bl * body_length,
        cell=config.terrain_cell_bl * body_length,
        extent=40 * body_length,  # wide enough that no walk leaves it
        seed=config.terrain_seed,
        smoothing=2,
        flat_radius=0.3 * body_length,
    )


def prepare(config: WalknetConfig, hexapod: HexapodModel | None = None) -> PreparedWalknet:
    """Build the model (unless given), the controller and the loop.

    Raises:
        ConfigError: ``duration`` (or, with virtual sensors, ``learn_s``) is shorter than
            one recording interval, or its recording would not fit in memory.
    """
    spec = fly()
    if hexapod is None:
        hexapod = build_hexapod_model(spec, _world(config, spec.body_length),
                                      config.rates.physics_dt)
    controller = WalknetController(hexapod, config.controller)
    pushes = None
    if config.perturb is Perturb.PUSHES:
        pushes = LateralPushes(
            hexapod.index.root_body,
            spec.units.force(config.push_force_bw * hexapod.weight),
            config.push_duration_s,
            config.push_interval_s,
        )
    loop = hexapod_loop(hexapod, config.rates, controller,
                        contact_threshold_bw=config.contact_threshold_bw, perturbation=pushes)
    # A duration shorter than one sample, or a recording too large for the memory, is
    # refused here, before anything is written (the virtual sensors' learning walk too).
    walks = {"duration": config.duration}
    if config.sensors is Sensors.VIRTUAL:
        walks["learn_s"] = config.learn_s
    for name, seconds in walks.items():
        try:
            loop.check_run(seconds)
        except ValueError as error:
            raise ConfigError(str(error).replace("duration = ", f"{name} = ", 1)) from None
    return PreparedWalknet(config=config, hexapod=hexapod, controller=controller, loop=loop)


def measure_walk(prepared: PreparedWalknet, result: RunResult) -> WalknetWalkMetrics:
    """One walk of a prepared run, measured (see :mod:`locomotor.analysis.walknet_metrics`)."""
    config = prepared.config
    pushes = prepared.loop.perturbation
    return walk_metrics(
        result, prepared.controller, prepared.hexapod.spec, perturb=config.perturb.value,
        warmup_s=config.warmup_s, record_dt=config.rates.record_dt,
        pushes=pushes if isinstance(pushes, LateralPushes) else None,
    )


def learning_walk(prepared: PreparedWalknet, seed: int, progress: Any = None) -> RunResult:
    """Walk ``learn_s`` on the real sensors: the walk the virtual sensors learn from."""
    prepared.controller.virtual = None
    return prepared.loop.run(prepared.config.learn_s, np.random.default_rng(seed),
                             progress=progress)


def learning_unstable_message(unstable: SimulationUnstable, learn_s: float) -> str:
    """Where and when the learning walk went unstable, for ``metrics["unstable"]``."""
    return (f"simulation unstable at t = {unstable.time:.4f} s of the real-sensor walk the "
            f"virtual sensors learn from (learn_s = {learn_s:g} s; the virtual-sensor walk "
            f"did not start): {unstable.reason}")


def learn_virtual_sensors(
    prepared: PreparedWalknet, seed: int, progress: Any = None
) -> tuple[VirtualSensors, VirtualSensorMetrics]:
    """Walk ``learn_s`` on the real sensors and learn their event timing into a CPG.

    Returns:
        ``(virtual_sensors, learning_metrics)`` (see :func:`learn_from_walk`).

    Raises:
        SimulationUnstable: The walk to learn from went unstable.
    """
    result = learning_walk(prepared, seed, progress)
    if result.unstable is not None:
        raise SimulationUnstable(
            result.unstable.time,
            f"in the real-sensor walk the virtual sensors learn from: {result.unstable.reason}",
        )
    return learn_from_walk(prepared, result)


def learn_from_walk(
    prepared: PreparedWalknet, result: RunResult,
) -> tuple[VirtualSensors, VirtualSensorMetrics]:
    """Learn the event timing of a finished :func:`learning_walk` into a CPG.

    The virtual sensors learn from the whole walk after the warm-up. The internal
    estimator learns from its first half and predicts each next event of the second half
    (held out), running beside the real sensors.

    Returns:
        ``(virtual_sensors, learning_metrics)``.
    """
    config = prepared.config
    events = list(prepared.controller.events)
    timing = learn_timing(events, config.warmup_s, config.learn_s)
    middle = 0.5 * (config.warmup_s + config.learn_s)
    estimator = PhaseEstimator(learn_timing(events, config.warmup_s, middle), t_start=middle)
    estimator.update(events, config.learn_s)
    learning = virtual_sensor_metrics(measure_walk(prepared, result), timing, estimator,
                                      config.learn_s, result.recording.leg_names)
    return VirtualSensors(timing), learning


def evaluate(config: WalknetConfig, seed: int = 0) -> WalkResult:
    """Walk ``walknet-v1`` in memory: config and seed in, recording and metrics out.

    Raises:
        ConfigError: On a bad config, before anything runs.
    """
    return simulate(prepare(config), seed)


def simulate(
    prepared: PreparedWalknet, seed: int, progress: Any = None, on_sample: Any = None,
) -> WalkResult:
    """:func:`evaluate` of a prepared walk, with a progress and a per-sample hook.

    With virtual sensors, a learning walk that goes unstable or is stopped by Ctrl-C ends
    the run: what it recorded is measured in place of the virtual-sensor walk.
    """
    from locomotor.experiments.output import stage

    result, learning = _walks(prepared, seed, progress, on_sample)
    with stage("measuring the walk"):  # seconds for a long walk
        metrics = _walk_report_metrics(prepared, result, learning)
    return WalkResult(prepared, result, metrics, seed)


def report(
    result: WalkResult, out_dir: Path | str, video: Any = None, notes: list[str] | None = None,
) -> dict[str, Any]:
    """Write a walk's files into ``out_dir``; its metrics.

    Writes ``config.json``, ``model.xml``, ``timeseries.npz``, ``events.json`` (the
    networks' event log), PNG plots, ``metrics.json`` and, with a ``video`` recorded,
    ``video.mp4``.
    """
    from locomotor.experiments.output import run_ending, stage, write_video

    folder = start_walk_report(result, out_dir)
    events = result.prepared.controller.events
    (folder / "events.json").write_text(json.dumps(
        [[round(t, 9), leg, code] for t, leg, code in events]) + "\n")
    config = result.prepared.config
    with stage("writing the plots"):
        write_walk_plots(result.run.recording, events, folder,
                         record_dt=config.rates.record_dt, period_s=config.controller.period_s,
                         title=f"walknet, rules {switch(config.controller.rules)}")
    write_video(folder, video)
    return write_metrics(folder, result.metrics.ended(**run_ending(list(notes or []))))


def run(config: WalknetConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``walknet-v1``: :func:`evaluate`, then :func:`report`.

    Everything is checked before the walk starts; the progress bar counts the learning
    walk of the virtual sensors too.
    """
    from locomotor.experiments.output import ProgressBar, attach_video

    prepared = prepare(config)  # every check happens here, before anything is written
    video, on_sample, notes = attach_video(prepared.hexapod.model, 30.0, options.video,
                                           full=options.video_full)
    total = config.duration + (config.learn_s if config.sensors is Sensors.VIRTUAL else 0.0)
    with ProgressBar(config.rates.control_steps(total), enabled=options.progress,
                     step_s=config.rates.control_dt) as bar:
        result = simulate(prepared, options.seed, bar.update, on_sample)
    return report(result, options.out_dir, video, notes)


def _walks(
    prepared: PreparedWalknet, seed: int, progress: Any, on_sample: Any
) -> tuple[RunResult, VirtualSensorMetrics | None]:
    """The run's walks: ``(last walk, learning metrics)``.

    With virtual sensors, a learning walk that went unstable or was stopped by Ctrl-C is
    the last walk, and the learning metrics are None: nothing was learned.
    """
    from locomotor.experiments.output import say

    config = prepared.config
    if config.sensors is Sensors.VIRTUAL:
        say(f"walking learn_s = {config.learn_s:g} s on the real sensors, for the virtual "
            "sensors to learn from")
        learned = learning_walk(prepared, seed, progress)
        if learned.unstable is not None or learned.interrupted:
            return learned, None
        say(f"learning that walk's event timing into the virtual sensors, then walking "
            f"duration = {config.duration:g} s on them, the real sensors disconnected")
        virtual, learning = learn_from_walk(prepared, learned)
        prepared.controller.virtual = virtual
    else:
        learning = None
    result = prepared.loop.run(config.duration, np.random.default_rng(seed),
                               progress=progress, on_sample=on_sample)
    return result, learning


def _walk_report_metrics(
    prepared: PreparedWalknet, result: RunResult, learning: VirtualSensorMetrics | None,
) -> WalknetMetrics:
    """The metrics of the run's last walk, with what the virtual sensors learned.

    A learning walk that ended the run (unstable, or stopped by Ctrl-C) is measured as the
    real-sensor walk it is. An unstable one says when and in which walk (``unstable_in``);
    an interrupted one says in which walk it was stopped (``interrupted_in``), and its
    ``virtual_sensors`` is null, since nothing was learned and the virtual-sensor walk
    never started.
    """
    config = prepared.config
    walk = measure_walk(prepared, result)
    extra: dict[str, Any] = {"sensors": config.sensors.value, "interrupted": interrupted()}
    if learning is not None:
        extra["virtual_sensors"] = learning
        real_speed = learning.real_sensor_path_speed_bl_per_s
        path = finite_or_none(walk.path_speed_bl_per_s)
        if real_speed and path is not None:
            extra["path_speed_ratio_virtual_to_real"] = path / real_speed
    elif config.sensors is Sensors.VIRTUAL:  # the learning walk ended the run
        if result.unstable is not None:
            extra["unstable"] = learning_unstable_message(result.unstable, config.learn_s)
            extra["unstable_in"] = "learning_walk"
        else:
            extra["interrupted_in"] = "learning_walk"
    return WalknetMetrics.of_walk(walk, **extra)


__all__ = ["Perturb", "Sensors", "WalknetConfig", "evaluate", "prepare", "report",
           "run", "simulate", "measure_walk"]
