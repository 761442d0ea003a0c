"""Make, or reuse, the runs a paper's rows need.

Each run goes into ``OUT/runs/PAPER-RUN/``, as ``locomotor run ... --report`` writes it, with
its console output in ``OUT/runs/PAPER-RUN.log``. A folder already holding the run is
reused when its ``config.json`` is the config the run would have now (the same ``--set``
values and seed resolved on today's defaults) and its ``provenance.json`` names the same
code (:func:`~locomotor.reproduce.provenance.code_hash`) and a finished run (with its
video where one is asked for); otherwise it is run again over it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from locomotor.reproduce.claims import RunSpec
from locomotor.reproduce.provenance import PROVENANCE_FILE, code_hash, read_json

MADE, REUSED, FAILED = "made", "reused", "failed"
_STATUS_OK, _STATUS_UNSTABLE = 0, 3  # ``locomotor run`` statuses that leave metrics
_STATUS_INTERRUPTED = 130


@dataclass(frozen=True)
class RunResult:
    """What one run gave.

    Attributes:
        spec: The run.
        folder: Its folder.
        outcome: :data:`MADE`, :data:`REUSED` or :data:`FAILED`.
        metrics: Its ``metrics.json`` (None when it failed).
        provenance: Its ``provenance.json`` (None when missing).
        message: Why it failed, or "".
    """

    spec: RunSpec
    folder: Path
    outcome: str
    metrics: dict[str, Any] | None
    provenance: dict[str, Any] | None
    message: str = ""


def run_folder(out: Path, paper: str, spec: RunSpec) -> Path:
    """The folder of ``spec``'s run in a report folder."""
    return out / "runs" / f"{paper}-{spec.name}"


def log_file(folder: Path) -> Path:
    """Where the run's console output goes (beside its folder: no run writes it)."""
    return folder.with_name(folder.name + ".log")


def expected_config(spec: RunSpec, quick: bool) -> dict[str, Any]:
    """The ``config.json`` a run of ``spec`` writes today."""
    from locomotor.experiments.config import apply_overrides, to_jsonable
    from locomotor.experiments.registry import get

    experiment = get(spec.experiment)
    config = apply_overrides(experiment.default_config, spec.settings(quick), spec.experiment)
    return json.loads(json.dumps({"config": to_jsonable(config), "seed": spec.seed}))


def reusable(folder: Path, spec: RunSpec, quick: bool) -> bool:
    """Whether ``folder`` holds a finished run of ``spec`` by today's code (module docstring)."""
    provenance = read_json(folder / PROVENANCE_FILE)
    if not isinstance(provenance, dict) or provenance.get("status") not in (_STATUS_OK,
                                                                            _STATUS_UNSTABLE):
        return False
    if provenance.get("code", {}).get("hash") != code_hash():
        return False
    if read_json(folder / "config.json") != expected_config(spec, quick):
        return False
    if spec.video and not (folder / "video.mp4").exists():
        return False
    return isinstance(read_json(folder / "metrics.json"), dict)


def arguments(spec: RunSpec, folder: Path, quick: bool) -> list[str]:
    """The ``locomotor`` arguments that make the run in ``folder``."""
    sets = [part for setting in spec.settings(quick) for part in ("--set", setting)]
    video = ["--video"] if spec.video else []
    return ["run", spec.experiment, "--out", str(folder), "--seed", str(spec.seed),
            "--no-progress", "--overwrite", "--report", *video, *sets]


def make_run(spec: RunSpec, folder: Path, quick: bool) -> RunResult:
    """Reuse the run in ``folder`` or make it, in a process of its own; what it gave.

    A process per run keeps one run's memory and failures from the next, and its log
    catches everything the run prints, the compiled code's too.
    """
    if reusable(folder, spec, quick):
        return RunResult(spec, folder, REUSED, read_json(folder / "metrics.json"),
                         read_json(folder / PROVENANCE_FILE))
    folder.parent.mkdir(parents=True, exist_ok=True)
    log = log_file(folder)
    started = time.monotonic()
    with open(log, "w") as stream:
        status = subprocess.run([sys.executable, "-m", "locomotor.cli",
                                 *arguments(spec, folder, quick)],
                                stdout=stream, stderr=subprocess.STDOUT, check=False).returncode
    if status == _STATUS_INTERRUPTED:  # Ctrl-C stops the whole reproduction, not one run
        raise KeyboardInterrupt
    wall = time.monotonic() - started
    metrics = read_json(folder / "metrics.json") if status in (_STATUS_OK,
                                                               _STATUS_UNSTABLE) else None
    provenance = read_json(folder / PROVENANCE_FILE)
    if metrics is None:
        last = log.read_text().strip().splitlines()[-1:] or ["no output"]
        return RunResult(spec, folder, FAILED, None, provenance,
                         f"exit status {status} after {wall:.0f} s: {last[0]}")
    return RunResult(spec, folder, MADE, metrics, provenance)


def make_runs(jobs: list[tuple[str, RunSpec]], out: Path, quick: bool,
              progress: bool = True) -> dict[tuple[str, str], RunResult]:
    """Make or reuse every ``(paper, run)`` of ``jobs``, with progress over them.

    On a terminal a tqdm bar counts the runs; elsewhere each run gets a line as it starts.

    Returns:
        Each run's result by ``(paper, run name)``.
    """
    results: dict[tuple[str, str], RunResult] = {}
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", file=sys.stderr, dynamic_ncols=True)
    try:
        for index, (paper, spec) in enumerate(jobs, start=1):
            label = f"{paper}: {spec.name} ({spec.experiment})"
            if bar is not None:
                bar.set_description(label)
            elif progress:
                print(f"reproduce: run {index} / {len(jobs)}, {label}", file=sys.stderr,
                      flush=True)
            result = make_run(spec, run_folder(out, paper, spec), quick)
            results[(paper, spec.name)] = result
            if progress and bar is None:
                wall = (result.provenance or {}).get("wall_seconds")
                said = f" ({wall:.0f} s)" if isinstance(wall, int | float) else ""
                print(f"reproduce: {label} {result.outcome}{said}"
                      + (f": {result.message}" if result.message else ""),
                      file=sys.stderr, flush=True)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return results
