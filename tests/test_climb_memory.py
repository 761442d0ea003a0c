"""The climbing memory (reservoir + ten read-out maps) and climb-test-v1."""

from __future__ import annotations

import json

import numpy as np
import pytest

from locomotor.experiments import climb_test
from locomotor.experiments.config import ConfigError
from locomotor.experiments.registry import RunOptions
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase
from locomotor.learn.memory import ClimbExample, load_memory, train_memory

LOW = ClimbExample(0.9e-3, tuple(np.linspace(-0.3, 0.5, 10)))
HIGH = ClimbExample(1.4e-3, tuple(np.linspace(0.4, -0.2, 10)))


def _flat(values):
    return np.concatenate([values[phase] for phase in CLIMB_PARAMETERS])


def _clipped(example):
    bounds = [(p.low, p.high) for params in CLIMB_PARAMETERS.values() for p in params]
    return np.array([min(max(v, lo), hi) for v, (lo, hi) in zip(example.values, bounds,
                                                                 strict=True)])


@pytest.fixture(scope="module")
def memory():
    return train_memory([LOW, HIGH], seed=0, epochs=400)


def test_the_memory_recalls_each_trained_climb(memory):
    assert memory.mse[-1] < 0.01 * memory.mse[0]
    for example in (LOW, HIGH):
        np.testing.assert_allclose(_flat(memory.values(example.height)), _clipped(example),
                                   atol=0.05)


def test_an_untrained_height_gets_values_between_the_trained_ones(memory):
    low, high = _flat(memory.values(0.9e-3)), _flat(memory.values(1.4e-3))
    middle = _flat(memory.values(1.2e-3))
    margin = 0.05
    assert (middle >= np.minimum(low, high) - margin).all()
    assert (middle <= np.maximum(low, high) + margin).all()


def test_a_saved_memory_loads_to_the_same_outputs(memory, tmp_path):
    loaded = load_memory(memory.save(tmp_path / "memory"))
    np.testing.assert_array_equal(loaded.moves(1.2e-3), memory.moves(1.2e-3))
    assert [e.height for e in loaded.examples] == [0.9e-3, 1.4e-3]


def test_bad_memories_and_heights_are_refused(memory, tmp_path):
    with pytest.raises(ValueError, match="expected a folder with memory.json"):
        load_memory(tmp_path)
    with pytest.raises(ValueError, match="height"):
        memory.values(0.5e-3)
    with pytest.raises(ValueError, match="expected 10 finite values"):
        ClimbExample(1e-3, (0.1, 0.2))
    with pytest.raises(ConfigError, match="memory"):
        climb_test.ClimbTestConfig(memory=str(tmp_path))


def test_climb_test_runs_the_baseline_and_a_memory(memory, tmp_path):
    folder = memory.save(tmp_path / "memory")
    for name, value in (("baseline", "none"), ("with_memory", str(folder))):
        out = tmp_path / name
        metrics = climb_test.run(climb_test.ClimbTestConfig(memory=value, trials=2,
                                                            attempt_cycles=2.0),
                                 RunOptions(out_dir=out, seed=1, progress=False))
        assert metrics["trials"] == 2
        # Every trial gets past the approach; unadapted, none gets a foothold.
        assert all(p >= ClimbPhase.FRONT_LEGS for p in metrics["furthest_phase_per_trial"])
        if value == "none":
            assert metrics["climbs"] == 0
            assert metrics["furthest_phase_per_trial"] == [ClimbPhase.FRONT_LEGS] * 2
        lines = (out / "trials.jsonl").read_text().splitlines()
        assert [json.loads(line)["trial"] for line in lines] == [0, 1]
        assert (out / "trajectories.png").exists() and (out / "joint_traces.png").exists()
        if value != "none":
            used = metrics["values_used"]
            assert used["front_coxa_bias"] == pytest.approx(
                memory.values(0.9e-3)[min(CLIMB_PARAMETERS)][0])


def test_climb_stairs_runs_with_a_memory_and_needs_one(memory, tmp_path):
    from locomotor.experiments import climb_stairs

    folder = memory.save(tmp_path / "memory")
    metrics = climb_stairs.run(
        climb_stairs.ClimbStairsConfig(memory=str(folder), trials=1, attempt_cycles=2.0),
        RunOptions(out_dir=tmp_path / "stairs", seed=0, progress=False))
    assert metrics["trials"] == 1 and len(metrics["stairs_climbed_per_trial"]) == 1
    # The walker reached the first stair and attempted at least its first phase there.
    assert metrics["stairs_climbed_per_trial"][0] > 0 or \
        metrics["last_phase_per_trial"][0] >= ClimbPhase.FRONT_LEGS
    assert (tmp_path / "stairs" / "trajectories.png").exists()
    with pytest.raises(ConfigError, match="expected the memory folder"):
        climb_stairs.run(climb_stairs.ClimbStairsConfig(),
                         RunOptions(out_dir=tmp_path / "none", progress=False))
    assert not (tmp_path / "none").exists()  # refused before anything was written
    with pytest.raises(ConfigError, match="heights"):
        climb_stairs.ClimbStairsConfig(heights=(1e-3, -1e-3))
