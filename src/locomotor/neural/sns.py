"""Non-spiking synthetic nervous system (SNS): leaky neurons, graded synapses, persistent sodium.

Model (the non-spiking neuron and graded chemical synapse of Szczecinski, Hunt & Quinn 2017,
"A functional subnetwork approach to designing synthetic nervous systems that control legged
robot locomotion", Front. Neurorobot. 11:37, Sec. 2; the same equations as SNS-Toolbox 1.5.2,
``sns_toolbox.neurons.NonSpikingNeuron`` / ``NonSpikingNeuronWithPersistentSodiumChannel`` and
its numpy backend ``sns_toolbox.backends.SNS_Numpy.forward``). ``U`` is the membrane voltage
above rest in mV, time in ms, conductances in uS, currents in nA, capacitances in nF::

    C_mem dU/dt = -G_mem U + I_bias + I_app + I_syn + I_NaP

    I_syn = sum_i G_syn,i (dE_syn,i - U)
    G_syn,i = g_max,i * clip((U_pre,i - E_lo,i) / (E_hi,i - E_lo,i), 0, 1)

    I_NaP = g_NaP * m_inf(U) * h * (dE_NaP - U)
    m_inf(U) = 1 / (1 + k_m exp(slope_m (e_m - U)))         (instantaneous, m = m_inf)
    dh/dt   = (h_inf(U) - h) / tau_h(U)
    h_inf(U) = 1 / (1 + k_h exp(slope_h (e_h - U)))
    tau_h(U) = tau_h_max * h_inf(U) * sqrt(k_h exp(slope_h (e_h - U)))

``slope_m > 0`` makes ``m_inf`` rise with ``U`` and ``slope_h < 0`` makes ``h_inf`` fall
(SNS-Toolbox's defaults 0.05 and -0.05 /mV). The gating functions and ``tau_h`` are exactly
SNS-Toolbox's (``SNS_Numpy.forward``: ``1/(1 + k exp(slope (E - V)))`` and
``tau_max * b_inf * sqrt(k exp(slope (E - V)))``; the same ``zinf``/``tauz`` as its tutorial 8,
"voltage-gated ion channels"). In SNS-Toolbox the NaP current is ``m_inf^1 h^1`` and ``m`` has
no dynamics. A neuron whose ``g_nap`` is 0 is a plain leaky integrator and its ``h`` is never
updated (it has no effect).

Integration strategies (:class:`~locomotor.neural.integrators.Integrator`):

* ``EULER``: SNS-Toolbox's numpy update, in its order of operations within a step from ``t_n``:
  (1) every synaptic conductance from the presynaptic ``U(t_n)``; (2) ``h`` takes a forward
  Euler step with ``h_inf`` and ``tau_h`` at ``U(t_n)``; (3) ``U`` takes a forward Euler step
  whose NaP current uses ``m_inf(U(t_n))`` and the **already updated** ``h(t_n+1)`` (this is
  what ``SNS_Numpy.forward`` does: it assigns ``b_gate`` before computing ``i_ion``). This is
  first order, like plain forward Euler; it *is* the shared forward Euler step
  (:func:`~locomotor.neural.integrators.euler_step`) over slopes whose dU/dt is taken at that
  updated ``h``.
* ``RK4``: classical fourth-order Runge-Kutta on the joint ``(U, h)`` system, with the applied
  current held constant over the step (:func:`~locomotor.neural.integrators.rk4_step`, its
  slopes summed as a running sum, :attr:`~locomotor.neural.integrators.StageSum.RUNNING`).

Two documented deviations from SNS-Toolbox 1.5.2's numpy backend, which the comparison tests
account for:

* its membrane time factor is ``dt / (C_mem / G_mem)`` multiplying the *whole* right-hand side
  ``-G_mem U + ...``, i.e. it integrates ``dU/dt = (G_mem / C_mem)(...)``; that equals the
  equation above only when ``G_mem = 1 uS`` (its default and the value of every SNS design).
  For another ``G_mem`` its trajectory is the one of this model with ``C_mem / G_mem`` as
  the capacitance.
* it initialises ``h`` as ``1 / (1 + k_h exp(slope_h (U0 - e_h)))``, the exponent's sign
  flipped with respect to its own ``h_inf``, so its initial ``h`` equals ``h_inf(U0)`` only at
  ``U0 = e_h``. :func:`initial_state` defaults to ``h_inf(U0)``; pass ``h`` to start elsewhere.

SNS-Toolbox works with absolute potentials (``V`` with a ``resting_potential``); with rest 0 mV
(its default) its ``V`` is this ``U`` and its synaptic and ionic reversal potentials are the
``dE`` above.

Synapses are sparse: a :class:`GradedSynapses` is a
:class:`~locomotor.neural.projections.Projection` (CSR by presynaptic neuron; its ``weights``
are the ``g_max`` in uS) plus per-synapse ``delta_e``, ``e_lo`` and ``e_hi``. The network keeps
a transposed copy, CSR by *postsynaptic* neuron, because each neuron's synaptic current is a
sum over its incoming synapses: gathering it needs no scatter buffer and touches every synapse
once per right-hand-side evaluation (``O(n + n_synapses)`` per Euler step, never ``n**2``).

Data layout: parameters are frozen dataclasses of (n,) arrays; the state (:class:`SNSState`)
holds ``u`` and ``h`` of shape (n,) or (B, n) for B independent copies of the same network.
Stepping is pure (:func:`step`, :func:`simulate`) with an in-place variant
(:func:`step_inplace`) for the closed-loop hot path: one call per control step with a new input
vector, ``state.u`` readable after each call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.integrators import (
    EULER_CODE,
    Integrator,
    StageSum,
    euler_step,
    integrator_code,
    rk4_step,
)
from locomotor.neural.populations import (
    PopulationParams,
    neurons_only_network,
    per_neuron_fields,
    store_fields,
)
from locomotor.neural.projections import Projection
from locomotor.neural.validation import (
    broadcast_finite,
    count,
    currents_3d,
    first_non_finite,
    item_floats,
    optional_count,
    positive_float,
    raise_non_finite,
    read_only,
    require_each,
    writable_array,
)
from locomotor.neural.validation import current_2d as _current_2d

__all__ = [
    "DEFAULT_R_MV",
    "GradedSynapses",
    "SNSNetwork",
    "SNSParams",
    "SNSRecording",
    "SNSState",
    "gate_inf",
    "gate_tau",
    "initial_state",
    "simulate",
    "sns_network",
    "step",
    "step_inplace",
]

DEFAULT_R_MV = 20.0
"""Operating range ``R`` of neural activity (mV): the default ``e_hi - e_lo`` of a synapse."""

# RK4's slope sum in the order this model has always used (its results, bit for bit).
_STAGE_SUM = int(StageSum.RUNNING)

# Columns of the per-neuron parameter table handed to the kernels.
(
    _C_MEM,
    _G_MEM,
    _BIAS,
    _G_NAP,
    _E_NAP,
    _K_M,
    _SLOPE_M,
    _E_M,
    _K_H,
    _SLOPE_H,
    _E_H,
    _TAU_H_MAX,
) = range(12)
_FIELDS = (
    "c_mem",
    "g_mem",
    "bias",
    "g_nap",
    "e_nap",
    "k_m",
    "slope_m",
    "e_m",
    "k_h",
    "slope_h",
    "e_h",
    "tau_h_max",
)
_POSITIVE_FIELDS = ("c_mem", "g_mem", "k_m", "k_h", "tau_h_max")

# Columns of the per-synapse table (postsynaptic CSR order).
_SYN_G, _SYN_DE = range(2)

# Scratch rows per copy: RK4 needs slope, stage point and running sum for u and h.
_N_WORK = 6

_FLOAT64 = np.dtype(np.float64)


# --------------------------------------------------------------------------------------------
# Gating functions
# --------------------------------------------------------------------------------------------


def gate_inf(
    u: npt.ArrayLike, k: npt.ArrayLike, slope: npt.ArrayLike, e: npt.ArrayLike
) -> np.ndarray:
    """Steady-state gate ``1 / (1 + k exp(slope (e - u)))`` (SNS-Toolbox's ``zinf``).

    Args:
        u: Membrane voltage above rest, mV.
        k: Scale of the exponential, > 0.
        slope: Slope, 1/mV: > 0 for an activation gate (rising), < 0 for inactivation.
        e: Half-activation voltage for ``k = 1``, mV.

    Returns:
        The gate value(s) in (0, 1), broadcast over the arguments.
    """
    x = np.asarray(k) * np.exp(np.asarray(slope) * (np.asarray(e) - np.asarray(u)))
    return 1.0 / (1.0 + x)


def gate_tau(
    u: npt.ArrayLike,
    tau_max: npt.ArrayLike,
    k: npt.ArrayLike,
    slope: npt.ArrayLike,
    e: npt.ArrayLike,
) -> np.ndarray:
    """Gate time constant ``tau_max z_inf(u) sqrt(k exp(slope (e - u)))`` in ms (SNS ``tauz``).

    Args:
        u: Membrane voltage above rest, mV.
        tau_max: Scale of the time constant, ms (the largest value is ``tau_max / 2``).
        k: Scale of the exponential, > 0.
        slope: Slope, 1/mV.
        e: Half-activation voltage, mV.

    Returns:
        The time constant(s), ms; the peak ``tau_max / 2`` is where ``k exp(...) = 1``.
    """
    x = np.asarray(k) * np.exp(np.asarray(slope) * (np.asarray(e) - np.asarray(u)))
    return np.asarray(tau_max) * np.sqrt(x) / (1.0 + x)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SNSParams(PopulationParams):
    """Parameters of a population of non-spiking neurons, optionally with a NaP channel.

    Each field is a scalar (shared) or an (n,) array (one value per neuron); all are stored as
    read-only (n,) float64 arrays. The defaults are SNS-Toolbox's (``NonSpikingNeuron`` and the
    channel defaults of ``NonSpikingNeuronWithPersistentSodiumChannel``) except ``g_nap``, 0
    here so that a neuron is a plain leaky integrator unless given a NaP conductance.

    Attributes:
        c_mem: Membrane capacitance, nF; > 0.
        g_mem: Membrane (leak) conductance, uS; > 0.
        bias: Constant bias current, nA.
        g_nap: Maximal persistent sodium conductance, uS; >= 0 (0: no channel).
        e_nap: Sodium reversal potential relative to rest, mV.
        k_m: Scale of the activation sigmoid ``m_inf``; > 0.
        slope_m: Slope of ``m_inf``, 1/mV.
        e_m: Midpoint voltage of ``m_inf`` (for ``k_m = 1``), mV.
        k_h: Scale of the inactivation sigmoid ``h_inf``; > 0.
        slope_h: Slope of ``h_inf``, 1/mV (negative: ``h_inf`` falls with ``U``).
        e_h: Midpoint voltage of ``h_inf`` (for ``k_h = 1``), mV.
        tau_h_max: Scale of the inactivation time constant, ms; > 0.
        n_neurons: Population size; None infers it from the array fields (1 if all scalar).
    """

    c_mem: np.ndarray = 5.0  # type: ignore[assignment]
    g_mem: np.ndarray = 1.0  # type: ignore[assignment]
    bias: np.ndarray = 0.0  # type: ignore[assignment]
    g_nap: np.ndarray = 0.0  # type: ignore[assignment]
    e_nap: np.ndarray = 110.0  # type: ignore[assignment]
    k_m: np.ndarray = 1.0  # type: ignore[assignment]
    slope_m: np.ndarray = 0.05  # type: ignore[assignment]
    e_m: np.ndarray = 20.0  # type: ignore[assignment]
    k_h: np.ndarray = 0.5  # type: ignore[assignment]
    slope_h: np.ndarray = -0.05  # type: ignore[assignment]
    e_h: np.ndarray = 0.0  # type: ignore[assignment]
    tau_h_max: np.ndarray = 300.0  # type: ignore[assignment]
    n_neurons: int | None = None
    _table: np.ndarray = field(init=False, repr=False)
    _per_neuron: ClassVar[tuple[str, ...]] = _FIELDS

    def __post_init__(self) -> None:
        arrays, n = per_neuron_fields(self, _FIELDS)
        table = np.empty((n, len(_FIELDS)))
        for column, name in enumerate(_FIELDS):
            table[:, column] = arrays[name]
        # Checked after every field's shape and finiteness, so those errors come first.
        for name in _POSITIVE_FIELDS:
            require_each(name, arrays[name], arrays[name] > 0.0, "values > 0", "neuron")
        require_each("g_nap", arrays["g_nap"], arrays["g_nap"] >= 0.0, "values >= 0", "neuron")
        store_fields(self, arrays, n)
        object.__setattr__(self, "_table", table)

    @property
    def has_nap(self) -> np.ndarray:
        """(n,) bool: which neurons have a persistent sodium channel (``g_nap > 0``)."""
        return self.g_nap > 0.0

    def m_inf(self, u: npt.ArrayLike) -> np.ndarray:
        """NaP activation ``m_inf(U)`` of every neuron at ``u`` ((n,) or broadcastable)."""
        return gate_inf(u, self.k_m, self.slope_m, self.e_m)

    def h_inf(self, u: npt.ArrayLike) -> np.ndarray:
        """NaP inactivation steady state ``h_inf(U)`` of every neuron at ``u``."""
        return gate_inf(u, self.k_h, self.slope_h, self.e_h)

    def tau_h(self, u: npt.ArrayLike) -> np.ndarray:
        """NaP inactivation time constant ``tau_h(U)`` (ms) of every neuron at ``u``."""
        return gate_tau(u, self.tau_h_max, self.k_h, self.slope_h, self.e_h)


@dataclass(frozen=True, eq=False)
class GradedSynapses:
    """Non-spiking (graded) chemical synapses within one population, on a sparse projection.

    A synapse ``pre -> post`` conducts ``g_max * clip((U_pre - e_lo) / (e_hi - e_lo), 0, 1)``
    and drives ``post`` towards ``delta_e``. Array fields are scalars (all synapses) or
    (n_synapses,) in the projection's CSR order, stored read-only.

    Attributes:
        projection: Structure and ``g_max``: its ``weights`` are the maximal conductances in uS
            (>= 0); its ``tau_ms`` is not used (graded synapses are instantaneous).
            ``n_pre == n_post`` (the network's population).
        delta_e: Reversal potential relative to rest, mV (> 0 excitatory, < 0 inhibitory, 0
            shunting).
        e_lo: Presynaptic voltage where the synapse starts to conduct, mV.
        e_hi: Presynaptic voltage where it saturates, mV; > ``e_lo``.
    """

    projection: Projection
    delta_e: np.ndarray
    e_lo: np.ndarray = 0.0  # type: ignore[assignment]
    e_hi: np.ndarray = DEFAULT_R_MV  # type: ignore[assignment]

    def __post_init__(self) -> None:
        projection = self.projection
        if not isinstance(projection, Projection):
            raise ValueError(f"projection: expected a Projection, got {projection!r}")
        if projection.n_pre != projection.n_post:
            raise ValueError(
                f"projection: expected n_pre == n_post (one population), got "
                f"{projection.n_pre} -> {projection.n_post}"
            )
        n_syn = projection.n_synapses
        g_max = projection.weights
        require_each("g_max", g_max, g_max >= 0.0, "values >= 0 (uS)", "synapse")
        delta_e = item_floats("delta_e", self.delta_e, n_syn, item="synapse")
        e_lo = item_floats("e_lo", self.e_lo, n_syn, item="synapse")
        e_hi = item_floats("e_hi", self.e_hi, n_syn, item="synapse")
        above = ~(e_hi > e_lo)
        if above.any():
            bad = int(np.flatnonzero(above)[0])
            raise ValueError(
                f"e_hi: expected values > e_lo, got e_hi = {e_hi[bad]!r} <= e_lo = "
                f"{e_lo[bad]!r} at synapse {bad}"
            )
        object.__setattr__(self, "delta_e", read_only(delta_e))
        object.__setattr__(self, "e_lo", read_only(e_lo))
        object.__setattr__(self, "e_hi", read_only(e_hi))

    @property
    def n_neurons(self) -> int:
        """Population size."""
        return self.projection.n_pre

    @property
    def n_synapses(self) -> int:
        """Number of synapses."""
        return self.projection.n_synapses

    @property
    def g_max(self) -> np.ndarray:
        """(n_synapses,) maximal conductances, uS (the projection's weights)."""
        return self.projection.weights

    @classmethod
    def from_pairs(
        cls,
        n_neurons: int,
        pre: npt.ArrayLike,
        post: npt.ArrayLike,
        g_max: npt.ArrayLike,
        delta_e: npt.ArrayLike,
        e_lo: npt.ArrayLike = 0.0,
        e_hi: npt.ArrayLike = DEFAULT_R_MV,
    ) -> GradedSynapses:
        """Build synapses from (pre, post) pairs in any order.

        Args:
            n_neurons: Population size.
            pre: (S,) presynaptic neuron of each synapse.
            post: (S,) postsynaptic neuron of each synapse.
            g_max: Scalar or (S,) maximal conductances, uS, >= 0.
            delta_e: Scalar or (S,) reversal potentials relative to rest, mV.
            e_lo: Scalar or (S,) activation thresholds, mV.
            e_hi: Scalar or (S,) saturation voltages, mV, > ``e_lo``.

        Returns:
            The synapses; per-synapse arrays follow the projection's (stable) CSR order.

        Raises:
            ValueError: On mismatched shapes, indices out of range, a negative ``g_max`` or
                ``e_hi <= e_lo``.
        """
        n_neurons = count("n_neurons", n_neurons)
        pre_array = np.asarray(pre)
        if pre_array.ndim != 1:
            raise ValueError(f"pre: expected a 1D array, got shape {pre_array.shape}")
        n_syn = pre_array.shape[0]
        g_array = item_floats("g_max", g_max, n_syn, item="synapse")
        require_each("g_max", g_array, g_array >= 0.0, "values >= 0 (uS)", "synapse")
        projection = Projection.from_pairs(n_neurons, n_neurons, pre, post, g_array)
        # Projection.from_pairs sorts with a stable argsort by pre: reorder our arrays alike.
        order = np.argsort(pre_array.astype(np.int64), kind="stable") if n_syn else slice(None)
        return cls(
            projection,
            item_floats("delta_e", delta_e, n_syn, item="synapse")[order],
            item_floats("e_lo", e_lo, n_syn, item="synapse")[order],
            item_floats("e_hi", e_hi, n_syn, item="synapse")[order],
        )


def _by_post(synapses: GradedSynapses | None, n: int) -> tuple[np.ndarray, ...]:
    """Kernel arrays: activation channels, postsynaptic CSR pointer and synapse tables.

    A synapse's activation, clip((U_pre - E_lo) / (E_hi - E_lo), 0, 1), depends only on its
    (presynaptic neuron, E_lo, E_hi): each distinct triple is one *activation channel*,
    computed once per derivative pass and shared by every synapse that has it. Most networks
    use one threshold pair per presynaptic neuron, so there are at most n channels instead
    of one clip per synapse; that clip was most of a step's cost.

    Returns:
        ``(act_pre, act_lo_inv, act, in_ptr, in_act, syn)``: per channel its presynaptic
        index, (C, 2) ``(E_lo, 1 / (E_hi - E_lo))`` and a (C,) scratch row; the (n + 1,)
        CSR pointer over postsynaptic neurons; per synapse in that order its channel and
        (S, 2) ``(g_max, dE)``.
    """
    if synapses is None or synapses.n_synapses == 0:
        empty = np.zeros(0, np.int64)
        return (
            empty,
            np.zeros((0, 2)),
            np.zeros(0),
            np.zeros(n + 1, np.int64),
            empty,
            np.zeros((0, 2)),
        )
    projection = synapses.projection
    post = projection.indices
    order = np.argsort(post, kind="stable")
    in_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(post, minlength=n), out=in_ptr[1:])
    keys = np.empty((synapses.n_synapses, 3))
    keys[:, 0] = projection.pre[order]
    keys[:, 1] = synapses.e_lo[order]
    keys[:, 2] = synapses.e_hi[order]
    channels, in_act = np.unique(keys, axis=0, return_inverse=True)
    act_lo_inv = np.empty((channels.shape[0], 2))
    act_lo_inv[:, 0] = channels[:, 1]
    act_lo_inv[:, 1] = 1.0 / (channels[:, 2] - channels[:, 1])
    syn = np.empty((synapses.n_synapses, 2))
    syn[:, _SYN_G] = projection.weights[order]
    syn[:, _SYN_DE] = synapses.delta_e[order]
    return (
        channels[:, 0].astype(np.int64),
        act_lo_inv,
        np.zeros(channels.shape[0]),
        in_ptr,
        np.ascontiguousarray(in_act.reshape(-1), dtype=np.int64),
        syn,
    )


@dataclass(frozen=True, eq=False)
class SNSNetwork:
    """A population of non-spiking neurons with graded synapses among them.

    Attributes:
        neurons: Population parameters.
        synapses: Graded synapses of the population, or None for none.
    """

    neurons: SNSParams
    synapses: GradedSynapses | None = None
    _kernel_args: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.neurons, SNSParams):
            raise ValueError(f"neurons: expected SNSParams, got {self.neurons!r}")
        n = self.neurons.n_neurons
        if self.synapses is not None:
            if not isinstance(self.synapses, GradedSynapses):
                raise ValueError(f"synapses: expected GradedSynapses, got {self.synapses!r}")
            if self.synapses.n_neurons != n:
                raise ValueError(
                    f"synapses: expected a projection over the {n} neurons, got "
                    f"{self.synapses.n_neurons} neurons"
                )
        object.__setattr__(self, "_kernel_args", (self.neurons._table, *_by_post(self.synapses, n)))

    @property
    def n_neurons(self) -> int:
        """Population size."""
        return self.neurons.n_neurons

    @property
    def n_synapses(self) -> int:
        """Number of synapses."""
        return 0 if self.synapses is None else self.synapses.n_synapses


