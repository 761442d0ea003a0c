"""Object affordance from the map: normals, the non-homogeneous nodes, an obstacle box.

Following section III-B of the neuromusculoskeletal quadruped paper:

- eq. 3, a node's normal ``N_i = 1/N_i^edge sum_k (h_i - n_k) x (h_i - n_{k+1}) /
  |(h_i - n_k) x (h_i - n_{k+1})|`` over consecutive neighbours ``n_k, n_{k+1}`` around
  the node. We order the neighbours by their angle about a provisional normal (the
  aligned sum of the cross products of every pair of edges), skip a consecutive pair more
  than half a turn apart (the open side of a node at the map's border, whose cross product
  would point the other way), scale the sum to unit length and turn it upward
  (``N_z >= 0``), so that a plane gives one normal. A node with fewer than two edges, or
  with all its neighbours on one line, has no normal.
- a node is *non-homogeneous* when the angle ``theta(N_i)`` between its normal and the
  vertical exceeds ``max_tilt_deg`` (the paper's ``Theta``);
- the attention centre ``C_a`` is the mean of the non-homogeneous nodes and the radius
  ``R_a`` the largest distance of one of them from ``C_a``: the paper typesets ``R_a =
  sum_i arg max (h_i - C_a)``, which we read as the maximum over ``i`` of ``|h_i - C_a|``
  (a sum of arg maxes has no meaning for a radius; the largest distance makes the sphere
  hold every non-homogeneous node);
- eq. 4, the density ``alpha = R_a / N^(non-H)``: metres of attention radius per
  non-homogeneous node, large while few nodes describe the obstacle. The paper has the
  SC raise the density while it is "lower than the threshold"; :attr:`Affordance.sparse`
  says whether ``alpha`` exceeds ``max_spacing_m``.

The obstacle (ours where the paper only says "size and position"): the ground height is
the median height of the homogeneous nodes (the ground fills most of the view); the nodes
*on top* are the homogeneous ones higher than ``height_threshold_m`` above it within
``R_a`` of ``C_a`` horizontally; the obstacle nodes are those and the non-homogeneous nodes
higher than ``height_threshold_m`` above the ground. Its axis-aligned box spans their
``x`` and ``y`` and rises from the ground to the highest of them. Safe footholds are the
nodes whose normal is within ``foothold_tilt_deg`` of vertical, on the ground (within
``height_threshold_m`` of its height) and farther than ``foothold_margin_m`` from the box's
footprint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from locomotor.parameters import check_fields, param
from locomotor.perception.gng import NO_ATTENTION, Attention, GngState


@dataclass(frozen=True)
class AffordanceParams:
    """Thresholds of the affordance detector.

    Attributes:
        max_tilt_deg: ``Theta``: a node whose normal leans farther than this from the
            vertical is non-homogeneous, deg.
        foothold_tilt_deg: Largest lean of a foothold's normal, deg.
        height_threshold_m: Height above the ground past which a node is on an obstacle,
            and the band about the ground height that counts as ground, m.
        foothold_margin_m: Least horizontal distance of a foothold from the obstacle's
            footprint, m.
        min_non_homogeneous: Fewest non-homogeneous nodes that make an obstacle and an
            attention sphere (fewer are taken for noise).
        attention_margin_m: Added to ``R_a`` for the attention sphere's radius, so that it
            takes in the ground at the obstacle's foot, m.
        max_spacing_m: Threshold on ``alpha = R_a / N^(non-H)`` above which the obstacle
            counts as too sparsely mapped, m.
    """

    max_tilt_deg: float = param(10.0, unit="deg", low=0.0, high=90.0, low_open=True,
                                high_open=True)
    foothold_tilt_deg: float = param(5.0, unit="deg", low=0.0, high=90.0, high_open=True)
    height_threshold_m: float = param(0.01, unit="m", low=0.0, low_open=True)
    foothold_margin_m: float = param(0.05, unit="m", low=0.0)
    min_non_homogeneous: int = param(3, low=1, integer=True)
    attention_margin_m: float = param(0.05, unit="m", low=0.0)
    max_spacing_m: float = param(0.01, unit="m", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Affordance:
    """What the detector found in one map.

    Attributes:
        normals: Unit normal per slot (max_nodes, 3), ``z >= 0``; NaN where none.
        tilt_deg: Angle of each normal from the vertical, deg; NaN where none.
        non_homogeneous: Whether each slot is a non-homogeneous node.
        count: ``N^(non-H)``.
        centre: ``C_a``, m (NaN when ``count`` is 0).
        radius_m: ``R_a``, m (0 when ``count`` is 0).
        density_m: ``alpha`` of eq. 4, m (NaN when ``count`` is 0).
        sparse: Whether ``alpha`` exceeds ``max_spacing_m``.
        attention: The sphere to attend (:data:`NO_ATTENTION` below
            ``min_non_homogeneous`` nodes).
        ground_z: Height of the ground, m (NaN for an empty map).
        box_centre: Centre of the obstacle box, m; None when there is no obstacle.
        box_size: Extents of the box in x and y and its height above the ground, m; None
            when there is no obstacle.
        footholds: Positions of the safe footholds (K, 3), m.
    """

    normals: np.ndarray
    tilt_deg: np.ndarray
    non_homogeneous: np.ndarray
    count: int
    centre: np.ndarray
    radius_m: float
    density_m: float
    sparse: bool
    attention: Attention
    ground_z: float
    box_centre: np.ndarray | None
    box_size: np.ndarray | None
    footholds: np.ndarray


def normals_of(state: GngState) -> np.ndarray:
    """Unit normal of every slot of the map (eq. 3, as the module doc reads it); NaN where none."""
    normals = np.full((state.active.shape[0], 3), np.nan)
    node_normals(state.position, state.age, state.active, normals)
    return normals


def detect(state: GngState, params: AffordanceParams) -> Affordance:
    """The normals, the non-homogeneous nodes, the obstacle and the footholds of a map."""
    normals = normals_of(state)
    m = state.active.shape[0]
    tilt = np.full(m, np.nan)
    non_h = np.zeros(m, dtype=np.bool_)
    foothold = np.zeros(m, dtype=np.bool_)
    stats = np.full(_N_STATS, np.nan)
    classify(state.position, state.active, normals,
             math.radians(params.max_tilt_deg), math.radians(params.foothold_tilt_deg),
             params.height_threshold_m, params.foothold_margin_m,
             params.min_non_homogeneous, tilt, non_h, foothold, stats)
    count = int(stats[S_COUNT])
    centre = stats[S_CENTRE:S_CENTRE + 3].copy()
    radius = float(stats[S_RADIUS]) if count else 0.0
    density = radius / count if count else math.nan
    attention = NO_ATTENTION
    if count >= params.min_non_homogeneous:
        attention = Attention(radius + params.attention_margin_m,
                              (float(centre[0]), float(centre[1]), float(centre[2])))
    box_centre = box_size = None
    if stats[S_OBSTACLE] > 0.0:
        box_centre = stats[S_BOX_CENTRE:S_BOX_CENTRE + 3].copy()
        box_size = stats[S_BOX_SIZE:S_BOX_SIZE + 3].copy()
    return Affordance(normals=normals, tilt_deg=tilt, non_homogeneous=non_h, count=count,
                      centre=centre, radius_m=radius, density_m=density,
                      sparse=bool(count) and density > params.max_spacing_m,
                      attention=attention, ground_z=float(stats[S_GROUND]),
                      box_centre=box_centre, box_size=box_size,
                      footholds=state.position[foothold].copy())


S_COUNT, S_CENTRE, S_RADIUS, S_GROUND, S_OBSTACLE, S_BOX_CENTRE, S_BOX_SIZE = 0, 1, 4, 5, 6, 7, 10
_N_STATS = 13
"""Slots of the ``stats`` array :func:`classify` fills."""


@numba.njit(cache=True)
def classify(pos, active, normals, max_tilt, foothold_tilt, height_threshold, margin,
             min_count, tilt, non_h, foothold, stats):  # pragma: no cover - compiled
    """Tilts (deg), the non-homogeneous nodes, the obstacle box and the footholds.

    Angles ``max_tilt`` and ``foothold_tilt`` in radians. Fills ``tilt``, ``non_h`` and
    ``foothold`` per slot and ``stats`` (slots ``S_*``; ``S_OBSTACLE`` is 1 when there is
    an obstacle box), as the module doc says.
    """
    m = pos.shape[0]
    count = 0
    n_flat = 0
    n_active = 0
    centre = np.zeros(3)
    heights = np.empty(m)
    all_heights = np.empty(m)
    for i in range(m):
        if not active[i]:
            continue
        all_heights[n_active] = pos[i, 2]
        n_active += 1
        if math.isnan(normals[i, 2]):
            continue
        angle = math.acos(min(1.0, max(-1.0, normals[i, 2])))
        tilt[i] = math.degrees(angle)
        if angle > max_tilt:
            non_h[i] = True
            count += 1
            for k in range(3):
                centre[k] += pos[i, k]
        else:
            heights[n_flat] = pos[i, 2]
            n_flat += 1
    stats[S_COUNT] = count
    if n_active == 0:
        return
    # The ground: the median height of the homogeneous nodes (of all, if none is).
    ground = np.median(heights[:n_flat]) if n_flat else np.median(all_heights[:n_active])
    stats[S_GROUND] = ground
    stats[S_OBSTACLE] = 0.0
    radius = 0.0
    if count:
        centre /= count
        for i in range(m):
            if non_h[i]:
                radius = max(radius, math.sqrt((pos[i, 0] - centre[0]) ** 2
                                               + (pos[i, 1] - centre[1]) ** 2
                                               + (pos[i, 2] - centre[2]) ** 2))
        for k in range(3):
            stats[S_CENTRE + k] = centre[k]
        stats[S_RADIUS] = radius
    lo_x = lo_y = np.inf
    hi_x = hi_y = top = -np.inf
    if count >= min_count:
        for i in range(m):
            if not active[i] or pos[i, 2] - ground <= height_threshold:
                continue
            near = math.hypot(pos[i, 0] - centre[0], pos[i, 1] - centre[1]) <= radius
            flat = not math.isnan(tilt[i]) and not non_h[i]
            if non_h[i] or (flat and near):
                lo_x = min(lo_x, pos[i, 0])
                hi_x = max(hi_x, pos[i, 0])
                lo_y = min(lo_y, pos[i, 1])
                hi_y = max(hi_y, pos[i, 1])
                top = max(top, pos[i, 2])
    obstacle = top > -np.inf
    if obstacle:
        height = top - ground
        stats[S_OBSTACLE] = 1.0
        stats[S_BOX_CENTRE] = 0.5 * (lo_x + hi_x)
        stats[S_BOX_CENTRE + 1] = 0.5 * (lo_y + hi_y)
        stats[S_BOX_CENTRE + 2] = ground + 0.5 * height
        stats[S_BOX_SIZE] = hi_x - lo_x
        stats[S_BOX_SIZE + 1] = hi_y - lo_y
        stats[S_BOX_SIZE + 2] = height
    for i in range(m):
        if not active[i] or math.isnan(normals[i, 2]):
            continue
        if math.acos(min(1.0, normals[i, 2])) > foothold_tilt:
            continue
        if abs(pos[i, 2] - ground) > height_threshold:
            continue
        if obstacle:
            # Horizontal distance from the footprint rectangle (zero inside it).
            dx = max(lo_x - pos[i, 0], pos[i, 0] - hi_x, 0.0)
            dy = max(lo_y - pos[i, 1], pos[i, 1] - hi_y, 0.0)
            if math.hypot(dx, dy) <= margin:
                continue
        foothold[i] = True


@numba.njit(cache=True)
def _cross(a, b, out):  # pragma: no cover - compiled
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)


@numba.njit(cache=True)
def node_normals(pos, age, active, normals):  # pragma: no cover - compiled
    """Write each node's unit normal (eq. 3, see the module doc) into ``normals``.

    Rows of free slots and of nodes without a normal are left as they are (NaN from
    :func:`normals_of`).
    """
    m = pos.shape[0]
    offsets = np.empty((m, 3))
    angle = np.empty(m)
    order = np.empty(m, dtype=np.int64)
    c = np.empty(3)
    p0 = np.empty(3)
    e1 = np.empty(3)
    e2 = np.empty(3)
    total = np.empty(3)
    for i in range(m):
        if not active[i]:
            continue
        n = 0
        for j in range(m):
            if age[i, j] >= 0:
                for k in range(3):
                    offsets[n, k] = pos[j, k] - pos[i, k]
                n += 1
        if n < 2:
            continue
        # Provisional normal: every pair's cross product, each turned to agree with the sum.
        p0[:] = 0.0
        for a in range(n):
            for b in range(a + 1, n):
                size = _cross(offsets[a], offsets[b], c)
                if size <= 1e-15:
                    continue
                sign = 1.0 if c[0] * p0[0] + c[1] * p0[1] + c[2] * p0[2] >= 0.0 else -1.0
                for k in range(3):
                    p0[k] += sign * c[k] / size
        size = math.sqrt(p0[0] ** 2 + p0[1] ** 2 + p0[2] ** 2)
        if size <= 1e-12:
            continue
        for k in range(3):
            p0[k] /= size
        # A basis of the plane across p0, from the longest projected edge.
        best = 0.0
        for a in range(n):
            along = offsets[a, 0] * p0[0] + offsets[a, 1] * p0[1] + offsets[a, 2] * p0[2]
            length = math.sqrt((offsets[a, 0] - along * p0[0]) ** 2
                               + (offsets[a, 1] - along * p0[1]) ** 2
                               + (offsets[a, 2] - along * p0[2]) ** 2)
            if length > best:
                best = length
                for k in range(3):
                    e1[k] = (offsets[a, k] - along * p0[k]) / length
        _cross(p0, e1, e2)
        # Neighbours by angle about p0 (insertion sort: a node has few edges).
        for a in range(n):
            angle[a] = math.atan2(offsets[a, 0] * e2[0] + offsets[a, 1] * e2[1]
                                  + offsets[a, 2] * e2[2],
                                  offsets[a, 0] * e1[0] + offsets[a, 1] * e1[1]
                                  + offsets[a, 2] * e1[2])
            order[a] = a
            b = a
            while b > 0 and angle[order[b - 1]] > angle[order[b]]:
                order[b - 1], order[b] = order[b], order[b - 1]
                b -= 1
        total[:] = 0.0
        for k in range(n):
            a = order[k]
            b = order[(k + 1) % n]
            gap = angle[b] - angle[a] + (2.0 * math.pi if k == n - 1 else 0.0)
            if gap >= math.pi:
                continue
            # (h - n_a) x (h - n_b) equals offset_a x offset_b.
            size = _cross(offsets[a], offsets[b], c)
            if size <= 1e-15:
                continue
            for d in range(3):
                total[d] += c[d] / size
        for d in range(3):
            total[d] /= n
        size = math.sqrt(total[0] ** 2 + total[1] ** 2 + total[2] ** 2)
        if size <= 1e-12:
            continue
        sign = 1.0 if total[2] >= 0.0 else -1.0
        for d in range(3):
            normals[i, d] = sign * total[d] / size
