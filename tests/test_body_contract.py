"""The legged-body contract: a quadruped, a one-legged hopper and the hexapods build through it,
and the closed loop runs each with the leg count and names the body gives."""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
import pytest

from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.hexapod import fly
from locomotor.bodies.hopper import HopperSpec, toy_hopper
from locomotor.bodies.legs import LEG_NAMES, joint_names
from locomotor.bodies.limbs import ServoJoint
from locomotor.bodies.mjcf import SI, Units
from locomotor.bodies.quadruped import QUADRUPED_LEGS, QuadrupedSpec, toy_quadruped
from locomotor.sim.loop import legged_loop
from locomotor.sim.model import build_body_model, build_hexapod_model
from locomotor.sim.rates import Rates

GRAVITY = 9.81


class SineController:
    """Every joint follows ``amplitude * sin(2 pi frequency t)`` (rad)."""

    signal_names = ("phase",)

    def __init__(self, n_joints: int, amplitude: float, frequency: float) -> None:
        self.n_joints, self.amplitude, self.frequency = n_joints, amplitude, frequency
        self._signals = np.zeros(1)

    def reset(self, rng: np.random.Generator) -> None:
        self._signals[:] = 0.0

    def step(self, observation, dt: float) -> np.ndarray:
        assert observation.joint_pos.shape == (self.n_joints,)
        self._signals[0] = 2 * np.pi * self.frequency * observation.time
        return np.full(self.n_joints, self.amplitude * np.sin(self._signals[0]))

    def signals(self) -> np.ndarray:
        return self._signals


def _run(body: LeggedBody, amplitude: float = 0.02, frequency: float = 2.0):
    """One second of the closed loop: the compiled body, the loop, its recording, and the
    named-sensor values at every recorded sample."""
    compiled = build_body_model(body)
    loop = legged_loop(compiled, Rates(body.physics_dt, 5e-3, 1e-2),
                       SineController(len(body.joint_names), amplitude, frequency))
    sensors = []
    result = loop.run(1.0, np.random.default_rng(0),
                      on_sample=lambda _: sensors.append(loop.reader.observation.sensors.copy()))
    assert result.unstable is None
    return compiled, loop, result.recording, np.array(sensors)


