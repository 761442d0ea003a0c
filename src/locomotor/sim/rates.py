"""The rates of a closed-loop run: physics, control and recording, and a controller's neural step.

A neural controller integrates its network in a whole number of neural steps per control
step; a neural step that does not divide the control step is refused (it would silently
advance the network by more or less time than the body moves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from locomotor.parameters import check_fields, param


def _ratio(name: str, value: float, base_name: str, base: float) -> int:
    ratio = value / base
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-6 * max(1.0, ratio):
        below = max(1, math.floor(ratio))
        raise ValueError(
            f"{name} = {value!r}: expected a whole multiple of {base_name} = {base!r} s "
            f"(the nearest are {below * base:.6g} and {(below + 1) * base:.6g})"
        )
    return count


@dataclass(frozen=True)
class Rates:
    """Physics step, control step and recording interval, in seconds.

    The control step is a whole number of physics steps, and the recording
    interval a whole number of control steps; anything else is refused before
    a model is built.

    Attributes:
        physics_dt: MuJoCo time step, s.
        control_dt: Controller update interval, s.
        record_dt: Recorder sampling interval, s.
    """

    physics_dt: float = param(unit="s", low=0.0, low_open=True)
    control_dt: float = param(unit="s", low=0.0, low_open=True)
    record_dt: float = param(unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        for name in ("physics_dt", "control_dt", "record_dt"):
            if getattr(self, name) is None:  # check_fields lets None through (optional fields)
                raise ValueError(f"{name} = None: expected a finite number > 0 s")
        check_fields(self)
        _ratio("control_dt", self.control_dt, "physics_dt", self.physics_dt)
        _ratio("record_dt", self.record_dt, "control_dt", self.control_dt)

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return _ratio("control_dt", self.control_dt, "physics_dt", self.physics_dt)

    @property
    def record_every(self) -> int:
        """Control steps per recorded sample."""
        return _ratio("record_dt", self.record_dt, "control_dt", self.control_dt)

    def neural_substeps(self, neural_dt_ms: float, name: str = "neural_dt_ms") -> int:
        """Neural steps per control step for a neural step of ``neural_dt_ms`` (checked)."""
        return neural_substeps(self.control_dt, neural_dt_ms, name)

    def control_steps(self, duration: float) -> int:
        """Number of control steps in ``duration`` seconds (refuses a non-positive duration)."""
        if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration = {duration!r}: expected a finite number of seconds > 0")
        return max(1, round(duration / self.control_dt))


def neural_substeps(control_dt: float, neural_dt_ms: float, name: str = "neural_dt_ms") -> int:
    """Neural steps of ``neural_dt_ms`` in one control step of ``control_dt`` seconds.

    Raises:
        ValueError: When the neural step is not positive or does not divide the control
            step into a whole number of steps; the message names ``name`` and the nearest
            neural steps that do.
    """
    if not (isinstance(neural_dt_ms, int | float) and math.isfinite(neural_dt_ms)
            and neural_dt_ms > 0):
        raise ValueError(f"{name} = {neural_dt_ms!r}: expected a finite number > 0 ms")
    control_ms = control_dt * 1e3
    ratio = control_ms / neural_dt_ms
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-6 * max(1.0, ratio):
        finer = max(1, math.floor(ratio)) + 1
        coarser = max(1, math.floor(ratio))
        raise ValueError(
            f"{name} = {neural_dt_ms!r}: expected a whole fraction of the control step, "
            f"{control_ms:g} ms (the nearest are {control_ms / finer:.6g} and "
            f"{control_ms / coarser:.6g} ms)"
        )
    return count
