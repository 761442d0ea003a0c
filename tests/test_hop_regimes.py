"""Hopping regimes from stride sequences, and Benettin's twin estimate on maps of known exponent."""

import math

import numpy as np
import pytest

from locomotor.analysis.hop_regimes import (
    ABSOLUTE_TOL_M,
    CHAOS_THRESHOLD,
    LyapunovEstimate,
    benettin,
    classify_strides,
    renormalised,
    stride_period,
    stride_tolerance,
)

N = 60


def cycle(values, n=N):
    """``values`` repeated to ``n`` strides."""
    return np.resize(np.asarray(values, dtype=float), n)


# --- the period test and its tolerance ---------------------------------------------------


def test_the_tolerance_is_three_percent_of_the_mean_length_or_two_millimetres():
    assert stride_tolerance(cycle([0.3])) == pytest.approx(0.009)
    assert stride_tolerance(cycle([-0.6])) == pytest.approx(0.018)
    assert stride_tolerance(cycle([0.01])) == ABSOLUTE_TOL_M


def test_a_deviation_within_the_tolerance_keeps_the_period_and_one_beyond_breaks_it():
    tol = 0.01
    for deviation, period in ((0.99 * tol, 1), (1.01 * tol, None)):
        strides = cycle([0.3])
        strides[20] += deviation
        assert stride_period(strides, tol, max_period=1) == period


def test_the_smallest_period_is_found():
    assert stride_period(cycle([0.1, 0.2, 0.3, 0.4]), 1e-3) == 4
    assert stride_period(cycle([0.1, 0.2, 0.1, 0.2]), 1e-3) == 2
    assert stride_period(np.array([0.3]), 1e-3) is None  # no stride beyond the lag


# --- regimes of synthetic sequences ------------------------------------------------------


@pytest.mark.parametrize(("strides", "regime", "period"), [
    (cycle([0.33]), "forward-1", 1),
    (cycle([-0.6]), "backward-1", 1),
    (cycle([0.001]), "in-place-1", 1),
    (cycle([0.258, 0.283]), "forward-2", 2),
    (cycle([-0.5, -0.2]), "backward-2", 2),
    (cycle([0.3, 0.1, -0.2]), "period-3", 3),
    (cycle([0.1, 0.2, 0.3, 0.25, 0.15]), "higher-period", 5),
])
def test_periodic_sequences_are_named_by_period_and_direction(strides, regime, period):
    found = classify_strides(strides)
    assert (found.regime, found.period) == (regime, period)
    assert found.mean_stride_m == pytest.approx(strides.mean())
    assert found.n_strides == N


def test_a_noisy_three_cycle_within_the_tolerance_is_still_period_3():
    strides = cycle([0.3, 0.1, 0.2])
    tol = stride_tolerance(strides)
    noisy = strides + np.random.default_rng(0).uniform(-0.45 * tol, 0.45 * tol, N)
    assert classify_strides(noisy).regime == "period-3"
    louder = strides + np.random.default_rng(0).uniform(-2 * tol, 2 * tol, N)
    assert classify_strides(louder).period != 3


def test_a_random_sequence_is_aperiodic_and_chaotic_only_with_a_positive_exponent():
    strides = np.random.default_rng(1).uniform(0.1, 0.4, N)
    assert classify_strides(strides).regime == "aperiodic"  # no exponent measured
    assert classify_strides(strides, lyapunov=0.3).regime == "chaotic"
    for exponent in (-0.2, 0.0, CHAOS_THRESHOLD, math.nan):
        assert classify_strides(strides, lyapunov=exponent).regime == "aperiodic", exponent
    # A periodic sequence stays periodic whatever the exponent says.
    assert classify_strides(cycle([0.33]), lyapunov=0.3).regime == "forward-1"


