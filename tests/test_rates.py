"""Tests of the physics / control / recording rates of a closed-loop run."""

from __future__ import annotations

import math

import pytest

from locomotor.sim.rates import Rates, neural_substeps


@pytest.mark.parametrize(
    ("physics_dt", "control_dt", "record_dt", "substeps", "record_every"),
    [
        (1e-4, 1e-3, 1e-2, 10, 10),
        (1e-4, 1e-4, 1e-4, 1, 1),
        (1e-3, 2e-3, 2e-2, 2, 10),
        (1e-4, 3e-4, 9e-4, 3, 3),
        (2e-4, 1e-3, 5e-3, 5, 5),
        (0.001, 0.01, 0.1, 10, 10),
        (1e-5, 7e-4, 2.1e-2, 70, 30),
        (0.5, 1.5, 4.5, 3, 3),
    ],
)
def test_whole_multiples(physics_dt, control_dt, record_dt, substeps, record_every):
    rates = Rates(physics_dt, control_dt, record_dt)
    assert rates.substeps == substeps
    assert rates.record_every == record_every
    assert isinstance(rates.substeps, int) and isinstance(rates.record_every, int)
    # The integer ratios reproduce the intervals.
    assert rates.substeps * physics_dt == pytest.approx(control_dt, rel=1e-9)
    assert rates.record_every * control_dt == pytest.approx(record_dt, rel=1e-9)


def test_control_dt_not_a_multiple_is_refused():
    with pytest.raises(ValueError) as error:
        Rates(physics_dt=1e-4, control_dt=2.3e-4, record_dt=2.3e-3)
    message = str(error.value)
    assert message.startswith("control_dt = 0.00023")
    assert "physics_dt = 0.0001" in message
    # The nearest valid control steps, 2 and 3 physics steps.
    assert "0.0002 " in message
    assert "0.0003" in message


def test_nearest_values_bracket_a_ratio_above_one_half():
    with pytest.raises(ValueError) as error:
        Rates(physics_dt=1e-4, control_dt=2.7e-4, record_dt=2.7e-3)
    assert "the nearest are 0.0002 and 0.0003)" in str(error.value)


def test_control_dt_below_physics_dt_is_refused():
    with pytest.raises(ValueError, match="control_dt") as error:
        Rates(physics_dt=1e-3, control_dt=4e-4, record_dt=4e-3)
    # The smallest valid control step is one physics step.
    assert "0.001" in str(error.value)


def test_record_dt_not_a_multiple_is_refused():
    with pytest.raises(ValueError) as error:
        Rates(physics_dt=1e-4, control_dt=1e-3, record_dt=4.2e-3)
    message = str(error.value)
    assert message.startswith("record_dt = 0.0042")
    assert "control_dt = 0.001" in message
    assert "0.004 " in message
    assert "0.005" in message


def test_tiny_rounding_errors_are_accepted():
    # 0.3 / 0.1 is not exactly 3 in floating point; the rates are still whole multiples.
    rates = Rates(0.1, 0.3, 0.3 * 7)
    assert rates.substeps == 3
    assert rates.record_every == 7
    # But a real offset of 0.1 % is not.
    with pytest.raises(ValueError, match="control_dt"):
        Rates(0.1, 0.3003, 0.3003)


@pytest.mark.parametrize("field", ["physics_dt", "control_dt", "record_dt"])
@pytest.mark.parametrize("value", [0.0, -1e-3, math.nan, math.inf, -math.inf, "0.001", None])
def test_non_positive_and_non_finite_are_refused(field, value):
    values = {"physics_dt": 1e-4, "control_dt": 1e-3, "record_dt": 1e-2}
    values[field] = value
    with pytest.raises(ValueError, match=field) as error:
        Rates(**values)
    assert str(error.value).startswith(field)


def test_rates_are_frozen():
    rates = Rates(1e-4, 1e-3, 1e-2)
    with pytest.raises(AttributeError):
        rates.control_dt = 2e-3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("control_dt", "duration", "steps"),
    [
        (1e-3, 1.0, 1000),
        (1e-3, 0.25, 250),
        (2e-3, 0.1, 50),
        (1e-3, 0.0104, 10),  # rounds to the nearest whole step
        (1e-3, 0.0106, 11),
        (1e-3, 1e-5, 1),  # at least one step
        (0.01, 3.0, 300),
    ],
)
def test_control_steps(control_dt, duration, steps):
    rates = Rates(control_dt / 2, control_dt, control_dt)
    assert rates.control_steps(duration) == steps
    assert isinstance(rates.control_steps(duration), int)


@pytest.mark.parametrize("duration", [0.0, -1.0, -1e-9, math.nan, math.inf, "1.0", None])
def test_control_steps_refuses_bad_durations(duration):
    rates = Rates(1e-4, 1e-3, 1e-2)
    with pytest.raises(ValueError, match="duration"):
        rates.control_steps(duration)


@pytest.mark.parametrize(("control_dt", "neural_dt_ms", "count"), [
    (1e-3, 0.25, 4), (1e-2, 2.0, 5), (1e-3, 1.0, 1), (1e-2, 10.0 / 3.0, 3),
])
def test_the_neural_step_divides_the_control_step(control_dt, neural_dt_ms, count):
    assert neural_substeps(control_dt, neural_dt_ms) == count
    assert Rates(control_dt / 10, control_dt, control_dt).neural_substeps(neural_dt_ms) == count


@pytest.mark.parametrize(("control_dt", "neural_dt_ms", "message"), [
    # A 0.3 ms step in a 1 ms control step would advance the network 0.9 ms per 1 ms.
    (1e-3, 0.3, r"neural_dt_ms = 0.3: expected a whole fraction of the control step, 1 ms "
                r"\(the nearest are 0.25 and 0.333333 ms\)"),
    (1e-3, 2.0, r"neural_dt_ms = 2.0: expected a whole fraction of the control step, 1 ms"),
    (1e-3, 0.0, r"neural_dt_ms = 0.0: expected a finite number > 0 ms"),
    (1e-3, float("nan"), r"neural_dt_ms = nan"),
])
def test_a_neural_step_that_does_not_divide_the_control_step_is_refused(
        control_dt, neural_dt_ms, message):
    with pytest.raises(ValueError, match=message):
        neural_substeps(control_dt, neural_dt_ms)
