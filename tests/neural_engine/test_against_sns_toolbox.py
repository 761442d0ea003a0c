"""The SNS engine against SNS-Toolbox's numpy backend running the same network.

Both are built from one parameter set (an :class:`~locomotor.neural.sns.SNSNetwork`, converted
neuron by neuron and synapse by synapse into an SNS-Toolbox ``Network`` with one input and one
output per neuron) and run with forward Euler at the same ``dt`` and the same applied currents.
SNS-Toolbox 1.5.2's ``SNS_Numpy.forward`` updates, from the previous voltages: graded synaptic
conductances, then the NaP inactivation ``h``, then the voltage with the *new* ``h``; the
engine's ``"euler"`` does the same, so the traces agree to rounding (the sums run in another
order): measured, at most 1.3e-13 of the trace's largest magnitude (4e-12 mV on the 32 mV
traces of the NaP half-centre network after 6,000 steps; about 1e-16 to 1e-15 on the designed
subnetworks). The tests require 1e-10 of that magnitude plus 1e-10 relative.

Two documented differences of SNS-Toolbox are compensated for in the conversion, and each has a
test showing that it matters:

* its time factor is ``dt / (C_mem / G_mem)`` on the whole right-hand side, so it integrates
  ``dU/dt = (G_mem / C_mem)(...)``: a toolbox neuron is given ``C_mem * G_mem`` to get
  ``dU/dt = (...) / C_mem``;
* it initialises ``h`` with the sign of the exponent flipped, so the engine is started from
  the toolbox's initial ``h`` where ``U0 != e_h``.
"""

from __future__ import annotations

import numpy as np
import pytest
from sns_toolbox.connections import (
    NonSpikingModulationSynapse,
    NonSpikingSynapse,
    NonSpikingTransmissionSynapse,
)
from sns_toolbox.networks import DifferentiatorNetwork, IntegratorNetwork, Network
from sns_toolbox.neurons import NonSpikingNeuron, NonSpikingNeuronWithPersistentSodiumChannel

from locomotor.neural import sns
from locomotor.neural import subnetworks as fs

DT = 0.1  # ms
R = 20.0


def to_toolbox(network: sns.SNSNetwork, u0, *, compensate_time_factor: bool = True):
    """The same network in SNS-Toolbox: neuron ``i`` is population, input and output ``i``."""
    p = network.neurons
    toolbox = Network()
    for i in range(p.n_neurons):
        c_mem = p.c_mem[i] * p.g_mem[i] if compensate_time_factor else p.c_mem[i]
        common = {
            "membrane_capacitance": float(c_mem),
            "membrane_conductance": float(p.g_mem[i]),
            "bias": float(p.bias[i]),
        }
        if p.g_nap[i] > 0.0:
            neuron = NonSpikingNeuronWithPersistentSodiumChannel(
                g_ion=np.array([p.g_nap[i]]),
                e_ion=np.array([p.e_nap[i]]),
                k_m=np.array([p.k_m[i]]),
                slope_m=np.array([p.slope_m[i]]),
                e_m=np.array([p.e_m[i]]),
                k_h=np.array([p.k_h[i]]),
                slope_h=np.array([p.slope_h[i]]),
                e_h=np.array([p.e_h[i]]),
                tau_max_h=np.array([p.tau_h_max[i]]),
                **common,
            )
        else:
            neuron = NonSpikingNeuron(**common)
        toolbox.add_neuron(neuron, name=f"n{i}", initial_value=float(u0[i]))
        toolbox.add_input(f"n{i}")
        toolbox.add_output(f"n{i}")
    synapses = network.synapses
    if synapses is not None:
        pre = synapses.projection.pre
        post = synapses.projection.indices
        assert len(set(zip(pre.tolist(), post.tolist(), strict=True))) == pre.size  # no duplicates
        for k in range(synapses.n_synapses):
            synapse = NonSpikingSynapse(
                max_conductance=float(synapses.g_max[k]),
                reversal_potential=float(synapses.delta_e[k]),
                e_lo=float(synapses.e_lo[k]),
                e_hi=float(synapses.e_hi[k]),
            )
            toolbox.add_connection(synapse, int(pre[k]), int(post[k]))
    return toolbox


def run_both(network, current, u0, *, compensate_time_factor=True, h0=None, dt=DT):
    """(toolbox trace, engine trace) of the voltages, (T, n) each, and the toolbox's initial h."""
    model = to_toolbox(network, u0, compensate_time_factor=compensate_time_factor).compile(
        backend="numpy", dt=dt
    )
    toolbox_h0 = model.b_gate[0].copy() if model.gated else None
    reference = np.array([model(row) for row in current])
    if h0 is None:
        h0 = toolbox_h0
    state = sns.initial_state(network, u=u0, h=h0)
    _, rec = sns.simulate(network, state, current, dt)
    return reference, rec.u, toolbox_h0


