"""Height maps from a mesh (OBJ, STL, PLY, GLB, ... read with trimesh).

Rule: the map covers the mesh's bounding box in ``x, y`` (rounded up to whole cells); the
scenario's ``(0, 0)`` is the mesh's ``(min x, min y)`` and the ground is its lowest point. Each
cell is ``samples x samples`` vertical rays cast down at the centres of equal sub-cells
(``samples = 1``: the cell centre). A cell's height is the highest surface any of its rays hits,
above the ground; and every vertex of an upright triangle (one with no area seen from above, which
no ray can hit) raises the cell it lies in, so a thin wall modelled without a top face still
leaves its ends. Such a vertex on a cell edge counts for the cell on its solid's side: it is
moved by 1e-6 cells toward its triangle's centre and against the triangle's outward normal
(winding order) before its cell is taken, so a grid-aligned box raises exactly its own cells.
Cells no ray hits are ground (0 m). Ties are not an issue: the maximum is unique.

``up = "y"`` reads Y-up meshes (glTF/GLB files are Y-up by their specification): ``(x, y, z)``
becomes ``(x, -z, y)``, a right-handed Z-up frame.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .grid import HeightGrid

__all__ = ["load_mesh", "rasterise"]

#: (triangle, ray) pairs tested at once: bounds the memory of one chunk (about 100 MB).
_PAIRS_PER_CHUNK = 2_000_000


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        import trimesh
    except ImportError:  # pragma: no cover - depends on the installation
        raise ScenarioError(str(path), "", "reading meshes needs trimesh: "
                                           "pip install 'greedy-perspectives[worlds]'") from None
    if not path.is_file():
        raise ScenarioError(str(path), "", "file not found")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for bad files
        raise ScenarioError(str(path), "", f"cannot read the mesh ({type(exc).__name__}: {exc})") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    if len(faces) == 0:
        raise ScenarioError(str(path), "", "the mesh has no faces")
    return vertices, faces


def rasterise(tri: np.ndarray, origin: tuple[float, float], shape: tuple[int, int], grid: float,
              samples: int) -> np.ndarray:
    """Highest hit ``z`` per sample ray: ``tri (n, 3, 3) float64`` (m) -> ``(nx s, ny s) float64``
    (``-inf`` where no ray hits). Rays at ``origin + (u + 0.5) grid / samples``."""
    step = grid / samples
    nu, nv = shape[0] * samples, shape[1] * samples
    out = np.full((nu, nv), -np.inf)
    rel = tri[:, :, :2] - np.asarray(origin)
    lo = np.clip(np.ceil(rel.min(axis=1) / step - 0.5), 0, [nu - 1, nv - 1]).astype(np.int64)
    hi = np.clip(np.floor(rel.max(axis=1) / step - 0.5), -1, [nu - 1, nv - 1]).astype(np.int64)
    counts = np.maximum(hi - lo + 1, 0)
    per_tri = counts[:, 0] * counts[:, 1]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    d = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    keep = np.flatnonzero((per_tri > 0) & (np.abs(d) > 1e-15))  # vertical triangles: no area seen from above
    cum = np.cumsum(per_tri[keep])
    starts = np.searchsorted(cum, np.arange(0, cum[-1] if len(cum) else 0, _PAIRS_PER_CHUNK), side="right")
    bounds = list(starts) + [len(keep)]
    for s0, s1 in zip(bounds[:-1], bounds[1:]):
        ids = keep[s0:s1]
        if not len(ids):
            continue
        n = per_tri[ids]
        t = np.repeat(ids, n)
        k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        u = lo[t, 0] + k // counts[t, 1]
        v = lo[t, 1] + k % counts[t, 1]
        px = origin[0] + (u + 0.5) * step
        py = origin[1] + (v + 0.5) * step
        at, bt, ct, dt = a[t], b[t], c[t], d[t]
        l1 = ((bt[:, 1] - ct[:, 1]) * (px - ct[:, 0]) + (ct[:, 0] - bt[:, 0]) * (py - ct[:, 1])) / dt
        l2 = ((ct[:, 1] - at[:, 1]) * (px - ct[:, 0]) + (at[:, 0] - ct[:, 0]) * (py - ct[:, 1])) / dt
        l3 = 1.0 - l1 - l2
        inside = (l1 >= -1e-12) & (l2 >= -1e-12) & (l3 >= -1e-12)
        z = l1 * at[:, 2] + l2 * bt[:, 2] + l3 * ct[:, 2]
        np.maximum.at(out, (u[inside], v[inside]), z[inside])
    return out


def load_mesh(path: str | Path, grid: float, *, samples: int = 3, up: str = "z") -> HeightGrid:
    """The :class:`HeightGrid` of the mesh at ``path`` (see the module docstring)."""
    path = Path(path)
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    vertices, faces = _read(path)
    if up == "y":
        vertices = np.stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]], axis=1)
    elif up != "z":
        raise ValueError(f"up must be 'z' or 'y', got {up!r}")
    if not np.isfinite(vertices).all():
        raise ScenarioError(str(path), "", "the mesh has non-finite vertices")
    used = vertices[np.unique(faces)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    size = hi - lo
    if not (size[0] > 0 and size[1] > 0):
        raise ScenarioError(str(path), "", f"the mesh has no extent in x and y (size {size[0]:g} x {size[1]:g} m "
                                           f"{'with --up ' + up})")
    shape = (max(1, math.ceil(size[0] / grid - 1e-9)), max(1, math.ceil(size[1] / grid - 1e-9)))
    hits = rasterise(vertices[faces], (float(lo[0]), float(lo[1])), shape, grid, samples)
    heights = hits.reshape(shape[0], samples, shape[1], samples).max(axis=(1, 3))
    tri = vertices[faces]
    e1, e2 = tri[:, 1, :2] - tri[:, 0, :2], tri[:, 2, :2] - tri[:, 0, :2]
    upright = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) <= 1e-15  # no area seen from above
    up_tri = tri[upright]  # (m, 3, 3)
    normal = np.cross(up_tri[:, 1] - up_tri[:, 0], up_tri[:, 2] - up_tri[:, 0])[:, :2]
    normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), 1e-300)[:, None]
    inward = up_tri[:, :, :2].mean(axis=1, keepdims=True) - up_tri[:, :, :2]
    nudge = 1e-6 * grid * (np.sign(inward) - normal[:, None, :])  # off cell edges: into the solid
    pts = np.concatenate([up_tri[:, :, :2] + nudge, up_tri[:, :, 2:]], axis=2).reshape(-1, 3)
    ij = np.clip(np.floor((pts[:, :2] - lo[:2]) / grid).astype(np.int64), 0, np.array(shape) - 1)
    np.maximum.at(heights, (ij[:, 0], ij[:, 1]), pts[:, 2])
    heights = np.maximum(heights - lo[2], 0.0)
    return HeightGrid(heights, grid, (float(lo[0]), float(lo[1])), str(path))
