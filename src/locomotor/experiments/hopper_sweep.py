"""Experiment ``hopper-sweep-v1``: the open-loop hopper's regimes as the hip frequency moves.

The hopper (:func:`~locomotor.bodies.hopper.paper_hopper`) on flat ground is driven open
loop by its hip oscillator, P(t) = A sin(2 pi f t) + B
(:class:`~locomotor.control.hip_oscillator.HipOscillator`), one run per frequency of the
band ``f_low .. f_high`` in steps of ``f_step`` (the paper's eq. 2.1 and fig. 2.2). Each run
lasts ``duration`` seconds; the strides of the hops that start after ``settle_s`` are
classified from their return map (:mod:`locomotor.analysis.hop_regimes`: forward,
backward, period-2, period-3, higher-period, chaotic or aperiodic). With ``lyapunov`` on, a
twin of the run, started equal, is perturbed at ``settle_s`` and stepped in lockstep for
``lyapunov_s`` seconds (Benettin, :func:`~locomotor.analysis.hop_regimes.benettin`): its
largest Lyapunov exponent, per hip cycle, tells a chaotic band from an aperiodic one.

Lyapunov state metric: every joint position but the trunk's fore-aft slide (the ground is
flat, so a shift along it changes nothing: a neutral direction), in m and rad, and every
joint velocity over the hip's angular frequency ``2 pi f`` (m and rad again). The hip
servo's target (the integrating actuator's state) is left out and never perturbed: the
open-loop command alone drives it, so it is the same in both twins (part of the forcing,
not of the hopping state), and a difference put into it would persist unchanged. The twin
starts :data:`LYAPUNOV_D0` away along the diagonal of that metric and is renormalised after
every control step (10 ms): within a step the separation grows by a factor of at most
about 70 at a landing (measured with a 0.5 ms physics step), which a d0 of 1e-7 keeps
linear (1e-8 gives the same exponents; 1e-6 and more do not).

Rates: the body's physics step (0.25 ms), a 10 ms control step, a sample every 10 ms. The
world is a flat plane of half-size ``max(200 m, 5 m/s x duration)``, large enough that the
foot's clearance rays never run off it (the hopper travels at about 1 m/s).

Outputs: ``config.json``, ``metrics.json`` (per frequency: regime, period, strides,
exponent; the regimes found and their bands), ``strides.npz`` (every measured stride with
its frequency), ``bifurcation.png`` and ``timeseries.png``. The sweep is deterministic:
the seed is recorded and drives the loops' generators, which draw nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from locomotor.analysis.hop_plots import write_hop_plots
from locomotor.analysis.hop_regimes import (
    TOO_FEW_HOPS,
    LyapunovEstimate,
    StrideRegime,
    benettin,
    classify_strides,
)
from locomotor.analysis.hops import landings
from locomotor.bodies.hopper import HOPPER_PRESETS, HopperSpec
from locomotor.control.hip_oscillator import HipOscillator
from locomotor.experiments.checks import check_seed, check_tree, checked_config
from locomotor.experiments.config import ConfigError
from locomotor.experiments.output import ProgressBar, start_run
from locomotor.experiments.registry import RunOptions
from locomotor.experiments.shape import write_metrics
from locomotor.metrics import Metrics, metric
from locomotor.parameters import param
from locomotor.sim.loop import ClosedLoop, legged_loop
from locomotor.sim.model import BodyModel, build_body_model
from locomotor.sim.rates import Rates
from locomotor.worlds.terrain import FlatWorld

EXPERIMENT_ID = "hopper-sweep-v1"

CONTROL_DT = 0.01
"""Control step and recording interval, s."""

LYAPUNOV_D0 = 1e-7
"""Separation of the twins after each renormalisation, in the state metric."""

LYAPUNOV_EVERY = 1
"""Control steps between two renormalisations."""

TRACE_S = 3.0
"""Seconds at the end of each run kept for the time-series figure."""

MAX_FREQUENCIES = 400
"""Most frequencies one sweep may hold (a guard against a tiny ``f_step``)."""

WORLD_SPEED_M_S = 5.0
"""Speed the plane's half-size allows for over the whole run, m/s (the hopper does ~1)."""


