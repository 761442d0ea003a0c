"""Climbing trials: approach, RFG attempts, re-tests, time-out, repeatability."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.experiments.hexapod_cpg import HexapodCpgStepConfig, prepare
from locomotor.learn.climb_trial import ClimbTrial, TrialConfig
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase, ClimbSensor, StepEdge

HEIGHT, EDGE = 0.9e-3, 11e-3


@pytest.fixture(scope="module")
def trial():
    prepared = prepare(HexapodCpgStepConfig(duration=2.0, step_height=HEIGHT,
                                            step_distance=EDGE))
    loop = prepared.loop
    sensor = ClimbSensor(loop.model, loop.index, loop.units, StepEdge(EDGE, HEIGHT, 8e-4, 1e-4))
    config = TrialConfig(period_s=prepared.config.period_s, attempt_cycles=2.0, max_events=4)
    return ClimbTrial(loop, sensor, config)


def test_a_trial_times_out_after_its_events_and_each_attempt_stays_in_bounds(trial):
    result = trial.run(np.random.default_rng(0))
    assert result.unstable is None
    assert len(result.events) == 4 and not result.climbed and result.cumulative_reward == 0.0
    for event in result.events:
        params = CLIMB_PARAMETERS[ClimbPhase(event.phase)]
        assert all(p.low <= v <= p.high for p, v in zip(params, event.values, strict=True))
        assert event.reward == (1.0 / (1.0 + event.energy) if event.success else 0.0)
        assert event.energy > 0.0


def test_the_same_seed_gives_the_same_trial_bit_for_bit(trial):
    first = trial.run(np.random.default_rng(5))
    second = trial.run(np.random.default_rng(5))
    assert first.events == second.events
    assert first.sim_seconds == second.sim_seconds


def test_given_values_replace_the_rfg_draws(trial):
    given = {phase: tuple(0.5 * (p.low + p.high) for p in params)
             for phase, params in CLIMB_PARAMETERS.items()}
    result = trial.run(np.random.default_rng(1), choose=lambda phase, rfg: np.array(given[phase]))
    assert result.events and all(e.values == given[ClimbPhase(e.phase)] for e in result.events)


def test_a_walker_kept_from_the_step_times_out_in_the_approach(trial):
    result = trial.run(np.random.default_rng(0), start_offset=-0.2)  # 20 cm back
    assert result.events == [] and result.reached == ClimbPhase.APPROACH


def test_bad_trial_settings_are_named():
    with pytest.raises(ValueError, match="attempt_cycles"):
        TrialConfig(period_s=0.1, attempt_cycles=0.0)
    with pytest.raises(ValueError, match="max_events"):
        TrialConfig(period_s=0.1, max_events=0)
