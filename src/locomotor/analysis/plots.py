"""Matplotlib figures for recorded runs: stepping diagrams, joint traces, path, attitude.

Figures are built with :class:`matplotlib.figure.Figure` directly rather than pyplot, so no
global figure state is created and no display backend is needed (saving uses Agg). Every
function returns the figure and, when ``path`` is given, also saves it there.
"""

import math
from collections.abc import Sequence
from os import PathLike

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from locomotor.analysis.gait import validate_contacts, validate_positive

__all__ = [
    "plot_attitude",
    "plot_com_path",
    "plot_joint_traces",
    "plot_load_and_strain",
    "plot_stepping_diagram",
]

_SMALL_PATH_M = 1.0
"""Paths whose xy extent is below this many metres are drawn in millimetres."""


def _save(figure: Figure, path: str | PathLike[str] | None) -> Figure:
    """Save ``figure`` to ``path`` when one is given, and return it."""
    if path is not None:
        figure.savefig(path, dpi=120, bbox_inches="tight")
    return figure


def _axes_or_new(ax: Axes | None, figsize: tuple[float, float]) -> Axes:
    """Return ``ax``, or the single axes of a new figure."""
    if ax is not None:
        return ax
    return Figure(figsize=figsize, layout="constrained").add_subplot()


def _swing_runs(contact: np.ndarray) -> list[tuple[int, int]]:
    """Return ``(start, length)`` of every swing run, including those cut off at the ends."""
    swing = np.concatenate(([False], ~contact, [False])).astype(np.int8)
    edges = np.diff(swing)
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return [(int(start), int(end - start)) for start, end in zip(starts, ends, strict=True)]


def _numbered_leg_names(n_legs: int) -> tuple[str, ...]:
    """Labels for legs whose names were not given: ``leg 0``, ``leg 1``..."""
    return tuple(f"leg {i}" for i in range(n_legs))


def plot_stepping_diagram(
    contacts: np.ndarray,
    dt: float,
    leg_names: Sequence[str] | None = None,
    *,
    ax: Axes | None = None,
    title: str | None = None,
    path: str | PathLike[str] | None = None,
    t0: float = 0.0,
) -> Figure:
    """Draw the classic insect stepping diagram: one row per leg, swing as black bars.

    Each leg gets exactly one ``broken_barh`` collection (empty if it never swings), the
    first leg at the top, the run's time in seconds on x, and a legend saying that black
    is swing and white stance.

    Args:
        contacts: Bool array ``(T, n_legs)``, True = stance.
        dt: Sample interval in seconds.
        leg_names: One label per leg, in the columns' order: the body's leg names (a
            recording's ``leg_names``); ``leg 0``, ``leg 1``... when None.
        ax: Axes to draw into (e.g. one of two side-by-side panels); a new figure if None.
        title: Optional axes title.
        path: If given, the figure is saved there.
        t0: Time of the first sample, s (e.g. 9.0 for the last second of a 10 s run).

    Returns:
        The figure holding the diagram.

    Raises:
        ValueError: On malformed ``contacts``, non-positive ``dt`` or a wrong number of
            ``leg_names``.
    """
    table = validate_contacts(contacts)
    step = validate_positive(dt, "dt")
    n_legs = table.shape[1]
    names = _numbered_leg_names(n_legs) if leg_names is None else tuple(leg_names)
    if len(names) != n_legs:
        raise ValueError(f"leg_names must have {n_legs} entries (one per leg), got {len(names)}")
    axes = _axes_or_new(ax, figsize=(8.0, 0.4 * n_legs + 1.0))
    start_s = float(t0)
    if not math.isfinite(start_s):
        raise ValueError(f"t0 = {t0!r}: expected a finite time in seconds")
    for row in range(n_legs):
        bars = [(start_s + start * step, length * step)
                for start, length in _swing_runs(table[:, row])]
        # Row 0 at the top, as in published stepping diagrams.
        axes.broken_barh(bars, (n_legs - 1 - row - 0.4, 0.8), facecolors="black")
    axes.set_yticks(range(n_legs), names[::-1])
    axes.set_ylim(-0.6, n_legs - 0.4)
    axes.set_xlim(start_s, start_s + table.shape[0] * step)
    axes.set_xlabel("time (s)")
    key = [Patch(facecolor="black", label="swing"),
           Patch(facecolor="white", edgecolor="black", label="stance")]
    axes.legend(handles=key, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2,
                frameon=False, fontsize="small", borderaxespad=0.2)
    if title is not None:
        axes.set_title(title)
    return _save(axes.figure, path)


