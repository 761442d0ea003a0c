"""Which keys of a written ``metrics.json`` a metrics class does not declare."""

from __future__ import annotations

from typing import Any


def undeclared(written: dict[str, Any], metrics_class: type) -> list[str]:
    """The dotted paths of ``written`` (a metrics.json object) that the class does not declare.

    A declared key (``Metrics.keys()``) covers what lies below it; ``*`` in a declared key
    stands for any one name (a leg, an arm). A null value covers the keys a class declares
    below it (an optional nested metrics, e.g. a memory not trained), and so does an empty
    mapping (per-leg values of no leg).
    """
    declared = [key.key.split(".") for key in metrics_class.keys()]

    def covered(parts: list[str], below: bool = False) -> bool:
        return any((len(key) == len(parts) or (below and len(key) > len(parts)))
                   and all(k in ("*", p) for k, p in zip(key, parts, strict=False))
                   for key in declared)

    def walk(value: Any, parts: list[str]) -> list[str]:
        if covered(parts, below=value is None or value == {}):
            return []
        if isinstance(value, dict) and value:
            return [path for name, item in value.items() for path in walk(item, [*parts, name])]
        return [".".join(parts)]

    return [path for name, value in written.items() for path in walk(value, [name])]
