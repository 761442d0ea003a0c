"""The Drosophibot walker's leg networks: non-spiking neurons, graded synapses.

Per leg, ten neurons (SPEC A3, :mod:`locomotor.neural.sns`):

* ``St`` / ``Sw``: the stance / swing decision, two tonically driven neurons inhibiting
  each other (a flip-flop: one holds the other down, either can win);
* ``PEP`` / ``AEP``: PEP-reached and AEP-reached, driven by the ThC proprioceptors past
  their thresholds (inputs); PEP excites ``Sw`` and inhibits ``St``, AEP the reverse;
* six motor neurons, one antagonistic pair per joint (ThC protractor / retractor, CTr
  levator / depressor, FTi extensor / flexor). Each pair gets a tonic drive (sets the
  joint's speed through the servo mapping) and, from ``St`` and ``Sw``, the excitation of
  the half that moves the joint the way it goes in that phase (sets the angle).

Which half of a pair each phase excites is the reflex sign: it depends on the leg and the
descending commands (ThC retracts in stance to walk forward, protracts to walk backward;
the FTi flexes in stance on the front legs and extends on the middle and hind legs). The
sensory inputs (proprioceptors, the CTr reflex, load and the Cruse rules) enter as applied
currents computed by :mod:`locomotor.control.sns.walker`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locomotor.neural.sns import SNSNetwork, SNSParams, sns_network
from locomotor.neural.subnetworks import transmission_synapse

NEURONS = ("St", "Sw", "PEP", "AEP", "ThC+", "ThC-", "CTr+", "CTr-", "FTi+", "FTi-")
ST, SW, PEP, AEP, THC_P, THC_N, CTR_P, CTR_N, FTI_P, FTI_N = range(len(NEURONS))
N_PER_LEG = len(NEURONS)
N_LEGS = 6
R_MV = 20.0


@dataclass(frozen=True)
class LegDesign:
    """How strongly each phase drives each motor neuron, per leg (mV at full activation).

    Attributes:
        stance_drive: (6, 6) voltage each motor neuron reaches from ``St`` alone, mV,
            columns in the order ThC+, ThC-, CTr+, CTr-, FTi+, FTi-.
        swing_drive: (6, 6) the same from ``Sw``.
    """

    stance_drive: np.ndarray
    swing_drive: np.ndarray


def build_network(design: LegDesign, c_mem: float = 5.0) -> SNSNetwork:
    """The six leg networks as one population (leg-major, :data:`NEURONS` per leg).

    Args:
        design: Phase drives of the motor neurons.
        c_mem: Membrane capacitance of every neuron, nF (time constant ``c_mem`` ms at 1 uS).

    Returns:
        The network; bias currents are applied by the walker.
    """
    pre, post, g, de = [], [], [], []

    def connect(a: int, b: int, gain: float) -> None:
        synapse = transmission_synapse(gain, R=R_MV)
        pre.append(a)
        post.append(b)
        g.append(synapse.g_max)
        de.append(synapse.delta_e)

    for leg in range(N_LEGS):
        base = leg * N_PER_LEG
        # The flip-flop: each half, when fully active, holds the other below rest.
        connect(base + ST, base + SW, -1.0)
        connect(base + SW, base + ST, -1.0)
        # PEP reached: swing; AEP reached: stance.
        connect(base + PEP, base + SW, 0.9)
        connect(base + PEP, base + ST, -1.0)
        connect(base + AEP, base + ST, 0.9)
        connect(base + AEP, base + SW, -1.0)
        for motor in range(6):
            for phase, drive in ((ST, design.stance_drive), (SW, design.swing_drive)):
                gain = drive[leg, motor] / R_MV
                if gain != 0.0:
                    connect(base + phase, base + THC_P + motor, gain)
    neurons = SNSParams(c_mem=c_mem, g_mem=1.0, n_neurons=N_LEGS * N_PER_LEG)
    return sns_network(neurons, np.array(pre), np.array(post), np.array(g), np.array(de))
