"""The few synapse designs the Drosophibot walker's network is wired from.

Each returns a :class:`~locomotor.neural.subnetworks.SynapseDesign` whose ``function`` says
what it computes, so :meth:`NetworkBuilder.describe` reads as a wiring diagram. All assume
the network range ``R`` (20 mV), a postsynaptic leak of 1 uS and presynaptic activity
coded over ``[0, R]``.
"""

from __future__ import annotations

from locomotor.neural.subnetworks import (
    DELTA_E_EXCITATORY_MV,
    DELTA_E_INHIBITORY_MV,
    SynapseDesign,
    subtraction_synapse,
    transmission_synapse,
)

R_MV = 20.0
HALF_R = 0.5 * R_MV
GATE_G_US = 5.0  # a fully active gate outweighs every excitatory drive the network uses


def excite(gain: float, what: str) -> SynapseDesign:
    """Transmission with gain ``gain`` > 0 (``U_post = gain R`` at ``U_pre = R``, alone)."""
    design = transmission_synapse(gain, R=R_MV)
    return SynapseDesign(design.g_max, design.delta_e, 0.0, R_MV, f"{what}, gain {gain:g}")


def gate(what: str, g_max: float = GATE_G_US) -> SynapseDesign:
    """Inhibition that silences its target while the presynaptic neuron is active."""
    return SynapseDesign(g_max, DELTA_E_INHIBITORY_MV, 0.0, R_MV, f"gate: {what}")


def comparator(g_max: float, what: str) -> tuple[SynapseDesign, SynapseDesign]:
    """(excitatory, inhibitory) pair whose target is 0 when both inputs are equal.

    The subtraction rule (``g_- dE_- = -g_+ dE_+``) makes the target's steady state
    proportional to ``U_plus - U_minus`` (rectified by the target's own threshold at rest),
    so the target turns on exactly where the two inputs cross: a "reached" detector.
    """
    plus = SynapseDesign(g_max, DELTA_E_EXCITATORY_MV, 0.0, R_MV, f"{what} (+)")
    minus = subtraction_synapse(plus)
    return plus, SynapseDesign(minus.g_max, minus.delta_e, 0.0, R_MV, f"{what} (-)")


def offset_shift(shift_mv: float, what: str) -> SynapseDesign:
    """Moves a neuron biased to ``R / 2`` by ``shift_mv`` when the presynaptic is fully active.

    Steady state ``(R/2 + g dE) / (1 + g) = R/2 + shift``, so ``g = shift / (dE - R/2 - shift)``
    (excitatory for a positive shift, inhibitory for a negative one). Two such inputs add
    approximately (shunting makes the sum slightly sublinear).
    """
    target = HALF_R + shift_mv
    if shift_mv > 0:
        e = DELTA_E_EXCITATORY_MV
        return SynapseDesign(shift_mv / (e - target), e, 0.0, R_MV, f"{what}, {shift_mv:+.3g} mV")
    e = DELTA_E_INHIBITORY_MV
    return SynapseDesign(-shift_mv / (target - e), e, 0.0, R_MV, f"{what}, {shift_mv:+.3g} mV")
