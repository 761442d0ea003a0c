"""Figures of the climbing experiments: a campaign's rewards and best moves, a climb's paths.

* :func:`plot_reward_distribution`: per trial the range and mean of its events' rewards
  and each climb's cumulative reward (Arena et al. 2017, fig. 9b);
* :func:`plot_best_profiles`: the best climb's parameter moves beside a memory's (fig. 10);
* :func:`plot_trajectories`: centre of mass and leg tips in the x-z plane, a star where
  each phase ends (fig. 11);
* :func:`plot_climb_joint_traces`: the left legs' joint angles, each phase shaded (fig. 8).

Figures are built with :class:`matplotlib.figure.Figure` (no pyplot state), saved and
returned.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from locomotor.analysis.climb_metrics import ParameterNames, Record
from locomotor.analysis.climb_trace import ClimbTrace
from locomotor.analysis.plots import plot_joint_traces

DPI = 90
"""Resolution of the climbing figures."""

PHASES = (1, 2, 3)
"""The climbing phases shaded in a joint trace."""


def _save(figure: Figure, path: Path) -> Figure:
    figure.tight_layout()
    figure.savefig(path, dpi=DPI)
    return figure


def plot_reward_distribution(records: Sequence[Record], step_height: float, path: Path
                             ) -> Figure:
    """Per trial the mean and range of its events' rewards; a star for a climb's total."""
    figure = Figure(figsize=(8, 4))
    ax = figure.subplots()
    for record in records:
        rewards = [event["reward"] for event in record["events"]] or [0.0]
        mean = np.mean(rewards)
        ax.errorbar(record["trial"], mean, yerr=[[mean - min(rewards)], [max(rewards) - mean]],
                    fmt="o", color="tab:blue", capsize=3)
        if record["climbed"]:
            ax.plot(record["trial"], record["cumulative_reward"], "*", color="tab:red", ms=12)
    ax.set_xlabel("trial")
    ax.set_ylabel("event reward (mean, range); * cumulative reward of a climb")
    ax.set_title(f"climb-learn-v1, step {step_height * 1e3:.2g} mm")
    return _save(figure, path)


def plot_best_profiles(accepted: Mapping[str, Sequence[float]], names: ParameterNames,
                       moves: np.ndarray | None, path: Path) -> Figure:
    """Each phase's accepted moves (the RFG's half cosines, solid) and a memory's (dotted).

    Args:
        accepted: The best climb's accepted values per phase number (as a string), rad.
        names: The parameters' names per phase number.
        moves: A memory's recalled moves, ``(samples, parameters)`` in the order of
            ``names``; None without a memory.
        path: Where the figure is saved.
    """
    figure = Figure(figsize=(12, 3.5))
    axes = figure.subplots(1, len(names))
    s = np.linspace(0.0, 1.0, 100)
    column = 0
    for ax, (phase, row_names) in zip(axes, names.items(), strict=True):
        for i, name in enumerate(row_names):
            value = accepted[str(int(phase))][i]
            line, = ax.plot(s, value * 0.5 * (1 - np.cos(np.pi * s)), label=name)
            if moves is not None:
                ax.plot(s, moves[:, column], ":", color=line.get_color())
            column += 1
        ax.set_title(f"phase {int(phase)}")
        ax.set_xlabel("share of the move (RFG: solid; memory: dotted)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("parameter value (rad)")
    return _save(figure, path)


def step_outline(edges: Sequence[float], levels: Sequence[float], run_on: float,
                 run_up: float = 3e-3) -> tuple[list[float], list[float]]:
    """The x-z outline of steps (one or a flight) for :func:`plot_trajectories`, m.

    Args:
        edges: Each step's edge along the walking direction, first to last.
        levels: The height of each step's top (the level after its riser).
        run_on: Length of floor drawn past the last edge.
        run_up: Length of floor drawn before the first edge.
    """
    lows = [0.0, *levels[:-1]]
    xs, zs = [edges[0] - run_up], [0.0]
    for edge, low, high in zip(edges, lows, levels, strict=True):
        xs += [edge, edge]
        zs += [float(low), float(high)]
    return [*xs, edges[-1] + run_on], [*zs, float(levels[-1])]


def plot_trajectories(trace: ClimbTrace, outline_x: Sequence[float],
                      outline_z: Sequence[float], title: str, path: Path) -> Figure:
    """Centre of mass and leg tips in the x-z plane, a star where each phase ends (fig. 11).

    Args:
        trace: The trial's trace.
        outline_x: The step's (or stairs') outline, x, m.
        outline_z: ... and z, m.
        title: The axes' title.
        path: Where the figure is saved.
    """
    figure = Figure(figsize=(10, 4))
    ax = figure.subplots()
    ax.plot(trace.com[:, 0] * 1e3, trace.com[:, 2] * 1e3, "k", lw=2, label="centre of mass")
    for leg in trace.leg_names:
        foot = trace.foot(leg)
        ax.plot(foot[:, 0] * 1e3, foot[:, 2] * 1e3, lw=0.8, label=leg)
    ends = np.flatnonzero(np.diff(trace.phase) > 0) + 1
    ax.plot(trace.com[ends, 0] * 1e3, trace.com[ends, 2] * 1e3, "r*", ms=12, label="phase done")
    ax.plot(np.array(outline_x) * 1e3, np.array(outline_z) * 1e3, color="0.5")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3)
    return _save(figure, path)


def left_leg_joints(trace: ClimbTrace) -> list[str]:
    """The left legs' joints, one row per joint of a leg, one column per leg (front first).

    A leg is on the left when its name starts with ``L`` (``L1``, ``LF``); its joints are
    those named ``<leg>_<joint>``, in the body's order.
    """
    legs = [leg for leg in trace.leg_names if leg.startswith("L")]
    per_leg = [[j for j in trace.joint_names if j.startswith(f"{leg}_")] for leg in legs]
    if not legs or len({len(joints) for joints in per_leg}) != 1 or not per_leg[0]:
        raise ValueError(f"legs {trace.leg_names}: expected left legs named L..., each with "
                         f"the same joints <leg>_<joint> among {trace.joint_names}")
    return [joints[row] for row in range(len(per_leg[0])) for joints in per_leg]


def phase_spans(trace: ClimbTrace, phases: Sequence[int] = PHASES
                ) -> list[tuple[str, float, float]]:
    """``(label, first time, last time)`` of each climbing phase the trace reached, from 0 s.

    A stair climbed adds 4 to the phase; the spans are those of the phase number on any
    stair (from its first to its last sample).
    """
    t, phase = trace.time - trace.time[0], trace.phase % 4
    spans = []
    for number in phases:
        inside = phase == number
        if inside.any():
            spans.append((f"phase {number}", float(t[inside][0]), float(t[inside][-1])))
    return spans


def plot_climb_joint_traces(trace: ClimbTrace, title: str, path: Path) -> Figure:
    """The left legs' joint angles through the climb, each phase shaded (the paper's fig. 8).

    One column per left leg, one row per joint; time from the trace's start.
    """
    names = left_leg_joints(trace)
    columns = sum(leg.startswith("L") for leg in trace.leg_names)
    angles = np.column_stack([trace.joint(name) for name in names])
    return plot_joint_traces(trace.time - trace.time[0], angles, names, ncols=columns,
                             spans=phase_spans(trace), title=f"{title}: joint angles (deg)",
                             path=path)
