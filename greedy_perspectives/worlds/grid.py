"""The map every world source produces: a height grid with its cell size and where it came from.

A :class:`HeightGrid` is what ``scenario new`` writes as ``map.npy``: ``heights[i, j]`` (m) is the
solid box ``x in [i, i+1) g, y in [j, j+1) g`` of the scenario (docs/scenarios.md, "Cells").
``origin`` is the point of the source's own frame (the ROS map frame, the mesh's frame) that
becomes the scenario's ``(0, 0)``; tracks given in the source frame are shifted by it.

Resampling rule (:func:`resample_max`): a target cell takes the **maximum** height of every source
cell that overlaps it by a positive area, so an obstacle never vanishes or shrinks when the grid
gets coarser (a 5 cm post in a 1 m cell blocks the whole cell). A source cell that straddles two
target cells raises both. The target grid covers the source extent, rounded up to whole cells;
the part of the last row/column beyond the source is ground (height 0) unless a source cell
overlaps it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["HeightGrid", "resample_max", "walkable", "free_cells", "WALKABLE_HEIGHT"]

#: m: actors walk on cells no higher than this (kerbs and low clutter, not walls or boxes).
WALKABLE_HEIGHT = 0.3
#: relative tolerance so that 0.05 m pixels in a 1 m cell count exactly 20 of them (no sliver).
_EDGE_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class HeightGrid:
    """A height map on the scenario grid and the place it came from."""

    heights: np.ndarray  # (nx, ny) float64, m, >= 0
    grid_size: float  # m per cell
    origin: tuple[float, float] = (0.0, 0.0)  # m: the source-frame point at the scenario's (0, 0)
    source: str = ""  # the file it was made from, for messages and the YAML's comments

    @property
    def shape(self) -> tuple[int, int]:
        nx, ny = self.heights.shape
        return int(nx), int(ny)

    @property
    def extent(self) -> tuple[float, float]:
        """``(x, y)`` size of the map in m."""
        return (self.shape[0] * self.grid_size, self.shape[1] * self.grid_size)


def _overlaps(n_src: int, src_res: float, n_dst: int, dst_res: float) -> list[tuple[int, int]]:
    """For each target cell, the range ``[a, b)`` of source cells overlapping it by a positive length."""
    out = []
    for i in range(n_dst):
        lo, hi = i * dst_res / src_res, (i + 1) * dst_res / src_res
        a = int(math.floor(lo + _EDGE_TOL))
        b = int(math.ceil(hi - _EDGE_TOL))
        out.append((min(a, n_src), min(max(b, a + 1), n_src)))
    return out


def resample_max(src: np.ndarray, src_res: float, dst_res: float) -> np.ndarray:
    """Max-pool ``src`` ``(n, m) float64`` (m, cells of ``src_res`` m) onto cells of ``dst_res`` m.

    Returns ``(ceil(n src_res / dst_res), ceil(m src_res / dst_res)) float64``; equal
    resolutions return a copy. See the module docstring for the rule.
    """
    src = np.asarray(src, dtype=np.float64)
    if math.isclose(src_res, dst_res, rel_tol=1e-12):
        return src.copy()
    nx = max(1, math.ceil(src.shape[0] * src_res / dst_res - _EDGE_TOL))
    ny = max(1, math.ceil(src.shape[1] * src_res / dst_res - _EDGE_TOL))
    rows = np.zeros((nx, src.shape[1]))
    for i, (a, b) in enumerate(_overlaps(src.shape[0], src_res, nx, dst_res)):
        if b > a:
            rows[i] = src[a:b].max(axis=0)
    out = np.zeros((nx, ny))
    for j, (a, b) in enumerate(_overlaps(src.shape[1], src_res, ny, dst_res)):
        if b > a:
            out[:, j] = rows[:, a:b].max(axis=1)
    return out


def walkable(heights: np.ndarray) -> np.ndarray:
    """``(nx, ny) bool``: cells an actor may walk on (height <= :data:`WALKABLE_HEIGHT`)."""
    return np.asarray(heights) <= WALKABLE_HEIGHT


def free_cells(heights: np.ndarray, flight_altitude: float) -> np.ndarray:
    """``(n, 2) int64`` cells a robot may occupy (height < flight altitude), in row-major order."""
    return np.argwhere(np.asarray(heights) < flight_altitude).astype(np.int64)
