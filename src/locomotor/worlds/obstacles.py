"""A sudden obstacle: a cuboid dropped onto the ground just ahead of a walking robot.

The obstacle is a mocap body (a body the simulation places, which nothing pushes) with one
box geom that collides with the robot as the world's ground does. Until its drop it is
parked under the start: its top :data:`PARK_DEPTH` below the ground level there (every
world starts level at height 0 at the origin), inside the ground's solid or under its
plane, where no part of the robot can come near it, and hidden from every camera above
the ground. :meth:`SuddenObstacle.drop` (or :class:`ObstacleDrop` at the drop time) moves
it onto the ground ahead of the trunk, its long axis ``size[0]`` along the heading:

- on level ground it rests on height 0 (on grass, on the patch's base: the grass's few
  millimetres of bumps stand in its bottom);
- on a world with a ``height_at(x)`` (and ``incline_at(x)``) ground, such as
  :class:`~locomotor.worlds.natural.SlopeWorld`, it lies on the surface under its centre,
  tilted with it; where its footprint straddles an edge of the slope it is lifted until no
  corner is below the ground, and bridges the edge.

The obstacle's position is written into ``data.mocap_pos``/``mocap_quat`` only: the model
is not changed, so one compiled model serves many runs (``mj_resetData`` parks it again).

:class:`ObstacleWorld` adds an obstacle to any world without changing the world: it builds
the world's MJCF and appends the obstacle's body, and passes every other attribute
(``height_at``, ``incline_at``...) through to the world.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from locomotor.bodies.mjcf import (
    SI,
    WORLD_CONAFFINITY,
    WORLD_CONTYPE,
    WORLD_GROUP,
    MjcfFragment,
    Units,
    element,
)
from locomotor.parameters import check_fields, param
from locomotor.worlds.natural import GrassWorld, SlopeWorld
from locomotor.worlds.terrain import FlatWorld, StairsWorld, StepWorld, UnevenWorld

PARK_DEPTH = 1.0
"""How far below the start's ground level the parked obstacle's top lies, m."""

GROUNDS = ("flat", "slope")


@dataclass(frozen=True)
class PaperObstacle:
    """One of the paper's obstacle sizes and the ground it was dropped on.

    Attributes:
        size: Length along the walking direction, width across it and height, m.
        ground: ``"flat"`` (level ground) or ``"slope"`` (a 20-degree slope).
    """

    size: tuple[float, float, float]
    ground: str


PAPER_OBSTACLES: dict[str, PaperObstacle] = {
    "flat_700x230x40": PaperObstacle((0.23, 0.70, 0.04), "flat"),
    "flat_300x200x40": PaperObstacle((0.20, 0.30, 0.04), "flat"),
    "slope_500x140x45": PaperObstacle((0.14, 0.50, 0.045), "slope"),
    "slope_200x100x50": PaperObstacle((0.10, 0.20, 0.05), "slope"),
    "slope_600x200x45": PaperObstacle((0.20, 0.60, 0.045), "slope"),
}
"""The paper's obstacles by name. A name's ``a x b x c`` (mm) is read as width across the
path x length along it x height: the long side lies across the path, so that the robot
meets the obstacle rather than passing along it."""

SLOPE_DEG = 20.0
"""The slope of the paper's ``"slope"`` obstacles' ground, degrees."""


@dataclass(frozen=True)
class SuddenObstacle:
    """A cuboid dropped ahead of the robot's trunk at a chosen or a seeded random time.

    Give either ``drop_time`` or ``drop_window`` (the drop time is then drawn uniformly
    in the window from ``seed``: the same seed, the same time).

    Attributes:
        size: Length along the heading, width across it and height, m (all > 0).
        distance: Horizontal distance from the trunk's centre to the obstacle's near face
            along the heading at the drop, m (> 0; more than the forefeet's reach ahead
            of the trunk, or the obstacle lands on a foot).
        lateral: Offset of the obstacle's centre to the left of the heading, m.
        drop_time: Simulated time of the drop, s (> 0), or None for a random one.
        drop_window: ``(earliest, latest)`` drop time, s, or None for a fixed one.
        seed: Seed of the random drop time.
        friction: Sliding friction of the obstacle.
        name: Name of the obstacle's body (its geom is ``{name}_geom``).
    """

    size: tuple[float, float, float] = param(unit="m", low=0.0, low_open=True)
    distance: float = param(0.3, unit="m", low=0.0, low_open=True)
    lateral: float = param(0.0, unit="m")
    drop_time: float | None = param(None, unit="s", low=0.0, low_open=True)
    drop_window: tuple[float, float] | None = param(None, unit="s", low=0.0, low_open=True)
    seed: int = param(0, low=0, integer=True)
    friction: float = param(1.0, low=0.0, low_open=True)
    name: str = "sudden_obstacle"

    def __post_init__(self) -> None:
        if not isinstance(self.size, tuple) or len(self.size) != 3:
            raise ValueError(f"SuddenObstacle.size = {self.size!r}: expected a tuple of three "
                             "lengths (along, across, height), m")
        if self.drop_window is not None and (not isinstance(self.drop_window, tuple)
                                             or len(self.drop_window) != 2):
            raise ValueError(f"SuddenObstacle.drop_window = {self.drop_window!r}: expected a "
                             "tuple (earliest, latest) of times, s")
        check_fields(self, "SuddenObstacle")
        if (self.drop_time is None) == (self.drop_window is None):
            raise ValueError(
                f"SuddenObstacle.drop_time = {self.drop_time!r}, drop_window = "
                f"{self.drop_window!r}: expected exactly one of them")
        if self.drop_window is not None and not self.drop_window[0] < self.drop_window[1]:
            raise ValueError(f"SuddenObstacle.drop_window = {self.drop_window!r}: expected "
                             "the earliest time before the latest")
        if not self.name:
            raise ValueError("SuddenObstacle.name = '': expected a body name")

    @classmethod
    def paper(cls, preset: str, **fields: Any) -> SuddenObstacle:
        """The obstacle of :data:`PAPER_OBSTACLES` ``preset``, with ``fields`` set.

        Raises:
            ValueError: An unknown preset.
        """
        if preset not in PAPER_OBSTACLES:
            raise ValueError(f"obstacle = {preset!r}: expected one of "
                             f"{sorted(PAPER_OBSTACLES)}")
        return cls(size=PAPER_OBSTACLES[preset].size, **fields)

    @property
    def time(self) -> float:
        """When the obstacle drops, s: ``drop_time``, or the seeded draw in the window."""
        if self.drop_time is not None:
            return float(self.drop_time)
        earliest, latest = self.drop_window  # type: ignore[misc]
        return earliest + (latest - earliest) * float(np.random.default_rng(self.seed).random())

    @property
    def geom(self) -> str:
        """Name of the obstacle's box geom."""
        return f"{self.name}_geom"

    def check_run(self, duration: float) -> None:
        """Refuse a drop that does not happen within a run of ``duration`` s.

        Raises:
            ValueError: Naming ``drop_time`` or ``drop_window``, its value and the run.
        """
        if self.drop_window is not None:
            if not self.drop_window[1] < duration:
                raise ValueError(
                    f"SuddenObstacle.drop_window = {self.drop_window!r}: expected times "
                    f"within the run, in (0, duration = {duration!r}) s")
        elif not self.time < duration:
            raise ValueError(f"SuddenObstacle.drop_time = {self.drop_time!r}: expected a time "
                             f"within the run, in (0, duration = {duration!r}) s")

    def check_world(self, world: object) -> None:
        """Refuse an obstacle wider or longer than the ground of ``world``.

        The ground's half-width across the walking direction is the plane's half-extent
        (flat, step and stairs worlds), the patch's half-extent (uneven ground) or half
        the ground's ``width`` (slope, grass); its length is a slope's or a patch's
        ``length``. Other worlds are not checked.

        Raises:
            ValueError: Naming ``size`` or ``lateral``, the value and the room there is.
        """
        while isinstance(world, ObstacleWorld):  # an obstacle in a world with one already
            world = world.world
        half, source = _half_width(world)
        across = 0.5 * self.size[1]
        if half is not None and across > half:
            raise ValueError(
                f"SuddenObstacle.size = {self.size!r}: expected a width across (size[1]) of "
                f"at most the world's, {2 * half!r} m ({source})")
        if half is not None and across + abs(self.lateral) > half:
            raise ValueError(
                f"SuddenObstacle.lateral = {self.lateral!r}: expected at most "
                f"{half - across!r} m to either side, for the obstacle to stay on the "
                f"ground ({source} = {2 * half!r} m)")
        length = world.length if isinstance(world, SlopeWorld | GrassWorld) else None
        if length is not None and self.size[0] > length:
            raise ValueError(
                f"SuddenObstacle.size = {self.size!r}: expected a length along (size[0]) of "
                f"at most the world's, {length!r} m ({type(world).__name__}.length)")

    def parked(self) -> tuple[float, float, float]:
        """Where the obstacle's centre waits before the drop, m."""
        return (0.0, 0.0, -PARK_DEPTH - 0.5 * self.size[2])

    def body(self, units: Units = SI) -> ET.Element:
        """The obstacle's mocap body, parked, for the world's ``worldbody``."""
        body = element("body", name=self.name, mocap="true", pos=units.lens(self.parked()))
        body.append(element(
            "geom", name=self.geom, type="box", size=units.lens(0.5 * np.array(self.size)),
            rgba="0.75 0.45 0.25 1", friction=(self.friction, 0.005, 0.0001),
            contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY, group=str(WORLD_GROUP)))
        return body

    def placement(self, trunk_xy: np.ndarray, heading: float,
                  ground: object = None) -> tuple[np.ndarray, np.ndarray]:
        """Centre (m) and orientation quaternion of the dropped obstacle.

        Args:
            trunk_xy: The trunk's position on the ground at the drop, m.
            heading: The trunk's heading at the drop (yaw from +x), rad.
            ground: The world, for its ``height_at(x)`` and ``incline_at(x)``; level
                ground at height 0 when it has neither (or is None).
        """
        forward = np.array([math.cos(heading), math.sin(heading), 0.0])
        left = np.array([-math.sin(heading), math.cos(heading), 0.0])
        along, _, height = self.size
        foot = (np.array([*np.asarray(trunk_xy, dtype=float)[:2], 0.0])
                + (self.distance + 0.5 * along) * forward + self.lateral * left)
        height_at = getattr(ground, "height_at", None)
        incline_at = getattr(ground, "incline_at", None)
        incline = float(incline_at(float(foot[0]))) if incline_at is not None else 0.0
        foot[2] = float(height_at(float(foot[0]))) if height_at is not None else 0.0
        # The box's axes: z the ground's normal, x the heading laid on the ground.
        normal = np.array([-math.sin(incline), 0.0, math.cos(incline)])
        x_axis = forward - (forward @ normal) * normal
        x_axis /= np.linalg.norm(x_axis)
        axes = np.column_stack([x_axis, np.cross(normal, x_axis), normal])
        centre = foot + 0.5 * height * normal
        if height_at is not None:
            signs = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)])
            corners = centre + (signs * 0.5 * np.array(self.size)) @ axes.T
            below = np.array([float(height_at(float(x))) for x in corners[:, 0]]) - corners[:, 2]
            centre[2] += max(0.0, float(below.max()))
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, axes.ravel())
        return centre, quat

    def drop(self, model: mujoco.MjModel, data: mujoco.MjData, trunk_xy: np.ndarray,
             heading: float, ground: object = None, units: Units = SI) -> np.ndarray:
        """Place the obstacle on the ground ahead of the trunk now; its centre, m.

        The bodies' positions follow at the next ``mj_forward`` or step.

        Raises:
            ValueError: The model has no such obstacle.
        """
        mocap = _mocap_id(model, self.name)
        centre, quat = self.placement(trunk_xy, heading, ground)
        data.mocap_pos[mocap] = units.lens(centre)
        data.mocap_quat[mocap] = quat
        return centre

    def park(self, model: mujoco.MjModel, data: mujoco.MjData, units: Units = SI) -> None:
        """Put the obstacle back under the start, out of reach."""
        mocap = _mocap_id(model, self.name)
        data.mocap_pos[mocap] = units.lens(self.parked())
        data.mocap_quat[mocap] = (1.0, 0.0, 0.0, 0.0)