def _second_half(array: np.ndarray) -> np.ndarray:
    return array[len(array) // 2:]


# --- the quadruped -----------------------------------------------------------------------------


@pytest.mark.parametrize("units", [SI, Units(length=1e-2, mass=1e-3)], ids=["SI", "cm-g"])
def test_a_quadruped_stands_at_its_standing_height_on_its_servos_for_one_second(units):
    body = replace(toy_quadruped(), units=units)  # the readings are SI in any model units
    compiled, loop, rec, sensors = _run(body)
    assert len(rec) == 101 and rec.time[-1] == pytest.approx(1.0)
    assert rec.leg_names == QUADRUPED_LEGS == body.leg_names
    assert rec.foot_contact.shape == rec.foot_force.shape == (101, 4)
    assert rec.joint_names == body.joint_names == tuple(
        f"{leg}_{joint}" for leg in QUADRUPED_LEGS for joint in ("hip", "knee"))
    assert rec.joint_pos.shape == (101, 8) and rec.signal_names == ("phase",)
    assert np.isfinite(rec.joint_pos).all() and np.isfinite(rec.body_pos).all()
    # The servos follow the 0.02 rad sway and hold the trunk up: on average within 1% of the
    # hips' height at rest (a knee gives ~0.02 rad under a quarter of the weight, 0.8 N m on
    # its 40 N m/rad servo; more under the end that the sway loads).
    assert np.abs(rec.joint_pos - rec.joint_cmd).max() < 0.05
    height = _second_half(rec.body_pos[:, 2]) / body.standing_height
    assert height.mean() == pytest.approx(1.0, abs=0.01)
    assert np.abs(height - 1).max() < 0.025
    assert _second_half(rec.foot_contact).all()
    # The feet carry the weight, and the IMU's accelerometer reads gravity (m/s^2) upward.
    assert _second_half(rec.foot_force).sum(axis=1).mean() == pytest.approx(compiled.weight,
                                                                            rel=0.05)
    gyro, accel = _second_half(sensors)[:, :3], _second_half(sensors)[:, 3:]
    assert accel.mean(axis=0) == pytest.approx([0.0, 0.0, GRAVITY], abs=0.03 * GRAVITY)
    assert np.abs(gyro).mean() < 0.1  # rad/s


def test_a_quadruped_with_weak_servos_sinks_below_its_standing_height():
    weak = replace(toy_quadruped(), joints=replace(toy_quadruped().joints, kp=2.0))
    _, _, rec, _ = _run(weak)
    assert _second_half(rec.body_pos[:, 2]).mean() < 0.95 * weak.standing_height


# --- the hopper --------------------------------------------------------------------------------


def test_a_one_legged_hopper_on_a_boom_stands_on_its_foot_for_one_second():
    body = toy_hopper()
    _, loop, rec, sensors = _run(body, amplitude=0.05)
    assert rec.leg_names == ("leg",) and rec.joint_names == ("hip",)
    assert rec.foot_contact.shape == (101, 1) and rec.joint_cmd.shape == (101, 1)
    assert sensors.shape[1] == 0  # a body without named sensors
    assert np.isfinite(rec.body_pos).all()
    assert _second_half(rec.foot_contact).mean() > 0.9
    # On a boom the trunk neither pitches nor leaves the sagittal plane.
    assert np.array_equal(rec.body_quat, np.tile([1.0, 0.0, 0.0, 0.0], (len(rec), 1)))
    assert np.all(rec.body_pos[:, 1] == 0.0)
    assert np.abs(_second_half(rec.body_pos[:, 2]) / body.standing_height - 1).max() < 0.02
    assert loop.index.root_qvel is None and not loop.index.free_root


def test_the_hoppers_knee_is_its_load_joint_and_bends_under_the_weight():
    body = toy_hopper()
    compiled, loop, _, _ = _run(body, amplitude=0.0)
    knee = loop.model.joint("knee")
    observed = loop.reader.observation.tarsus_angle
    assert observed == pytest.approx([loop.data.qpos[knee.qposadr[0]]])
    # The foot stands below the hip, so the ground force (the weight) acts on the knee with
    # the thigh's lean as lever: the spring gives that torque by bending.
    weight = compiled.weight
    lever = body.thigh * np.sin(np.radians(body.bend_deg))
    assert -observed[0] == pytest.approx(weight * lever / body.knee_k, rel=0.2)


# --- the hexapods ------------------------------------------------------------------------------


def test_the_hexapod_satisfies_the_contract_with_its_six_legs():
    spec = fly()
    assert isinstance(spec, LeggedBody)
    assert spec.leg_names == LEG_NAMES and spec.n_legs == 6
    assert spec.joint_names == joint_names()
    assert build_body_model(spec).xml == build_hexapod_model(spec).xml
    index = build_hexapod_model(spec).index
    model = build_hexapod_model(spec).model
    assert [model.geom(int(g)).name for g in index.foot_geom] == [
        f"{leg}_foot_geom" for leg in LEG_NAMES]
    assert [model.joint(name).qposadr[0] for name in (f"{leg}_TiTar" for leg in LEG_NAMES)] \
        == list(index.tarsus_qpos)
    assert len(index.ground_contact_geom) == 12 and index.free_root


# --- bad bodies --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Renamed(QuadrupedSpec):
    """The toy quadruped with its legs declared under other names."""

    legs: tuple[LegSpec, ...] = ()
    roots: tuple[str, ...] = ("trunk_root",)

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        return self.legs

    @property
    def root_joints(self) -> tuple[str, ...]:
        return self.roots


def _renamed(**changes) -> _Renamed:
    toy = toy_quadruped()
    fields = {f: getattr(toy, f) for f in toy.__dataclass_fields__}
    return _Renamed(**fields, **{"legs": toy.leg_specs, **changes})


def test_a_body_whose_names_collide_or_are_missing_is_refused():
    legs = toy_quadruped().leg_specs
    with pytest.raises(ValueError, match="leg_names: \\['LF'\\] named more than once"):
        build_body_model(_renamed(legs=(legs[0], legs[0])))
    with pytest.raises(ValueError, match="leg_specs = \\(\\): expected one or more legs"):
        build_body_model(_renamed(legs=()))
    with pytest.raises(ValueError, match="the model has no geom named 'LF_toe'"):
        build_body_model(_renamed(legs=(replace(legs[0], foot_geom="LF_toe"),)))
    with pytest.raises(ValueError, match="foot geom 'trunk_geom': expected a sphere or a "
                       "capsule"):
        build_body_model(_renamed(legs=(replace(legs[0], foot_geom="trunk_geom"),)))
    with pytest.raises(ValueError, match="root_joints = \\('LF_hip',\\): expected one free"):
        build_body_model(_renamed(roots=("LF_hip",)))
    with pytest.raises(ValueError, match="load_joint .* expected one on every leg or on none"):
        build_body_model(_renamed(legs=(replace(legs[0], load_joint="LF_knee"), legs[1])))


def test_bad_body_values_are_refused_naming_the_field():
    with pytest.raises(ValueError,
                       match="QuadrupedSpec.thigh = -0.1: expected a finite number > 0 m"):
        replace(toy_quadruped(), thigh=-0.1)
    with pytest.raises(ValueError,
                       match="HopperSpec.knee_k = 0.0: expected a finite number > 0 N m/rad"):
        replace(toy_hopper(), knee_k=0.0)
    with pytest.raises(ValueError, match="bend_deg = 80.0: the shank .* cannot reach below"):
        replace(toy_hopper(), shank=0.1, bend_deg=80.0)
    with pytest.raises(ValueError,
                       match="ServoJoint.kp = nan: expected a finite number >= 0 N m/rad"):
        ServoJoint(kp=float("nan"), kv=0, max_torque=1, damping=0, armature=0, range_deg=90)
    with pytest.raises(ValueError, match="LegSpec\\('L'\\).joints = \\(\\): expected one"):
        LegSpec("L", (), "f", "s", "t")
    assert isinstance(toy_hopper(), HopperSpec)
    assert mujoco.mj_name2id(build_body_model(toy_hopper()).model, mujoco.mjtObj.mjOBJ_SENSOR,
                             "leg_foot_touch") >= 0
