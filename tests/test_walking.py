"""Closed-loop walking of the phase-locked CPG walker, measured as the issue asks."""

import numpy as np
import pytest

from locomotor.control.cpg_walker import CpgMotorParams
from locomotor.control.gaits import Gait
from locomotor.experiments.hexapod_cpg import (
    BodyName,
    HexapodCpgConfig,
    HexapodCpgStepConfig,
    measure,
    prepare,
)


def walk(seed=0, gait=Gait.TRIPOD, **overrides):
    prepared = prepare(HexapodCpgConfig(walker=CpgMotorParams(gait=gait), **overrides))
    result = prepared.loop.run(prepared.config.duration, np.random.default_rng(seed))
    assert result.unstable is None
    return measure(prepared, result).as_dict()


def test_fly_tripod_walks_ten_seconds():
    metrics = walk(duration=10.0)
    assert metrics["falls"] == 0
    assert metrics["tcs"] >= 0.8
    # Drosophila walks at roughly 2-15 body lengths per second.
    assert 2.0 <= metrics["speed_bl_per_s"] <= 15.0
    # Worst touch-down phase error of any leg in any cycle, and every leg's phase
    # concentrated (resultant length 1 = the same phase every cycle).
    assert metrics["max_leg_phase_error"] <= 0.1
    assert min(metrics["leg_phase_resultant"].values()) >= 0.95
    assert metrics["legs_without_touchdowns"] == []
    assert metrics["tcs_skipped"] == 0
    assert metrics["max_legs_in_swing"] <= 3
    assert abs(metrics["heading_drift_deg"]) < 10.0


def test_walk_metrics_fail_legs_that_stop_stepping():
    prepared = prepare(HexapodCpgConfig(duration=2.5))
    result = prepared.loop.run(prepared.config.duration, np.random.default_rng(0))
    clean = measure(prepared, result).as_dict()
    contacts = result.recording.foot_contact
    contacts[:, 5] = False  # R3 as if it never touched down
    contacts[:, 1] = True  # L2, the other middle leg of its tripod, stuck in stance
    broken = measure(prepared, result).as_dict()
    # A leg stuck in stance never touches down either: neither leg steps.
    assert broken["legs_without_touchdowns"] == ["L2", "R3"]
    assert broken["leg_phase_error"]["L2"] == broken["leg_phase_error"]["R3"] == 0.5
    assert broken["max_leg_phase_error"] == 0.5
    assert broken["leg_phase_resultant"]["R3"] == 0.0
    # Tripod {R1, L2, R3} no longer swings together: its episodes score 0.
    assert broken["tcs_skipped"] >= clean["tcs_episodes"] // 2 - 1
    assert broken["tcs"] <= 0.55 * clean["tcs"]


@pytest.mark.parametrize("gait", [Gait.TETRAPOD, Gait.WAVE])
@pytest.mark.parametrize("seed", [1, 2])
def test_gaits_lock_to_their_phases_from_random_states(gait, seed):
    metrics = walk(seed=seed, gait=gait, duration=4.0)
    assert metrics["falls"] == 0
    for leg, expected in metrics["expected_leg_phases"].items():
        measured = metrics["leg_phases"][leg]
        error = abs((measured - expected + 0.5) % 1.0 - 0.5)
        assert error <= 0.1, (leg, measured, expected)
    # Not only on average: in every cycle, with every leg stepping.
    assert metrics["max_leg_phase_error"] <= 0.1
    assert min(metrics["leg_phase_resultant"].values()) >= 0.95
    assert metrics["legs_without_touchdowns"] == []


def test_wave_keeps_five_legs_down_and_tetrapod_four():
    wave = walk(gait=Gait.WAVE, duration=3.0)
    tetrapod = walk(gait=Gait.TETRAPOD, duration=3.0)
    assert wave["max_legs_in_swing"] <= 2
    assert min(wave["duty_factor"].values()) > 0.75
    assert tetrapod["max_legs_in_swing"] <= 3
    assert 0.6 < np.mean(list(tetrapod["duty_factor"].values())) < 0.8


def test_drosophibot_walks():
    metrics = walk(body=BodyName.DROSOPHIBOT, duration=30.0)
    assert metrics["falls"] == 0
    assert metrics["speed_m_per_s"] > 0.02
    assert metrics["tcs"] > 0.6


def test_unadapted_walker_does_not_climb_the_paper_step():
    prepared = prepare(HexapodCpgStepConfig(duration=3.0))
    result = prepared.loop.run(prepared.config.duration, np.random.default_rng(0))
    metrics = measure(prepared, result).as_dict()
    assert metrics["step_height_m"] == pytest.approx(0.9e-3)
    assert not metrics["climbed"]
    assert metrics["max_x_m"] < metrics["step_distance_m"] + 3.2e-3
