"""The typed metrics of walknet-v1, walknet-compare-v1 and sns-walk-v1, and what they measure.

Each experiment's ``evaluate`` gives an instance of its metrics class, and every key its
``metrics.json`` holds is one the class declares before any run (``Metrics.keys()``).
The metric functions of :mod:`locomotor.analysis` are checked on synthetic walks whose
answer is known, a worse walk scoring worse.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from locomotor.analysis.legs import joint_column, leg_joint_names
from locomotor.analysis.sns_walk_metrics import SnsWalkMetrics, leg_patterns
from locomotor.analysis.walknet_compare_metrics import (
    WalknetCompareMetrics,
    comparison_metrics,
    reduction,
)
from locomotor.analysis.walknet_metrics import (
    WalknetMetrics,
    WalknetWalkMetrics,
    path_speed,
    push_response,
)
from locomotor.experiments.config import apply_overrides
from locomotor.experiments.registry import get
from locomotor.sim.recorder import Recording
from support.metric_keys import undeclared

RECORDED = json.loads((Path(__file__).parent / "data" / "metrics_seed0_short.json")
                      .read_text())["experiments"]
CLASSES = {"walknet-v1": WalknetMetrics, "walknet-compare-v1": WalknetCompareMetrics,
           "sns-walk-v1": SnsWalkMetrics}


def test_undeclared_finds_a_key_the_class_does_not_declare():
    written = {"tcs": 0.5, "duty_factor": {"L1": 0.5}, "virtual_sensors": {"learn_s": 2.0},
               "new_metric": 1.0}
    assert undeclared(written, WalknetMetrics) == ["new_metric"]
    assert undeclared({"virtual_sensors": {"learn_s": 2.0, "extra": 1}}, WalknetMetrics) \
        == ["virtual_sensors.extra"]
    arms = {"arms": {"rules_on": {"tcs": 0.5, "oops": 1}}, "seed": 0}
    assert undeclared(arms, WalknetCompareMetrics) == ["arms.rules_on.oops"]


# walknet-compare-v1's four arms are checked so in tests/test_walknet.py, where they walk.
@pytest.mark.parametrize("experiment_id, extra", [
    ("walknet-v1", []),
    ("walknet-v1", ["sensors=virtual", "learn_s=1.4", "duration=0.6"]),
    ("sns-walk-v1", []),
])
def test_evaluate_gives_its_class_and_every_key_written_is_declared(experiment_id, extra,
                                                                      tmp_path):
    """The recorded short config (with ``extra``): evaluate's metrics are an instance of the
    experiment's class, and metrics.json holds no key the class does not declare."""
    import importlib

    from locomotor.experiments.registry import specs

    experiment = get(experiment_id)
    config = apply_overrides(experiment.default_config,
                             [*RECORDED[experiment_id]["overrides"], *extra], experiment_id)
    module = importlib.import_module(specs()[experiment_id].run.split(":")[0])
    result = module.evaluate(config, 0)
    assert type(result.metrics) is CLASSES[experiment_id]
    module.report(result, tmp_path / "run")
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert undeclared(written, CLASSES[experiment_id]) == []
    assert written == result.metrics.ended(
        written["compile_seconds"], written["interrupted"], written["notes"]).as_dict()


@pytest.mark.parametrize("experiment_id", sorted(CLASSES))
def test_every_numeric_config_leaf_declares_its_range(experiment_id):
    """What ``locomotor show ID`` prints: a range (and a unit where there is one) for every
    number of the config tree, the controller's own parameters included."""
    from locomotor.parameters import walk_fields

    def numeric(value):
        items = value if isinstance(value, tuple) else (value,)
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in items)

    config = get(experiment_id).default_config
    bare = [entry.key for entry in walk_fields(config)
            if numeric(entry.value) and entry.bounds is None]
    assert bare == []
    assert all(entry.doc for entry in walk_fields(config))


# --- Walknet: pushes, path speed, a walk too short to measure ------------------------------


def _pushed_walk(push_speed, push_times=(1.0, 2.0), dt=0.01, duration=3.0):
    """A thorax walking straight along x at 1 m/s, thrown sideways at ``push_speed`` m/s
    for 0.05 s at each push."""
    times = np.arange(0.0, duration, dt)
    sideways = np.zeros_like(times)
    for start in push_times:
        sideways[(times >= start) & (times < start + 0.05)] = push_speed
    body_pos = np.column_stack([times, np.cumsum(sideways) * dt, np.zeros_like(times)])
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (times.size, 1))  # heading along x
    pushes = SimpleNamespace(times=np.array(push_times), duration_s=0.05)
    return pushes, times, body_pos, quat


def test_a_harder_push_scores_a_higher_peak_sideways_speed():
    soft = push_response(*_pushed_walk(0.2), body_length=0.5)
    hard = push_response(*_pushed_walk(0.6), body_length=0.5)
    assert soft["pushes"] == hard["pushes"] == 2
    assert hard["push_peak_sideways_speed_bl_per_s"] > soft["push_peak_sideways_speed_bl_per_s"]
    # The peak is the push's own speed; the walk between the pushes goes straight.
    assert hard["push_peak_sideways_speed_bl_per_s"] == pytest.approx(0.6 / 0.5)
    assert hard["quiet_sideways_speed_bl_per_s"] == pytest.approx(0.0, abs=1e-9)


