"""Closed-loop stepping of the neural_step cases in peer simulators.

Closed loop means what a controller in a physics loop does: every step a new input vector
goes in and the output is read. Every ``prepare_*`` function takes the case as plain arrays
(the very connectivity, weights and input rows the engine runs) and returns a
:class:`Runner`, whose ``run(n_steps)`` steps on from where it stopped, with input row
``k % len(inputs)`` at its ``k``-th step, and returns the seconds those steps took; or it
returns the reason (a string) why the simulator cannot run the case (not installed, no
compiler, ...). Preparing (building, code generation, compilation) is never timed, so the
benchmark can interleave the runs of all simulators.

* Brian2, runtime mode: the per-step input and read-out are a ``network_operation`` (the
  documented way to talk to a running simulation), inside one ``Network.run``; the steps are
  timed between two calls of that operation, so the run's set-up and code generation are not
  counted. Targets "numpy" and "cython" (the latter needs a C compiler; compiled code is cached
  by Brian2 between runs).
* SNS-Toolbox, numpy backend: one ``model(inputs)`` call per step.
* A plain numba loop (one ``@njit`` call per step over the case's own arrays), the kind of
  hand-written code the engine's goals were set with: it shows what this machine reaches today.

Each timed region runs with the garbage collector disabled (as ``timeit`` does).
"""

from __future__ import annotations

import gc
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np


class Runner:
    """A prepared closed-loop simulation: ``run(n_steps)`` returns the seconds it took."""

    def __init__(self, run: Callable[[int], float], info: dict | None = None) -> None:
        self.run = run
        self.info = info or {}


def timed(step: Callable[[np.ndarray], object], rows: list) -> Callable[[int], float]:
    """``run(n)``: seconds of ``n`` calls ``step(rows[k % len(rows)])``, GC disabled.

    The loop is the plain one a controller would write (no wrapper call per step); ``k``
    counts on across runs.
    """
    counter = [0]
    pool = len(rows)

    def run(n_steps: int) -> float:
        first = counter[0]
        gc.disable()
        try:
            started = time.perf_counter()
            for k in range(first, first + n_steps):
                step(rows[k % pool])
            elapsed = time.perf_counter() - started
        finally:
            gc.enable()
        counter[0] = first + n_steps
        return elapsed

    return run


def _error(error: Exception) -> str:
    return f"{type(error).__name__}: {str(error).strip().splitlines()[0][:200]}"


def _brian2():
    with warnings.catch_warnings():  # Brian2 2.9 uses pyparsing's deprecated camelCase API
        warnings.simplefilter("ignore", DeprecationWarning)
        import brian2 as b2
    b2.BrianLogger.suppress_name("method_choice")
    return b2


def _brian2_runner(
    b2,
    objects: list,
    inputs: np.ndarray,
    group,
    input_name: str,
    output_name: str,
    dt_ms: float,
    target: str,
    warmup: int,
) -> Runner:
    """The closed loop as a ``network_operation``; each ``run(n)`` is one ``Network.run``.

    The steps are timed between the operation's calls at the first and the last step of a
    run, so that the run's set-up (``before_run``, code generation) is not counted: a run of
    ``n`` timed steps simulates ``n + 1``.
    """
    counter = [0]
    stamps = np.zeros(2)
    marks = [0, 0]
    read = np.zeros(inputs.shape[1])
    rows = list(inputs)

    @b2.network_operation(dt=dt_ms * b2.ms, when="start")
    def closed_loop() -> None:
        k = counter[0]
        if k == marks[0]:
            stamps[0] = time.perf_counter()
        elif k == marks[1]:
            stamps[1] = time.perf_counter()
        setattr(group, input_name, rows[k % len(rows)])
        read[:] = getattr(group, output_name)[:]
        counter[0] = k + 1

    network = b2.Network(*objects, closed_loop)

    def run(n_steps: int) -> float:
        marks[0] = counter[0]
        marks[1] = counter[0] + n_steps
        previous = b2.prefs.codegen.target
        b2.prefs.codegen.target = target
        gc.disable()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                network.run((n_steps + 1) * dt_ms * b2.ms)
        finally:
            gc.enable()
            b2.prefs.codegen.target = previous
        return float(stamps[1] - stamps[0])

    run(warmup)  # code generation, compilation (cython), first-call costs
    return Runner(run, {"target": target})


