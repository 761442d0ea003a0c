"""The shape every experiment shares: evaluate in memory, then report.

``evaluate(config, seed)`` builds and checks everything, simulates and measures; it writes
nothing. ``report(result, out_dir)`` writes the run's files and returns the metrics.
``run(config, options)``, what ``locomotor run`` calls, is the two (:func:`run_of`); for a
closed-loop walk, with a progress bar and, on request, a video whose frames are taken while
the walk runs (:func:`run_walk`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.metrics import Metrics

if TYPE_CHECKING:  # annotations only: an experiment without a body imports no physics
    from locomotor.sim.loop import ClosedLoop, RunResult
    from locomotor.sim.model import HexapodModel


class PreparedWalk(Protocol):
    """A walk built and checked, ready to run: its config, body and loop."""

    @property
    def config(self) -> Any:
        """The (resolved) config, with a ``duration`` in seconds."""

    @property
    def hexapod(self) -> HexapodModel:
        """The compiled body in its world."""

    @property
    def loop(self) -> ClosedLoop:
        """The closed loop that walks it."""


@dataclass
class WalkResult:
    """What a walk experiment's ``evaluate`` gives: nothing of it is on disk.

    Attributes:
        prepared: The resolved config, the compiled body, the controller and the loop.
        run: The recording and how the run ended.
        metrics: The run's metrics, as ``metrics.json`` holds them.
        seed: The seed it ran with.
    """

    prepared: Any
    run: RunResult
    metrics: Metrics | dict[str, Any]
    seed: int


Measure = Callable[[Any, "RunResult"], "Metrics | dict[str, Any]"]


def simulate_walk(
    prepared: PreparedWalk,
    seed: int,
    metrics: Measure,
    progress: Callable[[int], None] | None = None,
    on_sample: Callable[[Any], None] | None = None,
) -> WalkResult:
    """Walk a prepared run for its config's duration and measure it.

    Args:
        prepared: The run as its experiment's ``prepare`` built it.
        seed: Seed of every random number the walk draws.
        metrics: The experiment's metrics of ``(prepared, run result)``.
        progress: Called with the number of control steps done, now and then.
        on_sample: Called with the MuJoCo data at every recorded sample (a video's frames).
    """
    result = prepared.loop.run(prepared.config.duration, np.random.default_rng(seed),
                               progress=progress, on_sample=on_sample)
    return WalkResult(prepared, result, metrics(prepared, result), seed)


def start_walk_report(result: WalkResult, out_dir: Path | str) -> Path:
    """Make the run's folder with ``config.json``, ``model.xml`` and ``timeseries.npz``."""
    folder = start_run(out_dir, result.prepared.config, result.seed)
    (folder / "model.xml").write_text(result.prepared.hexapod.xml)
    result.run.recording.save(str(folder / "timeseries.npz"))
    return folder


Simulate = Callable[..., WalkResult]
Report = Callable[[WalkResult, Path, Any, list[str]], dict[str, Any]]


def run_walk(
    prepared: PreparedWalk, options: RunOptions, video_fps: float, simulate: Simulate,
    report: Report,
) -> dict[str, Any]:
    """``simulate`` with a progress bar and the video ``options`` ask for, then ``report``."""
    from locomotor.experiments.output import ProgressBar, attach_video

    video, on_sample, notes = attach_video(prepared.hexapod.model, video_fps, options.video,
                                           full=options.video_full)
    rates = prepared.loop.rates
    n_steps = rates.control_steps(prepared.config.duration)
    with ProgressBar(n_steps, enabled=options.progress, step_s=rates.control_dt) as bar:
        result = simulate(prepared, options.seed, progress=bar.update, on_sample=on_sample)
    return report(result, options.out_dir, video, notes)


def write_metrics(out_dir: Path, metrics: Metrics | dict[str, Any]) -> dict[str, Any]:
    """Write ``metrics.json`` (sorted keys, strict JSON as the metrics are).

    Returns:
        The metrics as ``metrics.json`` holds them (:meth:`Metrics.as_dict`).
    """
    plain = metrics.as_dict() if isinstance(metrics, Metrics) else metrics
    (out_dir / "metrics.json").write_text(json.dumps(plain, indent=2, sort_keys=True) + "\n")
    return plain


def run_of(
    evaluate: Callable[[Any, int], Any], report: Callable[[Any, Path], dict[str, Any]],
) -> Callable[[Any, RunOptions], dict[str, Any]]:
    """The ``run(config, options)`` of an experiment that is ``evaluate`` then ``report``.

    For experiments without a progress bar or a video; the seed and folder come from the
    options.
    """
    def run(config: Any, options: RunOptions) -> dict[str, Any]:
        """Evaluate ``config`` with the options' seed, then report into their folder.

        Raises:
            ConfigError: On a bad config or seed, before anything is written.
        """
        return report(evaluate(config, options.seed), options.out_dir)

    run.__module__ = evaluate.__module__  # the experiment's own, as its entry point names it
    return run
