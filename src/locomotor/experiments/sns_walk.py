"""Experiment ``sns-walk-v1``: the Drosophibot walker (synthetic nervous system) walking.

The descending commands ``translation`` (forward +) and ``rotation`` (left +) set the
direction; the run reports speed, heading and turning rate, the step period of the leg
networks, the tripod coordination strength, each leg's FTi motion in swing and stance and
when in stance its load peaks (the paper's fig. 8), and the kinematic check of the CTr
reflex (fig. 3c).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.gait import debounce_contacts, gait_summary, heading_series
from locomotor.bodies.hexapod import drosophibot
from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.sns.ctr_reflex import CtrReflex, fit_ctr_reflex
from locomotor.control.sns.walker import SnsWalker, WalkerParams
from locomotor.experiments.checks import warmup
from locomotor.experiments.config import ConfigError, json_clean
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import WalkResult, run_walk, simulate_walk, start_walk_report
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import ClosedLoop, RunResult, check_duration, hexapod_loop
from locomotor.sim.model import HexapodModel, build_hexapod_model
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import FlatWorld


def _default_rates() -> Rates:
    return Rates(physics_dt=1e-3, control_dt=1e-2, record_dt=2e-2)


@dataclass(frozen=True)
class SnsWalkConfig:
    """Config of ``sns-walk-v1``: the walker's own parameters and the run's rates.

    Attributes:
        duration: Simulated time, s.
        warmup_s: Seconds skipped by the metrics (the walk starts from a synchronous tripod
            and takes about 30 s to settle into its gait).
        contact_threshold_bw: Foot force counted as contact, share of the body weight.
        walker: The walker: descending commands (``walker.translation`` in [-1, 1], +
            forward; ``walker.rotation``, + turns left), network, reflex and interface.
        rates: Physics step, control step and recording interval, s; the walker's neural
            step must divide the control step.
    """

    duration: float = param(90.0, unit="s", low=0.0, low_open=True)
    warmup_s: float = param(30.0, unit="s", low=0.0)
    contact_threshold_bw: float = param(5e-4, low=0.0, low_open=True)
    walker: WalkerParams = field(default_factory=WalkerParams)
    rates: Rates = field(default_factory=_default_rates)

    def __post_init__(self) -> None:
        try:
            check_fields(self)
            self.rates.neural_substeps(self.walker.neural_dt_ms, "walker.neural_dt_ms")
            check_duration(self.duration, self.rates)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        warmup(self)


@dataclass
class PreparedSnsWalk:
    """Everything a run needs, built and checked before any file is written."""

    config: SnsWalkConfig
    hexapod: HexapodModel
    reflex: CtrReflex
    walker: SnsWalker
    loop: ClosedLoop


def prepare(config: SnsWalkConfig) -> PreparedSnsWalk:
    """Build the body on ground wide enough for the run, fit the reflex, build the walker."""
    spec = drosophibot()
    size = max(5.0, 0.5 * config.duration)  # half-extent, m: no walk leaves it
    hexapod = build_hexapod_model(spec, FlatWorld(size=size), config.rates.physics_dt)
    reflex = fit_ctr_reflex(hexapod)
    walker = SnsWalker(hexapod, reflex, config.walker)
    loop = hexapod_loop(hexapod, config.rates, walker,
                        contact_threshold_bw=config.contact_threshold_bw)
    try:  # a recording too large for the memory is refused here, before anything is written
        loop.check_run(config.duration)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    return PreparedSnsWalk(config, hexapod, reflex, walker, loop)


def _stance_intervals(stance: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) sample indices of each complete stance of one leg."""
    edges = np.diff(stance.astype(np.int8))
    starts = np.flatnonzero(edges == 1) + 1
    ends = np.flatnonzero(edges == -1) + 1
    return [(s, int(ends[ends > s][0])) for s in starts if (ends > s).any()]


def _peak_shares(load: np.ndarray, intervals: list[tuple[int, int]]) -> float | None:
    """Mean place of the load's peak within each interval, as a share of the interval."""
    shares = [np.argmax(load[s:e]) / (e - s - 1) for s, e in intervals if e - s > 2]
    return float(np.mean(shares)) if shares else None


