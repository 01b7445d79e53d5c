"""What each scissored pass of the planning path draws: its actors and its map cells.

The planning path (:mod:`.renderer`) draws a view's shown actors in scissored passes
(:func:`~.culling.scissor_units`). A pass need not draw everything the full frame holds: only
what can change a counted pixel inside its scissor. Both choices here are exact (the pass's
pixels are those of a draw of everything) and both are made on the CPU, in numpy, per batch:

- :func:`actor_ranges`: the run of actors, in mesh order, from the first to the last whose
  culling rectangle meets the scissor (one contiguous draw; an actor outside the run covers no
  pixel centre inside the scissor);
- :func:`pass_cells`: the map cells that may lie between the eye and an actor
  (:func:`~.culling.relevant_cells`) less those :func:`boxes_in_passes` rules out for the pass. A
  pass with none makes no map draw: on llvmpipe a geometry-shader draw costs tens of microseconds
  even when every box it is given is culled in the shader.

Shapes: ``u`` passes, ``n`` drawn views of the batch, ``A`` actors, ``C`` map cells, ``m``
(pass, cell) pairs. Scissors are ``x, y, width, height`` px and culling rectangles ``x0, y0,
x1, y1`` px (the last row and column excluded), origin bottom left.
"""

from __future__ import annotations

import numpy as np

from ..rowsets import row_sets
from .culling import relevant_cells

__all__ = ["unit_arrays", "rect_ndc", "actor_ranges", "pass_cells", "boxes_in_passes"]


def unit_arrays(units) -> tuple[np.ndarray, np.ndarray]:
    """``(ks (u,) int64, scissors (u, 4) int64)``: the views and scissors of passes ``units``
    (``(view, (x, y, width, height))``, :func:`~.culling.scissor_units`)."""
    ks = np.fromiter((k for k, _ in units), dtype=np.int64, count=len(units))
    return ks, np.array([rect for _, rect in units], dtype=np.int64).reshape(-1, 4)


def rect_ndc(rects: np.ndarray, size: tuple[int, int], grow: float = 0.0) -> np.ndarray:
    """``(n, 4) float64`` NDC bounds ``x0, y0, x1, y1`` of pixel rectangles ``rects (n, 4)``
    ``x, y, width, height`` in an image of ``size`` px, each side moved out by ``grow`` px."""
    w, h = size
    out = np.empty((len(rects), 4))
    out[:, 0] = 2.0 * (rects[:, 0] - grow) / w - 1.0
    out[:, 1] = 2.0 * (rects[:, 1] - grow) / h - 1.0
    out[:, 2] = 2.0 * (rects[:, 0] + rects[:, 2] + grow) / w - 1.0
    out[:, 3] = 2.0 * (rects[:, 1] + rects[:, 3] + grow) / h - 1.0
    return out


def actor_ranges(vertex_start: np.ndarray, ks: np.ndarray, scissors: np.ndarray, actor_visible: np.ndarray,
                 actor_rects: np.ndarray) -> np.ndarray:
    """``(u, 2) int64`` first vertex and vertex count (within a step) of the actors that the passes
    of views ``ks (u,)`` with ``scissors (u, 4)`` draw: the run of actors from the first to the last
    whose culling rectangle meets the scissor. An actor outside that run covers no pixel centre
    inside the scissor (its rectangle holds every pixel centre it covers; an actor outside the
    frustum covers none), so the pass's pixels are those of a draw of every actor.

    ``vertex_start (A + 1,)``: actor ``a``'s vertices are ``vertex_start[a] .. vertex_start[a + 1]``
    of a step; ``actor_visible (n, A) bool``, ``actor_rects (n, A, 4) int64`` x0, y0, x1, y1 px:
    :class:`~.culling.ViewCull`'s rows of the batch's drawn views. A pass whose scissor met no
    actor's rectangle would draw every actor; there is none, as each pass covers a shown actor."""
    a, r = actor_rects[ks], scissors  # (u, A, 4), (u, 4)
    meets = (actor_visible[ks] & (a[..., 0] < (r[:, 0] + r[:, 2])[:, None]) & (a[..., 2] > r[:, 0:1])
             & (a[..., 1] < (r[:, 1] + r[:, 3])[:, None]) & (a[..., 3] > r[:, 1:2]))
    n, some = meets.shape[1], meets.any(axis=1)
    lo = np.where(some, meets.argmax(axis=1), 0)
    hi = np.where(some, n - 1 - meets[:, ::-1].argmax(axis=1), n - 1)
    return np.stack([vertex_start[lo], vertex_start[hi + 1] - vertex_start[lo]], axis=1)


