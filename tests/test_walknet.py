"""Decentralized spiking Walknet: reference, sensor events, coordination rules, walking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from locomotor.analysis.gait import gait_summary
from locomotor.analysis.walknet_compare_metrics import WalknetCompareMetrics
from locomotor.analysis.walknet_metrics import WalknetMetrics
from locomotor.bodies.hexapod import fly
from locomotor.control.walknet import kernel
from locomotor.control.walknet.controller import WalknetController, WalknetParams
from locomotor.control.walknet.reference import (
    EARLY_STANCE,
    EARLY_SWING,
    LATE_STANCE,
    LATE_SWING,
    TipPath,
)
from locomotor.control.walknet.tuning import MOTOR_NEURONS, S1, S2, S11, S12, f_i_curve
from locomotor.sim.loop import hexapod_loop
from locomotor.sim.observation import Observation
from locomotor.sim.rates import Rates
from support.metric_keys import undeclared


def walknet_config(**settings):
    """A walknet-v1 config from --set style settings (short keys such as ``rules``)."""
    from locomotor.experiments.config import apply_overrides
    from locomotor.experiments.walknet import WalknetConfig

    overrides = [f"{key}={value}" for key, value in settings.items()]
    return apply_overrides(WalknetConfig(), overrides, "walknet-v1")

L1, L2, L3, R1 = 0, 1, 2, 3
PRO, RET, LEV, DEP, EXT, FLX = range(6)


def make_controller(hexapod, reference, **params):
    controller = WalknetController(hexapod, WalknetParams(**params), reference=reference)
    controller.reset(np.random.default_rng(0))
    return controller


def observation(controller, contact=True):
    obs = Observation(n_joints=18, n_legs=6)
    obs.joint_pos[:] = controller.command
    obs.foot_contact[:] = contact
    return obs


def put(controller, leg, phase, coxa=None):
    """Put ``leg`` in ``phase``, joints where the reference starts it (coxa overridable)."""
    t = controller.tuning
    controller.phase[leg] = phase
    controller.t_phase[leg] = controller._min_dwell[leg, phase] + 1e-3  # sensors may fire
    start = t.start[leg] if phase == EARLY_STANCE else t.targets[leg, phase - 1]
    controller.joint_command[leg] = start
    if coxa is not None:
        controller.joint_command[leg, 0] = coxa
    controller.frozen[leg] = False
    controller.touched[leg] = True
    controller.settled[leg] = True


def test_reference_follows_the_tip_path(reference):
    spec = fly()
    assert reference.max_tip_error < 1e-3 * spec.body_length
    stance = reference.tau < reference.path.duty
    tips = reference.tips[stance]
    # Stance: the tip on the ground (constant height) moving straight back.
    assert np.ptp(tips[:, :, 2], axis=0).max() < 1e-3 * spec.body_length
    assert (np.diff(tips[:, :, 0], axis=0) < 0).all()
    swing_height = reference.tips[~stance, :, 2] - tips[0, :, 2]
    assert swing_height.max() == pytest.approx(reference.path.lift_bl * spec.body_length, 0.05)


def test_f_i_curve_is_class_1():
    currents, rates = f_i_curve("arena_class_1", 0.25)
    firing = rates > 0
    assert firing.any() and (np.diff(rates) >= 0).all()
    assert rates[np.argmax(firing)] < 40.0  # class 1: the curve starts near 0 Hz
    assert rates[-1] > 300.0


def test_front_leg_phases_reproduce_table_two(hexapod, reference):
    """The front leg's phases excite the motor neurons of the paper's table II rows."""
    table = make_controller(hexapod, reference).event_table()["L1"]
    assert "retractor" in table["S1"] and "protractor" not in table["S1"]
    assert set(table["S1,1"]) == {"retractor", "levator", "flexor"}
    assert "retractor" in table["S1,2"] and "protractor" not in table["S1,2"]
    assert {"protractor", "depressor", "extensor"} <= set(table["S2"])
    assert "flexor" not in table["S2"] and "retractor" not in table["S2"]


@pytest.mark.parametrize(
    ("sensor", "before", "after", "excited", "silent"),
    [
        ("S1", LATE_SWING, EARLY_STANCE, RET, PRO),
        ("S1,1", EARLY_STANCE, LATE_STANCE, RET, PRO),
        ("S1,2", LATE_STANCE, EARLY_SWING, RET, PRO),
        ("S2", EARLY_SWING, LATE_SWING, PRO, RET),
    ],
)
def test_each_coxa_sensor_switches_its_motor_neurons(
    hexapod, reference, sensor, before, after, excited, silent
):
    controller = make_controller(hexapod, reference, rules=False)
    t = controller.tuning
    index = {"S1": S1, "S1,1": S11, "S1,2": S12, "S2": S2}[sensor]
    threshold = t.coxa_thresholds[L1, index]
    outside = math.radians(2.0) * (1 if before == LATE_SWING else -1)
    # Just short of the threshold: nothing happens.
    put(controller, L1, before, coxa=threshold - outside)
    controller.step(observation(controller), 1e-3)
    assert controller.phase[L1] == before
    # Past it: the next phase starts, with its agonist on and its antagonist silent.
    put(controller, L1, before, coxa=threshold + outside)
    controller.step(observation(controller), 1e-3)
    assert controller.phase[L1] == after
    assert controller.current[L1, excited] > 0.0 and controller.current[L1, silent] == 0.0
    assert controller.events[-1][1:] == (L1, after)


def test_mid_stance_needs_ground_contact(hexapod, reference):
    controller = make_controller(hexapod, reference, rules=False)
    coxa = controller.tuning.coxa_thresholds[L1, S11] - 0.05
    put(controller, L1, EARLY_STANCE, coxa=coxa)
    controller.t_phase[L1] = 0.5 * controller.tuning.durations[L1, EARLY_STANCE]
    controller.step(observation(controller, contact=False), 1e-3)
    assert controller.phase[L1] == EARLY_STANCE
    controller.step(observation(controller, contact=True), 1e-3)
    assert controller.phase[L1] == LATE_STANCE


@pytest.mark.parametrize(("sensor", "joint", "phase"), [("S3", 2, LATE_SWING),
                                                       ("S4", 2, EARLY_STANCE)])
def test_tibia_position_sensors_end_the_tibia_motion(hexapod, reference, sensor, joint, phase):
    controller = make_controller(hexapod, reference, rules=False)
    t = controller.tuning
    d = t.direction[L1, phase, joint]
    assert d == (1 if sensor == "S3" else -1)  # S3: extension, S4: flexion
    put(controller, L1, phase)
    controller.step(observation(controller), 1e-3)
    agonist = 2 * joint + (0 if d > 0 else 1)
    assert controller.current[L1, agonist] > 0.0
    controller.joint_command[L1, joint] = t.targets[L1, phase, joint] + 0.01 * d
    controller.step(observation(controller), 1e-3)
    assert controller.frozen[L1, joint]
    assert controller.current[L1, 2 * joint] == controller.current[L1, 2 * joint + 1] == 0.0


def test_rule_one_a_leg_at_pep_waits_while_a_neighbour_swings(hexapod, reference):
    for rules, expected in ((True, LATE_STANCE), (False, EARLY_SWING)):
        controller = make_controller(hexapod, reference, rules=rules)
        t = controller.tuning
        for leg in range(6):
            put(controller, leg, LATE_STANCE)
        put(controller, L2, LATE_SWING)  # the ipsilateral neighbour swings
        put(controller, L1, LATE_STANCE, coxa=t.coxa_thresholds[L1, S12] - 0.02)
        controller.step(observation(controller), 1e-3)
        assert controller.phase[L1] == expected
        if rules:
            assert controller.held[L1]
            assert controller.current[L1, PRO] == controller.current[L1, RET] == 0.0
            assert controller.events[-1][1:] == (L1, kernel.BLOCKED_SWING)


def test_rule_two_a_leg_at_aep_waits_for_its_neighbours_pep(hexapod, reference):
    for rules, expected in ((True, LATE_SWING), (False, EARLY_STANCE)):
        controller = make_controller(hexapod, reference, rules=rules)
        t = controller.tuning
        for leg in range(6):
            put(controller, leg, LATE_STANCE)  # neighbours at their PEP ...
        put(controller, R1, EARLY_STANCE)  # ... but the contralateral one in early stance
        put(controller, L1, LATE_SWING, coxa=t.coxa_thresholds[L1, S1] + 0.02)
        controller.step(observation(controller), 1e-3)
        assert controller.phase[L1] == expected
        if rules:
            assert controller.held[L1] and controller.current[L1, PRO] == 0.0
    # Once the neighbour reaches its PEP the leg starts stance.
    put(controller := make_controller(hexapod, reference), R1, LATE_STANCE,
        coxa=controller.tuning.coxa_thresholds[R1, S12] - 0.02)
    for leg in (L2,):
        put(controller, leg, LATE_STANCE, coxa=controller.tuning.coxa_thresholds[leg, S12] - 0.02)
    put(controller, L1, LATE_SWING, coxa=controller.tuning.coxa_thresholds[L1, S1] + 0.02)
    controller.step(observation(controller), 1e-3)
    assert controller.phase[L1] == EARLY_STANCE


def _walk(hexapod, reference, seed, duration, **params):
    controller = WalknetController(hexapod, WalknetParams(**params), reference=reference)
    loop = hexapod_loop(hexapod, Rates(1e-4, 1e-3, 2e-3), controller)
    result = loop.run(duration, np.random.default_rng(seed))
    assert result.unstable is None
    return controller, result.recording


def test_same_seed_same_walk_bit_for_bit(hexapod, reference):
    _, a = _walk(hexapod, reference, 4, 0.3)
    _, b = _walk(hexapod, reference, 4, 0.3)
    _, c = _walk(hexapod, reference, 5, 0.3)
    np.testing.assert_array_equal(a.joint_cmd, b.joint_cmd)
    np.testing.assert_array_equal(a.body_pos, b.body_pos)
    assert not np.array_equal(a.joint_cmd, c.joint_cmd)


def test_walks_a_tripod_with_the_rules(hexapod, reference):
    spec = hexapod.spec
    controller, rec = _walk(hexapod, reference, 0, 3.0)
    summary = gait_summary(
        rec.foot_contact, rec.body_pos, rec.body_quat, 2e-3, spec.body_length, warmup_s=0.5,
        min_height=0.5 * spec.standing_height, min_run_s=0.012,
    )
    assert summary["falls"] == 0
    assert summary["speed_bl_s"] > 1.0
    # Stance onsets of every leg relative to L1's: a tripod within 0.1 cycle.
    events = np.array(controller.events)
    onsets = {leg: events[(events[:, 1] == leg) & (events[:, 2] == EARLY_STANCE), 0]
              for leg in range(6)}
    ref = onsets[L1][onsets[L1] > 0.5]
    for leg in range(6):
        expected = 0.0 if leg in (0, 2, 4) else 0.5
        phases = []
        for onset in onsets[leg][onsets[leg] > 0.6]:
            k = np.searchsorted(ref, onset) - 1
            if 0 <= k < len(ref) - 1:
                phases.append((onset - ref[k]) / (ref[k + 1] - ref[k]))
        error = np.abs((np.array(phases) - expected + 0.5) % 1.0 - 0.5)
        assert len(phases) >= 8 and error.max() < 0.1, (leg, error.max())


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="period_s"):
        WalknetParams(period_s=-1.0)
    with pytest.raises(ValueError, match="preset"):
        WalknetParams(preset="nonsense")
    with pytest.raises(ValueError, match="duty"):
        TipPath(duty=1.5)
    assert MOTOR_NEURONS[0] == "protractor"


def test_walknet_experiment_writes_its_outputs(tmp_path):
    from locomotor.experiments import walknet
    from locomotor.experiments.registry import RunOptions

    config = walknet.WalknetConfig(duration=1.5, warmup_s=0.5, perturb=walknet.Perturb.PUSHES,
                                   push_interval_s=0.5)
    metrics = walknet.run(config, RunOptions(out_dir=tmp_path, progress=False))
    assert metrics["falls"] == 0 and metrics["speed_bl_per_s"] > 0.5
    assert metrics["pushes"] >= 1  # a key written only under pushes, declared all the same
    written = __import__("json").loads((tmp_path / "metrics.json").read_text())
    assert undeclared(written, WalknetMetrics) == []
    for name in ("metrics.json", "events.json", "timeseries.npz", "stepping_diagram.png",
                 "leg_phases.png", "attitude.png"):
        assert (tmp_path / name).exists(), name


def test_walknet_config_refuses_bad_input():
    from locomotor.experiments.config import ConfigError
    from locomotor.experiments.walknet import WalknetConfig

    with pytest.raises(ConfigError, match="push_interval_s"):
        WalknetConfig(push_interval_s=0.01, push_duration_s=0.05)
    with pytest.raises(ConfigError, match="duration"):
        WalknetConfig(duration=-1.0)
    with pytest.raises(ConfigError, match="control_dt"):
        walknet_config(control_dt=1.5e-4)
    # A 0.3 ms neural step in the 1 ms control step advanced the networks 0.9 ms a step.
    with pytest.raises(ConfigError, match=r"controller.neural_dt_ms = 0.3: expected a whole "
                                          r"fraction of the control step, 1 ms"):
        walknet_config(**{"controller.neural_dt_ms": 0.3})
    with pytest.raises(ConfigError,
                       match=r"controller.preset: expected one of \['arena_class_1'"):
        walknet_config(**{"controller.preset": "no_such_neuron"})
    with pytest.raises(ConfigError, match=r"terrain_amplitude_bl = 0.3: expected a finite "
                                          r"number in \(0, 0.3\)"):
        walknet_config(terrain_amplitude_bl=0.3)


def test_every_parameter_of_the_controller_is_a_dotted_key():
    from locomotor.experiments.config import config_keys
    from locomotor.experiments.walknet import WalknetConfig

    config = walknet_config(**{"controller.neural_dt_ms": 0.5, "controller.rate_tau_ms": 8,
                               "controller.preset": "regular_spiking",
                               "controller.path.stride_bl": 0.2, "rules": "off",
                               "physics_dt": 5e-5})
    assert config.controller.neural_dt_ms == 0.5 and config.controller.rate_tau_ms == 8.0
    assert config.controller.preset == "regular_spiking"
    assert config.controller.path.stride_bl == 0.2
    assert config.controller.rules is False and config.rates.physics_dt == 5e-5
    keys = config_keys(WalknetConfig())
    for name in ("period_s", "neural_dt_ms", "rate_tau_ms", "max_rate_hz", "preset",
                 "attitude_kp", "posture_gain", "tilt_tau_ms", "gc_hold_ms", "min_dwell",
                 "initial_noise_mv"):
        assert f"controller.{name}" in keys, name


def test_lateral_pushes_follow_their_seed():
    from locomotor.sim.perturbation import LateralPushes

    a, b = LateralPushes(0, 1.0, 0.05, 1.0), LateralPushes(0, 1.0, 0.05, 1.0)
    a.reset(np.random.default_rng(1), 20.0)
    b.reset(np.random.default_rng(1), 20.0)
    np.testing.assert_array_equal(a.times, b.times)
    assert (np.diff(a.times) > 0.05).all() and a.times[0] >= 1.0
    with pytest.raises(ValueError, match="interval_s"):
        LateralPushes(0, 1.0, 0.05, 0.01)


def test_two_neighbours_at_pep_in_one_step_do_not_both_lift_off(hexapod, reference):
    controller = make_controller(hexapod, reference)
    t = controller.tuning
    for leg in range(6):
        put(controller, leg, LATE_STANCE)
    for leg in (L1, L2):  # ipsilateral neighbours reach their PEP in the same step
        put(controller, leg, LATE_STANCE, coxa=t.coxa_thresholds[leg, S12] - 0.02)
    controller.step(observation(controller), 1e-3)
    swinging = [leg for leg in (L1, L2) if controller.phase[leg] == EARLY_SWING]
    assert len(swinging) == 1


def test_compare_experiment_runs_its_four_arms(tmp_path):
    from locomotor.experiments import walknet_compare
    from locomotor.experiments.registry import RunOptions

    config = walknet_compare.WalknetCompareConfig(duration=1.6, warmup_s=0.4, window_s=0.8,
                                                  push_interval_s=0.5)
    summary = walknet_compare.run(config, RunOptions(out_dir=tmp_path, progress=False))
    metrics = __import__("json").loads((tmp_path / "metrics.json").read_text())
    assert set(metrics["arms"]) == set(walknet_compare.ARMS)
    assert undeclared(metrics, WalknetCompareMetrics) == []
    assert metrics["arms"]["rules_off"]["rules"] == "off"
    assert metrics["arms"]["attitude_on"]["attitude"] == "on"
    assert metrics["arms"]["attitude_on"]["perturb"] == "terrain"
    assert summary["rms_roll_reduction"] is not None
    for key in ("rms_pitch_about_mean_reduction", "mean_pitch_deg_attitude_on",
                "rms_roll_about_mean_deg_attitude_off"):
        assert summary[key] is not None, key
    on = metrics["arms"]["attitude_on"]
    # RMS about level combines the mean tilt and the RMS about the mean.
    assert on["rms_pitch_deg"] ** 2 == pytest.approx(
        on["rms_pitch_about_mean_deg"] ** 2 + on["mean_pitch_deg"] ** 2, rel=1e-6)
    for name in ("rules_comparison.png", "attitude_comparison.png", "rules_on_events.json"):
        assert (tmp_path / name).exists()
    with pytest.raises(Exception, match="window_s"):
        walknet_compare.WalknetCompareConfig(window_s=0.0)


def test_rule_one_waits_for_a_neighbour_to_touch_down_not_to_bounce(hexapod, reference):
    controller = make_controller(hexapod, reference)
    t = controller.tuning
    for leg in range(6):
        put(controller, leg, LATE_STANCE)
    put(controller, L1, EARLY_STANCE)
    controller.touched[L1] = False  # L1 has just started stance, its foot still in the air
    controller.settled[L1] = False
    controller.contact_time[L1] = 0.0
    put(controller, L2, LATE_STANCE, coxa=t.coxa_thresholds[L2, S12] - 0.02)
    obs = observation(controller)
    obs.foot_contact[L1] = True
    hold_steps = round(controller.params.gc_hold_ms)  # 1 ms control steps
    for _ in range(hold_steps - 2):  # on the ground, but too briefly: a bounce
        obs.joint_pos[:] = controller.command
        obs.joint_pos[L2 * 3] = t.coxa_thresholds[L2, S12] - 0.02
        controller.step(obs, 1e-3)
    assert controller.phase[L2] == LATE_STANCE and controller.held[L2]
    for _ in range(3):
        obs.joint_pos[:] = controller.command
        obs.joint_pos[L2 * 3] = t.coxa_thresholds[L2, S12] - 0.02
        controller.step(obs, 1e-3)
    assert controller.phase[L2] == EARLY_SWING


def _tilted(controller, roll, pitch):
    obs = observation(controller)
    # Quaternion of roll about x then pitch about y (small angles: the order does not matter).
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    obs.body_quat[:] = (cr * cp, sr * cp, cr * sp, -sr * sp)
    return obs


@pytest.mark.parametrize(("roll", "pitch", "down", "up"), [
    (0.0, 0.05, (L1, 3), (L3, 5)),  # nose down: front legs push down, hind legs draw up
    (0.05, 0.0, (R1, 4), (L1, L2)),  # left side up: right legs down, left legs up
])
def test_attitude_feedback_pushes_the_low_side_down(hexapod, reference, roll, pitch, down, up):
    controller = make_controller(hexapod, reference, attitude=True, attitude_kd=0.0)
    for leg in range(6):
        put(controller, leg, LATE_STANCE)
        # CTr and FTi done with the phase's motion (the coxa mid-way): only the attitude
        # moves a CTr.
        controller.joint_command[leg, 1:] = controller.tuning.targets[leg, LATE_STANCE, 1:]
        controller.frozen[leg] = True
    controller._last_tilt = (roll, pitch)  # a steady tilt (2.9 degrees, beyond the deadband)
    controller._slow_tilt[:] = (roll, pitch)
    controller.step(_tilted(controller, roll, pitch), 1e-3)
    for leg in down:
        assert controller.current[leg, DEP] > 0.0 and controller.current[leg, LEV] == 0.0
        assert controller.posture[leg] < 0.0
    for leg in up:
        assert controller.current[leg, LEV] > 0.0 and controller.current[leg, DEP] == 0.0
        assert controller.posture[leg] > 0.0
    off = make_controller(hexapod, reference, attitude=False)
    for leg in range(6):
        put(off, leg, LATE_STANCE)
        off.joint_command[leg, 1:] = off.tuning.targets[leg, LATE_STANCE, 1:]
        off.frozen[leg] = True
    off.step(_tilted(off, roll, pitch), 1e-3)
    assert (off.current[:, LEV] == 0.0).all() and (off.current[:, DEP] == 0.0).all()


def test_a_tilt_within_the_deadband_moves_no_leg(hexapod, reference):
    """A steady 0.2 degree pitch (flat ground's mean tilt) is left alone: no CTr drive, no
    posture change; 0.5 degrees is corrected."""
    for degrees, acts in ((0.2, False), (0.5, True)):
        controller = make_controller(hexapod, reference, attitude=True)
        for leg in range(6):
            put(controller, leg, LATE_STANCE)
            controller.joint_command[leg, 1:] = controller.tuning.targets[leg, LATE_STANCE, 1:]
            controller.frozen[leg] = True
        pitch = math.radians(degrees)
        controller._last_tilt = (0.0, pitch)
        controller._slow_tilt[:] = (0.0, pitch)
        controller.step(_tilted(controller, 0.0, pitch), 1e-3)
        moved = controller.current[:, [LEV, DEP]].any() or controller.posture.any()
        assert moved == acts, degrees


def _arm(**settings):
    from locomotor.experiments import walknet

    config = walknet_config(**settings)
    prepared = walknet.prepare(config)
    result = prepared.loop.run(config.duration, np.random.default_rng(0))
    assert result.unstable is None
    return walknet.measure_walk(prepared, result).as_dict()


def test_attitude_control_levels_the_body_on_uneven_terrain():
    off = _arm(duration=6.0, perturb="terrain", attitude="off")
    on = _arm(duration=6.0, perturb="terrain", attitude="on")
    assert off["falls"] == on["falls"] == 0
    # About level and about the mean: not only the mean tilt (-6 deg of pitch) removed.
    for key in ("rms_roll_deg", "rms_pitch_deg", "rms_roll_about_mean_deg",
                "rms_pitch_about_mean_deg"):
        assert on[key] <= 0.7 * off[key], (key, on[key], off[key])


def test_without_the_rules_the_tripod_drifts_apart_under_pushes():
    off = _arm(duration=4.0, warmup_s=0.5, perturb="pushes", rules="off")
    on = _arm(duration=4.0, warmup_s=0.5, perturb="pushes", rules="on")
    assert on["max_tripod_phase_error"] < 0.1 and on["phase_drift_cycles"] < 0.05
    assert off["phase_drift_cycles"] > 0.5 and off["max_tripod_phase_error"] > 0.3
    assert on["tcs"] > 0.75 > off["tcs"]


# --- joint traces against the reference: phase-aligned and uniformly timed --------------


def _synthetic_walk(reference, phase_durations, dt=2e-3):
    """Joint traces that follow the reference exactly, each phase lasting as given.

    ``phase_durations(leg, k, phase)`` is the duration of the leg's k-th phase, s; legs of the
    second tripod start at early swing. Returns (events, times, joint_pos (T, 18)).
    """
    from locomotor.control.walknet.controller import TRIPOD_A

    starts = reference.path.phase_starts()
    times = np.arange(0.0, 12.0, dt)
    joint_pos = np.zeros((times.size, 18))
    events = []
    for leg in range(6):
        phase = EARLY_STANCE if leg in TRIPOD_A else EARLY_SWING
        knots_t, knots_tau, t, cycle, k = [0.0], [starts[phase]], 0.0, 0, 0
        while t < times[-1] + 1.0:
            events.append((t, leg, phase))
            t += phase_durations(leg, k, phase)
            phase, k = (phase + 1) % 4, k + 1
            cycle += phase == EARLY_STANCE
            knots_t.append(t)
            knots_tau.append(cycle + starts[phase])
        tau = np.interp(times, knots_t, knots_tau)
        joint_pos[:, 3 * leg : 3 * leg + 3] = reference.at(tau)[:, leg]
    events.sort()
    return events, times, joint_pos


def _both_fits(reference, events, times, joint_pos):
    from locomotor.control.walknet.analysis import (
        fit_to_reference,
        fit_to_uniform_reference,
        mean_step_period,
    )

    period = mean_step_period(events, 1.0)
    aligned = fit_to_reference(events, times, joint_pos, reference, 1.0)
    uniform = fit_to_uniform_reference(times, joint_pos, reference, period, 1.0)
    return period, aligned, uniform


def test_a_perfect_trace_fits_both_references(reference):
    shares = np.diff(reference.path.phase_starts())
    events, times, joint_pos = _synthetic_walk(reference, lambda leg, k, p: 0.15 * shares[p])
    period, aligned, uniform = _both_fits(reference, events, times, joint_pos)
    assert period == pytest.approx(0.15, rel=1e-9)
    for kind, fit in (("phase_aligned", aligned), ("uniform", uniform)):
        assert max(fit[f"rms_error_deg_{kind}"]) < 0.05, kind
        assert min(fit[f"coxa_correlation_{kind}"]) > 0.9999, kind


@pytest.mark.parametrize("timing", ["jitter", "drift"])
def test_timing_errors_count_against_the_uniform_reference_only(reference, timing):
    """Phases of random length (jitter) or a period that slows down over the walk (drift):
    the phase-aligned reference follows every event and aligns them away; the uniformly
    timed one keeps them as error."""
    shares = np.diff(reference.path.phase_starts())
    rng = np.random.default_rng(0)
    jitter = 1.0 + 0.3 * rng.uniform(-1.0, 1.0, size=(6, 400))

    def durations(leg, k, phase):
        if timing == "jitter":
            return 0.15 * shares[phase] * jitter[leg, k]
        return 0.15 * shares[phase] * (0.8 + 0.4 * min(k / 320.0, 1.0))

    events, times, joint_pos = _synthetic_walk(reference, durations)
    _, aligned, uniform = _both_fits(reference, events, times, joint_pos)
    assert max(aligned["rms_error_deg_phase_aligned"]) < 0.5
    assert min(aligned["coxa_correlation_phase_aligned"]) > 0.999
    assert min(uniform["rms_error_deg_uniform"]) > 10 * max(aligned["rms_error_deg_phase_aligned"])
    assert max(uniform["rms_error_deg_uniform"]) > 3.0
    assert max(uniform["coxa_correlation_uniform"]) < 0.9


def test_uniform_reference_refuses_a_bad_period(reference):
    from locomotor.control.walknet.analysis import fit_to_uniform_reference

    with pytest.raises(ValueError, match="period_s"):
        fit_to_uniform_reference(np.zeros(20), np.zeros((20, 18)), reference, 0.0, 0.0)


def _attitude_rms(**settings):
    """RMS roll and pitch after 1 s, deg, about level and about the mean, from the recording."""
    from locomotor.analysis.gait import rms_deg, roll_pitch_yaw
    from locomotor.experiments import walknet

    config = walknet_config(**settings)
    prepared = walknet.prepare(config)
    result = prepared.loop.run(config.duration, np.random.default_rng(0))
    assert result.unstable is None
    rec = result.recording
    rpy = roll_pitch_yaw(rec.body_quat[rec.time >= 1.0])
    return {f"{name} {about}": rms_deg(rpy[:, k], about_mean=about == "about mean")
            for k, name in enumerate(("roll", "pitch")) for about in ("about level",
                                                                      "about mean")}


def test_attitude_control_does_not_shake_level_walking():
    """On flat ground the body's tilt is the gait's own rocking: with attitude control on,
    RMS roll and pitch, about level and about the mean, stay within 3% (plus 0.01 deg) of
    the walk without it."""
    off = _attitude_rms(duration=4.0, attitude="off")
    on = _attitude_rms(duration=4.0, attitude="on")
    for key, value in on.items():
        assert value <= 1.03 * off[key] + 0.01, (key, value, off[key])
