"""Unit tests of the hopper's parts: the Q table, the block terrain, the hip oscillator and
the landings found in a recording, each against a hand-computed or analytic answer."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from locomotor.analysis.hops import landing_samples, landings
from locomotor.bodies.mjcf import SI
from locomotor.control.hip_oscillator import HipOscillator, check_frequencies
from locomotor.learn.qlearning import QLearningParams, QTable
from locomotor.sim.observation import Observation
from locomotor.sim.recorder import Recording
from locomotor.worlds.blocks import BlockTerrain

FREQUENCIES = (2.5, 2.75, 3.0)


# --- Q table --------------------------------------------------------------------------------


def _table(values, params: QLearningParams | None = None,
           frequencies=FREQUENCIES) -> QTable:
    values = np.asarray(values, dtype=float)
    table = QTable(values.shape[0], frequencies, params)
    table.values[:] = values
    return table


HAND_VALUES = [[1.0, 2.0, 0.0],
               [0.5, 3.0, 1.0],
               [4.0, 0.0, -1.0]]
HAND_PARAMS = QLearningParams(alpha=0.5, gamma=0.9, epsilon=0.0, failure_reward=-5.0)


def test_update_failed_trial_matches_hand_computation():
    table = _table(HAND_VALUES, HAND_PARAMS)
    table.update([0, 1, 2], failed_step=2, distance=1.2)
    expected = np.array(HAND_VALUES)
    # Step 0: distance reward, next step's best before the update is max(Q[1]) = 3
    # (not the 3.9 that step 1's entry holds afterwards).
    expected[0, 0] = 0.5 * 1.0 + 0.5 * (1.2 + 0.9 * 3.0)  # 2.45
    # Step 1: distance reward, next step's best max(Q[2]) = 4.
    expected[1, 1] = 0.5 * 3.0 + 0.5 * (1.2 + 0.9 * 4.0)  # 3.9
    # Step 2 failed: failure reward, Q(n, .) = 0 past the last step.
    expected[2, 2] = 0.5 * -1.0 + 0.5 * (-5.0 + 0.9 * 0.0)  # -3.0
    np.testing.assert_allclose(table.values, expected, rtol=0, atol=1e-12)
    assert table.values[0, 0] == pytest.approx(2.45, abs=1e-12)


def test_update_failed_step_in_the_middle_gets_the_failure_reward():
    table = _table(HAND_VALUES, HAND_PARAMS)
    table.update([2, 0], failed_step=1, distance=0.7)
    expected = np.array(HAND_VALUES)
    expected[0, 2] = 0.5 * 0.0 + 0.5 * (0.7 + 0.9 * 3.0)
    expected[1, 0] = 0.5 * 0.5 + 0.5 * (-5.0 + 0.9 * 4.0)
    np.testing.assert_allclose(table.values, expected, rtol=0, atol=1e-12)


def test_update_goal_reached_rewards_every_step_with_the_distance():
    table = _table(HAND_VALUES, HAND_PARAMS)
    table.update([1, 0, 1], failed_step=None, distance=2.0)
    expected = np.array(HAND_VALUES)
    expected[0, 1] = 0.5 * 2.0 + 0.5 * (2.0 + 0.9 * 3.0)
    expected[1, 0] = 0.5 * 0.5 + 0.5 * (2.0 + 0.9 * 4.0)
    expected[2, 1] = 0.5 * 0.0 + 0.5 * (2.0 + 0.0)
    np.testing.assert_allclose(table.values, expected, rtol=0, atol=1e-12)


def test_update_touches_only_the_steps_begun():
    table = _table(HAND_VALUES, HAND_PARAMS)
    table.update([2], failed_step=0, distance=3.0)
    expected = np.array(HAND_VALUES)
    # The failed step too looks ahead to the next step's best, max(Q[1]) = 3.
    expected[0, 2] = 0.5 * 0.0 + 0.5 * (-5.0 + 0.9 * 3.0)  # -1.15
    np.testing.assert_allclose(table.values, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(table.values[1:], np.array(HAND_VALUES)[1:])


def test_choose_greedy_picks_the_argmax_whatever_the_rng():
    table = _table([[0.0, 5.0, 1.0]], QLearningParams(epsilon=0.0))
    for seed in range(20):
        assert table.choose(0, np.random.default_rng(seed)) == 1


def test_choose_breaks_ties_with_the_rng():
    table = _table([[3.0, 1.0, 3.0, 3.0]], QLearningParams(epsilon=0.0),
                   frequencies=(2.5, 2.75, 3.0, 3.25))
    picks = [table.choose(0, np.random.default_rng(seed)) for seed in range(30)]
    assert set(picks) <= {0, 2, 3}  # never the lower entry
    assert len(set(picks)) > 1  # different seeds pick different tied entries
    again = [table.choose(0, np.random.default_rng(seed)) for seed in range(30)]
    assert again == picks  # the same seed picks the same one


def test_choose_epsilon_one_explores_every_index():
    table = _table([[0.0, 9.0, 0.0, 0.0]], QLearningParams(epsilon=1.0),
                   frequencies=(2.5, 2.75, 3.0, 3.25))
    rng = np.random.default_rng(3)
    picks = [table.choose(0, rng) for _ in range(400)]
    assert set(picks) == {0, 1, 2, 3}
    # Uniform over the four: each about a quarter of the draws.
    counts = np.bincount(picks, minlength=4)
    assert np.all(np.abs(counts / 400 - 0.25) < 0.08)
    # Without exploration, the same table is greedy.
    assert all(table.choose(0, rng, explore=False) == 1 for _ in range(50))


def test_choose_epsilon_zero_never_explores():
    table = _table([[0.0, 0.0, 9.0]], QLearningParams(epsilon=0.0))
    rng = np.random.default_rng(4)
    assert all(table.choose(0, rng) == 2 for _ in range(500))


def test_choose_explores_at_rate_epsilon():
    n_freq, epsilon, draws = 4, 0.3, 4000
    table = _table([[0.0, 0.0, 0.0, 9.0]], QLearningParams(epsilon=epsilon),
                   frequencies=(2.5, 2.75, 3.0, 3.25))
    rng = np.random.default_rng(5)
    off_greedy = sum(table.choose(0, rng) != 3 for _ in range(draws)) / draws
    # A random pick lands on the greedy entry one time in n_freq.
    assert off_greedy == pytest.approx(epsilon * (n_freq - 1) / n_freq, abs=0.03)


def test_greedy_is_the_first_argmax_of_each_step():
    table = _table([[0.0, 0.0, 0.0], [1.0, 3.0, 3.0], [-1.0, -2.0, -5.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(table.greedy(), [0, 1, 0, 2])


def test_save_load_round_trip_is_exact(tmp_path):
    table = _table(np.random.default_rng(6).normal(size=(5, 3)))
    path = tmp_path / "q.npz"
    table.save(path)
    other = QTable(5, FREQUENCIES)
    other.load(path)
    np.testing.assert_array_equal(other.values, table.values)
    assert other.values.tobytes() == table.values.tobytes()
    np.testing.assert_array_equal(other.frequencies, table.frequencies)


def test_load_refuses_another_shape_naming_both(tmp_path):
    path = tmp_path / "q.npz"
    _table(np.ones((3, 3))).save(path)
    other = QTable(4, FREQUENCIES)
    with pytest.raises(ValueError, match=r"\(3, 3\).*\(4, 3\)"):
        other.load(path)
    np.testing.assert_array_equal(other.values, np.zeros((4, 3)))  # left as it was


def test_load_refuses_other_frequencies_naming_both(tmp_path):
    path = tmp_path / "q.npz"
    _table(np.ones((3, 3))).save(path)
    other = QTable(3, (2.5, 2.75, 3.25))
    with pytest.raises(ValueError, match=r"\[2\.5, 2\.75, 3\.0\].*\[2\.5, 2\.75, 3\.25\]"):
        other.load(path)
    np.testing.assert_array_equal(other.values, np.zeros((3, 3)))


@pytest.mark.parametrize(("field", "value"), [
    ("alpha", 0.0), ("alpha", 1.5), ("alpha", math.nan), ("gamma", -0.1), ("gamma", 1.1),
    ("epsilon", 1.5), ("epsilon", -0.01), ("failure_reward", math.nan),
    ("failure_reward", math.inf),
])
def test_qlearning_params_refuse_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"^{field} = "):
        QLearningParams(**{field: value})


def test_qlearning_params_accept_the_closed_ends():
    QLearningParams(alpha=1.0, gamma=0.0, epsilon=0.0)
    QLearningParams(alpha=1e-9, gamma=1.0, epsilon=1.0, failure_reward=0.0)


# --- Block terrain --------------------------------------------------------------------------

SMALL = {"n_blocks": 8, "start": 0.5, "height_low": 0.02, "height_high": 0.1,
         "length_low": 0.2, "length_high": 0.3, "size": 20.0}


def test_blocks_same_seed_same_track_other_seed_other_track():
    a, b, c = (BlockTerrain(seed=s, **SMALL) for s in (3, 3, 4))
    assert a.heights.tobytes() == b.heights.tobytes()
    assert a.edges.tobytes() == b.edges.tobytes()
    assert not np.array_equal(a.heights, c.heights)
    assert not np.array_equal(a.edges, c.edges)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_blocks_heights_and_lengths_within_their_ranges(seed):
    terrain = BlockTerrain(seed=seed, **SMALL)
    heights, lengths = terrain.heights, np.diff(terrain.edges)
    assert heights.shape == (8,) and lengths.shape == (8,)
    assert np.all((heights >= 0.02) & (heights <= 0.1))
    assert np.all((lengths >= 0.2) & (lengths <= 0.3))
    assert terrain.edges[0] == 0.5
    assert terrain.end == pytest.approx(0.5 + lengths.sum(), abs=1e-12)


def test_blocks_height_at_is_zero_outside_and_the_block_inside():
    terrain = BlockTerrain(seed=1, **SMALL)
    edges, heights = terrain.edges, terrain.heights
    assert terrain.height_at(0.0) == 0.0
    assert terrain.height_at(0.5 - 1e-9) == 0.0
    assert terrain.height_at(terrain.end) == 0.0  # the last block ends there
    assert terrain.height_at(terrain.end + 1.0) == 0.0
    middles = 0.5 * (edges[:-1] + edges[1:])
    np.testing.assert_array_equal(terrain.height_at(middles), heights)
    np.testing.assert_array_equal(terrain.height_at(edges[:-1]), heights)  # edge starts it
    np.testing.assert_array_equal(terrain.height_at(edges[1:] - 1e-9), heights)


def _compile(fragment) -> mujoco.MjModel:
    root = ET.Element("mujoco")
    ET.SubElement(root, "asset").extend(fragment.assets)
    ET.SubElement(root, "worldbody").extend(fragment.worldbody)
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


def test_blocks_build_one_box_per_block_with_the_right_top():
    terrain = BlockTerrain(seed=2, **SMALL)
    model = _compile(terrain.build(SI))
    boxes = [model.geom(i) for i in range(model.ngeom)
             if model.geom(i).type[0] == mujoco.mjtGeom.mjGEOM_BOX]
    assert [box.name for box in boxes] == [f"block{i}" for i in range(8)]
    edges = terrain.edges
    for index, box in enumerate(boxes):
        # MJCF numbers carry 9 significant digits: ~1e-10 m at 0.1 m, ~1e-8 m at 2 m.
        assert box.pos[2] + box.size[2] == pytest.approx(terrain.heights[index], abs=1e-9)
        assert box.pos[0] - box.size[0] == pytest.approx(edges[index], abs=2e-8)
        assert box.pos[0] + box.size[0] == pytest.approx(edges[index + 1], abs=2e-8)
        assert box.pos[2] - box.size[2] == pytest.approx(0.0, abs=1e-9)  # on the ground


def test_blocks_of_height_zero_are_not_built():
    flat = BlockTerrain(seed=0, **{**SMALL, "height_low": 0.0, "height_high": 0.0})
    model = _compile(flat.build(SI))
    assert not any(model.geom(i).type[0] == mujoco.mjtGeom.mjGEOM_BOX
                   for i in range(model.ngeom))
    assert np.all(flat.height_at(flat.edges) == 0.0)


@pytest.mark.parametrize(("changes", "field"), [
    ({"height_low": 0.1, "height_high": 0.05}, "height_high"),
    ({"length_low": 0.3, "length_high": 0.2}, "length_high"),
    ({"size": 1.0}, "size"),
    ({"height_low": -0.01}, "height_low"),
    ({"n_blocks": 0}, "n_blocks"),
])
def test_blocks_refuse_bad_input_naming_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"BlockTerrain\.{field} = "):
        BlockTerrain(**{**SMALL, **changes})


# --- Hip oscillator -------------------------------------------------------------------------

A, B, DT = 0.4, 0.1, 0.01


def _observation(time: float = 0.0, contact: bool = True) -> Observation:
    observation = Observation(n_joints=1, n_legs=1)
    observation.time, observation.foot_contact[0] = time, contact
    return observation


def test_integrating_commands_are_chord_speeds_of_the_target():
    frequency = 2.7
    oscillator = HipOscillator(A, B, [frequency], drive="integrating")
    observation, target = _observation(), 0.0  # the servo's target starts at rest
    for k in range(1, 201):
        observation.time = (k - 1) * DT
        target += float(oscillator.step(observation, DT)[0]) * DT
        knot = A * math.sin(2 * math.pi * frequency * k * DT) + B
        assert target == pytest.approx(knot, abs=1e-12), k
    assert oscillator.signals()[0] == pytest.approx(target, abs=1e-12)


def test_position_command_is_the_target_at_the_step_start():
    frequency = 3.1
    oscillator = HipOscillator(A, B, [frequency], drive="position")
    observation = _observation()
    for k in range(100):
        observation.time = k * DT
        command = float(oscillator.step(observation, DT)[0])
        assert command == pytest.approx(A * math.sin(2 * math.pi * frequency * k * DT) + B,
                                        abs=1e-12)


@pytest.mark.parametrize("drive", ["integrating", "position"])
def test_set_frequency_keeps_the_phase_continuous(drive):
    f_old, f_new, n_old = 2.5, 4.0, 37
    oscillator = HipOscillator(A, B, [f_old], drive=drive)
    observation, phases, targets = _observation(), [], []
    for k in range(80):
        if k == n_old:
            oscillator.set_frequency(f_new)
        observation.time = k * DT
        oscillator.step(observation, DT)
        phases.append(oscillator.phase)
        targets.append(oscillator.target)
    steps = np.diff(np.concatenate([[0.0], phases]))
    np.testing.assert_allclose(steps[:n_old], 2 * math.pi * f_old * DT, atol=1e-12)
    np.testing.assert_allclose(steps[n_old:], 2 * math.pi * f_new * DT, atol=1e-12)
    # No jump in the target: at most one chord at the new speed, A * 2 pi f_new dt.
    jumps = np.abs(np.diff(targets))
    assert jumps[n_old - 1:].max() <= A * 2 * math.pi * f_new * DT + 1e-12
    # After the change, the target follows the sine from the phase reached, not from 0.
    phase_at_change = 2 * math.pi * f_old * n_old * DT
    ahead = 1 if drive == "integrating" else 0  # a position servo holds the step's start
    for k in range(n_old, 80):
        phase = phase_at_change + 2 * math.pi * f_new * (k - n_old + ahead) * DT
        assert targets[k] == pytest.approx(A * math.sin(phase) + B, abs=1e-9)


def _run_contacts(oscillator: HipOscillator, pattern: list[tuple[float, bool]]) -> list[int]:
    """Step through (time, contact) samples; the leg step after each."""
    counts = []
    for time, contact in pattern:
        oscillator.step(_observation(time, contact), DT)
        counts.append(oscillator.leg_step)
    return counts


def _hops(*flights: tuple[float, float], until: float, dt: float = 0.0625 / 4):
    """Samples every ``dt`` up to ``until``: in the air during each (lift-off, touchdown)."""
    times = np.arange(0.0, until, dt)
    return [(float(t), not any(a <= t < b for a, b in flights)) for t in times]


def test_leg_step_counts_touchdowns_after_a_flight():
    # Binary-exact times: min_flight_s is a whole number of samples.
    oscillator = HipOscillator(A, B, [2.5], min_flight_s=0.0625)
    pattern = _hops((0.25, 0.375), (0.5, 0.5625), until=1.0)
    counts = _run_contacts(oscillator, pattern)
    assert counts[0] == 0  # standing at t = 0 is no touchdown
    assert oscillator.leg_step == 2
    assert oscillator.touchdown_times == [0.375, 0.5625]  # a flight of exactly min_flight_s


def test_leg_step_ignores_chatter():
    oscillator = HipOscillator(A, B, [2.5], min_flight_s=0.0625)
    # A 125 ms hop, then a bounce of 31 ms (chatter), then a 94 ms hop.
    pattern = _hops((0.25, 0.375), (0.4375, 0.46875), (0.625, 0.71875), until=1.0)
    _run_contacts(oscillator, pattern)
    assert oscillator.touchdown_times == [0.375, 0.71875]
    assert oscillator.leg_step == 2


def test_leg_step_flight_just_short_of_min_flight_does_not_count():
    oscillator = HipOscillator(A, B, [2.5], min_flight_s=0.0625 + 1e-6)
    _run_contacts(oscillator, _hops((0.25, 0.3125), until=0.5))
    assert oscillator.leg_step == 0


def test_frequencies_are_picked_up_at_each_touchdown_and_the_last_held():
    oscillator = HipOscillator(A, B, [2.5, 3.0, 3.5], min_flight_s=0.0625)
    pattern = _hops((0.25, 0.375), (0.5, 0.625), (0.75, 0.875), until=1.0)
    frequencies, phases = [], []
    for time, contact in pattern:
        oscillator.step(_observation(time, contact), DT)
        frequencies.append(oscillator.signals()[1])
        phases.append(oscillator.phase)
    times = np.array([t for t, _ in pattern])
    frequencies = np.array(frequencies)
    np.testing.assert_array_equal(frequencies[times < 0.375], 2.5)
    np.testing.assert_array_equal(frequencies[(times >= 0.375) & (times < 0.625)], 3.0)
    np.testing.assert_array_equal(frequencies[times >= 0.625], 3.5)  # held after step 2
    assert oscillator.leg_step == 3
    assert oscillator.signals()[2] == 3
    # The touchdown step itself already advances at the new frequency.
    k = int(np.flatnonzero(times == 0.375)[0])
    assert phases[k] - phases[k - 1] == pytest.approx(2 * math.pi * 3.0 * DT, abs=1e-12)


def test_touchdown_overrides_set_frequency():
    oscillator = HipOscillator(A, B, [2.5, 3.0], min_flight_s=0.0625)
    oscillator.set_frequency(4.0)
    _run_contacts(oscillator, _hops((0.25, 0.375), until=0.5))
    assert oscillator.frequency == 3.0


def test_reset_returns_to_step_zero():
    oscillator = HipOscillator(A, B, [2.5, 3.0], min_flight_s=0.0625)
    _run_contacts(oscillator, _hops((0.25, 0.375), until=0.5))
    oscillator.reset(np.random.default_rng(1))
    assert (oscillator.phase, oscillator.leg_step, oscillator.frequency,
            oscillator.target, oscillator.touchdown_times) == (0.0, 0, 2.5, 0.0, [])
    # Standing again after reset: contact at once is no touchdown.
    _run_contacts(oscillator, [(0.0, True), (0.01, True)])
    assert oscillator.leg_step == 0


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"amplitude": 0.0}, "amplitude"),
    ({"amplitude": -0.3}, "amplitude"),
    ({"amplitude": math.nan}, "amplitude"),
    ({"offset": math.nan}, "offset"),
    ({"offset": math.inf}, "offset"),
    ({"drive": "torque"}, "drive"),
    ({"frequencies": []}, "frequencies"),
    ({"frequencies": [2.5, math.nan]}, "frequencies"),
    ({"frequencies": [-1.0]}, "frequencies"),
    ({"frequencies": [0.0]}, "frequencies"),
])
def test_hip_oscillator_refuses_bad_input_naming_it(kwargs, name):
    arguments = {"amplitude": A, "offset": B, "frequencies": [2.5], **kwargs}
    with pytest.raises(ValueError, match=rf"^{name} = "):
        HipOscillator(**arguments)


@pytest.mark.parametrize("frequency", [math.nan, -2.0, 0.0, math.inf])
def test_set_frequency_refuses_bad_frequencies(frequency):
    oscillator = HipOscillator(A, B, [2.5])
    with pytest.raises(ValueError, match=r"^frequency = "):
        oscillator.set_frequency(frequency)
    assert oscillator.frequency == 2.5


def test_check_frequencies_returns_a_tuple_of_floats():
    values = check_frequencies("f", [2, 2.5, np.float64(3.0)])
    assert values == (2.0, 2.5, 3.0)
    assert all(type(value) is float for value in values)
    assert check_frequencies("f", np.array([1.5, 2.5])) == (1.5, 2.5)
    for bad in ([True], ["3"], None, 3.0):
        with pytest.raises(ValueError, match=r"^f = "):
            check_frequencies("f", bad)


# --- Landings -------------------------------------------------------------------------------

SAMPLE_DT, SPEED, X0 = 0.01, 0.8, 0.1


def _recording(clearance: np.ndarray, times: np.ndarray) -> Recording:
    n = len(times)
    body_pos = np.zeros((n, 3))
    body_pos[:, 0] = X0 + SPEED * times
    return Recording(
        time=times, joint_pos=np.zeros((n, 1)), joint_vel=np.zeros((n, 1)),
        joint_cmd=np.zeros((n, 1)), foot_force=np.zeros((n, 1)),
        foot_contact=(clearance <= 0.0)[:, None], foot_clearance=clearance[:, None],
        body_pos=body_pos, body_quat=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        signals=np.zeros((n, 0)), joint_names=("hip",), leg_names=("foot",),
        signal_names=(),
    )


def _hopping(peaks: list[tuple[float, float, float]], until: float):
    """A foot on the ground but for hops (lift-off, peak time, touchdown), rising and
    falling linearly to 60 mm; the samples and the analytic 5 mm crossing of each fall."""
    knots_t, knots_h, crossings = [0.0], [0.0], []
    for lift, peak, down in peaks:
        knots_t += [lift, peak, down]
        knots_h += [0.0, 0.06, 0.0]
        crossings.append(peak + (0.06 - 0.005) / 0.06 * (down - peak))
    times = np.arange(0.0, until, SAMPLE_DT)
    return times, np.interp(times, knots_t, knots_h), np.array(crossings)


def test_landings_interpolate_the_analytic_crossing():
    # Hops of different lengths and fall speeds, crossings between samples.
    hops = [(0.203, 0.3117, 0.4231), (0.6042, 0.7, 0.8377), (1.05, 1.1333, 1.2519)]
    times, clearance, crossings = _hopping(hops, until=1.5)
    found = landings(_recording(clearance, times))
    assert len(found) == 3
    np.testing.assert_allclose(found.time, crossings, rtol=0, atol=1e-9)
    np.testing.assert_allclose(found.x, X0 + SPEED * crossings, rtol=0, atol=1e-9)
    np.testing.assert_allclose(found.strides, SPEED * np.diff(crossings), rtol=0, atol=1e-9)
    # The sample is the first at or below the section, just after the crossing.
    assert np.all(times[found.sample] >= crossings)
    assert np.all(times[found.sample - 1] < crossings)
    assert np.all(clearance[found.sample] <= 0.005)


def test_landings_at_the_first_contact_would_differ():
    # The interpolated time lies strictly before the first sample on the ground: the
    # crossing, not the sampled contact.
    times, clearance, crossings = _hopping([(0.203, 0.3117, 0.4231)], until=0.6)
    found = landings(_recording(clearance, times))
    first_contact = times[np.flatnonzero((clearance <= 0.0) & (times > 0.3))[0]]
    assert found.time[0] < first_contact
    assert found.time[0] == pytest.approx(crossings[0], abs=1e-9)


def test_landing_samples_rearm_only_above_rearm_height():
    mm = 1e-3
    # Dips below 5 mm twice with only 8 mm between: one landing; then up to exactly 10 mm
    # (not above): still none; then above 10 mm: the next dip lands.
    clearance = np.array([0, 50, 3, 8, 2, 10, 1, 11, 4, 0]) * mm
    np.testing.assert_array_equal(landing_samples(clearance), [2, 8])


def test_landing_samples_standing_start_is_no_landing():
    clearance = np.array([0.0, 0.0, 0.002, 0.0, 0.02, 0.006, 0.005, 0.0])
    np.testing.assert_array_equal(landing_samples(clearance), [6])  # at the section counts


def test_landings_rearm_gives_one_landing_for_a_double_dip():
    times = np.arange(12) * SAMPLE_DT
    clearance = np.array([0, 0.03, 0.02, 0.008, 0.003, 0.009, 0.004, 0.0, 0.02, 0.012,
                          0.002, 0.0])
    found = landings(_recording(clearance, times))
    np.testing.assert_array_equal(found.sample, [4, 10])
    # First crossing between samples 3 (8 mm) and 4 (3 mm): 3/5 of the way.
    assert found.time[0] == pytest.approx(0.03 + 0.6 * SAMPLE_DT, abs=1e-12)
    assert found.strides[0] == pytest.approx(SPEED * (found.time[1] - found.time[0]),
                                             abs=1e-12)


@pytest.mark.parametrize(("section", "rearm"), [(0.01, 0.01), (0.02, 0.01), (0.0, 0.01)])
def test_landing_section_must_lie_below_the_rearm_height(section, rearm):
    with pytest.raises(ValueError, match="section_m"):
        landing_samples(np.zeros(5), section_m=section, rearm_m=rearm)
    times = np.arange(5) * SAMPLE_DT
    with pytest.raises(ValueError, match="section_m"):
        landings(_recording(np.zeros(5), times), section_m=section, rearm_m=rearm)
