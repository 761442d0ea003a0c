"""Gait metrics on synthetic recordings whose answers are known by construction."""

import numpy as np
import pytest

from locomotor.analysis.gait import (
    attitude_summary,
    body_up_z,
    circular_mean_phase,
    count_falls,
    duty_factor,
    forward_speed,
    gait_summary,
    heading_drift_deg,
    heading_series,
    initial_heading,
    leg_phase_errors,
    leg_phase_series,
    leg_phases,
    max_legs_in_swing,
    phase_distance,
    rms_deg,
    roll_pitch_yaw,
    speed_body_lengths,
    step_cycles,
    step_events,
    swing_intervals,
    tcs_episode_records,
    tcs_episodes,
    tcs_summary,
    tripod_coordination_strength,
)

DT = 0.001
PERIOD = 100  # samples per step cycle
TRIPOD_PHASES = (0.0, 0.5, 0.0, 0.5, 0.0, 0.5)  # L1 L2 L3 R1 R2 R3


def periodic_contacts(n_samples, period, duty, touchdown_phases):
    """Stance from each leg's touch-down (at its phase, in cycles) for duty * period samples."""
    t = np.arange(n_samples)[:, None]
    offsets = np.round(np.asarray(touchdown_phases, dtype=float) * period).astype(int)
    stance = np.round(np.broadcast_to(np.asarray(duty, dtype=float), offsets.shape) * period)
    return ((t - offsets) % period) < stance


def contacts_from_swings(n_samples, swings_per_leg):
    """All stance except the given [lift-off, touch-down) swing intervals of each leg."""
    contacts = np.ones((n_samples, len(swings_per_leg)), dtype=bool)
    for leg, swings in enumerate(swings_per_leg):
        for liftoff, touchdown in swings:
            contacts[max(liftoff, 0) : min(touchdown, n_samples), leg] = False
    return contacts


def tripod(n_cycles=10):
    return periodic_contacts(n_cycles * PERIOD, PERIOD, 0.5, TRIPOD_PHASES)


