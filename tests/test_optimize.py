"""The optimisation engine: study files, the store, resuming, workers, Dask, failures."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from locomotor.cli import main
from locomotor.experiments.registry import registered
from locomotor.optimize.backends import LocalBackend
from locomotor.optimize.binding import bind_study
from locomotor.optimize.engine import run_study
from locomotor.optimize.outputs import write_outputs
from locomotor.optimize.store import STORE_NAME
from locomotor.optimize.study import StudyError, load_study, parse_study

SUPPORT = Path(__file__).parent / "support"



@pytest.fixture(autouse=True, scope="module")
def toy_experiment():
    """The toy experiment, registered for this module's tests only."""
    from support.optimize_toy import SPEC

    with registered(SPEC):
        yield SPEC

TOY = """
experiment = "toy-study-v1"
seed = 3
evaluation_seeds = [0, 1]
fixed = [{fixed}]
constraints = ["falls == 0"]
[algorithm]
name = "{algorithm}"
pop_size = {pop}
generations = {generations}
crossover_prob = 0.9
mutation_prob = 0.3
[[variables]]
key = "x"
low = -8.0
high = 8.0
[[variables]]
key = "y"
low = 0.0
high = 2.0
[[variables]]
key = "shape"
choices = ["plain", "shifted"]
[[objectives]]
metric = "f1"
{second}
"""
SECOND = '[[objectives]]\nmetric = "f2"'


def toy_study(tmp_path: Path, fixed: str = "", algorithm: str = "nsga2", pop: int = 8,
              generations: int = 4, name: str = "toy") -> Path:
    second = SECOND if algorithm == "nsga2" else ""
    text = TOY.format(fixed=fixed, algorithm=algorithm, pop=pop, generations=generations,
                      second=second)
    if algorithm != "nsga2":  # one objective over the continuous variables alone
        text = text.replace('[[variables]]\nkey = "shape"\nchoices = ["plain", "shifted"]\n', "")
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def run_toy(tmp_path: Path, out: str, workers: int = 1, **study) -> tuple:
    bound = bind_study(load_study(toy_study(tmp_path, **study)))
    result = run_study(bound, tmp_path / out, lambda: LocalBackend(workers))
    return bound, result


def stored_rows(folder: Path) -> list[tuple]:
    with sqlite3.connect(folder / STORE_NAME) as db:
        return db.execute("SELECT generation, individual, seed, variables, status, metrics "
                          "FROM evaluations ORDER BY generation, individual, seed").fetchall()


def rows_so_far(folder: Path) -> int:
    """Rows stored yet, 0 while the store is being made."""
    try:
        return len(stored_rows(folder)) if (folder / STORE_NAME).exists() else 0
    except sqlite3.OperationalError:
        return 0


def test_nsga2_finds_the_analytic_pareto_set_and_meets_the_constraint(tmp_path):
    bound, result = run_toy(tmp_path, "study", workers=2, pop=16, generations=12)
    x = result.variables[:, 0]
    # Schaffer's problem: the Pareto set is 0 <= x <= 2 (plus the seeds' 0.0005 shift),
    # with y = 0 and the plain shape; the constraint keeps x >= -5.
    on_set = (x > -0.05) & (x < 2.05)
    assert on_set.mean() >= 0.75
    assert np.median(result.variables[:, 1]) < 0.2
    summary = write_outputs(bound, tmp_path / "study")
    assert summary["front"] >= 5
    volumes = [v for v in summary["hypervolume"] if v is not None]
    assert volumes[-1] >= volumes[0] and volumes == sorted(volumes)
    for name in ("pareto.csv", "pareto.png", "convergence.png"):
        assert (tmp_path / "study" / name).stat().st_size > 0
    header = (tmp_path / "study" / "pareto.csv").read_text().splitlines()[0]
    assert header == "generation,individual,x,y,shape,f1,f2,falls"


def test_one_or_two_workers_give_the_same_study_bit_for_bit(tmp_path):
    _, one = run_toy(tmp_path, "one", workers=1)
    _, two = run_toy(tmp_path, "two", workers=2)
    assert one.variables.tobytes() == two.variables.tobytes()
    assert one.objectives.tobytes() == two.objectives.tobytes()
    assert stored_rows(tmp_path / "one") == stored_rows(tmp_path / "two")


