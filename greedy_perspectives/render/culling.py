"""CPU view culling: which views can see an actor at all, and the pixel rectangle they must render.

For every view and actor the 8 corners of the actor's bounding box go to clip space. Corners in
front of the near plane are projected; box edges that cross the near plane contribute their
crossing point (a box can cross the image with every corner outside it, or behind the camera, so
"some corner projects inside" is not a safe test). The union of those points' image bounds,
grown by one pixel and clipped to the image, contains every pixel centre an actor can cover.
Views whose rectangle is empty are answered with zeros without rasterising
(``../shared/RENDERING-SPEED.md``: only about a quarter of a time step's states pass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..rowsets import row_sets

__all__ = ["ViewCull", "cull_views", "sphere_outside", "disjoint_cover", "scissor_units", "occluder_boxes",
           "hidden_actors", "shown_actors", "relevant_cells", "near_reach"]

# The 12 edges of a box whose corner k has bit 0 = x, bit 1 = y, bit 2 = z.
_EDGES = np.array([(a, a | bit) for bit in (1, 2, 4) for a in range(8) if not a & bit], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class ViewCull:
    """What the culling decided for a batch of views."""

    visible: np.ndarray  # (n,) bool: some actor may cover a pixel
    actor_visible: np.ndarray  # (n, n_actors) bool: that actor may cover a pixel
    actor_rects: np.ndarray  # (n, n_actors, 4) int64 pixel bounds x0, y0, x1, y1 of each visible actor
    rects: np.ndarray  # (n, 4) int64 pixel rectangles x, y, width, height of their union (0 if not visible)
    max_w: np.ndarray  # (n,) float64 clip w of the farthest visible actor corner, plus a margin


def near_reach(camera) -> float:
    """Distance from the eye to the corners of the near-plane rectangle of ``camera`` (a
    :class:`~greedy_perspectives.scenario.Camera`), with a small margin: a point of the view
    frustum closer than this to the eye may be clipped by the near plane."""
    tx, ty = camera.width / (2.0 * camera.focal), camera.height / (2.0 * camera.focal)
    return camera.near * math.sqrt(1.0 + tx * tx + ty * ty) * 1.01 + 1e-4


def _near_eps(near: float) -> float:
    """The near plane the culling tests against (m): a hair inside the camera's, so a corner on it counts."""
    return near * (1.0 - 1e-6)


def cull_views(mvp: np.ndarray, corners: np.ndarray, size: tuple[int, int], near: float) -> ViewCull:
    """Cull views ``mvp (n, 4, 4)`` against actor boxes ``corners (n_actors, 8, 3)`` for an image ``size``.

    Views that :func:`sphere_outside` rules out for every actor skip the corner test (most views
    of a sweep: it costs a few plane tests per view instead of 8 corners per actor); the rest get
    the full test, row by row the same arithmetic, so the result is the same either way."""
    n = len(mvp)
    maybe = ~sphere_outside(mvp, corners, near).all(axis=1)  # (n,)
    if maybe.all():
        return _cull_corners(mvp, corners, size, near)
    n_actors = len(corners)
    out = ViewCull(visible=np.zeros(n, dtype=bool), actor_visible=np.zeros((n, n_actors), dtype=bool),
                   actor_rects=np.zeros((n, n_actors, 4), dtype=np.int64), rects=np.zeros((n, 4), dtype=np.int64),
                   max_w=np.zeros(n))
    if maybe.any():
        part = _cull_corners(np.ascontiguousarray(mvp[maybe]), corners, size, near)
        for name in ("visible", "actor_visible", "actor_rects", "rects", "max_w"):
            getattr(out, name)[maybe] = getattr(part, name)
    return out


