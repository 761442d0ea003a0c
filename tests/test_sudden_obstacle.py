"""The sudden obstacle: parked out of reach, dropped onto flat or sloped ground ahead."""

import math
import pickle

import mujoco
import numpy as np
import pytest

from locomotor.bodies.cat import CAT_LEGS, cat, standing_excitation
from locomotor.bodies.mjcf import ROBOT_CONAFFINITY, ROBOT_CONTYPE, MjcfFragment, element
from locomotor.sim.model import build_body_model, compile_mjcf, compose_mjcf
from locomotor.worlds.natural import GrassWorld, SlopeWorld
from locomotor.worlds.obstacles import (
    PAPER_OBSTACLES,
    PARK_DEPTH,
    ObstacleDrop,
    ObstacleWorld,
    SuddenObstacle,
)
from locomotor.worlds.terrain import FlatWorld

BALL = 0.01


def ball_model(world):
    """``world`` and a free ball of radius BALL that collides with it as a robot does."""
    ball = MjcfFragment()
    body = element("body", name="ball", pos=(0.0, 0.0, 0.5))
    body.append(element("freejoint", name="ball_free"))
    body.append(element("geom", name="ball_geom", type="sphere", size=(BALL,), mass=0.05,
                        contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY))
    ball.worldbody.append(body)
    model = compile_mjcf(compose_mjcf([world.build(), ball], physics_dt=0.001,
                                      contact_timeconst=0.005))
    return model, mujoco.MjData(model)


def settle_ball(model, data, xy, seconds=0.5):
    """Drop the ball from 0.3 m above ``xy``; its height at rest, m."""
    data.qpos[:3] = (*xy, 0.3)
    data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    data.qvel[:] = 0.0
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return float(data.qpos[2])


def box_corners(model, data, geom):
    """The 8 corners of box ``geom`` in the world, m, bottom four first (local -z)."""
    half = model.geom_size[geom]
    signs = np.array([[sx, sy, sz] for sz in (-1, 1) for sx in (-1, 1) for sy in (-1, 1)])
    return data.geom_xpos[geom] + (signs * half) @ data.geom_xmat[geom].reshape(3, 3).T


def test_the_paper_presets_are_the_five_sizes_in_metres():
    sizes = {name: sorted(p.size) for name, p in PAPER_OBSTACLES.items()}
    assert sizes == {
        "flat_700x230x40": [0.04, 0.23, 0.70], "flat_300x200x40": [0.04, 0.20, 0.30],
        "slope_500x140x45": [0.045, 0.14, 0.50], "slope_200x100x50": [0.05, 0.10, 0.20],
        "slope_600x200x45": [0.045, 0.20, 0.60]}
    for name, preset in PAPER_OBSTACLES.items():
        assert preset.ground == name.split("_")[0]
        assert preset.size[1] >= preset.size[0]  # the long side across the path
        assert SuddenObstacle.paper(name, drop_time=1.0).size == preset.size


def test_the_parked_obstacle_is_out_of_reach_of_the_standing_cat():
    obstacle = SuddenObstacle.paper("flat_700x230x40", drop_time=1.0)
    spec = cat()
    plain = build_body_model(spec, FlatWorld())
    built = build_body_model(spec, ObstacleWorld(FlatWorld(), obstacle))
    model, data = built.model, mujoco.MjData(built.model)
    other = mujoco.MjData(plain.model)
    mujoco.mj_forward(model, data)
    box = model.geom(obstacle.geom).id
    assert data.geom_xpos[box][2] + 0.5 * obstacle.size[2] == pytest.approx(-PARK_DEPTH)
    fromto = np.zeros(6)
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != model.geom_bodyid[box]
             and model.geom_contype[g] == int(ROBOT_CONTYPE)]
    assert len(robot) > len(CAT_LEGS)
    nearest = min(mujoco.mj_geomDistance(model, data, box, g, 10.0, fromto) for g in robot)
    assert nearest > 0.9 * PARK_DEPTH
    # Standing, the cat moves exactly as it does without the obstacle in its world.
    excitation = standing_excitation(spec)
    data.ctrl[built.index.actuator] = excitation
    other.ctrl[plain.index.actuator] = excitation
    for _ in range(200):
        mujoco.mj_step(model, data)
        mujoco.mj_step(plain.model, other)
        assert box not in data.contact.geom[: data.ncon]
    np.testing.assert_array_equal(data.qpos, other.qpos)


