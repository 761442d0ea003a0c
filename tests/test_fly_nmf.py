"""The ``fly-nmf`` preset: NeuroMechFly's proportions scaled to the paper's fly, and its walk."""

import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies import nmf_data
from locomotor.bodies.hexapod import fly_nmf, preset
from locomotor.experiments.config import apply_overrides
from locomotor.experiments.hexapod_cpg import (
    BodyName,
    HexapodCpgConfig,
    HexapodCpgStepConfig,
    evaluate,
)
from locomotor.sim.model import build_hexapod_model

LEG_TYPES = ("front", "middle", "hind")
SEGMENTS = ("coxa", "femur", "tibia", "tarsus")
MM = 1e-3
WRITTEN = 1e-7
"""Relative precision of a length in the MJCF text (nine significant digits)."""


@pytest.fixture(scope="module")
def compiled():
    """The compiled preset: its model, and its data after 0.5 s standing on zero commands."""
    hexapod = build_hexapod_model(fly_nmf())
    model = hexapod.model
    data = mujoco.MjData(model)
    for _ in range(round(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return hexapod, data


def test_the_scale_maps_the_models_length_onto_the_papers_3_2_mm():
    # NeuroMechFly's head-to-abdomen length is 2.767 mm; the paper's fly is 3.2 mm long.
    model_length = nmf_data.HEAD_TIP_X_MM - nmf_data.ABDOMEN_TIP_X_MM
    assert model_length == pytest.approx(2.767)
    assert nmf_data.SCALE * model_length * MM == pytest.approx(3.2e-3, rel=1e-12)


@pytest.mark.parametrize("index", range(3))
def test_the_compiled_legs_have_neuromechflys_lengths_and_hips_times_the_scale(compiled, index):
    hexapod, _ = compiled
    model = hexapod.model
    leg_type = LEG_TYPES[index]
    expected_lengths = [length * nmf_data.SCALE for length in
                        nmf_data.SEGMENT_LENGTHS_MM[leg_type]]
    for side in "LR":
        leg = f"{side}{index + 1}"
        # Each segment's length is the next body's offset; the tarsus ends at the foot.
        offsets = [model.body(f"{leg}_{child}").pos for child in SEGMENTS[1:]]
        offsets.append(model.geom(f"{leg}_foot_geom").pos)
        lengths = [float(np.linalg.norm(offset)) for offset in offsets]  # model unit: mm
        assert lengths == pytest.approx(expected_lengths, rel=WRITTEN)
        x, y, _ = nmf_data.COXA_ATTACH_MM[leg_type]
        hip = model.body(f"{leg}_coxa").pos
        assert hip[0] == pytest.approx((x - nmf_data.BODY_CENTRE_X_MM) * nmf_data.SCALE,
                                       rel=WRITTEN)
        assert hip[1] == pytest.approx((1 if side == "L" else -1) * y * nmf_data.SCALE,
                                       rel=WRITTEN)


def test_the_hips_sit_in_the_front_half_front_to_hind_as_measured():
    legs = fly_nmf().legs
    # NeuroMechFly's hips: front 0.79, middle 0.33, hind 0.07 mm ahead of the body's middle.
    assert [leg.attach_x for leg in legs] == pytest.approx([0.790e-3, 0.331e-3, 0.069e-3],
                                                           abs=1e-6)
    assert legs[0].attach_y > legs[1].attach_y > legs[2].attach_y > 0


def test_the_body_is_3_2_mm_long_and_holds_the_scaled_body_mass(compiled):
    hexapod, _ = compiled
    thorax = hexapod.model.geom("thorax_geom")
    half_axis = abs(thorax.size[1])
    radius = thorax.size[0]
    assert (2 * half_axis + 2 * radius) * MM == pytest.approx(3.2e-3, rel=WRITTEN)
    body_mass = hexapod.model.body("thorax").mass[0] * 1e-6  # model mass unit: mg
    # NeuroMechFly's 0.852 mg head, thorax and abdomen, times the scale cubed.
    assert body_mass == pytest.approx(0.8517e-6 * nmf_data.SCALE**3, rel=1e-3)


def test_it_stands_level_with_its_centre_of_mass_about_1_mm_high(compiled):
    hexapod, data = compiled
    root = hexapod.model.body("thorax").id
    com_height = data.subtree_com[root][2] * MM
    # About 1 mm, as the paper's fly: within 10% (it settles at 1.016 mm).
    assert com_height == pytest.approx(1.0e-3, rel=0.1)
    up = data.xmat[root].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(up[2])) < 3.0
    touching = {geom for contact in data.contact[: data.ncon]
                for geom in (contact.geom1, contact.geom2)}
    # Every leg stands on its tarsus or foot; the body touches nothing.
    for leg in hexapod.spec.leg_names:
        own = {hexapod.model.geom(f"{leg}_foot_geom").id,
               hexapod.model.geom(f"{leg}_tarsus_geom").id}
        assert own & touching, leg
    assert hexapod.model.geom("thorax_geom").id not in touching


@pytest.mark.parametrize("cls, experiment_id", [(HexapodCpgConfig, "hexapod-cpg-v1"),
                                                (HexapodCpgStepConfig, "hexapod-cpg-step-v1")])
def test_both_cpg_experiments_take_body_fly_nmf(cls, experiment_id):
    config = apply_overrides(cls(), ["body=fly-nmf"], experiment_id)
    assert config.body is BodyName.FLY_NMF
    resolved = config.resolved()
    assert resolved.spec == fly_nmf() == preset("fly-nmf")
    assert resolved.walker.period_s == 0.1


def test_a_short_walk_keeps_a_tripod_without_a_fall():
    result = evaluate(HexapodCpgConfig(body=BodyName.FLY_NMF, duration=2.0), seed=0)
    metrics = result.metrics
    # Over 10 s the tripod's TCS is 0.84 (docs/models.md); the acceptance bound is 0.8.
    assert metrics.tcs >= 0.8
    assert metrics.falls == 0
    assert metrics.speed_bl_per_s > 2.0
