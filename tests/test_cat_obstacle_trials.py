"""cat-obstacle-trials-v1: randomised trials of the walking cat meeting a sudden obstacle."""

import locomotor  # noqa: F401, I001  (first: it selects EGL before MuJoCo loads)
import json
import subprocess
import sys

import numpy as np
import pytest

from locomotor.analysis.cat_obstacle_trials_metrics import (
    judge,
    passed_at,
    stumble_events,
    summarise,
)
from locomotor.experiments.cat_obstacle import CatObstacleConfig
from locomotor.experiments.cat_obstacle_trials import (
    FLAT_SIZE_RANGE,
    CatObstacleTrialsConfig,
    draw_trial,
    run,
)
from locomotor.experiments.cat_walk import CatWalkConfig
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.sim.video import VideoUnavailable


def short(trials: int = 2, **fields) -> CatObstacleTrialsConfig:
    """Trials of 2.4 s with a near obstacle dropped early."""
    trial = CatObstacleConfig(walk=CatWalkConfig(duration=2.4, warmup_s=0.3))
    return CatObstacleTrialsConfig(trials=trials, trial=trial, distance_m=(0.3, 0.35),
                                   drop_window_s=(0.5, 0.8), **fields)


def campaign(config: CatObstacleTrialsConfig, out) -> dict:
    try:
        return run(config, RunOptions(out_dir=out, seed=3, progress=False))
    except VideoUnavailable as error:
        pytest.skip(f"no OpenGL: {error}")


# --------------------------------------------------------------------------- the rules


def test_a_trunk_that_passes_the_far_face_without_a_fall_or_a_touch_succeeds():
    verdict = judge(passed_at_s=6.0, fell_at_s=None, touched_at_s=None, first_contact_s=4.0)
    assert verdict.success and verdict.outcome == "passed" and verdict.passed_at_s == 6.0
    # A fall after the pass does not undo it.
    assert judge(6.0, 9.0, None, 4.0).success


@pytest.mark.parametrize("events, outcome", [
    ((None, 3.0, None, None), "fell_before"),  # fell before any contact
    ((None, 3.0, None, 4.0), "fell_before"),
    ((8.0, 5.0, None, 4.0), "fell_at"),  # fell after touching it, before passing
    ((8.0, None, 6.0, 4.0), "touched"),  # the torso on the obstacle before the pass
    ((None, 7.0, 6.0, 4.0), "touched"),  # touched first, then fell
    ((None, None, None, 4.0), "stopped_short"),  # never passed
    ((None, None, None, None), "stopped_short"),
])
def test_a_fall_a_touch_or_stopping_short_fails(events, outcome):
    verdict = judge(*events)
    assert not verdict.success and verdict.outcome == outcome


def test_the_pass_is_the_first_sample_after_the_drop_beyond_the_far_face():
    times = np.arange(10) * 0.5
    along = np.array([0.3, -0.5, -0.4, -0.2, 0.0, 0.05, 0.11, 0.12, 0.2, 0.3])
    assert passed_at(times, along, 0.1, 0.5) == 3.0  # the first sample (before the drop) not
    assert passed_at(times, along, 0.1, None) is None
    assert passed_at(times, np.minimum(along, 0.09), 0.1, 0.5) is None  # stops short


def test_a_stumble_is_a_swing_with_a_face_contact_counted_once():
    swing = np.zeros((12, 3), dtype=bool)
    swing[0:3, 0] = swing[5:9, 0] = True  # leg 0: two swings, from the first sample
    swing[2:10, 1] = True  # leg 1: one long swing
    face = np.zeros_like(swing)
    face[[0, 2, 6, 7], 0] = True  # a contact in each swing of leg 0, twice in each
    face[[3, 5, 8], 1] = True  # contact coming and going within one swing
    face[:, 2] = True  # leg 2 pushes the face in stance only: no stumble
    np.testing.assert_array_equal(stumble_events(face, swing), [2, 1, 0])
    face[3:5, 0] = True  # contacts between the swings of leg 0 add none
    np.testing.assert_array_equal(stumble_events(face, swing), [2, 1, 0])
    swing[3:5, 0] = True  # ...but joined into one swing, its contacts are one stumble
    np.testing.assert_array_equal(stumble_events(face, swing), [1, 1, 0])
    none = np.zeros((0, 2), dtype=bool)
    np.testing.assert_array_equal(stumble_events(none, none), [0, 0])


def _record(index, success, outcome, stumbles, fell_at=None, latency=0.01):
    return {"trial": index, "success": success, "outcome": outcome, "perceived": latency
            is not None, "perception_latency_s": latency, "stumbles": stumbles,
            "trunk_touched_obstacle": outcome == "touched", "fell_at_s": fell_at,
            "passed_at_s": 7.0 if success else None, "dropped_at_s": 2.0, "distance_m": 0.8}


