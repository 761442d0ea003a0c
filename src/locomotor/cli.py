"""The ``locomotor`` command: list and run registered experiments."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback
import typing
from pathlib import Path

# Nothing that imports MuJoCo: it must not be imported before the GL backend is chosen.
from locomotor.experiments.config import ConfigError

if typing.TYPE_CHECKING:
    from locomotor.experiments.registry import Experiment

# Exit statuses (documented in main's docstring and the README).
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3
EXIT_RUN_FAILED = 4
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a command stopped by Ctrl-C


def _select_gl_backend() -> None:
    """Pick EGL for headless rendering unless a backend was chosen or a display exists.

    MuJoCo reads MUJOCO_GL when it is first imported, so this runs before any
    part of the library that imports it (``import locomotor`` does it too).
    """
    from locomotor import select_gl_backend

    select_gl_backend()


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line like every other error of the command."""

    def error(self, message: str) -> typing.NoReturn:
        """Print ``message`` on one line and exit with the bad-input status."""
        self.exit(EXIT_BAD_INPUT, f"locomotor: error: {message} (see {self.prog} --help)\n")


def _folder(text: str) -> Path:
    """An ``--out`` value: a path; an empty one (which would mean the current folder) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"{text!r} is empty; expected a folder path (leave --out out for runs/ID)")
    return Path(text)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="locomotor", description="Neural locomotion control of simulated legged robots."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="list experiment ids with a one-line description")
    run = commands.add_parser("run", help="run an experiment")
    run.add_argument("id", help="experiment id, e.g. hexapod-cpg-v1 (see 'locomotor list')")
    run.add_argument("--out", type=_folder, default=None,
                     help="output folder (default runs/ID)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE", help="override a config key (repeatable)")
    run.add_argument("--seed", type=int, default=None, help="random seed, an integer >= 0 "
                     "(default: the --config file's, else 0)")
    run.add_argument("--config", type=Path, default=None, metavar="FILE.json",
                     help="start from this config (a run's config.json, or a config "
                          "object); --set overrides apply on top")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the files of an earlier run in --out (only those)")
    run.add_argument("--video", action="store_true",
                     help="also write video.mp4 (quick to render: no shadows or reflections)")
    run.add_argument("--video-full", action="store_true",
                     help="--video with shadows and reflections (about 5x slower to render)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--report", action="store_true",
                     help="also write report.html (the config, metrics, plots and video on "
                          "one page) and provenance.json (code version, machine, date, wall "
                          "time)")
    show = commands.add_parser(
        "show", help="print an experiment's default config: every key (as --set takes it), "
                     "its value, unit and range, and what it is")
    show.add_argument("id")
    show.add_argument("--json", action="store_true", help="the config as JSON instead")
    show.add_argument("--metrics", action="store_true",
                      help="the metrics it measures instead: key, unit, better direction "
                           "and what it is (what a study's objectives name)")
    from locomotor.optimize.command import add_parser
    from locomotor.reproduce.command import add_parser as add_reproduce_parser

    add_parser(commands)
    add_reproduce_parser(commands)
    return parser


# Long or redundant entries stay in metrics.json only.
_NOT_IN_SUMMARY = {"sim_seconds", "wall_seconds", "compile_seconds", "body_length_m",
                   "measured_from_s",
                   "step_period_s", "max_legs_in_swing", "seed", "interrupted"}


def _fail(message: str) -> int:
    print(f"locomotor: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def _recorded(folder: Path | None) -> str:
    """Where what a stopped run recorded is (``folder``: None if it had not started)."""
    if folder is None:
        return "nothing was written"
    return f"what was recorded until then is in {folder}"


def _run_failed(experiment_id: str, error: Exception, folder: Path | None) -> int:
    """Report a run that failed for another reason than its input: one line, status 4."""
    if os.environ.get("LOCOMOTOR_DEBUG", "") not in ("", "0"):
        traceback.print_exception(error, file=sys.stderr)
    print(f"locomotor: error: {experiment_id} failed ({_one_line(error)}); this is not an "
          f"input error; {_recorded(folder)} (LOCOMOTOR_DEBUG=1 shows the traceback)",
          file=sys.stderr)
    return EXIT_RUN_FAILED


def _unstable(message: str, folder: Path | None) -> int:
    print(f"locomotor: {message}; {_recorded(folder)}", file=sys.stderr)
    return EXIT_UNSTABLE


def _interrupted(experiment_id: str, at: float | None, folder: Path | None,
                 measured: bool) -> int:
    """Report a run stopped by Ctrl-C: one line, status 130."""
    when = f" at t = {at:.3f} s simulated" if at is not None else ""
    if measured:
        kept = (f"what was recorded until then is in {folder} (metrics.json measures it, "
                "with interrupted: true)")
    elif folder is None:
        kept = "nothing was written"
    else:  # stopped outside a walk, or a part after it refused to start: nothing measured
        kept = f"the run was not measured; {folder} keeps what had been written"
    print(f"locomotor: {experiment_id} interrupted{when}; {kept}", file=sys.stderr)
    return EXIT_INTERRUPTED


def _stopped(experiment_id: str, error: Exception, folder: Path | None) -> int:
    """The status and line of a run that raised ``error`` (``folder``: None if not started)."""
    from locomotor.sim.loop import SimulationUnstable

    if isinstance(error, ConfigError):
        if folder is None:
            return _fail(str(error))
        return _run_failed(experiment_id, error, folder)
    if isinstance(error, SimulationUnstable):  # raised where no recording is left to measure
        return _unstable(str(error), folder)
    return _run_failed(experiment_id, error, folder)  # any other failure: one line


def _now() -> str:
    from locomotor.reproduce.provenance import now

    return now()


def argv_line(args: argparse.Namespace) -> str:
    """The ``locomotor run`` command line of ``args``, as typed."""
    import shlex

    parts = ["locomotor", "run", args.id]
    if args.out is not None:
        parts += ["--out", str(args.out)]
    if args.seed is not None:
        parts += ["--seed", str(args.seed)]
    if args.config is not None:
        parts += ["--config", str(args.config)]
    parts += [flag for flag, on in (("--video", args.video), ("--video-full", args.video_full))
              if on]
    for setting in args.overrides:
        parts += ["--set", setting]
    return shlex.join(parts)


def _write_report(experiment_id: str, out_dir: Path, command: str, started: str,
                  wall_seconds: float, status: int) -> None:
    """``provenance.json`` and ``report.html`` of a finished run (``--report``)."""
    from locomotor.reproduce.pages import write_run_page
    from locomotor.reproduce.provenance import write_provenance

    write_provenance(out_dir, experiment_id, command, started, wall_seconds, status)
    write_run_page(out_dir)


def _check_seed(seed: int) -> None:
    if seed < 0:
        raise ConfigError(f"--seed {seed}: expected an integer >= 0 (the seed of every "
                          "random number the run draws)")


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status.

    Exit statuses:
        0: The run finished; its files are in ``--out``.
        2: Bad input (an unknown id or key, an ill-typed or out-of-range value or seed, an
            ``--out`` that is a file or holds an earlier run): one line naming it, found
            before anything was written.
        3: The simulation went unstable; the message names the time, and what was
            recorded until then is kept (``metrics.json`` names the instability, and what
            could not be measured is null).
        4: The run failed, and not for its input (the code, the system, a file it could
            not write): one line saying what failed and where what was recorded until
            then is, or that nothing was written (``LOCOMOTOR_DEBUG=1`` adds the
            traceback).
        130: Ctrl-C stopped the run: one line; a closed-loop walk stopped while it
            simulated writes what it recorded, measured, with ``interrupted: true`` in
            ``metrics.json``.
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:  # while the command starts, before a run could record anything
        print("locomotor: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `locomotor show ID | head`: the reader has all it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


def _main(argv: list[str] | None) -> int:
    _select_gl_backend()
    args = _parser().parse_args(argv)
    from locomotor.experiments.config import format_config_tree, to_jsonable
    from locomotor.experiments.registry import EntryPointError, get, specs

    if args.command == "optimize":
        from locomotor.optimize import command

        return command.main(args)
    if args.command == "reproduce":
        from locomotor.reproduce import command as reproduce

        return reproduce.main(args)
    if args.command == "list":  # from the registry's records: no experiment is imported
        for experiment_id, spec in specs().items():
            print(f"{experiment_id:24s} {spec.description}")
        return EXIT_OK
    try:
        experiment = get(args.id)
    except ConfigError as error:
        return _fail(str(error))
    except EntryPointError as error:  # the registration is broken, not the input
        return _run_failed(args.id, error, None)
    if args.command == "show":
        if args.metrics:
            return _show_metrics(experiment)
        if args.json:
            print(json.dumps(to_jsonable(experiment.default_config), indent=2))
        else:
            print(format_config_tree(experiment.default_config))
        return EXIT_OK
    return _run(experiment, args)


def _show_metrics(experiment: Experiment) -> int:
    """Print the keys of the experiment's metrics class, one a line."""
    if experiment.metrics is None:
        return _fail(f"{experiment.id} registers no metrics class")
    for entry in experiment.metrics.keys():
        unit = f" [{entry.unit}]" if entry.unit else ""
        better = f" ({entry.better} is better)" if entry.better else ""
        print(f"{entry.key}{unit}{better}: {entry.doc}")
    return EXIT_OK