def plot_joint_traces(
    times: np.ndarray,
    angles: np.ndarray,
    joint_names: Sequence[str],
    reference: np.ndarray | None = None,
    *,
    ncols: int | None = None,
    spans: Sequence[tuple[str, float, float]] = (),
    title: str | None = None,
    path: str | PathLike[str] | None = None,
) -> Figure:
    """Plot joint angles in degrees, one panel per joint, with optional dashed references.

    Panels fill rows first, so with leg-major joint order and ``ncols`` equal to the joints
    per leg each row is one leg.

    Args:
        times: Sample times in seconds, ``(T,)``.
        angles: Joint angles in radians, ``(T, n_joints)``.
        joint_names: One name per joint.
        reference: Optional reference (target) angles in radians, same shape as ``angles``,
            drawn dashed.
        ncols: Panels per row; defaults to ``min(3, n_joints)``.
        spans: Time intervals ``(label, start, end)`` shaded in every panel (e.g. the
            phases of a climb), each in its own colour, labelled in the first panel.
        title: Optional title above the panels.
        path: If given, the figure is saved there.

    Returns:
        The figure.

    Raises:
        ValueError: If the shapes of ``times``, ``angles``, ``joint_names`` or ``reference``
            disagree, or ``ncols`` is not a positive integer.
    """
    t, measured, target = _validate_traces(times, angles, joint_names, reference)
    n_joints = measured.shape[1]
    columns = min(3, n_joints) if ncols is None else ncols
    if isinstance(columns, bool) or not isinstance(columns, int) or columns < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    rows = math.ceil(n_joints / columns)
    figure = Figure(figsize=(3.5 * columns, 1.6 * rows + 0.6), layout="constrained")
    grid = figure.subplots(rows, columns, sharex=True, squeeze=False)
    for joint, axes in enumerate(grid.flat):
        if joint >= n_joints:
            axes.set_visible(False)
            continue
        axes.plot(t, np.degrees(measured[:, joint]), color="C0", label="measured")
        if target is not None:
            axes.plot(t, np.degrees(target[:, joint]), "--", color="C1", label="reference")
        for number, (label, start, end) in enumerate(spans):
            axes.axvspan(start, end, color=f"C{number + 2}", alpha=0.15,
                         label=label if joint == 0 else None)
        axes.set_title(joint_names[joint], fontsize="small")
        axes.set_ylabel("deg")
    for axes in grid[-1]:
        axes.set_xlabel("time (s)")
    if target is not None or spans:
        grid.flat[0].legend(fontsize="x-small")
    if title is not None:
        figure.suptitle(title)
    return _save(figure, path)


