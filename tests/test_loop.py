"""Tests of the closed loop, its recording, sensor read-out and stability checks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies.hexapod import preset
from locomotor.bodies.legs import LEG_NAMES, joint_names
from locomotor.neural.validation import IntegrationDiverged
from locomotor.sim.loop import (
    ClosedLoop,
    SimulationUnstable,
    check_duration,
    check_stability,
    interrupted,
    keep_on_interrupt,
)
from locomotor.sim.model import build_hexapod_model
from locomotor.sim.observation import SensorReader
from locomotor.sim.perturbation import LateralPushes
from locomotor.sim.rates import Rates
from locomotor.sim.recorder import Recorder, Recording, RecordingShape

PHYSICS_DT, CONTROL_DT, RECORD_DT = 1e-4, 1e-3, 5e-3
RATES = Rates(PHYSICS_DT, CONTROL_DT, RECORD_DT)
JOINT = joint_names().index("L1_CTr")


class SineController:
    """A sine on one joint, the others held at 0; the amplitude is drawn from the rng."""

    signal_names = ("phase", "amplitude")

    def __init__(self, frequency: float = 20.0) -> None:
        self.frequency = frequency
        self.amplitude = 0.0
        self.phase = 0.0
        self.returned: list[tuple[float, np.ndarray]] = []

    def reset(self, rng: np.random.Generator) -> None:
        self.amplitude = 0.1 + 0.2 * rng.random()
        self.phase = 0.0
        self.returned = []

    def step(self, observation, dt: float) -> np.ndarray:
        command = np.zeros(18)
        command[JOINT] = self.amplitude * math.sin(2 * math.pi * self.phase)
        self.phase += self.frequency * dt
        self.returned.append((observation.time, command.copy()))
        return command

    def signals(self) -> np.ndarray:
        return np.array([self.phase, self.amplitude])


class HoldController(SineController):
    """All joints at 0."""

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.amplitude = 0.0


class NanAfter(SineController):
    """Returns NaN commands from time ``t0`` on."""

    def __init__(self, t0: float) -> None:
        super().__init__()
        self.t0 = t0

    def step(self, observation, dt: float) -> np.ndarray:
        command = super().step(observation, dt)
        if observation.time >= self.t0 - 1e-12:
            command[:] = np.nan
        return command


@pytest.fixture(scope="module")
def fly():
    return build_hexapod_model(preset("fly"))


def _loop(hexapod, controller, rates=RATES, max_speed=1.0):
    return ClosedLoop(
        hexapod.model, rates, hexapod.index, hexapod.units, controller,
        contact_threshold=1e-3 * hexapod.weight, max_speed=max_speed,
        contact_distance=hexapod.spec.contact_distance,
    )


def test_recording_shape_and_times(fly):
    duration = 0.1
    result = _loop(fly, SineController()).run(duration, np.random.default_rng(0))
    rec = result.recording
    assert result.unstable is None
    n = round(duration / RECORD_DT) + 1
    assert len(rec) == n
    np.testing.assert_allclose(rec.time, np.arange(n) * RECORD_DT, atol=1e-9)
    assert np.all(np.diff(rec.time) > 0)
    assert result.sim_seconds == pytest.approx(duration)
    assert result.wall_seconds > 0 and result.real_time_factor > 0
    assert rec.joint_names == joint_names()
    assert rec.leg_names == LEG_NAMES
    assert rec.signal_names == ("phase", "amplitude")
    for name, width in [("joint_pos", 18), ("joint_vel", 18), ("joint_cmd", 18),
                        ("foot_force", 6), ("foot_contact", 6), ("foot_clearance", 6),
                        ("body_pos", 3), ("body_quat", 4), ("signals", 2)]:
        assert getattr(rec, name).shape == (n, width), name
    assert rec.foot_contact.dtype == bool


def test_recording_is_in_si_units(fly):
    rec = _loop(fly, HoldController()).run(0.1, np.random.default_rng(0)).recording
    height = rec.body_pos[:, 2]
    assert np.all((0.85e-3 < height) & (height < 1.05e-3))  # the thorax ~1 mm up, in metres
    assert np.abs(rec.body_pos[:, :2]).max() < 0.1e-3
    np.testing.assert_allclose(np.linalg.norm(rec.body_quat, axis=1), 1.0, atol=1e-9)
    assert rec.body_quat[:, 0].min() > 0.999
    # The fly weighs ~15 uN: each foot carries a part of it (in newtons).
    total = rec.foot_force[-1].sum()
    assert 0.3 * fly.weight < total < 3 * fly.weight
    assert rec.foot_contact[1:].all()
    assert np.all(rec.foot_clearance[1:] < fly.spec.contact_distance)


def test_joint_cmd_is_what_the_controller_returned(fly):
    controller = SineController()
    rec = _loop(fly, controller).run(0.1, np.random.default_rng(3)).recording
    returned = dict((round(t / CONTROL_DT), c) for t, c in controller.returned)
    assert len(returned) == 100
    for row, t in enumerate(rec.time[:-1]):
        np.testing.assert_array_equal(rec.joint_cmd[row], returned[round(t / CONTROL_DT)])
    # The final sample repeats the last command.
    np.testing.assert_array_equal(rec.joint_cmd[-1], controller.returned[-1][1])
    # Only the sine joint moves, and it follows its command.
    others = np.delete(rec.joint_cmd, JOINT, axis=1)
    assert not others.any()
    assert np.abs(rec.joint_cmd[:, JOINT]).max() > 0.05
    lag = np.corrcoef(rec.joint_cmd[:-1, JOINT], rec.joint_pos[1:, JOINT])[0, 1]
    assert lag > 0.8
    # The signals are recorded with the command of the same step.
    np.testing.assert_allclose(rec.signals[:-1, 0], (rec.time[:-1] / CONTROL_DT + 1) * 20.0
                               * CONTROL_DT, rtol=1e-9)
    assert np.all(rec.signals[:, 1] == controller.amplitude)


def test_save_and_load_round_trip(fly, tmp_path):
    rec = _loop(fly, SineController()).run(0.05, np.random.default_rng(1)).recording
    path = str(tmp_path / "run.npz")
    rec.save(path)
    loaded = Recording.load(path)
    for name in Recording.ARRAYS:
        original, back = getattr(rec, name), getattr(loaded, name)
        assert back.dtype == original.dtype, name
        np.testing.assert_array_equal(back, original, err_msg=name)
    assert loaded.joint_names == rec.joint_names
    assert loaded.leg_names == rec.leg_names
    assert loaded.signal_names == rec.signal_names
    assert all(type(n) is str for n in loaded.joint_names + loaded.signal_names)
    assert len(loaded) == len(rec)


def test_save_and_load_without_signals(tmp_path):
    rec = Recording(
        time=np.arange(3.0), joint_pos=np.zeros((3, 2)), joint_vel=np.ones((3, 2)),
        joint_cmd=np.full((3, 2), 0.5), foot_force=np.zeros((3, 1)),
        foot_contact=np.array([[True], [False], [True]]), foot_clearance=np.zeros((3, 1)),
        body_pos=np.zeros((3, 3)), body_quat=np.tile([1.0, 0, 0, 0], (3, 1)),
        signals=np.zeros((3, 0)), joint_names=("a", "b"), leg_names=("L1",), signal_names=(),
    )
    path = str(tmp_path / "empty_signals.npz")
    rec.save(path)
    loaded = Recording.load(path)
    assert loaded.signal_names == ()
    assert loaded.signals.shape == (3, 0)
    np.testing.assert_array_equal(loaded.foot_contact, rec.foot_contact)


@pytest.mark.parametrize("t0", [0.0423, 0.045])
def test_nan_command_stops_the_run(fly, t0):
    result = _loop(fly, NanAfter(t0)).run(0.1, np.random.default_rng(0))
    unstable = result.unstable
    assert isinstance(unstable, SimulationUnstable)
    assert t0 - 1e-9 <= unstable.time <= t0 + CONTROL_DT + 1e-9
    assert f"{unstable.time:.4f}" in str(unstable)
    assert "BADCTRL" in unstable.reason
    rec = result.recording
    assert rec.time[-1] <= t0 + CONTROL_DT + 1e-9
    # Everything before t0 is kept, at the recording rate.
    kept = math.floor(t0 / RECORD_DT + 1e-9) + 1
    assert len(rec) == kept
    np.testing.assert_allclose(rec.time, np.arange(kept) * RECORD_DT, atol=1e-9)
    before = rec.time < t0 - 1e-9
    assert np.isfinite(rec.joint_cmd[before]).all()
    assert np.isfinite(rec.body_pos).all() and np.isfinite(rec.joint_pos).all()
    assert result.sim_seconds < t0 + 2 * CONTROL_DT


def test_same_seed_same_recording(fly):
    first = _loop(fly, SineController()).run(0.05, np.random.default_rng(42)).recording
    second = _loop(fly, SineController()).run(0.05, np.random.default_rng(42)).recording
    for name in Recording.ARRAYS:
        a, b = getattr(first, name), getattr(second, name)
        assert a.tobytes() == b.tobytes(), name
    other = _loop(fly, SineController()).run(0.05, np.random.default_rng(43)).recording
    assert not np.array_equal(other.joint_cmd, first.joint_cmd)


def test_the_same_loop_runs_twice_identically(fly):
    loop = _loop(fly, SineController())
    first = loop.run(0.03, np.random.default_rng(7)).recording
    first = {name: getattr(first, name).copy() for name in Recording.ARRAYS}
    second = loop.run(0.03, np.random.default_rng(7)).recording
    for name in Recording.ARRAYS:
        np.testing.assert_array_equal(getattr(second, name), first[name], err_msg=name)


def test_body_flying_off_stops_the_run(fly):
    result = _loop(fly, HoldController(), max_speed=1e-12).run(0.05, np.random.default_rng(0))
    assert result.unstable is not None
    assert "body speed" in result.unstable.reason
    assert result.unstable.time == pytest.approx(0.0)
    assert len(result.recording) == 1


def test_loop_refuses_a_physics_dt_other_than_the_models(fly):
    with pytest.raises(ValueError, match="physics_dt"):
        _loop(fly, HoldController(), rates=Rates(2e-4, 1e-3, 5e-3))


def test_progress_and_on_sample_callbacks(fly):
    done, samples = [], []
    result = _loop(fly, HoldController()).run(
        0.05, np.random.default_rng(0), progress=done.append,
        on_sample=lambda data: samples.append(data.time),
    )
    assert sum(done) == 50
    np.testing.assert_allclose(samples, result.recording.time[:-1], atol=1e-12)


# --- sensor read-out -----------------------------------------------------------------------------


def _reader(hexapod, threshold_bw=0.01, contact_distance=None):
    distance = hexapod.spec.contact_distance if contact_distance is None else contact_distance
    return SensorReader(hexapod.model, hexapod.index, hexapod.units,
                        threshold_bw * hexapod.weight, distance)


def test_foot_in_the_air_is_not_in_contact(fly):
    model = fly.model
    data = mujoco.MjData(model)
    lift = 2e-3  # m
    data.qpos[fly.index.root_qpos + 2] += fly.units.len(lift)
    mujoco.mj_forward(model, data)
    obs = _reader(fly).read(data)
    assert not obs.foot_contact.any()
    assert np.all(obs.foot_force == 0)
    assert np.all(obs.foot_clearance > fly.spec.contact_distance)
    np.testing.assert_allclose(obs.foot_clearance, lift, rtol=1e-6)
    assert obs.body_pos[2] == pytest.approx(fly.spec.standing_height + lift)


def test_standing_foot_is_in_contact(fly):
    model = fly.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for _ in range(500):
        mujoco.mj_step(model, data)
    obs = _reader(fly).read(data)
    assert obs.foot_contact.all()
    assert np.all(obs.foot_force > 0.01 * fly.weight)
    assert np.all(obs.foot_clearance < fly.spec.contact_distance)
    # By force alone too, with the clearance rays off (and then clearance stays 0).
    obs = _reader(fly, contact_distance=0.0).read(data)
    assert obs.foot_contact.all()
    assert np.all(obs.foot_clearance == 0.0)
    assert obs.time == pytest.approx(data.time)
    np.testing.assert_allclose(obs.joint_pos, data.qpos[fly.index.joint_qpos])


def test_hovering_foot_counts_by_clearance(fly):
    model = fly.model
    data = mujoco.MjData(model)
    distance = fly.spec.contact_distance
    # Under contact_distance above the ground with no force: in contact by clearance only.
    data.qpos[fly.index.root_qpos + 2] += fly.units.len(0.5 * distance)
    mujoco.mj_forward(model, data)
    obs = _reader(fly, threshold_bw=10.0).read(data)
    assert np.all(obs.foot_force == 0)
    np.testing.assert_allclose(obs.foot_clearance, 0.5 * distance, rtol=1e-4)
    assert obs.foot_contact.all()
    # Without the rays the same foot is in the air.
    assert not _reader(fly, threshold_bw=10.0, contact_distance=0.0).read(data).foot_contact.any()
    # Above contact_distance it is in the air.
    data.qpos[fly.index.root_qpos + 2] += fly.units.len(distance)
    mujoco.mj_forward(model, data)
    assert not _reader(fly, threshold_bw=10.0).read(data).foot_contact.any()


def test_reader_refuses_bad_thresholds(fly):
    with pytest.raises(ValueError, match="contact_threshold"):
        SensorReader(fly.model, fly.index, fly.units, -1.0)
    with pytest.raises(ValueError, match="contact_distance"):
        SensorReader(fly.model, fly.index, fly.units, 0.0, math.nan)


# --- stability checks ----------------------------------------------------------------------------


def test_check_stability_passes_a_standing_body(fly):
    data = mujoco.MjData(fly.model)
    mujoco.mj_forward(fly.model, data)
    mujoco.mj_step(fly.model, data, 10)
    assert check_stability(data, 0.0, fly.index.root_qvel, fly.units.length, 1.0) is None


def test_check_stability_reports_a_mujoco_warning(fly):
    model = fly.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.ctrl[:] = np.nan
    mujoco.mj_step(model, data)
    assert data.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number > 0
    unstable = check_stability(data, 0.25, fly.index.root_qvel, fly.units.length, 1.0)
    assert isinstance(unstable, SimulationUnstable)
    assert "BADCTRL" in unstable.reason
    assert unstable.time == 0.25  # the step start given, not data.time
    assert "t = 0.2500 s" in str(unstable)


def test_check_stability_reports_a_fast_body(fly):
    data = mujoco.MjData(fly.model)
    mujoco.mj_forward(fly.model, data)
    root = fly.index.root_qvel
    data.qvel[root : root + 3] = fly.units.lens((1.2, -1.6, 0.0))  # 2 m/s
    unstable = check_stability(data, 0.1, root, fly.units.length, max_speed=1.0)
    assert unstable is not None
    assert "body speed 2 m/s above 1 m/s" in unstable.reason
    assert unstable.time == 0.1
    assert check_stability(data, 0.1, root, fly.units.length, max_speed=3.0) is None
    assert check_stability(data, 0.1) is None  # no speed check without a root


def test_check_stability_reports_a_non_finite_state(fly):
    data = mujoco.MjData(fly.model)
    mujoco.mj_forward(fly.model, data)
    data.qvel[fly.index.joint_qvel[0]] = np.inf
    unstable = check_stability(data, 0.5)
    assert unstable is not None and "non-finite" in unstable.reason


def test_duration_not_a_multiple_of_the_record_interval(fly):
    # 102 control steps recorded every 5: samples at steps 0, 5, ..., 100 and the end.
    rates = Rates(PHYSICS_DT, 1e-3, 5e-3)
    result = _loop(fly, HoldController(), rates=rates).run(0.102, np.random.default_rng(0))
    assert result.unstable is None
    assert len(result.recording) == 22
    assert result.recording.time[-1] == pytest.approx(0.102)


class CtrlCAt(SineController):
    """Raises KeyboardInterrupt (as Ctrl-C does) in its step at time ``t0``."""

    def __init__(self, t0: float) -> None:
        super().__init__()
        self.t0 = t0

    def step(self, observation, dt: float) -> np.ndarray:
        if observation.time >= self.t0 - 1e-12:
            raise KeyboardInterrupt
        return super().step(observation, dt)


def test_ctrl_c_inside_keep_on_interrupt_returns_what_was_recorded(fly):
    loop = _loop(fly, CtrlCAt(0.05))
    with keep_on_interrupt() as stop:
        result = loop.run(0.2, np.random.default_rng(0))
        assert interrupted()
        # The job was asked to stop: a further run refuses to start.
        with pytest.raises(KeyboardInterrupt):
            loop.run(0.2, np.random.default_rng(0))
    assert not interrupted()
    assert result.interrupted and result.unstable is None
    assert stop.time == pytest.approx(0.05)
    assert result.sim_seconds == pytest.approx(0.05)
    # Samples every 5 ms up to 45 ms, then the state it stopped in, at 50 ms.
    np.testing.assert_allclose(result.recording.time, np.arange(11) * RECORD_DT, atol=1e-9)


def test_ctrl_c_outside_keep_on_interrupt_raises(fly):
    with pytest.raises(KeyboardInterrupt):
        _loop(fly, CtrlCAt(0.05)).run(0.2, np.random.default_rng(0))


def test_a_duration_shorter_than_one_recording_interval_is_refused(fly):
    with pytest.raises(ValueError, match=r"duration = 1e-09: expected .* >= 0.005 .*record_dt"):
        _loop(fly, HoldController()).run(1e-9, np.random.default_rng(0))
    check_duration(RECORD_DT, RATES)  # one interval is enough


def test_recording_size_is_what_the_recorder_allocates_and_is_checked(fly):
    loop = _loop(fly, SineController())
    shape = RecordingShape(101, loop.index.joint_names, loop.index.leg_names, ("a", "b"))
    recorder = Recorder(*shape.columns())
    allocated = sum(getattr(recorder._rec, name).nbytes for name in Recording.ARRAYS)
    assert shape.n_bytes == allocated
    shape.check_fits("duration = 0.5", available=2 * allocated)
    with pytest.raises(ValueError, match=r"duration = 0.5: .*101 samples.* GiB"):
        shape.check_fits("duration = 0.5", available=2 * allocated - 2)


def test_a_recording_larger_than_the_memory_is_refused_before_it_is_allocated(fly, monkeypatch):
    monkeypatch.setattr("locomotor.sim.recorder.available_memory", lambda: 16 * 2**30)
    # 1e6 s recorded every 5 ms: 2e8 samples of ~570 bytes, above 100 GiB.
    with pytest.raises(ValueError, match=r"duration = 1000000.0: .* would need 1\d\d GiB"):
        _loop(fly, HoldController()).check_run(1e6)


# --- compile time ---------------------------------------------------------------------------


class FakeClock:
    """A ``time`` module whose ``perf_counter`` advances only when told to."""

    def __init__(self) -> None:
        self.now = 100.0

    def perf_counter(self) -> float:
        return self.now


class CompilingController(HoldController):
    """Advances a fake clock by ``step_s`` a step; its first step "compiles" for ``compile_s``.

    The compilation is a real ``numba:compile`` event, as numba's dispatcher sends it.
    """

    def __init__(self, clock: FakeClock, step_s: float, compile_s: float) -> None:
        super().__init__()
        self.clock, self.step_s, self.compile_s = clock, step_s, compile_s
        self.compiled = False

    def step(self, observation, dt: float) -> np.ndarray:
        from numba.core import event

        if not self.compiled:
            self.compiled = True
            with event.trigger_event("numba:compile", data={}):
                with event.trigger_event("numba:compile", data={}):  # a kernel it calls
                    self.clock.now += self.compile_s
        self.clock.now += self.step_s
        return super().step(observation, dt)


def test_wall_seconds_and_real_time_factor_leave_compilation_out(fly, monkeypatch):
    from locomotor.sim import jit, loop

    clock = FakeClock()
    monkeypatch.setattr(loop, "time", clock)
    monkeypatch.setattr(jit, "time", clock)
    controller = CompilingController(clock, step_s=0.01, compile_s=7.0)
    result = _loop(fly, controller).run(0.05, np.random.default_rng(0))
    # 50 control steps of 10 ms of the loop's own time; the 7 s compilation apart.
    assert result.compile_seconds == pytest.approx(7.0)
    assert result.wall_seconds == pytest.approx(50 * 0.01)
    assert result.real_time_factor == pytest.approx(0.05 / 0.5)
    # A second run loads what was compiled: nothing is left out of it.
    again = _loop(fly, CompilingController(clock, step_s=0.01, compile_s=0.0)).run(
        0.05, np.random.default_rng(0))
    assert again.compile_seconds == 0.0 and again.wall_seconds == pytest.approx(0.5)


def test_the_first_compilation_says_what_it_compiles_and_that_it_goes_on(monkeypatch):
    import io
    import time
    import types

    from numba.core import event

    from locomotor.sim import jit

    stream = io.StringIO()
    monkeypatch.setattr(jit._CLOCK, "announced", set())
    monkeypatch.setattr(jit, "BEAT_S", 0.05)
    jit.announce_compiles(stream)
    kernel = types.SimpleNamespace(py_func=types.SimpleNamespace(__module__="tests.kernels"))
    try:
        for _ in range(2):  # a second compilation of the same module's kernels: no new line
            with event.trigger_event("numba:compile", data={"dispatcher": kernel}):
                time.sleep(0.18)
    finally:
        jit.announce_compiles(None)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("locomotor: compiling the kernels of tests.kernels (once per "
                               "install")
    beats = [line for line in lines[1:] if line.startswith("locomotor: still compiling "
                                                           "tests.kernels")]
    assert len(beats) >= 4 and len(lines) == 1 + len(beats)  # ~3 per 0.18 s compilation


def test_compilation_is_silent_unless_announced():
    import contextlib
    import io

    from numba.core import event

    from locomotor.sim import jit

    stream = io.StringIO()
    jit.announce_compiles(None)
    with contextlib.redirect_stderr(stream), event.trigger_event("numba:compile", data={}):
        pass
    assert stream.getvalue() == ""


class DivergesAt(SineController):
    """Its network's integration diverges (IntegrationDiverged) in its step at ``t0``."""

    def __init__(self, t0: float) -> None:
        super().__init__()
        self.t0 = t0

    def step(self, observation, dt: float) -> np.ndarray:
        if observation.time >= self.t0 - 1e-12:
            raise IntegrationDiverged("state: expected the integration to stay finite")
        return super().step(observation, dt)


