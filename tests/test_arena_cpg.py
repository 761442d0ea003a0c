"""Behavioural tests of the Arena CPG cell and the phase-locked network."""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.control.gaits import Gait, gait_offsets, hexapod_tree
from locomotor.neural.arena import (
    ArenaCellParams,
    ArenaNetworkParams,
    advance,
    cell_phase,
    edge_phase_error,
    limit_cycle,
    normalised_output,
    random_state,
    simulate,
    step,
    step_inplace,
)
from locomotor.neural.integrators import Integrator
from locomotor.neural.validation import IntegrationDiverged

TWO_PI = 2.0 * math.pi


def wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + math.pi) % TWO_PI - math.pi


def single_cell(period_s: float | None = None) -> ArenaNetworkParams:
    return ArenaNetworkParams(1, np.zeros((0, 2), int), np.zeros(0), period_s=period_s)


def upward_crossing_times(signal: np.ndarray, dt: float) -> np.ndarray:
    """Times of upward zero crossings, linearly interpolated between samples."""
    index = np.flatnonzero((signal[:-1] < 0.0) & (signal[1:] >= 0.0))
    fraction = -signal[index] / (signal[index + 1] - signal[index])
    return (index + fraction) * dt


def hexapod_with_motor_layer(
    gait: Gait, psi: np.ndarray, driven_first: bool = True
) -> ArenaNetworkParams:
    """6 leg cells (tree) + 18 motor cells driven by their leg + 1 cell driven by a motor cell."""
    tree_edges, tree_theta = hexapod_tree(gait)
    motor_edges = np.array([[6 + 3 * leg + joint, leg] for leg in range(6) for joint in range(3)])
    chained_edge = np.array([[24, 6]])
    driven_edges = np.vstack([motor_edges, chained_edge])
    driven_theta = np.concatenate([psi, [0.5]])
    parts = [(driven_edges, driven_theta, False, 2.0), (tree_edges, tree_theta, True, 1.0)]
    if not driven_first:
        parts.reverse()
    return ArenaNetworkParams(
        25,
        np.vstack([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        gain=np.concatenate([np.full(len(p[0]), p[3]) for p in parts]),
        bidirectional=np.concatenate([np.full(len(p[0]), p[2]) for p in parts]),
        period_s=1.0,
    )


def test_limit_cycle_is_cached_and_plausible():
    cycle = limit_cycle(ArenaCellParams())
    assert limit_cycle(ArenaCellParams()) is cycle
    # Close to harmonic: the linearised frequency at the origin is 1 rad per time unit, the
    # saturation slows it; the amplitude is of order 1.
    assert 2 * math.pi < cycle.period < 9.0
    assert 0.9 < cycle.amplitude < 1.1
    assert ArenaNetworkParams(1, np.zeros((0, 2), int), np.zeros(0)).amplitude == cycle.amplitude


def test_uncoupled_cell_converges_to_one_limit_cycle():
    params = single_cell()
    initial = np.array([[[0.01, 0.0]], [[2.0, 2.0]], [[-3.0, 0.5]], [[0.3, -0.2]], [[5.0, -4.0]]])
    dt = 0.01
    transient = simulate(params, initial, dt, 15_000, record_every=15_000)[-1]
    trajectory = simulate(params, transient, dt, 4_000)  # ~5 periods
    amplitudes = np.abs(trajectory[..., 0, 0]).max(axis=0)
    assert amplitudes.max() / amplitudes.min() - 1.0 < 0.01
    np.testing.assert_allclose(amplitudes, params.amplitude, rtol=0.01)
    for copy in range(initial.shape[0]):
        crossings = upward_crossing_times(trajectory[:, copy, 0, 1], dt)
        assert crossings.size >= 4
        periods = np.diff(crossings)
        np.testing.assert_allclose(periods, params.limit_cycle.period, rtol=0.01)
    # Normalised output spans [-1, 1] on the cycle.
    output = normalised_output(params, trajectory)
    assert np.abs(output).max() <= 1.0 + 1e-6
    assert np.abs(output).max() > 0.999


@pytest.mark.parametrize("period_s", [0.35, 1.0, 2.5])
def test_period_s_sets_the_period_in_seconds(period_s):
    params = single_cell(period_s)
    assert params.time_scale == pytest.approx(params.limit_cycle.period / period_s)
    dt = period_s / 500
    state = advance(params, np.array([[0.5, 0.0]]), dt, 20 * 500)
    trajectory = simulate(params, state, dt, 6 * 500)
    crossings = upward_crossing_times(trajectory[:, 0, 1], dt)
    np.testing.assert_allclose(np.diff(crossings), period_s, rtol=0.01)


def observed_order(params, state, dts, integrator, duration):
    reference = advance(params, state, 1e-4, round(duration / 1e-4), Integrator.RK4)
    errors = []
    for dt in dts:
        final = advance(params, state, dt, round(duration / dt), integrator)
        errors.append(np.abs(final - reference).max())
    errors = np.array(errors)
    return np.log2(errors[:-1] / errors[1:]), errors


@pytest.mark.parametrize("network", ["cell", "hexapod"])
@pytest.mark.parametrize(
    ("integrator", "dts", "expected"),
    [(Integrator.RK4, [0.2, 0.1, 0.05], 4.0), (Integrator.EULER, [0.02, 0.01, 0.005], 1.0)],
)
def test_integrator_convergence_order(network, integrator, dts, expected):
    if network == "cell":
        params = single_cell()
        state = np.array([[0.6, -0.3]])
    else:
        params = hexapod_with_motor_layer(Gait.WAVE, np.zeros(18))
        params = ArenaNetworkParams(
            params.n_cells, params.edges, params.theta, params.gain, params.bidirectional
        )  # dimensionless time
        state = random_state(params.n_cells, np.random.default_rng(3))
    orders, errors = observed_order(params, state, dts, integrator, duration=4.0)
    assert errors[-1] < errors[0]
    np.testing.assert_allclose(orders, expected, atol=0.25 * expected)


def pairwise_phase_error(state: np.ndarray, desired_phase: np.ndarray) -> np.ndarray:
    """Wrapped error of every pairwise phase difference (..., n, n), radians."""
    phase = cell_phase(state)
    actual = phase[..., :, None] - phase[..., None, :]
    wanted = desired_phase[:, None] - desired_phase[None, :]
    return wrap(actual - wanted)


@pytest.mark.parametrize("gait", list(Gait))
def test_network_phase_locks_to_gait_from_random_states(gait):
    edges, theta = hexapod_tree(gait)
    params = ArenaNetworkParams(6, edges, theta, gain=1.0, period_s=1.0)
    initial = random_state(6, np.random.default_rng(20240917), batch_size=20)
    desired = -TWO_PI * gait_offsets(gait)  # a lagging leg has a smaller phase
    steps_per_cycle = 200
    dt = params.period_s / steps_per_cycle
    settled = advance(params, initial, dt, 20 * steps_per_cycle)
    last_cycle = simulate(params, settled, dt, steps_per_cycle)

    initial_error = np.abs(pairwise_phase_error(initial, desired)).max() / TWO_PI
    assert initial_error > 0.1  # the test starts far from the pattern
    final_error = np.abs(pairwise_phase_error(last_cycle[-1], desired)).max() / TWO_PI
    assert final_error < 0.01
    # tanh makes the cycle slightly square, so the geometric phase difference ripples around
    # the imposed value within a cycle (< 0.01 cycle); its cycle mean is locked much tighter.
    ripple = np.abs(pairwise_phase_error(last_cycle, desired)).max() / TWO_PI
    assert ripple < 0.01
    mean_error = np.abs(pairwise_phase_error(last_cycle, desired).mean(axis=0)).max() / TWO_PI
    assert mean_error < 1e-3
    np.testing.assert_array_less(np.abs(edge_phase_error(params, last_cycle)), 0.01 * TWO_PI)


@pytest.mark.parametrize("driven_first", [True, False])
def test_driven_cells_lock_without_perturbing_drivers(driven_first):
    psi = np.tile([0.0, math.pi / 2, -2.0], 6)
    full = hexapod_with_motor_layer(Gait.WAVE, psi, driven_first=driven_first)
    assert full.driven_cells.tolist() == list(range(6, 25))
    assert full.oscillator_cells.tolist() == list(range(6))
    tree_edges, tree_theta = hexapod_tree(Gait.WAVE)
    legs_only = ArenaNetworkParams(6, tree_edges, tree_theta, gain=1.0, period_s=1.0)

    rng = np.random.default_rng(7)
    initial = random_state(25, rng, batch_size=3)
    dt = 1.0 / 200
    with_motor = simulate(full, initial, dt, 3000, record_every=10)
    without_motor = simulate(legs_only, initial[:, :6], dt, 3000, record_every=10)
    assert np.array_equal(with_motor[:, :, :6], without_motor)

    last_cycle = with_motor[-20:]
    motor_error = wrap(
        cell_phase(last_cycle[..., 6:24, :])
        - np.repeat(cell_phase(last_cycle[..., :6, :]), 3, axis=-1)
        - psi
    )
    assert np.abs(motor_error).max() / TWO_PI < 0.01
    assert np.abs(motor_error.mean(axis=0)).max() / TWO_PI < 1e-3
    chained_error = wrap(
        cell_phase(last_cycle[..., 24, :]) - cell_phase(last_cycle[..., 6, :]) - 0.5
    )
    assert np.abs(chained_error).max() / TWO_PI < 0.01


def test_batch_equals_separate_runs_and_seeds_reproduce():
    edges, theta = hexapod_tree(Gait.TETRAPOD)
    params = ArenaNetworkParams(6, edges, theta, gain=1.5, period_s=0.8)
    batch = random_state(6, np.random.default_rng(11), batch_size=4)
    assert np.array_equal(batch, random_state(6, np.random.default_rng(11), batch_size=4))
    assert not np.array_equal(batch, random_state(6, np.random.default_rng(12), batch_size=4))
    for integrator in Integrator:
        together = simulate(params, batch, 0.004, 500, integrator)
        for copy in range(batch.shape[0]):
            alone = simulate(params, batch[copy], 0.004, 500, integrator)
            assert np.array_equal(together[:, copy], alone)


def test_step_variants_agree_bit_for_bit_and_step_is_pure():
    params = hexapod_with_motor_layer(Gait.TRIPOD, np.zeros(18))
    state = random_state(25, np.random.default_rng(5))
    original = state.copy()
    stepped = step(params, state, 0.01)
    assert np.array_equal(state, original)
    assert not np.array_equal(stepped, state)
    in_place = state.copy()
    for _ in range(50):
        step_inplace(params, in_place, 0.01, "rk4")
    assert np.array_equal(in_place, advance(params, state, 0.01, 50))
    assert np.array_equal(in_place, simulate(params, state, 0.01, 50)[-1])
    assert np.array_equal(
        step(params, state, 0.01, "euler"), step(params, state, 0.01, Integrator.EULER)
    )
    assert np.array_equal(advance(params, state, 0.01, 0), state)


TREE = np.array([[0, 1], [1, 2], [2, 3]])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(n_cells=4, edges=[[0, 1], [1, 2], [2, 3], [3, 0]], theta=np.zeros(4)), "edges"),
        (dict(n_cells=4, edges=[[0, 1], [2, 3]], theta=np.zeros(2)), "edges"),
        (dict(n_cells=4, edges=[[0, 1], [1, 2], [2, 0]], theta=np.zeros(3)), "edges"),
        (dict(n_cells=4, edges=[[0, 1], [1, 2], [2, 4]], theta=np.zeros(3)), "edges"),
        (dict(n_cells=4, edges=[[0, 1], [1, 2], [-1, 3]], theta=np.zeros(3)), "edges"),
        (dict(n_cells=4, edges=[[0, 1], [1, 1], [2, 3]], theta=np.zeros(3)), "edges"),
        (dict(n_cells=4, edges=[[0.0, 1.0], [1, 2], [2, 3]], theta=np.zeros(3)), "edges"),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(2)), "theta"),
        (dict(n_cells=4, edges=TREE, theta=[0.0, np.nan, 0.0]), "theta"),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(3), gain=-1.0), "gain"),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(3), gain=[1.0, np.inf, 1.0]), "gain"),
        (
            dict(n_cells=4, edges=TREE, theta=np.zeros(3), bidirectional=[True, False]),
            "bidirectional",
        ),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(3), period_s=-1.0), "period_s"),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(3), period_s=0.0), "period_s"),
        (dict(n_cells=4, edges=TREE, theta=np.zeros(3), period_s=np.nan), "period_s"),
        (dict(n_cells=0, edges=np.zeros((0, 2), int), theta=np.zeros(0)), "n_cells"),
        # A driven cell inside the tree, two drivers for one cell, a cycle of driven edges.
        (
            dict(n_cells=3, edges=[[0, 1], [1, 2]], theta=np.zeros(2), bidirectional=[True, False]),
            "edges",
        ),
        (
            dict(
                n_cells=3,
                edges=[[0, 1], [2, 0], [2, 1]],
                theta=np.zeros(3),
                bidirectional=[True, False, False],
            ),
            "edges",
        ),
        (
            dict(
                n_cells=4,
                edges=[[0, 1], [2, 3], [3, 2]],
                theta=np.zeros(3),
                bidirectional=[True, False, False],
            ),
            "edges",
        ),
    ],
)
def test_bad_network_parameters_raise_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        ArenaNetworkParams(**kwargs)


