"""Typed metrics: what an experiment measures, declared once with units, as a frozen dataclass.

An experiment's ``evaluate`` returns its metrics as an instance of a :class:`Metrics`
subclass, whose fields are the measured values and whose ``Attributes:`` docstring says
what each one is. A field made with :func:`metric` carries its unit and, for a value an
optimiser may minimise or maximise, which way is better. The class alone, with no run, tells
which metric keys exist (:meth:`Metrics.keys`), so a study can check its objectives before
it starts; an instance gives any value by its dotted key (:meth:`Metrics.value`) and the
JSON object ``metrics.json`` holds (:meth:`Metrics.as_dict`)::

    @dataclass(frozen=True)
    class WalkMetrics(Metrics):
        \"\"\"Attributes:
            speed_m_s: Mean forward speed over the measured window.
            duty_factor: Fraction of the cycle each leg is on the ground, by leg name.
        \"\"\"

        speed_m_s: float = metric(unit="m/s", better="higher")
        duty_factor: dict[str, float] = metric()

Field values are numbers, strings, booleans, None, lists, dicts with string keys (per leg,
per arm: the keys are known only once measured) and nested :class:`Metrics`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal

from locomotor.parameters import attribute_docs, nested_class

_METADATA_KEY = "locomotor.metric"

Better = Literal["lower", "higher"]


@dataclasses.dataclass(frozen=True)
class MetricInfo:
    """What a metric field declares.

    Attributes:
        unit: Unit of the value, e.g. ``"m/s"``; None for a pure number or a non-number.
        better: ``"lower"`` or ``"higher"`` where one direction is better; None otherwise.
        omit_none: Whether the key is left out of :meth:`Metrics.as_dict` while its value
            is None (a value measured only in some runs).
    """

    unit: str | None = None
    better: Better | None = None
    omit_none: bool = False

    def __post_init__(self) -> None:
        if self.better not in (None, "lower", "higher"):
            raise ValueError(f"better = {self.better!r}: expected 'lower', 'higher' or None")


def metric(
    default: Any = dataclasses.MISSING,
    *,
    unit: str | None = None,
    better: Better | None = None,
    omit_none: bool = False,
) -> Any:
    """A metrics field with its unit and, optionally, which direction is better.

    Args:
        default: Default value; a field without one must be given when measured.
        unit: Unit of the value.
        better: ``"lower"`` or ``"higher"`` for a value one may optimise.
        omit_none: Leave the key out of ``metrics.json`` while the value is None.
    """
    info = MetricInfo(unit, better, omit_none)
    return dataclasses.field(default=default, metadata={_METADATA_KEY: info})


def info_of(field: dataclasses.Field) -> MetricInfo:
    """What ``field`` declares (a plain field declares nothing)."""
    return field.metadata.get(_METADATA_KEY, MetricInfo())


@dataclasses.dataclass(frozen=True)
class MetricKey:
    """One key a metrics class declares.

    Attributes:
        key: Dotted key, e.g. ``gait.tcs``; a mapping field's keys are ``field.<name>``,
            written ``duty_factor.*`` here because the names are known only once measured.
        annotation: The field's type.
        unit: Declared unit, or None.
        better: Declared better direction, or None.
        doc: The field's description from its class's ``Attributes:`` docstring.
    """

    key: str
    annotation: Any
    unit: str | None
    better: Better | None
    doc: str


@dataclasses.dataclass(frozen=True)
class Metrics:
    """Base of every experiment's metrics: a frozen dataclass of measured values."""

    def as_dict(self) -> dict[str, Any]:
        """The JSON object of ``metrics.json``: one key a field, nested metrics as objects.

        Numpy values become plain numbers and lists, enums their values, and NaN or an
        infinity None, so that the JSON is strict.
        """
        out: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None and info_of(field).omit_none:
                continue
            out[field.name] = _plain(value)
        return out

    def value(self, key: str) -> Any:
        """The value at a dotted key, e.g. ``"speed_m_s"`` or ``"duty_factor.L1"``.

        Raises:
            KeyError: Naming the key and the keys there are, where it names none.
        """
        node: Any = self
        walked: list[str] = []
        for part in key.split("."):
            if isinstance(node, Metrics) and part in {f.name for f in dataclasses.fields(node)}:
                node = getattr(node, part)
            elif isinstance(node, Mapping) and part in node:
                node = node[part]
            else:
                where = ".".join(walked) or "the metrics"
                raise KeyError(f"metric {key!r}: {where} has no {part!r} "
                               f"(it has {', '.join(_children(node)) or 'no keys'})")
            walked.append(part)
        return node

    @classmethod
    def keys(cls) -> list[MetricKey]:
        """Every key the class declares, depth first (nested metrics expanded)."""
        return list(_declared_keys(cls, ""))


def _plain(value: Any) -> Any:
    """Strict JSON types: NaN and infinities become None (JSON has neither)."""
    if isinstance(value, Metrics):
        return value.as_dict()
    if isinstance(value, Mapping):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if isinstance(value, enum.Enum):
        return value.value
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy scalars and arrays
        return _plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _children(node: Any) -> list[str]:
    if isinstance(node, Metrics):
        return [field.name for field in dataclasses.fields(node)]
    if isinstance(node, Mapping):
        return [str(key) for key in node]
    return []


def _declared_keys(cls: type, path: str) -> typing.Iterator[MetricKey]:
    hints = typing.get_type_hints(cls)
    docs = attribute_docs(cls)
    for field in dataclasses.fields(cls):
        key = f"{path}.{field.name}" if path else field.name
        annotation = hints[field.name]
        sub = nested_class(annotation)
        if sub is not None and issubclass(sub, Metrics):
            yield from _declared_keys(sub, key)
            continue
        info = info_of(field)
        mapping = _mapping_annotation(annotation)
        if mapping is not None:
            item = nested_class(typing.get_args(mapping)[-1])
            if item is not None and issubclass(item, Metrics):  # e.g. one per arm
                yield from _declared_keys(item, f"{key}.*")
                continue
            key = f"{key}.*"
        yield MetricKey(key, annotation, info.unit, info.better, docs.get(field.name, ""))


def _mapping_annotation(annotation: Any) -> Any:
    """The ``dict[...]`` of a mapping field (``dict[...] | None`` too), else None."""
    candidates = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        candidates = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(candidates) == 1 and typing.get_origin(candidates[0]) in (dict, Mapping):
        return candidates[0]
    return None
