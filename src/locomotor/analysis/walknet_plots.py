"""Figures of Walknet walks: one walk's gait and phases, and the rules and attitude comparisons.

Each figure reads a walk's recording and the leg networks' event log; leg names come from
the recording.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from locomotor.analysis.gait import debounce_contacts, roll_pitch_yaw
from locomotor.analysis.walknet_compare_metrics import tcs_over_time
from locomotor.control.walknet.analysis import phase_series, tripod_error

if TYPE_CHECKING:  # annotations only
    from locomotor.sim.recorder import Recording

Events = Sequence[tuple[float, int, int]]


def write_walk_plots(
    rec: Recording, events: Events, out_dir: Path, *, record_dt: float, period_s: float,
    title: str,
) -> list[str]:
    """Stepping diagram of the last 10 cycles, attitude and the legs' phases; the file names.

    Args:
        rec: The walk's recording.
        events: The leg networks' event log.
        out_dir: Folder the PNGs go into.
        record_dt: Recording interval, s.
        period_s: Reference step cycle, s (contacts are debounced over 6% of it).
        title: Title of the stepping diagram (before ``, last 10 cycles``).
    """
    import matplotlib.pyplot as plt

    from locomotor.analysis.plots import plot_attitude, plot_stepping_diagram

    if len(rec) < 2:
        return []
    contacts = debounce_contacts(rec.foot_contact, max(1, round(0.06 * period_s / record_dt)))
    last = slice(max(0, len(rec) - round(10 * period_s / record_dt)), None)
    plot_stepping_diagram(contacts[last], record_dt, rec.leg_names,
                          title=f"{title}, last 10 cycles",
                          path=out_dir / "stepping_diagram.png", t0=float(rec.time[last][0]))
    plot_attitude(rec.time, roll_pitch_yaw(rec.body_quat), path=out_dir / "attitude.png")
    times, phases = phase_series(list(events), 0.0)
    figure, ax = plt.subplots(figsize=(8, 3.5))
    for leg in range(1, len(rec.leg_names)):
        ax.plot(times, phases[:, leg], ".-", label=rec.leg_names[leg])
    ax.set(xlabel="time (s)", ylabel=f"stance onset phase vs {rec.leg_names[0]} (cycles)",
           ylim=(-0.05, 1.05))
    ax.legend(ncol=5, fontsize=8)
    figure.tight_layout()
    figure.savefig(out_dir / "leg_phases.png", dpi=100)
    plt.close(figure)
    return ["stepping_diagram.png", "attitude.png", "leg_phases.png"]


def plot_rules(
    walks: Mapping[str, tuple[Recording, Events]], path: Path, *, record_dt: float,
    period_s: float, window_s: float,
) -> None:
    """Rules off and on side by side: stepping diagrams, phase error from a tripod, TCS.

    Args:
        walks: ``{"off": (recording, events), "on": (...)}``, one column each.
        path: The PNG to write.
        record_dt: Recording interval, s.
        period_s: Reference step cycle, s.
        window_s: Window of the TCS-over-time curve, s.
    """
    import matplotlib.pyplot as plt

    from locomotor.analysis.plots import plot_stepping_diagram

    figure, axes = plt.subplots(2, len(walks), figsize=(13, 7),
                                gridspec_kw={"height_ratios": [1, 1]}, squeeze=False)
    for column, (name, (rec, events)) in enumerate(walks.items()):
        contacts = debounce_contacts(rec.foot_contact, max(1, round(0.06 * period_s / record_dt)))
        # The last ten cycles: by then the unruled tripod has drifted apart.
        first = slice(max(0, len(rec) - round(10 * period_s / record_dt)), None)
        plot_stepping_diagram(contacts[first], record_dt, rec.leg_names, ax=axes[0, column],
                              title=f"rules {name}: last 10 cycles")
        times, phases = phase_series(list(events), 0.0)
        error = np.nanmax(tripod_error(phases), axis=1)
        centres, tcs = tcs_over_time(contacts, record_dt, window_s)
        ax = axes[1, column]
        ax.plot(times, error, lw=1, label="largest leg phase error from a tripod (cycles)")
        ax.plot(centres, tcs, "o-", label=f"TCS per {window_s:g} s")
        ax.set(xlabel="time (s)", ylim=(-0.02, 1.02))
        ax.legend(fontsize=8, loc="center right")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def plot_attitude_comparison(recordings: Mapping[str, Recording], path: Path) -> None:
    """Roll, pitch and yaw of attitude control off and on, side by side, on uneven terrain.

    Args:
        recordings: ``{"off": recording, "on": recording}``, one column each.
        path: The PNG to write.
    """
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, len(recordings), figsize=(12, 7), sharex=True,
                                sharey="row", squeeze=False)
    for column, (name, rec) in enumerate(recordings.items()):
        rpy = np.degrees(roll_pitch_yaw(rec.body_quat))
        for row, angle in enumerate(("roll", "pitch", "yaw")):
            axes[row, column].plot(rec.time, rpy[:, row], lw=0.8)
            axes[row, column].set_ylabel(f"{angle} (deg)")
        axes[0, column].set_title(f"attitude control {name}, uneven terrain")
        axes[2, column].set_xlabel("time (s)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
