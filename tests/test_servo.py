"""The engaged servo (sim/servo.py) against the second-order dynamics it implies, solved exactly.

A fully or partly engaged servo holding a goal ``g`` on the FTi hinge (inertia ``I``, spring
``k``, damper ``c``) obeys ``I q'' + (c + e kv) q' + (k + e kp) q = e kp g``; a silent one
leaves the passive ``I q'' + c q' + k q = 0``. Both are solved in closed form here, from the
roots of their characteristic polynomials written out (not from the library's pole code).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.analysis.joint_response import PoleMetrics
from locomotor.bodies.hexapod import drosophibot
from locomotor.bodies.single_joint import JOINT_NAME, build_fti_joint, fti_mechanics
from locomotor.neural.decoders import MnServoParams
from locomotor.sim.loop import joint_loop
from locomotor.sim.model import compile_mjcf, compose_mjcf
from locomotor.sim.rates import Rates
from locomotor.sim.servo import EngagedServo, engagement, joint_inertia

CONTROL_DT = 0.005
# A decoder fast enough that the goal reaches the commanded angle within the first step:
# the goal is a step. theta_dot_max = 100 rad/s; one extensor MN at U commands
# n theta_ROM U / R = 0.02 U rad at 5 U rad/s.
FAST = MnServoParams(range_of_motion_rad=0.1, min_sweep_period_s=1e-3, speed_ratio=4.0)


def fti_joint(physics_dt: float):
    """The preset's FTi joint, compiled, its mechanics and its total inertia about the hinge."""
    spec = drosophibot()
    mechanics = fti_mechanics(spec)
    xml = compose_mjcf([build_fti_joint(spec, mechanics)], physics_dt=physics_dt,
                       contact_timeconst=max(spec.contact_timeconst, 2.0 * physics_dt),
                       units=spec.units, model_name="fti_joint")
    model = compile_mjcf(xml)
    return spec, mechanics, model, mechanics.armature + joint_inertia(model, spec.units)


def run_servo(voltage: np.ndarray, physics_dt: float):
    """Joint angle and velocity after each control step, with the servo's signals."""
    spec, mech, model, inertia = fti_joint(physics_dt)
    limit = mech.limit_rad
    servo = EngagedServo(model, FAST.for_joints(1, 0.0, -limit, limit), voltage,
                         actuator=JOINT_NAME, servo_kp=mech.servo_kp, servo_kv=mech.servo_kv,
                         units=spec.units)
    rates = Rates(physics_dt=physics_dt, control_dt=CONTROL_DT, record_dt=CONTROL_DT)
    loop = joint_loop(model, rates, (JOINT_NAME,), spec.units, servo)
    rec = loop.run(len(voltage) * CONTROL_DT, np.random.default_rng(0)).recording
    t = np.arange(1, len(voltage) + 1) * CONTROL_DT
    return t, rec.joint_pos[1:, 0], rec.joint_vel[1:, 0], rec, mech, inertia


def second_order(t, q0, v0, stiffness, damping, inertia, q_inf=0.0):
    """Exact ``q(t)`` of ``I q'' + c q' + k (q - q_inf) = 0`` from ``q(0), q'(0)`` (overdamped)."""
    disc = damping**2 - 4.0 * stiffness * inertia
    assert disc > 0.0  # both systems here are overdamped: two real poles
    p1 = (-damping + math.sqrt(disc)) / (2.0 * inertia)
    p2 = (-damping - math.sqrt(disc)) / (2.0 * inertia)
    x0 = q0 - q_inf
    a = (v0 - p2 * x0) / (p1 - p2)  # x = a e^{p1 t} + b e^{p2 t}, x(0) = x0, x'(0) = v0
    b = x0 - a
    return q_inf + a * np.exp(p1 * t) + b * np.exp(p2 * t)


@pytest.mark.parametrize("extensor_mv", [5.0, 2.5])  # engagement 1 and 0.5
def test_an_engaged_servo_holding_a_step_goal_is_the_second_order_step_response(extensor_mv):
    voltage = np.tile([extensor_mv, 0.0], (400, 1))  # 2 s
    t, q, _, rec, mech, inertia = run_servo(voltage, physics_dt=1e-4)
    share = extensor_mv / 5.0  # U / U_min
    goal = 0.02 * extensor_mv
    # Sample j holds the state before control step j and what the servo commanded in it.
    assert np.all(rec.signal("goal_rad")[:-1] == pytest.approx(goal))  # a step from the start
    assert np.all(rec.signal("engagement")[:-1] == share)
    k, c = mech.spring_k + share * mech.servo_kp, mech.damping + share * mech.servo_kv
    # The goal holds from t = 0 (the servo steps before the physics of its control step).
    exact = second_order(t, 0.0, 0.0, k, c, inertia, q_inf=share * mech.servo_kp * goal / k)
    assert np.max(np.abs(q - exact)) < 1e-3 * goal
    # It settles where the servo's pull balances the spring's.
    assert q[-1] == pytest.approx(share * mech.servo_kp * goal / k, rel=1e-3)


