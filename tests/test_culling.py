"""CPU view culling (greedy_perspectives/render/culling.py): pixel rectangles of actors, the
disjoint cover of scissor rectangles, occluder boxes inside the height map, the one-box occlusion
test and the relevant-cell capsule; small scenes with hand-computed answers, and containment
checked against densely sampled box points on random views."""

from __future__ import annotations

import math

import numpy as np
import pytest

from greedy_perspectives.camera import mvp_matrices
from greedy_perspectives.render.culling import (
    ViewCull,
    _cull_corners,
    cull_views,
    disjoint_cover,
    hidden_actors,
    near_reach,
    occluder_boxes,
    relevant_cells,
    scissor_units,
    shown_actors,
    sphere_outside,
)
from greedy_perspectives.scenario import Camera

#: 800 x 600 px at full resolution, focal 500 px, looking at the horizon (tilt pi/2).
CAM = Camera(500.0, 800, 600, math.pi / 2, render_scale=1.0)
SIZE = (800, 600)


def box_corners(lo, hi) -> np.ndarray:
    """``(8, 3)`` corners of an axis-aligned box, corner ``k`` with bit 0 = x, bit 1 = y, bit 2 = z."""
    return np.array([[(hi if k & (1 << a) else lo)[a] for a in range(3)] for k in range(8)], dtype=np.float64)


def cull(poses, boxes) -> object:
    corners = np.stack([box_corners(lo, hi) for lo, hi in boxes])
    return cull_views(mvp_matrices(CAM, np.asarray(poses, dtype=np.float64)), corners, SIZE, CAM.near)


# ------------------------------------------------------------------------------------------------
# cull_views
# ------------------------------------------------------------------------------------------------


def test_actor_straight_ahead_gets_its_projected_bounds_grown_by_one_pixel():
    # A 1 x 1 x 2.5 box at the origin seen from 10 m along +y, eye 1.25 m up. The near face
    # (depth 9.5) spans x = 400 +- 0.5 / 9.5 * 500 = [373.68, 426.32] px and
    # y = 300 +- 1.25 / 9.5 * 500 = [234.21, 365.79] px: floor - 1 and ceil + 1 give [372, 428) x [233, 367).
    c = cull([[0.0, -10.0, 1.25, 0.0]], [((-0.5, -0.5, 0.0), (0.5, 0.5, 2.5))])
    assert c.visible.tolist() == [True] and c.actor_visible.tolist() == [[True]]
    assert c.actor_rects.tolist() == [[[372, 233, 428, 367]]]
    assert c.rects.tolist() == [[372, 233, 56, 134]]
    assert c.max_w[0] == pytest.approx(10.5 * (1 + 1e-4) + 1e-3, rel=1e-12)  # the far corners' depth


def test_actor_behind_the_camera_is_culled_with_empty_rectangles():
    c = cull([[0.0, -10.0, 1.25, math.pi]], [((-0.5, -0.5, 0.0), (0.5, 0.5, 2.5))])
    assert c.visible.tolist() == [False] and c.actor_visible.tolist() == [[False]]
    assert c.rects.tolist() == [[0, 0, 0, 0]] and c.actor_rects.tolist() == [[[0, 0, 0, 0]]]
    assert c.max_w.tolist() == [0.0]


def test_rectangles_are_clipped_to_the_image_and_united_over_visible_actors():
    # actor 0 half out of the left edge, actor 1 straight ahead, actor 2 far out of the right edge
    boxes = [((-5.0, -0.5, 0.0), (-3.5, 0.5, 2.5)), ((-0.5, -0.5, 0.0), (0.5, 0.5, 2.5)),
             ((30.0, -0.5, 0.0), (31.0, 0.5, 2.5))]
    c = cull([[0.0, -6.0, 1.25, 0.0]], boxes)
    assert c.actor_visible.tolist() == [[True, True, False]]
    a0, a1 = c.actor_rects[0, 0], c.actor_rects[0, 1]
    assert a0[0] == 0 and 0 < a0[2] < 400  # clipped at the left edge
    assert c.rects[0].tolist() == [0, min(a0[1], a1[1]), a1[2], max(a0[3], a1[3]) - min(a0[1], a1[1])]


