"""Experiments ``hexapod-cpg-v1`` and ``hexapod-cpg-step-v1``: the phase-locked CPG walker.

The walker starts from random oscillator states (from the seed) and locks
into its gait while it walks; metrics skip the first ``warmup_s`` seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.gait import debounce_contacts, gait_summary
from locomotor.bodies.hexapod import HexapodSpec, preset
from locomotor.bodies.legs import LEG_NAMES
from locomotor.bodies.similarity import model_joint_inertia, strouhal_squared
from locomotor.control.cpg_walker import CpgWalker, CpgWalkerParams, motor_profile
from locomotor.control.gaits import Gait, gait_offsets
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import WalkResult, run_walk, simulate_walk, start_walk_report
from locomotor.sim.loop import ClosedLoop, RunResult, check_duration, hexapod_loop
from locomotor.sim.model import HexapodModel, build_hexapod_model
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import FlatWorld, StepWorld, World


class BodyName(StrEnum):
    """Hexapod body presets."""

    FLY = "fly"
    DROSOPHIBOT = "drosophibot"


@dataclass(frozen=True)
class _BodyDefaults:
    period_s: float
    control_dt: float
    warmup_s: float


# Fly: ~10 steps/s as Drosophila walks; Drosophibot: the paper's 2 s cycle.
_BODY_DEFAULTS = {
    BodyName.FLY: _BodyDefaults(period_s=0.1, control_dt=1e-3, warmup_s=1.0),
    BodyName.DROSOPHIBOT: _BodyDefaults(period_s=2.0, control_dt=1e-2, warmup_s=8.0),
}


def _positive(name: str, value: float | None, allow_none: bool = True) -> None:
    if value is None and allow_none:
        return
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} = {value!r}: expected a finite number > 0")


@dataclass(frozen=True)
class HexapodCpgConfig:
    """Config of ``hexapod-cpg-v1``. None means the body's default.

    Attributes:
        body: Body preset.
        gait: Gait preset of the CPG.
        duration: Simulated time, s.
        period_s: Step cycle period, s (fly 0.1, drosophibot 2.0).
        swing_fraction: Share of the cycle in swing (tripod 1/2, tetrapod 1/3, wave 1/6).
        thc_amplitude_deg: ThC protraction/retraction half-amplitude, degrees.
        lift_deg: CTr levation at mid-swing, degrees.
        fold_deg: FTi flexion at mid-swing, degrees.
        coupling: CPG tree coupling gain.
        physics_dt: Physics step, s (the body's recommended one).
        control_dt: Control step, s (fly 1 ms, drosophibot 10 ms).
        record_dt: Recording interval, s (2 control steps).
        warmup_s: Seconds skipped by the gait metrics while the CPG locks (fly
            1 s, drosophibot 8 s).
        contact_threshold_bw: Foot force counted as contact, fraction of body weight.
        video_fps: Frames per simulated second of ``--video``.
    """

    body: BodyName = BodyName.FLY
    gait: Gait = Gait.TRIPOD
    duration: float = 10.0
    period_s: float | None = None
    swing_fraction: float | None = None
    thc_amplitude_deg: float = 10.0
    lift_deg: float = 25.0
    fold_deg: float = 15.0
    coupling: float = 1.0
    physics_dt: float | None = None
    control_dt: float | None = None
    record_dt: float | None = None
    warmup_s: float | None = None
    contact_threshold_bw: float = 5e-4
    video_fps: float = 30.0

    def __post_init__(self) -> None:
        for name in ("duration", "period_s", "physics_dt", "control_dt", "record_dt",
                     "coupling", "video_fps", "contact_threshold_bw"):
            _positive(name, getattr(self, name))
        if self.warmup_s is not None and not (math.isfinite(self.warmup_s)
                                              and self.warmup_s >= 0):
            raise ConfigError(f"warmup_s = {self.warmup_s!r}: expected a number of seconds >= 0")
        if self.swing_fraction is not None and not 0 < self.swing_fraction < 1:
            raise ConfigError(f"swing_fraction = {self.swing_fraction!r}: expected in (0, 1)")
        for name in ("thc_amplitude_deg", "lift_deg", "fold_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value <= 60):
                raise ConfigError(f"{name} = {value!r}: expected degrees in [0, 60]")

    def resolved(self) -> HexapodCpgConfig:
        """This config with every None replaced by the body's default, rates checked."""
        spec = preset(self.body.value)
        defaults = _BODY_DEFAULTS[self.body]
        control_dt = self.control_dt if self.control_dt is not None else defaults.control_dt
        config = replace(
            self,
            period_s=self.period_s if self.period_s is not None else defaults.period_s,
            physics_dt=self.physics_dt if self.physics_dt is not None else spec.physics_dt,
            control_dt=control_dt,
            record_dt=self.record_dt if self.record_dt is not None else 2 * control_dt,
            warmup_s=self.warmup_s if self.warmup_s is not None else defaults.warmup_s,
        )
        try:
            check_duration(config.duration, config.rates())
        except ValueError as error:
            raise ConfigError(str(error)) from None
        if config.warmup_s >= config.duration:  # type: ignore[operator]
            raise ConfigError(
                f"warmup_s = {config.warmup_s!r}: expected less than duration = "
                f"{config.duration!r} s, or nothing is left to measure"
            )
        return config

    def rates(self) -> Rates:
        """The run's rates (raises ConfigError when they do not divide evenly)."""
        try:
            return Rates(self.physics_dt, self.control_dt, self.record_dt)  # type: ignore[arg-type]
        except ValueError as error:
            raise ConfigError(str(error)) from None


@dataclass(frozen=True)
class HexapodCpgStepConfig(HexapodCpgConfig):
    """Config of ``hexapod-cpg-step-v1``: the same walker facing a step.

    Attributes:
        step_height: Step height, m (default 0.9 mm, the paper's insurmountable
            step for the fly; scaled by body length for other bodies).
        step_distance: Distance of the step's edge ahead of the start, m
            (default 11 mm for the fly, scaled likewise).
    """

    step_height: float | None = None
    step_distance: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive("step_height", self.step_height)
        _positive("step_distance", self.step_distance)

    def resolved(self) -> HexapodCpgStepConfig:  # type: ignore[override]
        """As :meth:`HexapodCpgConfig.resolved`, with the step's size scaled to the body."""
        config = super().resolved()
        scale = preset(self.body.value).body_length / 3.2e-3
        return replace(
            config,  # type: ignore[arg-type]
            step_height=self.step_height if self.step_height is not None else 0.9e-3 * scale,
            step_distance=self.step_distance if self.step_distance is not None else 11e-3 * scale,
        )


def build_walker(config: HexapodCpgConfig) -> CpgWalker:
    """The CPG walker a resolved config describes."""
    bias, gain = motor_profile(
        math.radians(config.thc_amplitude_deg),
        math.radians(config.lift_deg),
        math.radians(config.fold_deg),
    )
    return CpgWalker(
        CpgWalkerParams(
            gait=config.gait,
            period_s=config.period_s,  # type: ignore[arg-type]
            swing_fraction=config.swing_fraction,
            coupling=config.coupling,
            bias=bias,
            gain=gain,
        )
    )


def check_cpg_stays_finite(prepared: PreparedRun, seed: int, cycles: int = 3) -> None:
    """Refuse a CPG whose integration diverges in its first ``cycles`` step cycles (or 100 steps).

    A walker of its own runs from the run's own initial states, fed the body's initial
    reading (the CPG does not depend on it), so the run itself is unchanged; a gain or
    period far out of range (``coupling=1e12``, ``period_s=1e-6``) is found here, before
    anything is written, instead of failing the run after its start.

    Args:
        prepared: The prepared run (its config is resolved).
        seed: The run's seed (the initial states it draws).
        cycles: Step cycles integrated.

    Raises:
        ConfigError: The integration gave a non-finite state.
    """
    config = prepared.config
    walker = build_walker(config)
    walker.reset(np.random.default_rng(seed))
    reading = prepared.loop.reader.read(prepared.loop.data)
    dt = config.control_dt
    # At least 100 steps: a period shorter than the step diverges over a few steps.
    n_steps = min(config.rates().control_steps(config.duration),
                  max(100, math.ceil(cycles * config.period_s / dt)))  # type: ignore[operator]
    try:
        for _ in range(n_steps):
            walker.step(reading, dt)  # type: ignore[arg-type]
        finite = bool(np.isfinite(walker.state).all())
    except ValueError:  # the network's own check of its integration
        finite = False
    if not finite:
        raise ConfigError(
            f"coupling = {config.coupling!r}, period_s = {config.period_s!r}, control_dt = "
            f"{dt!r}: the CPG's integration diverges in its first {n_steps} control steps; "
            "expected a smaller coupling, a longer period_s or a shorter control_dt"
        )


def world_for(config: HexapodCpgConfig, spec: HexapodSpec) -> World:
    """Flat ground, or the step of a step config."""
    if isinstance(config, HexapodCpgStepConfig):
        return StepWorld(height=config.step_height, distance=config.step_distance,  # type: ignore[arg-type]
                         depth=20 * spec.body_length, width=20 * spec.body_length,
                         size=40 * spec.body_length)
    return FlatWorld(size=40 * spec.body_length)


@dataclass
class PreparedRun:
    """Everything a run needs, built and checked before any file is written."""

    config: HexapodCpgConfig
    hexapod: HexapodModel
    loop: ClosedLoop


def prepare(config: HexapodCpgConfig) -> PreparedRun:
    """Resolve the config and build model, controller and loop (raises on bad input)."""
    config = config.resolved()
    spec = preset(config.body.value)
    world = world_for(config, spec)
    hexapod = build_hexapod_model(spec, world, config.physics_dt)
    loop = hexapod_loop(hexapod, config.rates(), build_walker(config),
                        contact_threshold_bw=config.contact_threshold_bw)
    try:  # a recording too large for the memory is refused here, before anything is written
        loop.check_run(config.duration)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    return PreparedRun(config=config, hexapod=hexapod, loop=loop)


def gait_metrics(prepared: PreparedRun, result: RunResult) -> dict[str, Any]:
    """The run's metrics: gait, body motion, timing, dynamic similarity."""
    config, spec = prepared.config, prepared.hexapod.spec
    rec = result.recording
    metrics: dict[str, Any] = {
        "sim_seconds": round(result.sim_seconds, 9),
        "wall_seconds": result.wall_seconds,
        "real_time_factor": result.real_time_factor,
        "unstable": None if result.unstable is None else str(result.unstable),
    }
    warmup = min(config.warmup_s, max(0.0, rec.time[-1] - 2 * config.record_dt))  # type: ignore[arg-type]
    if len(rec) >= 3:
        expected = (gait_offsets(config.gait) - gait_offsets(config.gait)[0]) % 1.0
        summary = gait_summary(
            rec.foot_contact, rec.body_pos, rec.body_quat, config.record_dt,  # type: ignore[arg-type]
            spec.body_length, warmup_s=warmup, min_height=0.5 * spec.standing_height,
            min_run_s=0.06 * config.period_s,  # type: ignore[operator]
            expected_phases=expected,
        )
        metrics.update(_summary_metrics(summary, expected), measured_from_s=warmup)
    k_joint = spec.joints.servo_kp + spec.joints.spring_k
    inertia = model_joint_inertia(prepared.hexapod.model, "L2_ThC",
                                  spec.units.mass * spec.units.length**2)
    metrics.update(
        body=config.body.value,
        gait=config.gait.value,
        body_length_m=spec.body_length,
        step_period_s=config.period_s,
        strouhal_squared=strouhal_squared(k_joint, inertia, config.period_s),  # type: ignore[arg-type]
    )
    if isinstance(config, HexapodCpgStepConfig):
        metrics.update(_step_metrics(config, spec, rec))
    return json_clean(metrics)


def _summary_metrics(summary: dict[str, Any], expected: np.ndarray) -> dict[str, Any]:
    """The gait-summary entries of metrics.json, per-leg lists keyed by leg name."""
    def by_leg(values: list[float]) -> dict[str, float]:
        return dict(zip(LEG_NAMES, values, strict=True))

    return {
        "speed_m_per_s": summary["speed_m_s"],
        "speed_bl_per_s": summary["speed_bl_s"],
        "tcs": summary["tcs"],
        "tcs_episodes": summary["tcs_episodes"],
        "tcs_skipped": summary["tcs_skipped"],
        "duty_factor": by_leg(summary["duty_factor"]),
        "leg_phases": by_leg(summary["leg_phases"]),
        "expected_leg_phases": by_leg(expected.tolist()),
        # Worst per-cycle touch-down phase error of any leg (0.5 for a missed step).
        "max_leg_phase_error": summary["max_leg_phase_error"],
        "leg_phase_error": by_leg(summary["leg_phase_error"]),
        "leg_phase_resultant": by_leg(summary["leg_phase_resultant"]),
        "legs_without_touchdowns": [LEG_NAMES[leg] for leg in summary["legs_without_touchdowns"]],
        "phase_cycles": summary["phase_cycles"],
        "max_legs_in_swing": summary["max_legs_in_swing"],
        "falls": summary["falls"],
        "rms_roll_deg": summary["rms_roll_deg"],
        "rms_pitch_deg": summary["rms_pitch_deg"],
        "rms_roll_about_mean_deg": summary["rms_roll_about_mean_deg"],
        "rms_pitch_about_mean_deg": summary["rms_pitch_about_mean_deg"],
        "mean_roll_deg": summary["mean_roll_deg"],
        "mean_pitch_deg": summary["mean_pitch_deg"],
        "heading_drift_deg": summary["heading_drift_deg"],
    }


def _step_metrics(config: HexapodCpgStepConfig, spec: HexapodSpec, rec: Any) -> dict[str, Any]:
    edge = config.step_distance
    x, z = rec.body_pos[:, 0], rec.body_pos[:, 2]
    # Climbed: the thorax is past the edge by a body length and carried above
    # the step at most of its standing height.
    past = x > edge + spec.body_length  # type: ignore[operator]
    raised = z > config.step_height + 0.5 * spec.standing_height  # type: ignore[operator]
    climbed = bool(np.any(past & raised))
    return {
        "step_height_m": config.step_height,
        "step_distance_m": edge,
        "max_x_m": float(x.max()),
        "climbed": climbed,
    }


def write_plots(prepared: PreparedRun, result: RunResult, out_dir: Path) -> list[str]:
    """Stepping diagram, joint traces, COM path and attitude PNGs; returns the file names."""
    from locomotor.analysis.gait import roll_pitch_yaw
    from locomotor.analysis.plots import (
        plot_attitude,
        plot_com_path,
        plot_joint_traces,
        plot_stepping_diagram,
    )

    rec = result.recording
    if len(rec) < 2:
        return []
    config = prepared.config
    dt, period = config.record_dt, config.period_s
    contacts = debounce_contacts(rec.foot_contact, max(1, round(0.06 * period / dt)))  # type: ignore[operator]
    # Step-level plots show the last ten cycles: a whole run is too dense to read.
    last = slice(max(0, len(rec) - round(10 * period / dt)), None)  # type: ignore[operator]
    title = f"{config.body.value}, {config.gait.value} gait, last 10 cycles"
    plot_stepping_diagram(contacts[last], dt, LEG_NAMES, title=title,  # type: ignore[arg-type]
                          path=out_dir / "stepping_diagram.png", t0=float(rec.time[last][0]))
    plot_joint_traces(rec.time[last], rec.joint_pos[last], rec.joint_names,
                      reference=rec.joint_cmd[last], path=out_dir / "joint_traces.png")
    plot_com_path(rec.body_pos, path=out_dir / "com_path.png")
    plot_attitude(rec.time, roll_pitch_yaw(rec.body_quat), path=out_dir / "attitude.png")
    return ["stepping_diagram.png", "joint_traces.png", "com_path.png", "attitude.png"]


def evaluate(config: HexapodCpgConfig, seed: int = 0) -> WalkResult:
    """Run a CPG walker experiment in memory: config and seed in, recording and metrics out.

    Args:
        config: The config (resolved here: None takes the body's default).
        seed: Seed of the CPG's random initial states.

    Raises:
        ConfigError: On a bad config, before anything runs.
    """
    return simulate(prepare(config), seed)


def simulate(
    prepared: PreparedRun,
    seed: int,
    progress: Callable[[int], None] | None = None,
    on_sample: Callable[[Any], None] | None = None,
) -> WalkResult:
    """:func:`evaluate` of a prepared run, with a progress and a per-sample hook.

    Raises:
        ConfigError: When the CPG's integration diverges in its first cycles, before the
            walk starts.
    """
    check_cpg_stays_finite(prepared, seed)
    return simulate_walk(prepared, seed, gait_metrics, progress, on_sample)


def report(
    result: WalkResult, out_dir: Path | str, video: Any = None, notes: list[str] | None = None,
) -> dict[str, Any]:
    """Write a run's files into ``out_dir``; its metrics.

    Writes ``config.json`` (the resolved config), ``model.xml``, ``timeseries.npz``,
    ``metrics.json``, the PNG plots and, with a ``video`` recorded, ``video.mp4``.
    """
    from locomotor.experiments.output import finish_run, stage

    folder = start_walk_report(result, out_dir)
    with stage("writing the plots"):
        write_plots(result.prepared, result.run, folder)
    return finish_run(folder, dict(result.metrics), video, list(notes or []))


def run(config: HexapodCpgConfig, options: RunOptions) -> dict[str, Any]:
    """Run a CPG walker experiment and write its outputs: :func:`evaluate`, then :func:`report`.

    Everything is checked before the walk starts; the files are written once it ends (or
    is stopped by Ctrl-C, with what it recorded).
    """
    prepared = prepare(config)  # every check happens here, before anything is made or run
    return run_walk(prepared, options, prepared.config.video_fps, simulate, report)
