"""Figures of reservoir read-outs learning cosinusoidal targets (Arena et al. 2017, figs. 3-4).

:func:`write_readout_plots` draws what :mod:`locomotor.analysis.readout` measures: the
error of every epoch, target against output, the lattice's spikes and the family of test
outputs. It imports matplotlib, which the metrics alone do not need.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.readout import PairTraining, SingleTargetTraining
from locomotor.neural.reservoir import ReservoirTrace

__all__ = ["PLOT_FILES", "spike_raster", "write_readout_plots"]

PLOT_FILES = ("mse.png", "target_vs_output.png", "raster.png", "interpolation.png")


def spike_raster(ax: Any, trace: ReservoirTrace, inhibitory: np.ndarray, title: str) -> None:
    """Spikes of a window on ``ax``, one row a neuron, the inhibitory ones in red."""
    steps, neurons = np.nonzero(trace.spikes)
    colours = np.where(inhibitory[neurons], "tab:red", "black")
    ax.scatter(steps * trace.dt_ms, neurons, s=2.0, c=colours, marker="|", linewidths=0.8)
    ax.set_xlim(0.0, trace.n_steps * trace.dt_ms)
    ax.set_ylim(-0.5, trace.spikes.shape[1] - 0.5)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("lattice neuron")
    ax.set_title(title)


def _mse_curves(single: SingleTargetTraining, pair: PairTraining, out_dir: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 3.6), layout="constrained")
    left, right = figure.subplots(1, 2)
    left.semilogy(np.arange(1, single.mse.size + 1), single.mse)
    left.set_title(f"(a) one input ({single.input:g}): MSE per epoch")
    for x in sorted(pair.targets):
        epochs = np.flatnonzero(pair.epoch_inputs == x)
        right.semilogy(epochs + 1, pair.mse[epochs], label=f"input {x:g}")
    right.set_title("(b) two pairs, alternating: MSE per epoch")
    right.legend()
    for ax in (left, right):
        ax.set_xlabel("epoch")
        ax.set_ylabel("mean squared error")
    figure.savefig(out_dir / "mse.png", dpi=120)


def _target_vs_output(single: SingleTargetTraining, pair: PairTraining, time_ms: np.ndarray,
                      out_dir: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 3.6), layout="constrained")
    left, right = figure.subplots(1, 2)
    left.plot(time_ms, single.target, "k--", label="target")
    left.plot(time_ms, single.output, label="output")
    left.set_title(f"(a) after {single.mse.size} epochs")
    for x, target in sorted(pair.targets.items()):
        (line,) = right.plot(time_ms, pair.test_outputs[x], label=f"output, input {x:g}")
        right.plot(time_ms, target, "--", color=line.get_color(), label=f"target, input {x:g}")
    right.set_title(f"(b) after {pair.mse.size} epochs")
    for ax in (left, right):
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("output")
        ax.legend(fontsize=8)
    figure.savefig(out_dir / "target_vs_output.png", dpi=120)


def _rasters(single: SingleTargetTraining, pair: PairTraining, inhibitory: np.ndarray,
             out_dir: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(12, 4), layout="constrained")
    axes = figure.subplots(1, 3, sharey=True)
    spike_raster(axes[0], single.trace, inhibitory, f"(a) input {single.input:g}")
    for ax, x in zip(axes[1:], sorted(pair.targets), strict=True):
        spike_raster(ax, pair.test_traces[x], inhibitory, f"(b) test input {x:g}")
    figure.suptitle("lattice spikes (inhibitory neurons in red)")
    figure.savefig(out_dir / "raster.png", dpi=120)


def _interpolation(pair: PairTraining, time_ms: np.ndarray, passed: bool,
                   out_dir: Path) -> None:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7, 4.5), layout="constrained")
    ax = figure.subplots()
    for x, output in sorted(pair.test_outputs.items()):
        ax.plot(time_ms, output, label=f"input {x:g}")
    for target in pair.targets.values():
        ax.plot(time_ms, target, "k--", linewidth=0.8)
    half = time_ms[time_ms.size // 2]
    ax.axvspan(half, time_ms[-1], color="0.92", zorder=0, label="checked")
    low, high = sorted(pair.targets)
    verdict = "passed" if passed else "failed"
    ax.set_title(f"(b) test inputs after training on {low:g} and {high:g} ({verdict})")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("output")
    ax.legend(fontsize=8)
    figure.savefig(out_dir / "interpolation.png", dpi=120)


def write_readout_plots(
    single: SingleTargetTraining,
    pair: PairTraining,
    inhibitory: np.ndarray,
    interpolation_passed: bool,
    out_dir: Path,
) -> list[str]:
    """MSE curves, target vs output, lattice rasters and the interpolation family.

    Args:
        single: Fig. 3's training.
        pair: Fig. 4's training and test.
        inhibitory: (n,) bool, which lattice neurons are inhibitory (red in the rasters).
        interpolation_passed: The interpolation check's verdict, for the title.
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    time_ms = np.arange(1, single.target.size + 1) * single.trace.dt_ms
    _mse_curves(single, pair, out_dir)
    _target_vs_output(single, pair, time_ms, out_dir)
    _rasters(single, pair, inhibitory, out_dir)
    _interpolation(pair, time_ms, interpolation_passed, out_dir)
    return list(PLOT_FILES)