@pytest.mark.parametrize("trunk_xy, heading_deg", [((0.0, 0.0), 0.0), ((0.5, -0.2), 30.0)])
def test_a_dropped_obstacle_rests_on_flat_ground_ahead_and_a_ball_lands_on_its_top(
        trunk_xy, heading_deg):
    obstacle = SuddenObstacle(size=(0.2, 0.3, 0.04), distance=0.25, lateral=0.05,
                              drop_time=1.0)
    world = ObstacleWorld(FlatWorld(size=2.0), obstacle)
    model, data = ball_model(world)
    heading = math.radians(heading_deg)
    forward = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-math.sin(heading), math.cos(heading)])
    centre_xy = np.array(trunk_xy) + (0.25 + 0.1) * forward + 0.05 * left
    # Before the drop a ball falls through the obstacle's place onto the floor.
    assert settle_ball(model, data, centre_xy) == pytest.approx(BALL, abs=0.001)
    centre = world.drop(model, data, np.array(trunk_xy), heading)
    mujoco.mj_forward(model, data)
    box = model.geom(obstacle.geom).id
    np.testing.assert_allclose(data.geom_xpos[box], [*centre_xy, 0.02], atol=1e-9)
    np.testing.assert_allclose(centre, data.geom_xpos[box], atol=1e-9)
    corners = box_corners(model, data, box)
    np.testing.assert_allclose(corners[:4, 2], 0.0, atol=1e-9)  # resting on the ground
    np.testing.assert_allclose(corners[4:, 2], 0.04, atol=1e-9)
    # Its long axis along the heading, its near face `distance` ahead of the trunk.
    axes = data.geom_xmat[box].reshape(3, 3)
    np.testing.assert_allclose(axes[:2, 0], forward, atol=1e-9)
    near = (corners[:, :2] - trunk_xy) @ forward
    assert near.min() == pytest.approx(0.25, abs=1e-9)
    assert settle_ball(model, data, centre_xy) == pytest.approx(0.04 + BALL, abs=0.001)


def test_on_a_slope_the_obstacle_lies_on_the_surface_tilted_with_it():
    slope = SlopeWorld(20.0, length=3.0, flat_run=0.5)
    obstacle = SuddenObstacle.paper("slope_200x100x50", distance=0.2, drop_time=1.0)
    world = ObstacleWorld(slope, obstacle)
    model, data = ball_model(world)
    box = model.geom(obstacle.geom).id
    # Well on the slope; straddling its lower edge (at 0.5 m) with the centre on the
    # slope, then with the centre just before it.
    for trunk_x in (1.0, 0.25, 0.245):
        world.drop(model, data, np.array([trunk_x, 0.0]), 0.0)
        mujoco.mj_forward(model, data)
        corners = box_corners(model, data, box)
        gaps = corners[:4, 2] - slope.height_at(corners[:4, 0])
        assert gaps.min() == pytest.approx(0.0, abs=1e-9)  # touching, nowhere sunk
        if trunk_x == 1.0:
            np.testing.assert_allclose(gaps, 0.0, atol=1e-9)
            normal = data.geom_xmat[box].reshape(3, 3)[:, 2]
            tilt = math.radians(20.0)
            np.testing.assert_allclose(normal, [-math.sin(tilt), 0.0, math.cos(tilt)],
                                       atol=1e-9)
        else:
            assert gaps.max() > 0.001  # one end bridges the edge
    # The wrapper reads the slope's ground through.
    assert world.height_at(1.0) == slope.height_at(1.0) and world.start == slope.start


