"""quadruped-turning-v1: the turning measures, the line fit, evaluate, report and bad configs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from locomotor.analysis.turning import fit_line, heading, measure_turning
from locomotor.control.quadruped_oscillator import MOTOR_VARIABLES
from locomotor.experiments.config import ConfigError
from locomotor.experiments.quadruped_turning import (
    QuadrupedTurningConfig,
    TurningRun,
    evaluate,
    fit_standing,
    report,
)

TWO_EACH = {f"{name}_count": 2 for name in MOTOR_VARIABLES}
TINY = replace(QuadrupedTurningConfig(), duration=1.5, settle_s=0.5, **TWO_EACH)


def yaw_quaternions(yaw):
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)


def test_a_circle_gives_its_turning_rate_and_speed_past_a_full_turn():
    # 1.5 turns in 3 s along a circle of radius 0.5 m, heading along the tangent.
    t = np.linspace(0.0, 3.0, 301)
    omega = 3 * math.pi / 3.0
    yaw = omega * t
    pos = np.stack([0.5 * np.sin(yaw), 0.5 * (1 - np.cos(yaw)), 0 * t], axis=1)
    measured = measure_turning(t, pos, yaw_quaternions(yaw), 0.0)
    assert measured.turning_rate_deg_s == pytest.approx(math.degrees(omega), rel=1e-9)
    assert measured.forward_speed_m_s == pytest.approx(0.5 * omega, rel=1e-3)
    assert measured.min_upright == pytest.approx(1.0)
    np.testing.assert_allclose(heading(yaw_quaternions(yaw)), yaw, atol=1e-9)


def test_running_backward_has_a_negative_forward_speed():
    t = np.linspace(0.0, 2.0, 201)
    pos = np.stack([-0.3 * t, 0 * t, 0 * t], axis=1)
    measured = measure_turning(t, pos, yaw_quaternions(0 * t), 0.0)
    assert measured.forward_speed_m_s == pytest.approx(-0.3)
    assert measured.turning_rate_deg_s == 0.0


def test_the_fit_finds_a_line_and_scores_a_bent_curve_worse():
    x = np.linspace(-1.0, 1.0, 9)
    line = fit_line(x, -40.0 * x + 2.0)
    assert (line.slope, line.intercept) == (pytest.approx(-40.0), pytest.approx(2.0))
    assert line.r_squared == pytest.approx(1.0) and line.monotonic
    bent = fit_line(x, np.sin(3.0 * x))  # rises, then falls back: not monotonic
    assert not bent.monotonic and bent.r_squared < line.r_squared
    assert fit_line(x, np.zeros_like(x)).r_squared is None
    with pytest.raises(ValueError, match="distinct"):
        fit_line(np.ones(3), np.arange(3.0))


def test_fallen_runs_are_left_out_of_the_fit():
    values = (0.0, 1.0, 2.0, 3.0)
    rates = (0.0, -10.0, 180.0, -30.0)  # the run at 2.0 flipped over
    runs = tuple(TurningRun(rate, 0.3, value == 2.0, None, 1.0)
                 for value, rate in zip(values, rates, strict=True))
    fit = fit_standing(values, runs)
    assert fit.slope == pytest.approx(-10.0) and fit.r_squared == pytest.approx(1.0)
    assert fit.monotonic
    assert not fit_line(np.array(values), np.array(rates)).monotonic  # with it: not


def test_evaluate_runs_every_variable_and_fits_its_rates():
    result = evaluate(TINY, seed=0)
    metrics = result.metrics
    assert metrics.n_runs == 1 + 2 * len(MOTOR_VARIABLES)
    assert list(metrics.variables) == list(MOTOR_VARIABLES)
    for name, sweep in metrics.variables.items():
        assert sweep.values == list(TINY.values(name))
        assert len(sweep.turning_rates_deg_s) == len(sweep.forward_speeds_m_s) == 2
        standing = [k for k, fell in enumerate(sweep.fell) if not fell]
        assert sweep.n_fitted == len(standing)
        if len(standing) == 2:
            fit = fit_line(np.array(sweep.values), np.array(sweep.turning_rates_deg_s))
            assert sweep.slope_deg_s_per_rad == pytest.approx(fit.slope)
    lateral = metrics.variables["dphi_lat"].turning_rates_deg_s
    assert lateral[0] * lateral[1] < 0  # -1 and +1 rad turn opposite ways
    assert metrics.sim_seconds == pytest.approx(metrics.n_runs * TINY.duration)
    again = evaluate(TINY, seed=0).metrics.as_dict()
    first = metrics.as_dict()
    for key in ("wall_seconds", "real_time_factor"):
        first.pop(key), again.pop(key)
    assert first == again  # deterministic


def test_report_writes_the_config_metrics_and_figure(tmp_path):
    small = replace(TINY, duration=1.0, dphi_lat_count=3)
    written = report(evaluate(small, seed=0), tmp_path / "out")
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} == {"config.json", "metrics.json", "turning.png"}
    assert json.loads((out / "metrics.json").read_text()) == written
    assert written["variables"]["dphi_lat"]["values"] == [-1.0, 0.0, 1.0]


@pytest.mark.parametrize(("changes", "words"), [
    ({"dphi_lat_range": (0.5, -0.5)}, "dphi_lat_range = (0.5, -0.5): expected two finite"),
    ({"dphi_lat_range": (0.1,)}, "dphi_lat_range = (0.1,)"),
    ({"A0_range": (-0.1, 0.3)}, "A0_range = (-0.1, 0.3): at A0 = -0.1"),
    ({"dA_lat_count": 1}, "dA_lat_count"),
    ({"settle_s": 2.0, "duration": 2.0}, "settle_s = 2.0"),
    ({"frequency": 0.0}, "frequency"),
    ({"body": "dog"}, "body = 'dog'"),
])
def test_bad_config_is_refused_naming_the_field(changes, words):
    with pytest.raises(ConfigError) as error:
        replace(QuadrupedTurningConfig(), **changes)
    assert words in str(error.value) and "\n" not in str(error.value)


def test_the_cli_refuses_a_bad_config_with_status_2_and_writes_nothing(tmp_path):
    code = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-c", code, "run", "quadruped-turning-v1", "--set",
         "dphi_lat_range=0.5,-0.5", "--out", "bad", "--no-progress"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.startswith("locomotor:")]
    assert len(lines) == 1 and "dphi_lat_range" in lines[0]
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "bad").exists()
