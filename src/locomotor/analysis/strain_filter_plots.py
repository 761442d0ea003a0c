"""Figures of the strain-filter check: loads and responses over time, peak against rate."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from locomotor.analysis.strain_filter import StrainFilterMetrics, TrapezoidSeries


def write_strain_plots(
    series: TrapezoidSeries, response_mv: np.ndarray, metrics: StrainFilterMetrics,
    out_dir: Path,
) -> list[str]:
    """Loads and responses over time, and peak response against loading rate.

    Args:
        series: The load series.
        response_mv: (K,) the filter's response to it, mV.
        metrics: What was measured on it.
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    trapezoids = metrics.trapezoids
    figure = Figure(figsize=(11, 5.5), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    top.plot(series.time_s, series.load, color="black")
    top.set_ylabel("load (load units)")
    top.set_title("(a) trapezoidal loads of increasing loading rate")
    bottom.plot(series.time_s, response_mv, color="tab:green")
    for k in range(series.onset.size):
        end = series.plateau_end(k)
        bottom.plot(series.time_s[end], response_mv[end], "kx", markersize=5)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("afferent response (mV)")
    bottom.set_title("(b) campaniform-sensilla filter (x: end of plateau)")
    figure.savefig(out_dir / "strain_responses.png", dpi=120)

    figure = Figure(figsize=(6, 4.5), layout="constrained")
    ax = figure.subplots()
    rates = np.array(trapezoids.loading_rate_per_s)
    ax.plot(rates, trapezoids.peak_response_mv, "o-", label="filter (eq. 6)")
    ax.plot(rates, trapezoids.continuous_peak_mv, "k--", linewidth=0.8,
            label="continuous high-pass")
    ax.set_xscale("log")
    ax.set_xticks(rates, [f"{rate:g}" for rate in rates])
    ax.minorticks_off()
    ax.set_xlabel("loading rate (load units / s)")
    ax.set_ylabel("peak response (mV)")
    verdict = "increasing" if metrics.peaks_strictly_increasing else "NOT increasing"
    ax.set_title(f"(c) peak response vs loading rate ({verdict})")
    ax.legend(fontsize=8)
    figure.savefig(out_dir / "peak_vs_loading_rate.png", dpi=120)
    return ["strain_responses.png", "peak_vs_loading_rate.png"]