def _mocap_id(model: mujoco.MjModel, name: str) -> int:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    mocap = int(model.body_mocapid[body]) if body >= 0 else -1
    if mocap < 0:
        raise ValueError(f"SuddenObstacle.name = {name!r}: the model has no obstacle body of "
                         "that name (build it with ObstacleWorld or SuddenObstacle.body)")
    return mocap


def _half_width(world: object) -> tuple[float | None, str]:
    """Half the ground's width across the walking direction, and where it comes from."""
    name = type(world).__name__
    if isinstance(world, SlopeWorld | GrassWorld):
        return 0.5 * world.width, f"{name}.width"
    if isinstance(world, FlatWorld | StepWorld | StairsWorld):
        return world.size, f"2 x {name}.size"
    if isinstance(world, UnevenWorld):
        return world.extent, f"2 x {name}.extent"
    return None, name


@dataclass(frozen=True)
class ObstacleWorld:
    """A world with a sudden obstacle: the world's MJCF and the obstacle's parked body.

    Every attribute the world has (``height_at``, ``incline_at``, ``start``...) reads
    through, so that code asking a world for its ground asks this one the same way.

    Attributes:
        world: The world the obstacle drops into.
        obstacle: The obstacle.

    Raises:
        ValueError: An obstacle that does not fit the world (:meth:`SuddenObstacle.
            check_world`).
    """

    world: Any
    obstacle: SuddenObstacle

    def __post_init__(self) -> None:
        if not isinstance(self.obstacle, SuddenObstacle):
            raise ValueError(f"ObstacleWorld.obstacle = {self.obstacle!r}: expected a "
                             "SuddenObstacle")
        self.obstacle.check_world(self.world)

    def __getattr__(self, name: str) -> Any:
        # Only called for what the dataclass lacks; "world" itself is never looked up
        # here (that would recurse while an instance is being unpickled).
        if name == "world" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.world, name)

    def build(self, units: Units = SI) -> MjcfFragment:
        """MJCF of the world, written in ``units``, with the obstacle's body parked."""
        fragment = self.world.build(units)
        fragment.worldbody.append(self.obstacle.body(units))
        return fragment

    def drop(self, model: mujoco.MjModel, data: mujoco.MjData, trunk_xy: np.ndarray,
             heading: float, units: Units = SI) -> np.ndarray:
        """Drop the obstacle onto this world's ground ahead of the trunk; its centre, m."""
        return self.obstacle.drop(model, data, trunk_xy, heading, self.world, units)