def sns_network(
    neurons: SNSParams,
    pre: npt.ArrayLike,
    post: npt.ArrayLike,
    g_max: npt.ArrayLike,
    delta_e: npt.ArrayLike,
    *,
    e_lo: npt.ArrayLike = 0.0,
    e_hi: npt.ArrayLike = DEFAULT_R_MV,
) -> SNSNetwork:
    """Network of ``neurons`` with one graded synapse per (pre, post) pair.

    Args:
        neurons: Population parameters.
        pre: (S,) presynaptic neuron of each synapse.
        post: (S,) postsynaptic neuron of each synapse.
        g_max: Scalar or (S,) maximal conductances, uS.
        delta_e: Scalar or (S,) reversal potentials relative to rest, mV.
        e_lo: Scalar or (S,) activation thresholds, mV.
        e_hi: Scalar or (S,) saturation voltages, mV.

    Returns:
        The network.

    Raises:
        ValueError: On bad synapse arrays (see :meth:`GradedSynapses.from_pairs`).
    """
    if not isinstance(neurons, SNSParams):
        raise ValueError(f"neurons: expected SNSParams, got {neurons!r}")
    synapses = GradedSynapses.from_pairs(
        neurons.n_neurons, pre, post, g_max, delta_e, e_lo=e_lo, e_hi=e_hi
    )
    return SNSNetwork(neurons, synapses)


