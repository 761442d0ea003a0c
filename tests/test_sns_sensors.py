"""Experiments sns-strain-filter-v1 and sns-proprioception-v1: Drosophibot figs. 6, 7 and 12."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from locomotor.analysis import proprioception as proprio_analysis
from locomotor.analysis.proprioception import ProprioceptionMetrics
from locomotor.analysis.strain_filter import StrainFilterMetrics
from locomotor.experiments import sns_proprioception as proprio
from locomotor.experiments import sns_strain_filter as strain
from locomotor.experiments.config import (
    ConfigError,
    apply_overrides,
    format_config_tree,
    load_config_file,
)
from locomotor.experiments.registry import RunOptions
from locomotor.neural.encoders import (
    ProprioceptionParams,
    ProprioceptionSettings,
    Proprioceptor,
    StrainFilterMethod,
    StrainFilterParams,
    StrainFilterSettings,
    encode_proprioception,
)
from locomotor.parameters import walk_fields

POPULATIONS = ("extension_angle", "flexion_angle", "extension_speed", "flexion_speed")
NO_WALK = apply_overrides(proprio.SnsProprioceptionConfig(), ["walk_s=0"], proprio.EXPERIMENT_ID)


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
    assert json.loads((out / "config.json").read_text())["config"]["sensilla"]["tau_s"] == 0.1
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
    config = apply_overrides(strain.SnsStrainFilterConfig(), ["tau_s=1000"], strain.EXPERIMENT_ID)
    metrics = strain.run(config, RunOptions(out_dir=tmp_path / "run"))
    shares = metrics["trapezoids"]["plateau_residual_share"]
    assert min(shares) > 0.9
    assert not metrics["plateau_adapted"] and not metrics["passed"]


def test_strain_check_fails_when_saturated(tmp_path):
    """A gain that drives every peak to the range R no longer encodes the loading rate."""
    config = apply_overrides(strain.SnsStrainFilterConfig(), ["gain_mv=500"], strain.EXPERIMENT_ID)
    metrics = strain.run(config, RunOptions(out_dir=tmp_path / "run"))
    assert metrics["trapezoids"]["peak_response_mv"] == [20.0] * 5
    assert not metrics["peaks_strictly_increasing"] and not metrics["passed"]


def test_strain_exact_method_and_overrides():
    config = apply_overrides(
        strain.SnsStrainFilterConfig(),
        ["method=exact", "dt_s=0.2", "ramp_durations_s=1.0,0.4", "plateau_s=2", "rest_s=2"],
        strain.EXPERIMENT_ID,
    )
    assert config.sensilla.method is StrainFilterMethod.EXACT
    assert config.loads.ramp_durations_s == (1.0, 0.4)
    metrics = strain.evaluate(config).metrics
    assert metrics.parameters.update_fraction == pytest.approx(1.0 - np.exp(-2.0))
    assert metrics.peaks_strictly_increasing
    named = dataclasses.replace(StrainFilterSettings(), method="exact")
    assert named.method is StrainFilterMethod.EXACT


def _mutated(config, key, value):
    """``config`` with the leaf at dotted ``key`` changed behind its checks."""
    *path, leaf = key.split(".")
    node = config
    for part in path:
        node = getattr(node, part)
    object.__setattr__(node, leaf, value)
    return config


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("sensilla.tau_s", -1.0, "sensilla.tau_s = -1.0: expected a finite number > 0 s"),
        ("sensilla.tau_s", 1e-4,  # the euler method's step may not exceed tau
         "loads.dt_s = 0.001: expected <= sensilla.tau_s = 0.0001 s with the euler method"),
        ("sensilla.gain_mv", float("nan"), "sensilla.gain_mv = nan: expected a finite number"),
        ("sensilla.rectify", 1, "sensilla.rectify = 1: expected true or false"),
        ("loads.load_height", 0.0, "loads.load_height = 0.0: expected a finite number > 0"),
        ("loads.ramp_durations_s", (0.1, 0.2),
         "loads.ramp_durations_s = (0.1, 0.2): expected strictly decreasing"),
        ("loads.ramp_durations_s", (0.1,),
         "loads.ramp_durations_s = (0.1,): expected at least two ramps"),
        ("loads.ramp_durations_s", (0.1, 0.0001),
         "loads.ramp_durations_s = (0.1, 0.0001): expected every ramp to last at least one"),
        ("loads.plateau_s", 0.0, "loads.plateau_s = 0.0: expected a finite number > 0 s"),
        ("loads.rest_s", "1", "loads.rest_s = '1': expected a finite number > 0 s"),
        ("loads.rest_s", 1e-4, "loads.rest_s = 0.0001: expected at least one step"),
        ("max_plateau_share", 1.0, "max_plateau_share = 1.0: expected a finite number in (0, 1)"),
        ("sensilla.method", "rk4", "sensilla.method: expected one of ['euler', 'exact'], got"),
        ("loads.dt_s", 1e-7, "loads.dt_s = 1e-07: the run would take"),
    ],
)
def test_strain_bad_config_is_refused_in_one_line_naming_key_value_and_range(
        tmp_path, key, value, message):
    # A config changed behind its checks is refused by the run before anything is written.
    config = _mutated(strain.SnsStrainFilterConfig(), key, value)
    out = tmp_path / "run"
    with pytest.raises(ConfigError) as refused:
        strain.run(config, RunOptions(out_dir=out))
    assert str(refused.value).startswith(message) and "\n" not in str(refused.value)
    assert not out.exists()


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
    result = proprio.evaluate(NO_WALK)
    assert all(entry.selective for entry in result.metrics.populations.values())
    swapped = result.populations_mv[:, [1, 0, 3, 2]]
    report = proprio_analysis.selectivity(swapped, result.present, 1e-9)
    assert not any(entry.selective for entry in report.values())
    assert min(entry.max_absent_mv for entry in report.values()) > 1.0
    # A population that stays silent does not count as selective either.
    silent = result.populations_mv.copy()
    silent[:, Proprioceptor.FLEXION_SPEED] = 0.0
    report = proprio_analysis.selectivity(silent, result.present, 1e-9)
    assert not report["flexion_speed"].selective and report["extension_speed"].selective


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
    exact = proprio_analysis.walking_selectivity(reference, reference)
    assert exact.min_own_share == pytest.approx(1.0)
    assert exact.max_crosstalk_share == pytest.approx(0.0, abs=1e-12)
    leaky = reference.copy()
    leaky[..., Proprioceptor.EXTENSION_SPEED] += 0.3 * reference[..., Proprioceptor.EXTENSION_ANGLE]
    report = proprio_analysis.walking_selectivity(leaky, reference)
    assert report.extension_speed.crosstalk_share_max > 0.05
    assert report.flexion_speed.crosstalk_share_max == pytest.approx(0.0, abs=1e-12)
    lagging = reference.copy()
    lagging[10:, :, Proprioceptor.FLEXION_SPEED] = reference[:-10, :, Proprioceptor.FLEXION_SPEED]
    report = proprio_analysis.walking_selectivity(lagging, reference)
    assert report.flexion_speed.own_share_min < 0.9
    assert report.max_crosstalk_share > 0.01


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("motion.dt_s", 0.0, "motion.dt_s = 0.0: expected a finite number > 0 s"),
        ("encoder.neutral_angle_rad", float("inf"),
         "encoder.neutral_angle_rad = inf: expected a finite number rad"),
        ("motion.amplitude_rad", -0.1, "motion.amplitude_rad = -0.1: expected a finite number > 0"),
        ("motion.speeds_rad_s", (), "motion.speeds_rad_s = (): expected one or more numbers"),
        ("motion.speeds_rad_s", (1.6, 0.4),
         "motion.speeds_rad_s = (1.6, 0.4): expected strictly increasing speeds"),
        ("motion.speeds_rad_s", (0.4, 1000.0),  # a ramp under one step
         "motion.speeds_rad_s = (0.4, 1000.0): expected every ramp"),
        ("motion.hold_s", 0.001, "motion.hold_s = 0.001: expected at least one step"),
        ("encoder.angle_gain_mv_per_rad", 0.0,
         "encoder.angle_gain_mv_per_rad = 0.0: expected a finite number > 0 mV/rad"),
        ("encoder.speed_gain_mv_per_rad_s", True,
         "encoder.speed_gain_mv_per_rad_s = True: expected a finite number > 0 mV s/rad"),
        ("encoder.range_mv", -20.0, "encoder.range_mv = -20.0: expected a finite number > 0 mV"),
        ("tolerance_mv", 1.0, "tolerance_mv = 1.0: expected below the smallest response"),
        ("walk.walk_s", -1.0, "walk.walk_s = -1.0: expected a finite number >= 0 s"),
        ("walk.walk_warmup_s", float("nan"), "walk.walk_warmup_s = nan: expected a finite"),
        ("walk.min_walk_own_share", 1.5,
         "walk.min_walk_own_share = 1.5: expected a finite number in [0, 1]"),
        ("walk.max_walk_crosstalk_share", -0.1,
         "walk.max_walk_crosstalk_share = -0.1: expected a finite number in [0, 1]"),
        ("walk.rates", proprio.Rates(1e-3, 1e-2, 2e-2),
         "walk.rates.record_dt = 0.02: expected the control step"),
    ],
)
def test_proprioception_bad_config_is_refused_in_one_line_naming_key_value_and_range(
        tmp_path, key, value, message):
    config = _mutated(proprio.SnsProprioceptionConfig(), key, value)
    out = tmp_path / "run"
    with pytest.raises(ConfigError) as refused:
        proprio.run(config, RunOptions(out_dir=out))
    assert str(refused.value).startswith(message) and "\n" not in str(refused.value)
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
        (proprio.run, apply_overrides(proprio.SnsProprioceptionConfig(),
                                      ["walk_s=1", "walk_warmup_s=0"], proprio.EXPERIMENT_ID)),
    ],
)
def test_same_config_same_metrics_bit_for_bit(tmp_path, run, config):
    run(config, RunOptions(out_dir=tmp_path / "a", seed=3))
    run(config, RunOptions(out_dir=tmp_path / "b", seed=3))
    first = (tmp_path / "a" / "metrics.json").read_bytes()
    assert first == (tmp_path / "b" / "metrics.json").read_bytes()
    assert (tmp_path / "a" / "config.json").read_bytes() == (
        tmp_path / "b" / "config.json").read_bytes()


# --------------------------------------------------------------------------------------------
# Config trees and typed metrics of both
# --------------------------------------------------------------------------------------------

STRAIN_KEYS = {  # every key of the flat config before the tree: old key -> dotted key, value
    "dt_s": ("loads.dt_s", 0.002), "tau_s": ("sensilla.tau_s", 0.2),
    "method": ("sensilla.method", StrainFilterMethod.EXACT),
    "gain_mv": ("sensilla.gain_mv", 10.0), "rectify": ("sensilla.rectify", False),
    "range_mv": ("sensilla.range_mv", 30.0), "load_height": ("loads.load_height", 2.0),
    "load_bias": ("loads.load_bias", -0.5),
    "ramp_durations_s": ("loads.ramp_durations_s", (0.4, 0.2)),
    "plateau_s": ("loads.plateau_s", 0.5), "rest_s": ("loads.rest_s", 0.6),
    "max_plateau_share": ("max_plateau_share", 0.1),
}
PROPRIOCEPTION_KEYS = {
    "dt_s": ("motion.dt_s", 0.004), "neutral_angle_rad": ("encoder.neutral_angle_rad", 0.1),
    "amplitude_rad": ("motion.amplitude_rad", 0.3),
    "speeds_rad_s": ("motion.speeds_rad_s", (0.5, 2.0)), "hold_s": ("motion.hold_s", 0.4),
    "angle_gain_mv_per_rad": ("encoder.angle_gain_mv_per_rad", 30.0),
    "speed_gain_mv_per_rad_s": ("encoder.speed_gain_mv_per_rad_s", 8.0),
    "range_mv": ("encoder.range_mv", 25.0), "tolerance_mv": ("tolerance_mv", 1e-8),
    "walk_s": ("walk.walk_s", 3.0), "walk_warmup_s": ("walk.walk_warmup_s", 1.0),
    "min_walk_own_share": ("walk.min_walk_own_share", 0.9),
    "max_walk_crosstalk_share": ("walk.max_walk_crosstalk_share", 0.01),
}
CONFIGS = [(strain.SnsStrainFilterConfig(), STRAIN_KEYS, strain.EXPERIMENT_ID),
           (proprio.SnsProprioceptionConfig(), PROPRIOCEPTION_KEYS, proprio.EXPERIMENT_ID)]
PURE_NUMBERS = {"max_plateau_share", "walk.min_walk_own_share", "walk.max_walk_crosstalk_share"}


def _leaf(config, key):
    for part in key.split("."):
        config = getattr(config, part)
    return config


@pytest.mark.parametrize(("config", "keys", "experiment_id"), CONFIGS)
def test_every_old_short_key_sets_its_leaf_of_the_tree(config, keys, experiment_id):
    for old, (dotted, value) in keys.items():
        text = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
        changed = apply_overrides(config, [f"{old}={text}"], experiment_id)
        assert _leaf(changed, dotted) == value != _leaf(config, dotted), old
        assert changed == apply_overrides(config, [f"{dotted}={text}"], experiment_id), old


@pytest.mark.parametrize(("config", "keys", "experiment_id"), CONFIGS)
def test_every_numeric_leaf_declares_its_range_and_unit(config, keys, experiment_id):
    numeric = [entry for entry in walk_fields(config)
               if entry.annotation in (float, int, "float", "int")
               or str(entry.annotation).startswith("tuple")]
    assert len(numeric) >= len(keys) - 2  # the method and rectify are no numbers
    listing = format_config_tree(config).splitlines()
    for entry in numeric:
        assert entry.bounds is not None, entry.key
        assert entry.bounds.unit is not None or entry.key in PURE_NUMBERS, entry.key
        assert entry.doc, entry.key
        line = next(line for line in listing if line.split()[0] == entry.key)
        assert entry.bounds.describe() in line and entry.doc in line, line


@pytest.mark.parametrize(
    ("config", "override", "message"),
    [
        (strain.SnsStrainFilterConfig(), "tau_s=0",
         "sensilla.tau_s = 0.0: expected a finite number > 0 s"),
        (strain.SnsStrainFilterConfig(), "max_plateau_share=1.5",
         "max_plateau_share = 1.5: expected a finite number in (0, 1)"),
        (strain.SnsStrainFilterConfig(), "loads.plateau_s=-1",
         "loads.plateau_s = -1.0: expected a finite number > 0 s"),
        (proprio.SnsProprioceptionConfig(), "walk_s=-2",
         "walk.walk_s = -2.0: expected a finite number >= 0 s"),
        (proprio.SnsProprioceptionConfig(), "range_mv=0",
         "encoder.range_mv = 0.0: expected a finite number > 0 mV"),
        (proprio.SnsProprioceptionConfig(), "speeds_rad_s=0.4,-1",
         "motion.speeds_rad_s = (0.4, -1.0): expected a finite number > 0 rad/s"),
    ],
)
def test_a_bad_override_is_one_line_naming_the_dotted_key_value_and_range(
        config, override, message):
    with pytest.raises(ConfigError) as refused:
        apply_overrides(config, [override], "x")
    assert str(refused.value) == message


@pytest.mark.parametrize(("module", "config"), [
    (strain, strain.SnsStrainFilterConfig()),
    (proprio, NO_WALK),
])
def test_a_runs_config_json_runs_it_again(tmp_path, module, config):
    config = dataclasses.replace(config, tolerance_mv=2e-9) if module is proprio else \
        apply_overrides(config, ["method=exact", "load_bias=0.5"], module.EXPERIMENT_ID)
    metrics = module.run(config, RunOptions(out_dir=tmp_path / "run", seed=2))
    loaded, seed = load_config_file(tmp_path / "run" / "config.json", type(config))
    assert (loaded, seed) == (config, 2)
    assert module.evaluate(loaded, seed).metrics.as_dict() == metrics


def _json_keys(value, path=""):
    """Dotted keys of a metrics.json object's leaves (a list or None is a leaf)."""
    if not isinstance(value, dict):
        return {path}
    keys = set()
    for name, item in value.items():
        keys |= _json_keys(item, f"{path}.{name}" if path else name)
    return keys


