"""Checks of experiment config values: each raises ConfigError naming the field and value."""

from __future__ import annotations

import math
from collections.abc import Iterable

from locomotor.experiments.config import ConfigError


def finite(name: str, value: object) -> float:
    """``value`` as a float, if it is a finite number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r}: expected a finite number")
    return float(value)


def positive(name: str, value: object, unit: str = "") -> float:
    """``value`` as a float, if it is a finite number > 0."""
    number = finite(name, value)
    if not number > 0.0:
        raise ConfigError(f"{name} = {value!r}: expected a number > 0" + (f" ({unit})" if unit
                                                                            else ""))
    return number


def at_least(name: str, value: object, minimum: float, unit: str = "") -> float:
    """``value`` as a float, if it is a finite number >= ``minimum``."""
    number = finite(name, value)
    if not number >= minimum:
        raise ConfigError(f"{name} = {value!r}: expected a number >= {minimum!r}"
                          + (f" ({unit})" if unit else ""))
    return number


def count(name: str, value: object, minimum: int) -> int:
    """``value``, if it is an integer >= ``minimum`` (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} = {value!r}: expected an integer >= {minimum}")
    return value


def positive_fields(config: object, names: Iterable[str]) -> None:
    """Every named field of ``config`` is a finite number > 0."""
    for name in names:
        positive(name, getattr(config, name))


def warmup(config: object) -> None:
    """``config.warmup_s`` is in [0, ``config.duration``): something is left to measure."""
    value, duration = config.warmup_s, config.duration  # type: ignore[attr-defined]
    if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value < duration):
        raise ConfigError(
            f"warmup_s = {value!r}: expected seconds in [0, duration = {duration!r})"
        )
