"""Non-spiking SNS engine: integrators, graded synapses, NaP channel, sparse network, validation.

The leaky integrator ``C dU/dt = -G U + I`` has the step response ``U(t) = (I/G)(1 -
exp(-t G/C))``; forward Euler and RK4 are checked against it and for their convergence order
(error ratios when the step is halved: 2 for Euler, 16 for RK4). A sparse network is checked
against an independent numpy implementation of SNS-Toolbox's update (per-synapse terms
scattered with ``bincount``), duplicate synapses included.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.neural import sns
from locomotor.neural.integrators import Integrator
from locomotor.neural.projections import Projection

METHODS = [Integrator.EULER, Integrator.RK4]


def leaky_step_response(method, dt, duration_ms=10.0, current=3.0, c_mem=5.0, g_mem=2.0):
    params = sns.SNSParams(c_mem=c_mem, g_mem=g_mem)
    n_steps = int(round(duration_ms / dt))
    _, rec = sns.simulate(
        params, sns.initial_state(params), np.full((n_steps, 1), current), dt, method
    )
    exact = current / g_mem * (1.0 - np.exp(-rec.t * g_mem / c_mem))
    return rec.u[:, 0], exact


# --------------------------------------------------------------------------------------------
# Integrators
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_leaky_integrator_follows_the_analytic_step_response(method):
    dt = 0.05
    u, exact = leaky_step_response(method, dt, duration_ms=40.0)
    tau = 5.0 / 2.0
    # Euler's global error is at most about (dt / 2 tau) * max|U|; RK4's is ~ (dt/tau)**4 / 120.
    bound = 0.5 * dt / tau * 1.5 if method is Integrator.EULER else 1e-7
    assert np.max(np.abs(u - exact)) < bound
    assert u[-1] == pytest.approx(1.5 * (1.0 - math.exp(-16.0)), rel=1e-3)


@pytest.mark.parametrize(("method", "order"), [(Integrator.EULER, 1), (Integrator.RK4, 4)])
def test_convergence_order_on_the_leaky_integrator(method, order):
    errors = []
    for dt in (0.4, 0.2, 0.1, 0.05):
        u, exact = leaky_step_response(method, dt)
        errors.append(abs(u[-1] - exact[-1]))
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(observed, order, atol=0.1)


def nap_trace(method, dt, duration_ms=20.0):
    """A NaP neuron with a synaptic partner, driven by a current, sampled every 0.4 ms."""
    params = sns.SNSParams(c_mem=[5.0, 2.0], g_nap=[1.0485, 0.0], tau_h_max=40.0)
    # The activation never reaches e_lo or e_hi here: its clip is a kink in the right-hand
    # side, which would cost RK4 its formal order (the kink is a modelling choice, not an error).
    network = sns.sns_network(
        params, [0, 1], [1, 0], [0.5, 0.3], [60.0, -40.0], e_lo=-30.0, e_hi=50.0
    )
    n_steps = int(round(duration_ms / dt))
    # The drive changes every 0.4 ms, on a grid every tested dt divides (integer step counts,
    # so no rounding moves a switch), so it is the same piecewise-constant function for every
    # dt and RK4 keeps its order.
    block = np.arange(n_steps) // int(round(0.4 / dt))
    drive = 8.0 * np.sin(block * 0.4 / 3.0) + 4.0
    current = np.stack([drive, np.zeros(n_steps)], axis=1)
    state = sns.initial_state(network, u=[2.0, 0.0])
    final, _ = sns.simulate(network, state, current, dt, method, record=False)
    return np.concatenate([final.u, final.h])


@pytest.mark.parametrize(("method", "order"), [(Integrator.EULER, 1), (Integrator.RK4, 4)])
def test_convergence_order_with_nap_and_synapses(method, order):
    reference = nap_trace(Integrator.RK4, 0.4 / 64)
    errors = [np.max(np.abs(nap_trace(method, dt) - reference)) for dt in (0.4, 0.2, 0.1)]
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(observed, order, atol=0.35)


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------


def test_graded_synapse_steady_state_is_the_conductance_formula():
    # Presynaptic neurons held at several voltages below, inside and above [e_lo, e_hi].
    pre_voltages = np.array([-5.0, 2.0, 5.0, 11.0, 17.0, 30.0])
    params = sns.SNSParams(g_mem=[1.0, 1.0, 1.0, 1.5], c_mem=2.0)
    network = sns.sns_network(
        params,
        [0, 1, 2],
        [3, 3, 3],
        [0.4, 0.7, 0.2],
        [100.0, -40.0, 0.0],
        e_lo=[2.0, 0.0, 5.0],
        e_hi=[22.0, 10.0, 15.0],
    )
    batch = pre_voltages.size
    held = np.zeros((batch, 4))
    held[:, 0] = pre_voltages
    held[:, 1] = pre_voltages[::-1]
    held[:, 2] = pre_voltages * 0.5
    final, _ = sns.simulate(
        network,
        sns.initial_state(network, batch_size=batch),
        np.broadcast_to(held, (4000, batch, 4)),
        0.05,
        record=False,
    )
    np.testing.assert_allclose(final.u[:, :3], held[:, :3], rtol=1e-12)
    a0 = np.clip((held[:, 0] - 2.0) / 20.0, 0, 1) * 0.4
    a1 = np.clip(held[:, 1] / 10.0, 0, 1) * 0.7
    a2 = np.clip((held[:, 2] - 5.0) / 10.0, 0, 1) * 0.2
    expected = (100.0 * a0 - 40.0 * a1) / (1.5 + a0 + a1 + a2)
    np.testing.assert_allclose(final.u[:, 3], expected, rtol=1e-9, atol=1e-9)


def test_gating_functions():
    params = sns.SNSParams()
    # m_inf is 1/2 at e_m for k_m = 1 and rises; h_inf falls with U (slope_h < 0).
    assert params.m_inf(20.0)[0] == pytest.approx(0.5)
    assert params.m_inf(30.0)[0] > params.m_inf(10.0)[0]
    assert params.h_inf(30.0)[0] < params.h_inf(10.0)[0]
    assert params.h_inf(0.0)[0] == pytest.approx(1.0 / 1.5)
    # tau_h = tau_max h_inf sqrt(k exp(s (E - U))), largest (tau_max / 2) where k exp(...) = 1.
    u_peak = -math.log(1.0 / 0.5) / -0.05  # k_h exp(slope_h (0 - u)) = 1
    assert params.tau_h(u_peak)[0] == pytest.approx(150.0)
    u = np.linspace(-20, 40, 7)
    x = 0.5 * np.exp(-0.05 * (0.0 - u))
    np.testing.assert_allclose(params.tau_h(u), 300.0 * (1 / (1 + x)) * np.sqrt(x))


def test_nap_neuron_rests_at_range_with_the_half_center_conductance():
    # g_NaP = R / (m_inf(R) h_inf(R) (dE_NaP - R)) makes U = R (with h = h_inf(R)) a fixed point.
    params = sns.SNSParams(g_nap=1.0485070729908987)
    state = sns.initial_state(params, u=20.0)
    for method in METHODS:
        final, _ = sns.simulate(params, state, np.zeros((2000, 1)), 0.5, method, record=False)
        assert final.u[0] == pytest.approx(20.0, abs=1e-6)
        assert final.h[0] == pytest.approx(params.h_inf(20.0)[0], abs=1e-8)


def test_h_of_a_neuron_without_nap_is_left_alone():
    params = sns.SNSParams(g_nap=[0.0, 1.0])
    state = sns.initial_state(params, u=[5.0, 5.0], h=[0.25, 0.25])
    final, _ = sns.simulate(params, state, np.full((100, 2), 3.0), 0.1, record=False)
    assert final.h[0] == 0.25
    assert final.h[1] != 0.25


def reference_euler_step(u, h, current, params, synapses, dt):
    """SNS-Toolbox's numpy update, written independently: per-synapse terms scattered to posts."""
    pre, post, g, de, elo, ehi = synapses
    n = u.size
    g_syn = g * np.clip((u[pre] - elo) / (ehi - elo), 0.0, 1.0)
    i_syn = np.bincount(post, g_syn * de, n) - u * np.bincount(post, g_syn, n)
    x_h = params.k_h * np.exp(params.slope_h * (params.e_h - u))
    h_inf = 1 / (1 + x_h)
    h_new = h + dt * (h_inf - h) / (params.tau_h_max * h_inf * np.sqrt(x_h))
    m = 1 / (1 + params.k_m * np.exp(params.slope_m * (params.e_m - u)))
    i_nap = params.g_nap * m * h_new * (params.e_nap - u)
    u_new = u + dt / params.c_mem * (-params.g_mem * u + params.bias + i_syn + current + i_nap)
    return u_new, np.where(params.g_nap > 0, h_new, h)


