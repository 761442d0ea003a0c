"""cat-grounds-v1: one controller on every ground, and the score that ranks controllers."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from locomotor.analysis.cat_grounds_metrics import checks_share, grounds_metrics, robustness_score
from locomotor.experiments.cat_grounds import GROUNDS, CatGroundsConfig, evaluate
from locomotor.experiments.config import ConfigError

LEGS = ("LF", "RF", "LH", "RH")


def _walk(distance: float, time_to_fall: float, falls: int, passed: int = 8) -> dict:
    """A ground's walk as cat-walk-v1's metrics give it, with ``passed`` of 8 checks."""
    checks = [k < passed for k in range(8)]
    return {"distance_m": distance, "time_to_fall_s": time_to_fall, "falls": falls,
            "extensors_in_stance": dict(zip(LEGS, checks[:4], strict=True)),
            "flexors_in_swing": dict(zip(LEGS, checks[4:], strict=True))}


def _score(*walks: dict) -> float:
    return robustness_score({g: w for g, w in zip(GROUNDS, walks, strict=False)}, 12.0, 6.0)


def test_the_score_ranks_standing_falling_and_walking():
    standing = _walk(0.0, 12.0, 0)
    lunge = _walk(1.0, 2.0, 1)
    slow = _walk(1.5, 12.0, 0)
    fast = _walk(6.0, 12.0, 0)
    scores = [_score(*[w] * 4) for w in (standing, lunge, slow, fast)]
    assert scores == sorted(scores) and len(set(scores)) == 4, scores
    # Standing still earns nothing but its muscle checks.
    assert _score(*[_walk(0.0, 12.0, 0, passed=0)] * 4) == 0.0
    # Each ground scores at most 5.
    assert scores[-1] == pytest.approx(4 * 5.0)


def test_the_score_does_not_let_one_ground_pay_for_another():
    everywhere = _score(*[_walk(3.0, 12.0, 0)] * 4)
    # Twice as far on flat ground, but a fall on grass.
    traded = _score(_walk(6.0, 12.0, 0), _walk(0.5, 1.5, 1), _walk(3.0, 12.0, 0),
                    _walk(3.0, 12.0, 0))
    assert traded < everywhere
    # Muscles out of phase cost score at the same walk.
    assert _score(*[_walk(3.0, 12.0, 0, passed=4)] * 4) < everywhere


def test_the_checks_share_counts_every_legs_checks():
    assert checks_share(_walk(1.0, 1.0, 0, passed=6)) == pytest.approx(6 / 8)
    assert checks_share({"extensors_in_stance": None, "flexors_in_swing": None}) == 0.0


def test_the_summed_up_metrics_of_synthetic_walks():
    walks = {"flat": _walk(2.0, 12.0, 0), "grass": _walk(0.5, 3.0, 1, passed=4)}
    m = grounds_metrics(walks, seed=3, duration_s=12.0, target_distance_m=6.0)
    assert m.falls == 1 and m.grounds_without_falls == 1
    assert m.min_time_to_fall_s == 3.0 and m.min_distance_m == 0.5
    assert m.checks_passed == pytest.approx((1.0 + 0.5) / 2)
    assert m.grounds == ("flat", "grass")
    assert m.per_ground["grass"]["falls"] == 1


@pytest.mark.parametrize("changes, message", [
    ({"grounds": ("flat", "ice")}, "grounds = \\('flat', 'ice'\\): 'ice' is not a ground"),
    ({"grounds": ("flat", "flat")}, "expected each ground once"),
    ({"grounds": ()}, "expected one or more of"),
    ({"slope_deg": 50.0}, "slope_deg = 50"),
    ({"target_speed_m_s": 0.0}, "target_speed_m_s = 0"),
    ({"duration": 1.0, "warmup_s": 1.0}, "warmup_s = 1.0"),
])
def test_bad_configs_are_refused_naming_the_field(changes, message):
    with pytest.raises(ConfigError, match=message):
        CatGroundsConfig(**changes)


def test_every_ground_walks_and_the_same_seed_gives_the_same_metrics():
    config = CatGroundsConfig(duration=1.5, grounds=("flat", "slope_down"), record_dt=0.02)
    a, b = evaluate(config, 1).metrics, evaluate(config, 1).metrics
    assert a.as_dict() == b.as_dict()
    assert tuple(a.per_ground) == ("flat", "slope_down")
    for walk in a.per_ground.values():
        assert walk["time_to_fall_s"] > 0.0 and "duty_factor" in walk
    assert a.per_ground["flat"] != a.per_ground["slope_down"] or a.falls == 0


def test_the_command_writes_each_grounds_report_and_refuses_bad_input(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "locomotor.cli", "run", "cat-grounds-v1", "--out", str(out),
         "--no-progress", "--set", "duration=1.2", "--set", "grounds=grass",
         "--set", "record_dt=0.02"],
        capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["grounds"] == ["grass"]
    assert (out / "grass" / "metrics.json").is_file()
    assert (out / "grass" / "stepping_diagram.png").is_file()
    bad = subprocess.run(
        [sys.executable, "-m", "locomotor.cli", "run", "cat-grounds-v1", "--out",
         str(tmp_path / "bad"), "--set", "grounds=flat,mud"],
        capture_output=True, text=True, check=False)
    assert bad.returncode == 2
    assert "'mud' is not a ground" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "bad").exists()


def test_the_shipped_walk_is_a_point_of_the_shipped_study():
    from pathlib import Path

    from locomotor.control.cat_params import BUILTIN_PARAMS, load_params, params_to_dict
    from locomotor.optimize.binding import bind_study
    from locomotor.optimize.study import load_study

    study = bind_study(load_study(Path(__file__).parents[1] / "studies"
                                  / "cat-grounds-cma.toml")).study
    assert study.experiment == "cat-grounds-v1" and study.algorithm.name == "cmaes"
    assert [(o.metric, o.direction) for o in study.objectives] == [("robustness_score", "max")]
    shipped = params_to_dict(load_params(BUILTIN_PARAMS))

    def value(key):
        _, group, name = key.split(".")
        return shipped[group][name]

    fixed = dict(item.split("=", 1) for item in study.fixed)
    assert fixed["duration"] == "12" and fixed["stop_on_fall"] == "true"
    for key, text in fixed.items():
        if key.startswith("spinal."):
            expected = {"true": True, "false": False}.get(text)
            assert value(key) == (expected if expected is not None else float(text)), key
    for variable in study.variables:
        assert variable.low <= value(variable.key) <= variable.high, variable.key
    # Every spinal parameter is the study's, fixed or varied: none comes from elsewhere.
    every = {f"spinal.{group}.{name}" for group, block in shipped.items() for name in block}
    named = {key for key in fixed if key.startswith("spinal.")}
    assert named | {variable.key for variable in study.variables} == every
