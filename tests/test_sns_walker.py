"""The Drosophibot walker's leg networks (first version): decisions, rules, reflex signs."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary
from locomotor.bodies.hexapod import drosophibot
from locomotor.control.sns import leg_network as net
from locomotor.control.sns.ctr_reflex import fit_ctr_reflex
from locomotor.control.sns.walker import SnsWalker, WalkerParams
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


def _run_leg(walker, current, ms):
    for _ in range(ms):
        sns.step_inplace(walker.network, walker.state, current, 1.0)
    return walker.state.u.reshape(6, net.N_PER_LEG)


def test_the_decision_is_bistable_and_pep_aep_switch_it(robot, reflex):
    walker = SnsWalker(robot, reflex)
    walker.reset(np.random.default_rng(0))
    current = np.zeros(6 * net.N_PER_LEG)
    current[net.ST :: net.N_PER_LEG] = net.R_MV
    current[net.SW :: net.N_PER_LEG] = net.R_MV
    u = _run_leg(walker, current, 2000)  # 2 s without input: each leg holds its phase
    assert (u[[0, 2, 4], net.ST] > 15).all() and (u[[0, 2, 4], net.SW] < 0).all()
    assert (u[[1, 3, 5], net.SW] > 15).all() and (u[[1, 3, 5], net.ST] < 0).all()
    current[net.PEP] = 40.0  # L1 reaches its PEP: swing
    u = _run_leg(walker, current, 200)
    assert u[0, net.SW] > 15 and u[0, net.ST] < 0
    current[net.PEP] = 0.0
    u = _run_leg(walker, current, 500)
    assert u[0, net.SW] > 15  # and stays in swing after PEP is left
    current[net.AEP] = 40.0  # AEP: stance again
    u = _run_leg(walker, current, 200)
    assert u[0, net.ST] > 15 and u[0, net.SW] < 0


def test_reflex_signs_follow_the_descending_commands(robot, reflex):
    forward = SnsWalker(robot, reflex, WalkerParams(translation=1.0))
    backward = SnsWalker(robot, reflex, WalkerParams(translation=-1.0))
    left = SnsWalker(robot, reflex, WalkerParams(translation=0.0, rotation=1.0))
    assert (forward._direction < 0).all()  # every stance ThC retracts
    assert (backward._direction > 0).all()
    np.testing.assert_array_equal(np.sign(left._direction), [1, 1, 1, -1, -1, -1])


def test_front_legs_flex_the_fti_in_stance_the_others_extend(robot, reflex):
    walker = SnsWalker(robot, reflex)
    u = walker.network  # the designed synapses from St onto the FTi pair
    syn = u.synapses.projection
    pre, post = syn.pre, syn.indices
    for leg in range(6):
        base = leg * net.N_PER_LEG
        driven = post[pre == base + net.ST]
        flexes = base + net.FTI_N in driven
        assert flexes == (leg in (0, 3)), leg


def test_rule_one_holds_a_leg_while_its_posterior_neighbour_swings(robot, reflex):
    walker = SnsWalker(robot, reflex)
    walker.reset(np.random.default_rng(0))
    walker.interface.proprioception[:] = 0.0
    # L1 well past its PEP (retracted) while L2, its posterior neighbour, swings.
    walker.interface.proprioception[0, 1] = 40.0  # L1 ThC flexion-angle population
    current = walker._currents()
    assert current[net.PEP] < 0  # held
    # Without the rule the PEP neuron is driven.
    free = SnsWalker(robot, reflex, WalkerParams(rule1_nA=0.0))
    free.reset(np.random.default_rng(0))
    free.interface.proprioception[:] = 0.0
    free.interface.proprioception[0, 1] = 40.0
    assert free._currents()[net.PEP] > 10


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
    assert summary["falls"] == 0 and summary["speed_bl_s"] > 0.05
    stance = rec.signals[:, :6]
    onsets = [np.flatnonzero(np.diff(stance[:, leg]) > 0.5) for leg in range(6)]
    assert all(len(o) >= 3 for o in onsets)


def test_bad_commands_are_refused():
    with pytest.raises(ValueError, match="rotation"):
        WalkerParams(rotation=1.5)
    with pytest.raises(ValueError, match="translation"):
        WalkerParams(translation=0.0, rotation=0.0)
    with pytest.raises(ValueError, match="thc_drive_mv"):
        WalkerParams(thc_drive_mv=0.0)