def random_network(n, per_neuron, rng):
    params = sns.SNSParams(
        c_mem=rng.uniform(1.0, 10.0, n),
        g_mem=rng.uniform(0.5, 2.0, n),
        bias=rng.uniform(-1.0, 3.0, n),
        g_nap=np.where(rng.random(n) < 0.3, rng.uniform(0.5, 1.5, n), 0.0),
        tau_h_max=rng.uniform(50.0, 400.0, n),
    )
    pre = np.repeat(np.arange(n), per_neuron)
    post = rng.integers(0, n, pre.size)
    post[1] = post[0]  # two synapses between the same pair: they must add
    rng.shuffle(order := np.arange(pre.size))  # any input order
    pre, post = pre[order], post[order]
    s = pre.size
    g = rng.uniform(0.0, 1.0, s)
    de = rng.choice([-40.0, 0.0, 60.0, 150.0], s)
    elo = rng.uniform(-2.0, 5.0, s)
    ehi = elo + rng.uniform(5.0, 25.0, s)
    network = sns.sns_network(params, pre, post, g, de, e_lo=elo, e_hi=ehi)
    return network, params, (pre, post, g, de, elo, ehi)


def test_sparse_network_matches_an_independent_reference():
    rng = np.random.default_rng(7)
    network, params, synapses = random_network(60, 10, rng)
    state = sns.initial_state(network, u=rng.uniform(-5.0, 25.0, 60))
    u, h = state.u.copy(), state.h.copy()
    dt = 0.1
    for _ in range(300):
        current = rng.uniform(-2.0, 6.0, 60)
        sns.step_inplace(network, state, current, dt)
        u, h = reference_euler_step(u, h, current, params, synapses, dt)
    np.testing.assert_allclose(state.u, u, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(state.h, h, rtol=1e-10, atol=1e-12)


def test_large_network_storage_is_sparse():
    rng = np.random.default_rng(0)
    n = 10_000
    params = sns.SNSParams(n_neurons=n)
    pre = np.repeat(np.arange(n), 10)
    network = sns.sns_network(params, pre, rng.integers(0, n, pre.size), 0.1, 50.0)
    assert network.n_synapses == 100_000
    stored = sum(array.nbytes for array in network._kernel_args)
    assert stored < 10 * 2**20  # a dense n x n float64 matrix alone would be 800 MB
    state = sns.initial_state(network)
    sns.step_inplace(network, state, np.ones(n), 0.1)
    assert np.isfinite(state.u).all() and state.u.max() > 0.0


@pytest.mark.parametrize("method", METHODS)
def test_batch_copies_are_independent_runs(method):
    rng = np.random.default_rng(3)
    network, _, _ = random_network(20, 5, rng)
    currents = rng.uniform(0.0, 5.0, (50, 3, 20))
    u0 = rng.uniform(0.0, 20.0, (3, 20))
    batch_final, batch_rec = sns.simulate(
        network, sns.initial_state(network, u=u0, batch_size=3), currents, 0.2, method
    )
    for b in range(3):
        final, rec = sns.simulate(
            network, sns.initial_state(network, u=u0[b]), currents[:, b], 0.2, method
        )
        np.testing.assert_array_equal(batch_final.u[b], final.u)
        np.testing.assert_array_equal(batch_rec.u[:, b], rec.u)


@pytest.mark.parametrize("method", METHODS)
def test_step_is_pure_and_matches_step_inplace_and_simulate(method):
    rng = np.random.default_rng(5)
    network, _, _ = random_network(15, 4, rng)
    currents = rng.uniform(0.0, 5.0, (20, 15))
    start = sns.initial_state(network, u=rng.uniform(0.0, 20.0, 15))
    before = start.u.copy()
    pure = start
    inplace = start.copy()
    for current in currents:
        pure = sns.step(network, pure, current, 0.1, method)
        sns.step_inplace(network, inplace, current, 0.1, method)
    np.testing.assert_array_equal(start.u, before)
    np.testing.assert_array_equal(pure.u, inplace.u)
    np.testing.assert_array_equal(pure.h, inplace.h)
    final, rec = sns.simulate(network, start, currents, 0.1, method)
    np.testing.assert_array_equal(final.u, inplace.u)
    np.testing.assert_array_equal(rec.u[-1], inplace.u)


@pytest.mark.parametrize("method", METHODS)
def test_n_steps_in_one_call_equal_as_many_single_steps(method):
    rng = np.random.default_rng(6)
    network, _, _ = random_network(15, 4, rng)
    current = rng.uniform(0.0, 5.0, 15)
    single = sns.initial_state(network, u=rng.uniform(0.0, 20.0, 15))
    batched = single.copy()
    for _ in range(7):
        sns.step_inplace(network, single, current, 0.1, method)
    sns.step_inplace(network, batched, current, 0.1, method, n_steps=7)
    np.testing.assert_array_equal(batched.u, single.u)
    np.testing.assert_array_equal(batched.h, single.h)


def test_a_bad_n_steps_or_a_blow_up_within_them_is_named():
    network = sns.sns_network(sns.SNSParams(n_neurons=2, c_mem=0.01), [0], [1], 50.0, 40.0)
    state = sns.initial_state(network, u=[20.0, 0.0])
    with pytest.raises(ValueError, match="^n_steps:"):
        sns.step_inplace(network, state, np.zeros(2), 0.1, n_steps=0)
    # C = 0.01 nF under 50 uS: the Euler step of 0.1 ms diverges; the step is reported.
    with pytest.raises(ValueError, match=r"^state\.u: expected finite values, .* at step \d+$"):
        sns.step_inplace(network, state, np.zeros(2), 0.1, n_steps=10_000)


def test_shared_current_broadcasts_over_copies_and_scalars_broadcast_over_neurons():
    params = sns.SNSParams(n_neurons=3)
    state = sns.initial_state(params, batch_size=2)
    sns.step_inplace(params, state, 1.0, 0.5)
    np.testing.assert_allclose(state.u, 0.1)  # dt/C * I = 0.5/5
    sns.step_inplace(params, state, np.array([0.0, 1.0, 2.0]), 0.5)
    np.testing.assert_allclose(state.u[0], state.u[1])


def test_from_pairs_keeps_each_synapse_with_its_own_parameters():
    synapses = sns.GradedSynapses.from_pairs(
        3, [2, 0, 1, 0], [0, 1, 2, 2], [1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0]
    )
    pre = synapses.projection.pre
    post = synapses.projection.indices
    by_pair = {
        (int(a), int(b)): (g, e)
        for a, b, g, e in zip(pre, post, synapses.g_max, synapses.delta_e, strict=True)
    }
    assert by_pair == {
        (2, 0): (1.0, 10.0),
        (0, 1): (2.0, 20.0),
        (1, 2): (3.0, 30.0),
        (0, 2): (4.0, 40.0),
    }
    network = sns.SNSNetwork(sns.SNSParams(n_neurons=3), synapses)
    assert network.n_synapses == 4


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


@pytest.fixture
def small():
    network = sns.sns_network(
        sns.SNSParams(n_neurons=3, g_nap=[1.0, 0.0, 0.0]), [0, 1], [1, 2], 0.5, 40.0
    )
    return network, sns.initial_state(network)


@pytest.mark.parametrize("dt", [-0.1, 0.0, float("nan"), float("inf"), "fast"])
def test_bad_dt_raises_naming_dt(small, dt):
    network, state = small
    with pytest.raises(ValueError, match="^dt: expected a finite number > 0"):
        sns.step_inplace(network, state, np.zeros(3), dt)
    with pytest.raises(ValueError, match="^dt:"):
        sns.simulate(network, state, np.zeros((2, 3)), dt)


def test_non_finite_input_or_state_raises_and_leaves_the_state_unchanged(small):
    network, state = small
    before = state.u.copy()
    with pytest.raises(ValueError, match=r"^current: expected finite values, .* at neuron 1$"):
        sns.step_inplace(network, state, np.array([0.0, np.nan, 0.0]), 0.1)
    np.testing.assert_array_equal(state.u, before)
    with pytest.raises(ValueError, match=r"^current: .* at neuron 2 at step 1$"):
        sns.simulate(network, state, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.inf]]), 0.1)
    state.u[0] = np.nan
    with pytest.raises(ValueError, match=r"^state\.u: expected finite values"):
        sns.step_inplace(network, state, np.zeros(3), 0.1)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"c_mem": [5.0, -1.0]}, r"^c_mem: expected values > 0, got .*-1\.0.* at neuron 1$"),
        ({"g_mem": 0.0}, r"^g_mem: expected values > 0"),
        ({"g_nap": -0.5}, r"^g_nap: expected values >= 0"),
        ({"tau_h_max": 0.0}, r"^tau_h_max: expected values > 0"),
        ({"bias": float("nan")}, r"^bias: expected finite values"),
        (
            {"c_mem": [1.0, 2.0], "g_mem": [1.0, 2.0, 3.0]},
            r"^g_mem: expected a scalar or shape \(2,\)",
        ),
        ({"e_nap": "high"}, r"^e_nap: expected real numbers"),
    ],
)
def test_bad_neuron_parameters_raise_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        sns.SNSParams(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"g_max": [0.5, -0.1]},
            r"^g_max: expected values >= 0 \(uS\), got .*-0\.1.* at synapse 1$",
        ),
        ({"e_hi": 0.0}, r"^e_hi: expected values > e_lo"),
        ({"delta_e": [1.0, 2.0, 3.0]}, r"^delta_e: expected a scalar or shape \(2,\)"),
        ({"post": [1, 5]}, r"^post: expected values in \[0, 2\]"),
        ({"post": [1]}, r"^post: expected the shape of pre"),
    ],
)
def test_bad_synapses_raise_naming_the_field(kwargs, message):
    args = {"pre": [0, 1], "post": [1, 2], "g_max": 0.5, "delta_e": 40.0} | kwargs
    with pytest.raises(ValueError, match=message):
        sns.sns_network(sns.SNSParams(n_neurons=3), **args)


