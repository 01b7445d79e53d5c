"""Procedural worlds: ``forest``, ``city``, ``corridor`` and ``open`` height maps from a seed.

Every maker takes ``(nx, ny)`` cells and a ``numpy.random.Generator`` and returns ``(nx, ny)
float64`` heights (m). Heights at or above 5 m (the paper's flight altitude) block the robots;
lower ones only occlude. Draws happen in a fixed order, so a seed gives the same map bit for bit.

- ``forest``: trees (single cells, 6-10 m) on about 7 % of the cells and bushes (1.5-3 m) on
  about 3 %, uniformly placed (after the paper's Forest);
- ``city``: blocks of 5-8 cells separated by 3-cell streets; each block split into two lots
  along its longer side, each a building of 3-15 m (so some can be flown over);
- ``corridor``: 7 m walls across the map every 8 cells along ``x``, each with one or two 3-cell
  doorways at random ``y`` (after the paper's Corridor);
- ``open``: flat ground with a few low boxes (1-3 m, 1-2 cells): occlusions, no collisions.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["KINDS", "make_heights"]


def _forest(nx: int, ny: int, rng: np.random.Generator) -> np.ndarray:
    h = np.zeros((nx, ny))
    u = rng.random((nx, ny))
    trees, bushes = u < 0.07, (u >= 0.07) & (u < 0.10)
    h[trees] = rng.uniform(6.0, 10.0, int(trees.sum()))
    h[bushes] = rng.uniform(1.5, 3.0, int(bushes.sum()))
    return h


def _spans(n: int, rng: np.random.Generator, street: int = 3) -> list[tuple[int, int]]:
    """Block extents ``[a, b)`` along one axis: streets of ``street`` cells, blocks of 5-8."""
    out, a = [], street
    while a + 5 <= n - street:
        b = min(a + int(rng.integers(5, 9)), n - street)
        out.append((a, b))
        a = b + street
    return out


def _city(nx: int, ny: int, rng: np.random.Generator) -> np.ndarray:
    h = np.zeros((nx, ny))
    for x0, x1 in _spans(nx, rng):
        for y0, y1 in _spans(ny, rng):
            if x1 - x0 >= y1 - y0:
                mid = (x0 + x1) // 2
                lots = [(x0, mid, y0, y1), (mid, x1, y0, y1)]
            else:
                mid = (y0 + y1) // 2
                lots = [(x0, x1, y0, mid), (x0, x1, mid, y1)]
            for a, b, c, d in lots:
                h[a:b, c:d] = rng.uniform(3.0, 15.0)
    return h


def _corridor(nx: int, ny: int, rng: np.random.Generator) -> np.ndarray:
    h = np.zeros((nx, ny))
    for x in range(8, nx - 2, 8):
        h[x, :] = 7.0
        for _ in range(int(rng.integers(1, 3))):
            y = int(rng.integers(0, max(1, ny - 3)))
            h[x, y:y + 3] = 0.0
    return h


def _open(nx: int, ny: int, rng: np.random.Generator) -> np.ndarray:
    h = np.zeros((nx, ny))
    for _ in range(max(1, nx * ny // 200)):
        x, y = int(rng.integers(0, nx - 1)), int(rng.integers(0, ny - 1))
        w, d = (int(v) for v in rng.integers(1, 3, 2))
        h[x:x + w, y:y + d] = rng.uniform(1.0, 3.0)
    return h


#: ``--kind`` -> maker.
KINDS: dict[str, Callable[[int, int, np.random.Generator], np.ndarray]] = {
    "forest": _forest, "city": _city, "corridor": _corridor, "open": _open,
}


def make_heights(kind: str, nx: int, ny: int, seed: int) -> np.ndarray:
    """``(nx, ny) float64`` heights (m) of a ``kind`` world from ``seed``."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if nx < 4 or ny < 4:
        raise ValueError(f"a world needs at least 4 x 4 cells, got {nx} x {ny}")
    return KINDS[kind](nx, ny, np.random.default_rng(seed))
