"""Izhikevich neuron: firing patterns of the presets, integration, robustness, validation.

Currents are those of Izhikevich's own figure code, ``figure1.m`` (izhikevich.org, Nov. 2003),
which draws Fig. 2 of Izhikevich (2003) and Fig. 1 of Izhikevich (2004):

* RS: step to I = 14; IB: I = 11; CH, FS, LTS: I = 10; TC: I = 1.5 (tonic mode) and a hold at
  I = -25 released to 0 (rebound burst); RZ: baseline I = -0.5 with brief pulses;
* class 1 (2004 Fig. 1G): the ramp I = 0.075 (t - 30) over [0, 20]; class 2 (Fig. 1H): the ramp
  I = -0.5 + 0.015 (t - 30). The f-I tests sweep constant steps over those ranges.

Every pattern is checked with forward Euler at dt = 0.25 ms (figure1.m's resolution), with the
clipped two-half-step scheme at dt = 0.5 ms and with the published 2003 scheme at 0.25 ms: it
advances u with the overshoot of v past v_peak in the step of a spike, which depends on where
in the step the spike falls, so at 0.5 ms a fast-spiking cell's intervals scatter by 13%
(coefficient of variation; 0.1 is the pattern's bound).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from locomotor.neural import izhikevich as iz
from locomotor.neural import synapses as sy
from locomotor.neural.integrators import Integrator
from locomotor.neural.izhikevich import IzhikevichMethod, IzhikevichPreset
from locomotor.neural.projections import Projection, fixed_probability

SCHEMES = [
    pytest.param(IzhikevichMethod.EULER, 0.25, id="euler-0.25ms"),
    pytest.param(IzhikevichMethod.HALF_STEP_V_CLIPPED, 0.5, id="half_step_v_clipped-0.5ms"),
    pytest.param(IzhikevichMethod.IZHIKEVICH_2003, 0.25, id="izhikevich_2003-0.25ms"),
]


def step_response(name, current, duration_ms, dt, method, *, v0=None):
    """Spike times (ms) and v trace of one neuron driven by ``current(t)`` (vectorised)."""
    params = iz.IzhikevichParams.from_preset(name)
    n_steps = int(round(duration_ms / dt))
    t = np.arange(n_steps) * dt
    drive = np.asarray(current(t), dtype=np.float64).reshape(n_steps, 1)
    state = iz.initial_state(params) if v0 is None else iz.initial_state(params, v=v0)
    _, rec = iz.simulate(params, state, drive, dt, method, record_state=True)
    return rec.spike_times()[0], rec.v[:, 0]


def step_at(amplitude, onset_ms, baseline=0.0):
    return lambda t: np.where(t >= onset_ms, amplitude, baseline)


def steady_rates(name, currents, dt, method, duration_ms=3000.0, settle_ms=1000.0):
    """Firing rate (Hz) after ``settle_ms`` for a batch of constant currents."""
    params = iz.IzhikevichParams.from_preset(name)
    currents = np.asarray(currents, dtype=np.float64)
    state = iz.initial_state(params, batch_size=currents.size)
    n_steps = int(round(duration_ms / dt))
    drive = np.broadcast_to(currents[None, :, None], (n_steps, currents.size, 1))
    _, rec = iz.simulate(params, state, drive, dt, method)
    late = rec.spikes[int(round(settle_ms / dt)) :, :, 0]
    rates = np.zeros(currents.size)
    for k in range(currents.size):
        steps = np.flatnonzero(late[:, k])
        if steps.size >= 2:
            rates[k] = 1000.0 / (np.mean(np.diff(steps)) * dt)
    return rates


def rheobase(name, low, high, dt, method, resolution):
    """Smallest current of a sweep with sustained firing (by bisection on sweeps)."""
    for _ in range(6):
        currents = np.linspace(low, high, 41)
        rates = steady_rates(name, currents, dt, method, duration_ms=2000.0)
        firing = np.flatnonzero(rates > 0.0)
        assert firing.size, f"{name} does not fire in [{low}, {high}]"
        first = firing[0]
        assert first > 0, f"{name} already fires at {low}"
        low, high = currents[first - 1], currents[first]
        if high - low <= resolution:
            break
    return high


# --------------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------------


def test_presets_have_the_published_parameters():
    expected = {
        "arena_class_1": (0.02, -0.1, -55.0, 6.0, 0.04, 5.0, 140.0),
        "izhikevich_class_1": (0.02, -0.1, -55.0, 6.0, 0.04, 4.1, 108.0),
        "class_2": (0.2, 0.26, -65.0, 0.0, 0.04, 5.0, 140.0),
        "regular_spiking": (0.02, 0.2, -65.0, 8.0, 0.04, 5.0, 140.0),
        "intrinsically_bursting": (0.02, 0.2, -55.0, 4.0, 0.04, 5.0, 140.0),
        "chattering": (0.02, 0.2, -50.0, 2.0, 0.04, 5.0, 140.0),
        "fast_spiking": (0.1, 0.2, -65.0, 2.0, 0.04, 5.0, 140.0),
        "low_threshold_spiking": (0.02, 0.25, -65.0, 2.0, 0.04, 5.0, 140.0),
        "thalamo_cortical": (0.02, 0.25, -65.0, 0.05, 0.04, 5.0, 140.0),
        "resonator": (0.1, 0.26, -65.0, 2.0, 0.04, 5.0, 140.0),
    }
    assert {p.value for p in IzhikevichPreset} == set(expected)
    for name, values in expected.items():
        cell = iz.preset(name)
        assert (cell.a, cell.b, cell.c, cell.d, cell.k2, cell.k1, cell.k0) == values
        assert cell.v_peak == 30.0
        assert iz.PRESETS[IzhikevichPreset(name)] is cell


def test_resting_potential_is_an_equilibrium():
    params = iz.IzhikevichParams.from_cells(list(IzhikevichPreset))
    v = iz.resting_potential(params)
    dv = params.k2 * v * v + params.k1 * v + params.k0 - params.b * v
    np.testing.assert_allclose(dv, 0.0, atol=1e-9)
    names = [p.value for p in IzhikevichPreset]
    np.testing.assert_allclose(v[names.index("izhikevich_class_1")], -60.0)
    np.testing.assert_allclose(v[names.index("regular_spiking")], -70.0)
    np.testing.assert_allclose(v[names.index("arena_class_1")], -87.5)


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_regular_spiking_is_tonic_with_adaptation(method, dt):
    spikes, _ = step_response("regular_spiking", step_at(14.0, 15.0), 1000.0, dt, method)
    isi = np.diff(spikes)
    assert spikes.size >= 20
    assert isi[0] < isi[-1] / 3.0  # spike-frequency adaptation
    assert (isi[1:] > 20.0).all()  # tonic after the onset doublet, no bursts
    assert np.std(isi[-10:]) / np.mean(isi[-10:]) < 0.05


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_intrinsically_bursting_bursts_then_fires_tonically(method, dt):
    spikes, _ = step_response("intrinsically_bursting", step_at(11.0, 15.0), 1000.0, dt, method)
    isi = np.diff(spikes)
    assert (isi[:2] < 6.0).all()  # initial burst of three spikes
    assert (isi[2:] > 20.0).all()  # then single spikes
    assert np.std(isi[-10:]) / np.mean(isi[-10:]) < 0.1


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_chattering_fires_repeated_bursts(method, dt):
    spikes, _ = step_response("chattering", step_at(10.0, 15.0), 1000.0, dt, method)
    isi = np.diff(spikes)
    short = isi < 10.0
    long = isi > 25.0
    assert (short | long).all()  # bimodal: no intervals between the two modes
    assert long.sum() >= 10  # at least 10 bursts
    burst_sizes = np.diff(np.flatnonzero(long))  # spikes per burst between long gaps
    assert (burst_sizes >= 3).all()
    assert np.median(isi[long]) > 5.0 * np.median(isi[short])


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_fast_spiking_fires_fast_without_adaptation(method, dt):
    spikes, _ = step_response("fast_spiking", step_at(10.0, 15.0), 1000.0, dt, method)
    isi = np.diff(spikes)
    assert spikes.size > 90  # > 90 Hz over the step
    assert isi[-1] / isi[0] < 2.5  # practically no slowing down (RS: > 3, see above)
    assert np.std(isi[3:]) / np.mean(isi[3:]) < 0.1


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_low_threshold_spiking_adapts_and_has_a_low_threshold(method, dt):
    spikes, _ = step_response("low_threshold_spiking", step_at(10.0, 15.0), 1000.0, dt, method)
    isi = np.diff(spikes)
    assert 1000.0 / isi[-1] > 50.0  # high-frequency train ...
    assert isi[-1] / isi[0] > 3.0  # ... with noticeable adaptation
    lts = rheobase("low_threshold_spiking", 0.0, 8.0, dt, method, 0.05)
    rs = rheobase("regular_spiking", 0.0, 8.0, dt, method, 0.05)
    assert lts < 0.5 * rs


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_thalamo_cortical_has_tonic_and_rebound_burst_modes(method, dt):
    tonic, _ = step_response("thalamo_cortical", step_at(1.5, 30.0), 1000.0, dt, method)
    assert tonic.size >= 10
    assert (np.diff(tonic) > 10.0).all()  # single spikes, no burst, from rest

    release = 300.0
    rebound, v = step_response(
        "thalamo_cortical", lambda t: np.where(t < release, -25.0, 0.0), 800.0, dt, method
    )
    assert v[int(release / dt) - 1] < -80.0  # hyperpolarised while held
    assert rebound.size >= 3
    assert (rebound > release).all()
    assert rebound[2] < release + 50.0  # a burst right after the release
    assert rebound[1] - rebound[0] < 10.0
    assert (rebound < release + 150.0).all()  # then silent at I = 0


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_resonator_rings_and_starts_firing_at_a_nonzero_rate(method, dt):
    baseline = -0.5
    params = iz.IzhikevichParams.from_preset("resonator")
    rest = float(iz.resting_potential(params, baseline)[0])
    pulse = lambda t: np.where((t >= 100.0) & (t < 104.0), baseline + 1.0, baseline)  # noqa: E731
    spikes, v = step_response("resonator", pulse, 400.0, dt, method, v0=rest)
    assert spikes.size == 0  # subthreshold
    after = v[int(104.0 / dt) :]
    assert after.max() - rest > 2.0
    assert rest - after.min() > 0.5  # damped oscillation: undershoot below rest
    assert abs(v[-1] - rest) < 0.05

    rates = steady_rates("resonator", np.linspace(-0.5, 1.0, 61), dt, method)
    assert rates[0] == 0.0
    assert rates[rates > 0][0] > 20.0  # Hopf: jumps to a finite rate


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
@pytest.mark.parametrize(
    ("name", "low", "high"),
    [("arena_class_1", 15.0, 35.0), ("izhikevich_class_1", 0.0, 20.0)],
)
def test_class_1_rate_grows_continuously_from_zero(name, low, high, method, dt):
    currents = np.linspace(low, high, 201)
    rates = steady_rates(name, currents, dt, method)
    firing = rates > 0.0
    assert not firing[0] and firing[-1]
    first = np.flatnonzero(firing)[0]
    assert firing[first:].all()
    assert rates[first] < 10.0  # arbitrarily low rates near threshold
    assert (np.diff(rates[first:]) > -0.5).all()  # rate grows with the current
    assert rates[-1] > 5.0 * rates[first]


@pytest.mark.parametrize(("method", "dt"), SCHEMES)
def test_class_2_jumps_to_a_nonzero_rate(method, dt):
    currents = np.linspace(-0.5, 3.5, 401)
    rates = steady_rates("class_2", currents, dt, method)
    firing = np.flatnonzero(rates > 0.0)
    assert rates[0] == 0.0 and firing.size
    assert rates[firing[0]] > 20.0  # already > 20 Hz at the lowest suprathreshold current


# --------------------------------------------------------------------------------------------
# Integration schemes
# --------------------------------------------------------------------------------------------


def reference_clipped_half_step(cell, v, u, currents):
    """The clipped variant of the two-half-step update (not the published scheme: see
    :func:`published_2003_network`): detection after each half-step, v clipped to v_peak and
    the second half-step skipped, u advanced with the clipped v, then the reset; plain Python."""
    spikes = []
    for k, current in enumerate(currents):
        fired = False
        for _ in range(2):
            v = 0.5 * ((cell.k0 + ((current + cell.k2 * (v * v)) + cell.k1 * v)) - u) + v
            if v >= cell.v_peak:
                v = cell.v_peak
                fired = True
                break
        u = 1.0 * (cell.a * ((cell.b * v) - u)) + u
        if fired:
            spikes.append(k)
            v = cell.c
            u = u + cell.d
    return np.array(spikes), v, u


def test_clipped_half_step_scheme_matches_its_plain_python_update():
    cell = iz.preset("chattering")
    params = iz.IzhikevichParams.from_preset(cell)
    rng = np.random.default_rng(3)
    currents = 10.0 + rng.normal(0.0, 4.0, 500)
    state = iz.initial_state(params, v=-65.0, u=-13.0)
    final, rec = iz.simulate(params, state, currents[:, None], 1.0, "half_step_v_clipped")
    spikes, v, u = reference_clipped_half_step(cell, -65.0, -13.0, currents)
    np.testing.assert_array_equal(np.flatnonzero(rec.spikes[:, 0]), spikes)
    assert spikes.size > 20
    assert final.v[0] == v and final.u[0] == u


def test_former_half_step_v_name_runs_the_clipped_scheme():
    # Configs written before the rename say "half_step_v": they must run as they did.
    assert IzhikevichMethod("half_step_v") is IzhikevichMethod.HALF_STEP_V_CLIPPED
    assert IzhikevichMethod.HALF_STEP_V is IzhikevichMethod.HALF_STEP_V_CLIPPED
    params = iz.IzhikevichParams.from_preset("chattering")
    currents = np.full((400, 1), 10.0)
    runs = [
        iz.simulate(params, iz.initial_state(params), currents, 1.0, method)[1].spikes
        for method in ("half_step_v", IzhikevichMethod.HALF_STEP_V_CLIPPED)
    ]
    np.testing.assert_array_equal(runs[0], runs[1])
    stepper = iz.IzhikevichStepper(params, iz.initial_state(params), 1.0, "half_step_v")
    assert stepper.method is IzhikevichMethod.HALF_STEP_V_CLIPPED


# The network of Izhikevich (2003)'s published code, at 300 neurons of four types: regular
# spiking and chattering excitatory cells, fast-spiking and low-threshold-spiking inhibitory
# ones; dense random weights S = [0.5 rand(N, Ne), -rand(N, Ni)] (S[i, j] from j to i, self
# connections included), thalamic input 5 randn per step for every neuron (the published 2 randn
# of the inhibitory cells leaves the fast-spiking ones silent here).
PUBLISHED_TYPES = (("regular_spiking", 160), ("chattering", 80), ("fast_spiking", 30),
                   ("low_threshold_spiking", 30))
PUBLISHED_SEED = 2003


def published_network(n_steps, seed=PUBLISHED_SEED):
    """(cells per neuron, weights S (N, N), thalamic input (n_steps + 1, N)), from ``seed``."""
    rng = np.random.default_rng(seed)
    names = [name for name, count in PUBLISHED_TYPES for _ in range(count)]
    n = len(names)
    n_exc = sum(count for name, count in PUBLISHED_TYPES[:2])
    weights = np.hstack([0.5 * rng.random((n, n_exc)), -rng.random((n, n - n_exc))])
    thalamic = 5.0 * rng.standard_normal((n_steps + 1, n))
    return [iz.preset(name) for name in names], weights, thalamic


def published_2003_loop(cells, weights, thalamic, dt=1.0, engine_sum_order=True):
    """The published MATLAB loop of Izhikevich (2003), transcribed line by line to numpy.

    Per step: ``fired = v >= 30``; ``v(fired) = c; u(fired) += d``;
    ``I = thalamic + sum(S(:, fired), 2)``; ``v = v + 0.5 (0.04 v^2 + 5 v + 140 - u + I)``
    twice; ``u = u + a (b v - u)``. ``0.5`` and the u step are ``dt / 2`` and ``dt`` times
    (the published ``dt`` is 1 ms, where both are the same numbers). The column sum runs over
    the fired neurons in ascending order, one at a time. With ``engine_sum_order`` the
    right-hand side is summed as ``(140 + ((I + 0.04 v^2) + 5 v)) - u``, the same terms in the
    engine's order (floating-point addition is not associative: the one departure, so that
    the two can agree bit for bit); otherwise in the published order.

    Returns:
        (steps, neurons) of every spike, each at the step in which ``v`` crossed (the step
        before the published loop sees it), and the final ``v`` and ``u`` after the reset.
    """
    a, b, c, d = (np.array([getattr(cell, name) for cell in cells]) for name in "abcd")
    v = np.full(len(cells), -65.0)
    u = b * v
    spikes = []
    for k in range(thalamic.shape[0]):
        fired = np.flatnonzero(v >= 30.0)
        spikes.extend((k - 1, int(i)) for i in fired)
        v[fired] = c[fired]
        u[fired] = u[fired] + d[fired]
        if k == thalamic.shape[0] - 1:
            break  # the last row only detects the spikes of the step before
        synaptic = np.zeros(len(cells))
        for j in fired:
            synaptic += weights[:, j]
        current = thalamic[k] + synaptic
        for _ in range(2):
            if engine_sum_order:
                f = (140.0 + ((current + 0.04 * (v * v)) + 5.0 * v)) - u
            else:
                f = 0.04 * v**2 + 5.0 * v + 140.0 - u + current
            v = v + (0.5 * dt) * f
        u = u + dt * (a * (b * v - u))
    return spikes, v, u


def engine_published_network(cells, weights, dt):
    """The engine's network: the dense weights as instantaneous synapses.

    The published synapses add ``S`` to the input of the step after the spike only: an
    exponential synapse whose exact decay factor ``exp(-dt / tau)`` is 0.0 in float64 does
    the same (it delivers ``W`` at the end of the step of the spike, the next step reads it,
    and it is gone by the one after).
    """
    tau = 1e-4
    assert np.exp(-dt / tau) == 0.0
    n = len(cells)
    post, pre = np.nonzero(np.ones((n, n), dtype=bool))
    projection = Projection.from_pairs(n, n, pre, post, weights[post, pre], tau)
    return iz.IzhikevichNetwork(iz.IzhikevichParams.from_cells(cells), sy.SynapseParams(projection))


def engine_spikes(cells, weights, thalamic, dt, method):
    network = engine_published_network(cells, weights, dt)
    neurons = network.neurons
    state = iz.initial_state(network, v=-65.0, u=neurons.b * -65.0)
    final, rec = iz.simulate(network, state, thalamic[:-1], dt, method)
    steps, indices = np.nonzero(rec.spikes)
    return sorted(zip(steps.tolist(), indices.tolist(), strict=True)), final


# 1 ms is the published step; at 0.5 ms the same per-step noise drives the network less.
@pytest.mark.parametrize(("dt", "min_spikes"), [(1.0, 1500), (0.5, 450)])
def test_izhikevich_2003_matches_the_published_loop_spike_for_spike(dt, min_spikes):
    n_steps = int(1000.0 / dt)
    cells, weights, thalamic = published_network(n_steps)
    ours, final = engine_spikes(cells, weights, thalamic, dt, "izhikevich_2003")
    theirs, v, u = published_2003_loop(cells, weights, thalamic, dt)
    assert len(ours) > min_spikes  # an active network
    assert ours == sorted(theirs)
    np.testing.assert_array_equal(final.v, v)
    np.testing.assert_array_equal(final.u, u)


def test_izhikevich_2003_matches_the_published_summation_order_in_its_rates():
    # The published order of the sums changes rounding only; the network is chaotic, so the
    # spike trains split after a while (measured: at 1184 ms, after 2467 identical spikes),
    # but every type's spike count stays within 3% (measured: 2.0% at most, fast spiking).
    n_steps = 2000
    cells, weights, thalamic = published_network(n_steps)
    ours, _ = engine_spikes(cells, weights, thalamic, 1.0, "izhikevich_2003")
    theirs, _, _ = published_2003_loop(cells, weights, thalamic, engine_sum_order=False)
    assert ours[:2000] == sorted(theirs)[:2000]
    per_type = published_type_counts(ours), published_type_counts(theirs)
    for name, count in per_type[0].items():
        assert count == pytest.approx(per_type[1][name], rel=0.03), (name, per_type)


def published_type_counts(spikes):
    """Spikes per neuron type of :data:`PUBLISHED_TYPES`."""
    neurons = np.array([i for _, i in spikes])
    counts, start = {}, 0
    for name, count in PUBLISHED_TYPES:
        counts[name] = int(((neurons >= start) & (neurons < start + count)).sum())
        start += count
    return counts


def test_clipped_half_step_fires_more_than_the_published_scheme_at_one_ms():
    # Clipping v at v_peak takes away the overshoot that the published u step integrates:
    # u grows less at each spike and the neurons recover sooner. Measured over 2 s: 4209
    # spikes published, 4703 clipped (+11.7%), chattering cells 1291 and 1544 (+19.6%).
    cells, weights, thalamic = published_network(2000)
    counts = {
        method: published_type_counts(engine_spikes(cells, weights, thalamic, 1.0, method)[0])
        for method in ("izhikevich_2003", "half_step_v_clipped")
    }
    published, clipped = counts["izhikevich_2003"], counts["half_step_v_clipped"]
    assert min(published.values()) > 300, counts  # every type fires
    assert sum(clipped.values()) > 1.08 * sum(published.values()), counts
    assert clipped["chattering"] > 1.12 * published["chattering"], counts


def test_integrator_enum_member_is_accepted_for_euler():
    params = iz.IzhikevichParams.from_preset("regular_spiking")
    state = iz.initial_state(params)
    a = iz.step(params, state, 10.0, 0.5, Integrator.EULER)
    b = iz.step(params, state, 10.0, 0.5, "euler")
    assert a.v[0] == b.v[0]


@pytest.mark.parametrize("method", list(IzhikevichMethod))
def test_subthreshold_trajectory_converges_at_first_order(method):
    cell = iz.preset("regular_spiking")
    params = iz.IzhikevichParams.from_preset(cell)
    current = 1.5  # well below the rheobase (~3.9): a smooth approach to the new rest state
    v0, u0 = -70.0, -14.0
    horizon = 40.0

    def rhs(_t, y):
        v, u = y
        return [cell.k2 * v * v + cell.k1 * v + cell.k0 - u + current, cell.a * (cell.b * v - u)]

    exact = solve_ivp(rhs, (0.0, horizon), [v0, u0], method="DOP853", rtol=1e-12, atol=1e-12)
    v_exact = exact.y[0, -1]
    errors = []
    for dt in (0.2, 0.1, 0.05, 0.025):
        state = iz.initial_state(params, v=v0, u=u0)
        n_steps = int(round(horizon / dt))
        final, rec = iz.simulate(params, state, np.full((n_steps, 1), current), dt, method)
        assert not rec.spikes.any()
        errors.append(abs(final.v[0] - v_exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.15)


# --------------------------------------------------------------------------------------------
# Robustness, purity, batches
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", list(IzhikevichMethod))
@pytest.mark.parametrize("dt", [0.5, 5.0, 50.0, 1e3, 1e6])
def test_finite_inputs_never_give_nan(method, dt):
    params = iz.IzhikevichParams.from_cells(list(IzhikevichPreset))
    n = params.n_neurons
    rng = np.random.default_rng(0)
    magnitudes = np.array([1.0, 1e3, 1e6, 1e12, 1e300])
    currents = rng.choice(magnitudes, (200, n)) * rng.choice([-1.0, 1.0], (200, n))
    final, rec = iz.simulate(
        params, iz.initial_state(params), currents, dt, method, record_state=True
    )
    assert np.isfinite(rec.v).all() and np.isfinite(rec.u).all()
    assert (rec.v < params.v_peak).all()
    assert rec.spikes.any()


def test_step_is_pure_and_step_inplace_matches_simulate():
    params = iz.IzhikevichParams.from_cells(["regular_spiking", "fast_spiking", "chattering"])
    rng = np.random.default_rng(5)
    currents = rng.normal(8.0, 3.0, (400, 3))
    state = iz.initial_state(params)
    before = state.v.copy(), state.u.copy()
    stepped = iz.step(params, state, currents[0], 0.5)
    np.testing.assert_array_equal(state.v, before[0])
    np.testing.assert_array_equal(state.u, before[1])
    assert not np.array_equal(stepped.v, state.v)

    final, rec = iz.simulate(params, state, currents, 0.5, record_state=True)
    live = state.copy()
    for k in range(currents.shape[0]):
        iz.step_inplace(params, live, currents[k], 0.5)
        np.testing.assert_array_equal(live.spiked, rec.spikes[k])
        np.testing.assert_array_equal(live.v, rec.v[k])
    np.testing.assert_array_equal(live.u, final.u)
    assert rec.spikes.sum() > 30


def test_batch_copies_are_independent_and_equal_single_runs():
    params = iz.IzhikevichParams.from_cells(["regular_spiking", "intrinsically_bursting"])
    rng = np.random.default_rng(11)
    currents = rng.normal(9.0, 4.0, (300, 4, 2))
    batch = iz.initial_state(params, batch_size=4)
    final, rec = iz.simulate(params, batch, currents, 0.5, record_state=True)
    assert rec.spikes.shape == (300, 4, 2)
    for k in range(4):
        single_final, single = iz.simulate(params, iz.initial_state(params), currents[:, k], 0.5)
        np.testing.assert_array_equal(rec.spikes[:, k], single.spikes)
        np.testing.assert_array_equal(final.v[k], single_final.v)
    shared = iz.step(params, batch, np.full(2, 12.0), 0.5)  # (n,) input broadcast over copies
    np.testing.assert_array_equal(shared.v[0], shared.v[3])


def test_heterogeneous_population_equals_separate_neurons():
    names = ["regular_spiking", "fast_spiking", "izhikevich_class_1", "resonator"]
    params = iz.IzhikevichParams.concatenate(
        *[iz.IzhikevichParams.from_preset(name) for name in names]
    )
    currents = np.full((2000, 4), 10.0)
    _, rec = iz.simulate(params, iz.initial_state(params), currents, 0.5)
    for k, name in enumerate(names):
        alone = iz.IzhikevichParams.from_preset(name)
        _, single = iz.simulate(alone, iz.initial_state(alone), currents[:, :1], 0.5)
        np.testing.assert_array_equal(rec.spikes[:, k], single.spikes[:, 0])


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def test_bad_parameters_raise_naming_the_field():
    with pytest.raises(ValueError, match="^c: .*v_peak"):
        iz.IzhikevichCell(0.02, 0.2, 35.0, 8.0)
    with pytest.raises(ValueError, match="^k2: "):
        iz.IzhikevichCell(0.02, 0.2, -65.0, 8.0, k2=0.0)
    with pytest.raises(ValueError, match="^a: .*finite"):
        iz.IzhikevichCell(float("nan"), 0.2, -65.0, 8.0)
    with pytest.raises(ValueError, match="^b: .*shape"):
        iz.IzhikevichParams(a=np.full(3, 0.02), b=np.full(4, 0.2), c=-65.0, d=8.0, n_neurons=3)
    with pytest.raises(ValueError, match="^d: .*finite.*neuron 1"):
        iz.IzhikevichParams(a=0.02, b=0.2, c=-65.0, d=[8.0, np.inf])
    with pytest.raises(ValueError, match="^c: .*neuron 2"):
        iz.IzhikevichParams(a=0.02, b=0.2, c=[-65.0, -50.0, 40.0], d=8.0)
    with pytest.raises(ValueError, match="^n_neurons: "):
        iz.IzhikevichParams(a=0.02, b=0.2, c=-65.0, d=8.0, n_neurons=0)
    with pytest.raises(ValueError, match="^preset: .*'bogus'"):
        iz.preset("bogus")


def test_bad_step_arguments_raise_and_leave_the_state_unchanged():
    params = iz.IzhikevichParams.from_preset("regular_spiking", 3)
    state = iz.initial_state(params)
    v_before = state.v.copy()
    with pytest.raises(ValueError, match="^dt: .*-0.5"):
        iz.step_inplace(params, state, np.zeros(3), -0.5)
    with pytest.raises(ValueError, match="^dt: "):
        iz.step_inplace(params, state, np.zeros(3), float("nan"))
    with pytest.raises(ValueError, match="^current: .*neuron 1"):
        iz.step_inplace(params, state, np.array([1.0, np.nan, 1.0]), 0.5)
    with pytest.raises(ValueError, match=r"^current: expected shape \(3,\)"):
        iz.step_inplace(params, state, np.zeros(4), 0.5)
    with pytest.raises(ValueError, match="^method: .*'rk4'"):
        iz.step_inplace(params, state, np.zeros(3), 0.5, "rk4")
    with pytest.raises(ValueError, match="^current: .*step 2"):
        currents = np.zeros((5, 3))
        currents[2, 0] = np.inf
        iz.simulate(params, state, currents, 0.5)
    np.testing.assert_array_equal(state.v, v_before)
    state.v[1] = np.nan
    with pytest.raises(ValueError, match="^state.v: .*neuron 1"):
        iz.step_inplace(params, state, np.zeros(3), 0.5)
    other = iz.IzhikevichParams.from_preset("regular_spiking", 4)
    with pytest.raises(ValueError, match="^state: .*4 neurons"):
        iz.step(other, iz.initial_state(params), np.zeros(4), 0.5)


def test_bad_initial_state_arguments_raise():
    params = iz.IzhikevichParams.from_preset("regular_spiking", 3)
    with pytest.raises(ValueError, match="^v: .*finite"):
        iz.initial_state(params, v=[-65.0, np.nan, -65.0])
    with pytest.raises(ValueError, match="^u: .*broadcastable"):
        iz.initial_state(params, u=np.zeros(4))
    with pytest.raises(ValueError, match="^batch_size: "):
        iz.initial_state(params, batch_size=0)
    with pytest.raises(ValueError, match="^v: .*float64"):
        iz.IzhikevichState(
            np.zeros(3, np.float32),
            np.zeros(3),
            np.zeros(3, bool),
            iz.initial_state(params).synapses,
        )


def test_same_seed_gives_the_same_network_run_bit_for_bit():
    def run(seed):
        rng = np.random.default_rng(seed)
        neurons = iz.IzhikevichParams.from_cells(
            rng.choice(["regular_spiking", "fast_spiking", "chattering"], 50)
        )
        projection = fixed_probability(50, 50, 0.1, rng, weight=2.0)
        projection = projection.with_tau(rng.choice([5.0, 10.0, 30.0, 50.0], projection.n_synapses))
        network = iz.IzhikevichNetwork(
            neurons,
            (
                sy.SynapseParams(projection),
                sy.SynapseParams(projection.with_weights(-1.0), "alpha"),
            ),
        )
        assert network.channels_of(1) == slice(4, 8)
        currents = rng.normal(6.0, 3.0, (1000, 2, 50))
        state = iz.initial_state(network, batch_size=2)
        return iz.simulate(network, state, currents, 0.5, record_state=True)

    (final_a, rec_a), (final_b, rec_b), (_, rec_c) = run(9), run(9), run(10)
    np.testing.assert_array_equal(rec_a.spikes, rec_b.spikes)
    np.testing.assert_array_equal(rec_a.v, rec_b.v)
    np.testing.assert_array_equal(final_a.synapses.s1, final_b.synapses.s1)
    assert not np.array_equal(rec_a.spikes, rec_c.spikes)
    times = rec_a.spike_times()
    assert len(times) == 2 and len(times[0]) == 50
    np.testing.assert_array_equal(times[1][3], np.flatnonzero(rec_a.spikes[:, 1, 3]) * 0.5)
    assert rec_a.spikes.sum() > 500


# --------------------------------------------------------------------------------------------
# The closed-loop stepper
# --------------------------------------------------------------------------------------------


def mixed_network(rng, n, *, blocks=True):
    """Exponential (exact and Euler) and alpha projections with several taus and duplicates."""
    names = ["regular_spiking", "fast_spiking", "chattering", "class_2"]
    if blocks:  # long runs of identical neurons
        cells = np.repeat(names[:2], [n // 2, n - n // 2])
    else:  # a new type at almost every neuron
        cells = rng.choice(names, n)
    projections = []
    for kind, decay, weight in (
        ("exponential", "exact", 3.0),
        ("exponential", "euler", -2.0),
        ("alpha", "exact", 4.0),
    ):
        m = 6 * n
        pre, post = rng.integers(0, n, m), rng.integers(0, n, m)
        pre[:5], post[:5] = 0, 1  # the same pair five times: their weights add, in order
        weights = weight * rng.uniform(0.5, 1.5, m)
        tau = rng.choice([5.0, 10.0, 30.0], m)
        projection = Projection.from_pairs(n, n, pre, post, weights, tau)
        projections.append(sy.SynapseParams(projection, kind, decay))
    return iz.IzhikevichNetwork(iz.IzhikevichParams.from_cells(list(cells)), tuple(projections))


def assert_same_state(a, b):
    for name in ("v", "u", "spiked"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("s0", "s1", "since_ms"):
        assert getattr(a.synapses, name).tobytes() == getattr(b.synapses, name).tobytes()


@pytest.mark.parametrize("method", list(IzhikevichMethod))
@pytest.mark.parametrize("batch_size", [None, 3])
@pytest.mark.parametrize("blocks", [True, False])
def test_stepper_is_step_inplace_bit_for_bit(method, batch_size, blocks):
    rng = np.random.default_rng(17)
    n = 40
    network = mixed_network(rng, n, blocks=blocks)
    dt = 0.5 if method == IzhikevichMethod.EULER else 1.0
    currents = rng.normal(8.0, 6.0, (600, n))
    start = iz.initial_state(network, v=rng.uniform(-75.0, -55.0, n), batch_size=batch_size)
    reference = start.copy()
    stepper = iz.IzhikevichStepper(network, start.copy(), dt, method)
    for row in currents:
        out = stepper.step(row)
        iz.step_inplace(network, reference, row, dt, method)
        assert out is stepper.state.v
        assert_same_state(stepper.state, reference)
    assert reference.spiked.any() and reference.synapses.s1.any()
    assert stepper.spiked is stepper.state.spiked


def test_stepper_takes_any_current_step_inplace_takes_and_the_same_errors():
    rng = np.random.default_rng(3)
    network = mixed_network(rng, 12)
    batch = iz.initial_state(network, batch_size=2)
    stepper = iz.IzhikevichStepper(network, batch, 0.5)
    reference = batch.copy()
    for current in (
        np.full(12, 5.0),  # shared by both copies
        rng.normal(5.0, 2.0, (2, 12)),  # one row per copy
        np.arange(12),  # integers
        [3.0] * 12,  # a list
        7.5,  # a scalar
        rng.normal(5.0, 2.0, 24)[::2],  # not contiguous
    ):
        stepper.step(current)
        iz.step_inplace(network, reference, current, 0.5)
        assert_same_state(stepper.state, reference)

    before = batch.copy()
    with pytest.raises(ValueError, match="^current: .*neuron 3"):
        stepper.step(np.where(np.arange(12) == 3, np.nan, 1.0))
    with pytest.raises(ValueError, match=r"^current: expected shape \(12,\)"):
        stepper.step(np.zeros(13))
    with pytest.raises(ValueError, match="^current: "):
        stepper.step(np.zeros((12, 1)))
    assert_same_state(batch, before)  # every error left the state unchanged
    batch.u[1, 4] = np.inf
    with pytest.raises(ValueError, match="^state.u: .*neuron 4 of copy 1"):
        stepper.step(np.zeros(12))
    np.testing.assert_array_equal(batch.v, before.v)

    with pytest.raises(ValueError, match="^dt: "):
        iz.IzhikevichStepper(network, batch, 0.0)
    with pytest.raises(ValueError, match="^method: .*'rk4'"):
        iz.IzhikevichStepper(network, batch, 0.5, "rk4")
    with pytest.raises(ValueError, match="^state: .*13 neurons"):
        iz.IzhikevichStepper(mixed_network(rng, 13), batch, 0.5)


def test_stepper_alpha_replacement_is_exact_for_any_time_since_a_spike():
    # The stepper tabulates exp(-since / tau) for the times since a spike that stepping
    # produces; a since_ms set from outside (or beyond the table) is computed instead.
    rng = np.random.default_rng(8)
    n = 30
    projection = fixed_probability(n, n, 0.3, rng, weight=6.0)
    projection = projection.with_tau(rng.choice([5.0, 10.0, 50.0], projection.n_synapses))
    network = iz.IzhikevichNetwork(
        iz.IzhikevichParams.from_preset("arena_class_1", n),
        (sy.SynapseParams(projection, "alpha"),),
    )
    state = iz.initial_state(network)
    state.synapses.since_ms[:] = rng.choice([0.0, 0.7, 1.5 * 600, 3.0, np.inf], n)
    reference = state.copy()
    stepper = iz.IzhikevichStepper(network, state, 1.5, "half_step_v")
    currents = rng.uniform(0.0, 60.0, (1500, n))
    currents[500:1000] = 0.0  # a long pause: times since a spike beyond the table
    for row in currents:
        stepper.step(row)
        iz.step_inplace(network, reference, row, 1.5, "half_step_v")
        assert_same_state(state, reference)
    assert reference.synapses.s1.any()


def test_parameter_runs_and_per_neuron_parameters_give_the_same_steps(monkeypatch):
    rng = np.random.default_rng(12)
    network = mixed_network(rng, 64, blocks=True)
    assert network._table[iz._N_RUNS] == 2  # stepped run by run
    monkeypatch.setattr(iz, "_RUN_LENGTH", 10**9)
    columns = iz.IzhikevichNetwork(network.neurons, network.synapses)
    assert columns._table[iz._N_RUNS] == 0  # stepped with a parameter read per neuron
    currents = rng.normal(8.0, 6.0, (400, 64))
    state = iz.initial_state(network)
    (final_a, rec_a), (final_b, rec_b) = (
        iz.simulate(net, state, currents, 0.5, record_state=True) for net in (network, columns)
    )
    np.testing.assert_array_equal(rec_a.spikes, rec_b.spikes)
    np.testing.assert_array_equal(rec_a.v, rec_b.v)
    assert_same_state(final_a, final_b)


def test_copies_and_pickles_step_their_own_arrays():
    import copy
    import pickle

    rng = np.random.default_rng(6)
    network = mixed_network(rng, 20)
    state = iz.initial_state(network)
    currents = rng.normal(8.0, 5.0, (200, 20))
    for row in currents[:50]:
        iz.step_inplace(network, state, row, 0.5)
    snapshot = state.copy()
    clones = [copy.deepcopy(state), pickle.loads(pickle.dumps(state))]
    networks = [copy.deepcopy(network), pickle.loads(pickle.dumps(network))]
    stepper = iz.IzhikevichStepper(network, state, 0.5)
    stepper_clone = pickle.loads(pickle.dumps(stepper))
    assert stepper_clone.state is not state
    for row in currents[50:]:
        for clone, net in zip(clones, networks, strict=True):
            iz.step_inplace(net, clone, row, 0.5)
        stepper_clone.step(row)
    assert_same_state(state, snapshot)  # stepping the copies never touched the original
    for row in currents[50:]:
        stepper.step(row)
    for clone in (*clones, stepper_clone.state):
        assert_same_state(clone, state)


def test_state_arrays_at_any_offset_step_the_same():
    # A state built from views into larger buffers (the spike flags then are not 8-byte
    # aligned, and are scanned one by one) steps exactly like a freshly allocated one.
    rng = np.random.default_rng(14)
    n = 21
    network = mixed_network(rng, n)
    fresh = iz.initial_state(network)
    channels = network.n_channels
    floats = np.zeros(5 * n + 2 * n * channels + 3)
    flags = np.zeros(n + 1, dtype=bool)
    v, u, since = floats[1 : n + 1], floats[n + 1 : 2 * n + 1], floats[2 * n + 1 : 3 * n + 1]
    s0 = floats[3 * n + 1 : 3 * n + 1 + n * channels].reshape(n, channels)
    s1 = floats[3 * n + 1 + n * channels : 3 * n + 1 + 2 * n * channels].reshape(n, channels)
    v[:], u[:], since[:] = fresh.v, fresh.u, fresh.synapses.since_ms
    offset = iz.IzhikevichState(v, u, flags[1:], sy.SynapseState(s0, s1, since))
    stepper = iz.IzhikevichStepper(network, offset, 0.5)
    n_spikes = 0
    for row in rng.normal(10.0, 6.0, (300, n)):
        stepper.step(row)
        iz.step_inplace(network, fresh, row, 0.5)
        assert_same_state(offset, fresh)
        n_spikes += int(fresh.spiked.sum())
    assert n_spikes > 50
