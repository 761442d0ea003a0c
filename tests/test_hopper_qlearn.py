"""The hopper over blocks: trials, the Q-learning campaign and its resume, the replay, the env."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from dataclasses import replace

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import locomotor
from locomotor.experiments import hopper_qlearn, hopper_replay
from locomotor.experiments.config import ConfigError
from locomotor.experiments.hopper_qlearn import HopperQLearnConfig
from locomotor.experiments.hopper_replay import HopperReplayConfig
from locomotor.experiments.registry import RunOptions, specs
from locomotor.experiments.spec import REPORT_OUTPUTS
from locomotor.learn.hop_campaign import run_hop_campaign
from locomotor.learn.hop_trial import DEFAULT_FREQUENCIES
from locomotor.learn.trial_log import read_log
from locomotor.worlds.blocks import BlockTerrain

SMALL = replace(HopperQLearnConfig(), trials=6)


def run_command(cwd, *args):
    """``locomotor ARGS`` in a process of its own: its exit status, stdout and stderr."""
    code = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    return done.returncode, done.stdout, done.stderr


def error_line(stderr):
    """The one ``locomotor:`` line of a refused run (and no traceback)."""
    lines = [line for line in stderr.splitlines() if line.startswith("locomotor:")]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


@pytest.fixture(scope="module")
def trial():
    return HopperQLearnConfig().build_trial()


@pytest.mark.parametrize("terrain_seed", [0, 1, 2])
def test_no_single_frequency_of_the_set_gets_past_the_first_block(terrain_seed):
    trial = replace(HopperQLearnConfig(), terrain=BlockTerrain(seed=terrain_seed)).build_trial()
    steps = hopper_qlearn.fixed_frequency_steps(trial, DEFAULT_FREQUENCIES)
    assert max(steps.values()) < 12
    first_block = trial.terrain.edges[0]
    for frequency in DEFAULT_FREQUENCIES:  # each ends before the first block's far side
        assert trial.run([frequency]).distance < trial.terrain.edges[1]
    assert first_block > 0


def test_a_trial_is_the_same_bit_for_bit_and_scores_its_failure(trial):
    sequence = [3.0, 3.1, 2.9, 3.2, 3.0]
    first, second = trial.run(sequence), trial.run(sequence)
    assert first == second
    assert first.failed_step == first.steps < 12 and first.failure is not None
    assert first.distance == first.touchdown_x[first.steps - 1]  # the last good touchdown
    assert np.all(np.diff(first.touchdown_x[:first.steps]) >= 0.02)  # every step forward


def test_a_killed_campaign_resumes_without_redoing_or_losing_a_trial(tmp_path, trial):
    config = replace(SMALL, trials=8)
    whole = run_hop_campaign(trial, config.table(), "qlearning", 8, 3, None)
    log = tmp_path / "trials.jsonl"
    run_hop_campaign(trial, config.table(), "qlearning", 5, 3, log)
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:4]) + lines[4][:20])  # trial 4 cut short by a kill
    table = config.table()
    resumed = run_hop_campaign(trial, table, "qlearning", 8, 3, log)
    assert resumed.ran == 4  # trials 4 to 7: none redone, none lost
    assert read_log(log) == whole.trials == resumed.trials
    reference = config.table()
    for record in whole.trials:
        reference.update(record["actions"], record["failed_step"], record["distance_m"])
    assert np.array_equal(table.values, reference.values)


def test_random_search_learns_nothing_and_draws_the_whole_set(trial):
    table = SMALL.table()
    summary = run_hop_campaign(trial, table, "random", 12, 0, None)
    assert not table.values.any()
    drawn = {a for record in summary.trials for a in record["actions"]}
    assert len(drawn) > 5


def test_the_run_writes_its_outputs_and_a_rerun_resumes(tmp_path):
    out = tmp_path / "ql"
    first = hopper_qlearn.run(SMALL, RunOptions(out_dir=out, progress=False))
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(set(specs()["hopper-qlearn-v1"].outputs) - set(REPORT_OUTPUTS))
    assert len(first["steps_per_trial"]) == 6 and first["fixed_best_steps"] < 12
    more = hopper_qlearn.run(replace(SMALL, trials=9), RunOptions(out_dir=out, progress=False))
    assert more["steps_per_trial"][:6] == first["steps_per_trial"]
    assert len(read_log(out / "trials.jsonl")) == 9
    with pytest.raises(ConfigError, match=r"epsilon = 0.1 there, 0.3 now"):
        hopper_qlearn.run(replace(SMALL, trials=9, epsilon=0.3),
                          RunOptions(out_dir=out, progress=False))


def test_the_best_sequence_replays_to_the_same_distance_bit_for_bit(tmp_path):
    out = tmp_path / "ql"
    metrics = hopper_qlearn.run(SMALL, RunOptions(out_dir=out, progress=False))
    replay = hopper_replay.evaluate(
        HopperReplayConfig(sequence=str(out / "best_sequence.json")), 0)
    assert replay.metrics.same_as_logged
    assert replay.metrics.distance_m == metrics["best_distance_m"]
    assert replay.metrics.steps == metrics["best_steps"]
    with pytest.raises(ConfigError, match=r"terrain.seed = 0 there, 1 now"):
        HopperReplayConfig(sequence=str(out / "best_sequence.json"),
                           terrain=BlockTerrain(seed=1))


def test_the_shipped_sequence_crosses_twelve_steps_of_terrain_0(tmp_path):
    metrics = hopper_replay.run(HopperReplayConfig(), RunOptions(out_dir=tmp_path / "r",
                                                                 progress=False))
    assert metrics["steps"] >= 12 and metrics["failure"] is None and metrics["same_as_logged"]
    assert {p.name for p in (tmp_path / "r").iterdir()} == {
        "config.json", "metrics.json", "trace.npz", "replay.png"}


def test_a_table_of_another_shape_is_refused(tmp_path):
    table = SMALL.table()
    table.save(tmp_path / "q.npz")
    HopperQLearnConfig(q_table=str(tmp_path / "q.npz"))  # its own shape loads
    with pytest.raises(ConfigError, match=r"q_table = .*shape \(12, 16\), expected \(10, 16\)"):
        HopperQLearnConfig(q_table=str(tmp_path / "q.npz"), goal_steps=10)


@pytest.mark.parametrize(("setting", "words"), [
    ("frequencies=2.5,nan", "frequencies=nan: expected a finite number"),
    ("frequencies=2.5,-3", "frequencies = (2.5, -3.0): expected a finite number > 0 Hz"),
    ("amplitude=0", "amplitude = 0.0: expected"),
    ("learner=greedy", "learner = 'greedy': expected one of qlearning, random"),
])
def test_bad_input_exits_2_with_one_line_naming_it(tmp_path, setting, words):
    code, _, stderr = run_command(tmp_path, "run", "hopper-qlearn-v1", "--set", setting,
                                  "--out", "bad", "--no-progress")
    assert code == 2
    assert words in error_line(stderr)
    assert not (tmp_path / "bad").exists()


def test_an_empty_frequency_set_and_a_q_table_of_another_shape_exit_2(tmp_path):
    code, _, stderr = run_command(tmp_path, "run", "hopper-qlearn-v1", "--set", "frequencies=",
                                  "--out", "bad", "--no-progress")
    assert code == 2 and "frequencies" in error_line(stderr)
    SMALL.table().save(tmp_path / "q.npz")
    code, _, stderr = run_command(tmp_path, "run", "hopper-qlearn-v1", "--set",
                                  "q_table=q.npz", "--set", "goal_steps=10", "--out", "bad",
                                  "--no-progress")
    assert code == 2 and "shape (12, 16), expected (10, 16)" in error_line(stderr)
    assert not (tmp_path / "bad").exists()


def test_the_gym_env_passes_check_env_and_returns_the_distance():
    env = gymnasium.make(locomotor.HOPPER_ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    observation, info = env.reset(seed=0)
    assert env.observation_space.contains(observation) and info["step"] == 0
    total, done = 0.0, False
    for action in [10, 12, 10, 14, 10, 12, 10, 14, 10, 12, 10, 14]:
        observation, reward, terminated, truncated, info = env.step(action)
        total += reward
        if terminated or truncated:
            done = True
            break
    assert done or info["step"] == 12
    if info["failure"] is None:
        assert total == pytest.approx(info["distance_m"])
    else:  # the failed step's -5 replaces its travel
        assert total == pytest.approx(info["distance_m"] - 5.0)
    env.close()


def test_the_records_hold_plain_json():
    assert json.loads(json.dumps(hopper_qlearn.best_sequence_record(
        hopper_qlearn.evaluate(replace(SMALL, trials=2), 0))))["setup"]["terrain"]["seed"] == 0