Model = SNSParams | SNSNetwork

_NEURONS_ONLY: dict[int, tuple[SNSParams, SNSNetwork]] = {}


def _as_network(model: Model) -> SNSNetwork:
    if type(model) is SNSNetwork:
        return model
    if isinstance(model, SNSParams):
        return neurons_only_network(model, SNSNetwork, _NEURONS_ONLY)
    if isinstance(model, SNSNetwork):
        return model
    raise ValueError(f"params: expected SNSParams or SNSNetwork, got {model!r}")


# --------------------------------------------------------------------------------------------
# State
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SNSState:
    """State of a population or network: membrane voltage and NaP inactivation.

    The arrays are updated in place by :func:`step_inplace`; the fields cannot be rebound.
    Build one with :func:`initial_state`.

    Attributes:
        u: (n,) or (B, n) float64 membrane voltage above rest, mV.
        h: Same shape, NaP inactivation (meaningful only where ``g_nap > 0``).
    """

    u: np.ndarray
    h: np.ndarray
    _views: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _work: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        u = writable_array("u", self.u, np.float64, (1, 2))
        h = writable_array("h", self.h, np.float64, (1, 2))
        if h.shape != u.shape:
            raise ValueError(f"h: expected the shape of u {u.shape}, got {h.shape}")
        n = u.shape[-1]
        views = (u.reshape(-1, n), h.reshape(-1, n))
        object.__setattr__(self, "_views", views)
        # Scratch for the kernels, so that a step allocates nothing.
        object.__setattr__(self, "_work", np.empty((views[0].shape[0], _N_WORK, n)))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``()`` for a single copy, ``(B,)`` for B independent copies."""
        return self.u.shape[:-1]

    @property
    def n_neurons(self) -> int:
        """Population size."""
        return int(self.u.shape[-1])

    def copy(self) -> SNSState:
        """Deep copy."""
        return SNSState(self.u.copy(), self.h.copy())


def initial_state(
    params: Model,
    *,
    u: npt.ArrayLike | None = None,
    h: npt.ArrayLike | None = None,
    batch_size: int | None = None,
) -> SNSState:
    """Initial state.

    Args:
        params: Population or network.
        u: Membrane voltage above rest, mV (broadcast to the state shape); default 0 (rest).
        h: NaP inactivation (broadcast); default ``h_inf(u)`` of each neuron.
        batch_size: If given, ``batch_size`` independent copies (leading axis).

    Returns:
        The state.

    Raises:
        ValueError: On non-finite or mismatched ``u``/``h`` or a bad ``batch_size``.
    """
    network = _as_network(params)
    n = network.n_neurons
    batch_size = optional_count("batch_size", batch_size)
    shape = (n,) if batch_size is None else (batch_size, n)
    arrays = {
        name: np.array(broadcast_finite(name, value, shape), order="C")
        for name, value in (("u", u), ("h", h))
        if value is not None
    }
    u_array = arrays.get("u", np.zeros(shape))
    h_array = arrays.get("h")
    if h_array is None:
        h_array = np.broadcast_to(network.neurons.h_inf(u_array), shape)
    # Fresh writable C-contiguous copies: the state must never alias the caller's arrays.
    return SNSState(
        np.array(u_array, dtype=np.float64, order="C"),
        np.array(h_array, dtype=np.float64, order="C"),
    )


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _activations(u, act_pre, act_lo_inv, act):  # pragma: no cover - compiled
    """Every activation channel's clip((U_pre - E_lo) / (E_hi - E_lo), 0, 1) at ``u``."""
    for c in range(act.shape[0]):
        x = (u[act_pre[c]] - act_lo_inv[c, 0]) * act_lo_inv[c, 1]
        # min/max compile to branch-free instructions: an if here is a data-dependent branch
        # that mispredicts about as often as presynaptic voltages cross e_lo and e_hi.
        act[c] = min(max(x, 0.0), 1.0)


