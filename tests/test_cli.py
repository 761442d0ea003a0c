"""The locomotor command: listing, running, determinism, and refusing bad input."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from locomotor.cli import main
from locomotor.control.cpg_walker import CpgMotorParams
from locomotor.experiments import hexapod_cpg

WALL_CLOCK_KEYS = {"wall_seconds", "real_time_factor", "compile_seconds"}


def run_cli(capsys, *args):
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_list_names_the_experiments(capsys):
    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    ids = [line.split()[0] for line in out.splitlines()]
    assert {"hexapod-cpg-v1", "hexapod-cpg-step-v1"} <= set(ids)


def test_run_writes_metrics_config_series_and_plots(tmp_path, capsys):
    out = tmp_path / "run"
    code, stdout, _ = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out),
                              "--set", "duration=1.5", "--set", "warmup_s=0.5")
    assert code == 0, stdout
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("sim_seconds", "wall_seconds", "real_time_factor", "speed_m_per_s",
                "speed_bl_per_s", "tcs", "duty_factor", "falls", "rms_roll_deg",
                "rms_pitch_deg"):
        assert key in metrics
    assert metrics["sim_seconds"] == pytest.approx(1.5)
    assert metrics["interrupted"] is False
    assert set(metrics["duty_factor"]) == {"L1", "L2", "L3", "R1", "R2", "R3"}
    config = json.loads((out / "config.json").read_text())
    # The resolved config: body defaults filled in, overrides applied.
    assert config["config"]["duration"] == 1.5
    assert config["config"]["walker"]["period_s"] == 0.1
    assert config["config"]["rates"]["physics_dt"] == 1e-4
    with np.load(out / "timeseries.npz") as series:
        assert series["foot_contact"].shape[1] == 6
        assert series["joint_pos"].shape[1] == 18
    for name in ("stepping_diagram.png", "joint_traces.png", "com_path.png", "attitude.png"):
        assert (out / name).stat().st_size > 1000


def test_same_seed_same_metrics_bit_for_bit(tmp_path, capsys):
    results = []
    for name in ("a", "b", "c"):
        seed = "7" if name != "c" else "8"
        out = tmp_path / name
        code, _, _ = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--seed", seed,
                             "--set", "duration=1", "--set", "warmup_s=0.5")
        assert code == 0
        results.append(out)
    a, b, c = (json.loads((out / "metrics.json").read_text()) for out in results)
    # Wall-clock timing is the one thing a seed cannot fix.
    same = {k: v for k, v in a.items() if k not in WALL_CLOCK_KEYS}
    assert same == {k: v for k, v in b.items() if k not in WALL_CLOCK_KEYS}
    with np.load(results[0] / "timeseries.npz") as first, \
            np.load(results[1] / "timeseries.npz") as second:
        for key in first.files:
            np.testing.assert_array_equal(first[key], second[key])
    # A different seed starts the oscillators elsewhere, so the run differs.
    with np.load(results[0] / "timeseries.npz") as first, \
            np.load(results[2] / "timeseries.npz") as third:
        assert not np.array_equal(first["joint_pos"], third["joint_pos"])
    assert (results[0] / "config.json").read_text().replace('"seed": 7', "") == \
        (results[1] / "config.json").read_text().replace('"seed": 7', "")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["run", "no-such-experiment"], ["no-such-experiment", "hexapod-cpg-v1"]),
        (["run", "hexapod-cpg-v1", "--set", "colour=red"], ["colour", "valid keys"]),
        (["run", "hexapod-cpg-v1", "--set", "duration=fast"], ["duration", "number"]),
        (["run", "hexapod-cpg-v1", "--set", "duration=-1"], ["duration", "> 0"]),
        (["run", "hexapod-cpg-v1", "--set", "gait=gallop"], ["gait", "tripod"]),
        (["run", "hexapod-cpg-v1", "--set", "control_dt=0.00015"],
         ["control_dt", "multiple of physics_dt"]),
        (["run", "hexapod-cpg-v1", "--set", "duration"], ["key=value"]),
    ],
)
def test_bad_input_exits_with_one_clear_line_and_writes_nothing(tmp_path, capsys, args, words):
    out = tmp_path / "never"
    code, stdout, stderr = run_cli(capsys, *args, "--out", str(out))
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("locomotor: error:")
    assert "Traceback" not in stderr
    for word in words:
        assert word in lines[0]
    assert not out.exists()


def test_unstable_run_stops_with_the_time_and_keeps_the_recording(tmp_path, capsys, monkeypatch):
    build = hexapod_cpg.build_walker

    def walker_that_fails_at_half_a_second(config):
        walker = build(config)
        step = walker.step

        def failing_step(observation, dt):
            command = step(observation, dt)
            if observation.time >= 0.5:
                command = command * np.nan
            return command

        walker.step = failing_step
        return walker

    monkeypatch.setattr(hexapod_cpg, "build_walker", walker_that_fails_at_half_a_second)
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    out = tmp_path / "unstable"
    code, _, stderr = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out),
                              "--set", "duration=2", "--set", "warmup_s=0.1")
    assert code == 3
    assert "t = 0.50" in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert "BADCTRL" in metrics["unstable"]
    with np.load(out / "timeseries.npz") as series:
        assert 0.49 <= series["time"][-1] <= 0.501
        assert len(series["time"]) > 200


def test_video_is_written(tmp_path, capsys):
    out = tmp_path / "video"
    code, _, _ = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--video",
                         "--set", "duration=0.5", "--set", "warmup_s=0.1",
                         "--set", "video_fps=20")
    assert code == 0
    import imageio.v2 as imageio

    frames = imageio.mimread(out / "video.mp4")
    assert len(frames) == 10  # 0.5 s at 20 frames per simulated second
    assert frames[0].std() > 10  # a rendered scene, not a blank frame


def test_without_gl_the_run_says_how_to_get_it_and_writes_the_rest(tmp_path, capsys,
                                                                   monkeypatch):
    from locomotor.experiments import output
    from locomotor.sim.video import GL_HELP, VideoUnavailable

    def no_gl(*args, **kwargs):
        raise VideoUnavailable(GL_HELP)

    monkeypatch.setattr(output, "VideoRecorder", no_gl)
    out = tmp_path / "nogl"
    code, _, stderr = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--video",
                              "--set", "duration=0.5", "--set", "warmup_s=0.1")
    assert code == 0
    assert "MUJOCO_GL=egl" in stderr and "libosmesa6" in stderr
    assert not (out / "video.mp4").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert "video not written" in metrics["notes"][0]
    assert (out / "stepping_diagram.png").exists()


def test_video_is_quick_by_default_and_full_quality_one_flag_away(tmp_path, capsys,
                                                                  monkeypatch):
    import mujoco

    from locomotor.experiments import output
    from locomotor.sim.video import VideoRecorder

    def shadows_and_reflections(recorder):
        flags = recorder._renderer.scene.flags
        return (bool(flags[mujoco.mjtRndFlag.mjRND_SHADOW]),
                bool(flags[mujoco.mjtRndFlag.mjRND_REFLECTION]))

    made = []

    class Spy(VideoRecorder):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(shadows_and_reflections(self))

    prepared = hexapod_cpg.prepare(hexapod_cpg.HexapodCpgConfig(duration=0.3, warmup_s=0.1))
    default = VideoRecorder(prepared.hexapod.model, 10.0)
    # Shadows and reflections make a software-rendered frame ~5x slower: off by default.
    assert shadows_and_reflections(default) == (False, False)
    default.close()
    monkeypatch.setattr(output, "VideoRecorder", Spy)
    out = tmp_path / "full"
    code, _, _ = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--video-full",
                         "--set", "duration=0.3", "--set", "warmup_s=0.1",
                         "--set", "video_fps=10", "--no-progress")
    assert code == 0 and (out / "video.mp4").exists()
    assert made == [(True, True)]


def test_off_a_terminal_compilation_and_the_stages_after_the_simulation_are_named(
        tmp_path, capsys, monkeypatch):
    import types

    from numba.core import event

    from locomotor.sim import jit, loop

    kernel = types.SimpleNamespace(py_func=types.SimpleNamespace(__module__="tests.cli_kernels"))
    steps = loop.ClosedLoop._steps

    def compile_then_step(self, *args):  # a first run: the controller's kernels compile
        with event.trigger_event("numba:compile", data={"dispatcher": kernel}):
            pass
        return steps(self, *args)

    monkeypatch.setattr(loop.ClosedLoop, "_steps", compile_then_step)
    monkeypatch.setattr(jit._CLOCK, "announced", set())
    out = tmp_path / "stages"
    code, _, stderr = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--video",
                              "--set", "duration=0.3", "--set", "warmup_s=0.1",
                              "--set", "video_fps=10")
    assert code == 0, stderr
    lines = stderr.splitlines()
    # (With empty caches the real kernels compile too, and are named the same way.)
    assert any(line.startswith("locomotor: compiling the kernels of tests.cli_kernels")
               for line in lines)
    assert "hexapod-cpg-v1: writing the plots" in lines
    assert "hexapod-cpg-v1: writing video.mp4 (3 frames)" in lines
    assert jit._CLOCK.announce_to is None  # the command's stream is let go of after it
    quiet = tmp_path / "quiet"
    code, _, stderr = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(quiet), "--video",
                              "--set", "duration=0.3", "--set", "warmup_s=0.1",
                              "--set", "video_fps=10", "--no-progress")
    assert code == 0 and stderr == ""


def test_metrics_report_compile_seconds_apart_from_the_loops_wall_time(tmp_path, capsys,
                                                                       monkeypatch):
    """A first run's compilation (forced here, on a fake clock) is not the loop's time."""
    from numba.core import event

    from locomotor.sim import jit, loop

    class Clock:
        now = 50.0

        def perf_counter(self):
            return self.now

    clock = Clock()
    monkeypatch.setattr(loop, "time", clock)
    monkeypatch.setattr(jit, "time", clock)
    steps = loop.ClosedLoop._steps

    def compile_then_step(self, *args):
        with event.trigger_event("numba:compile", data={}):
            clock.now += 7.0  # the controller's kernels, compiled in its first step
        result = steps(self, *args)
        clock.now += 2.0  # the loop's own time
        return result

    monkeypatch.setattr(loop.ClosedLoop, "_steps", compile_then_step)
    out = tmp_path / "compiled"
    code, _, _ = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(out), "--no-progress",
                         "--set", "duration=1.5", "--set", "warmup_s=0.5")
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["compile_seconds"] == pytest.approx(7.0)
    assert metrics["wall_seconds"] == pytest.approx(2.0)
    assert metrics["real_time_factor"] == pytest.approx(1.5 / 2.0)


# --------------------------------------------------------------------------------------------
# Exit statuses and errors of the command, run as a user runs it: a separate process.
# --------------------------------------------------------------------------------------------
QUICK = ["--set", "duration=0.3", "--set", "warmup_s=0.1", "--no-progress"]


def locomotor(cwd, *args, inject=None):
    """Run the command in a process of its own (``inject``: Python run before it starts)."""
    import subprocess
    import sys

    start = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    code = start if inject is None else inject + "\n" + start
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    return done.returncode, done.stdout, done.stderr


def assert_declares_its_outputs(experiment_id, out):
    """Every file the run wrote is one of its declared outputs (what --overwrite removes)."""
    from locomotor.experiments.output import check_out_dir
    from locomotor.experiments.registry import get

    written = sorted(p for p in out.rglob("*") if p.is_file())
    assert written and check_out_dir(out, True, get(experiment_id).outputs) == written


def error_line(stderr):
    lines = [line for line in stderr.splitlines() if line.startswith("locomotor:")]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_a_negative_seed_is_refused_by_name_before_anything_is_written(tmp_path):
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--seed", "-1",
                                "--out", "run", *QUICK)
    assert code == 2
    line = error_line(stderr)
    assert "--seed -1" in line and "integer >= 0" in line
    assert not (tmp_path / "run").exists()
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--seed", "one")
    assert code == 2
    assert "--seed" in error_line(stderr) and "'one'" in stderr


def test_a_tuple_with_an_empty_item_is_refused(tmp_path):
    for value in ("0.8,,0.2", "0.8,0.2,"):
        code, _, stderr = locomotor(tmp_path, "run", "sns-strain-filter-v1", "--out", "run",
                                    "--set", f"ramp_durations_s={value}", "--no-progress")
        assert code == 2, value
        line = error_line(stderr)
        assert f"ramp_durations_s={value}:" in line and "empty" in line
        assert not (tmp_path / "run").exists()
    from locomotor.experiments import sns_strain_filter
    from locomotor.experiments.config import ConfigError, apply_overrides

    with pytest.raises(ConfigError, match="item 1 of 1 is empty"):
        apply_overrides(sns_strain_filter.SnsStrainFilterConfig(), ["ramp_durations_s="], "x")


def test_an_out_folder_that_is_a_file_or_lies_under_one_is_refused(tmp_path):
    (tmp_path / "file").write_text("mine\n")
    for out in ("file", "file/run"):
        code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", out, *QUICK)
        assert code == 2
        assert f"--out {out}:" in error_line(stderr)
    assert (tmp_path / "file").read_text() == "mine\n"


def test_an_earlier_run_is_refused_and_overwrite_replaces_only_its_files(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    earlier = {"config.json": '{"seed": 0}', "metrics.json": "{}", "video.mp4": "a video"}
    for name, text in earlier.items():
        (out / name).write_text(text)
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run", *QUICK)
    assert code == 2
    assert "--out run:" in error_line(stderr) and "--overwrite" in stderr
    assert {p.name: p.read_text() for p in out.iterdir()} == earlier  # untouched
    # A file no run writes: --overwrite refuses rather than delete it.
    (out / "notes.txt").write_text("mine\n")
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run",
                                "--overwrite", *QUICK)
    assert code == 2
    assert "notes.txt" in error_line(stderr)
    assert (out / "notes.txt").exists() and (out / "video.mp4").exists()
    (out / "notes.txt").unlink()
    code, _, _ = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run", "--overwrite",
                           "--seed", "3", *QUICK)
    assert code == 0
    assert not (out / "video.mp4").exists()  # the stale video is gone
    assert json.loads((out / "config.json").read_text())["seed"] == 3
    assert json.loads((out / "metrics.json").read_text())["sim_seconds"] == pytest.approx(0.3)
    assert_declares_its_outputs("hexapod-cpg-v1", out)


def test_overwrite_keeps_the_earlier_run_when_the_new_one_is_refused(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("config.json", "metrics.json", "video.mp4"):
        (out / name).write_text("earlier\n")
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run",
                                "--overwrite", "--set", "duration=0.1", "--set", "warmup_s=0.1")
    assert code == 2
    assert "warmup_s" in error_line(stderr)
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "metrics.json", "video.mp4"]


def test_a_campaign_resumes_in_its_folder_without_overwrite(tmp_path):
    from locomotor.experiments import climb_learn
    from locomotor.experiments.config import apply_overrides
    from locomotor.experiments.output import start_run

    settings = ["trials=1", "max_events=2", "attempt_cycles=1"]
    config = apply_overrides(climb_learn.ClimbLearnConfig(), settings, "climb-learn-v1")
    out = start_run(tmp_path / "campaign", config, 4)  # as a killed campaign leaves it
    (out / "trials.jsonl").write_text("")
    overrides = [arg for setting in settings for arg in ("--set", setting)]
    code, stdout, stderr = locomotor(tmp_path, "run", "climb-learn-v1", "--out", "campaign",
                                     "--seed", "4", "--no-progress", *overrides)
    assert code == 0, stderr
    assert '"trials_run_this_call": 1' in stdout
    assert len((out / "trials.jsonl").read_text().splitlines()) == 1
    assert_declares_its_outputs("climb-learn-v1", out)


@pytest.mark.parametrize(("raised", "code", "words"), ids=["failure", "unstable"], argvalues=[
    ("RuntimeError('no room\\nleft on the device')", 4,
     ["hexapod-cpg-v1 failed", "RuntimeError: no room left on the device",
      "not an input error"]),
    ("SimulationUnstable(0.25, 'in a walk it learns from')", 3,
     ["simulation unstable at t = 0.2500 s: in a walk it learns from"]),
])
def test_a_failure_after_the_start_is_not_bad_input(tmp_path, raised, code, words):
    broken_plots = (
        "from locomotor.experiments import hexapod_cpg\n"
        "from locomotor.sim.loop import SimulationUnstable\n"
        "def write_plots(*args):\n"
        f"    raise {raised}\n"
        "hexapod_cpg.write_plots = write_plots"
    )
    status, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run", *QUICK,
                                  inject=broken_plots)
    assert status == code
    line = error_line(stderr)
    for word in [*words, "what was recorded until then is in run"]:
        assert word in line
    assert (tmp_path / "run" / "config.json").exists()
    assert (tmp_path / "run" / "timeseries.npz").exists()


def test_sns_walk_unstable_in_its_warm_up_exits_3_with_what_was_recorded(tmp_path):
    nan_after_half_a_second = (
        "import numpy as np\n"
        "from locomotor.experiments import sns_walk\n"
        "step = sns_walk.SnsWalker.step\n"
        "def failing(self, observation, dt):\n"
        "    command = step(self, observation, dt)\n"
        "    return command * np.nan if observation.time >= 0.5 else command\n"
        "sns_walk.SnsWalker.step = failing"
    )
    code, _, stderr = locomotor(tmp_path, "run", "sns-walk-v1", "--out", "run", "--set",
                                "duration=2", "--set", "warmup_s=1", "--no-progress",
                                inject=nan_after_half_a_second)
    assert code == 3, stderr
    assert "t = 0.50" in stderr and "Traceback" not in stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert "BADCTRL" in metrics["unstable"]
    assert metrics["tcs"] is None and metrics["speed_m_per_s"] is None
    with np.load(tmp_path / "run" / "timeseries.npz") as series:
        assert 0.45 <= series["time"][-1] <= 0.501
    assert_declares_its_outputs("sns-walk-v1", tmp_path / "run")


def test_overwrite_removes_a_runs_subfolders_only_when_they_hold_only_its_files(tmp_path):
    from locomotor.experiments.config import ConfigError
    from locomotor.experiments.output import check_out_dir, remove_files
    from locomotor.experiments.registry import run_outputs

    out = tmp_path / "campaign"
    (out / "memory").mkdir(parents=True)
    for name in ("config.json", "metrics.json", "trials.jsonl", "memory/memory.json",
                 "memory/readout.npz"):
        (out / name).write_text("{}")
    (out / "memory" / "draft.txt").write_text("mine")
    with pytest.raises(ConfigError, match="memory/draft.txt"):
        check_out_dir(out, True, run_outputs())
    # Resuming needs no --overwrite; another experiment's folder is an earlier run.
    assert check_out_dir(out, False, run_outputs(), resumes_from="trials.jsonl") == []
    with pytest.raises(ConfigError, match="earlier run"):
        check_out_dir(out, False, run_outputs())
    (out / "memory" / "draft.txt").unlink()
    remove_files(out, check_out_dir(out, True, run_outputs()))
    assert out.is_dir() and not any(out.iterdir())
    # A folder that holds no run is left as it is, with or without --overwrite.
    (out / "notes.txt").write_text("mine")
    assert check_out_dir(out, True, run_outputs()) == []


# --------------------------------------------------------------------------------------------
# Ctrl-C, progress off a terminal, and input that would run something other than asked for.
# --------------------------------------------------------------------------------------------
def interrupt_once_simulating(folder, *args, marker="s simulated"):
    """Run ``locomotor run ARGS`` in ``folder``; Ctrl-C once its first progress line came.

    ``marker`` is what the awaited progress line holds, or a test of the line.

    Returns:
        ``(lines before the progress line, the progress line, the rest of stderr, status)``.
    """
    import signal
    import subprocess
    import sys

    start = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    process = subprocess.Popen(
        [sys.executable, "-c", start, "run", *args], cwd=folder, stderr=subprocess.PIPE,
        text=True,
        # A shell without job control starts background jobs with SIGINT ignored, and a
        # child inherits that: restore the default so that Python turns it into Ctrl-C.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    before = []
    try:
        # Lines before the first progress line (e.g. what is being compiled, the stage) are
        # kept apart: once the progress line comes, it is simulating.
        progress = process.stderr.readline()
        awaited = marker if callable(marker) else (lambda line: marker in line)
        while progress and not awaited(progress):
            before.append(progress)
            progress = process.stderr.readline()
        process.send_signal(signal.SIGINT)
        rest = process.stderr.read()
        code = process.wait(timeout=120)
    finally:
        process.kill()
    return before, progress, rest, code


def assert_one_interrupted_line(rest, code, experiment_id):
    assert code == 130, rest
    assert "Traceback" not in rest
    lines = rest.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"locomotor: {experiment_id} interrupted at t")
    assert "what was recorded until then is in run" in lines[0]


@pytest.mark.parametrize("experiment_id", ["climb-learn-v1", "climb-test-v1"])
def test_ctrl_c_in_a_campaign_keeps_and_measures_the_trials_done(tmp_path, experiment_id):
    # Stopped once a trial or more is done (a progress line every 4 s says how many).
    _, progress, rest, code = interrupt_once_simulating(
        tmp_path, experiment_id, "--out", "run", "--set", "trials=200",
        marker=lambda line: re.search(r": [1-9][0-9]* / 200 trials", line) is not None)
    assert progress.startswith(f"{experiment_id}: ") and "/ 200 trials" in progress
    assert code == 130, rest
    lines = rest.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"locomotor: {experiment_id} interrupted")
    assert "metrics.json measures it" in lines[0]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    logged = (tmp_path / "run" / "trials.jsonl").read_text().splitlines()
    assert metrics["interrupted"] is True and 1 <= len(logged) < 200
    assert len(metrics["furthest_phase_per_trial"]) == len(logged)
    # The campaign counts the trials it has; the test, the trials it was asked for.
    assert metrics["trials"] == (len(logged) if experiment_id == "climb-learn-v1" else 200)
    if experiment_id == "climb-learn-v1":
        assert metrics["memory"] is None  # nothing learned from a campaign not done
        # Run again into the same folder, the campaign resumes after the trials logged.
        again = subprocess.Popen(
            [sys.executable, "-m", "locomotor.cli", "run", experiment_id, "--out", "run",
             "--set", "trials=200", "--no-progress"],
            cwd=tmp_path, stderr=subprocess.PIPE, text=True)
        try:
            said = again.stderr.readline()  # the first thing it says
        finally:
            again.kill()
            again.wait(timeout=60)
        assert f"resuming at trial {len(logged) + 1} of 200" in said, said


def test_ctrl_c_in_walknet_compare_keeps_and_measures_the_arms_that_walked(tmp_path):
    # Stopped once the first arm has walked a second (a first run compiles before that).
    _, progress, rest, code = interrupt_once_simulating(
        tmp_path, "walknet-compare-v1", "--out", "run", "--set", "duration=300",
        "--set", "warmup_s=0.5", marker=lambda line: (
            match := re.search(r": ([0-9.]+) / 1200.0 s simulated", line)) is not None
        and float(match.group(1)) >= 1.0)
    assert "/ 1200.0 s simulated" in progress  # four arms of 300 s, one after the other
    assert_one_interrupted_line(rest, code, "walknet-compare-v1")
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["interrupted"] is True
    # Stopped in the first arm: it is measured over what it walked; no later arm started.
    first = metrics["arms"]["rules_off"]
    assert 0 < first["sim_seconds"] < 300 and first["speed_bl_per_s"] > 0
    assert [metrics["arms"][arm] for arm in ("rules_on", "attitude_off", "attitude_on")] \
        == [None, None, None]
    assert metrics["tcs_rules_off"] == first["tcs"] and metrics["tcs_rules_on"] is None
    assert metrics["rms_roll_reduction"] is None
    assert (tmp_path / "run" / "rules_off_events.json").exists()
    assert not (tmp_path / "run" / "rules_comparison.png").exists()  # it needs both arms


@pytest.mark.parametrize("experiment_id", ["hexapod-cpg-v1", "sns-walk-v1"])
def test_ctrl_c_exits_130_in_one_line_and_keeps_what_was_recorded(tmp_path, experiment_id):
    _, progress, rest, code = interrupt_once_simulating(
        tmp_path, experiment_id, "--out", "run", "--set", "duration=600", "--set", "warmup_s=0")
    assert progress.startswith(f"{experiment_id}: ") and "/ 600.0 s simulated" in progress
    assert_one_interrupted_line(rest, code, experiment_id)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["unstable"] is None
    assert 0 < metrics["sim_seconds"] < 600
    with np.load(tmp_path / "run" / "timeseries.npz") as series:
        assert series["time"][-1] == pytest.approx(metrics["sim_seconds"])
    # Measured over what was recorded: the walk went forward.
    assert metrics["speed_m_per_s"] > 0


def test_ctrl_c_in_walknets_learning_walk_keeps_and_measures_that_walk(tmp_path):
    """Stopped in the real-sensor walk the virtual sensors learn from: that walk is written
    and measured, the metrics say where the run was stopped, and nothing was learned."""
    before, progress, rest, code = interrupt_once_simulating(
        tmp_path, "walknet-v1", "--out", "run", "--set", "sensors=virtual",
        "--set", "learn_s=600", "--set", "duration=2", "--set", "warmup_s=0.5")
    # The learning walk is named as it starts, and the progress line comes in it.
    assert any("on the real sensors, for the virtual sensors to learn from" in line
               for line in before), before
    assert "/ 602.0 s simulated" in progress
    assert_one_interrupted_line(rest, code, "walknet-v1")
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["interrupted_in"] == "learning_walk"
    assert metrics["unstable"] is None and metrics["virtual_sensors"] is None
    assert 0 < metrics["sim_seconds"] < 600
    with np.load(tmp_path / "run" / "timeseries.npz") as series:
        assert series["time"][-1] == pytest.approx(metrics["sim_seconds"])
    events = json.loads((tmp_path / "run" / "events.json").read_text())
    # The networks' events up to the stop (a step stopped after its control, before its
    # physics, has logged its events at the end of that control step: one 1 ms step on,
    # give or take the rounding of the times).
    assert events and max(t for t, _, _ in events) <= metrics["sim_seconds"] + 1e-3 + 1e-9
    assert metrics["speed_bl_per_s"] > 0  # the real-sensor walk went forward


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_progress_off_a_terminal_is_a_line_every_few_seconds(monkeypatch, capsys):
    from locomotor.experiments import output

    clock = FakeClock()
    monkeypatch.setattr(output.time, "monotonic", clock)
    with output.ProgressBar(10_000, step_s=1e-3, label="hexapod-cpg-v1") as bar:
        for _ in range(100):  # 100 updates of 100 steps, 0.25 s of wall time each
            clock.now += 0.25
            bar.update(100)
    lines = capsys.readouterr().err.splitlines()
    # Quiet for the first 2 s, then a line every 4 s (a user sees one at least every 5 s),
    # and the end.
    assert output.ProgressBar.LINE_EVERY_S < 5
    assert lines == [f"hexapod-cpg-v1: {done:.1f} / 10.0 s simulated ({10 * done:.0f}%)"
                     for done in (0.8, 2.4, 4.0, 5.6, 7.2, 8.8, 10.0)]


def test_progress_without_seconds_counts_units_and_a_short_run_is_quiet(monkeypatch, capsys):
    from locomotor.experiments import output

    clock = FakeClock()
    monkeypatch.setattr(output.time, "monotonic", clock)
    with output.ProgressBar(40, unit="trial") as bar:
        clock.now += 3.0
        bar.update(10)
    assert capsys.readouterr().err.splitlines() == ["10 / 40 trials (25%)"]
    with output.ProgressBar(40, unit="trial") as bar:
        clock.now += 1.0
        bar.update(40)
    assert capsys.readouterr().err == ""


def test_progress_on_a_terminal_is_a_bar(monkeypatch):
    from locomotor.experiments import output

    monkeypatch.setattr(output.sys.stderr, "isatty", lambda: True)
    with output.ProgressBar(100) as bar:
        assert bar._bar is not None and not bar._lines
    with output.ProgressBar(100, enabled=False) as bar:
        assert bar._bar is None and not bar._lines


def test_an_empty_out_is_refused_not_taken_for_the_current_folder(tmp_path):
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "", *QUICK)
    assert code == 2
    assert "--out" in error_line(stderr) and "expected a folder path" in stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("experiment_id, minimum", [("hexapod-cpg-v1", "0.002"),
                                                    ("sns-walk-v1", "0.02"),
                                                    ("walknet-v1", "0.002")])
def test_a_duration_shorter_than_a_recording_interval_is_refused(tmp_path, experiment_id,
                                                                 minimum):
    code, _, stderr = locomotor(tmp_path, "run", experiment_id, "--out", "run", "--set",
                                "duration=1e-9", "--set", "warmup_s=0", "--no-progress")
    assert code == 2
    line = error_line(stderr)
    assert "duration = 1e-09" in line and f">= {minimum}" in line and "record_dt" in line
    assert not (tmp_path / "run").exists()


def test_a_recording_too_large_for_the_memory_is_refused_up_front(tmp_path):
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run", "--set",
                                "duration=1e6", "--no-progress")
    assert code == 2
    line = error_line(stderr)
    assert "duration = 1000000.0" in line and "would need 346 GiB" in line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("settings, name", [
    (["duration=1e6"], "duration"),
    (["sensors=virtual", "learn_s=1e6"], "learn_s"),  # the walk the virtual sensors learn from
])
def test_a_walknet_recording_too_large_for_the_memory_is_refused_up_front(tmp_path, settings,
                                                                          name):
    sets = [arg for setting in settings for arg in ("--set", setting)]
    code, _, stderr = locomotor(tmp_path, "run", "walknet-v1", "--out", "run", *sets,
                                "--no-progress")
    assert code == 2
    line = error_line(stderr)
    # 1e6 s at record_dt = 2 ms: 5e8 samples, refused before anything is allocated.
    assert f"{name} = 1000000.0" in line and "500000001 samples" in line
    assert "would need 323 GiB" in line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("setting", ["coupling=1e12", "period_s=1e-6"])
def test_a_cpg_that_cannot_be_integrated_is_refused_by_name_before_anything_is_written(
        tmp_path, setting):
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", "run", "--set",
                                setting, *QUICK)
    assert code == 2
    line = error_line(stderr)
    name, value = setting.split("=")
    assert f"{name} = {float(value)!r}" in line and "diverges" in line and "expected" in line
    assert not (tmp_path / "run").exists()


def test_a_cpg_at_the_edge_of_its_range_still_runs():
    # The check refuses divergence only: a strong coupling that integrates is accepted.
    config = hexapod_cpg.HexapodCpgConfig(walker=CpgMotorParams(coupling=5.0), duration=0.3,
                                          warmup_s=0.1)
    hexapod_cpg.check_cpg_stays_finite(hexapod_cpg.prepare(config), seed=0)


@pytest.mark.parametrize("out", ["/proc/locomotor-test/run", "/sys/locomotor-test"])
def test_an_out_that_cannot_be_created_is_refused_in_one_line(tmp_path, out):
    code, _, stderr = locomotor(tmp_path, "run", "hexapod-cpg-v1", "--out", out, *QUICK)
    assert code == 2
    line = error_line(stderr)
    assert f"--out {out}: cannot be written" in line and "expected a folder" in line
    assert list(tmp_path.iterdir()) == []


class FakeTerminal:
    """A text stream that says it is a terminal, and the screen its output would leave.

    The screen knows what a progress bar uses: a carriage return goes back to the start of
    the line, which is then written over; a newline starts the next line.
    """

    def __init__(self):
        self.written = []

    def write(self, text):
        self.written.append(text)
        return len(text)

    def flush(self):
        pass

    def isatty(self):
        return True

    def screen(self):
        lines, column = [[]], 0
        for char in "".join(self.written):
            assert char != "\x1b", "no cursor moves expected of a bar at position 0"
            if char == "\r":
                column = 0
            elif char == "\n":
                lines.append([])
                column = 0
            else:
                line = lines[-1]
                line[column:column + 1] = [char]
                column += 1
        return ["".join(line).rstrip() for line in lines]


def test_a_compilation_announced_under_a_bar_gets_a_line_of_its_own():
    """A kernel compiled while a tqdm bar shows on the terminal: its announcement is a whole
    line of the screen, and the bar is drawn again below it, intact."""
    import numba
    from tqdm import tqdm

    from locomotor.sim.jit import compiles_announced

    terminal = FakeTerminal()

    @numba.njit(cache=False)  # compiled here, for this test: never found in a cache
    def twice(x):
        return 2 * x

    bar = tqdm(total=10, file=terminal, ncols=60, leave=False, mininterval=0, miniters=1,
               bar_format="{desc} {n}/{total}", desc="walking")
    try:
        bar.update(3)
        with compiles_announced(terminal):
            assert twice(21) == 42
        bar.update(1)
        screen = terminal.screen()
    finally:
        bar.close()
    announced = [line for line in screen if "compiling the kernels of" in line]
    assert len(announced) == 1 and announced[0].startswith("locomotor: compiling"), screen
    # The whole announcement on its line (the first of a process also says why it happens).
    assert announced[0].endswith("..."), screen
    assert screen[-1] == "walking 4/10", screen  # the bar, below the line, not overwritten


@pytest.mark.parametrize("quiet_first", [False, True])
def test_a_stage_is_named_at_its_start_or_only_once_it_lasts(monkeypatch, capsys, quiet_first):
    import time

    from locomotor.experiments import output
    from locomotor.sim import jit

    monkeypatch.setattr(jit, "BEAT_S", 0.05)
    with output.watch_run(label="walknet-compare-v1", progress=True):
        with output.stage("building the four arms", quiet_first=quiet_first):
            time.sleep(0.3)
        with output.stage("quick", quiet_first=quiet_first):
            pass
    lines = capsys.readouterr().err.splitlines()
    named = "walknet-compare-v1: building the four arms"
    # The start line, unless quiet; then a line every beat while the stage lasts.
    assert (lines[0] == named) is not quiet_first
    beats = [line for line in lines if line.startswith(f"{named} (") and line.endswith(" s)")]
    assert len(beats) >= 3
    # A quick quiet stage (a refusal found in it is the command's one line) says nothing.
    assert ("walknet-compare-v1: quick" in lines) is not quiet_first


def test_show_prints_every_key_with_its_value_unit_range_and_meaning(capsys):
    from locomotor.experiments.config import config_keys, to_jsonable
    from locomotor.experiments.registry import get

    code, out, _ = run_cli(capsys, "show", "sns-walk-v1")
    assert code == 0
    lines = out.splitlines()
    config = get("sns-walk-v1").default_config
    assert [line.split()[0] for line in lines] == config_keys(config)
    neural = next(line for line in lines if line.startswith("walker.neural_dt_ms "))
    assert "2.0" in neural and "a finite number > 0 ms; Neural step, ms." in neural
    code, out, _ = run_cli(capsys, "show", "sns-walk-v1", "--json")
    assert code == 0 and json.loads(out) == to_jsonable(config)


def test_a_runs_config_json_runs_it_again_bit_for_bit(tmp_path, capsys):
    first, again, other = tmp_path / "first", tmp_path / "again", tmp_path / "other"
    code, _, err = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(first), "--seed", "4",
                           "--set", "duration=0.6", "--set", "warmup_s=0.2",
                           "--set", "gait=tetrapod", "--no-progress")
    assert code == 0, err
    # The file's config and seed, with nothing else said.
    code, _, err = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(again), "--config",
                           str(first / "config.json"), "--no-progress")
    assert code == 0, err
    ran, rerun = (json.loads((folder / "metrics.json").read_text()) for folder in (first, again))
    assert {k: v for k, v in ran.items() if k not in WALL_CLOCK_KEYS} == \
        {k: v for k, v in rerun.items() if k not in WALL_CLOCK_KEYS}
    assert json.loads((again / "config.json").read_text()) == \
        json.loads((first / "config.json").read_text())
    # --seed and --set apply on top of the file.
    code, _, err = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(other), "--config",
                           str(first / "config.json"), "--seed", "5", "--set", "duration=0.5",
                           "--no-progress")
    assert code == 0, err
    written = json.loads((other / "config.json").read_text())
    assert written["seed"] == 5 and written["config"]["duration"] == 0.5
    assert written["config"]["walker"]["gait"] == "tetrapod"


@pytest.mark.parametrize(("text", "message"), [
    ("{broken", "expected a JSON config"),
    ('{"config": {"walker": {"gait": "gallop"}}, "seed": 0}',
     "gait = 'gallop': expected one of ['tripod', 'tetrapod', 'wave']"),
    ('{"config": {"speed": 1}, "seed": 0}', "speed: HexapodCpgConfig has no key 'speed'"),
])
def test_a_bad_config_file_is_one_line_naming_it_and_nothing_is_written(tmp_path, capsys,
                                                                       text, message):
    path = tmp_path / "config.json"
    path.write_text(text)
    code, _, err = run_cli(capsys, "run", "hexapod-cpg-v1", "--out", str(tmp_path / "run"),
                           "--config", str(path))
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert f"--config {path}: " in err and message in err
    assert not (tmp_path / "run").exists()
