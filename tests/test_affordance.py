"""Affordance from the map: normals (eq. 3), non-homogeneous nodes, the box, footholds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from locomotor.perception.affordance import AffordanceParams, detect, normals_of
from locomotor.perception.gng import NO_ATTENTION, GngParams, GngState, update


def ground(nx: int = 64, ny: int = 48, slope: float = 0.0) -> np.ndarray:
    """Points on the ground z = slope x over 1.0 m x 0.8 m ahead."""
    x, y = np.meshgrid(np.linspace(0.2, 1.2, nx), np.linspace(-0.4, 0.4, ny))
    return np.column_stack((x.ravel(), y.ravel(), slope * x.ravel()))


def box_scene(centre: tuple[float, float], size: tuple[float, float, float]) -> np.ndarray:
    """The ground with a box on it: its top and its four sides, at the ground's spacing."""
    points = ground()
    inside = ((np.abs(points[:, 0] - centre[0]) <= size[0] / 2)
              & (np.abs(points[:, 1] - centre[1]) <= size[1] / 2))
    points[inside, 2] = size[2]
    step = 1.0 / 63
    heights = np.arange(step, size[2], step)
    sides = []
    for axis in (0, 1):
        other = 1 - axis
        along = np.arange(centre[other] - size[other] / 2, centre[other] + size[other] / 2,
                          step)
        for sign in (-1.0, 1.0):
            a, h = np.meshgrid(along, heights)
            side = np.empty((a.size, 3))
            side[:, axis] = centre[axis] + sign * size[axis] / 2
            side[:, other] = a.ravel()
            side[:, 2] = h.ravel()
            sides.append(side)
    return np.vstack([points, *sides])


def closed_loop(points: np.ndarray, frames: int, seed: int, params: AffordanceParams,
                attend: bool = True, state: GngState | None = None):
    """Map and detect for ``frames`` frames, the detector's sphere fed back to the map."""
    gng = GngParams()
    state = state or GngState.empty(gng)
    rng = np.random.default_rng(seed)
    attention = NO_ATTENTION
    for _ in range(frames):
        update(state, gng, points, rng, attention)
        found = detect(state, params)
        if attend:
            attention = found.attention
    return state, found


def test_a_flat_plane_has_vertical_normals_and_no_obstacle():
    state, found = closed_loop(ground(), 40, seed=2, params=AffordanceParams())
    nodes = state.nodes()
    has_normal = ~np.isnan(found.normals[nodes, 0])
    assert has_normal.mean() > 0.95
    normals = found.normals[nodes[has_normal]]
    assert normals == pytest.approx(np.broadcast_to([0.0, 0.0, 1.0], normals.shape), abs=1e-9)
    assert found.count == 0 and not found.non_homogeneous.any()
    assert found.attention == NO_ATTENTION and found.box_centre is None
    assert found.ground_z == pytest.approx(0.0, abs=1e-12)
    # Every node with a normal is a safe foothold.
    assert len(found.footholds) == has_normal.sum()


def test_a_slope_gives_its_own_normal_upward_at_every_node():
    slope = 0.3  # 16.7 degrees
    state, found = closed_loop(ground(slope=slope), 30, seed=4, params=AffordanceParams(),
                               attend=False)
    nodes = state.nodes()
    normals = found.normals[nodes]
    normals = normals[~np.isnan(normals[:, 0])]
    expected = np.array([-slope, 0.0, 1.0]) / np.hypot(slope, 1.0)
    assert len(normals) > 0.95 * len(nodes)
    assert normals == pytest.approx(np.broadcast_to(expected, normals.shape), abs=1e-9)
    # Leaning 16.7 degrees, past the default Theta of 10: every node is non-homogeneous.
    assert found.count == len(normals)
    assert np.nanmax(found.tilt_deg) == pytest.approx(np.degrees(np.arctan(slope)))


def _star(offsets: list[tuple[float, float, float]]) -> GngState:
    """Node 0 at the origin joined to a node at each offset."""
    state = GngState.empty(GngParams(max_nodes=10))
    for k, offset in enumerate(offsets, start=1):
        state.position[k] = offset
        state.active[k] = True
        state.age[0, k] = state.age[k, 0] = 0
    state.active[0] = True
    return state


