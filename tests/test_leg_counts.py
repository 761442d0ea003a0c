"""Leg names and counts come from the body: kinematics, gait metrics and plots serve a
quadruped as they serve the hexapod, and the hexapod-only controllers refuse it in one line."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary, tripod_coordination_strength
from locomotor.analysis.plots import plot_stepping_diagram
from locomotor.analysis.walk_metrics import by_leg
from locomotor.bodies.contract import LeggedBody, LegSpec
from locomotor.bodies.hopper import toy_hopper
from locomotor.bodies.mjcf import SI, MjcfFragment
from locomotor.bodies.quadruped import toy_quadruped
from locomotor.control.sns.walker import SnsWalker
from locomotor.control.walknet.controller import WalknetController
from locomotor.control.walknet.reference import TipPath, solve_reference
from locomotor.sim.kinematics import LegKinematics
from locomotor.sim.model import build_body_model

DT = 0.01
DIAGONALS = ((0, 3), (1, 2))  # LF with RH, RF with LH (the toy quadruped's leg order)


def _gait(partners: dict[int, float], n_samples: int = 600, period: int = 60) -> np.ndarray:
    """(T, 4) contacts: each leg in stance for half of its cycle, at the given phase shift."""
    t = np.arange(n_samples)[:, None]
    shift = np.array([partners[leg] for leg in range(4)]) * period
    return ((t - shift) % period) < period // 2


TROT = {0: 0.0, 3: 0.0, 1: 0.5, 2: 0.5}  # diagonal pairs together
PACE = {0: 0.0, 2: 0.0, 1: 0.5, 3: 0.5}  # same-side pairs together: diagonals alternate


# --- kinematics --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quadruped_kinematics() -> LegKinematics:
    return LegKinematics(build_body_model(toy_quadruped()))


def test_kinematics_of_a_quadruped_rest_each_foot_straight_below_its_hip(quadruped_kinematics):
    body = toy_quadruped()
    kinematics = quadruped_kinematics
    assert (kinematics.n_legs, kinematics.n_joints) == (4, 2)
    # The zigzag leg puts the foot below the hip; the hips sit at the trunk's corners.
    x, y = body.body_length / 2, body.body_width / 2
    z = -(body.standing_height - body.foot_radius)
    expected = [(x, y, z), (x, -y, z), (-x, y, z), (-x, -y, z)]  # LF, RF, LH, RH
    np.testing.assert_allclose(kinematics.rest_feet, expected, atol=1e-12)


def test_inverse_kinematics_of_a_quadruped_leg_bends_the_knee_as_the_law_of_cosines_says(
        quadruped_kinematics):
    body, kinematics = toy_quadruped(), quadruped_kinematics
    hip = kinematics.rest_feet[1] - (0.0, 0.0, kinematics.rest_feet[1, 2])
    target = kinematics.rest_feet[1] + (0.03, 0.0, 0.04)  # forward and up, in the leg's plane
    joints, reached = kinematics.solve(1, target[None])
    np.testing.assert_allclose(reached[0], target, atol=1e-5)
    feet = np.zeros((4, 2))
    feet[1] = joints[0]
    np.testing.assert_allclose(kinematics.feet(feet)[1], reached[0], atol=1e-12)

    def interior(distance: float) -> float:  # knee angle between thigh and shank
        t, s = body.thigh, body.shank
        return math.acos((t * t + s * s - distance * distance) / (2 * t * s))

    rest_distance = np.linalg.norm(kinematics.rest_feet[1] - hip)
    bend = abs(interior(np.linalg.norm(target - hip)) - interior(rest_distance))
    assert abs(joints[0, 1]) == pytest.approx(bend, abs=1e-4)


# --- gait metrics and plots --------------------------------------------------------------------


def test_a_quadruped_trot_scores_a_full_tcs_over_its_diagonals_and_a_pace_none():
    trot = tripod_coordination_strength(_gait(TROT), DT, DIAGONALS)
    pace = tripod_coordination_strength(_gait(PACE), DT, DIAGONALS)
    assert trot == pytest.approx(1.0) and pace == pytest.approx(0.0)


def test_a_quadruped_gait_summary_keys_its_legs_by_the_bodys_names():
    body = toy_quadruped()
    contacts = _gait(TROT)
    com = np.column_stack([np.arange(len(contacts)) * DT * 0.1, np.zeros((len(contacts), 2))])
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(contacts), 1))
    summary = gait_summary(contacts, com, quat, DT, body.body_length, groups=DIAGONALS)
    assert by_leg(body.leg_names, summary["duty_factor"]) == pytest.approx(
        {"LF": 0.5, "RF": 0.5, "LH": 0.5, "RH": 0.5})
    assert summary["tcs"] == pytest.approx(1.0) and summary["speed_m_s"] == pytest.approx(0.1)


def test_the_default_tripods_refuse_a_four_legged_recording_in_one_line():
    with pytest.raises(ValueError, match=r"groups = None: the default groups are a hexapod's "
                                         r"tripods, expected 6 legs, got 4; pass this body's"):
        tripod_coordination_strength(_gait(TROT), DT)


def test_a_stepping_diagram_labels_a_quadrupeds_rows_by_its_leg_names():
    figure = plot_stepping_diagram(_gait(TROT), DT, toy_quadruped().leg_names)
    (axes,) = figure.axes
    assert [label.get_text() for label in axes.get_yticklabels()] == ["RH", "LH", "RF", "LF"]
    assert len(axes.collections) == 4


def test_a_stepping_diagram_without_names_numbers_its_rows_whatever_their_count():
    six = np.ones((10, 6), dtype=bool)  # six columns need not be a hexapod's L1..R3
    (axes,) = plot_stepping_diagram(six, DT).axes
    assert [label.get_text() for label in axes.get_yticklabels()] == [
        f"leg {i}" for i in range(5, -1, -1)]


# --- hexapod-only controllers ------------------------------------------------------------------


@pytest.fixture(scope="module")
def quadruped_model():
    return build_body_model(toy_quadruped())


def test_walknet_refuses_a_quadruped_in_one_line(quadruped_model):
    legs = r"a body with 4 legs \(LF, RF, LH, RH\): expected 6 legs"
    with pytest.raises(ValueError, match=rf"^WalknetController: {legs} \(its coordination"):
        WalknetController(quadruped_model)
    with pytest.raises(ValueError, match=rf"^solve_reference: {legs} \(the tip path"):
        solve_reference(quadruped_model, TipPath())


def test_the_sns_walker_refuses_a_one_legged_hopper_in_one_line():
    hopper = build_body_model(toy_hopper())
    with pytest.raises(ValueError, match=r"^SnsWalker: a body with 1 leg \(leg\): expected 6 "
                                         r"legs \(its network is wired for a hexapod's"):
        SnsWalker(hopper, reflex=None)  # refused before the reflex is read


# --- the contract's root -----------------------------------------------------------------------


def test_bodies_take_their_root_joints_from_the_contract_unless_they_name_their_own():
    assert (toy_quadruped().root_body, toy_quadruped().root_joints) == ("trunk", ("trunk_root",))
    assert (toy_hopper().root_body, toy_hopper().root_joints) == ("trunk", ("trunk_x", "trunk_z"))


@dataclass(frozen=True)
class _Rootless(LeggedBody):
    """A body that forgot to name its root."""

    name: str = "rootless"
    units: object = SI
    physics_dt: float = 1e-3
    contact_timeconst: float = 4e-3
    contact_distance: float = 0.0
    standing_height: float = 0.1
    body_length: float = 0.1

    @property
    def leg_specs(self) -> tuple[LegSpec, ...]:
        return (LegSpec("leg", ("hip",), "foot_geom", "foot", "foot_touch"),)

    def build_mjcf(self) -> MjcfFragment:
        return MjcfFragment()


def test_a_body_without_a_root_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"_Rootless\('rootless'\)\.ROOT: not set; expected"):
        _Rootless().check_contract()
