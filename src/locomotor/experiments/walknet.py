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

from locomotor.analysis.gait import debounce_contacts, gait_summary
from locomotor.bodies.hexapod import fly
from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.walknet.analysis import (
    fit_to_reference,
    fit_to_uniform_reference,
    mean_step_period,
    phase_drift,
    phase_series,
    tripod_error,
)
from locomotor.control.walknet.controller import WalknetController, WalknetParams
from locomotor.experiments.checks import warmup
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import WalkResult, start_walk_report
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import ClosedLoop, RunResult, SimulationUnstable, hexapod_loop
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
    terrain_seed: int = 3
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


def switch(on: bool) -> str:
    """``"on"`` or ``"off"``, as the metrics and titles name a rule or controller."""
    return "on" if on else "off"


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


def walk_metrics(prepared: PreparedWalknet, result: RunResult) -> dict[str, Any]:
    """Gait, attitude, leg phases (from the networks' events) and fit to the reference."""
    config, spec = prepared.config, prepared.hexapod.spec
    controller, rec = prepared.controller, result.recording
    metrics: dict[str, Any] = {
        "sim_seconds": round(result.sim_seconds, 9),
        "wall_seconds": result.wall_seconds,
        "real_time_factor": result.real_time_factor,
        "unstable": None if result.unstable is None else str(result.unstable),
        "rules": switch(config.controller.rules),
        "attitude": switch(config.controller.attitude),
        "perturb": config.perturb.value,
    }
    warmup = min(config.warmup_s, max(0.0, rec.time[-1] - 2 * config.rates.record_dt))
    if len(rec) < 3:
        return metrics
    summary = gait_summary(
        rec.foot_contact, rec.body_pos, rec.body_quat, config.rates.record_dt, spec.body_length,
        warmup_s=warmup, min_height=0.5 * spec.standing_height,
        min_run_s=0.06 * config.controller.period_s,
    )
    times, phases = phase_series(controller.events, warmup)
    errors = tripod_error(phases)
    fit = _joint_fit(prepared, rec.time, rec.joint_pos, warmup)
    blocked = [code for _, _, code in controller.events if code >= 4]
    path = _path_speed(rec.time, rec.body_pos, times)
    metrics.update(
        speed_m_per_s=summary["speed_m_s"],
        speed_bl_per_s=summary["speed_bl_s"],
        path_speed_bl_per_s=None if path is None else path / spec.body_length,
        tcs=summary["tcs"],
        tcs_episodes=summary["tcs_episodes"],
        tcs_skipped=summary["tcs_skipped"],
        falls=summary["falls"],
        max_legs_in_swing=summary["max_legs_in_swing"],
        duty_factor=dict(zip(LEG_NAMES, summary["duty_factor"], strict=True)),
        contact_leg_phases=dict(zip(LEG_NAMES, summary["leg_phases"], strict=True)),
        rms_roll_deg=summary["rms_roll_deg"],
        rms_pitch_deg=summary["rms_pitch_deg"],
        rms_roll_about_mean_deg=summary["rms_roll_about_mean_deg"],
        rms_pitch_about_mean_deg=summary["rms_pitch_about_mean_deg"],
        mean_roll_deg=summary["mean_roll_deg"],
        mean_pitch_deg=summary["mean_pitch_deg"],
        heading_drift_deg=summary["heading_drift_deg"],
        cycles=int(len(times)),
        step_period_s=float(np.diff(times).mean()) if len(times) > 1 else None,
        max_tripod_phase_error=float(np.nanmax(errors)) if np.isfinite(errors).any() else None,
        mean_tripod_phase_error=float(np.nanmean(errors)) if np.isfinite(errors).any() else None,
        phase_drift_cycles=phase_drift(phases),
        rule_holds=len(blocked),
        **fit,
        measured_from_s=warmup,
    )
    pushes = prepared.loop.perturbation
    if isinstance(pushes, LateralPushes):
        metrics.update(_push_response(pushes, rec.time, rec.body_pos, rec.body_quat,
                                      spec.body_length))
    return json_clean(metrics)