def _validate_traces(
    times: np.ndarray,
    angles: np.ndarray,
    joint_names: Sequence[str],
    reference: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Check joint-trace inputs against each other and return them as float arrays."""
    measured = np.asarray(angles, dtype=float)
    if measured.ndim != 2 or measured.shape[0] < 1 or measured.shape[1] < 1:
        raise ValueError(f"angles must have shape (T, n_joints), got shape {measured.shape}")
    t = np.asarray(times, dtype=float)
    if t.shape != (measured.shape[0],):
        raise ValueError(f"times must have shape ({measured.shape[0]},), got shape {t.shape}")
    if len(joint_names) != measured.shape[1]:
        raise ValueError(
            f"joint_names must have {measured.shape[1]} entries (one per angle column), "
            f"got {len(joint_names)}"
        )
    if reference is None:
        return t, measured, None
    target = np.asarray(reference, dtype=float)
    if target.shape != measured.shape:
        raise ValueError(
            f"reference must have the shape of angles {measured.shape}, got {target.shape}"
        )
    return t, measured, target


def _length_unit(extent_m: float) -> tuple[float, str]:
    """Return the scale factor and unit label for drawing lengths of this extent."""
    return (1000.0, "mm") if extent_m < _SMALL_PATH_M else (1.0, "m")


def plot_com_path(
    com: np.ndarray,
    *,
    ax: Axes | None = None,
    path: str | PathLike[str] | None = None,
) -> Figure:
    """Plot the body's xy path seen from above, marking start and end.

    Units are chosen from the path's extent: millimetres below 1 m, metres otherwise; the
    axis labels name them. Axes have equal aspect so turns are not distorted.

    Args:
        com: Float array ``(T, 3)`` (or ``(T, 2)``), body position in metres.
        ax: Axes to draw into; a new figure if None.
        path: If given, the figure is saved there.

    Returns:
        The figure.

    Raises:
        ValueError: If ``com`` is not ``(T, 2)`` or ``(T, 3)`` with T >= 1, or not finite.
    """
    positions = np.asarray(com, dtype=float)
    if positions.ndim != 2 or positions.shape[1] not in (2, 3) or positions.shape[0] < 1:
        raise ValueError(f"com must have shape (T, 3) or (T, 2), got shape {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("com must contain only finite values")
    xy = positions[:, :2]
    scale, unit = _length_unit(float(np.max(np.ptp(xy, axis=0))))
    xy = xy * scale
    axes = _axes_or_new(ax, figsize=(5.0, 5.0))
    axes.plot(xy[:, 0], xy[:, 1], color="C0")
    axes.plot(*xy[0], "o", color="C2", label="start")
    axes.plot(*xy[-1], "s", color="C3", label="end")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel(f"x ({unit})")
    axes.set_ylabel(f"y ({unit})")
    axes.legend(fontsize="small")
    return _save(axes.figure, path)


def plot_attitude(
    times: np.ndarray,
    rpy: np.ndarray,
    *,
    path: str | PathLike[str] | None = None,
) -> Figure:
    """Plot roll, pitch and yaw in degrees on three stacked panels sharing the time axis.

    Separate panels because yaw usually spans far more than roll and pitch.

    Args:
        times: Sample times in seconds, ``(T,)``.
        rpy: Roll, pitch, yaw in radians, ``(T, 3)`` (see ``gait.roll_pitch_yaw``).
        path: If given, the figure is saved there.

    Returns:
        The figure.

    Raises:
        ValueError: If ``rpy`` is not ``(T, 3)`` or ``times`` not ``(T,)``.
    """
    angles = np.asarray(rpy, dtype=float)
    if angles.ndim != 2 or angles.shape[1] != 3 or angles.shape[0] < 1:
        raise ValueError(f"rpy must have shape (T, 3), got shape {angles.shape}")
    t = np.asarray(times, dtype=float)
    if t.shape != (angles.shape[0],):
        raise ValueError(f"times must have shape ({angles.shape[0]},), got shape {t.shape}")
    figure = Figure(figsize=(7.0, 5.0), layout="constrained")
    grid = figure.subplots(3, 1, sharex=True)
    for axes, series, name in zip(grid, angles.T, ("roll", "pitch", "yaw"), strict=True):
        axes.plot(t, np.degrees(series), color="C0")
        axes.set_ylabel(f"{name} (deg)")
    grid[-1].set_xlabel("time (s)")
    return _save(figure, path)


def plot_load_and_strain(
    times: np.ndarray,
    load: np.ndarray,
    strain: np.ndarray,
    leg_names: Sequence[str],
    *,
    path: str | PathLike[str] | None = None,
) -> Figure:
    """Each leg's load (left axis) and the strain sensor's output (right axis) over time.

    Args:
        times: Sample times, s, shape ``(T,)``.
        load: Load on each leg, N m, ``(T, n_legs)``.
        strain: Strain-sensor output of each leg, mV, ``(T, n_legs)``.
        leg_names: One name per leg (one panel each, top to bottom).
        path: If given, the figure is saved there.

    Returns:
        The figure: both traces of every panel are in the legend (on the first panel),
        and every axis, left and right, is labelled.
    """
    t = np.asarray(times, dtype=float)
    load, strain = np.asarray(load, dtype=float), np.asarray(strain, dtype=float)
    n_legs = len(leg_names)
    expected = (t.shape[0], n_legs)
    for name, series in (("load", load), ("strain", strain)):
        if series.shape != expected:
            raise ValueError(f"{name} has shape {series.shape}; expected {expected} "
                             "(one column per leg, one row per time)")
    figure = Figure(figsize=(10.0, 1.7 * n_legs), layout="constrained")
    axes = figure.subplots(n_legs, 1, sharex=True, squeeze=False)[:, 0]
    for leg, (ax, name) in enumerate(zip(axes, leg_names, strict=True)):
        (load_line,) = ax.plot(t, load[:, leg], color="tab:blue", label="load u (N m)")
        twin = ax.twinx()
        (strain_line,) = twin.plot(t, strain[:, leg], color="tab:red", label="strain y (mV)")
        ax.set_ylabel(f"{name}\nload u (N m)", color="tab:blue")
        twin.set_ylabel("strain y (mV)", color="tab:red")
        if leg == 0:  # one key for all panels, on the twin so that no trace covers it
            twin.legend(handles=[load_line, strain_line], loc="upper left", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    return _save(figure, path)
