"""Every registered experiment gives, bit for bit, the metrics recorded before a refactor.

``tests/data/metrics_seed0_short.json`` holds what each experiment wrote to
``metrics.json`` (seed 0, its default config shortened by a few ``--set`` overrides),
recorded by ``scripts/record_metrics.py`` from the commit it names. Each test runs one
experiment again as ``locomotor run`` does and compares every metric exactly, apart from
the wall-clock ones (``TIMING_KEYS`` in the script). If a refactor renames a config key,
rename it in the recording's ``overrides``; its metrics stay as recorded.
"""

import importlib.util
import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORDING_PATH = ROOT / "tests" / "data" / "metrics_seed0_short.json"
RECORDING = json.loads(RECORDING_PATH.read_text())
RECORD_COMMAND = f"python scripts/record_metrics.py --out {RECORDING_PATH.relative_to(ROOT)}"


def _load_script():
    spec = importlib.util.spec_from_file_location(
        "record_metrics", ROOT / "scripts" / "record_metrics.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


record_metrics = _load_script()


def test_the_recording_names_the_unedited_commit_it_came_from():
    commits = [RECORDING["commit"], *(entry.get("commit", RECORDING["commit"])
                                     for entry in RECORDING["experiments"].values())]
    assert all(re.fullmatch(r"[0-9a-f]{40}", commit) for commit in commits), commits
    assert RECORDING["edited_files"] == []  # recorded from a clean checkout of that commit
    assert RECORDING["mode"] == "short" and RECORDING["seed"] == record_metrics.SEED == 0
    assert RECORDING["excluded_keys"] == sorted(record_metrics.TIMING_KEYS)


def test_every_registered_experiment_is_recorded():
    registered = set(record_metrics.registered_ids())
    recorded = set(RECORDING["experiments"])
    assert not registered - recorded, (
        f"registered but without recorded metrics: {sorted(registered - recorded)}; record "
        f"them from a clean checkout ({RECORD_COMMAND} --ids ID)")
    assert not recorded - registered, f"recorded but no longer registered: " \
        f"{sorted(recorded - registered)}"


@pytest.mark.parametrize("experiment_id", sorted(RECORDING["experiments"]))
def test_metrics_are_unchanged(experiment_id, tmp_path):
    entry = RECORDING["experiments"][experiment_id]
    fresh = record_metrics.run_metrics(experiment_id, entry["overrides"], tmp_path)
    found = record_metrics.differences(entry["metrics"], fresh)
    assert not found, f"{experiment_id}: {len(found)} metrics differ from commit " \
        f"{RECORDING['commit'][:7]}:\n" + "\n".join(found[:20])


# --- The comparison itself ------------------------------------------------------------------


def test_the_comparison_finds_every_kind_of_change_and_ignores_only_timing():
    differences = record_metrics.differences
    recorded = {"tcs": 0.8947368421052632, "falls": 0, "legs": {"L1": [0.0, math.nan]},
                "unstable": None, "wall_seconds": 1.0, "arms": {"a": {"real_time_factor": 2.0}}}
    same = json.loads(json.dumps(recorded))  # through JSON, as a recording is read
    same["wall_seconds"], same["arms"]["a"]["real_time_factor"] = 9.0, 0.1
    assert differences(recorded, same) == []  # NaN equals NaN; timing left out at any depth
    one_ulp = math.nextafter(recorded["tcs"], 1.0)
    changes = [({"tcs": one_ulp}, ".tcs"), ({"falls": 0.0}, ".falls"),
               ({"legs": {"L1": [-0.0, math.nan]}}, ".legs.L1[0]"),
               ({"falls": False}, ".falls"), ({"unstable": "fell"}, ".unstable"),
               ({"legs": {"L1": [0.0]}}, ".legs.L1"),
               ({"legs": {"L1": [0.0, 0.0]}}, ".legs.L1[1]"),
               ({"legs": {}}, ".legs.L1: recorded, now missing"),
               ({"legs": {"L1": [0.0, math.nan], "L2": []}}, ".legs.L2: not recorded")]
    for change, where in changes:
        assert any(line.startswith(where) for line in differences(recorded, {**same, **change})
                   ), (change, differences(recorded, {**same, **change}))


def test_a_recording_round_trips_every_float_exactly(tmp_path):
    values = [0.1 + 0.2, 1e-300, 5e-324, 2.0 ** 0.5, -0.0, math.nan, math.inf, -math.inf]
    path = tmp_path / "recording.json"
    record_metrics.write_recording(path, {"values": values})
    read = json.loads(path.read_text())["values"]
    assert record_metrics.differences(values, read) == []
    assert math.copysign(1.0, read[4]) == -1.0
