"""Event-driven current synapses on a sparse :class:`~locomotor.neural.projections.Projection`.

Two synapse models, time in ms:

* **exponential** current synapse: ``dI/dt = -I / tau``, and ``I += W`` at every presynaptic
  spike (responses of successive spikes add);
* **alpha** current synapse of Arena et al. (2017, eq. 3): the synapse carries
  ``eps(t) = W (t / tau) exp(1 - t / tau)`` for ``t > 0``, where ``t`` is the time since the
  *last* spike of its presynaptic neuron (a new spike replaces the previous response, it does
  not add to it). The response rises from 0, peaks at exactly ``W`` when ``t = tau`` and decays.
  The OCR of the paper drops part of the formula; the variant ``W (t / tau) exp(-t / tau)``
  differs only by the constant factor ``e`` (its peak is ``W / e``). Here the peak is ``W``.

Every synapse has its own ``tau`` (``Projection.tau_ms``, e.g. drawn from {5, 10, 30, 50} ms).
Synapses of one projection that share a ``tau`` value form a *channel*, and the state holds one
linear filter per (postsynaptic neuron, channel), so the per-step cost is
``O(n_post * n_channels)`` for the decay plus ``O(synapses of the neurons that spiked)`` for the
propagation: only the CSR rows of spiking presynaptic neurons are touched. A projection may
have at most :data:`MAX_CHANNELS` distinct ``tau`` values.

State per channel (``s0``, ``s1`` of shape ``(..., n_post, n_channels)``):

* exponential: ``s0`` is the current ``I``; ``s1`` is unused (zero);
* alpha: ``s0 = sum W exp(-t/tau)`` and ``s1 = sum W (t/tau) exp(-t/tau)`` over the
  presynaptic neurons' last spikes, so the current is ``e * s1``. Both are advanced exactly:
  ``s1 <- (s1 + (dt/tau) s0) q``, ``s0 <- s0 q`` with ``q = exp(-dt/tau)``. When a presynaptic
  neuron spikes again, the contribution of its previous spike (``t = since_ms`` ago) is
  subtracted before ``W`` is added to ``s0``, which implements the last-spike rule exactly
  (up to rounding) while touching only that neuron's row.

``since_ms`` (``(..., n_pre)``) is the time since each presynaptic neuron's last spike arrived
(``inf`` before the first one).

Decay of exponential synapses (named :class:`DecayMethod`, defined here because
:class:`~locomotor.neural.integrators.Integrator` has no exact strategy):

* ``EULER``: forward Euler, ``I <- (dt/tau) * (-I) + I`` (first order; the same floating-point
  expression as Brian2's ``method="euler"`` with a shared ``tau``);
* ``EXACT``: ``I <- I exp(-dt/tau)`` (exact for any ``dt``). Alpha synapses are always exact.

One step of ``dt`` (:func:`synapse_step`): first every channel decays from ``t`` to
``t + dt`` and ``since_ms += dt``; then the spikes given for this step are delivered, so they
arrive at ``t + dt``: right after the step an exponential synapse holds ``W`` and an alpha
synapse 0, and ``m`` steps later ``W exp(-m dt/tau)`` and ``W (m dt/tau) exp(1 - m dt/tau)``.
This is the order of Brian2's default schedule (state update in ``groups``, ``on_pre`` in
``synapses``), and the one the Izhikevich network step uses.

This module is the model and its API (parameters, state, checks, the steps). The flat layout
the compiled steps work on and their inlined helpers, shared with the Izhikevich network
step, are in :mod:`locomotor.neural.synapse_kernels`; the raw-pointer views under both in
:mod:`locomotor.neural.kernel_memory`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.kernel_memory import address_of, f64_2d_at, f64_at, i64_at
from locomotor.neural.projections import Projection
from locomotor.neural.synapse_kernels import (
    ALPHA_SCALE,
    KIND_ALPHA,
    build_channel_table,
    channel_factors,
    decay_channels,
    deliver_spikes,
    kernel_layout,
    layout_table,
    layout_views,
)
from locomotor.neural.validation import (
    enum_member,
    optional_count,
    positive_float,
    read_only,
    same_shape,
    writable_array,
)

__all__ = [
    "MAX_CHANNELS",
    "DecayMethod",
    "SynapseKind",
    "SynapseParams",
    "SynapseState",
    "merged_layout",
    "synapse_state",
    "synapse_step",
    "synapse_step_inplace",
    "synaptic_current",
]

MAX_CHANNELS = 64
"""Most distinct ``tau`` values one projection may have (each is one filter per neuron)."""



class SynapseKind(StrEnum):
    """Synaptic current model.

    Attributes:
        EXPONENTIAL: ``dI/dt = -I/tau``, ``I += W`` at each presynaptic spike.
        ALPHA: ``W (t/tau) exp(1 - t/tau)``, ``t`` since the last presynaptic spike.
    """

    EXPONENTIAL = "exponential"
    ALPHA = "alpha"


class DecayMethod(StrEnum):
    """Integration of the exponential decay.

    Attributes:
        EULER: Forward Euler, ``I <- (dt/tau)(-I) + I``; first order.
        EXACT: ``I <- I exp(-dt/tau)``.
    """

    EULER = "euler"
    EXACT = "exact"



# --------------------------------------------------------------------------------------------
# Kernels of this module's steps (the helpers they inline: locomotor.neural.synapse_kernels)
# --------------------------------------------------------------------------------------------


@numba.njit(cache=True)
def _synapse_step_kernel(spikes, state_table, params_table, dt):  # pragma: no cover - compiled
    """One step for every copy; ``spikes`` (1|B, n_pre) bool; tables of the state and params."""
    n_copies = state_table[0]
    n_post = state_table[1]
    n_channels = state_table[2]
    n_pre = state_table[3]
    kinds, layout, prefetch = layout_views(params_table, 0, n_pre, n_channels)
    q = f64_at(state_table[7], n_channels)
    h = f64_at(state_table[7] + 8 * n_channels, n_channels)
    found = i64_at(state_table[8], n_pre)
    empty = q[:0]
    none = (empty, empty, empty, 0.0)  # no replacement-factor table
    channel_factors(layout[0], dt, q, h)
    size = n_post * n_channels
    for b in range(n_copies):
        s0 = f64_at(state_table[4] + 8 * b * size, size)
        s1 = f64_at(state_table[5] + 8 * b * size, size)
        since = f64_at(state_table[6] + 8 * b * n_pre, n_pre)
        row = spikes[0] if spikes.shape[0] == 1 else spikes[b]
        decay_channels(
            f64_2d_at(state_table[4] + 8 * b * size, n_post, n_channels),
            f64_2d_at(state_table[5] + 8 * b * size, n_post, n_channels),
            kinds,
            q,
            h,
        )
        n_spikes = 0
        for j in range(n_pre):
            since[j] += dt
            n_spikes += row[j]
        if n_spikes > 0:
            deliver_spikes(
                row, row.ctypes.data, n_spikes, since, s0, s1, layout, found, prefetch, none
            )


@numba.njit(cache=True)
def _current_kernel(state_table, kinds, out):  # pragma: no cover - compiled
    """``out[b, i]`` = summed channel currents of neuron ``i`` in copy ``b``."""
    n_copies, n_post, n_channels = state_table[0], state_table[1], state_table[2]
    size = n_post * n_channels
    for b in range(n_copies):
        s0 = f64_at(state_table[4] + 8 * b * size, size)
        s1 = f64_at(state_table[5] + 8 * b * size, size)
        for i in range(n_post):
            total = 0.0
            for c in range(n_channels):
                if kinds[c] == KIND_ALPHA:
                    total += ALPHA_SCALE * s1[i * n_channels + c]
                else:
                    total += s0[i * n_channels + c]
            out[b, i] = total


# --------------------------------------------------------------------------------------------
# Parameters and state
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SynapseParams:
    """A projection together with the synapse model its spikes drive.

    Attributes:
        projection: Connectivity, weights ``W`` and per-synapse ``tau_ms``.
        kind: Synaptic current model.
        decay: Decay integration of exponential synapses; alpha synapses require ``EXACT``.
    """

    projection: Projection
    kind: SynapseKind = SynapseKind.EXPONENTIAL
    decay: DecayMethod = DecayMethod.EXACT
    _channel_tau: np.ndarray = field(init=False, repr=False)
    _channel: np.ndarray = field(init=False, repr=False)
    _channel_table: np.ndarray = field(init=False, repr=False)
    _layout: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.projection, Projection):
            raise ValueError(f"projection: expected a Projection, got {self.projection!r}")
        kind = enum_member("kind", SynapseKind, self.kind)
        decay = enum_member("decay", DecayMethod, self.decay)
        if kind is SynapseKind.ALPHA and decay is not DecayMethod.EXACT:
            raise ValueError(
                f"decay: expected 'exact' for alpha synapses (they are evaluated exactly), "
                f"got {self.decay!r}"
            )
        tau_values, channel = np.unique(self.projection.tau_ms, return_inverse=True)
        if tau_values.size > MAX_CHANNELS:
            raise ValueError(
                f"projection: expected at most {MAX_CHANNELS} distinct tau_ms values (one "
                f"filter per neuron each), got {tau_values.size}; round the time constants"
            )
        table = build_channel_table(
            tau_values, kind is SynapseKind.ALPHA, decay is DecayMethod.EULER
        )
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "decay", decay)
        object.__setattr__(self, "_channel_tau", read_only(tau_values))
        object.__setattr__(self, "_channel", read_only(channel.astype(np.int64).reshape(-1)))
        object.__setattr__(self, "_channel_table", read_only(table))
        projection = self.projection
        layout = tuple(
            read_only(array)
            for array in kernel_layout(
                projection.indptr, projection.indices, projection.weights, self._channel, table
            )
        )
        object.__setattr__(self, "_layout", layout)
        object.__setattr__(self, "_table", read_only(np.array(layout_table(layout), np.int64)))

    def __reduce__(self) -> tuple:
        # Rebuilt through __init__ (copy, deepcopy, pickle): the pointer table must point
        # into the new object's own arrays.
        return (type(self), (self.projection, self.kind, self.decay))

    @property
    def n_pre(self) -> int:
        """Number of presynaptic neurons."""
        return self.projection.n_pre

    @property
    def n_post(self) -> int:
        """Number of postsynaptic neurons."""
        return self.projection.n_post

    @property
    def n_channels(self) -> int:
        """Number of distinct time constants (filters per postsynaptic neuron)."""
        return int(self._channel_tau.shape[0])

    @property
    def channel_tau_ms(self) -> np.ndarray:
        """(n_channels,) time constant of each channel, ascending, ms."""
        return self._channel_tau

    @property
    def channel(self) -> np.ndarray:
        """(n_synapses,) channel of each synapse, in CSR order."""
        return self._channel


def _merge(synapses: tuple[SynapseParams, ...], n_pre: int) -> tuple[np.ndarray, ...]:
    """Merge projections with the same presynaptic population into one kernel CSR.

    Channels are numbered projection by projection. Within a presynaptic row the synapses keep
    the order of the projections, then their CSR order, so every channel receives its spikes'
    weights in the same order as the projection alone would.

    Returns:
        ``(indptr, indices, weights, channel, channel_table)``.
    """
    pre_parts, post_parts, weight_parts, channel_parts, tables = [], [], [], [], []
    offset = 0
    for params in synapses:
        projection = params.projection
        pre_parts.append(projection.pre)
        post_parts.append(projection.indices)
        weight_parts.append(projection.weights)
        channel_parts.append(params.channel + offset)
        tables.append(params._channel_table)
        offset += params.n_channels
    if not synapses:
        return (
            np.zeros(n_pre + 1, np.int64),
            np.zeros(0, np.int64),
            np.zeros(0),
            np.zeros(0, np.int64),
            build_channel_table(np.zeros(0), alpha=False, euler=False),
        )
    pre = np.concatenate(pre_parts)
    order = np.argsort(pre, kind="stable")
    indptr = np.zeros(n_pre + 1, dtype=np.int64)
    np.cumsum(np.bincount(pre, minlength=n_pre), out=indptr[1:])
    return (
        indptr,
        np.ascontiguousarray(np.concatenate(post_parts)[order]),
        np.ascontiguousarray(np.concatenate(weight_parts)[order]),
        np.ascontiguousarray(np.concatenate(channel_parts)[order]),
        np.ascontiguousarray(np.concatenate(tables, axis=0)),
    )


def merged_layout(synapses: tuple[SynapseParams, ...], n_pre: int) -> tuple[np.ndarray, ...]:
    """The kernels' layout of projections from one presynaptic population, merged.

    What the Izhikevich network step delivers its spikes through: channels are numbered
    projection by projection, and every channel receives its spikes' weights in the same
    order as the projection alone would.

    Args:
        synapses: The projections with their synapse models, all from ``n_pre`` neurons.
        n_pre: Size of the presynaptic population.

    Returns:
        The arrays of :func:`~locomotor.neural.synapse_kernels.kernel_layout`.
    """
    return kernel_layout(*_merge(synapses, n_pre))


@dataclass(frozen=True, eq=False)
class SynapseState:
    """Synaptic filter state of one projection (or of several merged into a network).

    The arrays are updated in place by the in-place steps; the fields themselves cannot be
    rebound. Build one with :func:`synapse_state`.

    Attributes:
        s0: (n_post, n_channels) or (B, n_post, n_channels) float64: the current of an
            exponential channel, ``sum W exp(-t/tau)`` of an alpha channel.
        s1: Same shape: ``sum W (t/tau) exp(-t/tau)`` of an alpha channel (0 otherwise).
        since_ms: (n_pre,) or (B, n_pre) float64 time since each presynaptic neuron's last
            spike arrived, ms (``inf`` before its first spike).
    """

    s0: np.ndarray
    s1: np.ndarray
    since_ms: np.ndarray
    _s0: np.ndarray = field(init=False, repr=False)
    _s1: np.ndarray = field(init=False, repr=False)
    _since: np.ndarray = field(init=False, repr=False)
    _scratch: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s0 = writable_array("s0", self.s0, np.float64, (2, 3))
        s1 = writable_array("s1", self.s1, np.float64, (2, 3))
        since = writable_array("since_ms", self.since_ms, np.float64, (1, 2))
        same_shape("s1", s1, "s0", s0)
        if since.ndim != s0.ndim - 1 or since.shape[:-1] != s0.shape[:-2]:
            raise ValueError(
                f"since_ms: expected batch shape {s0.shape[:-2]} like s0, got {since.shape}"
            )
        n_copies = math.prod(s0.shape[:-2])
        object.__setattr__(self, "_s0", s0.reshape(n_copies, *s0.shape[-2:]))
        object.__setattr__(self, "_s1", s1.reshape(n_copies, *s1.shape[-2:]))
        object.__setattr__(self, "_since", since.reshape(n_copies, since.shape[-1]))
        # Kernel scratch, so that a step allocates nothing: the channel factors (q, h) and the
        # list of this step's spiking presynaptic neurons.
        scratch = np.zeros(2 * s0.shape[-1])
        found = np.zeros(since.shape[-1], dtype=np.int64)
        table = [n_copies, s0.shape[-2], s0.shape[-1], since.shape[-1]]
        table += [address_of(s0), address_of(s1), address_of(since), address_of(scratch)]
        table += [address_of(found)]
        object.__setattr__(self, "_scratch", (scratch, found))
        object.__setattr__(self, "_table", np.array(table, dtype=np.int64))

    def __reduce__(self) -> tuple:
        # Rebuilt through __init__ (copy, deepcopy, pickle): the pointer table must point
        # into the new object's own arrays, never into those of the original.
        return (type(self), (self.s0, self.s1, self.since_ms))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``()`` for a single copy, ``(B,)`` for B independent copies."""
        return self.s0.shape[:-2]

    @property
    def per_copy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s0, s1, since_ms)`` as views with one leading axis of copies (1 for no batch).

        Shapes (n_copies, n_post, n_channels), the same, and (n_copies, n_pre): the arrays
        the kernels step, for an owner that builds its own pointer table over them.
        """
        return self._s0, self._s1, self._since

    def copy(self) -> SynapseState:
        """Deep copy."""
        return SynapseState(self.s0.copy(), self.s1.copy(), self.since_ms.copy())


def synapse_state(params: SynapseParams, batch_size: int | None = None) -> SynapseState:
    """Zero state: no current, no presynaptic spike yet.

    Args:
        params: Synapse parameters.
        batch_size: If given, ``batch_size`` independent copies (leading axis).

    Returns:
        The state.

    Raises:
        ValueError: On a bad ``batch_size``.
    """
    batch_size = optional_count("batch_size", batch_size)
    batch = () if batch_size is None else (batch_size,)
    shape = (*batch, params.n_post, params.n_channels)
    return SynapseState(np.zeros(shape), np.zeros(shape), np.full((*batch, params.n_pre), np.inf))


def synapse_step_inplace(
    params: SynapseParams, state: SynapseState, spikes: npt.ArrayLike, dt: float
) -> None:
    """Advance ``state`` by ``dt`` ms and deliver this step's presynaptic spikes, in place.

    Args:
        params: Synapse parameters.
        state: State of matching shape (updated in place).
        spikes: (n_pre,) bool spikes of this step (broadcast over copies) or (B, n_pre).
        dt: Step in ms.

    Raises:
        ValueError: On a bad ``dt`` or mismatched shapes.
    """
    dt = positive_float("dt", dt, unit="ms")
    if state.s0.shape[-2:] != (params.n_post, params.n_channels) or (
        state.since_ms.shape[-1] != params.n_pre
    ):
        raise ValueError(
            f"state: expected s0 (..., {params.n_post}, {params.n_channels}) and since_ms "
            f"(..., {params.n_pre}), got {state.s0.shape} and {state.since_ms.shape}"
        )
    spike_array = np.asarray(spikes)
    if spike_array.dtype != np.bool_:
        raise ValueError(f"spikes: expected a bool array, got dtype {spike_array.dtype}")
    if spike_array.shape not in ((params.n_pre,), (*state.batch_shape, params.n_pre)):
        raise ValueError(
            f"spikes: expected shape ({params.n_pre},) or {(*state.batch_shape, params.n_pre)}, "
            f"got {spike_array.shape}"
        )
    _synapse_step_kernel(
        np.ascontiguousarray(spike_array.reshape(-1, params.n_pre)), state._table, params._table, dt
    )


def synapse_step(
    params: SynapseParams, state: SynapseState, spikes: npt.ArrayLike, dt: float
) -> SynapseState:
    """Return the state one step of ``dt`` ms later (pure; ``state`` is not modified).

    Args:
        params: Synapse parameters.
        state: Current state.
        spikes: (n_pre,) or (B, n_pre) bool presynaptic spikes of this step.
        dt: Step in ms.

    Returns:
        New state.

    Raises:
        ValueError: On a bad ``dt`` or mismatched shapes.
    """
    new_state = state.copy()
    synapse_step_inplace(params, new_state, spikes, dt)
    return new_state


def synaptic_current(params: SynapseParams, state: SynapseState) -> np.ndarray:
    """Total synaptic current into each postsynaptic neuron (sum over its channels).

    Args:
        params: Synapse parameters.
        state: State.

    Returns:
        (n_post,) or (B, n_post) float64.

    Raises:
        ValueError: On a state of the wrong shape.
    """
    if state.s0.shape[-2:] != (params.n_post, params.n_channels):
        raise ValueError(
            f"state: expected s0 (..., {params.n_post}, {params.n_channels}), got {state.s0.shape}"
        )
    out = np.empty((state._s0.shape[0], params.n_post))
    _current_kernel(state._table, params._layout[0], out)
    return out.reshape(*state.batch_shape, params.n_post)
