"""Experiment sns-walk-v1: the Drosophibot walker walking, turning and walking backward."""

from __future__ import annotations

import json

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary
from locomotor.analysis.sns_walk_metrics import MEASURED_KEYS, peak_shares
from locomotor.bodies.hexapod import drosophibot
from locomotor.experiments import sns_walk
from locomotor.experiments.config import ConfigError, apply_overrides
from locomotor.experiments.registry import RunOptions


def _config(**settings):
    """A config from --set style overrides (short keys such as ``translation`` included)."""
    settings = {"duration": 16.0, "warmup_s": 6.0, **settings}
    overrides = [f"{key}={value}" for key, value in settings.items()]
    return apply_overrides(sns_walk.SnsWalkConfig(), overrides, "sns-walk-v1")


def _walk(**settings):
    config = _config(**settings)
    prepared = sns_walk.prepare(config)
    result = prepared.loop.run(config.duration, np.random.default_rng(0))
    assert result.unstable is None
    return sns_walk.measure_walk(prepared, result).as_dict()


@pytest.fixture(scope="module")
def forward(tmp_path_factory):
    out = tmp_path_factory.mktemp("sns_walk")
    config = sns_walk.SnsWalkConfig()  # the acceptance run: 60 s after 30 s of settling
    sns_walk.run(config, RunOptions(out_dir=out, progress=False))
    return out, json.loads((out / "metrics.json").read_text())


def test_it_walks_forward_at_the_papers_pace(forward):
    _, metrics = forward
    assert metrics["falls"] == 0
    assert 0.0375 <= metrics["speed_m_per_s"] <= 0.0625  # 5 cm/s within 25%
    assert 1.6 <= metrics["step_period_s"] <= 2.4  # 2 s within 20%
    assert 0.6 <= metrics["tcs"] <= 0.85
    # Every step episode counts (README: 54, none with a leg that did not swing).
    assert metrics["tcs_episodes"] >= 45 and metrics["tcs_skipped"] == 0
    assert abs(metrics["heading_drift_deg"]) < 20


def test_front_legs_extend_the_fti_in_swing_the_others_flex(forward):
    _, metrics = forward
    swing, stance = metrics["fti_change_in_swing_deg"], metrics["fti_change_in_stance_deg"]
    for leg in ("L1", "R1"):
        assert swing[leg] > 5 and stance[leg] < -5
    for leg in ("L2", "L3", "R2", "R3"):
        assert swing[leg] < -5 and stance[leg] > 5


def test_the_reflex_keeps_the_feet_out_of_the_ground(forward):
    _, metrics = forward
    for leg, without in metrics["ground_penetration_without_reflex_femur"].items():
        assert metrics["ground_penetration_with_reflex_femur"][leg] < 0.25 * without


def test_the_load_peak_is_placed_within_each_interval():
    rising = np.tile(np.arange(10.0), 3)  # three intervals, each peaking at its end
    intervals = [(0, 10), (10, 20), (20, 30)]
    assert peak_shares(rising, intervals) == pytest.approx(1.0)
    assert peak_shares(-rising, intervals) == pytest.approx(0.0)
    assert peak_shares(rising, [(0, 2)]) is None  # too short to place a peak


def test_the_front_legs_load_peaks_late_in_stance_the_others_early(forward):
    # Paper fig. 8d: the front legs' tarsal load peaks at the end of stance, the middle and
    # hind legs' near its beginning (stance: the foot's ground contact).
    _, metrics = forward
    share = metrics["load_peak_share_of_contact"]
    for leg in ("L1", "R1"):
        assert share[leg] > 0.6, leg
    for leg in ("L2", "L3", "R2", "R3"):
        assert share[leg] < 0.5, leg


def test_the_gait_has_settled_before_it_is_measured(forward):
    # The walk starts from a synchronous tripod and settles within the 30 s warm-up; then its
    # coordination and speed hold (the gait that drifts changes both within a minute).
    out, _ = forward
    spec = drosophibot()
    data = np.load(out / "timeseries.npz")
    time, dt = data["time"], float(data["time"][1] - data["time"][0])
    halves = []
    for start, end in ((30.0, 60.0), (60.0, 90.0)):
        keep = (time >= start) & (time < end)
        halves.append(gait_summary(data["foot_contact"][keep], data["body_pos"][keep],
                                   data["body_quat"][keep], dt, spec.body_length,
                                   warmup_s=0.0, min_height=0.5 * spec.standing_height,
                                   min_run_s=0.1))
    assert abs(halves[0]["tcs"] - halves[1]["tcs"]) < 0.03
    assert halves[1]["speed_m_s"] == pytest.approx(halves[0]["speed_m_s"], rel=0.03)


def test_the_load_peak_is_reported_by_contact_and_by_network_stance(forward):
    _, metrics = forward
    for key in ("load_peak_share_of_contact", "load_peak_share_of_network_stance"):
        assert all(0.0 <= share <= 1.0 for share in metrics[key].values()), key


