"""Flexor motor-neuron command protocols: one brief, sparse brief and one tonic command.

The stimuli of the Drosophibot paper's figure 5 (section 5.1), as MN voltages above rest, one
row per control step: column 0 the extensor MN (silent throughout), column 1 the flexor MN,
at ``command_mv`` during a command and 0 otherwise:

* ``brief``: one command of ``brief_pulse_s``;
* ``sparse``: ``sparse_pulses`` commands of ``sparse_pulse_s``, onsets ``sparse_interval_s``
  apart;
* ``tonic``: one command of ``tonic_s``.

Each protocol starts with ``onset_s`` of silence and ends ``settle_s`` after its last command.
Durations are rounded to whole control steps, a command to at least one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locomotor.parameters import check_fields, param

__all__ = ["PROTOCOLS", "FlexProtocolParams", "Window"]

PROTOCOLS = ("brief", "sparse", "tonic")
"""The three stimulus protocols of figure 5, in order."""

Window = tuple[int, int]
"""A command's control steps: ``(first_step, end_step)``, the end exclusive."""


def _steps(seconds: float, dt: float) -> int:
    return max(1, round(seconds / dt))


@dataclass(frozen=True)
class FlexProtocolParams:
    """Timing and strength of the flexor commands.

    Attributes:
        command_mv: Flexor MN voltage during a command, mV (at most the decoder's range R).
        onset_s: Quiet time before the first command, s.
        brief_pulse_s: Duration of the brief command (a), s (at least one control step).
        sparse_pulse_s: Duration of each sparse command (b), s (at least one control step).
        sparse_pulses: Number of sparse commands.
        sparse_interval_s: Onset-to-onset interval of the sparse commands, s (longer than a
            sparse command by at least half a control step: a gap between commands).
        tonic_s: Duration of the tonic command (c), s (at least one control step).
        settle_s: Time recorded after the last command of each protocol, s.
    """

    command_mv: float = param(20.0, unit="mV", low=0.0, low_open=True)
    onset_s: float = param(0.5, unit="s", low=0.0)
    brief_pulse_s: float = param(0.075, unit="s", low=0.0, low_open=True)
    sparse_pulse_s: float = param(0.075, unit="s", low=0.0, low_open=True)
    sparse_pulses: int = param(4, low=2, integer=True)
    sparse_interval_s: float = param(0.4, unit="s", low=0.0, low_open=True)
    tonic_s: float = param(1.5, unit="s", low=0.0, low_open=True)
    settle_s: float = param(20.0, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    def check_steps(self, control_dt: float) -> None:
        """Refuse a command shorter than a control step, or sparse commands with no gap.

        Args:
            control_dt: The control step the voltages are sampled at, s.

        Raises:
            ValueError: Naming the field, its value and the bound it misses.
        """
        for name in ("brief_pulse_s", "sparse_pulse_s", "tonic_s"):
            value = getattr(self, name)
            if value < control_dt * (1.0 - 1e-9):
                raise ValueError(f"{name} = {value!r}: expected at least one control step, "
                                 f">= {control_dt!r} s")
        if not self.sparse_interval_s > self.sparse_pulse_s + 0.5 * control_dt:
            raise ValueError(
                f"sparse_interval_s = {self.sparse_interval_s!r}: expected an onset-to-onset "
                f"interval > sparse_pulse_s = {self.sparse_pulse_s!r} s (a gap between pulses)"
            )

    def windows(self, protocol: str, control_dt: float) -> list[Window]:
        """The command windows of ``protocol`` in control steps of ``control_dt`` seconds.

        Raises:
            ValueError: On an unknown protocol.
        """
        onset = round(self.onset_s / control_dt)
        if protocol == "brief":
            return [(onset, onset + _steps(self.brief_pulse_s, control_dt))]
        if protocol == "sparse":
            interval = round(self.sparse_interval_s / control_dt)
            length = _steps(self.sparse_pulse_s, control_dt)
            return [(onset + i * interval, onset + i * interval + length)
                    for i in range(self.sparse_pulses)]
        if protocol == "tonic":
            return [(onset, onset + _steps(self.tonic_s, control_dt))]
        raise ValueError(f"protocol = {protocol!r}: expected one of {list(PROTOCOLS)}")

    def voltages(self, protocol: str, control_dt: float) -> tuple[np.ndarray, list[Window]]:
        """The MN voltages of ``protocol``, one row per control step, and its command windows.

        Args:
            protocol: One of :data:`PROTOCOLS`.
            control_dt: Control step, s.

        Returns:
            ``(voltage_mv, windows)``: (n_steps, 2) voltages (column 0 extensor, always 0;
            column 1 flexor) and the commands' windows.

        Raises:
            ValueError: On an unknown protocol.
        """
        windows = self.windows(protocol, control_dt)
        n_steps = windows[-1][1] + _steps(self.settle_s, control_dt)
        voltage = np.zeros((n_steps, 2))
        for first, end in windows:
            voltage[first:end, 1] = self.command_mv
        return voltage, windows
