"""The depth camera: metric depth, point clouds in the camera, world and body frames."""

import locomotor  # noqa: F401, I001  (first: it selects EGL before MuJoCo loads)
import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies.cat import HEAD_DEPTH_CAMERA, cat
from locomotor.sim.model import build_body_model
from locomotor.sim.video import VideoUnavailable
from locomotor.vision.depth import DEPTH_HEIGHT, DEPTH_WIDTH, PERCEPTION_HZ, DepthCamera
from locomotor.worlds.terrain import FlatWorld

TILT = math.radians(35.0)

SCENE = f"""
<mujoco>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <camera name="down" pos="0 0 1" fovy="60"/>
    <camera name="forward" pos="0.3 -0.2 0.4" fovy="50"
            xyaxes="0 -1 0 {math.sin(TILT)} 0 {math.cos(TILT)}"/>
    <camera name="level" pos="0 0 0.5" fovy="60" xyaxes="0 -1 0 0 0 1"/>
    <camera name="flat" pos="0 0 1" projection="orthographic" fovy="1"/>
    <body name="probe" pos="1 2 0.5" euler="0 0 90" mocap="true">
      <camera name="probe_down" pos="0 0 0" fovy="40"/>
    </body>
    {{box}}
  </worldbody>
</mujoco>
"""

BOX_TOP, BOX_CENTRE, BOX_HALF = 0.1, (0.9, -0.2), (0.15, 0.2)


def scene(box: bool = False):
    geom = (f'<geom name="box" type="box" pos="{BOX_CENTRE[0]} {BOX_CENTRE[1]} '
            f'{BOX_TOP / 2}" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_TOP / 2}"/>') if box else ""
    model = mujoco.MjModel.from_xml_string(SCENE.format(box=geom))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def camera(model, name, **kwargs):
    try:
        return DepthCamera(model, name, **kwargs)
    except VideoUnavailable as error:
        pytest.skip(f"no OpenGL: {error}")


