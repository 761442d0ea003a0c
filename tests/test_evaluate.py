"""``evaluate(config, seed)`` of every experiment: results in memory, no file written.

Every registered experiment's module has ``evaluate(config, seed)`` and ``report(result,
out_dir)``; ``run`` is the two. Each experiment here runs with the short overrides of the
recorded metrics (``tests/data/metrics_seed0_short.json``) in a child process whose
working directory is an empty folder, with an audit hook that records every file opened
for writing and every folder made, renamed or removed. Writes to the compiled-kernel and
set-up caches (numba's and :mod:`locomotor.cache`) are infrastructure, so the checked
evaluation runs after a first one has filled them.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from locomotor.experiments.config import apply_overrides
from locomotor.experiments.registry import RunOptions, get, specs
from locomotor.metrics import Metrics

RECORDED = json.loads((Path(__file__).parent / "data" / "metrics_seed0_short.json")
                      .read_text())["experiments"]
TIMING = {"wall_seconds", "wall_seconds_this_call", "real_time_factor", "compile_seconds"}


def short_config(experiment_id):
    experiment = get(experiment_id)
    overrides = RECORDED[experiment_id]["overrides"]
    return apply_overrides(experiment.default_config, overrides, experiment_id)


def module_of(experiment_id):
    return importlib.import_module(specs()[experiment_id].run.split(":")[0])


CHILD = """
import json, os, sys

from locomotor.experiments.config import apply_overrides
from locomotor.experiments.registry import get, specs
import importlib

experiment_id, overrides = sys.argv[1], json.loads(sys.argv[2])
experiment = get(experiment_id)
module = importlib.import_module(specs()[experiment_id].run.split(":")[0])
config = apply_overrides(experiment.default_config, overrides, experiment_id)
module.evaluate(config, 0)  # fills the caches
writes = []
WRITING = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC


def hook(event, args):
    if event == "open":
        path, mode, flags = args
        if (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
                isinstance(flags, int) and flags & WRITING):
            writes.append(str(path))
    elif event in ("os.mkdir", "os.rename", "os.replace", "os.remove", "os.rmdir"):
        writes.append(f"{event} {args[0]}")


sys.addaudithook(hook)
result = module.evaluate(config, 0)
typed = experiment.metrics is not None and isinstance(result.metrics, experiment.metrics)
plain = result.metrics.as_dict() if typed else result.metrics
print(json.dumps({"writes": writes, "files": os.listdir("."), "metrics": sorted(plain),
                  "typed": typed}))
"""


def test_every_registered_experiment_is_evaluate_then_report():
    for experiment_id in specs():
        module = module_of(experiment_id)
        assert callable(getattr(module, "evaluate", None)), experiment_id
        assert callable(getattr(module, "report", None)), experiment_id
        experiment = get(experiment_id)
        assert experiment.evaluate is module.evaluate, experiment_id
        assert experiment.metrics is not None and issubclass(experiment.metrics, Metrics), \
            f"{experiment_id} registers no metrics class"
        assert experiment.metrics.keys(), experiment_id


@pytest.mark.parametrize("experiment_id", sorted(specs()))
def test_evaluate_writes_no_file(experiment_id, tmp_path):
    overrides = RECORDED[experiment_id]["overrides"]
    child = subprocess.run(
        [sys.executable, "-c", CHILD, experiment_id, json.dumps(overrides)],
        cwd=tmp_path, capture_output=True, text=True, timeout=900,
    )
    assert child.returncode == 0, child.stderr
    report = json.loads(child.stdout.strip().splitlines()[-1])
    assert report["writes"] == []
    assert report["files"] == []
    assert len(report["metrics"]) >= 5
    # evaluate gives the experiment's declared metrics class, not an untyped dict
    assert report["typed"], f"{experiment_id}: evaluate's metrics are not its metrics class"


@pytest.mark.parametrize("experiment_id", ["hexapod-cpg-v1", "sns-walk-v1", "mb-readout-v1",
                                           "walknet-compare-v1", "climb-learn-v1"])
def test_run_is_evaluate_then_report(experiment_id, tmp_path):
    module, config = module_of(experiment_id), short_config(experiment_id)
    evaluated = module.evaluate(config, 3)
    assert list(tmp_path.iterdir()) == []
    reported = module.report(evaluated, tmp_path / "report")
    ran = module.run(config, RunOptions(out_dir=tmp_path / "run", seed=3, progress=False))
    measured = evaluated.metrics
    measured = measured.as_dict() if isinstance(measured, Metrics) else measured
    for key in set(measured) - TIMING:
        assert reported[key] == measured[key], key
    for key in set(ran) - TIMING:  # what run returns (walknet-compare's leaves the arms out)
        assert ran[key] == reported[key], key
    written = sorted(path.name for path in (tmp_path / "report").iterdir())
    assert written == sorted(path.name for path in (tmp_path / "run").iterdir())
    assert {"config.json", "metrics.json"} <= set(written)
