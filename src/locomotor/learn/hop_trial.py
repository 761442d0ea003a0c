"""One hopping trial over rough terrain: a frequency per leg step, until the goal or a failure.

Leg step 0 runs from the start to the first touchdown; leg step i from touchdown i to
touchdown i + 1, at its own hip frequency, chosen when it begins (a fixed sequence, or a
learner's choice at each touchdown). A leg step succeeds when it ends in a touchdown at
least ``min_stride`` ahead of the one before (step 0, the take-off from standing, only
needs to land), within ``max_step_s``, with no part of the
body but the foot touching the ground or a block. The first step that does not is the
*failed step*; a trial also ends once ``goal_steps`` steps have succeeded. The hopper's
final distance is the trunk's position at its last touchdown.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from locomotor.bodies.hopper import HopperSpec
from locomotor.control.hip_oscillator import HipOscillator
from locomotor.sim.loop import ClosedLoop, legged_loop
from locomotor.sim.model import BodyModel, build_body_model
from locomotor.sim.rates import Rates
from locomotor.worlds.blocks import BlockTerrain

DEFAULT_FREQUENCIES = tuple(round(2.50 + 0.05 * k, 2) for k in range(16))
"""The frequency set, Hz: 2.50 to 3.25 in steps of 0.05, across the hopper's regimes."""

DEFAULT_AMPLITUDE = 0.52
"""Hip amplitude A of the hopping experiments, rad."""

DEFAULT_OFFSET = -0.05
"""Hip offset B of the hopping experiments, rad."""

Chooser = Callable[[int], float]
"""The frequency (Hz) of leg step ``i``, asked for when the step begins."""

OnStep = Callable[[mujoco.MjData], None]
"""Called with the simulation's data after every control step."""


@dataclass(frozen=True)
class StepOutcome:
    """How one leg step ended.

    Attributes:
        step: Its index.
        success: Whether it landed far enough ahead, in time, on the foot alone.
        failure: Why not (``"body contact"``, ``"short stride"``, ``"no touchdown"``), or None.
        x: Trunk position at its touchdown, m (None if it failed before one).
        time: When it ended, s.
    """

    step: int
    success: bool
    failure: str | None
    x: float | None
    time: float


@dataclass(frozen=True)
class HopTrialResult:
    """How a trial went.

    Attributes:
        steps: Leg steps that succeeded (the trial's score).
        failed_step: Index of the step that failed, or None (the goal was reached).
        failure: Why it failed (``"body contact"``, ``"short stride"``, ``"no touchdown"``),
            or None.
        distance: Trunk position at the last touchdown (the start if none), m.
        frequencies: Hip frequency of each step begun, Hz.
        touchdown_x: Trunk position at each touchdown, m.
        touchdown_time: Time of each touchdown, s.
        sim_seconds: Simulated time, s.
    """

    steps: int
    failed_step: int | None
    failure: str | None
    distance: float
    frequencies: tuple[float, ...]
    touchdown_x: tuple[float, ...]
    touchdown_time: tuple[float, ...]
    sim_seconds: float


