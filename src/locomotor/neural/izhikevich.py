"""Izhikevich spiking neurons and recurrent networks of them, stepped by numba kernels.

Model (Izhikevich 2003), ``v`` in mV, time in ms; ``u`` and the input current ``I`` enter
``dv/dt`` directly, so both are in mV/ms (Izhikevich's dimensionless current units; synaptic
weights are in the same unit)::

    dv/dt = k2 v**2 + k1 v + k0 - u + I        (k2, k1, k0 = 0.04, 5, 140 by default)
    du/dt = a (b v - u)
    if v >= v_peak (30 mV):  v <- c,  u <- u + d

Every parameter may differ per neuron (heterogeneous populations are arrays, never objects).

Integration strategies (:class:`IzhikevichMethod`, defined here because the two-half-step
scheme is specific to this model; ``"euler"`` is the same string as
:attr:`locomotor.neural.integrators.Integrator.EULER`, so either spelling is accepted):

* ``EULER``: forward Euler at ``dt``; ``v`` and ``u`` are both advanced from the values at the
  start of the step (Brian2's ``method="euler"``).
* ``IZHIKEVICH_2003``: the scheme of Izhikevich's published network code (Izhikevich 2003,
  "Simple model of spiking neurons", IEEE TNN 14:1569; its MATLAB loop ``v=v+0.5*(...);
  v=v+0.5*(...); u=u+a.*(b.*v-u)`` at 1 ms), exactly: ``v`` takes two Euler half-steps of
  ``dt/2`` with ``u`` held, then ``u`` takes one Euler step of ``dt`` using the new ``v``,
  nothing clipped; a neuron spikes when that ``v >= v_peak``, and the reset follows (the
  published loop detects ``v >= 30`` and resets at the start of the next step, before its
  integration: the same sequence). ``v`` overshoots ``v_peak`` in the step of a spike (to
  hundreds of mV at 1 ms) and ``u`` is advanced with the overshoot.
* ``HALF_STEP_V_CLIPPED``: the same half-steps with ``v`` clipped to ``v_peak`` as soon as it
  reaches it, after the first half-step (the second is then skipped) or the second; ``u`` is
  advanced with the clipped ``v``. With no overshoot, ``u`` grows less at a spike and the
  neuron recovers sooner: on a random network of four neuron types at 1 ms it fires more
  than the published scheme (see ``tests/neural_engine/test_izhikevich.py``), the two agree
  as ``dt -> 0``. The mushroom-body lattice (:mod:`locomotor.neural.reservoir`) uses it,
  calibrated with it at 1.5 ms. ``HALF_STEP_V`` and ``"half_step_v"`` are its former names,
  still accepted.

Order of operations in one step of ``dt`` from ``t_n`` to ``t_n+1 = t_n + dt``; it is Brian2's
default schedule (``groups`` -> ``thresholds`` -> ``synapses`` -> ``resets``):

1. the input of every neuron is ``I = I_ext(t_n)`` plus its synaptic channel currents at
   ``t_n``, added in channel order (projection order, then ascending ``tau``);
2. ``v``, ``u`` and the synaptic filters are advanced to ``t_n+1`` from their values at
   ``t_n`` (the synapses decay: see :mod:`locomotor.neural.synapses`);
3. threshold: a neuron spikes when the new ``v >= v_peak``; the spike is recorded in step
   ``n`` (spike time ``t_n``, Brian2's convention);
4. the spikes are delivered: the synapses of spiking neurons (only their CSR rows) receive
   their weights, which act from the next step on;
5. reset of the spiking neurons: ``v <- c``, ``u <- u + d``.

Floating point: the right-hand side is evaluated as
``(k0 + ((I + k2 * (v * v)) + k1 * v)) - u`` and the Euler updates as ``dt * f + x``: the same
operations in the same order as Brian2's generated numpy code for these equations written
with literal constants, so both give bit-identical trajectories. Written with units (v in
volts inside Brian2) or with the terms in another order, the rounding differs, and in a
chaotic network the spike trains then split after a while; only their statistics agree
(``tests/neural_engine/test_against_brian2.py``).

Clip and reset order (never a NaN from finite inputs, whatever ``dt``): a ``v`` at or above
``v_peak`` (including ``+inf``) after an update counts as a spike; the clipped half-step
scheme clips it to ``v_peak``, also after its first half-step, then skips its second
half-step and advances ``u`` with ``v_peak``; then the reset is applied. As pure numerical
guards, inactive in any physiological regime, ``v`` is kept >= :data:`V_FLOOR_MV` (and the
2003 scheme's overshoot <= :data:`V_CEILING_MV`) and ``|u|`` <= :data:`U_LIMIT`, and a state
entering a step is read clipped to those bounds and ``v_peak``.
The input current and the state must be finite (ValueError otherwise).

Data layout: parameters are frozen dataclasses of (n,) arrays; the state
(:class:`IzhikevichState`) holds arrays of shape (n,) or (B, n) for B independent copies of
the same network (population-based optimisation), plus the synaptic filters. Stepping is pure
(:func:`step`, :func:`simulate`) with an in-place variant (:func:`step_inplace`): one call per
control step, a new input vector each call, ``state.v`` and ``state.spiked`` readable after
each call. For a closed loop that steps one network at one ``dt`` for many steps,
:class:`IzhikevichStepper` binds network, state, ``dt`` and method once and its
``step(current)`` does the same step (bit for bit) with nothing left to check per call but the
current: about twice as fast as :func:`step_inplace` for a small network::

    stepper = IzhikevichStepper(network, initial_state(network), dt=0.5)
    for t in range(n_steps):
        v = stepper.step(inputs[t])  # returns state.v (a view); stepper.spiked likewise

Layers: this module is the model and its API, and its own compiled step. That step stands on
the synaptic filters' flat layout and inlined helpers (:mod:`locomotor.neural.synapse_kernels`,
shared with :func:`locomotor.neural.synapses.synapse_step`) and on the raw-pointer views of
:mod:`locomotor.neural.kernel_memory` (a kernel takes one int64 pointer table per object
instead of a dozen arrays).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import ClassVar

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.kernel_memory import (
    address_of,
    as_pointer,
    bool_at,
    f64_2d_at,
    f64_at,
    i64_at,
)
from locomotor.neural.populations import (
    PopulationParams,
    neurons_only_network,
    per_neuron_fields,
    store_fields,
)
from locomotor.neural.synapse_kernels import (
    ALPHA_SCALE,
    KIND_ALPHA,
    LAYOUT_ENTRIES,
    add_and_decay,
    add_rest,
    channel_factors,
    decay_flat,
    deliver_spikes,
    layout_table,
    layout_views,
    replacement_table,
)
from locomotor.neural.synapses import SynapseParams, SynapseState, merged_layout
from locomotor.neural.validation import (
    broadcast_finite,
    coerce_fields,
    currents_3d,
    enum_member,
    finite_float,
    first_non_finite,
    item_floats,
    one_of,
    optional_count,
    positive_float,
    raise_non_finite,
    read_only,
    require_each,
    same_shape,
    writable_array,
)
from locomotor.neural.validation import current_2d as _current_2d

__all__ = [
    "PRESETS",
    "U_LIMIT",
    "V_CEILING_MV",
    "V_FLOOR_MV",
    "IzhikevichCell",
    "IzhikevichMethod",
    "IzhikevichNetwork",
    "IzhikevichParams",
    "IzhikevichPreset",
    "IzhikevichState",
    "IzhikevichStepper",
    "Recording",
    "initial_state",
    "preset",
    "resting_potential",
    "simulate",
    "step",
    "step_inplace",
    "total_synaptic_current",
]

V_FLOOR_MV = -1.0e6
"""Lowest membrane potential the integration keeps (mV); a numerical guard only."""
U_LIMIT = 1.0e12
"""Largest ``|u|`` the integration keeps; a numerical guard only."""

V_CEILING_MV = 1.0e6
"""Highest overshoot of ``v`` the 2003 scheme keeps before its reset (mV); a numerical guard."""

# Kernel codes of the integration schemes (compile-time constants in the neuron loops).
_EULER = 0
_HALF_STEP_V_CLIPPED = 1
_IZHIKEVICH_2003 = 2

# Rows of the field-major (8, n) parameter array the kernels read, in _FIELDS order.
_N_COLUMNS = 8
_FIELDS = ("a", "b", "c", "d", "k2", "k1", "k0", "v_peak")

_FLOAT64 = np.dtype(np.float64)


class IzhikevichMethod(StrEnum):
    """Integration strategy of the Izhikevich neuron (see the module docstring).

    Attributes:
        EULER: Forward Euler at ``dt``, ``v`` and ``u`` from the start-of-step values.
        IZHIKEVICH_2003: The published scheme of Izhikevich (2003) exactly: two Euler
            half-steps of ``v`` (``u`` held), then ``u`` with the new, unclipped ``v``; a
            spike when that ``v >= v_peak``.
        HALF_STEP_V_CLIPPED: The same two half-steps, but a ``v`` reaching ``v_peak`` after
            the first is clipped there (the second is skipped), a ``v`` above it after the
            second too, and ``u`` is advanced with the clipped ``v``. The mushroom-body
            lattice's scheme (:mod:`locomotor.neural.reservoir`).
        HALF_STEP_V: Former name of ``HALF_STEP_V_CLIPPED`` (an alias; the former string
            ``"half_step_v"`` is accepted too), kept so that configs naming it run as before.
    """

    EULER = "euler"
    IZHIKEVICH_2003 = "izhikevich_2003"
    HALF_STEP_V_CLIPPED = "half_step_v_clipped"
    HALF_STEP_V = "half_step_v_clipped"  # an alias: the same member

    @classmethod
    def _missing_(cls, value: object) -> IzhikevichMethod | None:
        # The former string value: configs written before the rename still load.
        return cls.HALF_STEP_V_CLIPPED if value == _FORMER_HALF_STEP_V else None


_FORMER_HALF_STEP_V = "half_step_v"
"""String value of :attr:`IzhikevichMethod.HALF_STEP_V_CLIPPED` before it was renamed."""

_METHOD_CODE: dict[str, int] = {
    IzhikevichMethod.EULER: _EULER,
    IzhikevichMethod.IZHIKEVICH_2003: _IZHIKEVICH_2003,
    IzhikevichMethod.HALF_STEP_V_CLIPPED: _HALF_STEP_V_CLIPPED,
    _FORMER_HALF_STEP_V: _HALF_STEP_V_CLIPPED,
}
_METHOD_OF_CODE: dict[int, IzhikevichMethod] = {
    _EULER: IzhikevichMethod.EULER,
    _IZHIKEVICH_2003: IzhikevichMethod.IZHIKEVICH_2003,
    _HALF_STEP_V_CLIPPED: IzhikevichMethod.HALF_STEP_V_CLIPPED,
}


# --------------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IzhikevichCell:
    """Scalar parameters of one Izhikevich neuron type.

    Attributes:
        a: Recovery rate of ``u``, 1/ms.
        b: Sensitivity of ``u`` to ``v``.
        c: Reset potential after a spike, mV (< ``v_peak``).
        d: Increment of ``u`` at a spike.
        k2: Quadratic coefficient of ``dv/dt``, 1/(mV ms); > 0.
        k1: Linear coefficient of ``dv/dt``, 1/ms.
        k0: Constant term of ``dv/dt``, mV/ms.
        v_peak: Spike cut-off, mV.
    """

    a: float
    b: float
    c: float
    d: float
    k2: float = 0.04
    k1: float = 5.0
    k0: float = 140.0
    v_peak: float = 30.0

    def __post_init__(self) -> None:
        coerce_fields(self, finite_float, *_FIELDS)
        if not self.k2 > 0.0:
            raise ValueError(f"k2: expected a number > 0, got {self.k2!r}")
        if not self.c < self.v_peak:
            raise ValueError(f"c: expected a value < v_peak = {self.v_peak!r}, got {self.c!r}")


class IzhikevichPreset(StrEnum):
    """Named neuron types.

    Sources: Izhikevich (2003) "Simple model of spiking neurons", Fig. 2, and the MATLAB code
    ``figure1.m`` from izhikevich.org (November 2003) that draws that figure and Fig. 1 of
    Izhikevich (2004) "Which model to use for cortical spiking neurons?".

    Attributes:
        ARENA_CLASS_1: Class 1 excitable neuron of the Arena et al. (2017) mushroom-body
            model: a=0.02, b=-0.1, c=-55, d=6 with the standard ``0.04 v^2 + 5 v + 140``.
            The paper gives it in volts; its OCR reads "u' = 0.02(-0.1 v - u)" and a reset
            "to -0.055 V at 0.03 V", i.e. c = -55 mV at v_peak = 30 mV.
        IZHIKEVICH_CLASS_1: Class 1 excitable neuron of Izhikevich (2004), Fig. 1(G): the same
            a, b, c, d as ARENA_CLASS_1 but ``dv/dt = 0.04 v^2 + 4.1 v + 108 - u + I``
            (``figure1.m`` panel G), which moves the rest state to -60 mV.
        CLASS_2: Class 2 excitable neuron of Izhikevich (2004), Fig. 1(H): a=0.2, b=0.26,
            c=-65, d=0 (``figure1.m`` panel H, "Class 2 excitable", driven by the ramp
            ``I = -0.5 + 0.015 (t - 30)``).
        REGULAR_SPIKING: RS (0.02, 0.2, -65, 8), Izhikevich 2003.
        INTRINSICALLY_BURSTING: IB (0.02, 0.2, -55, 4), Izhikevich 2003.
        CHATTERING: CH (0.02, 0.2, -50, 2), Izhikevich 2003.
        FAST_SPIKING: FS (0.1, 0.2, -65, 2), Izhikevich 2003.
        LOW_THRESHOLD_SPIKING: LTS (0.02, 0.25, -65, 2), Izhikevich 2003.
        THALAMO_CORTICAL: TC (0.02, 0.25, -65, 0.05), Izhikevich 2003.
        RESONATOR: RZ (0.1, 0.26, -65, 2), Izhikevich 2003.
    """

    ARENA_CLASS_1 = "arena_class_1"
    IZHIKEVICH_CLASS_1 = "izhikevich_class_1"
    CLASS_2 = "class_2"
    REGULAR_SPIKING = "regular_spiking"
    INTRINSICALLY_BURSTING = "intrinsically_bursting"
    CHATTERING = "chattering"
    FAST_SPIKING = "fast_spiking"
    LOW_THRESHOLD_SPIKING = "low_threshold_spiking"
    THALAMO_CORTICAL = "thalamo_cortical"
    RESONATOR = "resonator"


PRESETS: Mapping[IzhikevichPreset, IzhikevichCell] = MappingProxyType(
    {
        IzhikevichPreset.ARENA_CLASS_1: IzhikevichCell(0.02, -0.1, -55.0, 6.0),
        IzhikevichPreset.IZHIKEVICH_CLASS_1: IzhikevichCell(
            0.02, -0.1, -55.0, 6.0, k1=4.1, k0=108.0
        ),
        IzhikevichPreset.CLASS_2: IzhikevichCell(0.2, 0.26, -65.0, 0.0),
        IzhikevichPreset.REGULAR_SPIKING: IzhikevichCell(0.02, 0.2, -65.0, 8.0),
        IzhikevichPreset.INTRINSICALLY_BURSTING: IzhikevichCell(0.02, 0.2, -55.0, 4.0),
        IzhikevichPreset.CHATTERING: IzhikevichCell(0.02, 0.2, -50.0, 2.0),
        IzhikevichPreset.FAST_SPIKING: IzhikevichCell(0.1, 0.2, -65.0, 2.0),
        IzhikevichPreset.LOW_THRESHOLD_SPIKING: IzhikevichCell(0.02, 0.25, -65.0, 2.0),
        IzhikevichPreset.THALAMO_CORTICAL: IzhikevichCell(0.02, 0.25, -65.0, 0.05),
        IzhikevichPreset.RESONATOR: IzhikevichCell(0.1, 0.26, -65.0, 2.0),
    }
)
"""Parameters of every :class:`IzhikevichPreset` (read-only)."""


def preset(name: IzhikevichPreset | str) -> IzhikevichCell:
    """Parameters of a named neuron type.

    Args:
        name: A :class:`IzhikevichPreset` or its string value, e.g. ``"regular_spiking"``.

    Returns:
        The cell parameters.

    Raises:
        ValueError: On an unknown name.
    """
    return PRESETS[enum_member("preset", IzhikevichPreset, name)]


# --------------------------------------------------------------------------------------------
# Population parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IzhikevichParams(PopulationParams):
    """Parameters of a population of Izhikevich neurons (see :class:`IzhikevichCell`).

    Each field is a scalar (shared) or an (n,) array (one value per neuron); all are stored as
    read-only (n,) float64 arrays.

    Attributes:
        a: Recovery rate of ``u``, 1/ms.
        b: Sensitivity of ``u`` to ``v``.
        c: Reset potential, mV; < ``v_peak``.
        d: Increment of ``u`` at a spike.
        k2: Quadratic coefficient, 1/(mV ms); > 0.
        k1: Linear coefficient, 1/ms.
        k0: Constant term, mV/ms.
        v_peak: Spike cut-off, mV.
        n_neurons: Population size; None infers it from the array fields (1 if all scalar).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    k2: np.ndarray = 0.04  # type: ignore[assignment]
    k1: np.ndarray = 5.0  # type: ignore[assignment]
    k0: np.ndarray = 140.0  # type: ignore[assignment]
    v_peak: np.ndarray = 30.0  # type: ignore[assignment]
    n_neurons: int | None = None
    _columns: np.ndarray = field(init=False, repr=False)
    _per_neuron: ClassVar[tuple[str, ...]] = _FIELDS

    def __post_init__(self) -> None:
        arrays, n = per_neuron_fields(self, _FIELDS)
        # One row per field (field-major): the kernels read each field as a contiguous column.
        columns = np.empty((_N_COLUMNS, n))
        for column, name in enumerate(_FIELDS):
            columns[column] = arrays[name]
        # Checked after every field's shape and finiteness, so those errors come first.
        require_each("k2", arrays["k2"], arrays["k2"] > 0.0, "values > 0", "neuron")
        above = ~(arrays["c"] < arrays["v_peak"])
        if above.any():
            bad = int(np.flatnonzero(above)[0])
            raise ValueError(
                f"c: expected values < v_peak, got c = {arrays['c'][bad]!r} >= v_peak = "
                f"{arrays['v_peak'][bad]!r} at neuron {bad}"
            )
        store_fields(self, arrays, n)
        object.__setattr__(self, "_columns", read_only(columns))

    @classmethod
    def from_cells(
        cls, cells: Sequence[IzhikevichCell | IzhikevichPreset | str]
    ) -> IzhikevichParams:
        """Population with one neuron per entry (a cell or a preset name).

        Args:
            cells: One entry per neuron.

        Returns:
            The population parameters.

        Raises:
            ValueError: On an empty sequence or an unknown preset.
        """
        resolved = [cell if isinstance(cell, IzhikevichCell) else preset(cell) for cell in cells]
        if not resolved:
            raise ValueError("cells: expected at least one cell, got none")
        return cls(
            **{name: np.array([getattr(cell, name) for cell in resolved]) for name in _FIELDS}
        )

    @classmethod
    def from_preset(
        cls, name: IzhikevichCell | IzhikevichPreset | str, n_neurons: int = 1
    ) -> IzhikevichParams:
        """Homogeneous population of ``n_neurons`` neurons of one type.

        Args:
            name: A cell or a preset name.
            n_neurons: Population size.

        Returns:
            The population parameters.
        """
        cell = name if isinstance(name, IzhikevichCell) else preset(name)
        return cls(**{key: getattr(cell, key) for key in _FIELDS}, n_neurons=n_neurons)


