"""Judge a paper's rows by the metrics its runs measured."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from locomotor.reproduce.claims import BUILT, Claim, PaperClaims
from locomotor.reproduce.rules import DEVIATES, NOT_BUILT

_MISSING = object()


@dataclass(frozen=True)
class RowResult:
    """One row's outcome.

    Attributes:
        claim: The row.
        ours: The value measured (None when not built or not measured).
        verdict: ``agrees``, ``deviates`` or ``not built``.
        reason: Why, in words (ours against the rule, the run that failed, what is missing).
        other: For an ordering, the value ours was compared with (else None).
    """

    claim: Claim
    ours: Any
    verdict: str
    reason: str
    other: Any = None


def metric_value(metrics: dict[str, Any], key: str) -> Any:
    """The value of a dotted ``key`` in nested ``metrics`` (a key may itself hold dots).

    Returns:
        The value, or a sentinel that :func:`is_missing` recognises.
    """
    if key in metrics:
        return metrics[key]
    parts = key.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        head = ".".join(parts[:cut])
        inner = metrics.get(head)
        if isinstance(inner, dict):
            found = metric_value(inner, ".".join(parts[cut:]))
            if not is_missing(found):
                return found
    return _MISSING


def is_missing(value: Any) -> bool:
    """Whether :func:`metric_value` found nothing."""
    return value is _MISSING


def judge_row(claim: Claim, metrics_by_run: dict[str, dict[str, Any] | None],
              failures: dict[str, str]) -> RowResult:
    """The verdict on one row.

    Args:
        claim: The row.
        metrics_by_run: Each run's ``metrics.json`` by run name (None: no metrics).
        failures: Why a run gave no metrics, by run name.
    """
    if claim.status != BUILT:
        return RowResult(claim, None, NOT_BUILT, claim.why)
    assert claim.run is not None and claim.metric is not None and claim.rule is not None
    ours, missing = _lookup(claim.run, claim.metric, metrics_by_run, failures)
    if missing:
        return RowResult(claim, None, DEVIATES, missing)
    other_value = None
    other = claim.other_run_and_metric
    if other is not None:
        other_value, missing = _lookup(other[0], other[1], metrics_by_run, failures)
        if missing:
            return RowResult(claim, ours, DEVIATES, missing)
    verdict, reason = claim.rule.judge(ours, other_value)
    return RowResult(claim, ours, verdict, reason, other_value)


def judge_table(table: PaperClaims, metrics_by_run: dict[str, dict[str, Any] | None],
                failures: dict[str, str]) -> list[RowResult]:
    """Every row of ``table`` judged (see :func:`judge_row`)."""
    return [judge_row(claim, metrics_by_run, failures) for claim in table.claims]


def _lookup(run: str, metric: str, metrics_by_run: dict[str, dict[str, Any] | None],
            failures: dict[str, str]) -> tuple[Any, str]:
    """``(value, "")``, or ``(None, why there is none)``."""
    metrics = metrics_by_run.get(run)
    if metrics is None:
        return None, failures.get(run, f"run {run!r} gave no metrics")
    value = metric_value(metrics, metric)
    if is_missing(value):
        return None, f"{metric} is not in run {run!r}'s metrics.json"
    return value, ""
