"""Figures of the hopper's frequency sweep: the bifurcation diagram and one time series a regime.

``bifurcation.png``: every measured stride against its hip frequency, one dot a stride,
coloured by the frequency's regime. ``timeseries.png`` (the paper's fig. 2.2): for one
frequency of each regime found (the middle one of its frequencies), the last seconds of
the run: trunk position along the track with its landings, stride per hop, the hip target
and the trunk height.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.hop_regimes import REGIMES

COLOURS = {
    "backward-1": "tab:blue", "backward-2": "tab:cyan", "in-place-1": "tab:gray",
    "in-place-2": "silver", "forward-2": "tab:olive", "forward-1": "tab:green",
    "period-3": "tab:purple", "higher-period": "tab:pink", "aperiodic": "tab:orange",
    "chaotic": "tab:red", "too-few-hops": "black",
}
"""Colour of each regime in both figures."""


def regimes_in_order(runs: Sequence[Any]) -> list[str]:
    """The regimes the runs hold, in the order of :data:`REGIMES`."""
    present = {run.regime.regime for run in runs}
    return [name for name in REGIMES if name in present]


def write_hop_plots(runs: Sequence[Any], out_dir: Path) -> list[str]:
    """Write ``bifurcation.png`` and ``timeseries.png``.

    Args:
        runs: The sweep's runs in frequency order (``hopper_sweep.HopRun``: frequency,
            strides, regime, trace).
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    write_bifurcation(runs, out_dir / "bifurcation.png")
    write_timeseries(runs, out_dir / "timeseries.png")
    return ["bifurcation.png", "timeseries.png"]


def write_bifurcation(runs: Sequence[Any], path: Path) -> None:
    """Stride length against hip frequency, one dot per measured stride, colour per regime."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, 5), layout="constrained")
    ax = figure.subplots()
    for name in regimes_in_order(runs):
        mine = [run for run in runs if run.regime.regime == name]
        f = np.concatenate([np.full(run.strides_m.size, run.frequency_hz) for run in mine])
        s = np.concatenate([run.strides_m for run in mine]) * 1000.0
        ax.plot(f, s, ".", markersize=3, color=COLOURS.get(name, "black"),
                label=f"{name} ({len(mine)})")
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.set_xlabel("hip frequency f (Hz)")
    ax.set_ylabel("stride length (mm, negative: backward)")
    ax.set_title("open-loop hopping: strides after the transient, by hip frequency")
    ax.legend(fontsize=8, title="regime (frequencies)", title_fontsize=8)
    figure.savefig(path, dpi=120)


def _examples(runs: Sequence[Any]) -> list[Any]:
    """One run per regime found: the middle one of its frequencies."""
    examples = []
    for name in regimes_in_order(runs):
        mine = [run for run in runs if run.regime.regime == name]
        examples.append(mine[len(mine) // 2])
    return examples


def write_timeseries(runs: Sequence[Any], path: Path) -> None:
    """The end of one run per regime: trunk x, stride per hop, hip target, trunk height."""
    from matplotlib.figure import Figure

    examples = _examples(runs)
    columns = max(1, len(examples))
    figure = Figure(figsize=(3.2 * columns + 1, 8), layout="constrained")
    axes = np.asarray(figure.subplots(4, columns, sharex="col", squeeze=False))
    for column, run in enumerate(examples):
        trace, name = run.trace, run.regime.regime
        colour = COLOURS.get(name, "black")
        top, stride, hip, height = axes[:, column]
        top.plot(trace.time_s, trace.trunk_x_m, color=colour)
        top.plot(trace.landing_time_s, trace.landing_x_m, "k.", markersize=4)
        top.set_title(f"{name}, f = {run.frequency_hz:g} Hz", fontsize=9)
        shown = run.stride_end_s >= trace.time_s[0] if trace.time_s.size else []
        stride.plot(run.stride_end_s[shown], run.strides_m[shown] * 1000.0, "o-",
                    color=colour, markersize=3)
        stride.axhline(0.0, color="black", linewidth=0.6)
        hip.plot(trace.time_s, trace.hip_target_rad, color="black")
        height.plot(trace.time_s, trace.trunk_z_m * 1000.0, color=colour)
        height.set_xlabel("time (s)")
        if column == 0:
            top.set_ylabel("trunk x (m)\n(dots: landings)")
            stride.set_ylabel("stride per hop (mm)")
            hip.set_ylabel("hip target P (rad)")
            height.set_ylabel("trunk height (mm)")
    if not examples:
        axes[0, 0].set_title("no run")
    figure.savefig(path, dpi=110)
