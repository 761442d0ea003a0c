"""Experiment ``mb-readout-v1``: the mushroom-body reservoir learns cosinusoidal targets.

Reproduces figures 3 and 4 of the mushroom-body motor-learning model of Arena et al. (2017),
sections 3.3-4 (the liquid-state-machine part; SPEC C3):

* (a) figure 3: one constant input (default 5), one read-out map learns a cosinusoidal target
  over the 150 ms window (100 steps of 1.5 ms) in 100 epochs; the MSE of every epoch is
  recorded (``mse_first_epoch``, ``mse_last_epoch``);
* (b) figure 4: one read-out map learns two input-target pairs (inputs 5 and 30, two
  different cosinusoidal targets), the pairs alternating epoch by epoch for 400 epochs
  ("For each epoch we provided alternatively either one or the other input-target pair");
  then the inputs 5, 7, 10, 13, 15, 20 and 30 are tested, and the outputs of the inputs in
  between must interpolate those of 5 and 30
  (:func:`locomotor.analysis.readout.interpolation_check`).

Target (section 4, "a cosinusoidal function, whose final value corresponds to the parameter
to be applied"; SPEC C3, "smooth cosinusoidal transitions to a new value"): a half-cosine ramp
from 0 to the final value over the window, ``v (1 - cos(pi (k + 1) / T)) / 2`` at step ``k``
(:func:`cosine_target`). Defaults: 2.5 for (a); 0.5 for input 5 and 4.5 for input 30 in (b),
the larger value for the larger input, as the reservoir's spike rates grow with the input.

Every window starts from rest (the read-outs do not feed back, so each epoch of an input
replays the same reservoir activity) and is simulated anew. All randomness comes from
``options.seed``: the reservoir, the initial weights of (a) and of (b) each from their own
child of ``numpy.random.SeedSequence(seed)``, so one seed gives one result bit for bit.

The config is the reservoir's own parameters (``reservoir``, a
:class:`~locomotor.neural.reservoir.ReservoirConfig`), the read-outs' learning rule
(``readout``, :class:`~locomotor.neural.readout.ReadoutSettings`), the window and the two
protocols (``figure3``, ``figure4``). The metrics
(:class:`~locomotor.analysis.readout.MbReadoutMetrics`) are measured in
:mod:`locomotor.analysis.readout`, the plots drawn in :mod:`locomotor.analysis.readout_plots`.

Outputs in ``options.out_dir``: ``config.json``, ``metrics.json``, ``readout_fig3.npz`` and
``readout_fig4.npz`` (the trained maps, :func:`locomotor.neural.readout.load_readout`),
``windows.npz`` (spikes and synaptic outputs of the test windows) and the plots
``mse.png``, ``target_vs_output.png``, ``raster.png`` and ``interpolation.png``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.analysis.readout import (
    MbReadoutMetrics,
    PairTraining,
    SingleTargetTraining,
    readout_metrics,
)
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.readout import ReadoutMaps, ReadoutSettings
from locomotor.neural.reservoir import Reservoir, ReservoirConfig, build_reservoir
from locomotor.neural.validation import declared_numbers
from locomotor.parameters import check_fields, param
from locomotor.sim.jit import compile_seconds

__all__ = [
    "MbReadoutConfig",
    "MbReadoutResult",
    "PairProtocol",
    "PreparedRun",
    "SingleTargetProtocol",
    "compute",
    "cosine_target",
    "evaluate",
    "prepare",
    "report",
    "run",
]

EXPERIMENT_ID = "mb-readout-v1"


@dataclass(frozen=True)
class SingleTargetProtocol:
    """Fig. 3: one constant input, one cosinusoidal target, one read-out map.

    Attributes:
        single_input: The input (the paper's "mA", see :mod:`locomotor.neural.reservoir`).
        single_target: Final value of the target.
        single_epochs: Training epochs (paper: 100).
    """

    single_input: float = param(5.0)
    single_target: float = param(2.5)
    single_epochs: int = param(100, low=1, integer=True)

    def __post_init__(self) -> None:
        check_fields(self)
        declared_numbers(self)


@dataclass(frozen=True)
class PairProtocol:
    """Fig. 4: two input-target pairs, alternating epoch by epoch, then the test inputs.

    Attributes:
        pair_inputs: The two inputs (paper: 5 and 30), distinct.
        pair_targets: Final values of their targets, distinct.
        pair_epochs: Alternating epochs, the first pair first (paper: 400; each pair at
            least once).
        test_inputs: Inputs tested after training (paper: 5, 7, 10, 13, 15, 20, 30); must
            include both pair inputs.
        interpolation_tolerance: Share of the targets' gap an interpolated output may stray
            outside the band of the trained outputs or out of order.
    """

    pair_inputs: tuple[float, ...] = param((5.0, 30.0))
    pair_targets: tuple[float, ...] = param((0.5, 4.5))
    pair_epochs: int = param(400, low=2, integer=True)
    test_inputs: tuple[float, ...] = param((5.0, 7.0, 10.0, 13.0, 15.0, 20.0, 30.0))
    interpolation_tolerance: float = param(0.1, low=0.0)

    def __post_init__(self) -> None:
        for name in ("pair_inputs", "pair_targets", "test_inputs"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        check_fields(self)
        declared_numbers(self)
        for name in ("pair_inputs", "pair_targets"):
            values = getattr(self, name)
            if len(values) != 2 or values[0] == values[1]:
                raise ValueError(f"{name} = {values!r}: expected two different values")
        missing = [x for x in self.pair_inputs if x not in self.test_inputs]
        if missing:
            raise ValueError(
                f"test_inputs = {self.test_inputs!r}: expected it to include the pair "
                f"inputs {self.pair_inputs!r} (the interpolation band), missing {missing}"
            )


@dataclass(frozen=True)
class MbReadoutConfig:
    """Config of ``mb-readout-v1`` (defaults: the paper's settings; choices documented).

    Attributes:
        reservoir: The lattice (``reservoir.lattice_rows``, ``reservoir.dt_ms``, its input
            and weight scales...).
        readout: The read-outs' LMS rule (``readout.eta``, ``readout.update``,
            ``readout.normalisation``).
        window_steps: Steps per window (paper: 100, i.e. 150 ms at 1.5 ms); the
            interpolation check needs a second half.
        figure3: Fig. 3's protocol, one input and one target.
        figure4: Fig. 4's protocol, two alternating pairs and the test inputs.
    """

    reservoir: ReservoirConfig = field(default_factory=ReservoirConfig)
    readout: ReadoutSettings = field(default_factory=ReadoutSettings)
    window_steps: int = param(100, unit="steps", low=2, integer=True)
    figure3: SingleTargetProtocol = field(default_factory=SingleTargetProtocol)
    figure4: PairProtocol = field(default_factory=PairProtocol)

    def __post_init__(self) -> None:
        try:
            check_fields(self)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        for name, kind in (("reservoir", ReservoirConfig), ("readout", ReadoutSettings),
                           ("figure3", SingleTargetProtocol), ("figure4", PairProtocol)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name} = {getattr(self, name)!r}: expected a "
                                  f"{kind.__name__}")


def cosine_target(final_value: float, n_steps: int) -> np.ndarray:
    """Half-cosine ramp from 0 to ``final_value`` over a window of ``n_steps`` steps.

    Args:
        final_value: Value reached at the last step.
        n_steps: Steps in the window.

    Returns:
        (n_steps,) ``final_value (1 - cos(pi (k + 1) / n_steps)) / 2``, k = 0 .. n_steps - 1.
    """
    phase = np.pi * np.arange(1, n_steps + 1) / n_steps
    return final_value * 0.5 * (1.0 - np.cos(phase))


@dataclass(frozen=True, eq=False)
class PreparedRun:
    """Everything a run needs, built and checked before any file is written.

    Attributes:
        config: The config.
        seed: The seed everything was drawn from.
        reservoir: The reservoir.
        readout_single: Initial read-out of (a), one map.
        readout_pair: Initial read-out of (b), one map.
    """

    config: MbReadoutConfig
    seed: int
    reservoir: Reservoir
    readout_single: ReadoutMaps
    readout_pair: ReadoutMaps


def prepare(config: MbReadoutConfig, seed: int) -> PreparedRun:
    """Build the reservoir and the initial read-outs from the seed (raises on bad input).

    Args:
        config: The config.
        seed: Seed of every random number of the run.

    Returns:
        The prepared run.

    Raises:
        ConfigError: On a bad config or seed.
    """
    if not isinstance(config, MbReadoutConfig):
        raise ConfigError(f"config: expected an MbReadoutConfig, got {type(config).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: expected an integer >= 0")
    reservoir_rng, single_rng, pair_rng = (
        np.random.default_rng(child) for child in np.random.SeedSequence(seed).spawn(3)
    )
    reservoir = build_reservoir(config.reservoir, reservoir_rng)

    def readout(name: str, rng: np.random.Generator) -> ReadoutMaps:
        return config.readout.random_maps(reservoir.n_neurons, [name], rng,
                                          reservoir_shape=reservoir.shape)

    return PreparedRun(
        config=config,
        seed=seed,
        reservoir=reservoir,
        readout_single=readout("figure3", single_rng),
        readout_pair=readout("figure4", pair_rng),
    )


@dataclass(frozen=True, eq=False)
class MbReadoutResult:
    """What :func:`compute` produced: the metrics and the trainings behind them.

    Attributes:
        metrics: The metrics (``metrics.json``).
        single: Fig. 3's training: errors, target, output and window.
        pair: Fig. 4's training and test: errors, targets, test outputs and windows.
        readout_single: Trained read-out of (a).
        readout_pair: Trained read-out of (b).
        prepared: The run it came from: config, seed and reservoir.
    """

    metrics: MbReadoutMetrics
    single: SingleTargetTraining
    pair: PairTraining
    readout_single: ReadoutMaps
    readout_pair: ReadoutMaps
    prepared: PreparedRun


def _train_single(prepared: PreparedRun, readout: ReadoutMaps) -> SingleTargetTraining:
    """(a) fig. 3: one input, one target, every epoch a fresh window from rest."""
    config, reservoir = prepared.config, prepared.reservoir
    protocol, n_steps = config.figure3, config.window_steps
    target = cosine_target(protocol.single_target, n_steps)
    mse = np.array([
        readout.train_window(reservoir.run(protocol.single_input, n_steps).z, target)[0]
        for _ in range(protocol.single_epochs)
    ])
    trace = reservoir.run(protocol.single_input, n_steps)
    return SingleTargetTraining(
        input=protocol.single_input, target_final_value=protocol.single_target, target=target,
        mse=mse, output=readout.output(trace.z)[:, 0], trace=trace,
    )


def _train_pair(prepared: PreparedRun, readout: ReadoutMaps) -> PairTraining:
    """(b) fig. 4: two pairs, alternating epoch by epoch, the first pair first; then tests."""
    config, reservoir = prepared.config, prepared.reservoir
    protocol, n_steps = config.figure4, config.window_steps
    inputs = tuple(float(x) for x in protocol.pair_inputs)
    targets = {
        x: cosine_target(v, n_steps) for x, v in zip(inputs, protocol.pair_targets, strict=True)
    }
    epoch_inputs = np.array([inputs[e % 2] for e in range(protocol.pair_epochs)])
    mse = np.array(
        [readout.train_window(reservoir.run(x, n_steps).z, targets[x])[0] for x in epoch_inputs]
    )
    traces = {float(x): reservoir.run(x, n_steps) for x in protocol.test_inputs}
    return PairTraining(
        inputs=inputs,  # type: ignore[arg-type]  # two, as the protocol checks
        target_final_values=tuple(protocol.pair_targets),  # type: ignore[arg-type]
        targets=targets, epoch_inputs=epoch_inputs, mse=mse,
        test_outputs={x: readout.output(trace.z)[:, 0] for x, trace in traces.items()},
        test_traces=traces,
    )


def compute(prepared: PreparedRun) -> MbReadoutResult:
    """Train (a) and (b), test (b), and measure them (writes nothing).

    Args:
        prepared: From :func:`prepare`; its read-outs are copied, not trained in place.

    Returns:
        The result.
    """
    compiled_before, start = compile_seconds(), time.perf_counter()
    single_readout, pair_readout = prepared.readout_single.copy(), prepared.readout_pair.copy()
    single = _train_single(prepared, single_readout)
    pair = _train_pair(prepared, pair_readout)
    # A first run's numba compilation is an install's cost: reported apart.
    compiled = compile_seconds() - compiled_before
    metrics = readout_metrics(
        single, pair, prepared.reservoir, experiment=EXPERIMENT_ID, seed=prepared.seed,
        tolerance=prepared.config.figure4.interpolation_tolerance,
        wall_seconds=time.perf_counter() - start - compiled, compile_seconds=compiled,
    )
    return MbReadoutResult(metrics, single, pair, single_readout, pair_readout, prepared)


def evaluate(config: MbReadoutConfig, seed: int = 0) -> MbReadoutResult:
    """Train and test the read-outs in memory: config and seed in, result and metrics out.

    Raises:
        ConfigError: On a bad config or seed, before anything runs.
    """
    return compute(prepare(config, seed))


def report(result: MbReadoutResult, out_dir: Path | str) -> dict[str, Any]:
    """Write a run's files into ``out_dir``; its metrics.

    Writes config.json, the trained read-outs (``readout_fig3.npz``, ``readout_fig4.npz``),
    the test windows (``windows.npz``), the PNGs and metrics.json.
    """
    from locomotor.analysis.readout_plots import write_readout_plots

    prepared, pair = result.prepared, result.pair
    out_dir = start_run(out_dir, prepared.config, prepared.seed)
    result.readout_single.save(out_dir / "readout_fig3.npz")
    result.readout_pair.save(out_dir / "readout_fig4.npz")
    inputs = sorted(pair.test_traces)
    np.savez_compressed(
        out_dir / "windows.npz",
        inputs=np.array(inputs),
        spikes=np.stack([pair.test_traces[x].spikes for x in inputs]),
        z=np.stack([pair.test_traces[x].z for x in inputs]),
        inhibitory=prepared.reservoir.inhibitory,
        dt_ms=np.array(prepared.config.reservoir.dt_ms),
    )
    write_readout_plots(result.single, pair, prepared.reservoir.inhibitory,
                        result.metrics.interpolation_passed, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