TOLERANCE = 1e-10
"""Relative tolerance of the traces, also applied to the trace's largest magnitude as atol."""


def assert_same_traces(reference, ours):
    # atol scaled to the trace: a relative test alone fails at the zero crossings, where a
    # rounding difference of 1e-16 mV is a large fraction of the value.
    scale = np.abs(reference).max()
    np.testing.assert_allclose(ours, reference, rtol=TOLERANCE, atol=TOLERANCE * scale)


def test_trace_comparison_rejects_a_drift_the_old_tolerance_let_through():
    # A trace off by 1e-8 of its value (one part in 10^8: far above rounding, far below the
    # former 1e-6) must fail the comparison.
    reference = np.sin(np.linspace(0.0, 20.0, 4000))[:, None] * np.array([30.0, 5.0])
    assert_same_traces(reference, reference * (1.0 + 1e-14))
    with pytest.raises(AssertionError):
        assert_same_traces(reference, reference * (1.0 + 1e-8))


def mixed_network():
    """A NaP half-centre CPG driving a small circuit of graded synapses of every kind."""
    cpg = fs.half_center_oscillator(0.1, tau_h_max=300.0)
    neurons = sns.SNSParams.concatenate(
        cpg.neurons,
        sns.SNSParams(c_mem=[2.0, 3.0, 1.5, 4.0], bias=[0.0, 0.5, 0.0, 1.0], n_neurons=4),
    )
    transmit = fs.transmission_synapse(0.8)
    subtract = fs.subtraction_synapse(transmit)
    modulate = fs.modulation_synapse(0.25)
    hc = cpg.connections[0].synapse
    connections = [  # (pre, post, g_max, delta_e, e_lo, e_hi)
        (0, 1, hc.g_max, hc.delta_e, hc.e_lo, hc.e_hi),
        (1, 0, hc.g_max, hc.delta_e, hc.e_lo, hc.e_hi),
        (0, 2, transmit.g_max, transmit.delta_e, 0.0, R),
        (1, 3, 0.6, -60.0, 2.0, 18.0),
        (2, 4, transmit.g_max, transmit.delta_e, 0.0, R),
        (3, 4, subtract.g_max, subtract.delta_e, 0.0, R),
        (4, 5, modulate.g_max, 0.0, -1.0, 15.0),
        (2, 5, 0.3, 80.0, 0.0, 10.0),
        (5, 1, 0.05, 40.0, 0.0, R),
    ]
    pre, post, g_max, delta_e, e_lo, e_hi = (
        np.array(column) for column in zip(*connections, strict=True)
    )
    return sns.sns_network(neurons, pre, post, g_max, delta_e, e_lo=e_lo, e_hi=e_hi)