def test_pushes_outside_the_walk_are_counted_as_none_and_written_null():
    measured = push_response(*_pushed_walk(0.6, push_times=(5.0,)), body_length=0.5)
    assert measured["pushes"] == 0 and math.isnan(measured["push_peak_sideways_speed_bl_per_s"])
    ran = {"sim_seconds": 3.0, "wall_seconds": 1.0, "real_time_factor": 3.0,
           "rules": "on", "attitude": "off", "perturb": "pushes", "measured_from_s": 0.5}
    written = WalknetWalkMetrics(**ran, **measured).as_dict()
    assert written["pushes"] == 0 and written["push_peak_sideways_speed_bl_per_s"] is None
    unpushed = WalknetWalkMetrics(**{**ran, "perturb": "none"}).as_dict()
    assert "pushes" not in unpushed and "push_peak_sideways_speed_bl_per_s" not in unpushed


def test_a_walk_too_short_to_measure_writes_only_how_it_ran():
    ran = {"sim_seconds": 0.002, "wall_seconds": 1.0, "real_time_factor": 0.002,
           "rules": "on", "attitude": "off", "perturb": "none"}
    assert sorted(WalknetWalkMetrics(**ran).as_dict()) == sorted([*ran, "unstable"])


def test_path_speed_keeps_a_curved_walk_at_its_speed_and_a_slower_walk_slower():
    times = np.arange(0.0, 10.0, 0.01)
    starts = times[::20]  # a step cycle every 0.2 s
    straight = np.column_stack([times, np.zeros_like(times), np.zeros_like(times)])
    angle = times / 5.0  # a circle of 5 m radius at 1 m/s
    curved = np.column_stack([5 * np.sin(angle), 5 * (1 - np.cos(angle)), np.zeros_like(times)])
    assert path_speed(times, straight, starts) == pytest.approx(1.0)
    assert path_speed(times, curved, starts) == pytest.approx(1.0, rel=1e-3)
    assert path_speed(times, 0.5 * straight, starts) == pytest.approx(0.5)
    assert path_speed(times, straight, starts[:2]) is None  # fewer than 3 cycles


# --- walknet-compare: the reductions ----------------------------------------------------


def _arm(rms_roll):
    return WalknetWalkMetrics(sim_seconds=1.0, wall_seconds=1.0, real_time_factor=1.0,
                              rules="on", attitude="on", perturb="terrain",
                              rms_roll_deg=rms_roll, measured_from_s=0.5, tcs=math.nan)


def test_an_attitude_controller_that_levels_less_scores_a_smaller_reduction():
    off = _arm(2.0)
    good = comparison_metrics({"attitude_off": off, "attitude_on": _arm(0.5),
                               "rules_on": _arm(1.0)}, seed=0)
    worse = comparison_metrics({"attitude_off": off, "attitude_on": _arm(3.0)}, seed=0)
    assert good.rms_roll_reduction == pytest.approx(0.75)
    assert worse.rms_roll_reduction == pytest.approx(-0.5)
    assert worse.rms_roll_reduction < good.rms_roll_reduction
    assert good.rms_roll_deg_attitude_on == 0.5
    # An arm that did not walk, or a value not measured (NaN), compares to nothing.
    alone = comparison_metrics({"attitude_off": off, "attitude_on": None}, seed=0)
    assert alone.rms_roll_reduction is None and alone.rms_roll_deg_attitude_on is None
    assert good.tcs_rules_on is None and reduction(0.0, 1.0) is None


# --- sns-walk: leg patterns of any body, by the recording's names ------------------------


def _recording(leg_names, n=400, dt=0.02):
    """Legs alternating 50-sample network stances and swings; the FTi flexes 0.2 deg a
    sample in stance and extends as fast in swing; the load peaks at the stance's end."""
    n_legs = len(leg_names)
    joints = ("ThC", "CTr", "FTi")
    stance = (np.arange(n) // 50) % 2 == 0
    rate = np.where(stance, -0.2, 0.2)
    fti = np.radians(np.concatenate([[0.0], np.cumsum(rate)[:-1]]))
    load = np.where(stance, np.arange(n) % 50, 0.0)
    signals = np.column_stack([column for _ in leg_names for column in (stance, load)])
    joint_pos = np.zeros((n, 3 * n_legs))
    joint_pos[:, 2::3] = fti[:, None]
    zeros = np.zeros((n, n_legs))
    return Recording(
        time=np.arange(n) * dt, joint_pos=joint_pos, joint_vel=0 * joint_pos,
        joint_cmd=0 * joint_pos, foot_force=zeros, foot_contact=np.tile(stance[:, None],
                                                                         (1, n_legs)),
        foot_clearance=zeros, body_pos=np.zeros((n, 3)),
        body_quat=np.tile([1.0, 0, 0, 0], (n, 1)), signals=signals,
        joint_names=tuple(f"{leg}_{joint}" for leg in leg_names for joint in joints),
        leg_names=tuple(leg_names),
        signal_names=tuple(f"{leg}_{name}" for leg in leg_names for name in ("stance", "load")),
    )


def test_leg_patterns_name_the_recordings_legs_whatever_their_number():
    rec = _recording(("LF", "RF", "LH", "RH"))
    patterns = leg_patterns(rec, warmup_s=0.0, record_dt=0.02)
    for values in patterns.values():
        assert list(values) == ["LF", "RF", "LH", "RH"]
    # 50 samples of stance: from its first sample to its last the FTi flexes 49 x 0.2 deg.
    assert patterns["fti_change_in_stance_deg"]["LF"] == pytest.approx(-9.8)
    assert patterns["fti_change_in_swing_deg"]["RH"] == pytest.approx(9.8)
    assert patterns["load_peak_share_of_network_stance"]["LH"] == pytest.approx(1.0)
    assert leg_joint_names(rec) == ("ThC", "CTr", "FTi")
    with pytest.raises(KeyError, match="joint 'LF_TiTar': the recording has LF_ThC"):
        joint_column(rec, "LF", "TiTar")