def _matches(key, declared):
    """Whether a metrics.json key is a declared key (``*`` stands for one measured name)."""
    parts, pattern = key.split("."), declared.split(".")
    return len(parts) == len(pattern) and all(
        p in ("*", k) for k, p in zip(parts, pattern, strict=True))


def _undeclared(cls, data):
    declared = [key.key for key in cls.keys()]
    return sorted(key for key in _json_keys(data)
                  if not any(_matches(key, d) or d.startswith(f"{key}.") for d in declared))


def test_metrics_classes_declare_every_key_metrics_json_has(strain_run, proprioception_run):
    for (_, metrics, _), cls in ((strain_run, StrainFilterMetrics),
                                 (proprioception_run, ProprioceptionMetrics)):
        assert _undeclared(cls, metrics) == [], cls.__name__
        found = _json_keys(metrics)  # and no key is declared that the run does not write
        assert all(any(_matches(key, d.key) for key in found) for d in cls.keys()), cls
        assert all(key.doc for key in cls.keys()), cls.__name__
    for entry in proprioception_run[1]["per_speed"]:
        assert _undeclared(proprio_analysis.SpeedPeaks, entry) == []
    # Without the walk, `walking` is null and still a declared key.
    assert _undeclared(ProprioceptionMetrics, proprio.evaluate(NO_WALK).metrics.as_dict()) == []


