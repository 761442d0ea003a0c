"""Argument checks shared by the neural modules.

Every check raises ValueError with a message of the form ``"<field>: expected <what>, got
<value>"``: it names the field, what was expected and what was given. The scalar checks return
a plain Python ``float`` or ``int`` (the float checks take anything ``float()`` takes, numpy
scalars and 0-d arrays included; the integer checks take Python and numpy integers).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from enum import Enum
from typing import TypeVar

import numba
import numpy as np
import numpy.typing as npt

from locomotor.parameters import bounds_of

__all__ = [
    "IntegrationDiverged",
    "broadcast_finite",
    "broadcasts_to",
    "coerce_fields",
    "count",
    "current_2d",
    "currents_3d",
    "declared_numbers",
    "enum_member",
    "finite_float",
    "finite_signal",
    "first_non_finite",
    "float_array",
    "generator",
    "index_range",
    "int64_array",
    "item_floats",
    "non_negative_float",
    "one_of",
    "optional_count",
    "positive_float",
    "probability",
    "raise_non_finite",
    "read_only",
    "require_each",
    "same_shape",
    "writable_array",
]

_T = TypeVar("_T")
_E = TypeVar("_E", bound=Enum)

_FINITE = "a finite real number"
_POSITIVE = "a finite number > 0"
_NON_NEGATIVE = "a finite number >= 0"
_PROBABILITY = "a probability in [0, 1]"


class IntegrationDiverged(ValueError):
    """A network's integration left the finite numbers during a run (step too large?).

    A ValueError, as before, for callers that check a configuration by running it; a
    closed loop reports it as an unstable run, with the time it happened.
    """


def _invalid(name: str, expected: str, value: object) -> ValueError:
    """The error every check raises: ``"<name>: expected <expected>, got <value!r>"``."""
    return ValueError(f"{name}: expected {expected}, got {value!r}")


# --------------------------------------------------------------------------------------------
# Scalars: each returns the value as a plain float or int. The float checks take anything
# float() accepts; a value it refuses fails the check like NaN does.
# --------------------------------------------------------------------------------------------


def _checked_float(
    name: str, value: object, expected: str, accept: Callable[[float], bool]
) -> float:
    """Return ``float(value)`` if ``accept`` takes it, else raise ValueError naming ``name``."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        number = math.nan
    if not accept(number):
        raise _invalid(name, expected, value)
    return number


def _is_positive(number: float) -> bool:
    return 0.0 < number < math.inf  # NaN fails


def _is_non_negative(number: float) -> bool:
    return 0.0 <= number < math.inf  # NaN fails


def _is_probability(number: float) -> bool:
    return 0.0 <= number <= 1.0  # NaN fails


