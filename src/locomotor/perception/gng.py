"""A dynamic-density growing neural gas over a depth point cloud (the attention model).

The standard growing neural gas (Fritzke 1995) fits a graph of nodes to the input points:
for each input ``x`` the nearest node ``s1`` (winner) and the second nearest ``s2`` are
found, the edges of ``s1`` age by one, ``s1`` accumulates the squared error ``|x - h_s1|^2``,
``s1`` moves towards ``x`` by ``eps_winner`` and its neighbours by ``eps_neighbour``, the
edge ``s1 - s2`` is made (or refreshed) with age 0, edges older than ``max_edge_age`` are
deleted and nodes left without edges removed; every ``insert_interval`` inputs a node is
inserted half-way between the node ``q`` of largest error and its neighbour ``f`` of largest
error (the edge ``q - f`` replaced by ``q - r - f``, the errors of ``q`` and ``f`` scaled by
``error_split``, the new node taking ``q``'s), and every error decays by ``error_decay`` per
input.

The dynamic density of the paper (section III-A, Algorithm 1) adds an attention sphere of
radius ``r`` and centre ``mu`` (from :mod:`locomotor.perception.affordance`):

- eq. 1, the node strength ``delta_k = e^{-(r + |h_k - mu|)} / (1 + e^{-(r + |h_k - mu|)})``;
- eq. 2, the random-search probability ``S(P) = 0.2 + e^{-(r + |P - mu|)} / (1 +
  e^{-(r + |P - mu|)})``: a drawn point is used only with probability ``S`` (Algorithm 1
  lines 9-11), so points near ``mu`` are used more often;
- Algorithm 1 line 6: while attending, a share ``focus_share`` of the candidates is drawn
  from the points inside the sphere ``|P - mu| <= r`` (the rest from the whole cloud, so
  that the map outside the sphere keeps following the scene);
- Algorithm 1 line 15, the utility ``U`` of GNG-U (Fritzke 1997): the winner's utility
  grows by ``|x - h_s2|^2 - |x - h_s1|^2`` (what the map would lose without it), every
  utility decays by ``error_decay``, and every ``insert_interval`` inputs the node with the
  smallest weighted utility ``U_i (delta_i / delta_0)^2`` (``delta_0``: the strength at
  ``mu``) is removed when the largest error exceeds ``utility_ratio`` times it, so nodes
  far from the sphere give way first (docs/perception.md says why we weight instead of
  dividing as the typeset line does).

Distances in eqs. 1-2 are in units of ``length_scale_m`` (1 m reads them in metres).
Without attention (``radius <= 0``, the paper's ``r = -1``) every candidate is used, drawn
uniformly from the cloud, and every strength is 1.

One :func:`update` is one perception frame: ``samples_per_update`` inputs are used (at most
``max_draws_per_sample`` times as many candidates drawn), each adapting the map as above.
The state lives in arrays preallocated to ``max_nodes``; the frame runs in one compiled
kernel, seeded from the caller's :class:`numpy.random.Generator` (the same seed gives the
same map bit for bit).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numba
import numpy as np

from locomotor.parameters import check_fields, param

NO_EDGE = -1
"""Entry of the edge-age matrix between two nodes that share no edge."""

F_EPS_WINNER, F_EPS_NEIGHBOUR, F_ERROR_SPLIT, F_ERROR_DECAY, F_UTILITY_RATIO, F_FOCUS, \
    F_SCALE = range(7)
I_SAMPLES, I_MAX_AGE, I_INTERVAL, I_MAX_DRAWS = range(4)
"""Rows of the packed float and int parameter arrays the kernel takes."""


@dataclass(frozen=True)
class GngParams:
    """Parameters of the dynamic-density growing neural gas.

    Attributes:
        max_nodes: Most nodes the map may hold (its arrays are this long).
        samples_per_update: Inputs used in one perception frame.
        eps_winner: Step of the winner towards an input (Fritzke's ``eps_b``).
        eps_neighbour: Step of the winner's neighbours towards an input (``eps_n``).
        max_edge_age: Age (in the winner's inputs) past which an edge is deleted.
        insert_interval: Inputs between two node insertions (Fritzke's ``lambda``).
        error_split: Factor on the errors of the two nodes a new node is put between
            (Fritzke's ``alpha``).
        error_decay: Factor on every error and utility per input (the paper's ``v_E``).
        utility_ratio: GNG-U's ``k``: a node is removed when the largest error exceeds
            this many times its weighted utility.
        focus_share: Share of the candidates drawn from the points inside the attention
            sphere while attending (Algorithm 1 line 6).
        length_scale_m: Unit of the distances in eqs. 1-2, m.
        max_draws_per_sample: Most candidates drawn per input used: a frame stops early
            when eq. 2 rejects this many on average.
    """

    max_nodes: int = param(150, low=3, high=2000, integer=True)
    samples_per_update: int = param(400, low=1, high=1_000_000, integer=True)
    eps_winner: float = param(0.1, low=0.0, high=1.0, low_open=True)
    eps_neighbour: float = param(0.005, low=0.0, high=1.0)
    max_edge_age: int = param(50, low=1, high=1_000_000, integer=True)
    insert_interval: int = param(50, low=1, high=1_000_000, integer=True)
    error_split: float = param(0.5, low=0.0, high=1.0, low_open=True)
    error_decay: float = param(0.995, low=0.0, high=1.0, low_open=True)
    utility_ratio: float = param(100.0, low=1.0)
    focus_share: float = param(0.5, low=0.0, high=1.0)
    length_scale_m: float = param(1.0, unit="m", low=0.0, low_open=True)
    max_draws_per_sample: int = param(10, low=1, high=1000, integer=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Attention:
    """The attended sphere: where the map grows denser.

    Attributes:
        radius_m: Sphere radius ``r``, m; zero or less attends nowhere.
        centre: Sphere centre ``mu``, m (x, y, z).
    """

    radius_m: float
    centre: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not math.isfinite(self.radius_m):
            raise ValueError(f"radius_m = {self.radius_m!r}: expected a finite number")
        if len(self.centre) != 3 or not all(math.isfinite(c) for c in self.centre):
            raise ValueError(f"centre = {self.centre!r}: expected three finite numbers")


NO_ATTENTION = Attention(-1.0, (-1.0, -1.0, -1.0))
"""The paper's initial ``r = -1, mu = -1``: no sphere."""


@dataclass
class GngState:
    """The map: node arrays preallocated to ``max_nodes``; slots of removed nodes reused.

    Attributes:
        position: Node positions ``h``, m (max_nodes, 3).
        error: Accumulated squared error per node, m^2.
        utility: GNG-U utility per node, m^2.
        strength: Node strength ``delta`` of eq. 1 at the end of the last frame (1 when
            not attending, 0 for a free slot).
        age: Edge ages (max_nodes, max_nodes), symmetric, :data:`NO_EDGE` where none.
        active: Whether a slot holds a node.
        inputs: Inputs used since the map was made (one-element array, for the kernel).
    """

    position: np.ndarray
    error: np.ndarray
    utility: np.ndarray
    strength: np.ndarray
    age: np.ndarray
    active: np.ndarray
    inputs: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))

    @classmethod
    def empty(cls, params: GngParams) -> GngState:
        """A map with no nodes (the first :func:`update` seeds two)."""
        m = params.max_nodes
        return cls(position=np.zeros((m, 3)), error=np.zeros(m), utility=np.zeros(m),
                   strength=np.zeros(m), age=np.full((m, m), NO_EDGE, dtype=np.int32),
                   active=np.zeros(m, dtype=np.bool_))

    def copy(self) -> GngState:
        """An independent copy (every array copied)."""
        return GngState(self.position.copy(), self.error.copy(), self.utility.copy(),
                        self.strength.copy(), self.age.copy(), self.active.copy(),
                        self.inputs.copy())

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(np.count_nonzero(self.active))

    def nodes(self) -> np.ndarray:
        """Slots that hold a node, ascending."""
        return np.flatnonzero(self.active)

    def edges(self) -> np.ndarray:
        """Edges as (E, 2) slot pairs ``i < j``."""
        i, j = np.nonzero(np.triu(self.age >= 0, k=1))
        return np.column_stack((i, j))


@functools.lru_cache(maxsize=32)
def _packed(params: GngParams) -> tuple[np.ndarray, np.ndarray]:
    floats = np.array([params.eps_winner, params.eps_neighbour, params.error_split,
                       params.error_decay, params.utility_ratio, params.focus_share,
                       params.length_scale_m])
    ints = np.array([params.samples_per_update, params.max_edge_age, params.insert_interval,
                     params.max_draws_per_sample], dtype=np.int64)
    return floats, ints


def update(state: GngState, params: GngParams, points: np.ndarray, rng: np.random.Generator,
           attention: Attention = NO_ATTENTION) -> int:
    """One perception frame: adapt ``state`` in place to the point cloud ``points``.

    Args:
        state: The map, from :meth:`GngState.empty` with the same ``params``.
        params: The parameters.
        points: The cloud, (N, 3) finite points in metres, N >= 2.
        rng: Source of the frame's seed.
        attention: The attended sphere, or :data:`NO_ATTENTION`.

    Returns:
        The number of inputs used (``samples_per_update`` unless eq. 2 rejected more
        than ``max_draws_per_sample`` candidates per input on average).

    Raises:
        ValueError: Points of the wrong shape or not finite, or a state not made for
            ``params``.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"points: shape {points.shape}: expected (N, 3) with N >= 2")
    if not np.isfinite(points).all():
        raise ValueError("points: expected finite coordinates (drop the pixels with no depth)")
    if state.active.shape[0] != params.max_nodes:
        raise ValueError(f"state: {state.active.shape[0]} slots: expected max_nodes = "
                         f"{params.max_nodes}")
    if state.n_nodes < 2:
        # Algorithm 1 line 1: two nodes at random positions (two points of the cloud).
        first, second = rng.choice(points.shape[0], size=2, replace=False)
        state.active[:] = False
        state.age[:] = NO_EDGE
        state.position[:2] = points[[first, second]]
        state.active[:2] = True
        state.age[0, 1] = state.age[1, 0] = 0
    floats, ints = _packed(params)
    centre = np.asarray(attention.centre, dtype=np.float64)
    inside = np.empty(points.shape[0], dtype=np.int64)
    seed = int(rng.integers(0, 2**32 - 1))
    return int(gng_frame(points, inside, float(attention.radius_m), centre, floats, ints,
                         state.position, state.error, state.utility, state.strength,
                         state.age, state.active, state.inputs, seed))


@numba.njit(cache=True)
def sigmoid_term(radius, distance, scale):  # pragma: no cover - compiled
    """``e^{-x} / (1 + e^{-x})`` with ``x = (radius + distance) / scale`` (eqs. 1-2)."""
    x = (radius + distance) / scale
    if x >= 0.0:
        e = math.exp(-x)
        return e / (1.0 + e)
    return 1.0 / (1.0 + math.exp(x))


@numba.njit(cache=True)
def _distance(a, b):  # pragma: no cover - compiled
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


@numba.njit(cache=True)
def _degree(age, i):  # pragma: no cover - compiled
    count = 0
    for j in range(age.shape[0]):
        if age[i, j] >= 0:
            count += 1
    return count


@numba.njit(cache=True)
def _drop(i, age, active, error, utility):  # pragma: no cover - compiled
    """Remove node ``i`` and its edges."""
    for j in range(age.shape[0]):
        age[i, j] = -1
        age[j, i] = -1
    active[i] = False
    error[i] = 0.0
    utility[i] = 0.0


@numba.njit(cache=True)
def _learn(x, floats, max_age, gain, pos, error, utility, age, active):  # pragma: no cover
    """One GNG input: winners, error and utility, moves, ageing, edge and node deletion.

    Errors and utilities are held divided by the decay accumulated so far in the frame
    (``gain`` is its inverse): adding ``gain`` times an increment then equals decaying
    every node each input, without touching every node each input.
    """
    m = pos.shape[0]
    s1 = -1
    s2 = -1
    d1 = np.inf
    d2 = np.inf
    for i in range(m):
        if active[i]:
            d = (x[0] - pos[i, 0]) ** 2 + (x[1] - pos[i, 1]) ** 2 + (x[2] - pos[i, 2]) ** 2
            if d < d1:
                s2, d2 = s1, d1
                s1, d1 = i, d
            elif d < d2:
                s2, d2 = i, d
    error[s1] += gain * d1
    utility[s1] += gain * (d2 - d1)
    eps_w = floats[F_EPS_WINNER]
    eps_n = floats[F_EPS_NEIGHBOUR]
    for k in range(3):
        pos[s1, k] += eps_w * (x[k] - pos[s1, k])
    # The winner's neighbours move and their edges age; the edge to s2 is (re)made with
    # age 0, and any other past max_age is deleted, with a neighbour it leaves alone.
    for j in range(m):
        if age[s1, j] >= 0:
            for k in range(3):
                pos[j, k] += eps_n * (x[k] - pos[j, k])
            if j != s2 and age[s1, j] >= max_age:
                age[s1, j] = -1
                age[j, s1] = -1
                if _degree(age, j) == 0:
                    _drop(j, age, active, error, utility)
            else:
                age[s1, j] += 1
                age[j, s1] += 1
    age[s1, s2] = 0
    age[s2, s1] = 0


@numba.njit(cache=True)
def _rescale(gain, error, utility, active):  # pragma: no cover - compiled
    """Apply the decay held in ``gain`` to every node (see :func:`_learn`)."""
    for i in range(error.shape[0]):
        if active[i]:
            error[i] /= gain
            utility[i] /= gain


@numba.njit(cache=True)
def _remove_useless(radius, centre, floats, pos, error, utility, age,
                    active):  # pragma: no cover - compiled
    """GNG-U: remove the node of smallest weighted utility if the largest error dwarfs it."""
    m = pos.shape[0]
    attend = radius > 0.0
    scale = floats[F_SCALE]
    strength_0 = sigmoid_term(radius, 0.0, scale)
    e_max = 0.0
    worst = -1
    worst_score = np.inf
    n_active = 0
    for i in range(m):
        if not active[i]:
            continue
        n_active += 1
        if error[i] > e_max:
            e_max = error[i]
        score = utility[i]
        if attend:
            w = sigmoid_term(radius, _distance(pos[i], centre), scale) / strength_0
            score *= w * w
        if score < worst_score:
            worst, worst_score = i, score
    if worst < 0 or e_max <= floats[F_UTILITY_RATIO] * worst_score:
        return
    orphans = 0
    for j in range(m):
        if age[worst, j] >= 0 and _degree(age, j) == 1:
            orphans += 1
    if n_active - 1 - orphans < 2:
        return  # the map keeps two nodes at least
    neighbours = np.empty(m, dtype=np.int64)
    n = 0
    for j in range(m):
        if age[worst, j] >= 0:
            neighbours[n] = j
            n += 1
    _drop(worst, age, active, error, utility)
    for k in range(n):
        if _degree(age, neighbours[k]) == 0:
            _drop(neighbours[k], age, active, error, utility)


@numba.njit(cache=True)
def _insert(floats, pos, error, utility, age, active):  # pragma: no cover - compiled
    """Put a node half-way between the node of largest error and its worst neighbour."""
    m = pos.shape[0]
    q = -1
    free = -1
    for i in range(m):
        if active[i]:
            if q < 0 or error[i] > error[q]:
                q = i
        elif free < 0:
            free = i
    if q < 0 or free < 0:
        return
    f = -1
    for j in range(m):
        if age[q, j] >= 0 and (f < 0 or error[j] > error[f]):
            f = j
    if f < 0:
        return
    for k in range(3):
        pos[free, k] = 0.5 * (pos[q, k] + pos[f, k])
    active[free] = True
    age[q, f] = -1
    age[f, q] = -1
    age[q, free] = 0
    age[free, q] = 0
    age[f, free] = 0
    age[free, f] = 0
    split = floats[F_ERROR_SPLIT]
    error[q] *= split
    error[f] *= split
    error[free] = error[q]
    utility[free] = 0.5 * (utility[q] + utility[f])


@numba.njit(cache=True)
def gng_frame(points, inside, radius, centre, floats, ints, pos, error, utility, strength,
              age, active, inputs, seed):  # pragma: no cover - compiled
    """One perception frame (see the module doc); returns the number of inputs used.

    ``inside`` is scratch space as long as ``points``; ``floats`` and ``ints`` are the
    packed parameters (rows ``F_*`` and ``I_*``); ``seed`` seeds the kernel's generator.
    """
    np.random.seed(seed)
    n_points = points.shape[0]
    attend = radius > 0.0
    scale = floats[F_SCALE]
    focus = floats[F_FOCUS]
    n_inside = 0
    if attend:
        for p in range(n_points):
            if _distance(points[p], centre) <= radius:
                inside[n_inside] = p
                n_inside += 1
    samples = ints[I_SAMPLES]
    max_age = ints[I_MAX_AGE]
    interval = ints[I_INTERVAL]
    max_draws = samples * ints[I_MAX_DRAWS]
    decay = floats[F_ERROR_DECAY]
    gain = 1.0
    used = 0
    draws = 0
    while used < samples and draws < max_draws:
        draws += 1
        if attend and n_inside > 0 and np.random.random() < focus:
            p = inside[np.random.randint(0, n_inside)]
        else:
            p = np.random.randint(0, n_points)
        if attend:
            s = 0.2 + sigmoid_term(radius, _distance(points[p], centre), scale)
            if np.random.random() >= s:
                continue
        used += 1
        _learn(points[p], floats, max_age, gain, pos, error, utility, age, active)
        gain /= decay
        if gain > 1e30:  # keep the held values far from overflow
            _rescale(gain, error, utility, active)
            gain = 1.0
        inputs[0] += 1
        if inputs[0] % interval == 0:
            _remove_useless(radius, centre, floats, pos, error, utility, age, active)
            _insert(floats, pos, error, utility, age, active)
    _rescale(gain, error, utility, active)
    for i in range(pos.shape[0]):
        if not active[i]:
            strength[i] = 0.0
        elif attend:
            strength[i] = sigmoid_term(radius, _distance(pos[i], centre), scale)
        else:
            strength[i] = 1.0
    return used
