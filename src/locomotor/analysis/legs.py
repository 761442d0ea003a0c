"""The legs and joints a recording names, so that an analysis needs no body's constants."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    from locomotor.sim.recorder import Recording


def leg_joint_names(rec: Recording) -> tuple[str, ...]:
    """The joints of one leg, as the recording names them after the leg (``ThC`` ...).

    Joint columns are named ``<leg>_<joint>``; the first leg's give the names.
    """
    first = f"{rec.leg_names[0]}_"
    return tuple(name.removeprefix(first) for name in rec.joint_names if name.startswith(first))


def joint_column(rec: Recording, leg: str, joint: str) -> int:
    """The column of ``leg``'s ``joint`` in the recording's joint arrays.

    Raises:
        KeyError: The recording has no such joint; the message lists its joints.
    """
    name = f"{leg}_{joint}"
    if name not in rec.joint_names:
        raise KeyError(f"joint {name!r}: the recording has {', '.join(rec.joint_names)}")
    return rec.joint_names.index(name)
