"""Soft checks of a valid scenario: what ``scenario validate`` warns about without failing.

:func:`actor_overlaps` lists every (actor, step, cell) where an actor's footprint overlaps an
obstacle cell (a map cell of height > 0) with positive area: the actor then stands partly inside
the map box, and where the actor is as tall as the cell their top faces are coplanar (the renderer
resolves such depth ties by its stated rule, ``shaders/``). The footprint is the actor shape's
outline (box: ``width x length`` rectangle; cylinder: its polygon) rotated by the pose's theta
(counter-clockwise, as :func:`greedy_perspectives.geometry.actor_mesh` places it) and moved to
``(x, y)``; cell ``(i, j)`` is the square ``[i g, (i + 1) g) x [j g, (j + 1) g)``. Touching
edges do not count (overlap > 1e-9 m along every separating axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import actor_mesh
from .model import Scenario

__all__ = ["Overlap", "actor_overlaps"]

_TOL = 1e-9  # m


@dataclass(frozen=True)
class Overlap:
    """Actor ``actor`` (index, name) at step ``t`` overlaps obstacle cell ``cell`` of ``cell_height`` m."""

    actor: int
    name: str
    t: int
    cell: tuple[int, int]
    cell_height: float  # m
    actor_height: float  # m

    def message(self) -> str:
        """One warning line: the actor, the step and the cell (and whether the tops are coplanar)."""
        tops = ("coplanar tops" if abs(self.cell_height - self.actor_height) <= _TOL else
                f"actor {self.actor_height:g} m tall")
        return (f"actor {self.name!r} (#{self.actor}) at step {self.t} overlaps obstacle cell {self.cell} "
                f"(height {self.cell_height:g} m; {tops})")


def _outline(actor_index: int, sc: Scenario) -> np.ndarray:
    """``(n, 2)`` float64 footprint vertices of actor ``actor_index`` in its own frame."""
    mesh = actor_mesh(sc.actors[actor_index].shape)
    v = mesh.vertices.reshape(-1, 3)
    return np.unique(v[v[:, 2] == 0.0][:, :2], axis=0)


def _overlapping_cells(poly: np.ndarray, cells: np.ndarray, g: float) -> np.ndarray:
    """``(n,) bool``: which cells ``(n, 2)`` int overlap the convex polygon ``poly (m, 2)`` m (SAT)."""
    lo, hi = cells * g, (cells + 1) * g  # (n, 2) square corners
    ok = np.ones(len(cells), dtype=bool)
    for axis in range(2):  # the squares' axes
        ok &= (poly[:, axis].max() - lo[:, axis] > _TOL) & (hi[:, axis] - poly[:, axis].min() > _TOL)
    centre = poly.mean(axis=0)
    order = np.argsort(np.arctan2(poly[:, 1] - centre[1], poly[:, 0] - centre[0]))
    ring = poly[order]
    edges = np.roll(ring, -1, axis=0) - ring
    for ex, ey in edges:  # the polygon's edge normals
        n = np.array([-ey, ex])
        p = ring @ n
        sq = np.stack([lo @ n, np.column_stack([lo[:, 0], hi[:, 1]]) @ n,
                       np.column_stack([hi[:, 0], lo[:, 1]]) @ n, hi @ n], axis=1)  # (n, 4)
        scale = float(np.hypot(ex, ey))
        ok &= (p.max() - sq.min(axis=1) > _TOL * scale) & (sq.max(axis=1) - p.min() > _TOL * scale)
    return ok


def actor_overlaps(sc: Scenario) -> list[Overlap]:
    """Every overlap of an actor with an obstacle cell, by actor, then step, then cell (C order)."""
    hm = sc.world.height_map
    g = float(sc.world.grid_size)
    obstacles = np.argwhere(hm > 0)  # (n, 2) int, C order
    out: list[Overlap] = []
    if len(obstacles) == 0:
        return out
    for a, actor in enumerate(sc.actors):
        outline = _outline(a, sc)
        for t, (x, y, theta) in enumerate(actor.trajectory):
            c, s = np.cos(theta), np.sin(theta)
            poly = outline @ np.array([[c, s], [-s, c]]) + np.array([x, y])  # rotate ccw, then move
            hit = _overlapping_cells(poly, obstacles, g)
            for i, j in obstacles[hit]:
                out.append(Overlap(a, actor.name, t, (int(i), int(j)), float(hm[i, j]), float(actor.shape.height)))
    return out