def test_box_crossing_the_near_plane_is_bounded_by_its_edge_crossings():
    # A slab 0.25 m below the eye that starts behind the camera and ends 4 m ahead, x in [-10, 10]:
    # it covers the whole lower part of the image although no corner in front of the camera
    # projects into it (they are 10 m to either side at 4 m depth: ndc x = +-3.125).
    c = cull([[0.0, 0.0, 1.25, 0.0]], [((-10.0, -1.0, 0.0), (10.0, 4.0, 1.0))])
    assert c.visible.tolist() == [True]
    # top: the far top corners, 0.25 m below the eye at 4 m: 300 - 0.25 / 4 * 500 = 268.75 px,
    # ceil + 1 = 270. Bottom: the edges' near-plane crossings (the far bottom corners alone would
    # give 300 - 1.25 / 4 * 500 = 143.75 px, floor - 1 = 142).
    assert c.rects.tolist() == [[0, 0, 800, 270]]


def _box_points(lo: np.ndarray, hi: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points on the surface of a box (uniform on a random face each)."""
    p = rng.uniform(lo, hi, (n, 3))
    axis = rng.integers(0, 3, n)
    side = rng.integers(0, 2, n).astype(bool)
    p[np.arange(n), axis] = np.where(side, hi[axis], lo[axis])
    return p


def test_every_pixel_an_actor_covers_lies_in_its_rectangle_on_random_views():
    rng = np.random.default_rng(12)
    lo, hi = np.array([-1.0, -0.5, 0.0]), np.array([1.0, 0.5, 2.5])
    corners = box_corners(lo, hi)[None]
    n = 400
    ang = rng.uniform(0, 2 * math.pi, n)
    dist = rng.uniform(0.3, 8.0, n)  # close eyes too: boxes crossing the near plane
    poses = np.stack([dist * np.cos(ang), dist * np.sin(ang), rng.uniform(0.1, 4.0, n),
                      ang + math.pi / 2 + rng.uniform(-1.2, 1.2, n)], axis=1)
    mvp = mvp_matrices(CAM, poses)
    c = cull_views(mvp, corners, SIZE, CAM.near)
    pts = np.concatenate([_box_points(lo, hi, 4000, rng), np.ones((4000, 1))], axis=1)
    clip = np.einsum("nij,kj->nki", mvp, pts)  # (n, k, 4)
    w = clip[..., 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        px = (clip[..., 0] / w + 1) / 2 * SIZE[0]
        py = (clip[..., 1] / w + 1) / 2 * SIZE[1]
    seen = (w > CAM.near) & (px >= 0) & (px < SIZE[0]) & (py >= 0) & (py < SIZE[1])
    x0, y0, x1, y1 = np.moveaxis(c.actor_rects[:, 0], -1, 0)
    inside = (px >= x0[:, None]) & (px <= x1[:, None]) & (py >= y0[:, None]) & (py <= y1[:, None])
    assert not (seen & ~inside).any()
    assert not seen[~c.visible].any()  # culled views see no point of the box
    mixed = ((np.einsum("nij,kj->nki", mvp, np.c_[corners[0], np.ones(8)])[..., 3] > CAM.near).sum(axis=1) % 8) > 0
    assert seen.any(axis=1).sum() >= 100 and (mixed & seen.any(axis=1)).sum() >= 20  # both kinds are exercised


def _random_views(rng, n):
    """Eyes all around two boxes at 0.2-30 m, some inside the near plane's reach, any heading."""
    ang = rng.uniform(0, 2 * math.pi, n)
    dist = rng.uniform(0.2, 30.0, n)
    return np.stack([dist * np.cos(ang), dist * np.sin(ang), rng.uniform(0.1, 9.0, n),
                     rng.uniform(0, 2 * math.pi, n)], axis=1)


def test_the_sphere_shortcut_never_culls_an_actor_the_corner_test_keeps():
    rng = np.random.default_rng(11)
    corners = np.stack([box_corners((-1.0, -0.5, 0.0), (1.0, 0.5, 2.5)), box_corners((3.0, 2.0, 0.0), (3.6, 2.6, 1.8))])
    mvp = mvp_matrices(CAM, _random_views(rng, 6000))
    full = _cull_corners(mvp, corners, SIZE, CAM.near)
    out = sphere_outside(mvp, corners, CAM.near)
    assert not (out & full.actor_visible).any()  # conservative
    assert out.all(axis=1).mean() > 0.4 and full.visible.mean() > 0.1  # it does skip views; both kinds occur
    assert (~out & ~full.actor_visible).any()  # the ball is looser than the box: some take the corner test


def test_cull_views_with_the_shortcut_equals_the_corner_test_on_every_view():
    rng = np.random.default_rng(12)
    corners = np.stack([box_corners((-1.0, -0.5, 0.0), (1.0, 0.5, 2.5)), box_corners((3.0, 2.0, 0.0), (3.6, 2.6, 1.8))])
    mvp = mvp_matrices(CAM, _random_views(rng, 3000))
    got, want = cull_views(mvp, corners, SIZE, CAM.near), _cull_corners(mvp, corners, SIZE, CAM.near)
    for name in ("visible", "actor_visible", "actor_rects", "rects", "max_w"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    none = cull_views(mvp[:0], corners, SIZE, CAM.near)
    assert none.rects.shape == (0, 4) and none.actor_rects.shape == (0, 2, 4)


def test_scissor_units_are_each_views_disjoint_cover_in_view_order():
    rng = np.random.default_rng(13)
    lo = rng.integers(0, 300, (200, 3, 2))
    rects = np.concatenate([lo, lo + rng.integers(1, 80, (200, 3, 2))], axis=-1)  # (m, A, 4) x0, y0, x1, y1
    shown = rng.random((200, 3)) < 0.5
    shown[np.arange(200), rng.integers(0, 3, 200)] = True  # every view shows some actor
    want = [(k, r) for k in range(200) for r in disjoint_cover(rects[k][shown[k]])]
    got = scissor_units(rects, shown)
    assert got == want and all(type(v) is int for _, r in got for v in r)
    assert (shown.sum(axis=1) == 1).sum() > 20  # the one-actor path is exercised
    assert (shown.sum(axis=1) == 2).sum() > 20  # and the two-actor one (_pair_covers)


# ------------------------------------------------------------------------------------------------
# disjoint_cover
# ------------------------------------------------------------------------------------------------


def test_far_apart_rectangles_stay_and_are_returned_as_x_y_width_height():
    assert disjoint_cover(np.array([[0, 0, 10, 10], [100, 100, 110, 120]]), slack=0) == [
        (0, 0, 10, 10), (100, 100, 10, 20)]


def test_overlapping_rectangles_become_their_bounding_box():
    assert disjoint_cover(np.array([[0, 0, 10, 10], [5, 5, 15, 15]]), slack=0) == [(0, 0, 15, 15)]


def test_neighbours_are_merged_when_the_bounding_box_costs_at_most_slack_pixels():
    rects = np.array([[0, 0, 10, 10], [12, 0, 22, 10]])  # bounding box 220 px = 200 + 20
    assert disjoint_cover(rects, slack=20) == [(0, 0, 22, 10)]
    assert disjoint_cover(rects, slack=19) == [(0, 0, 10, 10), (12, 0, 10, 10)]


def test_a_merge_that_creates_an_overlap_merges_again():
    rects = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [8, 2, 22, 4]])
    assert disjoint_cover(rects, slack=0) == [(0, 0, 30, 10)]


