"""The sudden-obstacle run's figures: the affordance's map (fig. 13) and the attention over time.

``affordance.png`` shows the growing neural gas at the frame that perceived the obstacle
(the last frame when none did), from above and from the side: its edges, the homogeneous
nodes, the non-homogeneous ones, the safe footholds, the attention sphere (``C_a``,
``R_a``), the obstacle as it lies and the box the affordance estimated. ``attention.png``
shows, per frame, the attention centre's horizontal distance from the obstacle's centre and
the number of non-homogeneous nodes, with the drop and the perceiving frame marked.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon


def _footprint(centre: np.ndarray, yaw: float, size: tuple[float, float, float]) -> np.ndarray:
    """The four corners (x, y) of a box's footprint, m."""
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.array(size[:2]) / 2
    return centre[:2] + half @ np.array([[c, s], [-s, c]])


def plot_affordance(result: Any, path: Path) -> Figure:
    """The map of the perceiving frame, from above and from the side."""
    record = result.perception
    figure = Figure(figsize=(11.0, 4.5), layout="constrained")
    top, side = figure.subplots(1, 2)
    affordance, position = record.perceived, record.map_position
    obstacle = result.prepared.world.obstacle
    if affordance is None or position is None:
        top.text(0.5, 0.5, "no perception frame", ha="center", transform=top.transAxes)
        figure.savefig(path, dpi=100)
        return figure
    active = np.isfinite(affordance.tilt_deg)
    for i, j in record.map_edges:
        for ax, axes in ((top, (0, 1)), (side, (0, 2))):
            ax.plot(position[[i, j], axes[0]], position[[i, j], axes[1]], color="0.8", lw=0.6)
    groups = (("homogeneous", active & ~affordance.non_homogeneous, "tab:blue"),
              ("non-homogeneous", affordance.non_homogeneous, "tab:red"))
    for label, mask, colour in groups:
        top.scatter(position[mask, 0], position[mask, 1], s=10, color=colour, label=label)
        side.scatter(position[mask, 0], position[mask, 2], s=10, color=colour, label=label)
    if len(affordance.footholds):
        top.scatter(affordance.footholds[:, 0], affordance.footholds[:, 1], s=22,
                    facecolors="none", edgecolors="tab:green", label="safe foothold")
    if result.obstacle_centre is not None:
        corners = _footprint(result.obstacle_centre, result.obstacle_yaw, obstacle.size)
        top.add_patch(Polygon(corners, closed=True, fill=False, color="k", lw=1.5,
                              label="obstacle"))
        centre, (length, _, height) = result.obstacle_centre, obstacle.size
        side.add_patch(Polygon([[centre[0] - length / 2, 0.0], [centre[0] + length / 2, 0.0],
                                [centre[0] + length / 2, height],
                                [centre[0] - length / 2, height]],
                               closed=True, fill=False, color="k", lw=1.5))
    if affordance.box_centre is not None and affordance.box_size is not None:
        box, size = affordance.box_centre, affordance.box_size
        top.add_patch(Polygon(_footprint(box, 0.0, tuple(size)), closed=True, fill=False,
                              color="tab:orange", ls="--", lw=1.5, label="estimated box"))
    if affordance.count:
        top.add_patch(Circle(tuple(affordance.centre[:2]), affordance.radius_m, fill=False,
                             color="tab:purple", ls=":", label="attention (C_a, R_a)"))
        top.plot(*affordance.centre[:2], marker="*", color="tab:purple", ms=12)
    time_s = record.time[-1] if record.time else math.nan
    k = result.perceiving_frame
    if k is not None:
        time_s = record.time[k]
    top.set(xlabel="x (m)", ylabel="y (m)", aspect="equal",
            title=f"growing neural gas at t = {time_s:.3f} s, from above")
    side.set(xlabel="x (m)", ylabel="z (m)", title="from the side")
    top.legend(loc="upper left", fontsize=7)
    figure.savefig(path, dpi=100)
    return figure


def plot_attention(result: Any, path: Path) -> Figure:
    """The attention centre's distance from the obstacle and the non-homogeneous nodes."""
    frames = result.perception.arrays()
    figure = Figure(figsize=(9.0, 4.5), layout="constrained")
    distance_ax, count_ax = figure.subplots(2, 1, sharex=True)
    if result.obstacle_centre is not None and len(frames["time"]):
        offset = frames["centre"][:, :2] - result.obstacle_centre[:2]
        distance_ax.plot(frames["time"], np.linalg.norm(offset, axis=1), ".-", ms=3)
    count_ax.plot(frames["time"], frames["count"], ".-", ms=3, color="tab:red")
    metrics = result.metrics
    for ax in (distance_ax, count_ax):
        if metrics.drop_time_s is not None:
            ax.axvline(metrics.drop_time_s, color="k", lw=1, label="drop")
        if metrics.perception_latency_s is not None:
            ax.axvline(metrics.drop_time_s + metrics.perception_latency_s, color="tab:green",
                       lw=1, ls="--", label="perceived")
    distance_ax.set(ylabel="|C_a - obstacle| (m)",
                    title="attention centre's horizontal distance from the obstacle")
    count_ax.set(xlabel="time (s)", ylabel="non-homogeneous nodes")
    distance_ax.legend(loc="upper right", fontsize=8)
    figure.savefig(path, dpi=100)
    return figure


def write_obstacle_plots(result: Any, folder: Path) -> None:
    """Write ``affordance.png`` and ``attention.png`` into ``folder``."""
    plot_affordance(result, folder / "affordance.png")
    plot_attention(result, folder / "attention.png")
