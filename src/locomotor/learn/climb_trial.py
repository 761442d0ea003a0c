"""One climbing trial: the walker approaches the step and each phase is searched with the RFG.

A trial (Arena et al. 2017, section 4) runs the CPG walker towards the step. When the
approach ends, each climbing phase in turn is *attempted*: the parameters of that phase
(:data:`~locomotor.learn.climbing.CLIMB_PARAMETERS`) move from their current values to
values drawn by the random function generator (or given by a memory), and the phase has
``attempt_cycles`` step cycles to reach its success event. Each attempt's outcome is an
*event*:

* a success is re-tested: the body and the CPG are put back where the phase started, but
  *perturbed* (the paper re-places the robot at its start to test "the robustness of this
  new set of parameters"): the body is shifted along the walking direction by up to
  ``retest_offset``, the CPG's phase by up to ``retest_phase`` (both uniform), and
  every joint angle gets Gaussian noise of std ``retest_joint_noise``, all drawn from
  the trial's generator. The same parameter move is then repeated; only a repeated success
  counts (a failed re-test is a failed event, ``rejected_by_retest``), and the phase's
  reward is ``1 / (1 + E)``, ``E`` the energy index (the summed range of motion, rad, of
  the joints the phase's parameters drive during the attempt);
* a failure puts the body back at the phase's start and the next attempt draws anew.

Phase 3's event (both hind feet on top) is not yet a climb: its parameters move back to
the walking values and the walker goes on for ``hold_cycles`` step cycles. If the body
tilts more than ``max_tilt`` from upright at any time in that hold, or any foot is off
the step's top at its end (the fly fell back or slid off), the attempt fails. The energy
index is that of the attempt up to the event.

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

from locomotor.control.cpg_walker import N_JOINTS, N_LEGS, CpgWalker
from locomotor.learn.climbing import ALL_LEGS, CLIMB_PARAMETERS, ClimbPhase, ClimbSensor
from locomotor.learn.rfg import RandomFunctionGenerator, apply_parameters, parameter_values
from locomotor.parameters import check_fields, param
from locomotor.sim.loop import ClosedLoop

__all__ = ["ClimbEvent", "ClimbTrial", "RetestStart", "TrialConfig", "TrialParams",
           "TrialResult", "draw_retest_start", "perturb_start"]

Chooser = Callable[[ClimbPhase, RandomFunctionGenerator], np.ndarray]
"""Picks a phase's target values: the RFG's draw, or a memory's output."""


