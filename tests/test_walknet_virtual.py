"""Virtual sensors of the Walknet controller: learned timing, CPG replacement, estimator."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary
from locomotor.control.walknet import kernel
from locomotor.control.walknet.controller import TRIPOD_A, WalknetController, WalknetParams
from locomotor.control.walknet.reference import (
    EARLY_STANCE,
    EARLY_SWING,
    N_LEGS,
    N_PHASES,
)
from locomotor.control.walknet.virtual import (
    EstimatingController,
    LearnedTiming,
    PhaseEstimator,
    VirtualSensors,
    learn_timing,
)
from locomotor.neural.arena import edge_phase_error
from locomotor.sim.loop import hexapod_loop
from locomotor.sim.rates import Rates

PERIOD = 0.25
# Phase (cycles after L1's stance onset) at which each leg enters each phase.
PHASES = np.array(
    [
        [0.0, 0.15, 0.6, 0.8],
        [0.5, 0.62, 0.05, 0.3],
        [0.97, 0.1, 0.55, 0.75],
        [0.45, 0.6, 0.02, 0.25],
        [0.03, 0.2, 0.61, 0.83],
        [0.52, 0.66, 0.07, 0.31],
    ]
)


def synthetic_log(period=PERIOD, phases=PHASES, t0=1.0, n_cycles=10):
    """A perfectly periodic event log, a start-up transient of another timing before t0,
    and blocked-start codes (to be ignored)."""
    events = []
    for k in range(-3, 0):  # transient: period 0.4, everything at phase 0.3
        for leg in range(N_LEGS):
            for p in range(N_PHASES):
                events.append((t0 + 0.4 * (k + 0.3) - 0.05, leg, p))
    for k in range(n_cycles):
        for leg in range(N_LEGS):
            for p in range(N_PHASES):
                events.append((t0 + (k + phases[leg, p]) * period, leg, p))
            events.append((t0 + (k + 0.4) * period, leg, kernel.BLOCKED_SWING))
    events.sort()
    return events


def test_learn_timing_recovers_a_synthetic_timing():
    timing = learn_timing(synthetic_log(), 1.0, 1.0 + 10 * PERIOD)
    assert abs(timing.period_s - PERIOD) < 1e-9
    assert np.abs(timing.phases - PHASES).max() < 1e-9
    assert timing.spread.max() < 1e-6
    assert timing.n_cycles == 9
    offsets = timing.offsets()
    assert (offsets[:, 0] == 0.0).all() and (np.diff(offsets, axis=1) > 0).all()
    assert not timing.phases.flags.writeable


def test_learn_timing_names_what_is_missing():
    events = synthetic_log()
    with pytest.raises(ValueError, match="at least 3 L1 early_stance"):
        learn_timing(events, 1.0, 1.0 + 1.5 * PERIOD)  # two L1 onsets only
    no_r2_swing = [e for e in events if not (e[1] == 4 and e[2] == EARLY_SWING)]
    with pytest.raises(ValueError, match="R2 .*early_swing"):
        learn_timing(no_r2_swing, 1.0, 4.0)
    with pytest.raises(ValueError, match="t_end > t_start"):
        learn_timing(events, 2.0, 1.0)
    with pytest.raises(ValueError, match="events"):
        learn_timing(np.zeros((4, 2)), 0.0, 1.0)
    with pytest.raises(ValueError, match="at least 3"):
        learn_timing([], 0.0, 1.0)
    with pytest.raises(ValueError, match="period_s"):
        LearnedTiming(period_s=0.0, phases=PHASES)
    with pytest.raises(ValueError, match="phases"):
        LearnedTiming(period_s=0.2, phases=np.zeros((6, 3)))


def test_virtual_sensors_lock_to_the_learned_timing():
    timing = LearnedTiming(period_s=PERIOD, phases=PHASES)
    virtual = VirtualSensors(timing)
    virtual.reset(np.random.default_rng(0))
    start = virtual.start_positions()
    assert (start[list(TRIPOD_A)] == 0.0).all()
    others = [leg for leg in range(N_LEGS) if leg not in TRIPOD_A]
    np.testing.assert_allclose(start[others], timing.offsets()[others, EARLY_SWING])
    assert np.abs((virtual.position - start + 0.5) % 1.0 - 0.5).max() < 0.05
    dt, log = 1e-3, []
    for k in range(int(round(8 * PERIOD / dt))):
        out = virtual.step(None, None, dt)
        assert out.dtype == np.int64 and out.shape == (N_LEGS,)
        log += [((k + 1) * dt, leg, int(out[leg])) for leg in np.flatnonzero(out >= 0)]
    # Locked: the edges' phase errors vanish; each leg steps through its phases in order.
    assert np.abs(edge_phase_error(virtual.network, virtual.state)).max() < 0.05
    for leg in range(N_LEGS):
        codes = [code for _, other, code in log if other == leg]
        assert len(codes) >= 4 * 7
        assert all((b - a) % N_PHASES == 1 for a, b in zip(codes, codes[1:], strict=False))
    learned = learn_timing(log, 4 * PERIOD, 8 * PERIOD)
    assert abs(learned.period_s - PERIOD) < 2e-3
    error = (learned.phases - PHASES + 0.5) % 1.0 - 0.5
    assert np.abs(error).max() < 0.02


def test_estimator_predicts_a_periodic_log_exactly():
    timing = LearnedTiming(period_s=PERIOD, phases=PHASES)
    estimator = PhaseEstimator(timing, t_start=1.0)
    events = [e for e in synthetic_log() if e[0] >= 1.0]
    estimator.update(events[:50], events[49][0])
    estimator.update(events[50:], 4.0)
    errors = estimator.errors()
    assert errors.size == len([e for e in events if e[2] < N_PHASES]) - N_LEGS
    assert np.abs(errors).max() < 1e-9
    summary = estimator.summary()
    assert summary["mismatches"] == 0 and summary["mean_abs_error_ms"] < 1e-6
    # The estimate of where L1 is now: half a period after its last entry's position.
    last = estimator.last_time[0]
    expected = (timing.offsets()[0, estimator.last_phase[0]] + 0.5) % 1.0
    assert estimator.estimate(last + 0.5 * PERIOD)[0] == pytest.approx(expected)
    assert PhaseEstimator(timing).summary()["count"] == 0


# --- closed loop ---------------------------------------------------------------------------


def _walk(hexapod, reference, seed, duration, virtual=None, estimator=None):
    spec = hexapod.spec
    controller = WalknetController(hexapod, WalknetParams(), reference=reference)
    controller.virtual = virtual
    wrapped = controller if estimator is None else EstimatingController(controller, estimator)
    loop = hexapod_loop(hexapod, Rates(1e-4, 1e-3, 2e-3), wrapped)
    result = loop.run(duration, np.random.default_rng(seed))
    assert result.unstable is None
    rec = result.recording
    summary = gait_summary(
        rec.foot_contact,
        rec.body_pos,
        rec.body_quat,
        2e-3,
        spec.body_length,
        warmup_s=0.5,
        min_height=0.5 * spec.standing_height,
        min_run_s=0.012,
    )
    return controller, rec, summary


@pytest.fixture(scope="module")
def real_walk(hexapod, reference):
    controller, _, summary = _walk(hexapod, reference, 0, 3.0)
    return learn_timing(controller.events, 1.0, 3.0), summary


def test_learned_timing_of_a_real_walk_is_a_tripod(real_walk):
    timing, _ = real_walk
    assert 0.1 < timing.period_s < 0.25
    stance_onset = timing.phases[:, EARLY_STANCE]
    expected = np.array([0.0 if leg in TRIPOD_A else 0.5 for leg in range(N_LEGS)])
    assert np.abs((stance_onset - expected + 0.5) % 1.0 - 0.5).max() < 0.1
    assert timing.n_cycles >= 10


def test_virtual_sensors_walk_like_the_real_ones(hexapod, reference, real_walk):
    timing, real = real_walk
    controller, _, summary = _walk(hexapod, reference, 0, 3.0, VirtualSensors(timing))
    assert controller.flags & kernel.VIRTUAL
    assert summary["falls"] == 0
    assert summary["speed_bl_s"] == pytest.approx(real["speed_bl_s"], rel=0.2)
    # The real sensors (and the rules) are ignored: nothing is blocked, and every cycle
    # lasts the learned period to within a control step.
    events = np.array(controller.events)
    assert not np.isin(events[:, 2], (kernel.BLOCKED_SWING, kernel.BLOCKED_STANCE)).any()
    onsets = events[(events[:, 2] == EARLY_STANCE) & (events[:, 0] > 1.0)]
    for leg in range(N_LEGS):
        intervals = np.diff(onsets[onsets[:, 1] == leg, 0])
        assert np.abs(intervals - timing.period_s).max() <= 1.5e-3


def test_virtual_walk_same_seed_same_result(hexapod, reference, real_walk):
    timing, _ = real_walk
    _, a, _ = _walk(hexapod, reference, 3, 0.6, VirtualSensors(timing))
    _, b, _ = _walk(hexapod, reference, 3, 0.6, VirtualSensors(timing))
    _, c, _ = _walk(hexapod, reference, 4, 0.6, VirtualSensors(timing))
    np.testing.assert_array_equal(a.body_pos, b.body_pos)
    np.testing.assert_array_equal(a.joint_cmd, b.joint_cmd)
    assert not np.array_equal(a.joint_cmd, c.joint_cmd)


ESTIMATOR_TOLERANCE = 0.01
"""Mean absolute prediction error the estimator must stay under, share of the period.

