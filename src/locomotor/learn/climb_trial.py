"""One climbing trial: the walker approaches the step and each phase is searched with the RFG.

A trial (Arena et al. 2017, section 4) runs the CPG walker towards the step. When the
approach ends, each climbing phase in turn is *attempted*: the parameters of that phase
(:data:`~locomotor.learn.climbing.CLIMB_PARAMETERS`) move from their current values to
values drawn by the random function generator (or given by a memory), and the phase has
``attempt_cycles`` step cycles to reach its success event. Each attempt's outcome is an
*event*:

* a success is re-tested: the body and the CPG are put back where the phase started and
  the same parameter move is replayed; only a repeated success counts, and the phase's
  reward is ``1 / (1 + E)``, ``E`` the energy index (the summed range of motion, rad, of
  the joints the phase's parameters drive during the attempt);
* a failure puts the body back at the phase's start and the next attempt draws anew.

When a phase succeeds its parameters move back to the walking values and the next phase
starts from where the body is. The trial ends when phase 3 succeeds (a climb) or after
``max_events`` events (a time-out: its parameters are discarded). Every random draw comes
from the trial's generator, so a seed gives the trial bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from locomotor.control.cpg_walker import CpgWalker
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase, ClimbSensor
from locomotor.learn.rfg import RandomFunctionGenerator, apply_parameters, parameter_values
from locomotor.sim.loop import ClosedLoop, check_stability

__all__ = ["ClimbEvent", "ClimbTrial", "TrialConfig", "TrialResult"]

Chooser = Callable[[ClimbPhase, RandomFunctionGenerator], np.ndarray]
"""Picks a phase's target values: the RFG's draw, or a memory's output."""


@dataclass(frozen=True)
class TrialConfig:
    """How a trial runs.

    Attributes:
        period_s: The walker's step cycle, s.
        attempt_cycles: Step cycles an attempt has to reach its phase's event.
        transition_cycles: Step cycles a parameter move takes (the RFG's half cosine).
        approach_s: Longest approach before a trial gives up, s.
        max_events: Events after which a trial times out (the paper's 15).
        retest: Re-test every success from the phase's start before accepting it.
    """

    period_s: float
    attempt_cycles: float = 4.0
    transition_cycles: float = 0.5
    approach_s: float = 3.0
    max_events: int = 15
    retest: bool = True

    def __post_init__(self) -> None:
        for name in ("period_s", "attempt_cycles", "transition_cycles", "approach_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: expected a number > 0")
        if not (isinstance(self.max_events, int) and self.max_events >= 1):
            raise ValueError(f"max_events = {self.max_events!r}: expected an integer >= 1")


@dataclass(frozen=True)
class ClimbEvent:
    """One attempt's outcome.

    Attributes:
        time: Simulated time at the end of the attempt, s.
        phase: The phase attempted (1, 2 or 3).
        success: Whether it reached the phase's event (after the re-test, if any).
        values: The phase's target parameter values, rad.
        energy: Summed range of motion of the phase's joints during the attempt, rad.
        reward: ``1 / (1 + energy)`` for a success, 0 for a failure.
        com_past_edge: The centre of mass's distance past the step's edge at the end, m.
    """

    time: float
    phase: int
    success: bool
    values: tuple[float, ...]
    energy: float
    reward: float
    com_past_edge: float


@dataclass
class TrialResult:
    """A trial's events and outcome.

    Attributes:
        events: Every event, in order.
        climbed: Whether phase 3 succeeded.
        reached: The furthest phase reached (a :class:`ClimbPhase` value).
        accepted: Per successful phase, the accepted target values.
        cumulative_reward: Sum of the accepted phases' rewards (0 unless climbed).
        sim_seconds: Simulated time the trial took, s (re-runs included).
        unstable: The instability that ended it, or None.
    """

    events: list[ClimbEvent] = field(default_factory=list)
    climbed: bool = False
    reached: int = 0
    accepted: dict[int, tuple[float, ...]] = field(default_factory=dict)
    cumulative_reward: float = 0.0
    sim_seconds: float = 0.0
    unstable: str | None = None


class _Snapshot:
    """The body's and the CPG's state at a phase's start, to put them back."""

    def __init__(self, data: mujoco.MjData, walker: CpgWalker) -> None:
        self.qpos, self.qvel = data.qpos.copy(), data.qvel.copy()
        self.act, self.ctrl = data.act.copy(), data.ctrl.copy()
        self.warm = data.qacc_warmstart.copy()
        self.time = data.time
        self.cpg = walker.state.copy()
        self.bias, self.gain = walker.bias.copy(), walker.gain.copy()

    def restore(self, model: mujoco.MjModel, data: mujoco.MjData, walker: CpgWalker) -> None:
        data.qpos[:], data.qvel[:], data.act[:], data.ctrl[:] = (
            self.qpos, self.qvel, self.act, self.ctrl)
        data.qacc_warmstart[:] = self.warm
        data.time = self.time
        walker.state[:] = self.cpg
        walker.bias[:], walker.gain[:] = self.bias, self.gain
        mujoco.mj_forward(model, data)


