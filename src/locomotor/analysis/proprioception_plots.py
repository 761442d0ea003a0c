"""Figure of the proprioception check: the joint motion and the four population traces."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from locomotor.analysis.proprioception import POPULATION_NAMES, ProprioceptionMetrics
from locomotor.neural.encoders import Proprioceptor

# Paper figure 6 colours: extension angle blue, flexion angle red, extension speed purple,
# flexion speed orange.
POPULATION_COLOURS = {
    Proprioceptor.EXTENSION_ANGLE: "tab:blue",
    Proprioceptor.FLEXION_ANGLE: "tab:red",
    Proprioceptor.EXTENSION_SPEED: "tab:purple",
    Proprioceptor.FLEXION_SPEED: "tab:orange",
}


def write_proprioception_plot(
    protocol: dict[str, np.ndarray], populations_mv: np.ndarray,
    metrics: ProprioceptionMetrics, out_dir: Path,
) -> list[str]:
    """Joint angle, velocity and the four population traces.

    Args:
        protocol: The joint motion (``time_s``, ``angle_rad``, ``velocity_rad_s``).
        populations_mv: (K, 4) activities, indexed by :class:`Proprioceptor`.
        metrics: What was measured (the neutral angle and range among its parameters).
        out_dir: Folder to write the PNG to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    time_s, range_mv = protocol["time_s"], metrics.parameters.range_mv
    figure = Figure(figsize=(11, 8), layout="constrained")
    axes = figure.subplots(4, 1, sharex=True)
    axes[0].plot(time_s, protocol["angle_rad"], color="black")
    axes[0].axhline(metrics.parameters.neutral_angle_rad, color="0.6", linestyle="--",
                    linewidth=0.8, label="neutral")
    axes[0].set_ylabel("joint angle (rad)")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].plot(time_s, protocol["velocity_rad_s"], color="black")
    axes[1].axhline(0.0, color="0.6", linestyle="--", linewidth=0.8)
    axes[1].set_ylabel("velocity (rad/s)")
    for ax, group in ((axes[2], (Proprioceptor.EXTENSION_ANGLE, Proprioceptor.FLEXION_ANGLE)),
                      (axes[3], (Proprioceptor.EXTENSION_SPEED, Proprioceptor.FLEXION_SPEED))):
        for population in group:
            ax.plot(time_s, populations_mv[:, population], color=POPULATION_COLOURS[population],
                    label=POPULATION_NAMES[population].replace("_", " "))
        ax.set_ylim(-0.05 * range_mv, 1.05 * range_mv)
        ax.set_ylabel("activity (mV)")
        ax.legend(fontsize=8, loc="upper right")
    axes[3].set_xlabel("time (s)")
    verdict = "selective" if metrics.selective else "NOT selective"
    axes[0].set_title(f"four proprioceptive populations ({verdict}; max cross-talk "
                      f"{metrics.max_crosstalk_mv:.3g} mV)")
    figure.savefig(out_dir / "proprioception.png", dpi=120)
    return ["proprioception.png"]
