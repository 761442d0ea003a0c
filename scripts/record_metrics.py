"""Record, or check, the metrics every registered experiment gives for seed 0.

A refactor must leave every experiment's metrics bit for bit as they were. This script
runs each registered experiment the way ``locomotor run`` does (its default config, the
``--set`` overrides below, seed 0) into a temporary folder and keeps what it wrote to
``metrics.json``, keyed by experiment id, in one JSON file that names the commit of the
code that produced it. ``tests/test_metrics_unchanged.py`` compares a fresh short run
against the short recording.

Usage, from the repository root (``PYTHONPATH=DIR/src`` records another checkout's code)::

    python scripts/record_metrics.py --out tests/data/metrics_seed0_short.json
    nice -n 10 python scripts/record_metrics.py --full --out tests/data/metrics_seed0_default.json
    python scripts/record_metrics.py --full --check tests/data/metrics_seed0_default.json

Short mode (the default) shortens each experiment to a few seconds; ``--full`` runs the
default configs (tens of minutes), each in its own process at a lowered priority. A
recording resumes: the ids already in ``--out`` are skipped (``--ids ID`` adds one).
``--check FILE`` runs the experiments of FILE again with FILE's overrides and exits with
status 1, listing every differing metric, if any differs.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SEED = 0

# Metrics that measure the machine, not the model: how long the run took on this computer
# and how much numba compiled first (zero once the kernels are cached). They differ
# between two runs of the same code, so they are not recorded or compared, at any depth.
TIMING_KEYS = frozenset({
    "wall_seconds",  # wall time of the loop or the run
    "wall_seconds_this_call",  # climb-learn-v1: wall time of this call of the campaign
    "real_time_factor",  # simulated seconds per wall-clock second
    "compile_seconds",  # numba compilation in this process
    "vision_ms_per_step",  # quadruped-hebbian-v1: wall time of rendering, flow and network
    "vision_real_time_factor",  # quadruped-hebbian-v1: control step over that time
    "update_ms",  # cat-obstacle-v1: wall time of one attention update
    "render_ms",  # cat-obstacle-v1: wall time of one depth capture
})

# Per experiment, the ``--set`` overrides of the short mode: the default config with its
# durations and counts cut so that the run takes seconds. Everything else stays default.
SHORT_OVERRIDES: dict[str, tuple[str, ...]] = {
    "cat-grounds-v1": ("duration=1.5", "warmup_s=0.5", "record_dt=0.02"),
    "cat-obstacle-trials-v1": ("trials=1", "trial.walk.duration=2.4", "drop_window_s=0.5,0.8"),
    "cat-obstacle-v1": ("walk.duration=1.2", "walk.warmup_s=0.3", "drop_time_s=0.6"),
    "cat-walk-v1": ("duration=2", "warmup_s=0.5"),
    "climb-learn-v1": ("trials=1", "max_events=3", "attempt_cycles=2", "memory_epochs=20"),
    "climb-stairs-v1": ("memory=builtin:0.9mm", "trials=1", "attempt_cycles=2"),
    "climb-test-v1": ("trials=1", "attempt_cycles=2"),
    "hexapod-cpg-step-v1": ("duration=2", "warmup_s=0.5"),
    "hexapod-cpg-v1": ("duration=2", "warmup_s=0.5"),
    "hopper-sweep-v1": ("f_low=2.35", "f_high=3.1", "f_step=0.75", "duration=37.5",
                        "lyapunov_s=10"),
    "hopper-qlearn-v1": ("trials=3",),
    "hopper-replay-v1": (),
    "mb-readout-v1": (),
    "quadruped-hebbian-v1": ("babble_s=2", "follow_s=0.5", "place_every_s=1"),
    "quadruped-turning-v1": ("duration=1.5", "settle_s=0.5", "A0_count=2", "dA_lat_count=2",
                             "dA_long_count=2", "B0_count=2", "dB_lat_count=2",
                             "dB_long_count=2", "dphi_lat_count=2", "dphi_long_count=2"),
    "sns-joint-response-v1": (),
    "sns-proprioception-v1": ("walk_s=3", "walk_warmup_s=1"),
    "sns-strain-filter-v1": (),
    "sns-walk-v1": ("duration=6", "warmup_s=2"),
    "walknet-compare-v1": ("duration=1", "warmup_s=0.5", "window_s=0.5"),
    "walknet-v1": ("duration=1", "warmup_s=0.5"),
}

# Per experiment, the overrides of the full mode: none, except where the default config
# cannot run (climb-stairs-v1 refuses to start without a memory; the shipped one is the
# memory its README command uses).
FULL_OVERRIDES: dict[str, tuple[str, ...]] = {
    "climb-stairs-v1": ("memory=builtin:0.9mm",),
}

_STATUS_OK, _STATUS_UNSTABLE = 0, 3  # ``locomotor run`` exit statuses that write metrics
_MAX_LISTED = 20  # differences listed per experiment


def registered_ids() -> list[str]:
    """The ids of every registered experiment, sorted."""
    from locomotor.experiments.registry import experiments

    return sorted(experiments())


def overrides_for(experiment_id: str, full: bool) -> tuple[str, ...]:
    """The ``--set`` overrides of ``experiment_id`` in the full or the short mode.

    Raises:
        KeyError: The short mode has no overrides for this id (a new experiment).
    """
    if full:
        return FULL_OVERRIDES.get(experiment_id, ())
    if experiment_id not in SHORT_OVERRIDES:
        raise KeyError(f"{experiment_id}: no short overrides in SHORT_OVERRIDES of "
                       f"{Path(__file__).name}; add a few that make it run in seconds")
    return SHORT_OVERRIDES[experiment_id]


def _command_line(experiment_id: str, overrides: Sequence[str], out_dir: Path) -> list[str]:
    """The ``locomotor`` arguments of one run with seed 0 and no progress bar."""
    sets = [part for setting in overrides for part in ("--set", setting)]
    return ["run", experiment_id, "--out", str(out_dir), "--seed", str(SEED),
            "--no-progress", *sets]


def _main_in_child(arguments: list[str]) -> int:
    """``locomotor`` in a fresh process that uses the same ``locomotor`` as this one."""
    import locomotor

    source = str(Path(locomotor.__file__).parent)
    code = ("import sys, locomotor, locomotor.cli\n"
            f"assert locomotor.__file__.startswith({source!r}), locomotor.__file__\n"
            "sys.exit(locomotor.cli.main(sys.argv[1:]))\n")
    return subprocess.run([sys.executable, "-c", code, *arguments], check=False).returncode


def run_metrics(experiment_id: str, overrides: Sequence[str], work_dir: Path,
                isolated: bool = False) -> dict[str, Any]:
    """Run one experiment as ``locomotor run`` does; what it wrote to ``metrics.json``.

    Args:
        experiment_id: A registered id.
        overrides: Its ``--set`` overrides, ``key=value``.
        work_dir: An existing folder; the run writes into ``work_dir/run``.
        isolated: Run it in a fresh process (else in this one).

    Raises:
        RuntimeError: The run exited with a status that writes no metrics.
    """
    out_dir = work_dir / "run"
    arguments = _command_line(experiment_id, overrides, out_dir)
    if isolated:
        status = _main_in_child(arguments)
    else:
        from locomotor.cli import main

        status = main(arguments)
    if status not in (_STATUS_OK, _STATUS_UNSTABLE):
        raise RuntimeError(f"locomotor {shlex.join(arguments)} exited with status {status}")
    return json.loads((out_dir / "metrics.json").read_text())


def without_timing(value: Any) -> Any:
    """``value`` with every key of :data:`TIMING_KEYS` left out, at any depth."""
    if isinstance(value, dict):
        return {k: without_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timing(v) for v in value]
    return value


def _same_scalar(recorded: Any, fresh: Any) -> bool:
    """Of the same JSON type (1 is not 1.0, nor True) and the same value, bit for bit.

    Floats are compared by their shortest repr, which names one double: NaN equals NaN
    and -0.0 differs from 0.0.
    """
    if type(recorded) is not type(fresh):
        return False
    if isinstance(recorded, float):
        return repr(recorded) == repr(fresh)
    return recorded == fresh


def differences(recorded: Any, fresh: Any, path: str = "") -> list[str]:
    """Every place where ``fresh`` differs from ``recorded``, timing keys left out.

    Dicts are compared key by key, lists item by item, numbers exactly.

    Returns:
        One line per difference, e.g. ``.tcs: recorded 0.89 (float), now 0.9 (float)``.
    """
    if isinstance(recorded, dict) and isinstance(fresh, dict):
        found = []
        for key in sorted(set(recorded) | set(fresh), key=str):
            if key in TIMING_KEYS:
                continue
            where = f"{path}.{key}"
            if key not in fresh:
                found.append(f"{where}: recorded, now missing")
            elif key not in recorded:
                found.append(f"{where}: not recorded, now {fresh[key]!r}")
            else:
                found.extend(differences(recorded[key], fresh[key], where))
        return found
    if isinstance(recorded, list) and isinstance(fresh, list):
        if len(recorded) != len(fresh):
            return [f"{path}: recorded {len(recorded)} items, now {len(fresh)}"]
        return [line for index, (r, f) in enumerate(zip(recorded, fresh, strict=True))
                for line in differences(r, f, f"{path}[{index}]")]
    if isinstance(recorded, dict | list) or isinstance(fresh, dict | list) \
            or not _same_scalar(recorded, fresh):
        return [f"{path or '.'}: recorded {recorded!r} ({type(recorded).__name__}), "
                f"now {fresh!r} ({type(fresh).__name__})"]
    return []


def _git(source: Path, *arguments: str) -> str:
    done = subprocess.run(["git", "-C", str(source), *arguments], capture_output=True,
                          text=True, check=True)
    return done.stdout


def code_version() -> dict[str, Any]:
    """Where the ``locomotor`` this process imports lives, its commit and its local edits."""
    import locomotor

    source = Path(locomotor.__file__).resolve().parent
    commit = _git(source, "rev-parse", "HEAD").strip()
    edited = _git(source, "status", "--porcelain", "--", ".").splitlines()
    return {"source": str(source), "commit": commit,
            "edited_files": sorted(line[3:] for line in edited)}


def _command(arguments: Sequence[str]) -> str:
    """The command that made a recording, as typed from the repository root."""
    path = os.environ.get("PYTHONPATH")
    prefix = f"PYTHONPATH={path} " if path else ""
    return f"{prefix}python scripts/record_metrics.py {shlex.join(arguments)}"


def write_recording(path: Path, recording: dict[str, Any]) -> None:
    """Write ``recording`` at once (a stopped run leaves the last complete file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    # json writes floats with repr, which reads back to the same double; NaN as NaN.
    partial.write_text(json.dumps(recording, indent=1, sort_keys=True) + "\n")
    os.replace(partial, path)


def _start(path: Path, full: bool, version: dict[str, Any], command: str) -> dict[str, Any]:
    """The recording to add to: the one in ``path`` if there is one (of the same mode).

    Raises:
        SystemExit: ``path`` holds a recording of the other mode.
    """
    mode = "full" if full else "short"
    if not path.exists():
        return {"commit": version["commit"], "source": version["source"],
                "edited_files": version["edited_files"], "command": command, "mode": mode,
                "seed": SEED, "excluded_keys": sorted(TIMING_KEYS), "experiments": {}}
    recording = json.loads(path.read_text())
    if recording["mode"] != mode:
        raise SystemExit(f"{path} holds a {recording['mode']} recording, not a {mode} one; "
                         "give another --out")
    return recording


def record(path: Path, full: bool, ids: Sequence[str], command: str) -> None:
    """Run the experiments ``ids`` and add their metrics to the recording in ``path``.

    The ids already in ``path`` are skipped (a stopped recording resumes). An entry made
    from another commit than the recording's names its own.

    Raises:
        SystemExit: The code has local edits: a recording must name the code it came from.
    """
    version = code_version()
    if version["edited_files"]:
        raise SystemExit(f"{version['source']} has local edits "
                         f"({', '.join(version['edited_files'][:5])}); record from a clean "
                         "checkout (PYTHONPATH=CHECKOUT/src)")
    print(f"recording {version['source']} at {version['commit']}", flush=True)
    recording = _start(path, full, version, command)
    for experiment_id in ids:
        if experiment_id in recording["experiments"]:
            print(f"{experiment_id}: already recorded, skipped", flush=True)
            continue
        overrides = overrides_for(experiment_id, full)
        started = time.monotonic()
        with tempfile.TemporaryDirectory(prefix="record-metrics-") as work_dir:
            metrics = run_metrics(experiment_id, overrides, Path(work_dir), isolated=full)
        wall = time.monotonic() - started
        entry = {"overrides": list(overrides), "metrics": without_timing(metrics),
                 "wall_seconds_recorded": round(wall, 1)}
        if version["commit"] != recording["commit"]:
            entry["commit"] = version["commit"]
        recording["experiments"][experiment_id] = entry
        write_recording(path, recording)
        print(f"{experiment_id}: recorded in {wall:.1f} s", flush=True)


def _check_one(recording: dict[str, Any], experiment_id: str, full: bool) -> list[str]:
    """How a fresh run of one experiment of ``recording`` differs from it."""
    if experiment_id not in recording["experiments"]:
        return [f"{experiment_id}: not in the recording"]
    entry = recording["experiments"][experiment_id]
    with tempfile.TemporaryDirectory(prefix="check-metrics-") as work_dir:
        try:
            fresh = run_metrics(experiment_id, entry["overrides"], Path(work_dir),
                                isolated=full)
        except RuntimeError as error:  # e.g. an override the config no longer takes
            return [str(error)]
    return differences(entry["metrics"], fresh)


def check(path: Path, full: bool, ids: Sequence[str] | None) -> int:
    """Run the experiments of the recording in ``path`` again; 0 if all agree, else 1."""
    recording = json.loads(path.read_text())
    if recording["mode"] != ("full" if full else "short"):
        raise SystemExit(f"{path} is a {recording['mode']} recording: "
                         f"{'leave out' if not full else 'give'} --full")
    failed = 0
    for experiment_id in sorted(set(registered_ids()) - set(recording["experiments"])):
        print(f"{experiment_id}: registered but not recorded in {path}", flush=True)
        failed += 1
    for experiment_id in ids or sorted(recording["experiments"]):
        found = _check_one(recording, experiment_id, full)
        print(f"{experiment_id}: {'same' if not found else f'DIFFERS ({len(found)})'}",
              flush=True)
        for line in found[:_MAX_LISTED]:
            print(f"    {line}", flush=True)
        failed += bool(found)
    return 1 if failed else 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--full", action="store_true",
                        help="the default configs (long; resumes), not the short ones")
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--out", type=Path, help="record into this JSON file")
    action.add_argument("--check", type=Path, help="compare a fresh run with this recording")
    parser.add_argument("--ids", nargs="+", metavar="ID",
                        help="only these experiments (default: every registered one)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; the exit status."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(arguments)
    if args.full and os.nice(0) < 10:
        os.nice(10 - os.nice(0))  # long runs on a shared machine yield to others
    if args.check is not None:
        return check(args.check, args.full, args.ids)
    record(args.out, args.full, args.ids or registered_ids(), _command(arguments))
    return 0


if __name__ == "__main__":
    sys.exit(main())
