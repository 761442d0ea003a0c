"""Named, versioned experiments: an id maps to a default config and a run function.

Experiments are registered as data (:class:`~locomotor.experiments.spec.ExperimentSpec`):
their code is named by entry points ``"package.module:attribute"`` and imported only when
the experiment is fetched. Listing them (:func:`specs`, :func:`run_outputs`) imports no
experiment; :func:`get` imports the modules of the one asked for, and nothing else.
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from locomotor.experiments.catalogue import BUILT_IN
from locomotor.experiments.config import ConfigError
from locomotor.experiments.spec import DEFAULT_OUTPUTS, ExperimentSpec

__all__ = [
    "EntryPointError",
    "Experiment",
    "ExperimentSpec",
    "RunOptions",
    "experiments",
    "get",
    "register",
    "registered",
    "run_outputs",
    "specs",
]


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
    """A registered experiment, its entry points loaded.

    Attributes:
        id: Versioned id, e.g. ``hexapod-cpg-v1``; a changed behaviour gets a new version.
        description: One line for ``locomotor list``.
        default_config: Config used when no ``--set`` is given.
        run: Builds everything from the config, runs, writes its outputs and returns
            its metrics. Bad input is refused with a ConfigError before
            :func:`~locomotor.experiments.output.start_run` makes the run's folder;
            anything raised after that is a failure of the run, not of its input.
        outputs: What its record declares (:attr:`ExperimentSpec.outputs`).
        evaluate: Its pure ``evaluate(config, seed)`` (see
            :attr:`ExperimentSpec.evaluate`), or None.
        metrics: Its metrics class (see :attr:`ExperimentSpec.metrics`), or None.
        resumes_from: What its record declares (:attr:`ExperimentSpec.resumes_from`).
    """

    id: str
    description: str
    default_config: Any
    run: Callable[[Any, RunOptions], dict[str, Any]]
    outputs: tuple[str, ...] = DEFAULT_OUTPUTS
    resumes_from: str | None = None
    evaluate: Callable[[Any, int], Any] | None = None
    metrics: type | None = None


class EntryPointError(ImportError):
    """An experiment's entry point names no importable module or no callable in it."""


_SPECS: dict[str, ExperimentSpec] = {}
_LOADED: dict[str, Experiment] = {}


def register(spec: ExperimentSpec) -> ExperimentSpec:
    """Add an experiment (nothing of it is imported); ids are unique.

    Args:
        spec: Its registration record.

    Returns:
        ``spec``.

    Raises:
        ValueError: On an id that is already registered, or a record that is no
            ExperimentSpec.
    """
    if not isinstance(spec, ExperimentSpec):
        raise ValueError(f"register: expected an ExperimentSpec, got {spec!r}")
    if spec.id in _SPECS:
        raise ValueError(f"experiment id {spec.id!r} is already registered")
    _SPECS[spec.id] = spec
    return spec


@contextlib.contextmanager
def registered(spec: ExperimentSpec) -> Iterator[ExperimentSpec]:
    """Register ``spec`` for the duration of a ``with`` block (a test's, a plug-in's trial).

    Raises:
        ValueError: As :func:`register` does.
    """
    register(spec)
    try:
        yield spec
    finally:
        _SPECS.pop(spec.id, None)
        _LOADED.pop(spec.id, None)


def specs() -> dict[str, ExperimentSpec]:
    """Every registered experiment's record by id, sorted; imports no experiment."""
    return dict(sorted(_SPECS.items()))


def experiments() -> dict[str, Experiment]:
    """Every registered experiment by id, sorted, loaded (this imports all of them)."""
    return {experiment_id: get(experiment_id) for experiment_id in specs()}


def run_outputs() -> frozenset[str]:
    """The output patterns of every registered experiment: what any run may have written."""
    return frozenset(pattern for spec in _SPECS.values() for pattern in spec.outputs)


def get(experiment_id: str) -> Experiment:
    """The experiment with this id, its module imported (only its own).

    Raises:
        ConfigError: On an unknown id (the message lists the known ones).
        EntryPointError: On an entry point that cannot be loaded (naming the id and it).
    """
    try:
        spec = _SPECS[experiment_id]
    except KeyError:
        raise ConfigError(
            f"experiment id {experiment_id!r} is unknown; known ids: {', '.join(specs())}"
        ) from None
    if experiment_id not in _LOADED:
        config_class = _load(spec, "config")
        _LOADED[experiment_id] = Experiment(
            id=spec.id,
            description=spec.description,
            default_config=config_class(),
            run=_load(spec, "run"),
            outputs=spec.outputs,
            resumes_from=spec.resumes_from,
            evaluate=_load(spec, "evaluate") if spec.evaluate else None,
            metrics=_load(spec, "metrics") if spec.metrics else None,
        )
    return _LOADED[experiment_id]


def _load(spec: ExperimentSpec, field_name: str) -> Callable[..., Any]:
    """The object the entry point ``spec.<field_name>`` names (importing its module)."""
    entry_point = getattr(spec, field_name)
    module_name, _, attribute = entry_point.partition(":")
    where = f"experiment {spec.id!r}: {field_name} entry point {entry_point!r}"
    try:
        target: Any = importlib.import_module(module_name)
    except ImportError as error:
        raise EntryPointError(
            f"{where}: module {module_name!r} cannot be imported ({error})"
        ) from error
    for part in attribute.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise EntryPointError(
                f"{where}: {module_name!r} has no attribute {attribute!r}"
            ) from None
    if not callable(target):
        raise EntryPointError(f"{where}: expected a callable, got {type(target).__name__}")
    return target


def _register_built_in() -> None:
    for spec in BUILT_IN:
        register(spec)


_register_built_in()
