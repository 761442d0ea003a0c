"""A Gymnasium environment: the closed loop of :mod:`locomotor.sim.loop` with an agent in it.

The environment is the library's closed loop (sensors -> controller ->
actuators -> physics) with the agent in the controller's seat: each
:meth:`HexapodEnv.step` is one :meth:`~locomotor.sim.loop.ClosedLoop.step` with
the action as its joint position commands. ``import locomotor`` registers it with
Gymnasium as ``locomotor/Hexapod-v0``; ``spec.max_episode_steps`` of a made
environment is its episode length in steps (``duration`` / ``control_dt``).

Example:
    >>> import gymnasium
    >>> import locomotor
    >>> env = gymnasium.make("locomotor/Hexapod-v0", body="fly", duration=1.0)
    >>> env.spec.max_episode_steps
    1000
    >>> observation, info = env.reset(seed=0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from locomotor import GYM_ENV_ID
from locomotor.bodies.hexapod import HexapodSpec, preset
from locomotor.sim.loop import ClosedLoop
from locomotor.sim.model import build_hexapod_model
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import World

ENV_ID = GYM_ENV_ID
"""Gymnasium id of :class:`HexapodEnv` (registered by ``import locomotor``)."""

RENDER_MODES: tuple[str, ...] = ("rgb_array",)
"""Render modes :class:`HexapodEnv` supports besides None."""

FALLEN_HEIGHT_FRACTION = 0.4
"""Body height, as a fraction of the standing height, below which the body has fallen."""

FALLEN_TILT_DEG = 60.0
"""Tilt of the body's vertical axis from the world's, degrees, above which it has fallen."""

_CONTROL_DT_PER_PHYSICS_DT = 10
_CONTACT_THRESHOLD_WEIGHT_FRACTION = 0.01

# Observation bounds. Gymnasium wants finite ones; these lie far outside what a
# stable simulation reaches (hinges are limited to +-80 degrees, the servos move
# a joint through its range in several milliseconds), so clipping to them only
# changes the observation of a run that is already diverging or flying off.
_ANGLE_BOUND = math.pi
_SCALED_VELOCITY_BOUND = 10.0
_HEIGHT_BOUND = 10.0

def _finite_positive(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
        math.isfinite(value) and value > 0
    ):
        raise ValueError(f"{name} = {value!r}: expected a finite number > 0 {unit}".rstrip())
    return float(value)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see :class:`HexapodEnv`).

    Attributes:
        forward: Reward per body length per second of forward (+x) velocity.
        control: Cost per unit of squared action, summed over the joints.
    """

    forward: float = 1.0
    control: float = 0.01

    def __post_init__(self) -> None:
        for name in ("forward", "control"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not (
                math.isfinite(value) and value >= 0
            ):
                raise ValueError(f"RewardWeights.{name} = {value!r}: expected a finite value >= 0")


class HexapodEnv(gymnasium.Env):
    """A hexapod that should walk forward (+x) in a MuJoCo world.

    **Action**: ``Box(-1, 1, (18,), float32)``, one entry per actuated joint in
    the library's command order (``L1_ThC, L1_CTr, L1_FTi, L2_ThC, ... R3_FTi``,
    see :attr:`joint_names`). Each entry maps linearly onto that joint's servo
    range, -1 -> ``ctrl_low``, +1 -> ``ctrl_high``, so 0 commands the standing
    posture (joint angle 0). Entries outside [-1, 1] are clipped.

    **Observation**: a flat ``float32`` vector of 47 entries (names in
    :attr:`observation_names`, slices in :attr:`observation_groups`):

    ======  =================  ==========================================
    index   group              content
    ======  =================  ==========================================
    0-17    ``joint_pos``      joint angles, rad, command order
    18-35   ``joint_vel``      joint velocities x ``control_dt``: the angle
                               swept per environment step at the current
                               velocity, rad/step: O(1) under full-range
                               commands, where rad/s reach ~1000 (fly)
    36-41   ``foot_contact``   1.0 where the foot is on the ground (force
                               above ``contact_threshold`` or clearance
                               below the body's ``contact_distance``),
                               else 0.0 (leg order L1, L2, L3, R1, R2, R3)
    42-45   ``body_quat``      root orientation quaternion (w, x, y, z)
    46      ``body_height``    root height above the world's z = 0 plane,
                               in standing heights (1.0 at rest on flat
                               ground)
    ======  =================  ==========================================

    Entries are clipped to the observation space's bounds (angles and scaled
    velocities +-pi and +-10, height +-10), which only a diverging run reaches.

    **Reward** per step: ``forward + control``, where ``forward`` is
    ``weights.forward`` x the root's mean +x velocity over the step in body
    lengths per second, and ``control`` is ``-weights.control`` x the sum of
    the squared (clipped) action. ``info["reward_terms"]`` holds both terms.

    **Episode end**: *terminated* when the body has fallen (height below 40 %
    of the standing height, or body axis tilted more than 60 degrees from the
    vertical); *truncated* after ``duration`` seconds. Heights are measured
    from z = 0, so on stairs or a step a fall from a raised level is not seen.

    **Reset**: the body starts at its standing pose with each actuated joint
    angle perturbed by a uniform draw in ``+-reset_noise`` rad from
    :attr:`np_random`, so the same seed gives the same episode bit for bit.

    Args:
        body: Preset name (``"fly"``, ``"drosophibot"``) or a body specification.
        world: The world; flat ground when None.
        control_dt: Environment step, s; a whole multiple of the body's
            ``physics_dt``. Defaults to 10 physics steps.
        duration: Episode length, s, after which episodes are truncated.
        contact_threshold: Foot force counted as ground contact, N; 1 % of the
            body weight when None.
        render_mode: None or ``"rgb_array"``.
        width: Width of rendered frames, pixels.
        height: Height of rendered frames, pixels.
        camera: Name of the model camera that renders (``"side"`` or ``"top"``).
        reward_weights: Weights of the reward terms; :class:`RewardWeights` () when None.
        reset_noise: Half-width of the uniform joint-angle perturbation at reset, rad.

    Raises:
        ValueError: An argument is out of range (the message names it).

    Attributes:
        hexapod: The compiled body in its world (spec, model, index).
        loop: The closed loop the environment steps (no controller: the agent commands).
        model: The MuJoCo model.
        data: The MuJoCo data the environment steps (writable: tests and
            curricula may set a state before a step).
        rates: Physics and control rates.
        reader: The sensor reader that fills observations.
        duration: Episode length, s.
        reward_weights: Weights of the reward terms.
        reset_noise: Joint-angle perturbation at reset, rad.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 100}
    _gym_spec: EnvSpec | None = None

    def __init__(
        self,
        body: str | HexapodSpec = "fly",
        world: World | None = None,
        control_dt: float | None = None,
        duration: float = 2.0,
        contact_threshold: float | None = None,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "side",
        reward_weights: RewardWeights | None = None,
        reset_noise: float = 0.02,
    ) -> None:
        if isinstance(body, str):
            spec = preset(body)
        elif isinstance(body, HexapodSpec):
            spec = body
        else:
            raise ValueError(f"body = {body!r}: expected a preset name or a HexapodSpec")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode = {render_mode!r}: expected None or one of {list(RENDER_MODES)}"
            )
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} = {value!r}: expected a whole number of pixels >= 1")
        if isinstance(reset_noise, bool) or not isinstance(reset_noise, int | float) or not (
            math.isfinite(reset_noise) and 0 <= reset_noise < _ANGLE_BOUND
        ):
            raise ValueError(
                f"reset_noise = {reset_noise!r}: expected a finite angle in [0, pi) rad"
            )
        if reward_weights is not None and not isinstance(reward_weights, RewardWeights):
            raise ValueError(
                f"reward_weights = {reward_weights!r}: expected a RewardWeights or None"
            )
        if control_dt is None:
            control_dt = _CONTROL_DT_PER_PHYSICS_DT * spec.physics_dt
        # Rates refuses a control_dt that is not a whole number of physics steps;
        # the env records nothing, so the recording interval is the control step.
        rates = Rates(physics_dt=spec.physics_dt, control_dt=control_dt, record_dt=control_dt)
        self._n_steps = rates.control_steps(duration)

        hexapod = build_hexapod_model(spec, world)
        model = hexapod.model
        if contact_threshold is None:
            contact_threshold = _CONTACT_THRESHOLD_WEIGHT_FRACTION * hexapod.weight
        contact_threshold = _finite_positive("contact_threshold", contact_threshold, "N")
        offscreen = (model.vis.global_.offwidth, model.vis.global_.offheight)
        if width > offscreen[0] or height > offscreen[1]:
            raise ValueError(
                f"(width, height) = ({width!r}, {height!r}): expected at most the model's "
                f"offscreen buffer {offscreen[0]} x {offscreen[1]} pixels"
            )
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            cameras = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"camera = {camera!r}: expected one of the model's cameras {cameras}")
        index = hexapod.index
        ctrl_mid = 0.5 * (index.ctrl_low + index.ctrl_high)
        if not np.allclose(ctrl_mid, 0.0, atol=1e-9):
            raise ValueError(
                f"body = {spec.name!r}: servo ranges centred on {ctrl_mid!r} rad; expected "
                "ranges centred on the standing posture (0 rad), so that action 0 stands"
            )

        self.hexapod = hexapod
        # The episode judges the body by its fall (height, tilt), not by its speed.
        self.loop = ClosedLoop(model, rates, index, hexapod.units, None, contact_threshold,
                               max_speed=math.inf, contact_distance=spec.contact_distance)
        self.model = model
        self.data = self.loop.data
        self.rates = rates
        self.reader = self.loop.reader
        self.duration = float(duration)
        self.reward_weights = reward_weights if reward_weights is not None else RewardWeights()
        self.reset_noise = float(reset_noise)
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), camera
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / rates.control_dt}

        self._ctrl_half_range = 0.5 * (index.ctrl_high - index.ctrl_low)
        self._length = hexapod.units.length
        self._standing_height = spec.standing_height
        self._min_cos_tilt = math.cos(math.radians(FALLEN_TILT_DEG))
        self._renderer: mujoco.Renderer | None = None

        n_joints, n_legs = len(index.joint_names), len(index.leg_names)
        sizes = {
            "joint_pos": n_joints,
            "joint_vel": n_joints,
            "foot_contact": n_legs,
            "body_quat": 4,
            "body_height": 1,
        }
        starts = np.cumsum([0, *sizes.values()])
        self.observation_groups: dict[str, slice] = {
            name: slice(int(start), int(start + size))
            for (name, size), start in zip(sizes.items(), starts, strict=False)
        }
        self.observation_names: tuple[str, ...] = (
            *(f"{joint}_angle" for joint in index.joint_names),
            *(f"{joint}_velocity" for joint in index.joint_names),
            *(f"{leg}_contact" for leg in index.leg_names),
            "body_quat_w",
            "body_quat_x",
            "body_quat_y",
            "body_quat_z",
            "body_height",
        )
        bound = np.empty(len(self.observation_names), dtype=np.float32)
        groups = self.observation_groups
        bound[groups["joint_pos"]] = _ANGLE_BOUND
        bound[groups["joint_vel"]] = _SCALED_VELOCITY_BOUND
        bound[groups["body_quat"]] = 1.0
        bound[groups["body_height"]] = _HEIGHT_BOUND
        low = -bound
        low[groups["foot_contact"]] = 0.0
        bound[groups["foot_contact"]] = 1.0
        self.observation_space = spaces.Box(low=low, high=bound, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_joints,), dtype=np.float32)
        self._command = np.zeros(n_joints)
        # A valid state to render or step before the first reset; nothing is drawn from
        # the generator (the loop has no controller and no perturbation).
        self.loop.reset(np.random.default_rng(0))

    @property
    def body_spec(self) -> HexapodSpec:
        """The body specification (``spec`` is Gymnasium's registration spec)."""
        return self.hexapod.spec

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joints in action order."""
        return self.hexapod.index.joint_names

    @property
    def max_episode_steps(self) -> int:
        """Steps after which an episode is truncated."""
        return self._n_steps

    @property
    def spec(self) -> EnvSpec | None:  # type: ignore[override]
        """Gymnasium's registration spec, with this environment's episode length.

        ``gymnasium.make`` sets the spec after the environment is built; the episode
        length depends on the ``duration`` and body it was built with, so it is filled
        in here (the environment truncates episodes itself: no TimeLimit is needed).
        """
        return self._gym_spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._gym_spec = (None if value is None
                          else replace(value, max_episode_steps=self._n_steps))

    def action_to_joint_targets(self, action: np.ndarray) -> np.ndarray:
        """Joint angles, rad, that ``action`` commands (after clipping to [-1, 1])."""
        return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * self._ctrl_half_range

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at the standing pose with slightly perturbed joint angles.

        Args:
            seed: Seeds :attr:`np_random` (Gymnasium's convention); None keeps
                its current state.
            options: No options are supported; must be None or empty.

        Returns:
            The first observation and an info dict (``time``, ``body_height``,
            ``tilt_deg``).
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options = {options!r}: expected None or {{}} (none are supported)")
        self.loop.reset(self.np_random)
        index = self.hexapod.index
        noise = self.np_random.uniform(-self.reset_noise, self.reset_noise, len(index.joint_qpos))
        self.data.qpos[index.joint_qpos] += noise
        mujoco.mj_forward(self.model, self.data)
        observation, height, cos_tilt = self._observe()
        return observation, self._info(height, cos_tilt)

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Command the joints with ``action`` and advance one control step.

        Args:
            action: 18 values in [-1, 1] (clipped), see the class docstring.

        Returns:
            observation, reward, terminated, truncated, info; info holds
            ``time``, ``body_height``, ``tilt_deg``, ``forward_velocity`` (body
            lengths/s) and ``reward_terms`` (``forward``, ``control``).

        Raises:
            ValueError: The action has the wrong shape or non-finite entries.
            SimulationUnstable: MuJoCo reported a warning or the state became
                non-finite during the step.
            RuntimeError: A step after such an instability: the episode is over
                until :meth:`reset`.
        """
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape or not np.isfinite(action).all():
            raise ValueError(
                f"action = {action!r}: expected {self.action_space.shape[0]} finite values "
                "in [-1, 1]"
            )
        clipped = np.clip(action, -1.0, 1.0)
        data, index = self.data, self.hexapod.index
        np.multiply(clipped, self._ctrl_half_range, out=self._command)
        x_before = float(data.qpos[index.root_qpos])
        unstable = self.loop.step(self._command)
        if unstable is not None:
            raise unstable

        observation, height, cos_tilt = self._observe()
        displacement = (float(data.qpos[index.root_qpos]) - x_before) * self._length
        forward_velocity = displacement / self.rates.control_dt / self.hexapod.spec.body_length
        weights = self.reward_weights
        terms = {
            "forward": weights.forward * forward_velocity,
            "control": -weights.control * float(np.sum(clipped * clipped)),
        }
        reward = terms["forward"] + terms["control"]
        terminated = height < FALLEN_HEIGHT_FRACTION or cos_tilt < self._min_cos_tilt
        truncated = self.loop.steps_done >= self._n_steps
        info = self._info(height, cos_tilt)
        info["forward_velocity"] = forward_velocity
        info["reward_terms"] = terms
        return observation, reward, bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3) uint8 from :attr:`camera`, or None without render_mode.

        Raises:
            mujoco.FatalError: No OpenGL context could be made (set
                ``MUJOCO_GL=egl`` before MuJoCo is imported on a headless machine).
        """
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        """Release the renderer, if one was made (safe to call more than once)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _observe(self) -> tuple[np.ndarray, float, float]:
        """Observation vector, unclipped height (standing heights) and cos of the tilt."""
        reading = self.reader.read(self.data)
        groups = self.observation_groups
        height = float(reading.body_pos[2]) / self._standing_height
        w, x, y, z = reading.body_quat
        norm2 = w * w + x * x + y * y + z * z
        # World z component of the body's z axis, from the rotation matrix.
        cos_tilt = float(1.0 - 2.0 * (x * x + y * y) / norm2)
        observation = np.empty(self.observation_space.shape, dtype=np.float32)
        observation[groups["joint_pos"]] = reading.joint_pos
        observation[groups["joint_vel"]] = reading.joint_vel * self.rates.control_dt
        observation[groups["foot_contact"]] = reading.foot_contact
        observation[groups["body_quat"]] = reading.body_quat
        observation[groups["body_height"]] = height
        np.clip(
            observation, self.observation_space.low, self.observation_space.high, out=observation
        )
        return observation, height, cos_tilt

    def _info(self, height: float, cos_tilt: float) -> dict[str, Any]:
        return {
            "time": float(self.data.time),
            "body_height": height,
            "tilt_deg": math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt)))),
        }


def register_envs() -> None:
    """Register :class:`HexapodEnv` with Gymnasium as :data:`ENV_ID` (idempotent).

    ``import locomotor`` already does; this stays for code that calls it. Episodes end
    by themselves at ``duration``, so no TimeLimit wrapper is added.
    """
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=f"{__name__}:HexapodEnv")