@numba.njit(cache=True, inline="always")
def _du_dt(i, ui, h_i, current_i, table, in_ptr, in_act, syn, act):  # pragma: no cover
    """dU/dt of neuron ``i`` at voltage ``ui``, NaP ``h_i`` and channel activations ``act``."""
    g_total = 0.0
    ge_total = 0.0
    for k in range(in_ptr[i], in_ptr[i + 1]):
        g = syn[k, _SYN_G] * act[in_act[k]]
        g_total += g
        ge_total += g * syn[k, _SYN_DE]
    total = -table[i, _G_MEM] * ui + table[i, _BIAS] + current_i + (ge_total - ui * g_total)
    g_nap = table[i, _G_NAP]
    if g_nap != 0.0:
        m = 1.0 / (1.0 + table[i, _K_M] * math.exp(table[i, _SLOPE_M] * (table[i, _E_M] - ui)))
        total += g_nap * m * h_i * (table[i, _E_NAP] - ui)
    return total / table[i, _C_MEM]


@numba.njit(cache=True, inline="always")
def _dh_dt(i, ui, hi, table):  # pragma: no cover - compiled
    """dh/dt of neuron ``i`` at voltage ``ui`` (0 for a neuron without NaP)."""
    if table[i, _G_NAP] == 0.0:
        return 0.0
    x = table[i, _K_H] * math.exp(table[i, _SLOPE_H] * (table[i, _E_H] - ui))
    h_inf = 1.0 / (1.0 + x)
    tau = table[i, _TAU_H_MAX] * h_inf * math.sqrt(x)
    return (h_inf - hi) / tau


