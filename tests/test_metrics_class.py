"""Typed metrics (locomotor.metrics): declared keys, dotted lookup, the JSON object."""

from __future__ import annotations

import json
from dataclasses import FrozenInstanceError, dataclass

import numpy as np
import pytest

from locomotor.metrics import Metrics, metric


@dataclass(frozen=True)
class ArmMetrics(Metrics):
    """Attributes:
    falls: Times the body fell.
    """

    falls: int = metric(unit=None, better="lower")


@dataclass(frozen=True)
class ToyMetrics(Metrics):
    """Attributes:
    speed_m_s: Mean forward speed.
    duty_factor: Stance fraction by leg.
    arms: One entry per arm.
    note: Said only when something happened.
    best: The best value, None before any trial.
    """

    speed_m_s: float = metric(unit="m/s", better="higher")
    duty_factor: dict[str, float] = metric()
    arms: dict[str, ArmMetrics] = metric()
    note: str | None = metric(None, omit_none=True)
    best: float | None = metric(None)


def toy() -> ToyMetrics:
    return ToyMetrics(0.25, {"L1": 0.5, "R1": 0.75}, {"on": ArmMetrics(0), "off": ArmMetrics(2)})


def test_the_json_object_has_one_key_a_field_and_leaves_out_only_omit_none_keys():
    plain = toy().as_dict()
    assert plain == {"speed_m_s": 0.25, "duty_factor": {"L1": 0.5, "R1": 0.75},
                     "arms": {"on": {"falls": 0}, "off": {"falls": 2}}, "best": None}
    json.dumps(plain, allow_nan=False)  # plain JSON, no dataclass left inside
    with_note = ToyMetrics(0.25, {}, {}, note="pushed").as_dict()
    assert with_note["note"] == "pushed"


def test_the_json_object_is_strict_json_whatever_numbers_were_measured():
    measured = ToyMetrics(float("nan"), {"L1": np.float32(0.5)}, {}, best=np.inf)
    assert measured.as_dict() == {"speed_m_s": None, "duty_factor": {"L1": 0.5}, "arms": {},
                                  "best": None}
    assert type(measured.as_dict()["duty_factor"]["L1"]) is float
    assert np.isnan(measured.value("speed_m_s"))  # in memory the measurement stays NaN


def test_a_value_is_read_by_its_dotted_key():
    measured = toy()
    assert measured.value("speed_m_s") == 0.25
    assert measured.value("duty_factor.R1") == 0.75
    assert measured.value("arms.off.falls") == 2


def test_an_unknown_key_names_where_it_stopped_and_what_is_there():
    with pytest.raises(KeyError, match=r"duty_factor has no 'L9' \(it has L1, R1\)"):
        toy().value("duty_factor.L9")
    with pytest.raises(KeyError, match=r"the metrics has no 'sped_m_s'"):
        toy().value("sped_m_s")


def test_the_class_declares_its_keys_units_and_directions_before_any_run():
    keys = {entry.key: entry for entry in ToyMetrics.keys()}
    assert list(keys) == ["speed_m_s", "duty_factor.*", "arms.*.falls", "note", "best"]
    assert keys["speed_m_s"].unit == "m/s"
    assert keys["speed_m_s"].better == "higher"
    assert keys["arms.*.falls"].better == "lower"
    assert keys["speed_m_s"].doc == "Mean forward speed."


def test_metrics_are_frozen_and_a_bad_direction_is_refused():
    with pytest.raises(FrozenInstanceError):
        toy().speed_m_s = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="better = 'up'"):
        metric(better="up")  # type: ignore[arg-type]


def test_show_metrics_lists_each_key_with_its_unit_direction_and_meaning(capsys):
    from locomotor.cli import main

    assert main(["show", "hexapod-cpg-v1", "--metrics"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "speed_m_per_s [m/s] (higher is better): Forward speed along the heading at the " \
           "end of the warm-up." in lines
    assert any(line.startswith("cost_of_transport (lower is better): ") for line in lines)
    assert any(line.startswith("duty_factor.*: ") for line in lines)