class ClimbTrial:
    """Runs trials of one walker facing one step (the loop's controller must be a CpgWalker)."""

    def __init__(self, loop: ClosedLoop, sensor: ClimbSensor, config: TrialConfig) -> None:
        if not isinstance(loop.controller, CpgWalker):
            raise ValueError(f"loop.controller: expected a CpgWalker, got {loop.controller!r}")
        self.loop, self.sensor, self.config = loop, sensor, config
        self.walker: CpgWalker = loop.controller
        # Joints each phase drives: the energy index sums their range of motion.
        index = loop.index
        self._joints = {
            phase: sorted({3 * leg + p._joint for p in params for leg in p._legs})
            for phase, params in CLIMB_PARAMETERS.items()
        }
        self._qpos = index.joint_qpos

    def run(self, rng: np.random.Generator, choose: Chooser | None = None,
            start_offset: float = 0.0,
            on_step: Callable[[mujoco.MjData, ClimbPhase], None] | None = None,
            reset: bool = True) -> TrialResult:
        """One trial from a reset drawn from ``rng``.

        Args:
            rng: The trial's generator (the CPG's initial state, then the RFG's draws).
            choose: Picks each attempt's target values; default the RFG's random draw.
            start_offset: Start position along the walking direction, m (+ nearer the step).
            on_step: Called after every control step with the data and the phase (e.g. to
                record trajectories); re-runs after a restore are reported too.
            reset: Start from a reset (default); False goes on from where the body and the
                CPG are (the next stair of a flight: ``start_offset`` is then ignored).

        Returns:
            The trial's events and outcome.
        """
        loop, walker, cfg = self.loop, self.walker, self.config
        model, data = loop.model, loop.data
        if reset:
            loop.reset(rng)
            data.qpos[loop.index.root_qpos] += start_offset / loop.units.length
            mujoco.mj_forward(model, data)
        choose = choose or (lambda phase, rfg: rfg.draw(data.time, rfg.start))
        result = TrialResult()
        phase = ClimbPhase.APPROACH
        window = cfg.attempt_cycles * cfg.period_s
        transition = cfg.transition_cycles * cfg.period_s
        nominal_bias, nominal_gain = walker.params.bias, walker.params.gain
        rfg: RandomFunctionGenerator | None = None
        returning: RandomFunctionGenerator | None = None
        snapshot: _Snapshot | None = None
        attempt_start, retesting = 0.0, False
        low = high = np.zeros(0)

        def start_attempt(replay: np.ndarray | None) -> np.ndarray:
            nonlocal attempt_start, low, high
            assert rfg is not None
            current = parameter_values(rfg.parameters, walker.bias, walker.gain)
            if replay is None:
                rfg.start = current
                target = choose(phase, rfg)
            else:
                target = replay
            rfg.move(data.time, current, target)
            attempt_start = data.time
            angles = data.qpos[self._qpos[self._joints[phase]]]
            low, high = angles.copy(), angles.copy()
            return target

        total = 0
        approach_limit = data.time + cfg.approach_s
        target = np.zeros(0)
        while True:
            unstable = self._control_step()
            total += 1
            if unstable is not None:
                result.unstable = str(unstable)
                break
            t = data.time
            if on_step is not None:
                on_step(data, phase)
            if returning is not None:
                apply_parameters(returning.parameters, returning.value(t), walker.bias,
                                 walker.gain)
            if phase == ClimbPhase.APPROACH:
                phase = self.sensor.phase(data, phase)
                if phase == ClimbPhase.FRONT_LEGS:
                    rfg = RandomFunctionGenerator(CLIMB_PARAMETERS[phase], transition, rng)
                    snapshot = _Snapshot(data, walker)
                    target = start_attempt(None)
                elif t > approach_limit:
                    break
                continue
            assert rfg is not None and snapshot is not None
            apply_parameters(rfg.parameters, rfg.value(t), walker.bias, walker.gain)
            angles = data.qpos[self._qpos[self._joints[phase]]]
            np.minimum(low, angles, out=low)
            np.maximum(high, angles, out=high)
            reached = self.sensor.phase(data, phase) != phase
            if not reached and t - attempt_start < window:
                continue
            energy = float(np.sum(high - low))
            if reached and cfg.retest and not retesting:
                snapshot.restore(model, data, walker)
                retesting = True
                start_attempt(target)
                continue
            retesting = False
            reward = 1.0 / (1.0 + energy) if reached else 0.0
            result.events.append(ClimbEvent(
                float(t), int(phase), bool(reached), tuple(float(v) for v in target), energy,
                reward, self.sensor.com_x(data) - self.sensor.edge.x))
            if reached:
                result.accepted[int(phase)] = tuple(float(v) for v in target)
                result.cumulative_reward += reward
                # This phase's parameters go back to walking; the next phase starts here.
                returning = RandomFunctionGenerator(rfg.parameters, transition, rng)
                returning.move(t, parameter_values(rfg.parameters, walker.bias, walker.gain),
                               parameter_values(rfg.parameters, nominal_bias, nominal_gain))
                phase = ClimbPhase(phase + 1)
                if phase == ClimbPhase.DONE:
                    result.climbed = True
                    break
                rfg = RandomFunctionGenerator(CLIMB_PARAMETERS[phase], transition, rng)
                snapshot = _Snapshot(data, walker)
                target = start_attempt(None)
            else:
                snapshot.restore(model, data, walker)
                target = start_attempt(None)
            if len(result.events) >= cfg.max_events:
                break
        result.reached = int(phase)
        if not result.climbed:  # a time-out: the phases' parameters are not globally suitable
            result.cumulative_reward = 0.0
        result.sim_seconds = total * loop.rates.control_dt
        return result

    def _control_step(self):
        loop = self.loop
        data = loop.data
        obs = loop.reader.read(data)
        data.ctrl[loop.index.actuator] = self.walker.step(obs, loop.rates.control_dt)
        start = data.time
        mujoco.mj_step(loop.model, data, loop.rates.substeps)
        if data.warning.number.any():
            return check_stability(data, start, loop.index.root_qvel, loop.units.length,
                                   loop.max_speed)
        return None
