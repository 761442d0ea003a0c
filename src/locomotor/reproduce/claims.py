"""Each paper's headline figures as a table of claims, shipped as package data.

A paper's table is a TOML file, ``locomotor/data/claims/PAPER.toml``::

    paper = "walknet"
    title = "Decentralized spiking Walknet"
    citation = "Authors, year, journal"

    [runs.pushes]                       # a run, shared by every row that names it
    experiment = "walknet-v1"
    set = ["duration=60", "perturb=pushes"]
    quick_set = ["duration=10"]         # on top of set with --quick
    seed = 0                            # default 0
    video = true                        # default false

    [[claims]]
    id = "rules-hold-tripod"
    what = "With the coordination rules the tripod holds under pushes"
    paper_value = "holds"               # the paper's value or band, as text
    source = "sec. III-C, fig. 7"       # where the paper reports it
    run = "pushes"
    metric = "phase_drift_cycles"       # a key of the run's metrics.json, dotted
    unit = "cycles"                     # optional
    rule = {kind = "at_most", value = 0.05}   # see locomotor.reproduce.rules
    note = "..."                        # optional, shown beside the row

    [[claims]]                          # a figure the project cannot measure yet
    id = "stairs"
    what = "..."
    paper_value = "..."
    source = "..."
    status = "not built"
    why = "what is missing"

:func:`load_paper` reads and checks a table (every field named, every run defined);
:func:`check_against_experiments` checks it against the registered experiments (each
experiment, ``--set`` key and metric key exists) before anything runs.
"""

from __future__ import annotations

import fnmatch
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from locomotor.reproduce.rules import Rule, RuleError

PAPERS = ("arena-2017", "walknet", "drosophibot", "learning-legged", "neuromusculoskeletal")
"""Every paper with a claims table, in the order the report lists them."""

BUILT, NOT_BUILT = "built", "not built"
_ID = re.compile(r"[a-z0-9][a-z0-9_.-]*")
_PAPER_FIELDS = {"paper", "title", "citation", "runs", "claims"}
_RUN_FIELDS = {"experiment", "set", "quick_set", "seed", "video", "note"}
_CLAIM_FIELDS = {"id", "what", "paper_value", "source", "run", "metric", "unit", "rule",
                 "status", "why", "note"}


class ClaimsError(ValueError):
    """A claims table that cannot be used: the message names the file, field and value."""


@dataclass(frozen=True)
class RunSpec:
    """One run that rows of a table share.

    Attributes:
        name: Its name in the table (``[runs.NAME]``).
        experiment: A registered experiment id.
        overrides: ``--set`` values of the full run.
        quick_overrides: ``--set`` values applied on top with ``--quick``.
        seed: The run's seed.
        video: Whether the run records ``video.mp4``.
        note: What the report says of it, or "".
    """

    name: str
    experiment: str
    overrides: tuple[str, ...] = ()
    quick_overrides: tuple[str, ...] = ()
    seed: int = 0
    video: bool = False
    note: str = ""

    def settings(self, quick: bool) -> tuple[str, ...]:
        """The ``--set`` values of the run, one per key (a quick value replaces a full one)."""
        merged: dict[str, str] = {}
        for setting in (*self.overrides, *(self.quick_overrides if quick else ())):
            merged[setting.partition("=")[0].strip()] = setting
        return tuple(merged.values())

    def command(self, quick: bool) -> str:
        """The ``locomotor run`` command line that makes this run."""
        sets = " ".join(f"--set {s}" for s in self.settings(quick))
        video = " --video" if self.video else ""
        return f"locomotor run {self.experiment} --seed {self.seed}{video} {sets}".rstrip()


@dataclass(frozen=True)
class Claim:
    """One row: a figure of the paper, and how ours is measured and judged.

    Attributes:
        id: Unique in its table.
        what: What the figure is, in a sentence.
        paper_value: The paper's value or band, as the report writes it.
        source: Where the paper reports it (section, figure, table).
        status: :data:`BUILT` or :data:`NOT_BUILT`.
        run: The name of the run that measures it (None when not built).
        metric: The dotted key of that run's ``metrics.json`` (None when not built).
        rule: The rule of agreement (None when not built).
        unit: The metric's unit, or "".
        why: For a row not built, what is missing.
        note: Shown beside the row, or "".
    """

    id: str
    what: str
    paper_value: str
    source: str
    status: str = BUILT
    run: str | None = None
    metric: str | None = None
    rule: Rule | None = None
    unit: str = ""
    why: str = ""
    note: str = ""

    @property
    def other_run_and_metric(self) -> tuple[str, str] | None:
        """For an ordering, the run and metric it compares with (the same run by default)."""
        if self.rule is None or "other" not in self.rule.fields:
            return None
        run, sep, metric = self.rule.fields["other"].rpartition(":")
        return (run if sep else self.run), metric