def finite_float(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` unless it is finite."""
    return _checked_float(name, value, _FINITE, math.isfinite)


def positive_float(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` unless finite and > 0.

    Args:
        name: Field name for the message.
        value: Anything ``float()`` accepts.
        unit: Unit shown in the message after the bound, e.g. ``"ms"``; empty for none.

    Returns:
        The float.

    Raises:
        ValueError: If ``value`` is not a real number, not finite or not > 0 (NaN included).
    """
    # The step functions check dt with it on every call: pass a valid float in ~50 ns.
    if type(value) is float and 0.0 < value < math.inf:
        return value
    expected = f"{_POSITIVE} ({unit})" if unit else _POSITIVE
    return _checked_float(name, value, expected, _is_positive)


def non_negative_float(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` unless finite and >= 0."""
    return _checked_float(name, value, _NON_NEGATIVE, _is_non_negative)


def probability(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` unless in [0, 1]."""
    return _checked_float(name, value, _PROBABILITY, _is_probability)


def _is_count(value: object, minimum: int) -> bool:
    # bool is an int subclass, but True is no count.
    return not isinstance(value, bool) and isinstance(value, int | np.integer) and value >= minimum


def count(name: str, value: object, minimum: int = 1) -> int:
    """Return ``value`` as an int, or raise ValueError naming ``name`` unless an integer >= k.

    Args:
        name: Field name for the message.
        value: A Python or numpy integer (not a bool).
        minimum: Smallest accepted value ``k``.

    Returns:
        The int.

    Raises:
        ValueError: If ``value`` is not an integer or is below ``minimum``.
    """
    if not _is_count(value, minimum):
        raise _invalid(name, f"an integer >= {minimum}", value)
    return int(value)  # type: ignore[call-overload]


def optional_count(name: str, value: object, minimum: int = 1) -> int | None:
    """Like :func:`count`, but None passes through (e.g. an optional batch size).

    Args:
        name: Field name for the message.
        value: None, or a Python or numpy integer (not a bool).
        minimum: Smallest accepted value.

    Returns:
        None or the int.

    Raises:
        ValueError: If ``value`` is neither None nor an integer >= ``minimum``.
    """
    if value is None:
        return None
    if not _is_count(value, minimum):
        raise _invalid(name, f"an integer >= {minimum} or None", value)
    return int(value)  # type: ignore[call-overload]


def generator(rng: object) -> np.random.Generator:
    """Return ``rng``, or raise ValueError unless it is a :class:`numpy.random.Generator`.

    The message names the field ``rng`` and the type given (a generator's repr is not useful).

    Raises:
        ValueError: If ``rng`` is anything else (a seed, a legacy ``RandomState``...).
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def one_of(name: str, options: Mapping[str, _T], value: object) -> _T:
    """Return ``options[value]``, or raise ValueError naming ``name`` and listing the keys.

    A plain dict lookup (tens of ns), for hot paths that map StrEnum members or their string
    values to kernel codes: a StrEnum member hashes and compares like its value.

    Args:
        name: Field name for the message.
        options: Mapping from the accepted strings to what they stand for.
        value: Key to look up.

    Returns:
        The mapped value.

    Raises:
        ValueError: If ``value`` is not a key (or is unhashable).
    """
    try:
        return options[value]  # type: ignore[index]
    except (KeyError, TypeError):
        raise _invalid(name, f"one of {[str(key) for key in options]}", value) from None


def enum_member(name: str, enum: type[_E], value: object) -> _E:
    """Return ``enum(value)``, or raise ValueError naming ``name`` and listing the values.

    Args:
        name: Field name for the message.
        enum: Enum class.
        value: A member or a member's value.

    Returns:
        The member.

    Raises:
        ValueError: If ``value`` is no member and no member's value.
    """
    try:
        return enum(value)
    except ValueError:
        raise _invalid(name, f"one of {[m.value for m in enum]}", value) from None


def coerce_fields(instance: object, check: Callable[[str, object], object], *names: str) -> None:
    """Replace each named field of a frozen dataclass by ``check(name, value)``.

    For ``__post_init__``: the checks both validate and normalise (e.g. to a plain float).

    Args:
        instance: The dataclass instance being initialised.
        check: One of this module's scalar checks, or any ``(name, value) -> value``.
        *names: Fields to check, in order (the first bad one raises).
    """
    for name in names:
        object.__setattr__(instance, name, check(name, getattr(instance, name)))


def declared_numbers(instance: object) -> None:
    """Make every declared field of a frozen dataclass a plain ``int`` or ``float``.

    For ``__post_init__``, after :func:`locomotor.parameters.check_fields` accepted the
    values: a numpy scalar or an ``int`` given for a float field becomes a Python float (the
    compiled kernels are specialised on the type of what they receive), an integer field's
    value a Python int; a tuple item by item, None left as it is.

    Args:
        instance: The dataclass instance being initialised.
    """
    for field in dataclasses.fields(instance):  # type: ignore[arg-type]
        bounds = bounds_of(field)
        if bounds is None:
            continue
        plain = int if bounds.integer else float
        value = getattr(instance, field.name)
        if isinstance(value, tuple):
            value = tuple(plain(item) for item in value)
        elif value is not None:
            value = plain(value)
        object.__setattr__(instance, field.name, value)


# --------------------------------------------------------------------------------------------
# Arrays
# --------------------------------------------------------------------------------------------


def float_array(name: str, value: object) -> np.ndarray:
    """Convert to a float64 array (no copy when already one), or raise ValueError naming ``name``.

    Raises:
        ValueError: If ``value`` is not convertible (strings, ragged lists...).
    """
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _invalid(name, "real numbers", value) from None


def int64_array(name: str, array: np.ndarray, expected: str = "integers") -> np.ndarray:
    """Return an integer-dtype array as int64, or raise ValueError naming ``name`` and its dtype.

    Args:
        name: Field name for the message.
        array: Array to check (a float array is refused even with integral values).
        expected: What the message says was expected.

    Returns:
        An int64 copy.

    Raises:
        ValueError: If the dtype is not a signed or unsigned integer type.
    """
    if array.dtype.kind not in "iu":
        raise ValueError(f"{name}: expected {expected}, got dtype {array.dtype}")
    return array.astype(np.int64)


def require_each(name: str, array: np.ndarray, ok: np.ndarray, expected: str, item: str) -> None:
    """Raise ValueError at the first entry of the 1D ``array`` where ``ok`` is False.

    Args:
        name: Field name for the message.
        array: The values, for the message.
        ok: Bool array of the shape of ``array``.
        expected: What each entry should be, e.g. ``"values > 0"``.
        item: What an entry is, e.g. ``"neuron"``: the message ends ``at neuron 3``.

    Raises:
        ValueError: Naming the first bad value and its index.
    """
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"{name}: expected {expected}, got {array[bad]!r} at {item} {bad}")


def item_floats(
    name: str,
    value: object,
    n_items: int,
    *,
    item: str,
    allow_scalar: bool = True,
    positive: bool = False,
) -> np.ndarray:
    """Validate a per-item float field: shape (n_items,) of finite values.

    Args:
        name: Field name for the message.
        value: Array-like of shape (n_items,), or a scalar when ``allow_scalar``.
        n_items: Number of items.
        item: What an item is, e.g. ``"synapse"``, for the messages.
        allow_scalar: Broadcast a scalar to every item.
        positive: Also require every value > 0.

    Returns:
        Float64 array of shape (n_items,); it may be ``value`` itself when that already was
        such an array, so copy it before storing it.

    Raises:
        ValueError: On values that are not real numbers, a wrong shape, a non-finite value or
            (with ``positive``) a value <= 0.
    """
    array = float_array(name, value)
    if allow_scalar and array.ndim == 0:
        array = np.full(n_items, float(array))
    if array.shape != (n_items,):
        shape = f"shape ({n_items},)"
        expected = f"a scalar or {shape}" if allow_scalar else shape
        raise ValueError(f"{name}: expected {expected}, got {array.shape}")
    require_each(name, array, np.isfinite(array), "finite values", item)
    if positive:
        require_each(name, array, array > 0.0, "values > 0", item)
    return array


def index_range(name: str, array: np.ndarray, size: int, item: str) -> None:
    """Raise ValueError unless every entry of the 1D integer ``array`` is in [0, size).

    Args:
        name: Field name for the message.
        array: Indices.
        size: Number of valid indices.
        item: What an entry is, e.g. ``"synapse"``: the message ends ``at synapse 3``.

    Raises:
        ValueError: Naming the first index out of range and its position.
    """
    outside = (array < 0) | (array >= size)
    if outside.any():
        bad = int(np.flatnonzero(outside)[0])
        raise ValueError(
            f"{name}: expected values in [0, {size - 1}], got {int(array[bad])} at {item} {bad}"
        )


def same_shape(name: str, array: np.ndarray, reference_name: str, reference: np.ndarray) -> None:
    """Raise ValueError naming ``name`` unless ``array`` has the shape of ``reference``."""
    if array.shape != reference.shape:
        raise ValueError(
            f"{name}: expected the shape of {reference_name} {reference.shape}, got {array.shape}"
        )


def writable_array(
    name: str, array: object, dtype: npt.DTypeLike, ndims: tuple[int, ...] | None = None
) -> np.ndarray:
    """Return ``array`` if the kernels can write it in place, else raise ValueError.

    Args:
        name: Field name for the message.
        array: Candidate: must be a writable, C-contiguous numpy array of ``dtype``.
        dtype: Required dtype, e.g. ``np.float64`` (a ``np.dtype`` instance compares faster).
        ndims: Accepted numbers of dimensions; None accepts any (the caller checks the shape).

    Returns:
        ``array`` itself.

    Raises:
        ValueError: Naming the required layout and the type, dtype and shape given.
    """
    if not (
        isinstance(array, np.ndarray)
        and array.dtype == dtype
        and array.flags.c_contiguous
        and array.flags.writeable
        and (ndims is None or array.ndim in ndims)
    ):
        dimensions = "" if ndims is None else f" with {' or '.join(map(str, ndims))} dimensions"
        raise ValueError(
            f"{name}: expected a writable C-contiguous {np.dtype(dtype).name} array{dimensions}, "
            f"got {type(array).__name__} {getattr(array, 'dtype', '')} "
            f"{getattr(array, 'shape', '')}"
        )
    return array


def broadcast_finite(
    name: str,
    value: object,
    shape: tuple[int, ...],
    convert: Callable[[str, object], np.ndarray] = float_array,
) -> np.ndarray:
    """Check that ``value`` broadcasts to ``shape`` with finite values; return the broadcast.

    Args:
        name: Field name for the messages.
        value: Array-like initial value (a scalar, one row, the full shape...).
        shape: Shape to broadcast to.
        convert: ``(name, value) -> float64 array``; a ValueError it raises whose message
            starts with ``"<name>:"`` is passed on, any other as not broadcastable.

    Returns:
        A read-only broadcast view: copy it before storing it (``np.array(view)`` keeps
        numpy's ``K`` layout, ``order="C"`` makes it C-contiguous).

    Raises:
        ValueError: If ``value`` is not convertible, not broadcastable or not finite.
    """
    try:
        array = np.broadcast_to(convert(name, value), shape)
    except ValueError as error:
        if str(error).startswith(f"{name}:"):
            raise
        raise ValueError(
            f"{name}: expected a value broadcastable to {shape}, got shape {np.shape(value)}"
        ) from None
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: expected finite values, got {value!r}")
    return array


def broadcasts_to(shape: tuple[int, ...], target: tuple[int, ...]) -> bool:
    """Whether an array of ``shape`` broadcasts to exactly ``target`` (no larger shape)."""
    try:
        return np.broadcast_shapes(shape, target) == target
    except ValueError:
        return False


def finite_signal(name: str, value: object, trailing: tuple[int, ...]) -> np.ndarray:
    """Float64 array (..., *trailing) of finite values, any leading axes, or ValueError.

    Args:
        name: Field name for the messages.
        value: Array-like signal, e.g. (..., n_joints) angles or (..., n_joints, 2) pairs.
        trailing: Required last axes.

    Returns:
        The array (``value`` itself when it already is a float64 array).

    Raises:
        ValueError: Naming ``name`` if ``value`` is not real, lacks the trailing axes or has
            a non-finite value.
    """
    array = float_array(name, value)
    # A shape shorter than ``trailing`` has a shorter tail, so it fails the comparison too.
    if array.shape[-len(trailing) :] != trailing:
        expected = ", ".join(map(str, ("...", *trailing)))
        raise ValueError(f"{name}: expected shape ({expected}), got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: expected finite values, got {value!r}")
    return array


def read_only(array: np.ndarray) -> np.ndarray:
    """Return a private read-only copy, so frozen parameters cannot be mutated through arrays."""
    copy = np.array(array, copy=True)
    copy.setflags(write=False)
    return copy


def current_2d(current: object, batch_shape: tuple[int, ...], n: int) -> np.ndarray:
    """View a per-step input current as (1, n) or (B, n) float64, checking its shape.

    Raises:
        ValueError: Naming ``current`` when it is not real or has the wrong shape.
    """
    if not (
        type(current) is np.ndarray and current.dtype == np.float64 and current.flags.c_contiguous
    ):
        try:
            current = np.asarray(current, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"current: expected real numbers, got {current!r}") from None
        # A scalar is broadcast (np.ascontiguousarray would make it a (1,) array first).
        current = np.full(n, float(current)) if current.ndim == 0 else np.ascontiguousarray(current)
    shape = current.shape
    if shape == (n,):
        return current.reshape(1, n)
    if len(shape) == 2 and shape == (*batch_shape, n):
        return current
    expected = f"({n},)" if not batch_shape else f"({n},) or {(*batch_shape, n)}"
    raise ValueError(f"current: expected shape {expected}, got {shape}")


def currents_3d(current: object, batch_shape: tuple[int, ...], n: int) -> np.ndarray:
    """View a series of input currents, one row per step, as (T, 1, n) or (T, B, n) float64.

    Args:
        current: (T, n) or (T, 1) rows shared by all copies, or (T, B, n) rows per copy.
        batch_shape: ``()`` for a single copy, ``(B,)`` for B copies.
        n: Number of neurons.

    Returns:
        A C-contiguous array: (T, 1, n) for shared rows, (T, B, n) otherwise.

    Raises:
        ValueError: Naming ``current`` when it is not real or has the wrong shape.
    """
    currents = float_array("current", current)
    if currents.ndim == 2 and currents.shape[1] in (1, n):
        currents = np.broadcast_to(currents, (currents.shape[0], n))[:, None, :]
    elif not (currents.ndim == 3 and batch_shape and currents.shape[1:] == (*batch_shape, n)):
        raise ValueError(
            f"current: expected shape (T, {n}), (T, 1)"
            + (f" or (T, {batch_shape[0]}, {n})" if batch_shape else "")
            + f", got {currents.shape}"
        )
    return np.ascontiguousarray(currents)


@numba.njit(cache=True)
def first_non_finite(x, y, current):  # pragma: no cover - compiled
    """A step kernel's status of the first non-finite input or state value, else -1.

    Copy by copy and neuron by neuron, the current before ``x`` before ``y``; the status is
    ``3 * (copy * n + neuron) + kind`` with kind 0, 1, 2 for the current, ``x``, ``y``, as
    :func:`raise_non_finite` reads it. A kernel calls it once a fast pass found a bad value.

    Args:
        x: (B, n) first state variable.
        y: (B, n) second state variable.
        current: (1|B, n) input: one row shared by all copies, or one per copy.
    """
    n = x.shape[1]
    for b in range(x.shape[0]):
        cb = current[0] if current.shape[0] == 1 else current[b]
        for i in range(n):
            if not math.isfinite(cb[i]):
                return 3 * (b * n + i)
            if not math.isfinite(x[b, i]):
                return 3 * (b * n + i) + 1
            if not math.isfinite(y[b, i]):
                return 3 * (b * n + i) + 2
    return -1


def raise_non_finite(
    status: int,
    names: tuple[str, str, str],
    batch_shape: tuple[int, ...],
    n: int,
    step: int | None = None,
) -> None:
    """Raise the ValueError a kernel's non-finite ``status`` code stands for.

    Kernels encode ``(copy * n + neuron) * 3 + kind``, ``kind`` indexing ``names``
    (the input, then two state variables).
    """
    flat, kind = divmod(status, 3)
    copy, neuron = divmod(flat, n)
    where = f"neuron {neuron}" + (f" of copy {copy}" if batch_shape else "")
    if step is not None:
        where += f" at step {step}"
    raise ValueError(f"{names[kind]}: expected finite values, got a non-finite value at {where}")