def test_mismatched_shapes_raise(small):
    network, state = small
    with pytest.raises(ValueError, match=r"^current: expected shape \(3,\), got \(4,\)"):
        sns.step_inplace(network, state, np.zeros(4), 0.1)
    with pytest.raises(ValueError, match=r"^state: expected 3 neurons, got 2"):
        sns.step_inplace(network, sns.initial_state(sns.SNSParams(n_neurons=2)), np.zeros(3), 0.1)
    with pytest.raises(ValueError, match=r"^h: expected the shape of u"):
        sns.SNSState(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"^u: expected a value broadcastable to \(3,\)"):
        sns.initial_state(network, u=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"^synapses: expected a projection over the 3 neurons"):
        sns.SNSNetwork(
            sns.SNSParams(n_neurons=3), sns.GradedSynapses.from_pairs(4, [0], [1], 1.0, 1.0)
        )
    with pytest.raises(ValueError, match=r"^projection: expected n_pre == n_post"):
        sns.GradedSynapses(Projection.from_pairs(2, 3, [0], [1]), 1.0)
    with pytest.raises(ValueError, match=r"^current: expected shape \(T, 3\)"):
        sns.simulate(network, state, np.zeros((5, 4)), 0.1)


def test_unknown_method_raises(small):
    network, state = small
    with pytest.raises(ValueError, match=r"^method: expected one of \['euler', 'rk4'\]"):
        sns.step_inplace(network, state, np.zeros(3), 0.1, "midpoint")
    sns.step_inplace(network, state, np.zeros(3), 0.1, "rk4")  # the plain string is accepted


