"""Experiment configs: trees of frozen dataclasses with ``--set key=value`` overrides.

A config is a frozen dataclass whose fields may themselves be frozen parameter classes
(a body, a controller); a leaf anywhere in the tree is set by its dotted key
(``controller.neural_dt_ms=0.5``), or by its own name where no other leaf has it. A field's
type annotation says how its text is parsed: ``float``, ``int``, ``bool``, ``str``, an
``Enum``, ``Optional`` of any of those (``none`` gives None), or a ``tuple[float, ...]``
written ``0.1,0.2`` (no empty items). An unknown key or an unparsable value is refused with
the key, the value and what was expected; ranges are checked by each class as it is built,
from the bounds its fields declare (:mod:`locomotor.parameters`) or in its
``__post_init__``. :func:`config_from_jsonable` reads a whole config back from its JSON.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import types
import typing
from collections.abc import Sequence
from typing import Any

from locomotor.parameters import nested_class, walk_fields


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
    """The keys ``--set`` accepts for ``config``: dotted paths of every leaf of its tree."""
    return [entry.key for entry in walk_fields(config)]


def resolve_key(config: Any, key: str, experiment_id: str) -> tuple[str, ...]:
    """The path of field names that ``key`` names in the config tree.

    A dotted key (``controller.neural_dt_ms``) is followed from the root. A key without a
    dot that is no top-level field may name a leaf anywhere in the tree by its own name,
    as long as exactly one leaf has that name.

    Raises:
        ConfigError: An unknown key, an ambiguous short name, or a key that names a
            group of keys rather than a value.
    """
    parts = tuple(key.split("."))
    node = config
    for depth, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(node) if f.init]
        if part not in names:
            if len(parts) == 1:
                return _short_name(config, key, experiment_id)
            raise ConfigError(f"--set {key}: {experiment_id} has no key {key!r}; "
                              f"valid keys: {', '.join(config_keys(config))}")
        node = getattr(node, part)
        is_group = dataclasses.is_dataclass(node) and not isinstance(node, type)
        if depth < len(parts) - 1 and not is_group:
            raise ConfigError(f"--set {key}: {'.'.join(parts[:depth + 1])} is a value, not "
                              "a group of keys")
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        raise ConfigError(f"--set {key}: {key} is a group of keys; set one of "
                          f"{', '.join(config_keys(node))} as {key}.KEY")
    return parts


def _short_name(config: Any, key: str, experiment_id: str) -> tuple[str, ...]:
    matches = [entry.key for entry in walk_fields(config) if entry.key.split(".")[-1] == key]
    if len(matches) == 1:
        return tuple(matches[0].split("."))
    if matches:
        raise ConfigError(f"--set {key}: {key!r} is the name of several keys of "
                          f"{experiment_id}; write one in full: {', '.join(matches)}")
    raise ConfigError(
        f"--set {key}: {experiment_id} has no key {key!r}; valid keys: "
        f"{', '.join(config_keys(config))}"
    )


def apply_overrides(config: Any, overrides: Sequence[str], experiment_id: str) -> Any:
    """A copy of ``config`` with ``key=value`` overrides applied and validated.

    Args:
        config: A frozen dataclass instance, possibly with frozen dataclasses as fields.
        overrides: Strings ``key=value``; ``key`` as :func:`resolve_key` reads it, or an
            old key the config's class keeps (its ``KEY_ALIASES``: old key to the dotted
            keys it sets, all to the same value).
        experiment_id: Named in error messages.

    Raises:
        ConfigError: Malformed override, unknown key, unparsable or invalid value.
    """
    changes: dict[str, Any] = {}
    for override in overrides:
        key, sep, text = override.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {override!r}: expected key=value")
        aliased = getattr(type(config), "KEY_ALIASES", {}).get(key)
        paths = ([tuple(k.split(".")) for k in aliased] if aliased is not None
                 else [resolve_key(config, key, experiment_id)])
        for path in paths:
            owner = config
            for part in path[:-1]:
                owner = getattr(owner, part)
            value = parse_value(text, typing.get_type_hints(type(owner))[path[-1]], key)
            node = changes
            for part in path[:-1]:
                node = node.setdefault(part, {})
            node[path[-1]] = value
    return _replace_tree(config, changes, "")


def _replace_tree(node: Any, changes: dict[str, Any], path: str) -> Any:
    """``node`` with ``changes`` (nested dicts for subtrees) applied, each level checked."""
    values = {}
    for name, change in changes.items():
        key = f"{path}.{name}" if path else name
        values[name] = (_replace_tree(getattr(node, name), change, key)
                        if isinstance(change, dict) else change)
    try:
        return dataclasses.replace(node, **values)
    except ValueError as error:  # a ConfigError of a subtree's own checks too
        raise ConfigError(_prefixed(str(error), node, path)) from None


def _prefixed(message: str, node: Any, path: str) -> str:
    """A subtree's own error message with its dotted path put before the field it names."""
    if not path:
        return message
    names = {f.name for f in dataclasses.fields(node)}
    # "name = ...", "name: ..." or "name.sub = ..." (a field of one of its subtrees)
    if message.split(" ", 1)[0].rstrip(":,").split(".", 1)[0] in names:
        return f"{path}.{message}"
    return f"{path}: {message}"


