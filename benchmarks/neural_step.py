"""Closed-loop stepping speed of the neural engine, against its goals and peer simulators.

Closed loop is what a controller inside a physics loop does: one call per step from Python,
with a new input vector each step, and the output read after each step. The engine is driven
through its fast path, :class:`~locomotor.neural.izhikevich.IzhikevichStepper` (``step(input)``
returns a view of ``state.v``: reading it costs nothing more), and, for reference, through
:func:`~locomotor.neural.izhikevich.step_inplace`; the non-spiking cases through
:func:`locomotor.neural.sns.step_inplace` (the ``u`` array it updates is the output).

Cases:

* ``lattice_64``: the mushroom-body reservoir's 8 x 8 lattice (``build_reservoir`` with the
  default config: alpha synapses with per-synapse tau, class I neurons, its dt of 1.5 ms and
  method), input ``reservoir.input_current(x)`` with ``x ~ U(5, 30)`` drawn per step. The full
  ``Reservoir.step`` (lattice plus read-out filters) is timed too, for information. Should
  reservoir.py fail to build it, an equivalent 64-neuron network (10% random connectivity,
  alpha synapses, the same neurons, dt and method) is used, and the case's description says
  so.
* ``izhikevich_1000`` / ``izhikevich_10000``: 80% regular-spiking, 20% fast-spiking neurons,
  100 synapses out of each neuron to random targets, weights ``0.5 U(0, 1)`` (excitatory) and
  ``-U(0, 1)`` (inhibitory), one exponential channel, tau 5 ms with Euler decay (Brian2's
  ``method="euler"``), dt 0.5 ms, forward Euler, input ``4 + 5 N(0, 1)`` per neuron and step
  (about 8 spikes per step per 1,000 neurons).
* ``nonspiking_1000`` / ``nonspiking_10000``: leaky non-spiking neurons (C 5 nF, G 1 uS),
  10 graded synapses out of each neuron (g_max ``U(0, 0.1)`` uS, reversal -40 or +134 mV,
  activation range 0..20 mV), dt 0.1 ms, forward Euler, input ``U(0, 20)`` nA.

Every case runs on the same arrays in every simulator; inputs cycle through a pool of 64
precomputed rows (a controller's input vector is freshly written, so it is in cache; a pool
of fresh rows for every step of a long run would time memory instead). Peers (see
``benchmarks/peers.py``): Brian2 in runtime mode with a ``network_operation`` for the per-step
input and read-out (numpy and cython targets), SNS-Toolbox's numpy backend for the
non-spiking cases, and a plain hand-written numba loop for the Izhikevich and non-spiking
cases (the kind of code the goals were set with: how fast this machine is today).

Timing: the machine is shared and noisy, so every simulator is run ``--repeats`` times,
interleaved (one sample of each in turn), each sample sized to last about ``--sample-s``
seconds, and the median is reported; BLAS is kept to one thread and the garbage collector
is off inside timed regions (as ``timeit`` does).

Usage: python benchmarks/neural_step.py [--quick] [--repeats 7] [--sample-s 0.3] [--no-peers]
Prints one JSON object.
"""

# ruff: noqa: E402 - BLAS is configured before numpy is imported

from __future__ import annotations

import os

# Single-threaded BLAS for every simulator alike, set before numpy is imported: idle BLAS
# threads spin on the shared cores and slow everything down.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse
import importlib.metadata
import json
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers
from locomotor.neural import izhikevich as iz
from locomotor.neural import synapses as sy
from locomotor.neural.projections import Projection, fixed_probability

POOL = 64  # input rows cycled through
GOALS = {  # steps/s of a plain hand-written numba loop (the goals)
    "lattice_64": 1_000_000,
    "izhikevich_1000": 350_000,
    "izhikevich_10000": 40_000,
    "nonspiking_1000": 60_000,
}
GOAL_FRACTION = 0.7  # a goal counts as met at this fraction of it
BRIAN2_FACTOR = 10.0  # and the engine must be this many times faster than Brian2 ...
BRIAN2_CASES = ("lattice_64", "izhikevich_1000")  # ... in these cases


# --------------------------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------------------------


def _izhikevich_runners(
    network: iz.IzhikevichNetwork, state_kwargs: dict, rows: list, dt: float, method: str
) -> dict[str, Callable[[int], float]]:
    """The engine's two closed-loop paths over ``rows``, each on its own state."""
    stepper = iz.IzhikevichStepper(network, iz.initial_state(network, **state_kwargs), dt, method)
    step = stepper.step
    inplace_state = iz.initial_state(network, **state_kwargs)

    def inplace(current: np.ndarray) -> None:
        iz.step_inplace(network, inplace_state, current, dt, method)

    return {"engine": peers.timed(step, rows), "engine_step_inplace": peers.timed(inplace, rows)}


