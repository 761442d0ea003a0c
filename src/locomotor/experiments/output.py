"""Run-time helpers shared by experiments: progress bar and optional video."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import mujoco

from locomotor.sim.video import VideoRecorder, VideoUnavailable


class ProgressBar:
    """A tqdm bar on stderr that appears only once a run has taken a couple of seconds."""

    def __init__(self, total: int, enabled: bool = True, unit: str = "step") -> None:
        self._bar = None
        # Only on a terminal: in logs a bar is noise.
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, delay=2.0, file=sys.stderr,
                             leave=False, dynamic_ncols=True)

    def update(self, count: int) -> None:
        """Advance by ``count`` units."""
        if self._bar is not None:
            self._bar.update(count)

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.close()


def attach_video(
    model: mujoco.MjModel, fps: float, wanted: bool
) -> tuple[VideoRecorder | None, Callable[[mujoco.MjData], None] | None, list[str]]:
    """A video recorder and its per-sample hook, or None and a note saying why not.

    Returns:
        ``(recorder, on_sample, notes)``; without a GL backend the recorder is
        None and the note says how to get one, and the run goes on without it.
    """
    if not wanted:
        return None, None, []
    try:
        recorder = VideoRecorder(model, fps)
    except VideoUnavailable as error:
        message = f"video not written: {error}"
        print(f"locomotor: {message}", file=sys.stderr)
        return None, None, [message]
    return recorder, recorder.maybe_capture, []


def finish_run(
    out_dir: Path, metrics: dict, video: VideoRecorder | None, notes: list[str]
) -> dict:
    """Write ``video.mp4`` (when recorded) and ``metrics.json`` (with the notes); the metrics."""
    if video is not None:
        video.write(out_dir / "video.mp4")
        video.close()
    metrics["notes"] = notes
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    return metrics


def start_run(out_dir: Path | str, config: object, seed: int) -> Path:
    """Create the run's folder and write ``config.json`` (the config and seed); the folder.

    Called only once every check has passed, so that bad input writes nothing.
    """
    from locomotor.experiments.config import to_jsonable

    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.json").write_text(
        json.dumps({"config": to_jsonable(config), "seed": seed}, indent=2) + "\n"
    )
    return folder