@dataclass(frozen=True)
class HopperSweepConfig:
    """Config of ``hopper-sweep-v1``.

    Attributes:
        body: Hopper preset (``paper``; a preset must measure its foot's clearance).
        amplitude: Hip oscillation amplitude A, rad.
        offset: Hip oscillation offset B, rad (positive: foot forward).
        f_low: Lowest hip frequency of the sweep, Hz.
        f_high: Highest hip frequency (included where the steps reach it), Hz.
        f_step: Frequency step, Hz.
        duration: Simulated time per frequency, s.
        settle_s: Time left out before the strides are measured (the transient), s.
        min_hops: Least number of measured hops: a duration that cannot hold as many after
            ``settle_s`` at ``f_low`` (one hop per hip cycle) is refused, and a run
            measuring fewer is ``too-few-hops``.
        lyapunov: Whether to estimate the largest Lyapunov exponent of each frequency.
        lyapunov_s: Time the twin runs are measured for, from ``settle_s``, s.
    """

    body: str = "paper"
    amplitude: float = param(0.52, unit="rad", low=0.0, high=1.0, low_open=True)
    offset: float = param(-0.05, unit="rad", low=-0.5, high=0.5)
    f_low: float = param(2.30, unit="Hz", low=0.0, low_open=True)
    f_high: float = param(3.20, unit="Hz", low=0.0, low_open=True)
    f_step: float = param(0.025, unit="Hz", low=0.0, low_open=True)
    duration: float = param(40.0, unit="s", low=0.0, high=3600.0, low_open=True)
    settle_s: float = param(15.0, unit="s", low=0.0)
    min_hops: int = param(50, low=50, integer=True)
    lyapunov: bool = True
    lyapunov_s: float = param(25.0, unit="s", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field and how they fit together (on construction and by the run).

        Raises:
            ConfigError: Naming the first bad key, its value and what was expected.
        """
        check_hopper_body(self.body, clearance=True)
        if not isinstance(self.lyapunov, bool):
            raise ConfigError(f"lyapunov = {self.lyapunov!r}: expected true or false")
        check_tree(self, {})
        if self.f_high < self.f_low:
            raise ConfigError(f"f_high = {self.f_high!r}: expected >= f_low = {self.f_low!r} Hz")
        n = _n_frequencies(self.f_low, self.f_high, self.f_step)
        if n > MAX_FREQUENCIES:
            raise ConfigError(f"f_step = {self.f_step!r}: the band would hold {n} frequencies, "
                              f"expected at most {MAX_FREQUENCIES}")
        if not self.settle_s < self.duration:
            raise ConfigError(f"settle_s = {self.settle_s!r}: expected seconds in "
                              f"[0, duration = {self.duration!r})")
        needed = self.settle_s + self.min_hops / self.f_low
        if self.duration < needed:
            raise ConfigError(
                f"duration = {self.duration!r}: expected >= {needed:.3f} s, settle_s + "
                f"min_hops / f_low (time for {self.min_hops} hops after settle_s at "
                f"{self.f_low!r} Hz, one hop per hip cycle)")
        if self.lyapunov and self.settle_s + self.lyapunov_s > self.duration * (1 + 1e-12):
            raise ConfigError(
                f"lyapunov_s = {self.lyapunov_s!r}: expected <= duration - settle_s = "
                f"{self.duration - self.settle_s!r} s")

    def frequencies(self) -> tuple[float, ...]:
        """The sweep's frequencies, Hz: ``f_low + k f_step`` up to ``f_high``."""
        n = _n_frequencies(self.f_low, self.f_high, self.f_step)
        return tuple(round(self.f_low + k * self.f_step, 9) for k in range(n))


def check_hopper_body(name: object, clearance: bool = False) -> HopperSpec:
    """The hopper preset ``name``; with ``clearance``, one that measures its foot's clearance.

    Raises:
        ConfigError: Naming ``body``, the value and what was expected.
    """
    if not isinstance(name, str) or name not in HOPPER_PRESETS:
        raise ConfigError(f"body = {name!r}: expected one of "
                          f"{', '.join(sorted(HOPPER_PRESETS))}")
    body = HOPPER_PRESETS[name]()
    if clearance and not body.contact_distance > 0:
        raise ConfigError(f"body = {name!r}: expected a preset that measures its "
                          "foot's clearance (contact_distance > 0), such as 'paper'")
    return body


def _n_frequencies(f_low: float, f_high: float, f_step: float) -> int:
    # A relative slack, so that a band whose top lies on the grid keeps it despite rounding.
    return int(math.floor((f_high - f_low) / f_step * (1 + 1e-9) + 1e-9)) + 1


@dataclass(frozen=True, kw_only=True)
class FrequencyMetrics(Metrics):
    """What one frequency of the sweep gives.

    Attributes:
        frequency_hz: Hip frequency.
        regime: Regime of its strides (:mod:`locomotor.analysis.hop_regimes`).
        period: Hops per cycle of the stride return map; None without one.
        n_hops: Strides measured (hops starting after ``settle_s``).
        hops_per_cycle: Measured hops per hip cycle over the measured time.
        mean_stride_m: Mean stride (negative: backward); None without strides.
        stride_std_m: Standard deviation of the strides; None without strides.
        stride_range_m: Longest minus shortest stride; None without strides.
        tolerance_m: Tolerance of the period test.
        lyapunov_per_cycle: Largest Lyapunov exponent per hip cycle; None when not
            estimated or when a twin diverged.
        unstable: Why the run stopped early, or None.
    """

    frequency_hz: float = metric(unit="Hz")
    regime: str = metric()
    period: int | None = metric(unit="hops")
    n_hops: int = metric()
    hops_per_cycle: float = metric()
    mean_stride_m: float | None = metric(unit="m")
    stride_std_m: float | None = metric(unit="m")
    stride_range_m: float | None = metric(unit="m")
    tolerance_m: float = metric(unit="m")
    lyapunov_per_cycle: float | None = metric(unit="1/cycle")
    unstable: str | None = metric()


@dataclass(frozen=True, kw_only=True)
class HopperSweepMetrics(Metrics):
    """What ``hopper-sweep-v1`` measures (``metrics.json``).

    Attributes:
        experiment: The experiment's id.
        seed: The seed (recorded; nothing is drawn).
        n_frequencies: Frequencies swept.
        frequencies: Per frequency (keyed by it in Hz, three decimals), its measures.
        regimes: Each regime found, with its frequencies in sweep order.
        regime_bands: Each regime found, as runs ``[first, last]`` of consecutive
            frequencies of the sweep, Hz.
        n_regimes: Distinct regimes found, ``too-few-hops`` not counted.
        forward_found: Whether some frequency hops forward (``forward-1`` or ``forward-2``).
        backward_found: Whether some frequency hops backward (``backward-1`` or ``-2``).
        chaotic_frequencies_hz: The frequencies classified chaotic.
        lyapunov_per_cycle_max: Largest exponent over the sweep; None where none estimated.
        sim_seconds: Simulated seconds of the whole sweep (twins included).
        wall_seconds: Wall-clock time of the sweep, s.
    """

    experiment: str = metric()
    seed: int = metric()
    n_frequencies: int = metric()
    frequencies: dict[str, FrequencyMetrics] = metric()
    regimes: dict[str, list[float]] = metric(unit="Hz")
    regime_bands: dict[str, list[list[float]]] = metric(unit="Hz")
    n_regimes: int = metric()
    forward_found: bool = metric()
    backward_found: bool = metric()
    chaotic_frequencies_hz: list[float] = metric(unit="Hz")
    lyapunov_per_cycle_max: float | None = metric(unit="1/cycle")
    sim_seconds: float = metric(unit="s")
    wall_seconds: float = metric(unit="s")


@dataclass(frozen=True, eq=False)
class HopTrace:
    """The last :data:`TRACE_S` seconds of one run, for the time-series figure.

    Attributes:
        time_s: (K,) sample times, s.
        trunk_x_m: (K,) trunk position along the track, m.
        trunk_z_m: (K,) trunk height, m.
        hip_target_rad: (K,) the oscillator's hip target P, rad.
        landing_time_s: Landings within the window, s.
        landing_x_m: Trunk position at those landings, m.
    """

    time_s: np.ndarray
    trunk_x_m: np.ndarray
    trunk_z_m: np.ndarray
    hip_target_rad: np.ndarray
    landing_time_s: np.ndarray
    landing_x_m: np.ndarray


@dataclass(frozen=True, eq=False)
class HopRun:
    """One frequency of the sweep.

    Attributes:
        frequency_hz: The hip frequency.
        strides_m: The measured strides, m, in hop order.
        stride_end_s: Landing time that ends each of them, s.
        regime: Their classification.
        lyapunov: The twin estimate, or None when not run.
        trace: The end of the run, for the figure.
        unstable: Why the run stopped early, or None.
        sim_seconds: Simulated seconds, twin included.
    """

    frequency_hz: float
    strides_m: np.ndarray
    stride_end_s: np.ndarray
    regime: StrideRegime
    lyapunov: LyapunovEstimate | None
    trace: HopTrace
    unstable: str | None
    sim_seconds: float


@dataclass(frozen=True, eq=False)
class HopperSweepResult:
    """What :func:`evaluate` produced (nothing of it on disk).

    Attributes:
        runs: One per frequency, in sweep order.
        metrics: The metrics (``metrics.json``).
        config: The config it ran.
        seed: The seed it ran with.
    """

    runs: tuple[HopRun, ...]
    metrics: HopperSweepMetrics
    config: HopperSweepConfig
    seed: int


class LoopTwins:
    """Two closed loops of one body as a :class:`~locomotor.analysis.hop_regimes.TwinPair`.

    States are in the state metric of the module docstring: the joint positions but the
    fore-aft slide, and every joint velocity over ``2 pi f``.

    Args:
        reference: The loop whose run is measured.
        twin: Its twin, at the same state.
        skip_qpos: qpos address left out of the metric (the fore-aft slide).
        frequency_hz: Hip frequency f.
        steps: Control steps per interval.
    """

    def __init__(self, reference: ClosedLoop, twin: ClosedLoop, skip_qpos: int,
                 frequency_hz: float, steps: int) -> None:
        self.reference, self.twin, self.steps = reference, twin, steps
        self._keep = np.delete(np.arange(reference.model.nq), skip_qpos)
        self._velocity_scale = 1.0 / (2.0 * math.pi * frequency_hz)

    def _state(self, loop: ClosedLoop) -> np.ndarray:
        data = loop.data
        return np.concatenate([data.qpos[self._keep], data.qvel * self._velocity_scale])

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference's and the twin's state in metric coordinates."""
        return self._state(self.reference), self._state(self.twin)

    def set_twin(self, state: np.ndarray) -> None:
        """Write ``state`` into the twin's qpos and qvel (its slide and servo target kept)."""
        data, n = self.twin.data, self._keep.size
        data.qpos[self._keep] = state[:n]
        data.qvel[:] = state[n:] / self._velocity_scale
        mujoco.mj_forward(self.twin.model, data)

    def advance(self) -> bool:
        """Step both ``steps`` control steps; False once one is unstable or the run ended."""
        for _ in range(self.steps):
            if self.reference.done or self.reference.step() is not None \
                    or self.twin.step() is not None:
                return False
        return True

    @property
    def dimension(self) -> int:
        """Coordinates of the metric."""
        return self._keep.size + self.reference.model.nv


def _world(duration: float) -> FlatWorld:
    return FlatWorld(size=max(200.0, WORLD_SPEED_M_S * duration))


def _oscillator(config: HopperSweepConfig, body: HopperSpec, frequency: float) -> HipOscillator:
    return HipOscillator(config.amplitude, config.offset, [frequency], drive=body.hip_drive)


def hop_at(body_model: BodyModel, config: HopperSweepConfig, frequency: float,
           seed: int) -> HopRun:
    """Run one frequency (and its twin), classify its strides.

    Args:
        body_model: The compiled hopper in its world.
        config: The sweep's config.
        frequency: Hip frequency, Hz.
        seed: Seed of the loops' generators (they draw nothing).
    """
    body = body_model.body
    rates = Rates(body.physics_dt, CONTROL_DT, CONTROL_DT)
    main = legged_loop(body_model, rates, _oscillator(config, body, frequency))
    main.reset(np.random.default_rng(seed), duration=config.duration)
    sim_seconds = config.duration
    estimate = None
    if config.lyapunov:
        twin = legged_loop(body_model, rates, _oscillator(config, body, frequency))
        twin.reset(np.random.default_rng(seed))
        # The root's first joint is its fore-aft slide (HopperSpec.root_joints).
        pair = LoopTwins(main, twin, body_model.index.root_qpos, frequency, LYAPUNOV_EVERY)
        settle_steps = round(config.settle_s / CONTROL_DT)
        settled = all(pair.advance() for _ in range(settle_steps))
        # Within the measured run's steps, whatever the rounding of the two times.
        steps = min(rates.control_steps(config.lyapunov_s),
                    rates.control_steps(config.duration) - settle_steps)
        if settled and steps >= LYAPUNOV_EVERY:
            n_intervals = steps // LYAPUNOV_EVERY
            estimate = benettin(pair, LYAPUNOV_D0, n_intervals, np.ones(pair.dimension),
                                units_per_interval=LYAPUNOV_EVERY * CONTROL_DT * frequency)
        sim_seconds += twin.steps_done * CONTROL_DT
    while not main.done:
        main.step()
    recording = main.recording()
    found = landings(recording)
    start_s, end_s = found.time[:-1], found.time[1:]
    measured = start_s >= config.settle_s
    strides = found.strides[measured]
    lyapunov = estimate.exponent if estimate is not None and estimate.completed else None
    regime = classify_strides(strides, lyapunov, min_strides=config.min_hops)
    window = recording.time >= recording.time[-1] - TRACE_S
    in_window = found.time >= recording.time[-1] - TRACE_S
    trace = HopTrace(
        time_s=recording.time[window].copy(), trunk_x_m=recording.body_pos[window, 0].copy(),
        trunk_z_m=recording.body_pos[window, 2].copy(),
        hip_target_rad=recording.signal("hip_target")[window].copy(),
        landing_time_s=found.time[in_window], landing_x_m=found.x[in_window])
    unstable = str(main.unstable) if main.unstable is not None else None
    return HopRun(frequency, strides, end_s[measured], regime, estimate, trace, unstable,
                  sim_seconds)


def frequency_metrics(run: HopRun, config: HopperSweepConfig) -> FrequencyMetrics:
    """The measures of one frequency's run."""
    s = run.strides_m
    measured_s = max(config.duration - config.settle_s, 1e-12)
    estimate = run.lyapunov
    return FrequencyMetrics(
        frequency_hz=run.frequency_hz, regime=run.regime.regime, period=run.regime.period,
        n_hops=int(s.size), hops_per_cycle=float(s.size / (measured_s * run.frequency_hz)),
        mean_stride_m=float(s.mean()) if s.size else None,
        stride_std_m=float(s.std()) if s.size else None,
        stride_range_m=float(s.max() - s.min()) if s.size else None,
        tolerance_m=run.regime.tolerance_m,
        lyapunov_per_cycle=(estimate.exponent if estimate is not None and estimate.completed
                            else None),
        unstable=run.unstable,
    )


def regime_bands(frequencies: list[float], regimes: list[str]) -> dict[str, list[list[float]]]:
    """Each regime's runs of consecutive sweep frequencies, ``[first, last]`` in Hz."""
    bands: dict[str, list[list[float]]] = {}
    for k, (frequency, regime) in enumerate(zip(frequencies, regimes, strict=True)):
        if k > 0 and regimes[k - 1] == regime:
            bands[regime][-1][1] = frequency
        else:
            bands.setdefault(regime, []).append([frequency, frequency])
    return bands


def sweep_metrics(runs: tuple[HopRun, ...], config: HopperSweepConfig, seed: int,
                  wall_seconds: float) -> HopperSweepMetrics:
    """The sweep's metrics: each frequency's, and the regimes found."""
    per = [frequency_metrics(run, config) for run in runs]
    frequencies = [m.frequency_hz for m in per]
    names = [m.regime for m in per]
    found: dict[str, list[float]] = {}
    for frequency, name in zip(frequencies, names, strict=True):
        found.setdefault(name, []).append(frequency)
    exponents = [m.lyapunov_per_cycle for m in per if m.lyapunov_per_cycle is not None]
    return HopperSweepMetrics(
        experiment=EXPERIMENT_ID, seed=seed, n_frequencies=len(per),
        frequencies={f"{m.frequency_hz:.3f}": m for m in per},
        regimes=found, regime_bands=regime_bands(frequencies, names),
        n_regimes=len(set(names) - {TOO_FEW_HOPS}),
        forward_found=any(name.startswith("forward-") for name in names),
        backward_found=any(name.startswith("backward-") for name in names),
        chaotic_frequencies_hz=found.get("chaotic", []),
        lyapunov_per_cycle_max=max(exponents) if exponents else None,
        sim_seconds=float(sum(run.sim_seconds for run in runs)),
        wall_seconds=wall_seconds,
    )


def evaluate(config: HopperSweepConfig, seed: int = 0,
             progress: Callable[[int], None] | None = None) -> HopperSweepResult:
    """Sweep the band, one run (and twin) per frequency, and classify (writes nothing).

    Args:
        config: The config (validated again here).
        seed: Recorded; seeds the loops' generators, which draw nothing.
        progress: Called with 1 after each frequency.

    Raises:
        ConfigError: On a bad config or seed.
    """
    checked_config(config, HopperSweepConfig)
    seed = check_seed(seed)
    started = time.perf_counter()
    body_model = build_body_model(HOPPER_PRESETS[config.body](), _world(config.duration))
    runs = []
    for frequency in config.frequencies():
        runs.append(hop_at(body_model, config, frequency, seed))
        if progress is not None:
            progress(1)
    runs_tuple = tuple(runs)
    metrics = sweep_metrics(runs_tuple, config, seed, time.perf_counter() - started)
    return HopperSweepResult(runs=runs_tuple, metrics=metrics, config=config, seed=seed)


def report(result: HopperSweepResult, out_dir: Path | str) -> dict[str, Any]:
    """Write config.json, strides.npz, bifurcation.png, timeseries.png and metrics.json.

    Returns:
        The metrics, as ``metrics.json`` holds them.
    """
    out_dir = start_run(out_dir, result.config, result.seed)
    runs = result.runs
    counts = np.array([run.strides_m.size for run in runs], dtype=int)
    np.savez_compressed(
        out_dir / "strides.npz",
        frequency_hz=np.array([run.frequency_hz for run in runs]),
        regime=np.array([run.regime.regime for run in runs]),
        n_strides=counts,
        stride_frequency_hz=np.repeat([run.frequency_hz for run in runs], counts),
        strides_m=np.concatenate([run.strides_m for run in runs]),
        stride_end_s=np.concatenate([run.stride_end_s for run in runs]),
    )
    write_hop_plots(runs, out_dir)
    return write_metrics(out_dir, result.metrics)


def run(config: HopperSweepConfig, options: RunOptions) -> dict[str, Any]:
    """Evaluate ``config`` with the options' seed, then report (a bar counts the runs).

    Raises:
        ConfigError: On a bad config or seed, before anything is written.
    """
    n = len(config.frequencies()) if isinstance(config, HopperSweepConfig) else 0
    with ProgressBar(n, enabled=options.progress, unit="run") as bar:
        result = evaluate(config, options.seed, progress=bar.update)
    return report(result, options.out_dir)