def _spikes_per_step(
    network: iz.IzhikevichNetwork,
    state_kwargs: dict,
    rows: list,
    dt: float,
    method: str,
    n_steps: int = 2000,
) -> float:
    stepper = iz.IzhikevichStepper(network, iz.initial_state(network, **state_kwargs), dt, method)
    count = 0
    for k in range(n_steps):
        stepper.step(rows[k % POOL])
        count += int(stepper.spiked.sum())
    return count / n_steps


def _lattice_network(seed: int) -> tuple:
    """The reservoir's lattice, or an equivalent network if reservoir.py cannot build one."""
    rng = np.random.default_rng(seed)
    try:
        from locomotor.neural.reservoir import ReservoirConfig, build_reservoir

        reservoir = build_reservoir(ReservoirConfig(), rng)
    except Exception as error:  # a module under construction by someone else
        n, dt, method, cell = 64, 1.5, "half_step_v", "arena_class_1"
        projection = fixed_probability(n, n, 0.1, rng, self_connections=False)
        sign = np.where(rng.random(n) < 0.1, -1.0, 1.0)[projection.pre]  # ~10% inhibitory
        projection = projection.with_weights(7.5 * sign * rng.uniform(0.5, 1.5, sign.size))
        projection = projection.with_tau(rng.choice([5.0, 10.0, 30.0, 50.0], sign.size))
        network = iz.IzhikevichNetwork(
            iz.IzhikevichParams.from_preset(cell, n), (sy.SynapseParams(projection, "alpha"),)
        )
        drive = np.zeros(n)
        drive[rng.permutation(n)[:10]] = 7.5  # 15% of the sites take the input
        rows = [drive * x for x in rng.uniform(5.0, 30.0, POOL)]
        source = (
            f"reservoir.py could not build its lattice ({type(error).__name__}: {error}); an "
            "equivalent 64-neuron network instead: 10% random connectivity, alpha synapses "
            "with tau from {5, 10, 30, 50} ms"
        )
        return network, rows, dt, method, cell, source, None
    config = reservoir.config
    rows = [reservoir.input_current(x) for x in rng.uniform(5.0, 30.0, POOL)]
    source = (
        "reservoir.py's 8 x 8 lattice (build_reservoir, default ReservoirConfig): alpha "
        "synapses with per-synapse tau"
    )
    return (
        reservoir.network,
        rows,
        config.dt_ms,
        config.method.value,
        config.cell.value,
        source,
        reservoir,
    )


def lattice_case(seed: int) -> dict:
    network, rows, dt, method, cell_name, source, reservoir = _lattice_network(seed)
    runners = _izhikevich_runners(network, {}, rows, dt, method)
    if reservoir is not None:
        reservoir_state = reservoir.initial_state()
        runners["reservoir_step"] = peers.timed(
            lambda current: reservoir.step(reservoir_state, current), rows
        )
    projection = network.synapses[0].projection
    cell = iz.preset(cell_name)
    peer_setup = {}
    for target in ("numpy", "cython"):
        peer_setup[f"brian2_{target}"] = lambda target=target: peers.prepare_brian2_alpha_lattice(
            cell.a,
            cell.b,
            cell.c,
            cell.d,
            cell.k2,
            cell.k1,
            cell.k0,
            cell.v_peak,
            projection.pre,
            projection.indices,
            projection.weights,
            projection.tau_ms,
            np.array(rows),
            dt,
            target,
        )
    peer_setup["sns_toolbox_numpy"] = lambda: "not a spiking (Izhikevich) simulator"
    return {
        "case": "lattice_64",
        "description": f"{source}; {cell_name} neurons, {method} at dt {dt} ms",
        "neurons": network.n_neurons,
        "synapses": int(projection.n_synapses),
        "channels": network.n_channels,
        "dt_ms": dt,
        "spikes_per_step": _spikes_per_step(network, {}, rows, dt, method),
        "runners": runners,
        "peer_setup": peer_setup,
    }


