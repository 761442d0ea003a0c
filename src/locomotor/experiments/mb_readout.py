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
  between must interpolate those of 5 and 30 (:func:`interpolation_check`).

Target (section 4, "a cosinusoidal function, whose final value corresponds to the parameter
to be applied"; SPEC C3, "smooth cosinusoidal transitions to a new value"): a half-cosine ramp
from 0 to the final value over the window, ``v (1 - cos(pi (k + 1) / T)) / 2`` at step ``k``
(:func:`cosine_target`). Defaults: 2.5 for (a); 0.5 for input 5 and 4.5 for input 30 in (b),
the larger value for the larger input, as the reservoir's spike rates grow with the input.

Every window starts from rest (the read-outs do not feed back, so each epoch of an input
replays the same reservoir activity) and is simulated anew. All randomness comes from
``options.seed``: the reservoir, the initial weights of (a) and of (b) each from their own
child of ``numpy.random.SeedSequence(seed)``, so one seed gives one result bit for bit.

Outputs in ``options.out_dir``: ``config.json``, ``metrics.json``, ``readout_fig3.npz`` and
``readout_fig4.npz`` (the trained maps, :func:`locomotor.neural.readout.load_readout`),
``windows.npz`` (spikes and synaptic outputs of the test windows) and the plots
``mse.png``, ``target_vs_output.png``, ``raster.png`` and ``interpolation.png``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import start_run
from locomotor.experiments.shape import run_of, write_metrics
from locomotor.neural.izhikevich import IzhikevichMethod
from locomotor.neural.readout import Normalisation, ReadoutMaps, UpdateMode, random_readout
from locomotor.neural.reservoir import (
    ReadoutFilter,
    Reservoir,
    ReservoirConfig,
    ReservoirTrace,
    build_reservoir,
)
from locomotor.sim.jit import compile_seconds

__all__ = [
    "MbReadoutConfig",
    "MbReadoutResult",
    "PreparedRun",
    "compute",
    "cosine_target",
    "interpolation_check",
    "prepare",
    "run",
    "write_plots",
]

EXPERIMENT_ID = "mb-readout-v1"


def _input_key(value: float) -> str:
    """The JSON key of an input value: ``5.0 -> "5"``, ``7.5 -> "7.5"``."""
    return f"{value:g}"


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r}: expected a finite number")
    return float(value)


def _count(name: str, value: object, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} = {value!r}: expected an integer >= {minimum}")


