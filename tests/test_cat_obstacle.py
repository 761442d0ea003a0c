"""cat-obstacle-v1: the walking cat perceives a sudden obstacle (depth camera, GNG, affordance)."""

import locomotor  # noqa: F401, I001  (first: it selects EGL before MuJoCo loads)
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from locomotor.analysis.cat_obstacle_metrics import first_on_obstacle, on_obstacle
from locomotor.experiments.cat_obstacle import CatObstacleConfig, evaluate
from locomotor.experiments.cat_walk import CatWalkConfig
from locomotor.experiments.config import ConfigError
from locomotor.sim.video import VideoUnavailable

SIZE = (0.2, 0.3, 0.04)


def short(**fields) -> CatObstacleConfig:
    walk = CatWalkConfig(duration=1.2, warmup_s=0.3)
    return CatObstacleConfig(walk=walk, drop_time_s=0.6, **fields)


def run(config: CatObstacleConfig, seed: int = 0):
    try:
        return evaluate(config, seed)
    except VideoUnavailable as error:
        pytest.skip(f"no OpenGL: {error}")


# --------------------------------------------------------------------------- the metric


def test_a_point_is_on_the_obstacle_only_within_its_footprint_and_under_its_top():
    centre = np.array([1.0, 0.0, SIZE[2] / 2])
    assert on_obstacle(np.array([1.05, 0.1, 0.04]), centre, 0.0, SIZE, 0.02)
    assert not on_obstacle(np.array([1.15, 0.0, 0.02]), centre, 0.0, SIZE, 0.02)  # ahead
    assert not on_obstacle(np.array([1.0, 0.0, 0.1]), centre, 0.0, SIZE, 0.02)  # above
    # Turned a quarter: the length lies across x.
    assert on_obstacle(np.array([1.13, 0.09, 0.0]), centre, math.pi / 2, SIZE, 0.0)
    assert not on_obstacle(np.array([1.0, 0.12, 0.0]), centre, math.pi / 2, SIZE, 0.0)
    assert not on_obstacle(np.array([1.16, 0.0, 0.0]), centre, math.pi / 2, SIZE, 0.0)
    assert not on_obstacle(np.full(3, np.nan), centre, 0.0, SIZE, 0.02)


def test_the_latency_counts_the_frames_until_the_centre_is_on_the_obstacle():
    times = np.arange(10) * 0.01
    centre = np.array([1.0, 0.0, 0.02])
    centres = np.tile([3.0, 3.0, 0.0], (10, 1))
    centres[[1, 6, 7]] = centre  # on it before the drop, then from frame 6
    assert first_on_obstacle(times, centres, 0.03, centre, 0.0, SIZE, 0.02) == 6
    late = centres.copy()
    late[6] = [3.0, 3.0, 0.0]
    assert first_on_obstacle(times, late, 0.03, centre, 0.0, SIZE, 0.02) == 7  # later: worse
    assert first_on_obstacle(times, centres, None, None, 0.0, SIZE, 0.02) is None


# --------------------------------------------------------------------------- the experiment


def test_the_cat_perceives_a_sudden_obstacle_within_the_papers_latency():
    result = run(short())
    m = result.metrics
    assert m.drop_time_s == pytest.approx(0.6, abs=0.011)
    assert m.max_false_nodes_before_drop == 0  # the level ground alone is homogeneous
    assert m.perceived and m.perception_latency_s <= 0.07  # the paper: 0.05-0.07 s
    assert m.estimated_box_centre_error_m < 0.05
    assert m.estimated_box_size_m[2] == pytest.approx(SIZE[2], abs=0.02)
    assert m.perception_frames == 120  # every 10 ms of 1.2 s
    assert m.falls == 0


def test_an_obstacle_out_of_view_is_not_perceived():
    m = run(short(lateral_m=2.0, distance_m=0.3)).metrics
    assert not m.perceived and m.perception_latency_s is None


def test_the_same_seed_perceives_the_same_bit_for_bit():
    a, b = run(short()), run(short())
    np.testing.assert_array_equal(a.perception.arrays()["centre"],
                                  b.perception.arrays()["centre"])
    timing = {"update_ms", "render_ms", "wall_seconds", "real_time_factor"}
    da = {k: v for k, v in a.metrics.as_dict().items() if k not in timing}
    db = {k: v for k, v in b.metrics.as_dict().items() if k not in timing}
    assert da == db


@pytest.mark.parametrize("overrides, message", [
    ({"drop_time_s": 2.0}, "drop_time_s = 2.0"),
    ({"size_m": (0.2, 0.0, 0.04)}, "size_m = "),
    ({"lateral_m": 1.5, "walk": CatWalkConfig(terrain="grass", duration=1.2)}, "lateral_m = 1.5"),
    ({"obstacle": "brick"}, "obstacle = 'brick'"),
    ({"perception_dt": 0.015}, "perception_dt = 0.015"),
    ({"walk": CatWalkConfig(terrain="slope", duration=1.2)}, "walk.terrain = 'slope'"),
])
def test_bad_input_is_refused_naming_the_key(overrides, message):
    fields = {"walk": CatWalkConfig(duration=1.2), "drop_time_s": 0.6} | overrides
    with pytest.raises(ConfigError, match=message):
        CatObstacleConfig(**fields)


def test_the_command_line_writes_the_report_and_refuses_bad_input_in_one_line(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "locomotor.cli", "run", "cat-obstacle-v1", "--out", str(out),
         "--no-progress", "--set", "walk.duration=0.8", "--set", "walk.warmup_s=0.2",
         "--set", "drop_time_s=0.4"],
        capture_output=True, text=True, check=False)
    if done.returncode != 0 and "OpenGL" in done.stderr:
        pytest.skip("no OpenGL")
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["perceived"] is True
    for name in ("affordance.png", "attention.png", "perception.npz", "walk/metrics.json"):
        assert (out / name).is_file(), name
    bad = subprocess.run(
        [sys.executable, "-m", "locomotor.cli", "run", "cat-obstacle-v1", "--out",
         str(tmp_path / "bad"), "--set", "walk.duration=0.8", "--set", "walk.warmup_s=0.2",
         "--set", "drop_time_s=1.0"],
        capture_output=True, text=True, check=False)
    assert bad.returncode == 2
    assert "drop_time_s = 1.0" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "bad").exists()