def leg_patterns(prepared: PreparedSnsWalk, result: RunResult) -> dict[str, Any]:
    """FTi motion in swing and stance, and the load peak's place in stance, per leg.

    The FTi phases come from the leg networks' CTr half-centres; the FTi change is the mean
    over complete phases of the joint's angle at the phase's end minus at its start. The load
    peak's place is measured twice: within each ground contact (the foot's stance, from the
    contacts debounced over 0.1 s; the load exists only then) and within each network stance,
    which starts while the CTr is still lowering the foot.
    """
    rec, config = result.recording, prepared.config
    keep = rec.time >= config.warmup_s
    stance = rec.signal("stance")[keep] > 0.5
    load = rec.signal("load")[keep]
    fti = rec.joint_pos[keep][:, 2::3]
    window = max(1, round(0.1 / config.rates.record_dt))
    contact = debounce_contacts(rec.foot_contact, window)[keep]
    out: dict[str, Any] = {"fti_change_in_stance_deg": {}, "fti_change_in_swing_deg": {},
                           "load_peak_share_of_contact": {},
                           "load_peak_share_of_network_stance": {}}
    for leg, name in enumerate(LEG_NAMES):
        stances = _stance_intervals(stance[:, leg])
        swings = _stance_intervals(~stance[:, leg])
        out["fti_change_in_stance_deg"][name] = float(np.degrees(
            np.mean([fti[e - 1, leg] - fti[s, leg] for s, e in stances]))) if stances else None
        out["fti_change_in_swing_deg"][name] = float(np.degrees(
            np.mean([fti[e - 1, leg] - fti[s, leg] for s, e in swings]))) if swings else None
        out["load_peak_share_of_contact"][name] = _peak_shares(
            load[:, leg], _stance_intervals(contact[:, leg]))
        out["load_peak_share_of_network_stance"][name] = _peak_shares(load[:, leg], stances)
    return out


# The metrics of the walk after its warm-up (None when the run stopped before it ended).
MEASURED_KEYS = (
    "speed_m_per_s", "speed_bl_per_s", "heading_drift_deg", "turn_rate_deg_per_s",
    "step_period_s", "tcs", "tcs_episodes", "tcs_skipped", "duty_factor",
    "max_legs_in_swing", "falls", "fti_change_in_stance_deg", "fti_change_in_swing_deg",
    "load_peak_share_of_contact", "load_peak_share_of_network_stance",
)


def walk_metrics(prepared: PreparedSnsWalk, result: RunResult) -> dict[str, Any]:
    """Speed, heading, period, coordination, per-leg patterns and the reflex check.

    Everything but the reflex check and the network's size is measured after the warm-up;
    a run that stopped (went unstable) before two samples of it were recorded has nothing
    to measure there, and those metrics are None.
    """
    config, rec = prepared.config, result.recording
    reflex = prepared.reflex
    metrics: dict[str, Any] = {
        "sim_seconds": round(result.sim_seconds, 9),
        "wall_seconds": result.wall_seconds,
        "real_time_factor": result.real_time_factor,
        "unstable": None if result.unstable is None else str(result.unstable),
        "translation": config.walker.translation,
        "rotation": config.walker.rotation,
        "ctr_reflex_r_squared": dict(zip(LEG_NAMES, reflex.r_squared.tolist(), strict=True)),
        "ground_penetration_without_reflex_femur": dict(
            zip(LEG_NAMES, reflex.penetration_rest.tolist(), strict=True)),
        "ground_penetration_with_reflex_femur": dict(
            zip(LEG_NAMES, reflex.penetration_reflex.tolist(), strict=True)),
        "measured_from_s": config.warmup_s,
        "n_neurons": prepared.walker.network.n_neurons,
        "n_synapses": prepared.walker.network.n_synapses,
    }
    if len(rec) - round(config.warmup_s / config.rates.record_dt) >= 2:
        metrics.update(_measured_metrics(prepared, result))
        metrics.update(leg_patterns(prepared, result))
    else:
        metrics.update(dict.fromkeys(MEASURED_KEYS, None))
    return json_clean(metrics)


