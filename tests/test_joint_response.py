"""The joint-response metrics (analysis/joint_response.py) on synthetic traces with known answers.

Each metric with a better direction scores a worse synthetic response worse: a joint that does
not return, a tonic flexion that slides back, sparse commands that do not accumulate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.analysis.joint_response import (
    JointTrace,
    ProtocolMetrics,
    ProtocolsMetrics,
    ResponseCriteria,
    SnsJointMetrics,
    SparseProtocolMetrics,
    TonicProtocolMetrics,
    direction_reversals,
    protocol_metrics,
    return_index,
    verdicts,
)
from locomotor.neural.mn_protocols import FlexProtocolParams

DT = 0.01
CRITERIA = ResponseCriteria()
PROTOCOL = FlexProtocolParams()


def trace(protocol: str, flexion: np.ndarray, windows: list[tuple[int, int]]) -> JointTrace:
    """A trace of the given flexion (the angle is its negative), sampled every ``DT``."""
    n = flexion.size
    return JointTrace(protocol=protocol, time_s=np.arange(1, n + 1) * DT,
                      voltage_mv=np.zeros((n, 2)), commanded_rad=-np.full(n, 1.0),
                      goal_rad=-flexion, engagement=np.zeros(n), angle_rad=-flexion,
                      velocity_rad_s=np.zeros(n), windows=windows)


def kick(peak_at: int, n: int, tau_steps: float, peak: float = 0.1) -> np.ndarray:
    """Zero, a linear rise to ``peak`` at ``peak_at`` from step 10, then an exponential decay."""
    x = np.zeros(n)
    x[10 : peak_at + 1] = np.linspace(0.0, peak, peak_at - 9)
    x[peak_at:] = peak * np.exp(-np.arange(n - peak_at) / tau_steps)
    return x


def test_return_index_and_reversals_on_known_sequences():
    x = np.array([0.0, 1.0, 0.5, 0.2, 0.04, 0.03, 0.0])
    assert return_index(x, 1, 0.05) == 4  # stays <= 0.05 from index 4 on
    assert return_index(x, 5, 0.05) == 5  # already within
    assert return_index(np.array([0.0, 1.0, 0.5, 0.2]), 1, 0.05) is None  # never
    assert direction_reversals(np.array([0.0, 1.0, 1.0, 2.0, 1.5, 1.5, 3.0])) == 2
    assert direction_reversals(np.linspace(0.0, 1.0, 5)) == 0


def test_a_joint_that_returns_scores_better_than_one_that_does_not():
    n = 1000
    good = protocol_metrics(trace("brief", kick(30, n, 50.0), [(10, 20)]), DT, PROTOCOL,
                            CRITERIA)
    stuck = protocol_metrics(trace("brief", kick(30, n, 5000.0), [(10, 20)]), DT, PROTOCOL,
                             CRITERIA)
    assert type(good) is ProtocolMetrics
    # Good: back within 5% of 0.1 after 50 ln(20) ~ 150 steps from the peak.
    assert good.returned and good.peak_flexion_rad == pytest.approx(0.1)
    assert good.return_time_from_peak_s == pytest.approx(math.ceil(50.0 * math.log(20.0)) * DT)
    # Sample i is the state at (i + 1) DT: the peak (index 30) at 0.31 s, the command's end
    # (step 20) at 0.2 s.
    assert good.peak_time_s == pytest.approx(0.31) and good.command_end_s == pytest.approx(0.2)
    assert good.return_time_s == pytest.approx(good.return_time_from_peak_s + 0.31 - 0.2)
    assert good.time_to_peak_s == pytest.approx(0.21) and good.command_onset_s == 0.1
    assert not stuck.returned and stuck.return_time_s is None
    assert stuck.final_flexion_fraction_of_peak > good.final_flexion_fraction_of_peak  # lower
    assert stuck.final_flexion_fraction_of_peak == pytest.approx(math.exp(-969 / 5000.0))


def test_a_tonic_flexion_that_slides_back_is_not_smooth():
    rise, fall = np.linspace(0.0, 1.0, 100), np.linspace(1.0, 0.0, 290)
    smooth = np.concatenate([np.zeros(10), rise, fall])
    wobbly = smooth.copy()
    wobbly[60:70] -= 0.05  # slides back in the middle of the command
    good = protocol_metrics(trace("tonic", smooth, [(10, 110)]), DT, PROTOCOL, CRITERIA)
    bad = protocol_metrics(trace("tonic", wobbly, [(10, 110)]), DT, PROTOCOL, CRITERIA)
    assert type(good) is TonicProtocolMetrics
    assert good.smooth and good.max_backslide_during_command_rad == 0.0
    assert good.direction_reversals_during_command == 0
    assert good.flexion_at_release_rad == pytest.approx(1.0)
    assert not bad.smooth
    assert bad.max_backslide_during_command_rad == pytest.approx(0.05 - 1.0 / 99)
    assert bad.direction_reversals_during_command == 2  # down, then up again
    renewed = smooth.copy()
    renewed[250:] += 0.2  # flexes again after the release
    again = protocol_metrics(trace("tonic", renewed, [(10, 110)]), DT, PROTOCOL, CRITERIA)
    assert again.max_reflexion_after_peak_rad == pytest.approx(0.2, abs=0.01)
    assert good.max_reflexion_after_peak_rad == 0.0


def test_sparse_commands_that_do_not_build_up_do_not_accumulate():
    n, windows = 600, [(10, 15), (50, 55), (90, 95)]
    rising, flat = np.zeros(n), np.zeros(n)
    for number, (first, end) in enumerate(windows):
        rising[first:end] = 0.1 * (number + 1)
        flat[first:end] = 0.1
    good = protocol_metrics(trace("sparse", rising, windows), DT, PROTOCOL, CRITERIA)
    bad = protocol_metrics(trace("sparse", flat, windows), DT, PROTOCOL, CRITERIA)
    assert type(good) is SparseProtocolMetrics
    assert good.flexion_peak_after_each_pulse_rad == pytest.approx([0.1, 0.2, 0.3])
    assert good.flexion_increments_rad == pytest.approx([0.1, 0.1])
    assert good.flexion_at_each_pulse_end_rad == pytest.approx([0.1, 0.2, 0.3])
    assert good.accumulates and not bad.accumulates
    assert good.pulse_interval_s == PROTOCOL.sparse_interval_s


def test_one_bad_protocol_fails_the_run():
    n = 1000
    brief = protocol_metrics(trace("brief", kick(30, n, 50.0), [(10, 20)]), DT, PROTOCOL, CRITERIA)
    sparse_x = np.zeros(n)
    sparse_x[10:15], sparse_x[50:55] = 0.1, 0.2
    sparse = protocol_metrics(trace("sparse", sparse_x, [(10, 15), (50, 55)]), DT, PROTOCOL,
                              CRITERIA)
    tonic = protocol_metrics(trace("tonic", kick(110, n, 50.0), [(10, 110)]), DT, PROTOCOL,
                             CRITERIA)
    good = verdicts(ProtocolsMetrics(brief=brief, sparse=sparse, tonic=tonic), CRITERIA, 0.4)
    assert good == {"passed": True, "brief_passed": True, "sparse_accumulates": True,
                    "tonic_smooth_and_returns": True,
                    "sparse_interval_shorter_than_brief_return": True}
    stuck = protocol_metrics(trace("brief", kick(30, n, 5000.0), [(10, 20)]), DT, PROTOCOL,
                             CRITERIA)
    bad = verdicts(ProtocolsMetrics(brief=stuck, sparse=sparse, tonic=tonic), CRITERIA, 0.4)
    assert not bad["passed"] and not bad["brief_passed"]
    assert not bad["sparse_interval_shorter_than_brief_return"]  # it never returns


def test_every_metric_key_is_documented_with_the_unit_its_name_says():
    keys = SnsJointMetrics.keys()
    assert len(keys) == len({key.key for key in keys}) > 60
    units = {"_s": "s", "_rad": "rad", "_deg": "deg", "_mv": "mV", "_kg_m2": "kg m^2",
             "_n_m": "N m", "_n_m_per_rad": "N m/rad", "_n_m_s_per_rad": "N m s/rad",
             "_rad_s": "rad/s", "_per_s": "1/s", "_rad_per_mv": "rad/mV"}
    for key in keys:
        assert key.doc, f"{key.key}: no description"
        suffix = max((s for s in units if key.key.endswith(s)), key=len, default=None)
        if suffix is not None:
            assert key.unit == units[suffix], key.key
    better = {key.key: key.better for key in keys if key.better}
    assert better["passed"] == "higher"
    assert better["protocols.tonic.max_backslide_during_command_rad"] == "lower"
    assert better["protocols.sparse.accumulates"] == "higher"


def test_response_criteria_refuse_values_outside_their_bounds():
    with pytest.raises(ValueError, match=r"^return_tolerance = 1.5: expected a finite number in "
                                         r"\(0, 1\)$"):
        ResponseCriteria(return_tolerance=1.5)
    with pytest.raises(ValueError, match=r"^smooth_tolerance_rad = -0.1: expected a finite "
                                         r"number >= 0 rad$"):
        ResponseCriteria(smooth_tolerance_rad=-0.1)