def test_random_covers_are_disjoint_and_contain_every_input():
    rng = np.random.default_rng(3)
    for _ in range(50):
        lo = rng.integers(0, 300, (6, 2))
        rects = np.concatenate([lo, lo + rng.integers(1, 60, (6, 2))], axis=1)
        cover = [(x, y, x + w, y + h) for x, y, w, h in disjoint_cover(rects, slack=int(rng.integers(0, 3000)))]
        for i, a in enumerate(cover):
            for b in cover[i + 1:]:
                assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])
        for r in rects:
            assert any(c[0] <= r[0] and c[1] <= r[1] and r[2] <= c[2] and r[3] <= c[3] for c in cover)


# ------------------------------------------------------------------------------------------------
# occluder_boxes
# ------------------------------------------------------------------------------------------------


def test_one_cell_is_one_box_in_metres():
    hm = np.zeros((5, 5))
    hm[2, 3] = 3.0
    assert occluder_boxes(hm, 2.0).tolist() == [[[4.0, 6.0, 0.0], [6.0, 8.0, 3.0]]]


def test_boxes_per_height_level_grow_along_y_then_x_and_dominated_boxes_are_dropped():
    hm = np.zeros((3, 3))
    hm[0, 0], hm[0, 1], hm[1, 0] = 2.0, 2.0, 4.0
    # level 2: (0, 0)-(1, 2) and (1, 0)-(2, 1); level 4: (1, 0)-(2, 1) 4 m tall, which contains
    # the level-2 box of the same cell
    assert occluder_boxes(hm, 1.0).tolist() == [[[0.0, 0.0, 0.0], [1.0, 2.0, 2.0]],
                                                [[1.0, 0.0, 0.0], [2.0, 1.0, 4.0]]]