def test_the_drop_comes_at_the_first_step_at_or_after_its_time():
    obstacle = SuddenObstacle(size=(0.1, 0.1, 0.05), drop_window=(0.02, 0.05), seed=7)
    model, data = ball_model(ObstacleWorld(FlatWorld(), obstacle))
    dropper = ObstacleDrop(obstacle, model)
    assert 0.02 <= dropper.time <= 0.05
    events = []
    while data.time < 0.08:
        events.append(dropper.step(data, np.zeros(2), 0.0))
        mujoco.mj_step(model, data)
    assert sum(events) == 1 and dropper.dropped_at == pytest.approx(dropper.time, abs=0.001)
    assert dropper.dropped_at >= dropper.time
    np.testing.assert_allclose(data.mocap_pos[0], dropper.centre, atol=1e-12)
    obstacle.park(model, data)
    np.testing.assert_allclose(data.mocap_pos[0], obstacle.parked(), atol=1e-12)


def test_the_same_seed_gives_the_same_random_drop_time():
    times = {seed: SuddenObstacle(size=(0.1, 0.1, 0.05), drop_window=(1.0, 3.0), seed=seed).time
             for seed in range(20)}
    again = SuddenObstacle(size=(0.1, 0.1, 0.05), drop_window=(1.0, 3.0), seed=5).time
    assert again == times[5]
    assert all(1.0 <= t <= 3.0 for t in times.values()) and len(set(times.values())) == 20


def test_the_obstacle_world_is_hashable_and_picklable_like_a_world():
    world = ObstacleWorld(GrassWorld(length=2.0), SuddenObstacle(size=(0.1, 0.2, 0.03),
                                                                 drop_time=0.5))
    again = pickle.loads(pickle.dumps(world))
    assert again == world and hash(again) == hash(world)
    assert again.width == 2.0  # read through to the grass


@pytest.mark.parametrize("fields, message", [
    ({"size": (0.2, 0.0, 0.04)}, r"SuddenObstacle.size = \(0.2, 0.0, 0.04\): expected a "
                                 "finite number > 0 m"),
    ({"size": (0.2, 0.3)}, "SuddenObstacle.size = .*three lengths"),
    ({"distance": -0.1}, "SuddenObstacle.distance = -0.1"),
    ({"drop_time": 0.0}, "SuddenObstacle.drop_time = 0.0"),
    ({"drop_time": None}, "expected exactly one of them"),
    ({"drop_window": (1.0, 2.0)}, "expected exactly one of them"),
    ({"drop_time": None, "drop_window": (2.0, 1.0)}, "earliest time before the latest"),
    ({"seed": -1}, "SuddenObstacle.seed = -1"),
])
def test_bad_obstacles_are_refused_naming_the_field(fields, message):
    settings = {"size": (0.2, 0.3, 0.04), "drop_time": 1.0, **fields}
    with pytest.raises(ValueError, match=message):
        SuddenObstacle(**settings)


def test_a_drop_after_the_run_and_an_obstacle_too_wide_for_the_world_are_refused():
    fixed = SuddenObstacle(size=(0.2, 0.7, 0.04), drop_time=6.0)
    fixed.check_run(6.5)
    with pytest.raises(ValueError, match=r"drop_time = 6.0: .*duration = 5.0"):
        fixed.check_run(5.0)
    window = SuddenObstacle(size=(0.2, 0.7, 0.04), drop_window=(1.0, 6.0))
    with pytest.raises(ValueError, match=r"drop_window = \(1.0, 6.0\)"):
        window.check_run(5.0)
    with pytest.raises(ValueError, match=r"size = .*at most the world's, 0.5 m "
                                         r"\(SlopeWorld.width\)"):
        ObstacleWorld(SlopeWorld(20.0, width=0.5), fixed)
    with pytest.raises(ValueError, match=r"size = .*FlatWorld.size"):
        ObstacleWorld(FlatWorld(size=0.3), fixed)
    with pytest.raises(ValueError, match="lateral = 0.8"):
        ObstacleWorld(FlatWorld(size=1.0), SuddenObstacle(size=(0.2, 0.7, 0.04), lateral=0.8,
                                                          drop_time=1.0))
    with pytest.raises(ValueError, match="length along"):
        ObstacleWorld(SlopeWorld(20.0, length=0.1), fixed)
    with pytest.raises(ValueError, match="obstacle = 'brick'"):
        SuddenObstacle.paper("brick", drop_time=1.0)
    with pytest.raises(ValueError, match="no obstacle body"):
        fixed.drop(ball_model(FlatWorld())[0], ball_model(FlatWorld())[1], np.zeros(2), 0.0)