def pass_cells(ks: np.ndarray, scissors: np.ndarray, mvp: np.ndarray, max_w: np.ndarray, eyes: np.ndarray,
               centres: np.ndarray, radii: np.ndarray, cells: np.ndarray, grid_size: float,
               size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The map cells each pass draws: ``(ranges (u, 2) int64, cell (m,) int64)``, pass ``i``'s
    cells being ``cell[ranges[i, 0] : ranges[i, 0] + ranges[i, 1]]``, in cell order.

    Passes as :func:`actor_ranges`; ``mvp (n, 4, 4)``, ``max_w (n,)`` (:class:`~.culling.ViewCull`)
    and ``eyes (n, 3)`` m of the batch's drawn views; ``centres (A, 2)``, ``radii (A,)`` m: the
    actors' footprints at the step; ``cells (C, 3)`` ``i, j, height`` of the map, ``grid_size`` m.
    :func:`~.culling.relevant_cells` runs once per distinct eye position (shared by its headings;
    :func:`~greedy_perspectives.rowsets.row_sets` groups them).
    """
    uniq, inv = row_sets(eyes)
    rel = relevant_cells(uniq, centres, radii, cells, grid_size)  # (P, C)
    pass_of, cell = np.nonzero(rel[inv[ks]])
    c = cells[cell].astype(np.float64)
    lo = np.zeros((len(cell), 3))
    lo[:, :2] = c[:, :2] * grid_size
    hi = np.concatenate([lo[:, :2] + grid_size, c[:, 2:3]], axis=1)
    keep = boxes_in_passes(mvp[ks], scissors, max_w[ks], size, pass_of, lo, hi)
    pass_of, cell = pass_of[keep], cell[keep]
    ranges = np.zeros((len(ks), 2), dtype=np.int64)
    ranges[:, 1] = np.bincount(pass_of, minlength=len(ks))
    ranges[1:, 0] = np.cumsum(ranges[:-1, 1])
    return ranges, cell


def boxes_in_passes(mvp: np.ndarray, rects: np.ndarray, max_w: np.ndarray, size: tuple[int, int],
                    pass_of: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``(m,) bool``: box ``m`` (corners ``lo``, ``hi`` ``(m, 3)`` float64 m) may change a counted
    pixel of scissored pass ``pass_of[m]``, whose view is ``mvp (u, 4, 4)``, scissor ``rects (u, 4)``
    px ``x, y, width, height`` and farthest actor depth ``max_w (u,)`` (clip w, with its margin).

    False only when the whole box lies outside one side of the scissor grown by a quarter pixel,
    or farther than ``max_w``: ``shaders/map.geom``'s tests, against the pass's own scissor
    instead of the view's union rectangle. Both are half-space tests in homogeneous clip
    coordinates (the largest value of a linear function over the box, at its corners), so they
    hold across w = 0 too. A box outside the grown scissor covers no pixel centre inside it (the
    centres lie half a pixel inside its edges, far more than any rounding), and a box beyond
    every actor corner loses every depth test against an actor fragment: leaving the box out
    changes no count.
    """
    x0, y0, x1, y1 = rect_ndc(rects, size, grow=0.25).T
    cx, cy, cw = mvp[:, 0], mvp[:, 1], mvp[:, 3]  # (u, 4) rows of clip x, y, w
    # plane . (p, 1) < 0 at every corner: left of x0, right of x1, below y0, above y1, beyond max_w
    planes = np.stack([cx - x0[:, None] * cw, x1[:, None] * cw - cx, cy - y0[:, None] * cw,
                       y1[:, None] * cw - cy, -cw], axis=1)  # (u, 5, 4)
    planes[:, 4, 3] += max_w
    p = planes[pass_of]  # (m, 5, 4)
    top = p[..., 3].copy()
    for i in range(3):
        top += np.maximum(p[..., i] * lo[:, None, i], p[..., i] * hi[:, None, i])
    return ~(top < 0.0).any(axis=1)
