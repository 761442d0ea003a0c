"""Run-time helpers shared by experiments: the run's folder, progress bar, optional video.

A run's folder is made by :func:`start_run` once every check has passed. A caller that
wants to know whether a run got that far (the command tells bad input from a failed run
by it) runs it inside :func:`watch_run`. :func:`check_out_dir` refuses a folder that
cannot take a run, or that holds an earlier run's files, before any work.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Collection, Iterator
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import mujoco

from locomotor.experiments.config import ConfigError
from locomotor.sim.jit import compile_seconds, heartbeat, write_line
from locomotor.sim.loop import interrupted
from locomotor.sim.video import VideoRecorder, VideoUnavailable

# Files by which a folder is recognised as holding a run: every run writes both.
RUN_MARKERS = ("config.json", "metrics.json")


@dataclass
class RunWatch:
    """What the caller of a run learns of its start.

    Attributes:
        before_start: Called by :func:`start_run` just before it makes the folder (to
            remove an earlier run's files once the new run's checks have passed), or None.
        folder: The run's folder once :func:`start_run` made it; None while the run has
            not started, so nothing of it is written.
        label: What progress lines name the run by (the experiment id), or None.
        compiled_before: The process's numba compile seconds when the watch began.
        progress: Whether :func:`stage` lines are shown (the command's progress).
    """

    before_start: Callable[[], None] | None = None
    folder: Path | None = None
    label: str | None = None
    compiled_before: float = field(default_factory=compile_seconds)
    progress: bool = False


_WATCH: ContextVar[RunWatch | None] = ContextVar("locomotor_run_watch", default=None)


@contextlib.contextmanager
def watch_run(before_start: Callable[[], None] | None = None,
              label: str | None = None, progress: bool = False) -> Iterator[RunWatch]:
    """Within the block, :func:`start_run` reports to the watch it yields.

    Args:
        before_start: See :attr:`RunWatch.before_start`.
        label: See :attr:`RunWatch.label`.
        progress: See :attr:`RunWatch.progress`.
    """
    watch = RunWatch(before_start, label=label, progress=progress)
    token = _WATCH.set(watch)
    try:
        yield watch
    finally:
        _WATCH.reset(token)


class ProgressBar:
    """Progress of a run on stderr, once it has taken a couple of seconds.

    On a terminal it is a tqdm bar. Elsewhere (a pipe, a log file) it is a line every
    :attr:`LINE_EVERY_S` seconds, e.g. ``hexapod-cpg-v1: 3.2 / 10.0 s simulated (32%)``,
    so that a long run in a log is seen to advance.

    Args:
        total: Units of the whole run.
        enabled: False shows nothing.
        unit: Name of a unit (tqdm's ``unit``, and the lines' without ``step_s``).
        step_s: Simulated seconds per unit: the lines then count simulated seconds.
        label: What the lines name the run by; None takes the :func:`watch_run` label.
    """

    DELAY_S = 2.0
    """Seconds before anything is shown: a short run stays quiet."""

    LINE_EVERY_S = 4.0
    """Seconds between lines off a terminal (a user sees one at least every 5 s)."""

    def __init__(self, total: int, enabled: bool = True, unit: str = "step",
                 step_s: float | None = None, label: str | None = None) -> None:
        self._bar = None
        self._lines = False
        self.total, self.count, self.unit, self.step_s = total, 0, unit, step_s
        watch = _WATCH.get()
        self.label = label if label is not None else (watch.label if watch else None)
        if not enabled:
            return
        if sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, delay=self.DELAY_S, file=sys.stderr,
                             leave=False, dynamic_ncols=True)
        else:
            self._lines = True
            self._next_line = time.monotonic() + self.DELAY_S
            self._printed: str | None = None  # the last line

    def update(self, count: int) -> None:
        """Advance by ``count`` units."""
        if self._bar is not None:
            self._bar.update(count)
        elif self._lines:
            self.count += count
            now = time.monotonic()
            if now >= self._next_line:
                self._next_line = now + self.LINE_EVERY_S
                self._print_line()

    def line(self) -> str:
        """The progress line for what was done so far."""
        done = min(self.count, self.total)
        share = f"{100 * done / self.total:.0f}%" if self.total else "100%"
        if self.step_s is not None:
            text = (f"{done * self.step_s:.1f} / {self.total * self.step_s:.1f} s simulated "
                    f"({share})")
        else:
            text = f"{done} / {self.total} {self.unit}s ({share})"
        return f"{self.label}: {text}" if self.label else text

    def _print_line(self) -> None:
        self._printed = self.line()
        print(self._printed, file=sys.stderr, flush=True)

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.close()
        elif (self._lines and self._printed not in (None, self.line()) and kind is None
              and not interrupted()):
            self._print_line()  # a log that showed progress also shows the end


@contextlib.contextmanager
def stage(text: str, quiet_first: bool = False) -> Iterator[None]:
    """Name on stderr a stage of seconds without progress of its own (plots, video) while it runs.

    The line comes at the start, and again every :data:`~locomotor.sim.jit.BEAT_S`
    seconds while the stage lasts, so that the command is never silent for long. Shown
    only inside a :func:`watch_run` with progress on (a library call stays quiet), and
    not after Ctrl-C: an interrupted run ends with the one line that says so.

    Args:
        text: What the stage does.
        quiet_first: No line at the start, only the later ones: for a stage that checks
            input (a refusal is then its one line) and is quick unless the machine is slow.
    """
    watch = _WATCH.get()
    if watch is None or not watch.progress or interrupted():
        yield
        return
    prefix = f"{watch.label}: " if watch.label else ""
    if not quiet_first:
        write_line(sys.stderr, f"{prefix}{text}")
    with heartbeat(sys.stderr, lambda elapsed: f"{prefix}{text} ({elapsed:.0f} s)"):
        yield


def say(text: str) -> None:
    """Name on stderr, in one line, the stage a run enters (one with progress of its own).

    Shown, like :func:`stage`, only inside a :func:`watch_run` with progress on, and not
    after Ctrl-C; the line passes a progress bar shown on a terminal without breaking it.
    """
    watch = _WATCH.get()
    if watch is None or not watch.progress or interrupted():
        return
    prefix = f"{watch.label}: " if watch.label else ""
    write_line(sys.stderr, f"{prefix}{text}")


def attach_video(
    model: mujoco.MjModel, fps: float, wanted: bool, full: bool = False
) -> tuple[VideoRecorder | None, Callable[[mujoco.MjData], None] | None, list[str]]:
    """A video recorder and its per-sample hook, or None and a note saying why not.

    Args:
        model: Compiled model.
        fps: Frames per simulated second.
        wanted: False records nothing.
        full: Shadows and reflections (``--video-full``); see :class:`VideoRecorder`.

    Returns:
        ``(recorder, on_sample, notes)``; without a GL backend the recorder is
        None and the note says how to get one, and the run goes on without it.
    """
    if not wanted:
        return None, None, []
    try:
        recorder = VideoRecorder(model, fps, full=full)
    except VideoUnavailable as error:
        message = f"video not written: {error}"
        print(f"locomotor: {message}", file=sys.stderr)
        return None, None, [message]
    return recorder, recorder.maybe_capture, []


def finish_run(
    out_dir: Path, metrics: dict, video: VideoRecorder | None, notes: list[str]
) -> dict:
    """Write ``video.mp4`` (when recorded) and ``metrics.json`` (with the notes); the metrics.

    ``metrics["interrupted"]`` says whether Ctrl-C stopped the run (see
    :func:`~locomotor.sim.loop.keep_on_interrupt`): its metrics are then those of the
    part that was recorded. ``metrics["compile_seconds"]``, unless the run set it, is the
    numba compile time since the :func:`watch_run` around the run began (without one,
    since the process began): ``wall_seconds`` and ``real_time_factor`` leave it out.
    """
    write_video(out_dir, video)
    ending = run_ending(notes)
    metrics.setdefault("compile_seconds", ending.pop("compile_seconds"))
    metrics.update(ending)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    return metrics


def write_video(out_dir: Path, video: VideoRecorder | None) -> None:
    """Write ``video.mp4`` into ``out_dir`` when a video was recorded, and close it."""
    if video is not None:
        with stage(f"writing video.mp4 ({len(video.frames)} frames)"):
            video.write(out_dir / "video.mp4")
        video.close()


def run_ending(notes: list[str]) -> dict[str, object]:
    """The keys a run's metrics end with, as :func:`finish_run` sets them.

    ``compile_seconds``: numba compile time since the :func:`watch_run` around the run
    began (without one, since the process began); ``interrupted``: whether Ctrl-C stopped
    the run; ``notes``: ``notes``.
    """
    watch = _WATCH.get()
    compiled = compile_seconds() - (watch.compiled_before if watch is not None else 0.0)
    return {"compile_seconds": compiled, "interrupted": interrupted(), "notes": notes}


def start_run(out_dir: Path | str, config: object, seed: int) -> Path:
    """Create the run's folder and write ``config.json`` (the config and seed); the folder.

    Called only once every check has passed, so that bad input writes nothing; a
    :func:`watch_run` around the run learns that it started here.
    """
    from locomotor.experiments.config import to_jsonable

    folder = Path(out_dir)
    watch = _WATCH.get()
    if watch is not None and watch.before_start is not None:
        clear, watch.before_start = watch.before_start, None  # once: not on a nested start
        clear()
    folder.mkdir(parents=True, exist_ok=True)
    if watch is not None:
        watch.folder = folder
    (folder / "config.json").write_text(
        json.dumps({"config": to_jsonable(config), "seed": seed}, indent=2) + "\n"
    )
    return folder


def check_out_dir(folder: Path, overwrite: bool, outputs: Collection[str],
                  resumes_from: str | None = None) -> list[Path]:
    """Refuse an output folder that cannot take a run; the earlier run's files to remove.

    The messages name the command's ``--out`` and ``--overwrite``.

    Args:
        folder: The run's output folder (it need not exist).
        overwrite: Whether an earlier run's files in it are to be replaced.
        outputs: Patterns of every file a run may write (relative paths, wildcards in the
            file name only).
        resumes_from: The log the experiment continues from, or None: a folder holding
            it is the experiment's to resume, not an earlier run to refuse.

    Returns:
        With ``overwrite``, the files of the earlier run in ``folder``; otherwise empty.

    Raises:
        ConfigError: ``folder`` is a file or lies under one; it, or the folder it would
            be made in, cannot be written; it holds an earlier run
            (``config.json`` or ``metrics.json``) and ``overwrite`` is off; or, with
            ``overwrite``, it holds something that no run writes.
    """
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"--out {folder}: is a file; expected a folder for the run's files")
    if not folder.exists():
        for ancestor in folder.parents:
            if ancestor.exists():
                if not ancestor.is_dir():
                    raise ConfigError(f"--out {folder}: lies under the file {ancestor}; "
                                      "expected a folder path")
                _check_writable(folder, ancestor)
                break
        return []
    _check_writable(folder, folder)
    present = [name for name in RUN_MARKERS if (folder / name).exists()]
    if not present:
        return []  # not a run's folder: the run writes beside what is there
    if not overwrite:
        if resumes_from is not None and (folder / resumes_from).exists():
            return []
        raise ConfigError(
            f"--out {folder}: holds an earlier run ({', '.join(present)}); expected a new "
            "folder, or --overwrite to replace that run's files"
        )
    ours, foreign = _sort_entries(folder, Path(), outputs)
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise ConfigError(
            f"--out {folder}: holds {foreign[0].as_posix()}{more}, which no run writes; "
            "--overwrite removes only a run's files: move it, or choose another folder"
        )
    return [folder / path for path in ours]


def _check_writable(folder: Path, existing: Path) -> None:
    """Refuse ``folder`` when ``existing`` (it, or its nearest existing parent) takes no files.

    A folder made and removed at once tells, where permission bits do not (a read-only
    file system, a pseudo file system such as /proc, a user allowed anything).
    """
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".locomotor-check-", dir=existing))
    except OSError as error:
        where = "" if existing == folder else f" in {existing}"
        raise ConfigError(f"--out {folder}: cannot be written{where} ({error.strerror}); "
                          "expected a folder that can be created and written") from None


def _sort_entries(folder: Path, relative: Path,
                  outputs: Collection[str]) -> tuple[list[Path], list[Path]]:
    """The files under ``folder / relative`` that a run writes, and the other entries."""
    ours: list[Path] = []
    foreign: list[Path] = []
    with os.scandir(folder / relative) as entries:
        for entry in sorted(entries, key=lambda e: e.name):
            path = relative / entry.name
            name = path.as_posix()
            if entry.is_dir(follow_symlinks=False):
                if any(pattern.startswith(name + "/") for pattern in outputs):
                    inner_ours, inner_foreign = _sort_entries(folder, path, outputs)
                    ours += inner_ours
                    foreign += inner_foreign
                else:
                    foreign.append(path)
            elif any(fnmatch.fnmatchcase(name, pattern) for pattern in outputs):
                ours.append(path)
            else:
                foreign.append(path)
    return ours, foreign


def remove_files(folder: Path, files: Collection[Path]) -> None:
    """Delete ``files`` (from :func:`check_out_dir`) and the subfolders of ``folder`` left empty."""
    for path in files:
        path.unlink(missing_ok=True)
    emptied = {parent for path in files for parent in path.parents
               if parent != folder and folder in parent.parents}
    for parent in sorted(emptied, key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):  # not empty: it keeps what is left
            parent.rmdir()
