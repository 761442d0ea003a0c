"""The climbing experiments' typed metrics: declared keys, units, and counts from the trials.

The campaign's counts are checked against hand counts of synthetic trial records, and a
campaign that climbs less, or whose successes the re-test rejects, scores worse.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from locomotor.analysis.climb_metrics import (
    ClimbLearnMetrics,
    ClimbRunMetrics,
    ClimbStairsMetrics,
    ClimbTestMetrics,
    PhaseOutcome,
    campaign_metrics,
    named_values,
    stairs_counts,
)
from locomotor.learn.climbing import PARAMETER_NAMES
from support.metric_keys import undeclared

CLASSES = {"climb-learn-v1": ClimbLearnMetrics, "climb-test-v1": ClimbTestMetrics,
           "climb-stairs-v1": ClimbStairsMetrics}
TIMING = {"climb-learn-v1": {"wall_seconds_this_call", "compile_seconds"},
          "climb-test-v1": {"wall_seconds", "compile_seconds"},
          "climb-stairs-v1": {"wall_seconds", "compile_seconds"}}


@pytest.mark.parametrize("experiment_id", sorted(CLASSES))
def test_the_class_declares_every_key_metrics_json_has(experiment_id):
    # What the recorded run wrote, but for the timing keys, which a run writes too.
    recording = Path(__file__).parent / "data" / "metrics_seed0_short.json"
    recorded = json.loads(recording.read_text())["experiments"][experiment_id]["metrics"]
    written = {**recorded,
               **dict.fromkeys(TIMING[experiment_id], 1.0)}
    assert undeclared(written, CLASSES[experiment_id]) == []
    # and declares no key that metrics.json lacks
    declared = {entry.key.split(".")[0] for entry in CLASSES[experiment_id].keys()}
    assert declared == set(written)


def test_a_memory_not_trained_is_declared_and_a_key_it_lacks_is_found():
    assert undeclared({"memory": None}, ClimbLearnMetrics) == []
    assert undeclared({"memory": {"folder": "memory", "oops": 1}}, ClimbLearnMetrics) == \
        ["memory.oops"]
    assert undeclared({"best_trial": None, "phase_outcomes": {"1": {"attempts": 3, "x": 0}}},
                      ClimbLearnMetrics) == ["phase_outcomes.1.x"]


@pytest.mark.parametrize("experiment_id", sorted(CLASSES))
def test_every_key_is_documented_and_the_shared_ones_are_declared_once(experiment_id):
    keys = CLASSES[experiment_id].keys()
    assert all(entry.doc for entry in keys), [e.key for e in keys if not e.doc]
    assert issubclass(CLASSES[experiment_id], ClimbRunMetrics)
    units = {entry.key: entry.unit for entry in keys}
    better = {entry.key: entry.better for entry in keys}
    assert units["compile_seconds"] == "s" and better["trials"] is None
    climbs = "flights_climbed" if experiment_id == "climb-stairs-v1" else "climbs"
    assert better[climbs] == "higher"


def test_the_directions_that_an_optimiser_reads():
    learn = {entry.key: entry for entry in ClimbLearnMetrics.keys()}
    assert learn["best_cumulative_reward"].better == "higher"
    assert learn["unstable_trials"].better == "lower"
    assert learn["memory.mse_last_epoch"].unit == "rad^2"
    assert learn["step_height_m"].unit == "m"
    test = {entry.key: entry for entry in ClimbTestMetrics.keys()}
    assert test["success_rate"].better == "higher" and test["values_used.*"].unit == "rad"


def _event(phase, success, reward=0.0, rejected=False):
    return {"phase": phase, "success": success, "reward": reward,
            "rejected_by_retest": rejected}


def _record(index, events, climbed=False, reward=0.0, accepted=None, unstable=None):
    return {"trial": index, "events": events, "climbed": climbed, "cumulative_reward": reward,
            "reached_phase": max([e["phase"] for e in events] or [0]) + climbed,
            "sim_seconds": 1.5, "unstable": unstable, "accepted": accepted or {}}


ACCEPTED = {"1": [0.1, 0.2, 0.3, 0.4], "2": [0.5, 0.6], "3": [0.7, 0.8, 0.9, 1.0]}


def _campaign(records, best):
    fields = campaign_metrics(records, best, PARAMETER_NAMES, step_height_m=0.9e-3,
                              trials_run_this_call=len(records), wall_seconds_this_call=1.0)
    return ClimbLearnMetrics(**fields)


def test_the_campaign_counts_what_its_records_hold():
    climbed = [_event(1, True, 0.4), _event(2, False), _event(2, True, 0.3, ),
               _event(3, True, 0.2)]
    rejected = [_event(1, False, rejected=True), _event(1, True, 0.5), _event(2, False)]
    records = [_record(0, rejected, unstable="at t = 1 s"),
               _record(1, climbed, True, 0.9, ACCEPTED)]
    metrics = _campaign(records, 1)
    assert metrics.phase_outcomes == {"1": PhaseOutcome(3, 2, 1), "2": PhaseOutcome(3, 1, 0),
                                      "3": PhaseOutcome(1, 1, 0)}
    assert (metrics.trials, metrics.climbs, metrics.events_total) == (2, 1, 7)
    assert metrics.sim_seconds_total == 3.0 and metrics.unstable_trials == 1
    assert metrics.best_cumulative_reward == 0.9
    assert metrics.best_parameters["front_coxa_bias"] == 0.1
    assert metrics.best_parameters["hind_femur_gain"] == 1.0
    assert list(metrics.best_parameters) == [n for names in PARAMETER_NAMES.values()
                                             for n in names]
    plain = metrics.as_dict()
    assert plain["phase_outcomes"]["1"] == {"attempts": 3, "successes": 2,
                                            "rejected_by_retest": 1}
    assert plain["memory"] is None and plain["notes"] == [] and plain["interrupted"] is False
    json.dumps(plain, allow_nan=False)


def test_a_campaign_that_climbs_less_or_is_rejected_more_scores_worse():
    good = _campaign([_record(0, [_event(1, True, 0.5), _event(2, True, 0.5),
                                  _event(3, True, 0.5)], True, 1.5, ACCEPTED)], 0)
    bad = _campaign([_record(0, [_event(1, False, rejected=True), _event(1, True, 0.5),
                                 _event(2, False)])], None)
    assert bad.climbs < good.climbs
    assert bad.value("phase_outcomes.1.rejected_by_retest") > \
        good.value("phase_outcomes.1.rejected_by_retest")
    assert bad.best_cumulative_reward is None and bad.best_trial is None


def test_values_by_phase_are_named_in_order_whatever_the_phase_keys():
    by_int = named_values(PARAMETER_NAMES, {int(k): v for k, v in ACCEPTED.items()})
    assert by_int == named_values(PARAMETER_NAMES, ACCEPTED)
    assert list(by_int.values()) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]


def test_stairs_count_flights_and_each_stair():
    counts = stairs_counts([3, 0, 2, 3, 1], 3)
    assert counts["flights_climbed"] == 2
    assert counts["climbed_per_stair"] == [4, 3, 2]
    assert stairs_counts([0, 0], 3)["climbed_per_stair"] == [0, 0, 0]  # none climbed: worse


def test_evaluate_measures_an_instance_and_report_writes_it(tmp_path):
    from locomotor.experiments import climb_test
    from locomotor.experiments.config import apply_overrides

    config = apply_overrides(climb_test.ClimbTestConfig(), ["trials=1", "attempt_cycles=2"],
                             "climb-test-v1")
    result = climb_test.evaluate(config, 0)
    assert type(result.metrics) is ClimbTestMetrics
    assert result.metrics.value("furthest_phase_per_trial") == [1]  # as recorded
    assert result.metrics.compile_seconds is None  # measured by the report
    written = climb_test.report(result, tmp_path / "run")
    assert json.loads((tmp_path / "run" / "metrics.json").read_text()) == written
    assert undeclared(written, ClimbTestMetrics) == []
    assert written == result.metrics.ended(
        written["compile_seconds"], written["interrupted"], written["notes"]).as_dict()