@dataclass(frozen=True)
class MbReadoutConfig:
    """Config of ``mb-readout-v1`` (defaults: the paper's settings; choices documented).

    Attributes:
        lattice_rows: Rows of the lattice (paper: 8), >= 1.
        lattice_cols: Columns of the lattice (paper: 8), >= 1.
        inhibitory_fraction: Share of inhibitory neurons (paper: about 10%), in [0, 1].
        input_fraction: Share of lattice neurons driven by the input (paper: 15%), in (0, 1].
        input_scale: Model current per unit input (see :mod:`locomotor.neural.reservoir`).
        weight_scale: Model current per unit of the paper's lattice weight.
        dt_ms: Integration step, ms (paper: 1.5).
        method: Izhikevich integration scheme (the reservoir's clipped two-half-step one, see
            :class:`~locomotor.neural.reservoir.ReservoirConfig`).
        readout_filter: How the lattice's spikes become the synaptic outputs ``z``.
        window_steps: Steps per window (paper: 100, i.e. 150 ms), >= 2.
        eta: LMS learning rate (paper: 0.5), > 0.
        update: LMS at every step or once per window.
        normalisation: Scaling of the LMS step (see :mod:`locomotor.neural.readout`).
        single_input: Input of (a).
        single_target: Final value of the target of (a).
        single_epochs: Epochs of (a) (paper: 100), >= 1.
        pair_inputs: The two inputs of (b) (paper: 5 and 30), distinct.
        pair_targets: Final values of their targets, distinct.
        pair_epochs: Alternating epochs of (b) (paper: 400), >= 2.
        test_inputs: Inputs tested after (b) (paper: 5, 7, 10, 13, 15, 20, 30); must include
            both pair inputs.
        interpolation_tolerance: Share of the targets' gap an interpolated output may stray
            outside the band of the trained outputs or out of order, >= 0.
    """

    lattice_rows: int = 8
    lattice_cols: int = 8
    inhibitory_fraction: float = 0.1
    input_fraction: float = 0.15
    input_scale: float = 7.5
    weight_scale: float = 20.0
    dt_ms: float = 1.5
    method: IzhikevichMethod = IzhikevichMethod.HALF_STEP_V_CLIPPED
    readout_filter: ReadoutFilter = ReadoutFilter.SUMMED_ALPHA
    window_steps: int = 100
    eta: float = 0.5
    update: UpdateMode = UpdateMode.PER_STEP
    normalisation: Normalisation = Normalisation.FAN_IN
    single_input: float = 5.0
    single_target: float = 2.5
    single_epochs: int = 100
    pair_inputs: tuple[float, ...] = (5.0, 30.0)
    pair_targets: tuple[float, ...] = (0.5, 4.5)
    pair_epochs: int = 400
    test_inputs: tuple[float, ...] = (5.0, 7.0, 10.0, 13.0, 15.0, 20.0, 30.0)
    interpolation_tolerance: float = 0.1

    def __post_init__(self) -> None:
        _count("lattice_rows", self.lattice_rows, 1)
        _count("lattice_cols", self.lattice_cols, 1)
        _count("window_steps", self.window_steps, 2)  # the check needs a second half
        _count("single_epochs", self.single_epochs, 1)
        _count("pair_epochs", self.pair_epochs, 2)  # each pair at least once
        eta = _finite("eta", self.eta)
        if not eta > 0.0:
            raise ConfigError(f"eta = {self.eta!r}: expected a learning rate > 0")
        for name in ("single_input", "single_target"):
            _finite(name, getattr(self, name))
        for name in ("pair_inputs", "pair_targets"):
            values = tuple(getattr(self, name))
            if len(values) != 2:
                raise ConfigError(f"{name} = {values!r}: expected exactly two values")
            for value in values:
                _finite(name, value)
            if values[0] == values[1]:
                raise ConfigError(f"{name} = {values!r}: expected two different values")
        if not self.test_inputs:
            raise ConfigError("test_inputs = (): expected at least the two pair inputs")
        for value in self.test_inputs:
            _finite("test_inputs", value)
        missing = [x for x in self.pair_inputs if x not in self.test_inputs]
        if missing:
            raise ConfigError(
                f"test_inputs = {tuple(self.test_inputs)!r}: expected it to include the pair "
                f"inputs {tuple(self.pair_inputs)!r} (the interpolation band), missing {missing}"
            )
        tolerance = _finite("interpolation_tolerance", self.interpolation_tolerance)
        if tolerance < 0.0:
            raise ConfigError(
                f"interpolation_tolerance = {tolerance!r}: expected a share of the gap >= 0"
            )
        self.reservoir_config()  # the reservoir's own checks (fractions, scales, dt)

    def reservoir_config(self) -> ReservoirConfig:
        """The reservoir parameters this config describes.

        Raises:
            ConfigError: On a value the reservoir refuses (the message names the field).
        """
        try:
            return ReservoirConfig(
                shape=(self.lattice_rows, self.lattice_cols),
                inhibitory_fraction=self.inhibitory_fraction,
                input_fraction=self.input_fraction,
                input_scale=self.input_scale,
                weight_scale=self.weight_scale,
                dt_ms=self.dt_ms,
                method=self.method,
                readout_filter=self.readout_filter,
            )
        except ValueError as error:
            raise ConfigError(str(error)) from None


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