def izhikevich_case(n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    n_exc = int(0.8 * n)
    neurons = iz.IzhikevichParams.concatenate(
        iz.IzhikevichParams.from_preset("regular_spiking", n_exc),
        iz.IzhikevichParams.from_preset("fast_spiking", n - n_exc),
    )
    per_neuron = 100
    tau = 5.0
    pre = np.repeat(np.arange(n), per_neuron)
    post = rng.integers(0, n, size=pre.size)
    weights = np.where(pre < n_exc, 0.5, -1.0) * rng.uniform(0.0, 1.0, pre.size)
    projection = Projection.from_pairs(n, n, pre, post, weights, tau)
    network = iz.IzhikevichNetwork(neurons, (sy.SynapseParams(projection, decay="euler"),))
    inputs = 4.0 + 5.0 * rng.standard_normal((POOL, n))
    rows = list(inputs)
    dt, method = 0.5, "euler"
    state_kwargs = {"v": -65.0}
    runners = _izhikevich_runners(network, state_kwargs, rows, dt, method)
    arrays = (neurons.a, neurons.b, neurons.c, neurons.d)
    reference = peers.prepare_numba_reference_izhikevich(
        *arrays, projection.indptr, projection.indices, projection.weights, tau, inputs, dt
    )
    peer_setup = {"numba_reference_loop": lambda: reference}
    for target in ("numpy", "cython"):
        peer_setup[f"brian2_{target}"] = lambda target=target: peers.prepare_brian2_izhikevich(
            *arrays,
            projection.pre,
            projection.indices,
            projection.weights,
            tau,
            inputs,
            dt,
            target,
        )
    peer_setup["sns_toolbox_numpy"] = lambda: "not a spiking (Izhikevich) simulator"
    return {
        "case": f"izhikevich_{n}",
        "description": (
            "80% regular-spiking / 20% fast-spiking Izhikevich neurons, 100 random synapses "
            "out of each, one exponential channel (tau 5 ms, Euler decay), forward Euler"
        ),
        "neurons": n,
        "synapses": int(projection.n_synapses),
        "channels": network.n_channels,
        "dt_ms": dt,
        "spikes_per_step": _spikes_per_step(network, state_kwargs, rows, dt, method),
        "runners": runners,
        "peer_setup": peer_setup,
    }


def nonspiking_case(n: int, seed: int) -> dict | str:
    try:
        from locomotor.neural import sns
    except ImportError as error:
        return f"locomotor.neural.sns is not available ({error})"
    rng = np.random.default_rng(seed)
    c_mem, g_mem, e_lo, e_hi = 5.0, 1.0, 0.0, 20.0
    per_neuron = 10
    pre = np.repeat(np.arange(n), per_neuron)
    post = rng.integers(0, n, size=pre.size)
    g_max = rng.uniform(0.0, 0.1, pre.size)
    delta_e = np.where(rng.random(pre.size) < 0.5, -40.0, 134.0)
    network = sns.sns_network(
        sns.SNSParams(c_mem=c_mem, g_mem=g_mem, n_neurons=n),
        pre,
        post,
        g_max,
        delta_e,
        e_lo=e_lo,
        e_hi=e_hi,
    )
    inputs = rng.uniform(0.0, 20.0, (POOL, n))
    rows = list(inputs)
    dt = 0.1
    state = sns.initial_state(network)

    def step(current: np.ndarray) -> None:
        sns.step_inplace(network, state, current, dt)  # state.u is the output

    case = peers.NonSpikingCase(c_mem, g_mem, pre, post, g_max, delta_e, e_lo, e_hi, inputs, dt)
    peer_setup = {"numba_reference_loop": lambda: peers.prepare_numba_reference_nonspiking(case)}
    for target in ("numpy", "cython"):
        peer_setup[f"brian2_{target}"] = lambda target=target: peers.prepare_brian2_nonspiking(
            case, target
        )
    peer_setup["sns_toolbox_numpy"] = lambda: peers.prepare_sns_toolbox_nonspiking(case)
    return {
        "case": f"nonspiking_{n}",
        "description": (
            "leaky non-spiking neurons (sns.py), 10 random graded synapses out of each, "
            "forward Euler, through sns.step_inplace"
        ),
        "neurons": n,
        "synapses": int(pre.size),
        "dt_ms": dt,
        "runners": {"engine": peers.timed(step, rows)},
        "peer_setup": peer_setup,
    }


# --------------------------------------------------------------------------------------------
# Measurement
# --------------------------------------------------------------------------------------------


def _calibrate(run: Callable[[int], float], sample_s: float) -> int:
    """Steps that take about ``sample_s`` seconds (after a short warm-up)."""
    n = 10
    elapsed = run(n)
    while elapsed < 0.02:
        n *= 4
        elapsed = run(n)
    return max(10, int(n * sample_s / elapsed))


def measure(case: dict, repeats: int, sample_s: float, with_peers: bool) -> dict:
    runners = dict(case.pop("runners"))
    peer_setup = case.pop("peer_setup")
    peer_results: dict[str, dict] = {}
    if with_peers:
        for name, prepare in peer_setup.items():
            started = time.perf_counter()
            prepared = prepare()
            if isinstance(prepared, str):
                peer_results[name] = {"steps_per_s": None, "skipped": prepared}
                continue
            runners[name] = prepared.run
            peer_results[name] = {
                "prepare_s": round(time.perf_counter() - started, 2),
                **prepared.info,
            }
    sizes = {name: _calibrate(run, sample_s) for name, run in runners.items()}
    samples: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(repeats):  # interleaved: one sample of every simulator in turn
        for name, run in runners.items():
            samples[name].append(sizes[name] / run(sizes[name]))

    def summary(name: str) -> dict:
        rate = statistics.median(samples[name])
        return {
            "steps_per_s": round(rate),
            "us_per_step": round(1e6 / rate, 3),
            "steps_per_sample": sizes[name],
            "samples_steps_per_s": [round(x) for x in samples[name]],
        }

    result = dict(case)
    result["engine"] = summary("engine")
    for name in runners:
        if name.startswith(("engine_", "reservoir")):
            result[name] = summary(name)
    engine_rate = result["engine"]["steps_per_s"]
    goal = GOALS.get(case["case"])
    result["goal_steps_per_s"] = goal
    if goal is not None:
        result["ratio_to_goal"] = round(engine_rate / goal, 3)
        result["goal_met"] = engine_rate >= GOAL_FRACTION * goal
    for name, peer in peer_results.items():
        if name in samples:
            peer.update(summary(name))
            peer["ratio_engine_to_peer"] = round(engine_rate / peer["steps_per_s"], 2)
    result["peers"] = peer_results
    if case["case"] in BRIAN2_CASES and with_peers:
        speedups = [
            p["ratio_engine_to_peer"]
            for k, p in peer_results.items()
            if k.startswith("brian2") and p.get("steps_per_s")
        ]
        result["brian2_10x_met"] = bool(speedups) and min(speedups) >= BRIAN2_FACTOR
    return result


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="3 repeats of 0.1 s samples, peers only for the small cases",
    )
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument("--sample-s", type=float, default=None, help="seconds per sample")
    parser.add_argument("--no-peers", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    repeats = args.repeats or (3 if args.quick else 7)
    sample_s = args.sample_s or (0.1 if args.quick else 0.3)
    started = time.perf_counter()

    builders = [
        ("lattice_64", lambda: lattice_case(args.seed)),
        ("izhikevich_1000", lambda: izhikevich_case(1000, args.seed)),
        ("izhikevich_10000", lambda: izhikevich_case(10_000, args.seed)),
        ("nonspiking_1000", lambda: nonspiking_case(1000, args.seed)),
        ("nonspiking_10000", lambda: nonspiking_case(10_000, args.seed)),
    ]
    cases, left_out = [], {}
    for name, build in builders:
        try:
            case = build()
        except Exception as error:  # a module under construction by someone else
            case = f"{type(error).__name__}: {error}"
        if isinstance(case, str):
            left_out[name] = case
            continue
        with_peers = not args.no_peers and not (args.quick and case["neurons"] > 1000)
        cases.append(measure(case, repeats, sample_s, with_peers))
        print(
            f"[neural_step] {name} done after {time.perf_counter() - started:.0f} s",
            file=sys.stderr,
        )

    goals = {
        c["case"]: {"ratio_to_goal": c["ratio_to_goal"], "met": c["goal_met"]}
        for c in cases
        if c.get("goal_steps_per_s")
    }
    brian2 = {c["case"]: c["brian2_10x_met"] for c in cases if "brian2_10x_met" in c}
    print(
        json.dumps(
            {
                "benchmark": "neural_step",
                "goal": (
                    f"engine steps/s >= {GOAL_FRACTION} x goal in every case with a goal, and >= "
                    f"{BRIAN2_FACTOR:g} x Brian2 (each target) for {', '.join(BRIAN2_CASES)}"
                ),
                "goals_met": goals,
                "brian2_10x_met": brian2,
                "all_met": all(g["met"] for g in goals.values()) and all(brian2.values()),
                "cases": cases,
                "left_out": left_out,
                "settings": {
                    "repeats": repeats,
                    "sample_s": sample_s,
                    "input_pool_rows": POOL,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                    "gc_in_timed_regions": "disabled",
                    "statistic": "median of interleaved samples",
                },
                "machine": platform.processor() or platform.machine(),
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "versions": {p: _version(p) for p in ("numpy", "numba", "brian2", "sns-toolbox")},
                "wall_s": round(time.perf_counter() - started, 1),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
