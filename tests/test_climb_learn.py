"""climb-learn-v1: a logged, resumable, repeatable campaign of climbing trials."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from locomotor.experiments import climb_learn
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.learn.campaign import best_climb, read_log

# Short trials keep the test quick: 3 events of 2 cycles each.
SHORT = {"trials": 3, "max_events": 3, "attempt_cycles": 2.0}


def _log(folder):
    return [json.loads(line) for line in (folder / "trials.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    metrics = climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                              RunOptions(out_dir=out, seed=4, progress=False))
    return out, metrics


def test_every_trial_and_event_is_logged(straight):
    out, metrics = straight
    log = _log(out)
    assert [t["trial"] for t in log] == [0, 1, 2]
    assert all(len(t["events"]) == 3 and not t["climbed"] for t in log)
    assert metrics["trials"] == 3 and metrics["events_total"] == 9
    for name in ("config.json", "metrics.json", "reward_distribution.png"):
        assert (out / name).exists(), name


def test_a_killed_campaign_resumes_without_redoing_or_losing_a_trial(straight, tmp_path):
    out = tmp_path / "killed"
    args = json.dumps(SHORT)
    script = (
        "import json, sys; from pathlib import Path\n"
        "from locomotor.experiments import climb_learn\n"
        "from locomotor.experiments.registry import RunOptions\n"
        f"climb_learn.run(climb_learn.ClimbLearnConfig(**json.loads({args!r})),"
        f" RunOptions(out_dir=Path({str(out)!r}), seed=4, progress=False))\n"
    )
    process = subprocess.Popen([sys.executable, "-c", script])
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (log.exists() and log.read_text().count("\n")):
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished = _log(out)
    assert 1 <= len(finished) < 3  # killed part-way, after at least one trial
    metrics = climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                              RunOptions(out_dir=out, seed=4, progress=False))
    assert metrics["trials_run_this_call"] == 3 - len(finished)
    resumed = _log(out)
    assert resumed[: len(finished)] == finished  # nothing finished redone or lost
    assert resumed == _log(straight[0])  # and the whole campaign as if never killed


def test_a_cut_line_is_dropped_and_rerun(straight, tmp_path):
    out = tmp_path / "cut"
    out.mkdir()
    (out / "config.json").write_text((straight[0] / "config.json").read_text())
    lines = (straight[0] / "trials.jsonl").read_text().splitlines(keepends=True)
    (out / "trials.jsonl").write_text(lines[0] + lines[1][:40])
    assert len(read_log(out / "trials.jsonl")) == 1
    metrics = climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                              RunOptions(out_dir=out, seed=4, progress=False))
    assert metrics["trials_run_this_call"] == 2 and _log(out) == _log(straight[0])


def test_a_campaign_is_extended_by_more_trials_and_not_cut_short(straight, tmp_path):
    out = tmp_path / "extended"
    two = {**SHORT, "trials": 2}
    climb_learn.run(climb_learn.ClimbLearnConfig(**two), RunOptions(out_dir=out, seed=4))
    metrics = climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                              RunOptions(out_dir=out, seed=4, progress=False))
    assert metrics["trials_run_this_call"] == 1 and _log(out) == _log(straight[0])
    with pytest.raises(ConfigError, match="holds 3 trials already"):
        climb_learn.run(climb_learn.ClimbLearnConfig(**two), RunOptions(out_dir=out, seed=4))


def test_another_config_or_seed_is_not_added_to_a_log(straight):
    out, _ = straight
    with pytest.raises(ConfigError, match="holds a campaign of another config or seed"):
        climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                        RunOptions(out_dir=out, seed=5, progress=False))


def test_the_best_climb_is_the_highest_reward_earliest_on_a_tie():
    trials = [{"trial": 0, "climbed": False, "cumulative_reward": 0.0},
              {"trial": 1, "climbed": True, "cumulative_reward": 0.5},
              {"trial": 2, "climbed": True, "cumulative_reward": 0.7},
              {"trial": 3, "climbed": True, "cumulative_reward": 0.7}]
    assert best_climb(trials) == 2 and best_climb(trials[:1]) is None


@pytest.mark.parametrize(("settings", "field"), [
    ({"trials": 0}, "trials"),
    ({"step_height": -1e-3}, "step_height"),
    ({"start_spread": 20e-3}, "start_spread"),
])
def test_bad_settings_are_named(settings, field):
    with pytest.raises(ConfigError, match=field):
        climb_learn.ClimbLearnConfig(**settings)


@pytest.mark.parametrize("line", ["[1, 2]", "3", '"trial"', "null"])
def test_a_log_line_that_is_json_but_not_a_record_is_named(straight, tmp_path, line):
    out = tmp_path / "odd"
    out.mkdir()
    (out / "config.json").write_text((straight[0] / "config.json").read_text())
    first = (straight[0] / "trials.jsonl").read_text().splitlines()[0]
    (out / "trials.jsonl").write_text(f"{first}\n{line}\n")
    with pytest.raises(ValueError, match=r"trials.jsonl: line 2 holds .*expected a JSON object"):
        read_log(out / "trials.jsonl")
    with pytest.raises(ConfigError, match="line 2"):
        climb_learn.run(climb_learn.ClimbLearnConfig(**SHORT),
                        RunOptions(out_dir=out, seed=4, progress=False))


def test_the_cli_refuses_a_log_line_that_is_not_a_record_in_one_line(tmp_path):
    out = tmp_path / "odd"
    out.mkdir()
    (out / "trials.jsonl").write_text("[]\n")
    done = subprocess.run([sys.executable, "-m", "locomotor.cli", "run", "climb-learn-v1",
                           "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert f"{out / 'trials.jsonl'}: line 1 holds list" in lines[0]
    assert sorted(p.name for p in out.iterdir()) == ["trials.jsonl"]  # nothing written


@pytest.mark.slow
def test_a_short_campaign_learns_a_climb_and_its_memory_then_climbs(tmp_path):
    from locomotor.experiments import climb_test

    # Seed 44: the first trial of its campaign climbs, re-tests and hold included, so a
    # one-trial campaign has a climb to learn (about 1 first trial in 45 does).
    learned = climb_learn.run(climb_learn.ClimbLearnConfig(trials=1),
                              RunOptions(out_dir=tmp_path / "learn", seed=44, progress=False))
    assert learned["climbs"] == 1 and learned["best_trial"] == 0
    assert learned["memory"]["mse_last_epoch"] < 0.01 * learned["memory"]["mse_first_epoch"]
    memory = str(tmp_path / "learn" / "memory")
    tests = {name: climb_test.run(climb_test.ClimbTestConfig(memory=name, trials=1),
                                  RunOptions(out_dir=tmp_path / f"test_{k}", seed=0,
                                             progress=False))
             for k, name in enumerate(("none", memory))}
    # The same randomised trial: unadapted the walker does not climb; with the memory it
    # learned, it climbs and stays on the step.
    assert tests["none"]["climbs"] == 0
    assert tests[memory]["climbs"] == 1