def test_graded_synapses_and_nap_half_center_give_the_same_traces():
    network = mixed_network()
    dt = 0.5  # a CPG cycle is about 1.1 s: a coarser step keeps SNS-Toolbox's loop short
    n_steps = 6000  # 3 s: more than two CPG cycles
    t = np.arange(n_steps) * dt
    current = np.zeros((n_steps, network.n_neurons))
    current[2:4, 0] = 1.0  # SNS-Toolbox tutorial 8's perturbation that starts the CPG
    current[:, 3] = 2.0 + 2.0 * np.sin(2.0 * np.pi * t / 700.0)
    current[:, 5] = np.where((t // 250.0) % 2 == 0, 3.0, -1.0)
    reference, ours, _ = run_both(network, current, np.zeros(network.n_neurons), dt=dt)
    assert_same_traces(reference, ours)
    # The comparison covered the oscillation: both half-centre neurons crossed R/2 repeatedly.
    for i in (0, 1):
        assert np.count_nonzero(np.diff((reference[:, i] > R / 2).astype(int)) == 1) >= 2


@pytest.mark.parametrize(
    "build",
    [
        lambda: fs.addition_network((1.0, 0.5, -0.5)),
        lambda: fs.subtraction_network(),
        lambda: fs.multiplication_network(),
        lambda: fs.division_network(0.1),
        lambda: fs.integrator_network(0.1),
        lambda: fs.differentiator_network(5.0),
    ],
    ids=["addition", "subtraction", "multiplication", "division", "integrator", "differentiator"],
)
def test_every_designed_subnetwork_runs_the_same(build):
    sub = build()
    rng = np.random.default_rng(2)
    n = sub.neurons.n_neurons
    levels = rng.uniform(0.0, R, (8, n))  # piecewise-constant drives, 100 ms each
    current = np.repeat(levels, 1000, axis=0) * 0.2
    reference, ours, _ = run_both(sub.network, current, np.full(n, 5.0))
    assert_same_traces(reference, ours)


def test_membrane_conductance_other_than_one_needs_the_time_factor_compensation():
    neurons = sns.SNSParams(c_mem=[5.0, 3.0], g_mem=[2.0, 0.5], bias=[4.0, 0.0])
    network = sns.sns_network(neurons, [0], [1], [0.7], [50.0])
    current = np.full((2000, 2), 1.0)
    reference, ours, _ = run_both(network, current, np.zeros(2))
    assert_same_traces(reference, ours)
    # Without it, the toolbox integrates dU/dt = (G/C)(...), a different trajectory.
    raw, ours, _ = run_both(network, current, np.zeros(2), compensate_time_factor=False)
    assert np.abs(raw - ours).max() > 0.1


def test_toolbox_initial_h_has_the_exponent_sign_flipped():
    neurons = sns.SNSParams(g_nap=1.0485070729908987, n_neurons=2)
    network = sns.SNSNetwork(neurons)
    u0 = np.array([3.0, 12.0])
    current = np.zeros((3000, 2))
    reference, ours, toolbox_h0 = run_both(network, current, u0)
    assert_same_traces(reference, ours)  # started from the toolbox's h
    flipped = 1.0 / (1.0 + 0.5 * np.exp(-0.05 * (u0 - 0.0)))
    np.testing.assert_allclose(toolbox_h0, flipped, rtol=1e-12)
    assert np.all(np.abs(toolbox_h0 - neurons.h_inf(u0)) > 0.05)
    # From the engine's default h = h_inf(U0) the traces differ.
    _, default, _ = run_both(network, current, u0, h0=neurons.h_inf(u0))
    assert np.abs(default - reference).max() > 0.1


# --------------------------------------------------------------------------------------------
# Design rules against SNS-Toolbox's own
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("gain", "delta_e"), [(1.0, 100.0), (0.5, 40.0), (2.0, 194.0), (-1.0, -40.0)]
)
def test_transmission_rule_is_sns_toolbox_rule(gain, delta_e):
    toolbox = NonSpikingTransmissionSynapse(gain=gain, reversal_potential=delta_e, R=R)
    ours = fs.transmission_synapse(gain, delta_e=delta_e, R=R)
    assert ours.g_max == pytest.approx(toolbox.params["max_conductance"], rel=1e-12)
    assert (ours.e_lo, ours.e_hi) == (toolbox.params["e_lo"], toolbox.params["e_hi"])


@pytest.mark.parametrize("ratio", [0.05, 0.5, 1.0])
def test_modulation_rule_is_sns_toolbox_rule(ratio):
    toolbox = NonSpikingModulationSynapse(ratio)
    ours = fs.modulation_synapse(ratio)
    assert ours.g_max == pytest.approx(toolbox.params["max_conductance"], rel=1e-12, abs=1e-15)
    assert ours.delta_e == toolbox.params["reversal_potential"] == 0.0


def test_integrator_and_differentiator_match_sns_toolbox_networks():
    toolbox = IntegratorNetwork(integration_gain=0.1, relative_reversal_potential=-40.0, R=R)
    ours = fs.integrator_network(0.1, delta_e=-40.0, R=R)
    for i in range(2):
        params = toolbox.populations[i]["type"].params
        assert ours.neurons.c_mem[i] == pytest.approx(params["membrane_capacitance"])
        assert ours.neurons.bias[i] == pytest.approx(params["bias"])
    for connection in toolbox.connections:
        assert ours.connections[0].synapse.g_max == pytest.approx(
            connection["params"]["max_conductance"]
        )
    # SNS-Toolbox sets the slow neuron to tau_fast + R / slew_rate: k_d = R / slew_rate.
    differentiator = DifferentiatorNetwork(slew_rate=4.0, tau_fast=1.0, R=R)
    capacitances = [
        pop["type"].params["membrane_capacitance"] for pop in differentiator.populations
    ]
    ours = fs.differentiator_network(R / 4.0, tau_fast_ms=1.0)
    np.testing.assert_allclose(ours.neurons.c_mem, capacitances)


def test_half_center_nap_conductance_is_sns_toolbox_default():
    default = NonSpikingNeuronWithPersistentSodiumChannel().params["Gion"][0]
    assert fs.half_center_nap_conductance() == pytest.approx(default, rel=1e-12)
