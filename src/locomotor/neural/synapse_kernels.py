"""The compiled synaptic filters: the flat layout they work on, and their kernels.

The models' kernels call these helpers, inlined: :func:`locomotor.neural.synapses.synapse_step`
on one projection, and the Izhikevich network step (:mod:`locomotor.neural.izhikevich`) on
the merged projections of a network. The model, its parameters and its checks are in
:mod:`locomotor.neural.synapses`; the raw-pointer views the kernels rebuild their arrays with
are in :mod:`locomotor.neural.kernel_memory`. numba's on-disk cache is keyed on the file of
the cached kernel only, so after editing a helper here touch ``synapses.py`` and
``izhikevich.py`` (or delete their cached ``*.nbi`` / ``*.nbc`` files in ``__pycache__``)
before measuring or testing.

Layout the kernels work on (:func:`kernel_layout`): the state of one copy is flat, slot
``i * n_channels + c`` for channel ``c`` of postsynaptic neuron ``i``, and each presynaptic
row is split into its exponential synapses (flat target slot and weight: a spike is one add
per synapse) and its alpha synapses grouped by channel ("segments": the replacement factor
``exp(-since / tau)`` depends only on the row and the channel, so it is computed once per
segment, not once per synapse). Splitting and grouping keep the order in which every slot
receives its weights, so the sums are bit-identical to a plain pass over the merged CSR.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from locomotor.neural.kernel_memory import (
    address_of,
    f64_at,
    i64_at,
    prefetch_line,
    trailing_zeros,
    u32_at,
    u64_at,
)

__all__ = [
    "ALPHA_SCALE",
    "KIND_ALPHA",
    "KIND_EULER",
    "KIND_EXACT",
    "LAYOUT_ENTRIES",
    "add_and_decay",
    "add_rest",
    "build_channel_table",
    "channel_factors",
    "decay_channels",
    "decay_flat",
    "deliver_spikes",
    "kernel_layout",
    "layout_table",
    "layout_views",
    "replacement_table",
]

ALPHA_SCALE = math.e
"""The current of an alpha channel is ``ALPHA_SCALE * s1``: ``e``, so that it peaks at ``W``."""

# Columns of the per-channel float table handed to the kernels.
_TAU = 0  # time constant, ms
_IS_ALPHA = 1  # 1.0 for an alpha channel, 0.0 for exponential
_IS_EULER = 2  # 1.0 for Euler decay (exponential only), 0.0 for exact
_N_CHANNEL_COLUMNS = 3

# Channel kinds of the kernels' per-channel ``kinds`` array (layout entry 0).
KIND_EXACT = 0
"""Exponential channel, exact decay."""
KIND_EULER = 1
"""Exponential channel, forward-Euler decay."""
KIND_ALPHA = 2
"""Alpha channel (always exact)."""

# A layout pointer table (:func:`layout_table`): the addresses of the ten layout arrays, the
# number of exponential synapses, of alpha segments and of alpha synapses, then whether the
# delivery prefetches the rows of the spiking neurons.
LAYOUT_ENTRIES = 14
"""Length of a layout pointer table (:func:`layout_table`)."""
# Layouts whose synapse arrays exceed this many bytes are prefetched: they do not stay in the
# core's cache between steps, and a spiking row otherwise costs a cache miss per line.
_PREFETCH_BYTES = 512 * 1024
# Flat target slots are uint32 (12 instead of 16 bytes per synapse streamed at every spike).
_MAX_SLOTS = 2**32 - 1


@numba.njit(cache=True, inline="always")
def channel_factors(tau, dt, q, h):  # pragma: no cover - compiled
    """Fill ``h = dt / tau`` and ``q = exp(-dt / tau)`` per channel."""
    for c in range(tau.shape[0]):
        h[c] = dt / tau[c]
        q[c] = math.exp(-h[c])


@numba.njit(cache=True, inline="always")
def decay_channels(s0, s1, kinds, q, h):  # pragma: no cover - compiled
    """Advance every channel of one copy by one step; ``s0``, ``s1`` are (n, n_channels).

    One loop per channel with the kind tested outside it, so that each loop is branch-free
    and vectorises (numba wraps negative indices: the 2D indexing with two range indices is
    what lets it prove them non-negative).
    """
    for c in range(s0.shape[1]):
        _decay_channel(s0, s1, c, kinds[c], q[c], h[c])


@numba.njit(cache=True, inline="always")
def _decay_channel(s0, s1, c, kind, qc, hc):  # pragma: no cover - compiled
    """Advance channel ``c`` of every neuron by one step."""
    n = s0.shape[0]
    if kind == KIND_ALPHA:
        for i in range(n):
            x0 = s0[i, c]
            s1[i, c] = (s1[i, c] + hc * x0) * qc
            s0[i, c] = x0 * qc
    elif kind == KIND_EULER:
        for i in range(n):
            x0 = s0[i, c]
            s0[i, c] = (hc * (-x0)) + x0
    else:
        for i in range(n):
            s0[i, c] = s0[i, c] * qc


@numba.njit(cache=True, inline="always")
def add_and_decay(total, s0, s1, kinds, q, h):  # pragma: no cover - compiled
    """Add channels 1.. of every neuron to ``total`` (channel order), then decay all channels.

    Channel 0 is already in ``total`` (the Izhikevich gather pass adds it); each other channel
    is read and advanced in one pass (see :func:`decay_channels` for the loop structure).
    """
    n = s0.shape[0]
    for c in range(s0.shape[1]):
        qc = q[c]
        hc = h[c]
        kind = kinds[c]
        if c == 0:
            _decay_channel(s0, s1, 0, kind, qc, hc)
        elif kind == KIND_ALPHA:
            for i in range(n):
                x0 = s0[i, c]
                x1 = s1[i, c]
                total[i] += ALPHA_SCALE * x1
                s1[i, c] = (x1 + hc * x0) * qc
                s0[i, c] = x0 * qc
        elif kind == KIND_EULER:
            for i in range(n):
                x0 = s0[i, c]
                total[i] += x0
                s0[i, c] = (hc * (-x0)) + x0
        else:
            for i in range(n):
                x0 = s0[i, c]
                total[i] += x0
                s0[i, c] = x0 * qc


@numba.njit(cache=True, inline="always")
def add_rest(total, s0, s1, kind):  # pragma: no cover - compiled
    """Add channels 1.. of every neuron to ``total`` (channel order); all of one ``kind``."""
    n_channels = s0.shape[1]
    if kind == KIND_ALPHA:
        for i in range(s0.shape[0]):
            acc = total[i]
            for c in range(1, n_channels):
                acc += ALPHA_SCALE * s1[i, c]
            total[i] = acc
    else:
        for i in range(s0.shape[0]):
            acc = total[i]
            for c in range(1, n_channels):
                acc += s0[i, c]
            total[i] = acc


@numba.njit(cache=True, inline="always")
def decay_flat(s0, s1, kind, slot_q, slot_h):  # pragma: no cover - compiled
    """Advance every (flat) slot of one copy whose channels are all of one ``kind``.

    ``slot_q`` and ``slot_h`` hold each slot's channel factors, so that a single contiguous
    loop covers all channels (a loop per channel strides over the (n, n_channels) state).
    """
    if kind == KIND_ALPHA:
        for t in range(s0.shape[0]):
            x0 = s0[t]
            s1[t] = (s1[t] + slot_h[t] * x0) * slot_q[t]
            s0[t] = x0 * slot_q[t]
    elif kind == KIND_EULER:
        for t in range(s0.shape[0]):
            x0 = s0[t]
            s0[t] = (slot_h[t] * (-x0)) + x0
    else:
        for t in range(s0.shape[0]):
            s0[t] = s0[t] * slot_q[t]


@numba.njit(cache=True, inline="always")
def _replacement(since_j, c, tau, factors):  # pragma: no cover - compiled
    """``(g, x g)`` with ``x = since_j / tau[c]``, ``g = exp(-x)``: the alpha replacement factors.

    ``factors = (since, g, xg, 1 / dt)`` may tabulate them (see :func:`replacement_table`):
    ``since`` is (M,) ``since`` after m steps without a spike, built by the very additions the
    kernels make, and ``g``, ``xg`` (M * C) the factors of those values. A lookup is used only
    when the neuron's ``since`` is bit-identical to the table's, so the result is the same as
    computing it (an ``exp`` costs about as much as delivering a few synapses).
    """
    since, g_table, xg_table, inverse_dt = factors
    steps = since.shape[0]
    if steps > 1 and 0.0 <= since_j <= since[steps - 1]:  # m below is then in range
        m = int(since_j * inverse_dt + 0.5)  # the nearest m (a miss only costs the exp)
        if m < steps and since[m] == since_j:
            k = m * tau.shape[0] + c
            return g_table[k], xg_table[k]
    x = since_j / tau[c]
    g = math.exp(-x)
    return g, x * g


def replacement_table(
    tau: np.ndarray, dt: float, steps: int, channels: np.ndarray
) -> tuple[np.ndarray, ...]:
    """``(since, g, xg)`` of :func:`_replacement`, ``steps`` entries (0 or 1: no table).

    Only the (alpha) ``channels`` given are filled. They are filled with Python's scalar
    ``math.exp``, the C library's ``exp`` that the kernels' scalar ``math.exp`` calls too; a
    compiled loop might be vectorised with another ``exp`` (SVML), whose last bit can differ.
    """
    n_channels = tau.shape[0]
    since = np.zeros(steps)
    g_table = np.zeros(steps * n_channels)
    xg_table = np.zeros(steps * n_channels)
    elapsed = 0.0
    for m in range(steps):
        since[m] = elapsed
        for c in channels.tolist():
            x = elapsed / float(tau[c])
            g = math.exp(-x)
            g_table[m * n_channels + c] = g
            xg_table[m * n_channels + c] = x * g
        elapsed += dt  # the very additions the kernels make to since_ms
    return since, g_table, xg_table


@numba.njit(cache=True, inline="always")
def _deliver(j, since_j, s0, s1, layout, factors):  # pragma: no cover - compiled
    """Deliver a spike of presynaptic neuron ``j`` (last arrival ``since_j`` ms ago).

    ``s0``, ``s1`` are one copy's flat state; ``layout`` is the tuple of :func:`kernel_layout`
    arrays after ``kinds``; ``factors``: see :func:`_replacement`. The loops count with
    unsigned indices and the targets are unsigned: numba then needs no negative-index wrap.
    """
    tau, exp_ptr, exp_target, exp_weight, seg_ptr, seg_channel, seg_bound, a_target, a_weight = (
        layout
    )
    one = np.uint64(1)
    k = np.uint64(exp_ptr[j])
    stop = np.uint64(exp_ptr[j + 1])
    while k < stop:
        s0[exp_target[k]] += exp_weight[k]
        k += one
    for segment in range(seg_ptr[j], seg_ptr[j + 1]):
        k = np.uint64(seg_bound[segment])
        stop = np.uint64(seg_bound[segment + 1])
        if since_j < math.inf:
            # Replace the previous response: subtract it, as it stands now, then add W.
            g, xg = _replacement(since_j, seg_channel[segment], tau, factors)
            while k < stop:
                t = a_target[k]
                w = a_weight[k]
                s0[t] -= w * g
                s1[t] -= w * xg
                s0[t] += w
                k += one
        else:
            while k < stop:
                s0[a_target[k]] += a_weight[k]
                k += one


@numba.njit(cache=True, inline="always")
def _prefetch_row(j, layout):  # pragma: no cover - compiled
    """Prefetch the synapse arrays of presynaptic row ``j`` (one hint per 64-byte line)."""
    exp_ptr, exp_target, exp_weight = layout[1], layout[2], layout[3]
    seg_ptr, seg_bound, a_target, a_weight = layout[4], layout[6], layout[7], layout[8]
    start = exp_ptr[j]
    stop = exp_ptr[j + 1]
    if stop > start:
        for k in range(start, stop, 16):
            prefetch_line(exp_target.ctypes.data + 4 * k)
        for k in range(start, stop, 8):
            prefetch_line(exp_weight.ctypes.data + 8 * k)
    start = seg_bound[seg_ptr[j]]
    stop = seg_bound[seg_ptr[j + 1]]
    if stop > start:
        for k in range(start, stop, 16):
            prefetch_line(a_target.ctypes.data + 4 * k)
        for k in range(start, stop, 8):
            prefetch_line(a_weight.ctypes.data + 8 * k)


@numba.njit(cache=True, inline="always")
def deliver_spikes(
    spikes, spikes_address, n_spikes, since, s0, s1, layout, found, prefetch, factors
):  # pragma: no cover - compiled
    """Deliver every spike of one copy in ascending neuron order and restart its ``since``.

    ``n_spikes`` is how many of ``spikes`` are set, so the scan stops at the last one; it reads
    eight flags at a time where the flags are 8-byte aligned (spikes are sparse: most words are
    zero). The spiking neurons are listed in ``found`` first, so that with ``prefetch`` the
    memory of all their rows is requested before the first row is delivered. ``factors``:
    see :func:`_replacement`.
    """
    n = spikes.shape[0]
    m = 0
    start = 0
    if spikes_address % 8 == 0:
        words = u64_at(spikes_address, n // 8)
        for w in range(n // 8):
            word = words[w]
            # Take the set flags (non-zero bytes) lowest first by the word's trailing zeros:
            # no branch per flag to mispredict.
            while word != 0:
                shift = trailing_zeros(word) & np.uint64(56)  # bit offset of the byte
                found[m] = 8 * w + np.int64(shift >> np.uint64(3))
                m += 1
                word &= ~(np.uint64(255) << shift)
            if m == n_spikes:
                break
        start = 8 * (n // 8)
    if m < n_spikes:
        for j in range(start, n):
            if spikes[j]:
                found[m] = j
                m += 1
    if prefetch:
        for k in range(m):
            _prefetch_row(found[k], layout)
    for k in range(m):
        j = found[k]
        _deliver(j, since[j], s0, s1, layout, factors)
        since[j] = 0.0


@numba.njit(cache=True, inline="always")
def layout_views(table, base, n_pre, n_channels):  # pragma: no cover - compiled
    """``(kinds, layout, prefetch)`` rebuilt from a layout table stored at ``table[base:]``."""
    n_exp = table[base + 10]
    n_segments = table[base + 11]
    n_alpha = table[base + 12]
    kinds = i64_at(table[base], n_channels)
    layout = (
        f64_at(table[base + 1], n_channels),
        i64_at(table[base + 2], n_pre + 1),
        u32_at(table[base + 3], n_exp),
        f64_at(table[base + 4], n_exp),
        i64_at(table[base + 5], n_pre + 1),
        i64_at(table[base + 6], n_segments),
        i64_at(table[base + 7], n_segments + 1),
        u32_at(table[base + 8], n_alpha),
        f64_at(table[base + 9], n_alpha),
    )
    return kinds, layout, table[base + 13] != 0


def build_channel_table(tau_values: np.ndarray, alpha: bool, euler: bool) -> np.ndarray:
    """The per-channel float table :func:`kernel_layout` reads, one row per ``tau`` value.

    Args:
        tau_values: (C,) time constant of each channel, ms.
        alpha: Whether the channels are alpha channels (else exponential).
        euler: Whether exponential channels decay by forward Euler (else exactly).

    Returns:
        (C, 3) float64: ``tau``, 1.0 for alpha, 1.0 for Euler decay.
    """
    table = np.zeros((tau_values.size, _N_CHANNEL_COLUMNS))
    table[:, _TAU] = tau_values
    table[:, _IS_ALPHA] = float(alpha)
    table[:, _IS_EULER] = float(euler)
    return table


def kernel_layout(
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    channel: np.ndarray,
    channel_table: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The kernels' layout of a (merged) CSR: see the module docstring.

    Returns:
        ``(kinds, tau, exp_ptr, exp_target, exp_weight, seg_ptr, seg_channel, seg_bound,
        alpha_target, alpha_weight)``: per-channel kind and ``tau``; CSR of the exponential
        synapses by presynaptic neuron with flat target slots; per presynaptic neuron its
        alpha segments (one channel each), their synapse ranges, targets and weights.
    """
    n_pre = indptr.shape[0] - 1
    n_channels = channel_table.shape[0]
    kinds = np.where(
        channel_table[:, _IS_ALPHA] != 0.0,
        KIND_ALPHA,
        np.where(channel_table[:, _IS_EULER] != 0.0, KIND_EULER, KIND_EXACT),
    ).astype(np.int64)
    tau = np.ascontiguousarray(channel_table[:, _TAU], dtype=np.float64)
    pre = np.repeat(np.arange(n_pre, dtype=np.int64), np.diff(indptr))
    if indices.size and (int(indices.max()) + 1) * n_channels > _MAX_SLOTS:
        raise ValueError(
            f"synapses: expected at most {_MAX_SLOTS} (neuron, channel) filters, got "
            f"{(int(indices.max()) + 1) * n_channels}"
        )
    slot = (indices.astype(np.int64) * n_channels + channel).astype(np.uint32)
    is_alpha = kinds[channel] == KIND_ALPHA

    def row_pointer(rows: np.ndarray) -> np.ndarray:
        pointer = np.zeros(n_pre + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows, minlength=n_pre), out=pointer[1:])
        return pointer

    exp = np.flatnonzero(~is_alpha)  # CSR order, kept
    alpha = np.flatnonzero(is_alpha)
    # Alpha synapses grouped by (row, channel); the sort is stable, so the synapses onto one
    # slot keep their order.
    alpha = alpha[np.lexsort((channel[alpha], pre[alpha]))]
    a_pre, a_channel = pre[alpha], channel[alpha]
    new_segment = np.ones(alpha.size, dtype=bool)
    new_segment[1:] = (a_pre[1:] != a_pre[:-1]) | (a_channel[1:] != a_channel[:-1])
    starts = np.flatnonzero(new_segment)
    return tuple(
        np.ascontiguousarray(array)
        for array in (
            kinds,
            tau,
            row_pointer(pre[exp]),
            slot[exp],
            weights[exp].astype(np.float64),
            row_pointer(a_pre[starts]),
            a_channel[starts].astype(np.int64),
            np.append(starts, alpha.size).astype(np.int64),
            slot[alpha],
            weights[alpha].astype(np.float64),
        )
    )


def layout_table(layout: tuple[np.ndarray, ...]) -> list[int]:
    """Pointer-table entries of a layout (``LAYOUT_ENTRIES`` ints; see :func:`layout_views`)."""
    n_exp, n_alpha = layout[3].shape[0], layout[8].shape[0]
    return [address_of(array) for array in layout] + [
        n_exp,
        layout[6].shape[0],
        n_alpha,
        int(12 * (n_exp + n_alpha) > _PREFETCH_BYTES),
    ]

