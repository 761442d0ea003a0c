"""What ``cat-obstacle-v1`` measures: how soon and how well the cat perceived a sudden obstacle.

The attention (:mod:`locomotor.perception`) runs on the head camera's point cloud at every
perception frame. An obstacle counts as **perceived** at the first frame after its drop
whose attention centre ``C_a`` lies on it: inside its footprint grown by a margin, and no
higher than its top plus the margin (:func:`on_obstacle`). The **perception latency** is
that frame's time less the drop time (the paper: 0.05-0.07 s). The obstacle's estimated box
at that frame (:class:`~locomotor.perception.affordance.Affordance`) is compared with the
true one; and the walk's figures (distance, falls) come from its ``cat-walk-v1`` metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.analysis.run_end import RunEndMetrics
from locomotor.metrics import metric


@dataclass(frozen=True, kw_only=True)
class CatObstacleMetrics(RunEndMetrics):
    """Metrics of ``cat-obstacle-v1``.

    Attributes:
        experiment: The experiment's id.
        seed: The seed.
        obstacle: The obstacle's preset name.
        obstacle_size_m: Its length along the heading, width across it and height, m.
        drop_time_s: When it dropped, s (None: the walk ended first).
        perceived: Whether the attention centre came onto it.
        perception_latency_s: From the drop to the first frame whose attention centre lay
            on it, s (None when never).
        perception_frames: Perception frames over the run.
        perception_dt_s: Time between two frames, s.
        estimated_box_centre_error_m: Distance of the estimated box's centre from the
            obstacle's at the perceiving frame, m (None: no box estimated then).
        estimated_box_size_m: The estimated box's extents (x, y, height) at that frame, m.
        non_homogeneous_nodes: Non-homogeneous nodes at that frame.
        max_false_nodes_before_drop: Most non-homogeneous nodes in a frame before the drop
            (the ground alone should give none).
        update_ms: Median wall time of one attention update (the map's frame, the
            normals and the affordance), ms.
        render_ms: Median wall time of one depth capture, point cloud included, ms.
        distance_m: The trunk's travel along its initial heading, m.
        falls: Falls after the walk's warm-up.
        time_to_fall_s: When the trunk first fell, s (the run's end if never).
    """

    experiment: str = metric()
    seed: int = metric()
    obstacle: str = metric()
    obstacle_size_m: tuple[float, float, float] = metric(unit="m")
    drop_time_s: float | None = metric(None, unit="s")
    perceived: bool = metric(better="higher")
    perception_latency_s: float | None = metric(None, unit="s", better="lower")
    perception_frames: int = metric()
    perception_dt_s: float = metric(unit="s")
    estimated_box_centre_error_m: float | None = metric(None, unit="m", better="lower")
    estimated_box_size_m: tuple[float, float, float] | None = metric(None, unit="m")
    non_homogeneous_nodes: int | None = metric(None)
    max_false_nodes_before_drop: int = metric(better="lower")
    update_ms: float = metric(unit="ms", better="lower")
    render_ms: float = metric(unit="ms", better="lower")
    distance_m: float = metric(unit="m", better="higher")
    falls: int | None = metric(None, better="lower")
    time_to_fall_s: float = metric(unit="s", better="higher")


def on_obstacle(point: np.ndarray, centre: np.ndarray, yaw: float,
                size: tuple[float, float, float], margin: float) -> bool:
    """Whether ``point`` lies on a box resting on the ground, within ``margin``.

    Args:
        point: The point, m (world frame).
        centre: The box's centre, m.
        yaw: The box's heading (its length ``size[0]`` along it), rad.
        size: Length, width and height, m.
        margin: How far outside its footprint and above its top still counts, m.
    """
    if not np.all(np.isfinite(point)):
        return False
    dx, dy = point[0] - centre[0], point[1] - centre[1]
    along = dx * math.cos(yaw) + dy * math.sin(yaw)
    across = -dx * math.sin(yaw) + dy * math.cos(yaw)
    top = centre[2] + size[2] / 2
    return (abs(along) <= size[0] / 2 + margin and abs(across) <= size[1] / 2 + margin
            and point[2] <= top + margin)


def first_on_obstacle(times: np.ndarray, centres: np.ndarray, drop_time: float | None,
                      centre: np.ndarray | None, yaw: float, size: tuple[float, float, float],
                      margin: float) -> int | None:
    """Index of the first frame at or after the drop whose centre lies on the obstacle.

    Args:
        times: Each frame's time, s.
        centres: Each frame's attention centre (NaN rows: none), m.
        drop_time: The drop's time, s (None: no drop).
        centre: The obstacle's centre, m.
        yaw: Its heading, rad.
        size: Its size, m.
        margin: See :func:`on_obstacle`.
    """
    if drop_time is None or centre is None:
        return None
    for k in np.flatnonzero(times >= drop_time - 1e-9):
        if on_obstacle(centres[k], centre, yaw, size, margin):
            return int(k)
    return None