@numba.njit(cache=True, inline="always")
def _derivatives(state, args, out):  # pragma: no cover - compiled
    """dU/dt and dh/dt of one copy, in the integrators' signature (RK4's right-hand side).

    ``state`` is ``(u, h)``, ``out`` is ``(du, dh)``, ``args`` is ``(current, net, dt)``.
    """
    u, h = state
    du, dh = out
    current, net, _ = args
    table, act_pre, act_lo_inv, act, in_ptr, in_act, syn = net
    _activations(u, act_pre, act_lo_inv, act)
    for i in range(u.shape[0]):
        du[i] = _du_dt(i, u[i], h[i], current[i], table, in_ptr, in_act, syn, act)
        dh[i] = _dh_dt(i, u[i], h[i], table)


@numba.njit(cache=True, inline="always")
def _toolbox_derivatives(state, args, out):  # pragma: no cover - compiled
    """SNS-Toolbox's slopes (Euler's right-hand side): dU/dt at the Euler-advanced h.

    dh/dt is taken at (U, h); dU/dt at (U, h + dt dh/dt), the h that this Euler step ends
    with (computed by the same expression, so the same bits), as SNS-Toolbox updates h first.
    Same signature as :func:`_derivatives`.
    """
    u, h = state
    du, dh = out
    current, net, dt = args
    table, act_pre, act_lo_inv, act, in_ptr, in_act, syn = net
    _activations(u, act_pre, act_lo_inv, act)
    for i in range(u.shape[0]):
        dh_i = _dh_dt(i, u[i], h[i], table)
        dh[i] = dh_i
        du[i] = _du_dt(i, u[i], h[i] + dt * dh_i, current[i], table, in_ptr, in_act, syn, act)