def test_a_controller_network_that_diverges_makes_the_run_unstable(fly):
    result = _loop(fly, DivergesAt(0.05)).run(0.2, np.random.default_rng(0))
    unstable = result.unstable
    assert isinstance(unstable, SimulationUnstable)
    assert unstable.time == pytest.approx(0.05)
    assert unstable.reason.startswith("controller: state: expected the integration")
    # What was recorded before it is kept.
    np.testing.assert_allclose(result.recording.time, np.arange(10) * RECORD_DT, atol=1e-9)


def test_a_controller_error_that_is_not_a_divergence_is_not_called_unstable(fly):
    class Broken(SineController):
        def step(self, observation, dt):
            raise ValueError("a bug, not an instability")

    with pytest.raises(ValueError, match="a bug"):
        _loop(fly, Broken()).run(0.1, np.random.default_rng(0))


# --- the public step ------------------------------------------------------------------------


def _pushed_loop(hexapod, controller):
    """A loop whose perturbation draws from the run's generator after the controller."""
    pushes = LateralPushes(hexapod.index.root_body, force=hexapod.units.force(0.2 * hexapod.weight),
                           duration_s=0.004, interval_s=0.01)
    return ClosedLoop(hexapod.model, RATES, hexapod.index, hexapod.units, controller,
                      contact_threshold=1e-3 * hexapod.weight, max_speed=1.0,
                      contact_distance=hexapod.spec.contact_distance, perturbation=pushes)


