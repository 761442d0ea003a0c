"""Resuming a campaign: the log it continues from must have run under the same config and seed.

A campaign experiment (``climb-learn-v1``, ``hopper-qlearn-v1``) logs each trial to
``trials.jsonl`` beside the run's ``config.json``. Run again into the same folder, it reads
both back: a log is resumed only if the saved config and seed equal the run's in every key
but those no trial depends on (``not_in_trials``: how many trials there are, what is
learned after them), and it is refused otherwise, naming each difference, before anything
is written.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

from locomotor.experiments.config import ConfigError, to_jsonable
from locomotor.learn.trial_log import LogContents, read_log_contents

MISSING = object()  # a key one of two configs lacks


def _json_value(value: object) -> str:
    return "missing" if value is MISSING else json.dumps(value)


def read_saved_run(path: Path, experiment_id: str) -> dict[str, Any]:
    """A campaign's ``config.json`` read and checked: {"config": {...}, "seed": N}.

    Raises:
        ConfigError: Naming the file and what was expected.
    """
    expected = (f'expected the JSON object {{"config": {{...}}, "seed": N}} that '
                f'{experiment_id} writes; restore it, or resume in a new folder')
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot be read ({error}); {expected}") from None
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path}: is not JSON (line {error.lineno}, column {error.colno}); "
                          f"{expected}") from None
    if not (isinstance(saved, dict) and isinstance(saved.get("config"), dict)
            and "seed" in saved):
        raise ConfigError(f"{path}: holds {type(saved).__name__} "
                          f"{json.dumps(saved)[:60]}; {expected}")
    return saved


def _leaves(config: dict[str, Any], path: str = "") -> dict[str, Any]:
    """A config's JSON object flattened to its leaves by dotted key."""
    leaves: dict[str, Any] = {}
    for key, value in config.items():
        dotted = f"{path}.{key}" if path else key
        if isinstance(value, dict):
            leaves.update(_leaves(value, dotted))
        else:
            leaves[dotted] = value
    return leaves


def config_differences(before: dict[str, Any], now: dict[str, Any],
                       not_in_trials: Collection[str],
                       defaults: dict[str, Any] | None = None) -> list[str]:
    """What differs between a saved ``{"config", "seed"}`` and the run's, one entry each.

    An entry reads ``key = OLD there, NEW now``, for every config leaf by its dotted key
    but those of ``not_in_trials``, and for the seed. A leaf the saved config lacks (a
    key added since it was written) counts as its value in ``defaults``, a default config
    as JSON, when given: the campaign ran with it.
    """
    old, new = _leaves(before["config"]), _leaves(now["config"])
    for key, value in (_leaves(defaults) if defaults is not None else {}).items():
        old.setdefault(key, value)
    for key in not_in_trials:
        old.pop(key, None)
        new.pop(key, None)
    differences = [f"{key} = {_json_value(old.get(key, MISSING))} there, "
                   f"{_json_value(new.get(key, MISSING))} now"
                   for key in sorted(old.keys() | new.keys())
                   if old.get(key, MISSING) != new.get(key, MISSING)]
    if before["seed"] != now["seed"]:
        differences.append(f"seed = {_json_value(before['seed'])} there, {now['seed']} now")
    return differences


def check_resume(out_dir: Path, config: Any, seed: int, experiment_id: str,
                 not_in_trials: Collection[str]) -> LogContents:
    """The log a campaign resumes from; refuses one written under another config or seed.

    Only the keys of ``not_in_trials`` may differ. A log whose ``config.json`` is gone is
    refused too: what config and seed its trials ran with can no longer be told.

    Args:
        out_dir: The run's folder.
        config: The run's config (with a ``trials`` count).
        seed: The run's seed.
        experiment_id: Named in the messages.
        not_in_trials: Config keys no trial depends on.

    Raises:
        ConfigError: Naming the file and what was expected, before anything is written.
    """
    saved, log = out_dir / "config.json", out_dir / "trials.jsonl"
    try:
        contents = read_log_contents(log)  # a malformed log is bad input, refused before a write
    except ValueError as error:
        raise ConfigError(str(error)) from None
    if not log.exists():
        return contents
    logged = len(contents.records)
    if not saved.exists():
        if logged:
            raise ConfigError(
                f"{log}: holds {logged} trial(s) but {saved.name} is not beside it, so the "
                f"config and seed they ran with are unknown; expected the campaign's "
                f"{saved.name} back to resume it, or a new --out folder (or remove "
                f"{log.name} to start over)")
        return contents
    before = read_saved_run(saved, experiment_id)
    now = json.loads(json.dumps({"config": to_jsonable(config), "seed": seed}))
    if logged > config.trials:
        raise ConfigError(f"trials = {config.trials!r}: the log in {str(out_dir)!r} holds "
                          f"{logged} trials already; expected trials >= {logged}")
    defaults = json.loads(json.dumps(to_jsonable(type(config)())))
    differences = config_differences(before, now, not_in_trials, defaults)
    if differences:
        raise ConfigError(
            f"--out {out_dir}: holds a campaign of another config or seed "
            f"({'; '.join(differences)}); expected the same config and seed to resume it, "
            f"--overwrite to replace it, or a new folder")
    return contents


def say_resume(experiment_id: str, log: Path, contents: LogContents, n_trials: int) -> None:
    """Say on stderr, in a line each, that a campaign resumes and that a cut line was dropped."""
    if contents.cut_line is not None:
        print(f"{experiment_id}: {log}: line {contents.cut_line} is not JSON, a line cut short "
              f"(e.g. by a kill), and is dropped; trial {contents.cut_line} runs again",
              file=sys.stderr)
    logged = len(contents.records)
    if logged >= n_trials:
        print(f"{experiment_id}: all {n_trials} trials are logged in {log} already; none to "
              "run", file=sys.stderr)
    elif logged:
        print(f"{experiment_id}: resuming at trial {logged + 1} of {n_trials} ({logged} "
              f"logged in {log})", file=sys.stderr)


def run_campaign(config: Any, options: Any, experiment_id: str,
                 not_in_trials: Collection[str], check: Callable[[], None],
                 evaluate: Callable[..., Any], report: Callable[[Any, Path], dict[str, Any]],
                 ) -> dict[str, Any]:
    """Run (or resume) a campaign whose ``evaluate`` logs every trial as it ends.

    The log in ``options.out_dir`` is checked against the config and seed first
    (:func:`check_resume`), then ``check()`` (the config's own checks), before anything is
    written; ``evaluate(config, seed, bar, log)`` runs the trials not logged yet, and
    ``report(result, folder)`` writes the outputs.

    Args:
        config: The campaign's config (with ``trials``).
        options: The run's :class:`~locomotor.experiments.registry.RunOptions`.
        experiment_id: The experiment's id.
        not_in_trials: Config keys no trial depends on (see :func:`check_resume`).
        check: The config's checks.
        evaluate: Runs the trials, appending each to the log.
        report: Writes the outputs; the metrics.
    """
    from locomotor.experiments.output import ProgressBar, start_run

    out_dir = Path(options.out_dir)
    logged = check_resume(out_dir, config, options.seed, experiment_id, not_in_trials)
    check()
    out_dir = start_run(out_dir, config, options.seed)
    log = out_dir / "trials.jsonl"
    say_resume(experiment_id, log, logged, config.trials)
    with ProgressBar(config.trials, options.progress, unit="trial") as bar:
        bar.update(len(logged.records))
        result = evaluate(config, options.seed, bar, log)
    return report(result, out_dir)