def sphere_outside(mvp: np.ndarray, corners: np.ndarray, near: float) -> np.ndarray:
    """``(n, n_actors) bool``: the ball around actor box ``corners (n_actors, 8, 3)`` (centre: the
    corners' mean; radius: the farthest corner, grown by 1e-6 relative and 1e-9 m) lies wholly
    outside one of view ``mvp (n, 4, 4)``'s planes ``x <= w``, ``-w <= x``, ``y <= w``, ``-w <= y``
    or ``w >= near``. Then so does the box and every point the corner test uses (corners and
    near-plane crossings on its edges: all inside the ball, a half-space is convex), so the corner
    test would find the actor invisible: a conservative shortcut, never a different answer."""
    centre = corners.mean(axis=1)  # (A, 3)
    radius = np.sqrt(((corners - centre[:, None]) ** 2).sum(axis=-1)).max(axis=1) * (1.0 + 1e-6) + 1e-9  # (A,)
    r0, r1, r3 = mvp[:, 0], mvp[:, 1], mvp[:, 3]  # (n, 4) rows of clip x, y, w
    planes = np.stack([r3 - r0, r3 + r0, r3 - r1, r3 + r1, r3], axis=1)  # (n, 5, 4): plane . (p, 1) >= 0 inside
    planes[:, 4, 3] -= _near_eps(near)
    px, py, pz = planes[..., 0], planes[..., 1], planes[..., 2]
    norm = np.sqrt(px * px + py * py + pz * pz)  # (n, 5): the sum a last axis of 3 gives, faster
    # (n, 5, A) as one matrix product (a batched product of (5, 3) matrices is far slower)
    dist = (planes[..., :3].reshape(-1, 3) @ centre.T).reshape(len(mvp), 5, len(centre)) + planes[..., 3:4]
    return (dist < -radius[None, None, :] * norm[..., None]).any(axis=1)


