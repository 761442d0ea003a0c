"""The cat's spinal controller: PF neurons, parameter files, the reflex kernel, the RG step."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from locomotor.control.cat_params import (
    BUILTIN_PARAMS,
    PF_NEURONS,
    CatMotorParams,
    CatPatternParams,
    CatRhythmParams,
    CatSpinalParams,
    load_params,
    params_to_dict,
    write_params,
)
from locomotor.control.cat_reflexes import motor_table, muscle_type
from locomotor.control.cat_spinal import CatSpinalController
from locomotor.neural import matsuoka
from locomotor.neural.pattern_formation import pf_output, pf_outputs
from locomotor.neural.validation import IntegrationDiverged
from locomotor.sim.observation import Observation

LEGS = ("LF", "RF", "LH", "RH")
MUSCLES = tuple(f"{leg}_{m}" for leg in LEGS for m in (
    ("SF", "SE", "EE", "EF", "WE", "WF") if leg[1] == "F"
    else ("BFA", "IP", "VA", "BFP", "TA", "SOL")))


# --------------------------------------------------------------------------- PF neurons


def test_a_pf_neuron_peaks_at_its_phi_and_halves_at_its_half_width():
    phi, psi, mu = 15.0, 25.0, 0.4  # varphi = 0.5, half width mu * psi / 50 = 0.2
    assert pf_output(0.5, phi, psi, mu, 1.0) == pytest.approx(1.0)
    assert pf_output(0.7, phi, psi, mu, 1.0) == pytest.approx(0.5)
    assert pf_output(0.3, phi, psi, mu, 1.0) == pytest.approx(0.5)
    # A reticulospinal command of 2 doubles the half width.
    assert pf_output(0.9, phi, psi, mu, 2.0) == pytest.approx(0.5)
    # Far from the peak it has faded; its flanks fall monotonically.
    values = [pf_output(x, phi, psi, mu, 1.0) for x in np.linspace(0.5, 1.5, 11)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    assert values[-1] < 1e-10
    assert pf_output(0.5, phi, 0.0, mu, 1.0) == 0.0  # a bump of no width never fires


def test_the_numpy_and_compiled_pf_outputs_agree():
    pf = np.linspace(-0.2, 1.4, 17)
    expected = [pf_output(float(x), 21.0, 12.0, 0.5, 1.0) for x in pf]
    np.testing.assert_allclose(pf_outputs(pf, 21.0, 12.0, 0.5), expected, rtol=1e-12)


# --------------------------------------------------------------------------- parameter files


def test_a_parameter_file_round_trips(tmp_path):
    params = CatSpinalParams(pattern=CatPatternParams(phi_IP=3.5),
                             motor=CatMotorParams(gy_SF=0.75))
    write_params(params, tmp_path / "p.json")
    assert load_params(tmp_path / "p.json") == params
    assert isinstance(load_params(BUILTIN_PARAMS), CatSpinalParams)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["motor"].pop("gy_SF"), r"motor: missing key 'gy_SF'"),
    (lambda d: d["rhythm"].update(extra=1.0), r"rhythm: unknown key 'extra'"),
    (lambda d: d.pop("pattern"), r"missing key 'pattern'"),
    (lambda d: d["pattern"].update(psi_SF=-1.0), r"pattern\.psi_SF"),
])
def test_a_bad_parameter_file_is_refused_naming_the_key(tmp_path, change, message):
    values = params_to_dict(CatSpinalParams())
    change(values)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(values))
    with pytest.raises(ValueError, match=message):
        load_params(path)


def test_a_missing_parameter_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no such parameter file"):
        load_params(tmp_path / "nothing.json")


# --------------------------------------------------------------------------- the kernel


class Kernel:
    """A controller whose kernel is stepped on chosen sensed values."""

    def __init__(self, motor: CatMotorParams | None = None, standing: float = 0.2) -> None:
        self.controller = _controller(params=CatSpinalParams(motor=motor or CatMotorParams()),
                                      standing=np.full(len(MUSCLES), standing))
        c = self.controller
        self.params, self.network = c.params, c.network
        self.state, self.swing, self.phase_time, self.pf = c.state, c.swing, c.phase_time, c.pf
        self.pf_out, self.excitation, self.ct = c.pf_out, c.excitation, c.ct_offsets
        self.pf[:] = 1.0

    def step(self, load, protraction=None, length=None, dt=0.005, rg=None):
        if rg is not None:
            self.state[:] = rg
        try:
            return self.controller.kernel_step(
                dt, np.asarray(load, float),
                np.zeros(4) if protraction is None else np.asarray(protraction, float),
                np.zeros(4), np.full(len(MUSCLES), 0.85) if length is None else length,
                np.zeros(len(MUSCLES)))
        except ValueError:
            return -1


def _flexor_ahead(leg: int) -> np.ndarray:
    """A rhythm state with ``leg``'s flexor far ahead of its extensor (others extensor)."""
    state = np.zeros((8, 2))
    state[0::2, 0] = 1.0
    state[2 * leg, 0], state[2 * leg + 1, 0] = -1.0, 3.0
    return state


