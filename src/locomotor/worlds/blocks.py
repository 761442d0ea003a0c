"""Rough terrain for the hopper: a row of blocks of random heights and lengths, from a seed.

The track starts flat at the origin; from ``start`` on, it is a sequence of ``n_blocks``
blocks laid end to end across the path, each with a height drawn uniformly from
[``height_low``, ``height_high``] and a length from [``length_low``, ``length_high``]
(child 0 of ``numpy.random.SeedSequence(seed)``); after the last block the ground is flat
again at height 0. The hopper on its boom moves along x only, so the blocks need only be
wide enough for its foot.

The defaults (heights 0-14 cm, lengths 15-40 cm, 30 blocks from 0.8 m) are sized for
:func:`~locomotor.bodies.hopper.paper_hopper`, 31 cm tall, hopping 0.1-0.35 m per hop: no
single hip frequency of 2.5-3.25 Hz gets past the first block (at most 7 leg steps on
terrain seeds 0, 1 and 2), while a frequency chosen anew at each step can (docs/hopper.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.mjcf import SI, MjcfFragment, Units
from locomotor.parameters import check_fields, param
from locomotor.worlds.terrain import ground_plane, world_box


@dataclass(frozen=True)
class BlockTerrain:
    """Blocks of random height and length along the track (SI values).

    Attributes:
        seed: Terrain seed: the same seed gives the same blocks.
        n_blocks: Number of blocks.
        start: Where the first block begins, ahead of the start, m.
        height_low: Least block height, m.
        height_high: Greatest block height, m.
        length_low: Shortest block, m.
        length_high: Longest block, m.
        width: Width of the blocks across the path, m.
        size: Half-extent of the ground plane, m (the hopper travels far).
        friction: Sliding friction of ground and blocks.
    """

    seed: int = param(0, low=0, integer=True)
    n_blocks: int = param(30, low=1, integer=True)
    start: float = param(0.8, unit="m", low=0.0, low_open=True)
    height_low: float = param(0.0, unit="m", low=0.0)
    height_high: float = param(0.14, unit="m", low=0.0)
    length_low: float = param(0.15, unit="m", low=0.0, low_open=True)
    length_high: float = param(0.40, unit="m", low=0.0, low_open=True)
    width: float = param(0.4, unit="m", low=0.0, low_open=True)
    size: float = param(200.0, unit="m", low=0.0, low_open=True)
    friction: float = param(1.0, low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self, "BlockTerrain")
        if self.height_high < self.height_low:
            raise ValueError(f"BlockTerrain.height_high = {self.height_high!r}: expected >= "
                             f"height_low = {self.height_low!r}")
        if self.length_high < self.length_low:
            raise ValueError(f"BlockTerrain.length_high = {self.length_high!r}: expected >= "
                             f"length_low = {self.length_low!r}")
        if self.end > self.size:
            raise ValueError(f"BlockTerrain.size = {self.size!r}: expected at least the "
                             f"track's end, {self.end!r} m")

    def _draws(self) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(np.random.SeedSequence(self.seed).spawn(1)[0])
        heights = rng.uniform(self.height_low, self.height_high, self.n_blocks)
        lengths = rng.uniform(self.length_low, self.length_high, self.n_blocks)
        return heights, lengths

    @property
    def heights(self) -> np.ndarray:
        """Height of each block, m."""
        return self._draws()[0]

    @property
    def edges(self) -> np.ndarray:
        """Where each block begins, and (last) where the last one ends, m."""
        return self.start + np.concatenate([[0.0], np.cumsum(self._draws()[1])])

    @property
    def end(self) -> float:
        """Where the last block ends, m."""
        return float(self.edges[-1])

    def height_at(self, x: float | np.ndarray) -> np.ndarray:
        """The ground's height at track position(s) ``x``, m."""
        edges, heights = self.edges, self.heights
        block = np.searchsorted(edges, np.asarray(x, dtype=float), side="right") - 1
        inside = (block >= 0) & (block < len(heights))
        return np.where(inside, heights[np.clip(block, 0, len(heights) - 1)], 0.0)

    def build(self, units: Units = SI) -> MjcfFragment:
        """MJCF of the track, written in ``units``."""
        fragment = ground_plane(self.size, self.friction, units)
        edges, heights = self.edges, self.heights
        for index, height in enumerate(heights):
            if not height > 0 or not math.isfinite(height):
                continue  # a block of height 0 is the ground itself
            length = edges[index + 1] - edges[index]
            center = (edges[index] + 0.5 * length, 0.0, 0.5 * height)
            half = (0.5 * length, 0.5 * self.width, 0.5 * height)
            fragment.worldbody.append(world_box(f"block{index}", center, half, self.friction,
                                           units))
        return fragment