def _assert_same_recording(first: Recording, second: Recording) -> None:
    for name in Recording.ARRAYS:
        a, b = getattr(first, name), getattr(second, name)
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), name


def test_stepping_after_reset_records_what_run_records_bit_for_bit(fly):
    duration = 0.052  # not a whole number of recording intervals: the end sample differs
    loop = _pushed_loop(fly, SineController())
    result = loop.run(duration, np.random.default_rng(11))
    ran = {name: getattr(result.recording, name).copy() for name in Recording.ARRAYS}
    ran_state = loop.data.qpos.copy(), loop.data.qvel.copy(), loop.data.time
    assert loop.perturbation.times.size  # pushes were drawn (after the controller's draw)
    loop.reset(np.random.default_rng(11), duration)
    steps = 0
    while not loop.done:
        assert loop.step() is None
        steps += 1
    assert steps == loop.steps_done == RATES.control_steps(duration)
    stepped = loop.recording()
    _assert_same_recording(Recording(**ran, joint_names=stepped.joint_names,
                                     leg_names=stepped.leg_names,
                                     signal_names=stepped.signal_names), stepped)
    assert stepped.time[-1] == pytest.approx(duration)  # the end sample, as run() records it
    np.testing.assert_array_equal(loop.data.qpos, ran_state[0])
    np.testing.assert_array_equal(loop.data.qvel, ran_state[1])
    assert loop.data.time == ran_state[2]


