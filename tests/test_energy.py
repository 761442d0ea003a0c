"""Actuator torque, work and cost of transport (locomotor.analysis.energy)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from locomotor.analysis.energy import (
    actuator_work,
    cost_of_transport,
    servo_torque,
    torque_to_si,
)
from locomotor.bodies.hexapod import drosophibot, fly
from locomotor.sim.model import build_hexapod_model


@pytest.mark.parametrize("preset", [fly, drosophibot])
def test_the_servo_torque_is_what_mujoco_applies_at_any_state_and_command(preset):
    hexapod = build_hexapod_model(preset())
    model, index = hexapod.model, hexapod.index
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-0.6, 0.6, len(index.joint_qpos))
        qdot = rng.uniform(-8.0, 8.0, len(index.joint_qvel))
        # Commands partly outside the control range: MuJoCo clamps them, and so must we.
        ctrl = rng.uniform(1.5 * index.ctrl_low, 1.5 * index.ctrl_high)
        data.qpos[index.joint_qpos], data.qvel[index.joint_qvel] = q, qdot
        data.ctrl[index.actuator] = ctrl
        mujoco.mj_forward(model, data)
        expected = data.actuator_force[index.actuator]
        np.testing.assert_allclose(servo_torque(model, index, q, qdot, ctrl), expected,
                                   rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_work_integrates_the_absolute_power_of_every_joint():
    # Two joints over 2 s at 1 kHz: 0.5 N m at +2 rad/s, and -0.25 N m at +4 rad/s (braking).
    n, dt = 2000, 1e-3
    torque = np.tile([0.5, -0.25], (n, 1))
    speed = np.tile([2.0, 4.0], (n, 1))
    assert actuator_work(torque, speed, dt) == pytest.approx((1.0 + 1.0) * 2.0)
    # A joint that does not move does no work, whatever it holds.
    assert actuator_work(torque, np.zeros_like(speed), dt) == 0.0
    with pytest.raises(ValueError, match="dt = 0"):
        actuator_work(torque, speed, 0)


def test_the_cost_of_transport_is_work_per_weight_and_distance_and_worse_when_it_costs_more():
    assert cost_of_transport(9.81, 9.81, 1.0) == pytest.approx(1.0)
    assert cost_of_transport(2.0, 9.81, 1.0) > cost_of_transport(1.0, 9.81, 1.0)
    assert cost_of_transport(1.0, 9.81, 2.0) < cost_of_transport(1.0, 9.81, 1.0)
    assert np.isnan(cost_of_transport(1.0, 1.0, 0.0))  # walked nowhere: no cost per metre
    assert np.isnan(cost_of_transport(1.0, 1.0, -0.1))


def test_a_model_torque_unit_in_si():
    spec = fly()
    assert torque_to_si(spec.units) == pytest.approx(spec.units.mass * spec.units.length**2)
