"""The Drosophibot walker's network: joint CPGs, decisions, timing, Cruse rules, commands."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary
from locomotor.bodies.hexapod import drosophibot
from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.sns.ctr_reflex import fit_ctr_reflex
from locomotor.control.sns.walker import SnsWalker, WalkerParams, descending_levels
from locomotor.neural import sns
from locomotor.sim.loop import hexapod_loop
from locomotor.sim.model import build_hexapod_model
from locomotor.sim.rates import Rates


@pytest.fixture(scope="module")
def robot():
    return build_hexapod_model(drosophibot())


@pytest.fixture(scope="module")
def reflex(robot):
    return fit_ctr_reflex(robot)


def _resting_current(walker):
    """Applied currents of a body standing still at rest (no load, no motion)."""
    current = np.zeros(walker.network.n_neurons)
    current[walker.wired.descending] = descending_levels(walker.params)
    return current


def _run(walker, current, ms):
    for _ in range(ms):
        sns.step_inplace(walker.network, walker.state, current, 1.0)
    return walker.state.u


def _u(walker, name):
    return walker.state.u[walker.wired.names.index(name)]


def test_thc_and_fti_share_one_structure_and_the_ctr_has_a_reduced_one(robot, reflex):
    names = SnsWalker(robot, reflex).wired.names
    parts = {joint: {n.split(".", 2)[2] for n in names if n.startswith(f"L1.{joint}.")}
             for joint in ("ThC", "CTr", "FTi")}
    assert parts["ThC"] == parts["FTi"]
    full = {"hc+", "hc-", "aep", "pep", "dec+", "dec-", "nsi+", "nsi-", "mn+", "mn-"}
    assert full <= parts["ThC"]
    assert parts["CTr"] < parts["ThC"] | {"st", "sw"} and "aep" not in parts["CTr"]


def test_every_synapse_says_what_it_computes(robot, reflex):
    wiring = SnsWalker(robot, reflex).wired.wiring
    assert len(wiring) == SnsWalker(robot, reflex).network.n_synapses
    assert all(": " in line and "g_max" in line for line in wiring)
    assert any(line.startswith("L2.CTr.hc+ -> L1.pep_reached: gate: Cruse rule 1")
               for line in wiring)


def test_without_sensory_timing_each_joint_cpg_holds_its_phase_and_timing_flips_it(
        robot, reflex):
    # Cruse rule 1 off: in the tripod start every stance leg's neighbours are lifted.
    walker = SnsWalker(robot, reflex, WalkerParams(rule1_g_us=0.0, rule1_contralateral_g_us=0.0))
    walker.reset(np.random.default_rng(0))
    current = _resting_current(walker)
    _run(walker, current, 2000)
    np.testing.assert_array_equal(walker.in_stance(), [True, False, True, False, True, False])
    # Walking forward the ThC retracts (-) in stance; L1 reaches its PEP: every joint swings.
    pep = walker.wired.pep_reached[0]
    current[pep] = 40.0
    _run(walker, current, 200)
    assert not walker.in_stance()[0]
    assert _u(walker, "L1.ThC.hc+") > 15 and _u(walker, "L1.ThC.hc-") < 5
    current[pep] = 0.0
    _run(walker, current, 1000)
    assert not walker.in_stance()[0]  # it stays in swing after leaving the PEP
    current[walker.wired.names.index("L1.aep_reached")] = 40.0
    _run(walker, current, 200)
    assert walker.in_stance()[0] and _u(walker, "L1.ThC.hc-") > 15


@pytest.mark.parametrize(("translation", "rotation", "thc_plus_in_stance"), [
    (1.0, 0.0, [False] * 6),  # forward: every stance ThC retracts
    (-1.0, 0.0, [True] * 6),  # backward: every one protracts
    (0.0, 1.0, [True, True, True, False, False, False]),  # turn left in place
])
def test_descending_commands_set_each_decision(robot, reflex, translation, rotation,
                                               thc_plus_in_stance):
    walker = SnsWalker(robot, reflex, WalkerParams(translation=translation, rotation=rotation))
    walker.reset(np.random.default_rng(0))
    _run(walker, _resting_current(walker), 500)
    dec = walker.state.u[walker.wired.decision]  # (6, joint, [+, -])
    np.testing.assert_array_equal(dec[:, 0, 0] > dec[:, 0, 1], thc_plus_in_stance)
    # The FTi: front legs move it opposite to the ThC in stance, the others with it.
    fti_plus = [t if LEG_NAMES[leg] in ("L1", "R1") else not t
                for leg, t in enumerate(thc_plus_in_stance)]
    np.testing.assert_array_equal(dec[:, 1, 0] > dec[:, 1, 1], fti_plus)
    assert (np.abs(dec[:, :, 0] - dec[:, :, 1]) > 10).all()  # each decision is clear-cut


@pytest.mark.parametrize(("translation", "rotation", "left", "right"), [
    (1.0, 0.0, 1.0, 1.0),  # straight: every leg its full stance command
    (0.75, 0.25, 0.5, 1.0),  # curve to the left: the inner (left) legs half of it
    (0.0, 1.0, 1.0, 1.0),  # turning in place: full on both sides, opposite signs
])
def test_each_legs_stance_speed_follows_its_own_stance_command(robot, reflex, translation,
                                                               rotation, left, right):
    walker = SnsWalker(robot, reflex, WalkerParams(translation=translation, rotation=rotation))
    walker.reset(np.random.default_rng(0))
    _run(walker, _resting_current(walker), 300)
    for leg, expected in (("L1", left), ("L3", left), ("R1", right), ("R3", right)):
        magnitude = max(_u(walker, f"{leg}.stroke+"), 0.0) + max(_u(walker, f"{leg}.stroke-"), 0.0)
        # |stance command| x R, within the shunting synapses' sublinear sum
        assert magnitude == pytest.approx(expected * 20.0, rel=0.1), leg


def test_the_swing_nsi_measures_the_distance_still_to_the_intended_aep(robot, reflex):
    walker = SnsWalker(robot, reflex)
    walker.reset(np.random.default_rng(0))
    current = _resting_current(walker)
    meas = walker.wired.names.index("L2.ThC.meas")  # L2 starts in swing (protracting)
    _run(walker, current, 300)
    far = _u(walker, "L2.ThC.nsi+")
    current[meas] = 20.0  # the ThC at +0.25 rad, beyond its intended AEP
    _run(walker, current, 50)
    assert far > 2.0 and _u(walker, "L2.ThC.nsi+") <= 0.0
    assert _u(walker, "L1.ThC.nsi+") <= 0.0  # L1 is in stance: its swing NSIs are off


@pytest.mark.parametrize(("ipsilateral", "contralateral", "expect_swing"), [
    (4.0, None, False),  # both neighbours hold it
    (0.0, None, True),  # rule 1 off
    (0.0, 4.0, False),  # R1, the contralateral neighbour, alone holds it
    (4.0, 0.0, False),  # L2, the posterior one, alone holds it
])
def test_rule_one_holds_a_leg_while_a_neighbour_is_lifted(robot, reflex, ipsilateral,
                                                          contralateral, expect_swing):
    walker = SnsWalker(robot, reflex, WalkerParams(
        rule1_g_us=ipsilateral, rule1_contralateral_g_us=contralateral))
    walker.reset(np.random.default_rng(0))
    current = _resting_current(walker)
    # L1 (stance) well past its PEP while L2 and R1, its neighbours, swing.
    current[walker.wired.names.index("L1.ThC.meas")] = -20.0
    _run(walker, current, 300)
    assert walker.in_stance()[0] != expect_swing


def test_it_walks_forward_without_falling(robot, reflex):
    walker = SnsWalker(robot, reflex)
    loop = hexapod_loop(robot, Rates(1e-3, 1e-2, 2e-2), walker)
    result = loop.run(12.0, np.random.default_rng(0))
    assert result.unstable is None
    rec = result.recording
    spec = robot.spec
    summary = gait_summary(rec.foot_contact, rec.body_pos, rec.body_quat, 2e-2,
                           spec.body_length, warmup_s=4.0, min_height=0.5 * spec.standing_height,
                           min_run_s=0.1)
    assert summary["falls"] == 0 and summary["speed_bl_s"] > 0.1
    stance = rec.signals[:, :6]
    onsets = [np.flatnonzero(np.diff(stance[:, leg]) > 0.5) for leg in range(6)]
    assert all(len(o) >= 4 for o in onsets)


def test_bad_commands_are_refused():
    with pytest.raises(ValueError, match="rotation = 1.5"):
        WalkerParams(rotation=1.5)
    with pytest.raises(ValueError, match="outside the network's range"):
        WalkerParams(translation=0.0, rotation=0.0)
    with pytest.raises(ValueError, match="left legs' stance command"):
        WalkerParams(translation=1.0, rotation=1.0)
    with pytest.raises(ValueError, match="thc_target_deg"):
        WalkerParams(thc_target_deg=0.0)
    with pytest.raises(ValueError, match="rule1_contralateral_g_us = -1"):
        WalkerParams(rule1_contralateral_g_us=-1.0)
