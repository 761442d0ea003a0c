"""The object-following arena: the bin's scripted paths and the world that moves it."""

import locomotor  # noqa: F401, I001  (first: it selects EGL before MuJoCo loads)
import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies.running_quadruped import FRONT_CAMERA, running_quadruped
from locomotor.sim.model import build_body_model
from locomotor.worlds.arena import BIN_BODY, BinArena, BinPath


def test_a_straight_path_runs_the_line_at_its_speed():
    path = BinPath.straight((1.0, -2.0), (3.0, 4.0), speed=0.5)
    t = np.array([0.0, 1.0, 4.0, 10.0])
    position, heading = path.pose(t)
    expected = np.array([1.0, -2.0]) + 0.5 * t[:, None] * np.array([0.6, 0.8])
    np.testing.assert_allclose(position, expected, atol=1e-12)
    np.testing.assert_allclose(heading, math.atan2(4.0, 3.0), atol=1e-12)
    assert path.position(2.0).shape == (2,)


@pytest.mark.parametrize("angular_speed", [0.4, -0.4])
def test_a_circle_keeps_its_radius_and_angular_speed(angular_speed):
    centre, radius = np.array([1.0, 2.0]), 1.5
    path = BinPath.circle(centre, radius, angular_speed, start_angle=0.3)
    t = np.linspace(0.0, 20.0, 201)
    position, heading = path.pose(t)
    offset = position - centre
    np.testing.assert_allclose(np.hypot(offset[:, 0], offset[:, 1]), radius, atol=1e-12)
    angle = np.unwrap(np.arctan2(offset[:, 1], offset[:, 0]))
    np.testing.assert_allclose(angle, 0.3 + angular_speed * t, atol=1e-9)
    # The heading is the direction of travel: along the finite-difference velocity.
    velocity = np.gradient(position, t, axis=0)
    np.testing.assert_allclose(np.cos(heading) * velocity[:, 1] - np.sin(heading) * velocity[:, 0],
                               0.0, atol=2e-2)
    assert np.all(np.cos(heading) * velocity[:, 0] + np.sin(heading) * velocity[:, 1] > 0)


def test_waypoints_are_visited_in_order_at_constant_speed_then_held():
    points = [(0.0, 0.0), (3.0, 0.0), (3.0, 4.0), (0.0, 0.0)]  # legs of 3, 4 and 5 m
    path = BinPath.through(points, speed=2.0)
    arrivals = np.array([0.0, 1.5, 3.5, 6.0])
    assert path.duration == pytest.approx(6.0)
    np.testing.assert_allclose(path.position(arrivals), points, atol=1e-12)
    # Half-way along each leg, and the heading of each leg.
    np.testing.assert_allclose(path.position(np.array([0.75, 2.5, 4.75])),
                               [(1.5, 0.0), (3.0, 2.0), (1.5, 2.0)], atol=1e-12)
    np.testing.assert_allclose(path.heading(np.array([0.75, 2.5, 4.75])),
                               [0.0, 0.5 * math.pi, math.atan2(-4.0, -3.0)], atol=1e-12)
    # Held at the last point ever after.
    np.testing.assert_allclose(path.position(np.array([6.5, 100.0])), [(0.0, 0.0)] * 2,
                               atol=1e-12)
    # Constant speed: every small step of time moves the bin speed x dt before the end.
    dt = 1e-3
    t = np.arange(0.0, 6.0 - dt / 2, dt)
    steps = np.diff(path.position(np.append(t, 6.0)), axis=0)
    lengths = np.hypot(steps[:, 0], steps[:, 1])
    assert lengths.max() <= 2.0 * dt + 1e-12
    assert np.median(lengths) == pytest.approx(2.0 * dt, rel=1e-9)


@pytest.mark.parametrize("path", [
    BinPath.straight((2.0, 0.0), (1.0, 1.0), 0.7),
    BinPath.circle((0.0, 0.0), 2.0, 0.9),
    BinPath.through([(2.0, 0.0), (2.0, 3.0), (-1.0, 3.0)], 1.2),
])
def test_positions_are_continuous_in_time(path):
    dt = 1e-3
    position = path.position(np.arange(0.0, 8.0, dt))
    speed = path.radius * abs(path.angular_speed) if path.kind == "circle" else path.speed
    steps = np.diff(position, axis=0)
    assert np.hypot(steps[:, 0], steps[:, 1]).max() <= speed * dt * (1 + 1e-9)


