"""Build a synthetic-nervous-system network from named neurons and designed synapses.

A controller with hundreds of non-spiking neurons is easiest to read as a wiring list:
"the swing NSI of the left front ThC excites its extensor motor neuron, gain 0.5". The
:class:`NetworkBuilder` keeps exactly that list (every synapse with the
:class:`~locomotor.neural.subnetworks.SynapseDesign` that says what it computes), resolves
names to indices once, and builds one :class:`~locomotor.neural.sns.SNSNetwork` to step.

Each neuron's capacitance is raised, where needed, so that the explicit Euler step of the
given ``dt`` stays stable: a neuron's fastest time constant is ``C / (G_mem + sum g_max)``,
and Euler needs it above ``dt / 2``; the builder keeps it at least ``dt`` (no overshoot).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locomotor.neural.sns import SNSNetwork, SNSParams, sns_network
from locomotor.neural.subnetworks import SynapseDesign

_NEURON_FIELDS = ("c_mem", "g_mem", "bias", "g_nap", "e_nap", "k_m", "slope_m", "e_m", "k_h",
                  "slope_h", "e_h", "tau_h_max")
_DEFAULTS = {"c_mem": 5.0, "g_mem": 1.0, "bias": 0.0, "g_nap": 0.0, "e_nap": 110.0,
             "k_m": 1.0, "slope_m": 0.05, "e_m": 20.0, "k_h": 0.5, "slope_h": -0.05,
             "e_h": 0.0, "tau_h_max": 300.0}


@dataclass(frozen=True)
class Wire:
    """One synapse of a built network, by neuron name.

    Attributes:
        pre: Presynaptic neuron.
        post: Postsynaptic neuron.
        synapse: Its design (conductance, reversal potential, what it computes).
    """

    pre: str
    post: str
    synapse: SynapseDesign


class NetworkBuilder:
    """Named neurons and designed synapses, built into one SNS network.

    Attributes:
        names: Neuron names in index order.
        wires: Every synapse added, in order.
    """

    def __init__(self) -> None:
        self.names: list[str] = []
        self.wires: list[Wire] = []
        self._index: dict[str, int] = {}
        self._fields: list[dict[str, float]] = []

    def neuron(self, name: str, **fields: float) -> int:
        """Add a neuron; ``fields`` are :class:`SNSParams` fields (defaults: SNS-Toolbox's).

        Returns:
            Its index.

        Raises:
            ValueError: On a repeated name or an unknown field.
        """
        if name in self._index:
            raise ValueError(f"name: neuron {name!r} already exists")
        unknown = set(fields) - set(_NEURON_FIELDS)
        if unknown:
            raise ValueError(f"fields: expected SNSParams fields, got {sorted(unknown)}")
        self._index[name] = len(self.names)
        self.names.append(name)
        self._fields.append({**_DEFAULTS, **{k: float(v) for k, v in fields.items()}})
        return self._index[name]

    def index(self, name: str) -> int:
        """Index of neuron ``name``.

        Raises:
            ValueError: If there is none.
        """
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(f"name: no neuron called {name!r}") from None

    def connect(self, pre: str, post: str, synapse: SynapseDesign) -> None:
        """Add the synapse ``pre -> post`` (both must exist)."""
        self.index(pre)
        self.index(post)
        if not isinstance(synapse, SynapseDesign):
            raise ValueError(f"synapse: expected a SynapseDesign, got {synapse!r}")
        self.wires.append(Wire(pre, post, synapse))

    def build(self, dt_ms: float) -> SNSNetwork:
        """The network, capacitances raised so the Euler step ``dt_ms`` stays stable."""
        n = len(self.names)
        table = {name: np.array([f[name] for f in self._fields]) for name in _NEURON_FIELDS}
        pre = np.array([self._index[w.pre] for w in self.wires], dtype=np.int64)
        post = np.array([self._index[w.post] for w in self.wires], dtype=np.int64)
        g = np.array([w.synapse.g_max for w in self.wires])
        # The NaP channel's conductance is bounded by g_nap (m, h <= 1, k_m k_h scale them).
        total = table["g_mem"] + table["g_nap"] * table["k_m"] * table["k_h"]
        np.add.at(total, post, g)
        table["c_mem"] = np.maximum(table["c_mem"], dt_ms * total)
        neurons = SNSParams(n_neurons=n, **table)
        return sns_network(
            neurons, pre, post, g, [w.synapse.delta_e for w in self.wires],
            e_lo=[w.synapse.e_lo for w in self.wires], e_hi=[w.synapse.e_hi for w in self.wires],
        )

    def describe(self) -> list[str]:
        """One line per synapse: ``pre -> post: function (g_max uS, dE mV)``."""
        return [f"{w.pre} -> {w.post}: {w.synapse.function} "
                f"(g_max {w.synapse.g_max:.4g} uS, dE {w.synapse.delta_e:g} mV)"
                for w in self.wires]