def _joint_fit(
    prepared: PreparedWalknet, times: np.ndarray, joint_pos: np.ndarray, t_start: float
) -> dict[str, Any]:
    """Joint traces against the reference, phase-aligned and uniformly timed.

    ``joint_rms_error_deg_phase_aligned`` and ``coxa_correlation_phase_aligned``: the
    reference time-warped by the networks' own phase events (timing errors aligned away);
    ``..._uniform``: the reference stretched by one constant factor onto the walk's mean
    step period (``uniform_reference_period_s``), one constant phase offset per leg
    (timing errors count).
    """
    controller = prepared.controller
    reference, joints = controller.reference, ("ThC", "CTr", "FTi")
    aligned = fit_to_reference(controller.events, times, joint_pos, reference, t_start)
    period = mean_step_period(controller.events, t_start)
    uniform: dict[str, Any] = {}
    if period is not None:
        uniform = fit_to_uniform_reference(times, joint_pos, reference, period, t_start)
    out: dict[str, Any] = {"uniform_reference_period_s": period}
    for kind, fit in (("phase_aligned", aligned), ("uniform", uniform)):
        out[f"joint_rms_error_deg_{kind}"] = dict(
            zip(joints, fit.get(f"rms_error_deg_{kind}") or [], strict=False))
        out[f"coxa_correlation_{kind}"] = dict(
            zip(LEG_NAMES, fit.get(f"coxa_correlation_{kind}") or [], strict=False))
    return out


def _push_response(
    pushes: LateralPushes, times: np.ndarray, body_pos: np.ndarray, quat: np.ndarray,
    body_length: float,
) -> dict[str, Any]:
    """How hard the pushes hit: the thorax's sideways speed during them and between them."""
    from locomotor.analysis.gait import heading_series

    dt = float(times[1] - times[0])
    velocity = np.gradient(body_pos[:, :2], dt, axis=0)
    heading = heading_series(quat)
    sideways = np.abs(-np.sin(heading) * velocity[:, 0] + np.cos(heading) * velocity[:, 1])
    starts = pushes.times[pushes.times < times[-1] - pushes.duration_s]
    peaks = []
    pushed = np.zeros(times.size, dtype=bool)
    for start in starts:
        inside = (times >= start) & (times < start + pushes.duration_s + 0.05)
        pushed |= inside
        if inside.any():
            peaks.append(float(sideways[inside].max()))
    quiet = sideways[~pushed]
    return {
        "pushes": len(peaks),
        "push_peak_sideways_speed_bl_per_s": float(np.mean(peaks)) / body_length if peaks
        else None,
        "quiet_sideways_speed_bl_per_s": float(np.percentile(quiet, 95)) / body_length
        if quiet.size else None,
    }


def _path_speed(
    times: np.ndarray, body_pos: np.ndarray, cycle_starts: np.ndarray
) -> float | None:
    """Walking speed along the path, m/s (None with fewer than 3 cycles).

    The thorax is sampled once per step cycle (at L1's stance onsets, which removes the
    sway within a step); the speed is the length of that path over its time. Unlike the net
    forward speed this does not shrink when the walk curves.
    """
    if len(cycle_starts) < 3:
        return None
    rows = np.searchsorted(times, cycle_starts).clip(0, len(times) - 1)
    xy = body_pos[rows, :2]
    length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    return length / float(times[rows[-1]] - times[rows[0]])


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
) -> tuple[Any, dict[str, Any]]:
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


def learn_from_walk(prepared: PreparedWalknet, result: RunResult) -> tuple[Any, dict[str, Any]]:
    """Learn the event timing of a finished :func:`learning_walk` into a CPG.

    The virtual sensors learn from the whole walk after the warm-up. The internal
    estimator learns from its first half and predicts each next event of the second half
    (held out), running beside the real sensors.

    Returns:
        ``(virtual_sensors, learning_metrics)``.
    """
    from locomotor.control.walknet.virtual import PhaseEstimator, VirtualSensors, learn_timing

    config = prepared.config
    events = list(prepared.controller.events)
    real = walk_metrics(prepared, result)
    timing = learn_timing(events, config.warmup_s, config.learn_s)
    middle = 0.5 * (config.warmup_s + config.learn_s)
    estimator = PhaseEstimator(learn_timing(events, config.warmup_s, middle), t_start=middle)
    estimator.update(events, config.learn_s)
    learning = {
        "learn_s": config.learn_s,
        "real_sensor_speed_bl_per_s": real.get("speed_bl_per_s"),
        "real_sensor_path_speed_bl_per_s": real.get("path_speed_bl_per_s"),
        "real_sensor_falls": real.get("falls"),
        "real_sensor_tcs": real.get("tcs"),
        "learned_period_s": timing.period_s,
        "learned_phases": {
            leg: dict(zip(("early_stance", "late_stance", "early_swing", "late_swing"),
                          timing.phases[k].tolist(), strict=True))
            for k, leg in enumerate(LEG_NAMES)
        },
        "estimator": estimator.summary(),
    }
    return VirtualSensors(timing), learning


