"""Figures of a hopping campaign: its learning curve, its policy tiles, a replay's path.

``learning_curve.png``: successful leg steps of each trial, with the goal and the best so
far (the count behind the paper's fig. 2.4). ``policy_tiles.png`` (fig. 2.4's tiles): one
row per trial, one tile per leg step it began, coloured by that step's frequency, the
failed step outlined. ``replay.png``: a replayed trial's trunk height and foot path over
the blocks, its touchdowns marked (fig. 2.3).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def plot_learning_curve(steps_per_trial: Sequence[int], goal_steps: int, path: Path) -> None:
    """Steps achieved per trial, the best so far and the goal."""
    from matplotlib.figure import Figure

    steps = np.asarray(steps_per_trial)
    figure = Figure(figsize=(8, 4), layout="constrained")
    ax = figure.subplots()
    trials = np.arange(len(steps))
    ax.plot(trials, steps, ".", markersize=3, color="tab:blue", label="steps of the trial")
    if len(steps):
        ax.plot(trials, np.maximum.accumulate(steps), color="tab:red", label="best so far")
    ax.axhline(goal_steps, color="black", linestyle="--", linewidth=0.8, label="goal")
    ax.set_xlabel("trial")
    ax.set_ylabel("successful leg steps")
    ax.set_title("learning to hop over the blocks")
    ax.legend(fontsize=8)
    figure.savefig(path, dpi=120)


def plot_policy_tiles(trials: Sequence[dict[str, Any]], frequencies: Sequence[float],
                      path: Path) -> None:
    """Each trial's frequency per leg step as a coloured tile; the failed step outlined."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    n_steps = max((len(t["frequencies_hz"]) for t in trials), default=1)
    grid = np.full((len(trials), n_steps), np.nan)
    for row, trial in enumerate(trials):
        grid[row, :len(trial["frequencies_hz"])] = trial["frequencies_hz"]
    figure = Figure(figsize=(7, 6), layout="constrained")
    ax = figure.subplots()
    image = ax.imshow(grid, aspect="auto", origin="lower", interpolation="nearest",
                      cmap="viridis", vmin=min(frequencies), vmax=max(frequencies),
                      extent=(-0.5, n_steps - 0.5, -0.5, len(trials) - 0.5))
    if len(trials) <= 200:  # outlines stay legible only for a few hundred rows
        for row, trial in enumerate(trials):
            if trial["failed_step"] is not None:
                ax.add_patch(Rectangle((trial["failed_step"] - 0.5, row - 0.5), 1, 1,
                                       fill=False, edgecolor="red", linewidth=0.5))
    figure.colorbar(image, ax=ax, label="hip frequency (Hz)")
    ax.set_xlabel("leg step")
    ax.set_ylabel("trial")
    ax.set_title("frequency of each leg step, trial by trial (red: the failed step)")
    figure.savefig(path, dpi=120)


def plot_replay(time_s: np.ndarray, trunk_x: np.ndarray, trunk_z: np.ndarray,
                foot_x: np.ndarray, foot_z: np.ndarray, touchdown_x: Sequence[float],
                edges: np.ndarray, heights: np.ndarray, path: Path) -> None:
    """The replay's trunk and foot paths over the blocks, with the touchdowns."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 3.5), layout="constrained")
    ax = figure.subplots()
    x_profile = np.repeat(edges, 2)[1:-1]
    z_profile = np.repeat(heights, 2)
    ground_x = np.concatenate([[min(0.0, trunk_x.min()), edges[0]], x_profile,
                               [edges[-1], max(edges[-1], trunk_x.max())]])
    ground_z = np.concatenate([[0.0, 0.0], z_profile, [0.0, 0.0]])
    ax.fill_between(ground_x, ground_z, -0.02, color="0.75", label="blocks")
    ax.plot(trunk_x, trunk_z, color="tab:blue", linewidth=1, label="trunk")
    ax.plot(foot_x, foot_z, color="tab:green", linewidth=0.7, label="foot")
    ax.plot(touchdown_x, np.interp(touchdown_x, trunk_x, trunk_z), "v", color="tab:red",
            markersize=5, label="touchdowns")
    ax.set_xlabel("position along the track (m)")
    ax.set_ylabel("height (m)")
    ax.set_title(f"replay: {len(touchdown_x)} touchdowns in {time_s[-1]:.2f} s")
    ax.set_xlim(min(0.0, trunk_x.min()) - 0.1, max(trunk_x.max(), foot_x.max()) + 0.5)
    ax.legend(fontsize=8, loc="upper right")
    figure.savefig(path, dpi=120)
