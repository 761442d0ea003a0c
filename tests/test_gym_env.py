"""Tests of the Gymnasium wrapper around the hexapod closed loop."""

from __future__ import annotations

import os

# The OpenGL backend is chosen when mujoco is first imported: headless machines need EGL.
os.environ.setdefault("MUJOCO_GL", "egl")

import math  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Iterator  # noqa: E402

import gymnasium  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from locomotor.sim.gym_env import ENV_ID, HexapodEnv, RewardWeights, register_envs  # noqa: E402
from locomotor.sim.loop import SimulationUnstable  # noqa: E402

SHORT = 0.05  # s: episodes long enough for a few dozen steps, short enough for CI


def _root_quat_slice(env: HexapodEnv) -> slice:
    root = env.hexapod.index.root_qpos
    return slice(root + 3, root + 7)


def _rotation_about_x(degrees: float) -> tuple[float, float, float, float]:
    half = math.radians(degrees) / 2
    return (math.cos(half), math.sin(half), 0.0, 0.0)


@pytest.fixture(scope="module")
def fly_env() -> Iterator[HexapodEnv]:
    env = HexapodEnv("fly", duration=SHORT)
    yield env
    env.close()


@pytest.mark.parametrize("body", ["fly", "drosophibot"])
def test_check_env_passes_with_warnings_as_errors(body: str) -> None:
    env = HexapodEnv(body, duration=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_spaces_shapes_and_dtypes(fly_env: HexapodEnv) -> None:
    assert fly_env.action_space.shape == (18,)
    assert fly_env.action_space.dtype == np.float32
    assert np.all(fly_env.action_space.low == -1) and np.all(fly_env.action_space.high == 1)
    assert fly_env.observation_space.shape == (47,)
    assert fly_env.observation_space.dtype == np.float32
    assert len(fly_env.observation_names) == 47
    assert len(set(fly_env.observation_names)) == 47
    sizes = {name: group.stop - group.start for name, group in fly_env.observation_groups.items()}
    assert sizes == {
        "joint_pos": 18, "joint_vel": 18, "foot_contact": 6, "body_quat": 4, "body_height": 1
    }
    assert fly_env.observation_names[fly_env.observation_groups["body_height"]][0] == "body_height"

    observation, info = fly_env.reset(seed=0)
    assert observation.shape == (47,) and observation.dtype == np.float32
    assert fly_env.observation_space.contains(observation)
    observation, reward, terminated, truncated, info = fly_env.step(
        fly_env.action_space.sample()
    )
    assert observation.shape == (47,) and observation.dtype == np.float32
    assert fly_env.observation_space.contains(observation)
    assert isinstance(reward, float)


def test_reset_pose_is_standing_with_small_seeded_noise(fly_env: HexapodEnv) -> None:
    observation, _ = fly_env.reset(seed=3)
    groups = fly_env.observation_groups
    angles = observation[groups["joint_pos"]]
    assert np.all(np.abs(angles) <= fly_env.reset_noise + 1e-7)
    assert np.abs(angles).max() > 0.1 * fly_env.reset_noise
    assert observation[groups["body_height"]][0] == pytest.approx(1.0, abs=0.05)
    np.testing.assert_allclose(observation[groups["body_quat"]], [1, 0, 0, 0], atol=1e-6)
    np.testing.assert_array_equal(observation[groups["joint_vel"]], 0.0)


def test_zero_action_keeps_the_fly_standing_for_a_whole_episode() -> None:
    env = HexapodEnv("fly")  # default 2 s episode
    env.reset(seed=0)
    height_index = env.observation_groups["body_height"].start
    zero = np.zeros(18, dtype=np.float32)
    expected_steps = round(2.0 / env.rates.control_dt)
    heights = []
    for step in range(1, expected_steps + 1):
        observation, _, terminated, truncated, info = env.step(zero)
        heights.append(observation[height_index])
        assert not terminated, f"fell at t = {info['time']:.3f} s"
        assert truncated is (step == expected_steps), f"truncated = {truncated} at step {step}"
    assert env.max_episode_steps == expected_steps
    assert info["time"] == pytest.approx(2.0)
    assert 0.8 < min(heights) and max(heights) < 1.2
    # Most feet stay on the ground while standing.
    assert observation[env.observation_groups["foot_contact"]].sum() >= 4


@pytest.mark.parametrize("joint", ["L1_ThC", "R2_CTr", "L3_FTi"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_constant_action_drives_the_joint_toward_its_command(
    fly_env: HexapodEnv, joint: str, sign: float
) -> None:
    fly_env.reset(seed=0)
    j = fly_env.joint_names.index(joint)
    action = np.zeros(18, dtype=np.float32)
    action[j] = 0.5 * sign
    target = fly_env.action_to_joint_targets(action)[j]
    assert target == pytest.approx(0.5 * sign * fly_env.hexapod.index.ctrl_high[j])
    for _ in range(40):
        observation, *_ = fly_env.step(action)
    angle = observation[fly_env.observation_groups["joint_pos"]][j]
    assert np.sign(angle) == sign
    # The parallel spring pulls toward 0, so the servo settles a little short.
    assert 0.8 * abs(target) < abs(angle) < 1.05 * abs(target)


def test_joint_velocities_are_scaled_by_the_step_period(fly_env: HexapodEnv) -> None:
    fly_env.reset(seed=0)
    groups, index = fly_env.observation_groups, fly_env.hexapod.index
    peak = 0.0
    for step in range(20):
        full_range = np.full(18, 1.0 if step < 10 else -1.0, dtype=np.float32)
        observation, *_ = fly_env.step(full_range)
        expected = fly_env.data.qvel[index.joint_qvel] * fly_env.rates.control_dt
        np.testing.assert_allclose(observation[groups["joint_vel"]], expected, rtol=1e-6)
        peak = max(peak, float(np.abs(observation[groups["joint_vel"]]).max()))
    assert 0.1 < peak < 5.0  # O(1) under full-range commands, as documented


def test_action_mapping_covers_each_servo_range(fly_env: HexapodEnv) -> None:
    index = fly_env.hexapod.index
    np.testing.assert_allclose(fly_env.action_to_joint_targets(np.ones(18)), index.ctrl_high)
    np.testing.assert_allclose(fly_env.action_to_joint_targets(-np.ones(18)), index.ctrl_low)
    np.testing.assert_array_equal(fly_env.action_to_joint_targets(np.zeros(18)), 0.0)
    np.testing.assert_allclose(fly_env.action_to_joint_targets(3 * np.ones(18)), index.ctrl_high)


def test_reward_is_the_sum_of_its_terms() -> None:
    env = HexapodEnv("fly", duration=SHORT, reward_weights=RewardWeights(forward=2.0, control=0.5))
    env.reset(seed=1)
    env.action_space.seed(1)
    saw_control_cost = False
    for _ in range(20):
        action = env.action_space.sample()
        _, reward, _, _, info = env.step(action)
        terms = info["reward_terms"]
        assert set(terms) == {"forward", "control"}
        assert reward == pytest.approx(terms["forward"] + terms["control"], rel=0, abs=1e-12)
        assert terms["control"] == pytest.approx(-0.5 * float(np.sum(action.astype(float) ** 2)))
        assert terms["forward"] == pytest.approx(2.0 * info["forward_velocity"])
        saw_control_cost |= terms["control"] < 0
    assert saw_control_cost


def test_forward_reward_measures_body_lengths_per_second(fly_env: HexapodEnv) -> None:
    fly_env.reset(seed=0)
    # In the air, so that no foot friction brakes the body during the step.
    fly_env.data.qpos[fly_env.hexapod.index.root_qpos + 2] *= 3
    fly_env.data.qvel[fly_env.hexapod.index.root_qvel] = 3.2  # mm/s = 1 body length/s
    _, _, _, _, info = fly_env.step(np.zeros(18))
    assert info["forward_velocity"] == pytest.approx(1.0, rel=0.02)


def _trajectory(env: HexapodEnv, seed: int) -> list[np.ndarray]:
    observation, _ = env.reset(seed=seed)
    actions = np.random.default_rng(99).uniform(-1, 1, (15, 18)).astype(np.float32)
    observations = [observation]
    for action in actions:
        observation, *_ = env.step(action)
        observations.append(observation)
    return observations


def test_same_seed_same_trajectory_bit_for_bit(fly_env: HexapodEnv) -> None:
    first = _trajectory(fly_env, seed=42)
    again = _trajectory(fly_env, seed=42)
    fresh = _trajectory(HexapodEnv("fly", duration=SHORT), seed=42)
    for a, b, c in zip(first, again, fresh, strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    other = _trajectory(fly_env, seed=43)
    assert not np.array_equal(first[0], other[0])


@pytest.mark.parametrize(
    ("tilt_deg", "fallen"), [(180.0, True), (70.0, True), (50.0, False), (0.0, False)]
)
def test_tilted_body_terminates_beyond_60_degrees(
    fly_env: HexapodEnv, tilt_deg: float, fallen: bool
) -> None:
    fly_env.reset(seed=0)
    # Three standing heights up, so no leg touches the ground during the step.
    fly_env.data.qpos[fly_env.hexapod.index.root_qpos + 2] *= 3
    fly_env.data.qpos[_root_quat_slice(fly_env)] = _rotation_about_x(tilt_deg)
    _, _, terminated, truncated, info = fly_env.step(np.zeros(18))
    assert terminated is fallen
    assert not truncated
    assert info["tilt_deg"] == pytest.approx(tilt_deg, abs=1.0)


@pytest.mark.parametrize(("height", "fallen"), [(0.35, True), (0.45, False)])
def test_low_body_terminates_below_40_percent(fly_env: HexapodEnv, height: float, fallen: bool):
    fly_env.reset(seed=0)
    # Contacts off, so the ground does not push the body back up within the step.
    flags = fly_env.model.opt.disableflags
    fly_env.model.opt.disableflags = flags | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        fly_env.data.qpos[fly_env.hexapod.index.root_qpos + 2] *= height
        _, _, terminated, _, info = fly_env.step(np.zeros(18))
    finally:
        fly_env.model.opt.disableflags = flags
    assert info["body_height"] == pytest.approx(height, abs=0.01)
    assert terminated is fallen


def test_non_finite_state_raises_simulation_unstable_naming_the_time(
    fly_env: HexapodEnv, tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to MUJOCO_LOG.TXT in the working dir
    fly_env.reset(seed=0)
    for _ in range(3):
        fly_env.step(np.zeros(18))
    step_start = fly_env.data.time
    fly_env.data.qvel[0] = np.nan
    with pytest.raises(SimulationUnstable, match=r"t = 0\.0030 s.*MuJoCo warning BADQVEL") as error:
        fly_env.step(np.zeros(18))
    assert error.value.time == pytest.approx(step_start)
    # A reset recovers: MuJoCo's warning counters are cleared.
    fly_env.reset(seed=0)
    fly_env.step(np.zeros(18))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"body": "ant"}, "body"),
        ({"body": 3}, "body"),
        ({"control_dt": 1.5e-4}, "control_dt"),
        ({"control_dt": -1e-3}, "control_dt"),
        ({"duration": 0.0}, "duration"),
        ({"duration": math.nan}, "duration"),
        ({"contact_threshold": -1.0}, "contact_threshold"),
        ({"contact_threshold": math.inf}, "contact_threshold"),
        ({"render_mode": "human"}, "render_mode"),
        ({"width": 0}, "width"),
        ({"height": 2.5}, "height"),
        ({"width": 4096}, "width"),
        ({"camera": "front"}, "camera"),
        ({"reset_noise": -0.01}, "reset_noise"),
        ({"reward_weights": {"forward": 1.0}}, "reward_weights"),
    ],
)
def test_bad_arguments_raise_value_error_naming_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        HexapodEnv(**kwargs)


@pytest.mark.parametrize("weights", [{"forward": -1.0}, {"control": math.nan}])
def test_bad_reward_weights_raise_value_error(weights: dict) -> None:
    with pytest.raises(ValueError, match=f"RewardWeights.{next(iter(weights))}"):
        RewardWeights(**weights)


def test_bad_actions_and_options_raise_value_error(fly_env: HexapodEnv) -> None:
    fly_env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        fly_env.step(np.zeros(17))
    with pytest.raises(ValueError, match="action"):
        fly_env.step(np.full(18, np.nan))
    with pytest.raises(ValueError, match="options"):
        fly_env.reset(options={"pose": "crouch"})


def test_register_envs_makes_the_env_available_to_gymnasium_make() -> None:
    register_envs()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # registering again must not warn about overriding
        register_envs()
        env = gymnasium.make(ENV_ID, body="drosophibot", duration=SHORT)
    assert isinstance(env.unwrapped, HexapodEnv)
    assert env.spec is not None and env.spec.id == ENV_ID
    observation, _ = env.reset(seed=0)
    assert env.observation_space.contains(observation)
    env.step(env.action_space.sample())
    env.close()


def test_render_without_render_mode_returns_none(fly_env: HexapodEnv) -> None:
    assert fly_env.render() is None


def _renderer_unavailable_reason(env: HexapodEnv) -> str | None:
    try:
        mujoco.Renderer(env.model, height=8, width=8).close()
    except (mujoco.FatalError, ImportError, RuntimeError) as error:
        return (
            f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}; it must be set "
            f"before mujoco is first imported): {error}"
        )
    return None