@numba.njit(cache=True, inline="always")
def _all_finite(u, h, current):  # pragma: no cover - compiled
    """Whether every current, u and h is finite: one branch-free pass (x - x is 0 or NaN)."""
    bad = False
    for b in range(u.shape[0]):
        cb = current[0] if current.shape[0] == 1 else current[b]
        for i in range(u.shape[1]):
            x = cb[i]
            y = u[b, i]
            z = h[b, i]
            bad |= ((x - x) != 0.0) | ((y - y) != 0.0) | ((z - z) != 0.0)
    return not bad


@numba.njit(cache=True, inline="always")
def _checked_advance(u, h, current, work, net, dt, method):  # pragma: no cover - compiled
    """One step of every copy, or the status of the first bad value (state untouched).

    u, h (B, n); current (1|B, n): one row shared by all copies.
    """
    if not _all_finite(u, h, current):
        return first_non_finite(u, h, current)
    for b in range(u.shape[0]):
        cb = current[0] if current.shape[0] == 1 else current[b]
        w = work[b]
        state = (u[b], h[b])
        if method == EULER_CODE:
            euler_step(_toolbox_derivatives, state, (cb, net, dt), dt, (w[0], w[1]))
        else:
            acc = (w[4], w[5])  # the running sum needs no pair: acc stands in for it
            rk4_work = ((w[0], w[1]), (w[2], w[3]), acc, acc)
            rk4_step(_derivatives, state, (cb, net, dt), dt, rk4_work, _STAGE_SUM)
    return -1


