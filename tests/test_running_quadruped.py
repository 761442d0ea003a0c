"""The running quadruped and its oscillator: body plan, passive knees, camera, eqs. 2.5-2.8."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from locomotor.analysis.turning import measure_turning
from locomotor.bodies.running_quadruped import (
    FRONT_CAMERA,
    FRONT_IMAGE,
    RUNNING_LEGS,
    running_quadruped,
)
from locomotor.control.quadruped_oscillator import (
    MOTOR_VARIABLES,
    QuadrupedOscillator,
    leg_parameters,
    motor_vector,
)
from locomotor.sim.loop import legged_loop
from locomotor.sim.model import build_body_model
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import FlatWorld

DT = 0.01


@pytest.fixture(scope="module")
def body_model():
    return build_body_model(running_quadruped(), FlatWorld(size=200.0))


def test_the_body_builds_and_keeps_the_contract(body_model):
    body = running_quadruped()
    body.check_contract()
    model = body_model.model
    assert body.leg_names == RUNNING_LEGS
    assert body.joint_names == tuple(f"{leg}_hip" for leg in RUNNING_LEGS)
    assert model.nu == 4
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "trunk_root")
    assert model.jnt_type[free] == mujoco.mjtJoint.mjJNT_FREE
    for leg in RUNNING_LEGS:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{leg}_foot_touch") >= 0
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot_geom")
        assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_SPHERE


def test_the_knees_are_passive_springs_and_the_hips_integrating_servos(body_model):
    model, body = body_model.model, running_quadruped()
    driven = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0])
              for a in range(model.nu)}
    assert driven == {f"{leg}_hip" for leg in RUNNING_LEGS}
    for a in range(model.nu):
        # intvelocity: an integrator state, the target, behind a position servo.
        assert model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_INTEGRATOR
    for leg in RUNNING_LEGS:
        knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_knee")
        assert model.jnt_stiffness[knee] == pytest.approx(body.knee_k)
        assert model.dof_damping[model.jnt_dofadr[knee]] == pytest.approx(body.knee_damping)


def test_the_four_legs_are_identical(body_model):
    model = body_model.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    shapes = []
    for leg in RUNNING_LEGS:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_{part}")
               for part in ("thigh", "shank")]
        foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot_geom")
        hip = data.xpos[ids[0]]
        shapes.append(np.concatenate([
            model.body_mass[ids], model.body_inertia[ids].ravel(),
            data.xpos[ids[1]] - hip, data.geom_xpos[foot] - hip]))
        assert model.body_parentid[ids[0]] == trunk
    for shape in shapes[1:]:
        np.testing.assert_allclose(shape, shapes[0], atol=1e-12)
    # Each foot stands straight below its hip, on the ground.
    body = running_quadruped()
    assert shapes[0][-3] == pytest.approx(0.0, abs=1e-12)
    assert -shapes[0][-1] == pytest.approx(body.standing_height - body.foot_radius)


def test_the_front_camera_renders_a_32_by_24_frame(body_model):
    model = body_model.model
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "side") >= 0
    width, height = FRONT_IMAGE
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as error:  # no GL context on this machine
        pytest.skip(f"no OpenGL: {error}")
    try:
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=FRONT_CAMERA)
        frame = renderer.render()
    finally:
        renderer.close()
    assert frame.shape == (24, 32, 3)
    assert frame.std() > 1.0  # the ground and the horizon, not a blank image


def test_eqs_2_5_to_2_8_map_the_motor_variables_to_the_legs():
    motor = motor_vector({"A0": 0.3, "dA_lat": 0.1, "dA_long": 0.04, "B0": 0.2,
                          "dB_lat": -0.06, "dB_long": 0.02, "dphi_lat": 0.8,
                          "dphi_long": 3.0})
    amplitude, offset, phase = leg_parameters(motor)
    # LF = X0 - lat/2 - long/2, RF = X0 + lat/2 - long/2, LH = X0 - lat/2 + long/2, RH = +,+
    np.testing.assert_allclose(amplitude, [0.23, 0.33, 0.27, 0.37], atol=1e-15)
    np.testing.assert_allclose(offset, [0.22, 0.16, 0.24, 0.18], atol=1e-15)
    np.testing.assert_allclose(phase, [-1.9, -1.1, 1.1, 1.9], atol=1e-15)


def test_without_lag_the_targets_follow_eq_2_4():
    oscillator = QuadrupedOscillator(2.5, {"dA_lat": 0.1, "dphi_lat": 0.7}, smoothing_s=0.0)
    amplitude, offset, phase = leg_parameters(oscillator.motor)
    for k in range(1, 40):
        command = oscillator.step(None, DT).copy()
        t = k * DT
        expected = amplitude * np.sin(2 * math.pi * 2.5 * t + phase) + offset
        np.testing.assert_allclose(oscillator.target, expected, atol=1e-12)
        # The integrating servo's command is the chord speed into that target.
        previous = (0.0 if k == 1 else amplitude * np.sin(2 * math.pi * 2.5 * (t - DT) + phase)
                    + offset)
        np.testing.assert_allclose(command, (expected - previous) / DT, atol=1e-9)


def test_a_new_motor_vector_is_followed_through_the_lag_phase_continuously():
    tau = 0.1
    oscillator = QuadrupedOscillator(3.0, smoothing_s=tau)
    for _ in range(50):
        oscillator.step(None, DT)
    before_clock, start_phase = oscillator.clock, oscillator.phase.copy()
    oscillator.set_motor({"dphi_lat": 1.0})
    goal = leg_parameters(oscillator.motor)[2]
    for k in range(1, 21):
        oscillator.step(None, DT)
        expected = goal + (start_phase - goal) * math.exp(-k * DT / tau)
        np.testing.assert_allclose(oscillator.phase, expected, atol=1e-12)
    # The clock ran on unchanged: the change moves the legs' phases, not time.
    assert oscillator.clock == pytest.approx(before_clock + 20 * 2 * math.pi * 3.0 * DT)


@pytest.mark.parametrize(("make", "words"), [
    (lambda: QuadrupedOscillator(0.0), "frequency = 0.0"),
    (lambda: QuadrupedOscillator(math.inf), "frequency = inf"),
    (lambda: QuadrupedOscillator(3.0, {"B0": math.nan}), "B0 = nan"),
    (lambda: QuadrupedOscillator(3.0, {"A0": 0.0}), "expected every leg's amplitude > 0"),
    (lambda: QuadrupedOscillator(3.0, {"A0": 0.2, "dA_lat": 0.4}),
     "the LF leg's amplitude is 0 rad"),
    (lambda: QuadrupedOscillator(3.0, [0.2] * 7), "7 values: expected 8"),
    (lambda: QuadrupedOscillator(3.0, {"dphi": 0.1}), "['dphi']"),
    (lambda: QuadrupedOscillator(3.0, smoothing_s=-1.0), "smoothing_s = -1.0"),
])
def test_bad_oscillator_input_is_refused_naming_it(make, words):
    with pytest.raises(ValueError) as error:
        make()
    assert words in str(error.value)


def test_set_motor_refuses_bad_input_and_keeps_the_old_vector():
    oscillator = QuadrupedOscillator(3.0)
    before = oscillator.motor
    with pytest.raises(ValueError, match="dphi_lat = inf"):
        bad = [*before[:6], math.inf, before[7]]
        oscillator.set_motor(dict(zip(MOTOR_VARIABLES, bad, strict=True)))
    np.testing.assert_array_equal(oscillator.motor, before)


def test_opposite_lateral_phase_differences_turn_opposite_ways(body_model):
    rates = Rates(body_model.body.physics_dt, DT, DT)
    turning = {}
    for dphi in (-0.5, 0.5):
        loop = legged_loop(body_model, rates, QuadrupedOscillator(3.0, {"dphi_lat": dphi}))
        rec = loop.run(3.0, np.random.default_rng(0)).recording
        turning[dphi] = measure_turning(rec.time, rec.body_pos, rec.body_quat, 1.0)
    assert turning[-0.5].turning_rate_deg_s * turning[0.5].turning_rate_deg_s < 0
    assert min(abs(t.turning_rate_deg_s) for t in turning.values()) > 1.0
    assert all(t.min_upright > 0.5 for t in turning.values())  # it ran, it did not fall