def test_evaluate_gives_the_typed_metrics_whose_directions_rank_a_bad_case_worse():
    good = strain.evaluate(strain.SnsStrainFilterConfig()).metrics
    slow = strain.evaluate(apply_overrides(strain.SnsStrainFilterConfig(), ["tau_s=1000"],
                                           strain.EXPERIMENT_ID)).metrics
    assert isinstance(good, StrainFilterMetrics) and isinstance(slow, StrainFilterMetrics)
    better = {key.key: key.better for key in StrainFilterMetrics.keys()}
    assert better["max_plateau_residual_share"] == "lower"
    assert slow.value("max_plateau_residual_share") > good.value("max_plateau_residual_share")
    assert better["bias_residual_share"] == "lower"
    assert slow.value("bias_residual_share") > good.value("bias_residual_share")
    result = proprio.evaluate(NO_WALK)
    assert isinstance(result.metrics, ProprioceptionMetrics) and result.metrics.walking is None
    better = {key.key: key.better for key in ProprioceptionMetrics.keys()}
    assert better["max_crosstalk_mv"] == better["walking.max_crosstalk_share"] == "lower"
    assert better["walking.min_own_share"] == "higher"
    swapped = proprio_analysis.selectivity(result.populations_mv[:, [1, 0, 3, 2]],
                                           result.present, 1e-9)
    assert swapped["flexion_angle"].max_absent_mv > \
        result.metrics.value("populations.flexion_angle.max_absent_mv")


