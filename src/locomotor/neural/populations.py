"""Helpers shared by the neuron-population models (Izhikevich and SNS neurons).

A population's parameters are a frozen dataclass whose named fields are each a scalar or one
value per neuron, stored as read-only (n,) float64 arrays, with an ``n_neurons`` field; a
network wraps a population and its synapses. These helpers hold what both models do alike with
such classes: read and check the fields, join populations (:class:`PopulationParams`), and
wrap a lone population as a network without synapses.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import ClassVar, Self, TypeVar

import numpy as np

from locomotor.neural.validation import count, float_array, item_floats, read_only

__all__ = ["PopulationParams", "neurons_only_network", "per_neuron_fields", "store_fields"]

_P = TypeVar("_P")
_N = TypeVar("_N")

# Populations a network without synapses was built for, by id; cleared when it grows past this.
_CACHE_SIZE = 64


def per_neuron_fields(
    population: object, fields: Sequence[str]
) -> tuple[dict[str, np.ndarray], int]:
    """Each named field of ``population`` as an (n,) float64 array of finite values, and n.

    Every field is converted before any is checked against the size, so that a value that is
    no number is reported before a shape mismatch.

    Args:
        population: The dataclass being initialised; ``n_neurons`` None infers the size from
            the first per-neuron field (1 if all are scalars).
        fields: Names of the per-neuron fields, in the order they are checked.

    Returns:
        ``(arrays, n)``: the fields by name, in ``fields`` order (scalars broadcast to n), and
        the population size.

    Raises:
        ValueError: On a value that is no real number, a bad ``n_neurons``, a field of another
            size or a non-finite value (the first bad field in ``fields`` order).
    """
    arrays = {name: float_array(name, getattr(population, name)) for name in fields}
    n = population.n_neurons  # type: ignore[attr-defined]
    if n is None:  # the first per-neuron field sets the size, 1 if all are scalars
        n = next((a.shape[0] for a in arrays.values() if a.ndim == 1 and a.size), 1)
    n = count("n_neurons", n)  # an inferred size is always valid: only a given one fails
    for name in fields:
        arrays[name] = item_floats(name, arrays[name], n, item="neuron")
    return arrays, n


def store_fields(population: object, arrays: dict[str, np.ndarray], n: int) -> None:
    """Store checked fields (read-only copies) and the size into a frozen dataclass."""
    for name, array in arrays.items():
        object.__setattr__(population, name, read_only(array))
    object.__setattr__(population, "n_neurons", n)


class PopulationParams:
    """Base of a population's parameter dataclass: what every such class does alike.

    A subclass is a frozen dataclass with the per-neuron fields named in ``_per_neuron``
    (each a read-only (n,) float64 array once initialised) and an ``n_neurons`` field.
    """

    _per_neuron: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def concatenate(cls, *populations: Self) -> Self:
        """Join populations, in order, into one heterogeneous population.

        Args:
            *populations: Populations to join.

        Returns:
            The joined parameters.

        Raises:
            ValueError: If no population is given.
        """
        if not populations:
            raise ValueError("populations: expected at least one population, got none")
        joined = {
            name: np.concatenate([getattr(p, name) for p in populations])
            for name in cls._per_neuron
        }
        return cls(**joined)


def neurons_only_network(
    population: _P, network_class: Callable[[_P], _N], cache: dict[int, tuple[_P, _N]]
) -> _N:
    """The network of ``population`` without synapses, built once per population.

    The step functions accept a lone population and wrap it on every call: the cache keeps
    that from rebuilding the network's kernel tables each step. It is keyed by id and holds
    the population itself, so that an id reused by a new object is not mistaken for it.

    Args:
        population: A population's parameters.
        network_class: The network class, called with the population alone.
        cache: The model's cache, ``id(population) -> (population, network)``.

    Returns:
        The network.
    """
    cached = cache.get(id(population))
    if cached is not None and cached[0] is population:
        return cached[1]
    network = network_class(population)
    if len(cache) > _CACHE_SIZE:
        cache.clear()
    cache[id(population)] = (population, network)
    return network
