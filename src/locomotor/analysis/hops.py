"""Hops of a one-legged hopper from its recording: landings and stride lengths.

A landing is the foot coming down through a small height above the ground below it
(``section_m``, 5 mm) after it has risen above ``rearm_m`` (10 mm): a section of the
hopper's motion that each hop crosses once. Its time and the trunk's position then are
interpolated between the two samples on either side of it. Placing landings at the first
sample in ground contact instead would be up to one control step (10 ms, about 10 mm of
travel) late by an amount that changes from hop to hop, and a brief toe tap before the
landing, seen in one sample and missed in the next hop's, moves it by a sample more:
either blurs a periodic gait. A stride is the trunk's forward travel from one landing to
the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locomotor.sim.recorder import Recording

SECTION_M = 5e-3
"""Foot height whose downward crossing marks a landing, m."""

REARM_M = 10e-3
"""Height the foot must rise above before the next landing counts, m."""


@dataclass(frozen=True)
class Landings:
    """The landings of a run.

    Attributes:
        sample: Index of the first sample at or below the section after each landing.
        time: Interpolated landing times, s.
        x: Interpolated trunk positions along the track, m.
    """

    sample: np.ndarray
    time: np.ndarray
    x: np.ndarray

    @property
    def strides(self) -> np.ndarray:
        """Forward travel from each landing to the next, m (negative: backward)."""
        return np.diff(self.x)

    def __len__(self) -> int:
        return len(self.time)


def landing_samples(clearance: np.ndarray, section_m: float = SECTION_M,
                    rearm_m: float = REARM_M) -> np.ndarray:
    """Indices of the samples where the foot has come down through ``section_m``.

    Args:
        clearance: The foot's height above the ground below it, m, per sample.
        section_m: The section's height, m.
        rearm_m: Height the foot must exceed between two landings, m (> ``section_m``).
    """
    if not 0 < section_m < rearm_m:
        raise ValueError(f"section_m = {section_m!r}, rearm_m = {rearm_m!r}: expected "
                         "0 < section_m < rearm_m")
    samples, armed = [], False
    for k, height in enumerate(np.asarray(clearance, dtype=float)):
        if height > rearm_m:
            armed = True
        elif armed and k > 0 and height <= section_m:
            samples.append(k)
            armed = False
    return np.asarray(samples, dtype=int)


def landings(recording: Recording, leg: int = 0, section_m: float = SECTION_M,
             rearm_m: float = REARM_M) -> Landings:
    """The landings of leg ``leg`` in ``recording`` (its foot clearance must be measured)."""
    clearance = recording.foot_clearance[:, leg]
    samples = landing_samples(clearance, section_m, rearm_m)
    above, below = clearance[samples - 1], clearance[samples]
    share = (above - section_m) / np.maximum(above - below, 1e-12)
    t0, t1 = recording.time[samples - 1], recording.time[samples]
    x0, x1 = recording.body_pos[samples - 1, 0], recording.body_pos[samples, 0]
    return Landings(samples, t0 + share * (t1 - t0), x0 + share * (x1 - x0))