@dataclass(frozen=True)
class PaperClaims:
    """A paper's table.

    Attributes:
        paper: Its name, one of :data:`PAPERS` (or a test's own).
        title: The paper's title.
        citation: Who, when, where.
        runs: Its runs by name.
        claims: Its rows, in order.
        path: The file it was read from.
    """

    paper: str
    title: str
    citation: str
    runs: dict[str, RunSpec]
    claims: tuple[Claim, ...]
    path: Path | None = None

    def runs_needed(self) -> list[RunSpec]:
        """The runs its built rows need, each once, in the order the rows first name them."""
        names: list[str] = []
        for claim in self.claims:
            if claim.status != BUILT:
                continue
            other = claim.other_run_and_metric
            for name in (claim.run, other[0] if other else None):
                if name is not None and name not in names:
                    names.append(name)
        return [self.runs[name] for name in names]


def claims_file(paper: str) -> Path:
    """The shipped table of ``paper``.

    Raises:
        ClaimsError: ``paper`` is not one of :data:`PAPERS`.
    """
    if paper not in PAPERS:
        raise ClaimsError(f"paper {paper!r}: not known; expected one of {', '.join(PAPERS)} "
                          "or all")
    return Path(str(resources.files("locomotor") / "data" / "claims" / f"{paper}.toml"))


def load_paper(paper: str) -> PaperClaims:
    """The shipped, checked table of ``paper`` (see :func:`load_file`)."""
    return load_file(claims_file(paper))