def _measured_metrics(prepared: PreparedSnsWalk, result: RunResult) -> dict[str, Any]:
    """Speed, heading, turning rate, step period and coordination after the warm-up."""
    config, spec, rec = prepared.config, prepared.hexapod.spec, result.recording
    summary = gait_summary(
        rec.foot_contact, rec.body_pos, rec.body_quat, config.rates.record_dt,
        spec.body_length,
        warmup_s=config.warmup_s, min_height=0.5 * spec.standing_height, min_run_s=0.1,
    )
    keep = rec.time >= config.warmup_s
    heading = heading_series(rec.body_quat[keep])
    span = float(rec.time[keep][-1] - rec.time[keep][0])
    stance = rec.signal("stance")[keep] > 0.5
    periods = []
    for leg in range(6):
        onsets = np.flatnonzero(np.diff(stance[:, leg].astype(np.int8)) == 1)
        periods.extend(np.diff(rec.time[keep][onsets]).tolist())
    return {
        "speed_m_per_s": summary["speed_m_s"],
        "speed_bl_per_s": summary["speed_bl_s"],
        "heading_drift_deg": summary["heading_drift_deg"],
        "turn_rate_deg_per_s": float(np.degrees(heading[-1] - heading[0]) / span)
        if span > 0 else None,
        "step_period_s": float(np.median(periods)) if periods else None,
        "tcs": summary["tcs"],
        "tcs_episodes": summary["tcs_episodes"],
        "tcs_skipped": summary["tcs_skipped"],
        "duty_factor": dict(zip(LEG_NAMES, summary["duty_factor"], strict=True)),
        "max_legs_in_swing": summary["max_legs_in_swing"],
        "falls": summary["falls"],
    }


def write_plots(prepared: PreparedSnsWalk, result: RunResult, out_dir: Path) -> list[str]:
    """Stepping diagram, joint traces per leg, load and strain per leg, path and heading."""
    import matplotlib.pyplot as plt

    from locomotor.analysis.plots import (
        plot_com_path,
        plot_load_and_strain,
        plot_stepping_diagram,
    )

    rec, config = result.recording, prepared.config
    if len(rec) < 2:
        return []
    dt = config.rates.record_dt
    last = slice(max(0, len(rec) - round(5 * 2.2 / dt)), None)  # about five cycles
    contacts = debounce_contacts(rec.foot_contact, max(1, round(0.1 / dt)))
    plot_stepping_diagram(contacts[last], dt, LEG_NAMES, title="sns walker, last 5 cycles",
                          path=out_dir / "stepping_diagram.png", t0=float(rec.time[last][0]))
    plot_com_path(rec.body_pos, path=out_dir / "com_path.png")
    t = rec.time[last]
    figure, axes = plt.subplots(3, 6, figsize=(16, 7), sharex=True)
    for leg, name in enumerate(LEG_NAMES):
        for joint, joint_name in enumerate(("ThC", "CTr", "FTi")):
            ax = axes[joint, leg]
            ax.plot(t, np.degrees(rec.joint_pos[last, 3 * leg + joint]), lw=1)
            ax.set_title(f"{name} {joint_name}", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    figure.tight_layout()
    figure.savefig(out_dir / "joint_traces.png", dpi=90)
    plt.close(figure)
    plot_load_and_strain(t, rec.signal("load")[last], rec.signal("strain")[last], LEG_NAMES,
                         path=out_dir / "load_and_strain.png")
    return ["stepping_diagram.png", "com_path.png", "joint_traces.png", "load_and_strain.png"]


def evaluate(config: SnsWalkConfig, seed: int = 0) -> WalkResult:
    """Walk ``sns-walk-v1`` in memory: config and seed in, recording and metrics out.

    Raises:
        ConfigError: On a bad config, before anything runs.
    """
    return simulate(prepare(config), seed)


def simulate(
    prepared: PreparedSnsWalk,
    seed: int,
    progress: Callable[[int], None] | None = None,
    on_sample: Callable[[Any], None] | None = None,
) -> WalkResult:
    """:func:`evaluate` of a prepared walk, with a progress and a per-sample hook."""
    return simulate_walk(prepared, seed, walk_metrics, progress, on_sample)


def report(
    result: WalkResult, out_dir: Path | str, video: Any = None, notes: list[str] | None = None,
) -> dict[str, Any]:
    """Write a walk's files into ``out_dir``; its metrics.

    Writes config.json, model.xml, wiring.txt, timeseries.npz, the PNGs, metrics.json and,
    with a ``video`` recorded, video.mp4.
    """
    from locomotor.experiments.output import finish_run, stage

    folder = start_walk_report(result, out_dir)
    # The network as a wiring diagram: every synapse and what it computes.
    wired = result.prepared.walker.wired
    (folder / "wiring.txt").write_text("\n".join(wired.wiring) + "\n")
    with stage("writing the plots"):
        write_plots(result.prepared, result.run, folder)
    return finish_run(folder, dict(result.metrics), video, list(notes or []))


def run(config: SnsWalkConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``sns-walk-v1``: :func:`evaluate`, then :func:`report`."""
    return run_walk(prepare(config), options, 30.0, simulate, report)
