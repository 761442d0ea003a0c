"""A study checked against its experiment, before anything is evaluated.

:func:`bind_study` resolves the experiment, applies the fixed ``--set`` values, and checks
that each variable names a config key that takes numbers (or lists choices it takes), that
its bounds lie within the ranges the config declares, and that each objective and
constraint names a numeric metric the experiment's metrics class declares.
"""

from __future__ import annotations

import dataclasses
import numbers
import types
import typing
from dataclasses import dataclass
from typing import Any

from locomotor.experiments.config import ConfigError, apply_overrides, resolve_key
from locomotor.experiments.registry import Experiment, get
from locomotor.experiments.spec import ExperimentSpec
from locomotor.metrics import MetricKey
from locomotor.optimize.study import Study, StudyError, Variable
from locomotor.parameters import bounds_of


@dataclass(frozen=True)
class BoundStudy:
    """A study whose keys were found in its experiment.

    Attributes:
        study: The study as written, its variables' ``integer`` flags set from the config.
        spec: The experiment's registration record (what a worker needs to load it).
        base_config: The default config with the study's fixed values applied.
    """

    study: Study
    spec: ExperimentSpec
    base_config: Any

    def overrides(self, values: typing.Sequence[float]) -> tuple[str, ...]:
        """The ``--set`` strings of one individual: the fixed values, then its variables'."""
        return self.study.fixed + tuple(variable.override(value) for variable, value
                                        in zip(self.study.variables, values, strict=True))

    def config_of(self, values: typing.Sequence[float]) -> Any:
        """The config one individual is evaluated with."""
        return apply_overrides(get(self.spec.id).default_config, self.overrides(values),
                               self.spec.id)


def bind_study(study: Study) -> BoundStudy:
    """Check ``study`` against its experiment.

    Raises:
        StudyError: An unknown experiment, one without an ``evaluate`` or a metrics class,
            a bad fixed value, a variable key that is unknown or not a number, bounds
            outside the config's declared range, or an objective or constraint metric
            the metrics class does not declare (or that is not a number).
    """
    try:
        experiment = get(study.experiment)
    except ConfigError as error:
        raise StudyError(f"experiment: {error}") from None
    if experiment.evaluate is None or experiment.metrics is None:
        raise StudyError(f"experiment = {study.experiment!r}: it registers no evaluate and "
                         "metrics class, which a study needs")
    try:
        base = apply_overrides(experiment.default_config, study.fixed, experiment.id)
    except ConfigError as error:
        raise StudyError(f"fixed: {error}") from None
    variables = tuple(_bind_variable(experiment, base, variable)
                      for variable in study.variables)
    declared = experiment.metrics.keys()
    for objective in study.objectives:
        _check_metric(declared, objective.metric, "objectives", experiment.id)
    for constraint in study.constraints:
        _check_metric(declared, constraint.metric, "constraints", experiment.id)
    from locomotor.experiments.registry import specs

    return BoundStudy(dataclasses.replace(study, variables=variables),
                      specs()[experiment.id], base)


def _bind_variable(experiment: Experiment, base: Any, variable: Variable) -> Variable:
    where = f"variables ({variable.key})"
    try:
        path = resolve_key(base, variable.key, experiment.id)
    except ConfigError as error:
        raise StudyError(f"{where}: {error}") from None
    owner = base
    for part in path[:-1]:
        owner = getattr(owner, part)
    annotation = typing.get_type_hints(type(owner))[path[-1]]
    field = next(f for f in dataclasses.fields(owner) if f.name == path[-1])
    if variable.choices:
        for choice in variable.choices:
            _try(experiment, base, f"{variable.key}={choice}", where)
        return variable
    kind = _numeric_kind(annotation)
    if kind is None:
        raise StudyError(f"{where}: the key holds {_type_name(annotation)}, not a number; "
                         "give it choices = [...] instead of low and high")
    bounds = bounds_of(field)
    integer = kind is int or (bounds is not None and bounds.integer)
    bound = dataclasses.replace(variable, integer=integer)
    for value in (bound.low, bound.high):
        assert value is not None
        _try(experiment, base, bound.override(value), where)
    return bound


def _try(experiment: Experiment, base: Any, override: str, where: str) -> None:
    try:
        apply_overrides(base, [override], experiment.id)
    except ConfigError as error:
        raise StudyError(f"{where}: {error}") from None


def _numeric_kind(annotation: Any) -> type | None:
    """``float`` or ``int`` for a numeric field (``X | None`` too), else None."""
    candidates = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        candidates = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(candidates) != 1 or not isinstance(candidates[0], type):
        return None
    kind = candidates[0]
    if issubclass(kind, bool) or not issubclass(kind, numbers.Real):
        return None
    return int if issubclass(kind, numbers.Integral) else float


def _type_name(annotation: Any) -> str:
    return getattr(annotation, "__name__", str(annotation))


def _check_metric(declared: list[MetricKey], key: str, where: str, experiment_id: str) -> None:
    entry = next((entry for entry in declared if _matches(entry.key, key)), None)
    if entry is None:
        raise StudyError(
            f"{where}: metric {key!r} is not one {experiment_id} measures; its metrics: "
            f"{', '.join(e.key for e in declared if _numeric_kind(e.annotation))}")
    if _numeric_kind(entry.annotation) is None and not _mapping_of_numbers(entry.annotation):
        raise StudyError(f"{where}: metric {key!r} holds {_type_name(entry.annotation)}, "
                         "not a number")


def _matches(pattern: str, key: str) -> bool:
    parts, wanted = pattern.split("."), key.split(".")
    return len(parts) == len(wanted) and all(p in ("*", w) for p, w in zip(parts, wanted,
                                                                             strict=True))


def _mapping_of_numbers(annotation: Any) -> bool:
    """Whether a ``dict[str, number]`` field (its ``field.*`` keys are numbers)."""
    candidates = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        candidates = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(candidates) != 1 or typing.get_origin(candidates[0]) is not dict:
        return False
    return _numeric_kind(typing.get_args(candidates[0])[-1]) is not None
