"""The experiment registry: records as data, entry points imported only when fetched."""

import importlib
import json
import subprocess
import sys

import pytest

from locomotor.cli import EXIT_RUN_FAILED, main
from locomotor.experiments import registry
from locomotor.experiments.config import ConfigError

# Run in a fresh interpreter: what a step imports shows in sys.modules only there. The
# experiment modules are those of the registered run functions, found after the step.
IMPORTED_BY = """
import json, sys
{step}
imported = set(sys.modules)
from locomotor.experiments import registry
modules = {{e.run.__module__ for e in registry.experiments().values()}}
print(json.dumps(sorted(modules & imported)))
"""


def experiment_modules_imported_by(step: str) -> list[str]:
    """The experiment modules that running ``step`` (Python) imports, in a fresh process."""
    done = subprocess.run([sys.executable, "-c", IMPORTED_BY.format(step=step)],
                          capture_output=True, text=True, timeout=300, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def test_listing_the_experiments_imports_none_of_them():
    step = ("from locomotor.cli import main\nmain(['list'])\n"
            "from locomotor.experiments.registry import run_outputs\nrun_outputs()")
    assert experiment_modules_imported_by(step) == []


def test_fetching_an_experiment_imports_its_module_only():
    step = "from locomotor.experiments.registry import get\nget('sns-joint-response-v1')"
    assert experiment_modules_imported_by(step) == ["locomotor.experiments.sns_joint"]


def named_by(entry_point: str) -> object:
    """What ``"package.module:attribute"`` names, looked up by hand."""
    module, _, attribute = entry_point.partition(":")
    return getattr(importlib.import_module(module), attribute)


def test_every_record_loads_into_its_experiment():
    for experiment_id, spec in registry.specs().items():
        experiment = registry.get(experiment_id)
        assert type(experiment.default_config) is named_by(spec.config)
        assert experiment.default_config == named_by(spec.config)()
        assert experiment.run is named_by(spec.run)
        assert (experiment.id, experiment.description, experiment.outputs,
                experiment.resumes_from) == (spec.id, spec.description, spec.outputs,
                                             spec.resumes_from)
    assert list(registry.experiments()) == list(registry.specs())


def test_walknet_compare_declares_the_events_of_each_of_its_arms():
    from locomotor.experiments import walknet_compare

    events = {p for p in registry.specs()["walknet-compare-v1"].outputs
              if p.endswith("_events.json")}
    assert events == {f"{arm}_events.json" for arm in walknet_compare.ARMS}


@pytest.fixture
def scratch_registry(monkeypatch):
    """The registry, with what a test registers forgotten after it."""
    monkeypatch.setattr(registry, "_SPECS", dict(registry._SPECS))
    monkeypatch.setattr(registry, "_LOADED", dict(registry._LOADED))
    return registry


def spec(experiment_id: str, config: str = "locomotor.experiments.sns_joint:SnsJointConfig",
         run: str = "locomotor.experiments.sns_joint:run"):
    """A record of an experiment (a name or two may be wrong: that is what is tested)."""
    from locomotor.experiments.spec import ExperimentSpec

    return ExperimentSpec(id=experiment_id, description="a test", config=config, run=run)


@pytest.mark.parametrize(("run", "why"), [
    ("locomotor.experiments.no_such_module:run",
     "module 'locomotor.experiments.no_such_module' cannot be imported"),
    ("locomotor.experiments.sns_joint:no_such_function",
     "'locomotor.experiments.sns_joint' has no attribute 'no_such_function'"),
    ("locomotor.experiments.sns_joint:__doc__", "expected a callable, got str"),
])
def test_a_bad_entry_point_is_reported_with_the_id_and_the_entry_point(
        scratch_registry, run, why):
    scratch_registry.register(spec("broken-v1", run=run))
    with pytest.raises(registry.EntryPointError) as raised:
        scratch_registry.get("broken-v1")
    assert str(raised.value).startswith(f"experiment 'broken-v1': run entry point {run!r}: {why}")
    assert "broken-v1" in scratch_registry.specs()  # listing still works


def test_the_command_reports_a_bad_entry_point_on_one_line(scratch_registry, capsys):
    scratch_registry.register(spec("broken-v1", config="locomotor.experiments.nowhere:Config"))
    assert main(["show", "broken-v1"]) == EXIT_RUN_FAILED
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("locomotor: error: broken-v1 failed (EntryPointError: experiment "
                          "'broken-v1': config entry point 'locomotor.experiments.nowhere:Config'"
                          ": module 'locomotor.experiments.nowhere' cannot be imported")


@pytest.mark.parametrize("entry_point", ["sns_joint.run", "locomotor.experiments.sns_joint:",
                                         ":run", "locomotor experiments:run", 3])
def test_a_malformed_entry_point_is_refused_when_registered(entry_point):
    with pytest.raises(ValueError) as raised:
        spec("odd-v1", run=entry_point)
    assert str(raised.value) == (f"experiment 'odd-v1': run = {entry_point!r}: expected an "
                                 "entry point 'package.module:attribute'")


def test_ids_are_unique_and_an_unknown_id_lists_the_known_ones(scratch_registry):
    with pytest.raises(ValueError, match="'sns-walk-v1' is already registered"):
        scratch_registry.register(spec("sns-walk-v1"))
    with pytest.raises(ConfigError,
                       match="'nope-v1' is unknown; known ids: cat-grounds-v1, "
                             "cat-obstacle-trials-v1, cat-obstacle-v1, cat-walk-v1, "):
        scratch_registry.get("nope-v1")