The README's figure is 0.5% (0.73 ms of the 147 ms cycle, ``walknet-v1 --set
sensors=virtual``: learned from 4.5 s, scored over the next 4.5 s). This test learns from
2 s (about 13 cycles) and scores the 2 s after a 1 s warm-up of a walk of another seed,
which gives 0.49-0.54% for seeds 1-3; the bound doubles the claim to leave room for the
shorter walks, and still rejects a period learned 5% too long (tested below)."""


def test_estimator_predicts_the_real_sensor_events(hexapod, reference, real_walk):
    timing, _ = real_walk
    estimator = PhaseEstimator(timing, t_start=1.0)
    controller, _, summary = _walk(hexapod, reference, 1, 3.0, estimator=estimator)
    assert summary["falls"] == 0
    result = estimator.summary()
    # Every phase entry after the warm-up but each leg's first is predicted and scored.
    n_entries = sum(1 for t, _, code in controller.events if code < N_PHASES and t >= 1.0)
    assert n_entries - N_LEGS <= result["count"] + result["mismatches"] <= n_entries
    assert result["mismatches"] == 0
    assert result["mean_abs_error_share"] < ESTIMATOR_TOLERANCE
    assert estimator.errors().size == result["count"]
    # The bound rejects a period learned 5% too long (a bound of 10% would not).
    off = LearnedTiming(period_s=1.05 * timing.period_s, phases=timing.phases)
    wrong = PhaseEstimator(off, t_start=1.0)
    wrong.update(controller.events, controller.time)
    assert wrong.summary()["mean_abs_error_share"] > ESTIMATOR_TOLERANCE


def _nan_after(monkeypatch, t_bad):
    """Make every Walknet controller command NaN from ``t_bad`` s on (an instability)."""
    original = WalknetController.step

    def step(self, observation, dt):
        command = original(self, observation, dt)
        if self.time >= t_bad:
            command[:] = np.nan
        return command

    monkeypatch.setattr(WalknetController, "step", step)


def test_an_unstable_learning_walk_ends_like_any_unstable_run(tmp_path, monkeypatch):
    """The real-sensor walk the virtual sensors learn from goes unstable at 0.8 s: the run
    returns its metrics with ``unstable`` saying when and in which walk, keeps what was
    recorded, and the CLI exits 3 with one line."""
    import json
    import re

    from locomotor import cli
    from locomotor.experiments import walknet
    from locomotor.experiments.registry import RunOptions

    _nan_after(monkeypatch, 0.8)
    config = walknet.WalknetConfig(duration=0.6, learn_s=1.5, warmup_s=0.5,
                                   sensors=walknet.Sensors.VIRTUAL)
    metrics = walknet.run(config, RunOptions(out_dir=tmp_path / "lib", progress=False))
    when = re.match(r"simulation unstable at t = ([0-9.]+) s", metrics["unstable"])
    assert when is not None and abs(float(when.group(1)) - 0.8) <= 2e-3  # the control step
    assert "learn" in metrics["unstable"] and metrics["unstable_in"] == "learning_walk"
    saved = json.loads((tmp_path / "lib" / "metrics.json").read_text())
    assert saved["unstable"] == metrics["unstable"]
    recorded = np.load(tmp_path / "lib" / "timeseries.npz")["time"]
    assert 0.7 < recorded[-1] <= 0.81
    assert (tmp_path / "lib" / "events.json").exists()
    status = cli.main(["run", "walknet-v1", "--out", str(tmp_path / "cli"), "--no-progress",
                       "--set", "sensors=virtual", "--set", "learn_s=1.5", "--set",
                       "duration=0.6", "--set", "warmup_s=0.5"])
    assert status == cli.EXIT_UNSTABLE
    assert json.loads((tmp_path / "cli" / "metrics.json").read_text())["unstable_in"] == (
        "learning_walk")