@numba.njit(cache=True)
def _step_kernel(
    u, h, current, work, table, act_pre, act_lo_inv, act, in_ptr, in_act, syn, dt, method
):  # pragma: no cover - compiled
    """One checked step; returns -1 or the status of the first bad value (state untouched)."""
    net = (table, act_pre, act_lo_inv, act, in_ptr, in_act, syn)
    return _checked_advance(u, h, current, work, net, dt, method)


@numba.njit(cache=True)
def _steps_kernel(
    u, h, current, work, table, act_pre, act_lo_inv, act, in_ptr, in_act, syn, dt, method, n
):  # pragma: no cover - compiled
    """``n`` checked steps under one current; ``(status, step)`` as :func:`_simulate_kernel`."""
    net = (table, act_pre, act_lo_inv, act, in_ptr, in_act, syn)
    for s in range(n):
        status = _checked_advance(u, h, current, work, net, dt, method)
        if status >= 0:
            return status, s
    return -1, 0


@numba.njit(cache=True)
def _simulate_kernel(
    u,
    h,
    currents,
    work,
    table,
    act_pre,
    act_lo_inv,
    act,
    in_ptr,
    in_act,
    syn,
    dt,
    method,
    u_out,
    h_out,
):  # pragma: no cover - compiled
    """Run ``currents.shape[0]`` steps; currents (T, 1|B, n), outputs (T, B, n) or (0, B, n).

    Returns:
        ``(status, step)``: status -1 on success, else the bad-value status found at ``step``.
    """
    net = (table, act_pre, act_lo_inv, act, in_ptr, in_act, syn)
    record = u_out.shape[0] > 0
    for s in range(currents.shape[0]):
        status = _checked_advance(u, h, currents[s], work, net, dt, method)
        if status >= 0:
            return status, s
        if record:
            u_out[s] = u
            h_out[s] = h
    return -1, 0


# --------------------------------------------------------------------------------------------
# Stepping
# --------------------------------------------------------------------------------------------


def _raise_bad(status: int, batch_shape: tuple[int, ...], n: int, step: int | None = None) -> None:
    raise_non_finite(status, ("current", "state.u", "state.h"), batch_shape, n, step)


def _check_state(network: SNSNetwork, state: SNSState) -> None:
    if not isinstance(state, SNSState):
        raise ValueError(f"state: expected an SNSState, got {type(state).__name__}")
    if state.n_neurons != network.n_neurons:
        raise ValueError(f"state: expected {network.n_neurons} neurons, got {state.n_neurons}")


