"""``cat-walk-v1``: config checks, the loop with muscles, metrics on synthetic cases, studies."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from locomotor.analysis.cat_walk_metrics import (
    excitation_by_phase,
    footfall_sequence,
    phase_pattern,
    step_cycles,
)
from locomotor.bodies.cat import cat, standing_excitation
from locomotor.bodies.running_quadruped import running_quadruped
from locomotor.control.cat_params import CatSpinalParams, params_to_dict
from locomotor.experiments.cat_walk import CatWalkConfig, evaluate, prepare
from locomotor.experiments.config import ConfigError, apply_overrides
from locomotor.optimize.binding import bind_study
from locomotor.optimize.study import load_study
from locomotor.sim.ground_contact import FALL, NONE, STUMBLE, GroundContactMonitor
from locomotor.sim.index import MuscleIndex
from locomotor.sim.model import build_body_model
from locomotor.worlds.terrain import FlatWorld

ROOT = Path(__file__).parents[1]


def _cli(*args: str) -> subprocess.CompletedProcess:
    code = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=300)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("overrides, message", [
    (("terrain=slope", "slope_deg=50"), r"slope_deg = 50\.0: expected a finite number in "
                                        r"\[-45, 45\]"),
    (("terrain=slope", "slope_deg=-10", "direction=down"), r"slope_deg = -10"),
    (("terrain=moon",), r"terrain = 'moon': expected one of flat, grass, slope"),
    (("muscle_strength=-1",), r"muscle_strength = -1\.0"),
    (("spinal.motor.loff_IP=-0.5",), r"spinal\.motor\.loff_IP"),
    (("warmup_s=10", "duration=5"), r"warmup_s = 10"),
])
def test_bad_input_is_refused_naming_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(CatWalkConfig(), overrides, "cat-walk-v1")


def test_a_parameter_file_with_a_missing_or_extra_key_is_refused(tmp_path):
    values = params_to_dict(CatSpinalParams())
    values["motor"].pop("gy_IP")
    path = tmp_path / "p.json"
    path.write_text(json.dumps(values))
    with pytest.raises(ConfigError, match=r"spinal_file = .*missing key 'gy_IP'"):
        CatWalkConfig(spinal_file=str(path))
    values["motor"]["gy_IP"] = 0.5
    values["rhythm"]["spare"] = 1.0
    path.write_text(json.dumps(values))
    with pytest.raises(ConfigError, match=r"unknown key 'spare'"):
        CatWalkConfig(spinal_file=str(path))


def test_the_command_line_refuses_bad_input_in_one_line_with_exit_status_2(tmp_path):
    values = params_to_dict(CatSpinalParams())
    values["pattern"].pop("phi_IP")
    (tmp_path / "short.json").write_text(json.dumps(values))
    for args in (("--set", "terrain=slope", "--set", "slope_deg=46"),
                 ("--set", "muscle_strength=-2"),
                 ("--set", f"spinal_file={tmp_path / 'none.json'}"),
                 ("--set", f"spinal_file={tmp_path / 'short.json'}")):
        done = _cli("run", "cat-walk-v1", "--out", str(tmp_path / "out"), *args)
        assert done.returncode == 2, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- the loop


def test_the_loop_reads_every_muscle_from_mujoco():
    prepared = prepare(CatWalkConfig(duration=0.2, warmup_s=0.0))
    loop = prepared.loop
    loop.reset(np.random.default_rng(0), 0.2)
    for _ in range(20):
        loop.step()
    obs = loop.reader.read(loop.data)
    muscles = prepared.hexapod.index.muscles
    data = loop.data
    np.testing.assert_allclose(
        obs.muscle_length,
        (data.actuator_length[muscles.actuator] - muscles.length_offset)
        / muscles.optimal_length)
    np.testing.assert_allclose(obs.muscle_force, -data.actuator_force[muscles.actuator])
    assert (obs.muscle_force >= 0).all() and obs.muscle_force.sum() > 0
    # The commands the loop wrote are the controller's excitations, one per muscle.
    np.testing.assert_array_equal(data.ctrl[muscles.actuator], prepared.controller.excitation)


def test_a_walk_is_the_same_from_the_same_seed():
    config = CatWalkConfig(duration=1.0, warmup_s=0.2)
    a, b = evaluate(config, 3), evaluate(config, 3)
    assert a.run.recording.body_pos.tobytes() == b.run.recording.body_pos.tobytes()
    assert a.run.recording.joint_cmd.tobytes() == b.run.recording.joint_cmd.tobytes()
    assert a.metrics.seed == 3
    assert a.run.recording.command_names == cat().muscles


def test_a_walk_stopped_at_its_fall_measures_as_the_whole_walk_up_to_it():
    # Without muscles worth the name the cat sinks: the fall is found and the walk ends.
    weak = CatWalkConfig(duration=3.0, warmup_s=0.2, muscle_strength=0.05)
    whole = evaluate(weak, 0).metrics
    cut = evaluate(CatWalkConfig(duration=3.0, warmup_s=0.2, muscle_strength=0.05,
                                 stop_on_fall=True), 0).metrics
    assert whole.falls >= 1 and cut.falls >= 1
    assert cut.sim_seconds < whole.sim_seconds
    assert abs(cut.time_to_fall_s - whole.time_to_fall_s) <= 0.06


def test_the_ground_monitor_tells_a_fall_from_a_stumble_and_from_standing():
    spec = cat()
    body = build_body_model(spec, FlatWorld(size=5.0))
    model, data = body.model, mujoco.MjData(body.model)
    monitor = GroundContactMonitor(model, body.index)
    data.ctrl[body.index.actuator] = standing_excitation(spec)
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert monitor.state(data) == NONE
    # Sunk into the ground, the standing pose touches with a leg's segment first (the
    # hind hocks, behind the digits) and with the trunk last.
    mujoco.mj_resetData(model, data)
    states = []
    for _ in range(400):
        data.qpos[2] -= 0.001
        mujoco.mj_forward(model, data)
        states.append(monitor.state(data))
    assert states[0] == NONE
    first_stumble, first_fall = states.index(STUMBLE), states.index(FALL)
    assert 0 < first_stumble < first_fall
    assert all(state == FALL for state in states[first_fall:])
    assert monitor.touching(data)


# --------------------------------------------------------------------------- metrics


def test_the_footfall_sequence_orders_legs_by_phase():
    legs = ("LF", "RF", "LH", "RH")
    assert footfall_sequence(legs, [0.0, 0.5, 0.75, 0.25]) == ["LF", "RH", "RF", "LH"]
    assert footfall_sequence(legs, [0.0, float("nan"), 1.2, 0.5]) == ["LF", "LH", "RH"]


def test_the_phase_pattern_scores_a_reversed_muscle_as_wrong():
    muscles = ("LH_VA", "LH_IP")
    swing = np.repeat([[0], [1]], 50, axis=0)
    good = np.column_stack([np.where(swing[:, 0] == 0, 0.6, 0.1),
                            np.where(swing[:, 0] == 1, 0.7, 0.2)])
    by_phase = excitation_by_phase(good, swing, [0, 0], muscles)
    assert by_phase["LH_VA"] == {"stance": pytest.approx(0.6), "swing": pytest.approx(0.1)}
    assert phase_pattern(by_phase, ("LH",), ("VA",), "stance") == {"LH": True}
    assert phase_pattern(by_phase, ("LH",), ("IP",), "swing") == {"LH": True}
    reversed_ = excitation_by_phase(good[:, ::-1], swing, [0, 0], muscles)
    assert phase_pattern(reversed_, ("LH",), ("VA",), "stance") == {"LH": False}
    assert phase_pattern(reversed_, ("LH",), ("IP",), "swing") == {"LH": False}
    never = excitation_by_phase(good, np.zeros_like(swing), [0, 0], muscles)
    assert phase_pattern(never, ("LH",), ("IP",), "swing") == {"LH": False}


def _stepping(sweep: float, stride: float, period: int = 40, swing: int = 10,
              cycles: int = 5, dt: float = 0.01):
    """A leg stepping ``cycles`` times: swing then stance, its hip swinging by ``sweep``."""
    flags, angle = [], []
    for _ in range(cycles):
        flags += [1] * swing + [0] * (period - swing)
        angle += list(np.linspace(-sweep / 2, sweep / 2, swing))
        angle += list(np.linspace(sweep / 2, -sweep / 2, period - swing))
    n = len(flags)
    travel = np.arange(n) * stride / period  # the trunk: `stride` per period
    return np.array(flags)[:, None], np.array(angle)[:, None], travel


def test_step_cycles_measure_a_known_stepping_and_rank_a_shorter_step_lower():
    dt = 0.01
    flags, angle, travel = _stepping(0.4, 0.2)
    cycles = step_cycles(flags, angle, travel, dt, ("LF",))
    # The first swing began before the recording: four lift-offs, 0.4 s apart.
    assert cycles.steps_per_s["LF"] == pytest.approx(2.5)
    assert cycles.stride_length_m["LF"] == pytest.approx(0.2)
    # Lift-off at -0.2 rad, touch-down at +0.2 rad, back to -0.2 rad at the next lift-off.
    assert cycles.swing_sweep_rad["LF"] == pytest.approx(0.4)
    assert cycles.stance_sweep_rad["LF"] == pytest.approx(0.4)
    short = step_cycles(*_stepping(0.1, 0.05)[:2], _stepping(0.1, 0.05)[2], dt, ("LF",))
    assert short.stance_sweep_rad["LF"] < cycles.stance_sweep_rad["LF"]
    assert short.stride_length_m["LF"] < cycles.stride_length_m["LF"]
    # A leg that never steps: no stride, no sweeps.
    still = step_cycles(np.zeros((50, 1)), np.zeros((50, 1)), np.zeros(50), dt, ("LF",))
    assert still.steps_per_s["LF"] is None
    assert still.stride_length_m["LF"] is None and still.stance_sweep_rad["LF"] is None


# --------------------------------------------------------------------------- studies


@pytest.mark.parametrize("name, algorithm, n_objectives", [
    ("cat-spinal-nsga2", "nsga2", 2), ("cat-rg-ga", "ga", 1), ("cat-spinal-cma", "cmaes", 1)])
def test_the_shipped_studies_bind_to_the_experiment(name, algorithm, n_objectives):
    bound = bind_study(load_study(ROOT / "studies" / f"{name}.toml"))
    study = bound.study
    assert study.experiment == "cat-walk-v1"
    assert study.algorithm.name == algorithm
    assert len(study.objectives) == n_objectives
    if name == "cat-spinal-nsga2":
        assert len(study.variables) == 32
        assert (study.algorithm.pop_size, study.algorithm.generations) == (128, 200)
        assert study.algorithm.crossover_prob == study.algorithm.mutation_prob == 0.3
        assert [o.metric for o in study.objectives] == ["f1_distance_error_m",
                                                        "mn_activation"]


def test_a_muscle_body_is_commanded_by_its_muscles_and_refuses_a_non_muscle():
    spec = cat()
    body = build_body_model(spec, FlatWorld(size=5.0))
    index = body.index
    assert index.commands == spec.muscles == index.command_names
    assert index.muscles is not None and index.muscles.names == spec.muscles
    np.testing.assert_array_equal(index.ctrl_low, 0.0)
    np.testing.assert_array_equal(index.ctrl_high, 1.0)
    # Each muscle's normalised length standing is its rest length.
    data = mujoco.MjData(body.model)
    mujoco.mj_forward(body.model, data)
    lengths = ((data.actuator_length[index.muscles.actuator] - index.muscles.length_offset)
               / index.muscles.optimal_length)
    np.testing.assert_allclose(
        lengths, [spec.muscle(n.split("_", 1)[1]).rest_length for n in spec.muscles],
        atol=1e-9)
    runner = build_body_model(running_quadruped(), FlatWorld(size=5.0))
    with pytest.raises(ValueError, match="'LF_hip': expected a MuJoCo muscle actuator"):
        MuscleIndex.resolve(runner.model, ("LF_hip",))