def test_the_encoders_shared_settings_build_the_per_item_parameters():
    settings = StrainFilterSettings(tau_s=0.2, gain_mv=3.0, rectify=True, method="exact")
    built = settings.for_channels(2)
    direct = StrainFilterParams(n_channels=2, tau_s=0.2, gain_mv=3.0, rectify=True,
                                method="exact")
    for name in ("tau_s", "gain_mv"):
        np.testing.assert_array_equal(getattr(built, name), getattr(direct, name))
    assert (built.rectify, built.range_mv, built.method) == (True, 20.0, StrainFilterMethod.EXACT)
    # The defaults are the per-item classes' own.
    for shared, per_item in ((StrainFilterSettings(), StrainFilterParams(n_channels=1)),
                             (ProprioceptionSettings(), ProprioceptionParams(n_joints=1))):
        for field in dataclasses.fields(shared):
            assert np.all(getattr(shared, field.name) == getattr(per_item, field.name)), field
    encoder = ProprioceptionSettings(neutral_angle_rad=0.3, speed_gain_mv_per_rad_s=5.0)
    np.testing.assert_array_equal(encoder.for_joints(3).neutral_angle_rad, [0.3] * 3)
    assert encoder.for_joints(3).speed_gain_mv_per_rad_s.tolist() == [5.0] * 3