def interpolation_check(
    outputs: Mapping[float, np.ndarray],
    trained_inputs: tuple[float, float],
    trained_targets: tuple[float, float],
    tolerance: float = 0.1,
) -> dict[str, Any]:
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
        A JSON-ready dict: ``passed``, ``between_passed``, ``ordered_passed``, margins
        overall and per input or pair (output units, and as a share of the gap), the allowed
        deviation, the gap, the steps checked and the mean output of each input there.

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
        f"{_input_key(a)}-{_input_key(b)}": float(np.min(direction * (y[b] - y[a])))
        for a, b in zip(tested, tested[1:], strict=False)
    }
    between_margin = min(between.values(), default=math.inf)
    order_margin = min(order.values(), default=math.inf)
    between_passed = bool(between_margin >= -allowed)
    ordered_passed = bool(order_margin >= -allowed)
    return {
        "passed": between_passed and ordered_passed,
        "between_passed": between_passed,
        "ordered_passed": ordered_passed,
        "between_margin": between_margin if inside else None,
        "between_margin_fraction_of_gap": between_margin / gap if inside else None,
        "between_margin_per_input": {_input_key(x): m for x, m in between.items()},
        "order_margin": order_margin if order else None,
        "order_margin_fraction_of_gap": order_margin / gap if order else None,
        "order_margin_per_pair": order,
        "allowed_deviation": allowed,
        "tolerance_fraction_of_gap": tolerance,
        "targets_gap": gap,
        "checked_steps": [n_steps // 2, n_steps],
        "mean_output_checked_steps": {_input_key(x): float(np.mean(y[x])) for x in sorted(y)},
    }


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
    reservoir = build_reservoir(config.reservoir_config(), reservoir_rng)

    def readout(name: str, rng: np.random.Generator) -> ReadoutMaps:
        return random_readout(
            reservoir.n_neurons,
            [name],
            rng,
            eta=config.eta,
            mode=config.update,
            normalisation=config.normalisation,
            reservoir_shape=reservoir.shape,
        )

    return PreparedRun(
        config=config,
        seed=seed,
        reservoir=reservoir,
        readout_single=readout("figure3", single_rng),
        readout_pair=readout("figure4", pair_rng),
    )


@dataclass(frozen=True, eq=False)
class MbReadoutResult:
    """What :func:`compute` produced: the metrics and the arrays behind the plots.

    Attributes:
        metrics: JSON-ready metrics (``metrics.json``).
        single_mse: (epochs,) MSE of each epoch of (a).
        single_target: (T,) target of (a).
        single_output: (T,) output of (a) after training.
        single_trace: Reservoir window of (a)'s input.
        pair_mse: (epochs,) MSE of each epoch of (b).
        pair_epoch_inputs: (epochs,) input of each epoch of (b).
        pair_targets: Target (T,) of each pair input.
        test_outputs: Output (T,) of each test input after (b).
        test_traces: Reservoir window of each test input.
        readout_single: Trained read-out of (a).
        readout_pair: Trained read-out of (b).
        prepared: The run it came from: config, seed and reservoir.
    """

    metrics: dict[str, Any]
    single_mse: np.ndarray
    single_target: np.ndarray
    single_output: np.ndarray
    single_trace: ReservoirTrace
    pair_mse: np.ndarray
    pair_epoch_inputs: np.ndarray
    pair_targets: dict[float, np.ndarray]
    test_outputs: dict[float, np.ndarray]
    test_traces: dict[float, ReservoirTrace]
    readout_single: ReadoutMaps
    readout_pair: ReadoutMaps
    prepared: PreparedRun


def compute(prepared: PreparedRun) -> MbReadoutResult:
    """Train (a) and (b), test (b), and gather the metrics (writes nothing).

    Args:
        prepared: From :func:`prepare`; its read-outs are copied, not trained in place.

    Returns:
        The result.
    """
    compiled_before, start = compile_seconds(), time.perf_counter()
    config, reservoir = prepared.config, prepared.reservoir
    n_steps = config.window_steps

    # (a) figure 3: one input, one target, every epoch a fresh window from rest.
    single = prepared.readout_single.copy()
    single_target = cosine_target(config.single_target, n_steps)
    single_mse = np.array(
        [
            single.train_window(reservoir.run(config.single_input, n_steps).z, single_target)[0]
            for _ in range(config.single_epochs)
        ]
    )
    single_trace = reservoir.run(config.single_input, n_steps)
    single_output = single.output(single_trace.z)[:, 0]

    # (b) figure 4: two pairs, alternating epoch by epoch, the first pair first.
    pair = prepared.readout_pair.copy()
    pair_inputs = tuple(float(x) for x in config.pair_inputs)
    pair_targets = {
        x: cosine_target(v, n_steps) for x, v in zip(pair_inputs, config.pair_targets, strict=True)
    }
    epoch_inputs = np.array([pair_inputs[e % 2] for e in range(config.pair_epochs)])
    pair_mse = np.array(
        [pair.train_window(reservoir.run(x, n_steps).z, pair_targets[x])[0] for x in epoch_inputs]
    )
    test_traces = {float(x): reservoir.run(x, n_steps) for x in config.test_inputs}
    test_outputs = {x: pair.output(trace.z)[:, 0] for x, trace in test_traces.items()}
    interpolation = interpolation_check(
        test_outputs,
        pair_inputs,  # type: ignore[arg-type]
        tuple(config.pair_targets),  # type: ignore[arg-type]
        config.interpolation_tolerance,
    )
    # A first run's numba compilation is an install's cost: reported apart.
    compiled = compile_seconds() - compiled_before
    wall_seconds = time.perf_counter() - start - compiled

    def mse(output: np.ndarray, target: np.ndarray) -> float:
        return float(np.mean((output - target) ** 2))

    metrics: dict[str, Any] = {
        "experiment": EXPERIMENT_ID,
        "seed": prepared.seed,
        "mse_first_epoch": float(single_mse[0]),
        "mse_last_epoch": float(single_mse[-1]),
        "mse_ratio_last_to_first": float(single_mse[-1] / single_mse[0])
        if single_mse[0] > 0.0
        else None,
        "interpolation_passed": interpolation["passed"],
        "figure3": {
            "input": float(config.single_input),
            "target_final_value": float(config.single_target),
            "epochs": config.single_epochs,
            "mse_per_epoch": single_mse.tolist(),
            "mse_after_training": mse(single_output, single_target),
            "target": single_target.tolist(),
            "output_after_training": single_output.tolist(),
        },
        "figure4": {
            "train_inputs": list(pair_inputs),
            "train_target_final_values": [float(v) for v in config.pair_targets],
            "epochs": config.pair_epochs,
            "epoch_inputs": epoch_inputs.tolist(),
            "mse_per_epoch": pair_mse.tolist(),
            "mse_after_training": {
                _input_key(x): mse(test_outputs[x], pair_targets[x]) for x in pair_inputs
            },
            "test_inputs": sorted(test_outputs),
            "test_outputs": {_input_key(x): test_outputs[x].tolist() for x in sorted(test_outputs)},
            "interpolation": interpolation,
        },
        "reservoir": {
            "shape": list(reservoir.shape),
            "n_neurons": reservoir.n_neurons,
            "n_inhibitory": int(reservoir.inhibitory.sum()),
            "n_input_sites": int(reservoir.input_sites.size),
            "input_sites": reservoir.input_sites.tolist(),
            "n_synapses": reservoir.projection.n_synapses,
            "spikes_per_window": {
                _input_key(x): int(t.spikes.sum()) for x, t in sorted(test_traces.items())
            },
            "active_neurons_per_window": {
                _input_key(x): int(t.spikes.any(axis=0).sum())
                for x, t in sorted(test_traces.items())
            },
        },
        "window_ms": n_steps * config.dt_ms,
        "wall_seconds": wall_seconds,
        "compile_seconds": compiled,
    }
    return MbReadoutResult(
        metrics=metrics,
        single_mse=single_mse,
        single_target=single_target,
        single_output=single_output,
        single_trace=single_trace,
        pair_mse=pair_mse,
        pair_epoch_inputs=epoch_inputs,
        pair_targets=pair_targets,
        test_outputs=test_outputs,
        test_traces=test_traces,
        readout_single=single,
        readout_pair=pair,
        prepared=prepared,
    )


def _raster(ax: Any, trace: ReservoirTrace, inhibitory: np.ndarray, title: str) -> None:
    steps, neurons = np.nonzero(trace.spikes)
    colours = np.where(inhibitory[neurons], "tab:red", "black")
    ax.scatter(steps * trace.dt_ms, neurons, s=2.0, c=colours, marker="|", linewidths=0.8)
    ax.set_xlim(0.0, trace.n_steps * trace.dt_ms)
    ax.set_ylim(-0.5, trace.spikes.shape[1] - 0.5)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("lattice neuron")
    ax.set_title(title)


def write_plots(result: MbReadoutResult, reservoir: Reservoir, out_dir: Path) -> list[str]:
    """MSE curves, target vs output, lattice raster and the interpolation family.

    Args:
        result: From :func:`compute`.
        reservoir: The reservoir (for the neuron types of the raster).
        out_dir: Folder to write the PNGs to.

    Returns:
        The file names written.
    """
    from matplotlib.figure import Figure

    dt = reservoir.config.dt_ms
    time_ms = np.arange(1, result.single_target.size + 1) * dt
    fig3, fig4 = result.metrics["figure3"], result.metrics["figure4"]

    figure = Figure(figsize=(10, 3.6), layout="constrained")
    left, right = figure.subplots(1, 2)
    left.semilogy(np.arange(1, result.single_mse.size + 1), result.single_mse)
    left.set_title(f"(a) one input ({fig3['input']:g}): MSE per epoch")
    for x in sorted(result.pair_targets):
        epochs = np.flatnonzero(result.pair_epoch_inputs == x)
        right.semilogy(epochs + 1, result.pair_mse[epochs], label=f"input {x:g}")
    right.set_title("(b) two pairs, alternating: MSE per epoch")
    right.legend()
    for ax in (left, right):
        ax.set_xlabel("epoch")
        ax.set_ylabel("mean squared error")
    figure.savefig(out_dir / "mse.png", dpi=120)

    figure = Figure(figsize=(10, 3.6), layout="constrained")
    left, right = figure.subplots(1, 2)
    left.plot(time_ms, result.single_target, "k--", label="target")
    left.plot(time_ms, result.single_output, label="output")
    left.set_title(f"(a) after {fig3['epochs']} epochs")
    for x, target in sorted(result.pair_targets.items()):
        (line,) = right.plot(time_ms, result.test_outputs[x], label=f"output, input {x:g}")
        right.plot(time_ms, target, "--", color=line.get_color(), label=f"target, input {x:g}")
    right.set_title(f"(b) after {fig4['epochs']} epochs")
    for ax in (left, right):
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("output")
        ax.legend(fontsize=8)
    figure.savefig(out_dir / "target_vs_output.png", dpi=120)

    pair_low, pair_high = sorted(result.pair_targets)
    figure = Figure(figsize=(12, 4), layout="constrained")
    axes = figure.subplots(1, 3, sharey=True)
    _raster(axes[0], result.single_trace, reservoir.inhibitory, f"(a) input {fig3['input']:g}")
    for ax, x in zip(axes[1:], (pair_low, pair_high), strict=True):
        _raster(ax, result.test_traces[x], reservoir.inhibitory, f"(b) test input {x:g}")
    figure.suptitle("lattice spikes (inhibitory neurons in red)")
    figure.savefig(out_dir / "raster.png", dpi=120)

    figure = Figure(figsize=(7, 4.5), layout="constrained")
    ax = figure.subplots()
    for x, output in sorted(result.test_outputs.items()):
        ax.plot(time_ms, output, label=f"input {x:g}")
    for target in result.pair_targets.values():
        ax.plot(time_ms, target, "k--", linewidth=0.8)
    half = time_ms[time_ms.size // 2]
    ax.axvspan(half, time_ms[-1], color="0.92", zorder=0, label="checked")
    passed = "passed" if fig4["interpolation"]["passed"] else "failed"
    ax.set_title(f"(b) test inputs after training on {pair_low:g} and {pair_high:g} ({passed})")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("output")
    ax.legend(fontsize=8)
    figure.savefig(out_dir / "interpolation.png", dpi=120)
    return ["mse.png", "target_vs_output.png", "raster.png", "interpolation.png"]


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
    prepared = result.prepared
    out_dir = start_run(out_dir, prepared.config, prepared.seed)
    result.readout_single.save(out_dir / "readout_fig3.npz")
    result.readout_pair.save(out_dir / "readout_fig4.npz")
    inputs = sorted(result.test_traces)
    np.savez_compressed(
        out_dir / "windows.npz",
        inputs=np.array(inputs),
        spikes=np.stack([result.test_traces[x].spikes for x in inputs]),
        z=np.stack([result.test_traces[x].z for x in inputs]),
        inhibitory=prepared.reservoir.inhibitory,
        dt_ms=np.array(prepared.config.dt_ms),
    )
    write_plots(result, prepared.reservoir, out_dir)
    return write_metrics(out_dir, result.metrics)


run = run_of(evaluate, report)
