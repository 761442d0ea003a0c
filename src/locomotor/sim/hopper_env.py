"""A Gymnasium environment of the hopper's rough-terrain task: one action per leg step.

The task of ``hopper-qlearn-v1`` for any learner: the hopper stands before the blocks;
each :meth:`HopperTerrainEnv.step` takes the index of the next leg step's hip frequency in
the discrete set and hops that step (:meth:`~locomotor.learn.hop_trial.HopTrial.hop`) until
its touchdown or its failure. The observation is the hopper's state at that touchdown and
the ground just ahead; the reward is the step's forward travel (so an episode's return is
its final distance, the paper's reward), or ``failure_reward`` (-5) at the failed step,
which ends the episode. An episode is truncated once ``goal_steps`` steps have succeeded.
``import locomotor`` registers it as ``locomotor/HopperTerrain-v0``. Nothing in it is
random: the seed of :meth:`reset` is kept only for Gymnasium's ``np_random``.

Observation (float32): step index; trunk height, m; trunk velocity forward and up, m/s;
hip and knee angle, rad, and velocity, rad/s; sine and cosine of the hip oscillator's
phase; the ground's height at 0, 0.1, 0.2, 0.3 and 0.4 m ahead of the trunk, relative to
the ground below it, m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from locomotor import HOPPER_ENV_ID
from locomotor.bodies.hopper import paper_hopper
from locomotor.control.hip_oscillator import check_frequencies
from locomotor.learn.hop_trial import (
    DEFAULT_AMPLITUDE,
    DEFAULT_FREQUENCIES,
    DEFAULT_OFFSET,
    HopTrial,
)
from locomotor.worlds.blocks import BlockTerrain

ENV_ID = HOPPER_ENV_ID
"""Gymnasium id of :class:`HopperTerrainEnv` (registered by ``import locomotor``)."""

LOOKAHEAD_M = (0.0, 0.1, 0.2, 0.3, 0.4)
"""Distances ahead of the trunk at which the ground's height is observed, m."""

OBSERVATION_NAMES = (
    "step", "trunk_height", "trunk_vx", "trunk_vz", "hip_angle", "hip_velocity",
    "knee_angle", "knee_velocity", "phase_sin", "phase_cos",
    *(f"ground_ahead_{d:.1f}" for d in LOOKAHEAD_M),
)
"""Name of each observation entry."""

_BOUND = 1e3  # far beyond any value a stable run reaches; clipping marks a diverging one


class HopperTerrainEnv(gymnasium.Env):
    """The hopper over blocks, one leg step per environment step.

    Args:
        terrain_seed: Seed of the blocks (:class:`~locomotor.worlds.blocks.BlockTerrain`,
            its other fields at their defaults; the hopper is
            :func:`~locomotor.bodies.hopper.paper_hopper` at A = 0.52, B = -0.05 rad).
        frequencies: The discrete frequency set, Hz (the action indexes it).
        goal_steps: Successful steps after which an episode is truncated.
        failure_reward: Reward of the failed step.
        render_mode: None or ``"rgb_array"`` (a side view).

    Raises:
        ValueError: On an empty or non-finite frequency set, or a bad setup, naming it.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, terrain_seed: int = 0,
                 frequencies: Sequence[float] = DEFAULT_FREQUENCIES, goal_steps: int = 12,
                 failure_reward: float = -5.0, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        if not (isinstance(failure_reward, int | float) and math.isfinite(failure_reward)):
            raise ValueError(f"failure_reward = {failure_reward!r}: expected a finite number")
        self.frequencies = check_frequencies("frequencies", frequencies)
        if isinstance(goal_steps, bool) or not isinstance(goal_steps, int) or goal_steps < 1:
            raise ValueError(f"goal_steps = {goal_steps!r}: expected an integer >= 1")
        self.terrain = BlockTerrain(seed=terrain_seed)
        self.goal_steps = goal_steps
        self.trial = HopTrial(paper_hopper(), self.terrain, DEFAULT_AMPLITUDE, DEFAULT_OFFSET,
                              goal_steps=goal_steps)
        self.failure_reward = float(failure_reward)
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(self.frequencies))
        self.observation_space = spaces.Box(-_BOUND, _BOUND, (len(OBSERVATION_NAMES),),
                                            dtype=np.float32)
        model = self.trial.model.model
        index = self.trial.model.index
        self._root, self._x = index.root_qpos, index.root_qpos
        self._joints = [model.joint(name) for name in ("hip", "knee")]
        self._renderer: mujoco.Renderer | None = None
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """The hopper standing at the start, before leg step 0."""
        super().reset(seed=seed)
        self.trial.start()
        mujoco.mj_forward(self.trial.model.model, self.trial.loop.data)
        self._started = True
        return self._observe(), self._info(None)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hop the next leg step at frequency ``frequencies[action]``."""
        if not self._started:
            raise RuntimeError("HopperTerrainEnv.step() before reset(): expected reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action = {action!r}: expected an index in "
                             f"0..{len(self.frequencies) - 1}")
        before = self.trial.last_x
        outcome = self.trial.hop(self.frequencies[int(action)])
        terminated = not outcome.success
        reward = self.failure_reward if terminated else float(outcome.x) - before
        truncated = not terminated and self.trial.step_index >= self.goal_steps
        self._started = not (terminated or truncated)
        return self._observe(), reward, terminated, truncated, self._info(outcome.failure)

    def render(self) -> np.ndarray | None:
        """A side view of the hopper (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.trial.model.model, 240, 320)
        self._renderer.update_scene(self.trial.loop.data, camera="side")
        return self._renderer.render()

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _observe(self) -> np.ndarray:
        data, terrain = self.trial.loop.data, self.terrain
        x, z = float(data.qpos[self._x]), float(data.qpos[self._x + 1])
        trunk_z = z + self.trial.body.standing_height
        hip, knee = self._joints
        ground = terrain.height_at(x + np.asarray(LOOKAHEAD_M))
        values = [
            self.trial.step_index, trunk_z, data.qvel[self._x], data.qvel[self._x + 1],
            data.qpos[hip.qposadr[0]], data.qvel[hip.dofadr[0]],
            data.qpos[knee.qposadr[0]], data.qvel[knee.dofadr[0]],
            math.sin(self.trial.oscillator.phase), math.cos(self.trial.oscillator.phase),
            *(ground - ground[0]),
        ]
        return np.clip(np.asarray(values, dtype=np.float32), -_BOUND, _BOUND)

    def _info(self, failure: str | None) -> dict[str, Any]:
        return {"step": self.trial.step_index,
                "distance_m": self.trial.last_x - self.trial.x_start, "failure": failure}