def test_the_summary_scores_a_worse_campaign_worse():
    good = [_record(0, True, "passed", 0), _record(1, True, "passed", 1, fell_at=12.0),
            _record(2, False, "stopped_short", 2, latency=0.03)]
    bad = [_record(0, False, "fell_before", 0, fell_at=1.5, latency=None),
           _record(1, False, "touched", 3, latency=0.05), _record(2, True, "passed", 4)]
    g, b = summarise(good), summarise(bad)
    assert g["successes"] == 2 and b["successes"] == 1
    assert g["success_rate"] > b["success_rate"]
    assert g["stumbles"] == 3 < b["stumbles"] == 7 and b["stumbles_per_trial"] == [0, 3, 4]
    assert g["perceived"] == 3 > b["perceived"] == 2
    assert g["median_perception_latency_s"] == pytest.approx(0.01)
    assert b["median_perception_latency_s"] == pytest.approx(0.03)
    assert g["falls_after_pass"] == 1 and g["falls_before_obstacle"] == 0
    assert b["falls_before_obstacle"] == 1 and b["trunk_touches"] == 1
    assert g["median_passed_at_s"] == pytest.approx(5.0)


# --------------------------------------------------------------------------- the draws


def test_a_trials_draws_depend_on_the_seed_and_its_index_alone():
    config = CatObstacleTrialsConfig()
    draws = [draw_trial(config, 7, k) for k in range(20)]
    assert draw_trial(config, 7, 13) == draws[13]
    assert draw_trial(config, 8, 13) != draws[13]
    low, high = FLAT_SIZE_RANGE
    assert low == (0.20, 0.30, 0.04) and high == (0.23, 0.70, 0.04)
    for d in draws:
        assert all(a <= v <= b for a, v, b in zip(low, d.size_m, high, strict=True))
        assert abs(d.lateral_m) <= config.lateral_max_m
        assert config.distance_m[0] <= d.distance_m <= config.distance_m[1]
        assert config.drop_window_s[0] <= d.drop_time_s <= config.drop_window_s[1]
    assert len({d.walk_seed for d in draws}) == 20


# --------------------------------------------------------------------------- the campaign


def test_a_resumed_campaign_logs_the_same_trials_as_one_run_in_one_go(tmp_path):
    whole = tmp_path / "whole"
    metrics = campaign(short(2), whole)
    lines = (whole / "trials.jsonl").read_text().splitlines()
    assert [json.loads(line)["trial"] for line in lines] == [0, 1]
    assert metrics["trials_done"] == 2 and metrics["successes"] + sum(
        o != "passed" for o in metrics["outcomes"]) == 2
    assert len(metrics["stumbles_per_trial"]) == 2
    for line in lines:
        record = json.loads(line)
        assert record["perceived"] and record["perception_latency_s"] <= 0.07
        assert record["fell"] == (record["fell_at_s"] is not None)
        assert record["dropped_at_s"] == pytest.approx(record["drop_time_s"], abs=0.011)
    assert (whole / "trials.png").is_file() and (whole / "metrics.json").is_file()

    # Killed in trial 1: one trial logged, the next line cut short.
    resumed = tmp_path / "resumed"
    campaign(short(1), resumed)
    with (resumed / "trials.jsonl").open("a") as log:
        log.write(lines[1][:40])
    campaign(short(2), resumed)
    assert (resumed / "trials.jsonl").read_text().splitlines() == lines

    with pytest.raises(ConfigError, match="lateral_max_m = 0.05 there, 0.02 now"):
        run(short(2, lateral_max_m=0.02), RunOptions(out_dir=resumed, seed=3, progress=False))
    with pytest.raises(ConfigError, match="seed = 3 there, 4 now"):
        run(short(2), RunOptions(out_dir=resumed, seed=4, progress=False))


@pytest.mark.parametrize("overrides, message", [
    ({"terrain": "slope_up"}, "terrain = 'slope_up': not built yet"),
    ({"terrain": "hills"}, "terrain = 'hills'"),
    ({"commands": "on"}, "the CT / RT movement-command networks are not built yet"),
    ({"trials": 0}, "trials = 0"),
    ({"drop_window_s": (1.0, 3.0)}, r"drop_window_s = \(1.0, 3.0\)"),
    ({"drop_window_s": (2.0, 1.0)}, r"drop_window_s = \(2.0, 1.0\): expected low <= high"),
    ({"trial": CatObstacleConfig(walk=CatWalkConfig(duration=2.4), distance_m=0.3)},
     "trial.distance_m = 0.3: drawn per trial"),
    ({"trial": CatObstacleConfig(walk=CatWalkConfig(duration=2.4, terrain="grass"))},
     "trial.walk.terrain = 'grass': expected 'flat'"),
])
def test_bad_input_is_refused_naming_the_key(overrides, message):
    fields = {"trial": CatObstacleConfig(walk=CatWalkConfig(duration=2.4))} | overrides
    with pytest.raises(ConfigError, match=message):
        CatObstacleTrialsConfig(**fields)


@pytest.mark.parametrize("setting, message", [
    ("terrain=slope_up", "terrain = 'slope_up'"),
    ("commands=on", "commands = 'on'"),
    ("trials=0", "trials = 0"),
    ("drop_window_s=1,20", "drop_window_s = (1.0, 20.0)"),
])
def test_the_command_line_refuses_bad_input_in_one_line(tmp_path, setting, message):
    out = tmp_path / "bad"
    done = subprocess.run(
        [sys.executable, "-m", "locomotor.cli", "run", "cat-obstacle-trials-v1", "--out",
         str(out), "--no-progress", "--set", setting],
        capture_output=True, text=True, check=False)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not out.exists()
