"""Experiment configs: frozen dataclasses with ``--set key=value`` overrides.

A config field's type annotation says how its text is parsed: ``float``,
``int``, ``bool``, ``str``, an ``Enum``, ``Optional`` of any of those
(``none`` gives None), or a ``tuple[float, ...]`` written ``0.1,0.2`` (no empty items). An
unknown key or an unparsable value is refused with the key, the value and
what was expected; range checks live in each config's ``__post_init__``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Sequence
from typing import Any


class ConfigError(ValueError):
    """A config value or override that cannot be used."""


def _parse_scalar(text: str, kind: Any, key: str) -> Any:
    if kind is bool:
        lowered = text.strip().lower()
        if lowered in ("1", "true", "yes", "on"):
            return True
        if lowered in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"--set {key}={text}: expected true or false")
    if kind is int:
        try:
            return int(text)
        except ValueError:
            raise ConfigError(f"--set {key}={text}: expected an integer") from None
    if kind is float:
        try:
            value = float(text)
        except ValueError:
            raise ConfigError(f"--set {key}={text}: expected a number") from None
        if not math.isfinite(value):
            raise ConfigError(f"--set {key}={text}: expected a finite number")
        return value
    if kind is str:
        return text
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        choices = [member.value for member in kind]
        for member in kind:
            if str(member.value) == text:
                return member
        raise ConfigError(f"--set {key}={text}: expected one of {choices}")
    raise ConfigError(f"--set {key}: fields of type {kind!r} cannot be set from the command line")


def parse_value(text: str, annotation: Any, key: str) -> Any:
    """Parse ``text`` as a value of the type ``annotation`` (see the module docstring)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
        if text.strip().lower() == "none" and len(arguments) < len(typing.get_args(annotation)):
            return None
        if len(arguments) == 1:
            return parse_value(text, arguments[0], key)
        raise ConfigError(f"--set {key}: union fields cannot be set from the command line")
    if origin is tuple:
        return _parse_tuple(text, typing.get_args(annotation)[0], key)
    return _parse_scalar(text, annotation, key)


def _parse_tuple(text: str, item: Any, key: str) -> tuple[Any, ...]:
    """Comma-separated items; an empty one is refused, not dropped (``0.1,,0.2`` is a typo)."""
    parts = text.split(",")
    for place, part in enumerate(parts, start=1):
        if not part.strip():
            raise ConfigError(f"--set {key}={text}: item {place} of {len(parts)} is empty; "
                              "expected comma-separated values such as 0.1,0.2")
    return tuple(_parse_scalar(part, item, key) for part in parts)


def config_keys(config: Any) -> list[str]:
    """The keys ``--set`` accepts for ``config``."""
    return [f.name for f in dataclasses.fields(config) if f.init]


def apply_overrides(config: Any, overrides: Sequence[str], experiment_id: str) -> Any:
    """A copy of ``config`` with ``key=value`` overrides applied and validated.

    Args:
        config: A frozen dataclass instance.
        overrides: Strings ``key=value``.
        experiment_id: Named in error messages.

    Raises:
        ConfigError: Malformed override, unknown key, unparsable or invalid value.
    """
    hints = typing.get_type_hints(type(config))
    keys = config_keys(config)
    changes: dict[str, Any] = {}
    for override in overrides:
        key, sep, text = override.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {override!r}: expected key=value")
        if key not in keys:
            raise ConfigError(
                f"--set {key}: {experiment_id} has no key {key!r}; valid keys: {', '.join(keys)}"
            )
        changes[key] = parse_value(text, hints[key], key)
    try:
        return dataclasses.replace(config, **changes)
    except ValueError as error:
        raise ConfigError(str(error)) from None


def json_clean(value: Any) -> Any:
    """``to_jsonable``, and NaN or infinity become None, so that the JSON is strict."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_clean(v) for v in value]
    return to_jsonable(value)


def to_jsonable(value: Any) -> Any:
    """Plain JSON types for a config (dataclasses, enums, tuples, numpy scalars)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple | list):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    return value
