"""Metrics of reservoir read-outs that learn cosinusoidal targets (Arena et al. 2017, figs. 3-4).

Two trainings are measured (:mod:`locomotor.experiments.mb_readout` runs them):

* one input and one target (fig. 3, :class:`SingleTargetTraining`): the mean squared error
  of every epoch and after training;
* two input-target pairs, alternating epoch by epoch, then a set of test inputs (fig. 4,
  :class:`PairTraining`): the error of every epoch, the outputs of the test inputs, and
  whether the outputs of the inputs between the trained ones interpolate theirs
  (:func:`interpolation_check`).

Outputs and targets are in the unit of the learned value (a motor parameter in the paper;
a pure number here), inputs in the paper's input unit ("mA", see
:mod:`locomotor.neural.reservoir`); an MSE is in the square of the output's unit. Values
keyed by an input use the input written short (:func:`input_key`: ``5.0 -> "5"``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from locomotor.metrics import Metrics, metric
from locomotor.neural.reservoir import Reservoir, ReservoirTrace

__all__ = [
    "Figure3Metrics",
    "Figure4Metrics",
    "InterpolationMetrics",
    "MbReadoutMetrics",
    "PairTraining",
    "ReservoirMetrics",
    "SingleTargetTraining",
    "figure3_metrics",
    "figure4_metrics",
    "input_key",
    "interpolation_check",
    "mean_squared_error",
    "readout_metrics",
    "reservoir_metrics",
]


def input_key(value: float) -> str:
    """The key of an input value: ``5.0 -> "5"``, ``7.5 -> "7.5"``."""
    return f"{value:g}"


def mean_squared_error(output: np.ndarray, target: np.ndarray) -> float:
    """Mean over the window of ``(output - target)**2``."""
    return float(np.mean((output - target) ** 2))


@dataclass(frozen=True, eq=False)
class SingleTargetTraining:
    """What training one read-out map on one input-target pair gave (fig. 3).

    Attributes:
        input: The input, constant over every window.
        target_final_value: Value the target reaches at the window's end.
        target: (T,) the target.
        mse: (epochs,) mean squared error of each training epoch.
        output: (T,) the map's output after training.
        trace: Reservoir window of the input.
    """

    input: float
    target_final_value: float
    target: np.ndarray
    mse: np.ndarray
    output: np.ndarray
    trace: ReservoirTrace


@dataclass(frozen=True, eq=False)
class PairTraining:
    """What training one read-out map on two alternating input-target pairs gave (fig. 4).

    Attributes:
        inputs: The two trained inputs.
        target_final_values: Final values of their targets, in the same order.
        targets: (T,) target of each trained input.
        epoch_inputs: (epochs,) input of each training epoch.
        mse: (epochs,) mean squared error of each training epoch.
        test_outputs: (T,) output after training of each test input (the trained ones
            included).
        test_traces: Reservoir window of each test input.
    """

    inputs: tuple[float, float]
    target_final_values: tuple[float, float]
    targets: dict[float, np.ndarray]
    epoch_inputs: np.ndarray
    mse: np.ndarray
    test_outputs: dict[float, np.ndarray]
    test_traces: dict[float, ReservoirTrace]


@dataclass(frozen=True, kw_only=True)
class InterpolationMetrics(Metrics):
    """Whether the outputs of untrained inputs interpolate those of the trained ones.

    Checked over the second half of the window; see :func:`interpolation_check`.

    Attributes:
        passed: Both checks passed.
        between_passed: Every output of an input strictly between the trained ones stayed
            within the band of the trained outputs, give or take the allowed deviation.
        ordered_passed: The outputs of consecutive tested inputs were in the targets' order,
            give or take the allowed deviation.
        between_margin: Worst distance inside the band over the inputs in between
            (negative: outside), output unit; None without such an input.
        between_margin_fraction_of_gap: The same as a share of the targets' gap.
        between_margin_per_input: Worst distance inside the band of each input in between.
        order_margin: Worst ``later - earlier`` output of consecutive tested inputs, signed
            along the targets' order, output unit; None without two tested inputs.
        order_margin_fraction_of_gap: The same as a share of the targets' gap.
        order_margin_per_pair: Worst signed difference of each pair, keyed ``"5-7"``.
        allowed_deviation: Deviation a margin may reach below 0 and pass, output unit.
        tolerance_fraction_of_gap: The allowed deviation as a share of the targets' gap.
        targets_gap: Distance between the two trained targets' final values.
        checked_steps: ``[first, end)`` steps checked.
        mean_output_checked_steps: Mean output of each tested input over the checked steps.
    """

    passed: bool = metric(better="higher")
    between_passed: bool = metric(better="higher")
    ordered_passed: bool = metric(better="higher")
    between_margin: float | None = metric(better="higher")
    between_margin_fraction_of_gap: float | None = metric(better="higher")
    between_margin_per_input: dict[str, float] = metric(better="higher")
    order_margin: float | None = metric(better="higher")
    order_margin_fraction_of_gap: float | None = metric(better="higher")
    order_margin_per_pair: dict[str, float] = metric(better="higher")
    allowed_deviation: float = metric()
    tolerance_fraction_of_gap: float = metric()
    targets_gap: float = metric()
    checked_steps: list[int] = metric(unit="steps")
    mean_output_checked_steps: dict[str, float] = metric()


def interpolation_check(
    outputs: Mapping[float, np.ndarray],
    trained_inputs: tuple[float, float],
    trained_targets: tuple[float, float],
    tolerance: float = 0.1,
) -> InterpolationMetrics:
    """Whether the outputs of untrained inputs interpolate those of the two trained inputs.

    Over the second half of the window (the targets have mostly risen there; both start at
    0), with ``allowed = tolerance * |final target gap|``:

    * between: every output of an input strictly between the trained inputs lies, step by
      step, within ``[min(y_low, y_high) - allowed, max(y_low, y_high) + allowed]``;
    * ordered: for consecutive tested inputs (sorted, the trained ones included), the later
      output is, step by step, at least the earlier one minus ``allowed`` when the target of
      the larger trained input is larger (the reverse when it is smaller).

    Margins are the worst values of ``distance inside the band`` and of ``later - earlier``
    (signed along the targets' order); a margin >= ``-allowed`` passes.

    Args:
        outputs: Output trace (T,) of each tested input.
        trained_inputs: The two trained inputs.
        trained_targets: Final target values of the two trained inputs, in the same order.
        tolerance: Share of the targets' gap allowed.

    Returns:
        The checks, their margins overall and per input or pair, and what they used.

    Raises:
        ValueError: If a trained input has no output or the traces differ in length.
    """
    (x_a, x_b), (v_a, v_b) = trained_inputs, trained_targets
    if x_a not in outputs or x_b not in outputs:
        raise ValueError(f"outputs: expected traces of both trained inputs {trained_inputs}")
    lengths = {np.shape(trace) for trace in outputs.values()}
    if len(lengths) != 1:
        raise ValueError(f"outputs: expected traces of one length, got shapes {sorted(lengths)}")
    (n_steps,) = lengths.pop()
    # Orient everything so that the larger trained input is the "high" end.
    (x_low, v_low), (x_high, v_high) = sorted([(x_a, v_a), (x_b, v_b)])
    gap = abs(v_high - v_low)
    direction = 1.0 if v_high > v_low else -1.0
    allowed = tolerance * gap
    half = slice(n_steps // 2, n_steps)
    y = {x: np.asarray(trace, dtype=float)[half] for x, trace in outputs.items()}
    band_low = np.minimum(y[x_low], y[x_high])
    band_high = np.maximum(y[x_low], y[x_high])
    inside = sorted(x for x in y if x_low < x < x_high)
    between = {
        x: float(np.min(np.minimum(y[x] - band_low, band_high - y[x]))) for x in inside
    }
    tested = sorted(x for x in y if x_low <= x <= x_high)
    order = {
        f"{input_key(a)}-{input_key(b)}": float(np.min(direction * (y[b] - y[a])))
        for a, b in zip(tested, tested[1:], strict=False)
    }
    between_margin = min(between.values(), default=math.inf)
    order_margin = min(order.values(), default=math.inf)
    between_passed = bool(between_margin >= -allowed)
    ordered_passed = bool(order_margin >= -allowed)
    return InterpolationMetrics(
        passed=between_passed and ordered_passed,
        between_passed=between_passed,
        ordered_passed=ordered_passed,
        between_margin=between_margin if inside else None,
        between_margin_fraction_of_gap=between_margin / gap if inside else None,
        between_margin_per_input={input_key(x): m for x, m in between.items()},
        order_margin=order_margin if order else None,
        order_margin_fraction_of_gap=order_margin / gap if order else None,
        order_margin_per_pair=order,
        allowed_deviation=allowed,
        tolerance_fraction_of_gap=tolerance,
        targets_gap=gap,
        checked_steps=[n_steps // 2, n_steps],
        mean_output_checked_steps={input_key(x): float(np.mean(y[x])) for x in sorted(y)},
    )


@dataclass(frozen=True, kw_only=True)
class Figure3Metrics(Metrics):
    """One input, one target (fig. 3).

    Attributes:
        input: The input.
        target_final_value: Final value of the target.
        epochs: Training epochs.
        mse_per_epoch: Mean squared error of each epoch, during its training.
        mse_after_training: Mean squared error of the trained map's output.
        target: The target, step by step.
        output_after_training: The trained map's output, step by step.
    """

    input: float = metric()
    target_final_value: float = metric()
    epochs: int = metric()
    mse_per_epoch: list[float] = metric()
    mse_after_training: float = metric(better="lower")
    target: list[float] = metric()
    output_after_training: list[float] = metric()


def figure3_metrics(training: SingleTargetTraining) -> Figure3Metrics:
    """The metrics of a single-target training."""
    return Figure3Metrics(
        input=float(training.input),
        target_final_value=float(training.target_final_value),
        epochs=int(training.mse.size),
        mse_per_epoch=training.mse.tolist(),
        mse_after_training=mean_squared_error(training.output, training.target),
        target=training.target.tolist(),
        output_after_training=training.output.tolist(),
    )


@dataclass(frozen=True, kw_only=True)
class Figure4Metrics(Metrics):
    """Two input-target pairs, alternating, then the test inputs (fig. 4).

    Attributes:
        train_inputs: The two trained inputs.
        train_target_final_values: Final values of their targets, in the same order.
        epochs: Training epochs, both pairs together.
        epoch_inputs: Input of each epoch.
        mse_per_epoch: Mean squared error of each epoch, during its training.
        mse_after_training: Mean squared error of the trained map's output, by trained
            input.
        test_inputs: The tested inputs, ascending.
        test_outputs: The trained map's output, step by step, by tested input.
        interpolation: Whether the outputs in between interpolate the trained ones.
    """

    train_inputs: list[float] = metric()
    train_target_final_values: list[float] = metric()
    epochs: int = metric()
    epoch_inputs: list[float] = metric()
    mse_per_epoch: list[float] = metric()
    mse_after_training: dict[str, float] = metric(better="lower")
    test_inputs: list[float] = metric()
    test_outputs: dict[str, list[float]] = metric()
    interpolation: InterpolationMetrics = metric()


def figure4_metrics(training: PairTraining, tolerance: float) -> Figure4Metrics:
    """The metrics of a two-pair training and its test.

    Args:
        training: The training and the test outputs.
        tolerance: Share of the targets' gap the interpolation check allows.
    """
    outputs = training.test_outputs
    return Figure4Metrics(
        train_inputs=[float(x) for x in training.inputs],
        train_target_final_values=[float(v) for v in training.target_final_values],
        epochs=int(training.epoch_inputs.size),
        epoch_inputs=training.epoch_inputs.tolist(),
        mse_per_epoch=training.mse.tolist(),
        mse_after_training={
            input_key(x): mean_squared_error(outputs[x], training.targets[x])
            for x in training.inputs
        },
        test_inputs=sorted(outputs),
        test_outputs={input_key(x): outputs[x].tolist() for x in sorted(outputs)},
        interpolation=interpolation_check(
            outputs, training.inputs, training.target_final_values, tolerance),
    )


@dataclass(frozen=True, kw_only=True)
class ReservoirMetrics(Metrics):
    """The reservoir drawn, and its activity in the test windows.

    Attributes:
        shape: ``[rows, cols]`` of the lattice.
        n_neurons: Lattice neurons.
        n_inhibitory: Inhibitory neurons.
        n_input_sites: Neurons the input layer drives.
        input_sites: Their indices, ascending.
        n_synapses: Lattice synapses.
        spikes_per_window: Spikes of the whole lattice in the window of each test input.
        active_neurons_per_window: Neurons that spiked at least once in that window.
    """

    shape: list[int] = metric()
    n_neurons: int = metric()
    n_inhibitory: int = metric()
    n_input_sites: int = metric()
    input_sites: list[int] = metric()
    n_synapses: int = metric()
    spikes_per_window: dict[str, int] = metric(unit="spikes")
    active_neurons_per_window: dict[str, int] = metric()


def reservoir_metrics(
    reservoir: Reservoir, traces: Mapping[float, ReservoirTrace]
) -> ReservoirMetrics:
    """The reservoir's size and wiring, and its activity in each window of ``traces``."""
    windows = sorted(traces.items())
    return ReservoirMetrics(
        shape=list(reservoir.shape),
        n_neurons=reservoir.n_neurons,
        n_inhibitory=int(reservoir.inhibitory.sum()),
        n_input_sites=int(reservoir.input_sites.size),
        input_sites=reservoir.input_sites.tolist(),
        n_synapses=reservoir.projection.n_synapses,
        spikes_per_window={input_key(x): int(t.spikes.sum()) for x, t in windows},
        active_neurons_per_window={
            input_key(x): int(t.spikes.any(axis=0).sum()) for x, t in windows
        },
    )


@dataclass(frozen=True, kw_only=True)
class MbReadoutMetrics(Metrics):
    """Metrics of ``mb-readout-v1``: figs. 3 and 4 of the mushroom-body paper.

    Attributes:
        experiment: The experiment's id.
        seed: The seed everything was drawn from.
        mse_first_epoch: Mean squared error of fig. 3's first epoch.
        mse_last_epoch: Mean squared error of fig. 3's last epoch.
        mse_ratio_last_to_first: Their ratio; None when the first is 0.
        interpolation_passed: Whether fig. 4's outputs in between interpolate.
        figure3: One input, one target.
        figure4: Two pairs, alternating, and the test inputs.
        reservoir: The reservoir and its activity.
        window_ms: Length of a window.
        wall_seconds: Wall-clock time of the trainings and tests, compilation left out.
        compile_seconds: Time spent compiling kernels in this run (0 once cached).
    """

    experiment: str = metric()
    seed: int = metric()
    mse_first_epoch: float = metric(better="lower")
    mse_last_epoch: float = metric(better="lower")
    mse_ratio_last_to_first: float | None = metric(better="lower")
    interpolation_passed: bool = metric(better="higher")
    figure3: Figure3Metrics = metric()
    figure4: Figure4Metrics = metric()
    reservoir: ReservoirMetrics = metric()
    window_ms: float = metric(unit="ms")
    wall_seconds: float = metric(unit="s")
    compile_seconds: float = metric(unit="s")


def readout_metrics(
    single: SingleTargetTraining,
    pair: PairTraining,
    reservoir: Reservoir,
    *,
    experiment: str,
    seed: int,
    tolerance: float,
    wall_seconds: float,
    compile_seconds: float,
) -> MbReadoutMetrics:
    """The metrics of both trainings over one reservoir.

    Args:
        single: Fig. 3's training.
        pair: Fig. 4's training and test.
        reservoir: The reservoir they read.
        experiment: The experiment's id.
        seed: The seed of the run.
        tolerance: Share of the targets' gap the interpolation check allows.
        wall_seconds: Wall-clock time of the run, s.
        compile_seconds: Compilation time within it, s.
    """
    figure4 = figure4_metrics(pair, tolerance)
    first, last = float(single.mse[0]), float(single.mse[-1])
    return MbReadoutMetrics(
        experiment=experiment,
        seed=seed,
        mse_first_epoch=first,
        mse_last_epoch=last,
        mse_ratio_last_to_first=float(single.mse[-1] / single.mse[0]) if first > 0.0 else None,
        interpolation_passed=figure4.interpolation.passed,
        figure3=figure3_metrics(single),
        figure4=figure4,
        reservoir=reservoir_metrics(reservoir, pair.test_traces),
        window_ms=single.target.size * reservoir.config.dt_ms,
        wall_seconds=wall_seconds,
        compile_seconds=compile_seconds,
    )
