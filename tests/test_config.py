"""Config trees: declared bounds, dotted --set keys, JSON round trips, the listing."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from enum import StrEnum

import pytest

from locomotor.experiments.config import (
    ConfigError,
    apply_overrides,
    config_from_jsonable,
    config_keys,
    format_config_tree,
    resolve_key,
    to_jsonable,
)
from locomotor.parameters import Bounds, bounds_of, check_fields, param


class Shape(StrEnum):
    ROUND = "round"
    FLAT = "flat"


@dataclass(frozen=True)
class OscillatorParams:
    """A toy controller.

    Attributes:
        period_s: Cycle period, s.
        gain: Output gain, a pure number
            that spans two lines here.
        substeps: Integration substeps.
        shape: Wave shape.
    """

    period_s: float = param(0.1, unit="s", low=0.0, low_open=True)
    gain: float = param(1.0, low=0.0, high=10.0)
    substeps: int = param(4, low=1, integer=True)
    shape: Shape = Shape.ROUND

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class LegParams:
    """A toy body.

    Attributes:
        lengths: Segment lengths, m.
        gain: Joint stiffness gain.
    """

    lengths: tuple[float, ...] = param((1.0, 2.0), unit="m", low=0.0, low_open=True)
    gain: float = param(2.0, low=0.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class ToyConfig:
    """A toy experiment.

    Attributes:
        duration: Simulated time, s.
        controller: The controller.
        body: The body.
        label: A name.
        offset: An optional offset.
    """

    duration: float = param(2.0, unit="s", low=0.0, low_open=True)
    controller: OscillatorParams = field(default_factory=OscillatorParams)
    body: LegParams = field(default_factory=LegParams)
    label: str = "walk"
    offset: float | None = param(None, low=-1.0, high=1.0)

    def __post_init__(self) -> None:
        check_fields(self)


@pytest.mark.parametrize(("bounds", "inside", "outside", "words"), [
    (Bounds("s", 0.0, None, low_open=True), [1e-9, 5.0], [0.0, -1.0], "a finite number > 0 s"),
    (Bounds(None, 0.0, 1.0, high_open=True), [0.0, 0.5], [1.0, 1.5],
     "a finite number in [0, 1)"),
    (Bounds("deg", None, 60.0), [-5.0, 60.0], [60.5], "a finite number <= 60 deg"),
    (Bounds(None, 1, None, integer=True), [1, 7], [0], "an integer >= 1"),
])
def test_bounds_hold_what_they_declare(bounds, inside, outside, words):
    assert all(bounds.contains(value) for value in inside)
    assert not any(bounds.contains(value) for value in outside)
    assert not bounds.contains(float("nan"))
    assert not bounds.contains(float("inf"))
    assert bounds.describe() == words


def test_bounds_refuse_a_range_upside_down():
    with pytest.raises(ValueError, match="low = 2"):
        Bounds(low=2.0, high=1.0)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"period_s": 0.0}, r"period_s = 0.0: expected a finite number > 0 s"),
    ({"period_s": float("nan")}, r"period_s = nan"),
    ({"gain": 11.0}, r"gain = 11.0: expected a finite number in \[0, 10\]"),
    ({"substeps": 2.5}, r"substeps = 2.5: expected an integer >= 1"),
    ({"substeps": True}, r"substeps = True"),
])
def test_a_value_out_of_its_declared_bounds_is_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        OscillatorParams(**kwargs)


def test_tuple_items_and_optional_values_are_checked_as_the_field():
    assert LegParams(lengths=(0.5, 0.5)).lengths == (0.5, 0.5)
    with pytest.raises(ValueError, match=r"lengths = \(1.0, -1.0\): expected a finite number > 0"):
        LegParams(lengths=(1.0, -1.0))
    assert ToyConfig(offset=None).offset is None
    with pytest.raises(ValueError, match="offset = 2.0"):
        ToyConfig(offset=2.0)


def test_the_declaration_is_readable_from_the_field():
    (period, *_) = dataclasses.fields(OscillatorParams)
    assert bounds_of(period) == Bounds("s", 0.0, None, low_open=True)
    assert bounds_of(dataclasses.fields(OscillatorParams)[3]) is None


def test_every_leaf_has_a_dotted_key():
    assert config_keys(ToyConfig()) == [
        "duration", "controller.period_s", "controller.gain", "controller.substeps",
        "controller.shape", "body.lengths", "body.gain", "label", "offset",
    ]


def test_dotted_overrides_reach_nested_fields_and_leave_the_rest():
    config = apply_overrides(ToyConfig(), ["controller.period_s=0.5", "body.lengths=3,4",
                                           "controller.shape=flat", "duration=4"], "toy")
    assert config.controller == OscillatorParams(period_s=0.5, shape=Shape.FLAT)
    assert config.body == LegParams(lengths=(3.0, 4.0))
    assert config.duration == 4.0
    assert ToyConfig().controller.period_s == 0.1  # the default is untouched


def test_a_unique_leaf_name_is_a_short_key_and_a_shared_one_is_refused():
    assert apply_overrides(ToyConfig(), ["period_s=0.3"], "toy").controller.period_s == 0.3
    with pytest.raises(ConfigError, match="several keys of toy; write one in full: "
                                          "controller.gain, body.gain"):
        apply_overrides(ToyConfig(), ["gain=3"], "toy")


@pytest.mark.parametrize(("override", "message"), [
    ("controller.period_s=0", r"controller.period_s = 0.0: expected a finite number > 0 s"),
    ("controller.period=1", r"--set controller.period: toy has no key 'controller.period'; "
                            r"valid keys: duration, controller.period_s"),
    ("controller=1", r"--set controller: controller is a group of keys; set one of "
                     r"period_s, gain"),
    ("label.x=1", r"--set label.x: label is a value, not a group of keys"),
    ("nothing=1", r"--set nothing: toy has no key 'nothing'"),
    ("controller.substeps=two", r"--set controller.substeps=two: expected an integer"),
    ("body.lengths=1,-2", r"body.lengths = \(1.0, -2.0\)"),
])
def test_bad_overrides_name_the_dotted_key(override, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(ToyConfig(), [override], "toy")


def test_a_config_comes_back_from_its_json_equal():
    config = apply_overrides(ToyConfig(), ["controller.shape=flat", "offset=0.5"], "toy")
    text = json.dumps(to_jsonable(config))
    assert config_from_jsonable(ToyConfig, json.loads(text)) == config
    assert config_from_jsonable(ToyConfig, {"controller": {"gain": 2}}).controller.gain == 2.0


@pytest.mark.parametrize(("data", "message"), [
    ([], r"config: expected a JSON object of keys"),
    ({"controller": {"gain": "high"}}, r"controller.gain = 'high': expected a finite number"),
    ({"controller": {"gain": 20}}, r"controller.gain = 20.0: expected a finite number in"),
    ({"controller": {"speed": 1}}, r"controller.speed: OscillatorParams has no key 'speed'"),
    ({"controller": {"shape": "square"}}, r"controller.shape = 'square': expected one of"),
    ({"body": {"lengths": 1.0}}, r"body.lengths = 1.0: expected a list"),
    ({"controller": {"substeps": True}}, r"controller.substeps = True: expected an integer"),
])
def test_a_bad_config_file_names_the_dotted_key(data, message):
    with pytest.raises(ConfigError, match=message):
        config_from_jsonable(ToyConfig, data)


def test_the_listing_shows_every_key_with_its_value_range_and_description():
    lines = format_config_tree(ToyConfig()).splitlines()
    assert len(lines) == len(config_keys(ToyConfig()))
    period = next(line for line in lines if line.startswith("controller.period_s"))
    assert "0.1" in period
    assert "a finite number > 0 s; Cycle period, s." in period
    gain = next(line for line in lines if line.startswith("controller.gain"))
    assert gain.endswith("Output gain, a pure number that spans two lines here.")
    assert next(line for line in lines if line.startswith("body.lengths")).split()[1] == "[1.0,"


def test_every_experiments_default_config_comes_back_from_its_json_equal():
    from locomotor.experiments.registry import experiments

    for experiment in experiments().values():
        config = experiment.default_config
        text = json.dumps(to_jsonable(config))
        assert config_from_jsonable(type(config), json.loads(text)) == config, experiment.id
        assert len(format_config_tree(config).splitlines()) == len(config_keys(config))


def test_a_config_file_is_a_runs_config_json_or_a_config_alone(tmp_path):
    from locomotor.experiments.config import load_config_file

    config = apply_overrides(ToyConfig(), ["controller.gain=3", "label=trot"], "toy")
    written = tmp_path / "config.json"
    written.write_text(json.dumps({"config": to_jsonable(config), "seed": 4}))
    assert load_config_file(written, ToyConfig) == (config, 4)
    alone = tmp_path / "alone.json"
    alone.write_text(json.dumps({"controller": {"gain": 3}, "label": "trot"}))
    assert load_config_file(alone, ToyConfig) == (config, None)


@pytest.mark.parametrize(("text", "message"), [
    (None, r"--config .*missing.json: cannot be read"),
    ("{not json", r"--config .*bad.json: expected a JSON config"),
    ('{"config": {"controller": {"gain": 20}}, "seed": 1}',
     r"--config .*bad.json: controller.gain = 20.0: expected a finite number in \[0, 10\]"),
    ('{"config": {}, "seed": -1}', r"--config .*bad.json: seed = -1: expected an integer >= 0"),
    ('{"label": "x", "speed": 2}', r"--config .*bad.json: speed: ToyConfig has no key 'speed'"),
])
def test_a_bad_config_file_is_refused_naming_the_file_and_key(tmp_path, text, message):
    from locomotor.experiments.config import load_config_file

    path = tmp_path / ("missing.json" if text is None else "bad.json")
    if text is not None:
        path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config_file(path, ToyConfig)


def _numeric(annotation) -> bool:
    """Whether a field holds numbers: a number, an optional one, or a tuple of them."""
    import numbers
    import types
    import typing

    candidates = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        candidates = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(candidates) != 1:
        return False
    kind = candidates[0]
    if typing.get_origin(kind) is tuple:
        items = [a for a in typing.get_args(kind) if a is not Ellipsis]
        return bool(items) and all(_numeric(a) for a in items)
    return isinstance(kind, type) and issubclass(kind, numbers.Real) and kind is not bool


def test_every_number_of_every_experiments_config_declares_its_range():
    # What `locomotor show` prints and an optimiser searches within: no numeric leaf of
    # any registered experiment is left without a declared range.
    from locomotor.experiments.registry import experiments
    from locomotor.parameters import walk_fields

    missing = [f"{experiment_id}: {entry.key}"
               for experiment_id, experiment in experiments().items()
               for entry in walk_fields(experiment.default_config)
               if _numeric(entry.annotation) and entry.bounds is None]
    assert missing == []


def test_every_leaf_of_every_experiments_config_is_set_by_its_dotted_key():
    from locomotor.experiments.registry import experiments
    from locomotor.parameters import walk_fields

    for experiment_id, experiment in experiments().items():
        config = experiment.default_config
        for entry in walk_fields(config):
            path = resolve_key(config, entry.key, experiment_id)
            assert ".".join(path) == entry.key
            value = entry.value
            if isinstance(value, float | int) and not isinstance(value, bool):
                # Set to what it is: the same config comes back, so the key reached it.
                again = apply_overrides(config, [f"{entry.key}={value!r}"], experiment_id)
                assert again == config, (experiment_id, entry.key)
