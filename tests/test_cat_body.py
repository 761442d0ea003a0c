"""The muscle-driven cat: measured segments, muscle mapping, sign conventions, standing."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies import cat_data
from locomotor.bodies.cat import (
    CAT_LEGS,
    CAT_PRESETS,
    MUSCLE_ROLES,
    CatMuscle,
    CatSegment,
    cat,
    standing_excitation,
    standing_loads,
)
from locomotor.sim.model import build_body_model
from locomotor.worlds.terrain import FlatWorld


@pytest.fixture(scope="module")
def built():
    return build_body_model(cat(), FlatWorld())


def _id(model, kind, name):
    index = mujoco.mj_name2id(model, kind, name)
    assert index >= 0, name
    return index


def _roll_pitch_deg(quat: np.ndarray) -> tuple[float, float]:
    w, x, y, z = quat
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return math.degrees(roll), math.degrees(pitch)


def _stand(built, excitation: np.ndarray, seconds: float = 3.0):
    """Height ratio at the end, largest height change and tilt over ``seconds``."""
    model, data = built.model, mujoco.MjData(built.model)
    data.ctrl[built.index.actuator] = excitation
    start = data.qpos[2]
    worst_drop = worst_tilt = 0.0
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        worst_drop = max(worst_drop, abs(1.0 - data.qpos[2] / start))
        worst_tilt = max(worst_tilt, *map(abs, _roll_pitch_deg(data.qpos[3:7])))
    return data.qpos[2] / start, worst_drop, worst_tilt


def test_the_cat_compiles_with_its_names(built):
    spec, model = cat(), built.model
    spec.check_contract()
    assert CAT_PRESETS["cat"]().model_name == "cat-cat"
    assert spec.leg_names == CAT_LEGS
    assert spec.joint_names[:3] == ("LF_shoulder", "LF_elbow", "LF_wrist")
    assert spec.joint_names[6:9] == ("LH_hip", "LH_knee", "LH_ankle")
    assert spec.actuator_names == spec.muscles
    assert len(spec.muscles) == model.nu == 24
    assert spec.muscles[12:18] == tuple(f"LH_{m}" for m in ("BFA", "IP", "VA", "BFP", "TA",
                                                             "SOL"))
    for name in spec.muscles:
        actuator = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        # Every leg actuator is a muscle on its own fixed tendon: no joint has a motor.
        assert model.actuator_gaintype[actuator] == mujoco.mjtGain.mjGAIN_MUSCLE
        assert model.actuator_trntype[actuator] == mujoco.mjtTrn.mjTRN_TENDON
        assert model.actuator_trnid[actuator, 0] == _id(model, mujoco.mjtObj.mjOBJ_TENDON,
                                                         f"{name}_tendon")
    for name in spec.sensor_names + tuple(f"{leg}_foot_touch" for leg in CAT_LEGS):
        _id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    neck = _id(model, mujoco.mjtObj.mjOBJ_JOINT, "neck_roll")
    assert np.allclose(model.jnt_axis[neck], (1, 0, 0)) and model.jnt_stiffness[neck] > 0


def test_mass_and_segment_lengths_are_the_data(built):
    model, data = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(model, data)
    m = cat_data.SEGMENT_MASS
    limbs = sum(m[s] for s in ("scapula", "upper_arm", "forearm", "carpals", "fore_digits",
                               "thigh", "shank", "tarsals", "hind_digits"))
    expected = m["trunk"] + m["head_neck"] + 2 * limbs
    assert model.body_subtreemass[built.index.root_body] == pytest.approx(expected, rel=0.05)
    length = cat_data.SEGMENT_LENGTH

    def point(leg: str, body: str) -> np.ndarray:
        return data.xpos[_id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_{body}")]

    for leg in CAT_LEGS:
        foot = data.geom_xpos[_id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot_geom")]
        chain = (("upper_arm", "forearm", "carpals") if leg[1] == "F"
                 else ("thigh", "shank", "tarsals"))
        for near, far in zip(chain, chain[1:], strict=False):
            assert np.linalg.norm(point(leg, far) - point(leg, near)) == pytest.approx(
                length[near], rel=1e-6)
        digits = "fore_digits" if leg[1] == "F" else "hind_digits"
        # The last hinged segment and the digits fixed to it reach the foot's centre.
        last = point(leg, chain[-1])
        geom = _id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_{digits}_geom")
        assert model.geom_size[geom, 1] * 2 == pytest.approx(length[digits], rel=1e-6)
        assert np.linalg.norm(foot - last) < length[chain[-1]] + length[digits]
        if leg[1] == "F":
            scapula = _id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_scapula_geom")
            assert model.geom_size[scapula, 1] * 2 == pytest.approx(length["scapula"], rel=1e-6)
        # Standing at qpos0: every foot on the ground.
        assert foot[2] == pytest.approx(cat_data.FOOT_RADIUS, abs=1e-9)
    assert 0.24 <= cat().shoulder_height <= 0.27


def test_each_muscle_compiles_with_its_optimal_length_and_rest_length(built):
    spec, model = cat(), built.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name in spec.muscles:
        muscle = spec.muscle(name.split("_", 1)[1])
        a = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        low, high = model.actuator_lengthrange[a]
        r0, r1 = model.actuator_gainprm[a, :2]
        optimal = (high - low) / (r1 - r0)
        assert optimal == pytest.approx(muscle.optimal_length, rel=1e-6)
        assert optimal == pytest.approx(cat_data.MUSCLE_DATA[muscle.name][1], rel=1e-6)
        assert model.actuator_gainprm[a, 2] == pytest.approx(muscle.force, rel=1e-6)
        normalised = r0 + (data.actuator_length[a] - low) / optimal
        assert normalised == pytest.approx(muscle.rest_length, rel=1e-6)


def test_each_tendon_is_minus_the_moment_arms_over_the_joint_ranges(built):
    spec, model = cat(), built.model
    for name in spec.muscles:
        muscle = spec.muscle(name.split("_", 1)[1])
        tendon = _id(model, mujoco.mjtObj.mjOBJ_TENDON, f"{name}_tendon")
        start, count = model.tendon_adr[tendon], model.tendon_num[tendon]
        assert count == len(muscle.joints)
        low = high = 0.0
        for k in range(start, start + count):
            joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.wrap_objid[k])
            arm = dict(zip(muscle.joints, muscle.moment_arms, strict=True))[joint.split("_")[1]]
            assert model.wrap_prm[k] == pytest.approx(-arm, rel=1e-9)
            ends = model.wrap_prm[k] * model.jnt_range[model.wrap_objid[k]]
            low, high = low + ends.min(), high + ends.max()
        actuator = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert model.actuator_lengthrange[actuator] == pytest.approx((low, high), abs=1e-9)


def test_each_muscle_alone_turns_its_joints_its_documented_way(built):
    spec = cat()
    model = mujoco.MjModel.from_xml_string(built.xml)
    model.opt.gravity[:] = 0.0  # suspended: no load, and the feet raised off the ground
    data = mujoco.MjData(model)
    dof = {name: model.jnt_dofadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
           for name in spec.joint_names}
    armature = model.dof_armature.copy()
    for name in spec.muscles:
        leg, kind = name.split("_", 1)
        muscle = spec.muscle(kind)
        assert muscle.joints == MUSCLE_ROLES[kind].joints
        for joint, arm in zip(muscle.joints, muscle.moment_arms, strict=True):
            # Every other degree of freedom (the trunk's too) held by a huge inertia: the
            # muscle's pull on this joint alone (a two-joint muscle's too, joint by joint).
            model.dof_armature[:] = 1e3
            model.dof_armature[dof[f"{leg}_{joint}"]] = armature[dof[f"{leg}_{joint}"]]
            mujoco.mj_resetData(model, data)
            data.qpos[2] += 0.3
            data.ctrl[_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)] = 1.0
            for _ in range(40):
                mujoco.mj_step(model, data)
            q = data.qpos[model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                f"{leg}_{joint}")]]
            assert math.copysign(1.0, q) == math.copysign(1.0, arm), (name, joint, q)
            assert abs(q) > math.radians(2.0), (name, joint, q)


def test_the_standing_excitation_holds_the_cat_and_none_lets_it_sag(built):
    spec = cat()
    excitation = standing_excitation(spec)
    assert excitation.shape == (len(spec.muscles),)
    assert np.all((excitation >= 0) & (excitation <= 1))
    # Left and right alike.
    assert np.allclose(excitation[0:6], excitation[6:12])
    assert np.allclose(excitation[12:18], excitation[18:24])
    ratio, drop, tilt = _stand(built, excitation)
    assert drop < 0.15 and tilt < 10.0, (ratio, drop, tilt)
    dead, _, _ = _stand(built, np.zeros(len(spec.muscles)))
    assert dead < 0.70, dead
    # The statics alone, with no co-contraction, let the body sway over.
    _, drop, tilt = _stand(built, standing_excitation(spec, 0.0))
    assert drop > 0.15 or tilt > 10.0, (drop, tilt)


def _touch_forces(built, seconds: float, push_nm: float = 0.0) -> tuple[np.ndarray, float]:
    """The feet's touch forces after standing ``seconds`` on the standing excitation, and
    the largest roll (deg) while a roll torque ``push_nm`` acts on the trunk."""
    model, data = built.model, mujoco.MjData(built.model)
    data.ctrl[built.index.actuator] = standing_excitation(built.body)
    trunk = _id(model, mujoco.mjtObj.mjOBJ_BODY, built.body.root_body)
    worst = 0.0
    for step in range(round(seconds / model.opt.timestep)):
        data.xfrc_applied[trunk, 3] = push_nm if step * model.opt.timestep > 0.3 else 0.0
        mujoco.mj_step(model, data)
        worst = max(worst, abs(_roll_pitch_deg(data.qpos[3:7])[0]))
    return data.sensordata[built.index.foot_touch].copy(), worst


@pytest.fixture(scope="module")
def on_points():
    return build_body_model(dataclasses.replace(cat(), paw_width=0.0), FlatWorld())


def test_the_standing_loads_are_what_the_feet_carry_standing(built, on_points):
    for body in (built, on_points):
        loads = standing_loads(body.body)
        assert loads.sum() == pytest.approx(body.weight, rel=1e-9)
        assert loads[0] == loads[1] and loads[2] == loads[3]  # left and right alike
        touch, _ = _touch_forces(body, 0.3)
        # Every contact of a foot, a paw's too, lies inside its touch site.
        assert touch.sum() == pytest.approx(body.weight, rel=0.03)
        assert np.allclose(touch, loads, rtol=0.1), (touch, loads)


def test_a_paw_is_a_capsule_across_the_body_that_bears_a_roll_moment(built, on_points):
    assert cat().paw_width == pytest.approx(0.02)
    model = built.model
    geom = _id(model, mujoco.mjtObj.mjOBJ_GEOM, "LF_foot_geom")
    assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert model.geom_size[geom, 1] == pytest.approx(0.01)  # half the width
    axis = model.geom_quat[geom]
    # The capsule's axis (its local z) lies along the body's y.
    rotated = np.zeros(3)
    mujoco.mju_rotVecQuat(rotated, np.array([0.0, 0.0, 1.0]), axis)
    assert abs(rotated[1]) == pytest.approx(1.0)
    # Pushed by the same roll torque, the cat on paws rolls less than on point feet.
    _, points_roll = _touch_forces(on_points, 1.0, push_nm=0.3)
    _, paws_roll = _touch_forces(built, 1.0, push_nm=0.3)
    assert paws_roll < 0.7 * points_roll, (paws_roll, points_roll)
    assert int(on_points.model.geom_type[geom]) == mujoco.mjtGeom.mjGEOM_SPHERE


def test_bad_segment_and_muscle_values_are_refused_naming_the_field():
    spec = cat()
    thigh = spec.segment("thigh")
    with pytest.raises(ValueError, match=r"CatSegment\(thigh\)\.length = -0\.1"):
        CatSegment("thigh", -0.1, thigh.mass, thigh.radius, thigh.tilt_deg)
    with pytest.raises(ValueError, match=r"CatSegment\(thigh\)\.length = 0"):
        dataclasses.replace(thigh, length=0.0)
    ip = spec.muscle("IP")
    with pytest.raises(ValueError, match=r"CatMuscle\(IP\)\.force = -95"):
        dataclasses.replace(ip, force=-95.0)
    with pytest.raises(ValueError, match=r"CatMuscle\(IP\)\.optimal_length = -0\.064"):
        dataclasses.replace(ip, optimal_length=-0.064)
    with pytest.raises(ValueError, match=r"CatMuscle\(IP\)\.moment_arms"):
        CatMuscle("IP", 95.0, 0.064, ("hip",), (0.01, 0.02))
    with pytest.raises(ValueError, match=r"CatSpec\.body_length = -0\.2"):
        dataclasses.replace(spec, body_length=-0.2)
    with pytest.raises(ValueError, match=r"CatSpec\.paw_width = -0\.01"):
        dataclasses.replace(spec, paw_width=-0.01)
    with pytest.raises(ValueError, match="cocontraction"):
        standing_excitation(spec, 1.5)
    # A rest length too short for the joints' ranges would map onto negative lengths.
    with pytest.raises(ValueError, match=r"CatMuscle\(BFP\)\.rest_length = 0\.6"):
        spec.muscle_range(dataclasses.replace(spec.muscle("BFP"), rest_length=0.6))
