"""Figures of a walk of the SNS walker: stepping, path, joint traces, load and strain.

The walker's signals are read by name (``load``, ``strain``), its legs and joints from the
recording.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from locomotor.analysis.gait import debounce_contacts
from locomotor.analysis.legs import joint_column, leg_joint_names

if TYPE_CHECKING:  # annotations only
    from locomotor.sim.recorder import Recording

# About five of the walker's step cycles (2.2 s each), the window the traces show.
LAST_S = 5 * 2.2


def write_walk_plots(rec: Recording, out_dir: Path, record_dt: float) -> list[str]:
    """Stepping diagram, joint traces per leg, load and strain per leg, path; the file names.

    Args:
        rec: The walk's recording.
        out_dir: Folder the PNGs go into.
        record_dt: Recording interval, s.
    """
    from locomotor.analysis.plots import (
        plot_com_path,
        plot_load_and_strain,
        plot_stepping_diagram,
    )

    if len(rec) < 2:
        return []
    last = slice(max(0, len(rec) - round(LAST_S / record_dt)), None)
    contacts = debounce_contacts(rec.foot_contact, max(1, round(0.1 / record_dt)))
    plot_stepping_diagram(contacts[last], record_dt, rec.leg_names,
                          title="sns walker, last 5 cycles",
                          path=out_dir / "stepping_diagram.png", t0=float(rec.time[last][0]))
    plot_com_path(rec.body_pos, path=out_dir / "com_path.png")
    plot_joint_grid(rec, last, out_dir / "joint_traces.png")
    plot_load_and_strain(rec.time[last], rec.signal("load")[last], rec.signal("strain")[last],
                         rec.leg_names, path=out_dir / "load_and_strain.png")
    return ["stepping_diagram.png", "com_path.png", "joint_traces.png", "load_and_strain.png"]


def plot_joint_grid(rec: Recording, rows: slice, path: Path) -> None:
    """Every joint's angle over ``rows`` of the recording: a joint a row, a leg a column."""
    import matplotlib.pyplot as plt

    legs, joints = rec.leg_names, leg_joint_names(rec)
    t = rec.time[rows]
    figure, axes = plt.subplots(len(joints), len(legs), figsize=(16, 7), sharex=True,
                                squeeze=False)
    for column, leg in enumerate(legs):
        for row, joint in enumerate(joints):
            ax = axes[row, column]
            ax.plot(t, np.degrees(rec.joint_pos[rows, joint_column(rec, leg, joint)]), lw=1)
            ax.set_title(f"{leg} {joint}", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