def _prepare_brian2(
    build: Callable[[object], tuple[object, list]],
    inputs: np.ndarray,
    output_name: str,
    dt_ms: float,
    target: str,
    warmup: int,
) -> Runner | str:
    """A Brian2 case: ``build(b2)`` in a fresh scope, then its closed loop as a :class:`Runner`.

    Args:
        build: Makes the network in the scope set up here (clock ``dt_ms``); returns the
            group whose ``I`` is set and ``output_name`` read each step, and every object of
            the network.
        inputs: (rows, n) input rows, row ``k % rows`` at step ``k``.
        output_name: Variable of the group read after each step.
        dt_ms: Step, ms.
        target: Brian2 code generation target ("numpy" or "cython").
        warmup: Steps run (untimed) before the runner is returned.

    Returns:
        The runner, or why Brian2 cannot run the case.
    """
    try:
        b2 = _brian2()
    except ImportError:
        return "brian2 is not installed"
    try:
        b2.start_scope()
        b2.defaultclock.dt = dt_ms * b2.ms
        group, objects = build(b2)
        return _brian2_runner(b2, objects, inputs, group, "I", output_name, dt_ms, target, warmup)
    except Exception as error:  # e.g. no working compiler for the cython target
        return _error(error)


def prepare_brian2_izhikevich(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    d: np.ndarray,
    pre: np.ndarray,
    post: np.ndarray,
    weights: np.ndarray,
    tau_ms: float,
    inputs: np.ndarray,
    dt_ms: float,
    target: str = "numpy",
    warmup: int = 20,
) -> Runner | str:
    """Izhikevich neurons, exponential current synapses (Euler decay), input set, v read."""

    def build(b2) -> tuple[object, list]:
        n = a.size
        # Literal constants, as in tests/neural_engine/test_against_brian2.py.
        equations = f"""
            dv/dt = (0.04*v**2 + 5.0*v + 140.0 - u + I + Isyn)/ms : 1
            du/dt = a*(b*v - u)/ms : 1
            dIsyn/dt = -Isyn/({tau_ms!r}*ms) : 1
            I : 1
            a : 1 (constant)
            b : 1 (constant)
            c : 1 (constant)
            d : 1 (constant)
        """
        group = b2.NeuronGroup(
            n, equations, threshold="v >= 30", reset="v = c; u = u + d", method="euler"
        )
        group.a, group.b, group.c, group.d = a, b, c, d
        group.v = -65.0
        group.u = b * -65.0
        synapses = b2.Synapses(group, group, "w : 1 (constant)", on_pre="Isyn_post += w")
        synapses.connect(i=pre, j=post)
        synapses.w = weights
        return group, [group, synapses]

    return _prepare_brian2(build, inputs, "v", dt_ms, target, warmup)


def prepare_brian2_alpha_lattice(
    a: float,
    b: float,
    c: float,
    d: float,
    k2: float,
    k1: float,
    k0: float,
    v_peak: float,
    pre: np.ndarray,
    post: np.ndarray,
    weights: np.ndarray,
    tau_ms: np.ndarray,
    inputs: np.ndarray,
    dt_ms: float,
    target: str = "numpy",
    warmup: int = 20,
) -> Runner | str:
    """The lattice: Izhikevich neurons, alpha synapses (last spike replaces), per-synapse tau.

    The alpha current ``w (t/tau) exp(1 - t/tau)`` of each synapse, ``t`` since its
    presynaptic neuron's last spike, is a summed variable (Brian2's way for a current that is
    a function of time since a spike). Brian2 has no two-half-step scheme: ``method="euler"``
    (the same cost per step).
    """

    def build(b2) -> tuple[object, list]:
        n = inputs.shape[1]
        equations = f"""
            dv/dt = ({k2!r}*v**2 + {k1!r}*v + {k0!r} - u + I + Isyn)/ms : 1
            du/dt = {a!r}*({b!r}*v - u)/ms : 1
            I : 1
            Isyn : 1
        """
        group = b2.NeuronGroup(
            n,
            equations,
            threshold=f"v >= {v_peak!r}",
            reset=f"v = {c!r}; u = u + {d!r}",
            method="euler",
        )
        group.v = c
        group.u = b * c
        model = """
            w : 1 (constant)
            tau : second (constant)
            tlast : second
            Isyn_post = w * ((t - tlast)/tau) * exp(1 - (t - tlast)/tau) : 1 (summed)
        """
        synapses = b2.Synapses(group, group, model, on_pre="tlast = t")
        synapses.connect(i=pre, j=post)
        synapses.w = weights
        synapses.tau = tau_ms * b2.ms
        synapses.tlast = -1e9 * b2.second  # no spike yet: the current underflows to 0
        return group, [group, synapses]

    return _prepare_brian2(build, inputs, "v", dt_ms, target, warmup)