def test_rgb_array_render_and_full_check_env() -> None:
    register_envs()
    env = gymnasium.make(ENV_ID, duration=SHORT, render_mode="rgb_array", width=160, height=120)
    reason = _renderer_unavailable_reason(env.unwrapped)
    if reason is not None:
        pytest.skip(reason)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a scene, not a blank buffer
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)  # includes the render checks and close-twice
    env.close()
    env.close()


def test_make_after_import_locomotor_headless_with_the_episode_length_in_the_spec(tmp_path):
    # A fresh process without a display and without MUJOCO_GL, as on a server: nothing
    # but `import locomotor` is done before gymnasium.make.
    import subprocess
    import sys

    script = (
        "import gymnasium, locomotor\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "env = gymnasium.make('locomotor/Hexapod-v0', duration=0.05, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "frame = env.render()\n"
        "check_env(env.unwrapped)\n"
        "steps, truncated = 0, False\n"
        "while not truncated:\n"
        "    _, _, terminated, truncated, _ = env.step(env.action_space.sample() * 0)\n"
        "    steps += 1\n"
        "    assert not terminated\n"
        "print(env.spec.max_episode_steps, steps, frame.shape, frame.std() > 0)\n"
    )
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=environment,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    # The fly's control step is 1 ms: 50 steps in 0.05 s, and the episode has exactly them.
    assert done.stdout.split() == ["50", "50", "(240,", "320,", "3)", "True"]


def test_spec_follows_the_duration_and_body_made_with() -> None:
    import locomotor  # noqa: F401 - registers the environment

    env = gymnasium.make(ENV_ID, body="drosophibot", duration=0.5)
    try:
        # Drosophibot: physics 1 ms, control step 10 ms.
        assert env.spec.max_episode_steps == env.unwrapped.max_episode_steps == 50
        assert env.spec.kwargs == {"body": "drosophibot", "duration": 0.5}
    finally:
        env.close()


def test_a_step_after_an_instability_is_refused_until_a_reset(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to MUJOCO_LOG.TXT in the working dir
    env = HexapodEnv("fly", duration=SHORT)
    env.reset(seed=0)
    env.data.qvel[0] = np.nan
    with pytest.raises(SimulationUnstable, match="BADQVEL"):
        env.step(np.zeros(18))
    # MuJoCo has put the state back at its start: stepping on would hide the failure.
    with pytest.raises(RuntimeError, match=r"after the episode ended unstable .*expected reset"):
        env.step(np.zeros(18))
    observation, _ = env.reset(seed=0)
    assert env.step(np.zeros(18))[0].shape == observation.shape


def test_the_episode_is_the_loops_steps_and_truncates_after_duration() -> None:
    env = HexapodEnv("fly", duration=0.01)
    env.reset(seed=0)
    ends = [env.step(np.zeros(18))[3] for _ in range(10)]
    assert ends == [False] * 9 + [True] and env.loop.steps_done == 10
    np.testing.assert_allclose(env.data.time, 0.01, rtol=1e-12)
