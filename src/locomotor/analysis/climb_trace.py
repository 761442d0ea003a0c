"""A climbing trial's trace: time, phase, centre of mass, every foot and every joint angle.

:func:`trace_recorder` is an ``on_step`` of :meth:`~locomotor.learn.climb_trial.ClimbTrial.run`
that appends one row per control step; :meth:`ClimbTrace.of_rows` names the rows' columns
by the body's legs and joints, so that the figures (:mod:`locomotor.analysis.climb_plots`)
read a foot or a joint by its name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # annotations only: a trace is plain arrays
    import mujoco

    from locomotor.learn.climb_trial import ClimbTrial

OnStep = Callable[["mujoco.MjData", Any], None]


@dataclass(frozen=True)
class ClimbTrace:
    """A trial's signals, one row per control step, read by name.

    Attributes:
        table: The rows (:func:`trace_recorder`'s), ``(T, 5 + 3 legs + joints)``.
        leg_names: The body's legs, in the feet's order.
        joint_names: The body's actuated joints (``<leg>_<joint>``), in the angles' order.
    """

    table: np.ndarray
    leg_names: tuple[str, ...]
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        width = 5 + 3 * len(self.leg_names) + len(self.joint_names)
        if self.table.ndim != 2 or self.table.shape[1] != width:
            raise ValueError(f"rows of {self.table.shape[-1]} values: expected {width} for "
                             f"{len(self.leg_names)} legs and {len(self.joint_names)} joints")

    @classmethod
    def of_rows(cls, rows: Sequence[np.ndarray], leg_names: Sequence[str],
                joint_names: Sequence[str]) -> ClimbTrace:
        """The trace of :func:`trace_recorder`'s rows (none: an empty trace).

        Raises:
            ValueError: A row's length does not fit the legs and joints named.
        """
        width = 5 + 3 * len(leg_names) + len(joint_names)
        table = np.array(rows, dtype=float).reshape(len(rows), -1) if len(rows) \
            else np.zeros((0, width))
        return cls(table, tuple(leg_names), tuple(joint_names))

    @property
    def time(self) -> np.ndarray:
        """Simulated time, ``(T,)``, s."""
        return self.table[:, 0]

    @property
    def phase(self) -> np.ndarray:
        """The climbing phase (plus 4 per stair climbed before), ``(T,)``."""
        return self.table[:, 1]

    @property
    def com(self) -> np.ndarray:
        """Centre of mass, ``(T, 3)``, m."""
        return self.table[:, 2:5]

    @property
    def joints(self) -> np.ndarray:
        """Every actuated joint's angle, ``(T, joints)``, rad, in ``joint_names`` order."""
        return self.table[:, 5 + 3 * len(self.leg_names):]

    def foot(self, leg: str) -> np.ndarray:
        """``(T, 3)`` positions of ``leg``'s foot, m."""
        first = 5 + 3 * self.leg_names.index(leg)
        return self.table[:, first:first + 3]

    def joint(self, name: str) -> np.ndarray:
        """``(T,)`` angles of the joint ``name``, rad."""
        return self.joints[:, self.joint_names.index(name)]


def trace_recorder(trial: ClimbTrial, rows: list[np.ndarray], phase_offset: int = 0) -> OnStep:
    """An ``on_step`` that appends one row per control step to ``rows``.

    A row is: time, phase (plus ``phase_offset``, e.g. 4 per stair climbed), the centre of
    mass (3, m), every foot of the body's legs (3 each, m) and every joint angle (rad);
    :meth:`ClimbTrace.of_rows` reads them back by name.
    """
    loop, sensor = trial.loop, trial.sensor
    legs = loop.index.leg_names

    def on_step(data: mujoco.MjData, phase: Any) -> None:
        feet = [sensor.foot_position(data, leg) for leg in legs]
        com = data.subtree_com[loop.index.root_body] * loop.units.length
        rows.append(np.concatenate([[data.time, phase_offset + phase], com, *feet,
                                    data.qpos[loop.index.joint_qpos]]))

    return on_step


def trial_trace(trial: ClimbTrial, rows: Sequence[np.ndarray]) -> ClimbTrace:
    """The trace of the rows :func:`trace_recorder` recorded of ``trial``."""
    index = trial.loop.index
    return ClimbTrace.of_rows(rows, index.leg_names, index.joint_names)