def test_eq_3_around_a_node():
    # Four neighbours round a node in a plane tilted about x: that plane's normal.
    c, s = np.cos(0.4), np.sin(0.4)
    ring = [(1.0, 0.0, 0.0), (0.0, c, s), (-1.0, 0.0, 0.0), (0.0, -c, -s)]
    assert normals_of(_star(ring))[0] == pytest.approx([0.0, -s, c], abs=1e-12)
    # A border node (neighbours within half a turn) keeps its normal: the open side's pair
    # is skipped, not summed against the others.
    assert normals_of(_star([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]))[0] == pytest.approx(
        [0.0, 0.0, 1.0], abs=1e-12)
    # Neighbours on one line give no plane, hence no normal.
    assert np.isnan(normals_of(_star([(1.0, 0.0, 0.0), (-2.0, 0.0, 0.0)]))[0]).all()
    # A roof ridge: its two faces average to the vertical.
    ridge = [(1.0, 0.0, 0.0), (0.0, 1.0, -0.5), (-1.0, 0.0, 0.0), (0.0, -1.0, -0.5)]
    assert normals_of(_star(ridge))[0] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)


@pytest.mark.parametrize("centre, size", [
    ((0.7, 0.0), (0.3, 0.2, 0.04)),
    ((0.55, 0.12), (0.2, 0.25, 0.06)),
])
def test_a_box_on_the_ground_is_found_where_it_is(centre, size):
    params = AffordanceParams()
    state, found = closed_loop(box_scene(centre, size), 60, seed=1, params=params)
    # Non-homogeneous nodes lie on the box and around its foot, nowhere else.
    nodes = state.position[found.non_homogeneous]
    assert found.count >= 10
    assert np.all(np.abs(nodes[:, 0] - centre[0]) <= size[0] / 2 + 0.1)
    assert np.all(np.abs(nodes[:, 1] - centre[1]) <= size[1] / 2 + 0.1)
    assert found.centre[:2] == pytest.approx(centre, abs=0.03)
    assert found.density_m == pytest.approx(found.radius_m / found.count)
    assert found.attention.radius_m == pytest.approx(found.radius_m
                                                     + params.attention_margin_m)
    assert found.ground_z == pytest.approx(0.0, abs=1e-3)
    assert found.box_centre[:2] == pytest.approx(centre, abs=0.03)
    assert found.box_size[2] == pytest.approx(size[2], abs=0.015)
    assert found.box_size[:2] == pytest.approx(size[:2], abs=0.04)
    assert found.box_centre[2] == pytest.approx(size[2] / 2, abs=0.01)
    # Footholds: on the ground, clear of the box by the margin.
    feet = found.footholds
    assert len(feet) > 50
    assert np.abs(feet[:, 2]).max() <= params.height_threshold_m
    clear_x = np.abs(feet[:, 0] - centre[0]) - size[0] / 2
    clear_y = np.abs(feet[:, 1] - centre[1]) - size[1] / 2
    assert np.all(np.maximum(clear_x, clear_y) > params.foothold_margin_m - 0.04)


def test_a_sudden_box_is_found_in_the_first_frames_and_attention_sharpens_it():
    centre, size = (0.7, 0.0), (0.3, 0.2, 0.04)
    params = AffordanceParams()
    state, found = closed_loop(ground(), 40, seed=3, params=params)
    assert found.box_centre is None
    scene = box_scene(centre, size)
    _, first = closed_loop(scene, 2, seed=4, params=params, state=state)
    assert first.box_centre is not None
    assert first.box_centre[:2] == pytest.approx(centre, abs=0.06)
    _, blind = closed_loop(scene, 40, seed=5, params=params, attend=False,
                           state=state.copy())
    _, sharp = closed_loop(scene, 40, seed=5, params=params, state=state)
    # Attention puts more nodes on the box: more non-homogeneous ones, a smaller alpha.
    assert sharp.count > 1.2 * blind.count
    assert sharp.density_m < blind.density_m


@pytest.mark.parametrize("name, value", [
    ("max_tilt_deg", 0.0), ("max_tilt_deg", 90.0), ("foothold_tilt_deg", -1.0),
    ("height_threshold_m", 0.0), ("min_non_homogeneous", 0), ("max_spacing_m", 0.0),
])
def test_bad_parameters_are_refused_naming_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(AffordanceParams(), **{name: value})
