"""Arena CPG cell and the phase-locked oscillator network.

The cell is the two-variable nonlinear oscillator of Arena et al. (2017, mushroom-body motor
learning, eqs. 7-8), with ``y = tanh(x)``::

    dx1/dt = -x1 + (1 + mu + eps) y1 - s1 y2 + i1
    dx2/dt = -x2 + s2 y1 + (1 + mu - eps) y2 + i2

With ``mu = 0.23, eps = 0, s1 = s2 = 1, i1 = i2 = 0`` the origin is an unstable focus surrounded
by a stable limit cycle that is close to a harmonic oscillation, rotating from ``x1`` to ``x2``
(the phase ``atan2(x2, x1)`` increases with time).

Cells are coupled along edges. An edge ``e = (i, j)`` with angle ``theta[e]`` and gain
``gain[e]`` says that the desired phase of cell ``i`` minus that of cell ``j`` is ``theta[e]``:

* a *bidirectional* edge adds ``k (R(theta) x_j - x_i)`` to cell ``i`` and
  ``k (R(-theta) x_i - x_j)`` to cell ``j`` (diffusive coupling with rotation matrices, Seo &
  Slotine 2007). The bidirectional edges must form a tree over the oscillator cells, so any phase
  pattern is consistent and phase locking is asymptotically stable (partial contraction);
* a *driven* edge adds only ``k (R(theta) x_j - x_i)`` to cell ``i``: cell ``i`` (driven) follows
  cell ``j`` (driver) with offset ``theta``, without feedback on the driver. This is the per-leg
  motor layer. Driver chains are allowed (a driven cell may drive another) but must end at an
  oscillator cell.

Time scaling: the cell equations are in dimensionless time, where the natural period is ``T0``
(computed numerically once per cell parameter set, see :func:`limit_cycle`). When a network has
``period_s`` set, its right-hand side is multiplied by ``T0 / period_s`` so that the uncoupled
cell oscillates with period ``period_s`` seconds and ``dt`` is in seconds.

Data layout: parameters are frozen dataclasses, the state is a plain float64 array of shape
``(n_cells, 2)`` or ``(batch, n_cells, 2)`` for independent copies of the same network, and
stepping is a pure function (:func:`step`) with an in-place variant (:func:`step_inplace`) for
the closed-loop hot path. The kernels are compiled with numba; they step through the shared
:func:`~locomotor.neural.integrators.integrate_copy` (RK4's slopes summed
:attr:`~locomotor.neural.integrators.StageSum.PAIRED`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.integrators import (
    RK4_CODE,
    Integrator,
    StageSum,
    integrate_copy,
    integrator_code,
    raise_non_finite,
)
from locomotor.neural.validation import (
    coerce_fields,
    count,
    finite_float,
    generator,
    int64_array,
    item_floats,
    optional_count,
    positive_float,
    read_only,
    require_each,
    writable_array,
)

__all__ = [
    "ArenaCellParams",
    "ArenaNetworkParams",
    "LimitCycle",
    "advance",
    "cell_phase",
    "edge_phase_error",
    "limit_cycle",
    "normalised_output",
    "random_state",
    "simulate",
    "step",
    "step_inplace",
]

# RK4's slope sum in the order this model has always used (its results, bit for bit).
_STAGE_SUM = int(StageSum.PAIRED)
# A dtype instance: comparing an array's dtype to it is twice as fast as to ``np.float64``.
_FLOAT64 = np.dtype(np.float64)

# Layout of the per-network coefficient vector handed to the kernels.
_N_COEFFICIENTS = 7  # a11, s1, s2, a22, i1, i2, time_scale
# Layout of the per-edge float table: cos(theta), sin(theta), gain, bidirectional (1.0 / 0.0).
_N_EDGE_COLUMNS = 4

# Step size (dimensionless time) and chunk length used to locate the limit cycle. RK4 at
# dt = 1e-3 has a global error far below the 1e-9 relative tolerance on the period.
_CYCLE_DT = 1e-3
_CYCLE_CHUNK_STEPS = 100_000
_CYCLE_MAX_CHUNKS = 60
_CYCLE_RTOL = 1e-9


# --------------------------------------------------------------------------------------------
# Kernels. Plain loops over scalars: no Python objects, no temporaries inside the step loop.
# --------------------------------------------------------------------------------------------


@numba.njit(cache=True)
def _rhs(state, args, out):  # pragma: no cover - compiled
    """Right-hand side of one network copy: ``out = time_scale * dx/dt``.

    The integrators' signature: ``state`` and ``out`` are 1-tuples of flat (2 n,) views of
    the (n, 2) state (cell ``c`` at ``2 c`` and ``2 c + 1``); ``args`` is the network's
    ``(coefficients, edges, edge_table)``.
    """
    x = state[0]
    dx = out[0]
    coefficients, edges, edge_table = args
    a11 = coefficients[0]
    s1 = coefficients[1]
    s2 = coefficients[2]
    a22 = coefficients[3]
    i1 = coefficients[4]
    i2 = coefficients[5]
    time_scale = coefficients[6]
    for c in range(0, x.size, 2):
        y1 = math.tanh(x[c])
        y2 = math.tanh(x[c + 1])
        dx[c] = -x[c] + a11 * y1 - s1 * y2 + i1
        dx[c + 1] = -x[c + 1] + s2 * y1 + a22 * y2 + i2
    # Driven edges only ever write to their driven cell, so the oscillator cells see exactly
    # the same sequence of floating-point operations with or without a motor layer attached.
    for e in range(edges.shape[0]):
        i = 2 * edges[e, 0]
        j = 2 * edges[e, 1]
        cos_t = edge_table[e, 0]
        sin_t = edge_table[e, 1]
        k = edge_table[e, 2]
        dx[i] += k * (cos_t * x[j] - sin_t * x[j + 1] - x[i])
        dx[i + 1] += k * (sin_t * x[j] + cos_t * x[j + 1] - x[i + 1])
        if edge_table[e, 3] != 0.0:
            dx[j] += k * (cos_t * x[i] + sin_t * x[i + 1] - x[j])
            dx[j + 1] += k * (-sin_t * x[i] + cos_t * x[i + 1] - x[j + 1])
    for c in range(x.size):
        dx[c] *= time_scale


@numba.njit(cache=True, inline="always")
def _work(size):  # pragma: no cover - compiled
    """RK4's scratch ``(slope, point, acc, pair)`` for one copy, 1-tuples of (size,)."""
    return ((np.empty(size),), (np.empty(size),), (np.empty(size),), (np.empty(size),))


