"""What the climbing experiments record of a trial and how they plot it (figs. 8 and 11)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from locomotor.bodies.legs import LEG_NAMES
from locomotor.learn.climb_trial import ClimbTrial
from locomotor.learn.climbing import ClimbPhase

FEET = 5  # first foot column of a trace row
JOINTS = FEET + 3 * len(LEG_NAMES)  # first joint column


def trace_recorder(trial: ClimbTrial, rows: list[np.ndarray], phase_offset: int = 0
                   ) -> Callable[[mujoco.MjData, ClimbPhase], None]:
    """An ``on_step`` that appends one row per control step to ``rows``.

    A row is: time, phase (plus ``phase_offset``, e.g. 4 per stair climbed), the centre of
    mass (3, m), every foot (6 x 3, m) and every joint angle (18, rad).
    """
    loop, sensor = trial.loop, trial.sensor

    def on_step(data: mujoco.MjData, phase: ClimbPhase) -> None:
        feet = [sensor.foot_position(data, leg) for leg in LEG_NAMES]
        com = data.subtree_com[loop.index.root_body] * loop.units.length
        rows.append(np.concatenate([[data.time, phase_offset + phase], com, *feet,
                                    data.qpos[loop.index.joint_qpos]]))

    return on_step


def plot_trajectories(trace: np.ndarray, outline_x: list[float], outline_z: list[float],
                      title: str, path: Path) -> None:
    """Centre of mass and leg tips in the x-z plane, a star where each phase ends (fig. 11)."""
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots(figsize=(10, 4))
    ax.plot(trace[:, 2] * 1e3, trace[:, 4] * 1e3, "k", lw=2, label="centre of mass")
    for leg, name in enumerate(LEG_NAMES):
        ax.plot(trace[:, FEET + 3 * leg] * 1e3, trace[:, FEET + 2 + 3 * leg] * 1e3, lw=0.8,
                label=name)
    ends = np.flatnonzero(np.diff(trace[:, 1]) > 0) + 1
    ax.plot(trace[ends, 2] * 1e3, trace[ends, 4] * 1e3, "r*", ms=12, label="phase done")
    ax.plot(np.array(outline_x) * 1e3, np.array(outline_z) * 1e3, color="0.5")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def plot_joint_traces(trace: np.ndarray, title: str, path: Path) -> None:
    """Left legs' joint angles through the climb, each phase shaded (the paper's fig. 8)."""
    import matplotlib.pyplot as plt

    t, phase = trace[:, 0] - trace[0, 0], trace[:, 1] % 4
    figure, axes = plt.subplots(3, 3, figsize=(12, 7), sharex=True)
    colours = {1: "tab:blue", 2: "tab:orange", 3: "tab:green"}
    for column, leg in enumerate(("L1", "L2", "L3")):
        for row, joint in enumerate(("ThC", "CTr", "FTi")):
            ax = axes[row, column]
            ax.plot(t, np.degrees(trace[:, JOINTS + 3 * LEG_NAMES.index(leg) + row]), "k",
                    lw=0.8)
            for number, colour in colours.items():
                inside = phase == number
                if inside.any():
                    ax.axvspan(t[inside][0], t[inside][-1], color=colour, alpha=0.15,
                               label=f"phase {number}" if (row, column) == (0, 0) else None)
            ax.set_title(f"{leg} {joint}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f"{title}: joint angles (deg)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