def test_synapses_of_one_presynaptic_neuron_share_one_activation():
    # With one threshold pair per presynaptic neuron the clip is computed once per neuron,
    # not once per synapse; a synapse with its own thresholds gets its own channel.
    rng = np.random.default_rng(3)
    n = 50
    pre = np.repeat(np.arange(n), 8)
    post = rng.integers(0, n, pre.size)
    e_hi = np.full(pre.size, 20.0)
    uniform = sns.sns_network(sns.SNSParams(n_neurons=n), pre, post, 0.1, 50.0, e_hi=e_hi)
    assert uniform._kernel_args[1].shape[0] == n
    e_hi[0] = 30.0
    mixed = sns.sns_network(sns.SNSParams(n_neurons=n), pre, post, 0.1, 50.0, e_hi=e_hi)
    assert mixed._kernel_args[1].shape[0] == n + 1


def test_per_neuron_initial_values_broadcast_over_a_batch():
    network = sns.sns_network(sns.SNSParams(n_neurons=3, g_nap=1.0), [0], [1], 0.5, 50.0)
    state = sns.initial_state(network, u=[1.0, 2.0, 3.0], h=[0.1, 0.2, 0.3], batch_size=2)
    np.testing.assert_array_equal(state.u, [[1.0, 2.0, 3.0]] * 2)
    np.testing.assert_array_equal(state.h, [[0.1, 0.2, 0.3]] * 2)
    sns.step_inplace(network, state, np.zeros(3), 0.1)
    np.testing.assert_array_equal(state.u[0], state.u[1])