class ObstacleDrop:
    """Drops an obstacle once, at the first step at or after its drop time.

    Args:
        obstacle: The obstacle.
        model: The compiled model that holds it (its mocap index is resolved here).
        ground: The world, for its ground height (see :meth:`SuddenObstacle.placement`).
        units: The model's units.

    Raises:
        ValueError: The model has no such obstacle.
    """

    def __init__(self, obstacle: SuddenObstacle, model: mujoco.MjModel, ground: object = None,
                 units: Units = SI) -> None:
        self.obstacle, self.ground, self.units = obstacle, ground, units
        self.time = obstacle.time
        self._mocap = _mocap_id(model, obstacle.name)
        self.dropped_at: float | None = None
        self.centre: np.ndarray | None = None

    def step(self, data: mujoco.MjData, trunk_xy: np.ndarray, heading: float) -> bool:
        """Drop the obstacle if its time has come and it has not dropped; whether it did."""
        if self.dropped_at is not None or data.time + 1e-12 < self.time:
            return False
        centre, quat = self.obstacle.placement(trunk_xy, heading, self.ground)
        data.mocap_pos[self._mocap] = self.units.lens(centre)
        data.mocap_quat[self._mocap] = quat
        self.dropped_at, self.centre = float(data.time), centre
        return True