def test_a_leg_lifts_off_when_its_flexor_wins_only_after_its_shortest_stance():
    kernel = Kernel()
    min_stance = kernel.params.rhythm.min_stance_s
    steps = 0
    while kernel.step(np.ones(4), rg=_flexor_ahead(0)) == 0:
        steps += 1
        assert steps < 1000
    assert abs(steps + 1 - math.ceil(min_stance / 0.005)) <= 1  # not before min_stance
    assert kernel.swing.tolist() == [1, 0, 0, 0]
    assert kernel.pf[0] == pytest.approx(0.005 / kernel.params.rhythm.swing_s)  # reset


def test_a_swing_ends_on_ground_force_or_hip_position_after_its_shortest_swing():
    kernel = Kernel()
    kernel.swing[:] = (1, 1, 0, 0)
    r = kernel.params.rhythm
    kernel.step([r.load_threshold, 0.0, 1.0, 1.0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [1, 1, 0, 0]  # too soon to land
    kernel.phase_time[:2] = r.min_swing_s
    kernel.step([r.load_threshold, 0.0, 1.0, 1.0], [0.0, 0.0, 0, 0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [1, 1, 0, 0]  # LF's foot never left the ground
    kernel.step([0.0, 0.0, 1.0, 1.0], rg=_flexor_ahead(0))
    kernel.step([r.load_threshold, 0.0, 1.0, 1.0], [0.0, 0.0, 0, 0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [0, 1, 0, 0]  # LF lifted, then landed on its load
    kernel.step([1.0, 1.0, 1.0, 1.0], [0.0, r.touchdown_rad, 0, 0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [0, 0, 0, 0]  # RF reached its touch-down angle


def test_a_landing_ends_a_swing_only_with_the_leg_protracted_far_enough():
    params = CatSpinalParams(rhythm=CatRhythmParams(landing_rad=0.1, touchdown_rad=0.5))
    kernel = Kernel()
    kernel.controller = _controller(params=params)
    c = kernel.controller
    kernel.state, kernel.swing, kernel.phase_time = c.state, c.swing, c.phase_time
    kernel.swing[:] = (1, 1, 0, 0)
    kernel.phase_time[:2] = 1.0
    kernel.step([0.0, 0.0, 1.0, 1.0], rg=_flexor_ahead(0))  # both feet lift
    # Both land; LF is protracted 0.05 rad (stubbing), RF 0.15 rad.
    kernel.step([1.0, 1.0, 1.0, 1.0], [0.05, 0.15, 0.0, 0.0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [1, 0, 0, 0]


def test_the_hind_legs_swings_end_on_their_own_angles():
    params = CatSpinalParams(rhythm=CatRhythmParams(
        touchdown_rad=0.5, landing_rad=0.1, hind_touchdown_rad=0.15, hind_landing_rad=-0.2))
    kernel = Kernel()
    kernel.controller = _controller(params=params)
    c = kernel.controller
    kernel.state, kernel.swing, kernel.phase_time = c.state, c.swing, c.phase_time
    kernel.swing[:] = (1, 0, 1, 0)  # LF and LH swing
    kernel.phase_time[:] = 1.0
    # Both protracted 0.2 rad in the air: past the hind touch-down angle, short of the fore.
    kernel.step([0.0, 1.0, 0.0, 1.0], [0.2, 0.0, 0.2, 0.0], rg=_flexor_ahead(0))
    assert kernel.swing.tolist() == [1, 0, 0, 0]
    kernel.swing[:] = (0, 1, 0, 1)  # RF and RH swing, lift and land 0.05 rad behind rest
    kernel.step([1.0, 0.0, 1.0, 0.0], [0.0, -0.05, 0.0, -0.05], rg=_flexor_ahead(1))
    kernel.step([1.0, 1.0, 1.0, 1.0], [0.0, -0.05, 0.0, -0.05], rg=_flexor_ahead(1))
    assert kernel.swing.tolist() == [0, 1, 0, 0]  # the fore foot stubbed, the hind landed


def test_a_swing_that_neither_lands_nor_reaches_its_angle_ends_after_the_longest():
    params = CatSpinalParams(rhythm=CatRhythmParams(min_swing_s=0.1, max_swing_s=0.3))
    controller = _controller(params=params)
    controller.swing[:] = (1, 0, 0, 0)
    controller.pf[:] = 1.0
    steps = 0
    while controller.swing[0] == 1:
        # The foot stays in the air and the hip where it is.
        controller.kernel_step(0.005, np.array([0.0, 1.0, 1.0, 1.0]), np.zeros(4),
                               np.zeros(4), np.full(len(MUSCLES), 0.8),
                               np.zeros(len(MUSCLES)))
        steps += 1
        assert steps < 100
    assert steps == 60  # 0.3 s of 5 ms steps
    with pytest.raises(ValueError, match="max_swing_s = 0.05: expected >= min_swing_s"):
        CatRhythmParams(min_swing_s=0.1, max_swing_s=0.05)


def test_the_swing_equations_are_those_of_the_paper():
    motor = CatMotorParams(s0_IP=0.1, gy_IP=0.6, gl_IP=0.5, loff_IP=0.8, s0_EF=0.3,
                           gy_EF=0.4, gl_EF=1.0, loff_EF=0.9, s0_BFP=0.05, gy_BFP=0.5,
                           c_BFP=0.1, gf_BFP=0.2)
    kernel = Kernel(motor, standing=0.2)
    kernel.swing[:] = 1
    kernel.phase_time[:] = 0.0
    length = np.linspace(0.8, 1.1, len(MUSCLES))
    load = np.array([0.3, 0.3, 0.4, 0.4])
    kernel.step(load, length=length, rg=_flexor_ahead(0))
    y = kernel.pf_out
    ip, ef, bfp = MUSCLES.index("LH_IP"), MUSCLES.index("LF_EF"), MUSCLES.index("LH_BFP")
    pf = {name: i for i, name in enumerate(PF_NEURONS)}
    # eq. 11: S_IP = S0 + G^Y Y_IP + G^l (l_CE - l_off)
    assert kernel.excitation[ip] == pytest.approx(
        0.2 + 0.1 + 0.6 * y[2, pf["IP"]] + 0.5 * (length[ip] - 0.8))
    # eq. 17: S_EF = S0 - G^Y (1 - Y_EF) + G^l Y_EF (l_CE - l_off)
    assert kernel.excitation[ef] == pytest.approx(np.clip(
        0.2 + 0.3 - 0.4 * (1 - y[0, pf["EF"]]) + 1.0 * y[0, pf["EF"]] * (length[ef] - 0.9),
        0, 1))
    # eq. 13: S_BFP = S0 + G^Y Y_BFP - C_BFP + G^F F_leg
    assert kernel.excitation[bfp] == pytest.approx(
        0.2 + 0.05 + 0.5 * y[2, pf["BFP"]] - 0.1 + 0.2 * 0.4)


def test_stance_is_force_feedback_about_the_standing_load():
    motor = CatMotorParams(st_VA=0.05, gfst_VA=0.3, st_IP=0.0, gfst_IP=-0.2)
    kernel = Kernel(motor, standing=0.3)
    load = np.array([1.0, 1.0, 1.5, 0.5])
    kernel.step(load, rg=np.zeros((8, 2)))
    va, ip = MUSCLES.index("LH_VA"), MUSCLES.index("RH_IP")
    assert kernel.excitation[va] == pytest.approx(0.3 + 0.05 + 0.3 * 0.5)
    assert kernel.excitation[ip] == pytest.approx(0.3)  # below the standing load: its tone
    # More load, more extensor: positive force feedback.
    kernel.step(np.array([1.0, 1.0, 2.0, 0.5]), rg=np.zeros((8, 2)))
    assert kernel.excitation[va] > 0.3 + 0.05 + 0.3 * 0.5


def test_in_stance_the_hip_and_shoulder_flexors_have_their_own_stretch_gain():
    # Every muscle 0.05 above its standing length (0.85 against 0.8), all legs in stance.
    for flexor_gain in (0.0, 1.0):
        kernel = Kernel(CatMotorParams(glpst=2.0, glpst_flexor=flexor_gain), standing=0.3)
        kernel.step(np.ones(4), rg=np.zeros((8, 2)))
        for leg in LEGS:
            extensor, flexor = ("BFA", "IP") if leg[1] == "H" else ("SE", "SF")
            assert kernel.excitation[MUSCLES.index(f"{leg}_{extensor}")] == \
                pytest.approx(0.3 + 2.0 * 0.05)
            assert kernel.excitation[MUSCLES.index(f"{leg}_{flexor}")] == \
                pytest.approx(0.3 + flexor_gain * 0.05)


def _first_stance_step(gyro: tuple[float, float, float], **motor) -> np.ndarray:
    """The excitations of the first step after settling (every leg still in stance)."""
    controller = _controller(params=CatSpinalParams(motor=CatMotorParams(**motor)),
                             gyro_index=4)
    controller.reset(np.random.default_rng(0))
    obs = Observation(12, 4, 10, len(MUSCLES))
    obs.foot_force[:] = 7.5
    obs.muscle_length[:] = 0.8
    obs.sensors[4:7] = gyro
    for _ in range(int(round(controller.params.rhythm.settle_s / 0.005)) + 1):
        controller.step(obs, 0.005)
    assert not controller.swing.any()
    return controller.excitation.copy()


def test_the_postural_reflex_answers_the_trunks_tilt_rates():
    still = _first_stance_step((0.0, 0.0, 0.0), gpost_roll_rate=0.5, gpost_pitch_rate=0.4)
    rolling = _first_stance_step((0.2, 0.0, 0.0), gpost_roll_rate=0.5, gpost_pitch_rate=0.4)
    pitching = _first_stance_step((0.0, 0.1, 0.0), gpost_roll_rate=0.5, gpost_pitch_rate=0.4)
    for leg in LEGS:
        extensor, flexor = ("VA", "TA") if leg[1] == "H" else ("EE", "EF")
        e, f = MUSCLES.index(f"{leg}_{extensor}"), MUSCLES.index(f"{leg}_{flexor}")
        # Rolling to the right (about +x): the right legs' support extensors more, the
        # left legs' less; their flexors the other way.
        side = 1.0 if leg[0] == "R" else -1.0
        assert rolling[e] - still[e] == pytest.approx(side * 0.5 * 0.2)
        assert rolling[f] - still[f] == pytest.approx(-side * 0.5 * 0.2)
        # Pitching nose down (about +y): the fore legs' more, the hind legs' less.
        girdle = 1.0 if leg[1] == "F" else -1.0
        assert pitching[e] - still[e] == pytest.approx(girdle * 0.4 * 0.1)


def test_the_ct_offsets_act_only_in_swing():
    kernel = Kernel(CatMotorParams(gl_BFA=1.0))
    kernel.swing[:] = (0, 0, 1, 0)  # LH swings, RH stands
    kernel.step(np.zeros(4), rg=_flexor_ahead(2))
    before = kernel.excitation.copy()
    kernel.swing[:] = (0, 0, 1, 0)
    kernel.phase_time[:] = 0.0
    kernel.ct[:, 0] = 0.1  # l_CT,1: the BFA's offset, on every leg
    kernel.step(np.zeros(4), rg=_flexor_ahead(2))
    lh, rh = MUSCLES.index("LH_BFA"), MUSCLES.index("RH_BFA")
    assert kernel.excitation[lh] == pytest.approx(before[lh] - 0.1)
    assert kernel.excitation[rh] == pytest.approx(before[rh])


def test_excitations_are_clipped_to_the_unit_interval():
    kernel = Kernel(CatMotorParams(st_VA=1.0, st_IP=-1.0), standing=0.5)
    kernel.step(np.ones(4), rg=np.zeros((8, 2)))
    assert kernel.excitation[MUSCLES.index("LH_VA")] == 1.0
    assert kernel.excitation[MUSCLES.index("LH_IP")] == 0.0


def test_the_kernels_rhythm_step_is_the_matsuoka_modules():
    kernel = Kernel()
    rng = np.random.default_rng(4)
    start = rng.normal(size=(8, 2))
    load, protraction = rng.uniform(0, 2, 4), rng.uniform(-0.3, 0.3, 4)
    kernel.step(load, protraction, rg=start.copy())
    expected = start.copy()
    inputs = np.empty(8)
    inputs[0::2], inputs[1::2] = load, -protraction
    matsuoka.step_inplace(kernel.network, expected, inputs, 0.005)
    np.testing.assert_array_equal(kernel.state, expected)


def test_a_diverging_rhythm_is_reported():
    kernel = Kernel()
    assert kernel.controller.kernel_step(0.005, np.ones(4), np.zeros(4), np.zeros(4),
                                         np.full(len(MUSCLES), 0.8),
                                         np.zeros(len(MUSCLES))) >= 0
    kernel.state[:] = np.nan
    with pytest.raises(IntegrationDiverged, match="non-finite state"):
        kernel.controller.kernel_step(0.005, np.ones(4), np.zeros(4), np.zeros(4),
                                      np.full(len(MUSCLES), 0.8), np.zeros(len(MUSCLES)))


def test_muscle_names_are_resolved_once_and_bad_ones_refused():
    assert muscle_type("RH_BFP", LEGS) == (3, "BFP")
    with pytest.raises(ValueError, match="muscle 'XX_IP'"):
        muscle_type("XX_IP", LEGS)
    with pytest.raises(ValueError, match="muscle 'LF_GLUT'"):
        motor_table(("LF_GLUT",), LEGS, CatMotorParams())


# --------------------------------------------------------------------------- controller


def _controller(**kw) -> CatSpinalController:
    defaults = dict(params=CatSpinalParams(), leg_names=LEGS, muscles=MUSCLES,
                    proximal_joint=np.array([0, 3, 6, 9]), protraction_sign=np.ones(4),
                    standing=np.full(len(MUSCLES), 0.25),
                    rest_length=np.full(len(MUSCLES), 0.8), standing_load=7.5,
                    optimal_length=np.full(len(MUSCLES), 0.03))
    return CatSpinalController(**(defaults | kw))


def test_the_controller_holds_the_standing_excitation_while_it_settles():
    controller = _controller()
    controller.reset(np.random.default_rng(0))
    obs = Observation(12, 4, 0, len(MUSCLES))
    obs.foot_force[:] = 7.5
    settle = controller.params.rhythm.settle_s
    for _ in range(int(settle / 0.005) - 1):
        np.testing.assert_array_equal(controller.step(obs, 0.005), 0.25)
    for _ in range(200):
        controller.step(obs, 0.005)
    assert not np.allclose(controller.excitation, 0.25)  # it has started stepping
    assert len(controller.signals()) == len(controller.signal_names)


def test_the_controller_counts_activation_and_work():
    controller = _controller()
    controller.reset(np.random.default_rng(0))
    obs = Observation(12, 4, 0, len(MUSCLES))
    obs.muscle_force[:] = 10.0
    obs.muscle_velocity[:] = -2.0  # L0/s, shortening
    for _ in range(10):
        controller.step(obs, 0.005)
    # Standing excitation 0.25 on 24 muscles for 10 steps of the paper's 5 ms.
    assert controller.mn_activation == pytest.approx(10 * 24 * 0.25)
    assert controller.muscle_work_j == pytest.approx(10 * 0.005 * 24 * 10.0 * 2.0 * 0.03)


def test_the_controller_refuses_bad_shapes():
    with pytest.raises(ValueError, match="standing of shape"):
        _controller(standing=np.zeros(3))
    with pytest.raises(ValueError, match="optimal_length of shape"):
        _controller(optimal_length=np.zeros(3))
    with pytest.raises(ValueError, match="first_phase"):
        _controller(first_phase=(1, 0, 0))


def test_a_reset_gives_the_same_state_from_the_same_seed():
    a, b = _controller(), _controller()
    a.reset(np.random.default_rng(7))
    b.reset(np.random.default_rng(7))
    np.testing.assert_array_equal(a.state, b.state)
    c = dataclasses.replace(CatSpinalParams())
    assert c == CatSpinalParams()