def test_random_waypoints_come_from_the_seed_and_stay_within_extent():
    one = BinPath.random_waypoints(seed=3, n=8, extent=2.5, speed=0.3)
    assert one == BinPath.random_waypoints(seed=3, n=8, extent=2.5, speed=0.3)
    other = BinPath.random_waypoints(seed=4, n=8, extent=2.5, speed=0.3)
    assert one.waypoints != other.waypoints
    points = np.asarray(one.waypoints)
    assert points.shape == (8, 2)
    assert np.abs(points).max() <= 2.5
    assert np.abs(points).max() > 1.0  # spread over the square, not bunched at 0
    ahead = BinPath.random_waypoints(seed=3, n=8, extent=2.5, speed=0.3, start=(2.0, 0.0))
    assert ahead.waypoints[0] == (2.0, 0.0)
    assert ahead.waypoints[1:] == one.waypoints


@pytest.mark.parametrize("make, match", [
    (lambda: BinPath.through([(1.0, 0.0)], 1.0),
     r"BinPath\.waypoints = .*: expected at least 2 points"),
    (lambda: BinPath.through([(1.0, 0.0), (1.0, 0.0)], 1.0), r"BinPath\.waypoints\[1\]"),
    (lambda: BinPath.straight((0.0, 0.0), (1.0, 0.0), 0.0), r"BinPath\.speed = 0\.0"),
    (lambda: BinPath.straight((0.0, 0.0), (1.0, 0.0), math.nan), r"BinPath\.speed = nan"),
    (lambda: BinPath.through([(0, 0), (1, 0)], -1.0), r"BinPath\.speed = -1\.0"),
    (lambda: BinPath.straight((0.0, 0.0), (0.0, 0.0), 1.0), r"BinPath\.direction"),
    (lambda: BinPath.circle((0.0, 0.0), 0.0, 1.0), r"BinPath\.radius = 0\.0"),
    (lambda: BinPath.circle((0.0, 0.0), math.inf, 1.0), r"BinPath\.radius = inf"),
    (lambda: BinPath.circle((0.0, 0.0), 1.0, 0.0), r"BinPath\.angular_speed = 0\.0"),
    (lambda: BinPath(kind="spiral"), r"BinPath\.kind = 'spiral': expected one of"),
    (lambda: BinPath.random_waypoints(0, 1, 1.0, 1.0), r"BinPath\.n = 1"),
    (lambda: BinPath.random_waypoints(0, 3, -1.0, 1.0), r"BinPath\.extent = -1\.0"),
    (lambda: BinArena(size=-1.0), r"BinArena\.size = -1\.0"),
    (lambda: BinArena(bin_height=0.0), r"BinArena\.bin_height = 0\.0"),
    (lambda: BinArena(path=BinPath.straight((0.3, 0.0), (1.0, 0.0), 1.0)),
     r"BinArena\.path = .*clearance"),
    (lambda: BinArena(path=BinPath.circle((0.0, 0.0), 3.0, 1.0), size=2.0),
     r"BinArena\.size = 2\.0"),
])
def test_bad_input_is_refused_naming_the_field(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_a_path_refuses_negative_times():
    with pytest.raises(ValueError, match=r"time = .*expected finite times >= 0"):
        BinPath().position(np.array([0.0, -1.0]))


@pytest.fixture(scope="module")
def arena_model():
    """The runner in an arena whose bin starts 2 m ahead and slides off to the left."""
    arena = BinArena(path=BinPath.straight((2.0, 0.0), (0.0, 1.0), 1.0))
    return arena, build_body_model(running_quadruped(), arena)


def test_the_arena_compiles_with_a_mocap_bin_and_a_checkered_floor(arena_model):
    arena, built = arena_model
    model = built.model
    body = model.body(BIN_BODY)
    assert model.body_mocapid[body.id] == arena.bin_mocap(model) == 0
    texture = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, "arena_floor")
    assert texture >= 0
    floor = model.geom("floor")
    np.testing.assert_allclose(floor.size[:2], arena.size)
    assert model.mat_texid[floor.matid[0]].max() == texture
    # The bin collides with the robot's geoms, as the floor does.
    geom = model.geom("bin_geom")
    trunk = model.geom("trunk_geom")
    assert (geom.contype & trunk.conaffinity) or (trunk.contype & geom.conaffinity)
    np.testing.assert_allclose(2 * geom.size, (0.7, 0.5, 0.5))
    assert model.mat_rgba[geom.matid[0]][:3].max() < 0.1


