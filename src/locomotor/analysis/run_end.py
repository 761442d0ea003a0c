"""Metrics every run's report ends with: its compile time, whether it was stopped, its notes.

A metrics class takes :class:`RunEndMetrics` as a base; ``evaluate`` says whether Ctrl-C
stopped the run, and the report fills the rest (``metrics.ended(**run_ending(notes))``
with :func:`locomotor.experiments.output.run_ending`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Self

from locomotor.metrics import Metrics, metric


@dataclass(frozen=True, kw_only=True)
class RunEndMetrics(Metrics):
    """How the run ended and what was noted of it.

    Attributes:
        compile_seconds: Numba compile time during the run (left out of its wall time);
            None until the report measures it.
        interrupted: Whether Ctrl-C stopped the run (its metrics are then those of the
            part that was recorded).
        notes: What the run notes of itself, e.g. why no video was written.
    """

    compile_seconds: float | None = metric(None, unit="s")
    interrupted: bool = metric(False)
    notes: tuple[str, ...] = metric(())

    def ended(self, compile_seconds: float, interrupted: bool, notes: Sequence[str]) -> Self:
        """These metrics with how the run ended, as its report measures it."""
        return dataclasses.replace(self, compile_seconds=compile_seconds,
                                   interrupted=interrupted, notes=tuple(notes))
