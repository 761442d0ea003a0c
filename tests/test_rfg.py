"""Random function generator: half-cosine moves to random values within bounds."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.control.cpg_walker import motor_profile
from locomotor.learn.rfg import (
    MotorParameter,
    RandomFunctionGenerator,
    apply_parameters,
    parameter_values,
)

FRONT_COXA_BIAS = MotorParameter("front_coxa_bias", ("L1", "R1"), "ThC", "bias", -0.3, 0.3)
HIND_TIBIA_GAIN = MotorParameter("hind_tibia_gain", ("L3", "R3"), "FTi", "gain", 0.0, 0.5)


def test_a_move_is_a_half_cosine_from_the_current_value_to_a_drawn_one():
    rfg = RandomFunctionGenerator((FRONT_COXA_BIAS, HIND_TIBIA_GAIN), 0.05,
                                  np.random.default_rng(3))
    start = np.array([0.1, 0.2])
    target = rfg.draw(1.0, start)
    assert -0.3 <= target[0] <= 0.3 and 0.0 <= target[1] <= 0.5
    np.testing.assert_allclose(rfg.value(0.9), start)  # before the move
    np.testing.assert_allclose(rfg.value(1.0), start)
    np.testing.assert_allclose(rfg.value(1.025), 0.5 * (start + target))  # half way
    np.testing.assert_allclose(rfg.value(1.05), target)
    np.testing.assert_allclose(rfg.value(2.0), target)
    # Zero slope at both ends: the first and last 1% of the move change it by ~1e-4.
    for t in (1.0005, 1.0495):
        ahead = abs(rfg.value(t) - rfg.value(1.0 if t < 1.02 else 1.05))
        assert (ahead <= 2.5e-4 * np.abs(target - start) + 1e-15).all()


def test_the_same_seed_draws_the_same_values():
    draws = []
    for _ in range(2):
        rfg = RandomFunctionGenerator((FRONT_COXA_BIAS,), 0.1, np.random.default_rng(7))
        draws.append([rfg.draw(float(k), [0.0])[0] for k in range(5)])
    assert draws[0] == draws[1]
    assert len(set(draws[0])) == 5


def test_values_land_in_the_walkers_bias_and_gain_for_both_legs_and_phases():
    bias, gain = motor_profile(0.2, 0.4, 0.3)
    apply_parameters((FRONT_COXA_BIAS, HIND_TIBIA_GAIN), np.array([0.25, 0.1]), bias, gain)
    assert (bias[[0, 3], 0, :] == 0.25).all() and (bias[[1, 2, 4, 5], 0, :] == 0.0).all()
    assert (gain[[2, 5], 2, :] == 0.1).all()  # default: both step phases
    np.testing.assert_array_equal(
        parameter_values((FRONT_COXA_BIAS, HIND_TIBIA_GAIN), bias, gain), [0.25, 0.1])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"legs": ("L4",)}, "legs"),
    ({"joint": "knee"}, "joint"),
    ({"kind": "offset"}, "kind"),
    ({"low": 0.3, "high": 0.3}, "expected finite low < high"),
    ({"kind": "gain", "low": -0.1}, "expected a gain >= 0"),
])
def test_bad_parameters_are_named(kwargs, message):
    fields = {"name": "p", "legs": ("L1",), "joint": "ThC", "kind": "bias", "low": -0.1,
              "high": 0.1, **kwargs}
    with pytest.raises(ValueError, match=message):
        MotorParameter(**fields)
    with pytest.raises(ValueError, match="transition_s"):
        RandomFunctionGenerator((FRONT_COXA_BIAS,), 0.0, np.random.default_rng(0))
