"""Experiment ``walknet-compare-v1``: what the coordination rules and the attitude controller do.

Four walks of ``walknet-v1`` from the same tripod start and seed:

* rules off and on, under the same sideways pushes: stepping diagrams side by side, the
  legs' phase error from a tripod and the TCS over time (the paper's fig. 4);
* attitude control off and on, on the same uneven terrain: roll, pitch and yaw side by
  side (the paper's fig. 5).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.gait import debounce_contacts, roll_pitch_yaw, tripod_coordination_strength
from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.walknet.analysis import phase_series, tripod_error
from locomotor.control.walknet.controller import WalknetParams
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.walknet import (
    Perturb,
    PreparedWalknet,
    WalknetConfig,
    prepare,
    walk_metrics,
)
from locomotor.sim.loop import RunResult, interrupted

ARMS = ("rules_off", "rules_on", "attitude_off", "attitude_on")


@dataclass(frozen=True)
class WalknetCompareConfig:
    """Config of ``walknet-compare-v1`` (each arm is a ``walknet-v1`` config).

    Attributes:
        duration: Simulated time of each arm, s.
        period_s: Reference step cycle, s.
        push_force_bw: Push force of the rules arms, share of the body weight.
        push_interval_s: Mean time between pushes, s.
        terrain_amplitude_bl: Bump height of the attitude arms' terrain, body lengths.
        terrain_cell_bl: Grid spacing of the terrain, body lengths.
        terrain_seed: Seed of the terrain.
        attitude_kp: Attitude controller: CTr speed per radian of tilt, 1/s.
        attitude_kd: Attitude controller: CTr speed per tilt speed.
        attitude_ki: Attitude controller: speed of the body's posture tilt per radian of
            tilt, 1/s.
        attitude_deadband_deg: Attitude controller: tilt left alone, degrees.
        window_s: Window of the TCS-over-time curve, s.
        warmup_s: Seconds skipped by the metrics.
    """

    duration: float = 20.0
    period_s: float = 0.2
    push_force_bw: float = 0.05
    push_interval_s: float = 1.0
    terrain_amplitude_bl: float = 0.1
    terrain_cell_bl: float = 0.25
    terrain_seed: int = 3
    attitude_kp: float = 10.0
    attitude_kd: float = 1.0
    attitude_ki: float = 2.0
    attitude_deadband_deg: float = 0.3
    window_s: float = 2.0
    warmup_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.window_s) and 0 < self.window_s <= self.duration):
            raise ConfigError(
                f"window_s = {self.window_s!r}: expected seconds in (0, duration = "
                f"{self.duration!r}]"
            )
        for arm in ARMS:  # every arm's checks, before anything runs
            self.arm(arm)

    def arm(self, name: str) -> WalknetConfig:
        """The ``walknet-v1`` config of one arm."""
        settings = {
            "rules_off": (False, False, Perturb.PUSHES),
            "rules_on": (True, False, Perturb.PUSHES),
            "attitude_off": (True, False, Perturb.TERRAIN),
            "attitude_on": (True, True, Perturb.TERRAIN),
        }
        rules, attitude, perturb = settings[name]
        return WalknetConfig(
            duration=self.duration,
            perturb=perturb,
            push_force_bw=self.push_force_bw,
            push_interval_s=self.push_interval_s,
            terrain_amplitude_bl=self.terrain_amplitude_bl,
            terrain_cell_bl=self.terrain_cell_bl,
            terrain_seed=self.terrain_seed,
            warmup_s=self.warmup_s,
            controller=WalknetParams(
                period_s=self.period_s,
                rules=rules,
                attitude=attitude,
                attitude_kp=self.attitude_kp,
                attitude_kd=self.attitude_kd,
                attitude_ki=self.attitude_ki,
                attitude_deadband_deg=self.attitude_deadband_deg,
            ),
        )


def tcs_over_time(contacts: np.ndarray, dt: float, window_s: float) -> tuple[np.ndarray, ...]:
    """TCS in consecutive windows: ``(window centres s, tcs)`` (NaN without an episode)."""
    size = max(2, round(window_s / dt))
    centres, values = [], []
    for start in range(0, contacts.shape[0] - size + 1, size):
        centres.append((start + 0.5 * size) * dt)
        values.append(tripod_coordination_strength(contacts[start : start + size], dt))
    return np.array(centres), np.array(values)


def _plot_rules(runs: dict[str, tuple[PreparedWalknet, RunResult]], config: WalknetCompareConfig,
                path: Path) -> None:
    import matplotlib.pyplot as plt

    from locomotor.analysis.plots import plot_stepping_diagram

    figure, axes = plt.subplots(2, 2, figsize=(13, 7), gridspec_kw={"height_ratios": [1, 1]})
    for column, arm in enumerate(("rules_off", "rules_on")):
        prepared, result = runs[arm]
        rec = result.recording
        dt = prepared.config.rates.record_dt
        contacts = debounce_contacts(rec.foot_contact, max(1, round(0.06 * config.period_s / dt)))
        # The last ten cycles: by then the unruled tripod has drifted apart.
        first = slice(max(0, len(rec) - round(10 * config.period_s / dt)), None)
        plot_stepping_diagram(contacts[first], dt, LEG_NAMES, ax=axes[0, column],
                              title=f"rules {arm.split('_')[1]}: last 10 cycles")
        times, phases = phase_series(prepared.controller.events, 0.0)
        error = np.nanmax(tripod_error(phases), axis=1)
        centres, tcs = tcs_over_time(contacts, dt, config.window_s)
        ax = axes[1, column]
        ax.plot(times, error, lw=1, label="largest leg phase error from a tripod (cycles)")
        ax.plot(centres, tcs, "o-", label=f"TCS per {config.window_s:g} s")
        ax.set(xlabel="time (s)", ylim=(-0.02, 1.02))
        ax.legend(fontsize=8, loc="center right")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _plot_attitude(runs: dict[str, tuple[PreparedWalknet, RunResult]], path: Path) -> None:
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, 2, figsize=(12, 7), sharex=True, sharey="row")
    for column, arm in enumerate(("attitude_off", "attitude_on")):
        rec = runs[arm][1].recording
        rpy = np.degrees(roll_pitch_yaw(rec.body_quat))
        for row, name in enumerate(("roll", "pitch", "yaw")):
            axes[row, column].plot(rec.time, rpy[:, row], lw=0.8)
            axes[row, column].set_ylabel(f"{name} (deg)")
        axes[0, column].set_title(f"attitude control {arm.split('_')[1]}, uneven terrain")
        axes[2, column].set_xlabel("time (s)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _reduction(off: float | None, on: float | None) -> float | None:
    if off is None or on is None or off <= 0:
        return None
    return 1.0 - on / off


@dataclass
class CompareResult:
    """What :func:`evaluate` gives: the arms that walked, measured; nothing written.

    Attributes:
        config: The config.
        seed: The seed every arm walked with.
        prepared: Every arm's prepared walk.
        runs: The run of each arm that walked (all four, unless Ctrl-C stopped the job: then
            the arms before it, and the one it stopped, with what that one recorded).
        metrics: Every arm's metrics (None for an arm that did not walk) and the
            comparisons (None where an arm they need is missing).
    """

    config: WalknetCompareConfig
    seed: int
    prepared: dict[str, PreparedWalknet]
    runs: dict[str, RunResult]
    metrics: dict[str, Any]


def prepare_arms(config: WalknetCompareConfig) -> dict[str, PreparedWalknet]:
    """Build and check the four arms (raises ConfigError on bad input)."""
    from locomotor.experiments.output import stage

    # Four models to build (seconds): a slow start is seen to go on, yet bad input found
    # here stays the one line that names it.
    with stage("building the four arms", quiet_first=True):
        return {arm: prepare(config.arm(arm)) for arm in ARMS}


def evaluate(config: WalknetCompareConfig, seed: int = 0) -> CompareResult:
    """Walk the four arms in memory and compare them."""
    return simulate(config, prepare_arms(config), seed)


def simulate(
    config: WalknetCompareConfig, prepared: dict[str, PreparedWalknet], seed: int,
    progress: Callable[[int], None] | None = None,
) -> CompareResult:
    """:func:`evaluate` of prepared arms, with a progress hook (control steps of all arms).

    A Ctrl-C (inside :func:`~locomotor.sim.loop.keep_on_interrupt`) ends the arm that is
    walking with what it recorded, and no later arm starts.
    """
    from locomotor.experiments.output import stage

    runs: dict[str, RunResult] = {}
    for arm in ARMS:
        if interrupted():
            break
        runs[arm] = prepared[arm].loop.run(config.duration, np.random.default_rng(seed),
                                           progress=progress)
    with stage(f"measuring the {'four walks' if len(runs) == len(ARMS) else 'walks'}"):
        arms = {arm: walk_metrics(prepared[arm], runs[arm]) if arm in runs else None
                for arm in ARMS}
    return CompareResult(config, seed, prepared, runs, comparison_metrics(arms, seed))


def comparison_metrics(arms: dict[str, dict[str, Any] | None], seed: int) -> dict[str, Any]:
    """Every arm's metrics and the comparisons of the two pairs."""
    def metric(arm: str, key: str) -> Any:
        return None if arms[arm] is None else arms[arm].get(key)

    return {
        "arms": arms,
        "phase_drift_cycles_rules_off": metric("rules_off", "phase_drift_cycles"),
        "phase_drift_cycles_rules_on": metric("rules_on", "phase_drift_cycles"),
        "max_tripod_phase_error_rules_off": metric("rules_off", "max_tripod_phase_error"),
        "max_tripod_phase_error_rules_on": metric("rules_on", "max_tripod_phase_error"),
        "tcs_rules_off": metric("rules_off", "tcs"),
        "tcs_rules_on": metric("rules_on", "tcs"),
        "rms_roll_reduction": _reduction(metric("attitude_off", "rms_roll_deg"),
                                         metric("attitude_on", "rms_roll_deg")),
        "rms_pitch_reduction": _reduction(metric("attitude_off", "rms_pitch_deg"),
                                          metric("attitude_on", "rms_pitch_deg")),
        # About level, a constant tilt removed counts as levelling; about the mean it does
        # not, so both are reported, and the mean tilt of each arm beside them.
        "rms_roll_about_mean_reduction": _reduction(
            metric("attitude_off", "rms_roll_about_mean_deg"),
            metric("attitude_on", "rms_roll_about_mean_deg")),
        "rms_pitch_about_mean_reduction": _reduction(
            metric("attitude_off", "rms_pitch_about_mean_deg"),
            metric("attitude_on", "rms_pitch_about_mean_deg")),
        **{f"{key}_{arm}": metric(arm, key)
           for arm in ("attitude_off", "attitude_on")
           for key in ("rms_roll_deg", "rms_pitch_deg", "rms_roll_about_mean_deg",
                       "rms_pitch_about_mean_deg", "mean_roll_deg", "mean_pitch_deg")},
        "seed": seed,
    }