def quat_from_rpy(roll, pitch, yaw):
    """ZYX composition q = qz(yaw) * qy(pitch) * qx(roll), (w, x, y, z)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def yaw_quats(yaw):
    yaw = np.asarray(yaw, dtype=float)
    return np.column_stack(
        (np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2))
    )


# --------------------------------------------------------------------------- segmentation


def test_step_events_and_cycles_follow_transitions():
    contact = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1, 0], dtype=bool)
    liftoffs, touchdowns = step_events(contact)
    np.testing.assert_array_equal(liftoffs, [2, 7, 9])
    np.testing.assert_array_equal(touchdowns, [4, 8])
    np.testing.assert_array_equal(step_cycles(contact), [[4, 8]])
    # The swing starting at 9 never ends inside the recording.
    np.testing.assert_array_equal(swing_intervals(contact), [[2, 4], [7, 8]])


def test_swing_cut_off_at_start_is_not_a_complete_swing():
    contact = np.array([0, 0, 1, 1, 0, 0, 1], dtype=bool)
    np.testing.assert_array_equal(swing_intervals(contact), [[4, 6]])
    np.testing.assert_array_equal(step_cycles(contact), [[2, 6]])


# --------------------------------------------------------------------------- perfect tripod


def test_perfect_tripod_has_tcs_one_duty_half_and_antiphase_tripods():
    contacts = tripod()
    assert tripod_coordination_strength(contacts, DT) == pytest.approx(1.0)
    np.testing.assert_allclose(duty_factor(contacts), 0.5)
    phases = leg_phases(contacts, DT, reference=0)
    np.testing.assert_allclose(phase_distance(phases, TRIPOD_PHASES), 0.0, atol=1e-9)
    assert max_legs_in_swing(contacts) == 3


def test_phases_relative_to_another_reference_leg():
    phases = leg_phases(tripod(), DT, reference=3)  # R1 is in the other tripod
    expected = np.mod(np.asarray(TRIPOD_PHASES) - 0.5, 1.0)
    np.testing.assert_allclose(phase_distance(phases, expected), 0.0, atol=1e-9)


# --------------------------------------------------------------------------- phase errors


def test_leg_phase_errors_of_perfect_tripod_are_zero_with_full_concentration():
    errors = leg_phase_errors(tripod(), DT, TRIPOD_PHASES)
    assert errors.n_cycles == 8
    np.testing.assert_allclose(errors.worst, 0.0, atol=1e-12)
    np.testing.assert_allclose(errors.resultant, 1.0)
    assert errors.without_touchdowns == []


def test_leg_phase_errors_catch_a_leg_alternating_between_two_phases():
    # L2 lands at 0.3 and 0.7 of L1's cycle in turn: its circular mean is the expected
    # 0.5, so a mean-phase error would be 0; per cycle it is 0.2 off every time.
    n_cycles = 12
    contacts = periodic_contacts(n_cycles * PERIOD, PERIOD, 0.5, TRIPOD_PHASES)
    contacts[:, 1] = True
    for cycle in range(n_cycles):
        touchdown = cycle * PERIOD + (30 if cycle % 2 == 0 else 70)
        contacts[touchdown - 40 : touchdown, 1] = False
    assert phase_distance(leg_phases(contacts, DT)[1], 0.5) == pytest.approx(0.0, abs=1e-9)
    errors = leg_phase_errors(contacts, DT, TRIPOD_PHASES)
    finite = errors.per_cycle[np.isfinite(errors.per_cycle[:, 1]), 1]
    np.testing.assert_allclose(finite, 0.2)
    assert errors.worst[1] == pytest.approx(0.2)
    assert errors.resultant[1] == pytest.approx(abs(np.cos(0.6 * np.pi)), abs=1e-9)  # 0.31
    np.testing.assert_allclose(np.delete(errors.worst, 1), 0.0, atol=1e-12)


def test_leg_phase_errors_fail_a_leg_that_never_touches_down():
    contacts = tripod()
    contacts[:, 5] = False  # R3 never lands
    errors = leg_phase_errors(contacts, DT, TRIPOD_PHASES)
    assert errors.without_touchdowns == [5]
    assert errors.worst[5] == 0.5
    assert errors.resultant[5] == 0.0
    summary = gait_summary(
        contacts, np.column_stack((np.arange(1000) * 1e-4, np.zeros((1000, 2)))),
        yaw_quats(np.zeros(1000)), DT, 0.05, expected_phases=TRIPOD_PHASES,
    )
    assert summary["max_leg_phase_error"] == 0.5
    assert summary["legs_without_touchdowns"] == [5]


def test_leg_phase_errors_score_a_skipped_step_as_the_worst_error():
    contacts = tripod()
    contacts[700:750, 1] = True  # L2 stays down through the swing ending at 0.75 s
    errors = leg_phase_errors(contacts, DT, TRIPOD_PHASES)
    assert errors.worst[1] == 0.5
    assert np.count_nonzero(errors.per_cycle[:, 1] == 0.5) == 1
    assert errors.resultant[1] == pytest.approx(1.0)  # the steps it takes are on time


def test_leg_phase_errors_follow_a_partner_jittering_across_phase_zero():
    # R2 lands 3 samples early and late in turn around L1's touch-down: it drops out of
    # some of L1's cycles, but the error is measured around the expected time, 0.03.
    contacts = tripod(12)
    contacts[:, 4] = True
    for cycle in range(12):
        touchdown = cycle * PERIOD + (-3 if cycle % 2 else 3)
        contacts[max(touchdown - 50, 0) : max(touchdown, 0), 4] = False
    errors = leg_phase_errors(contacts, DT, TRIPOD_PHASES)
    assert errors.worst[4] == pytest.approx(0.03)
    assert errors.resultant[4] == pytest.approx(np.cos(2 * np.pi * 0.03), abs=0.01)


def test_leg_phase_errors_without_a_reference_cycle_confirm_nothing():
    contacts = tripod()
    contacts[:, 0] = True  # the reference L1 never steps
    errors = leg_phase_errors(contacts, DT, TRIPOD_PHASES)
    assert errors.n_cycles == 0
    np.testing.assert_array_equal(errors.worst, 0.5)
    with pytest.raises(ValueError, match="expected_phases"):
        leg_phase_errors(contacts, DT, TRIPOD_PHASES[:5])


# --------------------------------------------------------------------------- TCS


def test_tcs_with_late_liftoff_of_one_leg_per_tripod():
    # R2 (tripod A) and L2 (tripod B) lift off 10 samples late but land on time: every
    # episode has t1 = 50 samples (first lift-off to last touch-down), t2 = 40 together.
    contacts = tripod()
    for leg in (4, 1):
        offset = round(TRIPOD_PHASES[leg] * PERIOD)
        in_first_ten_of_swing = ((np.arange(contacts.shape[0]) - offset) % PERIOD >= 50) & (
            (np.arange(contacts.shape[0]) - offset) % PERIOD < 60
        )
        contacts[in_first_ten_of_swing, leg] = True
    times, values = tcs_episodes(contacts, DT)
    np.testing.assert_allclose(values, 40 / 50)
    assert np.all(np.diff(times) >= 0)
    assert tripod_coordination_strength(contacts, DT) == pytest.approx(0.8)


def test_tcs_with_phase_shifted_leg():
    # L3 swings 10 samples late (lift-off and touch-down): t1 = 60, t2 = 40 for tripod A;
    # tripod B stays perfect, so the mean over both tripods' episodes is known.
    phases = list(TRIPOD_PHASES)
    phases[2] = 0.1
    contacts = periodic_contacts(10 * PERIOD, PERIOD, 0.5, phases)
    _, values = tcs_episodes(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(values, 40 / 60)
    _, values_b = tcs_episodes(contacts, DT, groups=((3, 1, 5),))
    expected = np.mean(np.concatenate((values, values_b)))
    assert tripod_coordination_strength(contacts, DT) == pytest.approx(expected)
    assert expected == pytest.approx(
        (len(values) * 2 / 3 + len(values_b)) / (len(values) + len(values_b))
    )


def test_tcs_anchor_leg_late_still_groups_the_right_swings():
    phases = list(TRIPOD_PHASES)
    phases[0] = 0.1  # the anchor L1 itself is late
    contacts = periodic_contacts(10 * PERIOD, PERIOD, 0.5, phases)
    _, values = tcs_episodes(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(values, 40 / 60)


def test_tcs_picks_the_swing_overlapping_the_reference_when_a_leg_steps_twice():
    contacts = tripod()
    contacts[510:515, 4] = False  # R2 adds a short stumble during L1's stance of cycle 5
    contacts[750:800, 4] = True  # and misses the swing of cycle 7, so L1 stays the reference
    times, values, skipped = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    # Cycle 5 scores 1 (the stumble is passed over for the swing with the tripod);
    # cycle 7 (L1's cycles start at 0.1 s) scores 0 because R2 did not swing.
    np.testing.assert_allclose(values, [1, 1, 1, 1, 1, 1, 0, 1])
    np.testing.assert_array_equal(skipped, values == 0)
    assert times[6] == pytest.approx(0.7)


def test_tcs_extra_stumble_step_is_an_uncoordinated_episode():
    # R2's stumble is a step the rest of its tripod does not take: R2 now has the most
    # cycles, so it is the reference, and its short cycle without L1 and L3 scores 0.
    contacts = tripod()
    contacts[510:515, 4] = False
    _, values, skipped = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(np.sort(values), [0] + [1] * 8)
    assert np.count_nonzero(skipped) == 1


def test_tcs_scores_a_leg_stuck_in_stance_as_failed_coordination():
    contacts = tripod()
    contacts[:, 4] = True  # R2 (tripod A, not its first leg) never lifts off
    summary = tcs_summary(contacts, DT)
    _, values_a, skipped_a = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(values_a, 0.0)
    assert skipped_a.all() and values_a.size == 8
    # Tripod B (9 perfect episodes) is unchanged, so the mean is 9 / 17.
    assert summary == {"tcs": pytest.approx(9 / 17), "tcs_episodes": 17, "tcs_skipped": 8}


def test_tcs_scores_middle_legs_skipping_every_other_step_lower():
    contacts = tripod()
    for leg in (1, 4):  # L2 and R2 stance through every second swing of their tripod
        offset = round(TRIPOD_PHASES[leg] * PERIOD)
        cycle = (np.arange(contacts.shape[0]) - offset) // PERIOD
        contacts[cycle % 2 == 1, leg] = True
    summary = tcs_summary(contacts, DT)
    assert summary["tcs"] == pytest.approx(0.5, abs=0.07)
    assert summary["tcs_skipped"] >= 8


def test_tcs_with_stuck_first_leg_takes_episodes_from_the_legs_that_step():
    contacts = tripod()
    contacts[:, 0] = True  # L1, the first (front) leg of tripod A, never swings
    times, values, skipped = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    assert values.size == 8  # the cycles of R2, the next most-stepping member
    np.testing.assert_allclose(values, 0.0)
    assert skipped.all()
    assert tripod_coordination_strength(contacts, DT) == pytest.approx(9 / 17)


def test_tcs_scores_a_silent_group_by_the_pacemaker_cycles():
    contacts = tripod()
    contacts[:, [0, 4, 2]] = True  # tripod A stands still, tripod B keeps stepping
    _, values, skipped = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(values, 0.0)
    assert values.size == 9 and skipped.all()  # one per cycle of the pacemaker R1
    assert tcs_summary(contacts, DT) == {"tcs": 0.5, "tcs_episodes": 18, "tcs_skipped": 9}


def test_tcs_leaves_out_an_episode_cut_by_the_recording_end():
    # L3 lags by 0.1 cycle; the recording ends while L3 is still in the swing that lifted
    # off in L1's last cycle, so that episode is incomplete, not a failure.
    phases = list(TRIPOD_PHASES)
    phases[2] = 0.1
    contacts = periodic_contacts(10 * PERIOD - 5, PERIOD, 0.5, phases)
    _, values, skipped = tcs_episode_records(contacts, DT, groups=((0, 4, 2),))
    np.testing.assert_allclose(values, 40 / 60)
    assert not skipped.any()


def test_tcs_is_zero_for_wave_gait_without_common_swing():
    wave = periodic_contacts(10 * PERIOD, PERIOD, 5 / 6, np.arange(6) / 6)
    assert tripod_coordination_strength(wave, DT) == pytest.approx(0.0)


def test_tcs_for_quadruped_trot_pairs():
    trot = periodic_contacts(8 * PERIOD, PERIOD, 0.5, (0.0, 0.5, 0.5, 0.0))
    assert tripod_coordination_strength(trot, DT, groups=((0, 3), (1, 2))) == pytest.approx(1.0)
    assert tripod_coordination_strength(trot, DT, groups=((0, 1), (2, 3))) == pytest.approx(0.0)


def test_tcs_is_nan_without_complete_episode():
    short = tripod()[: PERIOD // 2 + 10]
    assert np.isnan(tripod_coordination_strength(short, DT))
    assert np.isnan(tripod_coordination_strength(np.ones((500, 6), dtype=bool), DT))


# --------------------------------------------------------------------------- duty factor


def test_known_duty_factors_recovered_despite_partial_cycles():
    duties = (0.6, 0.75, 0.5, 0.6, 0.75, 0.5)
    contacts = periodic_contacts(1030, PERIOD, duties, (0.0, 0.3, 0.7, 0.1, 0.9, 0.45))
    np.testing.assert_allclose(duty_factor(contacts), duties)
    # The plain stance fraction is biased by the partial cycles, so this test can tell.
    assert not np.allclose(contacts.mean(axis=0), duties, atol=1e-3)


def test_duty_factor_falls_back_to_stance_fraction_without_complete_cycle():
    contacts = np.ones((100, 3), dtype=bool)
    contacts[:, 1] = False
    contacts[60:, 2] = False  # one lift-off, no complete cycle
    np.testing.assert_allclose(duty_factor(contacts), [1.0, 0.0, 0.6])


# --------------------------------------------------------------------------- phases


def test_wave_gait_phases_recovered_within_a_hundredth():
    offsets = np.array([0.0, 1 / 6, 2 / 6, 0.5, 4 / 6, 5 / 6])  # rounded to whole samples
    contacts = periodic_contacts(12 * PERIOD, PERIOD, 5 / 6, offsets)
    phases = leg_phases(contacts, DT)
    assert np.all(phase_distance(phases, offsets) < 0.01)
    assert np.all((phases >= 0) & (phases < 1))


def test_phase_jitter_around_zero_wraps_correctly():
    # Leg 1 lands alternately 3 samples before and after the reference: phases 0.97, 0.03.
    n = 12 * PERIOD
    reference = [(k * PERIOD + 50, (k + 1) * PERIOD) for k in range(12)]
    jitter = [(k * PERIOD + 50, (k + 1) * PERIOD + (3 if k % 2 else -3)) for k in range(12)]
    contacts = contacts_from_swings(n, [reference, jitter])
    phase = leg_phases(contacts, DT)[1]
    assert phase_distance(phase, 0.0) < 0.005  # a linear mean would give ~0.5


def test_circular_mean_and_distance_wrap():
    assert phase_distance(0.95, 0.05) == pytest.approx(0.1)
    assert phase_distance(0.2, 0.7) == pytest.approx(0.5)
    assert phase_distance(1.25, 0.25) == pytest.approx(0.0)
    assert phase_distance(circular_mean_phase([0.9, 0.1]), 0.0) < 1e-9
    assert 0.0 <= circular_mean_phase([1e-17, -1e-17, 0.0]) < 1.0
    assert np.isnan(circular_mean_phase([]))


def test_phase_series_shows_linear_drift_of_slower_leg():
    n_cycles = 30
    t = np.arange(n_cycles * PERIOD)
    reference = (t % PERIOD) < 50
    slower = ((t - 10) % 102) < 51  # period 102 samples, first touch-down at 10
    times, series = leg_phase_series(np.column_stack((reference, slower)), DT)
    # The touch-down at sample 0 is not observable, so cycles start at 100, 200, ...
    np.testing.assert_allclose(times, np.arange(1, n_cycles - 1) * PERIOD * DT)
    np.testing.assert_allclose(series[:, 0], 0.0)
    finite = np.isfinite(series[:, 1])
    assert finite.sum() >= 25
    slope = np.polyfit(np.flatnonzero(finite), series[finite, 1], 1)[0]
    assert slope == pytest.approx(0.02, abs=1e-9)  # 2 samples later per 100-sample cycle


def test_phase_series_marks_cycles_without_touchdown_as_nan():
    contacts = tripod(6)
    contacts[250:, 1] = True  # L2 stops stepping
    _, series = leg_phase_series(contacts, DT)
    assert np.all(np.isfinite(series[:1, 1]))
    assert np.all(np.isnan(series[3:, 1]))


# --------------------------------------------------------------------------- legs in swing


def test_max_legs_in_swing_counts_simultaneous_swing():
    contacts = np.ones((20, 6), dtype=bool)
    contacts[5:8, [0, 2, 4, 5]] = False
    contacts[10:15, [1, 3]] = False
    assert max_legs_in_swing(contacts) == 4
    assert max_legs_in_swing(np.ones((5, 6), dtype=bool)) == 0
    wave = periodic_contacts(6 * 120, 120, 5 / 6, np.arange(6) / 6)
    assert max_legs_in_swing(wave) == 1
    assert max_legs_in_swing(periodic_contacts(600, 120, 0.4, np.zeros(6))) == 6


# --------------------------------------------------------------------------- body motion


def test_forward_speed_along_rotated_heading():
    angle = np.radians(30)
    direction = np.array([np.cos(angle), np.sin(angle)])
    dt = 0.01
    t = np.arange(501) * dt
    lateral = 0.003 * np.sin(2 * np.pi * t / t[-1])  # sway that returns to zero
    xy = np.outer(0.2 * t, direction) + np.outer(lateral, [-direction[1], direction[0]])
    com = np.column_stack((xy + [1.0, -2.0], np.full_like(t, 0.05)))
    assert forward_speed(com, dt, direction) == pytest.approx(0.2)
    assert forward_speed(com, t, direction) == pytest.approx(0.2)
    assert forward_speed(com, dt) == pytest.approx(0.2)
    assert forward_speed(com, dt, [1.0, 0.0, 0.0]) == pytest.approx(0.2 * np.cos(angle))
    assert forward_speed(com, dt, -direction) == pytest.approx(-0.2)
    heading = initial_heading(yaw_quats(np.full(3, angle)))
    np.testing.assert_allclose(heading, direction)
    assert speed_body_lengths(0.2, 0.05) == pytest.approx(4.0)


def test_heading_drift_of_yaw_ramp_unwraps_past_full_turn():
    yaw = np.linspace(0.0, np.radians(400), 1000)
    quat = yaw_quats(yaw)
    assert heading_drift_deg(quat) == pytest.approx(400.0)
    np.testing.assert_allclose(heading_series(quat), yaw, atol=1e-12)
    assert heading_drift_deg(yaw_quats(-yaw)) == pytest.approx(-400.0)


def test_roll_pitch_yaw_of_known_rotations():
    roll_only = np.array([[np.cos(np.radians(10)), np.sin(np.radians(10)), 0, 0]])
    np.testing.assert_allclose(roll_pitch_yaw(roll_only), np.radians([[20, 0, 0]]), atol=1e-12)
    pitch_only = np.array([[np.cos(np.radians(7.5)), 0, np.sin(np.radians(7.5)), 0]])
    np.testing.assert_allclose(roll_pitch_yaw(pitch_only), np.radians([[0, 15, 0]]), atol=1e-12)
    combined = quat_from_rpy(*np.radians([10, -25, 70]))[None] * 3.0  # not unit: normalised
    np.testing.assert_allclose(roll_pitch_yaw(combined), np.radians([[10, -25, 70]]), atol=1e-12)


def test_body_up_z_of_tilts():
    quats = np.array(
        [
            [1, 0, 0, 0],
            quat_from_rpy(np.pi / 2, 0, 0),
            quat_from_rpy(0, np.radians(60), 1.0),
            quat_from_rpy(np.pi, 0, 0),
        ]
    )
    np.testing.assert_allclose(body_up_z(quats), [1.0, 0.0, 0.5, -1.0], atol=1e-12)


def test_rms_deg_about_zero_and_about_mean():
    constant = np.full(100, 0.1)
    assert rms_deg(constant) == pytest.approx(np.degrees(0.1))
    assert rms_deg(constant, about_mean=True) == pytest.approx(0.0)
    sine = 0.2 * np.sin(np.linspace(0, 2 * np.pi, 1000, endpoint=False))
    assert rms_deg(sine) == pytest.approx(np.degrees(0.2) / np.sqrt(2))
    np.testing.assert_allclose(
        rms_deg(np.column_stack((constant, -constant))), np.degrees([0.1, 0.1])
    )


# --------------------------------------------------------------------------- falls


def test_count_falls_counts_rising_edges():
    n = 100
    height = np.full(n, 0.05)
    up = np.ones(n)
    height[10:15] = 0.01  # fall 1: too low
    up[30:33] = 0.3  # fall 2: tilted ~73 deg ...
    height[32:40] = 0.01  # ... and then too low, overlapping: still the same fall
    up[50] = 0.5  # exactly 60 deg: not more than the threshold
    up[60:63] = 0.3  # fall 3: tilted only
    up[70:] = -1.0  # fall 4: flips and stays fallen
    assert count_falls(height, up, min_height=0.02) == 4
    assert count_falls(height, up, min_height=0.02, max_tilt_deg=80) == 3  # 10, 30, 70
    assert count_falls(height, up, min_height=-np.inf) == 3  # 30, 60, 70


def test_count_falls_counts_a_start_fallen_once():
    height = np.array([0.0, 0.0, 0.05, 0.05])
    assert count_falls(height, np.ones(4), min_height=0.02) == 1


# --------------------------------------------------------------------------- summary


def test_gait_summary_of_straight_tripod_walk_discards_warmup():
    n = 20 * PERIOD
    contacts = tripod(20)
    t = np.arange(n) * DT
    warmup = 0.5
    moving = np.clip(t - warmup, 0, None)
    heading = np.radians(-40)
    com = np.column_stack(
        (0.1 * moving * np.cos(heading), 0.1 * moving * np.sin(heading), np.full(n, 0.05))
    )
    com[100:120, 2] = 0.0  # a fall inside the warm-up
    quat = yaw_quats(np.full(n, heading))
    summary = gait_summary(
        contacts, com, quat, DT, body_length=0.05, warmup_s=warmup, min_height=0.02
    )
    assert summary["tcs"] == pytest.approx(1.0)
    np.testing.assert_allclose(summary["duty_factor"], 0.5)
    np.testing.assert_allclose(phase_distance(summary["leg_phases"], TRIPOD_PHASES), 0, atol=1e-9)
    assert summary["max_legs_in_swing"] == 3
    assert summary["speed_m_s"] == pytest.approx(0.1)
    assert summary["speed_bl_s"] == pytest.approx(2.0)
    assert summary["heading_drift_deg"] == pytest.approx(0.0, abs=1e-9)
    assert summary["rms_roll_deg"] == pytest.approx(0.0, abs=1e-9)
    assert summary["rms_pitch_deg"] == pytest.approx(0.0, abs=1e-9)
    assert summary["falls"] == 0
    assert summary["duration_s"] == pytest.approx((n - 500 - 1) * DT)
    assert summary["tcs_skipped"] == 0
    assert summary["tcs_episodes"] == tcs_summary(contacts[500:], DT)["tcs_episodes"] > 20
    assert isinstance(summary["duty_factor"], list)

    full = gait_summary(contacts, com, quat, DT, body_length=0.05, min_height=0.02)
    assert full["falls"] == 1
    assert full["speed_m_s"] < 0.1


def test_gait_summary_separates_constant_tilt_from_oscillation():
    # Constant 4 deg roll and -3 deg pitch plus a 2 deg-amplitude pitch sine (mean 0).
    n = 10 * PERIOD
    t = np.arange(n) * DT
    roll = np.full(n, np.radians(4.0))
    pitch = np.radians(-3.0 + 2.0 * np.sin(2 * np.pi * t / (PERIOD * DT)))
    quat = np.array([quat_from_rpy(r, p, 0.0) for r, p in zip(roll, pitch, strict=True)])
    com = np.column_stack((0.1 * t, np.zeros(n), np.full(n, 0.05)))
    summary = gait_summary(tripod(), com, quat, DT, body_length=0.05)
    assert summary["rms_roll_deg"] == pytest.approx(4.0)
    assert summary["rms_roll_about_mean_deg"] == pytest.approx(0.0, abs=1e-9)
    assert summary["mean_roll_deg"] == pytest.approx(4.0)
    assert summary["mean_pitch_deg"] == pytest.approx(-3.0, abs=1e-3)
    assert summary["rms_pitch_about_mean_deg"] == pytest.approx(2.0 / np.sqrt(2), rel=1e-3)
    assert summary["rms_pitch_deg"] == pytest.approx(np.sqrt(9.0 + 2.0), rel=1e-3)


def test_attitude_summary_of_constant_tilt():
    tilt = np.full(50, np.radians(2.5))
    summary = attitude_summary(tilt, -tilt)
    assert summary["rms_roll_deg"] == pytest.approx(2.5)
    assert summary["rms_pitch_deg"] == pytest.approx(2.5)
    assert summary["rms_roll_about_mean_deg"] == pytest.approx(0.0, abs=1e-12)
    assert summary["rms_pitch_about_mean_deg"] == pytest.approx(0.0, abs=1e-12)
    assert summary["mean_roll_deg"] == pytest.approx(2.5)
    assert summary["mean_pitch_deg"] == pytest.approx(-2.5)
    with pytest.raises(ValueError, match="pitch"):
        attitude_summary(tilt, np.full(50, np.nan))


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda: duty_factor(np.ones(10, dtype=bool)), "contacts"),
        (lambda: duty_factor(np.full((10, 6), 2)), "contacts"),
        (lambda: duty_factor(np.full((10, 6), "a")), "contacts"),
        (lambda: leg_phases(tripod(), 0.0), "dt"),
        (lambda: leg_phases(tripod(), DT, reference=6), "reference"),
        (lambda: leg_phase_series(tripod(), DT, reference=-1), "reference"),
        (lambda: tripod_coordination_strength(tripod(), DT, groups=((0, 7),)), "groups"),
        (lambda: tripod_coordination_strength(tripod(), DT, groups=((0,),)), "groups"),
        (lambda: tripod_coordination_strength(tripod(), -1.0), "dt"),
        (lambda: roll_pitch_yaw(np.ones((5, 3))), "quat"),
        (lambda: roll_pitch_yaw(np.zeros((5, 4))), "quat"),
        (lambda: forward_speed(np.ones((5, 2)), DT), "com"),
        (lambda: forward_speed(np.ones((5, 3)), np.arange(4.0)), "times_or_dt"),
        (lambda: forward_speed(np.ones((5, 3)), DT, heading=[1.0, 1.0]), "heading"),
        (lambda: speed_body_lengths(0.1, -1.0), "body_length"),
        (lambda: count_falls(np.ones(5), np.ones(4), 0.0), "up_z"),
        (lambda: count_falls(np.ones(5), np.ones(5), 0.0, max_tilt_deg=0), "max_tilt_deg"),
        (lambda: rms_deg(np.zeros((0,))), "angles"),
        (
            lambda: gait_summary(tripod(), np.zeros((999, 3)), yaw_quats(np.zeros(1000)), DT, 0.05),
            "same length",
        ),
        (
            lambda: gait_summary(
                tripod(), np.zeros((1000, 3)), yaw_quats(np.zeros(1000)), DT, 0.05, warmup_s=1.0
            ),
            "warmup_s",
        ),
    ],
)
def test_bad_input_raises_value_error_naming_argument(call, argument):
    with pytest.raises(ValueError, match=argument):
        call()


def test_debounce_removes_chatter_and_keeps_real_steps():
    from locomotor.analysis.gait import debounce_contacts

    clean = np.zeros((200, 1), dtype=bool)
    for start in range(0, 200, 50):
        clean[start : start + 25, 0] = True
    noisy = clean.copy()
    noisy[27, 0] = True  # a bounce right after lift-off
    noisy[60, 0] = False  # a lost contact inside stance
    noisy[61, 0] = False
    assert len(step_events(noisy[:, 0])[1]) > len(step_events(clean[:, 0])[1])
    cleaned = debounce_contacts(noisy, 3)
    np.testing.assert_array_equal(cleaned, clean)
    np.testing.assert_array_equal(debounce_contacts(noisy, 1), noisy)
    with pytest.raises(ValueError, match="min_samples"):
        debounce_contacts(noisy, 0)


def test_summary_phases_survive_touchdown_bounce():
    dt = 0.002
    contacts = np.zeros((1000, 6), dtype=bool)
    for leg, offset in enumerate((0, 25, 0, 25, 0, 25)):
        for start in range(offset, 1000, 50):
            contacts[start : start + 25, leg] = True
            if start + 26 < 1000:
                contacts[start + 26, leg] = True  # bounce after lift-off
    com = np.zeros((1000, 3))
    quat = np.tile([1.0, 0, 0, 0], (1000, 1))
    raw = gait_summary(contacts, com, quat, dt, 3.2e-3)
    clean = gait_summary(contacts, com, quat, dt, 3.2e-3, min_run_s=0.006)
    expected = [0, 0.5, 0, 0.5, 0, 0.5]
    assert np.max(np.abs(np.array(clean["leg_phases"]) - expected)) < 0.01
    assert clean["duty_factor"] == pytest.approx([0.5] * 6, abs=0.01)
    # Without debouncing the bounces split cycles and drag the phases away.
    assert np.nanmax(np.abs(np.array(raw["leg_phases"]) - expected)) > 0.05
