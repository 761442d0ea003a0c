"""The hopper's learning acceptance: Q-learning against random search and the best fixed frequency.

For each terrain seed, runs ``hopper-qlearn-v1`` with ``learner=qlearning`` and with
``learner=random`` for each campaign seed (``--trials`` trials each, the experiment's other
defaults), each into its own folder under ``--out`` (so a killed study resumes: every
campaign resumes from its own log, and a finished one is read back). Prints one JSON object:
per terrain, the trial at which each campaign first reached the goal (``trials_to_goal``,
None if never), its best steps, their medians over the campaign seeds (a campaign that
never reached the goal counts as ``trials + 1`` trials), whether Q-learning did better
(a lower median of trials to the goal, or the same and more steps), and the best single
frequency's steps.

Usage: python scripts/hopper_qlearn_study.py [--out runs/hopper-study] [--trials 500]
       [--terrains 0,1,2] [--seeds 0,1,2]
"""

from __future__ import annotations

import argparse
import json
import statistics
from dataclasses import replace
from pathlib import Path

from locomotor.experiments.hopper_qlearn import HopperQLearnConfig, run
from locomotor.experiments.registry import RunOptions
from locomotor.worlds.blocks import BlockTerrain


def campaign(out: Path, terrain_seed: int, learner: str, seed: int, trials: int) -> dict:
    """One campaign's metrics (run, resumed or read back)."""
    config = replace(HopperQLearnConfig(), learner=learner, trials=trials,
                     terrain=BlockTerrain(seed=terrain_seed))
    folder = out / f"terrain{terrain_seed}" / f"{learner}_seed{seed}"
    return run(config, RunOptions(out_dir=folder, seed=seed, progress=False))


def summarise(runs: list[dict], trials: int) -> dict:
    """Trials to the goal and best steps of each campaign, with their medians."""
    to_goal = [m["trials_to_goal"] for m in runs]
    return {
        "trials_to_goal": to_goal,
        "best_steps": [m["best_steps"] for m in runs],
        "median_trials_to_goal": statistics.median(t if t is not None else trials + 1
                                                   for t in to_goal),
        "median_best_steps": statistics.median(m["best_steps"] for m in runs),
        "reached_goal": sum(t is not None for t in to_goal),
    }


def main() -> None:
    """Run or read back every campaign and print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/hopper-study"))
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--terrains", default="0,1,2")
    parser.add_argument("--seeds", default="0,1,2")
    args = parser.parse_args()
    if args.trials < 1:
        parser.error(f"--trials {args.trials}: expected an integer >= 1")
    terrains = [int(part) for part in args.terrains.split(",")]
    seeds = [int(part) for part in args.seeds.split(",")]
    result = {"benchmark": "hopper_qlearn_study", "trials": args.trials, "terrains": {}}
    for terrain in terrains:
        entry: dict = {}
        for learner in ("qlearning", "random"):
            runs = [campaign(args.out, terrain, learner, seed, args.trials) for seed in seeds]
            entry[learner] = summarise(runs, args.trials)
            entry["fixed_best_steps"] = runs[0]["fixed_best_steps"]
            entry["fixed_best_hz"] = runs[0]["fixed_best_hz"]
        q, r = entry["qlearning"], entry["random"]
        # Sooner to the goal; where neither gets there sooner, farther in steps.
        entry["qlearning_better"] = (
            q["median_trials_to_goal"] < r["median_trials_to_goal"]
            or (q["median_trials_to_goal"] == r["median_trials_to_goal"]
                and q["median_best_steps"] > r["median_best_steps"]))
        result["terrains"][str(terrain)] = entry
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
