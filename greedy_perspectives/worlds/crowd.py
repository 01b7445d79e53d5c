"""A small social-force crowd: actors walking in groups between random waypoints of the free space.

Why not a library (evaluated with pip, 2026): ``pysocialforce`` 1.1.2 (last release 2020) pulls
numba, llvmlite and scipy (about 320 MB), JIT-compiles for about 30 s on first use, writes a
``file.log`` into the working directory and sets the root logger to DEBUG on import, and its
agents never move unless given a non-zero initial velocity (the desired speed is a multiple of
the initial one). ``jupedsim`` 1.4.2 works well (C++ core, shapely geometry) but requires PySide6
and VTK for its viewer (hundreds of MB) and pins ``numpy~=2.2``. Both would also need the grid
turned into polygons. So this module implements the model itself, in numpy, deterministic bit
for bit for a seed, with no dependency.

The model (after Helbing & Molnar, "Social force model for pedestrian dynamics", 1995; Moussaid
et al. 2010 for the group term), integrated with explicit Euler at ``dt`` (``time_step`` divided
into whole sub-steps), per actor ``i`` with position ``p``, velocity ``v``:

- driving: ``(speed e - v) / tau``, ``e`` the unit vector toward the centre of the neighbouring
  cell with the smallest walking distance to the group's waypoint (8-connected; diagonals only
  between two walkable side cells; ties: the first in the order of :data:`_NEIGHBOURS`); in the
  waypoint's own cell, toward the waypoint;
- other actors: ``A exp((2 r - d) / B)`` along ``p_i - p_j``;
- obstacles: ``A_w exp((r - d) / B_w)`` away from the nearest point of each non-walkable cell
  within 2 cells (map edges count as obstacles);
- group: ``k (c - p)`` toward the group's centroid ``c`` when farther than 1 m from it;
- speed capped at 1.3 ``speed``; a step that would enter a non-walkable cell or leave the map
  keeps only the axis that stays walkable (sliding along walls), else stands still: actors never
  enter obstacles.

A group picks its next waypoint when its members' mean walking distance to the current one is
below 1.5 cells. Groups (1..``max_group`` actors) start around a random walkable cell of the
largest walkable area, members in the nearest distinct cells; all random draws come from
``numpy.random.default_rng(seed)`` in a fixed order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .grid import walkable
from .tracks import theta_from_motion

__all__ = ["CrowdParams", "simulate_crowd", "scripted_walks", "distance_field", "largest_area", "CrowdError"]

_NEIGHBOURS = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)])
_WAYPOINTS = 12  # waypoints drawn per group, visited in order and then again from the first


class CrowdError(ValueError):
    """The crowd cannot be placed (the caller names the map file)."""


@dataclass(frozen=True)
class CrowdParams:
    """Model constants; units m, s. Values: Helbing & Molnar 1995 scaled to a 1 m grid."""

    speed: float = 1.3  # m/s desired walking speed (their mean 1.34 m/s)
    tau: float = 0.5  # s relaxation time
    radius: float = 0.3  # m body radius
    agent_strength: float = 2.0  # m/s^2 (A)
    agent_range: float = 0.3  # m (B)
    wall_strength: float = 5.0  # m/s^2 (A_w)
    wall_range: float = 0.2  # m (B_w)
    cohesion: float = 0.5  # 1/s^2 (k)
    dt: float = 0.1  # s, longest integration step
    max_group: int = 3


def distance_field(walk: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """``(nx, ny) float64`` walking distance in cells from every cell to ``goal`` (inf: unreachable)."""
    nx, ny = walk.shape
    d = np.full((nx + 2, ny + 2), np.inf)
    w = np.zeros((nx + 2, ny + 2), dtype=bool)
    w[1:-1, 1:-1] = walk
    d[goal[0] + 1, goal[1] + 1] = 0.0
    core = (slice(1, -1), slice(1, -1))
    while True:
        best = d[core].copy()
        for dx, dy in _NEIGHBOURS:
            src = d[1 + dx:nx + 1 + dx, 1 + dy:ny + 1 + dy]
            ok = w[1 + dx:nx + 1 + dx, 1 + dy:ny + 1 + dy]
            if dx and dy:  # no corner cutting
                ok = ok & w[1 + dx:nx + 1 + dx, 1:-1] & w[1:-1, 1 + dy:ny + 1 + dy]
            best = np.minimum(best, np.where(ok, src + math.hypot(dx, dy), np.inf))
        best[~walk] = np.inf
        if np.array_equal(best, d[core]):
            return best
        d[core] = best


def largest_area(walk: np.ndarray) -> np.ndarray:
    """``(n, 2) int64`` cells of the largest 8-connected walkable area (ties: the one holding the
    first walkable cell in row-major order)."""
    left = walk.copy()
    best = np.zeros((0, 2), dtype=np.int64)
    while left.any():
        seed = tuple(np.argwhere(left)[0])
        reach = np.isfinite(distance_field(walk, seed))
        cells = np.argwhere(reach)
        if len(cells) > len(best):
            best = cells
        left &= ~reach
    return best.astype(np.int64)


def _place(n: int, area: np.ndarray, walk: np.ndarray, rng: np.random.Generator, p: CrowdParams):
    """Group sizes, the cell of every actor, and the group of every actor."""
    if len(area) < n:
        raise CrowdError(f"a crowd of {n} cannot be placed: the largest walkable area has {len(area)} cells "
                         f"(one per actor needed; walkable: height <= 0.3 m)")
    sizes: list[int] = []
    while sum(sizes) < n:
        sizes.append(min(int(rng.integers(1, p.max_group + 1)), n - sum(sizes)))
    used = np.zeros(walk.shape, dtype=bool)
    cells, group = [], []
    for g, size in enumerate(sizes):
        centre = tuple(area[rng.integers(len(area))])
        d = distance_field(walk, centre)
        d[used] = np.inf
        order = np.argsort(d, axis=None, kind="stable")[:size]
        for flat in order:
            ij = np.unravel_index(flat, walk.shape)
            used[ij] = True
            cells.append(ij)
            group.append(g)
    return sizes, np.array(cells, dtype=np.int64), np.array(group, dtype=np.int64)


def _steer(fields: np.ndarray, walk: np.ndarray, pos: np.ndarray, goal: np.ndarray, grid: float) -> np.ndarray:
    """``(n, 2)`` unit directions: down the distance field ``fields (n, nx, ny)``, or to ``goal (n, 2)`` m."""
    nx, ny = walk.shape
    cell = np.clip(np.floor(pos / grid).astype(np.int64), 0, [nx - 1, ny - 1])
    nb = cell[:, None, :] + _NEIGHBOURS[None]  # (n, 8, 2)
    inside = (nb[..., 0] >= 0) & (nb[..., 0] < nx) & (nb[..., 1] >= 0) & (nb[..., 1] < ny)
    nbc = np.clip(nb, 0, [nx - 1, ny - 1])
    rows = np.arange(len(pos))[:, None]
    dist = np.where(inside, fields[rows, nbc[..., 0], nbc[..., 1]], np.inf)
    here = fields[np.arange(len(pos)), cell[:, 0], cell[:, 1]]
    k = np.argmin(dist, axis=1)
    target = (nbc[np.arange(len(pos)), k] + 0.5) * grid
    target = np.where((dist[np.arange(len(pos)), k] >= here)[:, None] | (here == 0)[:, None], goal, target)
    e = target - pos
    norm = np.hypot(e[:, 0], e[:, 1])[:, None]
    return np.where(norm > 1e-9, e / np.maximum(norm, 1e-9), 0.0)


_WALL_OFFSETS = np.array([(dx, dy) for dx in range(-2, 3) for dy in range(-2, 3)])


def _forces(pos, vel, e, group, walk, grid, p: CrowdParams) -> np.ndarray:
    """``(n, 2)`` m/s^2: the sum of the four terms of the module docstring."""
    f = (p.speed * e - vel) / p.tau
    diff = pos[:, None, :] - pos[None, :, :]  # (n, n, 2)
    d = np.hypot(diff[..., 0], diff[..., 1])
    np.fill_diagonal(d, np.inf)
    mag = p.agent_strength * np.exp((2 * p.radius - d) / p.agent_range)
    f += (mag[..., None] * diff / np.maximum(d, 1e-9)[..., None]).sum(axis=1)
    nx, ny = walk.shape
    cell = np.floor(pos / grid).astype(np.int64)
    nb = cell[:, None, :] + _WALL_OFFSETS[None]  # (n, 25, 2)
    inside = (nb[..., 0] >= 0) & (nb[..., 0] < nx) & (nb[..., 1] >= 0) & (nb[..., 1] < ny)
    nbc = np.clip(nb, 0, [nx - 1, ny - 1])
    wall = ~inside | ~walk[nbc[..., 0], nbc[..., 1]]
    near = np.clip(pos[:, None, :], nb * grid, (nb + 1) * grid)  # nearest point of each cell box
    away = pos[:, None, :] - near
    dw = np.hypot(away[..., 0], away[..., 1])
    mag = np.where(wall & (dw > 1e-9), p.wall_strength * np.exp((p.radius - dw) / p.wall_range), 0.0)
    f += (mag[..., None] * away / np.maximum(dw, 1e-9)[..., None]).sum(axis=1)
    n_groups = int(group.max()) + 1
    centroid = np.zeros((n_groups, 2))
    np.add.at(centroid, group, pos)
    centroid /= np.bincount(group, minlength=n_groups)[:, None]
    to_c = centroid[group] - pos
    far = np.hypot(to_c[:, 0], to_c[:, 1]) > 1.0
    f += np.where(far[:, None], p.cohesion * to_c, 0.0)
    return f


def _move(pos, vel, step, walk, grid):
    """Positions after ``step`` (n, 2) m and the velocities with blocked components zeroed."""
    nx, ny = walk.shape

    def ok(q):
        c = np.floor(q / grid).astype(np.int64)
        inside = (c[:, 0] >= 0) & (c[:, 0] < nx) & (c[:, 1] >= 0) & (c[:, 1] < ny)
        cc = np.clip(c, 0, [nx - 1, ny - 1])
        return inside & walk[cc[:, 0], cc[:, 1]]

    full, xonly, yonly = pos + step, pos + step * [1, 0], pos + step * [0, 1]
    a, bx, by = ok(full), ok(xonly), ok(yonly)
    new = np.where(a[:, None], full, np.where(bx[:, None], xonly, np.where(by[:, None], yonly, pos)))
    vel = vel * np.stack([a | bx, a | by], axis=1)
    return new, vel


def simulate_crowd(heights: np.ndarray, grid: float, n: int, seed: int, time_step: float, horizon: int,
                   params: CrowdParams = CrowdParams()) -> list[np.ndarray]:
    """``n`` trajectories ``(horizon, 3) float64`` (x, y m; theta rad) of the model above."""
    walk = walkable(heights)
    rng = np.random.default_rng(seed)
    area = largest_area(walk)
    sizes, cells, group = _place(n, area, walk, rng, params)
    pos = (cells + 0.5 + rng.uniform(-0.2, 0.2, cells.shape)) * grid
    vel = np.zeros_like(pos)
    wp_cells = area[rng.integers(len(area), size=(len(sizes), _WAYPOINTS))]
    fields: dict[tuple[int, int], np.ndarray] = {}

    def field(c) -> np.ndarray:
        key = (int(c[0]), int(c[1]))
        if key not in fields:
            fields[key] = distance_field(walk, key)
        return fields[key]

    current = np.zeros(len(sizes), dtype=np.int64)
    sub = max(1, math.ceil(time_step / params.dt - 1e-9))
    dt = time_step / sub
    out = [pos.copy()]
    for _ in range(horizon - 1):
        for _ in range(sub):
            goals = wp_cells[np.arange(len(sizes)), current % _WAYPOINTS]
            fld = np.stack([field(goals[g]) for g in group])
            c = np.clip(np.floor(pos / grid).astype(np.int64), 0, np.array(walk.shape) - 1)
            here = fld[np.arange(n), c[:, 0], c[:, 1]]
            mean = np.bincount(group, weights=np.where(np.isfinite(here), here, 0.0)) / np.bincount(group)
            current += mean < 1.5
            e = _steer(fld, walk, pos, (goals[group] + 0.5) * grid, grid)
            vel = vel + _forces(pos, vel, e, group, walk, grid, params) * dt
            speed = np.hypot(vel[:, 0], vel[:, 1])[:, None]
            vel = np.where(speed > 1.3 * params.speed, vel * (1.3 * params.speed / np.maximum(speed, 1e-12)), vel)
            pos, vel = _move(pos, vel, vel * dt, walk, grid)
        out.append(pos.copy())
    xy = np.stack(out, axis=1)  # (n, H, 2)
    return [np.concatenate([xy[i], theta_from_motion(xy[i])[:, None]], axis=1) for i in range(n)]


def scripted_walks(heights: np.ndarray, grid: float, n: int, seed: int, time_step: float, horizon: int,
                   speed: float = 1.3) -> list[np.ndarray]:
    """``n`` scripted trajectories ``(horizon, 3)``: each actor walks at ``speed`` along the shortest
    8-connected path from a random cell of the largest walkable area to a random cell at least half
    the area's greatest distance away, and stays there. Actors may meet (no forces)."""
    walk = walkable(heights)
    rng = np.random.default_rng(seed)
    area = largest_area(walk)
    if len(area) < n:
        raise CrowdError(f"{n} actors cannot be placed: the largest walkable area has {len(area)} cells")
    out = []
    for _ in range(n):
        start = tuple(area[rng.integers(len(area))])
        d0 = distance_field(walk, start)
        reach = d0[area[:, 0], area[:, 1]]
        far = area[reach >= reach.max() / 2]
        goal = tuple(far[rng.integers(len(far))])
        d = distance_field(walk, goal)
        path, c = [np.array(start)], np.array(start)
        while d[c[0], c[1]] > 0:
            nb = c + _NEIGHBOURS
            okc = (nb[:, 0] >= 0) & (nb[:, 0] < walk.shape[0]) & (nb[:, 1] >= 0) & (nb[:, 1] < walk.shape[1])
            ci, cj = np.clip(nb[:, 0], 0, walk.shape[0] - 1), np.clip(nb[:, 1], 0, walk.shape[1] - 1)
            vals = np.where(okc, d[ci, cj], np.inf)
            c = nb[int(np.argmin(vals))]
            path.append(c)
        pts = (np.array(path, dtype=np.float64) + 0.5) * grid
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        at = np.minimum(np.arange(horizon) * speed * time_step, s[-1])
        xy = np.stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])], axis=1)
        out.append(np.concatenate([xy, theta_from_motion(xy)[:, None]], axis=1))
    return out