def plane_depth(model, data, name, width=DEPTH_WIDTH, height=DEPTH_HEIGHT):
    """Analytic depth along the optical axis of the floor z = 0, per pixel centre."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    focal = 0.5 * height / math.tan(math.radians(model.cam_fovy[cam]) / 2)
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    rays = np.stack([(cols - width / 2) / focal, -(rows - height / 2) / focal,
                     -np.ones_like(cols)], axis=-1)
    down = rays @ data.cam_xmat[cam].reshape(3, 3).T  # world direction per unit depth
    with np.errstate(divide="ignore"):
        depth = -data.cam_xpos[cam][2] / down[..., 2]
    return np.where(depth > 0, depth, np.inf), np.linalg.norm(rays, axis=-1)


def test_the_documented_defaults():
    assert (DEPTH_WIDTH, DEPTH_HEIGHT, PERCEPTION_HZ) == (64, 48, 20.0)


def test_a_camera_looking_down_on_the_floor_sees_it_flat_over_its_field_of_view():
    model, data = scene()
    with camera(model, "down") as depth_camera:
        frame = depth_camera.capture(data)
    points = frame.world_points()
    assert points.shape == (DEPTH_WIDTH * DEPTH_HEIGHT, 3)
    assert np.abs(points[:, 2]).max() < 0.002
    # The outermost pixel centres, 1 m below a 60-degree (vertical) camera.
    half_y = math.tan(math.radians(30.0)) * (DEPTH_HEIGHT - 1) / DEPTH_HEIGHT
    half_x = math.tan(math.radians(30.0)) * (DEPTH_WIDTH - 1) / DEPTH_HEIGHT
    assert points[:, 1].max() == pytest.approx(half_y, abs=0.002)
    assert points[:, 1].min() == pytest.approx(-half_y, abs=0.002)
    assert points[:, 0].max() == pytest.approx(half_x, abs=0.002)
    assert points[:, 0].min() == pytest.approx(-half_x, abs=0.002)
    np.testing.assert_allclose(frame.depth, 1.0, atol=0.001)


def test_the_depth_of_a_tilted_camera_is_the_metric_distance_along_its_axis():
    model, data = scene()
    with camera(model, "forward") as depth_camera:
        frame = depth_camera.capture(data)
    expected, _ = plane_depth(model, data, "forward")
    np.testing.assert_allclose(frame.depth, expected, atol=0.001)
    points = frame.world_points()
    assert np.abs(points[:, 2]).max() < 0.002
    # Looking along +x from x = 0.3 and tilted down: everything seen lies ahead.
    assert points[:, 0].min() > 0.3
    # The top row sees farther than the bottom row (the camera's y is up).
    top = frame.pixels[:, 0] == 0
    bottom = frame.pixels[:, 0] == DEPTH_HEIGHT - 1
    assert points[top, 0].min() > points[bottom, 0].max()


@pytest.mark.parametrize("max_range", [1.5, 3.0])
def test_rays_beyond_the_range_and_the_sky_are_dropped(max_range):
    model, data = scene()
    with camera(model, "level", max_range=max_range) as depth_camera:
        frame = depth_camera.capture(data)
    expected, ray_length = plane_depth(model, data, "level")
    rays = expected * ray_length
    clear = np.abs(rays - max_range) > 0.01  # pixels not at the range's edge
    kept = np.isfinite(frame.depth)
    np.testing.assert_array_equal(kept[clear], (rays <= max_range)[clear])
    assert not kept[: DEPTH_HEIGHT // 2].any()  # the upper half sees the sky
    distances = np.linalg.norm(frame.world_points() - frame.camera_pos, axis=1)
    assert distances.max() <= max_range and len(distances) == kept.sum()


def test_a_box_in_view_gives_points_at_its_top_height():
    model, data = scene(box=True)
    with camera(model, "forward") as depth_camera:
        points = depth_camera.capture(data).world_points()
    margin = 0.01  # pixels on the box's edges may see its sides
    on_top = ((np.abs(points[:, 0] - BOX_CENTRE[0]) < BOX_HALF[0] - margin)
              & (np.abs(points[:, 1] - BOX_CENTRE[1]) < BOX_HALF[1] - margin))
    assert on_top.sum() > 50
    np.testing.assert_allclose(points[on_top, 2], BOX_TOP, atol=0.002)
    # Elsewhere the camera sees the floor or the box's sides, never above its top.
    assert points[:, 2].max() < BOX_TOP + 0.002
    assert np.sum(np.abs(points[:, 2]) < 0.002) > 500


def test_a_hidden_geom_group_is_not_seen():
    model, data = scene(box=True)
    box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "box")
    model.geom_group[box] = 1
    with camera(model, "forward", hidden_groups=(1,)) as depth_camera:
        points = depth_camera.capture(data).world_points()
    np.testing.assert_allclose(points[:, 2], 0.0, atol=0.002)  # the floor through the box
    with camera(model, "forward") as depth_camera:
        assert depth_camera.capture(data).world_points()[:, 2].max() > BOX_TOP - 0.002


def test_a_long_world_does_not_clip_the_ground_just_ahead_out_of_view():
    far = '<geom name="far" type="box" pos="120 0 0.5" size="0.5 0.5 0.5"/>'
    model = mujoco.MjModel.from_xml_string(SCENE.format(box=far))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # MuJoCo's own near plane: farther than the floor is below the "down" camera.
    assert model.vis.map.znear * model.stat.extent > 1.0
    with camera(model, "down") as depth_camera:
        frame = depth_camera.capture(data)
    assert len(frame.points) == DEPTH_WIDTH * DEPTH_HEIGHT
    np.testing.assert_allclose(frame.depth, 1.0, atol=0.001)


def test_points_in_a_body_frame_follow_the_body_pose():
    model, data = scene()
    with camera(model, "probe_down", body="probe") as depth_camera:
        frame = depth_camera.capture(data)
    body = frame.body_points()
    # The probe hangs 0.5 m above the floor, turned 90 degrees about z: its x is world y.
    np.testing.assert_allclose(body[:, 2], -0.5, atol=0.002)
    world = frame.world_points()
    np.testing.assert_allclose(body[:, 0], world[:, 1] - 2.0, atol=1e-9)
    np.testing.assert_allclose(body[:, 1], -(world[:, 0] - 1.0), atol=1e-9)
    # The camera sits at the body's origin with its axes: camera and body frames agree.
    np.testing.assert_allclose(body, frame.points, atol=1e-9)


def test_frames_are_deterministic_and_the_model_keeps_its_clipping_planes():
    model, data = scene(box=True)
    before = (model.vis.map.znear, model.vis.map.zfar)
    with camera(model, "forward") as first, camera(model, "forward") as second:
        a, b, c = first.capture(data), first.capture(data), second.capture(data)
    for other in (b, c):
        np.testing.assert_array_equal(a.depth, other.depth)
        np.testing.assert_array_equal(a.points, other.points)
    assert (model.vis.map.znear, model.vis.map.zfar) == before


@pytest.mark.parametrize("name, kwargs, message", [
    ("down", {"width": 0}, "camera_width = 0"),
    ("down", {"height": 2.5}, "camera_height = 2.5"),
    ("down", {"width": 10_000}, "offscreen buffer"),
    ("nose", {}, "camera = 'nose'"),
    ("flat", {}, "expected a perspective camera"),
    ("down", {"body": "tail"}, "body = 'tail'"),
    ("down", {"near": 0.0}, "near = 0.0"),
    ("down", {"max_range": 0.005}, "max_range = 0.005"),
    ("down", {"max_range": math.inf}, "max_range = inf"),
    ("down", {"hidden_groups": (7,)}, "hidden_groups = \\(7,\\)"),
])
def test_bad_settings_are_refused_naming_the_field(name, kwargs, message):
    model, _ = scene()
    with pytest.raises(ValueError, match=message):
        DepthCamera(model, name, **kwargs)


def test_body_points_without_a_body_are_refused():
    model, data = scene()
    with camera(model, "down") as depth_camera:
        frame = depth_camera.capture(data)
    with pytest.raises(ValueError, match="body = None"):
        frame.body_points()


def test_the_cat_head_camera_sees_the_ground_ahead_standing_on_flat_ground():
    spec = cat()
    built = build_body_model(spec, FlatWorld(size=5.0))
    model, data = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(model, data)  # qpos0 is the standing pose
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, HEAD_DEPTH_CAMERA)
    assert cam >= 0 and model.body(model.cam_bodyid[cam]).name == "neck"
    with camera(model, HEAD_DEPTH_CAMERA, body="trunk") as depth_camera:
        frame = depth_camera.capture(data)
    points = frame.world_points()
    assert len(points) == DEPTH_WIDTH * DEPTH_HEIGHT  # all of it ground: no sky, no cat
    assert np.abs(points[:, 2]).max() < 0.002
    ahead = points[:, 0] - frame.camera_pos[0]
    assert ahead.min() < 0.2 and ahead.max() > 1.0 and ahead.min() > 0.1
    # In the trunk's frame the ground lies at minus the standing height, all ahead of it.
    trunk = frame.body_points()
    np.testing.assert_allclose(trunk[:, 2], -data.xpos[built.index.root_body][2], atol=0.002)
    assert trunk[:, 0].min() > spec.body_length / 2


def test_the_cat_head_camera_sees_a_dropped_obstacle_at_its_height():
    from locomotor.worlds.obstacles import ObstacleWorld, SuddenObstacle

    obstacle = SuddenObstacle(size=(0.2, 0.4, 0.05), distance=0.45, drop_time=1.0)
    world = ObstacleWorld(FlatWorld(size=5.0), obstacle)
    built = build_body_model(cat(), world)
    model, data = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(model, data)
    with camera(model, HEAD_DEPTH_CAMERA) as depth_camera:
        before = depth_camera.capture(data).world_points()
        world.drop(model, data, data.xpos[built.index.root_body][:2], 0.0)
        mujoco.mj_forward(model, data)
        after = depth_camera.capture(data).world_points()
    assert np.abs(before[:, 2]).max() < 0.002  # parked: out of sight
    on_top = (np.abs(after[:, 0] - 0.55) < 0.09) & (np.abs(after[:, 1]) < 0.19)
    assert on_top.sum() > 50
    np.testing.assert_allclose(after[on_top, 2], 0.05, atol=0.002)
