"""Climbing phases: the success events read from the simulation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from locomotor.experiments.hexapod_cpg import HexapodCpgStepConfig, prepare
from locomotor.learn.climbing import CLIMB_PARAMETERS, ClimbPhase, ClimbSensor, StepEdge

HEIGHT, EDGE = 0.9e-3, 11e-3


@pytest.fixture(scope="module")
def prepared():
    return prepare(HexapodCpgStepConfig(duration=3.0, step_height=HEIGHT, step_distance=EDGE))


def _sensor(prepared):
    loop = prepared.loop
    return ClimbSensor(loop.model, loop.index, loop.units, StepEdge(EDGE, HEIGHT, 0.8e-3, 5e-4))


def test_a_body_placed_on_the_step_has_every_foot_on_it_and_its_com_past_the_edge(prepared):
    loop = prepared.loop
    sensor = _sensor(prepared)
    mujoco.mj_resetData(loop.model, loop.data)
    mujoco.mj_forward(loop.model, loop.data)
    assert not sensor.on_step(loop.data, ("L1", "R1"))
    assert sensor.front_distance(loop.data) > 5e-3
    # Lift the whole body onto the step, well past its edge.
    qpos = loop.data.qpos
    root = loop.index.root_qpos
    qpos[root] += (EDGE + 5e-3) / loop.units.length
    qpos[root + 2] += HEIGHT / loop.units.length
    mujoco.mj_forward(loop.model, loop.data)
    assert sensor.on_step(loop.data, ("L1", "R1", "L3", "R3"))
    assert sensor.com_x(loop.data) > EDGE + 5e-4
    phase = ClimbPhase.APPROACH
    for _ in range(4):
        phase = sensor.phase(loop.data, phase)
    assert phase == ClimbPhase.DONE


def test_the_unadapted_walker_reaches_the_step_but_gets_no_foothold(prepared):
    loop = prepared.loop
    sensor = _sensor(prepared)
    phases = []

    def on_sample(data):
        phases.append(sensor.phase(data, phases[-1] if phases else ClimbPhase.APPROACH))

    loop.run(3.0, np.random.default_rng(0), on_sample=on_sample)
    assert ClimbPhase.FRONT_LEGS in phases and max(phases) == ClimbPhase.FRONT_LEGS


def test_the_three_phases_adapt_the_papers_ten_parameters():
    names = [p.name for phase in CLIMB_PARAMETERS.values() for p in phase]
    assert len(names) == len(set(names)) == 10
    assert [len(CLIMB_PARAMETERS[p]) for p in ClimbPhase if p in CLIMB_PARAMETERS] == [4, 2, 4]


def test_a_bad_step_is_named():
    with pytest.raises(ValueError, match="height"):
        StepEdge(0.0, -1e-3, 1e-3, 1e-3)
    with pytest.raises(ValueError, match=r"^x = nan: expected a finite number m$"):
        StepEdge(float("nan"), 1e-3, 1e-3, 1e-3)
    with pytest.raises(ValueError, match=r"^com_margin = 0.0: expected a finite number > 0 m$"):
        StepEdge(0.0, 1e-3, 1e-3, 0.0)