class HopTrial:
    """A hopper on a terrain, built once and run for as many trials as asked.

    Args:
        body: The hopper.
        terrain: The blocks.
        amplitude: Hip amplitude A, rad.
        offset: Hip offset B, rad.
        goal_steps: Successful leg steps that end a trial as a success.
        control_dt: Control step, s.
        min_stride: Least forward travel of a successful step, m.
        max_step_s: Longest a step may last before it fails, s.
    """

    def __init__(self, body: HopperSpec, terrain: BlockTerrain, amplitude: float,
                 offset: float, goal_steps: int = 12, control_dt: float = 0.01,
                 min_stride: float = 0.02, max_step_s: float = 1.0) -> None:
        self.body, self.terrain = body, terrain
        self.goal_steps, self.min_stride, self.max_step_s = goal_steps, min_stride, max_step_s
        self.model: BodyModel = build_body_model(body, terrain)
        self.oscillator = HipOscillator(amplitude, offset, [1.0], drive=body.hip_drive)
        rates = Rates(body.physics_dt, control_dt, control_dt)
        self.loop: ClosedLoop = legged_loop(self.model, rates, self.oscillator)
        model = self.model.model
        foot = self.model.index.foot_geom
        world = model.body_rootid[model.geom_bodyid] == 0
        # Resolved once: every robot geom but the foot, and every world geom.
        self._body_geoms = np.flatnonzero(~world & ~np.isin(np.arange(model.ngeom), foot))
        self._world_geoms = np.flatnonzero(world)
        self._is_body = np.zeros(model.ngeom, dtype=bool)
        self._is_body[self._body_geoms] = True
        self._is_world = np.zeros(model.ngeom, dtype=bool)
        self._is_world[self._world_geoms] = True

    def body_contact(self, data: mujoco.MjData) -> bool:
        """Whether a part of the body other than the foot touches the world."""
        if data.ncon == 0:
            return False
        geom1, geom2 = data.contact.geom1[:data.ncon], data.contact.geom2[:data.ncon]
        return bool(np.any((self._is_body[geom1] & self._is_world[geom2])
                           | (self._is_body[geom2] & self._is_world[geom1])))

    def start(self) -> None:
        """Put the hopper at its start, standing, before leg step 0."""
        self.loop.reset(np.random.default_rng(0))  # nothing in the trial is random
        data = self.loop.data
        self.step_index = 0
        self.x_start = self.last_x = float(data.qpos[self.model.index.root_qpos])
        self.step_began = 0.0
        self.failure: str | None = None

    def hop(self, frequency: float, on_step: OnStep | None = None) -> StepOutcome:
        """Make leg step ``step_index`` at ``frequency`` (Hz): run until it lands or fails.

        Args:
            frequency: The step's hip frequency, Hz.
            on_step: Called with the data after every control step (a replay's frames).

        Raises:
            RuntimeError: The trial has ended (a failure), or the simulation went unstable.
        """
        if self.failure is not None:
            raise RuntimeError(f"HopTrial.hop(): step {self.step_index} failed "
                               f"({self.failure}); expected start() to begin a new trial")
        loop, oscillator, data = self.loop, self.oscillator, self.loop.data
        oscillator.set_frequency(frequency)
        x_at = self.model.index.root_qpos
        while True:
            before = oscillator.leg_step
            unstable = loop.step()
            if unstable is not None:
                raise RuntimeError(f"hop trial, step {self.step_index}: {unstable}")
            if on_step is not None:
                on_step(data)
            now = float(data.time)
            if self.body_contact(data):
                return self._fail("body contact", None, now)
            if oscillator.leg_step > before:  # a touchdown ends the step
                x = float(data.qpos[x_at])
                if self.step_index > 0 and x - self.last_x < self.min_stride:
                    return self._fail("short stride", x, now)
                outcome = StepOutcome(self.step_index, True, None, x, now)
                self.step_index += 1
                self.last_x, self.step_began = x, now
                return outcome
            if now - self.step_began > self.max_step_s:
                return self._fail("no touchdown", None, now)

    def _fail(self, why: str, x: float | None, now: float) -> StepOutcome:
        self.failure = why
        return StepOutcome(self.step_index, False, why, x, now)

    def run(self, frequencies: Sequence[float] | Chooser,
            on_step: OnStep | None = None) -> HopTrialResult:
        """Hop from the start until the goal or the first failed step.

        Args:
            frequencies: The frequency of each step (the last one held if the list is
                shorter than the trial), or a function of the step's index giving it.
            on_step: Called with the data after every control step.
        """
        choose = frequencies if callable(frequencies) else _from_list(frequencies)
        self.start()
        used, xs, times = [], [], []
        while self.failure is None and self.step_index < self.goal_steps:
            used.append(float(choose(self.step_index)))
            outcome = self.hop(used[-1], on_step)
            if outcome.x is not None:
                xs.append(outcome.x)
                times.append(outcome.time)
        return HopTrialResult(
            steps=self.step_index,
            failed_step=None if self.failure is None else self.step_index,
            failure=self.failure, distance=self.last_x - self.x_start,
            frequencies=tuple(used), touchdown_x=tuple(xs), touchdown_time=tuple(times),
            sim_seconds=float(self.loop.data.time))


def _from_list(frequencies: Sequence[float]) -> Chooser:
    values = tuple(frequencies)
    if not values or not all(isinstance(v, int | float) and math.isfinite(v) and v > 0
                             for v in values):
        raise ValueError(f"frequencies = {frequencies!r}: expected a non-empty list of "
                         "finite frequencies > 0 Hz")
    return lambda index: values[min(index, len(values) - 1)]
