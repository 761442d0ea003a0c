"""The dynamic-density growing neural gas: coverage, ageing, insertion, attention, seeds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from locomotor.perception.gng import (
    NO_ATTENTION,
    NO_EDGE,
    Attention,
    GngParams,
    GngState,
    sigmoid_term,
    update,
)


def plane(nx: int = 64, ny: int = 48) -> np.ndarray:
    """A depth camera's worth of points on the ground z = 0: 1.0 m x 0.8 m ahead."""
    x, y = np.meshgrid(np.linspace(0.2, 1.2, nx), np.linspace(-0.4, 0.4, ny))
    return np.column_stack((x.ravel(), y.ravel(), np.zeros(x.size)))


def mean_gap(state: GngState, points: np.ndarray) -> float:
    """Mean distance of the points to their nearest node, m."""
    nodes = state.position[state.active]
    return float(np.sqrt(((points[:, None, :] - nodes[None]) ** 2).sum(axis=2)).min(axis=1)
                 .mean())


def run(points: np.ndarray, frames: int, seed: int, params: GngParams | None = None,
        attention: Attention = NO_ATTENTION) -> GngState:
    params = params or GngParams()
    state = GngState.empty(params)
    rng = np.random.default_rng(seed)
    for _ in range(frames):
        update(state, params, points, rng, attention)
    return state


def test_a_plane_is_covered_within_forty_frames():
    points = plane()
    params = GngParams()
    state = GngState.empty(params)
    rng = np.random.default_rng(3)
    update(state, params, points, rng)
    # One frame grows only samples_per_update / insert_interval nodes: coverage is poor.
    assert state.n_nodes <= 2 + params.samples_per_update // params.insert_interval
    assert mean_gap(state, points) > 0.06
    for _ in range(39):
        update(state, params, points, rng)
    # 150 nodes on 0.8 m^2: cells of about 0.075 m, a mean gap of about 0.03 m.
    assert state.n_nodes >= 0.9 * params.max_nodes
    assert mean_gap(state, points) < 0.035
    # Nodes are means of points of the plane, so they stay on it.
    assert np.abs(state.position[state.active, 2]).max() < 1e-12
    # Every node has an edge, and edges join active nodes only.
    edges = state.edges()
    assert set(np.unique(edges)) == set(state.nodes())


def test_the_same_seed_gives_the_same_map_bit_for_bit():
    points = plane(32, 24)
    attention = Attention(0.15, (0.7, 0.0, 0.0))
    first = run(points, 15, seed=11, attention=attention)
    second = run(points, 15, seed=11, attention=attention)
    other = run(points, 15, seed=12, attention=attention)
    for name in ("position", "error", "utility", "strength", "age", "active"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name
    assert not np.array_equal(first.position, other.position)


def _three_nodes(params: GngParams, far_age: int) -> GngState:
    """Node 0 at the origin, node 1 next to it (edge of age 0), node 2 far off (edge 0-2)."""
    state = GngState.empty(params)
    state.position[:3] = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [1.0, 0.0, 0.0]]
    state.active[:3] = True
    state.age[0, 1] = state.age[1, 0] = 0
    state.age[0, 2] = state.age[2, 0] = far_age
    return state


@pytest.mark.parametrize("far_age, deleted", [(9, False), (10, True)])
def test_an_edge_past_its_maximum_age_is_deleted_with_its_lone_node(far_age, deleted):
    params = GngParams(samples_per_update=1, max_edge_age=10, insert_interval=1000)
    state = _three_nodes(params, far_age)
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    update(state, params, points, np.random.default_rng(0))
    # Node 0 wins: its edges age by one; 0-1 is then refreshed to age 0.
    assert state.age[0, 1] == 0
    if deleted:
        assert state.age[0, 2] == NO_EDGE and state.age[2, 0] == NO_EDGE
        assert not state.active[2]
        assert state.n_nodes == 2
    else:
        assert state.age[0, 2] == far_age + 1
        assert state.active[2]


def test_a_node_is_inserted_half_way_between_the_worst_node_and_its_worst_neighbour():
    params = GngParams(samples_per_update=1, insert_interval=1)
    state = GngState.empty(params)
    state.position[:2] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    state.active[:2] = True
    state.age[0, 1] = state.age[1, 0] = 0
    points = np.array([[0.2, 0.0, 0.0], [0.2, 0.0, 0.0]])
    update(state, params, points, np.random.default_rng(0))
    # Winner 0 moves by eps_winner towards x, its neighbour 1 by eps_neighbour.
    h0 = params.eps_winner * 0.2
    h1 = 1.0 + params.eps_neighbour * (0.2 - 1.0)
    error_0 = 0.2**2 * params.error_decay
    assert state.n_nodes == 3
    assert state.position[2] == pytest.approx([0.5 * (h0 + h1), 0.0, 0.0], abs=1e-15)
    assert state.age[0, 1] == NO_EDGE and state.age[0, 2] == 0 and state.age[2, 1] == 0
    assert state.error[0] == pytest.approx(params.error_split * error_0, rel=1e-12)
    assert state.error[2] == state.error[0]


