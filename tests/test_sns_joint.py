"""Experiment sns-joint-response-v1: the Drosophibot FTi joint's response (paper fig. 5)."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest

from locomotor.analysis.joint_response import SnsJointMetrics
from locomotor.experiments import sns_joint as sj
from locomotor.experiments.config import (
    ConfigError,
    apply_overrides,
    format_config_tree,
    load_config_file,
)
from locomotor.experiments.registry import RunOptions
from locomotor.neural.mn_protocols import FlexProtocolParams
from locomotor.parameters import walk_fields
from locomotor.sim.servo import EngagedServo


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """One run at the defaults: metrics, traces and the output folder."""
    out = tmp_path_factory.mktemp("sns") / "run"
    metrics = sj.run(sj.SnsJointConfig(), RunOptions(out_dir=out, seed=0))
    traces = np.load(out / "traces.npz")
    return out, metrics, {key: traces[key] for key in traces.files}


def flexion(traces, protocol):
    return -traces[f"{protocol}_angle_rad"]


def test_outputs_are_written(default_run):
    out, metrics, _ = default_run
    for name in (
        "config.json",
        "metrics.json",
        "traces.npz",
        "joint_response.png",
        "joint_response_commands.png",
    ):
        assert (out / name).is_file(), name
    assert json.loads((out / "metrics.json").read_text())["passed"] is True
    assert metrics["passed"] and metrics["experiment"] == "sns-joint-response-v1"
    assert metrics["joint"]["body"] == "drosophibot"
    assert metrics["joint"]["servo_kp_n_m_per_rad"] == 34.2


def test_brief_command_rapid_flexion_then_slow_return_within_5_percent(default_run):
    _, metrics, traces = default_run
    brief = metrics["protocols"]["brief"]
    x = flexion(traces, "brief")
    t = traces["brief_time_s"]
    first, end = traces["brief_windows"][0]
    assert (end - first) * 0.005 == pytest.approx(0.075)
    assert np.all(np.abs(x[: first - 1]) < 1e-12)  # at rest before the command
    peak = x.max()
    assert peak > np.radians(1.0)  # a visible kick ...
    assert peak < 0.1 * brief["peak_commanded_flexion_rad"]  # ... much smaller than commanded
    peak_at = int(np.argmax(x))
    assert t[peak_at] - t[first] < 0.6  # rapid flexion
    # Slow, monotone, passive return to within 5% of rest (measured from the peak).
    assert np.all(np.diff(x[peak_at:]) <= 0.0)
    within = np.flatnonzero(x > 0.05 * peak)[-1] + 1
    assert within < x.size
    assert t[within] - t[peak_at] > 10 * (t[peak_at] - t[first])
    assert abs(x[-1]) <= 0.05 * peak
    assert brief["returned"] and brief["return_time_s"] == pytest.approx(t[within] - end * 0.005)
    assert brief["peak_flexion_rad"] == peak
    assert metrics["brief_passed"]


def test_sparse_commands_accumulate_flexion_then_return(default_run):
    _, metrics, traces = default_run
    sparse = metrics["protocols"]["sparse"]
    x = flexion(traces, "sparse")
    windows = traces["sparse_windows"]
    assert len(windows) == 4
    bounds = [int(w[0]) for w in windows] + [x.size]
    peaks = [x[a:b].max() for a, b in zip(bounds, bounds[1:], strict=False)]
    assert np.all(np.diff(peaks) > 0.0)  # each pulse flexes the joint further
    assert peaks[-1] > 3.0 * peaks[0]
    assert sparse["flexion_peak_after_each_pulse_rad"] == pytest.approx(peaks)
    assert sparse["accumulates"]
    # Pulses come sooner than the joint returns, and it returns after the last one.
    assert metrics["sparse_interval_shorter_than_brief_return"]
    assert sparse["returned"] and abs(x[-1]) <= 0.05 * max(peaks)
    assert metrics["sparse_accumulates"]


def test_tonic_command_flexes_smoothly_then_returns_after_release(default_run):
    _, metrics, traces = default_run
    tonic = metrics["protocols"]["tonic"]
    x = flexion(traces, "tonic")
    first, end = (int(v) for v in traces["tonic_windows"][0])
    during = x[first:end]
    assert np.all(np.diff(during) >= 0.0)  # never turns back during the command
    assert tonic["direction_reversals_during_command"] == 0 and tonic["smooth"]
    assert x[end - 1] > np.radians(60.0)  # a large flexion towards the commanded limit
    after = x[end:]
    peak_at = int(np.argmax(after))
    assert np.all(np.diff(after[peak_at:]) <= 0.0)  # monotone return after release
    assert abs(x[-1]) <= 0.05 * x.max()
    assert tonic["returned"] and metrics["tonic_smooth_and_returns"]


def test_mn_pair_goes_through_the_decoder(default_run):
    _, metrics, traces = default_run
    # A flexor MN at R commands the flexion limit (n * theta_ROM = 3 rad > 80 deg) ...
    assert traces["tonic_commanded_rad"].min() == pytest.approx(-np.radians(80.0))
    # ... and the servo goal moves at most theta_dot_max per second while engaged.
    goal = traces["tonic_goal_rad"]
    first, end = (int(v) for v in traces["tonic_windows"][0])
    speed = np.abs(np.diff(goal[first:end])) / 0.005
    assert speed.max() <= metrics["decoder"]["max_speed_rad_s"] * (1 + 1e-9)
    assert np.all(traces["tonic_engagement"][end:] == 0.0)


def test_without_the_spring_the_joint_does_not_return(tmp_path):
    config = apply_overrides(sj.SnsJointConfig(), ["spring_k=0", "settle_s=5"], sj.EXPERIMENT_ID)
    metrics = sj.run(config, RunOptions(out_dir=tmp_path / "no_spring"))
    brief = metrics["protocols"]["brief"]
    assert brief["peak_flexion_rad"] > 0.0
    assert not brief["returned"] and brief["return_time_s"] is None
    assert brief["final_flexion_fraction_of_peak"] > 0.9  # the passive return is the spring's
    assert not metrics["passed"]


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["command_mv=25"], "command_mv"),
        (["command_mv=0"], "command_mv"),
        (["sparse_interval_s=0.05"], "sparse_interval_s"),
        (["sparse_pulses=1"], "sparse_pulses"),
        (["brief_pulse_s=0.001"], "brief_pulse_s"),
        (["control_dt_s=0.0025"], "rates.control_dt"),
        (["return_tolerance=1.5"], "return_tolerance"),
        (["spring_k=-1"], "spring_k"),
        (["speed_ratio=0.5"], "speed_ratio"),
        (["range_of_motion_rad=0"], "range_of_motion_rad"),
        (["leg=tail"], "leg"),
    ],
)
def test_bad_overrides_are_refused_with_the_key(overrides, field):
    with pytest.raises(ConfigError, match=field) as error:
        apply_overrides(sj.SnsJointConfig(), overrides, sj.EXPERIMENT_ID)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(("override", "message"), [
    ("decoder.speed_ratio=0.5", "decoder.speed_ratio = 0.5: expected a finite number >= 1"),
    ("range_of_motion_rad=0", "decoder.range_of_motion_rad = 0.0: expected a finite number > 0 "
                              "rad"),
    ("spring_k=-1", "joint.spring_k = -1.0: expected a finite number >= 0 N m/rad"),
    ("damping=-0.5", "joint.damping = -0.5: expected a finite number >= 0 N m s/rad"),
    ("sparse_pulses=1", "protocol.sparse_pulses = 1: expected an integer >= 2"),
    ("onset_s=-1", "protocol.onset_s = -1.0: expected a finite number >= 0 s"),
    ("settle_s=0", "protocol.settle_s = 0.0: expected a finite number > 0 s"),
    ("return_tolerance=1", "criteria.return_tolerance = 1.0: expected a finite number in (0, 1)"),
    ("smooth_tolerance_rad=-1", "criteria.smooth_tolerance_rad = -1.0: expected a finite number "
                                ">= 0 rad"),
    ("physics_dt_s=0", "rates.physics_dt = 0.0: expected a finite number > 0 s"),
    ("command_mv=25", "protocol.command_mv = 25.0: expected a voltage in (0, decoder.range_mv = "
                      "20.0] mV"),
    ("brief_pulse_s=0.001", "protocol.brief_pulse_s = 0.001: expected at least one control "
                            "step, >= 0.005 s"),
    ("leg=tail", "joint.leg = 'tail': expected one of ['front', 'middle', 'hind']"),
    ("rates.record_dt=0.01", "rates.record_dt = 0.01: expected rates.control_dt = 0.005 s (the "
                             "traces sample every control step)"),
])
def test_bounds_refuse_a_bad_value_in_one_line_naming_the_dotted_key(override, message):
    with pytest.raises(ConfigError) as error:
        apply_overrides(sj.SnsJointConfig(), [override], sj.EXPERIMENT_ID)
    assert str(error.value) == message


# Every key of the flat config before it became a tree, with a valid value and the leaf it sets.
OLD_KEYS = {
    "leg": ("middle", "joint.leg"),
    "range_of_motion_rad": ("0.5", "decoder.range_of_motion_rad"),
    "min_sweep_period_s": ("0.4", "decoder.min_sweep_period_s"),
    "speed_ratio": ("2", "decoder.speed_ratio"),
    "speed_encoding": ("affine", "decoder.speed_encoding"),
    "range_mv": ("25", "decoder.range_mv"),
    "command_mv": ("10", "protocol.command_mv"),
    "onset_s": ("0.25", "protocol.onset_s"),
    "brief_pulse_s": ("0.05", "protocol.brief_pulse_s"),
    "sparse_pulse_s": ("0.05", "protocol.sparse_pulse_s"),
    "sparse_pulses": ("3", "protocol.sparse_pulses"),
    "sparse_interval_s": ("0.3", "protocol.sparse_interval_s"),
    "tonic_s": ("1", "protocol.tonic_s"),
    "settle_s": ("5", "protocol.settle_s"),
    "control_dt_s": ("0.01", "rates.control_dt"),
    "physics_dt_s": ("0.0005", "rates.physics_dt"),
    "spring_k": ("2", "joint.spring_k"),
    "damping": ("3", "joint.damping"),
    "return_tolerance": ("0.1", "criteria.return_tolerance"),
    "smooth_tolerance_rad": ("0.001", "criteria.smooth_tolerance_rad"),
}


def leaf(config, dotted):
    return functools.reduce(getattr, dotted.split("."), config)


@pytest.mark.parametrize("key", sorted(OLD_KEYS))
def test_every_old_short_key_still_sets_its_leaf_of_the_tree(key):
    text, dotted = OLD_KEYS[key]
    config = apply_overrides(sj.SnsJointConfig(), [f"{key}={text}"], sj.EXPERIMENT_ID)
    assert leaf(config, dotted) != leaf(sj.SnsJointConfig(), dotted)
    dotted_keys = [dotted]
    if key == "control_dt_s":  # the old key was the traces' sampling step too
        dotted_keys.append("rates.record_dt")
    same = apply_overrides(sj.SnsJointConfig(), [f"{k}={text}" for k in dotted_keys],
                           sj.EXPERIMENT_ID)
    assert config == same


def test_the_config_is_the_librarys_parameter_classes_every_number_with_unit_and_range():
    from locomotor.analysis.joint_response import ResponseCriteria
    from locomotor.bodies.single_joint import FtiJointParams
    from locomotor.neural.decoders import MnServoParams
    from locomotor.sim.rates import Rates

    config = sj.SnsJointConfig()
    assert [type(getattr(config, f.name)) for f in dataclasses.fields(config)] == [
        FtiJointParams, MnServoParams, FlexProtocolParams, ResponseCriteria, Rates]
    numeric = [entry for entry in walk_fields(config)
               if entry.annotation in (float, int, float | None)]
    assert len(numeric) == 19
    dimensionless = {"decoder.speed_ratio", "protocol.sparse_pulses", "criteria.return_tolerance"}
    for entry in numeric:
        assert entry.bounds is not None and entry.bounds.low is not None, entry.key
        assert (entry.bounds.unit is None) == (entry.key in dimensionless), entry.key
        assert entry.doc, entry.key
    listing = format_config_tree(config).splitlines()
    assert len(listing) == 21
    assert any(line.startswith("joint.spring_k") and "a finite number >= 0 N m/rad" in line
               for line in listing)


def test_a_runs_config_json_loads_back_as_its_config(default_run, tmp_path):
    out, _, _ = default_run
    assert load_config_file(out / "config.json", sj.SnsJointConfig) == (sj.SnsJointConfig(), 0)
    changed = apply_overrides(sj.SnsJointConfig(), ["spring_k=2", "control_dt_s=0.01"],
                              sj.EXPERIMENT_ID)
    from locomotor.experiments.output import start_run

    folder = start_run(tmp_path / "changed", changed, 3)
    assert load_config_file(folder / "config.json", sj.SnsJointConfig) == (changed, 3)


def test_nothing_is_written_for_a_bad_config_or_seed(tmp_path):
    with pytest.raises(ConfigError, match="protocol.sparse_interval_s"):
        sj.SnsJointConfig(protocol=FlexProtocolParams(sparse_interval_s=0.05))
    config = sj.SnsJointConfig()
    object.__setattr__(config.protocol, "settle_s", -1.0)  # changed after construction
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="protocol.settle_s = -1.0"):
        sj.run(config, RunOptions(out_dir=out))
    with pytest.raises(ConfigError, match="seed"):
        sj.run(sj.SnsJointConfig(), RunOptions(out_dir=out, seed=-1))
    assert not out.exists()


def test_same_config_same_result_bit_for_bit(default_run, tmp_path):
    out, metrics, traces = default_run
    again = sj.run(sj.SnsJointConfig(), RunOptions(out_dir=tmp_path / "again", seed=0))
    second = np.load(tmp_path / "again" / "traces.npz")
    assert sorted(second.files) == sorted(traces)
    for key in traces:
        assert np.array_equal(second[key], traces[key]), key

    def without_clock(m):
        return {k: v for k, v in m.items() if k != "wall_seconds"}

    assert without_clock(again) == without_clock(metrics)
    assert (tmp_path / "again" / "config.json").read_text() == (out / "config.json").read_text()


def test_a_joint_that_goes_unstable_stops_the_run_naming_the_time(tmp_path, monkeypatch):
    from locomotor.sim.loop import SimulationUnstable

    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to MUJOCO_LOG.TXT in the working dir
    prepared = sj.prepare(apply_overrides(sj.SnsJointConfig(), ["settle_s=0.5"], sj.EXPERIMENT_ID))
    prepared.model.dof_damping[0] = -1e3  # a damper that pumps energy in: the joint blows up
    with pytest.raises(SimulationUnstable, match=r"simulation unstable at t = \d\.\d{4} s"):
        sj.simulate(prepared, "brief")


def test_the_servo_controller_engages_with_the_mn_activity():
    prepared = sj.prepare(sj.SnsJointConfig())
    voltage = np.array([[0.0, 0.0], [0.0, 2.5], [0.0, 20.0]])
    servo = sj.servo_of(prepared, voltage)
    assert isinstance(servo, EngagedServo)
    servo.reset(np.random.default_rng(0))
    observation = type("Observation", (), {"joint_pos": np.array([-0.2])})()
    u_min = float(prepared.decoder.min_activation_mv[0])  # R / n = 5 mV
    kp = prepared.spec.units.torque(prepared.mechanics.servo_kp)
    engaged = []
    for _ in voltage:
        goal = servo.step(observation, prepared.config.rates.control_dt)
        engaged.append((servo.signals()[2], prepared.model.actuator_gainprm[0, 0]))
        if len(engaged) == 1:  # silent MNs: torque off, the goal follows the joint
            assert goal[0] == -0.2
    assert engaged == [(0.0, 0.0), (2.5 / u_min, 2.5 / u_min * kp), (1.0, kp)]


def test_evaluate_gives_typed_metrics_that_declare_every_key_of_metrics_json(default_run):
    out, metrics, _ = default_run
    result = sj.evaluate(apply_overrides(sj.SnsJointConfig(), ["settle_s=2"], sj.EXPERIMENT_ID))
    assert isinstance(result.metrics, SnsJointMetrics)
    assert result.metrics.value("protocols.brief.peak_flexion_rad") > 0.0

    def leaves(node, path=""):
        for key, value in node.items():
            dotted = f"{path}.{key}" if path else key
            yield from leaves(value, dotted) if isinstance(value, dict) else [dotted]

    written = json.loads((out / "metrics.json").read_text())
    assert set(leaves(written)) == {key.key for key in SnsJointMetrics.keys()}
    assert written == metrics