def _run(experiment: Experiment, args: argparse.Namespace) -> int:
    """Check everything, run ``experiment`` and map what happened to the exit status."""
    from locomotor.experiments.config import apply_overrides, load_config_file
    from locomotor.experiments.output import check_out_dir, remove_files, watch_run
    from locomotor.experiments.registry import RunOptions, run_outputs
    from locomotor.sim.jit import compiles_announced
    from locomotor.sim.loop import keep_on_interrupt

    out_dir = args.out if args.out is not None else Path("runs") / experiment.id
    started, clock = _now(), time.monotonic()
    try:
        config, seed = experiment.default_config, None
        if args.config is not None:
            config, seed = load_config_file(args.config, type(config))
        seed = args.seed if args.seed is not None else (seed if seed is not None else 0)
        _check_seed(seed)
        config = apply_overrides(config, args.overrides, experiment.id)
        earlier = check_out_dir(out_dir, args.overwrite, run_outputs(), experiment.resumes_from)
        options = RunOptions(out_dir=out_dir, seed=seed, video=args.video or args.video_full,
                             video_full=args.video_full, progress=not args.no_progress)
    except ConfigError as error:
        return _fail(str(error))
    except Exception as error:  # a check that failed for another reason than the input
        return _run_failed(experiment.id, error, None)
    # An earlier run's files go once the new run's checks have passed, when it starts;
    # an experiment that resumes reads its folder before that, so they go first.
    clear_first = experiment.resumes_from is not None
    before_start = None if clear_first else lambda: remove_files(out_dir, earlier)
    watching = watch_run(before_start, label=experiment.id, progress=options.progress)
    # A first run compiles for tens of seconds: it says so, where progress is shown.
    announcing = compiles_announced(sys.stderr if options.progress else None)
    with watching as watch, keep_on_interrupt() as stop, announcing:
        try:
            if clear_first:
                remove_files(out_dir, earlier)
            metrics = experiment.run(config, options)
        except KeyboardInterrupt:  # outside a simulation, or a second Ctrl-C
            return _interrupted(experiment.id, stop.time, watch.folder, measured=False)
        except Exception as error:
            if stop.time is not None:  # what failed is what the interruption left
                return _interrupted(experiment.id, stop.time, watch.folder, measured=False)
            return _stopped(experiment.id, error, watch.folder)
    if stop.time is not None:
        return _interrupted(experiment.id, stop.time, out_dir, measured=True)
    status = EXIT_UNSTABLE if metrics.get("unstable") else EXIT_OK
    if args.report:
        _write_report(experiment.id, out_dir, argv_line(args), started,
                      time.monotonic() - clock, status)
    if metrics.get("unstable"):
        return _unstable(metrics["unstable"], out_dir)
    summary = {k: v for k, v in metrics.items()
               if isinstance(v, int | float | bool) and k not in _NOT_IN_SUMMARY}
    print(f"{experiment.id}: wrote {out_dir} {json.dumps(summary)}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