def write_plots(prepared: PreparedWalknet, result: RunResult, out_dir: Path) -> list[str]:
    """Stepping diagram, joint traces against the reference, leg phases and attitude."""
    import matplotlib.pyplot as plt

    from locomotor.analysis.gait import roll_pitch_yaw
    from locomotor.analysis.plots import plot_attitude, plot_stepping_diagram

    rec, config = result.recording, prepared.config
    if len(rec) < 2:
        return []
    dt, period = config.rates.record_dt, config.controller.period_s
    contacts = debounce_contacts(rec.foot_contact, max(1, round(0.06 * period / dt)))
    last = slice(max(0, len(rec) - round(10 * period / dt)), None)
    title = f"walknet, rules {switch(config.controller.rules)}, last 10 cycles"
    plot_stepping_diagram(contacts[last], dt, LEG_NAMES, title=title,
                          path=out_dir / "stepping_diagram.png", t0=float(rec.time[last][0]))
    plot_attitude(rec.time, roll_pitch_yaw(rec.body_quat), path=out_dir / "attitude.png")
    times, phases = phase_series(prepared.controller.events, 0.0)
    figure, ax = plt.subplots(figsize=(8, 3.5))
    for leg in range(1, len(LEG_NAMES)):
        ax.plot(times, phases[:, leg], ".-", label=LEG_NAMES[leg])
    ax.set(xlabel="time (s)", ylabel="stance onset phase vs L1 (cycles)", ylim=(-0.05, 1.05))
    ax.legend(ncol=5, fontsize=8)
    figure.tight_layout()
    figure.savefig(out_dir / "leg_phases.png", dpi=100)
    plt.close(figure)
    return ["stepping_diagram.png", "attitude.png", "leg_phases.png"]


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
    from locomotor.experiments.output import finish_run, stage

    folder = start_walk_report(result, out_dir)
    events = result.prepared.controller.events
    (folder / "events.json").write_text(json.dumps(
        [[round(t, 9), leg, code] for t, leg, code in events]) + "\n")
    with stage("writing the plots"):
        write_plots(result.prepared, result.run, folder)
    return finish_run(folder, dict(result.metrics), video, list(notes or []))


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
) -> tuple[RunResult, dict[str, Any] | None]:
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
    prepared: PreparedWalknet, result: RunResult, learning: dict[str, Any] | None,
) -> dict[str, Any]:
    """The metrics of the run's last walk, with what the virtual sensors learned.

    A learning walk that ended the run (unstable, or stopped by Ctrl-C) is measured as the
    real-sensor walk it is. An unstable one says when and in which walk (``unstable_in``);
    an interrupted one says in which walk it was stopped (``interrupted_in``), and its
    ``virtual_sensors`` is null, since nothing was learned and the virtual-sensor walk
    never started.
    """
    config = prepared.config
    metrics = walk_metrics(prepared, result)
    metrics["sensors"] = config.sensors.value
    if learning is not None:
        metrics["virtual_sensors"] = learning
        real_speed = learning["real_sensor_path_speed_bl_per_s"]
        if real_speed and metrics.get("path_speed_bl_per_s") is not None:
            metrics["path_speed_ratio_virtual_to_real"] = (
                metrics["path_speed_bl_per_s"] / real_speed
            )
    elif config.sensors is Sensors.VIRTUAL:  # the learning walk ended the run
        if result.unstable is not None:
            message = learning_unstable_message(result.unstable, config.learn_s)
            metrics.update(unstable=message, unstable_in="learning_walk")
        else:
            metrics.update(interrupted_in="learning_walk", virtual_sensors=None)
    return metrics


__all__ = ["Perturb", "Sensors", "WalknetConfig", "evaluate", "prepare", "report",
           "run", "simulate", "walk_metrics"]