def load_file(path: Path) -> PaperClaims:
    """Read and check a claims table.

    Raises:
        ClaimsError: The file is missing or not TOML; a field is unknown, missing or of the
            wrong type; a row names a run that is not defined; two rows share an id.
    """
    try:
        data = tomllib.loads(Path(path).read_text())
    except OSError as error:
        raise ClaimsError(f"{path}: cannot be read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ClaimsError(f"{path}: not TOML ({error})") from None
    where = Path(path).name
    _only(data, _PAPER_FIELDS, where)
    paper = _text(data, "paper", where)
    runs_data = data.get("runs", {})
    if not isinstance(runs_data, dict):
        raise ClaimsError(f"{where}: runs = {runs_data!r}: expected tables [runs.NAME]")
    runs = {name: _run(name, spec, f"{where}: runs.{name}") for name, spec in runs_data.items()}
    rows = data.get("claims")
    if not isinstance(rows, list) or not rows:
        raise ClaimsError(f"{where}: claims: expected one or more [[claims]] tables")
    claims = tuple(_claim(row, runs, f"{where}: claims[{i}]") for i, row in enumerate(rows))
    seen: set[str] = set()
    for claim in claims:
        if claim.id in seen:
            raise ClaimsError(f"{where}: claim id {claim.id!r} is used twice")
        seen.add(claim.id)
    return PaperClaims(paper, _text(data, "title", where), _text(data, "citation", where),
                       runs, claims, Path(path))


def check_against_experiments(table: PaperClaims) -> None:
    """Check that every run and row can be measured by the registered experiments.

    Each run's experiment must be registered and take its ``--set`` values (full and
    quick); each row's metric, and an ordering's other metric, must be a key its
    experiment's metrics class declares.

    Raises:
        ClaimsError: Naming the table, the run or row, and what is wrong.
    """
    from locomotor.experiments.config import ConfigError, apply_overrides
    from locomotor.experiments.registry import get

    where = table.path.name if table.path is not None else table.paper
    declared: dict[str, list[str]] = {}
    for run in table.runs.values():
        try:
            experiment = get(run.experiment)
            for quick in (False, True):
                apply_overrides(experiment.default_config, run.settings(quick), run.experiment)
        except ConfigError as error:
            raise ClaimsError(f"{where}: runs.{run.name}: {error}") from None
        if experiment.metrics is not None:
            declared[run.name] = [entry.key for entry in experiment.metrics.keys()]
    for claim in table.claims:
        if claim.status != BUILT:
            continue
        other = claim.other_run_and_metric
        for run_name, metric in ((claim.run, claim.metric), other or (None, None)):
            if run_name is None or metric is None:
                continue
            keys = declared.get(run_name)
            if keys is not None and not any(_declares(key, metric) for key in keys):
                raise ClaimsError(
                    f"{where}: claim {claim.id!r}: metric {metric!r} is not a metric of "
                    f"{table.runs[run_name].experiment} (see locomotor show "
                    f"{table.runs[run_name].experiment} --metrics)")


def _declares(declared: str, metric: str) -> bool:
    """Whether a declared key (``*`` for any one key, a trailing ``.*`` for a subtree) covers it."""
    pattern = declared.replace(".", "\0").replace("*", "[!\0]*").replace("\0", ".")
    return fnmatch.fnmatchcase(metric, pattern)


def _only(data: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ClaimsError(f"{where}: {', '.join(unknown)}: not a field here (expected "
                          f"{', '.join(sorted(allowed))})")


def _text(data: dict, name: str, where: str, default: str | None = None) -> str:
    value = data.get(name, default)
    if not isinstance(value, str) or not value.strip():
        raise ClaimsError(f"{where}: {name} = {value!r}: expected a non-empty string")
    return value


def _settings(data: dict, name: str, where: str) -> tuple[str, ...]:
    value = data.get(name, [])
    if not isinstance(value, list) or not all(
            isinstance(s, str) and "=" in s and s.partition("=")[0].strip() for s in value):
        raise ClaimsError(f"{where}.{name} = {value!r}: expected a list of 'key=value' strings")
    return tuple(value)


def _run(name: str, data: Any, where: str) -> RunSpec:
    if not isinstance(data, dict):
        raise ClaimsError(f"{where}: {data!r}: expected a table")
    if not _ID.fullmatch(name):
        raise ClaimsError(f"{where}: the name {name!r}: expected lower-case letters, digits, "
                          "'-', '_' or '.'")
    _only(data, _RUN_FIELDS, where)
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ClaimsError(f"{where}.seed = {seed!r}: expected an integer >= 0")
    video = data.get("video", False)
    if not isinstance(video, bool):
        raise ClaimsError(f"{where}.video = {video!r}: expected true or false")
    return RunSpec(name, _text(data, "experiment", where), _settings(data, "set", where),
                   _settings(data, "quick_set", where), seed, video,
                   data.get("note", "") if isinstance(data.get("note", ""), str) else "")


def _claim(data: Any, runs: dict[str, RunSpec], where: str) -> Claim:
    if not isinstance(data, dict):
        raise ClaimsError(f"{where}: {data!r}: expected a table")
    _only(data, _CLAIM_FIELDS, where)
    claim_id = _text(data, "id", where)
    if not _ID.fullmatch(claim_id):
        raise ClaimsError(f"{where}.id = {claim_id!r}: expected lower-case letters, digits, "
                          "'-', '_' or '.'")
    where = f"{where.rpartition(':')[0]}: claim {claim_id!r}"
    common = dict(id=claim_id, what=_text(data, "what", where),
                  paper_value=_text(data, "paper_value", where),
                  source=_text(data, "source", where),
                  note=data.get("note", "") if isinstance(data.get("note"), str) else "")
    status = data.get("status", BUILT)
    if status == NOT_BUILT:
        extra = sorted({"run", "metric", "rule", "unit"} & set(data))
        if extra:
            raise ClaimsError(f"{where}: {', '.join(extra)}: a row not built measures nothing")
        return Claim(**common, status=NOT_BUILT, why=_text(data, "why", where))
    if status != BUILT:
        raise ClaimsError(f"{where}.status = {status!r}: expected {BUILT!r} (the default) "
                          f"or {NOT_BUILT!r}")
    run = _text(data, "run", where)
    if run not in runs:
        raise ClaimsError(f"{where}.run = {run!r}: no [runs.{run}] in the table (defined: "
                          f"{', '.join(runs) or 'none'})")
    try:
        rule = Rule.from_data(data.get("rule"), f"{where}: rule")
    except RuleError as error:
        raise ClaimsError(str(error)) from None
    claim = Claim(**common, run=run, metric=_text(data, "metric", where), rule=rule,
                  unit=data.get("unit", "") if isinstance(data.get("unit"), str) else "")
    other = claim.other_run_and_metric
    if other is not None and other[0] not in runs:
        raise ClaimsError(f"{where}: rule.other = {rule.fields['other']!r}: no "
                          f"[runs.{other[0]}] in the table")
    return claim