@dataclass(frozen=True, eq=False)
class IzhikevichNetwork:
    """A population of Izhikevich neurons with recurrent synaptic projections.

    Every projection maps the population onto itself (``n_pre == n_post == n_neurons``);
    restrict a projection to sub-populations by giving only some rows and targets synapses.

    Attributes:
        neurons: Population parameters.
        synapses: Projections with their synapse models; their channels are numbered in this
            order.
    """

    neurons: IzhikevichParams
    synapses: tuple[SynapseParams, ...] = ()
    _layout: tuple[np.ndarray, ...] = field(init=False, repr=False)  # all arrays _table uses
    _table: np.ndarray = field(init=False, repr=False)
    _channel_offsets: tuple[int, ...] = field(init=False, repr=False)
    _signature: tuple[int, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.neurons, IzhikevichParams):
            raise ValueError(f"neurons: expected IzhikevichParams, got {self.neurons!r}")
        synapses = (self.synapses,) if isinstance(self.synapses, SynapseParams) else self.synapses
        synapses = tuple(synapses)
        n = self.neurons.n_neurons
        offsets = []
        total = 0
        for index, params in enumerate(synapses):
            if not isinstance(params, SynapseParams):
                raise ValueError(f"synapses[{index}]: expected SynapseParams, got {params!r}")
            if params.n_pre != n or params.n_post != n:
                raise ValueError(
                    f"synapses[{index}]: expected a projection {n} -> {n} (the population), "
                    f"got {params.n_pre} -> {params.n_post}"
                )
            offsets.append(total)
            total += params.n_channels
        object.__setattr__(self, "synapses", synapses)
        object.__setattr__(self, "_channel_offsets", tuple(offsets))
        layout = tuple(read_only(array) for array in merged_layout(synapses, n))
        n_channels = int(layout[0].shape[0])
        runs, bounds = _parameter_runs(self.neurons._columns)
        table = [n, n_channels, address_of(self.neurons._columns), max(bounds.shape[0] - 1, 0)]
        table += [address_of(runs), address_of(bounds), *layout_table(layout)]
        object.__setattr__(self, "_layout", (*layout, runs, bounds))
        object.__setattr__(self, "_table", read_only(np.array(table, dtype=np.int64)))
        object.__setattr__(self, "_signature", (n, n_channels))

    def __reduce__(self) -> tuple:
        # Rebuilt through __init__ (copy, deepcopy, pickle): the pointer table must point
        # into the new object's own arrays.
        return (type(self), (self.neurons, self.synapses))

    @property
    def n_neurons(self) -> int:
        """Population size."""
        return self.neurons.n_neurons

    @property
    def n_channels(self) -> int:
        """Total number of synaptic channels (filters per neuron)."""
        return self._signature[1]

    def channels_of(self, index: int) -> slice:
        """Slice of the state's channel axis that belongs to ``synapses[index]``."""
        start = self._channel_offsets[index]
        return slice(start, start + self.synapses[index].n_channels)


