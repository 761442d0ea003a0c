"""Linear read-out maps of a reservoir, trained by least mean squares (Arena et al. 2017).

A :class:`ReadoutMaps` holds several read-out maps over one reservoir (one per learned
parameter, e.g. the 10 motor parameters of the climbing task). Map ``m`` is a linear output
neuron fully connected to the reservoir's synaptic outputs ``z`` (n values, one per lattice
neuron): ``y_m(t) = sum_j W[m, j] z_j(t)``, no bias. Initial weights are ``U(-1, 1)``.

Learning rule (Arena eq. 6, the LMS / delta rule): ``W <- W + eta z(t) E(t)`` with the output
error ``E = target - y`` and ``eta = 0.5``, either at every step (:attr:`UpdateMode.PER_STEP`)
or "cumulating the weight variations during the simulation time window, to finally apply the
cumulative result during the last simulation step" (:attr:`UpdateMode.PER_WINDOW`).

Normalisation (the paper gives none; eq. 6 as written is unstable at eta = 0.5 whenever
``eta |z|^2 > 2``, i.e. once more than a few of the 64 synaptic outputs are active):

* :attr:`Normalisation.FAN_IN` (default): the step is ``eta / n``. Since every ``z_j`` is in
  [0, 1], ``|z|^2 <= n`` and ``(eta / n) |z|^2 <= eta``, so any ``0 < eta < 2`` is stable
  whatever the lattice activity; the rule stays linear in ``z`` and ``E`` like eq. 6.
* :attr:`Normalisation.POWER`: normalised LMS, step ``eta / (epsilon + |z(t)|^2)``; stable for
  ``0 < eta < 2`` and faster when few outputs are active.
* :attr:`Normalisation.NONE`: eq. 6 literally.

In :attr:`UpdateMode.PER_WINDOW` the accumulated increment is divided by the window length
(the mean of the per-step increments, computed with the window's starting weights), which
keeps the same stability bound; with POWER the divisor is ``epsilon`` plus the window's mean
``|z|^2``.

Read-outs are saved to ``.npz`` (:meth:`ReadoutMaps.save`) with a format name and version; a
file records the reservoir size it was trained on, and :func:`load_readout` refuses a file
made for a different reservoir.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np
import numpy.typing as npt

from locomotor.neural.validation import (
    count,
    declared_numbers,
    enum_member,
    finite_float,
    float_array,
    generator,
    non_negative_float,
    positive_float,
)
from locomotor.parameters import check_fields, param

__all__ = [
    "FILE_FORMAT",
    "FILE_VERSION",
    "Normalisation",
    "ReadoutMaps",
    "ReadoutSettings",
    "UpdateMode",
    "load_readout",
    "random_readout",
]

FILE_FORMAT = "locomotor.readout"
"""Format name stored in every saved read-out file."""
FILE_VERSION = 1
"""Version of the saved read-out layout; files of another version are refused."""


class UpdateMode(StrEnum):
    """When the LMS rule changes the weights.

    Attributes:
        PER_STEP: After every step of the window (Arena eq. 6).
        PER_WINDOW: Once, at the end of the window, by the accumulated increments.
    """

    PER_STEP = "per_step"
    PER_WINDOW = "per_window"


class Normalisation(StrEnum):
    """Scaling of the LMS step (see the module docstring).

    Attributes:
        NONE: ``eta``, eq. 6 literally.
        FAN_IN: ``eta / n_inputs``; stable for ``0 < eta < 2`` with ``z`` in [0, 1].
        POWER: ``eta / (epsilon + |z|^2)``, normalised LMS.
    """

    NONE = "none"
    FAN_IN = "fan_in"
    POWER = "power"


def _shape_text(shape: tuple[int, ...] | None) -> str:
    return "" if shape is None else f" ({' x '.join(map(str, shape))})"


@dataclass(eq=False)
class ReadoutMaps:
    """Several linear read-out maps over one reservoir, trained by LMS.

    ``weights`` is updated in place by training; everything else is fixed.

    Attributes:
        weights: (n_maps, n_inputs) float64, ``W[m, j]`` from synaptic output ``j`` to map
            ``m``.
        names: One name per map, unique (e.g. the learned parameter).
        eta: Learning rate, > 0 (paper: 0.5).
        mode: When the weights change.
        normalisation: Scaling of the step.
        epsilon: Regulariser of :attr:`Normalisation.POWER`, >= 0.
        reservoir_shape: Lattice shape the maps read, or None; recorded in saved files.
    """

    weights: np.ndarray
    names: tuple[str, ...]
    eta: float = 0.5
    mode: UpdateMode = UpdateMode.PER_STEP
    normalisation: Normalisation = Normalisation.FAN_IN
    epsilon: float = 1e-3
    reservoir_shape: tuple[int, ...] | None = None
    _step_scale: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        weights = np.array(float_array("weights", self.weights), dtype=np.float64, copy=True)
        if weights.ndim != 2 or weights.shape[0] < 1 or weights.shape[1] < 1:
            raise ValueError(
                f"weights: expected a 2D array (n_maps >= 1, n_inputs >= 1), got shape "
                f"{weights.shape}"
            )
        if not np.isfinite(weights).all():
            raise ValueError("weights: expected finite values, got a non-finite weight")
        names = tuple(str(name) for name in self.names)
        if len(names) != weights.shape[0]:
            raise ValueError(
                f"names: expected one name per map ({weights.shape[0]}), got {len(names)}"
            )
        if len(set(names)) != len(names):
            raise ValueError(f"names: expected unique names, got {names!r}")
        self.weights = weights
        self.names = names
        self.eta = positive_float("eta", self.eta)
        self.mode = enum_member("mode", UpdateMode, self.mode)
        self.normalisation = enum_member("normalisation", Normalisation, self.normalisation)
        self.epsilon = non_negative_float("epsilon", self.epsilon)
        if self.reservoir_shape is not None:
            shape = tuple(
                count(f"reservoir_shape[{m}]", s) for m, s in enumerate(self.reservoir_shape)
            )
            if int(np.prod(shape)) != weights.shape[1]:
                raise ValueError(
                    f"reservoir_shape: expected a shape of {weights.shape[1]} neurons (the "
                    f"weights' inputs), got {shape}"
                )
            self.reservoir_shape = shape
        self._step_scale = (
            self.eta / weights.shape[1]
            if self.normalisation is Normalisation.FAN_IN
            else self.eta
        )

    @property
    def n_maps(self) -> int:
        """Number of read-out maps."""
        return int(self.weights.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of synaptic outputs each map reads (the reservoir size)."""
        return int(self.weights.shape[1])

    def map_index(self, key: int | str) -> int:
        """Index of a map given by index or name.

        Raises:
            ValueError: On an unknown name or an index out of range.
        """
        if isinstance(key, str):
            if key not in self.names:
                raise ValueError(f"map: expected one of {list(self.names)}, got {key!r}")
            return self.names.index(key)
        index = count("map", key, minimum=0)
        if index >= self.n_maps:
            raise ValueError(f"map: expected an index in [0, {self.n_maps - 1}], got {index}")
        return index

    def _rows(self, maps: Sequence[int | str] | int | str | None) -> np.ndarray:
        if maps is None:
            return np.arange(self.n_maps)
        if isinstance(maps, int | str | np.integer):
            maps = [maps]  # type: ignore[list-item]
        rows = np.array([self.map_index(m) for m in maps], dtype=np.int64)  # type: ignore[union-attr]
        if len(set(rows.tolist())) != rows.size:
            raise ValueError(f"maps: expected distinct maps, got {list(maps)!r}")  # type: ignore[arg-type]
        return rows

    def _z(self, z: npt.ArrayLike) -> np.ndarray:
        array = float_array("z", z)
        if array.ndim not in (1, 2) or array.shape[-1] != self.n_inputs:
            raise ValueError(
                f"z: expected shape ({self.n_inputs},) or (T, {self.n_inputs}), got {array.shape}"
            )
        if not np.isfinite(array).all():
            raise ValueError("z: expected finite values, got a non-finite value")
        return array

    def output(
        self, z: npt.ArrayLike, maps: Sequence[int | str] | int | str | None = None
    ) -> np.ndarray:
        """Outputs of the maps for synaptic outputs ``z``.

        Args:
            z: (n_inputs,) one step or (T, n_inputs) a window.
            maps: Maps to evaluate (names or indices); None for all.

        Returns:
            (k,) or (T, k) outputs, ``k`` the number of maps asked for.
        """
        return self._z(z) @ self.weights[self._rows(maps)].T

    def train_window(
        self,
        z: npt.ArrayLike,
        target: npt.ArrayLike,
        maps: Sequence[int | str] | int | str | None = None,
    ) -> np.ndarray:
        """Train maps on one window and return each map's mean squared error in it.

        In PER_STEP mode the error of each step is taken before that step's update (the
        output the network produced at that step); in PER_WINDOW mode every error is taken
        with the weights the window started with.

        Args:
            z: (T, n_inputs) synaptic outputs of the window.
            target: (T,) for a single map, or (T, k) for the ``k`` maps given by ``maps``.
            maps: Maps to train (names or indices); None for all.

        Returns:
            (k,) mean squared error of each trained map over the window.

        Raises:
            ValueError: On mismatched shapes or non-finite values.
        """
        rows = self._rows(maps)
        z_window = self._z(z)
        if z_window.ndim != 2:
            raise ValueError(f"z: expected a window of shape (T, {self.n_inputs}), got 1D")
        targets = float_array("target", target)
        if targets.ndim == 1:
            targets = targets[:, None]
        if targets.shape != (z_window.shape[0], rows.size):
            raise ValueError(
                f"target: expected shape ({z_window.shape[0]},) for one map or "
                f"({z_window.shape[0]}, {rows.size}), got {np.shape(target)}"
            )
        if not np.isfinite(targets).all():
            raise ValueError("target: expected finite values, got a non-finite value")
        weights = self.weights[rows]  # a copy: written back only if the update stays finite
        # A diverging update overflows; that is reported below as a ValueError, not a warning.
        with np.errstate(over="ignore", invalid="ignore"):
            if self.mode is UpdateMode.PER_STEP:
                errors = np.empty_like(targets)
                for k in range(z_window.shape[0]):
                    z_k = z_window[k]
                    error = targets[k] - weights @ z_k
                    errors[k] = error
                    weights += np.outer(error * self._step(z_k @ z_k), z_k)
            else:
                errors = targets - z_window @ weights.T
                power = float(np.einsum("tj,tj->", z_window, z_window)) / z_window.shape[0]
                weights += (self._step(power) / z_window.shape[0]) * (errors.T @ z_window)
        if not np.isfinite(weights).all():
            raise ValueError(
                f"eta: the LMS update diverged (eta = {self.eta!r}, normalisation "
                f"{self.normalisation.value!r}); use a smaller eta or a normalisation"
            )
        self.weights[rows] = weights
        return np.mean(errors * errors, axis=0)

    def _step(self, power: float) -> float:
        """Step size for an input of squared norm ``power`` (POWER) or the fixed one."""
        if self.normalisation is Normalisation.POWER:
            return self.eta / (self.epsilon + power)
        return self._step_scale

    def copy(self) -> ReadoutMaps:
        """Independent copy (weights included)."""
        return ReadoutMaps(
            self.weights.copy(),
            self.names,
            self.eta,
            self.mode,
            self.normalisation,
            self.epsilon,
            self.reservoir_shape,
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the maps to an ``.npz`` file (format name, version, reservoir size).

        Args:
            path: File to write; numpy appends ``.npz`` when it is missing.

        Returns:
            The path written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        np.savez(
            path,
            format=np.array(FILE_FORMAT),
            version=np.array(FILE_VERSION),
            weights=self.weights,
            names=np.array(self.names, dtype=str),
            eta=np.array(self.eta),
            mode=np.array(self.mode.value),
            normalisation=np.array(self.normalisation.value),
            epsilon=np.array(self.epsilon),
            n_inputs=np.array(self.n_inputs),
            reservoir_shape=np.array(
                self.reservoir_shape if self.reservoir_shape is not None else (), dtype=np.int64
            ),
        )
        return path


def random_readout(
    n_inputs: int,
    names: Sequence[str] | int,
    rng: np.random.Generator,
    *,
    weight_range: tuple[float, float] = (-1.0, 1.0),
    eta: float = 0.5,
    mode: UpdateMode | str = UpdateMode.PER_STEP,
    normalisation: Normalisation | str = Normalisation.FAN_IN,
    epsilon: float = 1e-3,
    reservoir_shape: tuple[int, ...] | None = None,
) -> ReadoutMaps:
    """Read-out maps with weights drawn from ``U(low, high)`` (paper: ``U(-1, 1)``).

    Args:
        n_inputs: Number of synaptic outputs (the reservoir's neurons).
        names: Map names, or a number of maps (named ``"map0"``, ``"map1"``...).
        rng: Source of randomness.
        weight_range: ``(low, high)`` of the initial weights.
        eta: Learning rate.
        mode: When the weights change.
        normalisation: Scaling of the step.
        epsilon: Regulariser of the POWER normalisation.
        reservoir_shape: Lattice shape, recorded in saved files.

    Returns:
        The maps.

    Raises:
        ValueError: On a bad size, range, rng or learning parameter.
    """
    n_inputs = count("n_inputs", n_inputs)
    if isinstance(names, int | np.integer) and not isinstance(names, bool):
        names = [f"map{m}" for m in range(count("names", names))]
    rng = generator(rng)
    low = finite_float("weight_range[0]", weight_range[0])
    high = finite_float("weight_range[1]", weight_range[1])
    if high < low:
        raise ValueError(f"weight_range: expected low <= high, got {weight_range!r}")
    weights = rng.uniform(low, high, size=(len(names), n_inputs))  # type: ignore[arg-type]
    return ReadoutMaps(
        weights,
        tuple(names),  # type: ignore[arg-type]
        eta,
        mode,  # type: ignore[arg-type]
        normalisation,  # type: ignore[arg-type]
        epsilon,
        reservoir_shape,
    )


@dataclass(frozen=True)
class ReadoutSettings:
    """How read-out maps learn: the LMS rule's parameters (Arena eq. 6, module docstring).

    Attributes:
        eta: Learning rate (paper: 0.5); with FAN_IN or POWER stable below 2.
        update: When the weights change: at every step (eq. 6) or once per window.
        normalisation: Scaling of the LMS step.
        epsilon: Regulariser of the POWER normalisation's ``|z|^2``.
    """

    eta: float = param(0.5, low=0.0, low_open=True)
    update: UpdateMode = UpdateMode.PER_STEP
    normalisation: Normalisation = Normalisation.FAN_IN
    epsilon: float = param(1e-3, low=0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        declared_numbers(self)
        object.__setattr__(self, "update", enum_member("update", UpdateMode, self.update))
        normalisation = enum_member("normalisation", Normalisation, self.normalisation)
        object.__setattr__(self, "normalisation", normalisation)

    def random_maps(
        self,
        n_inputs: int,
        names: Sequence[str] | int,
        rng: np.random.Generator,
        *,
        weight_range: tuple[float, float] = (-1.0, 1.0),
        reservoir_shape: tuple[int, ...] | None = None,
    ) -> ReadoutMaps:
        """Read-out maps that learn so, their weights drawn as :func:`random_readout` draws.

        Args:
            n_inputs: Number of synaptic outputs (the reservoir's neurons).
            names: Map names, or a number of maps.
            rng: Source of randomness.
            weight_range: ``(low, high)`` of the initial weights.
            reservoir_shape: Lattice shape, recorded in saved files.
        """
        return random_readout(n_inputs, names, rng, weight_range=weight_range, eta=self.eta,
                              mode=self.update, normalisation=self.normalisation,
                              epsilon=self.epsilon, reservoir_shape=reservoir_shape)


def load_readout(
    path: str | os.PathLike[str],
    *,
    reservoir_shape: tuple[int, ...] | None = None,
    n_inputs: int | None = None,
) -> ReadoutMaps:
    """Read maps saved by :meth:`ReadoutMaps.save`, refusing a file for another reservoir.

    Args:
        path: The ``.npz`` file.
        reservoir_shape: Lattice shape of the reservoir the maps will read, or None. The file
            must hold maps for that many neurons, and for that shape when it records one.
        n_inputs: Reservoir size the maps must read, or None (implied by the shape).

    Returns:
        The maps.

    Raises:
        ValueError: On a file that is not a read-out file, of another version, or trained for
            a reservoir of another size or shape.
    """
    name = str(path)
    expected_shape = None
    if reservoir_shape is not None:
        expected_shape = tuple(
            count(f"reservoir_shape[{m}]", s) for m, s in enumerate(reservoir_shape)
        )
        size = int(np.prod(expected_shape))
        if n_inputs is not None and count("n_inputs", n_inputs) != size:
            raise ValueError(
                f"n_inputs: expected {size} (the size of reservoir_shape {expected_shape}), "
                f"got {n_inputs!r}"
            )
        n_inputs = size
    elif n_inputs is not None:
        n_inputs = count("n_inputs", n_inputs)
    fields = _read_fields(path)
    try:
        version = int(fields["version"])
        stored_shape = tuple(int(s) for s in np.atleast_1d(fields["reservoir_shape"])) or None
        stored_inputs = int(fields["n_inputs"])
    except (TypeError, ValueError):
        raise ValueError(f"{name}: version, n_inputs or reservoir_shape is not made of "
                         f"integers; expected {_EXPECTED}") from None
    if version != FILE_VERSION:
        raise ValueError(
            f"path: {name!r} is read-out file version {version}; this locomotor reads version "
            f"{FILE_VERSION}"
        )
    if n_inputs is not None and stored_inputs != n_inputs:
        raise ValueError(
            f"path: {name!r} holds read-outs trained on a reservoir of {stored_inputs} neurons"
            f"{_shape_text(stored_shape)}; this reservoir has {n_inputs} neurons"
            f"{_shape_text(expected_shape)}: retrain the read-outs for it"
        )
    if expected_shape is not None and stored_shape is not None and expected_shape != stored_shape:
        raise ValueError(
            f"path: {name!r} holds read-outs trained on a reservoir of shape"
            f"{_shape_text(stored_shape)}; this reservoir has shape{_shape_text(expected_shape)}: "
            f"retrain the read-outs for it"
        )
    try:
        return ReadoutMaps(
            fields["weights"],
            tuple(str(map_name) for map_name in np.atleast_1d(fields["names"])),
            float(fields["eta"]),
            str(fields["mode"]),  # type: ignore[arg-type]
            str(fields["normalisation"]),  # type: ignore[arg-type]
            float(fields["epsilon"]),
            stored_shape,
        )
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: {' '.join(str(error).split())}; expected {_EXPECTED}") from None


_EXPECTED = (f"read-out maps as locomotor saves them (a {FILE_FORMAT} .npz file, version "
             f"{FILE_VERSION})")
_FIELDS = ("format", "version", "weights", "names", "eta", "mode", "normalisation", "epsilon",
           "n_inputs", "reservoir_shape")


def _read_fields(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Every array of a read-out file, refusing a file that is not one in words that name it.

    numpy's own messages speak of pickles and zip headers; the user needs to know which
    file is no read-out file, and what was expected.

    Raises:
        ValueError: On a missing or unreadable file, one that is not an ``.npz`` archive
            (or holds objects that need unpickling), or one without every read-out array.
    """
    name = str(path)
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ValueError(f"{name}: does not exist; expected {_EXPECTED}") from None
    except OSError as error:
        raise ValueError(f"{name}: cannot be read ({error.strerror or error}); "
                         f"expected {_EXPECTED}") from None
    except (ValueError, EOFError, zipfile.BadZipFile):  # pickled data, a bad or cut archive
        raise ValueError(f"{name}: is not an .npz archive; expected {_EXPECTED}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):  # a lone .npy array
        raise ValueError(f"{name}: holds a single array, not an .npz archive; "
                         f"expected {_EXPECTED}")
    try:
        with data:
            fields = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        raise ValueError(f"{name}: is a damaged or unreadable .npz archive; "
                         f"expected {_EXPECTED}") from None
    if "format" not in fields or str(fields["format"]) != FILE_FORMAT:
        raise ValueError(f"{name}: is not a {FILE_FORMAT} file (its format array is missing "
                         f"or another); expected {_EXPECTED}")
    missing = [key for key in _FIELDS if key not in fields]
    if missing:
        raise ValueError(f"{name}: lacks {', '.join(missing)}; expected {_EXPECTED}")
    return fields
