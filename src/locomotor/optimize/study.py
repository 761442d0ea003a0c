"""A study file: which experiment, what to vary, what to optimise, with which algorithm.

A study is written in TOML (read with the standard library's :mod:`tomllib`)::

    experiment = "hexapod-cpg-v1"
    fixed = ["duration=3", "warmup_s=1"]          # --set values every evaluation shares
    seed = 1                                     # the algorithm's seed
    evaluation_seeds = [0]                       # one evaluation per seed, objectives averaged
    constraints = ["falls == 0"]

    [algorithm]
    name = "nsga2"                               # nsga2, ga or cmaes
    pop_size = 32
    generations = 20
    crossover_prob = 0.3
    mutation_prob = 0.3

    [[variables]]
    key = "thc_amplitude_deg"                    # a config key, as --set takes it
    low = 5.0
    high = 20.0

    [[variables]]
    key = "gait"
    choices = ["tripod", "tetrapod"]             # a discrete key

    [[objectives]]
    metric = "speed_m_per_s"                     # a metric key, as the metrics class declares it
    direction = "max"

:func:`load_study` reads and checks the file alone; :func:`bind_study` checks it against
its experiment (the keys exist and are numbers, the bounds lie within the declared ones,
the metric keys are declared) before anything is evaluated. Every refusal is one
:class:`StudyError` line naming the field, the value and what was expected.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from locomotor.experiments.config import ConfigError

ALGORITHMS = ("nsga2", "ga", "cmaes")
"""The algorithms a study may name: pymoo's NSGA-II and GA, and cma's CMA-ES."""

_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(==|<=|>=|<|>)\s*(\S+)\s*$")


class StudyError(ConfigError):
    """A study file that cannot run as written; the message names the field."""


@dataclass(frozen=True)
class Variable:
    """A decision variable: a config key and its range, or its choices.

    Attributes:
        key: The config key, as ``--set`` takes it (dotted, or a unique leaf name).
        low: Smallest value of a numeric variable; None for a discrete one.
        high: Largest value of a numeric variable; None for a discrete one.
        choices: The values of a discrete variable, as ``--set`` would take them;
            empty for a numeric one.
        integer: Whether a numeric variable takes whole numbers (from the field's type).
    """

    key: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    integer: bool = False

    def override(self, value: float) -> str:
        """The ``--set`` string for this variable at ``value`` (a choice's index if discrete).

        Floats are written with ``repr``, which reads back to the same number, so that an
        evaluation's config is the one the algorithm asked for, bit for bit.
        """
        if self.choices:
            return f"{self.key}={self.choices[self.choice_index(value)]}"
        if self.integer:
            return f"{self.key}={round(value)}"
        return f"{self.key}={float(value)!r}"

    def choice_index(self, value: float) -> int:
        """The choice a discrete variable's continuous value stands for (nearest index)."""
        return min(len(self.choices) - 1, max(0, math.floor(value + 0.5)))

    @property
    def bounds(self) -> tuple[float, float]:
        """The range the algorithm searches: the bounds, or ``[-0.5, n - 0.5]`` of choices."""
        if self.choices:
            return -0.5, len(self.choices) - 0.5
        assert self.low is not None and self.high is not None
        return self.low, self.high


@dataclass(frozen=True)
class Objective:
    """A metric to minimise or maximise.

    Attributes:
        metric: The metric key (see :meth:`locomotor.metrics.Metrics.keys`).
        direction: ``"min"`` or ``"max"``.
    """

    metric: str
    direction: str = "min"

    def minimised(self, value: float) -> float:
        """The value as the algorithms minimise it (negated for ``max``)."""
        return -value if self.direction == "max" else value


@dataclass(frozen=True)
class Constraint:
    """A metric's bound every acceptable individual meets, e.g. ``falls == 0``.

    Attributes:
        metric: The metric key.
        op: One of ``==``, ``<=``, ``>=``, ``<``, ``>``.
        value: The bound.
    """

    metric: str
    op: str
    value: float

    def violation(self, measured: float) -> float:
        """How far ``measured`` is from meeting the constraint; 0 or less where it does.

        Strict and non-strict bounds are treated alike: the algorithms see a
        violation as a number, and a value exactly on a strict bound counts as met.
        """
        if self.op == "==":
            return abs(measured - self.value)
        if self.op in ("<=", "<"):
            return measured - self.value
        return self.value - measured

    def __str__(self) -> str:
        return f"{self.metric} {self.op} {self.value:g}"


@dataclass(frozen=True)
class AlgorithmSettings:
    """Which algorithm and its settings.

    Attributes:
        name: ``nsga2`` (several objectives), ``ga`` or ``cmaes`` (one objective).
        pop_size: Individuals per generation (at least 4).
        generations: Generations to run (at least 1).
        crossover_prob: Probability of crossover (SBX) for nsga2 and ga.
        mutation_prob: Probability of mutation (polynomial) for nsga2 and ga.
        sigma0: CMA-ES's initial step size, as a fraction of each variable's range.
    """

    name: str = "nsga2"
    pop_size: int = 32
    generations: int = 20
    crossover_prob: float = 0.9
    mutation_prob: float = 0.3
    sigma0: float = 0.3


@dataclass(frozen=True)
class Study:
    """A study as its file says it (checked on its own; see :func:`bind_study`).

    Attributes:
        experiment: The registered experiment id.
        variables: The decision variables.
        objectives: The objectives.
        algorithm: The algorithm and its settings.
        fixed: ``--set`` strings applied to the default config before the variables.
        constraints: Constraints on metrics.
        seed: The algorithm's seed.
        evaluation_seeds: The seeds each individual is evaluated with (objectives averaged).
        name: A name for the study (default: the file's stem).
    """

    experiment: str
    variables: tuple[Variable, ...]
    objectives: tuple[Objective, ...]
    algorithm: AlgorithmSettings = field(default_factory=AlgorithmSettings)
    fixed: tuple[str, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    seed: int = 0
    evaluation_seeds: tuple[int, ...] = (0,)
    name: str = "study"

    def to_jsonable(self) -> dict[str, Any]:
        """The study as plain JSON types (what its store keeps)."""
        return json.loads(json.dumps(asdict(self)))

    def fingerprint(self) -> str:
        """A hash of everything that decides the study's evaluations (its name aside)."""
        data = self.to_jsonable()
        data.pop("name")
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def study_from_jsonable(data: dict[str, Any]) -> Study:
    """The study :meth:`Study.to_jsonable` wrote (``study.json``, a store's record)."""
    return Study(
        experiment=data["experiment"],
        variables=tuple(Variable(v["key"], v["low"], v["high"], tuple(v["choices"]),
                                 v["integer"]) for v in data["variables"]),
        objectives=tuple(Objective(**o) for o in data["objectives"]),
        algorithm=AlgorithmSettings(**data["algorithm"]),
        fixed=tuple(data["fixed"]),
        constraints=tuple(Constraint(**c) for c in data["constraints"]),
        seed=data["seed"], evaluation_seeds=tuple(data["evaluation_seeds"]), name=data["name"])


_TOP_KEYS = {"experiment", "fixed", "seed", "evaluation_seeds", "constraints", "algorithm",
             "variables", "objectives", "name"}


def load_study(path: Path | str) -> Study:
    """Read and check a study file (its own fields; :func:`bind_study` checks the rest).

    Raises:
        StudyError: The file cannot be read or is not TOML, or a field is missing, of the
            wrong type or out of range; one line naming the file and the field.
    """
    file = Path(path)
    try:
        data = tomllib.loads(file.read_text())
    except OSError as error:
        raise StudyError(f"study {file}: cannot be read ({error.strerror or error})") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise StudyError(f"study {file}: expected a TOML file ({error})") from None
    try:
        return parse_study(data, default_name=file.stem)
    except StudyError as error:
        raise StudyError(f"study {file}: {error}") from None


def parse_study(data: dict[str, Any], default_name: str = "study") -> Study:
    """A :class:`Study` from a TOML table, every field checked."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise StudyError(f"unknown field {unknown[0]!r}; expected one of {sorted(_TOP_KEYS)}")
    experiment = _string(data, "experiment", required=True)
    variables = tuple(_variable(item, index)
                      for index, item in enumerate(_tables(data, "variables")))
    objectives = tuple(_objective(item, index)
                       for index, item in enumerate(_tables(data, "objectives")))
    keys = [variable.key for variable in variables]
    for key in keys:
        if keys.count(key) > 1:
            raise StudyError(f"variables: key {key!r} is given twice")
    algorithm = _algorithm(data.get("algorithm", {}), n_objectives=len(objectives))
    seeds = data.get("evaluation_seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(_is_seed(s) for s in seeds):
        raise StudyError(f"evaluation_seeds = {seeds!r}: expected a non-empty list of "
                         "integers >= 0")
    seed = data.get("seed", 0)
    if not _is_seed(seed):
        raise StudyError(f"seed = {seed!r}: expected an integer >= 0")
    fixed = data.get("fixed", [])
    if not isinstance(fixed, list) or not all(isinstance(s, str) and "=" in s for s in fixed):
        raise StudyError(f"fixed = {fixed!r}: expected a list of 'key=value' strings")
    constraints = data.get("constraints", [])
    if not isinstance(constraints, list):
        raise StudyError(f"constraints = {constraints!r}: expected a list of strings such "
                         "as 'falls == 0'")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not re.fullmatch(r"[\w.-]+", name):
        raise StudyError(f"name = {name!r}: expected letters, digits, '.', '_' or '-'")
    return Study(experiment=experiment, variables=variables, objectives=objectives,
                 algorithm=algorithm, fixed=tuple(fixed),
                 constraints=tuple(_constraint(text) for text in constraints),
                 seed=seed, evaluation_seeds=tuple(seeds), name=name)


def _is_seed(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _string(table: dict[str, Any], key: str, where: str = "", required: bool = False) -> str:
    value = table.get(key)
    if value is None and not required:
        return ""
    if not isinstance(value, str) or not value:
        raise StudyError(f"{where}{key} = {value!r}: expected a non-empty string")
    return value


def _tables(data: dict[str, Any], key: str) -> list[dict[str, Any]]:
    items = data.get(key)
    if not isinstance(items, list) or not items or not all(isinstance(i, dict) for i in items):
        raise StudyError(f"{key}: expected at least one [[{key}]] table, got {items!r}")
    return items


def _number(table: dict[str, Any], key: str, where: str) -> float:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(value):
        raise StudyError(f"{where}{key} = {value!r}: expected a finite number")
    return float(value)


def _variable(table: dict[str, Any], index: int) -> Variable:
    where = f"variables[{index}]."
    unknown = sorted(set(table) - {"key", "low", "high", "choices"})
    if unknown:
        raise StudyError(f"{where}{unknown[0]}: unknown field; expected key, low and high, "
                         "or key and choices")
    key = _string(table, "key", where, required=True)
    where = f"variables[{index}] ({key}): "
    if "choices" in table:
        choices = table["choices"]
        if "low" in table or "high" in table:
            raise StudyError(f"{where}expected either low and high or choices, not both")
        if not isinstance(choices, list) or len(choices) < 2:
            raise StudyError(f"{where}choices = {choices!r}: expected a list of at least two "
                             "values")
        return Variable(key, choices=tuple(str(c).lower() if isinstance(c, bool) else str(c)
                                           for c in choices))
    low, high = _number(table, "low", where), _number(table, "high", where)
    if not low < high:
        raise StudyError(f"{where}low = {low!r}, high = {high!r}: expected low < high")
    return Variable(key, low, high)


def _objective(table: dict[str, Any], index: int) -> Objective:
    where = f"objectives[{index}]."
    unknown = sorted(set(table) - {"metric", "direction"})
    if unknown:
        raise StudyError(f"{where}{unknown[0]}: unknown field; expected metric and direction")
    metric = _string(table, "metric", where, required=True)
    direction = table.get("direction", "min")
    if direction not in ("min", "max"):
        raise StudyError(f"objectives[{index}] ({metric}): direction = {direction!r}: "
                         "expected 'min' or 'max'")
    return Objective(metric, direction)


def _constraint(text: Any) -> Constraint:
    match = _CONSTRAINT.match(text) if isinstance(text, str) else None
    if match is None:
        raise StudyError(f"constraints: {text!r}: expected 'METRIC OP NUMBER' with OP one of "
                         "==, <=, >=, <, >, e.g. 'falls == 0'")
    try:
        value = float(match.group(3))
    except ValueError:
        raise StudyError(f"constraints: {text!r}: {match.group(3)!r} is not a number") from None
    if not math.isfinite(value):
        raise StudyError(f"constraints: {text!r}: expected a finite bound")
    return Constraint(match.group(1), match.group(2), value)


def _algorithm(table: Any, n_objectives: int) -> AlgorithmSettings:
    if not isinstance(table, dict):
        raise StudyError(f"algorithm = {table!r}: expected an [algorithm] table")
    defaults = AlgorithmSettings()
    known = set(asdict(defaults))
    unknown = sorted(set(table) - known)
    if unknown:
        raise StudyError(f"algorithm.{unknown[0]}: unknown field; expected one of "
                         f"{sorted(known)}")
    name = table.get("name", defaults.name)
    if name not in ALGORITHMS:
        raise StudyError(f"algorithm.name = {name!r}: expected one of {', '.join(ALGORITHMS)}")
    if name != "nsga2" and n_objectives != 1:
        raise StudyError(f"algorithm.name = {name!r} optimises one objective; the study has "
                         f"{n_objectives} (use nsga2 for several)")
    values: dict[str, Any] = {"name": name}
    for key, low in (("pop_size", 4), ("generations", 1)):
        value = table.get(key, getattr(defaults, key))
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise StudyError(f"algorithm.{key} = {value!r}: expected an integer >= {low}")
        values[key] = value
    for key in ("crossover_prob", "mutation_prob"):
        value = table.get(key, getattr(defaults, key))
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
            raise StudyError(f"algorithm.{key} = {value!r}: expected a probability in [0, 1]")
        values[key] = float(value)
    sigma0 = table.get("sigma0", defaults.sigma0)
    if isinstance(sigma0, bool) or not isinstance(sigma0, int | float) or not 0 < sigma0 <= 1:
        raise StudyError(f"algorithm.sigma0 = {sigma0!r}: expected a fraction of the range "
                         "in (0, 1]")
    values["sigma0"] = float(sigma0)
    return AlgorithmSettings(**values)
