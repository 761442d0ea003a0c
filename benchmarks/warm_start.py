"""Seconds from process start to the first simulated step of every experiment, warm.

A newcomer's later runs should start simulating within 5 s: once the compiled kernels and
the set-up caches are on disk, what is left is importing, building the body and the
controller, and checking the config. Each experiment runs twice with a short config in a
child process (`locomotor run ...`); the first run fills the caches and is not timed. The
second is timed from the moment the child is started to its first ``mujoco.mj_step`` (or,
for the experiments without a body, to the call that starts their simulation).

Usage: python benchmarks/warm_start.py [--repeats 1] [--only ID ...]
Prints one JSON object: seconds per experiment, the slowest, and the goal.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_S = 5.0

# Short runs: enough to reach the first step; `hook` names the call that starts a run
# without a body (module:function), else the first mj_step counts.
RUNS: dict[str, dict] = {
    "hexapod-cpg-v1": {"set": ["duration=1.5", "warmup_s=0.5"]},
    "hexapod-cpg-step-v1": {"set": ["duration=1.5", "warmup_s=0.5"]},
    "walknet-v1": {"set": ["duration=1.5"]},
    "walknet-compare-v1": {"set": ["duration=1.5", "window_s=1"]},
    "sns-walk-v1": {"set": ["duration=2", "warmup_s=0"]},
    "sns-joint-response-v1": {"set": []},
    "sns-proprioception-v1": {"set": ["walk_s=1", "walk_warmup_s=0.5"],
                              "hook": "locomotor.experiments.sns_proprioception:joint_protocol"},
    "sns-strain-filter-v1": {"set": [],
                             "hook": "locomotor.experiments.sns_strain_filter:trapezoid_series"},
    "mb-readout-v1": {"set": ["single_epochs=1", "pair_epochs=2"],
                      "hook": "locomotor.experiments.mb_readout:compute"},
    "climb-test-v1": {"set": ["memory=builtin:0.9mm", "trials=1"]},
    "climb-stairs-v1": {"set": ["memory=builtin:0.9mm", "trials=1"]},
    "climb-learn-v1": {"set": ["trials=1"]},
}

PROBE = """
import importlib, os, sys, time
import mujoco

t0 = float(os.environ["WARM_START_T0"])
said = []


def say():
    if not said:
        said.append(1)
        print(f"WARM_START {time.time() - t0:.3f}", file=sys.stderr, flush=True)
        if os.environ.get("WARM_START_STOP"):
            os._exit(0)


step = mujoco.mj_step


def first_step(*args, **kwargs):
    say()
    return step(*args, **kwargs)


mujoco.mj_step = first_step
hook = os.environ.get("WARM_START_HOOK")
if hook:
    module_name, name = hook.split(":")
    module = importlib.import_module(module_name)
    inner = getattr(module, name)

    def hooked(*args, **kwargs):
        say()
        return inner(*args, **kwargs)

    setattr(module, name, hooked)
from locomotor.cli import main

sys.argv = ["locomotor", *sys.argv[1:]]
sys.exit(main())
"""


def seconds_to_first_step(experiment_id: str, run: dict, out_dir: Path, stop: bool) -> float:
    """Time from starting a child ``locomotor run`` to its first simulated step, s."""
    environment = dict(os.environ, WARM_START_HOOK=run.get("hook", ""))
    if stop:
        environment["WARM_START_STOP"] = "1"
    command = [sys.executable, "-c", PROBE, "run", experiment_id, "--out", str(out_dir),
               "--overwrite", "--no-progress"]
    for setting in run["set"]:
        command += ["--set", setting]
    environment["WARM_START_T0"] = repr(time.time())
    child = subprocess.run(command, env=environment, capture_output=True, text=True,
                           timeout=1800)
    for line in child.stderr.splitlines():
        if line.startswith("WARM_START "):
            return float(line.split()[1])
    raise RuntimeError(f"{experiment_id}: no simulated step (exit {child.returncode}): "
                       f"{child.stderr[-2000:]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--only", nargs="*", default=None, help="experiment ids")
    args = parser.parse_args()
    ids = args.only or list(RUNS)
    unknown = [i for i in ids if i not in RUNS]
    if unknown:
        parser.error(f"--only: unknown ids {unknown}; expected some of {list(RUNS)}")
    seconds = {}
    with tempfile.TemporaryDirectory() as folder:
        for experiment_id in ids:
            out_dir = Path(folder) / experiment_id
            # Warm-up: the whole run, so every kernel it compiles is cached.
            seconds_to_first_step(experiment_id, RUNS[experiment_id], out_dir, stop=False)
            times = [seconds_to_first_step(experiment_id, RUNS[experiment_id], out_dir, True)
                     for _ in range(args.repeats)]
            seconds[experiment_id] = min(times)
    slowest = max(seconds, key=seconds.get)
    print(json.dumps({
        "benchmark": "warm_start",
        "seconds_to_first_step": seconds,
        "slowest": slowest,
        "slowest_s": seconds[slowest],
        "goal_s": GOAL_S,
        "meets_goal": seconds[slowest] <= GOAL_S,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "load_average": os.getloadavg()},
    }, indent=2))


if __name__ == "__main__":
    main()