def test_a_dask_cluster_gives_the_same_study_as_local_workers(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    from locomotor.optimize.backends import DaskBackend

    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(SUPPORT.parent),
                                                      os.environ.get("PYTHONPATH", "")]))
    bound = bind_study(load_study(toy_study(tmp_path)))
    local = run_study(bound, tmp_path / "local", lambda: LocalBackend(2))
    dask = run_study(bound, tmp_path / "dask", lambda: DaskBackend(None, 2))
    assert local.objectives.tobytes() == dask.objectives.tobytes()
    assert stored_rows(tmp_path / "local") == stored_rows(tmp_path / "dask")


def test_a_study_started_again_reads_its_store_and_runs_nothing_twice(tmp_path):
    _, first = run_toy(tmp_path, "study")
    _, again = run_toy(tmp_path, "study")
    assert first.evaluated == 4 * 8 * 2 and first.reused == 0
    assert again.evaluated == 0 and again.reused == 4 * 8 * 2
    assert again.objectives.tobytes() == first.objectives.tobytes()
    # Each row holds its objectives beside all its metrics, and its worker's peak memory.
    from locomotor.optimize.store import Store

    bound = bind_study(load_study(tmp_path / "toy.toml"))
    store = Store.open(tmp_path / "study", bound.study, create=False)
    rows = list(store.evaluations())
    store.close()
    assert all(row.objectives == {"f1": row.metrics["f1"], "f2": row.metrics["f2"]}
               for row in rows)
    assert all(row.max_rss_mb is not None and row.max_rss_mb > 10 for row in rows)


