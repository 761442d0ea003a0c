"""Wall time of one attention update: a GNG frame, the normals and the affordance.

One update is what the cat's perception does per depth frame (20 per simulated second):
:func:`locomotor.perception.gng.update` with the sphere of the previous frame's
affordance, then :func:`locomotor.perception.affordance.detect`. Scenes, each at a depth
camera's 64 x 48 = 3072 points and at 32 x 24 = 768 (the points drawn without replacement,
seeded, from a denser synthetic cloud over 1.0 m x 0.8 m of ground ahead):

* ``obstacle``: a 0.3 x 0.2 x 0.04 m box on the ground (top and sides), the attention on
  it (the costlier case: eq. 2 rejects candidates and the map is denser on the box);
* ``flat``: the bare ground, no attention.

Each scene is warmed up for ``--warmup`` frames (the map grows to its node budget, the
attention settles), then ``--frames`` updates are timed one by one; the median, the 90th
percentile and the medians of the two stages are reported, with the nodes, the
non-homogeneous nodes and the box found in the last frame. ``compile_s`` is the first
call's time: numba compiling the kernels into an empty cache (``--warm-cache`` uses the
package's own cache instead: then it is the time to load them).

Usage: python benchmarks/attention.py [--frames 500] [--warmup 60] [--warm-cache]
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time

import numpy as np

BOX_CENTRE = (0.7, 0.0)
BOX_SIZE = (0.3, 0.2, 0.04)


def scene(n_points: int, box: bool, rng: np.random.Generator) -> np.ndarray:
    """``n_points`` points of the ground ahead, with the box on it when ``box``."""
    step = 0.01
    x, y = np.meshgrid(np.arange(0.2, 1.2 + step / 2, step), np.arange(-0.4, 0.4 + step / 2,
                                                                        step))
    points = np.column_stack((x.ravel(), y.ravel(), np.zeros(x.size)))
    if box:
        half = np.array(BOX_SIZE[:2]) / 2
        inside = np.all(np.abs(points[:, :2] - BOX_CENTRE) <= half, axis=1)
        points[inside, 2] = BOX_SIZE[2]
        sides = []
        for h in np.arange(step, BOX_SIZE[2], step):
            for axis in (0, 1):
                other = 1 - axis
                along = np.arange(BOX_CENTRE[other] - half[other],
                                  BOX_CENTRE[other] + half[other], step)
                for sign in (-1.0, 1.0):
                    side = np.empty((along.size, 3))
                    side[:, axis] = BOX_CENTRE[axis] + sign * half[axis]
                    side[:, other] = along
                    side[:, 2] = h
                    sides.append(side)
        points = np.vstack([points, *sides])
    return points[rng.choice(len(points), size=n_points, replace=False)]


def time_scene(points: np.ndarray, attend: bool, frames: int, warmup: int,
               seed: int) -> dict[str, object]:
    """Median and spread of the update's wall time on one scene."""
    from locomotor.perception.affordance import AffordanceParams, detect
    from locomotor.perception.gng import NO_ATTENTION, GngParams, GngState, update

    gng, affordance = GngParams(), AffordanceParams()
    state = GngState.empty(gng)
    rng = np.random.default_rng(seed)
    attention = NO_ATTENTION
    for _ in range(warmup):
        update(state, gng, points, rng, attention)
        found = detect(state, affordance)
        attention = found.attention if attend else NO_ATTENTION
    totals, maps, details = [], [], []
    for _ in range(frames):
        t0 = time.perf_counter()
        update(state, gng, points, rng, attention)
        t1 = time.perf_counter()
        found = detect(state, affordance)
        t2 = time.perf_counter()
        attention = found.attention if attend else NO_ATTENTION
        totals.append(t2 - t0)
        maps.append(t1 - t0)
        details.append(t2 - t1)
    totals.sort()
    return {
        "points": len(points),
        "update_ms": 1e3 * statistics.median(totals),
        "update_p90_ms": 1e3 * totals[int(0.9 * (len(totals) - 1))],
        "gng_ms": 1e3 * statistics.median(maps),
        "affordance_ms": 1e3 * statistics.median(details),
        "nodes": state.n_nodes,
        "non_homogeneous": found.count,
        "box_centre": None if found.box_centre is None else found.box_centre.round(4).tolist(),
        "box_size": None if found.box_size is None else found.box_size.round(4).tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--warmup", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--warm-cache", action="store_true",
                        help="load the kernels from the package's numba cache")
    args = parser.parse_args()
    if not args.warm_cache:
        # numba reads its cache folder when first imported: an empty one times compiling.
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="attention-bench-")
    t0 = time.perf_counter()
    from locomotor.perception.affordance import AffordanceParams, detect
    from locomotor.perception.gng import Attention, GngParams, GngState, update

    rng = np.random.default_rng(args.seed)
    state = GngState.empty(GngParams())
    cloud = scene(3072, True, rng)
    update(state, GngParams(), cloud, rng, Attention(0.2, (*BOX_CENTRE, 0.0)))
    detect(state, AffordanceParams())
    compile_s = time.perf_counter() - t0
    result: dict[str, object] = {
        "machine": platform.machine(), "python": platform.python_version(),
        "cpus": os.cpu_count(), "frames": args.frames, "warmup": args.warmup,
        "compile_s": compile_s, "cache": "package" if args.warm_cache else "empty",
        "goal_ms": 1.0,
    }
    for width, height in ((64, 48), (32, 24)):
        for name, box in (("obstacle", True), ("flat", False)):
            points = scene(width * height, box, np.random.default_rng(args.seed + 1))
            result[f"{name}_{width}x{height}"] = time_scene(points, box, args.frames,
                                                             args.warmup, args.seed)
    result["update_ms"] = result["obstacle_64x48"]["update_ms"]
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
