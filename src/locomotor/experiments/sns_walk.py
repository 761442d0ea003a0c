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

from locomotor.analysis.sns_walk_metrics import SnsWalkMetrics, walk_metrics
from locomotor.analysis.sns_walk_plots import write_walk_plots
from locomotor.bodies.hexapod import drosophibot
from locomotor.control.sns.ctr_reflex import CtrReflex, fit_ctr_reflex
from locomotor.control.sns.walker import SnsWalker, WalkerParams
from locomotor.experiments.checks import warmup
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import (
    WalkResult,
    run_walk,
    simulate_walk,
    start_walk_report,
    write_metrics,
)
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import ClosedLoop, RunResult, check_duration, hexapod_loop, interrupted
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


def measure_walk(prepared: PreparedSnsWalk, result: RunResult) -> SnsWalkMetrics:
    """The walk of a prepared run, measured (see :mod:`locomotor.analysis.sns_walk_metrics`)."""
    config = prepared.config
    return walk_metrics(
        result, prepared.walker, prepared.reflex, prepared.hexapod.spec,
        translation=config.walker.translation, rotation=config.walker.rotation,
        warmup_s=config.warmup_s, record_dt=config.rates.record_dt, interrupted=interrupted(),
    )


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
    return simulate_walk(prepared, seed, measure_walk, progress, on_sample)


def report(
    result: WalkResult, out_dir: Path | str, video: Any = None, notes: list[str] | None = None,
) -> dict[str, Any]:
    """Write a walk's files into ``out_dir``; its metrics.

    Writes config.json, model.xml, wiring.txt, timeseries.npz, the PNGs, metrics.json and,
    with a ``video`` recorded, video.mp4.
    """
    from locomotor.experiments.output import run_ending, stage, write_video

    folder = start_walk_report(result, out_dir)
    # The network as a wiring diagram: every synapse and what it computes.
    wired = result.prepared.walker.wired
    (folder / "wiring.txt").write_text("\n".join(wired.wiring) + "\n")
    with stage("writing the plots"):
        write_walk_plots(result.run.recording, folder, result.prepared.config.rates.record_dt)
    write_video(folder, video)
    return write_metrics(folder, result.metrics.ended(**run_ending(list(notes or []))))


def run(config: SnsWalkConfig, options: RunOptions) -> dict[str, Any]:
    """Run ``sns-walk-v1``: :func:`evaluate`, then :func:`report`."""
    return run_walk(prepare(config), options, 30.0, simulate, report)
