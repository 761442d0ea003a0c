"""The Izhikevich engine against Brian2 running the same equations, reset and schedule.

Brian2 runs with its numpy target, ``method="euler"``, the same ``dt`` (0.5 ms) and the same
input. Its default schedule per step is ``start`` (our ``run_regularly`` copies this step's
input into ``I``) -> ``groups`` (Euler update of v, u and the synaptic currents, all from the
start-of-step values) -> ``thresholds`` (``v >= 30``) -> ``synapses`` (``on_pre``: ``I_post +=
w``) -> ``resets`` (``v = c; u = u + d``), which is the order the engine documents. The
equations are written with literal constants, so Brian2's generated code evaluates
``dt * ((140 + ((I + Ie + Ii + 0.04 v**2) + 5 v)) - u) + v`` with the same operations in the
same order as the engine, and the synaptic decay as ``(dt / tau) * (-I) + I`` (shared tau).

Because the arithmetic is identical, the trajectories are bit-identical and no floating-point
tie can split the two spike trains: the tests demand identical spike times for every spike
(not only the first few) and identical membrane potentials.

Beyond Euler: the engine's default exact synaptic decay against Brian2's ``method="exact"``
(the currents in a group of their own, linked into the neurons); the two half-step schemes
(the published 2003 one and the clipped one) as Brian2 ``run_regularly`` code in the
``groups`` slot, both on sparse networks, bit for bit; and the reservoir's lattice, whose
alpha synapses Brian2 evaluates directly from each synapse's last spike (Arena's eq. 3 as a
summed variable), against the engine's two exact filters per channel: the same spikes and
v within 1e-9 mV. Last, the equations as a Brian2 user writes them, with units and Brian2's
own order of terms: rounding then differs, and in a chaotic network the spike trains split
(here after 2.1 s); the test holds the spike counts per neuron and the rates per type.

The target is numpy throughout (no compilation, so the tests stay short).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from locomotor.neural import izhikevich as iz
from locomotor.neural import synapses as sy
from locomotor.neural.izhikevich import IzhikevichPreset
from locomotor.neural.projections import Projection, fixed_probability
from locomotor.neural.reservoir import ReservoirConfig, build_reservoir

with warnings.catch_warnings():  # Brian2 2.9 uses pyparsing's deprecated camelCase API
    warnings.simplefilter("ignore", DeprecationWarning)
    import brian2 as b2

b2.prefs.codegen.target = "numpy"
b2.BrianLogger.suppress_name("method_choice")

# The same deprecation warnings, raised when Brian2 parses equations.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

DT = 0.5  # ms

# Step current of each preset, from Izhikevich's figure1.m (Fig. 2 of the 2003 paper and
# Fig. 1 of the 2004 paper); the class 1 and class 2 neurons get currents from their ramps.
STEP_CURRENT = {
    "arena_class_1": 30.0,
    "izhikevich_class_1": 10.0,
    "class_2": 1.0,
    "regular_spiking": 14.0,
    "intrinsically_bursting": 11.0,
    "chattering": 10.0,
    "fast_spiking": 10.0,
    "low_threshold_spiking": 10.0,
    "thalamo_cortical": 1.5,
    "resonator": 0.5,
}


def brian2_run(groups, duration_ms, dt=DT, synapses=()):
    """Run Brian2 and return, per group, (spike steps, neuron indices, v after each step)."""
    b2.defaultclock.dt = dt * b2.ms
    network = b2.Network()
    monitors = []
    for group in groups:
        spikes = b2.SpikeMonitor(group)
        # when="end": v after the reset, like the engine's recording.
        trace = b2.StateMonitor(group, "v", record=True, when="end")
        network.add(group, spikes, trace)
        monitors.append((spikes, trace))
    network.add(*synapses)
    network.run(duration_ms * b2.ms)
    results = []
    for spikes, trace in monitors:
        steps = np.round(np.asarray(spikes.t / b2.ms) / dt).astype(np.int64)
        results.append((steps, np.asarray(spikes.i, dtype=np.int64), np.asarray(trace.v).T))
    return results


def neuron_group(params, state, currents, polynomial, channels=(), dt=DT):
    """A Brian2 group with per-neuron a, b, c, d, the given polynomial and synaptic currents."""
    k2, k1, k0 = polynomial
    inputs = "".join(f" + {name}" for name, _ in channels)
    equations = f"""
        dv/dt = ({k2!r}*v**2 + {k1!r}*v + {k0!r} - u + I{inputs})/ms : 1
        du/dt = a*(b*v - u)/ms : 1
        I : 1
        a : 1 (constant)
        b : 1 (constant)
        c : 1 (constant)
        d : 1 (constant)
    """
    for name, _tau in channels:
        equations += f"d{name}/dt = -{name}/tau_{name} : 1\n"
        equations += f"tau_{name} : second (shared, constant)\n"
    group = b2.NeuronGroup(
        params.n_neurons,
        equations,
        threshold="v >= 30",
        reset="v = c; u = u + d",
        method="euler",
        namespace={"drive": b2.TimedArray(currents, dt=dt * b2.ms)},
    )
    group.a, group.b, group.c, group.d = params.a, params.b, params.c, params.d
    group.v, group.u = state.v, state.u
    for name, tau in channels:
        setattr(group, f"tau_{name}", tau * b2.ms)
    group.run_regularly("I = drive(t, i)", when="start")
    return group


def assert_same_spikes(rec, steps, neurons, v_brian2):
    ours_steps, ours_neurons = np.nonzero(rec.spikes)
    ours = sorted(zip(ours_steps.tolist(), ours_neurons.tolist(), strict=True))
    theirs = sorted(zip(steps.tolist(), neurons.tolist(), strict=True))
    assert len(ours) == len(theirs)
    assert ours == theirs
    np.testing.assert_array_equal(rec.v, v_brian2)


def test_every_preset_matches_brian2_for_one_and_a_half_seconds():
    rng = np.random.default_rng(123)
    duration = 1500.0
    n_steps = int(duration / DT)
    standard = [p for p in IzhikevichPreset if p is not IzhikevichPreset.IZHIKEVICH_CLASS_1]
    groups, ours = [], []
    for names in (standard, [IzhikevichPreset.IZHIKEVICH_CLASS_1]):
        params = iz.IzhikevichParams.from_cells(names)
        state = iz.initial_state(params)
        currents = np.zeros((n_steps, len(names)))
        currents[int(50.0 / DT) :] = [STEP_CURRENT[name] for name in names]
        currents += rng.normal(0.0, 1.0, currents.shape)  # the same noise for both
        _, rec = iz.simulate(params, state, currents, DT, record_state=True)
        cell = iz.preset(names[0])
        groups.append(neuron_group(params, state, currents, (cell.k2, cell.k1, cell.k0)))
        ours.append((names, rec))
    for (names, rec), (steps, neurons, v) in zip(ours, brian2_run(groups, duration), strict=True):
        assert_same_spikes(rec, steps, neurons, v)
        counts = rec.spikes.sum(axis=0)
        assert (counts >= 10).all(), dict(zip(names, counts.tolist(), strict=True))


def test_random_sparse_network_matches_brian2():
    rng = np.random.default_rng(2017)
    n_exc, n_inh = 80, 20
    n = n_exc + n_inh
    duration = 1000.0
    n_steps = int(duration / DT)
    neurons = iz.IzhikevichParams.concatenate(
        iz.IzhikevichParams.from_preset("regular_spiking", n_exc),
        iz.IzhikevichParams.from_preset("fast_spiking", n_inh),
    )
    connectivity = fixed_probability(n, n, 0.1, rng, self_connections=False)
    excitatory = connectivity.pre < n_exc
    projections = {}
    for name, rows, weight, tau in (("Ie", excitatory, 3.0, 5.0), ("Ii", ~excitatory, -6.0, 10.0)):
        pre, post = connectivity.pre[rows], connectivity.indices[rows]
        weights = weight * rng.uniform(0.5, 1.5, pre.size)
        projections[name] = Projection.from_pairs(n, n, pre, post, weights, tau)
    network = iz.IzhikevichNetwork(
        neurons,
        tuple(sy.SynapseParams(p, decay="euler") for p in projections.values()),
    )
    state = iz.initial_state(network, v=rng.uniform(-70.0, -60.0, n))
    currents = 4.0 + rng.normal(0.0, 1.5, n)[None, :] + rng.normal(0.0, 3.0, (n_steps, n))
    _, rec = iz.simulate(network, state, currents, DT, record_state=True)

    channels = [(name, float(p.tau_ms[0])) for name, p in projections.items()]
    group = neuron_group(neurons, state, currents, (0.04, 5.0, 140.0), channels)
    synapses = []
    for name, projection in projections.items():
        s = b2.Synapses(group, group, "w : 1 (constant)", on_pre=f"{name}_post += w")
        s.connect(i=projection.pre, j=projection.indices)
        np.testing.assert_array_equal(np.asarray(s.i), projection.pre)  # same synapse order
        np.testing.assert_array_equal(np.asarray(s.j), projection.indices)
        s.w = projection.weights
        synapses.append(s)
    ((steps, indices, v),) = brian2_run([group], duration, DT, synapses)
    assert_same_spikes(rec, steps, indices, v)

    rates = rec.spikes.sum(axis=0) / (duration / 1000.0)
    assert 2.0 < rates[:n_exc].mean() < 60.0  # an active, not saturated, network
    assert rates[n_exc:].mean() > rates[:n_exc].mean()
    # The recurrent input matters: without synapses the spike trains differ.
    _, alone = iz.simulate(neurons, iz.initial_state(neurons, v=state.v), currents, DT)
    assert not np.array_equal(alone.spikes, rec.spikes)


@pytest.mark.parametrize("dt", [0.25, 1.0])
def test_other_step_sizes_also_match(dt):
    params = iz.IzhikevichParams.from_cells(["regular_spiking", "chattering", "class_2"])
    state = iz.initial_state(params)
    n_steps = int(600.0 / dt)
    currents = np.full((n_steps, 3), [14.0, 10.0, 1.0])
    _, rec = iz.simulate(params, state, currents, dt, record_state=True)
    group = neuron_group(params, state, currents, (0.04, 5.0, 140.0), dt=dt)
    ((steps, neurons, v),) = brian2_run([group], 600.0, dt)
    assert_same_spikes(rec, steps, neurons, v)
    assert rec.spikes.sum() > 30


def test_closed_loop_stepper_matches_brian2():
    # The closed-loop fast path, one call per step with that step's input, on a random sparse
    # network of regular- and fast-spiking neurons: the same spikes and v as Brian2.
    rng = np.random.default_rng(99)
    n_exc, n_inh = 40, 10
    n = n_exc + n_inh
    duration = 500.0
    n_steps = int(duration / DT)
    neurons = iz.IzhikevichParams.concatenate(
        iz.IzhikevichParams.from_preset("regular_spiking", n_exc),
        iz.IzhikevichParams.from_preset("fast_spiking", n_inh),
    )
    connectivity = fixed_probability(n, n, 0.15, rng, self_connections=False)
    sign = np.where(connectivity.pre < n_exc, 4.0, -8.0)
    weights = sign * rng.uniform(0.5, 1.5, connectivity.n_synapses)
    projection = connectivity.with_weights(weights).with_tau(5.0)
    network = iz.IzhikevichNetwork(neurons, (sy.SynapseParams(projection, decay="euler"),))
    state = iz.initial_state(network, v=rng.uniform(-70.0, -60.0, n))
    currents = 4.0 + rng.normal(0.0, 3.0, (n_steps, n))
    group = neuron_group(neurons, state, currents, (0.04, 5.0, 140.0), [("Is", 5.0)])
    synapses = b2.Synapses(group, group, "w : 1 (constant)", on_pre="Is_post += w")
    synapses.connect(i=projection.pre, j=projection.indices)
    synapses.w = projection.weights
    ((steps, indices, v),) = brian2_run([group], duration, DT, [synapses])

    stepper = iz.IzhikevichStepper(network, state.copy(), DT)
    spikes = np.zeros((n_steps, n), dtype=bool)
    trace = np.zeros((n_steps, n))
    for k in range(n_steps):
        trace[k] = stepper.step(currents[k])
        spikes[k] = stepper.spiked
    ours_steps, ours_neurons = np.nonzero(spikes)
    assert sorted(zip(ours_steps.tolist(), ours_neurons.tolist(), strict=True)) == sorted(
        zip(steps.tolist(), indices.tolist(), strict=True)
    )
    np.testing.assert_array_equal(trace, v)
    assert spikes.sum() > 200


# --------------------------------------------------------------------------------------------
# Exact synaptic decay, the two half-step schemes, alpha synapses, a long sparse run
# --------------------------------------------------------------------------------------------


def sparse_network(rng, n_exc, n_inh, decay, probability=0.1):
    """Regular-spiking and fast-spiking neurons, an excitatory and an inhibitory projection."""
    n = n_exc + n_inh
    neurons = iz.IzhikevichParams.concatenate(
        iz.IzhikevichParams.from_preset("regular_spiking", n_exc),
        iz.IzhikevichParams.from_preset("fast_spiking", n_inh),
    )
    connectivity = fixed_probability(n, n, probability, rng, self_connections=False)
    excitatory = connectivity.pre < n_exc
    projections = {}
    for name, rows, weight, tau in (("Ie", excitatory, 3.0, 5.0), ("Ii", ~excitatory, -6.0, 10.0)):
        pre, post = connectivity.pre[rows], connectivity.indices[rows]
        weights = weight * rng.uniform(0.5, 1.5, pre.size)
        projections[name] = Projection.from_pairs(n, n, pre, post, weights, tau)
    network = iz.IzhikevichNetwork(
        neurons, tuple(sy.SynapseParams(p, decay=decay) for p in projections.values())
    )
    return network, projections


def exact_decay_group(n, channels):
    """A Brian2 group holding the synaptic currents, decayed with Brian2's ``method="exact"``.

    Brian2 integrates one group with one method, so the currents live in a group of their own
    (linked into the neurons' equations) that updates after the neurons in the ``groups``
    slot: the neurons read the currents of the step's start, as the engine does.
    """
    equations = ""
    for name, _tau in channels:
        equations += f"d{name}/dt = -{name}/tau_{name} : 1\n"
        equations += f"tau_{name} : second (shared, constant)\n"
    group = b2.NeuronGroup(n, equations, method="exact", order=1)
    for name, tau in channels:
        setattr(group, f"tau_{name}", tau * b2.ms)
    return group


def linked_neuron_group(params, state, currents, channels, update_code=None, dt=DT, extra=()):
    """Neurons whose synaptic currents are linked variables (see :func:`exact_decay_group`).

    With ``update_code`` the membrane is advanced by that code (``run_regularly`` in the
    ``groups`` slot) instead of Brian2's Euler integration of the ODEs. ``extra`` names
    further plain variables (targets of summed synaptic variables).
    """
    inputs = "".join(f" + {name}" for name, _ in channels)
    if update_code is None:
        equations = f"""
            dv/dt = (0.04*v**2 + 5.0*v + 140.0 - u + I{inputs})/ms : 1
            du/dt = a*(b*v - u)/ms : 1
        """
    else:
        equations = "v : 1\nu : 1\n"
    equations += """
        I : 1
        a : 1 (constant)
        b : 1 (constant)
        c : 1 (constant)
        d : 1 (constant)
    """
    for name, _tau in channels:
        equations += f"{name} : 1 (linked)\n"
    for name in extra:
        equations += f"{name} : 1\n"
    group = b2.NeuronGroup(
        params.n_neurons,
        equations,
        threshold="v >= 30",
        reset="v = c; u = u + d",
        method="euler",
        namespace={
            "drive": b2.TimedArray(currents, dt=dt * b2.ms),
            "half_dt": 0.5 * dt,
            "step": dt,
        },
    )
    group.a, group.b, group.c, group.d = params.a, params.b, params.c, params.d
    group.v, group.u = state.v, state.u
    group.run_regularly("I = drive(t, i)", when="start")
    if update_code is not None:
        # order 0: after the summed synaptic variables (order -1), before the decay (order 1).
        group.run_regularly(update_code.replace("INPUTS", inputs), when="groups", order=0)
    return group


def brian2_sparse_run(network, projections, state, currents, duration, update_code=None):
    """Brian2 running the sparse network with exactly decaying synapses."""
    channels = [(name, float(p.tau_ms[0])) for name, p in projections.items()]
    group = linked_neuron_group(network.neurons, state, currents, channels, update_code)
    currents_group = exact_decay_group(network.n_neurons, channels)
    synapses = []
    for name, projection in projections.items():
        setattr(group, name, b2.linked_var(currents_group, name))
        s = b2.Synapses(group, currents_group, "w : 1 (constant)", on_pre=f"{name}_post += w")
        s.connect(i=projection.pre, j=projection.indices)
        s.w = projection.weights
        synapses.append(s)
    return brian2_run([group], duration, DT, [currents_group, *synapses])[0]


# The two half-step schemes as Brian2 code, with the engine's right-hand side (the terms in the
# order Brian2's own Euler code sums them). The clipped one clips v at 30 after each half-step
# and adds nothing in the second once v is there (int(v < 30) is then 0).
RHS = "((140.0 + ((I INPUTS + 0.04*(v*v)) + 5.0*v)) - u)"
HALF_STEP_CODE = {
    "izhikevich_2003": f"""
        v = half_dt*{RHS} + v
        v = half_dt*{RHS} + v
        u = step*(a*((b*v) - u)) + u
    """,
    "half_step_v_clipped": f"""
        v = clip(half_dt*{RHS} + v, -1e6, 30.0)
        v = clip((int(v < 30.0)*half_dt)*{RHS} + v, -1e6, 30.0)
        u = step*(a*((b*v) - u)) + u
    """,
}


def test_exact_decay_sparse_network_matches_brian2_for_two_seconds():
    # The engine's default synaptic decay, I <- I exp(-dt/tau), against Brian2's "exact".
    rng = np.random.default_rng(2018)
    network, projections = sparse_network(rng, 80, 20, "exact")
    n = network.n_neurons
    duration = 2000.0
    n_steps = int(duration / DT)
    state = iz.initial_state(network, v=rng.uniform(-70.0, -60.0, n))
    currents = 4.0 + rng.normal(0.0, 1.5, n)[None, :] + rng.normal(0.0, 3.0, (n_steps, n))
    _, rec = iz.simulate(network, state, currents, DT, record_state=True)
    steps, indices, v = brian2_sparse_run(network, projections, state, currents, duration)
    assert_same_spikes(rec, steps, indices, v)
    rates = rec.spikes.sum(axis=0) / (duration / 1000.0)
    assert 2.0 < rates[:80].mean() < 60.0
    # The decay is not Euler's: the Euler-decay network gives other spikes.
    euler = iz.IzhikevichNetwork(
        network.neurons, tuple(sy.SynapseParams(p, decay="euler") for p in projections.values())
    )
    _, other = iz.simulate(euler, state, currents, DT)
    assert not np.array_equal(other.spikes, rec.spikes)


@pytest.mark.parametrize("method", list(HALF_STEP_CODE))
def test_half_step_schemes_match_brian2_on_a_sparse_network(method):
    rng = np.random.default_rng(7)
    network, projections = sparse_network(rng, 80, 20, "exact")
    n = network.n_neurons
    duration = 1000.0
    n_steps = int(duration / DT)
    state = iz.initial_state(network, v=rng.uniform(-70.0, -60.0, n))
    currents = 4.0 + rng.normal(0.0, 1.5, n)[None, :] + rng.normal(0.0, 3.0, (n_steps, n))
    _, rec = iz.simulate(network, state, currents, DT, method, record_state=True)
    steps, indices, v = brian2_sparse_run(
        network, projections, state, currents, duration, HALF_STEP_CODE[method]
    )
    assert_same_spikes(rec, steps, indices, v)
    assert rec.spikes.sum() > 500


def test_reservoir_lattice_with_alpha_synapses_matches_brian2():
    # The mushroom-body lattice as the reservoir builds it: class I neurons, alpha synapses of
    # per-synapse tau in {5, 10, 30, 50} ms with the last-spike rule, the clipped half-step
    # scheme at 1.5 ms. In Brian2 each synapse keeps the step of its last presynaptic spike
    # and the current is Arena's eq. 3 evaluated directly (a summed variable), where the
    # engine advances two exact filters per channel: the same function up to rounding.
    reservoir = build_reservoir(ReservoirConfig(), np.random.default_rng(5))
    network, config = reservoir.network, reservoir.config
    dt = config.dt_ms
    assert config.method == "half_step_v_clipped"
    windows = [np.tile(reservoir.input_current(x), (100, 1)) for x in (5.0, 30.0, 12.0)]
    currents = np.vstack(windows)
    state = iz.initial_state(network)
    _, rec = iz.simulate(network, state, currents, dt, config.method, record_state=True)

    projection = reservoir.projection
    code = HALF_STEP_CODE[config.method].replace("INPUTS", "+ Ia INPUTS")
    group = linked_neuron_group(network.neurons, state, currents, [], code, dt, extra=("Ia",))
    synapses = b2.Synapses(
        group,
        group,
        """
        w : 1 (constant)
        tau_s : 1 (constant)
        last : integer
        x = (t_in_timesteps - last - 1) * step / tau_s : 1
        Ia_post = w * x * exp(1.0 - x) : 1 (summed)
        """,
        on_pre="last = t_in_timesteps",
        namespace={"step": dt},
    )
    synapses.connect(i=projection.pre, j=projection.indices)
    synapses.w = projection.weights
    synapses.tau_s = projection.tau_ms
    synapses.last = -(10**9)  # no spike yet: x * exp(1 - x) is 0.0 for so large an x
    ((steps, indices, v),) = brian2_run([group], currents.shape[0] * dt, dt, [synapses])
    ours_steps, ours_neurons = np.nonzero(rec.spikes)
    assert sorted(zip(ours_steps.tolist(), ours_neurons.tolist(), strict=True)) == sorted(
        zip(steps.tolist(), indices.tolist(), strict=True)
    )
    np.testing.assert_allclose(rec.v, v, rtol=0.0, atol=1e-9)
    assert rec.spikes[:100].sum() > 50 and rec.spikes[100:200].sum() > rec.spikes[:100].sum()


def natural_neuron_group(params, state, currents, channels):
    """The Izhikevich equations as one would write them in Brian2: in mV and ms, with units.

    Brian2 then holds v in volts and sums the terms in its own order, so its rounding is not
    the engine's: the trajectories agree to rounding at first, and in a chaotic network the
    rounding differences grow until single spikes move.
    """
    inputs = "".join(f" + {name}" for name, _ in channels)
    equations = f"""
        dv/dt = (0.04/mV*v**2 + 5*v + 140*mV - u + I*mV{inputs})/ms : volt
        du/dt = a*(b*v - u)/ms : volt
        I : 1
        a : 1 (constant)
        b : 1 (constant)
        c : volt (constant)
        d : volt (constant)
    """
    for name, tau in channels:
        equations += f"d{name}/dt = -{name}/({tau!r}*ms) : volt\n"
    group = b2.NeuronGroup(
        params.n_neurons,
        equations,
        threshold="v >= 30*mV",
        reset="v = c; u += d",
        method="euler",
        namespace={"drive": b2.TimedArray(currents, dt=DT * b2.ms)},
    )
    group.a, group.b = params.a, params.b
    group.c, group.d = params.c * b2.mV, params.d * b2.mV
    group.v, group.u = state.v * b2.mV, state.u * b2.mV
    group.run_regularly("I = drive(t, i)", when="start")
    return group


def test_natural_brian2_equations_agree_in_spike_counts_over_three_seconds():
    # Written naturally (units, Brian2's own order of terms), Brian2 and the engine agree to
    # rounding, spike for spike, for a while; this random network is chaotic, so from there
    # single spikes move. What must hold over 3 s: each neuron's spike count within 3 spikes
    # + 25% and each type's mean rate within 2%.
    rng = np.random.default_rng(2017)
    network, projections = sparse_network(rng, 80, 20, "euler")
    n = network.n_neurons
    duration = 3000.0
    n_steps = int(duration / DT)
    state = iz.initial_state(network, v=rng.uniform(-70.0, -60.0, n))
    currents = 4.0 + rng.normal(0.0, 1.5, n)[None, :] + rng.normal(0.0, 3.0, (n_steps, n))
    _, rec = iz.simulate(network, state, currents, DT)
    channels = [(name, float(p.tau_ms[0])) for name, p in projections.items()]
    group = natural_neuron_group(network.neurons, state, currents, channels)
    synapses = []
    for name, projection in projections.items():
        s = b2.Synapses(group, group, "w : 1 (constant)", on_pre=f"{name}_post += w*mV")
        s.connect(i=projection.pre, j=projection.indices)
        s.w = projection.weights
        synapses.append(s)
    ((steps, indices, _),) = brian2_run([group], duration, DT, synapses)
    theirs = np.zeros_like(rec.spikes)
    theirs[steps, indices] = True
    # Identical at first (measured: the first spike moves at 2092 ms in this network) ...
    np.testing.assert_array_equal(rec.spikes[: int(500.0 / DT)], theirs[: int(500.0 / DT)])
    assert not np.array_equal(rec.spikes, theirs)  # ... and not to the end: not the same sums
    # ... then the same statistics (measured: per-neuron counts differ by up to 8 of 35,
    # type totals 2629 / 2617 and 1446 / 1452 spikes, 0.5% and 0.4%).
    ours_counts, theirs_counts = rec.spikes.sum(axis=0), theirs.sum(axis=0)
    assert (np.abs(ours_counts - theirs_counts) <= 3 + 0.25 * ours_counts).all()
    for rows in (slice(0, 80), slice(80, 100)):  # regular spiking, fast spiking
        rate = ours_counts[rows].mean() / (duration / 1000.0)
        assert rate > 2.0
        assert rate == pytest.approx(theirs_counts[rows].mean() / (duration / 1000.0), rel=0.02)