def report(result: CompareResult, out_dir: Path | str) -> dict[str, Any]:
    """Write the comparison's files into ``out_dir``; its metrics.

    Writes ``metrics.json`` (every arm's metrics and the comparisons), each arm's event
    log, ``rules_comparison.png`` and ``attitude_comparison.png`` (each once both of its
    arms walked).
    """
    from locomotor.experiments.output import finish_run, stage

    folder = start_run(out_dir, result.config, result.seed)
    for arm in result.runs:
        (folder / f"{arm}_events.json").write_text(json.dumps(
            [[round(t, 9), leg, code] for t, leg, code in result.prepared[arm].controller.events]))
    walked = {arm: (result.prepared[arm], run) for arm, run in result.runs.items()}
    with stage("writing the plots"):
        if {"rules_off", "rules_on"} <= set(walked):
            _plot_rules(walked, result.config, folder / "rules_comparison.png")
        if {"attitude_off", "attitude_on"} <= set(walked):
            _plot_attitude(walked, folder / "attitude_comparison.png")
    return finish_run(folder, dict(result.metrics), None, [])


def run(config: WalknetCompareConfig, options: RunOptions) -> dict[str, Any]:
    """Run the four arms and write their outputs: :func:`evaluate`, then :func:`report`.

    Returns:
        The metrics without the arms' own (``metrics.json`` holds them all).
    """
    from locomotor.experiments.output import ProgressBar

    prepared = prepare_arms(config)
    rates = prepared[ARMS[0]].config.rates
    steps = rates.control_steps(config.duration)
    # Simulated seconds of the four arms together, one after the other.
    with ProgressBar(len(ARMS) * steps, enabled=options.progress,
                     step_s=rates.control_dt) as bar:
        result = simulate(config, prepared, options.seed, progress=bar.update)
    metrics = report(result, options.out_dir)
    return {k: v for k, v in metrics.items() if k != "arms"}