def test_a_study_killed_with_sigkill_resumes_to_the_uninterrupted_result(tmp_path):
    study = toy_study(tmp_path, fixed='"sleep_s=0.05"', generations=3)
    command = [sys.executable, str(SUPPORT / "run_toy_study.py"), str(study), "--workers", "1",
               "--no-progress", "--out"]
    subprocess.run([*command, str(tmp_path / "whole")], check=True, capture_output=True,
                   timeout=300)
    killed = tmp_path / "killed"
    process = subprocess.Popen([*command, str(killed)], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    per_generation = 8 * 2
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if rows_so_far(killed) > per_generation:
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the coordinator and its worker, at once
    process.wait(timeout=30)
    before = stored_rows(killed)
    assert per_generation < len(before) < 3 * per_generation
    subprocess.run([*command, str(killed)], check=True, capture_output=True, timeout=300)
    after = stored_rows(killed)
    assert after[: len(before)] == before  # nothing finished is lost or redone
    assert after == stored_rows(tmp_path / "whole")
    with sqlite3.connect(killed / STORE_NAME) as db, \
            sqlite3.connect(tmp_path / "whole" / STORE_NAME) as whole:
        final = "SELECT value FROM studies WHERE key = 'final'"
        assert db.execute(final).fetchone() == whole.execute(final).fetchone()


def test_a_failing_or_crashing_or_unstable_evaluation_is_recorded_and_the_study_ends(tmp_path):
    fixed = '"fail_above=7.0", "crash_above=3.0", "unstable_below=-6.0"'
    bound, result = run_toy(tmp_path, "study", workers=2, fixed=fixed, pop=8, generations=2)
    rows = stored_rows(tmp_path / "study")
    assert len(rows) == 2 * 8 * 2
    by_status = {status for *_, status, _ in rows}
    x = {row[:2]: json.loads(row[3])[0] for row in rows}
    for generation, individual, seed, _, status, metrics in rows:
        value = x[(generation, individual)] + 1e-3 * seed
        expected = ("failed" if value > 3.0 else "ok") if value >= -6.0 else "unstable"
        assert status == expected, (value, status)
        assert (metrics is None) == (status == "failed")
    assert "failed" in by_status
    with sqlite3.connect(tmp_path / "study" / STORE_NAME) as db:
        reasons = {r for (r,) in db.execute("SELECT reason FROM evaluations WHERE status = "
                                            "'failed'")}
    values = [v + 1e-3 * s for v in x.values() for s in (0, 1)]
    assert any("toy failure" in r for r in reasons) == any(v > 7.0 for v in values)
    assert any("worker process died" in r for r in reasons) == any(3.0 < v <= 7.0
                                                                   for v in values)
    assert any(3.0 < v <= 7.0 for v in values)  # the case is exercised
    # Failed and unstable individuals are infeasible: none survives while feasible ones exist.
    assert np.all(result.objectives < 1e29)


def test_ga_and_cmaes_minimise_one_objective(tmp_path):
    for algorithm in ("ga", "cmaes"):
        bound, result = run_toy(tmp_path, algorithm, algorithm=algorithm, pop=10,
                                generations=15)
        assert result.objectives.min() < 0.1, algorithm  # f1 = x**2 + y, minimum 0
        found = individuals_of(bound, tmp_path / algorithm)
        first = found.minimised[found.generation == 0, 0].min()
        assert result.objectives.min() < 0.5 * first, algorithm


def individuals_of(bound, folder: Path):
    from locomotor.optimize.outputs import individuals
    from locomotor.optimize.store import Store

    store = Store.open(folder, bound.study, create=False)
    try:
        return individuals(bound, store)
    finally:
        store.close()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


BAD = {
    "unknown experiment": ('experiment = "no-such-v1"', "experiment: experiment id"),
    "unknown key": ('key = "x"', 'key = "z"', "variables (z)"),
    "non-numeric key": None,
    "reversed bounds": ("low = -8.0\nhigh = 8.0", "low = 8.0\nhigh = -8.0", "expected low < high"),
    "infinite bound": ("high = 8.0", "high = inf", "expected a finite number"),
    "out of declared range": ("high = 8.0", "high = 80.0", "expected a finite number in [-10, 10]"),
    "unknown objective": ('metric = "f1"', 'metric = "f9"', "metric 'f9' is not one"),
    "objective not a number": ('metric = "f1"', 'metric = "label"', "not a number"),
    "small population": ("pop_size = 8", "pop_size = 3", "algorithm.pop_size = 3"),
    "malformed toml": ("[algorithm]", "[algorithm", "expected a TOML file"),
}


@pytest.mark.parametrize("case", [c for c in BAD if BAD[c] is not None])
def test_bad_input_is_one_line_with_status_2_and_nothing_written(case, tmp_path, capsys):
    text = TOY.format(fixed="", algorithm="nsga2", pop=8, generations=2, second=SECOND)
    spec = BAD[case]
    if len(spec) == 2:
        bad, message = text.replace('experiment = "toy-study-v1"', spec[0]), spec[1]
    else:
        assert spec[0] in text
        bad, message = text.replace(spec[0], spec[1], 1), spec[2]
    out = tmp_path / "out"
    status = main(["optimize", str(write(tmp_path, bad)), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


def test_a_key_that_holds_no_number_must_be_given_choices(tmp_path):
    text = TOY.format(fixed="", algorithm="nsga2", pop=8, generations=2, second=SECOND)
    bad = text.replace('key = "shape"\nchoices = ["plain", "shifted"]',
                       'key = "shape"\nlow = 0.0\nhigh = 1.0')
    with pytest.raises(StudyError, match=r"variables \(shape\): the key holds Shape, not a "
                                         r"number; give it choices"):
        bind_study(load_study(write(tmp_path, bad)))


def test_an_out_folder_of_another_study_is_refused_and_left_as_it_was(tmp_path, capsys):
    run_toy(tmp_path, "study")
    rows = stored_rows(tmp_path / "study")
    other = toy_study(tmp_path, pop=6, name="other")
    status = main(["optimize", str(other), "--out", str(tmp_path / "study"), "--no-progress"])
    assert status == 2
    assert "holds the store of another study (toy)" in capsys.readouterr().err
    assert stored_rows(tmp_path / "study") == rows


def test_unknown_fields_and_single_objective_algorithms_are_checked_in_the_file():
    base = {"experiment": "toy-study-v1", "variables": [{"key": "x", "low": 0, "high": 1}],
            "objectives": [{"metric": "f1"}, {"metric": "f2"}]}
    with pytest.raises(StudyError, match="algorithm.name = 'ga' optimises one objective"):
        parse_study({**base, "algorithm": {"name": "ga"}})
    with pytest.raises(StudyError, match="unknown field 'generation'"):
        parse_study({**base, "generation": 3})
    with pytest.raises(StudyError, match="constraints: 'falls = 0'"):
        parse_study({**base, "constraints": ["falls = 0"]})


def test_status_reads_a_running_or_finished_study(tmp_path, capsys):
    run_toy(tmp_path, "study")
    assert main(["optimize", "--status", str(tmp_path / "study")]) == 0
    text = capsys.readouterr().out
    assert "evaluations: 64 of 64 (64 ok)" in text
    assert "generations complete: 4 of 4; finished" in text


def test_a_best_config_runs_again_to_its_stored_metrics(tmp_path):
    bound, _ = run_toy(tmp_path, "study")
    summary = write_outputs(bound, tmp_path / "study")
    path = Path(summary["best"]["best-min-f1"])
    from locomotor.experiments.config import load_config_file
    from locomotor.experiments.registry import get
    from support.optimize_toy import evaluate

    config, seed = load_config_file(path, type(get("toy-study-v1").default_config))
    metrics = evaluate(config, seed).metrics.as_dict()
    stored = [json.loads(m) for *_, s, m in stored_rows(tmp_path / "study") if m is not None]
    assert metrics in stored


def test_two_studies_share_one_database_store_keyed_by_their_fingerprints(tmp_path, capsys):
    # A database URL given with --store holds many studies (what a PostgreSQL server shared
    # between machines does); an SQLite URL stands in for the server here.
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    first, second = toy_study(tmp_path, name="first"), toy_study(tmp_path, pop=6, name="second")
    for study, out in ((first, "a"), (second, "b")):
        assert main(["optimize", str(study), "--out", str(tmp_path / out), "--store", url,
                     "--workers", "1", "--no-progress"]) == 0
    assert not (tmp_path / "a" / STORE_NAME).exists()
    with sqlite3.connect(tmp_path / "shared.db") as db:
        counts = dict(db.execute("SELECT study, COUNT(*) FROM evaluations GROUP BY study"))
    assert sorted(counts.values()) == [4 * 6 * 2, 4 * 8 * 2]
    capsys.readouterr()
    assert main(["optimize", "--status", str(tmp_path / "b"), "--store", url]) == 0
    assert "evaluations: 48 of 48 (48 ok)" in capsys.readouterr().out
    # Started again, each reads its own rows back and runs nothing.
    assert main(["optimize", str(first), "--out", str(tmp_path / "a"), "--store", url,
                 "--no-progress"]) == 0
    assert '"evaluated": 0, "reused": 64' in capsys.readouterr().out


def test_a_postgresql_store_runs_a_study(tmp_path):
    url = os.environ.get("LOCOMOTOR_TEST_POSTGRES_URL")
    if not url:
        pytest.skip("no PostgreSQL server: set LOCOMOTOR_TEST_POSTGRES_URL to run this")
    pytest.importorskip("psycopg")
    bound = bind_study(load_study(toy_study(tmp_path, name=f"pg{os.getpid()}")))
    result = run_study(bound, tmp_path / "pg", lambda: LocalBackend(1), store_url=url)
    local = run_study(bound, tmp_path / "local", lambda: LocalBackend(1))
    assert result.objectives.tobytes() == local.objectives.tobytes()


def test_the_shipped_study_checks_and_its_best_config_runs_again_to_its_stored_metrics(
        tmp_path, capsys):
    # The shipped study, shrunk to 4 individuals x 1 generation of 1 s walks.
    shipped = (Path(__file__).parents[1] / "studies" / "hexapod-cpg-speed-energy.toml")
    text = shipped.read_text()
    bound = bind_study(load_study(shipped))
    assert len(bound.study.variables) >= 4
    assert [o.direction for o in bound.study.objectives] == ["max", "min"]
    small = (text.replace("pop_size = 32", "pop_size = 4").replace("generations = 20",
                                                                    "generations = 1")
             .replace('fixed = ["duration=3", "warmup_s=1"]',
                      'fixed = ["duration=1", "warmup_s=0.5"]'))
    study = tmp_path / "small.toml"
    study.write_text(small)
    out = tmp_path / "study"
    assert main(["optimize", str(study), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    best = out / "best" / "best-max-speed_m_per_s.json"
    assert main(["run", "hexapod-cpg-v1", "--config", str(best), "--out",
                 str(tmp_path / "again"), "--no-progress"]) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())
    stored = [json.loads(m) for *_, status, m in stored_rows(out) if status == "ok"]
    timing = {"wall_seconds", "real_time_factor"}
    fastest = max(stored, key=lambda metrics: metrics["speed_m_per_s"])
    # Every stored metric again, the wall-clock ones aside (the run adds a few of its own:
    # compile time, whether it was interrupted, notes).
    measured = set(fastest) - timing
    assert len(measured) > 30
    assert {k: again[k] for k in measured} == {k: fastest[k] for k in measured}