@dataclass(frozen=True, eq=False)
class NonSpikingCase:
    """A non-spiking case as plain arrays, the same for every simulator that runs it.

    Attributes:
        c_mem: Membrane capacitance of every neuron, nF.
        g_mem: Membrane conductance of every neuron, uS.
        pre: (S,) presynaptic neuron of each graded synapse.
        post: (S,) postsynaptic neuron of each synapse.
        g_max: (S,) maximal conductances, uS.
        delta_e: (S,) reversal potentials relative to rest, mV.
        e_lo: Presynaptic voltage where every synapse starts to conduct, mV.
        e_hi: Presynaptic voltage where every synapse saturates, mV.
        inputs: (rows, n) applied currents, row ``k % rows`` at step ``k``, nA.
        dt_ms: Step, ms.
    """

    c_mem: float
    g_mem: float
    pre: np.ndarray
    post: np.ndarray
    g_max: np.ndarray
    delta_e: np.ndarray
    e_lo: float
    e_hi: float
    inputs: np.ndarray
    dt_ms: float


def prepare_brian2_nonspiking(
    case: NonSpikingCase, target: str = "numpy", warmup: int = 20
) -> Runner | str:
    """Leaky non-spiking neurons with graded synapses (a summed variable), U read each step."""

    def build(b2) -> tuple[object, list]:
        n = case.inputs.shape[1]
        equations = f"""
            dU/dt = (-{case.g_mem!r}*U + I + Isyn)/({case.c_mem!r}*ms) : 1
            I : 1
            Isyn : 1
        """
        group = b2.NeuronGroup(n, equations, method="euler")
        activation = f"clip((U_pre - {case.e_lo!r})/({case.e_hi - case.e_lo!r}), 0, 1)"
        model = f"""
            g : 1 (constant)
            dE : 1 (constant)
            Isyn_post = g*{activation}*(dE - U_post) : 1 (summed)
        """
        synapses = b2.Synapses(group, group, model)
        synapses.connect(i=case.pre, j=case.post)
        synapses.g = case.g_max
        synapses.dE = case.delta_e
        return group, [group, synapses]

    return _prepare_brian2(build, case.inputs, "U", case.dt_ms, target, warmup)