def test_a_period_1_hop_scores_period_1_and_a_perturbed_copy_does_not():
    hop = cycle([0.32])
    assert classify_strides(hop).period == 1
    tol = stride_tolerance(hop)
    perturbed = hop.copy()
    perturbed[30::7] += 2.5 * tol  # every seventh hop from the 30th lands long
    found = classify_strides(perturbed)
    assert found.period != 1 and found.regime != "forward-1"


def test_too_few_strides_are_not_classified():
    assert classify_strides(cycle([0.3], 10), min_strides=50).regime == "too-few-hops"
    assert classify_strides(np.array([]), min_strides=2).regime == "too-few-hops"
    with pytest.raises(ValueError, match="min_strides = 1"):
        classify_strides(cycle([0.3]), min_strides=1)
    with pytest.raises(ValueError, match="finite"):
        classify_strides(np.array([0.3, math.inf] * 20))


# --- Benettin's twin estimate -------------------------------------------------------------


class MapTwins:
    """A map ``x -> step(x)`` run twice in lockstep (a TwinPair without MuJoCo)."""

    def __init__(self, step, x0, diverge_after=None):
        self.step = step
        self.reference = np.atleast_1d(np.asarray(x0, dtype=float))
        self.twin = self.reference.copy()
        self.diverge_after, self.advanced = diverge_after, 0

    def advance(self):
        if self.diverge_after is not None and self.advanced >= self.diverge_after:
            return False
        self.reference, self.twin = self.step(self.reference), self.step(self.twin)
        self.advanced += 1
        return True

    def states(self):
        return self.reference.copy(), self.twin.copy()

    def set_twin(self, state):
        self.twin = np.array(state, dtype=float)


def logistic(x):
    return 4.0 * x * (1.0 - x)


def test_renormalised_keeps_the_direction_at_distance_d0():
    reference, twin = np.array([1.0, 2.0]), np.array([4.0, 6.0])
    d, back = renormalised(reference, twin, 0.5)
    assert d == pytest.approx(5.0)
    np.testing.assert_allclose(back, [1.0 + 0.3, 2.0 + 0.4])
    with pytest.raises(ValueError, match="coincide"):
        renormalised(reference, reference.copy(), 0.5)


def test_the_logistic_map_at_r_4_has_exponent_ln_2():
    estimate = benettin(MapTwins(logistic, 0.3), 1e-7, 20_000, np.array([1.0]))
    assert estimate.completed
    assert estimate.exponent == pytest.approx(math.log(2.0), abs=0.02)


def test_a_contracting_linear_map_has_its_largest_eigenvalues_log():
    matrix = np.array([[0.5, 0.1], [0.0, 0.2]])
    estimate = benettin(MapTwins(lambda x: matrix @ x, [1.0, -1.0]), 1e-7, 200,
                        np.array([0.0, 1.0]))
    # After the first few intervals the separation lies along the slowest direction.
    assert estimate.log_growth[-100:] == pytest.approx(math.log(0.5), abs=1e-9)
    assert estimate.exponent < 0
    # Per time unit: two iterations an interval halve the exponent per interval's unit.
    per_unit = LyapunovEstimate(estimate.log_growth, 2.0, True)
    assert per_unit.exponent == pytest.approx(estimate.exponent / 2)


def test_a_diverging_pair_gives_the_intervals_done_and_says_so():
    estimate = benettin(MapTwins(logistic, 0.3, diverge_after=5), 1e-7, 50, np.array([1.0]))
    assert not estimate.completed and estimate.log_growth.size == 5
    assert math.isnan(LyapunovEstimate(np.array([]), 1.0, False).exponent)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"d0": 0.0}, "d0 = 0.0"),
    ({"n_intervals": 0}, "n_intervals = 0"),
    ({"direction": np.zeros(1)}, "direction"),
    ({"units_per_interval": -1.0}, "units_per_interval = -1.0"),
])
def test_benettin_refuses_bad_arguments(kwargs, message):
    arguments = {"d0": 1e-7, "n_intervals": 3, "direction": np.ones(1), **kwargs}
    with pytest.raises(ValueError, match=message):
        benettin(MapTwins(logistic, 0.3), **arguments)