Model = IzhikevichParams | IzhikevichNetwork


def _parameter_runs(columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Runs of consecutive neurons with bit-identical parameters, if they are long enough.

    Returns:
        ``(runs, bounds)``: (r, 8) parameters flattened and (r + 1,) run boundaries, or two
        empty arrays when the runs are too short to pay (the kernels then read the columns).
    """
    n = columns.shape[1]
    bits = columns.view(np.int64)  # bitwise: 0.0 and -0.0 are different parameters
    changes = np.flatnonzero((bits[:, 1:] != bits[:, :-1]).any(axis=0)) + 1
    if (changes.size + 1) * _RUN_LENGTH > n:
        return read_only(np.zeros(0)), read_only(np.zeros(0, dtype=np.int64))
    bounds = np.concatenate(([0], changes, [n])).astype(np.int64)
    runs = np.ascontiguousarray(columns[:, bounds[:-1]].T).reshape(-1)
    return read_only(runs), read_only(bounds)


def _as_network(model: Model) -> IzhikevichNetwork:
    if isinstance(model, IzhikevichNetwork):
        return model
    if isinstance(model, IzhikevichParams):
        return neurons_only_network(model, IzhikevichNetwork, _NEURONS_ONLY)
    raise ValueError(f"params: expected IzhikevichParams or IzhikevichNetwork, got {model!r}")


_NEURONS_ONLY: dict[int, tuple[IzhikevichParams, IzhikevichNetwork]] = {}


def resting_potential(params: IzhikevichParams, current: npt.ArrayLike = 0.0) -> np.ndarray:
    """Rest state ``v`` of each neuron under a constant current (``u = b v`` there).

    The lower root of ``k2 v**2 + (k1 - b) v + k0 + I = 0``, the equilibrium a neuron sits at
    below its rheobase. Where there is no root (the neuron fires tonically) ``c`` is returned.

    Args:
        params: Population parameters.
        current: Scalar or (n,) constant input current.

    Returns:
        (n,) potentials, mV.

    Raises:
        ValueError: On a non-finite current or a mismatched shape.
    """
    current_array = item_floats("current", current, params.n_neurons, item="neuron")
    slope = params.k1 - params.b
    discriminant = slope * slope - 4.0 * params.k2 * (params.k0 + current_array)
    root = (-slope - np.sqrt(np.maximum(discriminant, 0.0))) / (2.0 * params.k2)
    return np.where(discriminant >= 0.0, root, params.c)


# --------------------------------------------------------------------------------------------
# State
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IzhikevichState:
    """State of a population (or network): neuron variables plus synaptic filters.

    The arrays are updated in place by :func:`step_inplace`; the fields cannot be rebound.
    Build one with :func:`initial_state`.

    Attributes:
        v: (n,) or (B, n) float64 membrane potential, mV.
        u: Same shape, recovery variable.
        spiked: Same shape, bool: which neurons spiked in the last step.
        synapses: Synaptic filters of all projections (channels in network order); for a
            population without projections it has zero channels.
    """

    v: np.ndarray
    u: np.ndarray
    spiked: np.ndarray
    synapses: SynapseState
    _views: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _signature: tuple[int, int] = field(init=False, repr=False)
    _row: tuple[int, ...] = field(init=False, repr=False)
    _single_row: tuple[int, int] = field(init=False, repr=False)
    _scratch: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v = writable_array("v", self.v, np.float64, (1, 2))
        u = writable_array("u", self.u, np.float64, (1, 2))
        spiked = writable_array("spiked", self.spiked, np.bool_, (1, 2))
        same_shape("u", u, "v", v)
        same_shape("spiked", spiked, "v", v)
        if not isinstance(self.synapses, SynapseState):
            raise ValueError(f"synapses: expected a SynapseState, got {self.synapses!r}")
        if self.synapses.s0.shape[:-1] != v.shape or self.synapses.since_ms.shape != v.shape:
            raise ValueError(
                f"synapses: expected s0 of shape {v.shape} + (n_channels,) and since_ms of "
                f"shape {v.shape}, got {self.synapses.s0.shape} and "
                f"{self.synapses.since_ms.shape}"
            )
        n = v.shape[-1]
        views = (
            v.reshape(-1, n),
            u.reshape(-1, n),
            spiked.reshape(-1, n),
            *self.synapses.per_copy,
        )
        n_channels = int(self.synapses.s0.shape[-1])
        object.__setattr__(self, "_views", views)
        object.__setattr__(self, "_signature", (n, n_channels))
        object.__setattr__(self, "_row", v.shape)
        object.__setattr__(self, "_single_row", views[0].shape)
        # Kernel scratch (summed input of a copy, q and h per channel, the spiking neurons of
        # a copy): a step allocates nothing. The table points into this state's own arrays.
        scratch = (np.zeros(n + 2 * n_channels), np.zeros(n, dtype=np.int64))
        table = [views[0].shape[0], n, n_channels, *(address_of(a) for a in views)]
        table += [address_of(scratch[0]), address_of(scratch[1])]
        object.__setattr__(self, "_scratch", scratch)
        object.__setattr__(self, "_table", np.array(table, dtype=np.int64))

    def __reduce__(self) -> tuple:
        # Rebuilt through __init__ (copy, deepcopy, pickle): a copied table would still point
        # into the original's arrays.
        return (type(self), (self.v, self.u, self.spiked, self.synapses))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``()`` for a single copy, ``(B,)`` for B independent copies."""
        return self.v.shape[:-1]

    @property
    def n_neurons(self) -> int:
        """Population size."""
        return int(self.v.shape[-1])

    def copy(self) -> IzhikevichState:
        """Deep copy."""
        return IzhikevichState(
            self.v.copy(), self.u.copy(), self.spiked.copy(), self.synapses.copy()
        )


def _as_float64(name: str, value: object) -> np.ndarray:
    """``value`` as float64, for :func:`initial_state`: no ``float_array``, on purpose.

    numpy's own error passes on, so that a value that is no number is reported as not
    broadcastable (a ValueError) or raises numpy's TypeError, as it always has here.
    """
    return np.asarray(value, dtype=np.float64)


def initial_state(
    params: Model,
    *,
    v: npt.ArrayLike | None = None,
    u: npt.ArrayLike | None = None,
    batch_size: int | None = None,
) -> IzhikevichState:
    """Initial state: no spikes, silent synapses.

    Args:
        params: Population or network.
        v: Membrane potential (broadcast to the state shape); default: each neuron's rest
            state without input (:func:`resting_potential`).
        u: Recovery variable (broadcast); default ``b * v``.
        batch_size: If given, ``batch_size`` independent copies (leading axis).

    Returns:
        The state.

    Raises:
        ValueError: On non-finite or mismatched ``v``/``u`` or a bad ``batch_size``.
    """
    network = _as_network(params)
    neurons = network.neurons
    n = neurons.n_neurons
    batch_size = optional_count("batch_size", batch_size)
    shape = (n,) if batch_size is None else (batch_size, n)
    arrays = {
        name: np.array(broadcast_finite(name, value, shape, _as_float64))
        for name, value in (("v", v), ("u", u))
        if value is not None
    }
    v_array = arrays.get("v", np.broadcast_to(resting_potential(neurons), shape).copy())
    u_array = arrays.get("u", neurons.b * v_array)
    n_channels = network.n_channels
    synapses = SynapseState(
        np.zeros((*shape, n_channels)), np.zeros((*shape, n_channels)), np.full(shape, np.inf)
    )
    return IzhikevichState(
        np.ascontiguousarray(v_array),
        np.ascontiguousarray(u_array),
        np.zeros(shape, dtype=np.bool_),
        synapses,
    )


# --------------------------------------------------------------------------------------------
# Kernels
#
# The kernels take the state and the network as int64 pointer tables (see
# locomotor.neural.kernel_memory: one table argument instead of a dozen arrays saves ~1 us of
# dispatch per call). A step of one copy is a few flat passes, each a loop without
# data-dependent branches, so that it vectorises:
#
# 1. gather: the external current plus the first channel's current into scratch, checking in
#    the same pass that the current, v and u are finite; nothing is written to the state
#    before every copy has passed the check, so a ValueError leaves the state unchanged (a
#    batch is checked in a pass of its own first);
# 2. the other channels' currents are added (channel order) and every channel decays;
# 3. the neurons advance (parameters read per neuron, or per run of identical neurons);
# 4. the spikes are delivered: only the rows of the neurons that spiked are touched.
# --------------------------------------------------------------------------------------------

# Entries of a state table (IzhikevichState._table): sizes, then data addresses. The scratch
# holds the summed input of the copy being stepped (n), then q and h of each channel; found
# lists the neurons that spiked in the copy being stepped.
(
    _S_COPIES,
    _S_N,
    _S_CHANNELS,
    _S_V,
    _S_U,
    _S_SPIKED,
    _S_S0,
    _S_S1,
    _S_SINCE,
    _S_SCRATCH,
    _S_FOUND,
) = range(11)
_STATE_ENTRIES = 11
# Entries of a network table (IzhikevichNetwork._table), then the synapse layout table. With
# runs (> 0), neurons ``bounds[r]:bounds[r + 1]`` share the parameters ``runs[r]`` and the
# neuron loop reads them once per run instead of eight arrays per neuron.
(
    _N_NEURONS,
    _N_CHANNELS,
    _N_COLUMNS_ADDRESS,
    _N_RUNS,
    _N_RUNS_ADDRESS,
    _N_BOUNDS_ADDRESS,
) = range(6)
_N_LAYOUT = 6
_NETWORK_ENTRIES = _N_LAYOUT + LAYOUT_ENTRIES
# A stepper's table: its state's table, its network's table, then these.
# The factors are [dt, q (C), h (C), slot q (n C), slot h (n C)]; with a flat kind (>= 0: all
# channels of that kind, more than one of them) the decay runs as one loop over all slots.
_T_FACTORS = _STATE_ENTRIES + _NETWORK_ENTRIES
_T_METHOD = _T_FACTORS + 1
_T_FLAT_KIND = _T_METHOD + 1
# Address and length M of the alpha replacement-factor table [since (M), g (M C), xg (M C)].
_T_REPLACE = _T_FLAT_KIND + 1
_T_REPLACE_STEPS = _T_REPLACE + 1
_STEPPER_ENTRIES = _T_REPLACE_STEPS + 1
# Steps since a spike the stepper tabulates (alpha synapses only; 512 C doubles twice).
_REPLACE_STEPS = 512
# Runs are used when there are at most n / _RUN_LENGTH of them (the neurons of a population
# built from a few presets, or concatenated from homogeneous ones, come in long runs).
_RUN_LENGTH = 16


# ``x - x`` is 0 for a finite ``x`` and NaN for an infinite or NaN one: the finite checks
# OR these tests over a whole pass, without an early exit, so that the pass vectorises.


@numba.njit(cache=True, inline="always")
def _all_finite(row, v, u):  # pragma: no cover - compiled
    """Whether ``row``, ``v`` and ``u`` are all finite."""
    bad = False
    for i in range(v.shape[0]):
        x = row[i]
        y = v[i]
        z = u[i]
        bad |= ((x - x) != 0.0) | ((y - y) != 0.0) | ((z - z) != 0.0)
    return not bad


@numba.njit(cache=True, inline="always")
def _gather(row, v, u, total, s0, s1, kinds):  # pragma: no cover - compiled
    """``total`` = current + first channel's current; whether ``row``, ``v``, ``u`` are finite.

    Reads the state only (``s0``, ``s1`` are (n, n_channels)); the other channels are added
    by :func:`~locomotor.neural.synapse_kernels.add_and_decay`, after the check.
    """
    n = v.shape[0]
    n_channels = s0.shape[1]
    bad = False
    if n_channels == 0:
        for i in range(n):
            x = row[i]
            y = v[i]
            z = u[i]
            bad |= ((x - x) != 0.0) | ((y - y) != 0.0) | ((z - z) != 0.0)
            total[i] = x
    elif kinds[0] == KIND_ALPHA:
        for i in range(n):
            x = row[i]
            y = v[i]
            z = u[i]
            bad |= ((x - x) != 0.0) | ((y - y) != 0.0) | ((z - z) != 0.0)
            total[i] = x + ALPHA_SCALE * s1[i, 0]
    else:
        for i in range(n):
            x = row[i]
            y = v[i]
            z = u[i]
            bad |= ((x - x) != 0.0) | ((y - y) != 0.0) | ((z - z) != 0.0)
            total[i] = x + s0[i, 0]
    return not bad


@numba.njit(cache=True, inline="always")
def _dv_dt(v, u, total, k2, k1, k0):  # pragma: no cover - compiled
    """``dv/dt`` with Brian2's operation order (see the module docstring: bit-identical)."""
    return (k0 + ((total + k2 * (v * v)) + k1 * v)) - u


# The neuron updates compute every candidate value and select (no data-dependent branch), so
# the loops over neurons vectorise; the selects reproduce the sequential rules of the module
# docstring exactly, including the skipped second half-step of a neuron already at v_peak.


@numba.njit(cache=True, inline="always")
def _clip_v(v):  # pragma: no cover - compiled
    """``v`` within the guards ``[V_FLOOR_MV, V_CEILING_MV]`` (an overshoot of the 2003 scheme)."""
    return V_CEILING_MV if v > V_CEILING_MV else (V_FLOOR_MV if v < V_FLOOR_MV else v)


@numba.njit(cache=True, inline="always")
def _update(
    vi, ui, drive, a, b, c, d, k2, k1, k0, peak, dt, scheme
):  # pragma: no cover - compiled
    """One neuron's step: ``(v, u, fired)`` after the reset and the guards.

    ``scheme`` (a kernel code) must be a compile-time constant where this is inlined into a
    loop (a run-time value here would keep the loop from vectorising).
    """
    # The state entering the step, read clipped to the guards.
    vi = peak if vi > peak else (V_FLOOR_MV if vi < V_FLOOR_MV else vi)
    ui = U_LIMIT if ui > U_LIMIT else (-U_LIMIT if ui < -U_LIMIT else ui)
    if scheme == _IZHIKEVICH_2003:
        # The published loop: v = v + 0.5 f; v = v + 0.5 f; u = u + a (b v - u), nothing
        # clipped (the guards only stop an overflow), the spike seen on the overshooting v.
        half_dt = 0.5 * dt
        v_half = _clip_v((half_dt * _dv_dt(vi, ui, drive, k2, k1, k0)) + vi)
        v_new = _clip_v((half_dt * _dv_dt(v_half, ui, drive, k2, k1, k0)) + v_half)
        u_new = (dt * (a * ((b * v_new) - ui))) + ui
        fired = not v_new < peak
    elif scheme == _HALF_STEP_V_CLIPPED:
        half_dt = 0.5 * dt
        v_half = (half_dt * _dv_dt(vi, ui, drive, k2, k1, k0)) + vi
        first = not v_half < peak  # also catches +inf and NaN
        v_half = V_FLOOR_MV if v_half < V_FLOOR_MV else v_half
        # Used only when the first half-step stayed below v_peak.
        v_full = (half_dt * _dv_dt(v_half, ui, drive, k2, k1, k0)) + v_half
        fired = first | (not v_full < peak)
        v_new = peak if fired else (V_FLOOR_MV if v_full < V_FLOOR_MV else v_full)
        u_new = (dt * (a * ((b * v_new) - ui))) + ui
    else:
        v_new = (dt * _dv_dt(vi, ui, drive, k2, k1, k0)) + vi
        u_new = (dt * (a * ((b * vi) - ui))) + ui
        fired = not v_new < peak  # also catches +inf and NaN
    # Reset, floor of v, limit of u (a NaN u goes to -U_LIMIT).
    v_new = c if fired else (V_FLOOR_MV if v_new < V_FLOOR_MV else v_new)
    u_new = (u_new + d) if fired else u_new
    u_new = U_LIMIT if u_new > U_LIMIT else (u_new if u_new >= -U_LIMIT else -U_LIMIT)
    return v_new, u_new, fired


@numba.njit(cache=True, inline="always")
def _neuron_range(
    total, v, u, spiked, since, start, stop, p, dt, scheme
):  # pragma: no cover - compiled
    """Advance neurons ``start:stop`` sharing the scalar parameters ``p``; returns the spikes."""
    # Loops over views from 0: numba wraps negative indices, and only an index it can prove
    # non-negative (a range from 0) lets the loop vectorise.
    total = total[start:stop]
    v = v[start:stop]
    u = u[start:stop]
    spiked = spiked[start:stop]
    since = since[start:stop]
    a, b, c, d, k2, k1, k0, peak = p
    n_fired = 0
    for i in range(v.shape[0]):
        since[i] += dt
        v[i], u[i], fired = _update(
            v[i], u[i], total[i], a, b, c, d, k2, k1, k0, peak, dt, scheme
        )
        spiked[i] = fired
        n_fired += fired
    return n_fired


@numba.njit(cache=True, inline="always")
def _neuron_columns(total, v, u, spiked, since, p, dt, scheme):  # pragma: no cover - compiled
    """Advance every neuron of one copy, parameters ``p`` per neuron; returns the spikes."""
    a, b, c, d, k2, k1, k0, peak = p
    n_fired = 0
    for i in range(v.shape[0]):
        since[i] += dt
        v[i], u[i], fired = _update(
            v[i],
            u[i],
            total[i],
            a[i],
            b[i],
            c[i],
            d[i],
            k2[i],
            k1[i],
            k0[i],
            peak[i],
            dt,
            scheme,
        )
        spiked[i] = fired
        n_fired += fired
    return n_fired


@numba.njit(cache=True, inline="always")
def _neurons_by_method(
    total, v, u, spiked, since, columns, runs, bounds, dt, scheme
):  # pragma: no cover - compiled
    """:func:`_neurons` for a ``scheme`` that is a compile-time constant (see there)."""
    if bounds.shape[0] == 0:
        return _neuron_columns(total, v, u, spiked, since, columns, dt, scheme)
    n_fired = 0
    for r in range(bounds.shape[0] - 1):
        k = 8 * r
        p = (
            runs[k],
            runs[k + 1],
            runs[k + 2],
            runs[k + 3],
            runs[k + 4],
            runs[k + 5],
            runs[k + 6],
            runs[k + 7],
        )
        start = bounds[r]
        stop = bounds[r + 1]
        n_fired += _neuron_range(total, v, u, spiked, since, start, stop, p, dt, scheme)
    return n_fired


@numba.njit(cache=True, inline="always")
def _neurons(
    total, v, u, spiked, since, columns, runs, bounds, dt, scheme
):  # pragma: no cover - compiled
    """Advance every neuron of one copy (per run of identical neurons if any); the spikes."""
    # The neuron loops inline _update, whose method branch must be a compile-time constant
    # for them to vectorise: each call below inlines the loops with a literal, so the
    # run-time code is tested once per copy, outside them.
    if scheme == _HALF_STEP_V_CLIPPED:
        return _neurons_by_method(
            total, v, u, spiked, since, columns, runs, bounds, dt, _HALF_STEP_V_CLIPPED
        )
    if scheme == _IZHIKEVICH_2003:
        return _neurons_by_method(
            total, v, u, spiked, since, columns, runs, bounds, dt, _IZHIKEVICH_2003
        )
    return _neurons_by_method(total, v, u, spiked, since, columns, runs, bounds, dt, _EULER)


@numba.njit(cache=True, inline="always")
def _advance(
    current,
    state_table,
    network_table,
    base,
    q,
    h,
    dt,
    method,
    flat_kind,
    slot_q,
    slot_h,
    replace,
):  # pragma: no cover - compiled
    """One step of every copy; ``current`` is (1|B, n), shared or per copy.

    The network's entries start at ``network_table[base]`` (a stepper keeps both in one table).
    ``flat_kind``, ``slot_q``, ``slot_h``: see ``_T_FACTORS`` (-1 and empty arrays for none);
    ``replace``: alpha replacement-factor table for ``dt``, see
    :func:`~locomotor.neural.synapse_kernels.replacement_table` (empty arrays for none).
    Returns -1, or the status of the first bad value (then the state is unchanged).
    """
    n_copies = state_table[_S_COPIES]
    n = state_table[_S_N]
    n_channels = state_table[_S_CHANNELS]
    v_all = numba.carray(as_pointer(state_table[_S_V]), (n_copies, n), dtype=np.float64)
    u_all = numba.carray(as_pointer(state_table[_S_U]), (n_copies, n), dtype=np.float64)
    if n_copies > 1:
        for b in range(n_copies):
            row = current[0] if current.shape[0] == 1 else current[b]
            if not _all_finite(row, v_all[b], u_all[b]):
                return first_non_finite(v_all, u_all, current)
    address = network_table[base + _N_COLUMNS_ADDRESS]
    columns = (
        f64_at(address, n),
        f64_at(address + 8 * n, n),
        f64_at(address + 16 * n, n),
        f64_at(address + 24 * n, n),
        f64_at(address + 32 * n, n),
        f64_at(address + 40 * n, n),
        f64_at(address + 48 * n, n),
        f64_at(address + 56 * n, n),
    )
    n_runs = network_table[base + _N_RUNS]
    runs = f64_at(network_table[base + _N_RUNS_ADDRESS], 8 * n_runs)
    bounds = i64_at(network_table[base + _N_BOUNDS_ADDRESS], n_runs + 1 if n_runs > 0 else 0)
    kinds, layout, prefetch = layout_views(network_table, base + _N_LAYOUT, n, n_channels)
    total = f64_at(state_table[_S_SCRATCH], n)
    found = i64_at(state_table[_S_FOUND], n)
    size = n * n_channels
    for b in range(n_copies):
        row = current[0] if current.shape[0] == 1 else current[b]
        v = v_all[b]
        u = u_all[b]
        s0 = f64_at(state_table[_S_S0] + 8 * b * size, size)
        s1 = f64_at(state_table[_S_S1] + 8 * b * size, size)
        s0_2d = f64_2d_at(state_table[_S_S0] + 8 * b * size, n, n_channels)
        s1_2d = f64_2d_at(state_table[_S_S1] + 8 * b * size, n, n_channels)
        if not _gather(row, v, u, total, s0_2d, s1_2d, kinds):
            return first_non_finite(v_all, u_all, current)  # only a single copy gets here
        if flat_kind >= 0:
            add_rest(total, s0_2d, s1_2d, flat_kind)
            decay_flat(s0, s1, flat_kind, slot_q, slot_h)
        else:
            add_and_decay(total, s0_2d, s1_2d, kinds, q, h)
        spiked_address = state_table[_S_SPIKED] + b * n
        spiked = bool_at(spiked_address, n)
        since = f64_at(state_table[_S_SINCE] + 8 * b * n, n)
        n_fired = _neurons(total, v, u, spiked, since, columns, runs, bounds, dt, method)
        if n_fired > 0:
            deliver_spikes(
                spiked, spiked_address, n_fired, since, s0, s1, layout, found, prefetch, replace
            )
    return -1


@numba.njit(cache=True, inline="always")
def _factors(state_table, network_table, dt):  # pragma: no cover - compiled
    """Channel factors ``q`` and ``h`` for ``dt``, written to the state's scratch."""
    n = state_table[_S_N]
    n_channels = state_table[_S_CHANNELS]
    q = f64_at(state_table[_S_SCRATCH] + 8 * n, n_channels)
    h = f64_at(state_table[_S_SCRATCH] + 8 * (n + n_channels), n_channels)
    channel_factors(f64_at(network_table[_N_LAYOUT + 1], n_channels), dt, q, h)
    return q, h


@numba.njit(cache=True, inline="always")
def _advance_unbound(
    current, state_table, network_table, q, h, dt, method
):  # pragma: no cover - compiled
    """:func:`_advance` outside a stepper: its own network table, no flat decay, no alpha table."""
    none = q[:0]
    return _advance(
        current,
        state_table,
        network_table,
        0,
        q,
        h,
        dt,
        method,
        -1,
        none,
        none,
        (none, none, none, 0.0),
    )


@numba.njit(cache=True)
def _step_kernel(current, state_table, network_table, dt, method):  # pragma: no cover - compiled
    """One step of every copy; current (1|B, n). Returns -1 or a bad-value status."""
    q, h = _factors(state_table, network_table, dt)
    return _advance_unbound(current, state_table, network_table, q, h, dt, method)


@numba.njit(cache=True)
def _stepper_kernel(current, table_address):  # pragma: no cover - compiled
    """A stepper's step: current (n,), shared by all copies; ``dt``, q and h precomputed.

    The stepper's table is passed by address (an int argument is cheaper to pass than an
    array). Returns -1, a bad-value status, or -2 for a current that is not a contiguous
    vector of length n.
    """
    table = i64_at(table_address, _STEPPER_ENTRIES)
    n = table[_S_N]
    if current.shape[0] != n or current.strides[0] != 8:
        return -2
    n_channels = table[_S_CHANNELS]
    flat_kind = table[_T_FLAT_KIND]
    slots = n * n_channels if flat_kind >= 0 else 0
    factors = f64_at(table[_T_FACTORS], 1 + 2 * (n_channels + slots))
    dt = factors[0]
    q = factors[1 : 1 + n_channels]
    h = factors[1 + n_channels : 1 + 2 * n_channels]
    slot_q = factors[1 + 2 * n_channels : 1 + 2 * n_channels + slots]
    slot_h = factors[1 + 2 * n_channels + slots :]
    steps = table[_T_REPLACE_STEPS]
    replace = (
        f64_at(table[_T_REPLACE], steps),
        f64_at(table[_T_REPLACE] + 8 * steps, steps * n_channels),
        f64_at(table[_T_REPLACE] + 8 * steps * (1 + n_channels), steps * n_channels),
        1.0 / dt,
    )
    # The current as (1, n) without reshape (numba's reshape calls a helper).
    row = numba.carray(as_pointer(current.ctypes.data), (1, n), dtype=np.float64)
    return _advance(
        row,
        table,
        table,
        _STATE_ENTRIES,
        q,
        h,
        dt,
        table[_T_METHOD],
        flat_kind,
        slot_q,
        slot_h,
        replace,
    )


@numba.njit(cache=True)
def _simulate_kernel(
    currents, state_table, network_table, dt, method, spikes_out, v_out, u_out
):  # pragma: no cover - compiled
    """Run ``currents.shape[0]`` steps; currents (T, 1|B, n), outputs (T, B, n) or (0, ...).

    Returns:
        ``(status, step)``: status -1 on success, else the bad-value status found at ``step``.
    """
    n_copies = state_table[_S_COPIES]
    n = state_table[_S_N]
    v = numba.carray(as_pointer(state_table[_S_V]), (n_copies, n), dtype=np.float64)
    u = numba.carray(as_pointer(state_table[_S_U]), (n_copies, n), dtype=np.float64)
    spiked = numba.carray(as_pointer(state_table[_S_SPIKED]), (n_copies, n), dtype=np.bool_)
    q, h = _factors(state_table, network_table, dt)
    record = v_out.shape[0] > 0
    for s in range(currents.shape[0]):
        status = _advance_unbound(currents[s], state_table, network_table, q, h, dt, method)
        if status >= 0:
            return status, s
        spikes_out[s] = spiked
        if record:
            v_out[s] = v
            u_out[s] = u
    return -1, 0


# --------------------------------------------------------------------------------------------
# Stepping
# --------------------------------------------------------------------------------------------


def _raise_bad(status: int, batch_shape: tuple[int, ...], n: int, step: int | None = None) -> None:
    raise_non_finite(status, ("current", "state.v", "state.u"), batch_shape, n, step)


def _check_state(network: IzhikevichNetwork, state: IzhikevichState) -> None:
    if not isinstance(state, IzhikevichState):
        raise ValueError(f"state: expected an IzhikevichState, got {type(state).__name__}")
    if state.v.shape[-1] != network.neurons.n_neurons or (
        state.synapses.s0.shape[-1] != network.n_channels
    ):
        raise ValueError(
            f"state: expected {network.neurons.n_neurons} neurons and {network.n_channels} "
            f"synaptic channels, got {state.v.shape[-1]} and {state.synapses.s0.shape[-1]}"
        )


def step_inplace(
    params: Model,
    state: IzhikevichState,
    current: npt.ArrayLike,
    dt: float,
    method: IzhikevichMethod | str = IzhikevichMethod.EULER,
) -> None:
    """Advance ``state`` by one step of ``dt`` ms in place (the closed-loop hot path).

    After the call ``state.v``, ``state.u`` and ``state.spiked`` hold the values at the end of
    the step (spiking neurons already reset). On a ValueError the state is unchanged.

    Args:
        params: Population or network.
        state: State to advance.
        current: External input of this step, a scalar, (n,) (shared by all copies) or (B, n).
        dt: Step in ms.
        method: Integration strategy.

    Raises:
        ValueError: On a bad ``dt``, ``method`` or shape, or a non-finite current or state.
    """
    # The hot path: a handful of cheap checks, then one compiled call.
    network = params if type(params) is IzhikevichNetwork else _as_network(params)
    code = _METHOD_CODE.get(method, -1) if isinstance(method, str) else -1
    if code < 0:
        code = one_of("method", _METHOD_CODE, method)
    if not (type(dt) is float and 0.0 < dt < math.inf):
        dt = positive_float("dt", dt, unit="ms")
    if type(state) is not IzhikevichState or state._signature != network._signature:
        _check_state(network, state)
    if type(current) is np.ndarray and current.dtype == _FLOAT64 and current.shape == state._row:
        current_2d = current.reshape(state._single_row)
    else:
        current_2d = _current_2d(current, state.batch_shape, state.n_neurons)
    status = _step_kernel(current_2d, state._table, network._table, dt, code)
    if status >= 0:
        _raise_bad(status, state.batch_shape, state.n_neurons)


@numba.njit(cache=True)
def _factors_kernel(tau, dt, n, factors):  # pragma: no cover - compiled
    """A stepper's factors (see ``_T_FACTORS``), with the very code the step kernels use."""
    n_channels = tau.shape[0]
    factors[0] = dt
    q = factors[1 : 1 + n_channels]
    h = factors[1 + n_channels : 1 + 2 * n_channels]
    channel_factors(tau, dt, q, h)
    slots = n * n_channels
    slot_q = factors[1 + 2 * n_channels : 1 + 2 * n_channels + slots]
    slot_h = factors[1 + 2 * n_channels + slots :]
    for i in range(n):
        for c in range(n_channels):
            slot_q[i * n_channels + c] = q[c]
            slot_h[i * n_channels + c] = h[c]


_STEPPER_SIGNATURE = (numba.types.Array(numba.types.float64, 1, "C"), numba.types.int64)


def _stepper_entry() -> object:
    """The compiled ``_stepper_kernel`` for (float64 vector, int), called directly.

    Calling the compiled entry point skips the dispatcher's typing of the arguments, about a
    third of the call's cost for a small network. It converts the arguments blindly, so the
    stepper calls it only with arrays it has checked to have exactly that type; should numba
    ever stop returning it from ``compile``, the (type-checking) dispatcher is used instead.
    """
    try:
        entry = _stepper_kernel.compile(_STEPPER_SIGNATURE)
    except Exception:  # pragma: no cover - depends on numba internals
        return _stepper_kernel
    return entry if callable(entry) else _stepper_kernel


class IzhikevichStepper:
    """The closed-loop fast path: one network, one state, one ``dt`` and method, bound once.

    ``step(current)`` advances ``state`` in place exactly like :func:`step_inplace` (same
    results bit for bit, same errors, the state unchanged on an error) and returns
    ``state.v``, the array the state itself holds, not a copy: read it (or ``state.spiked``,
    ``state.u``) before the next call. Everything that cannot change between calls (the
    network, the state's shapes, ``dt``, the method and the synaptic decay factors) is
    checked and computed once here; a call only checks that the current is a float64 vector
    of the right length, and that it and the state are finite (one vectorised pass). Any
    other input (a scalar, a list, another dtype, a (B, n) batch current) is handed to
    :func:`step_inplace`, which converts or rejects it.

    Example::

        stepper = IzhikevichStepper(network, initial_state(network), 0.5)
        for t in range(n_steps):
            v = stepper.step(inputs[t])  # (n,) float64 in, state.v out

    Copies are bound anew through the constructor: ``copy.copy`` gives a second stepper of
    the same state, ``copy.deepcopy`` and pickling one of a copy of it.

    Attributes:
        network: The network (a population is wrapped into one without synapses).
        state: The state it advances; modify its arrays only with finite values.
        dt: Step, ms.
        method: Integration strategy.
        step: ``step(current) -> state.v``, see above.
    """

    __slots__ = ("_factors", "_table", "dt", "method", "network", "state", "step")

    def __init__(
        self,
        params: Model,
        state: IzhikevichState,
        dt: float,
        method: IzhikevichMethod | str = IzhikevichMethod.EULER,
    ) -> None:
        """Bind a stepper.

        Args:
            params: Population or network.
            state: State to advance in place.
            dt: Step in ms.
            method: Integration strategy.

        Raises:
            ValueError: On a bad ``dt``, ``method`` or a state that does not fit ``params``.
        """
        network = _as_network(params)
        code = one_of("method", _METHOD_CODE, method)
        dt = positive_float("dt", dt, unit="ms")
        _check_state(network, state)
        n, n_channels = network._signature
        kinds = network._layout[0]
        flat = n_channels > 1 and bool((kinds == kinds[0]).all())
        factors = np.empty(1 + 2 * n_channels * (1 + (n if flat else 0)))
        _factors_kernel(network._layout[1], dt, n if flat else 0, factors)
        alpha = np.flatnonzero(kinds == KIND_ALPHA)
        steps = _REPLACE_STEPS if alpha.size else 0
        replace = np.concatenate(replacement_table(network._layout[1], dt, steps, alpha))
        table = [*state._table, *network._table, address_of(factors), code]
        table += [int(kinds[0]) if flat else -1, address_of(replace), steps]
        self.network = network
        self.state = state
        self.dt = dt
        self.method = _METHOD_OF_CODE[code]
        self._factors = (factors, replace)  # the table points into them: keep them alive
        self._table = np.array(table, dtype=np.int64)
        self.step = _bind_step(_stepper_entry(), address_of(self._table), state.v, self._fallback)

    def _fallback(self, current: npt.ArrayLike) -> None:
        step_inplace(self.network, self.state, current, self.dt, self.method)

    @property
    def spiked(self) -> np.ndarray:
        """``state.spiked``: which neurons spiked in the last step (a view, updated in place)."""
        return self.state.spiked

    def __reduce__(self) -> tuple:
        # Rebuilt through __init__: the table points into this stepper's own arrays.
        return (type(self), (self.network, self.state, self.dt, self.method))


def _bind_step(kernel: object, table_address: int, output: np.ndarray, fallback: object) -> object:
    """The stepper's ``step`` as a closure: no attribute look-ups on the hot path."""
    ndarray = np.ndarray
    float64 = _FLOAT64

    def step(current: npt.ArrayLike) -> np.ndarray:
        """Advance the state by one step under ``current``; return ``state.v``."""
        # Exactly a float64 vector: the entry point's argument type (it does not check it).
        # The kernel checks the length, the stride and finiteness; anything else takes the
        # validating path, which also raises the ValueError of a bad value.
        if (
            type(current) is ndarray
            and current.dtype is float64
            and current.ndim == 1
            and kernel(current, table_address) == -1
        ):
            return output
        fallback(current)
        return output

    return step


def step(
    params: Model,
    state: IzhikevichState,
    current: npt.ArrayLike,
    dt: float,
    method: IzhikevichMethod | str = IzhikevichMethod.EULER,
) -> IzhikevichState:
    """Return the state one step of ``dt`` ms later (pure; ``state`` is not modified).

    Args:
        params: Population or network.
        state: Current state.
        current: External input of this step, a scalar, (n,) or (B, n).
        dt: Step in ms.
        method: Integration strategy.

    Returns:
        New state.

    Raises:
        ValueError: On a bad ``dt``, ``method`` or shape, or a non-finite current or state.
    """
    new_state = state.copy()
    step_inplace(params, new_state, current, dt, method)
    return new_state


@dataclass(frozen=True, eq=False)
class Recording:
    """What :func:`simulate` recorded, one row per step.

    Attributes:
        dt: Step in ms.
        spikes: (T, n) or (T, B, n) bool; ``spikes[k]`` are the spikes of step ``k``, whose
            spike time is ``k * dt`` (Brian2's convention).
        v: (T, ...) potential after each step (after the reset), or None.
        u: (T, ...) recovery variable after each step, or None.
    """

    dt: float
    spikes: np.ndarray
    v: np.ndarray | None = None
    u: np.ndarray | None = None

    def spike_times(self) -> list:
        """Spike times in ms, one array per neuron (a list of such lists for a batch)."""
        spikes = self.spikes.reshape(self.spikes.shape[0], -1, self.spikes.shape[-1])
        steps, copies, neurons = np.nonzero(spikes)
        per_copy = []
        for copy in range(spikes.shape[1]):
            mine = copies == copy
            per_copy.append(
                [steps[mine & (neurons == i)] * self.dt for i in range(spikes.shape[2])]
            )
        return per_copy if self.spikes.ndim == 3 else per_copy[0]


def simulate(
    params: Model,
    state: IzhikevichState,
    current: npt.ArrayLike,
    dt: float,
    method: IzhikevichMethod | str = IzhikevichMethod.EULER,
    *,
    record_state: bool = False,
) -> tuple[IzhikevichState, Recording]:
    """Run one step per row of ``current`` in a single compiled loop (pure).

    Args:
        params: Population or network.
        state: Initial state (not modified).
        current: (T, n) or (T, 1) currents shared by all copies, or (T, B, n) per copy.
        dt: Step in ms.
        method: Integration strategy.
        record_state: Also record ``v`` and ``u`` after every step.

    Returns:
        The final state and the recording.

    Raises:
        ValueError: On a bad ``dt``, ``method`` or shape, or a non-finite current or state.
    """
    network = _as_network(params)
    code = one_of("method", _METHOD_CODE, method)
    dt = positive_float("dt", dt, unit="ms")
    _check_state(network, state)
    n = state.n_neurons
    batch_shape = state.batch_shape
    currents = currents_3d(current, batch_shape, n)
    n_steps = currents.shape[0]
    final = state.copy()
    n_copies = final._views[0].shape[0]
    spikes = np.zeros((n_steps, n_copies, n), dtype=np.bool_)
    recorded = (n_steps, n_copies, n) if record_state else (0, n_copies, n)
    v_out = np.empty(recorded)
    u_out = np.empty(recorded)
    status, bad_step = _simulate_kernel(
        currents, final._table, network._table, dt, code, spikes, v_out, u_out
    )
    if status >= 0:
        _raise_bad(status, batch_shape, n, bad_step)
    out_shape = (n_steps, *batch_shape, n)
    return final, Recording(
        dt,
        spikes.reshape(out_shape),
        v_out.reshape(out_shape) if record_state else None,
        u_out.reshape(out_shape) if record_state else None,
    )


def total_synaptic_current(params: Model, state: IzhikevichState) -> np.ndarray:
    """Synaptic input current of every neuron at the state's time (sum of its channels).

    Args:
        params: Population or network.
        state: State.

    Returns:
        (n,) or (B, n) float64.
    """
    network = _as_network(params)
    _check_state(network, state)
    kinds = network._layout[0]
    s0, s1, _ = state.synapses.per_copy
    out = np.zeros(s0.shape[:2])
    for c in range(kinds.shape[0]):
        if kinds[c] == KIND_ALPHA:
            out += math.e * s1[:, :, c]
        else:
            out += s0[:, :, c]
    return out.reshape(state.v.shape)
