"""What a scissored pass draws (greedy_perspectives/render/draws.py): the map boxes a pass can
leave out, checked by hand on one view and for soundness against densely sampled box points, and
the run of actors a pass draws. The renderer's counts with these choices equal the full-frame
reference (tests/test_renderer.py)."""

from __future__ import annotations

import numpy as np
import pytest

from greedy_perspectives.camera import mvp_matrices
from greedy_perspectives.render.draws import actor_ranges, boxes_in_passes, rect_ndc, unit_arrays

from .test_culling import CAM, SIZE, _box_points

#: The eye of the boxes_in_passes tests: 1.25 m up at the origin, looking along +y (yaw 0).
EYE = np.array([[0.0, 0.0, 1.25, 0.0]])


def in_passes(rects, boxes, max_w=100.0) -> list[bool]:
    """:func:`boxes_in_passes` of ``boxes`` ((lo, hi) m) in passes of the view from :data:`EYE`
    with scissors ``rects`` (x, y, width, height px), box ``m`` in pass ``m``."""
    rects = np.asarray(rects, dtype=np.int64).reshape(-1, 4)
    lo = np.array([b[0] for b in boxes], dtype=np.float64)
    hi = np.array([b[1] for b in boxes], dtype=np.float64)
    mvp = np.repeat(mvp_matrices(CAM, EYE), len(rects), axis=0)
    return boxes_in_passes(mvp, rects, np.full(len(rects), max_w), SIZE, np.arange(len(boxes)), lo, hi).tolist()


def test_a_box_in_the_scissor_is_kept_and_one_beside_or_beyond_max_w_is_not():
    # A 1 x 1 x 2.5 box 10 m ahead spans x = [373.7, 426.3] px (see the first test above).
    box = ((-0.5, 9.5, 0.0), (0.5, 10.5, 2.5))
    assert in_passes([(0, 0, 800, 600)], [box]) == [True]
    assert in_passes([(380, 250, 10, 10)], [box]) == [True]  # a scissor inside the box's image
    assert in_passes([(0, 0, 373, 600)], [box]) == [False]  # wholly left of the scissor's right edge
    assert in_passes([(427, 0, 373, 600)], [box]) == [False]
    assert in_passes([(426, 0, 374, 600)], [box]) == [True]  # its last 0.32 px lie in column 426
    assert in_passes([(0, 0, 374, 600)], [box]) == [True]  # pixel column 373 reaches into it
    assert in_passes([(0, 0, 800, 600)], [box], max_w=9.4) == [False]  # beyond every actor corner
    assert in_passes([(0, 0, 800, 600)], [box], max_w=9.6) == [True]  # its near face is not


def test_a_box_reaching_behind_the_eye_is_tested_in_homogeneous_coordinates():
    # From 3 m behind the eye to 3 m ahead, 2 to 3 m to its right: it crosses w = 0, and every
    # point of it lies right of the image's left half. A test on projected corners would be
    # wrong here (a corner behind the eye projects to the other side).
    box = ((2.0, -3.0, 0.0), (3.0, 3.0, 2.5))
    assert in_passes([(0, 0, 400, 600)], [box]) == [False]
    assert in_passes([(400, 0, 400, 600)], [box]) == [True]


def test_a_box_left_out_of_a_pass_has_no_point_inside_its_scissor_on_random_boxes():
    # Soundness: sample points of random boxes and random scissors; wherever a point in front of
    # the near plane and nearer than max_w projects into the scissor, the box must be kept.
    rng = np.random.default_rng(21)
    n = 300
    lo = np.stack([rng.uniform(-5, 4, n), rng.uniform(-2, 12, n), np.zeros(n)], axis=1)
    hi = lo + np.stack([rng.uniform(0.2, 3, n), rng.uniform(0.2, 3, n), rng.uniform(0.2, 4, n)], axis=1)
    xy = rng.integers(0, [600, 450], (n, 2))
    rects = np.concatenate([xy, rng.integers(20, 300, (n, 2))], axis=1)
    max_w = rng.uniform(3, 20, n)
    mvp = np.repeat(mvp_matrices(CAM, EYE), n, axis=0)
    keep = boxes_in_passes(mvp, rects, max_w, SIZE, np.arange(n), lo, hi)
    pts = np.stack([_box_points(lo[i], hi[i], 3000, rng) for i in range(n)])  # (n, k, 3)
    clip = np.einsum("ij,nkj->nki", mvp[0], np.concatenate([pts, np.ones(pts.shape[:2] + (1,))], axis=-1))
    w = clip[..., 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        px = (clip[..., 0] / w + 1) / 2 * SIZE[0]
        py = (clip[..., 1] / w + 1) / 2 * SIZE[1]
    x, y, rw, rh = (rects[:, i, None] for i in range(4))
    reach = (w > CAM.near) & (w < max_w[:, None]) & (px > x) & (px < x + rw) & (py > y) & (py < y + rh)
    assert not reach[~keep].any()
    assert 50 <= (~keep).sum() <= n - 50  # both outcomes are exercised


def test_unit_arrays_are_the_views_and_scissors_of_the_passes():
    ks, scissors = unit_arrays([(0, (1, 2, 3, 4)), (2, (5, 6, 7, 8))])
    assert ks.tolist() == [0, 2] and scissors.tolist() == [[1, 2, 3, 4], [5, 6, 7, 8]]
    ks, scissors = unit_arrays([])
    assert ks.shape == (0,) and scissors.shape == (0, 4)


def test_a_pass_draws_the_run_from_the_first_to_the_last_actor_its_scissor_meets():
    # Three actors of 36, 12 and 36 vertices; one view. Rectangles x0, y0, x1, y1 (x1, y1 past
    # the last pixel): actor 0 at x 0..10, actor 1 at x 20..30, actor 2 at x 40..50; actor 2 is
    # outside the frustum in the second row of actor_visible.
    start = np.array([0, 36, 48, 84])
    rects = np.array([[[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10]]] * 2)
    visible = np.array([[True, True, True], [True, True, False]])
    scissors = np.array([[0, 0, 10, 10], [20, 0, 10, 10], [0, 0, 50, 10], [9, 0, 12, 10], [10, 0, 10, 10],
                         [0, 0, 50, 10]])
    ks = np.array([0, 0, 0, 0, 0, 1])
    got = actor_ranges(start, ks, scissors, visible, rects).tolist()
    assert got == [[0, 36],  # actor 0 alone
                   [36, 12],  # actor 1 alone
                   [0, 84],  # all three
                   [0, 48],  # columns 9..20 meet actor 0's last column and actor 1's first
                   [0, 84],  # columns 10..19 meet none of them: every actor (never asked for)
                   [0, 48]]  # actor 2 is not in view: actors 0 and 1


def test_rect_ndc_maps_pixel_edges_to_minus_one_and_one_and_grows_each_side():
    rects = np.array([[0, 0, 800, 600], [200, 150, 400, 300]])
    assert rect_ndc(rects, SIZE).tolist() == [[-1.0, -1.0, 1.0, 1.0], [-0.5, -0.5, 0.5, 0.5]]
    # 4 px on each side: x 196 .. 604 of 800, y 146 .. 454 of 600
    assert rect_ndc(rects[1:], SIZE, grow=4.0)[0].tolist() == pytest.approx([-0.51, -0.51 - 1 / 300, 0.51,
                                                                           0.51 + 1 / 300], rel=1e-12)
