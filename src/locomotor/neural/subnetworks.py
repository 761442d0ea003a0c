"""Functional subnetworks: closed-form design rules for SNS synapses, and a half-centre CPG.

The design rules of the functional subnetwork approach (FSA; Szczecinski, Hunt & Quinn 2017,
"A functional subnetwork approach to designing synthetic nervous systems that control legged
robot locomotion", Front. Neurorobot. 11:37) pick synaptic conductances and reversal potentials
so that a small network of non-spiking neurons (:mod:`locomotor.neural.sns`) computes an
arithmetic or dynamic function of signals coded as voltages in ``[0, R]`` above rest. The rules
follow from the steady state of a neuron with graded synapses (E_lo = 0, E_hi = R, presynaptic
activations ``a_i = clip(U_i / R, 0, 1)``)::

    U* = (I + sum_i g_i a_i dE_i) / (G_mem + sum_i g_i a_i)                          (1)

and are the ones SNS-Toolbox 1.5.2 implements (``sns_toolbox.connections`` and
``sns_toolbox.networks``), written here for any ``G_mem`` (SNS-Toolbox assumes 1 uS):

* **transmission** with gain ``k`` (``NonSpikingTransmissionSynapse``): ``U_post = k R`` when
  ``U_pre = R``, so from (1) ``g = k R G_mem / (dE - k R)``; needs ``sign(dE) = sign(k)`` and
  ``|dE| > |k| R``. Exact at ``U_pre`` = 0 and R; in between (1) bends the line, by at most
  about ``k R g / (4 (1 + g/2))`` (0.54 mV for k = 1 at dE = 194 mV, 1.1 mV at 100 mV): the
  larger ``dE``, the smaller ``g`` and the more linear the synapse.
* **addition**: one transmission synapse per input, ``U_out ~ sum_i k_i U_i`` (within
  ``[0, R]``).
* **subtraction**: an excitatory transmission synapse of gain ``k`` from the minuend and an
  inhibitory one from the subtrahend with ``g_- dE_- = -(k_-/k) g_+ dE_+``, so that equal
  inputs cancel exactly in the numerator of (1): ``U_out ~ k U_+ - k_- U_-``.
* **modulation** (``NonSpikingModulationSynapse``): ``dE = 0`` (shunting) scales the
  postsynaptic voltage by ``c`` at full activation: ``g = G_mem (1/c - 1)``.
* **division**: transmission from the dividend plus modulation from the divisor:
  ``U_out ~ k U_a / (1 + (1/c - 1) U_b / R)``.
* **multiplication**: the divisor path inverted by an interneuron with bias ``R G_mem``: the
  factor ``U_b`` inhibits the interneuron, which inhibits the output, both through synapses
  with a small negative ``dE_mod`` and ``g = -R G_mem / dE_mod`` (so that the fully active
  synapse exactly cancels the bias: the interneuron reaches 0 at ``U_b = R``):
  ``U_out ~ U_a U_b / R``.
* **integration** (``IntegratorNetwork``): two neurons with bias ``R G_mem`` inhibiting each
  other with ``g = -R G_mem / dE`` (``dE < 0``). Then the leak and synaptic terms of
  ``U_1 - U_2`` cancel identically, ``C d(U_1 - U_2)/dt = I_1 - I_2`` (a perfect integrator
  while both voltages are in ``[0, R]``), and ``U_1 + U_2`` settles near ``R``, so
  ``dU_1/dt ~ I / (2 C)``: ``C = 1 / (2 k_i)`` for the gain ``k_i`` (mV/ms per nA).
* **differentiation** (``DifferentiatorNetwork``): the input drives a fast (``tau_fast``) and a
  slow (``tau_fast + k_d``) neuron through gain-1 transmission; the output subtracts the slow
  copy from the fast one. For a ramp of slope ``r`` the first-order lags differ by ``k_d r``,
  so ``U_out ~ k_d dU_in/dt`` (the output goes positive for rising inputs).

The half-centre oscillator is SNS-Toolbox's tutorial 8 design ("2 neuron oscillator", after the
CPG tuning rules of Szczecinski, Hunt & Quinn): two persistent-sodium neurons inhibiting each
other, with

* ``g_NaP = G_mem R / (m_inf(R) h_inf(R) (dE_NaP - R))``: a lone neuron at ``U = R`` with ``h``
  at steady state is at equilibrium (1.0485 uS with SNS-Toolbox's defaults);
* ``g_syn = (-G_mem delta + g_NaP m_inf(delta) h_inf(delta) (dE_NaP - delta))
  / (delta - dE_syn)``: the neuron inhibited by its fully active partner has its equilibrium
  at ``U = delta``. ``delta > 0`` lets the inhibited neuron's NaP current recover and release
  it (oscillation, the period set by ``tau_h_max`` and ``delta``); ``delta < 0`` holds it
  (one neuron stays active).

Every rule returns a :class:`SynapseDesign` (``g_max``, ``delta_e``, ``e_lo``, ``e_hi`` and a
description of what the synapse computes); the network builders return a :class:`Subnetwork`
whose ``network`` can be stepped with :mod:`locomotor.neural.sns`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from locomotor.neural.sns import DEFAULT_R_MV, SNSNetwork, SNSParams, gate_inf, sns_network
from locomotor.neural.validation import finite_float, positive_float

__all__ = [
    "DELTA_E_EXCITATORY_MV",
    "DELTA_E_INHIBITORY_MV",
    "DELTA_E_MODULATORY_MV",
    "Connection",
    "Subnetwork",
    "SynapseDesign",
    "addition_network",
    "cancellation_synapse",
    "differentiator_network",
    "division_network",
    "half_center_nap_conductance",
    "half_center_oscillator",
    "half_center_synapse_conductance",
    "integrator_network",
    "modulation_synapse",
    "multiplication_network",
    "subtraction_network",
    "subtraction_synapse",
    "transmission_network",
    "transmission_synapse",
]

DELTA_E_EXCITATORY_MV = 194.0
"""Default excitatory reversal potential relative to rest, mV: the value of the FSA addition
example (g = 0.115 uS for k = 1, R = 20 mV); a large value keeps transmission nearly linear."""
DELTA_E_INHIBITORY_MV = -40.0
"""Default inhibitory reversal potential relative to rest, mV (SNS-Toolbox's ``sub_del_e``)."""
DELTA_E_MODULATORY_MV = -1.0
"""Default reversal potential of the multiplication network's inverting synapses, mV."""


# --------------------------------------------------------------------------------------------
# Synapse rules
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SynapseDesign:
    """One designed graded synapse: what to build and what it computes.

    Attributes:
        g_max: Maximal conductance, uS (>= 0).
        delta_e: Reversal potential relative to rest, mV.
        e_lo: Presynaptic voltage where it starts to conduct, mV.
        e_hi: Presynaptic voltage where it saturates, mV (``e_lo + R``).
        function: What the synapse computes, in words (e.g. ``"transmission, gain 0.5"``).
    """

    g_max: float
    delta_e: float
    e_lo: float = 0.0
    e_hi: float = DEFAULT_R_MV
    function: str = ""

    def conductance(self, u_pre: float | np.ndarray) -> float | np.ndarray:
        """Synaptic conductance (uS) at presynaptic voltage ``u_pre`` (mV)."""
        return self.g_max * np.clip((u_pre - self.e_lo) / (self.e_hi - self.e_lo), 0.0, 1.0)


def _range(R: float) -> float:
    return positive_float("R", R, unit="mV")


def transmission_synapse(
    gain: float,
    *,
    delta_e: float | None = None,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
) -> SynapseDesign:
    """Signal transmission with gain ``k``: ``U_post = k R`` when ``U_pre = R``.

    ``g = k R G_mem / (dE - k R)`` (SNS-Toolbox's ``NonSpikingTransmissionSynapse`` for
    ``G_mem = 1``). For ``k < 0`` the synapse is inhibitory and drives ``U_post`` to ``k R < 0``.

    Args:
        gain: Gain ``k`` (nonzero).
        delta_e: Reversal potential relative to rest, mV, of the sign of ``gain`` with
            ``|delta_e| > |gain| R``; default :data:`DELTA_E_EXCITATORY_MV` for ``k > 0`` and
            :data:`DELTA_E_INHIBITORY_MV` for ``k < 0``.
        R: Operating range of neural activity, mV (> 0).
        g_mem: Membrane conductance of the postsynaptic neuron, uS (> 0).

    Returns:
        The synapse design.

    Raises:
        ValueError: On a zero gain, ``R <= 0``, ``g_mem <= 0`` or an unsuitable ``delta_e``.
    """
    gain = finite_float("gain", gain)
    R = _range(R)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    if gain == 0.0:
        raise ValueError("gain: expected a nonzero gain, got 0.0")
    if delta_e is None:
        delta_e = DELTA_E_EXCITATORY_MV if gain > 0.0 else DELTA_E_INHIBITORY_MV
    delta_e = finite_float("delta_e", delta_e)
    if not (
        math.copysign(1.0, delta_e) == math.copysign(1.0, gain) and abs(delta_e) > abs(gain) * R
    ):
        raise ValueError(
            f"delta_e: expected the sign of gain {gain!r} and |delta_e| > |gain| R = "
            f"{abs(gain) * R!r} mV, got {delta_e!r}"
        )
    g_max = gain * R * g_mem / (delta_e - gain * R)
    return SynapseDesign(g_max, delta_e, 0.0, R, f"transmission, gain {gain:g}")


def modulation_synapse(
    ratio: float,
    *,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
) -> SynapseDesign:
    """Signal modulation: at full presynaptic activity the postsynaptic voltage is scaled by c.

    Shunting (``dE = 0``) with ``g = G_mem (1/c - 1)`` (SNS-Toolbox's
    ``NonSpikingModulationSynapse`` for ``G_mem = 1``).

    Args:
        ratio: ``c = U_post(U_pre = R) / U_post(U_pre = 0)``, in (0, 1].
        R: Operating range, mV.
        g_mem: Membrane conductance of the postsynaptic neuron, uS.

    Returns:
        The synapse design.

    Raises:
        ValueError: On a ratio outside (0, 1], ``R <= 0`` or ``g_mem <= 0``.
    """
    ratio = finite_float("ratio", ratio)
    R = _range(R)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    if not 0.0 < ratio <= 1.0:
        raise ValueError(f"ratio: expected a value in (0, 1], got {ratio!r}")
    return SynapseDesign(g_mem * (1.0 / ratio - 1.0), 0.0, 0.0, R, f"modulation, ratio {ratio:g}")


def subtraction_synapse(
    excitatory: SynapseDesign,
    *,
    gain_ratio: float = 1.0,
    delta_e: float = DELTA_E_INHIBITORY_MV,
) -> SynapseDesign:
    """Inhibitory partner of an excitatory synapse for subtraction: ``g_- dE_- = -r g_+ dE_+``.

    Equal presynaptic voltages (for ``r = 1``) then cancel exactly in the numerator of the
    steady state (1), so the output is 0 whatever the common value.

    Args:
        excitatory: The minuend's synapse (``delta_e > 0``).
        gain_ratio: ``r = k_- / k_+``, > 0: the subtrahend's weight relative to the minuend's.
        delta_e: Reversal potential of the inhibitory synapse, mV (< 0).

    Returns:
        The inhibitory synapse design (same ``e_lo``/``e_hi`` as ``excitatory``).

    Raises:
        ValueError: On a non-excitatory ``excitatory``, ``gain_ratio <= 0`` or ``delta_e >= 0``.
    """
    if not (isinstance(excitatory, SynapseDesign) and excitatory.delta_e > 0.0):
        raise ValueError(
            f"excitatory: expected a SynapseDesign with delta_e > 0, got {excitatory!r}"
        )
    gain_ratio = positive_float("gain_ratio", gain_ratio)
    delta_e = finite_float("delta_e", delta_e)
    if not delta_e < 0.0:
        raise ValueError(f"delta_e: expected a value < 0 (inhibitory), got {delta_e!r}")
    g_max = -gain_ratio * excitatory.g_max * excitatory.delta_e / delta_e
    return SynapseDesign(
        g_max, delta_e, excitatory.e_lo, excitatory.e_hi, f"subtraction, weight {gain_ratio:g}"
    )


def cancellation_synapse(
    *,
    delta_e: float = DELTA_E_MODULATORY_MV,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
) -> SynapseDesign:
    """Inhibition that, fully active, cancels a current ``R G_mem``: ``g = -R G_mem / dE``.

    Used by the multiplication network (an interneuron with bias ``R G_mem`` is silenced by a
    full-range input) and the integrator (mutual inhibition of two biased neurons).

    Args:
        delta_e: Reversal potential relative to rest, mV (< 0).
        R: Operating range, mV.
        g_mem: Membrane conductance of the postsynaptic neuron, uS.

    Returns:
        The synapse design.

    Raises:
        ValueError: On ``delta_e >= 0``, ``R <= 0`` or ``g_mem <= 0``.
    """
    delta_e = finite_float("delta_e", delta_e)
    R = _range(R)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    if not delta_e < 0.0:
        raise ValueError(f"delta_e: expected a value < 0 (inhibitory), got {delta_e!r}")
    return SynapseDesign(-R * g_mem / delta_e, delta_e, 0.0, R, "cancels a current R G_mem")


# --------------------------------------------------------------------------------------------
# Subnetworks
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Connection:
    """A designed synapse between two neurons of a subnetwork (indices into its neurons).

    Attributes:
        pre: Presynaptic neuron.
        post: Postsynaptic neuron.
        synapse: The design.
    """

    pre: int
    post: int
    synapse: SynapseDesign


@dataclass(frozen=True, eq=False)
class Subnetwork:
    """A functional subnetwork: named neurons, designed synapses and the SNS network.

    Drive an input neuron ``i`` to a voltage ``U`` with the applied current ``U g_mem[i]``
    (its steady state when nothing else drives it); read the output neuron's voltage.

    Attributes:
        names: Name of each neuron.
        neurons: Neuron parameters (one per name).
        connections: The designed synapses.
        inputs: Indices of the input neurons (held at the input voltages; see
            :meth:`input_current`).
        output: Index of the output neuron.
        R: Operating range the design assumes, mV.
        network: The network to step (built from the above).
    """

    names: tuple[str, ...]
    neurons: SNSParams
    connections: tuple[Connection, ...]
    inputs: tuple[int, ...]
    output: int
    R: float
    network: SNSNetwork = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pre = np.array([c.pre for c in self.connections], dtype=np.int64)
        post = np.array([c.post for c in self.connections], dtype=np.int64)
        syn = [c.synapse for c in self.connections]
        network = sns_network(
            self.neurons,
            pre,
            post,
            [s.g_max for s in syn],
            [s.delta_e for s in syn],
            e_lo=[s.e_lo for s in syn],
            e_hi=[s.e_hi for s in syn],
        )
        object.__setattr__(self, "network", network)

    def index(self, name: str) -> int:
        """Index of the neuron called ``name``.

        Raises:
            ValueError: If there is no such neuron.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"name: expected one of {list(self.names)}, got {name!r}") from None

    def input_current(self, voltages: Sequence[float] | np.ndarray) -> np.ndarray:
        """(..., n) applied current that holds the input neurons at ``voltages`` (mV).

        Args:
            voltages: (..., n_inputs) desired input voltages.

        Returns:
            Currents ``U g_mem`` on the input neurons, 0 elsewhere.
        """
        voltages = np.asarray(voltages, dtype=np.float64)
        current = np.zeros((*voltages.shape[:-1], self.neurons.n_neurons))
        for column, neuron in enumerate(self.inputs):
            current[..., neuron] = voltages[..., column] * self.neurons.g_mem[neuron]
        return current


def _plain_neurons(n: int, c_mem: float | Sequence[float], g_mem: float, bias=0.0) -> SNSParams:
    return SNSParams(c_mem=c_mem, g_mem=g_mem, bias=bias, n_neurons=n)


def _two_input_network(
    names: tuple[str, str, str],
    first: SynapseDesign,
    second: SynapseDesign,
    R: float,
    c_mem: float,
    g_mem: float,
) -> Subnetwork:
    """Inputs 0 and 1 onto output 2 through ``first`` and ``second``: plain neurons."""
    return Subnetwork(
        names,
        _plain_neurons(3, c_mem, g_mem),
        (Connection(0, 2, first), Connection(1, 2, second)),
        (0, 1),
        2,
        R,
    )


def transmission_network(
    gain: float,
    *,
    delta_e: float | None = None,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_out ~ k U_in``: one transmission synapse (neurons ``input``, ``output``).

    Args:
        gain: Gain ``k``.
        delta_e: Reversal potential, mV (default by the sign of ``gain``).
        R: Operating range, mV.
        c_mem: Membrane capacitance of both neurons, nF.
        g_mem: Membrane conductance of both neurons, uS.

    Returns:
        The subnetwork.
    """
    synapse = transmission_synapse(gain, delta_e=delta_e, R=R, g_mem=g_mem)
    return Subnetwork(
        ("input", "output"),
        _plain_neurons(2, c_mem, g_mem),
        (Connection(0, 1, synapse),),
        (0,),
        1,
        float(R),
    )


def addition_network(
    gains: Sequence[float] = (1.0, 1.0),
    *,
    delta_e_excitatory: float = DELTA_E_EXCITATORY_MV,
    delta_e_inhibitory: float = DELTA_E_INHIBITORY_MV,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_sum ~ sum_i k_i U_i``: one transmission synapse per input (SNS ``AdditionNetwork``).

    Neurons ``input_0`` ... ``input_{m-1}``, ``sum``. A negative gain gets an inhibitory
    transmission synapse, as in SNS-Toolbox; for an exact cancellation of equal inputs use
    :func:`subtraction_network`.

    Args:
        gains: Gain of each input (nonzero).
        delta_e_excitatory: Reversal potential of positive-gain synapses, mV.
        delta_e_inhibitory: Reversal potential of negative-gain synapses, mV.
        R: Operating range, mV.
        c_mem: Membrane capacitance, nF.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.

    Raises:
        ValueError: On no gains or a gain the rule cannot realise.
    """
    gains = [finite_float(f"gains[{i}]", k) for i, k in enumerate(gains)]
    if not gains:
        raise ValueError("gains: expected at least one gain, got none")
    n_in = len(gains)
    connections = tuple(
        Connection(
            i,
            n_in,
            transmission_synapse(
                k,
                delta_e=delta_e_excitatory if k > 0.0 else delta_e_inhibitory,
                R=R,
                g_mem=g_mem,
            ),
        )
        for i, k in enumerate(gains)
    )
    names = (*(f"input_{i}" for i in range(n_in)), "sum")
    return Subnetwork(
        names, _plain_neurons(n_in + 1, c_mem, g_mem), connections, tuple(range(n_in)), n_in, R
    )


def subtraction_network(
    gain: float = 1.0,
    *,
    gain_minus: float | None = None,
    delta_e_excitatory: float = DELTA_E_EXCITATORY_MV,
    delta_e_inhibitory: float = DELTA_E_INHIBITORY_MV,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_difference ~ k U_plus - k_minus U_minus`` (neurons ``plus``, ``minus``, ``difference``).

    Args:
        gain: Gain ``k`` of the minuend (> 0).
        gain_minus: Gain of the subtrahend (> 0); default ``gain``.
        delta_e_excitatory: Reversal potential of the minuend's synapse, mV.
        delta_e_inhibitory: Reversal potential of the subtrahend's synapse, mV.
        R: Operating range, mV.
        c_mem: Membrane capacitance, nF.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.
    """
    gain = positive_float("gain", gain)
    gain_minus = gain if gain_minus is None else positive_float("gain_minus", gain_minus)
    plus = transmission_synapse(gain, delta_e=delta_e_excitatory, R=R, g_mem=g_mem)
    minus = subtraction_synapse(plus, gain_ratio=gain_minus / gain, delta_e=delta_e_inhibitory)
    return _two_input_network(("plus", "minus", "difference"), plus, minus, R, c_mem, g_mem)


def division_network(
    ratio: float,
    gain: float = 1.0,
    *,
    delta_e: float = DELTA_E_EXCITATORY_MV,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_quotient ~ k U_dividend / (1 + (1/c - 1) U_divisor / R)`` (SNS ``DivisionNetwork``).

    Neurons ``dividend``, ``divisor``, ``quotient``: transmission from the dividend, modulation
    (ratio ``c``) from the divisor.

    Args:
        ratio: Modulation ratio ``c`` in (0, 1]: the quotient at ``U_divisor = R`` relative to
            that at 0.
        gain: Transmission gain ``k`` (> 0).
        delta_e: Reversal potential of the transmission synapse, mV.
        R: Operating range, mV.
        c_mem: Membrane capacitance, nF.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.
    """
    gain = positive_float("gain", gain)
    transmit = transmission_synapse(gain, delta_e=delta_e, R=R, g_mem=g_mem)
    modulate = modulation_synapse(ratio, R=R, g_mem=g_mem)
    return _two_input_network(
        ("dividend", "divisor", "quotient"), transmit, modulate, R, c_mem, g_mem
    )


def multiplication_network(
    *,
    delta_e: float = DELTA_E_EXCITATORY_MV,
    delta_e_modulatory: float = DELTA_E_MODULATORY_MV,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_product ~ U_a U_b / R`` (neurons ``a``, ``b``, ``inverter``, ``product``).

    ``a`` excites ``product`` by gain-1 transmission. ``inverter`` has the bias ``R g_mem`` (it
    rests at ``R``); ``b`` inhibits it and it inhibits ``product``, both through
    :func:`cancellation_synapse` (``g = -R g_mem / delta_e_modulatory``). At ``U_b = R`` the
    inverter is silent and ``product`` transmits ``U_a``; at ``U_b = 0`` the inverter shunts
    ``product`` to about 0. (SNS-Toolbox's ``MultiplicationNetwork`` has the same synapses but
    no bias on its interneuron, which then never activates; the bias is what makes it multiply.)

    Args:
        delta_e: Reversal potential of the transmission synapse, mV.
        delta_e_modulatory: Reversal potential of the two inverting synapses, mV (< 0, small).
        R: Operating range, mV.
        c_mem: Membrane capacitance, nF.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.
    """
    R = _range(R)
    transmit = transmission_synapse(1.0, delta_e=delta_e, R=R, g_mem=g_mem)
    invert = cancellation_synapse(delta_e=delta_e_modulatory, R=R, g_mem=g_mem)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    neurons = _plain_neurons(4, c_mem, g_mem, bias=np.array([0.0, 0.0, R * g_mem, 0.0]))
    return Subnetwork(
        ("a", "b", "inverter", "product"),
        neurons,
        (Connection(0, 3, transmit), Connection(1, 2, invert), Connection(2, 3, invert)),
        (0, 1),
        3,
        R,
    )


def integrator_network(
    gain: float = 0.1,
    *,
    delta_e: float = DELTA_E_INHIBITORY_MV,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``dU_integral/dt ~ k_i I`` for a current ``I`` (nA) applied to ``integral``.

    Neurons ``integral`` and ``partner``, both with bias ``R g_mem`` and capacitance
    ``C = 1 / (2 k_i)``, inhibit each other through :func:`cancellation_synapse` with
    ``delta_e`` (SNS-Toolbox's ``IntegratorNetwork``). Exactly,
    ``C d(U_integral - U_partner)/dt = I_integral - I_partner`` while both are in ``[0, R]``.
    The signal is a current applied to ``integral`` (not a voltage held on an input neuron),
    so ``inputs`` is empty; ``integral`` is the output. Start from the resting equilibrium
    (both voltages equal, about ``R/2``) so that the integral can move both ways.

    Args:
        gain: Integration gain ``k_i``, mV/ms per nA (> 0).
        delta_e: Reversal potential of the mutual inhibition, mV (< 0).
        R: Operating range, mV.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.
    """
    gain = positive_float("gain", gain)
    R = _range(R)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    inhibit = cancellation_synapse(delta_e=delta_e, R=R, g_mem=g_mem)
    inhibit = SynapseDesign(
        inhibit.g_max,
        inhibit.delta_e,
        inhibit.e_lo,
        inhibit.e_hi,
        "mutual inhibition: cancels the partner's leak",
    )
    neurons = _plain_neurons(2, 1.0 / (2.0 * gain), g_mem, bias=R * g_mem)
    return Subnetwork(
        ("integral", "partner"),
        neurons,
        (Connection(1, 0, inhibit), Connection(0, 1, inhibit)),
        (),
        0,
        R,
    )


def differentiator_network(
    gain_ms: float,
    *,
    tau_fast_ms: float = 1.0,
    delta_e_excitatory: float = DELTA_E_EXCITATORY_MV,
    delta_e_inhibitory: float = DELTA_E_INHIBITORY_MV,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
) -> Subnetwork:
    """``U_derivative ~ k_d dU_input/dt`` (neurons ``input``, ``fast``, ``slow``, ``derivative``).

    ``input`` drives ``fast`` (time constant ``tau_fast``) and ``slow`` (``tau_fast + k_d``)
    through gain-1 transmission; ``derivative`` (``tau_fast``) subtracts ``slow`` from ``fast``
    (:func:`subtraction_synapse`). SNS-Toolbox's ``DifferentiatorNetwork`` is the same circuit
    with ``k_d = R / slew_rate``.

    Args:
        gain_ms: Differentiation gain ``k_d``, ms (> 0): output mV per mV/ms of input slope.
        tau_fast_ms: Membrane time constant of the fast neurons, ms.
        delta_e_excitatory: Reversal potential of the excitatory synapses, mV.
        delta_e_inhibitory: Reversal potential of the subtracting synapse, mV.
        R: Operating range, mV.
        g_mem: Membrane conductance, uS.

    Returns:
        The subnetwork.
    """
    gain_ms = positive_float("gain_ms", gain_ms, unit="ms")
    tau_fast_ms = positive_float("tau_fast_ms", tau_fast_ms, unit="ms")
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    transmit = transmission_synapse(1.0, delta_e=delta_e_excitatory, R=R, g_mem=g_mem)
    subtract = subtraction_synapse(transmit, delta_e=delta_e_inhibitory)
    c_fast = tau_fast_ms * g_mem
    neurons = _plain_neurons(4, [c_fast, c_fast, (tau_fast_ms + gain_ms) * g_mem, c_fast], g_mem)
    return Subnetwork(
        ("input", "fast", "slow", "derivative"),
        neurons,
        (
            Connection(0, 1, transmit),
            Connection(0, 2, transmit),
            Connection(1, 3, transmit),
            Connection(2, 3, subtract),
        ),
        (0,),
        3,
        float(R),
    )


# --------------------------------------------------------------------------------------------
# Half-centre CPG
# --------------------------------------------------------------------------------------------


def half_center_nap_conductance(
    *,
    R: float = DEFAULT_R_MV,
    g_mem: float = 1.0,
    e_nap: float = 110.0,
    k_m: float = 1.0,
    slope_m: float = 0.05,
    e_m: float = 20.0,
    k_h: float = 0.5,
    slope_h: float = -0.05,
    e_h: float = 0.0,
) -> float:
    """``g_NaP = G_mem R / (m_inf(R) h_inf(R) (dE_NaP - R))``: a lone neuron rests at ``R``.

    Args:
        R: Operating range, mV.
        g_mem: Membrane conductance, uS.
        e_nap: Sodium reversal potential relative to rest, mV (> R).
        k_m: Scale of ``m_inf``.
        slope_m: Slope of ``m_inf``, 1/mV.
        e_m: Midpoint of ``m_inf``, mV.
        k_h: Scale of ``h_inf``.
        slope_h: Slope of ``h_inf``, 1/mV.
        e_h: Midpoint of ``h_inf``, mV.

    Returns:
        The conductance, uS (1.0485 with the defaults, SNS-Toolbox's default ``g_ion``).

    Raises:
        ValueError: On ``R <= 0``, ``g_mem <= 0`` or ``e_nap <= R``.
    """
    R = _range(R)
    g_mem = positive_float("g_mem", g_mem, unit="uS")
    e_nap = finite_float("e_nap", e_nap)
    if not e_nap > R:
        raise ValueError(f"e_nap: expected a value > R = {R!r} mV, got {e_nap!r}")
    m = gate_inf(R, k_m, slope_m, e_m)
    h = gate_inf(R, k_h, slope_h, e_h)
    return float(g_mem * R / (m * h * (e_nap - R)))


def half_center_synapse_conductance(
    delta: float,
    g_nap: float,
    *,
    delta_e_syn: float = DELTA_E_INHIBITORY_MV,
    g_mem: float = 1.0,
    e_nap: float = 110.0,
    k_m: float = 1.0,
    slope_m: float = 0.05,
    e_m: float = 20.0,
    k_h: float = 0.5,
    slope_h: float = -0.05,
    e_h: float = 0.0,
) -> float:
    """Mutual inhibition that holds the inhibited neuron's equilibrium at ``U = delta``.

    ``g_syn = (-G_mem delta + g_NaP m_inf(delta) h_inf(delta) (dE_NaP - delta))
    / (delta - dE_syn)`` (SNS-Toolbox tutorial 8, for ``G_mem = 1``).

    Args:
        delta: Equilibrium of the inhibited neuron, mV (> 0 for an oscillation).
        g_nap: NaP conductance of the neurons, uS.
        delta_e_syn: Reversal potential of the inhibition relative to rest, mV (< delta).
        g_mem: Membrane conductance, uS.
        e_nap: Sodium reversal potential relative to rest, mV.
        k_m: Scale of ``m_inf``.
        slope_m: Slope of ``m_inf``, 1/mV.
        e_m: Midpoint of ``m_inf``, mV.
        k_h: Scale of ``h_inf``.
        slope_h: Slope of ``h_inf``, 1/mV.
        e_h: Midpoint of ``h_inf``, mV.

    Returns:
        The conductance, uS.

    Raises:
        ValueError: If ``delta_e_syn >= delta`` or the result is negative.
    """
    delta = finite_float("delta", delta)
    delta_e_syn = finite_float("delta_e_syn", delta_e_syn)
    if not delta_e_syn < delta:
        raise ValueError(
            f"delta_e_syn: expected a value < delta = {delta!r} mV, got {delta_e_syn!r}"
        )
    mh = gate_inf(delta, k_m, slope_m, e_m) * gate_inf(delta, k_h, slope_h, e_h)
    g_syn = float((-g_mem * delta + g_nap * mh * (e_nap - delta)) / (delta - delta_e_syn))
    if not g_syn >= 0.0:
        raise ValueError(
            f"delta: expected a value that the NaP current can hold against the leak "
            f"(g_syn >= 0), got {delta!r} (g_syn = {g_syn!r})"
        )
    return g_syn


def half_center_oscillator(
    delta: float = 0.1,
    tau_h_max: float = 300.0,
    *,
    delta_e_syn: float = DELTA_E_INHIBITORY_MV,
    R: float = DEFAULT_R_MV,
    c_mem: float = 5.0,
    g_mem: float = 1.0,
    e_nap: float = 110.0,
    k_m: float = 1.0,
    slope_m: float = 0.05,
    e_m: float = 20.0,
    k_h: float = 0.5,
    slope_h: float = -0.05,
    e_h: float = 0.0,
) -> Subnetwork:
    """Two NaP neurons with mutual inhibition (neurons ``hc_0``, ``hc_1``; SNS tutorial 8).

    ``g_nap`` from :func:`half_center_nap_conductance`, the inhibition from
    :func:`half_center_synapse_conductance` (``e_lo = 0``, ``e_hi = R``). The defaults are the
    tutorial's (``C = 5 nF``, ``S = 0.05 /mV``, ``dE_NaP = 110 mV``, ``dE_m = 20 mV``,
    ``dE_h = 0``, ``k_h = 0.5``, ``tau_h_max = 300 ms``), except ``delta_e_syn``: the tutorial
    uses ``E_in - R = -120 mV``; the default here is ``E_in - E_rest = -40 mV`` for
    ``E_in = -100``, ``E_rest = -60 mV``. Both oscillate. Start it from an asymmetric state
    (or a brief current pulse into one neuron): the symmetric state is an unstable equilibrium.

    Args:
        delta: Equilibrium of the inhibited neuron, mV (> 0 for an oscillation).
        tau_h_max: NaP inactivation time-constant scale, ms (sets the period).
        delta_e_syn: Reversal potential of the inhibition relative to rest, mV.
        R: Operating range, mV.
        c_mem: Membrane capacitance, nF.
        g_mem: Membrane conductance, uS.
        e_nap: Sodium reversal potential relative to rest, mV.
        k_m: Scale of ``m_inf``.
        slope_m: Slope of ``m_inf``, 1/mV.
        e_m: Midpoint of ``m_inf``, mV.
        k_h: Scale of ``h_inf``.
        slope_h: Slope of ``h_inf``, 1/mV.
        e_h: Midpoint of ``h_inf``, mV.

    Returns:
        The subnetwork (``inputs`` both neurons, ``output`` ``hc_0``).
    """
    gates = {
        "e_nap": e_nap,
        "k_m": k_m,
        "slope_m": slope_m,
        "e_m": e_m,
        "k_h": k_h,
        "slope_h": slope_h,
        "e_h": e_h,
    }
    R = _range(R)
    tau_h_max = positive_float("tau_h_max", tau_h_max, unit="ms")
    g_nap = half_center_nap_conductance(R=R, g_mem=g_mem, **gates)
    g_syn = half_center_synapse_conductance(
        delta, g_nap, delta_e_syn=delta_e_syn, g_mem=g_mem, **gates
    )
    inhibit = SynapseDesign(
        g_syn, float(delta_e_syn), 0.0, R, f"half-centre inhibition, delta {delta:g}"
    )
    neurons = SNSParams(
        c_mem=c_mem, g_mem=g_mem, g_nap=g_nap, tau_h_max=tau_h_max, n_neurons=2, **gates
    )
    return Subnetwork(
        ("hc_0", "hc_1"),
        neurons,
        (Connection(0, 1, inhibit), Connection(1, 0, inhibit)),
        (0, 1),
        0,
        R,
    )
