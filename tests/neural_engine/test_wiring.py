"""NetworkBuilder: named neurons and designed synapses built into one SNS network."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.neural import sns
from locomotor.neural.subnetworks import SynapseDesign, transmission_synapse
from locomotor.neural.wiring import NetworkBuilder


def _chain() -> NetworkBuilder:
    b = NetworkBuilder()
    b.neuron("in")
    b.neuron("out", bias=1.0)
    b.connect("in", "out", transmission_synapse(0.5))
    return b


def test_the_built_network_computes_what_the_designs_say():
    b = _chain()
    network = b.build(1.0)
    assert b.names == ["in", "out"] and b.index("out") == 1
    state = sns.initial_state(network)
    current = np.array([20.0, 0.0])
    for _ in range(500):
        sns.step_inplace(network, state, current, 1.0)
    # Transmission gain 0.5 at full input, plus the bias through the shunted membrane.
    synapse = transmission_synapse(0.5)
    expected = (1.0 + synapse.g_max * synapse.delta_e) / (1.0 + synapse.g_max)
    np.testing.assert_allclose(state.u, [20.0, expected], rtol=1e-9)
    assert b.describe() == [
        f"in -> out: transmission, gain 0.5 (g_max {synapse.g_max:.4g} uS, dE "
        f"{synapse.delta_e:g} mV)"
    ]


def test_capacitance_is_raised_only_where_the_euler_step_needs_it():
    b = NetworkBuilder()
    b.neuron("a")
    b.neuron("b")
    b.connect("a", "b", SynapseDesign(20.0, -40.0, 0.0, 20.0, "strong inhibition"))
    network = b.build(1.0)
    np.testing.assert_allclose(network.neurons.c_mem, [5.0, 21.0])  # dt (g_mem + g)
    # With it the strongly driven neuron settles without oscillating.
    state = sns.initial_state(network)
    u_b = []
    for _ in range(200):
        sns.step_inplace(network, state, np.array([20.0, 0.0]), 1.0)
        u_b.append(state.u[1])
    assert np.all(np.diff(u_b) <= 1e-12)


def test_bad_names_and_fields_are_refused():
    b = _chain()
    with pytest.raises(ValueError, match="neuron 'in' already exists"):
        b.neuron("in")
    with pytest.raises(ValueError, match="no neuron called 'missing'"):
        b.connect("in", "missing", transmission_synapse(1.0))
    with pytest.raises(ValueError, match="expected SNSParams fields"):
        b.neuron("c", tau=3.0)
    with pytest.raises(ValueError, match="expected a SynapseDesign"):
        b.connect("in", "out", 0.5)
