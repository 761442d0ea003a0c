"""A body camera's depth, rendered offscreen, as a point cloud (the robot's depth sensor).

MuJoCo draws the camera's view into a depth buffer and :class:`mujoco.Renderer` turns the
buffer into metric depth: each pixel's distance from the camera's plane along its optical
axis (not along the pixel's ray). :class:`DepthCamera` back-projects every pixel through
the camera's pinhole (its ``fovy``, pixel centres) into a point, then keeps the points
whose ray is at most ``max_range`` long: a pixel that sees nothing (the sky) or something
farther is dropped, as a real sensor returns no echo beyond its range.

The default frame is :data:`DEPTH_WIDTH` x :data:`DEPTH_HEIGHT` pixels at
:data:`PERCEPTION_HZ`; the camera renders when asked, the caller decides when. Frames are
drawn without shadows or reflections (depth needs neither). A capture of the cat's head
camera at the default size, point cloud included, took 1.2-1.3 ms in software rendering
(EGL on Mesa llvmpipe, 2 cores): at 20 Hz some 26 ms per simulated second, against some
30-40 ms for the cat's thousand physics steps.

Near and far planes: MuJoCo places them at ``vis.map.znear`` and ``vis.map.zfar`` times the
model's extent, which a long world makes metres: a 40 m slope's near plane lies 0.4 m
away, and would cut the ground just ahead of a cat's nose out of view. The camera sets
them to ``near`` and 1.5 ``max_range`` while it draws and puts the model's values back
after, so that other renderers of the model see them unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from locomotor.bodies.mjcf import SI, Units
from locomotor.sim.video import offscreen_renderer
from locomotor.vision.eye import check_image_size

DEPTH_WIDTH = 64
"""Default depth frame width, pixels."""

DEPTH_HEIGHT = 48
"""Default depth frame height, pixels."""

PERCEPTION_HZ = 20.0
"""Default perception rate, frames per simulated second (one frame every 50 ms)."""

DEFAULT_MAX_RANGE = 3.0
"""Longest ray kept by default, m: points farther away are dropped."""

DEFAULT_NEAR = 0.01
"""Default near clipping plane, m: nothing closer to the camera than this is seen."""

# The far plane lies this much beyond max_range, so that every ray of at most max_range
# ends inside the frustum, and a pixel that sees nothing (depth at the far plane) has a
# ray longer than max_range and is dropped.
_FAR_MARGIN = 1.5


@dataclass(frozen=True)
class DepthFrame:
    """One depth frame and the poses it was taken from.

    Attributes:
        depth: Depth along the optical axis per pixel, m, shape (height, width); ``inf``
            where the pixel's ray is longer than the camera's range (dropped).
        points: The kept pixels' points in the camera frame (x right, y up, the camera
            looking along -z), m, shape (N, 3), row by row from the top-left pixel.
        pixels: (row, column) of each point's pixel, shape (N, 2).
        camera_pos: The camera's position in the world, m.
        camera_mat: The camera's orientation: columns are its axes in the world frame.
        body_pos: The chosen body's position in the world, m (None without a body).
        body_mat: The chosen body's orientation (None without a body).
    """

    depth: np.ndarray
    points: np.ndarray
    pixels: np.ndarray
    camera_pos: np.ndarray
    camera_mat: np.ndarray
    body_pos: np.ndarray | None = None
    body_mat: np.ndarray | None = None

    def world_points(self) -> np.ndarray:
        """The points in the world frame, m, shape (N, 3)."""
        return self.points @ self.camera_mat.T + self.camera_pos

    def body_points(self) -> np.ndarray:
        """The points in the chosen body's frame, m, shape (N, 3).

        Raises:
            ValueError: The camera was made without a body.
        """
        if self.body_pos is None or self.body_mat is None:
            raise ValueError("body = None: expected the DepthCamera to be made with a body "
                             "to express its points in")
        return (self.world_points() - self.body_pos) @ self.body_mat


class DepthCamera:
    """Depth frames and point clouds of one perspective camera of a compiled model.

    Args:
        model: The compiled model.
        camera: Name of the camera (a perspective camera given by its ``fovy``).
        width: Frame width, pixels (> 0, at most the model's offscreen width).
        height: Frame height, pixels (> 0, at most the model's offscreen height).
        max_range: Longest ray kept, m (> near).
        near: Near clipping plane, m (> 0).
        body: Name of a body to express the points in as well (e.g. the trunk), or None.
        units: The model's units (lengths come back in metres).
        hidden_groups: Geom groups the camera does not see (0 to 5), e.g. the robot's
            own (:data:`~locomotor.bodies.mjcf.ROBOT_GROUP`): a sensor that filters out
            its own body.

    Raises:
        ValueError: A size that is not a positive integer or exceeds the model's offscreen
            buffer; a camera or body the model does not have; an orthographic camera or one
            given by a sensor size; a range or near plane out of bounds; a geom group
            outside 0 to 5.
        VideoUnavailable: No OpenGL context can be made (the message says how to get one).
    """

    def __init__(self, model: mujoco.MjModel, camera: str, width: int = DEPTH_WIDTH,
                 height: int = DEPTH_HEIGHT, max_range: float = DEFAULT_MAX_RANGE,
                 near: float = DEFAULT_NEAR, body: str | None = None,
                 units: Units = SI, hidden_groups: tuple[int, ...] = ()) -> None:
        width, height = check_image_size(width, height)
        buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
        if width > buffer[0] or height > buffer[1]:
            raise ValueError(f"camera size {width} x {height}: expected at most the model's "
                             f"offscreen buffer, {buffer[0]} x {buffer[1]} pixels")
        if not (isinstance(near, int | float) and math.isfinite(near) and near > 0):
            raise ValueError(f"near = {near!r}: expected a finite distance > 0 m")
        if not (isinstance(max_range, int | float) and math.isfinite(max_range)
                and max_range > near):
            raise ValueError(f"max_range = {max_range!r}: expected a finite distance > near "
                             f"= {near!r} m")
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise ValueError(f"camera = {camera!r}: the model has no camera of that name")
        if model.cam_projection[camera_id] != mujoco.mjtProjection.mjPROJ_PERSPECTIVE:
            raise ValueError(f"camera = {camera!r}: expected a perspective camera, got an "
                             "orthographic one")
        if np.any(model.cam_sensorsize[camera_id] != 0):
            raise ValueError(f"camera = {camera!r}: expected a camera given by its fovy, got "
                             "one given by a sensor size and focal length")
        self.body_id = -1
        if body is not None:
            self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if self.body_id < 0:
                raise ValueError(f"body = {body!r}: the model has no body of that name")
        self._model = model
        self._units = units
        self.camera, self.camera_id, self.body = camera, camera_id, body
        self.width, self.height = width, height
        self.max_range, self.near = float(max_range), float(near)
        self.fovy_deg = float(model.cam_fovy[camera_id])
        self._rays = self._pixel_rays()
        # A pixel's ray length is its depth times this: the ray's length per unit depth.
        self._ray_length = np.linalg.norm(self._rays, axis=-1)
        rows, cols = np.indices((height, width))
        self._pixels = np.stack([rows.ravel(), cols.ravel()], axis=1)
        self._option = mujoco.MjvOption()
        for group in hidden_groups:
            if isinstance(group, bool) or not isinstance(group, int | np.integer) \
                    or not 0 <= group < len(self._option.geomgroup):
                raise ValueError(f"hidden_groups = {hidden_groups!r}: expected geom groups "
                                 f"in 0..{len(self._option.geomgroup) - 1}")
            self._option.geomgroup[group] = 0
        self.hidden_groups = tuple(int(g) for g in hidden_groups)
        self._renderer = offscreen_renderer(model, width, height)
        self._renderer.enable_depth_rendering()

    def _pixel_rays(self) -> np.ndarray:
        """Each pixel centre's ray at unit depth in the camera frame, shape (h, w, 3)."""
        focal = 0.5 * self.height / math.tan(math.radians(self.fovy_deg) / 2)
        u = (np.arange(self.width) + 0.5 - 0.5 * self.width) / focal
        v = (np.arange(self.height) + 0.5 - 0.5 * self.height) / focal
        right, down = np.meshgrid(u, v)
        # Row 0 is the frame's top: image rows run down, the camera's y axis up.
        return np.stack([right, -down, -np.ones_like(right)], axis=-1)

    def depth(self, data: mujoco.MjData) -> np.ndarray:
        """Depth along the optical axis per pixel of ``data`` now, m, shape (height, width).

        Pixels whose ray is longer than ``max_range`` (the sky included) are ``inf``.
        """
        vis_map, extent = self._model.vis.map, self._model.stat.extent
        saved = (vis_map.znear, vis_map.zfar)
        try:
            vis_map.znear = self._units.len(self.near) / extent
            vis_map.zfar = self._units.len(_FAR_MARGIN * self.max_range) / extent
            self._renderer.update_scene(data, camera=self.camera_id,
                                        scene_option=self._option)
            depth = self._renderer.render().astype(np.float64) * self._units.length
        finally:
            vis_map.znear, vis_map.zfar = saved
        depth[depth * self._ray_length > self.max_range] = np.inf
        return depth

    def capture(self, data: mujoco.MjData) -> DepthFrame:
        """The depth frame of ``data`` now, its points and the camera's (and body's) pose.

        ``data`` must be current (after ``mj_forward`` or a step): the poses are read from
        ``data.cam_xpos``, ``data.cam_xmat`` and ``data.xpos``, ``data.xmat``.
        """
        depth = self.depth(data)
        kept = np.isfinite(depth).ravel()
        points = (self._rays * depth[..., np.newaxis]).reshape(-1, 3)[kept]
        length = self._units.length
        body_pos = body_mat = None
        if self.body_id >= 0:
            body_pos = data.xpos[self.body_id] * length
            body_mat = data.xmat[self.body_id].reshape(3, 3).copy()
        return DepthFrame(depth=depth, points=points, pixels=self._pixels[kept],
                          camera_pos=data.cam_xpos[self.camera_id] * length,
                          camera_mat=data.cam_xmat[self.camera_id].reshape(3, 3).copy(),
                          body_pos=body_pos, body_mat=body_mat)

    def close(self) -> None:
        """Release the GL context."""
        self._renderer.close()

    def __enter__(self) -> DepthCamera:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