def test_a_model_without_the_bin_is_refused():
    built = build_body_model(running_quadruped())
    with pytest.raises(ValueError, match="no mocap body 'bin'"):
        BinArena().move_bin(built.model, mujoco.MjData(built.model), 0.0)


def test_move_bin_puts_the_bin_on_its_path(arena_model):
    arena, built = arena_model
    model, data = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos[model.body(BIN_BODY).id], (2.0, 0.0, 0.25), atol=1e-12)
    arena.move_bin(model, data, 1.5, built.units)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos[model.body(BIN_BODY).id], (2.0, 1.5, 0.25), atol=1e-12)
    # Turned to the heading of travel, +y: its long side along y.
    np.testing.assert_allclose(data.xmat[model.body(BIN_BODY).id].reshape(3, 3)[:, 0],
                               (0.0, 1.0, 0.0), atol=1e-12)


def test_the_robot_cannot_pass_through_the_bin():
    arena = BinArena(path=BinPath.straight((0.8, 0.0), (1.0, 0.0), 0.1), clearance=0.3)
    built = build_body_model(running_quadruped(), arena)
    model, data = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(model, data)
    # Slide the bin back onto the standing robot: contact forces push the trunk away.
    for step in range(400):
        data.mocap_pos[arena.bin_mocap(model)] = (0.8 - 2.0 * step * model.opt.timestep,
                                                 0.0, 0.25)
        mujoco.mj_step(model, data)
    bin_face = data.mocap_pos[0][0] - 0.35
    trunk_nose = data.xpos[model.body("trunk").id][0] + 0.15
    assert data.mocap_pos[0][0] < 0.5  # the bin has come back past the robot's nose
    assert trunk_nose < bin_face + 0.02


def _central_brightness(renderer, model, data):
    mujoco.mj_forward(model, data)
    renderer.update_scene(data, camera=FRONT_CAMERA)
    frame = renderer.render().astype(float)
    return frame[:, 14:18].mean()


def test_the_front_camera_sees_the_bin_ahead_as_dark(arena_model):
    arena, built = arena_model
    model, data = built.model, mujoco.MjData(built.model)
    try:
        renderer = mujoco.Renderer(model, 24, 32)
    except Exception as error:  # no GL context on this machine
        pytest.skip(f"no OpenGL: {error}")
    try:
        ahead = _central_brightness(renderer, model, data)
        arena.move_bin(model, data, 8.0, built.units)  # 8 m to the left: out of view
        away = _central_brightness(renderer, model, data)
    finally:
        renderer.close()
    assert ahead < away - 20.0


def test_the_floor_checker_squares_are_checker_metres_wide():
    from locomotor.sim.model import compose_mjcf

    arena = BinArena(path=BinPath.straight((2.0, 5.0), (0.0, 1.0), 1.0), checker=0.1)
    model = mujoco.MjModel.from_xml_string(compose_mjcf([arena.build()], 2e-3, 4e-3))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, 400, 400)
    except Exception as error:  # no GL context on this machine
        pytest.skip(f"no OpenGL: {error}")
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (-1.0, -1.0, 0.0)
    camera.distance, camera.elevation, camera.azimuth = 2.0, -89.9, 90.0
    try:
        renderer.update_scene(data, camera)
        frame = renderer.render().mean(axis=2)
    finally:
        renderer.close()
    # A top view 2 m above the floor: the image is 2 x 2 tan(fovy / 2) metres wide.
    width = 2 * 2.0 * math.tan(math.radians(0.5 * model.vis.global_.fovy))
    light = frame[200] > 0.5 * (frame.min() + frame.max())
    edges = np.flatnonzero(np.diff(light.astype(int)))
    assert len(edges) >= 10
    assert np.diff(edges).mean() * width / 400 == pytest.approx(0.1, rel=0.05)