def test_the_step_response_converges_to_the_exact_one_as_the_physics_step_shrinks():
    voltage = np.tile([5.0, 0.0], (100, 1))
    errors = []
    for physics_dt in (1e-3, 2.5e-4):
        t, q, _, _, mech, inertia = run_servo(voltage, physics_dt)
        k, c = mech.spring_k + mech.servo_kp, mech.damping + mech.servo_kv
        exact = second_order(t, 0.0, 0.0, k, c, inertia, q_inf=mech.servo_kp * 0.1 / k)
        errors.append(np.max(np.abs(q - exact)))
    assert errors[1] < 0.5 * errors[0]  # first order in the step: a quarter of the step, ...
    assert errors[0] < 0.02 * 0.1  # ... and within 2% of the step even at 1 ms


def test_a_silent_servo_is_back_drivable_and_the_joint_returns_on_its_passive_poles():
    engaged, silent = 40, 600  # 0.2 s engaged, then 3 s silent
    voltage = np.zeros((engaged + silent, 2))
    voltage[:engaged, 0] = 5.0
    t, q, v, rec, mech, inertia = run_servo(voltage, physics_dt=1e-4)
    assert np.all(rec.signal("engagement")[engaged:-1] == 0.0)
    # After release the goal follows the joint (no torque), so the passive system alone acts.
    assert np.array_equal(rec.signal("goal_rad")[engaged:-1], rec.joint_pos[engaged:-1, 0])
    start = engaged - 1  # the state at the end of the last engaged step
    exact = second_order(t[start:] - t[start], q[start], v[start], mech.spring_k, mech.damping,
                         inertia)
    assert np.max(np.abs(q[start:] - exact)) < 1e-3 * q[start]
    # The slow pole sets the return: the library's time constant is the exact decay's.
    poles = PoleMetrics.of(mech.spring_k, mech.damping, inertia)
    tail = slice(start + 200, None)  # after the fast pole has died out (1 s >> 0.1 s)
    slope = np.polyfit(t[tail], np.log(q[tail]), 1)[0]
    assert -1.0 / slope == pytest.approx(poles.slowest_time_constant_s, rel=1e-3)


def test_the_poles_are_the_roots_of_the_characteristic_polynomial():
    overdamped = PoleMetrics.of(1.0, 4.0, 0.4)
    s = math.sqrt(16.0 - 1.6)
    assert overdamped.poles_per_s == pytest.approx(sorted([(-4.0 - s) / 0.8, (-4.0 + s) / 0.8]))
    assert overdamped.damping_ratio == pytest.approx(4.0 / (2.0 * math.sqrt(0.4)))
    underdamped = PoleMetrics.of(100.0, 1.0, 1.0)  # -0.5 +- j sqrt(99.75)
    assert underdamped.poles_per_s == pytest.approx([-0.5, -0.5])
    assert underdamped.damping_ratio == pytest.approx(0.05)
    assert underdamped.slowest_time_constant_s == pytest.approx(2.0)
    free = PoleMetrics.of(0.0, 4.0, 0.4)  # no spring: a pole at 0, nothing pulls it back
    assert free.slowest_time_constant_s is None
    assert free.as_dict()["damping_ratio"] is None  # infinite, written null


def test_engagement_grows_with_the_mn_activity_up_to_one():
    decoder = FAST.for_joints(1, 0.0, -1.0, 1.0)  # U_min = R / n = 5 mV
    pairs = [[0.0, 0.0], [-3.0, 0.0], [1.0, 1.5], [0.0, 5.0], [30.0, 30.0]]
    assert [engagement(decoder, np.array(p)) for p in pairs] == [0.0, 0.0, 0.5, 1.0, 1.0]


def test_a_servo_is_refused_for_an_unknown_actuator_or_several_joints():
    spec, mech, model, _ = fti_joint(1e-3)
    voltage = np.zeros((1, 2))
    kwargs = {"servo_kp": 1.0, "servo_kv": 1.0, "units": spec.units}
    with pytest.raises(ValueError, match="actuator = 'knee': the model has no such actuator"):
        EngagedServo(model, FAST.for_joints(1, 0.0, -1.0, 1.0), voltage, actuator="knee",
                     **kwargs)
    with pytest.raises(ValueError, match=r"decoder.n_joints = 2: expected 1"):
        EngagedServo(model, FAST.for_joints(2, 0.0, -1.0, 1.0), voltage, actuator=JOINT_NAME,
                     **kwargs)
