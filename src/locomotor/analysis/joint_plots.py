"""Figures of a joint's response to MN commands (the Drosophibot paper's figure 5).

For each protocol (a column): the joint angle, the decoder's commanded angle and the servo's
goal above, the MN voltages below; the band within which the joint counts as returned and
the moment it returned are marked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from locomotor.analysis.joint_response import JointTrace, ProtocolMetrics, ProtocolsMetrics

__all__ = ["PROTOCOL_TITLES", "write_joint_response_plots"]

PROTOCOL_TITLES = {
    "brief": "(a) brief command",
    "sparse": "(b) sparse brief commands",
    "tonic": "(c) tonic command",
}
"""Panel title of each protocol, in figure 5's order."""


def _plot_protocol(top, bottom, trace: JointTrace, info: ProtocolMetrics, zoom: bool) -> None:
    """One column: angles above, MN voltages below."""
    t = trace.time_s
    top.plot(t, np.degrees(trace.commanded_rad), color="0.6", linestyle="--",
             label="commanded angle (decoder)")
    top.plot(t, np.degrees(trace.goal_rad), color="tab:orange", linewidth=1.0,
             label="servo goal")
    top.plot(t, np.degrees(trace.angle_rad), color="k", linewidth=1.6, label="joint angle")
    tol = math.degrees(info.return_tolerance_rad)
    share = info.return_tolerance_rad / info.peak_flexion_rad if info.peak_flexion_rad > 0 else 0
    top.axhspan(-tol, tol, color="tab:green", alpha=0.15, label=f"{share:.0%} of peak")
    if info.return_time_s is not None:
        top.axvline(info.command_end_s + info.return_time_s, color="tab:green", linewidth=0.8)
    top.set_title(PROTOCOL_TITLES[trace.protocol])
    top.set_ylabel("FTi angle (deg, flexion < 0)")
    bottom.plot(t, trace.voltage_mv[:, 1], color="tab:red", label="flexor MN U")
    bottom.plot(t, trace.voltage_mv[:, 0], color="tab:blue", label="extensor MN U")
    bottom.set_ylabel("U (mV)")
    bottom.set_xlabel("time (s)")
    # The decoder's command (one MN at R: the joint limit) may leave the view.
    span = math.degrees(max(info.peak_flexion_rad, info.peak_goal_flexion_rad))
    top.set_ylim(-1.15 * span - 0.5, 0.25 * span + 0.5)
    if zoom:
        top.set_xlim(0.0, info.command_end_s + 1.0)


def write_joint_response_plots(traces: Mapping[str, JointTrace], metrics: ProtocolsMetrics,
                               out_dir: Path) -> list[str]:
    """``joint_response.png`` (whole runs) and ``joint_response_commands.png`` (around them).

    Args:
        traces: The trace of each protocol, by name (figure 5's order).
        metrics: The response to each protocol.
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    names = []
    for name, zoom in (("joint_response.png", False), ("joint_response_commands.png", True)):
        figure = Figure(figsize=(13, 5.5), layout="constrained")
        axes = figure.subplots(2, len(traces), sharex="col", height_ratios=(3, 1))
        for column, (protocol, trace) in enumerate(traces.items()):
            _plot_protocol(axes[0, column], axes[1, column], trace, metrics.value(protocol),
                           zoom)
            if column == 0:
                axes[0, column].legend(fontsize=7, loc="lower right")
                axes[1, column].legend(fontsize=7)
        suffix = " (around the commands)" if zoom else ""
        figure.suptitle(f"Drosophibot FTi joint: response to flexor MN commands{suffix}")
        figure.savefig(out_dir / name, dpi=110)
        names.append(name)
    return names
