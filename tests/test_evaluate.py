"""``evaluate(config, seed)`` of an experiment: results in memory, no file written.

Each experiment here runs in a child process whose working directory is an empty folder,
with an audit hook that records every file opened for writing and every folder made,
renamed or removed. Writes to the compiled-kernel and set-up caches (numba's and
:mod:`locomotor.cache`) are infrastructure, so the checked evaluation runs after a first
one has filled them.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from locomotor.experiments import (
    hexapod_cpg,
    mb_readout,
    sns_proprioception,
    sns_strain_filter,
    sns_walk,
    walknet,
    walknet_compare,
)
from locomotor.experiments.registry import RunOptions

SHORT = {
    "hexapod_cpg": ("HexapodCpgConfig", {"duration": 0.5, "warmup_s": 0.1}),
    "sns_walk": ("SnsWalkConfig", {"duration": 2.0, "warmup_s": 0.5}),
    "mb_readout": ("MbReadoutConfig", {"single_epochs": 2, "pair_epochs": 2}),
    "sns_strain_filter": ("SnsStrainFilterConfig", {}),
    "sns_proprioception": ("SnsProprioceptionConfig", {"walk_s": 1.0, "walk_warmup_s": 0.5}),
    "walknet": ("WalknetConfig", {"duration": 0.6, "warmup_s": 0.2}),
    "walknet_compare": ("WalknetCompareConfig", {"duration": 0.6, "warmup_s": 0.2,
                                                 "window_s": 0.3}),
}

CHILD = """
import json, os, sys
import importlib

module = importlib.import_module("locomotor.experiments." + sys.argv[1])
config = getattr(module, sys.argv[2])(**json.loads(sys.argv[3]))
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
print(json.dumps({"writes": writes, "files": os.listdir("."),
                  "metrics": sorted(result.metrics)}))
"""


@pytest.mark.parametrize("name", sorted(SHORT))
def test_evaluate_writes_no_file(name, tmp_path):
    config_class, settings = SHORT[name]
    child = subprocess.run(
        [sys.executable, "-c", CHILD, name, config_class, json.dumps(settings)],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )
    assert child.returncode == 0, child.stderr
    report = json.loads(child.stdout.strip().splitlines()[-1])
    assert report["writes"] == []
    assert report["files"] == []
    assert len(report["metrics"]) >= 5


@pytest.mark.parametrize(
    "module", [hexapod_cpg, sns_walk, mb_readout, sns_strain_filter, sns_proprioception,
               walknet, walknet_compare],
    ids=lambda m: m.__name__)
def test_run_is_evaluate_then_report(module, tmp_path):
    config_class, settings = SHORT[module.__name__.rsplit(".", 1)[-1]]
    config = getattr(module, config_class)(**settings)
    evaluated = module.evaluate(config, 3)
    assert list(tmp_path.iterdir()) == []
    reported = module.report(evaluated, tmp_path / "report")
    ran = module.run(config, RunOptions(out_dir=tmp_path / "run", seed=3, progress=False))
    timing = {"wall_seconds", "real_time_factor", "compile_seconds"}
    for key in set(evaluated.metrics) - timing:
        assert reported[key] == evaluated.metrics[key], key
    for key in set(ran) - timing:  # what run returns (walknet-compare's leaves the arms out)
        assert ran[key] == reported[key], key
    written = sorted(path.name for path in (tmp_path / "report").iterdir())
    assert written == sorted(path.name for path in (tmp_path / "run").iterdir())
    assert {"config.json", "metrics.json"} <= set(written)