def test_empty_map_has_no_boxes_and_many_heights_use_at_most_max_levels():
    assert occluder_boxes(np.zeros((4, 4)), 1.0).shape == (0, 2, 3)
    rng = np.random.default_rng(8)
    hm = np.where(rng.random((12, 12)) < 0.5, rng.uniform(1.0, 9.0, (12, 12)), 0.0)
    boxes = occluder_boxes(hm, 1.0, max_levels=3)
    assert len(np.unique(boxes[:, 1, 2])) <= 3
    for (x0, y0, _z0), (x1, y1, z1) in boxes:  # every box is solid map
        assert (hm[int(x0):int(x1), int(y0):int(y1)] >= z1).all()


# ------------------------------------------------------------------------------------------------
# hidden_actors
# ------------------------------------------------------------------------------------------------

WALL = np.array([[[0.0, 5.0, 0.0], [10.0, 6.0, 6.0]]])  # x in [0, 10], y in [5, 6], 6 m tall
ACTOR = box_corners((4.0, 8.0, 0.0), (6.0, 9.0, 2.0))[None]  # behind the wall, seen from y < 5


def test_actor_behind_a_wall_is_hidden_and_one_seen_over_or_around_it_is_not():
    eyes = np.array([[5.0, 0.0, 1.0], [5.0, 0.0, 20.0], [15.0, 7.0, 1.0]])
    assert hidden_actors(eyes, ACTOR, WALL).tolist() == [[True], [False], [False]]


def test_boxes_closer_than_min_distance_are_not_used():
    eye = np.array([[5.0, 4.9, 1.0]])  # 0.1 m in front of the wall
    assert hidden_actors(eye, ACTOR, WALL).tolist() == [[True]]
    assert hidden_actors(eye, ACTOR, WALL, min_distance=0.2).tolist() == [[False]]


def test_shown_actors_are_the_visible_ones_not_hidden_from_their_eye():
    # Four views, two eyes (each twice, grouped once): from behind the wall the actor is hidden,
    # from above it is shown; a view that cannot see the actor at all shows nothing.
    eyes = np.array([[5.0, 0.0, 1.0], [5.0, 0.0, 20.0], [5.0, 0.0, 1.0], [5.0, 0.0, 20.0]])
    visible = np.array([True, True, True, False])
    c = ViewCull(visible=visible, actor_visible=visible[:, None].copy(), actor_rects=np.zeros((4, 1, 4), np.int64),
                 rects=np.zeros((4, 4), np.int64), max_w=np.zeros(4))
    assert shown_actors(c, eyes, ACTOR, WALL, 0.0).tolist() == [[False], [True], [False], [False]]
    assert shown_actors(c, eyes, ACTOR, WALL[:0], 0.0).tolist() == visible[:, None].tolist()  # no boxes
    assert c.actor_visible.tolist() == visible[:, None].tolist()  # not changed in place