def prepare_sns_toolbox_nonspiking(
    case: NonSpikingCase, warmup: int = 20, max_neurons: int = 2000
) -> Runner | str:
    """SNS-Toolbox numpy backend: one population, the synapses as connection matrices.

    Its numpy backend stores dense (n, n) matrices whatever the sparsity, so every step costs
    ``O(n**2)``; above ``max_neurons`` (several such matrices of 8 n**2 bytes each) the case
    is skipped.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from sns_toolbox.connections import NonSpikingMatrixConnection
            from sns_toolbox.networks import Network
            from sns_toolbox.neurons import NonSpikingNeuron
    except ImportError:
        return "sns_toolbox is not installed"
    n = case.inputs.shape[1]
    if n > max_neurons:
        return f"its numpy backend stores dense {n} x {n} matrices (~{8 * n * n / 1e9:.1f} GB each)"
    # SNS-Toolbox integrates dU/dt = (G/C)(...): C G as its capacitance gives dU/dt = (...)/C.
    neuron = NonSpikingNeuron(
        membrane_capacitance=case.c_mem * case.g_mem, membrane_conductance=case.g_mem
    )
    network = Network()
    network.add_population(neuron, [n], name="population")
    conductance = np.zeros((n, n))  # (destination, source)
    reversal = np.zeros((n, n))
    np.add.at(conductance, (case.post, case.pre), case.g_max)
    reversal[case.post, case.pre] = case.delta_e
    connection = NonSpikingMatrixConnection(
        max_conductance=conductance,
        reversal_potential=reversal,
        e_lo=np.full((n, n), case.e_lo),
        e_hi=np.full((n, n), case.e_hi),
    )
    network.add_connection(connection, "population", "population")
    network.add_input("population", size=n)
    network.add_output("population")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = network.compile(backend="numpy", dt=case.dt_ms)
    run = timed(model, list(case.inputs))  # model(row) returns the outputs: the read
    run(warmup)
    return Runner(run)


@numba.njit(cache=True)
def _reference_step(
    current, v, u, i_syn, spiked, a, b, c, d, indptr, indices, weights, dt, decay
):  # pragma: no cover - compiled
    n = v.shape[0]
    for i in range(n):
        vi = v[i]
        ui = u[i]
        total = current[i] + i_syn[i]
        v_new = dt * ((140.0 + ((total + 0.04 * (vi * vi)) + 5.0 * vi)) - ui) + vi
        u_new = dt * (a[i] * (b[i] * vi - ui)) + ui
        i_syn[i] = (decay * (-i_syn[i])) + i_syn[i]
        fired = v_new >= 30.0
        spiked[i] = fired
        v[i] = c[i] if fired else v_new
        u[i] = u_new + d[i] if fired else u_new
    for j in range(n):
        if spiked[j]:
            for k in range(indptr[j], indptr[j + 1]):
                i_syn[indices[k]] += weights[k]


def prepare_numba_reference_izhikevich(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    d: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    tau_ms: float,
    inputs: np.ndarray,
    dt_ms: float,
    warmup: int = 20,
) -> Runner:
    """A plain hand-written numba step (no checks, no guards) called once per step."""
    n = a.size
    v = np.full(n, -65.0)
    u = b * v
    i_syn = np.zeros(n)
    spiked = np.zeros(n, dtype=np.bool_)
    decay = dt_ms / tau_ms

    def step(current: np.ndarray) -> None:
        _reference_step(
            current, v, u, i_syn, spiked, a, b, c, d, indptr, indices, weights, dt_ms, decay
        )  # v is the output

    run = timed(step, list(inputs))
    run(warmup)
    return Runner(run)


@numba.njit(cache=True)
def _reference_nonspiking_step(
    current, u, du, in_ptr, in_pre, g, de, c_mem, g_mem, e_lo, inv_range, dt
):  # pragma: no cover - compiled
    n = u.shape[0]
    for i in range(n):
        g_total = 0.0
        ge_total = 0.0
        for k in range(in_ptr[i], in_ptr[i + 1]):
            activation = min(max((u[in_pre[k]] - e_lo) * inv_range, 0.0), 1.0)
            g_syn = g[k] * activation
            g_total += g_syn
            ge_total += g_syn * de[k]
        du[i] = (-g_mem * u[i] + current[i] + ge_total - u[i] * g_total) / c_mem
    for i in range(n):
        u[i] += dt * du[i]


def prepare_numba_reference_nonspiking(case: NonSpikingCase, warmup: int = 20) -> Runner:
    """A plain hand-written numba Euler step over postsynaptic CSR (no checks) per step."""
    n = case.inputs.shape[1]
    order = np.argsort(case.post, kind="stable")
    in_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(case.post, minlength=n), out=in_ptr[1:])
    in_pre = np.ascontiguousarray(case.pre[order])
    g = np.ascontiguousarray(case.g_max[order])
    de = np.ascontiguousarray(case.delta_e[order])
    u = np.zeros(n)
    du = np.zeros(n)
    # Plain locals: the step closure reads them on every call.
    c_mem, g_mem, e_lo, dt_ms = case.c_mem, case.g_mem, case.e_lo, case.dt_ms
    inv_range = 1.0 / (case.e_hi - e_lo)

    def step(current: np.ndarray) -> None:
        _reference_nonspiking_step(
            current, u, du, in_ptr, in_pre, g, de, c_mem, g_mem, e_lo, inv_range, dt_ms
        )  # u is the output

    run = timed(step, list(case.inputs))
    run(warmup)
    return Runner(run)