def test_utility_removes_the_nodes_of_a_vanished_part_of_the_scene():
    points = plane()
    left = points[points[:, 0] < 0.7]

    def stranded(utility_ratio: float, seed: int) -> int:
        params = GngParams(utility_ratio=utility_ratio)
        state = run(points, 30, seed, params)
        rng = np.random.default_rng(seed + 100)
        for _ in range(10):
            update(state, params, left, rng)
        return int((state.position[state.active, 0] > 0.75).sum())

    # GNG-U clears the right half within ten frames; the plain GNG (k out of reach) keeps
    # most of its nodes there, joined by edges that never age (no input wins them).
    for seed in (1, 2):
        assert stranded(GngParams().utility_ratio, seed) <= 2
        assert stranded(1e300, seed) >= 30


def test_strength_and_search_probability_follow_eqs_1_and_2():
    for r, d in ((0.1, 0.0), (0.2, 0.5), (-1.0, 0.3), (0.3, 40.0)):
        exact = math.exp(-(r + d)) / (1.0 + math.exp(-(r + d)))
        assert sigmoid_term(r, d, 1.0) == pytest.approx(exact, rel=1e-12)
    # A length scale measures r and |h - mu| in its units.
    assert sigmoid_term(0.1, 0.2, 0.1) == pytest.approx(sigmoid_term(1.0, 2.0, 1.0))
    attention = Attention(0.15, (0.7, 0.0, 0.0))
    state = run(plane(32, 24), 3, seed=1, attention=attention)
    nodes = state.nodes()
    distance = np.linalg.norm(state.position[nodes] - attention.centre, axis=1)
    expected = np.exp(-(0.15 + distance)) / (1.0 + np.exp(-(0.15 + distance)))
    assert state.strength[nodes] == pytest.approx(expected, rel=1e-12)
    plain = run(plane(32, 24), 3, seed=1)
    assert np.all(plain.strength[plain.nodes()] == 1.0)


def test_attention_grows_more_nodes_inside_the_sphere():
    points = plane()
    attention = Attention(0.15, (0.7, 0.0, 0.0))

    def inside(state: GngState) -> int:
        nodes = state.position[state.active]
        return int((np.linalg.norm(nodes - attention.centre, axis=1) <= 0.15).sum())

    off = [inside(run(points, 40, seed)) for seed in (5, 6)]
    on = [inside(run(points, 40, seed, attention=attention)) for seed in (5, 6)]
    # The sphere holds 9 % of the plane: about 13 of 150 nodes when evenly spread.
    assert max(off) < 20
    assert min(on) > 1.5 * max(off)


def test_a_frame_uses_samples_per_update_inputs():
    params = GngParams(samples_per_update=123)
    state = GngState.empty(params)
    used = update(state, params, plane(32, 24), np.random.default_rng(0),
                  Attention(0.1, (0.7, 0.0, 0.0)))
    assert used == 123 and state.inputs[0] == 123


@pytest.mark.parametrize("name, value", [
    ("max_nodes", 2), ("max_nodes", 10.5), ("samples_per_update", 0), ("eps_winner", 0.0),
    ("eps_neighbour", 1.5), ("error_decay", 0.0), ("utility_ratio", 0.5),
    ("focus_share", -0.1), ("length_scale_m", 0.0), ("max_edge_age", 0),
])
def test_bad_parameters_are_refused_naming_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(GngParams(), **{name: value})


def test_bad_clouds_and_spheres_are_refused():
    params = GngParams()
    state = GngState.empty(params)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="points"):
        update(state, params, np.zeros((10, 2)), rng)
    with pytest.raises(ValueError, match="points"):
        update(state, params, np.array([[0.0, 0.0, np.nan], [1.0, 0.0, 0.0]]), rng)
    with pytest.raises(ValueError, match="max_nodes"):
        update(GngState.empty(GngParams(max_nodes=10)), params, plane(8, 6), rng)
    with pytest.raises(ValueError, match="centre"):
        Attention(0.1, (0.0, math.inf, 0.0))
