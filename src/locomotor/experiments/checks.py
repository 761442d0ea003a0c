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


def count_fields(config: object, names: Iterable[str], minimum: int = 1) -> None:
    """Every named field of ``config`` is an integer >= ``minimum`` (not a bool)."""
    for name in names:
        count(name, getattr(config, name), minimum)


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


def boolean(name: str, value: object) -> None:
    """``value`` is True or False (not 0 or 1)."""
    if not isinstance(value, bool):
        raise ConfigError(f"{name} = {value!r}: expected true or false")


def positive_tuple(name: str, value: object, unit: str) -> tuple[float, ...]:
    """``value`` as a tuple of floats, if it holds one or more finite numbers > 0."""
    if not isinstance(value, tuple | list) or len(value) == 0:
        raise ConfigError(f"{name} = {value!r}: expected one or more numbers > 0 ({unit})")
    for item in value:
        number = isinstance(item, int | float) and not isinstance(item, bool)
        if not number or not math.isfinite(item) or not item > 0.0:
            raise ConfigError(f"{name} = {value!r}: expected numbers > 0 ({unit}), got {item!r}")
    return tuple(float(item) for item in value)


def check_seed(value: object) -> int:
    """``value``, if it is a seed: an integer >= 0 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"seed = {value!r}: expected an integer >= 0")
    return value


def whole_steps(duration_s: float, dt_s: float) -> int:
    """Whole steps a duration lasts at ``dt_s`` (at least 0)."""
    return int(round(duration_s / dt_s))


MAX_SAMPLES = 2_000_000
"""Most samples an open-loop signal run may simulate (a guard against a tiny ``dt_s``)."""


def check_samples(total: int, dt_s: float) -> None:
    """Refuse a signal run of more than :data:`MAX_SAMPLES` samples, naming ``dt_s``."""
    if total > MAX_SAMPLES:
        raise ConfigError(
            f"dt_s = {dt_s!r}: the run would take {total} samples, expected at most "
            f"{MAX_SAMPLES} (a larger dt_s or shorter durations)"
        )


def checked_config(config: object, cls: type) -> None:
    """Refuse a ``config`` that is no ``cls``, and check it again (``config.validate()``).

    For an ``evaluate`` called from code, whose config may have been built or changed
    around its checks.
    """
    if not isinstance(config, cls):
        raise ConfigError(f"config: expected an {cls.__name__}, got {type(config).__name__}")
    config.validate()  # type: ignore[attr-defined]