def config_from_jsonable(cls: type, data: Any, path: str = "") -> Any:
    """The config of class ``cls`` a JSON object describes (as :func:`to_jsonable` writes).

    Keys left out keep their defaults; nested objects build the nested parameter classes;
    each class checks its values as it is built.

    Raises:
        ConfigError: Not an object, an unknown key, or a value of the wrong type or out of
            range, named by its dotted key.
    """
    where = path or "config"
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a JSON object of keys, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    values = {}
    for name, item in data.items():
        key = f"{path}.{name}" if path else name
        if name not in names:
            raise ConfigError(f"{key}: {cls.__name__} has no key {name!r}; valid keys: "
                              f"{', '.join(names)}")
        values[name] = _from_json(item, hints[name], key)
    try:
        return cls(**values)
    except ConfigError:
        raise
    except ValueError as error:
        raise ConfigError(_prefixed(str(error), cls, path)) from None


def _from_json(value: Any, annotation: Any, key: str) -> Any:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in typing.get_args(annotation):
            return None
        arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(arguments) != 1:
            raise ConfigError(f"{key}: union fields cannot be read from a config file")
        annotation, origin = arguments[0], typing.get_origin(arguments[0])
    subtree = nested_class(annotation)
    if subtree is not None:
        return config_from_jsonable(subtree, value, key)
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{key} = {value!r}: expected a list")
        item = typing.get_args(annotation)[0]
        return tuple(_from_json(part, item, key) for part in value)
    return _json_scalar(value, annotation, key)


def _json_scalar(value: Any, kind: Any, key: str) -> Any:
    if kind is bool and isinstance(value, bool):
        return value
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
        if math.isfinite(value):
            return float(value)
    if kind is str and isinstance(value, str):
        return value
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        for member in kind:
            if member.value == value:
                return member
        raise ConfigError(f"{key} = {value!r}: expected one of {[m.value for m in kind]}")
    expected = {bool: "true or false", int: "an integer", float: "a finite number",
                str: "a string"}.get(kind, repr(kind))
    raise ConfigError(f"{key} = {value!r}: expected {expected}")


def format_config_tree(config: Any) -> str:
    """The config tree as text, one key a line: value, unit and range, description."""
    rows = []
    for entry in walk_fields(config):
        value = to_jsonable(entry.value)
        declared = entry.bounds.describe() if entry.bounds is not None else ""
        rows.append((entry.key, json.dumps(value), declared, entry.doc))
    width_key = max(len(row[0]) for row in rows)
    width_value = max(len(row[1]) for row in rows)
    lines = []
    for key, value, declared, doc in rows:
        notes = "; ".join(part for part in (declared, doc) if part)
        lines.append(f"{key:<{width_key}}  {value:<{width_value}}  {notes}".rstrip())
    return "\n".join(lines)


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


def load_config_file(path: Any, cls: type) -> tuple[Any, int | None]:
    """The config (of class ``cls``) and seed in a JSON file, for ``--config FILE``.

    The file is either what a run writes as its ``config.json``, ``{"config": {...},
    "seed": N}``, or a config object alone (no seed). Keys left out keep their defaults.

    Returns:
        ``(config, seed)``; ``seed`` None when the file holds none.

    Raises:
        ConfigError: The file cannot be read or is not JSON, or a key or value is wrong;
            the message names the file and the dotted key.
    """
    from pathlib import Path

    file = Path(path)
    try:
        data = json.loads(file.read_text())
    except OSError as error:
        raise ConfigError(f"--config {file}: cannot be read ({error.strerror or error})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(f"--config {file}: expected a JSON config ({error})") from None
    seed = None
    if isinstance(data, dict) and set(data) <= {"config", "seed"} and "config" in data:
        seed = data.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)
                                 or seed < 0):
            raise ConfigError(f"--config {file}: seed = {seed!r}: expected an integer >= 0")
        data = data["config"]
    try:
        return config_from_jsonable(cls, data), seed
    except ConfigError as error:
        raise ConfigError(f"--config {file}: {error}") from None
