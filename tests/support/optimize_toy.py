"""A toy experiment with an analytic answer, for the optimisation engine's tests.

Two objectives of one variable ``x`` (Schaffer's problem: ``x**2`` and ``(x - 2)**2``,
whose Pareto set is ``0 <= x <= 2``), a nuisance variable ``y`` that only costs, a
discrete ``shape`` and ways to fail: ``fail_above`` raises, ``crash_above`` kills the
worker process, ``unstable_below`` reports an instability.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from enum import StrEnum

from locomotor.experiments.spec import ExperimentSpec
from locomotor.metrics import Metrics, metric
from locomotor.parameters import check_fields, param


class Shape(StrEnum):
    PLAIN = "plain"
    SHIFTED = "shifted"


@dataclass(frozen=True)
class ToyConfig:
    """Attributes:
    x: The variable of the two objectives.
    y: A variable that only adds to both.
    count: An integer variable that adds to f2.
    shape: shifted adds 1 to f1.
    fail_above: x above this raises (None: never).
    crash_above: x above this kills the process (None: never).
    unstable_below: x below this reports an instability (None: never).
    sleep_s: Wall time each evaluation waits, to give a test time to stop a study.
    """

    x: float = param(0.0, low=-10.0, high=10.0)
    y: float = param(0.0, low=0.0, high=5.0)
    count: int = param(1, low=0, high=10, integer=True)
    shape: Shape = Shape.PLAIN
    fail_above: float | None = None
    crash_above: float | None = None
    unstable_below: float | None = None
    sleep_s: float = param(0.0, unit="s", low=0.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class ToyMetrics(Metrics):
    """Attributes:
    f1: x squared.
    f2: (x - 2) squared.
    falls: 1 where x < -5.
    label: A word, not a number.
    unstable: Set where the toy reports an instability.
    """

    f1: float = metric(better="lower")
    f2: float = metric(better="lower")
    falls: int = metric(better="lower")
    label: str = metric("toy")
    unstable: str | None = metric(None)


@dataclass(frozen=True)
class ToyResult:
    metrics: ToyMetrics


def evaluate(config: ToyConfig, seed: int = 0) -> ToyResult:
    time.sleep(config.sleep_s)
    x = config.x + 1e-3 * seed  # the seed moves the answer a little, as noise would
    if config.fail_above is not None and x > config.fail_above:
        raise RuntimeError(f"toy failure at x = {x}")
    if config.crash_above is not None and x > config.crash_above:
        os._exit(9)
    unstable = "toy instability" if (config.unstable_below is not None
                                     and x < config.unstable_below) else None
    shift = 1.0 if config.shape is Shape.SHIFTED else 0.0
    return ToyResult(ToyMetrics(f1=x * x + config.y + shift,
                                f2=(x - 2) ** 2 + config.y + 0.1 * config.count,
                                falls=int(x < -5), unstable=unstable))


def run(config, options):
    return evaluate(config, options.seed).metrics.as_dict()


SPEC = ExperimentSpec(
    id="toy-study-v1", description="analytic toy for the optimiser's tests",
    config="support.optimize_toy:ToyConfig", run="support.optimize_toy:run",
    evaluate="support.optimize_toy:evaluate", metrics="support.optimize_toy:ToyMetrics")
