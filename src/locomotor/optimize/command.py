"""``locomotor optimize``: run, resume or look at a study."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from locomotor.optimize.study import StudyError

EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 2, 4, 130


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``optimize`` subcommand to the command's subparsers."""
    optimize = commands.add_parser(
        "optimize", help="run a study (vary config keys, optimise metrics), resume a stopped "
                         "one with the same command, or show one's --status")
    optimize.add_argument("study", nargs="?", type=Path, help="the study file (TOML)")
    optimize.add_argument("--out", type=Path, default=None,
                          help="the study's folder (default runs/STUDY-NAME); a stopped "
                               "study resumes from its store there")
    optimize.add_argument("--workers", type=int, default=None,
                          help="local worker processes (default: all cores), or the Dask "
                               "local cluster's workers")
    optimize.add_argument("--backend", choices=("local", "dask"), default="local",
                          help="local process pool, or a Dask distributed cluster")
    optimize.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                          help="with --backend dask: the scheduler's address (default: a "
                               "local cluster)")
    optimize.add_argument("--store", default=None, metavar="URL",
                          help="keep the evaluations in this database (postgresql://USER@HOST"
                               "/DB, shared between machines) instead of FOLDER/study.sqlite")
    optimize.add_argument("--status", type=Path, default=None, metavar="FOLDER",
                          help="print where the study in FOLDER stands, and exit")
    optimize.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    """Run the ``optimize`` subcommand; the exit status."""
    if args.status is not None:
        return _status(args.status, args.store)
    if args.study is None:
        return _fail("optimize: expected a study file, or --status FOLDER")
    from locomotor.optimize.binding import bind_study
    from locomotor.optimize.study import load_study

    try:
        bound = bind_study(load_study(args.study))
        _check_installed(bound.study.algorithm.name)
        folder = args.out if args.out is not None else Path("runs") / bound.study.name
        _check_folder(folder, bound, args.store)
        backend = _backend(args)
    except StudyError as error:
        return _fail(str(error))
    return _run(bound, folder, backend, args.store, progress=not args.no_progress)


def _check_installed(algorithm: str) -> None:
    import importlib.util

    package = "cma" if algorithm == "cmaes" else "pymoo"
    if importlib.util.find_spec(package) is None:
        raise StudyError(f"algorithm.name = {algorithm!r}: the {package!r} package is not "
                         "installed (pip install 'locomotor[optimize]')")


def _fail(message: str) -> int:
    print(f"locomotor: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _check_folder(folder: Path, bound, store_url: str | None) -> None:
    """Refuse an ``--out`` that is a file, holds other files, or another study."""
    from locomotor.optimize.engine import STUDY_FILE
    from locomotor.optimize.store import STORE_NAME, Store

    if folder.exists() and not folder.is_dir():
        raise StudyError(f"--out {folder}: is a file; expected a folder")
    marker = folder / (STUDY_FILE if store_url else STORE_NAME)
    if folder.is_dir() and any(folder.iterdir()) and not marker.exists():
        raise StudyError(f"--out {folder}: holds files but no study; choose an empty or new "
                         "folder")
    if (folder / STUDY_FILE).exists():
        recorded = json.loads((folder / STUDY_FILE).read_text())
        if recorded.get("fingerprint") != bound.study.fingerprint():
            name = recorded.get("study", {}).get("name", "unknown")
            raise StudyError(f"--out {folder}: holds the store of another study ({name}); "
                             "choose another folder, or remove it to start again")
    if not store_url and (folder / STORE_NAME).exists():
        Store.open(folder, bound.study, create=False).close()  # refuses another study's


def _backend(args: argparse.Namespace):
    from locomotor.optimize.backends import DaskBackend, LocalBackend, default_workers

    workers = args.workers if args.workers is not None else default_workers()
    if workers < 1:
        raise StudyError(f"--workers {workers}: expected an integer >= 1")
    if args.scheduler is not None and args.backend != "dask":
        raise StudyError("--scheduler: expected --backend dask with it")
    if args.backend == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise StudyError("--backend dask: the 'distributed' package is not installed "
                             "(pip install 'locomotor[optimize]')") from None
        return lambda: DaskBackend(args.scheduler, workers)
    return lambda: LocalBackend(workers)


def _run(bound, folder: Path, backend, store_url: str | None, progress: bool) -> int:
    from locomotor.optimize.engine import run_study
    from locomotor.optimize.outputs import write_outputs

    bar = _ProgressBar(bound) if progress else None
    try:
        result = run_study(bound, folder, backend, on_progress=bar.update if bar else None,
                           store_url=store_url)
    except KeyboardInterrupt:
        print(f"locomotor: interrupted; every finished evaluation is stored in {folder}: "
              "the same command resumes the study", file=sys.stderr)
        return EXIT_INTERRUPTED
    except StudyError as error:
        return _fail(str(error))
    finally:
        if bar is not None:
            bar.close()
    summary = write_outputs(bound, folder, store_url)
    rate = result.evaluated / result.wall_s if result.wall_s > 0 else 0.0
    print(f"{bound.study.name}: wrote {folder} " + json.dumps({
        "evaluated": result.evaluated, "reused": result.reused,
        "wall_s": round(result.wall_s, 1), "evals_per_s": round(rate, 3),
        "front": summary["front"], "feasible": summary["feasible"],
        "hypervolume_first": summary["hypervolume"][0] if summary["hypervolume"] else None,
        "hypervolume_last": summary["hypervolume"][-1] if summary["hypervolume"] else None}))
    return EXIT_OK


class _ProgressBar:
    """A tqdm bar over the study's evaluations: generation, rate and best objectives."""

    def __init__(self, bound) -> None:
        from tqdm import tqdm

        settings = bound.study.algorithm
        total = settings.generations * settings.pop_size * len(bound.study.evaluation_seeds)
        self._objectives = bound.study.objectives
        self._bar = tqdm(total=total, unit="eval", file=sys.stderr, dynamic_ncols=True)

    def update(self, progress) -> None:
        self._bar.n = progress.done
        best = ", ".join(f"{o.metric} {'-' if v is None else f'{v:.4g}'}"
                         for o, v in zip(self._objectives, progress.best, strict=True))
        self._bar.set_description(f"gen {progress.generation + 1}/{progress.generations}")
        self._bar.set_postfix_str(f"{progress.evals_per_s:.2f} eval/s, best {best}")

    def close(self) -> None:
        self._bar.close()


def _status(folder: Path, store_url: str | None) -> int:
    from locomotor.optimize.status import study_status

    try:
        print(study_status(folder, store_url))
    except StudyError as error:
        return _fail(str(error))
    return EXIT_OK