def step_inplace(
    params: Model,
    state: SNSState,
    current: npt.ArrayLike,
    dt: float,
    method: Integrator | str = Integrator.EULER,
    n_steps: int = 1,
) -> None:
    """Advance ``state`` by ``n_steps`` steps of ``dt`` ms in place (the closed-loop hot path).

    On a ValueError the state is unchanged when ``n_steps`` is 1; with more steps it holds
    the last finite step, and the message names the step that went bad.

    Args:
        params: Population or network.
        state: State to advance.
        current: Applied current of this step, nA: a scalar, (n,) (shared by all copies) or
            (B, n).
        dt: Step in ms, > 0.
        method: Integration strategy (``"euler"``: SNS-Toolbox's update; ``"rk4"``).
        n_steps: Steps to take under this current (one compiled call for all of them).

    Raises:
        ValueError: On a bad ``dt``, ``method``, ``n_steps`` or shape, or a non-finite
            current or state.
    """
    # The hot path: a handful of cheap checks, then one compiled call.
    network = params if type(params) is SNSNetwork else _as_network(params)
    code = integrator_code("method", method)
    if not (type(dt) is float and 0.0 < dt < math.inf):
        dt = positive_float("dt", dt, unit="ms")
    if type(state) is not SNSState or state.u.shape[-1] != network.neurons.n_neurons:
        _check_state(network, state)
    u2d, h2d = state._views
    if (
        type(current) is np.ndarray
        and current.dtype == _FLOAT64
        and current.shape == state.u.shape
        and current.flags.c_contiguous
    ):
        current_2d = current.reshape(u2d.shape)  # (n,) -> (1, n); (B, n) stays
    else:
        current_2d = _current_2d(current, state.batch_shape, state.n_neurons)
    if n_steps == 1:
        status = _step_kernel(u2d, h2d, current_2d, state._work, *network._kernel_args, dt, code)
        if status >= 0:
            _raise_bad(status, state.batch_shape, state.n_neurons)
        return
    n_steps = count("n_steps", n_steps)
    status, bad_step = _steps_kernel(
        u2d, h2d, current_2d, state._work, *network._kernel_args, dt, code, n_steps
    )
    if status >= 0:
        _raise_bad(status, state.batch_shape, state.n_neurons, bad_step)


def step(
    params: Model,
    state: SNSState,
    current: npt.ArrayLike,
    dt: float,
    method: Integrator | str = Integrator.EULER,
) -> SNSState:
    """Return the state one step of ``dt`` ms later (pure; ``state`` is not modified).

    Args:
        params: Population or network.
        state: Current state.
        current: Applied current of this step, nA: a scalar, (n,) or (B, n).
        dt: Step in ms, > 0.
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
class SNSRecording:
    """What :func:`simulate` recorded, one row per step (the state *after* that step).

    Attributes:
        dt: Step in ms.
        u: (T, n) or (T, B, n) membrane voltage above rest, mV.
        h: Same shape, NaP inactivation.
    """

    dt: float
    u: np.ndarray
    h: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """(T,) time at the end of each step, ms (``(k + 1) dt``)."""
        return (np.arange(self.u.shape[0]) + 1.0) * self.dt


def simulate(
    params: Model,
    state: SNSState,
    current: npt.ArrayLike,
    dt: float,
    method: Integrator | str = Integrator.EULER,
    *,
    record: bool = True,
) -> tuple[SNSState, SNSRecording | None]:
    """Run one step per row of ``current`` in a single compiled loop (pure).

    Args:
        params: Population or network.
        state: Initial state (not modified).
        current: (T, n) or (T, 1) applied currents shared by all copies, or (T, B, n), nA.
        dt: Step in ms, > 0.
        method: Integration strategy.
        record: Record ``u`` and ``h`` after every step.

    Returns:
        The final state and the recording (None when ``record`` is False).

    Raises:
        ValueError: On a bad ``dt``, ``method`` or shape, or a non-finite current or state.
    """
    network = _as_network(params)
    code = integrator_code("method", method)
    dt = positive_float("dt", dt, unit="ms")
    _check_state(network, state)
    n = state.n_neurons
    batch_shape = state.batch_shape
    currents = currents_3d(current, batch_shape, n)
    n_steps = currents.shape[0]
    final = state.copy()
    u2d, h2d = final._views
    recorded = (n_steps if record else 0, u2d.shape[0], n)
    u_out = np.empty(recorded)
    h_out = np.empty(recorded)
    status, bad_step = _simulate_kernel(
        u2d, h2d, currents, final._work, *network._kernel_args, dt, code, u_out, h_out
    )
    if status >= 0:
        _raise_bad(status, batch_shape, n, bad_step)
    if not record:
        return final, None
    out_shape = (n_steps, *batch_shape, n)
    return final, SNSRecording(dt, u_out.reshape(out_shape), h_out.reshape(out_shape))
