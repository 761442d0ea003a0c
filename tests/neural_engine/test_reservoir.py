"""Mushroom-body reservoir: lattice rule statistics, types, inputs, filters, reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.neural import izhikevich as iz
from locomotor.neural import reservoir as rs
from locomotor.neural.projections import LatticeMetric, lattice_distance
from locomotor.neural.reservoir import ReservoirConfig, build_reservoir


def build(seed=0, shape=None, **overrides):
    """A reservoir of ``ReservoirConfig(**overrides)``, ``shape`` its (rows, cols)."""
    if shape is not None:
        overrides.update(lattice_rows=shape[0], lattice_cols=shape[1])
    return build_reservoir(ReservoirConfig(**overrides), np.random.default_rng(seed))


def synapse_classes(reservoir):
    """Distance class, presynaptic and postsynaptic type of every synapse."""
    config = reservoir.config
    projection = reservoir.projection
    distance = lattice_distance(
        config.shape, projection.pre, projection.indices, torus=config.torus, metric=config.metric
    )
    types = reservoir.inhibitory.astype(int)
    return config.kernel.distance_class(distance), types[projection.pre], types[projection.indices]


def expected_classes(reservoir):
    """Expected count and variance of synapses per (distance class, pre type, post type)."""
    config = reservoir.config
    probability = rs.connection_probabilities(config, reservoir.inhibitory)
    sites = np.arange(config.n_neurons)
    distance = lattice_distance(
        config.shape, sites[:, None], sites[None, :], torus=config.torus, metric=config.metric
    )
    classes = config.kernel.distance_class(distance)
    types = reservoir.inhibitory.astype(int)
    mean = np.zeros((config.kernel.n_classes + 1, 2, 2))
    variance = np.zeros_like(mean)
    for pre in (0, 1):
        for post in (0, 1):
            pair = (types[:, None] == pre) & (types[None, :] == post)
            for m in range(config.kernel.n_classes + 1):
                p = probability[pair & (classes == m)]
                mean[m, pre, post] = p.sum()
                variance[m, pre, post] = (p * (1.0 - p)).sum()
    return mean, variance


def observed_classes(reservoir):
    classes, pre, post = synapse_classes(reservoir)
    counts = np.zeros((reservoir.config.kernel.n_classes + 1, 2, 2))
    np.add.at(counts, (classes, pre, post), 1.0)
    return counts


# --------------------------------------------------------------------------------------------
# The rule
# --------------------------------------------------------------------------------------------


def test_kernel_is_arena_eq_5():
    kernel = rs.SteppedKernel()
    distance = np.array([0.0, 1.0, math.sqrt(2.0), 2.0, math.sqrt(5.0), 3.0])
    np.testing.assert_array_equal(kernel(distance), [2.0, 2.0, 1.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(kernel.distance_class(distance), [0, 0, 1, 1, 2, 2])
    assert kernel.peak == 2.0


def test_probabilities_follow_the_table_and_the_torus():
    config = ReservoirConfig()
    inhibitory = np.zeros(64, dtype=bool)
    inhibitory[[9, 18]] = True  # (1, 1) and (2, 2)
    probability = rs.connection_probabilities(config, inhibitory)
    site = lambda row, col: 8 * row + col  # noqa: E731
    assert probability[site(0, 0), site(0, 1)] == pytest.approx(2 * 0.3)  # E->E, d = 1
    assert probability[site(0, 0), site(0, 7)] == pytest.approx(2 * 0.3)  # across the torus
    assert probability[site(0, 0), site(1, 1)] == pytest.approx(0.2)  # E->I, diagonal
    assert probability[site(1, 1), site(2, 2)] == pytest.approx(0.1)  # I->I, diagonal
    assert probability[site(2, 2), site(2, 4)] == pytest.approx(0.4)  # I->E, d = 2
    assert probability[site(1, 1), site(1, 2)] == pytest.approx(2 * 0.4)  # I->E, d = 1
    assert probability[site(0, 0), site(1, 2)] == 0.0  # d = sqrt 5
    assert probability[site(0, 0), site(7, 7)] == pytest.approx(0.3)  # diagonal via the wrap
    assert np.all(np.diag(probability) == 0.0)
    # Each excitatory neuron has 4 neighbours at k = 2 and 8 sites at k = 1, nothing else.
    excitatory_row = rs.connection_probabilities(config, np.zeros(64, dtype=bool))[site(4, 4)]
    assert np.count_nonzero(excitatory_row == 0.6) == 4
    assert np.count_nonzero(excitatory_row == 0.3) == 8
    assert np.count_nonzero(excitatory_row) == 12
    open_grid = rs.connection_probabilities(ReservoirConfig(torus=False), inhibitory)
    assert open_grid[site(0, 0), site(0, 7)] == 0.0


def test_euclidean_and_manhattan_give_the_same_rule_chebyshev_does_not():
    inhibitory = build().inhibitory
    euclidean = rs.connection_probabilities(ReservoirConfig(), inhibitory)
    manhattan = rs.connection_probabilities(ReservoirConfig(metric="manhattan"), inhibitory)
    chebyshev = rs.connection_probabilities(ReservoirConfig(metric="chebyshev"), inhibitory)
    np.testing.assert_array_equal(euclidean, manhattan)
    assert not np.array_equal(euclidean, chebyshev)
    assert ReservoirConfig().metric is LatticeMetric.EUCLIDEAN


def test_connection_counts_match_the_rule_on_a_large_lattice():
    reservoir = build(seed=3, shape=(40, 40))
    mean, variance = expected_classes(reservoir)
    counts = observed_classes(reservoir)
    inside = mean[:-1] > 0
    z = (counts[:-1][inside] - mean[:-1][inside]) / np.sqrt(variance[:-1][inside])
    assert inside.all()  # every class and type pair is populated
    assert np.all(np.abs(z) < 4.0), z
    assert counts[-1].sum() == 0  # nothing beyond d = 2
    assert not np.any(reservoir.projection.pre == reservoir.projection.indices)


def test_connection_counts_match_the_rule_over_seeds_of_the_paper_lattice():
    counts = np.zeros((3, 2, 2))
    mean = np.zeros_like(counts)
    variance = np.zeros_like(counts)
    for seed in range(40):
        reservoir = build(seed=seed)
        counts += observed_classes(reservoir)
        m, v = expected_classes(reservoir)
        mean += m
        variance += v
    z = (counts[:-1] - mean[:-1]) / np.sqrt(variance[:-1])
    assert np.all(np.abs(z) < 4.0), z
    assert counts[-1].sum() == 0


def test_a_rule_that_differs_is_detected():
    # The statistics test can fail: counts drawn with E->E at 0.2 miss the 0.3 expectation.
    drawn = build(seed=3, shape=(40, 40),
                  coefficients=rs.ConnectionCoefficients(excitatory_to_excitatory=0.2))
    claimed = build(seed=3, shape=(40, 40))
    mean, variance = expected_classes(claimed)
    z = (observed_classes(drawn)[:-1] - mean[:-1]) / np.sqrt(variance[:-1])
    assert np.max(np.abs(z[:, 0, 0])) > 10.0


# --------------------------------------------------------------------------------------------
# Types, input, weights
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("shape", "inhibitory", "inputs"), [((8, 8), 6, 10), ((20, 20), 40, 60)])
def test_inhibitory_share_and_exact_input_connectivity(shape, inhibitory, inputs):
    reservoir = build(shape=shape)
    n = shape[0] * shape[1]
    assert int(reservoir.inhibitory.sum()) == inhibitory
    assert abs(inhibitory / n - 0.1) <= 0.5 / n  # the nearest count to 10%
    assert reservoir.input_sites.size == inputs
    assert len(set(reservoir.input_sites.tolist())) == inputs
    if n == 400:
        assert inputs / n == 0.15  # exactly 15%
    np.testing.assert_array_equal(np.flatnonzero(reservoir.input_weights), reservoir.input_sites)
    assert np.all(reservoir.input_weights[reservoir.input_sites] == 1.0)


def test_input_current_is_proportional_to_the_input():
    reservoir = build()
    current = reservoir.input_current(5.0)
    np.testing.assert_array_equal(reservoir.input_current(30.0), 6.0 * current)
    assert np.all(current[reservoir.input_sites] == 5.0 * 7.5)
    assert np.count_nonzero(current) == 10


def test_weights_taus_and_neurons_follow_the_paper():
    reservoir = build(seed=1, shape=(20, 20))
    projection = reservoir.projection
    scaled = projection.weights / reservoir.config.weight_scale
    inhibitory_pre = reservoir.inhibitory[projection.pre]
    assert np.all((np.abs(scaled) >= 0.5) & (np.abs(scaled) <= 1.5))
    np.testing.assert_array_equal(scaled < 0, inhibitory_pre)
    assert np.mean(np.abs(scaled)) == pytest.approx(1.0, abs=0.05)
    assert set(np.unique(projection.tau_ms).tolist()) == {5.0, 10.0, 30.0, 50.0}
    assert set(np.unique(reservoir.readout_tau_ms).tolist()) == {5.0, 10.0, 30.0, 50.0}
    neurons = reservoir.network.neurons
    for name, value in (("a", 0.02), ("b", -0.1), ("c", -55.0), ("d", 6.0)):
        assert np.all(getattr(neurons, name) == value)
    assert reservoir.network.synapses[0].kind == "alpha"


# --------------------------------------------------------------------------------------------
# Stepping and synaptic outputs
# --------------------------------------------------------------------------------------------


def test_summed_alpha_output_is_the_unit_area_alpha_of_every_spike():
    reservoir = build()
    trace = reservoir.run(5.0, 100)
    h = reservoir.config.dt_ms / reservoir.readout_tau_ms
    expected = np.zeros_like(trace.z)
    for k in range(trace.n_steps):
        for s in np.flatnonzero(trace.spikes[: k + 1].any(axis=1)):
            m = k - s  # steps since the spikes of step s arrived
            expected[k] += trace.spikes[s] * h * (m * h) * np.exp(-m * h)
    np.testing.assert_allclose(trace.z, expected, rtol=1e-10, atol=1e-15)
    assert np.all((trace.z >= 0.0) & (trace.z <= 1.0))
    assert np.all(trace.z[0] == 0.0)
    assert trace.spikes.any(axis=0).sum() > 10  # activity spreads beyond the input neurons


def test_last_spike_output_follows_eq_3():
    reservoir = build(readout_filter="last_spike_alpha")
    trace = reservoir.run(7.0, 80)
    h = reservoir.config.dt_ms / reservoir.readout_tau_ms
    expected = np.zeros_like(trace.z)
    last = np.full(reservoir.n_neurons, -1)
    for k in range(trace.n_steps):
        last[trace.spikes[k]] = k
        m = np.where(last >= 0, k - last, 0)
        expected[k] = np.where(last >= 0, (m * h) * np.exp(1.0 - m * h), 0.0)
    np.testing.assert_allclose(trace.z, expected, rtol=1e-9, atol=1e-12)


def test_a_window_is_the_engine_run_under_the_input_current():
    # The lattice is stepped with the clipped two-half-step scheme, not the published one.
    reservoir = build()
    assert reservoir.config.method is iz.IzhikevichMethod.HALF_STEP_V_CLIPPED
    trace = reservoir.run(10.0, 60)
    current = np.tile(reservoir.input_current(10.0), (60, 1))
    runs = {
        method: iz.simulate(
            reservoir.network, iz.initial_state(reservoir.network), current, 1.5, method
        )[1]
        for method in ("half_step_v_clipped", "izhikevich_2003")
    }
    np.testing.assert_array_equal(trace.spikes, runs["half_step_v_clipped"].spikes)
    assert not np.array_equal(trace.spikes, runs["izhikevich_2003"].spikes)


def test_same_seed_same_reservoir_and_windows_bit_for_bit():
    first, second, other = build(seed=11), build(seed=11), build(seed=12)
    for name in ("indptr", "indices", "weights", "tau_ms"):
        np.testing.assert_array_equal(getattr(first.projection, name),
                                      getattr(second.projection, name))
    for name in ("inhibitory", "input_sites", "readout_tau_ms"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    a, b = first.run(13.0, 100), second.run(13.0, 100)
    assert a.z.tobytes() == b.z.tobytes()
    np.testing.assert_array_equal(a.spikes, b.spikes)
    assert first.run(13.0, 100).z.tobytes() == a.z.tobytes()  # every window starts from rest
    assert not np.array_equal(first.input_sites, other.input_sites) or not np.array_equal(
        first.projection.indices, other.projection.indices
    )


def test_any_size_works():
    for shape in ((1, 1), (1, 5), (3, 2)):
        reservoir = build(shape=shape)
        trace = reservoir.run(30.0, 10)
        assert trace.z.shape == (10, shape[0] * shape[1])
        assert reservoir.input_sites.size >= 1


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


def table(rows):
    return rs.ConnectionCoefficients.from_table(rows)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"lattice_rows": 0}, r"^lattice_rows = 0: expected an integer >= 1$"),
        ({"lattice_cols": 2.5}, r"^lattice_cols = 2.5: expected an integer >= 1$"),
        ({"lattice_cols": True}, r"^lattice_cols = True: expected an integer >= 1$"),
        ({"inhibitory_fraction": 1.5},
         r"^inhibitory_fraction = 1.5: expected a finite number in \[0, 1\]$"),
        ({"inhibitory_fraction": -0.1}, r"^inhibitory_fraction = -0.1: expected .* in \[0, 1\]"),
        ({"input_fraction": 1.01}, r"^input_fraction = 1.01: expected .* in \(0, 1\]$"),
        ({"input_fraction": 0.0}, r"^input_fraction = 0.0: expected a finite number in \(0, 1\]$"),
        ({"input_weight": math.inf}, r"^input_weight = inf: expected a finite number$"),
        ({"weight_low": 2.0}, r"^weight_high = 1.5: expected a value >= weight_low = 2.0$"),
        ({"weight_low": -0.5}, r"^weight_low = -0.5: expected a finite number > 0$"),
        ({"tau_choices_ms": (5.0, -1.0)},
         r"^tau_choices_ms = \(5.0, -1.0\): expected a finite number > 0 ms$"),
        ({"tau_choices_ms": ()}, r"^tau_choices_ms = \(\): expected at least one time constant$"),
        ({"readout_tau_choices_ms": (0.0,)}, r"^readout_tau_choices_ms = \(0.0,\): expected"),
        ({"input_scale": 0.0}, r"^input_scale = 0.0: expected a finite number > 0 mV/ms$"),
        ({"weight_scale": math.nan}, r"^weight_scale = nan: expected a finite number > 0 mV/ms$"),
        ({"dt_ms": 0.0}, r"^dt_ms = 0.0: expected a finite number > 0 ms$"),
        ({"coefficients": ((0.3, 0.2), (0.4, 0.1))}, r"^coefficients = .*: expected a "
                                                      "ConnectionCoefficients$"),
        ({"kernel": (1.0, 2.0)}, r"^kernel = \(1.0, 2.0\): expected a SteppedKernel$"),
        ({"method": "rk4"}, "method"),
        ({"readout_filter": "boxcar"}, "readout_filter"),
    ],
)
def test_bad_config_is_refused_in_one_line_naming_key_value_and_range(overrides, message):
    with pytest.raises(ValueError, match=message) as error:
        ReservoirConfig(**overrides)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("coefficients", "message"),
    [
        (((0.3, 0.2), (0.4, -0.1)),
         r"^inhibitory_to_inhibitory = -0.1: expected a finite number in \[0, 1\]$"),
        (((0.3, 0.2),), r"^coefficients = .*: expected a 2 x 2 table"),
    ],
)
def test_a_bad_coefficient_table_names_the_pair(coefficients, message):
    with pytest.raises(ValueError, match=message):
        table(coefficients)


def test_c_times_the_kernel_peak_must_be_a_probability():
    # The kernel peaks at 2, so C = 0.6 would connect a neighbouring pair with P = 1.2.
    with pytest.raises(ValueError, match=r"^coefficients.excitatory_to_excitatory = 0.6: "
                                         r"expected C \* k_max <= 1.*gives 1.2\)$"):
        ReservoirConfig(coefficients=table(((0.6, 0.2), (0.4, 0.1))))
    flat = rs.SteppedKernel(values=(1.0, 0.5))  # with k <= 1 the same C is a probability
    assert ReservoirConfig(coefficients=table(((0.6, 0.2), (0.4, 0.1))), kernel=flat)


def test_the_coefficient_table_round_trips_and_is_the_papers():
    assert rs.ConnectionCoefficients().table().tolist() == [list(r) for r in rs.MAASS_COEFFICIENTS]
    assert table(rs.MAASS_COEFFICIENTS) == rs.ConnectionCoefficients()


def test_numbers_become_plain_python_numbers():
    # The compiled step is specialised on the type of dt: an int or a numpy float given
    # here must reach it as the float the default is.
    config = ReservoirConfig(lattice_rows=np.int64(4), dt_ms=np.float32(1.5), input_scale=7,
                             tau_choices_ms=[5, 10])
    assert type(config.lattice_rows) is int and type(config.dt_ms) is float
    assert type(config.input_scale) is float
    assert config.tau_choices_ms == (5.0, 10.0) and type(config.tau_choices_ms[0]) is float
    assert config.shape == (4, 8) and config.n_neurons == 32


def test_bad_kernel_and_calls_are_refused():
    with pytest.raises(ValueError, match=r"^radii = \(2.0, 1.0\): expected strictly ascending"):
        rs.SteppedKernel(radii=(2.0, 1.0), values=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"^values = \(1.0, 2.0\): expected one value per radius"):
        rs.SteppedKernel(radii=(1.0,), values=(1.0, 2.0))
    with pytest.raises(ValueError, match=r"^values = \(-1.0, 1.0\): expected a finite .* >= 0$"):
        rs.SteppedKernel(values=(-1.0, 1.0))
    with pytest.raises(ValueError, match=r"^radii = \(-1.0, 2.0\): expected .* >= 0 lattice sp"):
        rs.SteppedKernel(radii=(-1.0, 2.0))
    with pytest.raises(ValueError, match="rng"):
        build_reservoir(ReservoirConfig(), 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="config"):
        build_reservoir({"lattice_rows": 8}, np.random.default_rng(0))  # type: ignore[arg-type]
    reservoir = build()
    with pytest.raises(ValueError, match="n_steps"):
        reservoir.run(5.0, 0)
    with pytest.raises(ValueError, match="value"):
        reservoir.run(math.inf, 10)
    with pytest.raises(ValueError, match="inhibitory"):
        rs.connection_probabilities(reservoir.config, np.zeros(10, dtype=bool))