@numba.njit(cache=True)
def _advance_kernel(x, dt, n_steps, method, coefficients, edges, edge_table):
    """Advance every copy of ``x`` (B, n, 2) by ``n_steps`` in place.

    Returns -1 on success, else the number of steps after which a copy was non-finite.
    """
    args = (coefficients, edges, edge_table)
    flat = x.reshape((x.shape[0], 2 * x.shape[1]))
    work = _work(flat.shape[1])
    unrecorded = (np.empty((0, flat.shape[1])),)
    for b in range(flat.shape[0]):
        status = integrate_copy(
            _rhs, method, _STAGE_SUM, (flat[b],), args, dt, n_steps, n_steps + 1, unrecorded, work
        )
        if status >= 0:
            return status
    return -1


@numba.njit(cache=True)
def _record_kernel(
    x, trajectory, dt, n_steps, record_every, method, coefficients, edges, edge_table
):
    """Integrate every copy of ``x`` (B, n, 2), storing every ``record_every``-th state.

    ``trajectory`` has shape (n_steps // record_every + 1, B, n, 2); row 0 is the initial state.
    Returns -1 on success, else the number of steps after which a copy was non-finite.
    """
    args = (coefficients, edges, edge_table)
    size = 2 * x.shape[1]
    flat = x.reshape((x.shape[0], size))
    flat_trajectory = trajectory.reshape((trajectory.shape[0], x.shape[0], size))
    work = _work(size)
    current = np.empty(size)
    for b in range(flat.shape[0]):
        current[:] = flat[b]
        rows = (flat_trajectory[:, b],)
        status = integrate_copy(
            _rhs, method, _STAGE_SUM, (current,), args, dt, n_steps, record_every, rows, work
        )
        if status >= 0:
            return status
    return -1


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ArenaCellParams:
    """Parameters of one Arena oscillator cell (Arena et al. 2017, eqs. 7-8).

    Attributes:
        mu: Self-excitation above the bifurcation; 0.23 gives a near-harmonic limit cycle.
        eps: Asymmetry between the two self-connections.
        s1: Weight of ``y2`` onto ``x1`` (enters with a minus sign).
        s2: Weight of ``y1`` onto ``x2``.
        i1: Constant input (bias) of ``x1``.
        i2: Constant input (bias) of ``x2``.
    """

    mu: float = 0.23
    eps: float = 0.0
    s1: float = 1.0
    s2: float = 1.0
    i1: float = 0.0
    i2: float = 0.0

    def __post_init__(self) -> None:
        coerce_fields(self, finite_float, "mu", "eps", "s1", "s2", "i1", "i2")

    def coefficients(self, time_scale: float = 1.0) -> np.ndarray:
        """Kernel coefficient vector ``[a11, s1, s2, a22, i1, i2, time_scale]``.

        Args:
            time_scale: Factor multiplying the right-hand side (``T0 / period_s``).

        Returns:
            Float64 array of length 7.
        """
        return np.array(
            [
                1.0 + self.mu + self.eps,
                self.s1,
                self.s2,
                1.0 + self.mu - self.eps,
                self.i1,
                self.i2,
                time_scale,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class LimitCycle:
    """Numerically measured limit cycle of an uncoupled cell, in dimensionless time.

    Attributes:
        period: Natural period ``T0`` (dimensionless time units).
        amplitude: Maximum of ``|x1|`` on the cycle; ``x1 / amplitude`` lies in [-1, 1].
        amplitude_x2: Maximum of ``|x2|`` on the cycle.
    """

    period: float
    amplitude: float
    amplitude_x2: float


@functools.lru_cache(maxsize=64)
def limit_cycle(cell: ArenaCellParams = ArenaCellParams()) -> LimitCycle:  # noqa: B008
    """Measure the period and amplitude of the uncoupled cell's limit cycle (cached per cell).

    Integrates one cell with RK4 at ``dt = 1e-3`` in chunks of 100 time units until two
    consecutive chunks give the same period and amplitude within 1e-9 relative. The period is
    the mean interval between upward crossings of ``x2`` through the centre of its range
    (linear interpolation between samples; the interpolation bias is the same at every
    crossing and cancels in the intervals).

    Args:
        cell: Cell parameters.

    Returns:
        The measured limit cycle.

    Raises:
        ValueError: If the cell does not oscillate (no limit cycle reached from (1, 0)).
    """
    coefficients = cell.coefficients(1.0)
    edges = np.zeros((0, 2), dtype=np.int64)
    edge_table = np.zeros((0, _N_EDGE_COLUMNS), dtype=np.float64)
    state = np.array([[[1.0, 0.0]]])
    trajectory = np.empty((_CYCLE_CHUNK_STEPS + 1, 1, 1, 2))
    previous: tuple[float, float, float] | None = None
    for _ in range(_CYCLE_MAX_CHUNKS):
        status = _record_kernel(
            state,
            trajectory,
            _CYCLE_DT,
            _CYCLE_CHUNK_STEPS,
            1,
            RK4_CODE,
            coefficients,
            edges,
            edge_table,
        )
        if status >= 0:
            raise ValueError(
                f"cell: expected parameters with a bounded limit cycle, got {cell} "
                "(the state diverged)"
            )
        state = trajectory[-1].copy()
        x1 = trajectory[:, 0, 0, 0]
        x2 = trajectory[:, 0, 0, 1]
        centre = 0.5 * (x2.max() + x2.min())
        below = x2[:-1] - centre < 0.0
        upward = np.flatnonzero(below & (x2[1:] - centre >= 0.0))
        if upward.size < 3 or x2.max() - x2.min() < 1e-6:
            raise ValueError(
                f"cell: expected parameters with a limit cycle, got {cell} "
                f"(the state settled near {state[0, 0].tolist()})"
            )
        fraction = (centre - x2[upward]) / (x2[upward + 1] - x2[upward])
        crossing_times = (upward + fraction) * _CYCLE_DT
        period = float((crossing_times[-1] - crossing_times[0]) / (upward.size - 1))
        whole_cycles = slice(upward[0], upward[-1] + 1)
        amplitude = _refined_peak(np.abs(x1[whole_cycles]))
        amplitude_x2 = _refined_peak(np.abs(x2[whole_cycles]))
        current = (period, amplitude, amplitude_x2)
        if previous is not None and all(
            abs(a - b) <= _CYCLE_RTOL * abs(b) for a, b in zip(current, previous, strict=True)
        ):
            return LimitCycle(period=period, amplitude=amplitude, amplitude_x2=amplitude_x2)
        previous = current
    horizon = _CYCLE_MAX_CHUNKS * _CYCLE_CHUNK_STEPS * _CYCLE_DT
    raise ValueError(
        f"cell: expected parameters whose limit cycle is reached within "
        f"{horizon:g} time units, got {cell}"
    )


def _refined_peak(samples: np.ndarray) -> float:
    """Maximum of a smooth sampled signal, refined by a parabola through the top three samples."""
    index = int(np.argmax(samples))
    if index == 0 or index == samples.size - 1:
        return float(samples[index])
    left, top, right = samples[index - 1], samples[index], samples[index + 1]
    curvature = left - 2.0 * top + right
    if curvature >= 0.0:
        return float(top)
    return float(top - 0.125 * (right - left) ** 2 / curvature)


@dataclass(frozen=True, eq=False)
class ArenaNetworkParams:
    """A network of Arena cells coupled by rotation matrices along edges.

    Array fields accept array-likes and are stored as read-only numpy arrays.

    Attributes:
        n_cells: Number of cells (oscillator cells plus driven cells).
        edges: (E, 2) integer cell indices. Row ``(i, j)`` couples cell ``i`` to cell ``j`` with
            desired phase difference ``phase_i - phase_j = theta``. For a driven edge ``i`` is
            the driven cell and ``j`` its driver.
        theta: (E,) desired phase of ``i`` minus that of ``j``, radians.
        gain: Coupling gain ``k`` per edge, a scalar (all edges) or (E,), >= 0.
        bidirectional: Which edges are bidirectional tree edges (True) or driven one-way edges
            (False); a scalar (all edges) or (E,) bool. The bidirectional edges must form a
            tree over the oscillator cells (the cells that are not driven); every driven cell
            has exactly one driven edge and its chain of drivers ends at an oscillator cell.
        cell: Parameters shared by all cells.
        period_s: Period of the uncoupled cell in seconds; ``dt`` is then in seconds. None
            keeps the cell's dimensionless time (period ``T0``).
    """

    n_cells: int
    edges: np.ndarray
    theta: np.ndarray
    gain: np.ndarray = 1.0  # type: ignore[assignment]
    bidirectional: np.ndarray = True  # type: ignore[assignment]
    cell: ArenaCellParams = ArenaCellParams()
    period_s: float | None = None
    # (coefficients, edges, edge table): the kernels' last three arguments.
    _kernel_args: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False)
    _limit_cycle: LimitCycle = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n_cells = count("n_cells", self.n_cells)

        edges = np.asarray(self.edges)
        if edges.size == 0:
            edges = edges.reshape(0, 2)
        if edges.ndim != 2 or edges.shape[1] != 2:
            raise ValueError(f"edges: expected shape (E, 2), got shape {edges.shape}")
        edges = int64_array("edges", edges, "integer cell indices")
        n_edges = edges.shape[0]
        out_of_range = (edges < 0) | (edges >= n_cells)
        if out_of_range.any():
            row = int(np.flatnonzero(out_of_range.any(axis=1))[0])
            raise ValueError(
                f"edges: expected indices in [0, {n_cells - 1}], got "
                f"{edges[row].tolist()} in row {row}"
            )
        self_loops = np.flatnonzero(edges[:, 0] == edges[:, 1])
        if self_loops.size:
            row = int(self_loops[0])
            raise ValueError(
                f"edges: expected no self-loops, got {edges[row].tolist()} in row {row}"
            )

        theta = item_floats("theta", self.theta, n_edges, item="edge", allow_scalar=False)
        gain = item_floats("gain", self.gain, n_edges, item="edge")
        require_each("gain", gain, gain >= 0.0, "values >= 0", "edge")
        bidirectional = np.asarray(self.bidirectional)
        if bidirectional.dtype != np.bool_:
            raise ValueError(
                f"bidirectional: expected bool or (E,) bool array, got dtype {bidirectional.dtype}"
            )
        if bidirectional.ndim == 0:
            bidirectional = np.full(n_edges, bool(bidirectional))
        if bidirectional.shape != (n_edges,):
            raise ValueError(
                f"bidirectional: expected shape ({n_edges},), got shape {bidirectional.shape}"
            )

        _validate_topology(n_cells, edges, bidirectional)

        period_s = None if self.period_s is None else positive_float("period_s", self.period_s)
        if not isinstance(self.cell, ArenaCellParams):
            raise ValueError(f"cell: expected ArenaCellParams, got {self.cell!r}")
        cycle = limit_cycle(self.cell)
        time_scale = 1.0 if period_s is None else cycle.period / period_s

        object.__setattr__(self, "n_cells", n_cells)
        object.__setattr__(self, "edges", read_only(edges))
        object.__setattr__(self, "theta", read_only(theta))
        object.__setattr__(self, "gain", read_only(gain))
        object.__setattr__(self, "bidirectional", read_only(bidirectional))
        object.__setattr__(self, "period_s", period_s)
        object.__setattr__(self, "_limit_cycle", cycle)
        edge_table = np.empty((n_edges, _N_EDGE_COLUMNS), dtype=np.float64)
        edge_table[:, 0] = np.cos(theta)
        edge_table[:, 1] = np.sin(theta)
        edge_table[:, 2] = gain
        edge_table[:, 3] = bidirectional
        kernel_args = (self.cell.coefficients(time_scale), np.ascontiguousarray(edges), edge_table)
        object.__setattr__(self, "_kernel_args", kernel_args)

    @property
    def limit_cycle(self) -> LimitCycle:
        """The uncoupled cell's limit cycle, in dimensionless time."""
        return self._limit_cycle

    @property
    def amplitude(self) -> float:
        """Limit-cycle amplitude of ``x1`` (max ``|x1|``), for normalising outputs to [-1, 1]."""
        return self._limit_cycle.amplitude

    @property
    def time_scale(self) -> float:
        """Factor ``T0 / period_s`` multiplying the right-hand side (1 without ``period_s``)."""
        return float(self._kernel_args[0][6])

    @property
    def period(self) -> float:
        """Period of the uncoupled cell in the network's time unit (``period_s`` or ``T0``)."""
        return self._limit_cycle.period if self.period_s is None else self.period_s

    @property
    def driven_cells(self) -> np.ndarray:
        """Indices of the driven cells (targets of one-way edges), ascending."""
        return np.sort(self.edges[~self.bidirectional, 0])

    @property
    def oscillator_cells(self) -> np.ndarray:
        """Indices of the cells that are not driven (the tree's nodes), ascending."""
        return np.setdiff1d(np.arange(self.n_cells), self.driven_cells)


def _validate_topology(n_cells: int, edges: np.ndarray, bidirectional: np.ndarray) -> None:
    """Check the driven-cell structure and that the bidirectional edges form a tree."""
    driven_edges = edges[~bidirectional]
    driver_of = np.full(n_cells, -1, dtype=np.int64)
    for driven, driver in driven_edges.tolist():
        if driver_of[driven] >= 0:
            raise ValueError(
                f"edges: expected at most one driven edge per driven cell, got cell "
                f"{driven} driven by cells {int(driver_of[driven])} and {driver}"
            )
        driver_of[driven] = driver
    is_driven = driver_of >= 0
    tree_edges = edges[bidirectional]
    in_tree_and_driven = is_driven[tree_edges].any(axis=1) if tree_edges.size else np.zeros(0, bool)
    if in_tree_and_driven.any():
        row = tree_edges[int(np.flatnonzero(in_tree_and_driven)[0])].tolist()
        raise ValueError(
            f"edges: expected bidirectional edges between oscillator (non-driven) "
            f"cells only, got bidirectional edge {row} touching a driven cell"
        )
    for start in np.flatnonzero(is_driven).tolist():
        cell = start
        for _ in range(n_cells):
            cell = int(driver_of[cell])
            if not is_driven[cell]:
                break
        else:
            raise ValueError(
                f"edges: expected every chain of drivers to end at an oscillator "
                f"cell, got a cycle of driven edges through cell {start}"
            )
    n_oscillators = int(n_cells - is_driven.sum())
    if tree_edges.shape[0] != n_oscillators - 1:
        raise ValueError(
            f"edges: expected the bidirectional edges to form a tree over the "
            f"{n_oscillators} oscillator cells ({n_oscillators - 1} edges), got "
            f"{tree_edges.shape[0]} bidirectional edges"
        )
    root = list(range(n_cells))

    def find(node: int) -> int:
        while root[node] != node:
            root[node] = root[root[node]]
            node = root[node]
        return node

    for i, j in tree_edges.tolist():
        ri, rj = find(i), find(j)
        if ri == rj:
            raise ValueError(
                f"edges: expected the bidirectional edges to form a tree, got a "
                f"cycle closed by edge {[i, j]}"
            )
        root[ri] = rj


# --------------------------------------------------------------------------------------------
# Stepping
# --------------------------------------------------------------------------------------------


def _as_batch(params: ArenaNetworkParams, state: np.ndarray, name: str = "state") -> np.ndarray:
    """View ``state`` as (B, n_cells, 2), checking its shape."""
    shape = state.shape
    if state.ndim == 2 and shape[0] == params.n_cells and shape[1] == 2:
        return state.reshape(1, params.n_cells, 2)
    if state.ndim == 3 and shape[1] == params.n_cells and shape[2] == 2:
        return state
    raise ValueError(
        f"{name}: expected shape ({params.n_cells}, 2) or (B, {params.n_cells}, 2), "
        f"got shape {shape}"
    )


def step_inplace(
    params: ArenaNetworkParams,
    state: np.ndarray,
    dt: float,
    integrator: Integrator | str = Integrator.RK4,
) -> None:
    """Advance ``state`` by one step of ``dt``, overwriting it (the closed-loop hot path).

    Args:
        params: Network parameters.
        state: C-contiguous, writable float64 array (n_cells, 2) or (B, n_cells, 2).
        dt: Step in the network's time unit (seconds when ``period_s`` is set).
        integrator: Integration strategy.

    Raises:
        ValueError: On a bad ``dt``, ``integrator``, state shape, dtype or layout, or if the
            state is (or becomes) non-finite.
    """
    method = integrator_code("integrator", integrator)
    dt = positive_float("dt", dt)
    batch = _as_batch(params, writable_array("state", state, _FLOAT64))
    coefficients, edges, edge_table = params._kernel_args  # a *-call would cost ~40 ns more
    status = _advance_kernel(batch, dt, 1, method, coefficients, edges, edge_table)
    if status >= 0:
        raise_non_finite(status)


def advance(
    params: ArenaNetworkParams,
    state: npt.ArrayLike,
    dt: float,
    n_steps: int,
    integrator: Integrator | str = Integrator.RK4,
) -> np.ndarray:
    """Return the state after ``n_steps`` steps of ``dt`` (pure; the input is not modified).

    Args:
        params: Network parameters.
        state: (n_cells, 2) or (B, n_cells, 2).
        dt: Step in the network's time unit (seconds when ``period_s`` is set).
        n_steps: Number of steps, >= 0.
        integrator: Integration strategy.

    Returns:
        New float64 array with the shape of ``state``.

    Raises:
        ValueError: On bad arguments or a non-finite state.
    """
    method = integrator_code("integrator", integrator)
    dt = positive_float("dt", dt)
    n_steps = count("n_steps", n_steps, minimum=0)
    new_state = np.array(state, dtype=np.float64, order="C")  # a private copy, advanced in place
    status = _advance_kernel(
        _as_batch(params, new_state), dt, n_steps, method, *params._kernel_args
    )
    if status >= 0:
        raise_non_finite(status)
    return new_state


def step(
    params: ArenaNetworkParams,
    state: npt.ArrayLike,
    dt: float,
    integrator: Integrator | str = Integrator.RK4,
) -> np.ndarray:
    """Return the state one step of ``dt`` later: :func:`advance` with ``n_steps = 1``.

    Pure (the input is not modified); arguments, result and errors are those of :func:`advance`.
    """
    return advance(params, state, dt, 1, integrator)


def simulate(
    params: ArenaNetworkParams,
    state: npt.ArrayLike,
    dt: float,
    n_steps: int,
    integrator: Integrator | str = Integrator.RK4,
    record_every: int = 1,
) -> np.ndarray:
    """Integrate ``n_steps`` steps and return the recorded trajectory.

    Args:
        params: Network parameters.
        state: Initial state, (n_cells, 2) or (B, n_cells, 2).
        dt: Step in the network's time unit (seconds when ``period_s`` is set).
        n_steps: Number of steps, >= 0.
        integrator: Integration strategy.
        record_every: Keep every ``record_every``-th state (row ``r`` is at time
            ``r * record_every * dt``).

    Returns:
        Array (n_steps // record_every + 1, *state.shape); row 0 is the initial state.

    Raises:
        ValueError: On bad arguments or a non-finite state.
    """
    method = integrator_code("integrator", integrator)
    dt = positive_float("dt", dt)
    n_steps = count("n_steps", n_steps, minimum=0)
    record_every = count("record_every", record_every)
    current = np.asarray(state, dtype=np.float64)
    batch = np.ascontiguousarray(_as_batch(params, current))
    n_rows = n_steps // record_every + 1
    trajectory = np.empty((n_rows, *current.shape))
    status = _record_kernel(
        batch,
        trajectory.reshape(n_rows, *batch.shape),
        dt,
        n_steps,
        record_every,
        method,
        *params._kernel_args,
    )
    if status >= 0:
        raise_non_finite(status)
    return trajectory


# --------------------------------------------------------------------------------------------
# State helpers
# --------------------------------------------------------------------------------------------


def cell_phase(state: npt.ArrayLike) -> np.ndarray:
    """Geometric phase ``atan2(x2, x1)`` of every cell, radians in (-pi, pi].

    Args:
        state: Array (..., 2).

    Returns:
        Array (...,) of phases; the phase increases with time on the limit cycle.
    """
    array = np.asarray(state, dtype=np.float64)
    return np.arctan2(array[..., 1], array[..., 0])


def edge_phase_error(params: ArenaNetworkParams, state: npt.ArrayLike) -> np.ndarray:
    """Per-edge locking error ``wrap(phase_i - phase_j - theta)``, radians in [-pi, pi).

    Args:
        params: Network parameters.
        state: (n_cells, 2) or (B, n_cells, 2).

    Returns:
        Array (E,) or (B, E).
    """
    phase = cell_phase(state)
    difference = phase[..., params.edges[:, 0]] - phase[..., params.edges[:, 1]] - params.theta
    return (difference + np.pi) % (2.0 * np.pi) - np.pi


def normalised_output(params: ArenaNetworkParams, state: npt.ArrayLike) -> np.ndarray:
    """Cell outputs ``x1 / amplitude``, in [-1, 1] on the uncoupled limit cycle.

    Args:
        params: Network parameters.
        state: Array (..., 2).

    Returns:
        Array (...,).
    """
    return np.asarray(state, dtype=np.float64)[..., 0] / params.amplitude


def random_state(
    n_cells: int,
    rng: np.random.Generator,
    scale: float = 1.0,
    batch_size: int | None = None,
) -> np.ndarray:
    """Draw an initial state with independent normal entries (mean 0, std ``scale``).

    Args:
        n_cells: Number of cells.
        rng: Source of randomness (never a global generator).
        scale: Standard deviation; about the limit-cycle amplitude (~1) by default.
        batch_size: If given, draw (batch_size, n_cells, 2) independent copies.

    Returns:
        Float64 array (n_cells, 2) or (batch_size, n_cells, 2).

    Raises:
        ValueError: On a bad ``n_cells``, ``rng``, ``scale`` or ``batch_size``.
    """
    n_cells = count("n_cells", n_cells)
    rng = generator(rng)
    scale = positive_float("scale", scale)
    batch_size = optional_count("batch_size", batch_size)
    shape = (n_cells, 2) if batch_size is None else (batch_size, n_cells, 2)
    return rng.normal(0.0, scale, size=shape)