def test_bad_cell_parameters_raise_value_error_naming_the_field():
    with pytest.raises(ValueError, match="^mu: expected"):
        ArenaCellParams(mu=np.nan)
    with pytest.raises(ValueError, match="^cell: expected"):
        limit_cycle(ArenaCellParams(mu=-0.5))  # stable focus: no limit cycle


@pytest.mark.parametrize("dt", [0.0, -0.01, np.nan, np.inf])
def test_bad_dt_raises(dt):
    params = ArenaNetworkParams(4, TREE, np.zeros(3))
    state = np.ones((4, 2))
    for call in (
        lambda: step(params, state, dt),
        lambda: step_inplace(params, state, dt),
        lambda: simulate(params, state, dt, 3),
    ):
        with pytest.raises(ValueError, match="^dt: expected"):
            call()


def test_bad_state_and_integrator_raise():
    params = ArenaNetworkParams(4, TREE, np.zeros(3))
    nan_state = np.ones((4, 2))
    nan_state[2, 1] = np.nan
    for call in (
        lambda: step(params, nan_state, 0.01),
        lambda: step_inplace(params, nan_state, 0.01),
        lambda: simulate(params, nan_state, 0.01, 3),
        lambda: step(params, np.ones((3, 2)), 0.01),
        lambda: step_inplace(params, np.ones((4, 2), dtype=np.float32), 0.01),
    ):
        with pytest.raises(ValueError, match="^state: expected"):
            call()
    # A divergence is its own kind of ValueError, so that a closed loop can call it unstable.
    with pytest.raises(IntegrationDiverged, match="^state: expected the integration to stay"):
        advance(params, np.full((4, 2), 1e300), 1e300, 5)
    with pytest.raises(ValueError, match="^integrator: expected"):
        step(params, np.ones((4, 2)), 0.01, "midpoint")
    with pytest.raises(ValueError, match="^n_steps: expected"):
        advance(params, np.ones((4, 2)), 0.01, -1)
    with pytest.raises(ValueError, match="^scale: expected"):
        random_state(4, np.random.default_rng(0), scale=0.0)
    with pytest.raises(ValueError, match="^rng: expected"):
        random_state(4, 0)  # type: ignore[arg-type]


def test_parameters_are_frozen():
    params = ArenaNetworkParams(4, TREE, np.zeros(3))
    with pytest.raises(AttributeError):
        params.period_s = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        params.theta[0] = 1.0
