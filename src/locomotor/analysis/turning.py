"""Turning of a free-rooted body: yaw rate, speed along the heading, line fits, the figure.

The yaw is the heading of the trunk's x axis in the ground plane, unwrapped over the run,
so that a body turning more than half a turn still gives its full yaw change. The
turning rate over a window is the yaw change over it divided by its duration (positive:
counter-clockwise seen from above, to the left). The forward speed is the distance the
root travels along its own heading over the window (each interval's displacement
projected onto the heading at its start), divided by its duration: a body that turns
on the spot has none, one running backward a negative one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def heading(quat: np.ndarray) -> np.ndarray:
    """Unwrapped heading (yaw) of each quaternion's x axis in the ground plane, rad.

    Args:
        quat: (T, 4) quaternions (w, x, y, z).
    """
    w, x, y, z = quat.T
    # The rotated x axis's ground-plane components: R[0, 0] and R[1, 0].
    return np.unwrap(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def upright(quat: np.ndarray) -> np.ndarray:
    """The vertical component of each quaternion's z axis (1 upright, -1 upside down)."""
    _, x, y, _ = quat.T
    return 1.0 - 2.0 * (x * x + y * y)


@dataclass(frozen=True)
class TurningMeasure:
    """The turning of one run over its measured window.

    Attributes:
        turning_rate_deg_s: Yaw change over the window / its duration, deg/s.
        forward_speed_m_s: Travel along the heading over the window / its duration, m/s.
        min_upright: Least vertical component of the trunk's up axis over the window.
    """

    turning_rate_deg_s: float
    forward_speed_m_s: float
    min_upright: float


def measure_turning(time: np.ndarray, pos: np.ndarray, quat: np.ndarray,
                    start_s: float) -> TurningMeasure:
    """The turning rate and forward speed from ``start_s`` to the last sample.

    Args:
        time: (T,) sample times, s.
        pos: (T, 3) root positions, m.
        quat: (T, 4) root quaternions (w, x, y, z).
        start_s: Start of the measured window, s.

    Raises:
        ValueError: The window holds fewer than two samples.
    """
    keep = time >= start_s - 1e-9
    if np.count_nonzero(keep) < 2 or time[keep][-1] <= time[keep][0]:
        raise ValueError(f"start_s = {start_s!r}: expected at least two samples after it "
                         f"(last sample at {time[-1]!r} s)")
    t, p, yaw = time[keep], pos[keep], heading(quat)[keep]
    span = float(t[-1] - t[0])
    step = np.diff(p[:, :2], axis=0)
    along = step[:, 0] * np.cos(yaw[:-1]) + step[:, 1] * np.sin(yaw[:-1])
    return TurningMeasure(
        turning_rate_deg_s=math.degrees(float(yaw[-1] - yaw[0])) / span,
        forward_speed_m_s=float(along.sum()) / span,
        min_upright=float(upright(quat[keep]).min()),
    )


@dataclass(frozen=True)
class LineFit:
    """A least-squares line y = slope x + intercept and how well it fits.

    Attributes:
        slope: The line's slope.
        intercept: Its value at x = 0.
        r_squared: 1 - residual / total sum of squares; None where y does not vary
            beyond the resolution (a line explains nothing there).
        monotonic: Whether y strictly increases, or strictly decreases, along x (each
            step by more than the resolution).
    """

    slope: float
    intercept: float
    r_squared: float | None
    monotonic: bool


def fit_line(x: np.ndarray, y: np.ndarray, resolution: float = 0.0) -> LineFit:
    """Fit a line to ``y`` against ``x`` (at least two distinct x).

    Args:
        x: The values.
        y: What each gives.
        resolution: Differences of y up to this are ties (the measure's rounding): y is
            monotonic only where every step along x exceeds it, and R^2 is None where
            the whole span of y lies within it.

    Raises:
        ValueError: Fewer than two points, mismatched lengths, or every x the same.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 2:
        raise ValueError(f"fit_line: x of shape {x.shape}, y of shape {y.shape}: expected "
                         "two equal 1-d arrays of at least two points")
    dx = x - x.mean()
    sxx = float(dx @ dx)
    if sxx == 0:
        raise ValueError("fit_line: every x is the same: expected two distinct values")
    slope = float(dx @ (y - y.mean())) / sxx
    intercept = float(y.mean() - slope * x.mean())
    total = float(((y - y.mean()) ** 2).sum())
    residual = float(((y - (slope * x + intercept)) ** 2).sum())
    order = np.argsort(x, kind="stable")
    steps = np.diff(y[order])
    monotonic = bool(np.all(steps > resolution) or np.all(steps < -resolution))
    varies = total > 0 and float(y.max() - y.min()) > resolution
    return LineFit(slope, intercept, 1.0 - residual / total if varies else None, monotonic)


def write_turning_plot(variables: dict[str, dict[str, list]], fits: dict[str, LineFit],
                       path: Path) -> None:
    """Turning rate (and forward speed) against each motor variable, one panel each.

    Args:
        variables: Per variable: ``values``, ``turning_rates_deg_s``, ``forward_speeds_m_s``
            and optionally ``fell`` (runs drawn as red crosses, left out of the fit).
        fits: Per variable, the line fitted to its turning rates.
        path: The PNG to write.
    """
    from matplotlib.figure import Figure

    n = len(variables)
    columns = min(4, n)
    rows = -(-n // columns)
    figure = Figure(figsize=(3.4 * columns, 2.9 * rows), layout="constrained")
    axes = np.atleast_1d(figure.subplots(rows, columns)).ravel()
    for ax, (name, sweep) in zip(axes, variables.items(), strict=False):
        x = np.asarray(sweep["values"])
        rates = np.asarray(sweep["turning_rates_deg_s"])
        fell = np.asarray(sweep.get("fell", np.zeros(x.size, dtype=bool)), dtype=bool)
        fit = fits[name]
        ax.plot(x[~fell], rates[~fell], "o", color="tab:blue", markersize=4)
        ax.plot(x[fell], rates[fell], "x", color="tab:red", markersize=5)
        if fit.r_squared is not None:  # no line through rates that do not vary
            ax.plot(x, fit.slope * x + fit.intercept, "-", color="tab:blue", linewidth=0.8)
        ax.axhline(0.0, color="black", linewidth=0.5)
        # At least +-1 deg/s shown, so that rounding-level rates are not blown up.
        low, high = ax.get_ylim()
        ax.set_ylim(min(low, -1.0), max(high, 1.0))
        ax.set_xlabel(f"{name} (rad)")
        ax.set_ylabel("turning rate (deg/s)", color="tab:blue")
        r2 = "n/a" if fit.r_squared is None else f"{fit.r_squared:.3f}"
        ax.set_title(f"{name}: slope {fit.slope:.3g}, R² {r2}"
                     f"{', monotonic' if fit.monotonic else ''}", fontsize=8)
        speed = ax.twinx()
        speed.plot(x, sweep["forward_speeds_m_s"], "s", color="tab:orange", markersize=3)
        speed.set_ylabel("forward speed (m/s)", color="tab:orange", fontsize=8)
    for ax in axes[n:]:
        ax.set_visible(False)
    figure.suptitle("running quadruped: turning rate against each motor variable "
                    "(others at their defaults)", fontsize=10)
    figure.savefig(path, dpi=120)