def test_an_unrecorded_episode_steps_as_run_does(fly):
    loop = _loop(fly, SineController())
    result = loop.run(0.03, np.random.default_rng(5))
    end = loop.data.qpos.copy()
    loop.reset(np.random.default_rng(5))  # no duration: no end, nothing recorded
    for _ in range(30):
        loop.step()
    np.testing.assert_array_equal(loop.data.qpos, end)
    assert not loop.done and loop.steps_done == 30
    assert result.recording.time[-1] == pytest.approx(loop.data.time)
    with pytest.raises(RuntimeError, match=r"recording\(\): this episode records nothing"):
        loop.recording()


def test_stepping_before_reset_is_refused(fly):
    loop = _loop(fly, SineController())
    assert loop.done
    with pytest.raises(RuntimeError, match=r"step\(\) before reset\(\): expected reset\(\)"):
        loop.step()


def test_stepping_after_the_episode_end_is_refused(fly):
    loop = _loop(fly, SineController())
    loop.reset(np.random.default_rng(0), 0.01)
    for _ in range(10):
        loop.step()
    assert loop.done and len(loop.recording()) == 3  # 0, 5 ms and the end at 10 ms
    with pytest.raises(RuntimeError, match=r"after the episode's last control step \(step 10\)"):
        loop.step()
    loop.reset(np.random.default_rng(0), 0.01)  # a reset starts another
    assert loop.step() is None and loop.steps_done == 1


