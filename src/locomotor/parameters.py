"""Parameter fields that declare their unit and bounds once, and the one check that reads them.

A parameter class is a frozen dataclass. A field made with :func:`param` carries its unit
and its bounds in ``dataclasses.field(metadata=...)``; :func:`check_fields` refuses a value
outside them with the field's dotted path, the value and what was expected, and the same
declaration serves the command line (``locomotor show``), config files and an optimiser
looking for a parameter's range. Nested parameter classes are checked where they are
built, each by its own ``__post_init__``::

    @dataclass(frozen=True)
    class OscillatorParams:
        period_s: float = param(0.1, unit="s", low=0.0, low_open=True)

        def __post_init__(self) -> None:
            check_fields(self)
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
import types
import typing
from collections.abc import Iterator
from dataclasses import MISSING
from typing import Any

_METADATA_KEY = "locomotor"


@dataclasses.dataclass(frozen=True)
class Bounds:
    """The declared unit and range of a parameter field.

    Attributes:
        unit: Unit of the value, e.g. ``"s"`` or ``"deg"``; None for a pure number.
        low: Smallest allowed value; None for no lower bound.
        high: Largest allowed value; None for no upper bound.
        low_open: Whether ``low`` itself is excluded.
        high_open: Whether ``high`` itself is excluded.
        integer: Whether the value must be an integer.
    """

    unit: str | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def __post_init__(self) -> None:
        if self.low is not None and self.high is not None and not self.low <= self.high:
            raise ValueError(f"bounds: low = {self.low!r} is above high = {self.high!r}")

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies within the bounds (and is finite)."""
        if not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (self.high is not None
                    and (value > self.high or (self.high_open and value == self.high)))

    def describe(self) -> str:
        """The range in words, e.g. ``"a number in (0, 1] s"`` or ``"an integer >= 1"``."""
        kind = "an integer" if self.integer else "a finite number"
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None:
            left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"{kind} in {left}{_number(self.low)}, {_number(self.high)}{right}{unit}"
        if self.low is not None:
            return f"{kind} {'>' if self.low_open else '>='} {_number(self.low)}{unit}"
        if self.high is not None:
            return f"{kind} {'<' if self.high_open else '<='} {_number(self.high)}{unit}"
        return f"{kind}{unit}"


def _number(value: float) -> str:
    return f"{value:g}"


def param(
    default: Any = MISSING,
    *,
    unit: str | None = None,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
) -> Any:
    """A dataclass field with a declared unit and range (see :class:`Bounds`).

    A ``None`` value (for an optional field) and each item of a tuple value are checked
    as the field would be: None passes, every item must lie within the bounds.
    """
    bounds = Bounds(unit, low, high, low_open, high_open, integer)
    return dataclasses.field(default=default, metadata={_METADATA_KEY: bounds})


def bounds_of(field: dataclasses.Field) -> Bounds | None:
    """The bounds a field was declared with, or None for a plain field."""
    return field.metadata.get(_METADATA_KEY)


def check_fields(instance: Any, path: str = "") -> None:
    """Refuse any field of ``instance`` whose value lies outside its declared bounds.

    Args:
        instance: A dataclass instance.
        path: Dotted path of ``instance`` in its config tree, for the message.

    Raises:
        ValueError: ``"<path>.<field> = <value>: expected <range>"`` for the first field
            out of bounds.
    """
    for field in dataclasses.fields(instance):
        bounds = bounds_of(field)
        if bounds is None:
            continue
        value = getattr(instance, field.name)
        items = value if isinstance(value, tuple) else (value,)
        for item in items:
            if item is None:
                continue
            if not _within(item, bounds):
                key = f"{path}.{field.name}" if path else field.name
                raise ValueError(f"{key} = {value!r}: expected {bounds.describe()}")


def _within(value: Any, bounds: Bounds) -> bool:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    if bounds.integer and not isinstance(value, numbers.Integral):
        return False
    return bounds.contains(float(value))


@dataclasses.dataclass(frozen=True)
class FieldEntry:
    """One leaf of a config tree.

    Attributes:
        key: Dotted path from the root, e.g. ``controller.neural_dt_ms``.
        value: The current value.
        annotation: The field's type, as written in its class.
        bounds: Declared unit and range, or None.
        doc: The field's description from its class's ``Attributes:`` docstring, or "".
    """

    key: str
    value: Any
    annotation: Any
    bounds: Bounds | None
    doc: str


def nested_class(annotation: Any) -> type | None:
    """The dataclass type of a subtree field (``X`` or ``X | None``), else None."""
    candidates = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        candidates = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(candidates) == 1 and dataclasses.is_dataclass(candidates[0]) \
            and isinstance(candidates[0], type):
        return candidates[0]
    return None


def walk_fields(config: Any, path: str = "") -> Iterator[FieldEntry]:
    """Every init field of a config tree, depth first, nested dataclasses expanded."""
    hints = typing.get_type_hints(type(config))
    docs = attribute_docs(type(config))
    for field in dataclasses.fields(config):
        if not field.init:
            continue
        key = f"{path}.{field.name}" if path else field.name
        value = getattr(config, field.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            yield from walk_fields(value, key)
        else:
            yield FieldEntry(key, value, hints[field.name], bounds_of(field),
                             docs.get(field.name, ""))


def attribute_docs(cls: type) -> dict[str, str]:
    """Field descriptions from the Google-style ``Attributes:`` sections of ``cls``'s MRO."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        docs.update(_parse_attributes(klass.__doc__ or ""))
    return docs


def _parse_attributes(docstring: str) -> dict[str, str]:
    lines = docstring.expandtabs().splitlines()
    docs: dict[str, str] = {}
    inside, indent, name = False, 0, None
    for line in lines:
        stripped = line.strip()
        if stripped == "Attributes:":
            inside, indent, name = True, len(line) - len(line.lstrip()), None
            continue
        if not inside:
            continue
        if stripped and len(line) - len(line.lstrip()) <= indent:
            inside = False  # the next section
            continue
        match = re.match(r"\s*(\w+)(?:\s*\([^)]*\))?:\s*(.*)", line)
        if match and len(line) - len(line.lstrip()) <= indent + 4:
            name = match.group(1)
            docs[name] = match.group(2).strip()
        elif name is not None and stripped:
            docs[name] = f"{docs[name]} {stripped}"
    return docs