def test_near_reach_is_the_distance_to_the_near_rectangles_corner_with_its_margin():
    cam = Camera(500.0, 800, 600, math.pi / 2, render_scale=1.0, near=0.1)
    assert near_reach(cam) == pytest.approx(0.1 * math.sqrt(1 + 0.8 ** 2 + 0.6 ** 2) * 1.01 + 1e-4, rel=1e-12)


def plain_hidden(eyes, corners, boxes, margin=0.01, min_distance=0.0):
    """hidden_actors by the slab test of every (eye, actor, box), one at a time (no pre-filter)."""
    out = np.zeros((len(eyes), len(corners)), dtype=bool)
    for i, e in enumerate(eyes):
        for a, c in enumerate(corners):
            for lo0, hi0 in boxes:
                lo, hi = lo0 + margin, hi0 - margin
                if not (hi > lo).all() or np.linalg.norm(np.maximum(np.maximum(lo0 - e, e - hi0), 0.0)) < min_distance:
                    continue
                with np.errstate(divide="ignore", invalid="ignore"):
                    inv = 1.0 / (c - e)
                    t1, t2 = (lo - e) * inv, (hi - e) * inv
                bad = np.isnan(t1) | np.isnan(t2)
                tmin = np.where(bad, np.inf, np.fmin(t1, t2)).max(axis=-1)
                tmax = np.where(bad, -np.inf, np.fmax(t1, t2)).min(axis=-1)
                out[i, a] |= bool(((tmin <= tmax) & (tmax >= 0.0) & (tmin <= 1.0)).all())
    return out


def test_the_pre_filter_drops_only_triples_the_slab_test_rejects():
    # a random city of boxes and actors; eyes on a grid (many exactly on box planes), a few
    # exactly at actor corner heights, and chunks smaller than the number of eyes
    rng = np.random.default_rng(21)
    hm = np.where(rng.random((10, 10)) < 0.35, rng.integers(1, 7, (10, 10)).astype(float), 0.0)
    boxes = occluder_boxes(hm, 1.0)
    corners = np.stack([box_corners((x, y, 0.0), (x + w, y + w, 2.0)) for x, y, w in
                        rng.uniform((0, 0, 0.4), (9, 9, 1.0), (4, 3))])
    eyes = np.concatenate([np.stack(np.meshgrid(np.arange(0.0, 10.5, 1.0), np.arange(0.0, 10.5, 1.0), [1.0, 2.0, 5.0],
                                                indexing="ij"), -1).reshape(-1, 3), rng.uniform(0, 10, (40, 3))])
    for md in (0.0, 0.5):
        got = hidden_actors(eyes, corners, boxes, min_distance=md, chunk=97)
        assert np.array_equal(got, plain_hidden(eyes, corners, boxes, min_distance=md))
    assert 20 < got.sum() < got.size - 20  # both answers occur


def test_no_boxes_or_no_eyes_prove_nothing():
    assert hidden_actors(np.array([[5.0, 0.0, 1.0]]), ACTOR, np.zeros((0, 2, 3))).tolist() == [[False]]
    assert hidden_actors(np.zeros((0, 3)), ACTOR, WALL).shape == (0, 1)


# ------------------------------------------------------------------------------------------------
# relevant_cells
# ------------------------------------------------------------------------------------------------


def test_cells_in_the_capsule_from_the_eye_to_the_actor_are_kept():
    # eye in cell (0, 0), actor centre (9.5, 0.5) with radius 0.5: reach 0.5 + sqrt(0.5) = 1.207 m
    cells = np.array([[0, 0, 1.0], [4, 0, 1.0], [4, 5, 1.0], [9, 1, 1.0], [10, 1, 1.0], [12, 0, 1.0]],
                     dtype=np.float32)
    keep = relevant_cells(np.array([[0.5, 0.5, 5.0]]), np.array([[9.5, 0.5]]), np.array([0.5]), cells, 1.0)
    assert keep.tolist() == [[True, True, False, True, False, False]]