def test_stepping_after_an_instability_is_refused(fly):
    loop = _loop(fly, NanAfter(0.003))
    loop.reset(np.random.default_rng(0), 0.1)
    outcomes = [loop.step() for _ in range(4)]
    assert outcomes[:3] == [None, None, None]
    unstable = outcomes[3]
    assert isinstance(unstable, SimulationUnstable) and "BADCTRL" in unstable.reason
    assert loop.done and loop.unstable is unstable and loop.steps_done == 3
    assert len(loop.recording()) == 1  # the sample at 0; the state it broke in is not kept
    with pytest.raises(RuntimeError, match=r"after the episode ended unstable \(simulation "
                                           r"unstable at t = 0\.0030 s"):
        loop.step()


def test_an_error_in_a_step_ends_the_episode(fly):
    loop = _loop(fly, CtrlCAt(0.002))
    loop.reset(np.random.default_rng(0))
    loop.step()
    loop.step()
    with pytest.raises(KeyboardInterrupt):  # step() keeps nothing: Ctrl-C raises as anywhere
        loop.step()
    with pytest.raises(RuntimeError, match="after an error broke off the episode's last step"):
        loop.step()


def test_a_command_given_to_step_takes_the_controllers_seat(fly):
    controller = SineController()
    ran = _loop(fly, controller).run(0.02, np.random.default_rng(3)).recording
    commands = [command for _, command in controller.returned]
    seatless = _loop(fly, None)  # no controller: every step brings its command
    seatless.reset(np.random.default_rng(3), 0.02)
    for command in commands:
        seatless.step(command)
    given = seatless.recording()
    assert given.signal_names == () and given.signals.shape == (len(ran), 0)
    for name in Recording.ARRAYS[:-1]:  # the same body, commands and samples
        assert getattr(given, name).tobytes() == getattr(ran, name).tobytes(), name
    seatless.reset(np.random.default_rng(3))
    with pytest.raises(ValueError, match=r"command of shape \(17,\): expected 18 joint commands"):
        seatless.step(np.zeros(17))
    with pytest.raises(RuntimeError, match=r"no controller was given: expected step\(command\)"):
        seatless.step()


