"""Named, versioned experiments: an id maps to a default config and a run function."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from locomotor.experiments.config import ConfigError


@dataclass(frozen=True)
class RunOptions:
    """How to run an experiment, apart from its config.

    Attributes:
        out_dir: Folder the run writes to (created by the run).
        seed: Seed of every random number the run draws.
        video: Whether to render ``video.mp4``.
        video_full: Whether that video has shadows and reflections (about 5x slower to
            render in software than the default).
        progress: Whether to show a progress bar on long runs.
    """

    out_dir: Path
    seed: int = 0
    video: bool = False
    video_full: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        # Checked here, before any experiment starts, so that a bad seed writes nothing.
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed = {self.seed!r}: expected an integer >= 0")


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes:
        id: Versioned id, e.g. ``hexapod-cpg-v1``; a changed behaviour gets a new version.
        description: One line for ``locomotor list``.
        default_config: Config used when no ``--set`` is given.
        run: Builds everything from the config, runs, writes its outputs and returns
            its metrics. Bad input is refused with a ConfigError before
            :func:`~locomotor.experiments.output.start_run` makes the run's folder;
            anything raised after that is a failure of the run, not of its input.
        outputs: Every file a run may write, as paths relative to its folder
            (``fnmatch`` patterns allowed); ``--overwrite`` removes only these.
        resumes_from: For an experiment that resumes, the log it continues from when run
            again into the same folder (it checks the log is its own): a folder holding
            it is not refused as an earlier run's. None for the others.
    """

    id: str
    description: str
    default_config: Any
    run: Callable[[Any, RunOptions], dict[str, Any]]
    outputs: tuple[str, ...] = ("config.json", "metrics.json")
    resumes_from: str | None = None


_REGISTRY: dict[str, Experiment] = {}


def register(experiment: Experiment) -> Experiment:
    """Add an experiment; ids are unique."""
    if experiment.id in _REGISTRY:
        raise ValueError(f"experiment id {experiment.id!r} is already registered")
    _REGISTRY[experiment.id] = experiment
    return experiment


def experiments() -> dict[str, Experiment]:
    """All registered experiments by id (importing the built-in ones first)."""
    from locomotor.experiments import catalogue  # noqa: F401 - registers on import

    return dict(sorted(_REGISTRY.items()))


def run_outputs() -> frozenset[str]:
    """The output patterns of every registered experiment: what any run may have written."""
    return frozenset(pattern for e in experiments().values() for pattern in e.outputs)


def get(experiment_id: str) -> Experiment:
    """The experiment with this id, or a ConfigError listing the known ids."""
    known = experiments()
    try:
        return known[experiment_id]
    except KeyError:
        raise ConfigError(
            f"experiment id {experiment_id!r} is unknown; known ids: {', '.join(known)}"
        ) from None
