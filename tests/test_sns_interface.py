"""The Drosophibot walker's body interface: proprioception, tarsus strain, servo commands."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from locomotor.control.sns.interface import BodyInterface, InterfaceParams
from locomotor.experiments.hexapod_cpg import BodyName, HexapodCpgConfig, prepare
from locomotor.neural.encoders import Proprioceptor


@pytest.fixture(scope="module")
def cpg_walk():
    """12 s of the CPG walker on Drosophibot, read through the interface every step."""
    prepared = prepare(HexapodCpgConfig(body=BodyName.DROSOPHIBOT, duration=12.0))
    loop = prepared.loop
    loop.reset(np.random.default_rng(0))
    interface = BodyInterface(prepared.hexapod.spec, loop.index.ctrl_low, loop.index.ctrl_high)
    dt = loop.rates.control_dt
    loads, strains, contacts = [], [], []
    for _ in range(loop.rates.control_steps(12.0)):
        obs = loop.reader.read(loop.data)
        interface.read(obs, dt)
        loop.data.ctrl[loop.index.actuator] = loop.controller.step(obs, dt)
        mujoco.mj_step(loop.model, loop.data, loop.rates.substeps)
        loads.append(interface.load.copy())
        strains.append(interface.strain.copy())
        contacts.append(obs.foot_contact.copy())
    keep = slice(int(8.0 / dt), None)  # after the CPG has locked
    return np.array(loads)[keep], np.array(strains)[keep], np.array(contacts)[keep]


def test_the_tarsus_load_is_high_in_stance_and_low_in_swing(cpg_walk):
    loads, _, contacts = cpg_walk
    for leg in (1, 2, 4, 5):  # middle and hind legs carry the body
        assert loads[contacts[:, leg], leg].mean() > 3 * loads[~contacts[:, leg], leg].mean()
    assert (loads >= 0).all()


def test_the_strain_response_marks_loading_and_adapts(cpg_walk):
    loads, strains, _ = cpg_walk
    for leg in (1, 2, 4, 5):
        rising = np.diff(loads[:, leg]) > 0
        # The afferent is highest while the load rises and low under a steady load.
        assert strains[1:, leg][rising].mean() > 2 * strains[1:, leg][~rising].mean()
    assert (strains >= 0).all() and (strains <= 20.0).all()


def test_proprioception_and_servo_commands():
    from locomotor.bodies.hexapod import drosophibot

    low, high = np.full(18, -1.0), np.full(18, 1.0)
    interface = BodyInterface(drosophibot(), low, high, InterfaceParams())
    from locomotor.sim.observation import Observation

    obs = Observation(n_joints=18, n_legs=6)
    obs.joint_pos[0] = 0.1  # L1 ThC protracted, moving back
    obs.joint_vel[0] = -0.5
    interface.read(obs, 0.01)
    p = interface.proprioception[0]
    assert p[Proprioceptor.EXTENSION_ANGLE] == pytest.approx(4.0)
    assert p[Proprioceptor.FLEXION_SPEED] == pytest.approx(5.0)
    assert p[Proprioceptor.FLEXION_ANGLE] == p[Proprioceptor.EXTENSION_SPEED] == 0.0
    # One MN alone drives its servo towards the limit, no faster than theta_ROM / T_min.
    motor = np.zeros((18, 2))
    motor[0, 0] = 20.0
    angle = interface.command(motor, 0.01)[0]
    assert angle == pytest.approx(math.radians(30.0) / 0.5 * 0.01)
    assert (interface.servo[1:] == 0.0).all()


def test_the_ctr_servos_can_sweep_faster_than_the_others():
    from locomotor.bodies.hexapod import drosophibot

    params = InterfaceParams(ctr_sweep_period_s=0.2)
    interface = BodyInterface(drosophibot(), np.full(18, -1.0), np.full(18, 1.0), params)
    motor = np.zeros((18, 2))
    motor[:, 0] = 20.0  # every MN+ alone: every servo at its fastest
    angles = interface.command(motor, 0.01).reshape(6, 3)
    rom = math.radians(30.0)
    np.testing.assert_allclose(angles[:, 1], rom / 0.2 * 0.01)  # CTr: theta_ROM / 0.2 s
    np.testing.assert_allclose(angles[:, [0, 2]], rom / 0.5 * 0.01)  # ThC, FTi: / 0.5 s


def test_bad_interface_gains_are_named():
    with pytest.raises(ValueError, match="strain_tau_s"):
        InterfaceParams(strain_tau_s=0.0)
    with pytest.raises(ValueError, match="speed_ratio"):
        InterfaceParams(speed_ratio=0.5)
    with pytest.raises(ValueError, match="ctr_sweep_period_s = -0.1"):
        InterfaceParams(ctr_sweep_period_s=-0.1)


def test_a_non_finite_reading_or_command_is_named_and_changes_no_servo():
    from locomotor.bodies.hexapod import drosophibot
    from locomotor.sim.observation import Observation

    interface = BodyInterface(drosophibot(), np.full(18, -1.0), np.full(18, 1.0))
    obs = Observation(n_joints=18, n_legs=6)
    obs.joint_vel[4] = np.nan
    with pytest.raises(ValueError, match="finite joint angles and velocities.* at joint 4"):
        interface.read(obs, 0.01)
    obs.joint_vel[4] = 0.0
    obs.tarsus_angle[2] = np.inf
    with pytest.raises(ValueError, match="finite tarsus angles"):
        interface.read(obs, 0.01)
    motor = np.full((18, 2), 10.0)
    motor[7, 1] = np.nan
    before = interface.servo.copy()
    with pytest.raises(ValueError, match="motor_mv: expected finite MN voltages"):
        interface.command(motor, 0.01)
    np.testing.assert_array_equal(interface.servo, before)