def test_mj_step_is_called_in_one_module_of_src():
    """The physics advances in one place: every loop of the library is the closed loop."""
    import ast
    from pathlib import Path

    import locomotor

    root = Path(locomotor.__file__).parent
    callers = set()
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "attr", getattr(node.func, "id", None))
                if name in ("mj_step", "mj_step1", "mj_step2"):
                    callers.add(path.relative_to(root).as_posix())
    assert callers == {"sim/loop.py"}


# --- a fixed-base body ------------------------------------------------------------------------

_PENDULUM = """
<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="arm" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.1"/>
      <joint name="slide" type="slide" axis="1 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="hinge" joint="hinge" kp="2"/>
    <position name="slide" joint="slide" kp="2"/>
  </actuator>
</mujoco>
"""


def test_a_fixed_base_loop_steps_the_joint_as_bare_mujoco_does():
    from locomotor.bodies.mjcf import Units
    from locomotor.sim.loop import joint_loop

    model = mujoco.MjModel.from_xml_string(_PENDULUM)
    rates = Rates(1e-3, 5e-3, 5e-3)

    class Sine:
        signal_names = ("goal",)

        def reset(self, rng):
            self.goal, self.steps = np.zeros(1), 0

        def step(self, observation, dt):
            self.steps += 1
            self.goal[0] = 0.5 * math.sin(2 * math.pi * 2.0 * self.steps * dt)
            return self.goal

        def signals(self):
            return self.goal

    loop = joint_loop(model, rates, ("hinge",), Units(), Sine())
    rec = loop.run(0.5, np.random.default_rng(0)).recording
    # The reference: MuJoCo alone, from a fresh state, the same goals on the same actuator.
    data = mujoco.MjData(model)
    angles = [data.qpos[0]]
    for k in range(1, 101):
        data.ctrl[0] = 0.5 * math.sin(2 * math.pi * 2.0 * k * 5e-3)
        mujoco.mj_step(model, data, 5)
        angles.append(data.qpos[0])
    np.testing.assert_array_equal(rec.joint_pos[:, 0], angles)
    assert rec.leg_names == () and rec.foot_force.shape == (101, 0)
    assert np.ptp(rec.joint_pos) > 0.1  # the arm did follow the goal
    with pytest.raises(ValueError, match=r"joints: 'slide': expected a hinge"):
        joint_loop(model, rates, ("slide",), Units(), Sine())
    with pytest.raises(ValueError, match=r"joints: 'knee': expected a joint with an actuator"):
        joint_loop(model, rates, ("knee",), Units(), Sine())


def test_a_signal_is_read_by_its_name_not_its_column():
    from locomotor.sim.recorder import Recording

    n = 4
    signals = np.arange(n * 5, dtype=float).reshape(n, 5)
    recording = Recording(
        time=np.arange(n) * 0.01, joint_pos=np.zeros((n, 2)), joint_vel=np.zeros((n, 2)),
        joint_cmd=np.zeros((n, 2)), foot_force=np.zeros((n, 2)),
        foot_contact=np.zeros((n, 2), bool), foot_clearance=np.zeros((n, 2)),
        body_pos=np.zeros((n, 3)), body_quat=np.zeros((n, 4)), signals=signals,
        joint_names=("L_hip", "R_hip"), leg_names=("L", "R"),
        signal_names=("R_load", "engagement", "L_load", "L_strain", "R_strain"))
    np.testing.assert_array_equal(recording.signal("load"), signals[:, [2, 0]])  # leg order
    np.testing.assert_array_equal(recording.signal("engagement"), signals[:, 1])
    np.testing.assert_array_equal(recording.signal("strain"), signals[:, [3, 4]])
    with pytest.raises(KeyError, match="signal 'speed': the recording has R_load, engagement"):
        recording.signal("speed")
