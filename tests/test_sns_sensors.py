"""Experiments sns-strain-filter-v1 and sns-proprioception-v1: Drosophibot figs. 6, 7 and 12."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from locomotor.experiments import sns_proprioception as proprio
from locomotor.experiments import sns_strain_filter as strain
from locomotor.experiments.config import ConfigError, apply_overrides
from locomotor.experiments.registry import RunOptions
from locomotor.neural.encoders import (
    ProprioceptionParams,
    Proprioceptor,
    StrainFilterMethod,
    encode_proprioception,
)

POPULATIONS = ("extension_angle", "flexion_angle", "extension_speed", "flexion_speed")


@pytest.fixture(scope="module")
def strain_run(tmp_path_factory):
    """The default strain-filter run, read back from its metrics.json."""
    out = tmp_path_factory.mktemp("strain") / "run"
    returned = strain.run(strain.SnsStrainFilterConfig(), RunOptions(out_dir=out))
    return out, json.loads((out / "metrics.json").read_text()), returned


@pytest.fixture(scope="module")
def proprioception_run(tmp_path_factory):
    """The default proprioception run, read back from its metrics.json."""
    out = tmp_path_factory.mktemp("proprioception") / "run"
    returned = proprio.run(proprio.SnsProprioceptionConfig(), RunOptions(out_dir=out))
    return out, json.loads((out / "metrics.json").read_text()), returned


# --------------------------------------------------------------------------------------------
# sns-strain-filter-v1
# --------------------------------------------------------------------------------------------


def test_strain_run_writes_its_outputs(strain_run):
    out, metrics, returned = strain_run
    for name in ("config.json", "metrics.json", "traces.npz", "strain_responses.png",
                 "peak_vs_loading_rate.png"):
        assert (out / name).is_file(), name
    assert metrics == json.loads(json.dumps(returned))
    assert json.loads((out / "config.json").read_text())["config"]["tau_s"] == 0.1
    traces = np.load(out / "traces.npz")
    assert traces["load"].shape == traces["response_mv"].shape == (metrics["n_samples"],)


def test_strain_peaks_strictly_increase_with_loading_rate(strain_run):
    _, metrics, _ = strain_run
    trapezoids = metrics["trapezoids"]
    rates, peaks = trapezoids["loading_rate_per_s"], trapezoids["peak_response_mv"]
    assert len(rates) == len(peaks) == 5
    assert all(b > a for a, b in zip(rates, rates[1:], strict=False))
    assert all(b > a for a, b in zip(peaks, peaks[1:], strict=False))
    assert metrics["peaks_strictly_increasing"] and metrics["passed"]
    # The afferent fires while the load rises: the peak is at the end of the rise.
    assert trapezoids["peak_time_after_onset_s"] == pytest.approx(trapezoids["ramp_duration_s"])
    # Eq. 6 follows the continuous high-pass response within ~dt/tau (1%).
    assert metrics["peak_vs_continuous_max_relative_error"] < 0.015


def test_strain_constant_load_adapts_away(strain_run):
    _, metrics, _ = strain_run
    trapezoids = metrics["trapezoids"]
    for peak, end, share in zip(trapezoids["peak_response_mv"],
                                trapezoids["plateau_end_response_mv"],
                                trapezoids["plateau_residual_share"], strict=True):
        assert abs(end) < 0.05 * peak
        assert share == pytest.approx(abs(end) / peak)
    assert metrics["max_plateau_residual_share"] < 0.05
    assert metrics["plateau_adapted"]
    # The sensor bias adapts away too, before the first trapezoid.
    assert metrics["bias"]["response_at_switch_on_mv"] > 1.0
    assert metrics["bias_residual_share"] < 0.05


def test_strain_check_fails_without_adaptation(tmp_path):
    """A filter that barely adapts (tau 1000 s) keeps responding to the constant load."""
    config = dataclasses.replace(strain.SnsStrainFilterConfig(), tau_s=1000.0)
    metrics = strain.run(config, RunOptions(out_dir=tmp_path / "run"))
    shares = metrics["trapezoids"]["plateau_residual_share"]
    assert min(shares) > 0.9
    assert not metrics["plateau_adapted"] and not metrics["passed"]


def test_strain_check_fails_when_saturated(tmp_path):
    """A gain that drives every peak to the range R no longer encodes the loading rate."""
    config = dataclasses.replace(strain.SnsStrainFilterConfig(), gain_mv=500.0)
    metrics = strain.run(config, RunOptions(out_dir=tmp_path / "run"))
    assert metrics["trapezoids"]["peak_response_mv"] == [20.0] * 5
    assert not metrics["peaks_strictly_increasing"] and not metrics["passed"]


def test_strain_exact_method_and_overrides():
    config = apply_overrides(
        strain.SnsStrainFilterConfig(),
        ["method=exact", "dt_s=0.2", "ramp_durations_s=1.0,0.4", "plateau_s=2", "rest_s=2"],
        strain.EXPERIMENT_ID,
    )
    assert config.method is StrainFilterMethod.EXACT and config.ramp_durations_s == (1.0, 0.4)
    metrics = strain.evaluate(config).metrics
    assert metrics["parameters"]["update_fraction"] == pytest.approx(1.0 - np.exp(-2.0))
    assert metrics["peaks_strictly_increasing"]
    named = dataclasses.replace(strain.SnsStrainFilterConfig(), method="exact")
    assert named.method is StrainFilterMethod.EXACT


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"tau_s": -1.0}, "tau_s"),
        ({"dt_s": 0.5}, "dt_s"),  # > tau with the euler method
        ({"gain_mv": float("nan")}, "gain_mv"),
        ({"rectify": 1}, "rectify"),
        ({"load_height": 0.0}, "load_height"),
        ({"ramp_durations_s": (0.1, 0.2)}, "ramp_durations_s"),  # decreasing rates
        ({"ramp_durations_s": (0.1,)}, "ramp_durations_s"),
        ({"ramp_durations_s": (0.1, 0.0001)}, "ramp_durations_s"),  # under one step
        ({"plateau_s": 0.0}, "plateau_s"),
        ({"rest_s": "1"}, "rest_s"),
        ({"max_plateau_share": 1.0}, "max_plateau_share"),
        ({"method": "rk4"}, "method"),
    ],
)
def test_strain_bad_config_is_refused_naming_the_field(tmp_path, overrides, field):
    with pytest.raises(ConfigError, match=field):
        dataclasses.replace(strain.SnsStrainFilterConfig(), **overrides)
    # A config mutated past its checks is refused by the run before anything is written.
    config = strain.SnsStrainFilterConfig()
    for key, value in overrides.items():
        object.__setattr__(config, key, value)
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=field):
        strain.run(config, RunOptions(out_dir=out))
    assert not out.exists()


def test_strain_cli_override_names_the_field():
    with pytest.raises(ConfigError, match="tau_s"):
        apply_overrides(strain.SnsStrainFilterConfig(), ["tau_s=0"], strain.EXPERIMENT_ID)


# --------------------------------------------------------------------------------------------
# sns-proprioception-v1
# --------------------------------------------------------------------------------------------


def test_proprioception_run_writes_its_outputs(proprioception_run):
    out, metrics, returned = proprioception_run
    for name in ("config.json", "metrics.json", "traces.npz", "proprioception.png"):
        assert (out / name).is_file(), name
    assert metrics == json.loads(json.dumps(returned))
    traces = np.load(out / "traces.npz")
    assert traces["populations_mv"].shape == (metrics["n_samples"], 4)


def test_each_population_responds_only_to_its_own_quantity(proprioception_run):
    _, metrics, _ = proprioception_run
    assert set(metrics["populations"]) == set(POPULATIONS)
    for name in POPULATIONS:
        entry = metrics["populations"][name]
        assert entry["present_samples"] > 0 and entry["absent_samples"] > 0
        assert entry["peak_present_mv"] > 1.0
        assert entry["min_present_mv"] > 1e-9
        assert abs(entry["max_absent_mv"]) <= 1e-9, name
        assert entry["selective"], name
    assert metrics["max_crosstalk_mv"] <= 1e-9
    assert metrics["selective"] and metrics["passed"]


def test_proprioception_peaks_scale_with_angle_and_speed(proprioception_run):
    _, metrics, _ = proprioception_run
    slow, fast = metrics["per_speed"]
    assert (slow["speed_rad_s"], fast["speed_rad_s"]) == pytest.approx((0.4, 1.6))
    for entry in (slow, fast):
        assert entry["peak_mv"]["extension_angle"] == pytest.approx(40.0 * 0.4)
        assert entry["peak_mv"]["flexion_angle"] == pytest.approx(40.0 * 0.4)
        for name in ("extension_speed", "flexion_speed"):
            assert entry["peak_mv"][name] == pytest.approx(10.0 * entry["speed_rad_s"])
    assert metrics["speed_peaks_increase_with_speed"]
    assert metrics["velocity_vs_angle_difference_max_rad_s"] < 1e-9


def test_selectivity_check_can_fail():
    """Swapped populations (a mis-wired encoder) respond where their quantity is absent."""
    result = proprio.evaluate(proprio.SnsProprioceptionConfig(walk_s=0.0))
    swapped = result.populations_mv[:, [1, 0, 3, 2]]
    report = proprio.selectivity(swapped, result.present, 1e-9)
    assert not any(entry["selective"] for entry in report.values())
    assert min(entry["max_absent_mv"] for entry in report.values()) > 1.0
    # A population that stays silent does not count as selective either.
    silent = result.populations_mv.copy()
    silent[:, Proprioceptor.FLEXION_SPEED] = 0.0
    report = proprio.selectivity(silent, result.present, 1e-9)
    assert not report["flexion_speed"]["selective"] and report["extension_speed"]["selective"]


def test_selectivity_is_measured_on_a_walking_drosophibot(proprioception_run):
    # 15 s of the walker after 5 s, at its 10 ms control step: what each of the 18 joints'
    # populations was fed against the encoding of what the joint did over each interval.
    # Measured: own share >= 0.9968 (flexion speed), cross-talk <= 0.00078 (extension speed).
    _, metrics, _ = proprioception_run
    walking = metrics["walking"]
    assert walking["unstable"] is None and walking["n_intervals"] == 1500
    assert walking["selective"] and metrics["passed"]
    assert walking["min_own_share"] >= 0.99
    assert walking["max_crosstalk_share"] <= 0.005
    for name in ("extension_angle", "flexion_angle", "extension_speed", "flexion_speed"):
        assert walking[name]["silent_joints"] == 0  # every population worked on every joint
    # The motion is real, and what is fed differs from what the joints did.
    assert walking["velocity_rms_rad_s"] > 0.1
    assert walking["angle_lag_rms_rad"] > 1e-4
    assert walking["velocity_vs_interval_mean_rms_rad_s"] > 1e-3
    assert walking["max_crosstalk_share"] > 0.0


def test_walking_selectivity_scores_a_leaky_encoder_worse():
    # Smooth joint motion encoded exactly is selective; an encoder that leaks 30% of the
    # angle into the speed populations, or a speed population that lags by 100 ms, is not.
    t = np.arange(0.0, 10.0, 0.01)
    angle = 0.2 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.array([1.0, 0.7])
    velocity = np.gradient(angle, 0.01, axis=0)
    params = ProprioceptionParams(n_joints=2)
    reference = encode_proprioception(params, angle, velocity)
    exact = proprio.walking_selectivity(reference, reference)
    assert exact["min_own_share"] == pytest.approx(1.0)
    assert exact["max_crosstalk_share"] == pytest.approx(0.0, abs=1e-12)
    leaky = reference.copy()
    leaky[..., Proprioceptor.EXTENSION_SPEED] += 0.3 * reference[..., Proprioceptor.EXTENSION_ANGLE]
    report = proprio.walking_selectivity(leaky, reference)
    assert report["extension_speed"]["crosstalk_share_max"] > 0.05
    assert report["flexion_speed"]["crosstalk_share_max"] == pytest.approx(0.0, abs=1e-12)
    lagging = reference.copy()
    lagging[10:, :, Proprioceptor.FLEXION_SPEED] = reference[:-10, :, Proprioceptor.FLEXION_SPEED]
    report = proprio.walking_selectivity(lagging, reference)
    assert report["flexion_speed"]["own_share_min"] < 0.9
    assert report["max_crosstalk_share"] > 0.01


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"dt_s": 0.0}, "dt_s"),
        ({"neutral_angle_rad": float("inf")}, "neutral_angle_rad"),
        ({"amplitude_rad": -0.1}, "amplitude_rad"),
        ({"speeds_rad_s": ()}, "speeds_rad_s"),
        ({"speeds_rad_s": (1.6, 0.4)}, "speeds_rad_s"),
        ({"speeds_rad_s": (0.4, 1000.0)}, "speeds_rad_s"),  # a ramp under one step
        ({"hold_s": 0.001}, "hold_s"),
        ({"angle_gain_mv_per_rad": 0.0}, "angle_gain_mv_per_rad"),
        ({"speed_gain_mv_per_rad_s": True}, "speed_gain_mv_per_rad_s"),
        ({"range_mv": -20.0}, "range_mv"),
        ({"tolerance_mv": 1.0}, "tolerance_mv"),  # above the smallest present response
        ({"walk_s": -1.0}, "walk_s"),
        ({"walk_warmup_s": float("nan")}, "walk_warmup_s"),
        ({"min_walk_own_share": 1.5}, "min_walk_own_share"),
        ({"max_walk_crosstalk_share": -0.1}, "max_walk_crosstalk_share"),
    ],
)
def test_proprioception_bad_config_is_refused_naming_the_field(tmp_path, overrides, field):
    with pytest.raises(ConfigError, match=field):
        dataclasses.replace(proprio.SnsProprioceptionConfig(), **overrides)
    config = proprio.SnsProprioceptionConfig()
    for key, value in overrides.items():
        object.__setattr__(config, key, value)
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=field):
        proprio.run(config, RunOptions(out_dir=out))
    assert not out.exists()


def test_bad_seed_or_config_type_writes_nothing(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match="seed"):
        strain.run(strain.SnsStrainFilterConfig(), RunOptions(out_dir=out, seed=-1))
    with pytest.raises(ConfigError, match="config"):
        proprio.run(strain.SnsStrainFilterConfig(), RunOptions(out_dir=out))
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# Both
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("run", "config"),
    [
        (strain.run, strain.SnsStrainFilterConfig()),
        # A short walk: the walk's part of the metrics is repeatable too.
        (proprio.run, proprio.SnsProprioceptionConfig(walk_s=1.0, walk_warmup_s=0.0)),
    ],
)
def test_same_config_same_metrics_bit_for_bit(tmp_path, run, config):
    run(config, RunOptions(out_dir=tmp_path / "a", seed=3))
    run(config, RunOptions(out_dir=tmp_path / "b", seed=3))
    first = (tmp_path / "a" / "metrics.json").read_bytes()
    assert first == (tmp_path / "b" / "metrics.json").read_bytes()
    assert (tmp_path / "a" / "config.json").read_bytes() == (
        tmp_path / "b" / "config.json").read_bytes()