@dataclass(frozen=True)
class TrialParams:
    """How each attempt of a trial runs, and how a success is re-tested and held.

    Attributes:
        attempt_cycles: Step cycles an attempt has to reach its phase's event.
        transition_cycles: Step cycles a parameter move takes (the RFG's half cosine).
        approach_s: Longest approach before a trial gives up.
        retest_offset: A re-test's start is shifted along the walking direction by a
            uniform draw within this.
        retest_phase: A re-test's CPG phase is shifted by a uniform draw within this.
        retest_joint_noise: Std of the Gaussian noise on a re-test's joint angles.
        hold_cycles: After phase 3's event the walker must stay on the step, upright, for
            this many step cycles for the climb to count.
        max_tilt: Largest tilt from upright in that hold.
    """

    attempt_cycles: float = param(8.0, unit="cycles", low=0.0, low_open=True)
    transition_cycles: float = param(0.5, unit="cycles", low=0.0, low_open=True)
    approach_s: float = param(3.0, unit="s", low=0.0, low_open=True)
    retest_offset: float = param(1e-4, unit="m", low=0.0)
    retest_phase: float = param(0.05, unit="cycles", low=0.0)
    retest_joint_noise: float = param(0.01, unit="rad", low=0.0)
    hold_cycles: float = param(2.0, unit="cycles", low=0.0, low_open=True)
    max_tilt: float = param(45.0, unit="deg", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class TrialConfig:
    """How a trial runs: the walker's cycle, the attempts' settings, the time-out.

    Attributes:
        period_s: The walker's step cycle.
        params: How each attempt runs, is re-tested and held.
        max_events: Events after which a trial times out (the paper's 15).
        retest: Re-test every success from a perturbed phase start before accepting it.
    """

    period_s: float = param(unit="s", low=0.0, low_open=True)
    params: TrialParams = field(default_factory=TrialParams)
    max_events: int = param(15, low=1, integer=True)
    retest: bool = True

    def __post_init__(self) -> None:
        check_fields(self)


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
        rejected_by_retest: The attempt succeeded but its perturbed re-test did not.
    """

    time: float
    phase: int
    success: bool
    values: tuple[float, ...]
    energy: float
    reward: float
    com_past_edge: float
    rejected_by_retest: bool = False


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


@dataclass(frozen=True)
class RetestStart:
    """How a re-test's start differed from the phase's start (drawn from the trial's RNG).

    Attributes:
        offset_m: Body shifted along the walking direction, m.
        phase_cycles: CPG advanced (+) or delayed (-), cycles.
        joint_noise: (18,) noise added to the joint angles, rad.
    """

    offset_m: float
    phase_cycles: float
    joint_noise: np.ndarray


def draw_retest_start(params: TrialParams, rng: np.random.Generator) -> RetestStart:
    """A re-test's perturbation: uniform offset and phase, Gaussian joint noise.

    All three are drawn every time (a zero magnitude draws zeros), so the RNG's stream, and
    with it the rest of the trial, does not depend on which perturbations are switched on.
    """
    offset = float(rng.uniform(-params.retest_offset, params.retest_offset))
    phase = float(rng.uniform(-params.retest_phase, params.retest_phase))
    noise = rng.normal(0.0, 1.0, N_LEGS * N_JOINTS) * params.retest_joint_noise
    return RetestStart(offset, phase, noise)


def perturb_start(loop: ClosedLoop, walker: CpgWalker, start: RetestStart) -> None:
    """Apply a re-test's perturbation to the restored body and CPG.

    The CPG's phase shift rotates every cell's state by the same angle: the motor commands
    read each cell's phase as ``atan2(x2, x1)``, so every command shifts by exactly
    ``phase_cycles`` and the gait's phase pattern is kept.
    """
    data = loop.data
    data.qpos[loop.index.root_qpos] += start.offset_m / loop.units.length
    data.qpos[loop.index.joint_qpos] += start.joint_noise
    angle = 2.0 * math.pi * start.phase_cycles
    c, s = math.cos(angle), math.sin(angle)
    x1, x2 = walker.state[:, 0].copy(), walker.state[:, 1].copy()
    walker.state[:, 0], walker.state[:, 1] = c * x1 - s * x2, s * x1 + c * x2
    mujoco.mj_forward(loop.model, data)


class ClimbTrial:
    """Runs trials of one walker facing one step (the loop's controller must be a CpgWalker)."""

    def __init__(self, loop: ClosedLoop, sensor: ClimbSensor, config: TrialConfig) -> None:
        if not isinstance(loop.controller, CpgWalker):
            raise ValueError(f"loop.controller: expected a CpgWalker, got {loop.controller!r}")
        self.loop, self.sensor, self.config = loop, sensor, config
        self.walker: CpgWalker = loop.controller
        # Joints each phase drives (command order): the energy index sums their range of motion.
        joints = loop.index.joint_names
        self._joints = {
            phase: sorted({joints.index(f"{leg}_{p.joint}") for p in params for leg in p.legs})
            for phase, params in CLIMB_PARAMETERS.items()
        }
        self._qpos = loop.index.joint_qpos

    def run(self, rng: np.random.Generator, choose: Chooser | None = None,
            start_offset: float = 0.0,
            on_step: Callable[[mujoco.MjData, ClimbPhase], None] | None = None,
            reset: bool = True) -> TrialResult:
        """One trial from a reset drawn from ``rng``.

        Args:
            rng: The trial's generator (the CPG's initial state, then the RFG's draws and
                the re-tests' perturbations).
            choose: Picks each attempt's target values; default the RFG's random draw.
            start_offset: Start position along the walking direction, m (+ nearer the step).
            on_step: Called after every control step with the data and the phase (e.g. to
                record trajectories); re-runs after a restore are reported too.
            reset: Start from a reset (default); False goes on from where the body and the
                CPG are (the next stair of a flight: ``start_offset`` is then ignored).

        Returns:
            The trial's events and outcome.
        """
        loop = self.loop
        if reset:
            loop.reset(rng)  # an episode without an end: the trial decides when it stops
            loop.data.qpos[loop.index.root_qpos] += start_offset / loop.units.length
            mujoco.mj_forward(loop.model, loop.data)
        return _TrialRun(self, rng, choose, on_step).run()

    def control_step(self) -> str | None:
        """One control step of the walker (:meth:`ClosedLoop.step`); the instability, or None."""
        unstable = self.loop.step()
        return None if unstable is None else str(unstable)


class _TrialRun:
    """The state of one trial while it runs: the phase, the attempt, the hold, the re-test."""

    def __init__(self, trial: ClimbTrial, rng: np.random.Generator, choose: Chooser | None,
                 on_step: Callable[[mujoco.MjData, ClimbPhase], None] | None) -> None:
        self.trial, self.rng, self.on_step = trial, rng, on_step
        self.data = trial.loop.data
        self.walker = trial.walker
        cfg, params = trial.config, trial.config.params
        self.choose = choose or (lambda phase, rfg: rfg.draw(self.data.time, rfg.start))
        self.window = params.attempt_cycles * cfg.period_s
        self.transition = params.transition_cycles * cfg.period_s
        self.hold = params.hold_cycles * cfg.period_s
        self.result = TrialResult()
        self.phase = ClimbPhase.APPROACH
        self.rfg: RandomFunctionGenerator | None = None
        self.returning: RandomFunctionGenerator | None = None  # the last phase's way back
        self.settling: RandomFunctionGenerator | None = None  # phase 3's way back, in a hold
        self.snapshot: _Snapshot | None = None
        self.target = np.zeros(0)
        self.attempt_start = 0.0
        self.hold_end: float | None = None  # set while phase 3's climb is being held
        self.energy = 0.0
        self.retesting = False
        self.low = self.high = np.zeros(0)

    def run(self) -> TrialResult:
        trial, data, result = self.trial, self.data, self.result
        total = 0
        approach_limit = data.time + trial.config.params.approach_s
        while True:
            unstable = trial.control_step()
            total += 1
            if unstable is not None:
                result.unstable = unstable
                break
            if self.on_step is not None:
                self.on_step(data, self.phase)
            for move in (self.returning, self.settling):
                if move is not None:
                    apply_parameters(move.parameters, move.value(data.time), self.walker.bias,
                                     self.walker.gain)
            if self.phase == ClimbPhase.APPROACH:
                if not self._approach(approach_limit):
                    break
                continue
            outcome = self._hold_outcome() if self.hold_end is not None else \
                self._attempt_outcome()
            if outcome is None:
                continue
            if self._finish_attempt(outcome):
                break
        result.reached = int(self.phase)
        if not result.climbed:  # a time-out: the phases' parameters are not globally suitable
            result.cumulative_reward = 0.0
        result.sim_seconds = total * trial.loop.rates.control_dt
        return result

    def _approach(self, limit: float) -> bool:
        """Watch the approach; False once it has taken too long."""
        self.phase = self.trial.sensor.phase(self.data, self.phase)
        if self.phase == ClimbPhase.FRONT_LEGS:
            self._start_phase()
            return True
        return self.data.time <= limit

    def _start_phase(self) -> None:
        self.rfg = RandomFunctionGenerator(CLIMB_PARAMETERS[self.phase], self.transition,
                                           self.rng)
        self.snapshot = _Snapshot(self.data, self.walker)
        self.target = self._start_attempt(None)

    def _start_attempt(self, replay: np.ndarray | None) -> np.ndarray:
        rfg, data = self.rfg, self.data
        assert rfg is not None
        current = parameter_values(rfg.parameters, self.walker.bias, self.walker.gain)
        if replay is None:
            rfg.start = current
            target = self.choose(self.phase, rfg)
        else:
            target = replay
        rfg.move(data.time, current, target)
        self.attempt_start = data.time
        angles = data.qpos[self.trial._qpos[self.trial._joints[self.phase]]]
        self.low, self.high = angles.copy(), angles.copy()
        return target

    def _attempt_outcome(self) -> bool | None:
        """During an attempt: True at the phase's event, False at the window's end, else None.

        Phase 3's event starts the hold instead: its outcome comes from the hold.
        """
        rfg, data, walker = self.rfg, self.data, self.walker
        assert rfg is not None
        apply_parameters(rfg.parameters, rfg.value(data.time), walker.bias, walker.gain)
        angles = data.qpos[self.trial._qpos[self.trial._joints[self.phase]]]
        np.minimum(self.low, angles, out=self.low)
        np.maximum(self.high, angles, out=self.high)
        reached = self.trial.sensor.phase(data, self.phase) != self.phase
        if not reached and data.time - self.attempt_start < self.window:
            return None
        self.energy = float(np.sum(self.high - self.low))
        if reached and self.phase == ClimbPhase.HIND_LEGS:
            self._start_hold()
            return None
        return reached

    def _start_hold(self) -> None:
        """Phase 3's parameters go back to walking and the climb must hold for a while."""
        rfg = self.rfg
        assert rfg is not None
        walker = self.walker
        self.settling = RandomFunctionGenerator(rfg.parameters, self.transition, self.rng)
        self.settling.move(self.data.time,
                           parameter_values(rfg.parameters, walker.bias, walker.gain),
                           parameter_values(rfg.parameters, walker.params.bias,
                                            walker.params.gain))
        self.hold_end = self.data.time + self.hold

    def _hold_outcome(self) -> bool | None:
        """During the hold: False once the body tips over, at its end whether all feet are up."""
        sensor, data = self.trial.sensor, self.data
        assert self.hold_end is not None
        if sensor.tilt_deg(data) > self.trial.config.params.max_tilt:
            return False
        if data.time < self.hold_end:
            return None
        return sensor.on_step(data, ALL_LEGS)

    def _finish_attempt(self, reached: bool) -> bool:
        """Re-test a success, log the event, move on; True when the trial is over."""
        trial, data, result = self.trial, self.data, self.result
        snapshot, rfg = self.snapshot, self.rfg
        assert snapshot is not None and rfg is not None
        self.hold_end, self.settling = None, None
        if reached and trial.config.retest and not self.retesting:
            snapshot.restore(trial.loop.model, data, self.walker)
            perturb_start(trial.loop, self.walker, draw_retest_start(trial.config.params, self.rng))
            self.retesting = True
            self._start_attempt(self.target)
            return False
        rejected = self.retesting and not reached
        self.retesting = False
        reward = 1.0 / (1.0 + self.energy) if reached else 0.0
        values = tuple(float(v) for v in self.target)
        result.events.append(ClimbEvent(
            float(data.time), int(self.phase), bool(reached), values, self.energy, reward,
            trial.sensor.com_x(data) - trial.sensor.edge.x, rejected))
        if reached:
            result.accepted[int(self.phase)] = values
            result.cumulative_reward += reward
            # This phase's parameters go back to walking; the next phase starts here.
            self.returning = RandomFunctionGenerator(rfg.parameters, self.transition, self.rng)
            self.returning.move(data.time,
                                parameter_values(rfg.parameters, self.walker.bias,
                                                 self.walker.gain),
                                parameter_values(rfg.parameters, self.walker.params.bias,
                                                 self.walker.params.gain))
            self.phase = ClimbPhase(self.phase + 1)
            if self.phase == ClimbPhase.DONE:
                result.climbed = True
                return True
            self._start_phase()
        else:
            snapshot.restore(trial.loop.model, data, self.walker)
            self.target = self._start_attempt(None)
        return len(result.events) >= trial.config.max_events