def _cull_corners(mvp: np.ndarray, corners: np.ndarray, size: tuple[int, int], near: float) -> ViewCull:
    """The corner test of :func:`cull_views` (module doc) on every view."""
    n = len(mvp)
    width, height = size
    n_actors = len(corners)
    hom = np.concatenate([corners, np.ones(corners.shape[:-1] + (1,))], axis=-1)  # (A, 8, 4)
    # one matrix product for all views (a batched product of 4 x 4 matrices is ten times
    # slower), laid out (n, clip x y z w, A, 8) so each component is a contiguous (n, A, 8) array
    clip = (mvp.reshape(n * 4, 4) @ hom.reshape(-1, 4).T).reshape(n, 4, n_actors, 8)
    cx, cy, w = clip[:, 0], clip[:, 1], clip[:, 3]
    near_eps = _near_eps(near)
    d = w - near_eps
    front = d > 0  # (n, A, 8)

    big = np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        nx, ny = np.where(front, cx / w, np.nan), np.where(front, cy / w, np.nan)  # (n, A, 8)
    # (n, A, 2): nan only where no corner is in front
    lo = np.stack([np.fmin.reduce(nx, axis=2), np.fmin.reduce(ny, axis=2)], axis=-1)
    hi = np.stack([np.fmax.reduce(nx, axis=2), np.fmax.reduce(ny, axis=2)], axis=-1)
    # Boxes crossing the near plane: their edges' crossing points bound the visible part too.
    # Few views have one, so the 12 edges are computed for those (view, actor) pairs only.
    mixed = front.any(axis=2) & ~front.all(axis=2)  # (n, A)
    if mixed.any():
        c, dd = np.stack([cx[mixed], cy[mixed], w[mixed]], axis=-1), d[mixed]  # (m, 8, 3): x, y, w; (m, 8)
        p, q = c[:, _EDGES[:, 0]], c[:, _EDGES[:, 1]]  # (m, 12, 3)
        dp, dq = dd[:, _EDGES[:, 0]], dd[:, _EDGES[:, 1]]
        crossing = (dp > 0) != (dq > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = p + (dp / (dp - dq))[..., None] * (q - p)
            e = np.where(crossing[..., None], x[..., :2] / x[..., 2:3], np.nan)  # (m, 12, 2)
        lo[mixed] = np.fmin(lo[mixed], np.fmin.reduce(e, axis=1))
        hi[mixed] = np.fmax(hi[mixed], np.fmax.reduce(e, axis=1))
    lo = np.where(np.isnan(lo), big, lo)
    hi = np.where(np.isnan(hi), -big, hi)
    actor_vis = front.any(axis=2) & (hi[..., 0] >= -1) & (lo[..., 0] <= 1) & (hi[..., 1] >= -1) & (lo[..., 1] <= 1)

    sz = np.array([width, height], dtype=np.float64)
    px_lo = np.clip(np.floor((np.clip(lo, -1.0, 1.0) + 1.0) * 0.5 * sz) - 1, 0, sz)  # (n, A, 2)
    px_hi = np.clip(np.ceil((np.clip(hi, -1.0, 1.0) + 1.0) * 0.5 * sz) + 1, 0, sz)
    actor_vis &= (px_hi > px_lo).all(axis=-1)
    visible = actor_vis.any(axis=1)
    actor_rects = np.where(actor_vis[..., None], np.concatenate([px_lo, px_hi], axis=-1), 0).astype(np.int64)
    u_lo = np.where(actor_vis[..., None], px_lo, big).min(axis=1)  # (n, 2): union over visible actors
    u_hi = np.where(actor_vis[..., None], px_hi, -big).max(axis=1)
    rects = np.zeros((n, 4), dtype=np.int64)
    rects[visible, :2] = u_lo[visible]
    rects[visible, 2:] = (u_hi - u_lo)[visible]

    wmax = np.where(actor_vis[..., None], w, -big).max(axis=(1, 2))
    max_w = np.where(visible, wmax * (1.0 + 1e-4) + 1e-3, 0.0)
    return ViewCull(visible=visible, actor_visible=actor_vis, actor_rects=actor_rects, rects=rects, max_w=max_w)


def disjoint_cover(rects: np.ndarray, slack: int = 2048) -> list[tuple[int, int, int, int]]:
    """Disjoint rectangles ``(x, y, width, height)`` covering ``rects`` ``(m, 4)`` = x0, y0, x1, y1.

    Overlapping rectangles are replaced by their bounding box until none overlap; two rectangles
    are also merged when their bounding box adds at most ``slack`` pixels (one more scissored
    pass costs about as much as that many pixels). Deterministic: the input order decides ties
    (the first pair ``i < j`` in order that merges is merged into ``i``, then the search starts
    again).
    """
    boxes = [tuple(r) for r in np.asarray(rects, dtype=np.int64).tolist()]
    merged = True
    while merged and len(boxes) > 1:
        merged = False
        for i in range(len(boxes)):
            a0, a1, a2, a3 = boxes[i]
            a_area = (a2 - a0) * (a3 - a1)
            for j in range(i + 1, len(boxes)):
                b0, b1, b2, b3 = boxes[j]
                x0, y0, x1, y1 = min(a0, b0), min(a1, b1), max(a2, b2), max(a3, b3)
                overlap = a0 < b2 and b0 < a2 and a1 < b3 and b1 < a3
                if overlap or (x1 - x0) * (y1 - y0) <= a_area + (b2 - b0) * (b3 - b1) + slack:
                    boxes[i] = (x0, y0, x1, y1)
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return [(x0, y0, x1 - x0, y1 - y0) for x0, y0, x1, y1 in boxes]


def scissor_units(actor_rects: np.ndarray, shown: np.ndarray) -> list[tuple[int, tuple[int, int, int, int]]]:
    """The scissored passes ``(view, (x, y, width, height))`` of views with pixel bounds
    ``actor_rects (m, A, 4)`` int64 x0, y0, x1, y1 per actor and ``shown (m, A)`` bool, in view
    order: :func:`disjoint_cover` of each view's shown actors. Views showing one actor (their
    rectangle) and two actors (:func:`_pair_covers`) are taken in one numpy pass each."""
    n_shown = shown.sum(axis=1)
    one = actor_rects[np.arange(len(shown)), shown.argmax(axis=1)]  # (m, 4): the first shown actor's
    one[:, 2:] -= one[:, :2]
    singles = [tuple(r) for r in one.tolist()]
    pairs = _pair_covers(actor_rects, shown, n_shown == 2)
    return [(k, rect) for k in range(len(shown))
            for rect in ([singles[k]] if n_shown[k] == 1 else pairs[k] if n_shown[k] == 2
                         else disjoint_cover(actor_rects[k][shown[k]]))]


def _pair_covers(actor_rects: np.ndarray, shown: np.ndarray, two: np.ndarray,
                 slack: int = 2048) -> dict[int, list[tuple[int, int, int, int]]]:
    """:func:`disjoint_cover` of the views ``two (m,) bool`` that show exactly two actors, for all
    of them in one numpy pass: their bounding box where the rectangles overlap or the box adds at
    most ``slack`` pixels, else both rectangles, first shown actor first."""
    rows = np.flatnonzero(two)
    if not len(rows):
        return {}
    order = np.argsort(~shown[rows], axis=1, kind="stable")[:, :2]  # the two shown actors, in actor order
    a = actor_rects[rows[:, None], order]  # (p, 2, 4) x0, y0, x1, y1
    p, q = a[:, 0], a[:, 1]
    lo, hi = np.minimum(p[:, :2], q[:, :2]), np.maximum(p[:, 2:], q[:, 2:])
    overlap = (p[:, 0] < q[:, 2]) & (q[:, 0] < p[:, 2]) & (p[:, 1] < q[:, 3]) & (q[:, 1] < p[:, 3])
    area_p, area_q = (p[:, 2:] - p[:, :2]).prod(axis=1), (q[:, 2:] - q[:, :2]).prod(axis=1)
    merge = overlap | ((hi - lo).prod(axis=1) <= area_p + area_q + slack)
    box = np.concatenate([lo, hi - lo], axis=1).tolist()
    xywh = np.concatenate([a[..., :2], a[..., 2:] - a[..., :2]], axis=2).tolist()  # (p, 2, 4)
    return {int(k): [tuple(box[i])] if merge[i] else [tuple(xywh[i][0]), tuple(xywh[i][1])]
            for i, k in enumerate(rows.tolist())}


def occluder_boxes(height_map: np.ndarray, grid_size: float, max_levels: int = 8) -> np.ndarray:
    """``(n, 2, 3) float64`` boxes (lo, hi corners) that lie inside the height map's solid.

    For a few height levels L (the distinct heights, or ``max_levels`` quantiles of them) the cells
    with height >= L are covered greedily by rectangles (grown along y, then along x, overlaps
    allowed); each becomes the box ``[x0, x1] x [y0, y1] x [0, L]``, which is solid map. Boxes
    inside another box are dropped. Big boxes let one box hide a whole actor in :func:`hidden_actors`.
    """
    levels = np.unique(height_map[height_map > 0])
    if len(levels) > max_levels:
        levels = np.unique(np.quantile(levels, np.linspace(0.0, 1.0, max_levels), method="lower"))
    nx, ny = height_map.shape
    boxes = []
    for level in levels:
        mask = height_map >= level
        covered = np.zeros_like(mask)
        for i, j in zip(*np.nonzero(mask)):
            if covered[i, j]:
                continue
            j1 = j
            while j1 + 1 < ny and mask[i, j1 + 1]:
                j1 += 1
            i1 = i
            while i1 + 1 < nx and mask[i1 + 1, j:j1 + 1].all():
                i1 += 1
            covered[i:i1 + 1, j:j1 + 1] = True
            boxes.append((i, j, 0.0, i1 + 1, j1 + 1, float(level)))
    if not boxes:
        return np.zeros((0, 2, 3))
    b = np.array(boxes, dtype=np.float64)  # (n, 6): lo x, y, z, hi x, y, z in cells / metres
    inside = np.all((b[None, :, :3] <= b[:, None, :3]) & (b[None, :, 3:] >= b[:, None, 3:]), axis=2)  # [i, j]: i in j
    np.fill_diagonal(inside, False)
    same = inside & inside.T  # identical boxes: keep the first
    dominated = (inside & ~same).any(axis=1) | np.triu(same).any(axis=0)
    b = b[~dominated]
    b[:, [0, 1, 3, 4]] *= grid_size
    return b.reshape(-1, 2, 3)


#: Slack (m) of :func:`hidden_actors`' pre-filter: far above the rounding of the slab test, far
#: below the 0.01 m the boxes are shrunk by, so the filter drops only (eye, actor, box) triples
#: that the exact test rejects too.
_SPAN_SLACK = 1e-6


def hidden_actors(eyes: np.ndarray, corners: np.ndarray, boxes: np.ndarray, margin: float = 0.01,
                  min_distance: float = 0.0, chunk: int = 256) -> np.ndarray:
    """``(n_eyes, n_actors) bool``: the actor is hidden from the eye by one solid box.

    ``eyes (n, 3)`` and ``corners (n_actors, 8, 3)`` float64 m; ``boxes (B, 2, 3)`` float64 m,
    lo and hi corners (:func:`occluder_boxes`). True when the segment from the eye to every corner
    of the actor's bounding box passes through one box shrunk by ``margin``. The set of points
    whose segment to the eye meets a convex box is convex, so the whole actor is then behind that
    box: no pixel of it can be seen, with a margin far above depth-buffer and sub-pixel
    precision. Boxes closer to the eye than ``min_distance`` (the near plane's reach, which could
    clip their faces) are not used. Conservative: False proves nothing.

    Only (eye, actor, box) triples where, on every axis, the box meets the span from the eye to
    the actor's corners, and the segment to the centre of the corners meets the box (both within
    :data:`_SPAN_SLACK`: necessary, as a segment that meets a box meets it on every axis, and the
    segment to any point between the corners passes through a box that all eight pass through)
    get the eight-corner slab test, element for element the arithmetic of testing them all.
    """
    n, a = len(eyes), corners.shape[0]
    out = np.zeros((n, a), dtype=bool)
    if not len(boxes) or not n:
        return out
    lo = boxes[:, 0] + margin  # (B, 3)
    hi = boxes[:, 1] - margin
    keep = (hi > lo).all(axis=1)
    lo, hi = lo[keep], hi[keep]
    full_lo, full_hi = boxes[keep, 0], boxes[keep, 1]
    if not len(lo):
        return out
    c_lo, c_hi = corners.min(axis=1)[None, :, None], corners.max(axis=1)[None, :, None]  # (1, A, 1, 3)
    centres = corners.mean(axis=1)  # (A, 3)
    for s in range(0, n, chunk):
        ee = eyes[s:s + chunk, None, :]  # (m, 1, 3)
        gap = np.maximum(np.maximum(full_lo - ee, ee - full_hi), 0.0)  # (m, B, 3)
        far_enough = np.linalg.norm(gap, axis=-1) >= min_distance  # (m, B)
        e4 = ee[:, :, None, :]  # (m, 1, 1, 3)
        meets = np.ones((len(ee), a, len(lo)), dtype=bool)  # (m, A, B): per axis, not a reduction
        for k in range(3):
            meets &= lo[:, k] <= np.maximum(e4[..., k], c_lo[..., k]) + _SPAN_SLACK
            meets &= hi[:, k] >= np.minimum(e4[..., k], c_hi[..., k]) - _SPAN_SLACK
        ie, ia, ib = np.nonzero(meets & far_enough[:, None, :])  # (p,) each: candidate triples
        if len(ie):  # the segment to the centre must meet the box too (the hidden set is convex)
            near = _segment_meets(ee[ie, 0], centres[ia], lo[ib] - _SPAN_SLACK, hi[ib] + _SPAN_SLACK)
            ie, ia, ib = ie[near], ia[near], ib[near]
        if not len(ie):
            continue
        e = ee[ie]  # (p, 1, 3)
        d = corners[ia] - e  # (p, 8, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (lo[ib][:, None] - e) * inv  # (p, 8, 3)
            t2 = (hi[ib][:, None] - e) * inv
        tmin = np.fmin(t1, t2)
        tmax = np.fmax(t1, t2)
        # a zero direction component with the eye on a slab plane gives nan: count it as a miss
        bad = np.isnan(t1) | np.isnan(t2)
        tmin = _max3(np.where(bad, np.inf, tmin))
        tmax = _min3(np.where(bad, -np.inf, tmax))
        hit = ((tmin <= tmax) & (tmax >= 0.0) & (tmin <= 1.0)).all(axis=1)  # (p,) every corner
        out[s + ie[hit], ia[hit]] = True
    return out


def shown_actors(cull: ViewCull, eyes: np.ndarray, corners: np.ndarray, boxes: np.ndarray,
                 min_distance: float) -> np.ndarray:
    """``(n, n_actors) bool``: the actors that may cover a pixel of each view (``cull``) and are not
    :func:`hidden_actors` behind one of ``boxes`` from ``eyes (n, 3)`` m (``corners``,
    ``min_distance``: as there). The occlusion test depends on the eye only, so it runs once per
    distinct eye position (:func:`~greedy_perspectives.rowsets.row_sets` groups them)."""
    shown = cull.actor_visible
    if not len(boxes) or not cull.visible.any():
        return shown
    cand = np.flatnonzero(cull.visible)
    uniq, inv = row_sets(eyes[cand])
    shown = shown.copy()
    shown[cand] &= ~hidden_actors(uniq, corners, boxes, min_distance=min_distance)[inv]
    return shown


def _segment_meets(e: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``(p,) bool``: the segment from ``e`` to ``c`` meets the box ``[lo, hi]`` (all ``(p, 3)``
    float64 m), by the slab test; a zero direction component counts as a hit (conservative)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (c - e)
        t1, t2 = (lo - e) * inv, (hi - e) * inv
    bad = np.isnan(t1) | np.isnan(t2)
    tmin = _max3(np.where(bad, -np.inf, np.fmin(t1, t2)))
    tmax = _min3(np.where(bad, np.inf, np.fmax(t1, t2)))
    return (tmin <= tmax) & (tmax >= 0.0) & (tmin <= 1.0)


def _max3(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=-1)`` of a last axis of 3 without NaNs, as two elementwise maxima (faster)."""
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])


def _min3(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=-1)`` of a last axis of 3 without NaNs, as two elementwise minima."""
    return np.minimum(np.minimum(a[..., 0], a[..., 1]), a[..., 2])


def relevant_cells(eyes: np.ndarray, centres: np.ndarray, radii: np.ndarray, cells: np.ndarray,
                   grid_size: float) -> np.ndarray:
    """``(n_eyes, n_cells) bool``: map cells that may lie between the eye and some actor.

    A box can occlude a point of an actor only if its footprint meets the 2-D hull of the eye and
    the actor's footprint, which lies inside the capsule of radius ``radius`` around the segment
    from the eye to the actor's centre. Cells whose centre is farther than that radius plus their
    half-diagonal from every such segment are dropped; the cell holding the eye is always kept.
    """
    # x and y as separate arrays: numpy reduces a last axis of length 2 far slower than it adds
    # two arrays, and x * x + y * y is the same sum in the same order
    ex, ey = eyes[:, 0, None, None], eyes[:, 1, None, None]  # (n, 1, 1)
    cx, cy = centres[None, :, 0, None], centres[None, :, 1, None]  # (1, A, 1)
    m = (cells[:, :2].astype(np.float64) + 0.5) * grid_size  # (C, 2) cell centres
    mx, my = m[None, None, :, 0], m[None, None, :, 1]  # (1, 1, C)
    sx, sy = cx - ex, cy - ey  # (n, A, 1): the segment
    length2 = np.maximum(sx * sx + sy * sy, 1e-12)
    lam = np.clip(((mx - ex) * sx + (my - ey) * sy) / length2, 0.0, 1.0)  # (n, A, C)
    dx, dy = mx - (ex + lam * sx), my - (ey + lam * sy)
    dist = np.sqrt(dx * dx + dy * dy)  # (n, A, C)
    reach = radii + grid_size * math.sqrt(0.5) + 1e-6  # (A,)
    out = dist[:, 0] <= reach[0]
    for a in range(1, len(reach)):
        out |= dist[:, a] <= reach[a]
    return out