def test_outputs(forward):
    out, _ = forward
    for name in ("stepping_diagram.png", "joint_traces.png", "load_and_strain.png",
                 "com_path.png", "timeseries.npz", "config.json", "model.xml", "wiring.txt"):
        assert (out / name).exists(), name


def test_backward_walking():
    metrics = _walk(translation=-1.0)
    assert metrics["falls"] == 0 and metrics["speed_m_per_s"] < -0.03


def test_the_turn_rate_grows_with_the_rotation_command():
    rates = [_walk(translation=0.0, rotation=r)["turn_rate_deg_per_s"] for r in (0.5, 0.75, 1.0)]
    assert rates[0] > 2.0 and rates[0] < rates[1] < rates[2]
    right = _walk(translation=0.0, rotation=-0.75)["turn_rate_deg_per_s"]
    assert right < -2.0


def test_a_curve_turns_the_way_the_rotation_command_says():
    # Measured, like the straight walk, after 30 s of settling.
    for rotation in (0.25, -0.25):
        metrics = _walk(translation=0.75, rotation=rotation, duration=90.0, warmup_s=30.0)
        assert metrics["falls"] == 0 and metrics["speed_m_per_s"] > 0.03
        assert np.sign(metrics["turn_rate_deg_per_s"]) == np.sign(rotation)
        assert abs(metrics["turn_rate_deg_per_s"]) > 0.3


@pytest.mark.parametrize(("settings", "field"), [
    ({"rotation": 1.5}, "rotation"),
    ({"translation": -2.0}, "translation"),
    ({"translation": 0.0, "rotation": 0.0}, "translation"),
    ({"translation": 1.0, "rotation": 0.5}, "right legs' stance command"),
    ({"duration": -1.0}, "duration"),
    ({"warmup_s": 100.0}, "warmup_s"),
])
def test_bad_commands_are_refused(settings, field):
    with pytest.raises(ConfigError, match=field):
        _config(**settings)


def test_every_parameter_of_the_walker_is_a_dotted_key():
    config = apply_overrides(sns_walk.SnsWalkConfig(), [
        "walker.interface.strain_tau_s=0.25", "walker.rule1_g_us=2", "rates.record_dt=0.01",
        "walker.neural_dt_ms=1",
    ], "sns-walk-v1")
    assert config.walker.interface.strain_tau_s == 0.25
    assert config.walker.rule1_g_us == 2.0 and config.walker.neural_dt_ms == 1.0
    assert config.rates.record_dt == 0.01
    assert config.walker.interface.ctr_sweep_period_s == 0.25  # the rest as it was


@pytest.mark.parametrize(("override", "message"), [
    # A 3 ms neural step does not divide the 10 ms control step: refused, not rounded.
    ("walker.neural_dt_ms=3", r"walker.neural_dt_ms = 3.0: expected a whole fraction of the "
                              r"control step, 10 ms \(the nearest are 2.5 and 3.33333 ms\)"),
    ("walker.interface.strain_tau_s=0", r"walker.interface.strain_tau_s = 0.0: expected a "
                                        r"finite number > 0 s"),
    ("rates.control_dt=0.0015", r"control_dt = 0.0015: expected a whole multiple of "
                                r"physics_dt"),
])
def test_a_bad_walker_or_rate_is_refused_by_its_dotted_key(override, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(sns_walk.SnsWalkConfig(), [override], "sns-walk-v1")


def test_a_walk_unstable_before_its_warm_up_ends_reports_what_it_has(forward, tmp_path,
                                                                      monkeypatch):
    # NaN commands from 0.5 s on, in a run whose warm-up ends at 1 s: MuJoCo refuses them,
    # the run stops, and the metrics of the walk after the warm-up cannot exist.
    step = sns_walk.SnsWalker.step

    def failing_step(self, observation, dt):
        command = step(self, observation, dt)
        return command * np.nan if observation.time >= 0.5 else command

    monkeypatch.setattr(sns_walk.SnsWalker, "step", failing_step)
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    config = sns_walk.SnsWalkConfig(duration=2.0, warmup_s=1.0)
    metrics = sns_walk.run(config, RunOptions(out_dir=tmp_path / "run", progress=False))
    assert "t = 0.5000" in metrics["unstable"] and "BADCTRL" in metrics["unstable"]
    _, healthy = forward
    assert metrics.keys() == healthy.keys()  # the same report, with what is missing None
    for key in MEASURED_KEYS:
        assert metrics[key] is None, key
    assert metrics["sim_seconds"] == pytest.approx(0.51)
    assert metrics["ctr_reflex_r_squared"] == healthy["ctr_reflex_r_squared"]
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert written["unstable"] == metrics["unstable"] and written["tcs"] is None
    with np.load(tmp_path / "run" / "timeseries.npz") as series:
        assert series["time"][-1] == pytest.approx(0.5)
