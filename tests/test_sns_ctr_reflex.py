"""The Drosophibot walker's planar CTr reflex, fitted from inverse kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.bodies.hexapod import drosophibot
from locomotor.control.sns import ctr_reflex
from locomotor.control.sns.ctr_reflex import fit_ctr_reflex, stance_strokes
from locomotor.sim.kinematics import LegKinematics
from locomotor.sim.model import build_hexapod_model


@pytest.fixture(scope="module")
def robot():
    return build_hexapod_model(drosophibot())


@pytest.fixture(scope="module")
def reflex(robot):
    return fit_ctr_reflex(robot, cache=False)  # the fit itself, not a cached copy


def test_strokes_are_straight_lines_on_the_ground_through_the_resting_foot(robot):
    kinematics = LegKinematics(robot)
    strokes = stance_strokes(kinematics, 0, n_directions=15, n_amplitudes=7)
    assert strokes.shape == (105, 21, 3)
    np.testing.assert_allclose(strokes[:, :, 2], kinematics.rest_feet[0, 2])
    np.testing.assert_allclose(strokes[:, 10], np.broadcast_to(kinematics.rest_feet[0], (105, 3)))
    lengths = np.linalg.norm(strokes[:, -1] - strokes[:, 0], axis=1)
    assert lengths.max() == pytest.approx(0.2 * robot.spec.body_length)


def test_ctr_angle_is_a_planar_function_of_thc_and_fti(reflex):
    assert reflex.n_strokes == 15 * 7
    assert (reflex.r_squared > 0.998).all()  # front legs 0.9983: their flat tarsus
    # The ThC axis is vertical: turning it moves the foot on a circle at one height, so
    # only the FTi needs compensating (extending it lowers the foot; the CTr levates).
    np.testing.assert_allclose(reflex.k_thc, 0.0, atol=1e-6)
    assert (reflex.k_fti < -0.3).all()
    # Mirror legs get the same reflex.
    np.testing.assert_allclose(reflex.k_fti[:3], reflex.k_fti[3:])


def test_the_reflex_keeps_the_foot_out_of_the_ground(reflex):
    # With the CTr held at rest the foot sinks a good part of the femur into the ground
    # plane (the paper: up to 20%); with the reflex, by far less than a quarter of that.
    assert (reflex.penetration_rest > 0.1).all()
    assert (reflex.penetration_reflex < 0.25 * reflex.penetration_rest).all()


def test_ctr_of_the_reflex(reflex):
    thc = np.zeros(6)
    fti = np.full(6, 0.2)
    np.testing.assert_allclose(reflex.ctr(thc, fti), reflex.offset + 0.2 * reflex.k_fti)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"n_directions": 1}, "n_directions"),
    ({"n_amplitudes": 0}, "n_amplitudes"),
    ({"n_samples": 2}, "n_samples"),
    ({"max_stride_bl": 0.0}, "max_stride_bl"),
    ({"max_stride_bl": 0.9}, "max_stride_bl"),  # out of reach
])
def test_bad_input_names_the_field(robot, kwargs, field):
    with pytest.raises(ValueError, match=field):
        fit_ctr_reflex(robot, **kwargs)


def test_a_later_fit_reads_the_cached_one_bit_for_bit(robot, reflex, tmp_path, monkeypatch):
    monkeypatch.setenv("LOCOMOTOR_CACHE_DIR", str(tmp_path))
    fit_ctr_reflex(robot)  # computes and keeps it

    def no_fitting(*args):
        raise AssertionError("the fit ran again instead of being read from the cache")

    monkeypatch.setattr(ctr_reflex, "_fit", no_fitting)
    cached = fit_ctr_reflex(robot)
    for field in ("offset", "k_thc", "k_fti", "r_squared", "penetration_rest",
                  "penetration_reflex"):
        assert getattr(cached, field).tobytes() == getattr(reflex, field).tobytes(), field
    assert cached.n_strokes == reflex.n_strokes
    with pytest.raises(AssertionError, match="ran again"):
        fit_ctr_reflex(robot, n_samples=11)  # other arguments are another entry
